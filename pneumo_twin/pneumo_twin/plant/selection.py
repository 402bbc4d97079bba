"""Which nodes of a plant one host starts: ``--machines NAME[,NAME...]`` and ``--compressor``.

A plant split over several computers runs one ``pneumo-twin plant`` per computer, each starting
a part of the plant's nodes; DDS joins them. A machine's nodes (its actuators, distribution and
controller stand-in) always run together: they are coupled at the actuators' tick (supply
pressure, valve commands) and compare stamps with each other, so they belong on one clock.

Offers: select_specs, monitored_plant, parse_machines, SelectionError.
"""

from __future__ import annotations

import dataclasses

__all__ = ["select_specs", "monitored_plant", "parse_machines", "SelectionError"]

MACHINE_KINDS = ("machine", "actuator", "distribution", "controller")
"""Node kinds that belong to one machine (``NodeSpec.kind``; ``machine``: the composed
layout's one process per machine)."""
COMPRESSOR_KIND = "compressor"


class SelectionError(ValueError):
    """An unknown machine name (one line, listing the valid ones)."""


def parse_machines(text):
    """``"a,b"`` -> ``("a", "b")`` (blanks around names dropped; None or "" -> None).

    Raises
    ------
    SelectionError
        For an empty name in the list (``"a,,b"``).
    """
    if text is None or not text.strip():
        return None
    names = tuple(name.strip() for name in text.split(","))
    if not all(names):
        raise SelectionError(f"--machines {text!r}: an empty machine name in the list")
    return names


def select_specs(specs, machines=None, compressor=False):
    """The node specs one host starts.

    Parameters
    ----------
    specs : sequence of NodeSpec
        Every node of the plant (``commands.plant.plant_specs``), each with ``kind`` and
        ``machine`` (empty for the compressor).
    machines : sequence of str, optional
        Machine names whose nodes to start (actuators, distribution, controller).
    compressor : bool
        Start the plant's compressor node.

    Returns
    -------
    list of NodeSpec
        ``specs`` in their order, filtered; all of them when neither ``machines`` nor
        ``compressor`` is given.

    Raises
    ------
    SelectionError
        For a machine name that is not in ``specs``; the message lists the valid ones.
    """
    specs = list(specs)
    if not machines and not compressor:
        return specs
    known = list(dict.fromkeys(s.machine for s in specs if s.kind in MACHINE_KINDS))
    unknown = [name for name in (machines or ()) if name not in known]
    if unknown:
        raise SelectionError(f"--machines: no machine named {', '.join(map(repr, unknown))}; "
                             f"the plant has: {', '.join(known)}")
    wanted = set(machines or ())
    return [s for s in specs
            if (s.kind in MACHINE_KINDS and s.machine in wanted)
            or (compressor and s.kind in (COMPRESSOR_KIND, "hmi"))]


def monitored_plant(plant, machines=None):
    """The part of ``plant`` a host watches: its selected machines, or all of them (a host
    with the compressor alone watches the whole plant it serves).

    Parameters
    ----------
    plant : Plant
    machines : sequence of str, optional

    Returns
    -------
    Plant
        ``plant`` itself, or a copy with only ``machines`` (in the plant's order).
    """
    if not machines:
        return plant
    return dataclasses.replace(plant, machines=tuple(m for m in plant.machines
                                                      if m.name in set(machines)))
