"""Zero-phase smoothing and differentiation of sampled signals: the Savitzky–Golay fit (numpy only).

At each sample the fit is the least-squares polynomial of degree ``order`` through the 2h + 1 samples
centred on it; its value and its first two derivatives at the centre are fixed linear combinations of
those samples (Savitzky and Golay, 1964). The weights are symmetric (value, second derivative) or
antisymmetric (first derivative) about the centre, so the filter has no phase lag; a polynomial of degree
``order`` comes through exactly, and the fit's frequency response falls off above about
(order + 1) / (3.2 × window) [Hz]. Only the samples with a full window are returned: the first and last h are
dropped.
"""

from __future__ import annotations

import math

import numpy as np

from ..exceptions import InputError

#: The fit's polynomial degree.
ORDER = 4


def weights(half_width: int, order: int = ORDER, derivatives: tuple[int, ...] = (0, 1, 2)) -> np.ndarray:
    """The fit's weights (len(derivatives), 2h + 1) per unit sample step: row i gives the ``derivatives[i]``-th
    derivative at the centre (divide by step^d for a step in seconds)."""
    if half_width < 1 or 2 * half_width + 1 <= order:
        raise InputError(f"a Savitzky–Golay window of {2 * half_width + 1} samples is too short for a degree-{order} "
                         "fit: lengthen the smoothing window")
    k = np.arange(-half_width, half_width + 1, dtype=float)
    vandermonde = k[:, None] ** np.arange(order + 1)[None, :]
    pseudo = np.linalg.pinv(vandermonde)  # (order + 1, 2h + 1)
    return np.array([math.factorial(d) * pseudo[d] for d in derivatives])


def half_width_of(window: float, step: float, order: int = ORDER) -> int:
    """h for a window of about ``window`` seconds at a sample step of ``step`` seconds (at least what the fit
    needs)."""
    return max(int(round(0.5 * window / step)), order // 2 + 1)


def smooth(signals: np.ndarray, step: float, half_width: int, order: int = ORDER,
           derivatives: tuple[int, ...] = (0, 1, 2)) -> list[np.ndarray]:
    """The fit's value and derivatives of each column of ``signals`` (T, n) sampled every ``step`` seconds, at the
    samples with a full window: one (T − 2h, n) array per entry of ``derivatives``."""
    x = np.asarray(signals, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    if len(x) < 2 * half_width + 1:
        raise InputError(f"{len(x)} samples are fewer than the smoothing window's {2 * half_width + 1}: record "
                         "longer, or shorten the window")
    out = []
    for d, w in zip(derivatives, weights(half_width, order, derivatives), strict=True):
        kernel = w[::-1] / step**d  # np.convolve flips its kernel: this is the correlation with w
        out.append(np.column_stack([np.convolve(x[:, j], kernel, mode="valid") for j in range(x.shape[1])]))
    return out
