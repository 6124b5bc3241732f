"""The pose estimator: an EKF (filterpy) over wheel odometry, gyro, compass and GPS, that learns a
heading-dependent compass offset online.

State: x, y, yaw, v, ω, gyro bias, and five Fourier coefficients of the compass offset
(c0 + a1·cos ψ + b1·sin ψ + a2·cos 2ψ + b2·sin 2ψ). GPS positions and course tie the heading to
the track while driving; the compass measurement model carries the offset, so the coefficients
are learned wherever the robot has driven, and the heading stays right when it stands still."""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter

from ..messages import FixQuality, GpsFix, GpsVelocity, ImuReading, Pose, wrap_angle as wrap
from .integrity import Event, GpsIntegrity, HealthLevel, HeadingIntegrity
from .odometry import OdometryReading
from .radius import point_covariance, radius95

logger = logging.getLogger(__name__)

IX, IY, IYAW, IV, IW, IBG, IC0, IA1, IB1, IA2, IB2 = range(11)
# Standalone and differential fixes wander slowly: their errors are correlated over tens of
# seconds. Treating each fix as independent would make the filter follow the wander, so the
# update weight is spread over the correlation time; a fix-to-fix step larger than the receiver's
# short-term noise is a jump.
GPS_CORRELATION_S = {FixQuality.STANDALONE: 30.0, FixQuality.DGPS: 30.0, FixQuality.PPS: 30.0,
                     FixQuality.RTK_FLOAT: 10.0, FixQuality.RTK_FIXED: 0.0, FixQuality.DEAD_RECKONING: 30.0}
GPS_STEP_SIGMA = {FixQuality.STANDALONE: 0.5, FixQuality.DGPS: 0.2, FixQuality.PPS: 0.5,
                  FixQuality.RTK_FLOAT: 0.1, FixQuality.RTK_FIXED: 0.03, FixQuality.DEAD_RECKONING: 1.0}
STEP_GATE_SIGMAS = 5.0
N = 11
CHI2_1DOF = 10.83  # 99.9 %
UNOBSERVED_ACCEL = 0.8  # m/s²: how fast the speed can change when no wheel says what it is
UNOBSERVED_YAW_ACCEL = 1.5  # rad/s²
CHI2_2DOF = 13.82


def _offset_basis(yaw: float) -> tuple[float, float, float, float, float]:
    """The compass offset's Fourier basis at a heading: (1, cos ψ, sin ψ, cos 2ψ, sin 2ψ)."""
    return 1.0, math.cos(yaw), math.sin(yaw), math.cos(2.0 * yaw), math.sin(2.0 * yaw)


def _offset(coefficients, basis) -> float:
    c0, a1, b1, a2, b2 = coefficients
    _, c1, s1, c2, s2 = basis
    return c0 + a1 * c1 + b1 * s1 + a2 * c2 + b2 * s2


@dataclass(frozen=True)
class EstimatorConfig:
    lever_arm: tuple[float, float] = (0.0, 0.0)  # GPS antenna in the body frame, m (forward, left)
    pos_noise_per_m: float = 0.03  # σ of x, y gained per √metre driven
    yaw_noise_per_rad: float = 0.02  # σ of yaw per √radian turned
    yaw_noise_per_m: float = 0.003  # σ of yaw per √metre driven
    accel_noise: float = 1.0  # m/s² (v random walk)
    yaw_accel_noise: float = 1.5  # rad/s²
    gyro_sigma: float = 0.01  # rad/s
    gyro_bias_walk: float = 1e-4  # rad/s per √s
    compass_sigma: float = math.radians(1.5)
    offset_walk: float = math.radians(0.01)  # per √s: the offset is a property of the robot
    offset_prior: float = math.radians(4.0)  # σ of each coefficient before learning
    learn_compass_offset: bool = True  # False: trust the compass as it reads (offsets stay at 0)
    course_sigma_floor: float = math.radians(2.0)
    course_min_speed: float = 0.4  # m/s
    course_max_yaw_rate: float = 0.1  # rad/s: course is the heading only while driving straight
    shift_accept_s: float = 5.0  # a fix-quality change this recent explains a lasting shift...
    shift_accept_after_quality_change_s: float = 1.5  # ...which is accepted after this long
    max_gps_age_s: float = 3.0
    course_agrees_rad: float = math.radians(10.0)  # compass and GPS course this close: the compass is right
    compass_alone_after_s: float = 10.0  # in doubt this long with no course to check it: the compass alone
    max_fix_lag_s: float = 1.0  # a fix older than this when it reaches the filter is not used


