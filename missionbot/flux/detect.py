"""Detection limits of a chamber design.

``f_detect``: gasfluxes' way (the example of ``selectfluxes``): simulate zero-flux series at the
design's own sample times and precision, fit HMR (its f0 where it fits) else the linear model,
and take the 97.5 % quantile of f0. The simulation is done once per design with unit noise and
unit V/A — both scale f0 exactly — and cached; ``statistic="abs"`` takes the quantile of |f0|
instead (a two-sided limit, for uptakes as well).

``mdf``: the minimum detectable flux of Christiansen et al. (2015) with Nickerson's (2016) √n:
MDF = σ / (t_c · √n) · V/A, σ the analyzer precision as a concentration."""
from __future__ import annotations

import functools
import logging
import math

import numpy as np

from missionbot.flux.fits import linear_fit
from missionbot.flux.hmr import hmr_fit

logger = logging.getLogger(__name__)

N_SIMULATIONS = 1000  # as gasfluxes' example
DESIGN_DIGITS = 3  # sample times (as fractions of the span) rounded to this for the cache


def _zero_flux_f0(t: np.ndarray, n_sim: int, seed: int) -> np.ndarray:
    """f0 of ``n_sim`` zero-flux series of unit noise at times ``t`` (V/A = 1)."""
    rng = np.random.default_rng(seed)
    out = np.empty(n_sim)
    for i in range(n_sim):
        c = rng.normal(0.0, 1.0, len(t))
        hmr = hmr_fit(t, c, 1.0)
        out[i] = hmr.f0 if hmr.ok else linear_fit(t, c, 1.0).f0
    return out


@functools.lru_cache(maxsize=256)
def _unit_quantile(design: tuple[float, ...], n_sim: int, seed: int, quantile: float, statistic: str) -> float:
    f0 = _zero_flux_f0(np.asarray(design), n_sim, seed)
    f0 = np.abs(f0) if statistic == "abs" else f0
    return float(np.quantile(f0[np.isfinite(f0)], quantile))


def f_detect(t, sigma_c: float, volume: float, area: float = 1.0, n_sim: int = N_SIMULATIONS,
             quantile: float = 0.975, seed: int = 42, statistic: str = "f0") -> float:
    """gasfluxes' detection limit for the sample times ``t`` (any unit: f0 comes per that unit)
    and noise ``sigma_c`` (concentration, 1σ). Cached per design: times as fractions of their span."""
    t = np.asarray(t, dtype=float)
    if len(t) < 3 or np.ptp(t) == 0:
        raise ValueError("a detection limit needs at least 3 distinct times")
    if statistic not in ("f0", "abs"):
        raise ValueError("statistic must be 'f0' (gasfluxes) or 'abs'")
    span = float(np.ptp(t))
    design = tuple(np.round((t - t.min()) / span, DESIGN_DIGITS).tolist())
    # unit span, unit noise, unit V/A; f0 scales as σ · (V/A) / span
    return _unit_quantile(design, n_sim, seed, quantile, statistic) * sigma_c * (volume / area) / span


def mdf(t, sigma_c: float, volume: float, area: float = 1.0) -> float:
    """Christiansen et al. (2015) with Nickerson's √n: σ / (t_c · √n) · V/A, t_c the closure span."""
    t = np.asarray(t, dtype=float)
    if len(t) < 2 or np.ptp(t) == 0:
        raise ValueError("an MDF needs at least 2 distinct times")
    return sigma_c / (float(np.ptp(t)) * math.sqrt(len(t))) * (volume / area)
