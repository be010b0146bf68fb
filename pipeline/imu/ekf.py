"""Orientation of one IMU: a multiplicative (error-state) extended Kalman filter on filterpy.

Nominal state: the quaternion ``q`` (w, x, y, z) rotating sensor-frame vectors into the earth frame
(z up; x east, y magnetic north when the magnetometer fixes heading, otherwise heading is that of the
first sample) and the gyro bias ``b`` (rad/s, sensor frame). Error state, filterpy's ``x`` (6×1):
``[δθ (rad, earth frame), δb (rad/s, sensor frame)]`` with ``q_true = Exp(δθ) ⊗ q`` and
``b_true = b + δb``; it is folded into the nominal state after every correction and reset to zero.

Every sample (``dt = 1/fs``) the gyro is integrated, ``q ← q ⊗ Exp((ω − b)·dt)``, and the specific
force is rotated into the earth frame and low-passed there (first order, time constant
``acc_lowpass_time``; its gain is at least 1/n at the n-th sample, so that it starts as the running
mean of the samples so far, as VQF's does: Laidig & Seel 2023): linear acceleration averages out in
that frame, gravity does not. Every ``k = fs/correction_rate`` samples filterpy's
``KalmanFilter`` propagates the covariance over the ``k`` samples (``F = [[I, −Σ R·dt], [0, I]]``,
``Q = diag(σ_g²·k·dt, σ_w²·k·dt)``) and applies, with ``update_sequential`` on the measurement
vector ``[gravity_x, gravity_y, heading, rest_x..z]``:

  gravity  z = horizontal part of the unit low-passed specific force (= [−δθ_y, δθ_x] of the
           low-pass's mean error δθ + M·δb; M = C − lowpass(C), C = Σ R·dt, is how a bias error
           shows in it with the low-pass's lag), with a fixed noise: like VQF's fixed-gain
           inclination correction, no gate on the force's magnitude. Through M this is also how the
           bias is estimated during motion (VQF does the same in a separate bias filter).
  heading  z = atan2(m_e,x, m_e,y), the heading of the earth-frame field's horizontal part
           (= δθ_z − m_z/h²·(m_x·δθ_x + m_y·δθ_y): a tilt error shifts the apparent heading of a
           steep field, and H says so rather than blaming heading for it); one scalar about the
           vertical, its pull on inclination is small beside gravity's; skipped while the field's
           norm or dip departs from that of the start (magnetic disturbance), until it has agreed
           again for ``mag_undisturbed_time``, or while the innovation is implausible.
  rest     over the samples ``detect_rest`` marks as rest, the mean gyro reading is the bias:
           z = mean(ω − b) (= δb).

Noise levels are densities (per √Hz of the correction rate), so one parameter set fits any rate.

With ``record_knots=True`` the filter keeps, at its start and at every correction, what a
fixed-interval smoother needs (``Knot``: prior and posterior nominal state and covariance, the
transition); ``pipeline.imu.smoother`` runs the Rauch–Tung–Striebel pass over them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter
from scipy.signal import butter, lfilter, lfilter_zi

GRAVITY = 9.81  # m/s²

_H_GRAVITY = np.array([[0.0, -1.0, 0.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]])
_H_HEADING = np.array([[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]])
_H_REST = np.hstack([np.zeros((3, 3)), np.eye(3)])


@dataclass
class FusionConfig:
    """The ``fusion`` section of params.yaml (values: conf/fusion/default.yaml): the orientation
    filter's parameters, one set for every sensor and sample rate."""

    use_magnetometer: bool  # correct heading from the magnetometer where one is recorded
    correction_rate: float  # Kalman predict/update rate, Hz (the gyro is integrated every sample)
    gyro_noise: float  # gyro white noise density, rad/s/√Hz
    bias_walk: float  # gyro bias random walk, rad/s/√s
    acc_lowpass_time: float  # time constant of the earth-frame low-pass on the specific force, s
    acc_noise: float  # noise density of the low-passed gravity direction, rad/√Hz
    mag_noise: float  # heading noise density, rad/√Hz
    mag_norm_gate: float  # skip the heading update if |‖m‖ − m_ref| / m_ref exceeds this ...
    mag_dip_gate_deg: float  # ... or if the dip departs from the reference by more, deg ...
    mag_undisturbed_time: float  # ... and until both have held again for this long, s ...
    mag_innovation_gate_deg: float  # ... or if the heading innovation exceeds this, deg
    mag_reference_time: float  # s at the start whose mean field norm and dip are the reference
    rest_filter_time: float  # rest detection: time constant of the low-passed gyro and force, s
    rest_gyro: float  # rest: |ω − ω_lp| below this, rad/s ...
    rest_acc: float  # ... and |a − a_lp| below this, m/s² ...
    rest_bias_max: float  # ... and every axis of ω_lp below this (the largest bias rest can show), rad/s ...
    rest_time: float  # ... for at least this long, s
    rest_noise: float  # noise density of the rest measurement of the bias, rad/s/√Hz
    tilt_init_std_deg: float  # initial 1σ of the inclination, deg
    heading_init_std_deg: float  # initial 1σ of the heading (with magnetometer), deg
    bias_init_std: float  # initial 1σ of the gyro bias, rad/s
    smoother: str  # offline: "rts" (Rauch–Tung–Striebel pass over the filter) or "none" (causal)

    def validate(self) -> list[str]:
        """Problems with the values (empty when usable)."""
        positive = (
            "correction_rate gyro_noise bias_walk acc_lowpass_time acc_noise mag_noise "
            "mag_norm_gate mag_dip_gate_deg mag_innovation_gate_deg mag_reference_time "
            "rest_filter_time rest_bias_max rest_noise tilt_init_std_deg heading_init_std_deg bias_init_std"
        ).split()
        problems = [f"{k} must be > 0, got {getattr(self, k)}" for k in positive if not getattr(self, k) > 0]
        nonneg = "mag_undisturbed_time rest_gyro rest_acc rest_time".split()
        problems += [f"{k} must be >= 0, got {getattr(self, k)}" for k in nonneg if not getattr(self, k) >= 0]
        if self.smoother not in SMOOTHERS:
            problems.append(f"smoother must be one of {', '.join(SMOOTHERS)}, got {self.smoother!r}")
        return problems


