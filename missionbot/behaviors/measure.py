"""A measurement's gas series and its flux: the analyzer's records from chamber-down confirmed to
the end of the measurement, fitted at the end (linear, robust linear, HMR, kappa.max selection)."""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

from ..config import ChamberConfig, GasConfig
from ..messages import GasReading

logger = logging.getLogger(__name__)

UNITS = "ug N2O-N m-2 h-1"


@dataclass(frozen=True)
class Sample:
    t: float  # loop time
    time: float  # instrument time
    diag: int
    value: float  # the measured gas, ppb
    ok: bool


def sample_of(reading: GasReading, gas: str) -> Sample:
    return Sample(reading.t, reading.time, reading.diag, reading.values.get(gas, math.nan), reading.ok)


@dataclass(frozen=True)
class FluxResult:
    value: float | None
    se: float | None
    method: str | None
    n: int
    r: float | None
    flags: tuple[str, ...]
    record: dict | None = None  # the flux/ record of every model (None when nothing could be fitted)
    error: str | None = None
    curve: dict = field(default_factory=dict)  # t_s, ppb and the selected fit's ppb, for the report


def instrument_seconds(samples: list[Sample]) -> list[float]:
    """The samples' instrument times on the loop clock by one offset (the median of the driver's
    mapping over the series): their spacing is the analyzer's own, whatever the serial line did."""
    if not samples:
        return []
    offsets = sorted(s.t - s.time for s in samples)
    offset = offsets[len(offsets) // 2]
    return [s.time + offset for s in samples]


def compute_flux(samples: list[Sample], closure_t: float, chamber: ChamberConfig, gas: GasConfig,
                 series_id: str) -> FluxResult:
    from ..flux import SeriesError, f_detect, flux_of, mdf
    from ..flux.chamber import ChamberSetup, chamber_series, ppb_sigma_to_concentration
    from ..flux.units import ppb_to_ug_n_per_m3

    setup = ChamberSetup(chamber.volume_m3, chamber.area_m2, chamber.air_pressure_kpa * 1e3,
                         chamber.air_temperature_c + 273.15, chamber.dead_band_s)
    try:
        series = chamber_series(series_id, instrument_seconds(samples), [s.value for s in samples],
                                [s.ok for s in samples], closure_t, setup)
    except SeriesError as exc:
        logger.warning("%s: no flux: %s", series_id, exc)
        return FluxResult(None, None, None, 0, None, ("no_flux",), error=str(exc))
    sigma = ppb_sigma_to_concentration(gas.precision_ppb, setup)
    limit = f_detect(series.t, sigma, setup.volume_m3, setup.area_m2, n_sim=gas.detect_simulations)
    record = flux_of(series, limit, mdf=mdf(series.t, sigma, setup.volume_m3, setup.area_m2))
    per_ppb = float(ppb_to_ug_n_per_m3(1.0, setup.pressure_pa, setup.temperature_k))
    fitted = record.fitted(series.t, setup.volume_m3, setup.area_m2)
    curve = {"closure_t_s": round(closure_t, 3), "t_s": [round(t * 3600.0, 2) for t in series.t], "ppb": [round(c / per_ppb, 4) for c in series.c],
             "fit_ppb": None if fitted is None else [round(c / per_ppb, 4) for c in fitted]}
    flags = tuple(record.flags) + (() if record.method else ("no_flux",))
    return FluxResult(record.flux, record.flux_se, record.method, record.n, record.linear_r, flags,
                      record.as_json(), None, curve)
