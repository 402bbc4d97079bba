"""Library of the plant runner: node specs, process supervision, recording and the report.

``pneumo-twin plant`` and ``pneumo-twin run`` (``commands/plant.py``) parse the arguments and
call this package; the benchmarks and tests use it directly.

- ``specs``: ``NodeSpec`` (one node or composed machine process of the plant), ``plant_specs``,
  ``parse_settings`` (``--set TARGET:NAME=VALUE``).
- ``supervision``: ``PlantError``, child-process set-up (parent-death signal, priority), CPU
  time of a child, the tail of its log.
- ``runner``: ``PlantRunner``, which starts, watches and stops a plant.
- ``recording``: ``PlantRecording`` (the recorder process) and ``twin_topics``.
- ``report``: ``report_data``, ``write_report`` (report.json and plots, written atomically),
  ``published_totals``.
- ``selection``: ``select_specs``, the nodes one host starts (``--machines``, ``--compressor``).
- ``presence``: ``UnitPresence``, the units of the configuration a compressor has not seen.
"""
