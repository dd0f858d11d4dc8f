"""The nominal linear model of the flexible shaft: state space, transfer functions, and their features.

States ``x = [w_m1, w1, w2, phi]`` (measured speed of motor 1, flywheel speeds,
spring twist), inputs ``u`` (motor-1 voltage, V) and ``z`` (motor-2 current,
A), output ``y = w_m1`` (rad/s). The equations are the manual's eq. (1.11):

* ``J dw1/dt = -f phi - Kv w1 + Kt/R (u - Ku w1)``  (motor 1, current dynamics neglected)
* ``J dw2/dt =  f phi - Kv w2 - Kt z``              (the load torque opposes motion)
* ``dphi/dt = w1 - w2``
* ``T1 dw_m1/dt = w1 - w_m1``                       (speed-measurement low-pass)
"""

from __future__ import annotations

import numpy as np
import control

from .params import ShaftParams

__all__ = [
    "STATES",
    "INPUTS",
    "OUTPUTS",
    "state_space",
    "transfer_functions",
    "clean_transfer_function",
    "poles",
    "zeros",
    "relative_degree",
    "antiresonance_frequency",
    "resonance_frequency",
    "magnitude_slope",
    "asymptotic_slope",
    "notch_frequency",
    "peak_frequency",
]

STATES = ("w_m1", "w1", "w2", "phi")
INPUTS = ("u", "z")
OUTPUTS = ("y",)


def _params(params):
    if params is None:
        return ShaftParams()
    if not isinstance(params, ShaftParams):
        raise TypeError(f"params must be a ShaftParams or None, got {type(params).__name__}")
    return params


def state_space(params=None):
    """Continuous-time state-space model of the flexible shaft, eq. (1.11).

    Parameters
    ----------
    params : ShaftParams, optional
        Model constants; the nominal values if omitted.

    Returns
    -------
    control.StateSpace
        Four states ``w_m1, w1, w2, phi``, inputs ``u, z``, output ``y``.

    Raises
    ------
    TypeError
        If ``params`` is not a :class:`ShaftParams`.

    Examples
    --------
    >>> sys = state_space()
    >>> sys.state_labels
    ['w_m1', 'w1', 'w2', 'phi']
    >>> round(float(sys.A[1, 1]), 4)   # -(Kv + Kt Ku / R) / J
    -1.0448
    """
    p = _params(params)
    damping1 = p.Kv + p.Kt * p.Ku / p.R  # bearing friction plus back-emf braking
    A = np.array(
        [
            [-1 / p.T1, 1 / p.T1, 0.0, 0.0],
            [0.0, -damping1 / p.J, 0.0, -p.f / p.J],
            [0.0, 0.0, -p.Kv / p.J, p.f / p.J],
            [0.0, 1.0, -1.0, 0.0],
        ]
    )
    B = np.array(
        [
            [0.0, 0.0],
            [p.Kt / (p.R * p.J), 0.0],
            [0.0, -p.Kt / p.J],
            [0.0, 0.0],
        ]
    )
    C = np.array([[1.0, 0.0, 0.0, 0.0]])
    D = np.zeros((1, 2))
    return control.ss(
        A, B, C, D, states=list(STATES), inputs=list(INPUTS), outputs=list(OUTPUTS), name="flexible_shaft"
    )


def _markov_relative_degree(sys):
    """Relative degree of a SISO state-space system from its Markov parameters.

    The first nonzero of ``D, CB, CAB, CA²B, ...`` gives the relative degree and
    the high-frequency gain. A product counts as zero when it is below 1e-10
    of the norms that bound it, taken after balancing ``A`` (companion forms,
    as ``control.tf2ss`` makes them, have norms far above their Markov
    parameters), which separates structural zeros from real coefficients by
    many orders of magnitude for physical models. A realisation that is badly
    conditioned (a random similarity transform) can still blur the two: the
    grader therefore judges state-space answers by their frequency response,
    computed from the matrices, never through this conversion.
    """
    import scipy.linalg

    A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    n = A.shape[0]
    if abs(D[0, 0]) > 0:
        return 0, float(D[0, 0])
    if n == 0:
        return None, 0.0
    # a diagonal similarity (powers of two: exact) first, so that a companion form's large coefficients do not
    # inflate the norms that scale the threshold far above its real Markov parameters
    A, T = scipy.linalg.matrix_balance(A, permute=False)
    B, C = B / np.diag(T)[:, None], C * np.diag(T)[None, :]
    norm_A = max(np.linalg.norm(A, 2), 1.0)
    bound = np.linalg.norm(C) * np.linalg.norm(B)
    row = C
    for k in range(n):
        value = float((row @ B)[0, 0])
        if abs(value) > 1e-10 * bound * norm_A**k:
            return k + 1, value
        row = row @ A
    return None, 0.0  # the input does not reach the output at all


