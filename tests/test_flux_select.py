"""goFlux-style best.flux selection (a separate step beside kappa.max), the automatic dead band
(goFlux's auto.deadband), and the running fit the adaptive closure and the console use."""
import numpy as np
import pytest

from missionbot.flux import (
    auto_dead_band, check_series, flux_of, hmr_fit, linear_fit, robust_fit, running_fit, select_best_flux,
)

T = np.arange(0, 301) / 3600.0  # 300 s at 1 Hz, hours


def _fits(c, h=0.2):
    return linear_fit(T, c, h), robust_fit(T, c, h), hmr_fit(T, c, h)


def test_best_flux_takes_hmr_for_a_clear_curve_and_linear_with_the_reason_otherwise():
    rng = np.random.default_rng(4)
    kappa, f0, h = 6.0, 200.0, 0.2
    curved = 400 + f0 / (kappa * h) * (1 - np.exp(-kappa * T)) + rng.normal(0, 0.05, len(T))
    best = select_best_flux(*_fits(curved), mdf=0.05, t_meas=T[-1])
    assert best.method == "HMR" and best.flux == pytest.approx(f0, rel=0.02) and best.reasons == ()
    line = 400 + 30.0 / h * T + rng.normal(0, 0.5, len(T))
    best = select_best_flux(*_fits(line), mdf=0.05, t_meas=T[-1])
    assert best.method == "linear" and best.reasons
    lin, rob, hmr = _fits(curved)
    assert "below MDF" in select_best_flux(lin, rob, hmr, mdf=1e6, t_meas=T[-1]).reasons
    assert "kappa >= kappa_max" in select_best_flux(lin, rob, hmr, mdf=1e3, t_meas=T[-1]).reasons
    record = flux_of(check_series("c", T, curved, h, 1.0), f_detect=1e6, mdf=0.05, selection="best.flux")
    assert record.selection == "best.flux" and record.method == "HMR"
    with pytest.raises(ValueError, match="MDF"):
        flux_of(check_series("c", T, curved, h, 1.0), f_detect=1.0, selection="best.flux")


def test_auto_dead_band_finds_where_the_chamber_air_arrives():
    rng = np.random.default_rng(5)
    t = np.arange(0, 200.0)
    c = np.where(t < 12, 335.0, 335.0 + 0.2 * (t - 12)) + rng.normal(0, 0.2, len(t))
    chosen = auto_dead_band(t, c, max_s=40)
    assert 10 <= chosen.seconds <= 16 and chosen.candidates == 41
    flat = auto_dead_band(t, 335 + rng.normal(0, 0.2, len(t)), max_s=40)
    assert flat.seconds <= 10  # noise alone does not push the start late


def test_running_fit_matches_ols_and_owns_up_to_autocorrelated_noise():
    rng = np.random.default_rng(6)
    c = 400 + 50 * T + rng.normal(0, 0.3, len(T))
    fit, ols = running_fit(T, c, 0.05, 0.25), linear_fit(T, c, 0.05, 0.25)
    assert fit.f0 == pytest.approx(ols.f0, rel=1e-9) and fit.se == pytest.approx(ols.f0_se, rel=1e-9)
    e = np.zeros(len(T))
    for i in range(1, len(T)):
        e[i] = 0.8 * e[i - 1] + rng.normal(0, 0.3)
    ar = running_fit(T, 400 + 50 * T + e, 0.05, 0.25)
    assert ar.rho == pytest.approx(0.8, abs=0.1) and ar.se_ar1 > 2.5 * ar.se
    assert running_fit(T[:2], c[:2], 0.05) is None
