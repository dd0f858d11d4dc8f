"""The tolerance policy: every tolerance and bound the judges apply, in one place.

Each kind of answer has its module (:mod:`.kinds` lists them); its judge takes
the JSON form of an answer and the context it is judged in (the notebook's
constants and design specification) and returns a :class:`.verdict.Verdict`: right or wrong, the share of the points, a
message that says what is right or wrong with a hint (never the expected
value), and a short criterion for the class report. The policy:

* **Numbers and roots** are accepted at engineering precision: every part (real
  and imaginary) of a root, and every number, within one unit of its third
  significant figure (``-0.0249 ± 4.99j`` is the zero pair ``-0.02488 ±
  4.98748j``). Roots are compared as unordered sets, vectors in any
  orientation.
* **Transfer functions** in any LTI form (``tf``, ``ss``, ``zpk``) are compared
  by their frequency response from 0.05 to 500 rad/s: within 0.5 % in magnitude
  and 0.5° in phase. The response is taken along a ray 3° (0.05 rad) off the
  imaginary axis, which reads every pole and zero as if its damping ratio were
  0.05 larger: the exact depth of the sharp notch and peak depends on the fifth
  digit of a coefficient, which printed coefficients (4 significant figures)
  cannot carry, while a dropped damping term, a missing filter pole or a wrong
  inertia are still far outside the tolerance.
* **Refused**, with a hint that names the mistake where it is recognisable:
  NaN or inf anywhere, strings or booleans where numbers are asked, a
  discrete-time model where the continuous one is asked, a wrong sign, Hz for
  rad/s, the inputs swapped, the measurement filter left out, another inertia
  than the notebook's, too few digits.
* **A PI design** must meet every criterion of :func:`flexlab.check_design`
  and, for full points, put its first crossover within 80 % of the fastest one
  the specification allows (:func:`flexlab.pi.fastest_design`); a slower design
  that meets the specification earns half.
* **Recordings and measurements** are judged by their content: the profile is
  recognised from the recorded inputs, and the plant the recording claims is
  verified by replaying its inputs on that plant (the simulator and the virtual
  rig are deterministic), so relabelled or edited data fail and genuine runs
  pass however they were made.
* **Verification is bounded.** Every replay and re-measurement runs with the
  pack's settings, or with the student's settings checked against
  :data:`REPLAY_BOUNDS` first, and within the submission's time budget
  (:attr:`.verdict.Context.budget`, ``flexlab grade --verify-budget``); an answer that
  cannot be verified within it earns nothing, and its message says so.

The prose that states these figures (the README, notebook 01, the hints) is held to the constants by
``tests/course/verdicts/policy_test.py``.
"""

from __future__ import annotations

import math

from ...pi import FAST_DESIGN_SHARE, FIGURE_PRECISION  # the design criteria's own precision: re-exported here

__all__ = ["MAGNITUDE_TOLERANCE", "PHASE_TOLERANCE", "EXTRA_DAMPING", "BAND", "VERIFY_BUDGET", "REPLAY_BOUNDS",
           "MAX_STATES", "PARAMETER_SETS", "ROUND_OFF_ROOT", "REAL_RIG_TOLERANCE", "FIT_FACTOR", "SCATTER_FACTOR", "FIT_SAMPLES",
           "RECORDING_SAMPLES", "FAST_DESIGN_SHARE", "FIGURE_PRECISION", "figures_close", "same_figures"]


#: Relative magnitude error accepted for a transfer function.
MAGNITUDE_TOLERANCE = 0.005

#: Phase error accepted for a transfer function, degrees.
PHASE_TOLERANCE = 0.5

#: Angle of the comparison ray off the imaginary axis, rad (≈ extra damping ratio of every pole and zero).
EXTRA_DAMPING = 0.05

#: Band over which transfer functions are compared, rad/s.
BAND = (0.05, 500.0)

#: Seconds of the grader's CPU time spent verifying one submission's answers by replay, by default.
VERIFY_BUDGET = 60.0

