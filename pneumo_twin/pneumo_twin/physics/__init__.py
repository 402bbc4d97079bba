"""Physics core of pneumo-twin: the paper's equations as functions (numpy, scipy, numba only).

One module per phenomenon, each listing what it offers; among them ``constants`` (gas
properties, ISO 6358 reference conditions), ``valve_flow`` (ISO 6358 flow, Eq. 10-11),
``components`` (throttle and directional valves, Eq. 12-13), ``chamber`` (control-volume
balances and heat exchange, Eq. 2-9 and 14-15) and ``piston`` (mechanics, Eq. 1).
Nothing here imports rclpy or pneumo_msgs.
"""

__all__ = ["constants", "valve_flow", "components", "chamber", "piston"]
