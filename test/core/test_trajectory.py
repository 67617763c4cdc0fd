"""Minimum-curvature trajectory: exact arcs, north crossings, validation, survey files, shipped wells."""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from drill_twin.core.errors import ParameterError
from drill_twin.core.trajectory import Survey, ratio_factor, resolve_well, shipped_well_names, tangent_vectors

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ["vertical_5000", "build_hold_25", "build_hold_45", "build_hold_65"]


def _positions(survey: Survey) -> np.ndarray:
    return np.stack([survey.north_m, survey.east_m, survey.tvd_m], axis=1)


def test_constant_build_matches_circular_arc():
    """Vertical plane, 3 deg/30 m from MD 0 to 90 deg: N = R(1 - cos I), TVD = R sin I at and between stations."""
    rate = math.radians(3.0) / 30.0
    survey = Survey.from_plan([(math.radians(90.0) / rate, 90.0)], azimuth_deg=0.0, step_m=30.0)
    radius = 1.0 / rate
    inc = survey.inc_rad
    np.testing.assert_allclose(survey.north_m, radius * (1.0 - np.cos(inc)), atol=1e-8)
    np.testing.assert_allclose(survey.tvd_m, radius * np.sin(inc), atol=1e-8)
    np.testing.assert_allclose(survey.east_m, 0.0, atol=1e-12)
    np.testing.assert_allclose(survey.dls_deg_per_30m[1:], 3.0, rtol=1e-9)
    md = np.random.default_rng(1).uniform(0.0, survey.td_md_m, 50)
    p = survey.interpolate(md)
    np.testing.assert_allclose(p.inc_rad, rate * md, atol=1e-12)
    np.testing.assert_allclose(p.north_m, radius * (1.0 - np.cos(rate * md)), atol=1e-8)
    np.testing.assert_allclose(p.tvd_m, radius * np.sin(rate * md), atol=1e-8)


@pytest.mark.parametrize("spacing_seed", [0, 1])
def test_tilted_3d_arc_is_exact_for_any_station_spacing(spacing_seed):
    """A circle in a tilted plane (inclination and azimuth both change) sampled at irregular stations."""
    rng = np.random.default_rng(42)
    t0 = tangent_vectors(np.radians(20.0), np.radians(300.0))
    n0 = np.cross(t0, rng.normal(size=3))
    n0 /= np.linalg.norm(n0)
    radius = 400.0
    length = 0.9 * math.pi * radius  # 162 deg of arc
    md = np.concatenate([[0.0], np.sort(np.random.default_rng(spacing_seed).uniform(0, length, 40)), [length]])
    t = np.cos(md / radius)[:, None] * t0 + np.sin(md / radius)[:, None] * n0
    exact = radius * (np.sin(md / radius)[:, None] * t0 + (1.0 - np.cos(md / radius))[:, None] * n0)
    inc, azi = np.degrees(np.arccos(t[:, 2])), np.degrees(np.arctan2(t[:, 1], t[:, 0]))
    survey = Survey.from_arrays(md, inc, azi)
    np.testing.assert_allclose(_positions(survey), exact, atol=1e-7)
    np.testing.assert_allclose(survey.dls_deg_per_30m[1:], np.degrees(30.0 / radius), rtol=1e-8)
    mid = 0.5 * (md[:-1] + md[1:])
    p, _ = survey.points_at(mid)
    exact_mid = radius * (np.sin(mid / radius)[:, None] * t0 + (1.0 - np.cos(mid / radius))[:, None] * n0)
    np.testing.assert_allclose(p, exact_mid, atol=1e-7)


def test_ratio_factor_at_zero_dogleg():
    assert ratio_factor(np.array(0.0)) == 1.0
    beta = np.array([0.99e-4, 1.01e-4, 1e-2])
    np.testing.assert_allclose(ratio_factor(beta), np.tan(beta / 2) / (beta / 2), rtol=1e-15)
    survey = Survey.from_arrays([0.0, 1000.0, 2000.0], [40.0, 40.0, 40.0], [120.0, 120.0, 120.0])
    expected = np.outer(survey.md_m, tangent_vectors(np.radians(40.0), np.radians(120.0)))
    np.testing.assert_allclose(_positions(survey), expected, atol=1e-9)
    assert np.all(np.isfinite(survey.interpolate(np.linspace(0, 2000, 11)).tvd_m))


