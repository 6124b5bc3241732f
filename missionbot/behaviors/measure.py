"""A measurement's gas series and its flux: the analyzer's records from chamber-down confirmed to
the end of the measurement, fitted at the end (linear, robust linear, HMR, kappa.max selection)."""
from __future__ import annotations

import logging
import math
import statistics
from dataclasses import dataclass, field

from missionbot.config.robot import ChamberConfig, GasConfig
from missionbot.messages import GasReading

logger = logging.getLogger(__name__)

UNITS = "ug N2O-N m-2 h-1"


@dataclass(frozen=True)
class Sample:
    t: float  # loop time
    time: float  # instrument time
    diag: int
    value: float  # the measured gas, ppb
    ok: bool
    h2o: float = math.nan  # the analyzer's H2O, ppm (its N2O is a dry mole fraction)


def sample_of(reading: GasReading, gas: str) -> Sample:
    return Sample(reading.t, reading.time, reading.diag, reading.values.get(gas, math.nan), reading.ok,
                  reading.values.get("H2O", math.nan))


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
    dead_band_s: float | None = None  # the one used (chosen, where auto)
    mdf: float | None = None
    f_detect: float | None = None
    h2o_fraction: float | None = None  # the headspace's water vapour the dry-air term used


def instrument_seconds(samples: list[Sample]) -> list[float]:
    """The samples' instrument times on the loop clock by one offset (the median of the driver's
    mapping over the series): their spacing is the analyzer's own, whatever the serial line did."""
    if not samples:
        return []
    offsets = sorted(s.t - s.time for s in samples)
    offset = offsets[len(offsets) // 2]
    return [s.time + offset for s in samples]


def choose_dead_band(seconds, samples: list[Sample], start_t: float, chamber: ChamberConfig,
                     dead_band: float | str | None = None) -> tuple[float, bool]:
    """(seconds after t = 0 not used, whether it was chosen from the data)."""
    from missionbot.flux.deadband import auto_dead_band

    setting = chamber.dead_band_s if dead_band is None else dead_band
    if setting != "auto":
        return float(setting), False
    pairs = [(t - start_t, s.value) for t, s in zip(seconds, samples) if s.ok and t >= start_t]
    chosen = auto_dead_band([p[0] for p in pairs], [p[1] for p in pairs], chamber.dead_band_max_s)
    return chosen.seconds, True


def headspace_h2o(seconds, samples: list[Sample], start_s: float, first: int = 10) -> float | None:
    """Water vapour at the start of the fitted series (mole fraction), from the analyzer's H2O."""
    values = [s.h2o for t, s in zip(seconds, samples) if t >= start_s and math.isfinite(s.h2o)][:first]
    return float(statistics.median(values)) * 1e-6 if values else None


def running_flux(samples: list[Sample], closure_t: float, chamber: ChamberConfig) -> tuple[float, float] | None:
    """(flux, se) of the line through the closure so far (µg N m⁻² h⁻¹), after the tubing lag and
    the dead band (for ``auto``, its search window's worst case is not waited for: 10 s)."""
    from missionbot.flux.running import running_fit
    from missionbot.flux.units import ppb_to_ug_n_per_m3

    seconds = instrument_seconds(samples)
    band = 10.0 if chamber.dead_band_s == "auto" else float(chamber.dead_band_s)
    start = closure_t + chamber.tubing_lag_s + band
    pairs = [(t - start, s.value) for t, s in zip(seconds, samples) if s.ok and t >= start]
    if len(pairs) < 10:
        return None
    per_ppb = float(ppb_to_ug_n_per_m3(1.0, chamber.air_pressure_kpa * 1e3, chamber.air_temperature_c + 273.15))
    fit = running_fit([p[0] / 3600.0 for p in pairs], [p[1] * per_ppb for p in pairs], chamber.volume_m3,
                      chamber.area_m2)
    return None if fit is None else (fit.f0, fit.se_ar1)


def compute_flux(samples: list[Sample], closure_t: float, chamber: ChamberConfig, gas: GasConfig,
                 series_id: str, selection: str = "kappa.max", dead_band: float | str | None = None,
                 method: str = "auto") -> FluxResult:
    """t = 0 is the seal (``closure_t``) plus the tubing lag; the dead band after it is the
    chamber's setting (or ``dead_band``), chosen from the data where ``auto``."""
    from missionbot.flux import SeriesError, f_detect, flux_of, mdf
    from missionbot.flux.chamber import ChamberSetup, chamber_series, ppb_sigma_to_concentration
    from missionbot.flux.units import ppb_to_ug_n_per_m3

    seconds = instrument_seconds(samples)
    start_t = closure_t + chamber.tubing_lag_s
    band, chosen = choose_dead_band(seconds, samples, start_t, chamber, dead_band)
    h2o = headspace_h2o(seconds, samples, start_t + band)
    setup = ChamberSetup(chamber.volume_m3, chamber.area_m2, chamber.air_pressure_kpa * 1e3,
                         chamber.air_temperature_c + 273.15, band, h2o_fraction=h2o or 0.0)
    extra = ("dead_band_auto",) if chosen else ()
    try:
        series = chamber_series(series_id, seconds, [s.value for s in samples],
                                [s.ok for s in samples], start_t, setup)
    except SeriesError as exc:
        logger.warning("%s: no flux: %s", series_id, exc)
        return FluxResult(None, None, None, 0, None, ("no_flux",) + extra, error=str(exc), dead_band_s=band)
    sigma = ppb_sigma_to_concentration(gas.precision_ppb, setup)
    limit = f_detect(series.t, sigma, setup.volume_m3, setup.area_m2, n_sim=gas.detect_simulations)
    detectable = mdf(series.t, sigma, setup.volume_m3, setup.area_m2)
    record = flux_of(series, limit, method=method, mdf=detectable, selection=selection)
    per_ppb = float(ppb_to_ug_n_per_m3(1.0, setup.pressure_pa, setup.temperature_k)) * (1.0 - setup.h2o_fraction)
    fitted = record.fitted(series.t, setup.volume_m3, setup.area_m2)
    curve = {"closure_t_s": round(start_t, 3), "t_s": [round(t * 3600.0, 2) for t in series.t],
             "ppb": [round(c / per_ppb, 4) for c in series.c],
             "fit_ppb": None if fitted is None else [round(c / per_ppb, 4) for c in fitted]}
    flags = tuple(record.flags) + extra + (() if record.method else ("no_flux",))
    return FluxResult(record.flux, record.flux_se, record.method, record.n, record.linear_r, flags,
                      record.as_json(), None, curve, band, detectable, limit, h2o)
