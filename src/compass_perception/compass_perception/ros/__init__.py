"""ROS 2 edge of compass_perception: message conversion, nodes, bag tools and bring-up."""