SMOOTHERS = ("rts", "none")


def butterworth(tau: float, rate_hz: float, name: str = "tau") -> tuple[np.ndarray, np.ndarray]:
    """Second-order Butterworth low-pass ``(b, a)`` with time constant ``tau`` (s): cut-off
    √2/(2π·tau) Hz, VQF's choice (the step response's non-oscillating part decays with ``tau``).
    ValueError, naming the parameter ``name``, where that cut-off is not below the Nyquist rate."""
    cutoff = math.sqrt(2.0) / (2.0 * math.pi * tau)
    if not cutoff < rate_hz / 2:
        raise ValueError(f"{name} must be > {math.sqrt(2.0) / (math.pi * rate_hz):.3g} s at {rate_hz:g} Hz, got {tau}")
    return butter(2, cutoff, fs=rate_hz)


def detect_rest(gyr: np.ndarray, acc: np.ndarray, rate_hz: float, cfg: FusionConfig) -> np.ndarray:
    """Rest phases of one recording, [N] bool (VQF's rest detector, Laidig & Seel 2023).

    ``gyr`` [N, 3] rad/s and ``acc`` [N, 3] m/s² (sensor frame) are low-passed (second-order
    Butterworth, ``rest_filter_time``); a sample is steady while ``|ω − ω_lp| < rest_gyro``,
    ``|a − a_lp| < rest_acc`` and every axis of ``|ω_lp|`` is below ``rest_bias_max`` (a slow
    steady turn is not rest); it is rest once the steady run has lasted ``rest_time``.
    """
    gyr, acc = np.asarray(gyr, dtype=float), np.asarray(acc, dtype=float)
    n = len(gyr)
    if n == 0:
        return np.zeros(0, dtype=bool)
    b, a = butterworth(cfg.rest_filter_time, rate_hz, "rest_filter_time")
    zi = lfilter_zi(b, a)[:, None]
    gyr_lp = lfilter(b, a, gyr, axis=0, zi=zi * gyr[0])[0]
    acc_lp = lfilter(b, a, acc, axis=0, zi=zi * acc[0])[0]
    steady = (
        (np.sum((gyr - gyr_lp) ** 2, axis=1) < cfg.rest_gyro**2)
        & (np.sum((acc - acc_lp) ** 2, axis=1) < cfg.rest_acc**2)
        & (np.abs(gyr_lp).max(axis=1) < cfg.rest_bias_max)
    )
    i = np.arange(n)
    run = i - np.maximum.accumulate(np.where(steady, -1, i))  # steady samples in a row, this one included
    return steady & (run >= cfg.rest_time * rate_hz)


