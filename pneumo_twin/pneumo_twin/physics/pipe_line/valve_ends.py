"""Pipe ends switched by a valve, moving volumes and single steps of a ``PipeNetwork``.

Offers what a model that steps a :class:`~pneumo_twin.physics.pipe_line.PipeNetwork` together
with its own mechanics needs (the valve-to-chamber lines of an actuation unit,
:mod:`pneumo_twin.models.unit_lines`):

- ``connect_valve_ways``: a pipe end with two ISO 6358 ways (paper Eq. 10-11), way a to one
  volume or reservoir and way b to another (a 3/2 directional-valve way: supply and exhaust;
  a throttle valve: orifice and check valve into the same chamber). It is the network's
  ``orifice`` end kind: the face state and the flows of both ways are solved together.
- ``set_way_conductances``: open or close the ways of such an end between steps (a valve
  switch, or the direction of a one-way element).
- ``way_masses``, ``face_pressure``: the mass through each way since t = 0 and the face
  pressure of the last step.
- ``resize_volume``: change the volume of a 0-D volume between steps (a chamber whose piston
  moved), its mass unchanged, adiabatically (isentropic) or at its held temperature;
  ``add_volume_heat``: add heat to it (a convective wall); ``volume_pressure``: its pressure.
- ``NetworkStepper``: one step of the network at a time, without the per-call set-up of
  ``PipeNetwork.advance`` (the same compiled step).

Mass conservation
-----------------
None of these changes mass: conductances and volumes change only between steps, the network's
step moves mass only through its face fluxes (``PipeNetwork``), so every kilogram through a
way is a kilogram out of (or into) the pipe and into (or out of) the volume, to round-off.
"""

import math

import numpy as np

from pneumo_twin.errors import DomainError
from pneumo_twin.physics.pipe_line._layout import (
    _CV, _EF_C_A, _EF_C_B, _EF_MASS_A, _EF_MASS_B, _EF_P, _G1, _OK, _R, _VF_ENERGY,
    _VF_ENERGY_S, _VF_MASS, _VF_P, _VF_P_S, _VF_T, _VF_T_S, _VF_TWALL, _VF_VOLUME,
    _VOL_ISOTHERMAL, _VOL_RESERVOIR)
from pneumo_twin.physics.pipe_line._maccormack import _advance_network
from pneumo_twin.physics.valve_flow import check_valve_way

__all__ = ["connect_valve_ways", "set_way_conductances", "way_masses", "face_pressure",
           "resize_volume", "add_volume_heat", "volume_pressure", "NetworkStepper"]

_SIDES = {"left": 0, "right": 1}


def _end_index(network, pipe, side):
    network.build()
    if pipe not in network._pipe_index:
        raise DomainError("pipe", pipe, "the name of a pipe of the network")
    if side not in _SIDES:
        raise DomainError("side", side, "left or right")
    return 2 * network._pipe_index[pipe] + _SIDES[side]


def connect_valve_ways(network, pipe, side, volume_a, way_a, volume_b, way_b):
    """Connect a pipe end to two volumes or reservoirs through one ISO 6358 way each.

    Parameters
    ----------
    network : PipeNetwork
        Not yet built.
    pipe : str
        Pipe name.
    side : {"left", "right"}
        The end at x = 0 or at x = L.
    volume_a, volume_b : str
        Volume or reservoir at way a and at way b (may be the same).
    way_a, way_b : tuple of float
        ``(C [m^3/(s Pa)], b [-], m [-], dp_c [Pa])`` of each way; the conductances are the
        ways' when open (``set_way_conductances`` closes and opens them).
    """
    network._require_open()
    key = network._end_key(pipe, side)
    for label, way in (("a", way_a), ("b", way_b)):
        check_valve_way(f"{pipe}.{side}.way_{label}", *way)
    network._ends[key] = dict(kind="orifice", vol_a=network._volume(volume_a),
                              vol_b=network._volume(volume_b),
                              way_a=tuple(float(v) for v in way_a),
                              way_b=tuple(float(v) for v in way_b))


def set_way_conductances(network, pipe, side, conductance_a, conductance_b):
    """Set the sonic conductances of the two ways of an end [m^3/(s Pa)], 0 closes a way.

    Takes effect from the next step on (both stages of a step see the same ways).
    """
    e = _end_index(network, pipe, side)
    network._ef[e, _EF_C_A] = conductance_a
    network._ef[e, _EF_C_B] = conductance_b


