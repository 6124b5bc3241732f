"""Is the estimate to be trusted? The episodes and states the estimator's health is made of:

- GPS gating episodes (fixes rejected in a row: when, how many, the largest innovation);
- a GPS *step* that odometry and the IMU do not show, with no fix-quality change: the estimate
  keeps to dead reckoning and localisation is *inconsistent* until GPS and dead reckoning agree
  again or the operator accepts the new solution (a quality change is accepted by the estimator);
- heading integrity: compass readings rejected without a break mean the heading is in doubt;
- a health level with hysteresis and a dwell, by the fix quality in use, so that a receiver whose
  σ hovers at a threshold does not flap.

Every change is an event (t, kind, text) for the run summary, the report and the recording."""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from missionbot.messages import FixQuality

logger = logging.getLogger(__name__)

STEP_DECLARE_S = 0.6  # rejected fixes that agree with each other this long: GPS stepped
EPISODE_MIN_FIXES = 3  # a gating episode worth an event (single rejections are counted, not told)
COMPASS_DOUBT_S = 2.0  # every compass reading rejected this long: the heading is in doubt
DWELL_S = 2.0  # the health level holds at least this long before it changes
# position 1σ (m) at which localisation turns unhealthy, and at which it is healthy again, by the
# fix quality in use: what each grade of receiver can hold to, with room between the two
HEALTH_SIGMA = {FixQuality.RTK_FIXED: (0.15, 0.10), FixQuality.RTK_FLOAT: (0.6, 0.4),
                FixQuality.DGPS: (1.5, 1.0), FixQuality.PPS: (2.5, 1.8), FixQuality.STANDALONE: (4.0, 3.0),
                FixQuality.DEAD_RECKONING: (4.0, 3.0)}


@dataclass(frozen=True)
class Event:
    t: float
    kind: str
    text: str

    def as_json(self) -> dict:
        return {"t_s": round(self.t, 3), "kind": self.kind, "text": self.text}


@dataclass
class _Episode:
    start: float
    innovations: list = field(default_factory=list)
    abrupt: bool = True  # it began with a fix-to-fix change no drift makes (a step), not a slow drift

    @property
    def largest(self) -> float:
        return max(float(np.hypot(*i)) for i in self.innovations) if self.innovations else 0.0


class GpsIntegrity:
    """Rejected fixes in a row, and whether they show a step the motion does not."""

    def __init__(self, events: list[Event]):
        self.events = events
        self.episode: _Episode | None = None
        self.inconsistent_since: float | None = None
        self.pending_shift: np.ndarray | None = None  # what accepting the GPS solution would move
        self.step_onset: float | None = None  # the first rejected fix of the step now pending

    @property
    def consistent(self) -> bool:
        return self.inconsistent_since is None

    def rejected(self, t: float, innovation: np.ndarray, sigma: float, abrupt: bool = True) -> np.ndarray | None:
        """One more rejected fix; returns the steady shift once the rejections agree (else None)."""
        if self.episode is None:
            self.episode = _Episode(t, abrupt=abrupt)
        self.episode.innovations.append(np.asarray(innovation, dtype=float).reshape(2).copy())
        run = self.episode
        if t - run.start < STEP_DECLARE_S or len(run.innovations) < 3:
            return None
        tail = np.array(run.innovations[-5:])
        if float(np.max(np.std(tail, axis=0))) > 3.0 * max(sigma, 0.05):
            return None  # the fixes disagree with each other too: noise, not a step
        return tail.mean(axis=0)

    def declare_step(self, t: float, shift: np.ndarray) -> None:
        self.pending_shift = shift
        if self.inconsistent_since is None:
            self.inconsistent_since = t
            self.step_onset = self.episode.start if self.episode is not None else t
            self.events.append(Event(t, "gps_inconsistent", f"GPS stepped {float(np.hypot(*shift)):.2f} m with no "
                                     f"fix-quality change and odometry shows no such motion: kept to dead reckoning"))
            logger.warning(self.events[-1].text)

    def accepted(self, t: float) -> None:
        """A fix passed the gates: an episode of rejections ends, and GPS agrees with the estimate."""
        if self.episode is not None and len(self.episode.innovations) >= EPISODE_MIN_FIXES:
            run = self.episode
            self.events.append(Event(run.start, "gps_gating", f"{len(run.innovations)} fixes rejected over "
                                     f"{t - run.start:.1f} s, largest innovation {run.largest:.2f} m"))
        self.episode = None
        if self.inconsistent_since is not None:
            self.events.append(Event(t, "gps_consistent", f"GPS and dead reckoning agree again after "
                                     f"{t - self.inconsistent_since:.1f} s"))
            self.inconsistent_since, self.pending_shift, self.step_onset = None, None, None

    def shifted(self, t: float, shift: np.ndarray, why: str) -> None:
        """The estimate was moved onto the GPS (a quality change, or the operator's decision)."""
        self.events.append(Event(t, "shift_accepted", f"GPS shift of {float(np.hypot(*shift)):.2f} m accepted ({why})"))
        self.episode, self.inconsistent_since, self.pending_shift, self.step_onset = None, None, None, None


class HeadingIntegrity:
    """Compass readings rejected without a break: the heading is in doubt."""

    def __init__(self, events: list[Event]):
        self.events = events
        self.rejected_since: float | None = None

    def compass(self, t: float, accepted: bool) -> None:
        if accepted:
            self.rejected_since = None
        elif self.rejected_since is None:
            self.rejected_since = t

    def in_doubt(self, now: float) -> bool:
        return self.rejected_since is not None and now - self.rejected_since >= COMPASS_DOUBT_S

    def reinitialised(self, t: float, how: str) -> None:
        self.events.append(Event(t, "heading_reinit", f"heading re-initialised from the compass ({how}) after "
                                 f"{t - (self.rejected_since or t):.1f} s of rejected compass readings"))
        logger.warning(self.events[-1].text)
        self.rejected_since = None


class HealthLevel:
    """Healthy or not, with a band between the levels and a dwell."""

    def __init__(self):
        self.healthy = False
        self.since = -math.inf

    def update(self, now: float, sigma: float, quality: FixQuality | None, fresh: bool,
               fix_sigma: float = 0.0) -> bool:
        bad, good = HEALTH_SIGMA.get(quality, HEALTH_SIGMA[FixQuality.STANDALONE])
        # a poor sky (high HDOP) widens what the receiver can give: the levels follow the fix's σ
        if math.isfinite(fix_sigma):
            bad, good = max(bad, 2.0 * fix_sigma), max(good, 1.5 * fix_sigma)
        want = fresh and (sigma < good or (self.healthy and sigma <= bad))
        if want != self.healthy and (now - self.since >= DWELL_S or not fresh or sigma > 2 * bad):
            self.healthy, self.since = want, now
        return self.healthy
