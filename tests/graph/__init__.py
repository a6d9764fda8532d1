"""The ROS graph over real DDS: lock-step, real time, bad input, processes, shutdown."""
