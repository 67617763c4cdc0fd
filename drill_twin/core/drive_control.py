"""The top drive's digital control and the stick-slip mitigation controllers (docs/CONTROL.md, MODEL.md 3.8).

Everything here runs once per control period h, between integration steps (the inputs are held over a step):

- the drive's own PI speed controller (``drive.mode = pi``), as a rig's drive runs it: digital at the drive's
  rate (h = ``sim.dt_s``, 1 kHz), position form with forward-Euler integral, clamped to ±``torque_limit_n_m``,
  slew-limited to ``torque_rate_limit_n_m_s`` and with conditional integration as anti-windup. The motor torque
  it computes is held over the next step (the kernel sees a torque-driven rotor, ``rotor.drive_rhs``);
- a stick-slip controller (``drive.controller``) that sits between the driller's speed setpoint Omega and the
  drive and only changes the speed setpoint, from what a rig measures: the top-drive speed and the surface torque.

  ``softspeed`` (Kyllingstad & Nessjoen 2009, SPE/IADC 119660): the drive is made to look, to the string, like
  the impedance Z_d(i w) = K_p + i w J_v + K_i/(i w) with K_p = Z = J_p sqrt(G rho) (the pipe's characteristic
  impedance) and K_i = J_v w_s^2 (the reactance vanishes at the stick-slip frequency w_s), so a torsional wave
  arriving at the top at w_s is absorbed instead of reflected. Through the speed setpoint this is a virtual
  rotor: J_v dw_v/dt = K_p (Omega - w_v) + K_i int(Omega - w_v) - T_meas, setpoint = w_v (the stiff speed loop
  makes the drive follow it).
  ``ztorque`` (Dwars 2015, SPE/IADC 173037, torque feedback): setpoint = Omega - (T_meas - T_lp)/Z, T_lp the
  surface torque low-passed with time constant tau = filter_periods * 2 pi / w_s, so that only the torque's
  oscillation moves the speed (a wave-absorbing top boundary T' = -Z w' above w ~ 1/tau; the mean speed stays
  Omega).

The controllers are numba-compiled scalar functions on one float array (:data:`N_CTL` entries: parameters, then
state), so the same code runs in-loop in :func:`.integrate.advance` (every step, for the Simulator and the batch
engine) and in the ROS node ``stickslip_controller`` (every message of ``drive/joint_states``).
"""
from __future__ import annotations

import math

import numpy as np

from . import rotor as R
from ._jit import kernel
from .errors import ParameterError

SQRT2 = math.sqrt(2.0)
MEAS_FILTER_RATIO = 20.0  # ztorque: the torque's low-pass time constant is tau / this (0.32 s on the default string)
KIND_NONE, KIND_SOFTSPEED, KIND_ZTORQUE = 0, 1, 2
KINDS = {"none": KIND_NONE, "softspeed": KIND_SOFTSPEED, "ztorque": KIND_ZTORQUE}
KIND_NAMES = {v: k for k, v in KINDS.items()}

# --- the control array: parameters ---------------------------------------------------------------------------------
(C_KIND, C_KP, C_KI, C_JV, C_Z, C_TAU, C_WMAX, C_TRATE,
 # --- state ---------------------------------------------------------------------------------------------------------
 C_ACTIVE, C_INIT, C_WV, C_IV, C_TMEAS, C_TLP, C_TSLOPE, C_TF, C_TPREV, C_DRIVE_INIT) = range(18)
N_CTL = 18
N_CTL_PARAM = C_ACTIVE  # entries before C_INIT are parameters; the rest is state (zeroed by :func:`reset_state`)
#: The state entries c[N_CTL_PARAM:] by name (C_ACTIVE ... C_DRIVE_INIT): what a live log must carry so that a
#: re-simulation continues the drive's rate limiter and the controller exactly (drive/setpoints, resimulate).
STATE_NAMES: tuple[str, ...] = ("active", "init", "virtual_speed", "virtual_integral", "measured_torque",
                                "lowpass_torque", "torque_slope", "filtered_torque", "motor_torque", "drive_started")
assert len(STATE_NAMES) == N_CTL - N_CTL_PARAM


# --- the drive's digital PI -----------------------------------------------------------------------------------------
@kernel
def drive_pi(s, speed_setpoint, p, c, h, commit):
    """Motor torque [N m] of the digital PI drive for the next period ``h`` [s]; with ``commit`` the integral
    (s[S_ZPI], rad) and the rate limiter's memory advance."""
    err = speed_setpoint - s[R.S_WTD]
    raw = p[R.P_KPI] * err + p[R.P_KII] * s[R.S_ZPI]
    lim = p[R.P_TLIM]
    t = min(max(raw, -lim), lim)
    rate = c[C_TRATE]
    if rate > 0.0 and c[C_DRIVE_INIT] != 0.0:
        prev = c[C_TPREV]
        t = min(max(t, prev - rate * h), prev + rate * h)
    if commit:
        # conditional integration: freeze while the output is held back in the direction of the error
        held = (raw - t) * err > 0.0
        if not held:
            s[R.S_ZPI] += h * err
        c[C_TPREV] = t
        c[C_DRIVE_INIT] = 1.0
    return t


