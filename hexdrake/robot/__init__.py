"""The robot: `HexapodParams` (Table 2.3, URDF, leg orders; hexapod) and its leg kinematics (DH forward
kinematics, the thesis's CCD IK, an exact analytic IK; kinematics)."""