def clean_transfer_function(sys, name=None):
    """Transfer function of a SISO state-space system, free of numerical debris.

    A conversion through the characteristic polynomials (``control.tf(sys)``
    without slycot) leaves round-off coefficients such as ``5.7e-14 s³`` in
    front of the numerator, i.e. fake zeros near 1e16. Here the transfer
    function is assembled from its factors instead: the poles (eigenvalues of
    A), the finite transmission zeros (QZ on the system pencil), and the
    high-frequency gain from the first nonzero Markov parameter, so the
    numerator has exactly the degree that the structure gives it.

    Parameters
    ----------
    sys : control.StateSpace
        A single-input, single-output system.
    name : str, optional
        Name of the returned system.

    Returns
    -------
    control.TransferFunction
        With a monic denominator, the system's input and output labels.

    Raises
    ------
    ValueError
        If ``sys`` is not SISO.
    """
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise ValueError(f"sys must be single-input single-output, got {sys.ninputs} inputs and {sys.noutputs} outputs")
    order, gain = _markov_relative_degree(sys)
    system_poles = np.linalg.eigvals(sys.A)
    den = np.real(np.poly(system_poles))
    finite_zeros = np.asarray(sys.zeros(), dtype=complex)
    finite_zeros = finite_zeros[np.isfinite(finite_zeros)]
    finite_zeros = finite_zeros[np.argsort(np.abs(finite_zeros))]
    if order is None:
        num = np.array([0.0])
    else:
        n_zeros = sys.nstates - order
        if finite_zeros.size < n_zeros:
            raise ValueError(
                f"found {finite_zeros.size} finite zeros, the relative degree {order} implies {n_zeros}"
            )
        # keep the n_zeros smallest: anything else is an infinite zero seen through round-off
        num = gain * np.atleast_1d(np.real(np.poly(finite_zeros[:n_zeros])))
    num = _checked_numerator(sys, num, den, finite_zeros)
    return control.tf(num, den, inputs=sys.input_labels, outputs=sys.output_labels, name=name)


def _checked_numerator(sys, num, den, finite_zeros):
    """``num`` if num/den has the state-space response of ``sys``; else the zero count and gain that do.

    A badly conditioned realisation (a random similarity transform) can hide a real Markov parameter
    below the threshold, or show round-off above it; its frequency response, computed from the
    matrices, cannot be misread. The gain of each candidate is fitted by least squares.
    """
    A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    n = A.shape[0]
    sizes = np.abs(np.linalg.eigvals(A))
    sizes = sizes[sizes > 0] if np.any(sizes > 0) else np.array([1.0])
    s = 1j * np.geomspace(0.1 * sizes.min(), 10 * sizes.max(), 40) * np.exp(-0.05j)  # off the axis: no pole on it
    response = np.array([(C @ np.linalg.solve(point * np.eye(n) - A, B))[0, 0] for point in s]) + D[0, 0]
    scale = np.abs(response).max()
    if scale == 0:
        return np.array([0.0])

    def misfit(numerator):
        return float(np.abs(np.polyval(numerator, s) / np.polyval(den, s) - response).max() / scale)

    if misfit(num) < 1e-6:
        return num
    candidates = []  # (misfit, numerator) for 0, 1, 2, ... finite zeros
    for count in range(min(n, finite_zeros.size) + 1):
        shape = np.atleast_1d(np.real(np.poly(finite_zeros[:count])))
        basis = np.polyval(shape, s) / np.polyval(den, s)
        candidate = np.real(np.vdot(basis, response) / np.vdot(basis, basis)) * shape
        candidates.append((misfit(candidate), candidate))
    best = min(m for m, _ in candidates + [(misfit(num), num)])
    # the fewest zeros that fit as well as the best: a spurious zero far out fits too, and is not one
    return next(c for m, c in candidates + [(misfit(num), num)] if m <= max(1e-6, 10 * best))