def test_azimuth_crossing_north_turns_through_north():
    survey = Survey.from_arrays([0.0, 100.0, 200.0], [0.0, 30.0, 30.0], [0.0, 350.0, 10.0])
    expected = math.degrees(math.acos(math.cos(math.radians(30)) ** 2
                                      + math.sin(math.radians(30)) ** 2 * math.cos(math.radians(20))))
    assert survey.dogleg_rad[2] == pytest.approx(math.radians(expected), rel=1e-12)  # ~10 deg, not ~170
    mid = survey.interpolate(150.0)
    assert min(math.degrees(mid.azi_rad), 360.0 - math.degrees(mid.azi_rad)) < 1e-9
    assert survey.east_m[2] - survey.east_m[1] == pytest.approx(0.0, abs=1e-9)
    assert survey.north_m[2] - survey.north_m[1] > 49.0


def test_interpolation_at_stations_returns_the_stations():
    survey = Survey.build_and_hold(500.0, 3.0, 45.0, 2000.0, azimuth_deg=75.0)
    p = survey.interpolate(survey.md_m)
    np.testing.assert_allclose(p.inc_rad, survey.inc_rad, atol=1e-12)
    np.testing.assert_allclose(p.tvd_m, survey.tvd_m, atol=1e-9)
    assert survey.inclination_at(1000.0) == pytest.approx(math.radians(45.0))
    with pytest.raises(ParameterError, match="md_m = 2000.5"):
        survey.interpolate(2000.5)


def test_build_and_hold_geometry():
    kop, rate, inc, td = 500.0, 3.0, 65.0, 5000.0
    survey = Survey.build_and_hold(kop, rate, inc, td)
    radius = 30.0 / math.radians(rate)
    eob = kop + inc / rate * 30.0
    assert survey.inclination_at(eob) == pytest.approx(math.radians(inc), abs=1e-12)
    expected_tvd = kop + radius * math.sin(math.radians(inc)) + (td - eob) * math.cos(math.radians(inc))
    assert survey.tvd_m[-1] == pytest.approx(expected_tvd, rel=1e-12)
    with pytest.raises(ParameterError, match="td_md_m"):
        Survey.build_and_hold(kop, rate, inc, 1000.0)


@pytest.mark.parametrize("md, inc, azi, match", [
    ([0, 100, 100], [0, 10, 20], [0, 0, 0], r"survey row 2 md_m = 100.0 .*strictly increasing"),
    ([5, 100, 200], [0, 10, 20], [0, 0, 0], r"survey row 0 md_m = 5.0 .*expected 0"),
    ([0, 100, 200], [0, 190, 20], [0, 0, 0], r"survey row 1 inc_deg = 190.0 .*\[0, 180\]"),
    ([0, 100, 200], [0, 10, -1], [0, 0, 0], r"survey row 2 inc_deg = -1.0"),
    ([0, 100, 200], [0, 10, 20], [0, float("nan"), 0], r"survey row 1 azi_deg = nan"),
    ([0, float("inf"), 200], [0, 10, 20], [0, 0, 0], r"survey row 1 md_m = inf"),
    ([0], [0], [0], r"at least 2 stations"),
    ([0, 100], [0, 10, 20], [0, 0, 0], r"equal length"),
    ([0, 100], [0, 180], [0, 0], r"survey row 1 .*less than 180 deg"),
])
def test_bad_station_rows_name_row_and_value(md, inc, azi, match):
    with pytest.raises(ParameterError, match=match):
        Survey.from_arrays(md, inc, azi)


def test_csv_round_trip_feet_comments_and_column_order(tmp_path):
    survey = Survey.build_and_hold(300.0, 4.0, 30.0, 1500.0, azimuth_deg=359.0)
    path = tmp_path / "well.csv"
    survey.to_csv(path, ["a comment"])
    back = Survey.from_csv(path)
    np.testing.assert_allclose(_positions(back), _positions(survey), atol=1e-3)
    assert back.name == "well"
    feet = tmp_path / "feet.csv"
    feet.write_text("# in feet, azimuth first\n\nAZI_DEG, inc_deg, md_ft\n0,0,0\n0,0,1000\n90,10,2000\n")
    s = Survey.from_csv(feet)
    np.testing.assert_allclose(s.md_m, [0.0, 304.8, 609.6])
    np.testing.assert_allclose(np.degrees(s.azi_rad), [0.0, 0.0, 90.0])


