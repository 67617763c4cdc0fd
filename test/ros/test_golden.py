"""Logs as regression tests: the golden log of the default scenario re-simulates with zero deviation.

Regenerate (only after an intended change of the physics, and say so in the commit): ``make golden``.
"""
from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from drill_twin.cli import main  # noqa: E402
from drill_twin.config_io import load_config  # noqa: E402
from drill_twin.core.params import TORSIONAL_MODEL  # noqa: E402
from drill_twin.offline import run_offline  # noqa: E402
from drill_twin.resimulate import resimulate  # noqa: E402
from drill_twin.ros.offline_log import ContractLogWriter  # noqa: E402

GOLDEN = Path(__file__).resolve().parents[1] / "data" / "golden_default.mcap"  # the seed's lumped model, frozen
GOLDEN_DISTRIBUTED = GOLDEN.with_name("golden_distributed.mcap")  # the twin's default, `make golden`
#: The distributed string's golden log of issue 10, written before the Karnopp law and the pipe's own friction
#: existed (regularised law, one mu_p, the BHA's v_st on the pipe), frozen: params.legacy_keys fills those keys.
GOLDEN_REGULARISED = GOLDEN.with_name("golden_distributed_regularised.mcap")


def test_golden_log_is_small_and_resimulates_exactly():
    assert GOLDEN.stat().st_size < 200_000
    dev = resimulate(GOLDEN)
    assert dev.n_samples == 300  # 12 s at 25 Hz
    assert dev.scale["bit_speed_rad_s"] > 30.0  # the log covers the break-away and a slip phase
    assert dev.max_relative == 0.0, dev.max_abs
    assert dev.origin == "offline" and dev.tolerance == 1e-9 and not dev.warnings  # written before 'origin' existed


def test_golden_log_of_the_distributed_string_resimulates_exactly():
    assert GOLDEN_DISTRIBUTED.stat().st_size < 200_000
    dev = resimulate(GOLDEN_DISTRIBUTED)
    assert dev.n_samples == 300  # 12 s at 25 Hz, from rest
    assert dev.scale["bit_speed_rad_s"] > 25.0 and dev.scale["string_speed_rad_s"] > 25.0  # a slip burst
    assert dev.max_relative == 0.0, dev.max_abs


def test_a_distributed_log_from_before_the_true_stick_resimulates_exactly():
    dev = resimulate(GOLDEN_REGULARISED)
    assert dev.n_samples == 300
    assert dev.max_relative == 0.0, dev.max_abs


def test_resimulate_detects_a_changed_model(tmp_path, capsys):
    torsional = {"well.survey": "", **TORSIONAL_MODEL}  # (a fixed T_z is the torsional string's)
    recorded = load_config(overrides={**torsional, "pipe.torque_loss_n_m": 5000.0})
    claimed = load_config(overrides={**torsional, "pipe.torque_loss_n_m": 5100.0})
    path = tmp_path / "tampered.mcap"
    sink = ContractLogWriter(path, claimed)  # the log says 5.1 kN*m, the data were made with 5.0 kN*m
    run_offline(recorded, 3.0, sink=sink)
    sink.close()
    dev = resimulate(path)
    assert dev.max_relative > 1e-6
    assert main(["resimulate", str(path), "--tolerance", "1e-6"]) == 1
    assert "FAIL" in capsys.readouterr().out