#: The measurement settings the grader re-measures a frequency response with; a claim beyond them is
#: not re-measured (the default sweep: 30 s of settling at most, 3 s windows, about a quarter of an hour).
REPLAY_BOUNDS = {"frequencies": 200, "settle_time": 120.0, "max_settle": 120.0, "min_duration": 60.0,
                 "min_periods": 100, "steady_windows": 20, "rig_time": 7200.0}

#: The largest state-space answer encoded (and judged): a model of this lab has 4 or 5 states.
MAX_STATES = 50

#: The constants at which a task-1 derivation is evaluated: the nominal ones and three sets that each
#: change a few of them, so that a wrong formula cannot hide behind the nominal numbers.
PARAMETER_SETS = (
    {},
    {"J": 804e-6, "T1": 0.01},
    {"R": 3.0, "Kt": 0.05, "Ku": 0.03},
    {"Kv": 5e-5, "f": 0.02},
)

#: A root this many times larger than the largest of the model's (or than 1 rad/s) is round-off of a conversion:
#: the fastest time constant of the rig is the measurement filter's, tens of ms.
ROUND_OFF_ROOT = 1e3

#: How far a real rig's recording may lie from the model's prediction for its inputs (RMS of the speed
#: difference / RMS of the predicted speed) to count as plausible; the virtual rig, which the model does not
#: know exactly either, lies within 3 % (input steps) to 17 % (load steps at standstill).
REAL_RIG_TOLERANCE = 0.3

#: Task 12: fitted constants are right when they predict every measurement within this factor of the RMS error
#: of the pack's own fit of the same data (half the points when they still beat the nominal model threefold).
#: Held against the scatter it must allow (tests/course/verdicts/fits_test.py): students who measure and fit as
#: the notebook does, each on measurements of their own, all earn full points, their errors within 1.1 times the
#: reference's (which fits the same data). On the sweep the margin is the pack's own scatter (SCATTER_FACTOR).
FIT_FACTOR = 1.5

#: Task 12, on the fresh sweep, whose noise is so small that the pack's fit predicts it to the noise: fitted
#: constants are right as well when their error lies within this many times the scatter of the pack's own
#: prediction (:func:`flexlab.identification.prediction_spread`, from its calibrated covariance) beyond the
#: pack's error. A valid estimator that uses the data less efficiently (the points unweighted, or weighted by
#: their spread or by 1/|G|) predicts up to four times that scatter away over ten rig variants; constants 5 % off
#: on a viscous friction lie 14 to 38 times away, 1 % off on an inertia or the spring 160 to 440 times.
SCATTER_FACTOR = 10.0

#: The most recorded samples the grader fits (every step of a fit simulates them all): three times the default
#: profiles' 104 000.
FIT_SAMPLES = 300_000

#: The most samples a recording may hold to be replayed (checked before it is decompressed): about 17 minutes of
#: rig time, the longest of the kit's profiles (:func:`longest_profile`) at fifteen times its default hold; a
#: few tens of MB for the grader, whatever the columns claim.
RECORDING_SAMPLES = 1_000_000


def _unit(x):
    """One unit in the third significant figure of ``x``."""
    return 10.0 ** (math.floor(math.log10(abs(x))) - 2)


def figures_close(got, want, scale):
    """A real or imaginary part at three significant figures; a part that is zero is held to the root's size."""
    tolerance = _unit(want) if abs(want) > 1e-6 * scale else _unit(scale)
    return abs(got - want) <= tolerance * (1 + 1e-9)


def same_figures(got, want):
    """Whether two numbers are one at the pack's precision: three significant figures.

    Examples
    --------
    >>> same_figures(0.2563, 0.256323), same_figures(2.115, 2.11504), same_figures(0.257, 0.2553)
    (True, True, False)
    """
    if isinstance(got, bool) or isinstance(want, bool) or not all(isinstance(v, (int, float)) for v in (got, want)):
        return False
    if not (math.isfinite(got) and math.isfinite(want)):
        return False
    return got == want or (want != 0 and figures_close(got, want, abs(want)))
