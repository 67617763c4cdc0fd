"""The offline run's MCAP log: the live topic contract, stamped with simulated time (from 0), as rosbag2 writes it.

Written by ``drill-twin simulate --out``; read back by ``drill-twin resimulate``, replay and any rosbag2/MCAP tool.
Besides the state topics, the log holds ``twin/config`` (latched), the setpoints on ``cmd/*`` at t = 0, the applied
setpoints on ``drive/setpoints`` with every sample (as the live twin publishes them), and the ``drill_twin`` metadata
record (resolved configuration, package version and ``origin: offline``), so that it can be re-simulated.
"""
from __future__ import annotations

from pathlib import Path

from ..config_io import dump_yaml
from ..core.drive_control import drive_label
from ..core.params import Config
from ..mcap_io import OFFLINE_ORIGIN, ORIGIN_KEY, McapLogWriter, reliable_qos_yaml, transient_local_qos_yaml
from . import conversions as C


def topic_path(relative: str, namespace: str = "/") -> str:
    """Fully qualified topic name as rosbag2 records it (``/bha/lateral_position``)."""
    if relative.startswith("/"):
        return relative
    return namespace.rstrip("/") + "/" + relative


class ContractLogWriter:
    """Callable sink for :func:`drill_twin.offline.run_offline`: ``sink(snapshot, vibration_metrics)``."""

    def __init__(self, path: str | Path, cfg: Config, compression: str = "zstd", namespace: str = "/") -> None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        self._w = McapLogWriter(path, compression=compression)
        self._cfg = cfg
        self._ns = namespace
        self._msgs: dict = {}
        yaml_text = dump_yaml(cfg)
        self._w.add_drill_twin_metadata(yaml_text, {ORIGIN_KEY: OFFLINE_ORIGIN})
        self._string = cfg.string.model == "distributed"
        self._string_msg = None
        self._axial_msgs: dict = {}
        for topic, msg_type in C.STATE_TOPICS + ((C.STRING_TOPIC,) if self._string else ()) + C.axial_topics(cfg):
            self._w.add_channel(topic_path(topic, namespace), C.type_name(msg_type), reliable_qos_yaml(10))
        self._setpoints_topic = topic_path(C.SETPOINTS_TOPIC[0], namespace)
        self._w.add_channel(self._setpoints_topic, C.type_name(C.SETPOINTS_TOPIC[1]), transient_local_qos_yaml(10))
        self._setpoints_msg = None
        cfg_topic = topic_path(C.CONFIG_TOPIC[0], namespace)
        self._w.add_channel(cfg_topic, C.type_name(C.CONFIG_TOPIC[1]), transient_local_qos_yaml(1))
        self._w.write_message(cfg_topic, C.config_message(yaml_text), 0)
        self._started = False
        self.count = 1

    def _write_commands(self, snap) -> None:
        from std_msgs.msg import Float64

        for (topic, _), target in zip(C.COMMAND_TOPICS, snap.targets):  # rotor.U_* order
            self._w.write_message(topic_path(topic, self._ns), Float64(data=float(target)), 0)
            self.count += 1

    def __call__(self, snap, metrics: dict) -> None:
        if not self._started:
            self._write_commands(snap)
            self._started = True
        t_ns = int(round(snap.t_s * 1e9))
        stamp = C.stamp_from_ns(t_ns)
        msgs = C.state_messages(snap, metrics, self._cfg.well.name, stamp, self._msgs, snap.fault,
                                drive_label(self._cfg))
        profile = C.string_message(snap, self._cfg, stamp, self._string_msg)
        if profile is not None:
            self._string_msg = profile
            msgs = {**msgs, C.STRING_TOPIC[0]: profile}
        msgs = {**msgs, **C.axial_messages(snap, self._cfg, self._cfg.well.name, stamp, self._axial_msgs)}
        self._setpoints_msg = C.setpoints_message(snap, snap.t_s, stamp, out=self._setpoints_msg)
        self._w.write_message(self._setpoints_topic, self._setpoints_msg, t_ns)
        self.count += 1
        for topic, msg in msgs.items():
            self._w.write_message(topic_path(topic, self._ns), msg, t_ns)
            self.count += 1

    def close(self) -> None:
        self._w.close()
