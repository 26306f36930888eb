"""Meshcat: a server on localhost and HTML replays (meshcat), a camera that follows the robot (camera), the
teleoperation controls (teleop)."""
