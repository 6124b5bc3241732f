"""The HMR model (Pedersen et al. 2010), gasfluxes' HMR.fit:

    C(t) = φ + f0 · e^(−κt) / (−κ · V/A),   κ = e^k > 0

fitted as a partially linear least-squares problem (Golub–Pereyra variable projection): for each
k, φ and f0 are linear and solved exactly; only k is searched, from gasfluxes' start k = log(1.5)
(time in hours). Standard errors from the full Jacobian at the optimum, as R's summary.nls."""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from missionbot.flux.fits import _as_arrays, gaussian_aic

logger = logging.getLogger(__name__)

K_START = math.log(1.5)  # gasfluxes' default: κ = 1.5 per hour
# κ·(closure time) beyond these is a curve the data cannot tell from a step or from a line:
# nls reports "singular gradient" or produces infinities there; so do we
MIN_KAPPA_T, MAX_KAPPA_T = 1e-7, 1e4
MAX_CONDITION = 1e13


@dataclass(frozen=True)
class HmrFit:
    f0: float | None
    f0_se: float | None
    f0_p: float | None
    kappa: float | None
    phi: float | None
    aic: float | None
    aicc: float | None
    rse: float | None
    diagnostics: str = ""

    @property
    def ok(self) -> bool:
        return self.f0 is not None and math.isfinite(self.f0)

    def predict(self, t, volume: float, area: float = 1.0) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return self.phi + self.f0 * np.exp(-self.kappa * t) / (-self.kappa * volume / area)


FAILED = dict(f0=None, f0_se=None, f0_p=None, kappa=None, phi=None, aic=None, aicc=None, rse=None)


def _column(k: float, t: np.ndarray, h: float) -> np.ndarray:
    kappa = math.exp(k)
    return np.exp(-kappa * t) / (-kappa * h)


def _projected(k: float, t: np.ndarray, c: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    x = np.column_stack([np.ones_like(t), _column(k, t, h)])
    beta = np.linalg.lstsq(x, c, rcond=None)[0]
    return beta, c - x @ beta


def hmr_fit(t, c, volume: float, area: float = 1.0, k: float = K_START, maxiter: int = 100) -> HmrFit:
    """At least 4 points, as gasfluxes. A fit that fails says why in ``diagnostics``."""
    try:
        t, c = _as_arrays(t, c, 4)
        n = len(t)
        span = float(np.ptp(t))
        h = volume / area
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            solution = optimize.least_squares(
                lambda kk: _projected(float(kk[0]), t, c, h)[1], x0=[k], method="lm",
                xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=maxiter * 20)
            k_hat = float(solution.x[0])
            kappa = math.exp(k_hat) if k_hat < 700 else math.inf
            if not MIN_KAPPA_T < kappa * span < MAX_KAPPA_T:
                raise ValueError("singular gradient" if kappa * span >= MAX_KAPPA_T else
                                 "Missing value or an infinity produced when evaluating the model")
            (phi, f0), resid = _projected(k_hat, t, c, h)
            column = _column(k_hat, t, h)
            d_column = np.exp(-kappa * t) * (kappa * t + 1.0) / (kappa * h)
            jac = np.column_stack([f0 * d_column, np.ones(n), column])
            if not np.all(np.isfinite(jac)) or np.linalg.cond(jac) > MAX_CONDITION:
                raise ValueError("singular gradient")
        rss = float(np.sum(resid ** 2))
        dof = n - 3
        sigma2 = rss / dof
        cov = sigma2 * np.linalg.inv(jac.T @ jac)
        se = math.sqrt(cov[2, 2])
        p = float(2.0 * stats.t.sf(abs(f0 / se), dof)) if se > 0 else 0.0
        if p > 1.0 - 2.0 ** -53:
            raise ValueError("Dubious fit (extreme standard error)")
        aic, aicc = gaussian_aic(rss, n, 3)
        return HmrFit(float(f0), se, p, kappa, float(phi), aic, aicc, math.sqrt(sigma2), "")
    except (ValueError, np.linalg.LinAlgError, OverflowError) as exc:
        return HmrFit(**FAILED, diagnostics=str(exc))
