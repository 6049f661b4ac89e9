"""The world's ROS adapters: its messages, markers and the metrics process."""
