"""The independent soil and chamber (sim/soil.py): its truth is the soil's own pre-closure surface
flux, its curvature comes from diffusion and leakage (not from the HMR formula), and it reaches the
mission through the simulated analyzer's records (lag, AR(1) noise, water vapour)."""
import random

import numpy as np
import pytest

from missionbot.config.scenario import DiffusionSoilSpec, GasSpec
from missionbot.sim.soil import R, AnalyzerLine, SoilChamber
from missionbot.config.yamlsource import ConfigError



def _closure(flux, **spec):
    soil = SoilChamber(DiffusionSoilSpec(**spec), flux, 335.0, 0.2, 288.15, 101325.0, random.Random(1))
    soil.close()
    ppb = []
    for t in range(1, 601):
        soil.advance(t)
        ppb.append(soil.x * 1e9)
    return soil, np.array(ppb)


@pytest.mark.parametrize("flux", [-5.0, 20.0, 500.0])
def test_truth_is_the_pre_closure_surface_flux_and_the_first_rise_follows_it(flux):
    soil, ppb = _closure(flux, soil_spread=0.0, leak_per_s=0.0, warming_k=2.0, h2o_rise_ppm=0.0)
    assert soil.true_flux_ug == pytest.approx(flux, rel=1e-9)
    n_dry = 101325.0 * (1 - 0.0118) / (R * 288.15)
    expected = flux / 28.0134e6 / 3600 / (0.2 * n_dry) * 1e9  # ppb/s at closure
    assert (ppb[4] - 335.0) / 5.0 == pytest.approx(expected, rel=0.03)


def test_curvature_emerges_from_diffusion_and_grows_with_the_leak():
    def late_over_early(leak):
        _, ppb = _closure(100.0, soil_spread=0.0, leak_per_s=leak)
        return (ppb[-1] - ppb[-61]) / (ppb[59] - 335.0)
    tight, leaky = late_over_early(0.0), late_over_early(5e-4)
    assert 0.5 < tight < 0.99 and leaky < tight - 0.1


def test_the_line_lags_and_mixes_and_its_noise_is_ar1():
    line = AnalyzerLine(lag_s=8.0, tau_s=4.0, ar1=0.7, sigma=0.0, rng=random.Random(2))
    seen = []
    for k in range(0, 400):  # 10 Hz: a step of 10 ppb at 10 s
        t = k * 0.1
        line.push(t, 345.0 if t >= 10.0 else 335.0, 12000.0)
        seen.append(line.read(t)[0])
    assert seen[170] == pytest.approx(335.0)  # 17 s: still in the tubing
    assert seen[220] == pytest.approx(335.0 + 10 * (1 - np.exp(-4 / 4.0)), abs=0.2)  # 22 s: 4 s of mixing
    noisy = AnalyzerLine(0.0, 0.1, 0.7, 1.0, random.Random(3))
    e = []
    for t in range(3000):
        noisy.push(float(t), 0.0, 0.0)
        e.append(noisy.read(float(t))[0])
    e = np.array(e)
    assert np.corrcoef(e[:-1], e[1:])[0, 1] == pytest.approx(0.7, abs=0.05) and e.std() == pytest.approx(1.0, abs=0.1)


def test_scenario_key_soil_is_checked(tmp_path):
    from missionbot.config.scenario import load_scenario
    path = tmp_path / "s.yaml"
    path.write_text("gas:\n  soil: clay\n")
    with pytest.raises(ConfigError, match="soil"):
        load_scenario(path)
    path.write_text("gas: {soil: diffusion, diffusion: {leak_per_s: 0.0002, tubing_lag_s: 6}}\n")
    gas = load_scenario(path).gas
    assert gas.soil == "diffusion" and gas.diffusion.leak_per_s == 0.0002 and GasSpec().soil == "hmr"
