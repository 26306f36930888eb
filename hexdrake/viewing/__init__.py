"""Meshcat: a server on localhost and HTML replays (meshcat), a camera that follows the robot (camera), the
teleoperation controls (teleop), the marker of a switched walk's active policy (policy_marker)."""
