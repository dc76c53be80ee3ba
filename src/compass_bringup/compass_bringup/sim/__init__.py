"""Grasps executed in physics (pybullet): scenes, a floating Franka-sized hand, trials and metrics (ROS-free)."""
