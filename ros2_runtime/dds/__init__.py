"""The Cyclone DDS backend: ROS 2 Jazzy conventions over PyPI ``cyclonedds``."""
