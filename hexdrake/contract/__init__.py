"""The contract every system shares: the port table and vector layouts (signals), the named-slices idiom
(layout), rotations and rpy/quaternions (frames), the commands of Table 2.1 (commands), the names every layer
and command line shares (names)."""
