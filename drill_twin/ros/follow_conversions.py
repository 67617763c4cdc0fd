"""The rig follower's topic contract, as pure functions: ``rig/*`` in, ``estimate/*`` and /diagnostics out.

In (relative names, one per :data:`drill_twin.follow.signals.CHANNELS`): ``rig/<channel>``,
geometry_msgs/Vector3Stamped, value in ``vector.z`` (SI: rad/s, N·m, N, m), ``header.stamp`` the measurement time
(a zero stamp means "now": the receive time is used). Out (stamped with the data time they describe):

- ``estimate/bit_angular_velocity``: geometry_msgs/TwistWithCovarianceStamped, ``twist.angular.z`` = bit speed
  [rad/s], ``covariance[35]`` its variance [rad²/s²] (the other rotational variances -1: not estimated, linear 0);
- ``estimate/friction``: diagnostic_msgs/DiagnosticArray, one status per friction interval (name
  ``rig_follower: friction <interval>``) with friction, std, lo, hi (±2σ), md_top_m, md_bottom_m;
- ``estimate/vibration_state``: DiagnosticArray, status ``rig_follower: vibration`` with regime, severity,
  stuck fraction, stick-slip probability (fraction of members) and the bit-speed statistics of the window;
- ``estimate/surface_torque``: geometry_msgs/Vector3Stamped, z = the ensemble's predicted surface torque [N·m].
"""
from __future__ import annotations

import math
from typing import Any, Mapping

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import TwistWithCovarianceStamped, Vector3Stamped

from ..follow.report import BAND_SIGMAS
from ..follow.signals import CHANNEL_NAMES
from . import conversions as C

RIG_TOPICS: tuple[tuple[str, type], ...] = tuple((f"rig/{name}", Vector3Stamped) for name in CHANNEL_NAMES)
ESTIMATE_TOPICS: tuple[tuple[str, type], ...] = (
    ("estimate/bit_angular_velocity", TwistWithCovarianceStamped),
    ("estimate/friction", DiagnosticArray),
    ("estimate/vibration_state", DiagnosticArray),
    ("estimate/surface_torque", Vector3Stamped),
)
_OK, _WARN, _ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


def stamp_s(msg: Any, receive_s: float) -> float:
    """A rig message's measurement time [s]: its header stamp, or ``receive_s`` when the stamp is zero."""
    st = msg.header.stamp
    t = st.sec + 1e-9 * st.nanosec
    return t if t > 0.0 else float(receive_s)


def stamp_of(t_s: float) -> Time:
    return C.stamp_from_ns(round(max(0.0, t_s) * 1e9))


def bit_speed_message(est: Any) -> TwistWithCovarianceStamped:
    m = TwistWithCovarianceStamped()
    m.header.stamp = stamp_of(est.t_s)
    m.header.frame_id = C.FRAME_ID
    m.twist.twist.angular.z = C._f(est.bit_speed_rad_s)
    cov = [0.0] * 36
    cov[21] = cov[28] = -1.0  # roll and pitch rates: not estimated
    sd = est.bit_speed_std_rad_s
    cov[35] = float(sd * sd) if math.isfinite(sd) else -1.0
    m.twist.covariance = cov
    return m


def torque_message(est: Any) -> Vector3Stamped:
    m = Vector3Stamped()
    m.header.stamp = stamp_of(est.t_s)
    m.header.frame_id = C.FRAME_ID
    m.vector.z = C._f(est.surface_torque_pred_n_m)
    return m


def friction_message(est: Any, intervals: Any, hardware_id: str, observed: Any = None) -> DiagnosticArray:
    """One status per friction interval; ``observed`` (K,) false: the surface torque does not see the interval (no
    wall force while rotating), its factor is the prior's (WARN, "not observed")."""
    statuses = []
    for k, iv in enumerate(intervals):
        mu, sd = float(est.friction[k]), float(est.friction_std[k])
        seen = True if observed is None else bool(observed[k])
        band = f"{mu:.3f} ± {BAND_SIGMAS * sd:.3f}" + ("" if seen else " (not observed: the prior)")
        values = {"friction": mu, "std": sd, "lo": mu - BAND_SIGMAS * sd, "hi": mu + BAND_SIGMAS * sd,
                  "md_top_m": iv.md_top_m, "md_bottom_m": iv.md_bottom_m, "observed": 1.0 if seen else 0.0}
        statuses.append(C.status_message(f"rig_follower: friction {iv.name}", _OK if seen else _WARN, band,
                                         hardware_id, values))
    return C.diagnostics_message(statuses, stamp_of(est.t_s))


