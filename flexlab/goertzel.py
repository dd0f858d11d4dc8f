"""The Goertzel algorithm: the complex amplitude of one frequency in a sampled signal.

For ``x[n] = A cos(ω n Ts + φ)`` sampled over a whole number of periods,

    goertzel(x, ω, Ts) = (2/N) Σ x[n] exp(-j ω n Ts) = A exp(jφ),

the single-bin discrete Fourier transform that the lab's frequency-response
measurement takes of the input and the output. Two exact ways to compute it
are offered:

* ``method="recurrence"``: the classic Goertzel recurrence
  ``s[n] = x[n] + 2 cos(θ) s[n-1] - s[n-2]`` (θ = ω Ts), run as a compiled
  filter (``scipy.signal.lfilter``), then one complex correction. It is what
  a real-time controller computes sample by sample, with O(1) memory. Its
  round-off grows with N and with 1/θ, which matters at the lab's low
  frequencies (θ below 1e-3).
* ``method="blocks"`` (default): the same sum, formed in blocks of samples
  with the phasor of one block computed once and the blocks' phase factors
  computed directly. The arithmetic is one matrix-vector product, as fast as
  the recurrence, and the round-off stays near machine precision for any N
  and θ.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.signal import lfilter

from .params import check_number

__all__ = ["goertzel"]

_BLOCK = 2048


def _check(x, omega, Ts):
    Ts = check_number("Ts", Ts, unit="s")
    omega = check_number("omega", omega, unit="rad/s")
    nyquist = math.pi / Ts
    if omega >= nyquist:
        raise ValueError(f"omega must be below the Nyquist frequency π/Ts = {nyquist:g} rad/s, got {omega:g} rad/s")
    try:
        x = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("x must be a one-dimensional array of real numbers") from None
    if x.ndim != 1 or x.size == 0:
        raise ValueError(f"x must be a non-empty one-dimensional array, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"x must be finite; it holds NaN or inf at sample {int(np.flatnonzero(~np.isfinite(x))[0])}")
    return x, omega * Ts


def goertzel(x, omega, Ts, method="blocks"):
    """Complex amplitude ``(2/N) Σ x[n] exp(-j ω n Ts)`` of frequency ``omega`` in ``x``.

    Parameters
    ----------
    x : array_like
        Real samples, ``x[n]`` taken at ``t = n Ts``.
    omega : float
        Frequency in rad/s, ``0 < omega < π/Ts``.
    Ts : float
        Sample time in s.
    method : {"blocks", "recurrence"}, optional
        How the sum is computed (see the module description); both are exact
        in exact arithmetic.

    Returns
    -------
    complex
        ``A exp(jφ)`` for ``x = A cos(ω n Ts + φ)`` over a whole number of
        periods; otherwise the single-bin DFT, with the leakage that implies.

    Raises
    ------
    ValueError
        For omega at or above Nyquist or not positive, an empty, multi-dimensional or
        non-finite ``x``, or an unknown method.

    Examples
    --------
    >>> Ts = 1e-3
    >>> n = np.arange(4000)                      # 4 s: two periods of π rad/s
    >>> x = 2.0 * np.cos(np.pi * n * Ts + 0.5)
    >>> a = goertzel(x, np.pi, Ts)
    >>> round(abs(a), 9), round(float(np.angle(a)), 9)
    (2.0, 0.5)
    """
    x, theta = _check(x, omega, Ts)
    n = x.size
    if method == "recurrence":
        s = lfilter([1.0], [1.0, -2.0 * math.cos(theta), 1.0], x)
        previous = s[-2] if n > 1 else 0.0
        tail = s[-1] - np.exp(-1j * theta) * previous  # = Σ x[n] exp(jθ(N-1-n))
        return complex(2.0 / n * np.exp(-1j * theta * (n - 1)) * tail)
    if method != "blocks":
        raise ValueError(f"method must be 'blocks' or 'recurrence', got {method!r}")
    blocks, rest = divmod(n, _BLOCK)
    total = 0j
    if blocks:
        angle = theta * np.arange(_BLOCK)
        matrix = x[: blocks * _BLOCK].reshape(blocks, _BLOCK)
        # two real matrix-vector products: no complex copy of x
        block_sums = matrix @ np.cos(angle) - 1j * (matrix @ np.sin(angle))
        total += block_sums @ np.exp(-1j * theta * _BLOCK * np.arange(blocks))
    if rest:
        start = blocks * _BLOCK
        angle = theta * np.arange(start, n)
        total += x[start:] @ np.cos(angle) - 1j * (x[start:] @ np.sin(angle))
    return complex(2.0 / n * total)
