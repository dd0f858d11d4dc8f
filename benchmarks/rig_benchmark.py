"""Benchmark: the virtual rig against python-control, and closed loops on the fast path against stepping.

    python benchmarks/rig_benchmark.py [--duration 60] [--repeats 3]

Open loop: the kit's input steps (scaled to the duration) on the rig's physics, run by VirtualLab.simulate
and by a python-control ``nlsys`` (flywheels, damped spring, viscous friction, Coulomb friction smoothed by
tanh, motor inductance, the speed low-pass) solved by ``input_output_response``. The motor's L/R = 0.49 ms
makes the system stiff: the headline baseline uses a stiff solver (Radau), the default explicit RK45 is
reported beside it. (LSODA with default options is a trap: it steps over the 1 ms inputs and returns zeros
with success=True.) Both sides run the same number of times, interleaved, and their answers are compared in
the same run (they model friction differently near zero speed, so they agree to about 1 % of the speed).

The same, with motor 1 cogging (a torque locked to flywheel 1's angle): its cost against the rig without, and
the nlsys with the angle as a state and the torque continuous in it.

Closed loop: the reference and load-step profiles (60 s) with the digital PI on VirtualLab and on
LinearPlant, through ``run_closed_loop`` (the plants' fast path) and with ``fast=False`` (``step`` and the
controller's ``step`` once per sample, as a real rig is run); the samples must be equal bit for bit.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _common  # first: it pins the BLAS threads before numpy is imported

import control
import numpy as np

from flexlab import (LabParams, LinearPlant, VirtualLab, closed_loop_disturbance, design_pi, input_steps,
                     reference_steps, run_closed_loop, transfer_functions)


def python_control_rig(lab, cogging_phase=0.0):
    """The rig's continuous dynamics as a python-control nonlinear I/O system (inputs u, z; output y); where the
    constants give motor 1 a cogging torque, with flywheel 1's angle as a sixth state and the torque continuous
    in it (the rig holds it over each sample)."""
    cogs = bool(lab.cogging_torque)

    def update(t, x, w, params):
        i1, w1, w2, phi, ym = x[:5]
        u, z = w
        spring = lab.f * phi + lab.d * (w1 - w2)
        friction1 = lab.Mc * np.tanh(w1 / 0.01)
        friction2 = lab.Mc * np.tanh(w2 / 0.01)
        cogging = lab.cogging_torque * np.sin(lab.cogging_periods * x[5] + cogging_phase) if cogs else 0.0
        return [
            (u - lab.R * i1 - lab.Ku * w1) / lab.L,
            (lab.Kt * i1 - spring - lab.Kv1 * w1 - friction1 + cogging) / lab.J1,
            (spring - lab.Kv2 * w2 - lab.Kt * z - friction2) / lab.J2,
            w1 - w2,
            (w1 - ym) / lab.T1,
        ] + ([w1] if cogs else [])

    return control.nlsys(update, lambda t, x, w, params: x[4], inputs=["u", "z"], outputs=["y"],
                         states=["i1", "w1", "w2", "phi", "w_m1"] + (["theta1"] if cogs else []), name="rig_nlsys")


def main(duration=60.0, repeats=3):
    """Run both sides of every comparison ``repeats`` times, interleaved; return the figures."""
    lab = LabParams()
    u, z = input_steps(Ts=lab.Ts, hold=duration / 8)
    t = np.arange(u.size) * lab.Ts
    rig = VirtualLab(lab)
    nlsys = python_control_rig(lab)

    def flexlab_rig():
        rig.reset()
        return rig.simulate(u, z)

    def solver(method, system=nlsys):
        options = {"method": method, "rtol": 1e-6, "atol": 1e-6}
        return lambda: np.asarray(control.input_output_response(system, t, [u, z], solve_ivp_kwargs=options)
                                  .outputs).reshape(-1)

    cogging = replace(lab, cogging_torque=3e-4)  # a fifth of the stiction, 12 detents
    cogging_nlsys = python_control_rig(cogging, VirtualLab(cogging).cogging_phase)

    def cogging_rig():  # made anew: each measurement rests at an angle of its own, python-control's at the first
        return VirtualLab(cogging).simulate(u, z)

    times = _common.interleaved({"flexlab": flexlab_rig, "radau": solver("Radau"), "rk45": solver("RK45"),
                                 "flexlab_cogging": cogging_rig, "radau_cogging": solver("Radau", cogging_nlsys)},
                                repeats)
    y = times["results"]
    speed = float(np.abs(y["radau"]).max())
    flexlab_min, flexlab_median = _common.spread(times["flexlab"])
    cogging_seconds = _common.spread(times["flexlab_cogging"])
    figures = {
        "rig_seconds": u.size * lab.Ts,
        "flexlab_seconds": (flexlab_min, flexlab_median),
        "radau_seconds": _common.spread(times["radau"]),
        "rk45_seconds": _common.spread(times["rk45"]),
        "open_loop_realtime": u.size * lab.Ts / flexlab_median,
        "speedup_over_stiff_solver": _common.spread(times["radau"])[1] / flexlab_median,
        "speedup_over_rk45": _common.spread(times["rk45"])[1] / flexlab_median,
        # the same physics: the baseline's answer against flexlab's (friction near zero speed differs)
        "difference_to_flexlab": float(np.abs(y["radau"] - y["flexlab"]).max()) / speed,
        "difference_radau_rk45": float(np.abs(y["radau"] - y["rk45"]).max()) / speed,
        # motor 1's cogging: what it costs the engine (its fixed point over the angles), and the same physics (to the
        # friction's model, as without: the cogging moves the speed by less than that on these steps)
        "cogging_seconds": cogging_seconds,
        "cogging_cost": cogging_seconds[1] / flexlab_median,
        "cogging_speedup_over_stiff_solver": _common.spread(times["radau_cogging"])[1] / cogging_seconds[1],
        "cogging_difference_to_flexlab": float(np.abs(y["radau_cogging"] - y["flexlab_cogging"]).max()) / speed,
    }

    # closed loop: a reference profile and a load-step profile, cut or repeated to the duration
    design = design_pi(transfer_functions()[0], 3.0, 60.0)
    r1, z1 = reference_steps()
    r2, z2 = closed_loop_disturbance()
    n = int(round(duration / lab.Ts)) + 1
    r = np.resize(np.concatenate([r1, r2]), n)
    zz = np.resize(np.concatenate([z1, z2]), n)
    closed = _common.interleaved({
        "rig_fast": lambda: run_closed_loop(VirtualLab(lab), design.discrete(), r, zz),
        "rig_stepped": lambda: run_closed_loop(VirtualLab(lab), design.discrete(), r, zz, fast=False),
        "simulator_fast": lambda: run_closed_loop(LinearPlant(), design.discrete(), r, zz),
        "simulator_stepped": lambda: run_closed_loop(LinearPlant(), design.discrete(), r, zz, fast=False),
    }, repeats)
    runs = closed["results"]
    seconds = (n - 1) * lab.Ts
    figures.update({
        "closed_loop_seconds": seconds,
        "closed_loop_rig_realtime": seconds / _common.spread(closed["rig_fast"])[1],
        "closed_loop_rig_speedup": _common.spread(closed["rig_stepped"])[1] / _common.spread(closed["rig_fast"])[1],
        "closed_loop_simulator_realtime": seconds / _common.spread(closed["simulator_fast"])[1],
        "closed_loop_simulator_speedup": (_common.spread(closed["simulator_stepped"])[1]
                                          / _common.spread(closed["simulator_fast"])[1]),
        "closed_loop_samples_differing": int(np.sum(runs["rig_fast"].y != runs["rig_stepped"].y)
                                             + np.sum(runs["rig_fast"].u != runs["rig_stepped"].u)
                                             + np.sum(runs["simulator_fast"].y != runs["simulator_stepped"].y)),
        "closed_loop_rig_times": {k: _common.spread(closed[k]) for k in ("rig_fast", "rig_stepped")},
        "closed_loop_simulator_times": {k: _common.spread(closed[k]) for k in ("simulator_fast", "simulator_stepped")},
    })
    return figures


def lines(f):
    def ms(pair):
        return f"min {pair[0] * 1e3:8.1f} ms, median {pair[1] * 1e3:8.1f} ms"

    rig_times, sim_times = f["closed_loop_rig_times"], f["closed_loop_simulator_times"]
    return [
        f"open loop, {f['rig_seconds']:.0f} s of input steps:",
        f"  VirtualLab.simulate                          {ms(f['flexlab_seconds'])}",
        f"  python-control nlsys, Radau (stiff)          {ms(f['radau_seconds'])}",
        f"  python-control nlsys, RK45 (default)         {ms(f['rk45_seconds'])}",
        f"  faster than Radau {f['speedup_over_stiff_solver']:.0f}x, than RK45 {f['speedup_over_rk45']:.0f}x; "
        f"answers agree to {100 * f['difference_to_flexlab']:.2f} % of the speed (Radau vs RK45: "
        f"{100 * f['difference_radau_rk45']:.3f} %)",
        f"  with motor 1 cogging (a fifth of the stiction): {ms(f['cogging_seconds'])}, {f['cogging_cost']:.1f}x "
        f"the time without, {f['cogging_speedup_over_stiff_solver']:.0f}x faster than Radau, agreeing to "
        f"{100 * f['cogging_difference_to_flexlab']:.2f} % of the speed",
        f"closed loop, {f['closed_loop_seconds']:.0f} s with the digital PI:",
        f"  VirtualLab, fast path / stepped              {ms(rig_times['rig_fast'])} / {ms(rig_times['rig_stepped'])}",
        f"  LinearPlant, fast path / stepped             {ms(sim_times['simulator_fast'])} / "
        f"{ms(sim_times['simulator_stepped'])}",
        f"  samples differing between the paths: {f['closed_loop_samples_differing']}",
    ]


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="rig seconds of each experiment (default 60)")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    figures = main(args.duration, args.repeats)
    sys.exit(1 if _common.report("rig", figures, lines(figures)) else 0)
