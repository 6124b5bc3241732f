"""HMR against gasfluxes' PUBLISHED values (its tests/testthat/test_gasfluxes.R): ID3 of fluxMeas
(f0 −0.1235197, κ 2.39558, φ 0.3831510) and ID125 (f0 0.0897374, SE 0.0504960, chosen by
kappa.max at f.detect 0.03, t.meas 1). nls stops at its own convergence tolerance, so agreement is
asked to a few parts in 10⁴, and our optimum must fit no worse than gasfluxes' own: its residual
sum of squares no larger than that at gasfluxes' parameters (for ID125, whose κ and φ are not
published, than the best any fit with gasfluxes' f0 can reach)."""
import numpy as np
import pytest
from scipy import optimize

from missionbot.flux import flux_of, hmr_fit
from test_flux import fluxmeas

NLS_REL = 1e-3  # κ of a 4-point series is flat near its optimum: nls (relative-offset tol 1e-5) stops ~5e-4 short


def _rss(series, phi, f0, kappa):
    h = series.volume / series.area
    return float(np.sum((series.c - (phi + f0 * np.exp(-kappa * series.t) / (-kappa * h))) ** 2))


def test_id3_hmr_as_published_by_gasfluxes():
    s = fluxmeas()["ID3"]
    fit = hmr_fit(s.t, s.c, s.volume, s.area)
    assert fit.f0 == pytest.approx(-0.123519676950121, rel=NLS_REL)
    assert fit.kappa == pytest.approx(2.39558096804163, rel=NLS_REL)
    assert fit.phi == pytest.approx(0.383150980920675, rel=NLS_REL)
    assert fit.f0_se == pytest.approx(0.398816657432394, rel=NLS_REL)
    published = _rss(s, 0.383150980920675, -0.123519676950121, 2.39558096804163)
    assert _rss(s, fit.phi, fit.f0, fit.kappa) <= published


def test_id125_hmr_as_published_by_gasfluxes():
    s = fluxmeas()["ID125"]
    record = flux_of(s, f_detect=0.03, t_meas=1.0)
    assert record.method == "HMR"
    assert record.flux == pytest.approx(0.0897373647534936, rel=NLS_REL)
    assert record.flux_se == pytest.approx(0.0504960367895039, rel=NLS_REL)
    h = s.volume / s.area

    def profile(log_kappa):  # the best φ for gasfluxes' f0 at this κ
        kappa = np.exp(log_kappa[0])
        shape = 0.0897373647534936 * np.exp(-kappa * s.t) / (-kappa * h)
        return s.c - shape - np.mean(s.c - shape)

    best = min((optimize.least_squares(profile, [k], xtol=1e-15, ftol=1e-15) for k in np.log([0.5, 1.5, 3, 6])),
               key=lambda r: r.cost)
    assert _rss(s, record.hmr_phi, record.hmr_f0, record.hmr_kappa) <= 2 * best.cost
