"""Tests of flexlab.course.verdicts.recordings: recordings verified by replay, within the budget."""

import json
import math

import numpy as np

from flexlab import (Recording, VirtualLab, record_profile, reference_steps, run_closed_loop)
from flexlab.course.verdicts.answers import encode_answers, evaluate
from answer_corpus import (RECORDINGS, forms_of)


def test_replays_beyond_the_budget_are_not_verified_and_earn_nothing():
    rig = VirtualLab()
    measured = record_profile("input_steps", rig)
    forms = json.loads(json.dumps(encode_answers({"measured": measured}, 9)))
    [in_time, _] = evaluate(9, forms)
    assert in_time.correct and in_time.score == 2
    [late, _] = evaluate(9, forms, budget=1e-9)
    assert not late.correct and late.score == 0
    assert "could not be verified in the time allowed (1e-09 s" in late.message and late.criterion == "not verified in time"


def test_a_real_rigs_recordings_count_only_when_allowed_and_plausible():
    rig_run = RECORDINGS["on_rig"]
    real = Recording(rig_run.t, rig_run.r, rig_run.u, rig_run.z, rig_run.y * 1.05, {**rig_run.metadata,
                                                                                     "plant": "real rig"})
    [refused, _] = evaluate(9, forms_of(9, {"measured": real}))
    assert refused.score == 0 and "--allow-real-rig" in refused.message
    [plausible, _] = evaluate(9, forms_of(9, {"measured": real}), allow_real_rig=True)
    assert plausible.score == 2 and plausible.unverified and "not verified by replay" in " ".join(plausible.notes)
    other = record_profile("disturbance_steps", VirtualLab())
    n = rig_run.t.size
    borrowed = Recording(rig_run.t, rig_run.r, rig_run.u, rig_run.z, np.resize(other.y, n), {"plant": "real rig"})
    noise = Recording(rig_run.t, rig_run.r, rig_run.u, rig_run.z,
                      np.random.default_rng(0).normal(0, 50, n), {"plant": "real rig"})
    for fake in (RECORDINGS["zeros_real"], borrowed, noise):
        [result, _] = evaluate(9, forms_of(9, {"measured": fake}), allow_real_rig=True)
        assert result.score == 0 and result.criterion == "implausible", result.message


class EulerPI:
    """A student's own digital PI, integrating by the forward-Euler rule (the previous error), clamp included."""

    def __init__(self, Kp, Ki, Ts=1e-3, u_max=18.0):
        self.Kp, self.Ki, self.Ts, self.u_max, self.anti_windup = Kp, Ki, Ts, u_max, True

    def reset(self):
        self.integral = self.previous = 0.0

    def step(self, r, y):
        e = r - y
        integral = self.integral + self.Ki * self.Ts * self.previous
        u = self.Kp * (e + integral)
        if abs(u) > self.u_max:
            integral = self.integral if e * u > 0 else integral
            u = math.copysign(self.u_max, u)
        self.integral, self.previous = integral, e
        return u


def test_a_forward_euler_pi_on_the_rig_is_named():
    r, z = reference_steps()
    run = run_closed_loop(VirtualLab(), EulerPI(RECORDINGS["design"].Kp, RECORDINGS["design"].Ki), r, z)
    saved = {"task07": {"Kp": RECORDINGS["design"].Kp, "Ki": RECORDINGS["design"].Ki}}
    [result, _, _, _] = evaluate(10, forms_of(10, {"rig_reference": run}), results=saved)
    assert result.score == 0 and result.criterion == "not Tustin" and "forward-Euler" in result.message, result.message


def test_a_compressed_bomb_is_refused_before_a_byte_of_it_is_decompressed():
    import base64
    import tracemalloc
    import zlib

    from flexlab.course.verdicts.answers import evaluate

    samples = 9_999_000  # 80 MB a column, in a 77 kB answer
    bomb = {"n": samples, "zlib": base64.b64encode(zlib.compress(bytes(8 * samples), 9)).decode("ascii")}
    form = {"type": "recording", "columns": {c: bomb for c in ("t", "r", "u", "z", "y")}, "metadata": {}}
    tracemalloc.start()
    try:
        results = {r.answer.name: r for r in evaluate(9, {"measured": form, "measured_load": form})}
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert results["measured"].score == 0 and f"a packed array of {samples} values" in results["measured"].message
    assert peak < 20e6, f"{peak / 1e6:.0f} MB taken to refuse it"


def test_a_later_measurement_on_one_rig_is_replayed_as_that_measurement():
    """A recording made after others on the same rig (its own ripple: measurement 2) is the rig's; the same
    speeds claimed as the rig's first measurement are not, and the message names what was replayed."""
    rig = VirtualLab(seed=5)
    for _ in range(2):
        record_profile("input_steps", rig, hold=1.0)
    third = record_profile("input_steps", rig, hold=4.0)
    assert third.metadata["measurement"] == 2
    [ok] = [r for r in evaluate(9, forms_of(9, {"measured": third})) if r.answer.name == "measured"]
    assert ok.correct, ok.message
    del third.metadata["measurement"]
    [moved] = [r for r in evaluate(9, forms_of(9, {"measured": third})) if r.answer.name == "measured"]
    assert not moved.correct and moved.criterion == "not genuine" and "seed 5, the speeds differ" in moved.message
