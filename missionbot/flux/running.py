"""The running fit of a closure in progress: ordinary least squares in closed form, cheap enough
to call every second (the adaptive closure's stopping rule and the operator's live view). A 1 Hz
analyzer's noise is autocorrelated, and the iid standard error then flatters the slope; the
stopping rule uses ``se_ar1``, inflated by the residuals' own lag-1 autocorrelation."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RunningFit:
    f0: float  # slope · V/A, in the input's units per time unit
    se: float
    c0: float  # the line at t = 0
    n: int
    rho: float = 0.0  # lag-1 autocorrelation of the residuals
    se_ar1: float = 0.0  # se inflated for AR(1) residuals, √((1 + ρ)/(1 − ρ)): what a stopping rule may trust


def running_fit(t, c, volume: float, area: float = 1.0) -> RunningFit | None:
    """None until at least 3 distinct times."""
    t, c = np.asarray(t, dtype=float), np.asarray(c, dtype=float)
    keep = np.isfinite(t) & np.isfinite(c)
    t, c = t[keep], c[keep]
    n = len(t)
    if n < 3:
        return None
    tm, cm = t.mean(), c.mean()
    sxx = float(np.sum((t - tm) ** 2))
    if sxx == 0:
        return None
    slope = float(np.sum((t - tm) * (c - cm))) / sxx
    intercept = cm - slope * tm
    resid = c - intercept - slope * t
    rss = float(np.sum(resid ** 2))
    h = volume / area
    se = math.sqrt(rss / (n - 2) / sxx) * h
    rho = float(np.sum(resid[1:] * resid[:-1]) / rss) if rss > 0 and n > 3 else 0.0
    rho = min(max(rho, 0.0), 0.95)  # negative autocorrelation is not credited
    return RunningFit(slope * h, se, float(intercept), n, rho, se * math.sqrt((1.0 + rho) / (1.0 - rho)))
