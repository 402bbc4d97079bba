"""Mechanical domain of the actuator: forces on the piston and its end-stops (paper Eq. 1).

Offers:

- ``pneumatic_force``: the net force of the chamber and ambient pressures.
- ``friction_force``: Coulomb friction regularised over a stiction band, plus viscous friction.
- ``gravity_force``: the weight component along the stroke.
- ``piston_acceleration``: Eq. 1 solved for the acceleration of the moving mass.
- ``end_stop_holds``: whether a piston resting on an end-stop stays there.
- ``STICTION_VELOCITY``: the default width of the stiction band.

Sign conventions: x and v are positive forward (chamber alpha expanding); an external force is
positive when it opposes the forward motion, as F_ext in Eq. 1.

Notes
-----
Coulomb friction ``F_c sign(v)`` is replaced by ``F_c tanh(v / v_s)``: integrable, and a piston
whose driving force is below F_c settles at a creep velocity below
``v_s artanh(|F| / F_c)``, i.e. it rests within the stiction band. End-stops are inelastic:
at contact the piston stops (v = 0) and stays until the driving force pulls it away with more
than the static (Coulomb) friction; the actuation-unit model handles contact as a mode, so the
position never leaves [0, s]. Force windows (a process force over part of the stroke) set in
over a short ramp, ``force_window_weight``.
"""

import math

import numpy as np

from pneumo_twin.physics.constants import STANDARD_GRAVITY

__all__ = ["STICTION_VELOCITY", "FORCE_WINDOW_RAMP", "pneumatic_force", "friction_force",
           "gravity_force", "force_window_weight", "piston_acceleration", "end_stop_holds"]

STICTION_VELOCITY = 1e-3
"""Default width v_s of the stiction band of the regularised Coulomb friction [m/s]."""

FORCE_WINDOW_RAMP = 1e-3
"""Distance over which a force window's force sets in and dies out [m]."""


def pneumatic_force(chamber_pressure_alpha, chamber_pressure_beta, area_alpha, area_beta,
                    ambient_pressure):
    """Net pressure force on the piston, positive forward (the pressure terms of Eq. 1).

    Parameters
    ----------
    chamber_pressure_alpha, chamber_pressure_beta : float or ndarray
        p_calpha and p_cbeta, absolute [Pa].
    area_alpha, area_beta : float
        Effective piston areas A_alpha and A_beta [m^2].
    ambient_pressure : float
        p_a, absolute [Pa], acting on the rod cross-section A_alpha - A_beta.

    Returns
    -------
    float or ndarray
        ``p_calpha A_alpha - p_cbeta A_beta - p_a (A_alpha - A_beta)`` [N].
    """
    return (chamber_pressure_alpha * area_alpha - chamber_pressure_beta * area_beta
            - ambient_pressure * (area_alpha - area_beta))


def friction_force(velocity, coulomb_friction, viscous_friction,
                   stiction_velocity=STICTION_VELOCITY):
    """Dissipative force F_d opposing the motion (Eq. 1), Coulomb part regularised.

    Parameters
    ----------
    velocity : float or ndarray
        Piston velocity v [m/s].
    coulomb_friction : float
        Coulomb (and static) friction force F_c >= 0 [N].
    viscous_friction : float
        Viscous coefficient >= 0 [N s/m].
    stiction_velocity : float
        Width v_s of the stiction band > 0 [m/s].

    Returns
    -------
    float or ndarray
        ``F_c tanh(v / v_s) + c_v v`` [N], positive when v > 0 (it is subtracted in Eq. 1).
    """
    return coulomb_friction * np.tanh(velocity / stiction_velocity) + viscous_friction * velocity


def gravity_force(moving_mass, incline_deg):
    """Weight component along the stroke, positive when it opposes the forward motion.

    Parameters
    ----------
    moving_mass : float
        Moving mass M [kg].
    incline_deg : float
        Incline of the forward direction above the horizontal [deg]; 90 = vertical upward.

    Returns
    -------
    float
        ``M g sin(incline)`` [N].
    """
    return moving_mass * STANDARD_GRAVITY * math.sin(math.radians(incline_deg))


def force_window_weight(position, start, end, stroke, ramp=FORCE_WINDOW_RAMP):
    """Share of a force window's force acting at a position, in [0, 1].

    Parameters
    ----------
    position : float
        Piston position x [m].
    start, end : float
        Window edges, from the rear end-stop [m].
    stroke : float
        Configured stroke s [m]; an edge on an end-stop (0 or s) needs no ramp.
    ramp : float
        Width of the linear onset centred on each inner edge [m].

    Returns
    -------
    float
        1 inside the window, 0 outside, linear over ``ramp`` across each inner edge [-].

    Notes
    -----
    A force that steps at an edge makes the piston chatter on the edge (it is pushed out as
    soon as it enters); the ramp makes the resistance engage over a short travel, like a stiff
    contact, and the piston can rest on it. The ramps are centred on the edges, so the work
    of the force over the window, ``F (end - start)``, is unchanged.
    """
    rise = 1.0 if start <= 0.0 else min(1.0, max(0.0, (position - start) / ramp + 0.5))
    fall = 1.0 if end >= stroke else min(1.0, max(0.0, (end - position) / ramp + 0.5))
    return rise * fall


def piston_acceleration(driving_force, dissipative_force, moving_mass):
    """Acceleration of the moving mass from Eq. 1.

    Parameters
    ----------
    driving_force : float or ndarray
        Pressure force minus the external force, ``pneumatic_force - F_ext`` [N].
    dissipative_force : float or ndarray
        F_d from ``friction_force`` [N].
    moving_mass : float
        Moving mass M > 0 [kg].

    Returns
    -------
    float or ndarray
        ``dv/dt = (driving_force - F_d) / M`` [m/s^2].
    """
    return (driving_force - dissipative_force) / moving_mass


def end_stop_holds(driving_force, contact, coulomb_friction):
    """Whether a piston resting on an end-stop stays there (inelastic stop).

    Parameters
    ----------
    driving_force : float
        Pressure force minus external force, positive forward [N].
    contact : int
        +1 at the forward end-stop (x = s), -1 at the rear end-stop (x = 0).
    coulomb_friction : float
        Static friction that must be overcome to leave the stop [N].

    Returns
    -------
    bool
        True while the force pushes into the stop or pulls away by at most F_c.
    """
    return contact * driving_force >= -coulomb_friction