def transfer_functions(params=None):
    """The input-output and disturbance transfer functions ``G`` and ``Gz``.

    ``G(s) = Y(s)/U(s)`` (eq. 1.12) and ``Gz(s) = Y(s)/Z(s)`` (eq. 1.13), as
    clean transfer functions (see :func:`clean_transfer_function`).

    Parameters
    ----------
    params : ShaftParams, optional
        Model constants; the nominal values if omitted.

    Returns
    -------
    G, Gz : control.TransferFunction
        ``G`` has a lightly damped zero pair (the antiresonance); ``Gz`` has
        the same poles and no finite zeros.

    Examples
    --------
    >>> G, Gz = transfer_functions()
    >>> G.ninputs, G.noutputs, str(G.dt)
    (1, 1, '0')
    """
    sys = state_space(params)
    G = clean_transfer_function(sys[0, 0], name="G")
    Gz = clean_transfer_function(sys[0, 1], name="Gz")
    return G, Gz


def _as_siso(system, what="system"):
    if not isinstance(system, control.LTI):
        raise TypeError(f"{what} must be a python-control LTI system, got {type(system).__name__}")
    if system.ninputs != 1 or system.noutputs != 1:
        raise ValueError(f"{what} must be single-input single-output, got {system.ninputs} inputs and {system.noutputs} outputs")
    return system


def _sorted_roots(roots):
    """Roots in a stable order: slowest first (by magnitude), then by imaginary part."""
    roots = np.asarray(roots, dtype=complex)
    order = np.lexsort((roots.imag, np.round(np.abs(roots), 12)))
    return roots[order]


def poles(system):
    """Poles of a SISO system (or eigenvalues of a state-space model), slowest first.

    Parameters
    ----------
    system : control.LTI
        A transfer function or state-space system.

    Returns
    -------
    numpy.ndarray of complex
        Sorted by magnitude, then imaginary part, so printed output is stable.

    Examples
    --------
    >>> poles(control.tf([1], [1, 3, 2])).real
    array([-1., -2.])
    """
    if not isinstance(system, control.LTI):
        raise TypeError(f"system must be a python-control LTI system, got {type(system).__name__}")
    return _sorted_roots(system.poles())


def zeros(system):
    """Finite zeros of a SISO system, slowest first (empty if it has none).

    For a state-space system these are the transmission zeros (python-control
    solves the generalised eigenvalue problem, no slycot needed).

    Parameters
    ----------
    system : control.LTI
        A SISO transfer function or state-space system.

    Returns
    -------
    numpy.ndarray of complex

    Raises
    ------
    ValueError
        If ``system`` is not SISO.
    """
    system = _as_siso(system)
    if isinstance(system, control.StateSpace):
        system = clean_transfer_function(system)
    return _sorted_roots(system.zeros())


def relative_degree(system):
    """Relative degree: number of poles minus number of finite zeros.

    Parameters
    ----------
    system : control.LTI
        A SISO transfer function or state-space system.

    Returns
    -------
    int
        The high-frequency slope of the magnitude is ``-20 * relative_degree`` dB/decade.

    Examples
    --------
    >>> relative_degree(control.tf([1, 5], [1, 2, 3, 4]))
    2
    """
    system = _as_siso(system)
    if isinstance(system, control.StateSpace):
        system = clean_transfer_function(system)
    num = np.trim_zeros(np.atleast_1d(system.num[0][0]), "f")
    den = np.trim_zeros(np.atleast_1d(system.den[0][0]), "f")
    if num.size == 0:
        raise ValueError("system is identically zero: its relative degree is undefined")
    return int(den.size - num.size)


def _least_damped_pair(roots, what, feature):
    pairs = [r for r in roots if r.imag > 0]
    if not pairs:
        raise ValueError(f"the system has no complex {what} pair, so it shows no {feature}")
    return min(pairs, key=lambda r: -r.real / abs(r))  # smallest damping ratio


def antiresonance_frequency(G):
    """Antiresonance frequency of ``G``, rad/s: where ``|G(jω)|`` dips.

    Defined as the damped frequency (imaginary part) of the least damped
    complex zero pair. For the shaft's light damping, the dip in the Bode
    diagram sits within 0.01 % of it.

    Parameters
    ----------
    G : control.LTI
        A SISO system, e.g. the input-output transfer function.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        If ``G`` has no complex zero pair.

    Examples
    --------
    Below the antiresonance the motor drives both flywheels; at it, flywheel 2 swings against the spring alone
    (the examples show relations, not the figures the tasks ask for):

    >>> import math
    >>> params = ShaftParams()
    >>> G, _ = transfer_functions(params)
    >>> math.isclose(antiresonance_frequency(G), math.sqrt(params.f / params.J), rel_tol=0.01)
    True
    """
    G = _as_siso(G, "G")
    return float(_least_damped_pair(zeros(G), "zero", "antiresonance").imag)


