"""Benchmarks of pneumo-twin (``model_bench``: the actuation-unit model against real time)."""

__all__ = ["model_bench"]
