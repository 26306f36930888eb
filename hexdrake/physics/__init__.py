"""Physics backends behind one interface: their configs and the `PhysicsBlock` protocol (config), the one that
builds a config's block (backend), Drake's MultibodyPlant (drake_plant) with the terrain as the pieces contact is fast
on (collision), and pybullet (bullet, an optional extra)."""
