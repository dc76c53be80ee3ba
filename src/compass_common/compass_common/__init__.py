"""What every Compass package shares, ROS-free: camera model, topic names, deterministic plane fit."""