@dataclass
class Knot:
    """The filter at its start (index −1) or at the correction after sample ``index``.

    ``q_prior``/``P_prior``: nominal quaternion (w, x, y, z; sensor → earth) and error covariance
    [6, 6] before the correction's updates (after its prediction); ``q_post``/``b_post``/``P_post``
    after them. ``F`` [6, 6] takes the previous knot's error state to this one's prior. At the start,
    prior and posterior are the initial state and ``F`` is the identity.
    """

    index: int
    q_prior: tuple[float, float, float, float]
    P_prior: np.ndarray
    F: np.ndarray
    q_post: tuple[float, float, float, float]
    b_post: tuple[float, float, float]
    P_post: np.ndarray


def _quat_from_gravity(ax: float, ay: float, az: float) -> tuple[float, float, float, float]:
    """Smallest rotation taking the specific force (sensor frame) onto earth +z: sensor → earth."""
    n = math.sqrt(ax * ax + ay * ay + az * az)
    if n <= 0:
        return 1.0, 0.0, 0.0, 0.0
    ax, ay, az = ax / n, ay / n, az / n
    w = math.sqrt(max(0.0, (1.0 + az) / 2.0))  # cos of half the angle between a and +z
    if w < 1e-6:  # upside down: 180° about x
        return 0.0, 1.0, 0.0, 0.0
    s = 1.0 / (2.0 * w)  # axis a × e_z = (ay, −ax, 0), of length sin(angle)
    return w, ay * s, -ax * s, 0.0


def _rotmat(w: float, x: float, y: float, z: float) -> tuple[float, ...]:
    """Row-major rotation matrix of a unit quaternion (sensor → earth)."""
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz, wx, wy, wz = x * y, x * z, y * z, w * x, w * y, w * z
    return (
        1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy),
        2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx),
        2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy),
    )  # fmt: skip


