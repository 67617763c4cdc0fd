"""Settings of the vibration estimators and their packed form (the float64 vector the njit functions take).

One floor below :mod:`.vibration`, so that :mod:`.params` can hold a :class:`VibrationParams` without importing the
estimators. Thresholds and their sources: docs/MODEL.md section 5.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import ParameterError
from .settings import check_fields, setting

# Packed parameter vector (pack_vibration).
P_WINDOW_S, P_N_BLOCKS, P_BLOCK_S, P_STICK_SPEED, P_SEVERITY_THR, P_SEVERITY_CAP, P_STUCK_FRAC_THR = range(7)
P_MIN_SURFACE, P_IMPACT_RATE_THR, P_IMPACT_MIN_SEP, P_WHIRL_BAND, P_WHIRL_BAND_FRAC, P_WHIRL_MIN_R = range(7, 13)
P_MIN_TURNING, P_STALL_FRAC, P_MAX_SWING, P_BOUNCE_FRAC = range(13, 17)
N_PARAMS = 17


@dataclass(frozen=True)
class VibrationParams:
    """Window and thresholds of the vibration estimators (sources in docs/MODEL.md section 5)."""

    window_s: float = setting(20.0, "s", 0.0, 3600.0, "sliding window of the estimators (NORCE SSIWindowSize)",
                              lo_open=True, live=False)
    n_blocks: int = setting(20, "-", 2, 1000, "sub-blocks of the window: resolution window_s/n_blocks",
                            live=False)
    stick_speed_rad_s: float = setting(0.01, "rad/s", 0.0, 10.0,
                                       "bit stuck when its speed is below this: far under any creep, a held bit "
                                       "(karnopp) is at 0 (MODEL.md 5.3); the seed's regularised model used 0.5")
    severity_threshold: float = setting(0.8, "-", 0.0, 10.0, "stick-slip when (max-min)/(2 mean) reaches this "
                                        "(LAVI)", lo_open=True)
    severity_cap: float = setting(10.0, "-", 1.0, 1000.0, "upper bound of the reported severity")
    stuck_fraction_threshold: float = setting(0.05, "-", 0.0, 1.0, "stick-slip when the stuck time fraction "
                                              "reaches this", lo_open=True)
    min_surface_speed_rad_s: float = setting(1.0, "rad/s", 0.0, 50.0, "bit-speed statistics and severity only "
                                             "from samples with the surface at or above this (NORCE: 2*pi)")
    min_turning_speed_rad_s: float = setting(0.05, "rad/s", 0.0, 50.0, "the top drive turns from this speed: "
                                             "slower (stopped, a connection) nothing torsional is evaluated")
    stall_fraction: float = setting(0.5, "-", 0.0, 1.0, "the bit is also stuck when slower than this fraction of "
                                    "the surface speed (what decides below min_surface_speed_rad_s)", lo_open=True)
    max_swing_fraction: float = setting(1.0, "-", 0.0, 100.0, "never normal when the bit-speed swing max-min "
                                        "exceeds this fraction of the mean rotary speed (torsional_oscillation)",
                                        lo_open=True)
    impact_rate_per_min: float = setting(10.0, "1/min", 0.0, 1e5, "without the axial string (hoist.mode = wob: "
                                         "the WOB imposed, the seed's model) bouncing when low+high wall impacts "
                                         "reach this rate (the seed's lateral proxy, MODEL.md 5.2)", lo_open=True)
    bounce_fraction: float = setting(0.02, "-", 0.0, 1.0, "with the axial string: bit bouncing when the bit is off "
                                     "bottom (WOB 0) for this fraction of the window's drilling time (MODEL.md 5.2)",
                                     lo_open=True)
    impact_min_separation_s: float = setting(0.01, "s", 0.0, 10.0, "a contact onset counts as an impact only "
                                             "after this long out of contact (chatter filter)")
    whirl_dead_band_rad_s: float = setting(0.1, "rad/s", 0.0, 100.0, "whirl 'none' when |mean whirl rate| is "
                                           "at most this")
    whirl_dead_band_fraction: float = setting(0.1, "-", 0.0, 10.0, "... or at most this fraction of |mean BHA "
                                              "speed|")
    whirl_min_radius_m: float = setting(1e-4, "m", 0.0, 1.0, "whirl not evaluated below this RMS orbit radius")
    change_fraction: float = setting(0.1, "-", 0.0, 10.0, "a setpoint change restarts settling only when it moves "
                                     "a setpoint by more than this fraction of its value at the last marked "
                                     "change (any move from 0): a controller's small modulation is no new "
                                     "operating point (0: every change)")

    @property
    def block_s(self) -> float:
        """Length of one window block, s."""
        return self.window_s / self.n_blocks

    def validate(self) -> "VibrationParams":
        """Range-check every field; raise :class:`ParameterError` on the first bad one. Returns self."""
        if isinstance(self.n_blocks, bool) or not isinstance(self.n_blocks, (int, np.integer)):
            raise ParameterError("n_blocks", self.n_blocks, "an integer in [2, 1000]")
        check_fields(self)
        if self.severity_cap < self.severity_threshold:
            raise ParameterError("severity_cap", self.severity_cap,
                                 f"at least severity_threshold = {self.severity_threshold!r}")
        return self


def pack_vibration(params: VibrationParams) -> np.ndarray:
    """Validate ``params`` and pack them into the float64 vector, shape (N_PARAMS,), that the njit functions take."""
    params.validate()
    pv = np.zeros(N_PARAMS)
    pv[P_WINDOW_S] = params.window_s
    pv[P_N_BLOCKS] = params.n_blocks
    pv[P_BLOCK_S] = params.block_s
    pv[P_STICK_SPEED] = params.stick_speed_rad_s
    pv[P_SEVERITY_THR] = params.severity_threshold
    pv[P_SEVERITY_CAP] = params.severity_cap
    pv[P_STUCK_FRAC_THR] = params.stuck_fraction_threshold
    pv[P_MIN_SURFACE] = params.min_surface_speed_rad_s
    pv[P_IMPACT_RATE_THR] = params.impact_rate_per_min
    pv[P_IMPACT_MIN_SEP] = params.impact_min_separation_s
    pv[P_WHIRL_BAND] = params.whirl_dead_band_rad_s
    pv[P_WHIRL_BAND_FRAC] = params.whirl_dead_band_fraction
    pv[P_WHIRL_MIN_R] = params.whirl_min_radius_m
    pv[P_MIN_TURNING] = params.min_turning_speed_rad_s
    pv[P_STALL_FRAC] = params.stall_fraction
    pv[P_MAX_SWING] = params.max_swing_fraction
    pv[P_BOUNCE_FRAC] = params.bounce_fraction
    return pv
