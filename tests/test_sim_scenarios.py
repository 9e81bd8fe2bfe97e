"""Scenario files, their resolution against the REAL FMUs (every variable declared; warn once
about undeclared ones), and ``netpocket-sim capture --scenario escape`` end to end on
the real plant and controller (the coarse 2 m net mesh the scenario chooses), with its metrics
recomputed independently from the CSV it writes."""

from __future__ import annotations

import csv
import math
import pathlib
import subprocess
import sys
import time
import warnings

import numpy as np
import pytest

from netpocket_sim.interface import FmuInterface
from netpocket_sim.metrics import sustained_tow_profile
from netpocket_sim.scenarios import ScenarioWarning, list_scenarios, load_scenario, parse_scenario, resolve

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def fmus(plant_fmu, controller_fmu) -> tuple[pathlib.Path, pathlib.Path]:
    """The real FMUs (dist/)."""
    return plant_fmu, controller_fmu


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
    with pytest.raises(ValueError, match="plant.a: value None is not a number, a boolean or a string"):
        parse_scenario({"plant": {"a": None}}, "x")
    with pytest.raises(ValueError, match="unknown keys"):
        parse_scenario({"plnt": {}}, "x")


def test_a_string_parameter_reaches_the_plant_and_a_string_for_a_number_is_named(fmus, tmp_path):
    """A scenario file may set the plant's String parameter vtk_dir: the run writes its
    ParaView series there (frames at 0, 0.1 and 0.2 s for vtk_interval 0.1). A string given for
    a Real is refused before any run, naming the variable."""
    plant = FmuInterface.read(fmus[0])
    with pytest.raises(ValueError, match="target.mass: value 'heavy' is not a valid Real"):
        plant.check_settable({"target.mass": "heavy"})
    vtk = tmp_path / "vtk"
    scenario = tmp_path / "quick_vtk.toml"
    text = (ROOT / "tools" / "scenarios" / "quick.toml").read_text()
    scenario.write_text(text.replace("[plant]\n", f'[plant]\n"vtk_dir" = "{vtk}"\n"vtk_interval" = 0.1\n', 1))
    _capture(fmus, tmp_path / "out", "--scenario", str(scenario), "--stop-time", "0.2")
    pvd = (vtk / "capture.pvd").read_text()
    assert pvd.count("<DataSet") == 3 * 3, pvd  # three parts per frame, three frames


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


def test_every_scenario_file_uses_only_variables_the_real_fmus_declare(fmus):
    plant, ctl = FmuInterface.read(fmus[0]), FmuInterface.read(fmus[1])
    for name in list_scenarios():
        s = load_scenario(name)
        with warnings.catch_warnings():
            warnings.simplefilter("error", ScenarioWarning)  # any undeclared name fails here
            res = resolve(s, plant, ctl)
        assert res.missing == ()
        plant.check_settable(res.plant)  # within the declared min/max
        ctl.check_settable(res.controller)


def test_the_capture_scenarios_run_on_the_plants_default_mesh(fmus):
    """The paper's two scenarios leave the mesh to the plant, whose default is the 1 m mesh (6
    elements around x 12 along a 5.78 m x 12 m module): the coarsest one that captures
    (docs/convergence_escape.md)."""
    plant = FmuInterface.read(fmus[0])
    for name in ("escape", "spin"):
        s = load_scenario(name)
        assert "net.n_around" not in s.plant and "net.n_along" not in s.plant, name
    assert plant.start_value("net.n_around") == math.ceil(5.78 / 1.0) == 6
    assert plant.start_value("net.n_along") == math.ceil(12.0 / 1.0) == 12


def _columns(path: pathlib.Path) -> dict[str, np.ndarray]:
    with path.open() as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], np.array(rows[1:], dtype=float)
    return {n: body[:, i] for i, n in enumerate(header)}


def _table(md: str) -> dict[str, list[float]]:
    """The metrics table's rows: label -> values (x, y, z, or one value)."""
    out: dict[str, list[float]] = {}
    for line in md.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) in (2, 4) and cells[0] not in ("metric", "quantity", "---") and not cells[1].startswith("-"):
            try:
                out[cells[0]] = [float(c) for c in cells[1:]]
            except ValueError:
                continue
    return out