def way_masses(network, pipe, side):
    """``(mass through way a, mass through way b)`` since t = 0 [kg], positive out of the pipe
    (from the pipe end into the way's volume)."""
    e = _end_index(network, pipe, side)
    return float(network._ef[e, _EF_MASS_A]), float(network._ef[e, _EF_MASS_B])


def face_pressure(network, pipe, side):
    """Pressure at a pipe end face of the last step's corrector stage, absolute [Pa]."""
    e = _end_index(network, pipe, side)
    return float(network._ef[e, _EF_P])


def resize_volume(network, name, volume):
    """Give a 0-D volume a new volume between steps, its mass unchanged.

    Parameters
    ----------
    network : PipeNetwork
        Built.
    name : str
        A volume (not a reservoir).
    volume : float
        New volume [m^3], > 0.

    Returns
    -------
    float
        The boundary work done by the gas, ``U_old - U_new`` [J].

    Notes
    -----
    An adiabatic volume is compressed or expanded isentropically,
    ``U_new = U_old (V_old / V_new)^(gamma - 1)`` (exact for the step's volume change, so the
    work is ``integral p dV`` along the isentrope); an isothermal one keeps its held
    temperature, ``p = m R T / V`` (the heat that holds it is the work).
    """
    network.build()
    v = network._volume(name)
    kind = network._vi[v]
    if kind == _VOL_RESERVOIR:
        raise DomainError("volume", name, "a volume, not a reservoir")
    if not (math.isfinite(volume) and volume > 0.0):
        raise DomainError(f"{name}.volume", volume, "> 0 m^3")
    vf = network._vf
    old_volume, mass, energy = vf[v, _VF_VOLUME], vf[v, _VF_MASS], vf[v, _VF_ENERGY]
    if kind == _VOL_ISOTHERMAL:
        temperature = vf[v, _VF_TWALL]
        new_energy = mass * _CV * temperature
        work = mass * _R * temperature * math.log(volume / old_volume)
    else:
        new_energy = energy * (old_volume / volume) ** _G1
        temperature = new_energy / (mass * _CV)
        work = energy - new_energy
    pressure = mass * _R * temperature / volume
    vf[v, _VF_VOLUME] = volume
    vf[v, _VF_ENERGY] = vf[v, _VF_ENERGY_S] = new_energy
    vf[v, _VF_P] = vf[v, _VF_P_S] = pressure
    vf[v, _VF_T] = vf[v, _VF_T_S] = temperature
    return float(work)


def add_volume_heat(network, name, heat):
    """Add heat [J] to an adiabatic 0-D volume between steps (a convective wall, explicit)."""
    network.build()
    v = network._volume(name)
    vf = network._vf
    energy = vf[v, _VF_ENERGY] + heat
    temperature = energy / (vf[v, _VF_MASS] * _CV)
    vf[v, _VF_ENERGY] = vf[v, _VF_ENERGY_S] = energy
    vf[v, _VF_T] = vf[v, _VF_T_S] = temperature
    vf[v, _VF_P] = vf[v, _VF_P_S] = vf[v, _VF_MASS] * _R * temperature / vf[v, _VF_VOLUME]


def volume_pressure(network, name):
    """Pressure of a 0-D volume, absolute [Pa] (cheap: no copy of the state)."""
    return float(network._vf[network._volume_index[name], _VF_P])


class NetworkStepper:
    """Advance a network one step at a time (``step()``), the compiled step of ``advance``.

    The network must have no prescribed-flow ends and no probes (the caller samples).
    """

    def __init__(self, network):
        network.build()
        if network.flow_count:
            raise DomainError("network.flow_count", network.flow_count, "0 for NetworkStepper")
        self.network = network
        self._flows = np.zeros((1, 1))
        self._probes = np.zeros((0, 2), dtype=np.int64)
        self._samples = np.zeros((1, 0, 2))
        self._rows = tuple(network._cells)

    def step(self):
        """One time step; raises ``DomainError`` (CFL or state) as ``PipeNetwork.advance``."""
        net = self.network
        status, done, _ = _advance_network(
            1, net.time_step, net._pf, net._pi, net._cells, self._rows, net._ef, net._ei,
            net._vf, net._vi, net._rf, self._flows, False, self._probes, 1, self._samples,
            net._info)
        net.step_count += done
        net.time = net.step_count * net.time_step
        if status != _OK:
            net._raise(status, self._flows[0])