# --- the stick-slip controllers -------------------------------------------------------------------------------------
@kernel
def controller_speed(c, omega, w_meas, t_meas, h, commit):
    """The speed setpoint [rad/s] a controller gives the drive for driller's setpoint ``omega`` [rad/s], measured
    top-drive speed ``w_meas`` [rad/s] and surface torque ``t_meas`` [N m], over the next ``h`` [s]. ``commit``
    advances the controller's state. Kind none: ``omega``."""
    kind = int(c[C_KIND])
    if kind == KIND_NONE or c[C_ACTIVE] == 0.0:
        return omega
    if c[C_INIT] == 0.0:  # bumpless start: the virtual rotor at the measured speed, carrying the measured torque
        if not commit:
            return omega
        c[C_WV] = w_meas
        c[C_IV] = t_meas / c[C_KI] if c[C_KI] > 0.0 else 0.0
        c[C_TLP] = t_meas
        c[C_TF] = t_meas
        c[C_TSLOPE] = 0.0
        c[C_INIT] = 1.0
    wmax = min(c[C_WMAX], 2.0 * omega)  # the setpoint stays in [0, 2 Omega]: a deviation of at most Omega
    if kind == KIND_SOFTSPEED:
        wv = c[C_WV]
        err = omega - wv
        drive = c[C_KP] * err + c[C_KI] * c[C_IV]
        out = min(max(wv, 0.0), wmax)
        if commit:
            wv += h * (drive - t_meas) / c[C_JV]
            iv = c[C_IV] + h * err
            if wv < 0.0:  # the drive does not reverse: hold at 0 and stop winding the integral further
                wv = 0.0
                iv = c[C_IV]
            elif wv > wmax:
                wv = wmax
                iv = c[C_IV]
            c[C_WV], c[C_IV] = wv, iv
        return out
    # KIND_ZTORQUE: the torque's slow part from a type-2 tracking filter (no lag behind a torque ramp)
    tlp, tf = c[C_TLP], c[C_TF]
    out = min(max(omega - (tf - tlp) / c[C_Z], 0.0), wmax)
    if commit:
        # the measured torque, low-passed at MEAS_FILTER_RATIO * w_s: no gain left at the drive's own resonance
        a = h / (c[C_TAU] / MEAS_FILTER_RATIO + h)
        tf += a * (t_meas - tf)
        c[C_TF] = tf
        wf = 1.0 / c[C_TAU]
        e = tf - tlp
        slope = c[C_TSLOPE] + h * wf * wf * e
        c[C_TSLOPE] = slope
        c[C_TLP] = tlp + h * (slope + SQRT2 * wf * e)  # semi-implicit Euler, zeta = 1/sqrt(2)
    return out


@kernel
def drive_inputs(s, u, p, c, h, ue, commit):
    """The inputs the kernel holds over the next step of ``h`` [s]: ``ue`` = ``u`` with the speed setpoint from
    the controller and, for the PI drive, the motor torque in ue[U_TORQUE]."""
    ue[R.U_SPEED] = controller_speed(c, u[R.U_SPEED], s[R.S_WTD], c[C_TMEAS], h, commit)
    ue[R.U_WOB] = u[R.U_WOB]
    ue[R.U_TORQUE] = u[R.U_TORQUE]
    ue[R.U_BLOCKV] = u[R.U_BLOCKV]
    if int(p[R.P_MODE]) == R.MODE_PI:
        ue[R.U_TORQUE] = drive_pi(s, ue[R.U_SPEED], p, c, h, commit)


def reset_state(c: np.ndarray, active: bool = True, surface_torque_n_m: float = 0.0) -> None:
    """Zero the state part of control array ``c`` (a new start); the measured torque starts at the given one.
    ``active``: whether the stick-slip controller acts (in-loop runs switch it on when drilling begins)."""
    c[N_CTL_PARAM:] = 0.0
    c[C_ACTIVE] = 1.0 if active else 0.0
    c[C_TMEAS] = surface_torque_n_m


def set_active(c: np.ndarray, active: bool) -> None:
    """Switch the stick-slip controller on (bumpless: it starts from the next measurement) or off."""
    if bool(c[C_ACTIVE]) != bool(active):
        c[C_ACTIVE] = 1.0 if active else 0.0
        c[C_INIT] = 0.0


