"""The energy-saving advisor: what to change on each actuation unit, ranked in kWh, money and
CO2 a year, every figure a simulated periodic work cycle (``pneumo-twin advise``).

Modules: :mod:`~pneumo_twin.advisor.catalogue` (ISO bores, tubes, defaults),
:mod:`~pneumo_twin.advisor.search` (cached cycles, rules, boundary search),
:mod:`~pneumo_twin.advisor.measures` (the five single measures),
:mod:`~pneumo_twin.advisor.combination` (the combined recommendation),
:mod:`~pneumo_twin.advisor.report` (rows, JSON, table, CSV),
:mod:`~pneumo_twin.advisor.figures` (bar chart and trade-off curve),
:mod:`~pneumo_twin.advisor.plan` (the plant, in parallel).
"""
