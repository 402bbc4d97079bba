"""ROS 2 node executables of pneumo-twin (registered in setup.py NODES)."""