# --- the figures the controllers are tuned from ---------------------------------------------------------------------
def drive_label(cfg) -> str:
    """The drive a verdict assumes: ``drive.mode``, plus ``+controller`` when one acts (``pi+softspeed``)."""
    d = getattr(cfg, "drive", None)
    mode = str(getattr(d, "mode", "speed"))
    ctl = str(getattr(d, "controller", "none"))
    return mode if ctl == "none" else f"{mode}+{ctl}"


def pipe_polar_moment_m4(od_m: float, id_m: float) -> float:
    return math.pi / 32.0 * (od_m**4 - id_m**4)


def pipe_impedance(cfg) -> float:
    """Z = J_p sqrt(G rho) [N m s/rad]: the drill pipe's characteristic torsional impedance (5-in pipe: 510)."""
    p = cfg.pipe
    return pipe_polar_moment_m4(p.od_m, p.id_m) * math.sqrt(p.shear_modulus_pa * p.density_kg_m3)


def bha_polar_inertia(cfg) -> float:
    """J of the collars [kg m^2] (``bha.inertia_kg_m2`` if set), the lumped mass at the bottom of the string."""
    b = cfg.bha
    if b.inertia_kg_m2 > 0.0:
        return b.inertia_kg_m2
    return b.density_kg_m3 * pipe_polar_moment_m4(b.collar_od_m, b.collar_id_m) * b.length_m


def first_torsional_frequency(cfg) -> float:
    """w_1 [rad/s] of the pipe with the top fixed and the BHA's inertia at the bottom: the lowest root of
    tan(w L/c) = G J_p / (c J_BHA w), c = sqrt(G/rho) (MODEL.md 7.4; 0.980 rad/s on the default string)."""
    p = cfg.pipe
    c = math.sqrt(p.shear_modulus_pa / p.density_kg_m3)
    gj = p.shear_modulus_pa * pipe_polar_moment_m4(p.od_m, p.id_m)
    jb = bha_polar_inertia(cfg)
    top = math.pi * c / (2.0 * p.length_m)  # tan's first pole
    f = lambda w: math.tan(w * p.length_m / c) - gj / (c * jb * w)  # noqa: E731 - a local root function
    from scipy.optimize import brentq  # here, not at the top: scipy.optimize costs sim_node 0.35 s of start-up

    return brentq(f, 1e-9 * top, top * (1.0 - 1e-12), xtol=1e-12)


def stick_slip_period(cfg) -> float:
    """The stick-slip period the controllers are tuned to [s]: ``controller.period_s``, or 0 = 2 pi / w_1."""
    return cfg.controller.period_s if cfg.controller.period_s > 0.0 else 2.0 * math.pi / first_torsional_frequency(cfg)


def drive_impedance(w: np.ndarray, kp: float, ki: float, j: float) -> np.ndarray:
    """Z_d(i w) = K_p + i w J + K_i/(i w) [N m s/rad] of a PI-controlled rotor (torque per speed deviation)."""
    w = np.asarray(w, dtype=float)
    return kp + 1j * (w * j - ki / w)


def reflection_coefficient(z_pipe: float, z_drive) -> np.ndarray:
    """Speed-wave reflection coefficient r = (Z - Z_d)/(Z + Z_d) at the top (-1 = ideal speed drive, 0 = matched)."""
    return (z_pipe - np.asarray(z_drive)) / (z_pipe + np.asarray(z_drive))


def controller_gains(cfg, period_s: float | None = None) -> dict[str, float]:
    """The controller's gains from the configuration: Z [N m s/rad], w_s [rad/s], K_p, K_i, J_v, tau [s]."""
    cc = cfg.controller
    z = cc.impedance_n_m_s_rad if cc.impedance_n_m_s_rad > 0.0 else pipe_impedance(cfg)
    period = stick_slip_period(cfg) if period_s is None else period_s
    ws = 2.0 * math.pi / period
    jv = cc.inertia_kg_m2 if cc.inertia_kg_m2 > 0.0 else z / ws  # 0: Q = J_v w_s / Z = 1, a broadband match
    return {"impedance_n_m_s_rad": z, "period_s": period, "omega_s_rad_s": ws, "kp_n_m_s_rad": z,
            "ki_n_m_rad": jv * ws * ws, "inertia_kg_m2": jv, "tau_s": cc.filter_periods * period}


