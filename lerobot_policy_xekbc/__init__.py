"""LeRobot plugin entry point.

LeRobot imports every installed distribution named ``lerobot_policy_*`` by that name; this module
is what it imports. It registers the project's LeRobot components, which live in ``lerobot_xekbc``.
"""
