"""Physics core of pneumo-twin: the paper's equations as functions (numpy, scipy, numba only).

One module per phenomenon, each listing what it offers:

- ``constants``: gas properties, ISO 6358 reference conditions;
- ``valve_flow``: ISO 6358 valve-way flow (Eq. 10-11);
- ``components``: throttle valve with check valve and 5/2 directional valve (Eq. 12-13);
- ``chamber``: chamber and pipe control volumes, heat exchange (Eq. 2-9, 14-15);
- ``piston``: piston mechanics, friction, end-stops (Eq. 1);
- ``compressor``: ISO 1217 specific power from a tank-filling record (Eq. 25-30);
- ``energy``: E_c (Eq. 31), the steady-state reference, E_r, tau_pbeta and t_r (Eq. 32-33);
- ``pipe_line``: 1-D compressible pipe flow, MacCormack scheme (Section 4.2);
- ``regulator``: relieving pressure regulator (Section 4.2);
- ``vessel``: 0-D receiver (Section 4.2);
- ``lag``: the first-order lag (supply filter, regulator poppet).

Nothing here imports rclpy or pneumo_msgs.
"""

__all__ = ["constants", "valve_flow", "components", "chamber", "piston", "compressor",
           "energy", "pipe_line", "regulator", "vessel", "lag"]
