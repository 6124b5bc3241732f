"""An independent soil and chamber: what the analyzer's air really does while a chamber is down.

Not the model the flux code fits. A 1-D column of soil air (finite volumes, backward Euler):

    ε ∂c/∂t = ∂/∂z (D_s ∂c/∂z) + P(z),   P(z) = P0 · e^(−z/z_p),   no flux at the bottom,

its top face coupled to the chamber headspace (or to ambient air while the chamber is up). Before
closure the column is at steady state under ambient air; its surface flux then is the true flux
(∫P dz). Once closed, the headspace's N2O rises, the gradient at the surface falls and the
curvature emerges from the physics. Also: leakage through the seal (exchange with ambient air),
the chamber air warming and gaining water vapour (vented: moist air leaves as it expands, so the
dry mole fraction the analyzer reports rises by A·F/n_dry), occasional ebullition-like steps, a
tubing lag with first-order mixing in the analyzer's cell, and AR(1) analyzer noise.

Concentrations in mol m⁻³ (soil air) and mole fractions of dry air (headspace); fluxes in
mol m⁻² s⁻¹ inside, µg N2O-N m⁻² h⁻¹ at the edges. Imports nothing of the robot or of flux/."""
from __future__ import annotations

import collections
import logging
import math
import random

import numpy as np
from scipy.linalg import solve_banded

logger = logging.getLogger(__name__)

R = 8.314462618
UG_N_PER_MOL_N2O = 28.0134e6  # two N atoms per N2O: µg N2O-N per mol N2O
STEP_S = 0.5  # the column's own time step


def ug_n_h_to_mol_s(flux: float) -> float:
    return flux / UG_N_PER_MOL_N2O / 3600.0


def mol_s_to_ug_n_h(flux: float) -> float:
    return flux * UG_N_PER_MOL_N2O * 3600.0


class SoilChamber:
    """One closure over one soil. ``advance(t)`` integrates to ``t`` (s since the column was made);
    ``closed`` switches the top boundary between ambient air and the headspace."""

    def __init__(self, spec, flux_ug: float, ambient_ppb: float, height_m: float, temperature_k: float,
                 pressure_pa: float, rng: random.Random):
        self.spec, self.rng = spec, rng

        def vary(value):
            return value * math.exp(rng.gauss(0.0, spec.soil_spread)) if spec.soil_spread else value

        self.diffusivity = vary(spec.diffusivity_m2_s)
        self.porosity = min(0.6, vary(spec.air_porosity))
        self.production_depth = vary(spec.production_depth_m)
        self.leak = vary(spec.leak_per_s)
        self.warming = min(5.0, max(2.0, vary(spec.warming_k)))
        self.height, self.t0_k, self.pressure = height_m, temperature_k, pressure_pa
        self.ambient = ambient_ppb * 1e-9  # dry mole fraction
        self.n = int(spec.cells)
        self.dz = spec.depth_m / self.n
        z = (np.arange(self.n) + 0.5) * self.dz
        shape = np.exp(-z / self.production_depth)
        self.production = shape * (ug_n_h_to_mol_s(flux_ug) / float(np.sum(shape) * self.dz))  # mol m⁻³ s⁻¹
        self.t = 0.0
        self.closed_at: float | None = None
        self.x = self.ambient  # headspace dry mole fraction of N2O
        self.c = self._steady_state()
        self.true_flux_ug = mol_s_to_ug_n_h(self.surface_flux())

    # -- the headspace's air ------------------------------------------------------------------
    def temperature_k(self, t: float) -> float:
        if self.closed_at is None:
            return self.t0_k
        return self.t0_k + self.warming * (1.0 - math.exp(-(t - self.closed_at) / self.spec.warming_tau_s))

    def h2o(self, t: float) -> float:
        """Water vapour, mole fraction of moist air."""
        rise = 0.0 if self.closed_at is None else \
            self.spec.h2o_rise_ppm * (1.0 - math.exp(-(t - self.closed_at) / self.spec.h2o_tau_s))
        return (self.spec.h2o_ppm + rise) * 1e-6

    def dry_air(self, t: float) -> float:
        """mol of dry air per m³ of headspace."""
        return self.pressure * (1.0 - self.h2o(t)) / (R * self.temperature_k(t))

    def ambient_density(self) -> float:
        return self.ambient * self.pressure * (1.0 - self.spec.h2o_ppm * 1e-6) / (R * self.t0_k)

    # -- the column ---------------------------------------------------------------------------
    def _matrix(self, dt: float | None, top_conductance: float):
        """Banded (1, 1) matrix of the column's implicit step (or of the steady state, dt None)."""
        d = self.diffusivity / self.dz ** 2
        main = np.full(self.n, 2.0 * d)
        main[-1] = d  # no flux at the bottom
        main[0] = d + top_conductance / self.dz
        if dt is not None:
            main = main + self.porosity / dt
        band = np.zeros((3, self.n))
        band[0, 1:] = -d
        band[1] = main
        band[2, :-1] = -d
        return band

    def _top_conductance(self) -> float:
        return self.diffusivity / (self.dz / 2.0)

    def _steady_state(self) -> np.ndarray:
        g = self._top_conductance()
        rhs = self.production.copy()
        rhs[0] += g * self.ambient_density() / self.dz
        return solve_banded((1, 1), self._matrix(None, g), rhs)

    def surface_flux(self) -> float:
        """mol m⁻² s⁻¹ out of the soil's top face."""
        top = self.x * self.dry_air(self.t) if self.closed_at is not None else self.ambient_density()
        return self._top_conductance() * (self.c[0] - top)

    def close(self) -> None:
        self.closed_at = self.t
        self.x = self.ambient

    def open(self) -> None:
        self.closed_at = None
        self.x = self.ambient

    def advance(self, t: float) -> None:
        while self.t + STEP_S <= t + 1e-9:
            self._step(STEP_S)

    def _step(self, dt: float) -> None:
        g = self._top_conductance()
        t_new = self.t + dt
        if self.closed_at is None:
            rhs = self.porosity / dt * self.c + self.production
            rhs[0] += g * self.ambient_density() / self.dz
            self.c = solve_banded((1, 1), self._matrix(dt, g), rhs)
            self.t = t_new
            return
        # the headspace's x (unknown 0) and the soil cells (1..n) in one tridiagonal system
        n_dry = self.dry_air(t_new)
        hn = self.height * n_dry  # mol of dry air per m² of soil
        band = np.zeros((3, self.n + 1))
        band[:, 1:] = self._matrix(dt, g)
        band[1, 0] = hn / dt + g * n_dry + self.leak * hn  # hn·dx/dt = g·(c0 − x·n_dry) − leak·hn·(x − ambient)
        band[0, 1] = -g  # x's row, c0's column
        band[2, 0] = -g * n_dry / self.dz  # c0's row, x's column
        rhs = np.empty(self.n + 1)
        rhs[0] = hn / dt * self.x + self.leak * hn * self.ambient
        rhs[1:] = self.porosity / dt * self.c + self.production
        solution = solve_banded((1, 1), band, rhs)
        self.x, self.c = float(solution[0]), solution[1:]
        self.t = t_new

    def ebullition(self, ppb: float) -> None:
        """A bubble's worth of N2O into the headspace: a step of ``ppb``."""
        self.x = max(0.0, self.x + ppb * 1e-9)


