"""``pneumo-twin check [CONFIG]``: validate a plant configuration and summarise it."""

from pneumo_twin.commands.common import add_config_argument, load_plant_or_exit


def add_arguments(parser):
    add_config_argument(parser)


def run(args):
    plant = load_plant_or_exit(args.config)
    print(f"plant {plant.name}: {len(plant.machines)} machine(s), "
          f"{len(plant.units())} actuation unit(s), p_d = {plant.distribution_pressure:.4g} Pa")
    for machine, unit in plant.units():
        cycle = unit.work_cycle
        target = cycle.forward_velocity_target
        print(f"  {machine.name}/{unit.name}: case {unit.load_case or '-'}, "
              f"stroke {unit.stroke:.4g} m (s_es {unit.end_stop_pct:.3g} %), "
              f"v_p target {target if target is not None else '-'} m/s, "
              f"t_d {cycle.dwell_time:g} s, supply {machine.supply_model}")
    return 0
