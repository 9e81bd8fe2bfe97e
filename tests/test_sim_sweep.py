"""Parameter sweeps: a 3-run grid gives the same numbers serially, in a process pool and on a
dask LocalCluster (2 worker processes); a failing run is recorded and the sweep goes on.

The grid of initial tilts, whose attitude peak has a closed form, runs on the stand-in
rigid-body plant of ``standins.py`` under the REAL AttitudeController in mode 0 (PD). A short
sweep on the REAL FMUs (coarse mesh) runs in a process pool and on a
dask LocalCluster at the end (the ``quick`` scenario: a contact within 0.6 s)."""

from __future__ import annotations

import csv
import math
import pathlib

import pytest

from netpocket_sim.interface import FmuInterface
from netpocket_sim.scenarios import Scenario, load_scenario
from netpocket_sim.sweep import THREADS, SweepDefinition, _tasks, grid, load_sweep, run_sweep, runs_from_list, write_csv

PD = Scenario(name="tilt", controller={"mode": 0})
"""The base of the tilt sweeps: the real controller's PD baseline."""


@pytest.fixture(scope="module")
def fmus(standin_plant, controller_fmu) -> tuple[pathlib.Path, pathlib.Path]:
    """The stand-in rigid body and the real controller."""
    return standin_plant, controller_fmu


def _tilts(plant: FmuInterface) -> list[list[float]]:
    if len(plant.vector_names("sc.q0", "parameter")) != 4:
        pytest.fail(f"the plant declares no sc.q0[1..4] parameter to sweep; parameters: {plant.parameters}")
    return [[math.cos(a / 2), 0.0, math.sin(a / 2), 0.0] for a in map(math.radians, (0.2, 0.5, 1.0))]


@pytest.fixture(scope="module")
def definition(fmus) -> SweepDefinition:
    plant = FmuInterface.read(fmus[0])
    runs = grid(plant={"sc.q0": _tilts(plant)})
    return SweepDefinition(PD, runs, stop_time=3.0, step_size=0.02)


@pytest.fixture(scope="module")
def serial(definition, fmus):
    return run_sweep(definition, *fmus, executor="serial")


def _numbers(rows):
    return [{k: v for k, v in r.items() if isinstance(v, float)} for r in rows]


def test_grid_expands_vectors_and_the_product():
    runs = grid(plant={"a": [1, 2], "v": [[1.0, 2.0]]}, controller={"k": [5, 6]})
    assert len(runs) == 4 and [r.run_id for r in runs] == [0, 1, 2, 3]
    assert runs[3].plant == {"a": 2, "v[1]": 1.0, "v[2]": 2.0} and runs[3].controller == {"k": 6}
    with pytest.raises(ValueError, match="grid: plant.a needs a non-empty list"):
        grid(plant={"a": []})


def test_roundoff_ensemble_file_perturbs_only_the_target_speed_below_1e_8():
    """tools/sweeps/escape_roundoff.toml: three runs of the escape scenario that differ only in
    the target's initial speed, by at most 2e-9 of it (a roundoff-level ensemble)."""
    path = pathlib.Path(__file__).resolve().parents[1] / "tools" / "sweeps" / "escape_roundoff.toml"
    escape = load_scenario("escape")
    defn = load_sweep(path, escape)
    assert len(defn.runs) == 3
    base = [escape.plant[f"target.v0[{i}]"] for i in (1, 2, 3)]
    speeds = []
    for run in defn.runs:
        assert set(run.plant) == {"target.v0[1]", "target.v0[2]", "target.v0[3]"} and not run.controller
        v = [run.plant[f"target.v0[{i}]"] for i in (1, 2, 3)]
        assert v[0] == base[0] and v[2] == base[2]
        speeds.append(v[1])
    rel = [abs(s / base[1] - 1.0) for s in speeds]
    assert rel[0] == 0.0 and 0.0 < rel[1] < rel[2] <= 2.0000001e-9


def test_integrator_study_file_crosses_the_ensemble_with_steps_and_spectral_radii():
    """tools/sweeps/escape_integrator.toml: the roundoff ensemble's three target speeds, each at
    internal steps of 5 and 2.5 ms and spectral radii 0.6, 0.7 and 0.8: 18 distinct runs that
    set nothing else (the defaults, 5 ms and 0.7, among them)."""
    sweeps = pathlib.Path(__file__).resolve().parents[1] / "tools" / "sweeps"
    escape = load_scenario("escape")
    defn = load_sweep(sweeps / "escape_integrator.toml", escape)
    ensemble = load_sweep(sweeps / "escape_roundoff.toml", escape)
    speeds = {run.plant["target.v0[2]"] for run in ensemble.runs}
    keys = {"target.v0[1]", "target.v0[2]", "target.v0[3]", "solver.step", "solver.rho_inf"}
    combos = set()
    for run in defn.runs:
        assert set(run.plant) == keys and not run.controller
        combos.add((run.plant["target.v0[2]"], run.plant["solver.step"], run.plant["solver.rho_inf"]))
    assert len(defn.runs) == len(combos) == 18
    assert combos == {(v, h, r) for v in speeds for h in (0.005, 0.0025) for r in (0.6, 0.7, 0.8)}


