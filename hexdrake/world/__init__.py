"""The world the robot walks in: the five terrains of Table 2.12 (terrain), several of them in a row (course), how
rough the walked corridor is (relief), the max-per-tile heightmap of Section 2.1.3 (heightmap), the systems that
publish the point cloud and heightmap (perception), and which preset the ground under the robot is: a window's
features (terrain_features), the fitted classifier (terrain_classifier) and the estimate's systems
(terrain_estimator)."""