@dataclass
class EstimatorHealth:
    initialised: bool = False
    position_sigma: float = float("inf")
    yaw_sigma: float = float("inf")
    time_since_gps: float = float("inf")
    gps_accepted: int = 0
    gps_rejected: int = 0
    gps_stale: int = 0
    compass_accepted: int = 0
    compass_rejected: int = 0
    shifts_accepted: int = 0
    consistent: bool = True  # GPS and dead reckoning agree (no unexplained step)
    heading_ok: bool = True  # the compass is not being rejected without a break
    healthy: bool = False


class PoseEstimator:
    def __init__(self, cfg: EstimatorConfig = EstimatorConfig()):
        self.cfg = cfg
        self.kf = KalmanFilter(dim_x=N, dim_z=2)
        self.kf.x = np.zeros((N, 1))
        self.t: float | None = None
        self.health = EstimatorHealth()
        self._last_compass: ImuReading | None = None
        self._last_gps_t: float | None = None
        self._last_quality: FixQuality | None = None
        self._quality_changed_at = -1e9
        self.events: list[Event] = []
        self.gps_integrity = GpsIntegrity(self.events)
        self.heading = HeadingIntegrity(self.events)
        self._level = HealthLevel()
        self._last_course: tuple[float, float] | None = None  # (t, ENU course) of the last usable course
        self._last_fix_t: float | None = None
        self._last_innovation: np.ndarray | None = None
        self._last_accepted_quality: FixQuality | None = None
        self._F = np.eye(N)
        self.shift_doubt_m = 0.0  # a GPS shift taken on trust (deadline, operator): nothing shows it was right
        self._q = np.zeros(N)

    @property
    def _offset_variance(self) -> float:
        # zero variance makes the coefficients known constants: no gain ever reaches them
        return self.cfg.offset_prior ** 2 if self.cfg.learn_compass_offset else 0.0

    # -- state access ------------------------------------------------------------------------
    @property
    def initialised(self) -> bool:
        return self.health.initialised

    @property
    def pose(self) -> Pose:
        x = self.kf.x
        return Pose(float(x[IX, 0]), float(x[IY, 0]), wrap(float(x[IYAW, 0])))

    @property
    def velocity(self) -> tuple[float, float]:
        return float(self.kf.x[IV, 0]), float(self.kf.x[IW, 0])

    def compass_offset(self, yaw: float) -> float:
        return _offset(self.kf.x[IC0:IB2 + 1, 0].tolist(), _offset_basis(yaw))

    # -- initialisation ----------------------------------------------------------------------
    def initialise_at(self, pose: Pose, t: float, sigma_xy: float, sigma_yaw: float,
                      compass_offset: float = 0.0) -> None:
        """Start from a known pose (a surveyed start, or a frame without GPS)."""
        x = np.zeros((N, 1))
        x[IX, 0], x[IY, 0], x[IYAW, 0], x[IC0, 0] = pose.x, pose.y, pose.yaw, compass_offset
        p = np.full(N, self._offset_variance)
        p[IX] = p[IY] = sigma_xy ** 2
        p[IYAW] = sigma_yaw ** 2
        p[IV], p[IW], p[IBG] = 0.1 ** 2, 0.1 ** 2, 0.01 ** 2
        self.kf.x, self.kf.P, self.t = x, np.diag(p), t
        self.health.initialised = True

    def _initialise(self, fix: GpsFix) -> None:
        yaw = self._last_compass.yaw if self._last_compass is not None else 0.0
        x = np.zeros((N, 1))
        x[IX, 0], x[IY, 0], x[IYAW, 0] = fix.x, fix.y, yaw
        lx, ly = self.cfg.lever_arm
        x[IX, 0] -= math.cos(yaw) * lx - math.sin(yaw) * ly
        x[IY, 0] -= math.sin(yaw) * lx + math.cos(yaw) * ly
        self.kf.x = x
        p = np.zeros(N)
        p[IX] = p[IY] = fix.sigma ** 2
        p[IYAW] = math.radians(10.0 if self._last_compass is not None else 180.0) ** 2
        p[IV], p[IW], p[IBG] = 0.1 ** 2, 0.1 ** 2, 0.01 ** 2
        p[IC0:IB2 + 1] = self._offset_variance
        self.kf.P = np.diag(p)
        self.t = fix.t
        self.health.initialised = True
        self._last_gps_t = fix.t
        self._last_quality = fix.quality
        logger.info("estimator initialised at %.2f, %.2f, yaw %.1f°", fix.x, fix.y, math.degrees(yaw))

    # -- prediction ----------------------------------------------------------------------------
    def predict(self, t: float) -> None:
        if not self.initialised or self.t is None or t <= self.t:
            return
        dt = t - self.t
        self.t = t
        x = self.kf.x
        yaw, v, w = x[IYAW:IW + 1, 0].tolist()  # plain floats: numpy scalars are slow one by one
        c, s = math.cos(yaw), math.sin(yaw)
        F = self._F  # the identity but for the five entries set here, every call
        F[IX, IYAW], F[IX, IV] = -v * s * dt, c * dt
        F[IY, IYAW], F[IY, IV] = v * c * dt, s * dt
        F[IYAW, IW] = dt
        cfg = self.cfg
        dist, turn = abs(v) * dt, abs(w) * dt
        q = self._q
        q[IX] = q[IY] = cfg.pos_noise_per_m ** 2 * dist + 1e-10  # random walks in distance, not time
        q[IYAW] = cfg.yaw_noise_per_rad ** 2 * turn + cfg.yaw_noise_per_m ** 2 * dist + 1e-10
        q[IV] = (cfg.accel_noise * dt) ** 2
        q[IW] = (cfg.yaw_accel_noise * dt) ** 2
        q[IBG] = cfg.gyro_bias_walk ** 2 * dt
        q[IC0:IB2 + 1] = cfg.offset_walk ** 2 * dt if cfg.learn_compass_offset else 0.0
        x = x.copy()
        x[IX, 0] += v * c * dt
        x[IY, 0] += v * s * dt
        x[IYAW, 0] = wrap(yaw + w * dt)
        self.kf.x = x
        P = F @ self.kf.P @ F.T
        P.flat[::N + 1] += q
        self.kf.P = P

    # -- updates -------------------------------------------------------------------------------
    def _update(self, z: np.ndarray, H: np.ndarray, hx: np.ndarray, R: np.ndarray, gate: float | None,
                angle_rows: tuple[int, ...] = (), gate_R: np.ndarray | None = None) -> tuple[bool, np.ndarray]:
        y = z - hx
        for row in angle_rows:
            y[row, 0] = wrap(y[row, 0])
        if gate is not None:
            S = H @ self.kf.P @ H.T + (R if gate_R is None else gate_R)
            if float((y.T @ np.linalg.solve(S, y))[0, 0]) > gate:
                return False, y

        # linearised about the prior: with z' = y + H·x, filterpy's residual z' − H·x is the
        # (angle-wrapped) innovation of the nonlinear model, and its update is the EKF's
        self.kf.update(y + H @ self.kf.x, R=R, H=H)
        self.kf.x[IYAW, 0] = wrap(self.kf.x[IYAW, 0])
        return True, y

    # The motion measurements of one tick (odometry v and ω, gyro, compass) as stacked rows.
    def _motion_rows(self, odo: OdometryReading | None, reading: ImuReading | None):
        P = self.kf.P
        x = self.kf.x[:, 0].tolist()
        H = np.zeros((4, N))
        z, hx, r = [], [], []
        angles = ()
        if odo is not None:
            H[0, IV] = H[1, IW] = 1.0
            z += [odo.v, odo.omega]
            hx += [x[IV], x[IW]]
            r += [odo.var_v, odo.var_omega]
        if reading is not None:
            n = len(z)
            H[n, IW] = H[n, IBG] = 1.0
            gyro = x[IW] + x[IBG]
            if self._gated(H[n], reading.yaw_rate - gyro, self.cfg.gyro_sigma ** 2, P):
                z.append(reading.yaw_rate)
                hx.append(gyro)
                r.append(self.cfg.gyro_sigma ** 2)
                n += 1
            else:
                H[n] = 0.0
            yaw, coefficients = x[IYAW], x[IC0:IB2 + 1]
            _c0, a1, b1, a2, b2 = coefficients
            basis = _offset_basis(yaw)
            _, c1, s1, c2, s2 = basis
            H[n, IYAW] = 1.0 - a1 * s1 + b1 * c1 - 2 * a2 * s2 + 2 * b2 * c2  # d(compass)/dψ
            H[n, IC0:IB2 + 1] = basis
            compass = yaw + _offset(coefficients, basis)
            if self._gated(H[n], wrap(reading.yaw - compass), self.cfg.compass_sigma ** 2, P):
                z.append(reading.yaw)
                hx.append(compass)
                r.append(self.cfg.compass_sigma ** 2)
                angles = (n,)
                self.health.compass_accepted += 1
                self.heading.compass(reading.t, True)
            else:
                self.health.compass_rejected += 1
                self.heading.compass(reading.t, False)
        n = len(z)
        return H[:n], np.array(z).reshape(n, 1), np.array(hx).reshape(n, 1), np.diag(r), angles

    @staticmethod
    def _gated(h: np.ndarray, innovation: float, r: float, P: np.ndarray) -> bool:
        return innovation * innovation / (float(h @ P @ h) + r) <= CHI2_1DOF

    def update_odometry(self, odo: OdometryReading) -> None:
        self.update_motion(odo, None)

    def update_imu(self, reading: ImuReading) -> None:
        self.update_motion(None, reading)

    def update_motion(self, odo: OdometryReading | None, reading: ImuReading | None) -> None:
        """Wheel odometry, gyro and compass of one tick in a single update (independent
        measurements of one instant); the gyro and the compass are gated one by one first."""
        if reading is not None:
            self._last_compass = reading
        if not self.initialised or (odo is None and reading is None):
            return
        self.predict(max(r.t for r in (odo, reading) if r is not None))
        H, z, hx, R, angles = self._motion_rows(odo, reading)
        if len(z):
            self._update(z, H, hx, R, None, angle_rows=angles)
        if reading is not None and self.heading.in_doubt(reading.t):
            self._reinitialise_heading(reading)

    def _reinitialise_heading(self, reading: ImuReading) -> None:
        """Every compass reading rejected for a while: the filter's heading has gone wrong, not the
        compass — if the compass (with its learned offset) agrees with the GPS course, or when
        there has been no course to ask for long enough, the heading starts again from it."""
        yaw = wrap(reading.yaw - self.compass_offset(reading.yaw))
        since = self.heading.rejected_since
        course = self._last_course
        if course is not None and reading.t - course[0] <= 2.0:
            if abs(wrap(yaw - course[1])) > self.cfg.course_agrees_rad:
                return  # the compass disagrees with the track too: wait (it may be disturbed)
            how, sigma = f"it agrees with the GPS course within {math.degrees(abs(wrap(yaw - course[1]))):.1f}°", 3.0
        elif reading.t - since >= self.cfg.compass_alone_after_s:
            how, sigma = "no GPS course to check it against", 10.0
        else:
            return
        self.kf.x[IYAW, 0] = yaw
        P = self.kf.P
        P[IYAW, :] = 0.0
        P[:, IYAW] = 0.0
        P[IYAW, IYAW] = math.radians(sigma) ** 2
        self.heading.reinitialised(reading.t, how)

    def motion_unobserved(self, dt: float) -> None:
        """No fresh wheel odometry this tick: the speed is not known, so its variance grows as a
        vehicle's can (its acceleration limit), not by the small random walk odometry keeps in check."""
        if self.initialised:
            self.kf.P[IV, IV] = min(self.kf.P[IV, IV] + (UNOBSERVED_ACCEL * dt) ** 2 * 25.0, 4.0)
            self.kf.P[IW, IW] = min(self.kf.P[IW, IW] + (UNOBSERVED_YAW_ACCEL * dt) ** 2 * 25.0, 4.0)

    def update_gps(self, fix: GpsFix) -> bool:
        if not self.initialised:
            self._initialise(fix)
            self.health.gps_accepted += 1
            return True
        self.predict(fix.t)  # no-op when the fix is older than the filter
        if self.t - fix.t > self.cfg.max_fix_lag_s:  # it waited somewhere (a serial buffer, a stall)
            self.health.gps_stale += 1
            return False
        if fix.quality != self._last_quality:
            self._quality_changed_at = fix.t
            self.shift_doubt_m = 0.0  # a new solution: evidence independent of the one taken on trust
            self._last_quality = fix.quality
        x = self.kf.x
        yaw = x[IYAW, 0]
        lx, ly = self.cfg.lever_arm
        c, s = math.cos(yaw), math.sin(yaw)
        hx = np.array([[x[IX, 0] + c * lx - s * ly], [x[IY, 0] + s * lx + c * ly]])
        H = np.zeros((2, N))
        H[0, IX] = H[1, IY] = 1.0
        H[0, IYAW] = -s * lx - c * ly
        H[1, IYAW] = c * lx - s * ly
        gate_R = np.eye(2) * fix.sigma ** 2
        z = np.array([[fix.x], [fix.y]])
        lag = self.t - fix.t
        if lag > 0:  # the fix is older than the filter: carry it forward along the motion
            v = x[IV, 0]
            z += np.array([[v * c * lag], [v * s * lag]])
            gate_R += np.eye(2) * (0.05 * lag) ** 2
        interval = fix.t - self._last_fix_t if self._last_fix_t is not None else 0.2
        self._last_fix_t = fix.t
        correlation = GPS_CORRELATION_S.get(fix.quality, 30.0)
        R = gate_R * (1.0 + 2.0 * correlation / max(interval, 0.05))
        innovation = z - hx
        # a jump is a step the motion cannot explain: with the speed itself uncertain (no odometry)
        # a step may be the robot's own motion
        motion = 3.0 * math.sqrt(max(0.0, float(self.kf.P[IV, IV]))) * max(interval, 0.05)
        step_limit = STEP_GATE_SIGMAS * GPS_STEP_SIGMA.get(fix.quality, 1.0) + 0.05 * lag + motion
        jumped = (self._last_innovation is not None and fix.quality == self._last_accepted_quality
                  and float(np.hypot(*(innovation - self._last_innovation)[:, 0])) > step_limit)
        ok = False
        if not jumped:
            ok, innovation = self._update(z, H, hx, R, CHI2_2DOF, gate_R=gate_R)
        if ok:
            self._last_innovation = innovation
            self._last_accepted_quality = fix.quality
            self.gps_integrity.accepted(fix.t)
            self._last_gps_t = fix.t
            self.health.gps_accepted += 1
            return True
        self.health.gps_rejected += 1
        self._consider_shift(fix, innovation)
        return False

    def _consider_shift(self, fix: GpsFix, innovation: np.ndarray) -> None:
        """Rejected fixes that agree with each other: after a fix-quality change (RTK lost or
        regained, DGPS) the new solution is accepted in bounded time; without one it is a step
        the motion does not show, and localisation is inconsistent until GPS and dead reckoning
        agree again or the operator accepts the GPS (``accept_gps_solution``). Never by itself."""
        integrity = self.gps_integrity
        shift = integrity.rejected(fix.t, innovation[:, 0], fix.sigma)
        if shift is None:
            return
        if fix.t - self._quality_changed_at < self.cfg.shift_accept_s:
            if fix.t - integrity.episode.start >= self.cfg.shift_accept_after_quality_change_s:
                self._apply_shift(fix.t, shift, fix.sigma, f"the fix quality changed to {fix.quality.name}")
        else:
            integrity.declare_step(fix.t, shift)

    def _apply_shift(self, t: float, shift, sigma: float, why: str) -> None:
        self.kf.x[IX, 0] += shift[0]
        self.kf.x[IY, 0] += shift[1]
        self.kf.P[IX, IX] += sigma ** 2
        self.kf.P[IY, IY] += sigma ** 2
        self._last_innovation = None
        self._last_gps_t = t
        self.health.shifts_accepted += 1
        self.gps_integrity.shifted(t, np.asarray(shift), why)
        logger.info("GPS shift of %.2f m accepted (%s)", float(np.hypot(*shift)), why)

    def accept_gps_solution(self, t: float, by_operator: bool = True) -> bool:
        """The operator's decision (or the hold's deadline): the GPS is right and dead reckoning
        is not (a moved base station, a re-surveyed field). False when there is no step to accept."""
        shift = self.gps_integrity.pending_shift
        if shift is None:
            return False
        self._apply_shift(t, shift, 0.05, "accepted by the operator" if by_operator else
                          "accepted at the hold's deadline")
        # the estimate is where the GPS says, but which of the two was right is not known: the
        # 95 % radius covers the shift until a new solution (a fix-quality change) removes the doubt
        self.shift_doubt_m = max(self.shift_doubt_m, float(np.hypot(*shift)))
        return True

    def radius95(self, forward: float = 0.0, left: float = 0.0) -> float:
        """The 2-D 95 % radius (m) of a body-fixed point (forward, left of the axle centre), from the
        full covariance, widened by the size of a GPS shift accepted on trust."""
        if not self.initialised:
            return float("inf")
        P3 = self.kf.P[np.ix_((IX, IY, IYAW), (IX, IY, IYAW))]
        return radius95(point_covariance(P3, float(self.kf.x[IYAW, 0]), forward, left)) + self.shift_doubt_m

    def update_course(self, velocity: GpsVelocity) -> None:
        if not self.initialised or velocity.course is None:
            return
        v, w = self.velocity
        if abs(v) < self.cfg.course_min_speed or abs(w) > self.cfg.course_max_yaw_rate:
            return
        self.predict(velocity.t)
        self._last_course = (velocity.t, velocity.course if v >= 0 else wrap(velocity.course + math.pi))
        H = np.zeros((1, N))
        H[0, IYAW] = 1.0
        course = velocity.course if v >= 0 else wrap(velocity.course + math.pi)
        sigma = max(self.cfg.course_sigma_floor, 0.05 / max(velocity.speed, 0.1))
        self._update(np.array([[course]]), H, np.array([[self.kf.x[IYAW, 0]]]), np.array([[sigma ** 2]]),
                     CHI2_1DOF, angle_rows=(0,))

    def refresh_health(self, now: float) -> EstimatorHealth:
        h = self.health
        if not self.initialised:
            h.healthy = False
            return h
        P = self.kf.P
        h.position_sigma = math.sqrt(max(P[IX, IX], P[IY, IY]))
        h.yaw_sigma = math.sqrt(P[IYAW, IYAW])
        h.time_since_gps = now - self._last_gps_t if self._last_gps_t is not None else float("inf")
        h.consistent = self.gps_integrity.consistent
        h.heading_ok = not self.heading.in_doubt(now)
        level = self._level.update(now, h.position_sigma, self._last_accepted_quality or self._last_quality,
                                   h.time_since_gps <= self.cfg.max_gps_age_s)
        h.healthy = level and h.heading_ok  # never healthy while every compass reading is rejected
        return h