class OrientationEKF:
    """Orientation and gyro bias of one IMU, sample by sample (see the module docstring).

    ``step(gyr, acc, mag, rest)`` takes one sample (sequences of 3 floats: rad/s, m/s², µT or None;
    sensor frame; ``rest`` from ``detect_rest``). After it, ``quat`` is sensor → earth (w, x, y, z),
    ``bias`` the gyro bias (rad/s) and ``std`` the 1σ orientation error about earth x, y, z (rad)
    at the last correction.
    """

    def __init__(self, cfg: FusionConfig, rate_hz: float, record_knots: bool = False):
        problems = cfg.validate()
        if not rate_hz > 0:
            problems.append(f"sample rate must be > 0, got {rate_hz}")
        if problems:
            raise ValueError("; ".join(problems))
        self.cfg = cfg
        self.dt = 1.0 / rate_hz
        self.k = max(1, round(rate_hz / cfg.correction_rate))  # samples per correction
        f_corr = rate_hz / self.k  # actual correction rate, Hz
        span = self.k * self.dt  # s between corrections

        self.kf = KalmanFilter(dim_x=6, dim_z=6)
        self.kf.Q = np.diag([cfg.gyro_noise**2 * span] * 3 + [cfg.bias_walk**2 * span] * 3)
        self.kf.H = np.vstack([_H_GRAVITY, _H_HEADING, _H_REST])  # layout; updates pass their rows
        self._z_att = np.zeros((3, 1))  # gravity x, y and heading measurement
        self._R_att = np.diag([cfg.acc_noise**2 * f_corr] * 2 + [cfg.mag_noise**2 * f_corr])
        self._H_att = np.vstack([_H_GRAVITY, _H_HEADING])
        self._R_rest = np.eye(3) * cfg.rest_noise**2 * f_corr
        # The force's low-pass gain per sample; the same low-pass at the correction rate gives M's lag.
        self._lp_gain = 1.0 - math.exp(-self.dt / cfg.acc_lowpass_time)
        self._lag_gain = 1.0 - math.exp(-span / cfg.acc_lowpass_time)
        self._use_mag = cfg.use_magnetometer
        self._mag_ref_samples = max(1, round(cfg.mag_reference_time * rate_hz))
        self._mag_cos_gate = math.cos(math.radians(cfg.mag_innovation_gate_deg))
        self._mag_dip_gate = math.radians(cfg.mag_dip_gate_deg)
        self._mag_settle = round(cfg.mag_undisturbed_time * f_corr)  # corrections of agreement needed
        self._z3 = np.zeros((3, 1))

        self.q = (1.0, 0.0, 0.0, 0.0)
        self.b = [0.0, 0.0, 0.0]
        self.var = (1.0, 1.0, 1.0)
        self.initialised = False
        self._acc_lp = (0.0, 0.0, GRAVITY)  # low-passed specific force, earth frame, m/s²
        self._acc_n = 0  # samples low-passed so far
        self._rs: list[tuple[float, ...]] = []  # R of each sample since the last correction
        self._csum = np.zeros(9)  # C = Σ R·dt since the start
        self._c_lp = np.zeros(9)  # lowpass(C), at the correction rate
        self._corrections = 0
        self._lag = np.zeros(9)  # M = C − lowpass(C): the low-passed force's orientation error is δθ + M·δb
        self._wsum = [0.0, 0.0, 0.0, 0]  # Σ (ω − b) over rest samples since then, and their count
        self._n = 0  # samples since the last correction
        self._mag_stats = [0.0, 0.0, 0]  # Σ norm, Σ dip, count (reference field)
        self._mag_ref = (0.0, 0.0)  # (norm µT, dip rad)
        self._mag_agree = self._mag_settle  # corrections in a row with an undisturbed field
        self.knots: list[Knot] | None = [] if record_knots else None
        self._samples = 0  # samples taken (for the knots' indices)

    @property
    def quat(self) -> np.ndarray:
        return np.array(self.q)

    @property
    def bias(self) -> np.ndarray:
        return np.array(self.b)

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(self.var)

    def initialise(self, acc, mag=None) -> None:
        """Inclination from the specific force; heading from the field if ``mag`` is given, else 0."""
        cfg = self.cfg
        q = _quat_from_gravity(*acc)
        tilt_var = math.radians(cfg.tilt_init_std_deg) ** 2
        heading_var = tilt_var
        if mag is not None:
            r = _rotmat(*q)
            mx = r[0] * mag[0] + r[1] * mag[1] + r[2] * mag[2]
            my = r[3] * mag[0] + r[4] * mag[1] + r[5] * mag[2]
            half = 0.5 * math.atan2(mx, my)  # turn about earth z until the field points north (+y)
            c, s = math.cos(half), math.sin(half)
            w, x, y, z = q
            q = (c * w - s * z, c * x - s * y, c * y + s * x, c * z + s * w)
            heading_var = math.radians(cfg.heading_init_std_deg) ** 2
        self.q = q
        self._acc_lp = (0.0, 0.0, 0.0)  # the low-pass starts at the first sample's force (gain 1)
        self.kf.P = np.diag([tilt_var, tilt_var, heading_var] + [cfg.bias_init_std**2] * 3)
        self.kf.x = np.zeros((6, 1))
        self.var = (tilt_var, tilt_var, heading_var)  # of δθ (rad²) after the last correction
        self.initialised = True
        if self.knots is not None:
            P = self.kf.P.copy()
            self.knots.append(Knot(-1, q, P, np.eye(6), q, (0.0, 0.0, 0.0), P))

    def step(self, gyr, acc, mag=None, rest: bool = False) -> None:
        """Advance by one sample: gyro (rad/s), specific force (m/s²), field (µT) or None, and
        whether the sample lies in a rest phase (``detect_rest``)."""
        if not self.initialised:
            self.initialise(acc, mag if self.cfg.use_magnetometer else None)
        b = self.b
        wx, wy, wz = gyr[0] - b[0], gyr[1] - b[1], gyr[2] - b[2]

        # Strapdown integration of the bias-corrected rate.
        w, x, y, z = self.q
        rate = math.sqrt(wx * wx + wy * wy + wz * wz)
        if rate > 1e-12:
            half = 0.5 * rate * self.dt
            c, s = math.cos(half), math.sin(half) / rate
            ux, uy, uz = wx * s, wy * s, wz * s
            w, x, y, z = (
                c * w - x * ux - y * uy - z * uz,
                c * x + w * ux + y * uz - z * uy,
                c * y + w * uy + z * ux - x * uz,
                c * z + w * uz + x * uy - y * ux,
            )
            self.q = (w, x, y, z)
        r = _rotmat(w, x, y, z)
        self._rs.append(r)

        # Earth-frame low-pass of the specific force.
        ax, ay, az = acc
        fx = r[0] * ax + r[1] * ay + r[2] * az
        fy = r[3] * ax + r[4] * ay + r[5] * az
        fz = r[6] * ax + r[7] * ay + r[8] * az
        g = self._lp_gain
        if self._acc_n * g < 1.0:  # the first acc_lowpass_time: the running mean
            self._acc_n += 1
            g = max(g, 1.0 / self._acc_n)
        lx, ly, lz = self._acc_lp
        self._acc_lp = (lx + g * (fx - lx), ly + g * (fy - ly), lz + g * (fz - lz))

        if rest:
            ws = self._wsum
            ws[0] += wx
            ws[1] += wy
            ws[2] += wz
            ws[3] += 1

        self._n += 1
        self._samples += 1
        if self._n >= self.k:
            self._correct(r, mag if self._use_mag else None)

    def _correct(self, r: tuple[float, ...], mag) -> None:
        """Covariance over the last ``k`` samples, then the gravity, heading and rest updates."""
        kf = self.kf
        rsum = np.array(self._rs).sum(axis=0) * self.dt  # Σ R·dt
        kf.F[0:3, 3:6] = -rsum.reshape(3, 3)
        kf.predict()
        self._rs = []
        self._n = 0
        # M = C − lowpass(C), the low-pass at the correction rate (C is smooth on that scale),
        # starting as a running mean like the force's.
        c, y = self._csum, self._c_lp
        c += rsum
        self._corrections += 1
        y += max(self._lag_gain, 1.0 / self._corrections) * (c - y)
        self._lag = c - y
        if self.knots is not None:
            q_prior, P_prior, F = self.q, kf.P.copy(), kf.F.copy()

        # Gravity and heading rows [0, 1, 2] of the measurement vector, in one update where both hold.
        z, R, H = self._z_att, self._R_att, self._H_att
        lx, ly, lz = self._acc_lp
        norm = math.sqrt(lx * lx + ly * ly + lz * lz)
        z[0, 0] = lx / norm
        z[1, 0] = ly / norm
        m = self._lag  # the low-passed force lags behind: its error is δθ + M·δb
        H[0, 3], H[0, 4], H[0, 5] = -m[3], -m[4], -m[5]
        H[1, 3], H[1, 4], H[1, 5] = m[0], m[1], m[2]
        heading = self._heading(r, mag) if mag is not None else None
        if heading is not None:
            z[2, 0] = heading
            kf.update_sequential(0, z, R, H)
        else:
            kf.update_sequential(0, z[:2], R[:2, :2], H[:2])

        ws = self._wsum
        if ws[3]:
            n = ws[3]
            self._z3[0, 0], self._z3[1, 0], self._z3[2, 0] = ws[0] / n, ws[1] / n, ws[2] / n
            kf.update_sequential(3, self._z3, self._R_rest * (self.k / n), _H_REST)
            self._wsum = [0.0, 0.0, 0.0, 0]

        self._inject()
        P = kf.P
        self.var = (P[0, 0], P[1, 1], P[2, 2])
        if self.knots is not None:
            self.knots.append(Knot(self._samples - 1, q_prior, P_prior, F, self.q, tuple(self.b), P.copy()))

    def _heading(self, r: tuple[float, ...], mag) -> float | None:
        """Heading innovation atan2(m_e,x, m_e,y) in rad, or None while the field looks disturbed."""
        mx, my, mz = mag
        mn = math.sqrt(mx * mx + my * my + mz * mz)
        if mn <= 0:
            return None
        ex = r[0] * mx + r[1] * my + r[2] * mz
        ey = r[3] * mx + r[4] * my + r[5] * mz
        ez = r[6] * mx + r[7] * my + r[8] * mz
        dip = math.asin(max(-1.0, min(1.0, -ez / mn)))
        stats = self._mag_stats
        if stats[2] < self._mag_ref_samples // self.k + 1:  # the field of the start is the reference
            stats[0] += mn
            stats[1] += dip
            stats[2] += 1
            self._mag_ref = (stats[0] / stats[2], stats[1] / stats[2])
        ref_norm, ref_dip = self._mag_ref
        if abs(mn - ref_norm) > self.cfg.mag_norm_gate * ref_norm or abs(dip - ref_dip) > self._mag_dip_gate:
            self._mag_agree = 0
            return None
        self._mag_agree += 1
        if self._mag_agree <= self._mag_settle:  # just back from a disturbance: not yet trusted
            return None
        horizontal = math.hypot(ex, ey)
        if horizontal <= 1e-9 * mn or ey / horizontal < self._mag_cos_gate:  # cos(innovation) = ey/h
            return None
        # A tilt error turns the steep field's vertical part into a horizontal one:
        # ∂z/∂δθ = [−m_z·m_x/h², −m_z·m_y/h², 1] (earth frame), so H carries that coupling.
        H, c = self._H_att, -ez / (horizontal * horizontal)
        H[2, 0], H[2, 1] = c * ex, c * ey
        return math.atan2(ex, ey)

    def _inject(self) -> None:
        """Fold the error state into the nominal quaternion and bias; reset it to zero."""
        e = self.kf.x
        dx, dy, dz = e[0, 0], e[1, 0], e[2, 0]
        bx, by, bz = e[3, 0], e[4, 0], e[5, 0]
        b = self.b
        b[0] += bx
        b[1] += by
        b[2] += bz
        hx, hy, hz = 0.5 * dx, 0.5 * dy, 0.5 * dz  # q ← Exp(δθ) ⊗ q, first order, renormalised
        w, x, y, z = self.q
        w, x, y, z = (
            w - hx * x - hy * y - hz * z,
            x + hx * w + hy * z - hz * y,
            y + hy * w + hz * x - hx * z,
            z + hz * w + hx * y - hy * x,
        )
        n = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
        self.q = (w * n, x * n, y * n, z * n)
        # The low-passed force lives in the estimated earth frame: rotate it alike, each past sample
        # by its own error (δθ + M·δb on average).
        m = self._lag
        dx += m[0] * bx + m[1] * by + m[2] * bz
        dy += m[3] * bx + m[4] * by + m[5] * bz
        dz += m[6] * bx + m[7] * by + m[8] * bz
        lx, ly, lz = self._acc_lp
        self._acc_lp = (lx + dy * lz - dz * ly, ly + dz * lx - dx * lz, lz + dx * ly - dy * lx)
        e[:] = 0.0