def vibration_message(est: Any, hardware_id: str) -> DiagnosticArray:
    v = est.vibration
    regime = str(v.get("regime", "not_evaluated"))
    values = {"regime": regime, "stick_slip_severity": v.get("severity"), "stick_time_fraction":
              v.get("stuck_fraction"), "stick_slip_probability": est.stick_slip_probability,
              "bit_speed_mean_rad_s": v.get("bit_speed_mean_rad_s"), "bit_speed_min_rad_s":
              v.get("bit_speed_min_rad_s"), "bit_speed_max_rad_s": v.get("bit_speed_max_rad_s")}
    status = C.status_message("rig_follower: vibration", C.vibration_level(regime), regime, hardware_id, values)
    return C.diagnostics_message([status], stamp_of(est.t_s))


def estimate_messages(est: Any, intervals: Any, hardware_id: str, observed: Any = None) -> dict[str, Any]:
    """Every ``estimate/*`` message of one estimate, by topic (``observed``: friction_message's)."""
    return {"estimate/bit_angular_velocity": bit_speed_message(est),
            "estimate/friction": friction_message(est, intervals, hardware_id, observed),
            "estimate/vibration_state": vibration_message(est, hardware_id),
            "estimate/surface_torque": torque_message(est)}


def _trip_values(follower: Any) -> dict[str, Any]:
    """The tripping observer's counts (follow/tripping.py) and its last pick-up / slack-off pair's innovation [N]."""
    trip = follower.tripping
    if trip is None:
        return {}
    out: dict[str, Any] = {"trip_direction": trip.direction or "none", "trip_pairs": trip.pairs,
                           "trip_pick_up_samples": trip.samples["pick_up"],
                           "trip_slack_off_samples": trip.samples["slack_off"]}
    if follower.hook_innovations:
        last = follower.hook_innovations[-1]
        out.update({"trip_drag_measured_n": last.measured_n_m, "trip_drag_predicted_n": last.predicted_n_m,
                    "trip_drag_normalized": last.normalized})
    return out


def diagnostics_statuses(follower: Any, now_s: float, timing: Mapping[str, float], hardware_id: str
                         ) -> list[DiagnosticStatus]:
    """/diagnostics of the follower: inputs (rates, gaps, late, stale), innovation statistics with where the bit
    speed comes from (``bit_speed_source``: waves, predicted through a dropout, or the ensemble), timing."""
    problems = follower.input_problems(now_s)
    stale = any("stale" in p for p in problems)
    level = _ERROR if stale else (_WARN if problems else _OK)
    values: dict[str, Any] = {}
    for name, r in follower.inputs.report().items():
        for key in ("received", "rejected", "late", "duplicates", "reordered", "gaps", "max_gap_s", "rate_hz",
                    "jitter_s"):
            values[f"{name}.{key}"] = r[key]
    inputs = C.status_message("rig_follower: inputs", level, "; ".join(problems[:3]) or "ok", hardware_id, values)
    st = follower.innovation_stats()
    nis = st.get("nis", math.nan)
    consistent = st.get("window", 0) == 0 or 0.1 <= nis <= 10.0
    innov = C.status_message("rig_follower: innovation", _OK if consistent else _WARN,
                             "ok" if consistent else f"NIS {nis:.2f} outside 0.1-10: the model does not explain "
                             "the torque", hardware_id, {**st, "resampled": follower.resampled,
                                                        "bit_speed_source": follower.bit_speed_source or "n/a",
                                                        "wave_estimates": follower.wave_estimates,
                                                        "still_torques": follower.still_torques,
                                                        **_trip_values(follower)})
    loop = C.status_message("rig_follower: timing", _OK, "ok", hardware_id, dict(timing))
    return [inputs, innov, loop]


__all__ = ["ESTIMATE_TOPICS", "RIG_TOPICS", "bit_speed_message", "diagnostics_statuses", "estimate_messages",
           "friction_message", "stamp_of", "stamp_s", "torque_message", "vibration_message"]
