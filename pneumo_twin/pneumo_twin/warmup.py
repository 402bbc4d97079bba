"""Compile the numba kernels once into numba's cache: ``python -m pneumo_twin.warmup``.

scripts/setup runs it, so the first node, command or test on a fresh machine loads the compiled
kernels (about 1 s) instead of compiling them (15-25 s per process, which several node
processes starting together would each pay).

numba checks a cached function against its own source file only, not against the functions it
calls in other modules: after an edit of ``physics/valve_flow.py`` alone, the cached unit kernel
would still run the old flow function. So the warm-up first compares a digest of every source
file of the kernels' packages with the one stored beside the cache, and clears the cache of
those packages when it differs (``clear_stale_kernel_cache``). Both the digest and the clearing
cover the subpackages too (``physics/pipe_line/``): a kernel split over a package is checked as
a whole.
"""

import time
from pathlib import Path

from pneumo_twin.files import source_digest

__all__ = ["warm_up", "clear_stale_kernel_cache", "KERNEL_PACKAGES"]

KERNEL_PACKAGES = ("physics", "models")
"""Subpackages whose modules hold numba kernels or what they call."""

_STAMP = "numba-sources.sha256"


def _sources_digest(root):
    # Subpackages included (rglob): a kernel module split into a package stays covered.
    names = [path.relative_to(root).as_posix() for package in KERNEL_PACKAGES
             for path in sorted((root / package).rglob("*.py"))]
    return source_digest(root, names)


def clear_stale_kernel_cache(root=None):
    """Clear numba's cache of ``KERNEL_PACKAGES`` when their sources changed since the last call.

    Parameters
    ----------
    root : path, optional
        The ``pneumo_twin`` package directory (default: this one).

    Returns
    -------
    int
        Cache files removed (0 when the sources are the ones the cache was built from).
    """
    root = Path(__file__).resolve().parent if root is None else Path(root)
    digest = _sources_digest(root)
    stamp = root / "__pycache__" / _STAMP
    if stamp.exists() and stamp.read_text().strip() == digest:
        return 0
    removed = 0
    for package in KERNEL_PACKAGES:
        for pattern in ("*.nbi", "*.nbc"):
            for path in (root / package).rglob(pattern):
                if path.parent.name == "__pycache__":
                    path.unlink(missing_ok=True)
                    removed += 1
    stamp.parent.mkdir(exist_ok=True)
    stamp.write_text(digest + "\n")
    return removed


def warm_up(*, supply=True, clear_stale=True):
    """Run the actuation-unit and supply-network kernels briefly; return the seconds taken.

    Parameters
    ----------
    supply : bool
        Also the supply-network kernel (when the default plant's supply is extended).
    clear_stale : bool
        First clear a stale cache (``clear_stale_kernel_cache``); a worker of a process pool
        passes False, its parent has done it.
    """
    start = time.perf_counter()
    cleared = clear_stale_kernel_cache() if clear_stale else 0
    if cleared:
        print(f"kernel sources changed: {cleared} numba cache files cleared", flush=True)
    from pneumo_twin.config import default_config_path, load_plant
    from pneumo_twin.models.actuation_unit import ActuationUnitModel
    from pneumo_twin.models.supply_network import build_supply
    from pneumo_twin.models.work_cycle import WorkCycleController

    plant = load_plant(default_config_path())
    machine, unit = plant.units()[0]
    orifice = unit.throttle_alpha.orifice
    import dataclasses
    unit = dataclasses.replace(unit, throttle_beta=dataclasses.replace(
        unit.throttle_beta, orifice=orifice))
    model = ActuationUnitModel(unit, plant.ambient, supply_pressure=machine.supply_pressure)
    controller = WorkCycleController(unit.work_cycle.dwell_time, unit.work_cycle.stop_time)
    model.advance(0.05, controller, machine.supply_pressure, machine.supply_temperature,
                  output_interval=1e-3)
    if supply and machine.supply_model == "extended":
        supply = build_supply(machine, distribution_pressure=plant.distribution_pressure,
                              ambient=plant.ambient, grid_spacing=0.02, time_step=2e-5)
        supply.advance(100 * 2e-5, [0.0] * len(machine.units))
        from pneumo_twin.models.machine import MachineCoSimulation     # the compiled stretches
        one_unit = dataclasses.replace(machine, units=(unit,))
        simulation = MachineCoSimulation(plant, one_unit, units=[unit], history_interval=None,
                                         output_interval=1e-3)
        simulation.advance(4 * simulation.coupling_interval)
    return time.perf_counter() - start


if __name__ == "__main__":
    print(f"numba kernels ready in {warm_up():.1f} s")
