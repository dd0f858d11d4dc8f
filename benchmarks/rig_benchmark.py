"""Benchmark: the virtual rig against an equivalent python-control nonlinear model.

    python benchmarks/rig_benchmark.py [--duration 60]

Both run the same open-loop experiment (the kit's input steps, scaled to the duration) on the same rig
physics: flywheels, damped spring, viscous and Coulomb friction, motor inductance, measurement low-pass.
The python-control model is a ``control.nlsys`` solved by ``control.input_output_response`` (Coulomb
friction smoothed by tanh, no stiction, no quantisation: what one would write with the library); the
virtual rig additionally has stiction and the encoder. Both are timed in this run and the script prints

* rig time / wall time of VirtualLab.simulate   (goal >= 1000)
* speed-up of VirtualLab over python-control    (goal >= 30)
"""

from __future__ import annotations

import argparse
import time

import control
import numpy as np

from flexlab import LabParams, VirtualLab, input_steps


def python_control_rig(lab):
    """The rig's continuous dynamics as a python-control nonlinear I/O system (inputs u, z; output y)."""

    def update(t, x, w, params):
        i1, w1, w2, phi, ym = x
        u, z = w
        spring = lab.f * phi + lab.d * (w1 - w2)
        friction1 = lab.Mc * np.tanh(w1 / 0.01)
        friction2 = lab.Mc * np.tanh(w2 / 0.01)
        return [
            (u - lab.R * i1 - lab.Ku * w1) / lab.L,
            (lab.Kt * i1 - spring - lab.Kv1 * w1 - friction1) / lab.J1,
            (spring - lab.Kv2 * w2 - lab.Kt * z - friction2) / lab.J2,
            w1 - w2,
            (w1 - ym) / lab.T1,
        ]

    return control.nlsys(update, lambda t, x, w, params: x[4], inputs=["u", "z"], outputs=["y"],
                         states=["i1", "w1", "w2", "phi", "w_m1"], name="rig_nlsys")


def best_of(function, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return min(times), result


def main(duration=60.0, repeats=3):
    """Run both models on the same experiment; return the measured figures."""
    lab = LabParams()
    hold = duration / 8
    u, z = input_steps(Ts=lab.Ts, hold=hold)
    t = np.arange(u.size) * lab.Ts
    rig = VirtualLab(lab)

    def run_rig():
        rig.reset()
        return rig.simulate(u, z)

    rig_wall, y_rig = best_of(run_rig, repeats)
    nlsys = python_control_rig(lab)
    pc_wall, response = best_of(lambda: control.input_output_response(nlsys, t, [u, z]), 1)
    y_pc = np.asarray(response.outputs).reshape(-1)
    figures = {
        "rig_seconds": u.size * lab.Ts,
        "virtual_lab_wall": rig_wall,
        "python_control_wall": pc_wall,
        "realtime_ratio": u.size * lab.Ts / rig_wall,
        "speedup": pc_wall / rig_wall,
        # the two models agree in the large (friction modelled differently, so not exactly)
        "max_difference": float(np.abs(y_rig - y_pc).max()),
        "max_speed": float(np.abs(y_pc).max()),
    }
    return figures


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="rig seconds of the experiment (default 60)")
    args = parser.parse_args()
    f = main(args.duration)
    print(f"experiment: {f['rig_seconds']:.0f} s of rig time (input steps)")
    print(f"VirtualLab.simulate:                 {f['virtual_lab_wall'] * 1e3:8.1f} ms wall")
    print(f"python-control input_output_response: {f['python_control_wall'] * 1e3:8.1f} ms wall")
    print(f"rig time / wall time: {f['realtime_ratio']:8.0f}   (goal >= 1000)")
    print(f"speed-up over python-control: {f['speedup']:6.1f}   (goal >= 30)")
    print(f"largest difference between the two models: {f['max_difference']:.1f} rad/s of {f['max_speed']:.0f}")
