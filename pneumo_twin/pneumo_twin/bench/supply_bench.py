"""Speed of the supply-network kernel against real time and a vectorised NumPy baseline.

Offers: ``run(format="table" | "json")``, ``section_42_network``, ``NumpyNetwork``.

The network is the paper's Section 4.2 piping at its grid (10 mm, 2e-5 s): relieving regulator
-> 8 m x 25 mm pipe -> 9.6 L vessel -> 2.40 m x 8 mm pipe -> directional-valve node -> two
0.6 m x 6 mm pipes (valve to chambers alpha and beta), about 1160 cells. The chamber draws are
prescribed (a 2 Hz square wave of 12 g/s alternating between the two lines), since the
actuation units are coupled later; the directional valve is an unrestricted junction node. The
kernel figure is the wall-clock time of ``PipeNetwork.advance`` (numba, one core); the baseline
is the same scheme (the same face fluxes, volumes and regulator) written with NumPy array
operations over the cells of each pipe, the boundaries calling the same compiled face routine
(which favours the baseline). Both run in the same process, interleaved, so the ratio holds on
a shared, noisy machine; the warm-up (numba compilation, or loading its cache) is timed apart.

Run as ``python -m pneumo_twin.bench.supply_bench [--json]``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

__all__ = ["run", "section_42_network", "NumpyNetwork"]


def section_42_network(grid_spacing=0.01, time_step=2e-5):
    """The Section 4.2 piping with two prescribed chamber draws, as a ``PipeNetwork``.

    Returns
    -------
    PipeNetwork
        Built; flow columns 0 and 1 are the draws of chambers alpha and beta [kg/s].
    """
    from pneumo_twin.physics.pipe_line import PipeNetwork

    net = PipeNetwork(time_step)
    options = dict(grid_spacing=grid_spacing, heat_exchange="convective",
                   heat_transfer_coefficient=20.0, wall_temperature=293.15,
                   initial_pressure=7.1e5, initial_temperature=293.15)
    net.add_reservoir("distribution", 8.0e5, 293.15)
    net.add_reservoir("ambient", 101325.0, 293.15)
    net.add_pipe("inlet_pipe", 8.0, 0.025, **options)
    net.add_volume("vessel", 9.6e-3, heat_exchange="isothermal", initial_pressure=7.1e5,
                   initial_temperature=293.15)
    net.add_pipe("supply_pipe", 2.40, 0.008, **options)
    net.add_pipe("pipe_alpha", 0.6, 0.006, **options)
    net.add_pipe("pipe_beta", 0.6, 0.006, **options)
    net.connect_regulator("inlet_pipe", "left", supply="distribution", relief="ambient",
                          set_pressure=7.1e5, sonic_conductance=2.0e-7,
                          critical_pressure_ratio=0.3, relief_sonic_conductance=1e-9,
                          proportional_band=2.0e4, time_constant=5e-3)
    net.connect_volume("inlet_pipe", "right", "vessel")
    net.connect_volume("supply_pipe", "left", "vessel")
    net.join(("supply_pipe", "right"), ("pipe_alpha", "left"), ("pipe_beta", "left"),
             name="directional_valve")
    net.connect_flow("pipe_alpha", "right")
    net.connect_flow("pipe_beta", "right")
    net.add_probe("end", "pipe_alpha", "right")
    net.build()
    return net


def _draws(steps, time_step, start_step=0):
    """Square-wave chamber draws: 12 g/s into alpha then beta, 0.25 s each [kg/s]."""
    t = (start_step + np.arange(steps)) * time_step
    alpha = np.where((t % 0.5) < 0.25, 0.012, 0.0)
    return np.ascontiguousarray(np.stack([alpha, 0.012 - alpha], axis=1))


class NumpyNetwork:
    """The MacCormack network step of ``PipeNetwork`` written with NumPy array operations.

    Built from a ``PipeNetwork`` (copies of its packed state); each step loops over the pipes
    in Python and updates every pipe's cells with vectorised NumPy expressions; the pipe ends
    call the same compiled face routine as the kernel, the volumes and the regulator are
    updated in Python.
    """

    def __init__(self, network):
        from types import SimpleNamespace

        from pneumo_twin.physics.lag import first_order_lag
        from pneumo_twin.physics.pipe_line import _boundary, _layout, _maccormack
        from pneumo_twin.physics.regulator import _opening_target

        network.build()
        self.pl = SimpleNamespace(**vars(_layout), _end_flux=_boundary._end_flux,
                                  _update_volume=_maccormack._update_volume,
                                  _opening_target=_opening_target,
                                  first_order_lag=first_order_lag)
        self.dt = network.time_step
        self.pf, self.pi = network._pf.copy(), network._pi.copy()
        self.cells, self.ef, self.ei = network._cells.copy(), network._ef.copy(), network._ei.copy()
        self.vf, self.vi, self.rf = network._vf.copy(), network._vi.copy(), network._rf.copy()
        self.slices = [slice(int(f), int(f + n)) for f, n in self.pi[:, :2]]

    def _fluxes(self, p, src):
        pl, pf, c = self.pl, self.pf[p], self.cells
        sl = self.slices[p]
        rho, mom, ener = c[src, sl], c[src + 1, sl], c[src + 2, sl]
        u = mom / rho
        pr = pl._G1 * (ener - 0.5 * mom * u)
        c[pl._C_F2, sl] = mom * u + pr
        c[pl._C_F3, sl] = u * (ener + pr)
        if src == pl._C_RHO:          # the level-n pressure, for the smoothing
            c[pl._C_P, sl] = pr
        g = np.abs(mom)
        root = np.sqrt(g)
        turbulent = pf[pl._PF_FRIC_TURB] * u * root * np.sqrt(root)
        transition = (pf[pl._PF_TR_C0] + pf[pl._PF_TR_C1] * g) * u * g
        laminar = pf[pl._PF_FRIC_LAM] * u
        sink = np.where(g < pf[pl._PF_G_LAM], laminar,
                        np.where(g < pf[pl._PF_G_TURB], transition, turbulent))
        c[pl._C_S2, sl] = -sink if self.pi[p, pl._PI_FRICTION] else 0.0
        c[pl._C_S3, sl] = pf[pl._PF_HEAT] * (pf[pl._PF_TWALL] - pr / (rho * pl._R))
        room = pf[pl._PF_WAVE_LIMIT] - np.abs(u)
        if np.any((room <= 0.0) | (pl._GAMMA * pr / rho > room * room)):
            raise ArithmeticError("CFL condition broken")

    def _stage(self, p, corrector):
        pl, c, ef, dt = self.pl, self.cells, self.ef, self.dt
        lam = self.pf[p, pl._PF_LAMBDA]
        sl = self.slices[p]
        base, other = (pl._C_RHO_S, pl._C_RHO) if corrector else (pl._C_RHO, pl._C_RHO_S)
        left, right = ef[2 * p], ef[2 * p + 1]
        fluxes = []
        for k, col in enumerate((pl._EF_F1, pl._EF_F2, pl._EF_F3)):
            inner = c[(base + 1) if k == 0 else (pl._C_F2, pl._C_F3)[k - 1], sl]
            if corrector:      # face i carries F(U*_{i-1}); ends from the boundary
                faces = np.concatenate(([left[col]], inner[:-1], [right[col]]))
            else:              # face i carries F(U_i)
                faces = np.concatenate(([left[col]], inner[1:], [right[col]]))
            fluxes.append(faces)
        sources = (0.0, c[pl._C_S2, sl], c[pl._C_S3, sl])
        for k in range(3):
            update = -lam * (fluxes[k][1:] - fluxes[k][:-1]) + dt * sources[k]
            if corrector:
                c[other + k, sl] = 0.5 * (c[other + k, sl] + c[base + k, sl] + update)
            else:
                c[other + k, sl] = c[base + k, sl] + update

    def _smooth(self, p):
        pl, c = self.pl, self.cells
        sl = self.slices[p]
        kappa = self.pf[p, pl._PF_KAPPA]
        if kappa > 0.0:
            pres = c[pl._C_P, sl]
            second = np.abs(pres[2:] - 2.0 * pres[1:-1] + pres[:-2])
            sensor = np.concatenate(([second[0]], second, [second[-1]]))
            eps = np.minimum(kappa / (4.0 * pres.mean()) * np.maximum(sensor[:-1], sensor[1:]),
                             0.25)
            for k in range(3):
                row = c[pl._C_RHO + k, sl]
                d = np.concatenate(([0.0], eps * np.diff(row), [0.0]))
                row += d[1:] - d[:-1]
        if self.pi[p, pl._PI_HEAT] == 2:
            rho, mom = c[pl._C_RHO, sl], c[pl._C_MOM, sl]
            c[pl._C_ENER, sl] = rho * pl._CV * self.pf[p, pl._PF_TWALL] + 0.5 * mom * mom / rho

    def _volumes(self, predicted):
        pl, vf, dt = self.pl, self.vf, self.dt
        for v in range(vf.shape[0]):
            if self.vi[v] == pl._VOL_RESERVOIR:
                if not predicted:
                    vf[v, pl._VF_MASS_IN] += 0.5 * dt * (vf[v, pl._VF_QM] + vf[v, pl._VF_QM_S])
                continue
            if predicted:
                pl._update_volume(v, vf, self.vi, vf[v, pl._VF_MASS] + dt * vf[v, pl._VF_QM],
                                  vf[v, pl._VF_ENERGY] + dt * vf[v, pl._VF_QE],
                                  pl._VF_MASS_S, pl._VF_ENERGY_S, pl._VF_P_S, pl._VF_T_S)
            else:
                inflow = 0.5 * dt * (vf[v, pl._VF_QM] + vf[v, pl._VF_QM_S])
                vf[v, pl._VF_MASS_IN] += inflow
                pl._update_volume(v, vf, self.vi, vf[v, pl._VF_MASS] + inflow,
                                  vf[v, pl._VF_ENERGY]
                                  + 0.5 * dt * (vf[v, pl._VF_QE] + vf[v, pl._VF_QE_S]),
                                  pl._VF_MASS, pl._VF_ENERGY, pl._VF_P, pl._VF_T)

    def step(self, flows):
        """One network step with the prescribed flows ``flows`` [kg/s]."""
        pl, ef, ei, rf = self.pl, self.ef, self.ei, self.rf
        n_pipes = self.pf.shape[0]
        for e in range(ef.shape[0]):
            r = ei[e, pl._EI_REG]
            if r >= 0:
                y = rf[r, pl._RF_Y]
                ef[e, pl._EF_C_A] = rf[r, pl._RF_C_SUPPLY] * max(y, 0.0)
                ef[e, pl._EF_C_B] = rf[r, pl._RF_C_RELIEF] * max(-y, 0.0)
        self.vf[:, [pl._VF_QM, pl._VF_QE, pl._VF_QM_S, pl._VF_QE_S]] = 0.0
        for p in range(n_pipes):
            self._fluxes(p, pl._C_RHO)
        for e in range(ef.shape[0]):
            pl._end_flux(e, 0, self.pf, self.pi, self.cells, ef, ei, self.vf, self.vi, flows)
        for p in range(n_pipes):
            self._stage(p, corrector=False)
        self._volumes(predicted=True)
        for e in range(ef.shape[0]):
            pl._end_flux(e, 1, self.pf, self.pi, self.cells, ef, ei, self.vf, self.vi, flows)
        for p in range(n_pipes):
            self._fluxes(p, pl._C_RHO_S)
        for p in range(n_pipes):
            self._stage(p, corrector=True)
            self._smooth(p)
        self._volumes(predicted=False)
        half_dt = 0.5 * self.dt
        for e in range(ef.shape[0]):
            ef[e, pl._EF_MASS_OUT] += half_dt * (ef[e, pl._EF_Q] + ef[e, pl._EF_Q_S])
            ef[e, pl._EF_MASS_A] += half_dt * (ef[e, pl._EF_QA] + ef[e, pl._EF_QA_S])
            ef[e, pl._EF_MASS_B] += half_dt * (ef[e, pl._EF_QB] + ef[e, pl._EF_QB_S])
            r = ei[e, pl._EI_REG]
            if r >= 0:
                target = pl._opening_target(ef[e, pl._EF_P], rf[r, pl._RF_SET],
                                            rf[r, pl._RF_BAND])
                rf[r, pl._RF_Y] = pl.first_order_lag(rf[r, pl._RF_Y], target, self.dt,
                                                     rf[r, pl._RF_TAU])

    def advance(self, flows):
        """One step per row of ``flows`` (shape ``(n_steps, flow_count)``)."""
        for row in flows:
            self.step(row)


def _time(fn):
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def run(format="table", simulated_seconds=0.5, baseline_steps=400, repeats=5, file=None):
    """Measure and print the kernel speed, the NumPy baseline speed and their ratio.

    Parameters
    ----------
    format : {"table", "json"}
        A readable table, or one JSON object with ``cells``, ``dt_s``, ``cell_updates_per_s``,
        ``real_time_factor``, ``baseline_real_time_factor``, ``speedup_vs_baseline``,
        ``warmup_s`` and details.
    simulated_seconds : float
        Simulated time of each kernel timing run [s].
    baseline_steps : int
        Time steps of each baseline timing run.
    repeats : int
        Timing runs of each (interleaved); the fastest counts.
    file : file-like, optional
        Where to print (stdout).

    Returns
    -------
    dict
        The figures printed.
    """
    if format not in ("table", "json"):
        from pneumo_twin.errors import DomainError
        raise DomainError("format", format, "'table' or 'json'")
    out = file if file is not None else sys.stdout
    start = time.perf_counter()
    net = section_42_network()
    net.advance(1, _draws(1, net.time_step))
    warmup = time.perf_counter() - start
    dt = net.time_step
    steps = int(round(simulated_seconds / dt))
    baseline = NumpyNetwork(section_42_network())
    baseline.step(_draws(1, dt)[0])           # first call of each compiled boundary routine
    # agreement of the two implementations over the same steps from the same state
    twin = section_42_network()
    check_draws = _draws(200, dt)
    check = NumpyNetwork(twin)
    twin.advance(200, check_draws)
    check.advance(check_draws)
    deviation = float(np.max(np.abs(check.cells[:3] - twin._cells[:3])
                             / np.abs(twin._cells[:3]).max(axis=1, keepdims=True)))
    kernel_s, baseline_s = math.inf, math.inf
    done = 1
    for _ in range(repeats):
        draws = _draws(steps, dt, done)
        kernel_s = min(kernel_s, _time(lambda d=draws: net.advance(steps, d)))
        done += steps
        base_draws = _draws(baseline_steps, dt)
        baseline_s = min(baseline_s, _time(lambda d=base_draws: baseline.advance(d)))
    cells = net.cell_count
    rtf = steps * dt / kernel_s
    base_rtf = baseline_steps * dt / baseline_s
    result = {
        "network": "Section 4.2: regulator, 8 m x 25 mm, 9.6 L vessel, 2.40 m x 8 mm, "
                   "valve node, 2 x 0.6 m x 6 mm",
        "cells": cells,
        "dt_s": dt,
        "grid_spacing_m": 0.01,
        "simulated_s": steps * dt,
        "cell_updates_per_s": cells * steps / kernel_s,
        "step_us": kernel_s / steps * 1e6,
        "real_time_factor": rtf,
        "baseline_real_time_factor": base_rtf,
        "baseline_cell_updates_per_s": cells * baseline_steps / baseline_s,
        "speedup_vs_baseline": rtf / base_rtf,
        "baseline_max_relative_deviation": deviation,
        "warmup_s": warmup,
        "repeats": repeats,
    }
    if format == "json":
        print(json.dumps(result, indent=2), file=out)
    else:
        print(f"supply network (pneumo_twin.physics.pipe_line), {result['network']}", file=out)
        print(f"  cells                      {cells:d} at 10 mm, dt = {dt:g} s", file=out)
        print(f"  kernel (numba, 1 core)     {result['cell_updates_per_s'] / 1e6:8.1f} M cell "
              f"updates/s, {result['step_us']:.1f} us/step, real-time factor {rtf:.2f}",
              file=out)
        print(f"  NumPy baseline             {result['baseline_cell_updates_per_s'] / 1e6:8.2f} "
              f"M cell updates/s, real-time factor {base_rtf:.3f}", file=out)
        print(f"  speed-up vs baseline       {result['speedup_vs_baseline']:8.1f} x", file=out)
        print(f"  baseline agreement         {deviation:.1e} (max relative state difference "
              f"after 200 steps)", file=out)
        print(f"  warm-up (compile or cache) {warmup:8.2f} s", file=out)
    return result


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--seconds", type=float, default=0.5, help="simulated s per run")
    args = parser.parse_args(argv)
    run("json" if args.json else "table", simulated_seconds=args.seconds)
    return 0


if __name__ == "__main__":
    sys.exit(main())
