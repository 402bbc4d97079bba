"""pneumo-twin: digital twin of pneumatic actuators over ROS 2 Jazzy."""

__version__ = "0.1.0"
