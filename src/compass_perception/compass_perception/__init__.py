"""Compass perception: frames to per-object clouds, CompassNet affordances, benchmark and training (ROS-free core)."""
