"""The mesh-convergence study's logic on synthetic results (no simulation): the element counts
of an element size, the agreement of each mesh with the next finer one on both sides of every
tolerance, the table and figure it writes, and the command's sequencing with a stand-in runner."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from netpocket_sim import convergence as cv
from netpocket_sim.scenarios import Scenario


def test_element_counts_of_an_element_size():
    # ceil(5.78 / h) around, ceil(12 / h) along a module, 8 modules
    assert [(m.n_around, m.n_along, m.elements) for m in map(cv.mesh_for, (2.0, 1.0, 0.5))] == [
        (3, 6, 144), (6, 12, 576), (12, 24, 2304)
    ]
    # exact divisions do not round up (12 / 0.25 = 48, 5.78 / 0.289 = 20 to roundoff)
    assert cv.mesh_for(0.25).n_along == 48 and cv.mesh_for(0.289).n_around == 20
    assert (cv.mesh_for(6.0).n_around, cv.mesh_for(6.0).n_along) == (1, 2)
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="element size must be a positive"):
            cv.mesh_for(bad)


def run(size: float, status: str = "completed", **metrics) -> cv.MeshRun:
    base = {
        "verdict": "captured",
        "closure_first_contact_s": 3.0,
        "closure_force_peak_N": 400.0,
        "tow_net_force_peak_N": 40.0,
        "tow_contact_fraction": 1.0,
        "tow_dy_ratio": 1.0,
        "end_depth_m": 7.0,
        "face_force_peak_N": 0.0,
    }
    base.update(metrics)
    base = {k: v for k, v in base.items() if v is not None}
    t = np.linspace(0.0, 20.0, 201)
    return cv.MeshRun(cv.mesh_for(size), status, 10.0 / size, base, t, 40.0 * (t > 3), 7.0 + 0 * t)


def test_agreement_on_both_sides_of_each_tolerance():
    fine = run(1.0)
    assert cv.agreement(run(2.0), fine).agrees
    # first contact within 0.25 s
    assert cv.agreement(run(2.0, closure_first_contact_s=3.25), fine).first_contact.ok
    a = cv.agreement(run(2.0, closure_first_contact_s=3.26), fine)
    assert not a.first_contact.ok and not a.agrees and a.first_contact.detail == "0.260 s"
    # tow contact-force max and end depth within 20 % of the finer mesh's
    assert cv.agreement(run(2.0, tow_net_force_peak_N=48.0), fine).agrees
    assert cv.agreement(run(2.0, tow_net_force_peak_N=32.0), fine).agrees
    a = cv.agreement(run(2.0, tow_net_force_peak_N=48.2), fine)
    assert not a.tow_force.ok and a.tow_force.detail == "20.5 %"
    assert cv.agreement(run(2.0, end_depth_m=8.4), fine).agrees
    assert not cv.agreement(run(2.0, end_depth_m=8.41), fine).end_depth.ok
    # the reference is the finer mesh: 40 against 33 N is 21 % of 33
    assert not cv.agreement(run(2.0), run(1.0, tow_net_force_peak_N=33.0)).agrees
    # the same verdict
    a = cv.agreement(run(2.0, verdict="struck"), fine)
    assert not a.verdict.ok and a.verdict.detail == "struck / captured"
    # both completed
    a = cv.agreement(run(2.0, status="wall-limit"), fine)
    assert not a.completed.ok and not a.agrees and a.completed.detail == "wall-limit / completed"


def test_agreement_with_missing_values():
    fine = run(1.0)
    # no contact in either run agrees; in one only does not
    none = {"closure_first_contact_s": None}
    assert cv.agreement(run(2.0, **none), run(1.0, **none)).first_contact.ok
    assert not cv.agreement(run(2.0, **none), fine).first_contact.ok
    # the whole-run first contact stands in for the closure's
    assert cv.agreement(run(2.0, closure_first_contact_s=None, first_contact_s=3.1), fine).first_contact.ok
    # zero forces agree with zero only
    zero = {"tow_net_force_peak_N": 0.0}
    assert cv.agreement(run(2.0, **zero), run(1.0, **zero)).tow_force.ok
    assert not cv.agreement(run(2.0), run(1.0, **zero)).tow_force.ok
    # a missing verdict or depth does not agree
    assert not cv.agreement(run(2.0, verdict=None), fine).verdict.ok
    assert not cv.agreement(run(2.0, end_depth_m=None), fine).end_depth.ok


def test_table_holds_every_mesh_and_each_pair(tmp_path):
    runs = [run(2.0), run(1.0, tow_net_force_peak_N=60.0), run(0.5, tow_net_force_peak_N=62.0)]
    runs[0].metrics = {**runs[0].metrics, "closure_first_contact_s": 3.123456}
    md_path, png = cv.write_convergence(tmp_path, "escape", "Escaping target", runs, "python -m netpocket_sim convergence")
    assert md_path == tmp_path / "convergence_escape.md" and png == tmp_path / "img" / "convergence_escape.png"
    assert png.stat().st_size > 5000
    md = md_path.read_text()
    lines = md.splitlines()
    header = next(line for line in lines if line.startswith("| mesh | n_around"))
    assert [c.strip() for c in header.strip("|").split("|")] == [
        "mesh", "n_around x n_along", "elements", "wall time (s)", "status", "verdict", "first contact (s)",
        "closure peak force (N)", "tow contact-force max (N)", "tow contact fraction", "dy ratio", "end depth (m)",
        "face force max (N)",
    ]
    rows = [line for line in lines if line.startswith(("| 2 m |", "| 1 m |", "| 0.5 m |"))]
    assert rows[0] == "| 2 m | 3 x 6 | 144 | 5.0 | completed | captured | 3.123 | 400 | 40 | 1.000 | 1.0000 | 7.0000 | 0 |"
    assert rows[2].startswith("| 0.5 m | 12 x 24 | 2304 | 20.0 |")
    # the pairs: 2 m against 1 m differs in the tow force (40 against 60 N), 1 m against 0.5 m agrees
    pairs = [line for line in lines if line.startswith(("| 2 m | 1 m |", "| 1 m | 0.5 m |"))]
    assert len(pairs) == 2
    assert "33.3 % (differs)" in pairs[0] and pairs[0].endswith("| no |")
    assert "3.2 % (ok)" in pairs[1] and pairs[1].endswith("| yes |")
    assert "![contact force and target depth per mesh](img/convergence_escape.png)" in md
    assert "```sh\npython -m netpocket_sim convergence\n```" in md


def test_a_failed_mesh_is_listed_with_its_reason():
    failed = cv.MeshRun(cv.mesh_for(0.5), "failed", 1.5, message="SimulationError: Newton failed\nmore")
    md = cv.convergence_markdown("escape", "", [run(1.0), failed])
    assert "| 0.5 m | 12 x 24 | 2304 | 1.5 | failed | n/a | n/a |" in md
    assert "- 0.5 m: SimulationError: Newton failed" in md and "more" not in md
    assert "| 1 m | 0.5 m | yes (ok)" not in md and md.count("(differs)") == 5


def _stand_in_runner(monkeypatch, fail_at: float | None = None) -> list[dict]:
    """run_capture and FmuInterface.read replaced: each call records the plant parameters and
    returns a synthetic run whose tow force depends on the mesh."""
    import netpocket_sim.capture
    import netpocket_sim.interface

    calls: list[dict] = []

    def fake_run_capture(plant_fmu, controller_fmu, scenario, **kw):
        calls.append(dict(scenario.plant))
        n = scenario.plant["net.n_around"]
        if fail_at is not None and n == cv.mesh_for(fail_at).n_around:
            raise RuntimeError("Newton failed")
        t = np.arange(201) * 0.1
        data = np.zeros(201, dtype=[("time", float), ("contact.force_peak", float), ("target.depth", float)])
        data["time"], data["contact.force_peak"], data["target.depth"] = t, 10.0 * n * (t > 3), 7.0
        metrics = {"verdict": "captured", "tow_net_force_peak_N": 40.0 + n, "end_depth_m": 7.0}
        result = SimpleNamespace(data=data, status="completed", last_time=20.0, message="")
        return SimpleNamespace(result=result, metrics=metrics, wall_time=float(n))

    monkeypatch.setattr(netpocket_sim.capture, "run_capture", fake_run_capture)
    monkeypatch.setattr(netpocket_sim.interface.FmuInterface, "read", classmethod(lambda cls, path: None))
    return calls


def test_the_study_runs_coarse_to_fine_with_the_mesh_overridden(monkeypatch):
    calls = _stand_in_runner(monkeypatch, fail_at=0.5)
    scenario = Scenario("escape", plant={"net.n_around": 3, "net.n_along": 6, "target.v0[2]": -0.005})
    seen: list[int] = []
    messages: list[str] = []
    runs = cv.run_convergence("p.fmu", "c.fmu", scenario, [0.5, 2.0, 1.0, 2.0], progress=messages.append,
                              after_each=lambda rs: seen.append(len(rs)))
    assert [(c["net.n_around"], c["net.n_along"]) for c in calls] == [(3, 6), (6, 12), (12, 24)]
    assert all(c["target.v0[2]"] == -0.005 for c in calls)
    assert [r.mesh.size for r in runs] == [2.0, 1.0, 0.5] and seen == [1, 2, 3]
    assert [r.status for r in runs] == ["completed", "completed", "failed"]
    assert runs[2].message == "RuntimeError: Newton failed"
    assert messages[0].startswith("[1/3] escape, mesh 2 m: 3 x 6 per module, 144 elements")
    assert runs[1].force is not None and runs[1].force.max() == 60.0 and runs[1].depth[0] == 7.0


def test_the_command_writes_the_table_and_the_figure(monkeypatch, tmp_path, capsys):
    from netpocket_sim.cli import main

    _stand_in_runner(monkeypatch)
    fmu_dir = tmp_path / "dist"
    fmu_dir.mkdir()
    for name in ("NetPocket.fmu", "AttitudeController.fmu"):
        (fmu_dir / name).write_bytes(b"")
    out = tmp_path / "docs"
    code = main(["convergence", "--scenario", "quick", "--mesh", "2", "1", "--fmu-dir", str(fmu_dir), "--out", str(out)])
    assert code == 0
    md = (out / "convergence_quick.md").read_text()
    assert "--scenario quick --mesh 2 1" in md and "| 2 m | 1 m |" in md
    assert (out / "img" / "convergence_quick.png").stat().st_size > 5000
    assert "wrote" in capsys.readouterr().out
    assert main(["convergence", "--mesh", "0", "--fmu-dir", str(fmu_dir)]) == 2
    # --keep-data: each mesh's recorded signals as CSV, the same values as recorded
    kept = tmp_path / "kept"
    argv = ["convergence", "--scenario", "quick", "--mesh", "2", "1", "--fmu-dir", str(fmu_dir), "--out", str(out)]
    assert main(argv + ["--keep-data", str(kept)]) == 0
    table = np.genfromtxt(kept / "quick_1m.csv", delimiter=",", names=True)
    n = cv.mesh_for(1.0).n_around
    assert table.dtype.names == ("time", "contactforce_peak", "targetdepth")
    assert np.array_equal(table["contactforce_peak"], 10.0 * n * (np.arange(201) * 0.1 > 3))
    assert sorted(p.name for p in kept.iterdir()) == ["quick_1m.csv", "quick_2m.csv"]
