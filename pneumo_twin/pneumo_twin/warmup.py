"""Compile the numba kernels once into numba's cache: ``python -m pneumo_twin.warmup``.

scripts/setup runs it, so the first node, command or test on a fresh machine loads the compiled
kernels (about 1 s) instead of compiling them (15-25 s per process, which several node
processes starting together would each pay).
"""

import time

__all__ = ["warm_up"]


def warm_up():
    """Run the actuation-unit and supply-network kernels briefly; return the seconds taken."""
    start = time.perf_counter()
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
    if machine.supply_model == "extended":
        supply = build_supply(machine, distribution_pressure=plant.distribution_pressure,
                              ambient=plant.ambient, grid_spacing=0.02, time_step=2e-5)
        supply.advance(100 * 2e-5, [0.0] * len(machine.units))
    return time.perf_counter() - start


if __name__ == "__main__":
    print(f"numba kernels ready in {warm_up():.1f} s")
