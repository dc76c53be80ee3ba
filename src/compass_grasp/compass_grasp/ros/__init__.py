"""ROS 2 edge of compass_grasp: the thin grasp_node."""
