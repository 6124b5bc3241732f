"""A closed-chamber series from analyzer samples: the dead band after closure cut, unhealthy and
impossible samples dropped and flagged, gaps flagged, ppb converted to mass concentration and
seconds to hours (gasfluxes' units: f0 then comes out per hour)."""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from missionbot.flux.series import Series, check_series
from missionbot.flux.units import ppb_to_ug_n_per_m3

logger = logging.getLogger(__name__)

GAP_FACTOR = 3.0  # a step longer than this many median sample intervals is a gap


@dataclass(frozen=True)
class ChamberSetup:
    volume_m3: float
    area_m2: float
    pressure_pa: float = 101325.0  # of the chamber air (not the analyzer's cavity)
    temperature_k: float = 288.15
    dead_band_s: float = 0.0  # after closure: mixing, pressure pulse of the lowering
    saturation_ppb: float = 10000.0  # above this the analyzer is out of its range
    h2o_fraction: float = 0.0  # water vapour of the headspace (mole fraction): the analyzer's N2O is per dry air


def chamber_series(series_id: str, seconds, ppb, healthy, closure_s: float, setup: ChamberSetup) -> Series:
    """``seconds`` on any clock that ``closure_s`` shares; ``healthy`` per sample (DIAG = 0 and a
    finite value). Raises SeriesError where no flux can be computed."""
    seconds = np.asarray(seconds, dtype=float)
    ppb = np.asarray(ppb, dtype=float)
    healthy = np.asarray(healthy, dtype=bool)
    flags = []
    keep = seconds - closure_s >= setup.dead_band_s
    unhealthy = keep & ~healthy
    if unhealthy.any():
        flags.append("diag")
    keep &= healthy
    with np.errstate(invalid="ignore"):
        negative = keep & (ppb < 0)
        saturated = keep & (ppb >= setup.saturation_ppb)
    if negative.any():
        flags.append("negative")
    if saturated.any():
        flags.append("saturated")
    keep &= ~negative & ~saturated
    t_s = seconds[keep] - closure_s
    if len(t_s) > 2:
        steps = np.diff(t_s)
        if steps.max() > GAP_FACTOR * float(np.median(steps)):
            flags.append("gap")
    c = ppb_to_ug_n_per_m3(ppb[keep], setup.pressure_pa, setup.temperature_k) * (1.0 - setup.h2o_fraction)
    return check_series(series_id, t_s / 3600.0, c, setup.volume_m3, setup.area_m2, flags)


def ppb_sigma_to_concentration(sigma_ppb: float, setup: ChamberSetup) -> float:
    return float(ppb_to_ug_n_per_m3(sigma_ppb, setup.pressure_pa, setup.temperature_k)) * (1.0 - setup.h2o_fraction)
