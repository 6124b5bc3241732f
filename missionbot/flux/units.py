"""Mole fraction to mass concentration by the ideal gas law."""
from __future__ import annotations

import numpy as np

R = 8.314  # J mol⁻¹ K⁻¹, as in DESIGN.md's conversion
N2O_N_G_PER_MOL = 28.0134  # two nitrogen atoms: fluxes are reported as N2O-N


def ppb_to_ug_n_per_m3(ppb, pressure_pa: float, temperature_k: float):
    """N2O in ppb (nmol/mol) → µg N2O-N per m³ of chamber air at ``pressure_pa`` and ``temperature_k``."""
    if pressure_pa <= 0 or temperature_k <= 0:
        raise ValueError("pressure and temperature must be positive (Pa, K)")
    return np.asarray(ppb, dtype=float) * N2O_N_G_PER_MOL * pressure_pa / (R * temperature_k) * 1e-3
