"""Studies built on the actuation-unit model: the paper's case sweep, its tables and figures.

Modules: ``runner`` (cached, parallel periodic simulations), ``paper_sweep`` (the paper's 81
work cycles, the dense case-A map, result rows), ``tables`` (the paper's table layout),
``figures`` (PNG figures), ``extended`` (the extended supply model against the constant-p_s
one, and its grid study).
"""
