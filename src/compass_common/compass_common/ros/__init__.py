"""The ROS edge every Compass node shares: conversions, QoS profiles, parameters, guards, the node base."""
