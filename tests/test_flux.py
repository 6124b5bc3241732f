"""Flux numerics against gasfluxes' own published results (its tests and documentation), the
detection limit against a simulation, and the checks a data set needs."""
import csv
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from missionbot.flux import (
    SeriesError, check_series, detection_limit, flux_of, hmr_fit, linear_fit, ppb_to_ug_n_per_m3, robust_fit,
)
from missionbot.flux.chamber import ChamberSetup, chamber_series

DATA = Path(__file__).parent / "data" / "gasfluxes-fluxmeas.csv"
T4 = [0, 1 / 3, 2 / 3, 1]
# nls stops at its own convergence tolerance; our optimum has the lower residual sum of squares and
# lies within a few parts per million of gasfluxes' published κ and f0
HMR_REL = 2e-5


def fluxmeas() -> dict:
    series = defaultdict(list)
    with DATA.open() as f:
        for row in csv.DictReader(f, delimiter=";"):
            series[row["ID"]].append(row)
    return {k: check_series(k, [float(r["time"]) for r in rows], [float(r["C"]) for r in rows],
                            [float(r["V"]) for r in rows], [float(r["A"]) for r in rows])
            for k, rows in series.items()}


def test_lin_fit_reproduces_gasfluxes():
    fit = linear_fit(T4, [320, 341, 352, 359], 0.3, 1)
    assert fit.f0 == pytest.approx(11.52, rel=1e-9)
    assert fit.f0_se == pytest.approx(2.02849698052524, rel=1e-9)
    assert fit.f0_p == pytest.approx(0.0296345042190038, rel=1e-9)
    assert fit.c0 == pytest.approx(323.8) and fit.r == pytest.approx(0.970365495780996, rel=1e-9)
    assert fit.aic == pytest.approx(27.5179162394956, rel=1e-9) and fit.aicc == float("inf")
    assert fit.rse == pytest.approx(5.03984126734168, rel=1e-9)
    assert linear_fit(T4, [320, 330, 340, 350], 0.3).diagnostics.startswith("essentially perfect fit")


def test_rlin_fit_reproduces_mass_rlm_through_gasfluxes():
    fit = robust_fit(T4, [320, 341, 352, 359], 0.3)
    assert (fit.f0, fit.f0_se) == (pytest.approx(11.52), pytest.approx(2.02849698052524, rel=1e-6))
    assert fit.weights == (1, 1, 1, 1)
    outlier = robust_fit(T4, [320, 400, 352, 359], 0.3)
    assert outlier.f0 == pytest.approx(10.3651999807438, rel=1e-9)
    assert outlier.f0_se == pytest.approx(7.74617801784988, rel=1e-9)
    assert outlier.c0 == pytest.approx(328.932444530028, rel=1e-9)
    assert outlier.weights == pytest.approx((1, 0.224712479154538, 1, 1), rel=1e-9)
    exact = robust_fit(T4, [320, 330, 340, 350], 0.3)
    assert exact.f0 == pytest.approx(9.0) and exact.f0_se == pytest.approx(0.0, abs=1e-10)
    assert robust_fit([0, 1, 2], [1, 2, 3], 1).f0 is None  # gasfluxes: more than 3 points


def test_hmr_fit_reproduces_gasfluxes():
    t = [0, 1 / 3, 2 / 3, 1, 1.2, 1.3]
    fit = hmr_fit(t, [320, 341, 352, 359, 360, 360], 0.3, 1)
    assert fit.diagnostics == ""
    assert fit.f0 == pytest.approx(26.1229339419655, rel=HMR_REL)
    assert fit.f0_se == pytest.approx(1.60625294868361, rel=HMR_REL)
    assert fit.f0_p == pytest.approx(0.000505786166225468, rel=HMR_REL)
    assert fit.kappa == pytest.approx(1.97015450227329, rel=HMR_REL)
    assert fit.phi == pytest.approx(364.122024254071, rel=1e-7)
    assert fit.aic == pytest.approx(17.4284243644314, rel=1e-9) and fit.aicc == pytest.approx(57.4284243644314)
    assert fit.rse == pytest.approx(0.750764759562218, rel=1e-9)
    # the two failures of gasfluxes' test: a spike (singular gradient) and an exact line (κ → 0)
    assert hmr_fit(t, [320, 500, 352, 359, 360, 360], 0.3).f0 is None
    line = hmr_fit(T4, [320, 330, 340, 350], 0.3)
    assert line.f0 is None and line.diagnostics


