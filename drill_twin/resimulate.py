"""Logs as regression tests: re-run the core on a log's configuration and setpoints, compare with its states.

Timeline: the twin publishes its state every ``every = 1 / (output_rate_hz * dt_s)`` physics steps, so the k-th
state sample of a log (k = 1, 2, ...) is the state after k * every steps from the initial state; the header stamps
step by one period, so a sample that a recorder missed is detected and stepped over. The log must hold the twin
from its start (record offline, or start sim_node with ``start_paused`` and resume it once the recorder runs). A setpoint
(``cmd/*``) is applied before the first sample whose log time is later than the setpoint's log time: that is when
the live node had taken it, to within one publish period (MODEL.md, "Re-simulation"). An offline log therefore
re-simulates exactly (deviation 0); a live log within the error that a one-period shift of each setpoint makes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from .config_io import load_config, parameters_section
from .core.params import SEED_MODEL
from .core.errors import ParameterError
from .core.settings import flatten_mapping
from .core.simulator import Simulator
from .mcap_io import open_log

#: Documented tolerance for a live recording (relative to each quantity's recorded range): a setpoint may be taken
#: one publish period later or earlier than its log time says (MODEL.md section 6).
LIVE_TOLERANCE = 0.05

#: Compared quantities: (name, unit, how to read it from the decoded messages of one sample)
QUANTITIES = (("x_m", "m"), ("y_m", "m"), ("bit_speed_rad_s", "rad/s"), ("top_drive_angle_rad", "rad"),
              ("surface_torque_n_m", "N*m"), ("bit_torque_n_m", "N*m"),
              ("string_speed_rad_s", "rad/s"))  # the largest over the pipe elements, where string/joint_states is
COMMAND_FIELDS = {"cmd/rotary_speed": "rotary_speed_rad_s", "cmd/wob": "wob_n",
                  "cmd/top_drive_torque": "top_drive_torque_n_m"}


@dataclass
class Deviation:
    n_samples: int
    max_abs: dict[str, float]
    scale: dict[str, float]

    @property
    def max_relative(self) -> float:
        """Largest deviation relative to the recorded range of its quantity (max |recorded| over the log)."""
        return max((self.max_abs[k] / self.scale[k] if self.scale[k] > 0 else self.max_abs[k])
                   for k in self.max_abs) if self.max_abs else 0.0


def _config_from_log(log) -> str:
    meta = log.drill_twin_metadata()
    if meta and meta.get("config_yaml"):
        return meta["config_yaml"]
    for m in log.messages(topics=[t for t in log.topics if t.endswith("twin/config")]):
        from rclpy.serialization import deserialize_message
        from std_msgs.msg import String

        return deserialize_message(m.cdr, String).data
    raise ParameterError("log", str(log.path), "a drill_twin log (a 'drill_twin' metadata record or twin/config)")


def _decoded(log):
    """Yield (log_time_ns, relative_topic, decoded message) for commands and the compared state topics."""
    from geometry_msgs.msg import PointStamped
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    types = {"bha/lateral_position": PointStamped, "drive/joint_states": JointState,
             "string/joint_states": JointState}
    types.update({c: Float64 for c in COMMAND_FIELDS})
    wanted = {t: rel for t in log.topics for rel in types if t == rel or t.endswith("/" + rel)}
    for m in log.messages(topics=list(wanted)):
        rel = wanted[m.topic]
        yield m.log_time_ns, rel, deserialize_message(m.cdr, types[rel])


def _timeline(log):
    """(samples, commands) of a log.

    samples: [(stamp_ns, log_time_ns, recorded dict)] sorted by header stamp, one per state sample (the position
    and joint-state messages of a sample share its stamp; a live recorder receives them at slightly different
    times). commands: [(log_time_ns, field, value)] in log-time order.
    """
    partial: dict[int, dict] = {}
    commands = []
    for t, rel, msg in _decoded(log):
        if rel in COMMAND_FIELDS:
            commands.append((t, COMMAND_FIELDS[rel], float(msg.data)))
            continue
        entry = partial.setdefault(_stamp_ns(msg), {})
        entry[rel] = msg
        if rel == "drive/joint_states":
            entry["log_time_ns"] = t
    samples = []
    for stamp, entry in sorted(partial.items()):
        rec = _recorded(entry)
        if rec is not None:
            samples.append((stamp, entry["log_time_ns"], rec))
    return samples, commands


def _recorded(group) -> dict[str, float] | None:
    js, pos = group.get("drive/joint_states"), group.get("bha/lateral_position")
    if js is None or pos is None:
        return None
    out = {"x_m": pos.point.x, "y_m": pos.point.y, "bit_speed_rad_s": js.velocity[1],
           "top_drive_angle_rad": js.position[0], "surface_torque_n_m": js.effort[0], "bit_torque_n_m": js.effort[1]}
    if "string/joint_states" in group:
        out["string_speed_rad_s"] = list(group["string/joint_states"].velocity)
    return out


def _stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def _ours(snap) -> dict[str, float]:
    return {"x_m": snap["x_m"], "y_m": snap["y_m"], "bit_speed_rad_s": snap["w_rad_s"],
            "top_drive_angle_rad": snap["theta_td_rad"], "surface_torque_n_m": snap["surface_torque_n_m"],
            "bit_torque_n_m": snap["bit_torque_n_m"]}


def resimulate(path: str | Path) -> Deviation:
    """Re-run ``path``'s configuration and setpoints; return the largest deviation from its recorded states."""
    log = open_log(path)
    params = parameters_section(yaml.safe_load(_config_from_log(log)), f"{path} (recorded configuration)")
    recorded = flatten_mapping(params)
    # A log written before a model setting existed was made by the seed's model: fill those keys from it.
    legacy = {k: v for k, v in SEED_MODEL.items() if k not in recorded}
    cfg = load_config(overrides={**legacy, **recorded})
    sim = Simulator(cfg)
    every = int(round(1.0 / (cfg.sim.output_rate_hz * cfg.sim.dt_s)))
    max_abs = {q: 0.0 for q, _ in QUANTITIES}
    scale = {q: 0.0 for q, _ in QUANTITIES}
    samples, commands = _timeline(log)
    period_ns = every * cfg.sim.dt_s * 1e9
    n, c, last_stamp = 0, 0, None
    for stamp, log_time, rec in samples:
        pending: dict[str, float] = {}
        while c < len(commands) and commands[c][0] < log_time:  # setpoints received before this sample
            pending[commands[c][1]] = commands[c][2]
            c += 1
        for field, value in pending.items():
            try:
                sim.set_commands(**{field: value})
            except ParameterError:
                pass  # the twin rejected it too and kept the last good setpoint
        slots = 1 if last_stamp is None else max(1, int(round((stamp - last_stamp) / period_ns)))
        last_stamp = stamp
        if not sim.step(slots * every).ok:  # a sample the recorder missed is stepped over, not compared
            break
        n += 1
        snap = sim.snapshot()
        ours = _ours(snap)
        for q, _ in QUANTITIES:
            if q == "string_speed_rad_s":
                if q in rec and len(rec[q]) == snap.n_elements:
                    max_abs[q] = max(max_abs[q], float(np.max(np.abs(snap.element_speeds_rad_s - rec[q]))))
                    scale[q] = max(scale[q], float(np.max(np.abs(rec[q]))))
                elif q in rec:
                    max_abs[q] = math.inf  # a profile of another length: not this model
                continue
            max_abs[q] = max(max_abs[q], abs(ours[q] - rec[q]))
            scale[q] = max(scale[q], abs(rec[q]))
    if n == 0:
        raise ParameterError("log", str(path), "state samples on bha/lateral_position and drive/joint_states")
    return Deviation(n, max_abs, scale)


def summary_lines(dev: Deviation) -> list[str]:
    lines = [f"{dev.n_samples} samples re-simulated"]
    for q, unit in QUANTITIES:
        lines.append(f"  {q:<22} max |deviation| {dev.max_abs[q]:.3e} {unit} (recorded max |value| "
                     f"{dev.scale[q]:.3e})")
    lines.append(f"largest relative deviation: {dev.max_relative:.3e}")
    return lines


__all__ = ["Deviation", "resimulate", "summary_lines"]
