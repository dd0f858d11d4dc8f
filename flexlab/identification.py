"""Identification: fit the rig's constants to its measurements (the extension beyond the manual, task 12).

This module holds the first part, the fit to task 8's frequency response; the fit to task 9's step
recordings (Coulomb friction and stiction), joint fits, the bootstrap check of the intervals and the
notebook follow.

The measured response is modelled as the rig measures it, not as the continuous model: the drive
voltage is held over each sample (ZOH), the encoder angle of flywheel 1 is differenced over a sample,
and the speed passes the first-order section ``y[k] = α y[k-1] + (1 - α) speed[k]`` with
``α = exp(-Ts/T1)`` (:class:`flexlab.VirtualLab`'s chain without its quantisation). On the virtual
rig without friction and ripple this model and a sweep agree to 0.05 % and 0.05°.

Torques and inertias scale together (a response from u alone cannot tell the inertias in kg m² without a
torque in N m), so the motor's constants (R, L, Kt, Ku: its data sheet) are taken as given and the
mechanical ones are fitted: by default J1, J2, f, d, Kv1, Kv2 and T1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

__all__ = ["FREQUENCY_FIT", "measured_response", "Fit", "fit_frequency_response"]

#: The constants fitted to a frequency response by default.
FREQUENCY_FIT = ("J1", "J2", "f", "d", "Kv1", "Kv2", "T1")


def measured_response(lab, omega, Ts=None):
    """The rig's response from u to y at ``omega`` (rad/s) as its measurement chain sees it.

    Parameters
    ----------
    lab : LabParams
    omega : array_like
        Frequencies, rad/s (below the Nyquist frequency).
    Ts : float, optional
        Sample time, s; default ``lab.Ts``.

    Returns
    -------
    numpy.ndarray of complex
        ``y/u`` at each frequency, as :func:`flexlab.measure_frequency_response` measures it.

    Examples
    --------
    >>> from flexlab import LabParams
    >>> response = measured_response(LabParams(), [1.0])
    >>> round(float(abs(response[0])), 2)
    10.57
    """
    import control

    from .plant import VirtualLab

    Ts = lab.Ts if Ts is None else Ts
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    A4, B4, _ = VirtualLab(lab)._matrices((1, 1))  # i1, w1, w2, phi, with both flywheels free
    A = np.zeros((5, 5))
    A[:4, :4] = A4
    A[4, 1] = 1.0  # the angle of flywheel 1, which the encoder reads
    B = np.zeros((5, 1))
    B[:4, 0] = B4[:, 0]
    C = np.zeros((1, 5))
    C[0, 4] = 1.0
    sampled = control.sample_system(control.ss(A, B, C, 0), Ts, method="zoh")
    Ad, Bd, Cd = (np.asarray(m, dtype=float) for m in (sampled.A, sampled.B, sampled.C))
    z = np.exp(1j * omega * Ts)
    angle = (Cd @ np.linalg.solve(z[:, None, None] * np.eye(5) - Ad, np.broadcast_to(Bd, (z.size, 5, 1))))[:, 0, 0]
    alpha = math.exp(-Ts / lab.T1)
    return (1 - 1 / z) / Ts * angle * (1 - alpha) / (1 - alpha / z)


@dataclass
class Fit:
    """A fit of the rig's constants: the estimates, their standard errors and the residual.

    Attributes
    ----------
    lab : LabParams
        The constants with the fitted ones replaced.
    names : tuple of str
    values, errors : dict
        Name -> estimate, and -> its standard error (from the Jacobian at the optimum).
    rms : float
        RMS of the weighted residual (about 1 when the weights are the measurement's spread).
    """

    lab: object
    names: tuple
    values: dict
    errors: dict
    rms: float

    def interval(self, name, level=0.95):
        """The ``level`` confidence interval of one constant (normal approximation)."""
        from scipy.stats import norm

        half = norm.ppf(0.5 + level / 2) * self.errors[name]
        return self.values[name] - half, self.values[name] + half


def fit_frequency_response(response, lab=None, names=FREQUENCY_FIT, floor=1e-4):
    """Fit the rig's constants to a measured frequency response (weighted least squares on the complex response).

    Parameters
    ----------
    response : FrequencyResponse
        From :func:`flexlab.measure_frequency_response` on the rig (u to y).
    lab : LabParams, optional
        The starting point and the constants that are not fitted (the motor's); default: the
        nominal model's values for the mechanical constants and the rig's motor constants.
    names : sequence of str
        The constants to fit (fields of :class:`flexlab.LabParams`).
    floor : float
        The smallest relative spread used as a weight (a point measured without scatter is not
        taken as exact).

    Returns
    -------
    Fit

    Raises
    ------
    ValueError
        For a response from z, fewer points than constants, or an unknown constant's name.
    """
    from scipy.optimize import least_squares

    from .params import LabParams, ShaftParams

    if getattr(response, "input", "u") != "u":
        raise ValueError("response must be measured from the voltage u (measure_frequency_response)")
    names = tuple(names)
    unknown = [n for n in names if n not in LabParams.__dataclass_fields__]
    if unknown:
        raise ValueError(f"names must be fields of LabParams, got {unknown}")
    omega = np.asarray(response.omega, dtype=float)
    measured = np.asarray(response.response, dtype=complex)
    if 2 * omega.size <= len(names):
        raise ValueError(f"response has {omega.size} frequencies: too few for {len(names)} constants")
    if lab is None:
        nominal = ShaftParams()
        lab = replace(LabParams(), J1=nominal.J, J2=nominal.J, f=nominal.f, Kv1=nominal.Kv, Kv2=nominal.Kv,
                      T1=nominal.T1, d=5e-5)  # a guess for the spring's damping, which the nominal model lacks
    start = np.array([float(getattr(lab, n)) for n in names])
    spread = getattr(response, "spread", None)
    spread = np.zeros(omega.size) if spread is None else np.asarray(spread, dtype=float)
    sigma = np.maximum(spread, floor) * np.abs(measured)

    def residual(scale):
        candidate = replace(lab, **dict(zip(names, scale * start)))
        error = (measured_response(candidate, omega) - measured) / sigma
        return np.concatenate([error.real, error.imag])

    solution = least_squares(residual, np.ones(len(names)), x_scale="jac", bounds=(1e-3, 1e3))
    values = solution.x * start
    dof = max(1, solution.fun.size - len(names))
    variance = 2 * solution.cost / dof
    covariance = np.linalg.pinv(solution.jac.T @ solution.jac) * variance
    errors = np.sqrt(np.abs(np.diag(covariance))) * start
    fitted = replace(lab, **dict(zip(names, values)))
    return Fit(fitted, names, dict(zip(names, values)), dict(zip(names, errors)), math.sqrt(variance))
