"""Running the ROS graph: parameter files, bringup of the node processes, graph benchmarks."""
