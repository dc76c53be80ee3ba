"""Depth sources behind one interface (sensor, depth_anything)."""
