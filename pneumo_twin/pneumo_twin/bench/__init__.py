"""Benchmarks of pneumo-twin, each measuring its subject and a baseline side by side.

- ``model_bench``: the actuation-unit model against real time and a solve_ivp baseline;
- ``supply_bench``: the MacCormack supply network against real time and a numpy baseline;
- ``bag_bench``: recorder throughput (messages and MB per second, drops);
- ``plant_bench``: CPU per actuator node of the ROS plant, and how many units run in real time.
"""

__all__ = ["model_bench", "supply_bench", "bag_bench", "plant_bench"]
