"""The 2-D 95 % radius of a position error: the circle about the estimate that holds the true
position with probability 0.95, from the full 2×2 covariance (2.4477σ for a circular error)."""
from __future__ import annotations

import math

import numpy as np

CIRCULAR_95 = math.sqrt(-2.0 * math.log(0.05))  # 2.4477: a circular 2-D normal's 95 % radius per 1σ (√χ²₂(0.95))
_THETA = np.linspace(0.0, 2.0 * math.pi, 240, endpoint=False)
_COS2, _SIN2 = np.cos(_THETA) ** 2, np.sin(_THETA) ** 2


def _polar(a: float, b: float) -> np.ndarray:
    """The density's exponent per r² along each direction, for independent axes with σ a ≥ b > 0."""
    return _COS2 / a ** 2 + _SIN2 / b ** 2


def _inside(r: float, a: float, b: float, q: np.ndarray | None = None) -> float:
    """P(|e| < r) for independent axes with σ a ≥ b > 0 (polar integral of the density); ``q``:
    ``_polar(a, b)``, where the caller asks for many r."""
    q = _polar(a, b) if q is None else q
    # np.mean((1 - exp(-r²q/2)) / q), written out in place: the same operations, without the
    # temporaries (the bisection asks 24 times a tick)
    terms = np.multiply(q, -0.5 * r * r)
    np.exp(terms, out=terms)
    np.subtract(1.0, terms, out=terms)
    np.divide(terms, q, out=terms)
    return float(np.add.reduce(terms) / terms.size / (a * b))


def radius95(cov: np.ndarray, probability: float = 0.95) -> float:
    cov = np.asarray(cov, dtype=float)[:2, :2]
    eig = np.linalg.eigvalsh(0.5 * (cov + cov.T))
    a, b = math.sqrt(max(eig[1], 0.0)), math.sqrt(max(eig[0], 0.0))
    if a == 0.0:
        return 0.0
    b = max(b, a * 0.05)  # thinner than this: as a line (a slightly larger radius)
    if b / a > 0.999:
        return math.sqrt(-2.0 * math.log(1.0 - probability)) * a
    lo, hi = 0.0, 2.5 * a  # P(|e| < 2.5a) ≥ P(|e_major| < 2.5a) > 0.98
    q = _polar(a, b)  # once: every tick asks (the mission runner, the snapshot)
    for _ in range(24):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _inside(mid, a, b, q) < probability else (lo, mid)
    return hi


def ellipse95(cov_xx: float, cov_xy: float, cov_yy: float) -> tuple[float, float, float]:
    """Semi-axes of the 95 % ellipse of a 2-D normal and the major axis' angle (rad, ENU)."""
    mean, diff = (cov_xx + cov_yy) / 2.0, math.hypot((cov_xx - cov_yy) / 2.0, cov_xy)
    major, minor = max(mean + diff, 0.0), max(mean - diff, 0.0)
    angle = 0.5 * math.atan2(2.0 * cov_xy, cov_xx - cov_yy)
    return CIRCULAR_95 * math.sqrt(major), CIRCULAR_95 * math.sqrt(minor), angle


def point_covariance(P3: np.ndarray, yaw: float, forward: float, left: float) -> np.ndarray:
    """The 2×2 covariance of a body-fixed point (forward, left of the axle centre) from the
    (x, y, yaw) covariance: its heading error moves the point across the lever."""
    c, s = math.cos(yaw), math.sin(yaw)
    J = np.array([[1.0, 0.0, -s * forward - c * left], [0.0, 1.0, c * forward - s * left]])
    return J @ P3 @ J.T
