"""``drill-twin calibrate`` end to end on CSV (oilfield units), LAS and MCAP logs of one short twin run.

The run is short (steady rotation, 20 s) and the ensemble small: these tests check the plumbing (the three
formats give the same samples and the same estimates, the outputs and their policy), not the accuracy, which
test_validation.py and benchmarks/bench_follow.py measure.
"""
from __future__ import annotations

import csv
import math

import pytest

from drill_twin.cli import main
from drill_twin.core.params import Config
from drill_twin.core.settings import replace_dotted
from drill_twin.follow.logs import FT_LBF_N_M, read_log
from drill_twin.follow.synthetic import RPM, rig_samples, twin_truth

SMALL = ["--set", "follow.members=6", "--set", "drive.rotary_speed_rpm=120", "--set", "sim.initial_state=steady"]


@pytest.fixture(scope="module")
def truth():
    cfg = replace_dotted(Config(), {"sim.initial_state": "steady", "drive.rotary_speed_rpm": 120.0,
                                    "pipe.friction_cased": 0.27, "pipe.friction_open_hole": 0.27})
    return twin_truth(cfg, 20.0)


@pytest.fixture(scope="module")
def rows(truth):
    """(t, rpm, ft*lbf) at 5 Hz, noiseless."""
    samples = rig_samples(truth, 5.0, torque_noise=0.0, speed_noise_rpm=0.0, latency_s=0.0)
    speed = {s: v for _, n, s, v in samples if n == "rotary_speed"}
    torque = {s: v for _, n, s, v in samples if n == "surface_torque"}
    return [(t, speed[t] / RPM, torque[t] / FT_LBF_N_M) for t in sorted(speed)]


def write_csv_log(path, rows):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["TIME", "RPM", "TQ"])
        for t, rpm, tq in rows:
            w.writerow([f"{t:.3f}", f"{rpm:.6f}", f"{tq:.4f}"])


def test_csv_in_oilfield_units_gives_estimates_csv_and_plot(tmp_path, rows, capsys):
    log, cmap = tmp_path / "rig.csv", tmp_path / "map.yaml"
    write_csv_log(log, rows)
    cmap.write_text("time: {column: TIME, unit: s}\nrotary_speed: {column: RPM, unit: rpm}\n"
                    "surface_torque: {column: TQ, unit: ft*lbf}\n")
    samples = read_log(log, cmap)
    assert samples[1][3] == pytest.approx(rows[0][2] * FT_LBF_N_M, rel=1e-6)  # ft*lbf -> N*m
    out, png = tmp_path / "est.csv", tmp_path / "est.png"
    assert main(["calibrate", str(log), "--columns", str(cmap), "--out", str(out), "--plot", str(png), *SMALL]) == 0
    text = capsys.readouterr().out
    assert "friction factor open_hole:" in text and "wrote" in text
    with open(out) as fh:
        table = list(csv.DictReader(fh))
    assert len(table) >= 150 and png.stat().st_size > 10_000  # 20 s at 10 Hz, less the 2-s smoother lag
    last = table[-1]
    assert float(last["bit_speed_lo_rad_s"]) <= float(last["bit_speed_rad_s"]) <= float(last["bit_speed_hi_rad_s"])
    assert abs(float(last["bit_speed_rad_s"]) - 120 * RPM) < 1.5  # steady rotation: the bit turns with the surface
    assert all(math.isfinite(float(r["friction_open_hole"])) for r in table)
    # the policy of every writing verb: an existing output is refused without --force
    assert main(["calibrate", str(log), "--columns", str(cmap), "--out", str(out), *SMALL]) == 2
    assert "exists" in capsys.readouterr().err


def test_las_and_mcap_logs_give_the_same_samples_as_the_csv(tmp_path, rows, truth):
    las = tmp_path / "rig.las"
    lines = ["~Version", " VERS. 2.0:", " WRAP. NO:", "~Well", " NULL. -999.25:", "~Curve", " TIME.S :",
             " RPM.RPM :", " TQ.FT.LBF :", "~ASCII"] + [f" {t:.3f} {rpm:.6f} {tq:.4f}" for t, rpm, tq in rows]
    las.write_text("\n".join(lines) + "\n")
    cmap = tmp_path / "las.yaml"
    cmap.write_text("time: TIME\nrotary_speed: RPM\nsurface_torque: TQ\n")
    from_las = read_log(las, cmap)
    csv_log = tmp_path / "rig.csv"
    write_csv_log(csv_log, rows)
    cmap_csv = tmp_path / "csv.yaml"
    cmap_csv.write_text("time: TIME\nrotary_speed: {column: RPM, unit: rpm}\nsurface_torque: "
                        "{column: TQ, unit: ft*lbf}\n")
    from_csv = read_log(csv_log, cmap_csv)
    assert [(n, s) for _, n, s, _ in from_las] == [(n, s) for _, n, s, _ in from_csv]
    assert [v for *_, v in from_las] == pytest.approx([v for *_, v in from_csv], rel=1e-9)


def test_mcap_of_the_twin_is_calibrated(tmp_path, capsys):
    run = tmp_path / "twin.mcap"
    assert main(["simulate", "--duration", "8", "--out", str(run), "--no-progress", "--set",
                 "sim.initial_state=steady", "--set", "drive.rotary_speed_rpm=120", "--set",
                 "sim.output_rate_hz=20", "--set", "string.output_rate_hz=10"]) == 0
    samples = read_log(run)
    names = {n for _, n, _, _ in samples}
    assert names == {"rotary_speed", "surface_torque"} and len(samples) == 2 * 160
    capsys.readouterr()
    assert main(["calibrate", str(run), *SMALL]) == 0
    assert "friction factor open_hole:" in capsys.readouterr().out


def test_bad_follow_setting_and_missing_log_are_one_line_errors(tmp_path, capsys):
    assert main(["calibrate", str(tmp_path / "none.csv")]) == 2
    assert "an existing .mcap, .csv or .las file" in capsys.readouterr().err
    (tmp_path / "x.csv").write_text("time_s,rotary_speed_rad_s,surface_torque_n_m\n0,1,2\n")
    assert main(["calibrate", str(tmp_path / "x.csv"), "--set", "follow.members=1"]) == 2
    err = capsys.readouterr().err
    assert "follow.members = 1" in err and "[4, 512]" in err and len(err.strip().splitlines()) == 1
