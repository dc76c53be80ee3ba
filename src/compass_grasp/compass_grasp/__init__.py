"""Compass grasping: parallel-jaw grasp candidates ranked by confidence x affordance (ROS-free core)."""
