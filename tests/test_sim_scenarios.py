"""Scenario files, their resolution against the FMUs (warn once), and the capture CLI end to end."""

from __future__ import annotations

import math
import os
import pathlib
import sys
import warnings

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tools"))

from netpocket_sim.cli import main  # noqa: E402
from netpocket_sim.interface import FmuInterface  # noqa: E402
from netpocket_sim.scenarios import ScenarioWarning, list_scenarios, load_scenario, parse_scenario, resolve  # noqa: E402

_DIR = os.environ.get("NETPOCKET_FMU_DIR")


@pytest.fixture(scope="module")
def fmus(request) -> tuple[pathlib.Path, pathlib.Path]:
    if _DIR:
        return pathlib.Path(_DIR) / "NetPocket.fmu", pathlib.Path(_DIR) / "AttitudeController.fmu"
    return request.getfixturevalue("plant_fmu"), request.getfixturevalue("controller_fmu")


def test_paper_scenarios_hold_the_papers_numbers():
    esc, spin = load_scenario("escape"), load_scenario("spin")
    assert [esc.plant[f"target.v0[{i}]"] for i in (1, 2, 3)] == [0.0, -0.005, 0.0]
    assert spin.plant["target.w0[2]"] == pytest.approx(math.radians(2.0), rel=1e-15)
    tumble = load_scenario("tumble")
    w = [tumble.plant[f"target.w0[{i}]"] for i in (1, 2, 3)]
    assert math.sqrt(sum(x * x for x in w)) == pytest.approx(math.radians(2.0), rel=1e-12)
    heavy = load_scenario("heavy")  # hollow shell 2/3 m R^2 at the paper's radius sqrt(3 I / 2 m)
    r = math.sqrt(3 * 1210 / (2 * 400))
    assert heavy.plant["target.inertia[1]"] == pytest.approx(2 / 3 * 800 * r * r, rel=1e-12)
    assert {"escape", "spin", "tumble", "escape_spin", "heavy", "box", "cylinder", "escape_smc"} <= set(list_scenarios())


def test_bad_scenarios_are_named():
    with pytest.raises(ValueError, match="no scenario named 'nope'"):
        load_scenario("nope")
    with pytest.raises(ValueError, match="stop_time must be a positive"):
        parse_scenario({"stop_time": -1}, "x")
    with pytest.raises(ValueError, match="plant.a: value 'b' is not a number"):
        parse_scenario({"plant": {"a": "b"}}, "x")
    with pytest.raises(ValueError, match="unknown keys"):
        parse_scenario({"plnt": {}}, "x")


def test_resolve_applies_only_declared_names_and_warns_once(fmus):
    plant, ctl = FmuInterface.read(fmus[0]), FmuInterface.read(fmus[1])
    s = load_scenario("escape").with_parameters(plant={"no.such": 1.0, "also.missing": [1, 2]})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = resolve(s, plant, ctl)
    ours = [w for w in caught if issubclass(w.category, ScenarioWarning)]
    assert len(ours) == 1
    assert "NetPocket.no.such" in str(ours[0].message) and "NetPocket.also.missing[2]" in str(ours[0].message)
    assert all(plant.has(n, "parameter") for n in res.plant)
    assert set(res.plant) | {m.split(".", 1)[1] for m in res.missing if m.startswith("NetPocket.")} == set(s.plant)


def test_capture_cli_end_to_end(fmus, tmp_path, capsys):
    fmu_dir = pathlib.Path(fmus[0]).parent
    rc = main(["capture", "--scenario", "escape", "--fmu-dir", str(fmu_dir), "--out", str(tmp_path), "--stop-time", "2", "--step-size", "0.02"])
    assert rc == 0
    printed = capsys.readouterr().out
    md = (tmp_path / "metrics.md").read_text()
    assert "| metric | x | y | z |" in md and "| metric | x | y | z |" in printed
    lines = (tmp_path / "escape.csv").read_text().splitlines()
    assert lines[0].startswith("time,") and len(lines) == 1 + 101
    assert float(lines[-1].split(",")[0]) == 2.0
    assert (tmp_path / "escape_attitude_error.png").stat().st_size > 1000
    assert (tmp_path / "escape_control_torque.png").stat().st_size > 1000