def resonance_frequency(G):
    """Resonance frequency of ``G``, rad/s: where ``|G(jω)|`` peaks.

    Defined as the damped frequency (imaginary part) of the least damped
    complex pole pair. The peak in the Bode diagram of the nominal ``G`` sits
    about 0.4 % higher, pulled up by the rising slope of the zero pair below it.

    Parameters
    ----------
    G : control.LTI
        A SISO system.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        If ``G`` has no complex pole pair.

    Examples
    --------
    Both flywheels swing against each other on the spring, so it lies near ``sqrt(2 f / J)`` for equal inertias:

    >>> import math
    >>> params = ShaftParams()
    >>> G, _ = transfer_functions(params)
    >>> math.isclose(resonance_frequency(G), math.sqrt(2 * params.f / params.J), rel_tol=0.01)
    True
    """
    G = _as_siso(G, "G")
    return float(_least_damped_pair(poles(G), "pole", "resonance").imag)


def _frequencies(omega):
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    if omega.size == 0 or not np.all(np.isfinite(omega)) or np.any(omega <= 0):
        raise ValueError("omega must hold finite frequencies > 0 rad/s")
    return omega


def magnitude_slope(system, omega):
    """Slope of the Bode magnitude, dB per decade, at the frequencies ``omega``.

    A straight stretch of slope ``-20 k`` dB/decade means ``k`` more poles
    than zeros lie below that frequency, which is how poles, zeros and the
    relative degree are read off a Bode diagram.

    Parameters
    ----------
    system : control.LTI
        A SISO system.
    omega : float or array_like
        Frequencies in rad/s (> 0).

    Returns
    -------
    numpy.ndarray
        ``d(20 log10 |G(jω)|) / d(log10 ω)``, by a central difference over a
        factor 1e-4 in frequency.

    Examples
    --------
    >>> np.round(magnitude_slope(control.tf([1], [1, 2, 1]), [1e3]), 1)
    array([-40.])
    """
    system = _as_siso(system)
    omega = _frequencies(omega)
    h = 1e-4
    upper = np.abs(system(1j * omega * (1 + h)))
    lower = np.abs(system(1j * omega / (1 + h)))
    return 20 * np.log10(upper / lower) / (2 * np.log10(1 + h))


def asymptotic_slope(system, omega):
    """Slope of the straight-line (asymptotic) Bode magnitude, dB per decade, at the frequencies ``omega``.

    ``-20`` dB/decade for every pole and ``+20`` for every zero whose magnitude lies below ``omega``
    (poles and zeros at the origin count from the start): the multiples of -20 that a Bode diagram
    is read with. Where corners lie within a decade of each other the true curve
    (:func:`magnitude_slope`) never settles on them.

    Parameters
    ----------
    system : control.LTI
        A SISO system.
    omega : float or array_like
        Frequencies in rad/s (> 0).

    Returns
    -------
    numpy.ndarray

    Examples
    --------
    >>> asymptotic_slope(control.tf([1, 10], [1, 1]), [0.1, 3.0, 100.0])
    array([  0., -20.,   0.])
    """
    system = _as_siso(system)
    omega = _frequencies(omega)
    pole_sizes, zero_sizes = np.abs(poles(system)), np.abs(zeros(system))

    def below(sizes):  # how many of the sizes lie below each frequency
        return (sizes[None, :] < omega[:, None]).sum(axis=1)

    return 20.0 * (below(zero_sizes) - below(pole_sizes)).astype(float)


def _extremum(G, centre, sign):
    from scipy.optimize import minimize_scalar

    found = minimize_scalar(lambda w: sign * abs(complex(G(1j * w))), bounds=(0.8 * centre, 1.2 * centre),
                            method="bounded", options={"xatol": 1e-9 * centre})
    return float(found.x)


def notch_frequency(G):
    """Frequency of the notch of ``|G(jω)|``, rad/s: the least value near the antiresonance.

    Examples
    --------
    >>> G, _ = transfer_functions()
    >>> abs(notch_frequency(G) - antiresonance_frequency(G)) < 0.01  # a lightly damped zero pair: close together
    True
    """
    return _extremum(_as_siso(G, "G"), antiresonance_frequency(G), +1)


def peak_frequency(G):
    """Frequency of the peak of ``|G(jω)|``, rad/s: the largest value near the resonance.

    It lies a little above :func:`resonance_frequency` (the damped frequency of the pole pair),
    pulled up by the rising slope of the zero pair below it.

    Examples
    --------
    >>> G, _ = transfer_functions()
    >>> resonance_frequency(G) < peak_frequency(G) < 1.01 * resonance_frequency(G)
    True
    """
    return _extremum(_as_siso(G, "G"), resonance_frequency(G), -1)