class AnalyzerLine:
    """Tubing (a transport delay) into the analyzer's cell (first-order mixing), and AR(1) noise."""

    def __init__(self, lag_s: float, tau_s: float, ar1: float, sigma: float, rng: random.Random):
        self.lag_s, self.tau_s, self.ar1, self.sigma, self.rng = lag_s, tau_s, ar1, sigma, rng
        self._air: collections.deque[tuple[float, float, float]] = collections.deque()  # (t, ppb, h2o ppm)
        self.cell: tuple[float, float] | None = None
        self._t: float | None = None
        self._noise = 0.0
        self._noise_t: float | None = None

    def push(self, t: float, ppb: float, h2o_ppm: float) -> None:
        """The air entering the tubing at ``t``."""
        self._air.append((t, ppb, h2o_ppm))
        arrived = None
        while self._air and self._air[0][0] <= t - self.lag_s:
            arrived = self._air.popleft()
        if arrived is None:
            if self.cell is None:
                self.cell = (ppb, h2o_ppm)
            return
        if self.cell is None or self._t is None:
            self.cell, self._t = (arrived[1], arrived[2]), t
            return
        w = 1.0 - math.exp(-(t - self._t) / self.tau_s) if self.tau_s > 0 else 1.0
        self.cell = (self.cell[0] + w * (arrived[1] - self.cell[0]), self.cell[1] + w * (arrived[2] - self.cell[1]))
        self._t = t

    def read(self, t: float) -> tuple[float, float]:
        """(N2O ppb with noise, H2O ppm) in the cell now."""
        if self._noise_t is None:
            self._noise = self.rng.gauss(0.0, self.sigma)
        else:
            rho = self.ar1 ** max(0.0, t - self._noise_t)
            self._noise = rho * self._noise + math.sqrt(max(0.0, 1.0 - rho * rho)) * self.rng.gauss(0.0, self.sigma)
        self._noise_t = t
        ppb, h2o = self.cell if self.cell is not None else (math.nan, math.nan)
        return ppb + self._noise, h2o
