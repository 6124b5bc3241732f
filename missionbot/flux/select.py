"""Selecting the flux: gasfluxes' selectfluxes(select = "kappa.max") (Hüppi et al. 2018), and
the detection limit it needs."""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from missionbot.flux.fits import LinearFit, RobustFit
from missionbot.flux.hmr import HmrFit

logger = logging.getLogger(__name__)

LINEAR, ROBUST, HMR = "linear", "robust linear", "HMR"  # gasfluxes' method names


@dataclass(frozen=True)
class Selection:
    flux: float | None
    flux_se: float | None
    method: str | None  # None: no model could be fitted
    kappa_max: float | None


def kappa_max(f_linear: float, f_detect: float, t_meas: float) -> float:
    """κ_max = f_lin / f_detect / t_meas, with the linear flux's sign, exactly as gasfluxes: a
    negative linear flux gives a negative κ_max, so HMR is never chosen for an uptake."""
    return f_linear / f_detect / t_meas


def select_kappa_max(linear: LinearFit, robust: RobustFit, hmr: HmrFit, f_detect: float,
                     t_meas: float) -> Selection:
    """Robust linear by default; linear where the robust fit failed; HMR where it fitted, the
    default was robust linear and κ < κ_max."""
    if f_detect <= 0 or t_meas <= 0:
        raise ValueError("f_detect and t_meas must be positive")
    limit = kappa_max(linear.f0, f_detect, t_meas) if linear.ok else None
    if robust.ok:
        if hmr.ok and limit is not None and hmr.kappa < limit:
            return Selection(hmr.f0, hmr.f0_se, HMR, limit)
        return Selection(robust.f0, robust.f0_se, ROBUST, limit)
    if linear.ok:
        return Selection(linear.f0, linear.f0_se, LINEAR, limit)
    return Selection(None, None, None, limit)


def detection_limit(sigma_c: float, t, volume: float, area: float = 1.0, confidence: float = 0.975) -> float:
    """The smallest flux a chamber tells from zero: the one-sided ``confidence`` quantile of the
    linear flux estimated from pure noise of 1σ ``sigma_c`` (concentration units) at the sample
    times ``t`` — what gasfluxes' example gets by simulating zero-flux series, in closed form."""
    t = np.asarray(t, dtype=float)
    n = len(t)
    spread = float(np.sum((t - t.mean()) ** 2))
    if n < 3 or spread == 0:
        raise ValueError("a detection limit needs at least 3 distinct times")
    return float(stats.t.ppf(confidence, n - 2)) * sigma_c * (volume / area) / math.sqrt(spread)