def _capture(fmus, out: pathlib.Path, *args: str) -> tuple[str, float]:
    """Run ``netpocket-sim capture`` (the command ``pip install -e .`` puts beside this Python) as
    the README prints it; (stdout, wall s)."""
    command = pathlib.Path(sys.executable).with_name("netpocket-sim")
    assert command.is_file(), f"{command} is missing: pip install -e . (tools/test does)"
    t0 = time.perf_counter()
    proc = subprocess.run(
        [str(command), "capture", "--fmu-dir", str(pathlib.Path(fmus[0]).parent), "--out", str(out), *args],
        capture_output=True, text=True, timeout=600,
    )
    wall = time.perf_counter() - t0
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc.stdout, wall


def _check_outputs(name: str, out: pathlib.Path, stdout: str, stop: float, rows_expected: int) -> dict[str, list[float]]:
    md = (out / "metrics.md").read_text()
    assert "| metric | x | y | z |" in md and md.splitlines()[0] in stdout
    assert f"run status: completed at t = {stop:g} s" in md
    assert "not applied" not in md
    for fig in ("attitude_error", "position_error", "collision_force", "control_torque", "target_relative"):
        assert (out / f"{name}_{fig}.png").stat().st_size > 1000, fig
    rows = _table(md)
    for label, values in rows.items():
        assert all(math.isfinite(v) for v in values), label
    col = _columns(out / f"{name}.csv")
    assert len(col["time"]) == rows_expected and col["time"][-1] == stop
    return rows


def _recompute(ctl_fmu, scenario: str, out: pathlib.Path, rows: dict[str, list[float]]) -> dict[str, np.ndarray]:
    """The metrics of docs/design/system.md §9 recomputed from the CSV: the attitude error 2 sign(q0) q_i (deg) of
    the plant quaternion (q_d = the controller's start value, identity) and the position error
    against the sustained tow reference of the controller's tow.* values (the scenario's, else
    the FMU's declared start values)."""
    col = _columns(out / f"{scenario}.csv")
    t = col["time"]
    ctl = FmuInterface.read(ctl_fmu)
    given = load_scenario(scenario).controller
    val = {n: float(given.get(n, ctl.start_value(n))) for n in ctl.parameters if n.startswith(("tow.", "q_d["))}
    assert [val[f"q_d[{i}]"] for i in (1, 2, 3, 4)] == [1.0, 0.0, 0.0, 0.0]
    q = np.column_stack([col[f"sc.q[{i}]"] for i in (1, 2, 3, 4)])
    e_att = np.degrees(2 * np.where(q[:, 0] < 0, -1.0, 1.0)[:, None] * q[:, 1:])
    n = np.array([val[f"tow.direction[{i}]"] for i in (1, 2, 3)])
    r0 = np.array([val[f"tow.r0[{i}]"] for i in (1, 2, 3)])
    s = sustained_tow_profile(t, val["tow.t_start"], val["tow.duration"], val["tow.distance"], val["tow.ramp"])
    r_ref = r0 + s[:, None] * n / np.linalg.norm(n)
    e_pos = np.column_stack([col[f"sc.r[{i}]"] for i in (1, 2, 3)]) - r_ref
    tow = t >= rows["start of the tow window (s)"][0] - 1e-9
    np.testing.assert_allclose(rows["attitude error peak (deg)"], np.abs(e_att).max(axis=0), rtol=1e-3)
    np.testing.assert_allclose(rows["position error peak (m)"], np.abs(e_pos).max(axis=0), rtol=1e-3)
    np.testing.assert_allclose(rows["position jitter amplitude, tow (m)"], np.ptp(e_pos[tow], axis=0) / 2, rtol=1e-3)
    np.testing.assert_allclose(rows["attitude jitter amplitude, tow (deg)"], np.ptp(e_att[tow], axis=0) / 2, rtol=1e-3)
    f = col["contact.force_norm"]
    assert rows["contact force while towing, max (N)"][0] == pytest.approx(f[tow].max(), rel=1e-5, abs=1e-12)
    if "contact.face_force" in col:
        # the jitter before the face strike: the tow samples before the first face contact
        # (all of them without one)
        struck = np.flatnonzero(col["contact.face_force"] > 0.0)
        pre = tow & (t < (t[struck[0]] if struck.size else np.inf))
        for label, e in (("position jitter amplitude, tow before the face strike (m)", e_pos),
                         ("attitude jitter amplitude, tow before the face strike (deg)", e_att)):
            np.testing.assert_allclose(rows[label], np.ptp(e[pre], axis=0) / 2, rtol=1e-3, atol=1e-15)
    return {"t": t, "e_att": e_att, "e_pos": e_pos, "force": f, "phase": col["phase"]}


