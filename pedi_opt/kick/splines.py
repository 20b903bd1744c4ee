r"""Clamped uniform B-splines on the unit interval: basis, derivatives, convex-hull bounds.

A phase of the kick is :math:`q(t) = \sum_i c_i B_i(t/\tau)` with :math:`\tau` the phase
duration [s]. Because the basis does not depend on :math:`\tau`, the matrices below are
numbers computed once; the NLP multiplies them with CasADi control points.

Convex-hull property (paper Section VII-A, [17]): the curve lies in the convex hull of
its control points, and its derivative is itself a B-spline whose control points are
:math:`D_1 c` (:func:`derivative_control_matrix`). So :math:`\mathrm{lb} \le c_i \le \mathrm{ub}`
bounds the position *everywhere*, and :math:`|D_1 c|_i \le \dot q_{max} \tau` bounds the
velocity everywhere, not only at samples.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

__all__ = ["BSplineBasis", "clamped_knots", "derivative_control_matrix"]


def clamped_knots(n_ctrl: int, degree: int = 3) -> np.ndarray:
    """Clamped uniform knot vector on [0, 1] with ``n_ctrl + degree + 1`` knots."""
    if n_ctrl <= degree:
        raise ValueError(f"need more than {degree} control points for degree {degree}, got {n_ctrl}")
    inner = np.linspace(0.0, 1.0, n_ctrl - degree + 1)
    return np.r_[np.zeros(degree), inner, np.ones(degree)]


def _basis(knots: np.ndarray, degree: int, s: np.ndarray) -> np.ndarray:
    """Cox-de Boor: matrix B[k, i] = B_i(s_k). Shape (len(s), n_ctrl)."""
    n = len(knots) - degree - 1
    s = np.clip(np.asarray(s, float), knots[0], knots[-1])
    # degree 0, with the last interval closed on the right
    B = np.zeros((len(s), len(knots) - 1))
    for i in range(len(knots) - 1):
        if knots[i] < knots[i + 1]:
            B[:, i] = (s >= knots[i]) & (s < knots[i + 1])
    last = np.max(np.nonzero(knots[:-1] < knots[1:])[0])
    B[s >= knots[-1], last] = 1.0
    for p in range(1, degree + 1):
        Bn = np.zeros((len(s), len(knots) - 1 - p))
        for i in range(len(knots) - 1 - p):
            d1, d2 = knots[i + p] - knots[i], knots[i + p + 1] - knots[i + 1]
            if d1 > 0:
                Bn[:, i] += (s - knots[i]) / d1 * B[:, i]
            if d2 > 0:
                Bn[:, i] += (knots[i + p + 1] - s) / d2 * B[:, i + 1]
        B = Bn
    return B[:, :n]


def derivative_control_matrix(knots: np.ndarray, degree: int) -> np.ndarray:
    """D with ``d = D c``: control points of dq/ds, a B-spline of degree-1 on ``knots[1:-1]``.

    Shape (n_ctrl - 1, n_ctrl).
    """
    n = len(knots) - degree - 1
    D = np.zeros((n - 1, n))
    for i in range(n - 1):
        h = knots[i + degree + 1] - knots[i + 1]
        D[i, i], D[i, i + 1] = -degree / h, degree / h
    return D


@dataclass(frozen=True)
class BSplineBasis:
    """A clamped uniform B-spline basis sampled on a grid of the unit interval.

    Attributes:
        n_ctrl: Number of control points.
        degree: Spline degree (3: cubic, as in the paper).
        s: Sample parameters in [0, 1]. Shape (n_samples,).
        B0, B1, B2: Value, first and second derivative (w.r.t. s) of each basis function
            at the samples. Shape (n_samples, n_ctrl). Divide B1 by tau and B2 by tau^2
            for time derivatives.
        D1: Velocity control points ``D1 @ c`` (w.r.t. s). Shape (n_ctrl - 1, n_ctrl).
        D2: Acceleration control points ``D2 @ c``. Shape (n_ctrl - 2, n_ctrl).
    """

    n_ctrl: int
    degree: int
    s: np.ndarray
    B0: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    D1: np.ndarray
    D2: np.ndarray
    knots: np.ndarray

    @staticmethod
    @lru_cache(maxsize=64)
    def make(n_ctrl: int, n_samples: int, degree: int = 3) -> "BSplineBasis":
        """Basis with ``n_samples`` uniformly spaced samples including both ends."""
        knots = clamped_knots(n_ctrl, degree)
        s = np.linspace(0.0, 1.0, n_samples)
        D1 = derivative_control_matrix(knots, degree)
        k1 = knots[1:-1]
        D2 = derivative_control_matrix(k1, degree - 1) @ D1
        B0 = _basis(knots, degree, s)
        B1 = _basis(k1, degree - 1, s) @ D1
        B2 = _basis(knots[2:-2], degree - 2, s) @ D2
        return BSplineBasis(n_ctrl, degree, s, B0, B1, B2, D1, D2, knots)

    @staticmethod
    @lru_cache(maxsize=64)
    def make_on(n_ctrl: int, s: tuple[float, ...], degree: int = 3) -> "BSplineBasis":
        """Basis sampled at the given parameters ``s`` in [0, 1] (e.g. clustered near the impact)."""
        knots = clamped_knots(n_ctrl, degree)
        s = np.asarray(s, float)
        D1 = derivative_control_matrix(knots, degree)
        k1 = knots[1:-1]
        D2 = derivative_control_matrix(k1, degree - 1) @ D1
        return BSplineBasis(n_ctrl, degree, s, _basis(knots, degree, s), _basis(k1, degree - 1, s) @ D1,
                            _basis(knots[2:-2], degree - 2, s) @ D2, D1, D2, knots)

    def evaluate(self, ctrl: np.ndarray, s, derivative: int = 0) -> np.ndarray:
        """Numeric spline (or its s-derivative) at arbitrary ``s``; ``ctrl`` shape (n_ctrl, dim)."""
        s = np.atleast_1d(np.asarray(s, float))
        if derivative == 0:
            return _basis(self.knots, self.degree, s) @ ctrl
        if derivative == 1:
            return _basis(self.knots[1:-1], self.degree - 1, s) @ (self.D1 @ ctrl)
        if derivative == 2:
            return _basis(self.knots[2:-2], self.degree - 2, s) @ (self.D2 @ ctrl)
        raise ValueError("derivative must be 0, 1 or 2")


def constraint_grid(n_ctrl: int, n_samples: int, degree: int = 3) -> tuple[float, ...]:
    """Where the NLP samples its path constraints: every knot of the spline, then the gaps filled.

    A cubic B-spline's acceleration is continuous but kinked at its knots, and so are the
    ZMP and the contact wrench, which depend on it: their extremes often sit exactly on a
    knot, between samples of an ordinary grid. So the grid holds every distinct knot; the
    remaining ``n_samples - n_knots`` points split, one at a time, the gap whose width over
    its local density is largest, the density rising towards the phase ends (lift-off,
    impact, touch-down) as on a cosine grid. With fewer samples than knots the cosine grid
    itself is returned.

    Args:
        n_ctrl: Number of control points.
        n_samples: Number of samples in [0, 1], both ends included.
        degree: Spline degree.

    Returns:
        Sorted parameters s in [0, 1], length ``n_samples``.
    """
    u = np.linspace(0.0, 1.0, n_samples)
    cosine = 0.5 * (1.0 - np.cos(np.pi * u))
    breaks = np.unique(clamped_knots(n_ctrl, degree))
    if n_samples < len(breaks):
        return tuple(float(x) for x in cosine)
    pts = list(breaks)
    while len(pts) < n_samples:
        pts.sort()
        gaps = np.diff(pts)
        mids = 0.5 * (np.array(pts[1:]) + np.array(pts[:-1]))
        density = 1.0 / np.maximum(np.sin(np.pi * mids), 0.25)  # cosine-grid density, capped at the ends
        k = int(np.argmax(gaps * density))
        pts.append(float(mids[k]))
    return tuple(float(x) for x in sorted(pts))
