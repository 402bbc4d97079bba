"""The pipe network's array reads (``end_face_states``, ``flow_masses``, ``flow_backlogs``) are
its per-end reads, value for value, on a machine's supply in motion."""

import copy
import tempfile

import numpy as np
import pytest


@pytest.fixture(scope="module")
def network_in_motion():
    from pneumo_twin.bench.plant_bench import scaled_plant_file
    from pneumo_twin.config import load_plant
    from pneumo_twin.models.machine import MachineCoSimulation

    with tempfile.TemporaryDirectory() as directory:
        plant = load_plant(scaled_plant_file(6, directory, "extended", machine_units=6))
    simulation = MachineCoSimulation(plant, plant.machines[0], history_interval=None)
    simulation.advance(0.3)                 # strokes under way, waves in the pipes
    return simulation.supply


@pytest.mark.parametrize("draw", [0.0, 0.004])
def test_face_states_at_once_are_the_faces_one_by_one(network_in_motion, draw):
    names = network_in_motion._pipe_names
    flows = np.full(len(names), draw)
    one_by_one = copy.deepcopy(network_in_motion.network)
    at_once = copy.deepcopy(network_in_motion.network)
    states = [one_by_one.end_face_state(name, "right", flows) for name in names]
    pressure, temperature = at_once.end_face_states(names, "right", flows)
    assert pressure.tolist() == [s[0] for s in states]
    assert temperature.tolist() == [s[1] for s in states]


def test_flow_masses_and_backlogs_are_the_columns(network_in_motion):
    network = network_in_motion.network
    columns = range(network.flow_count)
    assert network.flow_masses().tolist() == [network.flow_mass(j) for j in columns]
    assert network.flow_backlogs().tolist() == [network.flow_backlog(j) for j in columns]
    assert any(m != 0.0 for m in network.flow_masses())       # the units drew