def test_capture_cli_escape_runs_on_the_real_fmus(fmus, tmp_path):
    """``netpocket-sim capture --scenario escape`` on the real FMUs, cut at 1 s
    (the full 20 s escape does not fit the suite: see the report of the run), writes the CSV,
    the five figures and metrics.md; the metrics are recomputed from the CSV. Before any
    contact the symmetric pocket leaves the attitude at rest to roundoff."""
    stdout, wall = _capture(fmus, tmp_path, "--scenario", "escape", "--stop-time", "1")
    print(f"escape capture to 1 s: {wall:.1f} s wall")
    rows = _check_outputs("escape", tmp_path, stdout, 1.0, 101)
    rec = _recompute(fmus[1], "escape", tmp_path, rows)
    assert "first net-target contact (s)" not in rows and np.all(rec["force"] == 0.0)
    assert max(rows["attitude error peak (deg)"]) < 1e-6


def test_capture_cli_quick_scenario_holds_every_metric(fmus, tmp_path):
    """The short ``quick`` scenario through the CLI: a contact and a tow in 1.5 s, so the
    table holds every metric of docs/design/system.md §9 (peak, jitter, RMS of attitude and position error,
    impact excursion, contact force while towing), each recomputed from the CSV."""
    stdout, wall = _capture(fmus, tmp_path, "--scenario", "quick")
    print(f"quick capture (1.5 s): {wall:.1f} s wall")
    rows = _check_outputs("quick", tmp_path, stdout, 1.5, 151)
    labels = {
        "attitude error peak (deg)", "attitude jitter amplitude, tow (deg)", "attitude windowed RMS, tow (deg)",
        "position error peak (m)", "position jitter amplitude, tow (m)", "position windowed RMS, tow (m)",
        "attitude impact excursion (deg)", "position impact excursion (m)",
        "contact force while towing, max (N)", "contact force while towing, mean (N)", "first net-target contact (s)",
        "position jitter amplitude, tow before the face strike (m)",
        "attitude jitter amplitude, tow before the face strike (deg)",
    }
    assert labels <= set(rows), sorted(labels - set(rows))
    rec = _recompute(fmus[1], "quick", tmp_path, rows)
    t, f = rec["t"], rec["force"]
    tc = rows["first net-target contact (s)"][0]
    # the sphere drifts 5 cm at 0.1 m/s to the panel: contact after about 0.5 s, within the
    # net's own motion while the rods start closing (measured 0.45 s; bracketed at +-50 %)
    assert tc == pytest.approx(t[np.flatnonzero(f > 0)[0]], abs=1e-9) and 0.25 <= tc <= 0.75
    # the plant's phase output marks the tow at the scenario's sequence.t_tow_start = 0.8 s
    assert rows["start of the tow window (s)"][0] == pytest.approx(t[np.flatnonzero(rec["phase"] >= 1)[0]]) == pytest.approx(0.8)
    assert rows["contact force while towing, max (N)"][0] > 0.0  # the target still presses on the panel
    # impact excursion: max |e(t) - e(t_c)| over the 2 s window (here to the end of the run)
    after = t >= tc - 1e-9
    np.testing.assert_allclose(
        rows["attitude impact excursion (deg)"], np.abs(rec["e_att"][after] - rec["e_att"][after][0]).max(axis=0), rtol=1e-3
    )
