"""The dead band chosen from the data, as goFlux's auto.deadband: every candidate start within a
bounded window after closure is judged by how well a line fits the next ``span`` of the series,
and the earliest start whose fit is (nearly) the best is taken. Before the chamber's air has
reached the analyzer (tubing lag, mixing, the pressure pulse of lowering) the series bends, so a
line fitted from there leaves larger residuals."""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

logger = logging.getLogger(__name__)

MIN_POINTS = 10
# a start whose residual SE is within the sampling spread of an RSE (≈ 1/√(2n)), twice over, of the
# best counts as as good: on a flat, noisy series the least RSE is only noise and the earliest start wins
SPREAD = 2.0


@dataclass(frozen=True)
class DeadBand:
    seconds: float
    rse: float | None  # of the line over the judged span from that start
    candidates: int


def auto_dead_band(t_s, c, max_s: float = 60.0, span_s: float = 60.0, step_s: float = 1.0) -> DeadBand:
    """``t_s``: seconds since closure (any sampling), ``c``: the concentration. The start in
    0..``max_s`` (every ``step_s``) whose line over the next ``span_s`` has the least residual SE."""
    t, c = np.asarray(t_s, dtype=float), np.asarray(c, dtype=float)
    keep = np.isfinite(t) & np.isfinite(c)
    t, c = t[keep], c[keep]
    results = []
    for start in np.arange(0.0, max_s + 1e-9, step_s):
        inside = (t >= start) & (t <= start + span_s)
        if inside.sum() < MIN_POINTS:
            break
        x, y = t[inside], c[inside]
        coef = np.polyfit(x, y, 1)
        rse = float(np.sqrt(np.sum((y - np.polyval(coef, x)) ** 2) / (len(x) - 2)))
        results.append((float(start), rse, int(inside.sum())))
    if not results:
        return DeadBand(0.0, None, 0)
    best, n = min((r, k) for _, r, k in results)
    start, rse = next((s, r) for s, r, _ in results if r <= best * (1.0 + SPREAD / np.sqrt(2.0 * n)))
    return DeadBand(start, rse, len(results))
