"""f_detect as gasfluxes computes it (zero-flux series simulated at the design, HMR's f0 where it
fits, else the linear one, the 97.5 % quantile), against the value its documentation gives for
its 4-point example; and the minimum detectable flux of Christiansen et al. 2015 / Nickerson."""
import math
import time

import numpy as np
import pytest

from missionbot.flux import detection_limit, f_detect, hmr_fit, linear_fit, mdf

# gasfluxes' selectfluxes example: 320 ppb ambient, GC 1σ 5 ppb, in mg N m⁻³ at 15 °C; four
# samples over 1 h, V = 0.52 m³, A = 1 m²; 1000 simulated series (set.seed(42)); "#0.03 mg N / m^2 / h"
C0 = 320 / 1000 * 28 * 273.15 / 22.4 / (273.15 + 15)
SD_GC = 5 / 1000 * 28 * 273.15 / 22.4 / (273.15 + 15)
T4 = [0, 1 / 3, 2 / 3, 1]


def test_f_detect_reproduces_gasfluxes_documented_example():
    value = f_detect(T4, SD_GC, 0.52, 1.0, n_sim=1000, seed=42)
    assert value == pytest.approx(0.030, rel=0.10)  # gasfluxes: 0.03 (R's own random numbers)
    # the closed-form linear quantile the mission used before is far too low for HMR's f0
    assert detection_limit(SD_GC, T4, 0.52, 1.0) < 0.02 < value


def test_f_detect_is_the_975_quantile_of_independent_zero_flux_fits():
    rng = np.random.default_rng(11)
    limit = f_detect(T4, SD_GC, 0.52, 1.0, n_sim=1000, seed=42)
    f0 = []
    for _ in range(1000):  # other random numbers, fitted here, not by f_detect
        c = C0 + rng.normal(0.0, SD_GC, 4)
        hmr = hmr_fit(T4, c, 0.52, 1.0)
        f0.append(hmr.f0 if hmr.ok else linear_fit(T4, c, 0.52, 1.0).f0)
    assert np.mean(np.array(f0) > limit) == pytest.approx(0.025, abs=0.012)


def test_f_detect_scales_with_noise_and_height_and_is_cached_per_design():
    t = np.arange(0, 120) / 3600.0
    first = time.perf_counter()
    a = f_detect(t, 1.0, 0.05, 0.25, n_sim=100)
    elapsed = time.perf_counter() - first
    again = time.perf_counter()
    b = f_detect(t + 5 / 3600, 2.0, 0.10, 0.25, n_sim=100)  # the same design later, twice the σ and V
    assert time.perf_counter() - again < elapsed / 10
    assert b == pytest.approx(4 * a, rel=1e-12)
    assert f_detect(t, 1.0, 0.05, 0.25, n_sim=100, statistic="abs") > a


def test_mdf_christiansen_with_nickerson_sqrt_n():
    t = np.arange(0, 301) / 3600.0  # 300 s at 1 Hz
    sigma = 0.474  # 0.4 ppb at 15 °C as µg N m⁻³
    assert mdf(t, sigma, 0.05, 0.25) == pytest.approx(sigma / (300 / 3600 * math.sqrt(301)) * 0.2, rel=1e-12)
    with pytest.raises(ValueError):
        mdf([1.0, 1.0], sigma, 0.05)
