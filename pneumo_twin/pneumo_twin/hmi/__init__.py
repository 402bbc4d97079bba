"""The HMI bridge core: the twin's topics on the Foxglove WebSocket protocol, and a dashboard.

Plain Python (no rclpy): ``nodes/hmi_bridge.py`` is the ROS adapter that feeds it.

Offers
------
channels
    ``ChannelSpec``, ``channel_spec``: a topic advertised as foxglove_bridge does (``cdr``,
    ``ros2msg`` schema text from ``bag.msgdef``).
client_queue
    ``ClientQueue``: the bounded outgoing queue of one client, dropping the oldest, counted.
server
    ``HmiServer``: the Foxglove WebSocket server and the dashboard's HTTP server, on an asyncio
    loop in a thread of their own; thread-safe ``advertise``, ``unadvertise``, ``publish``.
dashboard
    ``DashboardHttp``: the static files of ``hmi/static`` over HTTP.
"""
