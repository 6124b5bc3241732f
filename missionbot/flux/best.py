"""goFlux-style selection for high-frequency series (best.flux, Rheault et al. 2024): the
non-linear model (HMR) unless a criterion speaks against it, then the linear one.

Criteria against HMR: it did not fit; the g-factor |HMR f0 / linear f0| exceeds ``g_limit``; the
linear flux is below the minimum detectable flux (no curvature can be told from noise); κ is at or
above κ_max = |f_lin| / MDF / t_meas; its AICc is no better than the linear model's; its relative
standard error exceeds ``rel_se_limit`` where the linear one's does not. A separate step, as
gasfluxes' kappa.max: the fits are not touched."""
from __future__ import annotations

import math
from dataclasses import dataclass

from missionbot.flux.fits import LinearFit, RobustFit
from missionbot.flux.hmr import HmrFit
from missionbot.flux.select import HMR, LINEAR, ROBUST

G_LIMIT = 2.0  # goFlux's default g.limit
REL_SE_LIMIT = 0.5


@dataclass(frozen=True)
class BestFlux:
    flux: float | None
    flux_se: float | None
    method: str | None
    kappa_max: float | None
    reasons: tuple[str, ...]  # why the linear model was taken (empty when HMR was)


def select_best_flux(linear: LinearFit, robust: RobustFit, hmr: HmrFit, mdf: float, t_meas: float,
                     g_limit: float = G_LIMIT, rel_se_limit: float = REL_SE_LIMIT) -> BestFlux:
    """``mdf`` and ``t_meas`` in the fits' units. The linear model is OLS (goFlux's LM), robust
    linear where OLS failed."""
    if not linear.ok:
        if robust.ok:
            return BestFlux(robust.f0, robust.f0_se, ROBUST, None, ("linear failed",))
        return BestFlux(None, None, None, None, ("no model",))
    limit = abs(linear.f0) / mdf / t_meas if mdf > 0 and t_meas > 0 else math.inf
    reasons = []
    if not hmr.ok:
        reasons.append("HMR failed")
    else:
        if linear.f0 != 0 and abs(hmr.f0 / linear.f0) > g_limit:
            reasons.append("g-factor")
        if abs(linear.f0) < mdf:
            reasons.append("below MDF")
        if hmr.kappa >= limit:
            reasons.append("kappa >= kappa_max")
        if hmr.aicc is not None and linear.aicc is not None and hmr.aicc >= linear.aicc:
            reasons.append("AICc")
        rel_hmr = abs(hmr.f0_se / hmr.f0) if hmr.f0 else math.inf
        rel_lin = abs(linear.f0_se / linear.f0) if linear.f0 else math.inf
        if rel_hmr > rel_se_limit and rel_lin <= rel_se_limit:
            reasons.append("relative SE")
    if reasons:
        return BestFlux(linear.f0, linear.f0_se, LINEAR, limit, tuple(reasons))
    return BestFlux(hmr.f0, hmr.f0_se, HMR, limit, ())