def pack_control(cfg, kind: str | None = None, period_s: float | None = None) -> np.ndarray:
    """The control array for ``cfg`` (``kind`` overrides ``drive.controller``), its state zeroed."""
    kind = cfg.drive.controller if kind is None else kind
    if kind not in KINDS:
        raise ParameterError("drive.controller", kind, "one of " + ", ".join(repr(k) for k in KINDS))
    c = np.zeros(N_CTL)
    c[C_KIND] = KINDS[kind]
    c[C_TRATE] = cfg.drive.torque_rate_limit_n_m_s
    c[C_WMAX] = cfg.drive.max_rotary_speed_rpm * math.pi / 30.0
    if kind != "none":
        g = controller_gains(cfg, period_s)
        c[C_KP], c[C_KI], c[C_JV] = g["kp_n_m_s_rad"], g["ki_n_m_rad"], g["inertia_kg_m2"]
        c[C_Z], c[C_TAU] = g["impedance_n_m_s_rad"], g["tau_s"]
    return c


class Controller:
    """A stick-slip controller as a rig-software component: feed it measurements, get speed setpoints.

    The ROS node ``stickslip_controller`` wraps one; :func:`controller_speed` is the very function the in-loop
    runs use. ``kind``: 'softspeed' | 'ztorque'; gains from ``cfg`` (:func:`controller_gains`).
    """

    def __init__(self, cfg, kind: str, period_s: float | None = None) -> None:
        if kind == "none":
            raise ParameterError("controller kind", kind, "'softspeed' or 'ztorque'")
        self.kind = kind
        self.cfg = cfg
        self.gains = controller_gains(cfg, period_s)
        self._c = pack_control(cfg, kind, period_s)
        reset_state(self._c)  # active: it acts from its first update

    def retune(self, period_s: float) -> None:
        """New stick-slip period [s]: new K_i and tau, the state kept (the rotor's speed and torque continue)."""
        g = controller_gains(self.cfg, period_s)
        t_drive = self._c[C_KI] * self._c[C_IV]
        self.gains = g
        self._c[C_KI], self._c[C_TAU] = g["ki_n_m_rad"], g["tau_s"]
        if g["ki_n_m_rad"] > 0.0:
            self._c[C_IV] = t_drive / g["ki_n_m_rad"]  # bumpless: the integral term's torque is kept

    def reset(self) -> None:
        reset_state(self._c)  # the next update starts the controller afresh from its measurements

    @property
    def virtual_speed_rad_s(self) -> float:
        return float(self._c[C_WV])

    def update(self, omega_rad_s: float, speed_rad_s: float, torque_n_m: float, h_s: float) -> float:
        """One control period: the speed setpoint [rad/s] for the next ``h_s`` [s]."""
        return float(controller_speed(self._c, float(omega_rad_s), float(speed_rad_s), float(torque_n_m),
                                      float(h_s), True))


def estimate_period(t_s: np.ndarray, torque_n_m: np.ndarray, lo_s: float = 1.0, hi_s: float = 30.0) -> float:
    """The dominant period [s] of the surface torque over samples (t_s, torque): the highest peak of its
    autocorrelation at lags in [lo_s, hi_s] s (at most half the window), refined by a parabola; 0.0 when there is
    no oscillation to see (no interior peak, or its correlation < 0.3)."""
    t = np.asarray(t_s, dtype=float)
    x = np.asarray(torque_n_m, dtype=float)
    if t.size < 16 or not np.isfinite(x).all():
        return 0.0
    dt = float(np.median(np.diff(t)))
    if dt <= 0.0:
        return 0.0
    x = x - x.mean()
    if float(np.dot(x, x)) <= 0.0:
        return 0.0
    n = x.size
    spec = np.fft.rfft(x, 2 * n)
    ac = np.fft.irfft(spec * np.conj(spec))[:n]
    ac = ac / ac[0]
    lags = np.arange(n) * dt
    lo, hi = int(math.ceil(lo_s / dt)), min(int(hi_s / dt), n // 2)
    if hi <= lo + 2:
        return 0.0
    seg = ac[lo:hi + 1]
    k = int(np.argmax(seg))
    if seg[k] < 0.3 or k == 0 or k == seg.size - 1:
        return 0.0
    i = lo + k  # parabolic refinement of the peak
    y0, y1, y2 = ac[i - 1], ac[i], ac[i + 1]
    den = y0 - 2.0 * y1 + y2
    frac = 0.5 * (y0 - y2) / den if den != 0.0 else 0.0
    return float(lags[i] + frac * dt)


__all__ = ["C_KIND", "Controller", "KINDS", "KIND_NAMES", "N_CTL", "controller_gains", "controller_speed",
           "drive_impedance", "drive_inputs", "drive_pi", "estimate_period", "first_torsional_frequency",
           "pack_control", "pipe_impedance", "reflection_coefficient", "reset_state", "stick_slip_period"]