def test_serial_sweep_metrics_scale_with_the_tilt(serial):
    assert [r["status"] for r in serial] == ["completed"] * 3
    # the PD loop (critically damped about y: zeta = Kd / (2 sqrt(Kp J / 2)) = 1 at the
    # declared gains) decays without overshoot: the attitude peak is the initial tilt (deg)
    for r, deg in zip(serial, (0.2, 0.5, 1.0)):
        assert r["not_applied"] == ""
        assert r["att_peak_deg.y"] == pytest.approx(2 * math.degrees(math.sin(math.radians(deg) / 2)), rel=1e-9)
        assert r["att_peak_deg.x"] < 1e-9


def test_process_pool_gives_the_serial_numbers(definition, fmus, serial, tmp_path):
    rows = run_sweep(definition, *fmus, executor="local", workers=2)
    assert _numbers(rows) == _numbers(serial)
    path = write_csv(rows, tmp_path / "sweep.csv")
    with path.open() as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == 3 and float(table[2]["att_peak_deg.y"]) == serial[2]["att_peak_deg.y"]


def test_dask_local_cluster_gives_the_serial_numbers(definition, fmus, serial):
    rows = run_sweep(definition, *fmus, executor="dask", address="local", workers=2)
    assert _numbers(rows) == _numbers(serial)


def test_a_failing_run_is_recorded_and_the_sweep_goes_on(fmus):
    plant = FmuInterface.read(fmus[0])
    good = _tilts(plant)[1]
    runs = runs_from_list([{"plant": {"sc.q0": good}}, {"plant": {"no.such.parameter": 1.0}}, {"plant": {"sc.q0": good}}])
    # the undeclared name is dropped by the scenario layer (warned), so make run 1 fail for real:
    runs = (runs[0], runs[1].__class__(1, {"sc.q0[1]": float("inf")}), runs[2])
    defn = SweepDefinition(PD, runs, stop_time=0.5, step_size=0.05)
    rows = run_sweep(defn, *fmus, executor="local", workers=2)
    assert [r["status"] for r in rows] == ["completed", "failed", "completed"]
    assert "sc.q0[1]" in rows[1]["error"]
    assert rows[0]["att_peak_deg.y"] == rows[2]["att_peak_deg.y"]


def test_short_sweep_on_the_real_fmus_locally_and_on_dask(plant_fmu, controller_fmu, tmp_path):
    """Two 0.6 s runs of the ``quick`` scenario (coarse mesh) on the REAL FMUs, the sphere
    drifting into the +x panel at 0.1 and 0.2 m/s: both complete in a process pool and on a
    dask LocalCluster with identical numbers (the runs are deterministic), every scenario
    variable applied. The faster target touches the panel first; both touch after closing the
    5 cm start gap to within the net's own motion (the rods start closing and the net settles,
    measured: 4.5 cm at 0.1 m/s, 6 cm at 0.2 m/s), bracketed here at +-50 %."""
    h = 0.01
    base = load_scenario("quick")
    speeds = (0.1, 0.2)
    runs = grid(plant={"target.v0": [[v, 0.0, 0.0] for v in speeds]})
    defn = SweepDefinition(base, runs, stop_time=0.6, step_size=h)
    local = run_sweep(defn, plant_fmu, controller_fmu, executor="local", workers=2)
    assert [r["status"] for r in local] == ["completed"] * 2, [r["error"] for r in local]
    assert all(r["not_applied"] == "" for r in local)
    assert [r["t_end_s"] for r in local] == [0.6, 0.6]
    assert [r["NetPocket.target.v0[1]"] for r in local] == list(speeds)
    for r in local:
        assert all(math.isfinite(v) for v in r.values() if isinstance(v, float))
    t_c = [r["first_contact_s"] for r in local]
    assert t_c[1] < t_c[0]
    for v, tc in zip(speeds, t_c):
        assert 0.5 * 0.05 <= v * tc <= 1.5 * 0.05, (v, tc)
    on_dask = run_sweep(defn, plant_fmu, controller_fmu, executor="dask", address="local", workers=2)
    assert _numbers(on_dask) == _numbers(local)
    # Side by side each plant keeps to one element-loop thread; run alone it has the default
    # two: the numbers do not depend on it (fixed element runs, summed in order).
    side_by_side = _tasks(defn, plant_fmu, controller_fmu, parallel=True)
    assert {t.plant_defaults[THREADS] for t in side_by_side} == {1}
    assert all(not t.plant_defaults for t in _tasks(defn, plant_fmu, controller_fmu))
    serial = run_sweep(defn, plant_fmu, controller_fmu, executor="serial")
    assert _numbers(serial) == _numbers(local)
    path = write_csv(local, tmp_path / "sweep_quick.csv")
    with path.open() as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == 2 and float(table[1]["first_contact_s"]) == local[1]["first_contact_s"]
