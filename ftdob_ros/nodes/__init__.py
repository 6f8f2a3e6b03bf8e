"""ROS 2 nodes: thin rclpy glue over ftdob_ros.core (one module per node)."""
