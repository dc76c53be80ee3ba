"""ROS 2 side of the bring-up: compass-stack and compass-demo."""
