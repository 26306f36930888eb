"""The world the robot walks in: the five terrains of Table 2.12 (terrain), how rough the walked corridor is
(relief), the max-per-tile heightmap of Section 2.1.3 (heightmap) and the systems that publish the point cloud
and heightmap (perception)."""
