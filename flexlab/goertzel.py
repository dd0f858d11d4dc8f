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
from functools import lru_cache

import numpy as np

from .params import check_number

__all__ = ["goertzel"]

_BLOCK = 2048
#: Up to this many samples the weights are cached (16 bytes per sample each), beyond it formed per call.
_SMALL = 1 << 16


def _check(x, omega, Ts):
    if not (type(Ts) is float and type(omega) is float and 0 < Ts < math.inf and 0 < omega < math.inf):
        Ts = check_number("Ts", Ts, unit="s")  # the full check (and its message) only off the common path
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
    return x, omega * Ts


def _refuse_non_finite(x):
    """Called when a result is not finite: NaN or inf in x (checked after the sum, which costs nothing extra)."""
    bad = np.flatnonzero(~np.isfinite(x))
    if bad.size:
        raise ValueError(f"x must be finite; it holds NaN or inf at sample {int(bad[0])}")


@lru_cache(maxsize=128)
def _weights(theta, n):
    """cos and sin of θ k for k < n, formed by blocks (see the module), read-only; cached: a sweep measures
    input and output, window after window, at one frequency and length."""
    size = min(_BLOCK, 1 << max(3, math.ceil(math.log2(math.sqrt(n)))))
    blocks = -(-n // size)
    phasor = (np.exp(-1j * theta * size * np.arange(blocks))[:, None] * np.exp(-1j * theta * np.arange(size))).ravel()[:n]
    cos, sin = np.ascontiguousarray(phasor.real), np.ascontiguousarray(-phasor.imag)
    cos.flags.writeable = sin.flags.writeable = False
    return cos, sin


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
    if method == "blocks" and n <= _SMALL:  # short signals: the weights once per frequency and length
        cos, sin = _weights(theta, n)
        with np.errstate(invalid="ignore", over="ignore"):  # inf in x: refused below, not warned about
            result = complex(2.0 / n * (x @ cos - 1j * (x @ sin)))
        if not (math.isfinite(result.real) and math.isfinite(result.imag)):
            _refuse_non_finite(x)
        return result
    if not np.all(np.isfinite(x)):
        _refuse_non_finite(x)
    if method == "recurrence":
        from scipy.signal import lfilter

        s = lfilter([1.0], [1.0, -2.0 * math.cos(theta), 1.0], x)
        previous = s[-2] if n > 1 else 0.0
        tail = s[-1] - np.exp(-1j * theta) * previous  # = Σ x[n] exp(jθ(N-1-n))
        return complex(2.0 / n * np.exp(-1j * theta * (n - 1)) * tail)
    if method != "blocks":
        raise ValueError(f"method must be 'blocks' or 'recurrence', got {method!r}")
    # blocks of about sqrt(N) samples (at most _BLOCK): the fewest exponentials to compute for any N, so
    # short signals are as cheap as long ones per sample
    size = min(_BLOCK, 1 << max(3, math.ceil(math.log2(math.sqrt(n)))))
    blocks, rest = divmod(n, size)
    total = 0j
    if blocks:
        angle = theta * np.arange(size)
        matrix = x[: blocks * size].reshape(blocks, size)
        # two real matrix-vector products: no complex copy of x
        block_sums = matrix @ np.cos(angle) - 1j * (matrix @ np.sin(angle))
        total += block_sums @ np.exp(-1j * theta * size * np.arange(blocks))
    if rest:
        start = blocks * size
        angle = theta * np.arange(start, n)
        total += x[start:] @ np.cos(angle) - 1j * (x[start:] @ np.sin(angle))
    return complex(2.0 / n * total)