@pytest.mark.parametrize("text, match", [
    ("", r"no header"),
    ("# only a comment\n", r"no header"),
    ("md,inc,azi\n0,0,0\n", r"line 1 header .*md_m,inc_deg,azi_deg"),
    ("md_m,inc_deg,azi_deg,tvd_m\n0,0,0,0\n", r"line 1 header"),
    ("md_m,md_ft,inc_deg\n0,0,0\n", r"line 1 header"),
    ("md_m,inc_deg,azi_deg\n0,0,0\n", r"1 station\(s\)"),
    ("md_m,inc_deg,azi_deg\n0,0,0\n100,5\n", r"line 3 = '2 values' .*3 comma-separated values"),
    ("md_m,inc_deg,azi_deg\n0,0,0\n100,five,0\n", r"line 3 column inc_deg = 'not a number' .*a number"),
    ("# c\nmd_m,inc_deg,azi_deg\n0,0,0\n100,5,0\n200,200,0\n", r"line 5 inc_deg = 200.0 .*\[0, 180\]"),
    ("md_ft,inc_deg,azi_deg\n0,0,0\n100,5,0\n90,6,0\n", r"line 4 md_ft = 90.0 .*previous station's 100"),
])
def test_malformed_csv_names_file_and_line(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ParameterError, match=match) as info:
        Survey.from_csv(path)
    assert "bad.csv" in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("text", [
    "root:$y$j9T$SECRETHASH:19000:0:99999:7:::\n",  # e.g. well.survey=/etc/shadow
    "md_m,inc_deg,azi_deg\n0,0,0\nSECRETHASH,1,2\n",
    "md_m,inc_deg,azi_deg\n0,0,0\nSECRETHASH:1\n",
])
def test_error_never_quotes_the_file(tmp_path, text):
    path = tmp_path / "shadow"
    path.write_text(text)
    with pytest.raises(ParameterError, match="shadow line [0-9]") as info:
        Survey.from_csv(path)
    assert "SECRETHASH" not in str(info.value)


def test_non_utf8_file_is_a_parameter_error(tmp_path):
    path = tmp_path / "binary.csv"
    path.write_bytes(b"md_m,inc_deg,azi_deg\n0,0,\xff\n")
    with pytest.raises(ParameterError, match="UTF-8"):
        Survey.from_csv(path)


def test_resolve_well(tmp_path):
    assert set(SHIPPED) <= set(shipped_well_names())
    assert resolve_well("build_hold_65").name == "build_hold_65.csv"
    assert resolve_well("build_hold_65.csv") == resolve_well("build_hold_65")
    own = tmp_path / "mine.csv"
    own.write_text("md_m,inc_deg,azi_deg\n0,0,0\n10,0,0\n")
    assert resolve_well(own) == own
    with pytest.raises(ParameterError, match=r"^well.survey = 'no_such_well' .*build_hold_25.*looked for in: .*wells"):
        resolve_well("no_such_well")
    with pytest.raises(ParameterError, match=r"^--well = 'x'"):
        resolve_well("x", key="--well")
    with pytest.raises(ParameterError, match="shipped well name"):
        resolve_well(tmp_path / "missing.csv")


def test_shipped_wells_are_reproducible_and_reach_5000_m(tmp_path):
    subprocess.run([sys.executable, str(ROOT / "scripts" / "make_wells.py"), "--out", str(tmp_path)],
                   check=True, capture_output=True)
    generated = sorted(p.name for p in tmp_path.glob("*.csv"))
    assert generated == sorted(p.name for p in (ROOT / "config" / "wells").glob("*.csv"))
    for name in generated:
        assert (tmp_path / name).read_text() == (ROOT / "config" / "wells" / name).read_text(), name
        survey = Survey.from_csv(ROOT / "config" / "wells" / name)
        assert survey.td_md_m == 5000.0
    for hold in (25, 45, 65):
        survey = Survey.from_csv(resolve_well(f"build_hold_{hold}"))
        assert math.degrees(survey.inc_rad[-1]) == pytest.approx(hold)
        assert survey.dls_deg_per_30m.max() == pytest.approx(6.0)
    assert any(n.startswith(("s_shape_", "horizontal_")) for n in generated)