def test_five_fluxmeas_series_as_gasfluxes():
    series = fluxmeas()
    linear = [0.0555669866740785, -0.0611626095687461, -0.0428897148924301, -0.0111793261413552, 0.041840210297243]
    linear_se = [0.028697055158409, 0.0263636317002555, 0.0425127107690505, 0.0599487242659592, 0.00840546056899412]
    robust = [0.0555669866740785, -0.0611626095687461, -0.0303109387388622, 0.00681856647255265, 0.041840210297243]
    robust_se = [0.028697055158409, 0.0263636317002555, 0.0153424660030732, 0.0204971767735417, 0.00840546056899412]
    for i, name in enumerate(["ID1", "ID2", "ID3", "ID4", "ID5"]):
        s = series[name]
        lin, rob, hmr = linear_fit(s.t, s.c, s.volume, s.area), robust_fit(s.t, s.c, s.volume, s.area), \
            hmr_fit(s.t, s.c, s.volume, s.area)
        assert lin.f0 == pytest.approx(linear[i], rel=1e-8) and lin.f0_se == pytest.approx(linear_se[i], rel=1e-8)
        assert rob.f0 == pytest.approx(robust[i], rel=1e-6) and rob.f0_se == pytest.approx(robust_se[i], rel=1e-6)
        if name in ("ID1", "ID2", "ID4"):
            assert hmr.f0 is None, name  # gasfluxes: no HMR fit
    id3 = series["ID3"]
    hmr = hmr_fit(id3.t, id3.c, id3.volume, id3.area)
    assert hmr.f0 == pytest.approx(-0.123566162944742, rel=HMR_REL)
    assert hmr.kappa == pytest.approx(2.39686189586586, rel=HMR_REL)
    assert hmr.f0_se == pytest.approx(0.39896371493858, rel=1e-4)
    assert robust_fit(id3.t, id3.c, id3.volume).weights[2] == pytest.approx(0.16, abs=0.005)


def test_kappa_max_selection_as_gasfluxes():
    series = fluxmeas()
    expected = {"ID123": (0.0172439680316337, 0.00780091069252072, "linear", 0.574798934387791),
                "ID124": (0.028023512795377, 0.00651602824427401, "robust linear", 0.934117093179233),
                "ID125": (0.0897212054757933, 0.0504900608228271, "HMR", 2.69886766312187),
                "ID126": (0.0498932647404164, 0.00822058452534422, "robust linear", 1.66310882468055)}
    for name, (flux, se, method, kmax) in expected.items():
        record = flux_of(series[name], f_detect=0.03, t_meas=1.0)
        assert record.method == method, name
        assert record.flux == pytest.approx(flux, rel=HMR_REL) and record.flux_se == pytest.approx(se, rel=HMR_REL)
        assert record.kappa_max == pytest.approx(kmax, rel=1e-9)
    assert "too_few_points" in flux_of(series["ID123"], 0.03, 1.0).flags


def test_ppb_to_mass_concentration_by_the_ideal_gas_law():
    # 1 ppb N2O at 101325 Pa, 288.15 K: 1e-9 · p/(RT) mol/m³ · 28.0134 g/mol = 1.1848 µg N/m³
    assert ppb_to_ug_n_per_m3(1.0, 101325.0, 288.15) == pytest.approx(1.18479, rel=1e-4)
    assert ppb_to_ug_n_per_m3(1.0, 50662.5, 288.15) == pytest.approx(1.18479 / 2, rel=1e-4)
    with pytest.raises(ValueError):
        ppb_to_ug_n_per_m3(1.0, 0.0, 288.15)


def test_detection_limit_is_the_975_quantile_of_zero_flux_fits():
    rng = np.random.default_rng(3)
    t = np.arange(0, 121) / 3600.0
    sigma = ppb_to_ug_n_per_m3(0.4, 101325.0, 288.15)
    f_detect = detection_limit(sigma, t, 0.05, 0.25)
    fluxes = [linear_fit(t, 400 + rng.normal(0, sigma, len(t)), 0.05, 0.25).f0 for _ in range(4000)]
    assert np.mean(np.array(fluxes) > f_detect) == pytest.approx(0.025, abs=0.008)


@pytest.mark.parametrize("t, c, v, reason", [
    ([0, 1], [1, 2], 1, "at least 3"),
    ([0, 1, 1, 2], [1, 2, 3, 4], 1, "duplicated times"),
    ([-1, 0, 1], [1, 2, 3], 1, "negative times"),
    ([0, 2, 1], [1, 2, 3], 1, "not increasing"),
    ([0, 1, 2], [1, 2, 3], [1, 1, 2], "V not constant"),
    ([0, 1, 2], [1, float("nan"), 3], 1, "non-finite"),
    ([0, 1, 2], ["1", "x", "3"], 1, "non-numeric"),
])
def test_bad_series_are_refused_with_the_reason(t, c, v, reason):
    with pytest.raises(SeriesError, match=reason):
        check_series("s", t, c, v, 1.0)


def test_chamber_series_cuts_the_dead_band_and_flags_what_it_drops():
    seconds = 1000.0 + np.arange(0, 60.0)
    ppb = 340 + 0.05 * np.arange(60.0)
    healthy = np.ones(60, bool)
    healthy[20] = False
    ppb[30] = 20000.0
    keep = np.ones(60, bool)
    keep[40:50] = False  # ten seconds missing
    setup = ChamberSetup(0.05, 0.25, dead_band_s=5.0)
    s = chamber_series("p", seconds[keep], ppb[keep], healthy[keep], 1000.0, setup)
    assert s.t[0] == pytest.approx(5 / 3600) and len(s.t) == 60 - 10 - 5 - 2
    assert set(s.flags) == {"diag", "saturated", "gap"}
    record = flux_of(s, f_detect=1.0)
    # slope 0.05 ppb/s = 180 ppb/h → 213.3 µg N m⁻³ h⁻¹, times V/A 0.2 m
    assert record.linear_f0 == pytest.approx(180 * 1.18479 * 0.2, rel=1e-3)
