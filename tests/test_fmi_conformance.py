"""The FMI 2.0 layer as an importer sees it (issue 2): fmpy validate/simulate, the standard's
error paths through fmpy's low-level FMU2Slave, FMU state, threads, and resource use.

Every check here is on the shipped .fmu files in dist/, through fmpy."""

from __future__ import annotations

import ctypes
import os
import pathlib
import subprocess
import sys
import threading

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CoSimulation, fmi2Error, fmi2LastSuccessfulTime
from fmpy.validation import validate_fmu

from conftest import LogCapture, value_references

FMI2_STATUS_ERROR = fmi2Error


def slave(fmu_dir: pathlib.Path, guid: str | None = None, name: str = "instance") -> FMU2Slave:
    md = read_model_description(str(fmu_dir))
    return FMU2Slave(
        guid=md.guid if guid is None else guid,
        unzipDirectory=str(fmu_dir),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name,
    )


def started(fmu_dir, log: LogCapture, name="instance", start=None) -> FMU2Slave:
    """An instance in step mode, with optional start values {name: value} (Real or Integer)."""
    s = slave(fmu_dir, name=name)
    s.instantiate(callbacks=log.callbacks, loggingOn=True)
    vrs = value_references(fmu_dir)
    types = {v.name: v.type for v in read_model_description(str(fmu_dir)).modelVariables}
    s.setupExperiment(startTime=0.0)
    for k, v in (start or {}).items():
        if types[k] == "Integer":
            s.setInteger([vrs[k]], [int(v)])
        else:
            s.setReal([vrs[k]], [v])
    s.enterInitializationMode()
    s.exitInitializationMode()
    return s


# ---------------------------------------------------------------- archive and description


@pytest.mark.parametrize("which", ["plant_fmu", "controller_fmu"])
def test_fmpy_validate_reports_no_problem(which, request):
    fmu = request.getfixturevalue(which)
    assert validate_fmu(str(fmu)) == []


@pytest.mark.parametrize("which", ["plant_fmu", "controller_fmu"])
def test_fmpy_command_line_simulate_runs(which, request, tmp_path):
    fmu = request.getfixturevalue(which)
    out = tmp_path / "result.csv"
    fmpy_cli = pathlib.Path(sys.executable).with_name("fmpy")
    done = subprocess.run(
        [str(fmpy_cli), "simulate", str(fmu), "--stop-time", "0.5",
         "--output-interval", "0.05", "--output-file", str(out)],
        capture_output=True, text=True, timeout=600,
    )
    assert done.returncode == 0, done.stderr
    rows = out.read_text().strip().splitlines()
    assert len(rows) >= 11  # header + samples at 0, 0.05, ..., 0.5


@pytest.mark.parametrize("which", ["plant_fmu", "controller_fmu"])
def test_archive_layout_and_binary_exports_only_fmi2(which, request, tmp_path):
    import zipfile

    fmu = request.getfixturevalue(which)
    md = read_model_description(str(fmu))
    ident = md.coSimulation.modelIdentifier
    with zipfile.ZipFile(fmu) as zf:
        names = zf.namelist()
        assert "modelDescription.xml" in names
        assert f"binaries/linux64/{ident}.so" in names
        assert any(n.startswith("documentation/") for n in names)
        assert any(n.startswith("resources/") for n in names)
        assert not any("\\" in n for n in names)
        so = tmp_path / f"{ident}.so"
        so.write_bytes(zf.read(f"binaries/linux64/{ident}.so"))
    nm = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True,
                        text=True, check=True)
    symbols = [line.split()[-1] for line in nm.stdout.splitlines() if line.strip()]
    assert symbols, "no exported symbols at all"
    assert [s for s in symbols if not s.startswith("fmi2")] == []
    for required in ["fmi2Instantiate", "fmi2DoStep", "fmi2GetFMUstate", "fmi2SerializeFMUstate",
                     "fmi2DeSerializeFMUstate", "fmi2GetRealStatus", "fmi2SetDebugLogging"]:
        assert required in symbols


def test_guids_differ_between_the_two_fmus(plant_fmu, controller_fmu):
    assert read_model_description(str(plant_fmu)).guid != read_model_description(
        str(controller_fmu)).guid


# ---------------------------------------------------------------- closed form through fmpy


def test_whole_plant_under_constant_torque_and_force_matches_closed_form(plant_dir, log_capture):
    """The free-flying system (spacecraft, rods, net, target; no contact in 1 s) under a
    constant force along the pocket axis y and a constant body torque about y. Closed forms:
    total linear momentum p(t) = p0 + F t (the coupled step is momentum-exact); by the
    pocket's eightfold symmetry about y the motion stays a rotation about y and a translation
    along y, so the moment of F about the origin vanishes and L_y(t) = L_y0 + tau_y t, with
    L_x = L_z = 0. The theta-method (theta = 1/(1 + rho_inf) = 0.59) is not exactly
    angular-momentum conserving: measured -2.3e-5 relative on L_y (-2.1e-5 at rho_inf 0.6,
    -2.5e-5 at 0.8), asserted 1e-4."""
    vrs = value_references(plant_dir)
    tau, force = 30.0, 40.0
    s = started(plant_dir, log_capture, start={"net.n_around": 3, "net.n_along": 6})
    lin = [vrs[f"momentum.linear[{i}]"] for i in (1, 2, 3)]
    ang = [vrs[f"momentum.angular[{i}]"] for i in (1, 2, 3)]
    p0, l0 = np.array(s.getReal(lin)), np.array(s.getReal(ang))
    s.setReal([vrs["torque[2]"], vrs["force[2]"]], [tau, force])
    t, h = 0.0, 0.05
    for _ in range(20):
        s.doStep(t, h)
        t += h
    p, angular = np.array(s.getReal(lin)), np.array(s.getReal(ang))
    assert p == pytest.approx(p0 + np.array([0.0, force * t, 0.0]), rel=1e-9, abs=1e-9)
    assert angular[1] - l0[1] == pytest.approx(tau * t, rel=1e-4)
    assert np.abs(angular[[0, 2]]).max() < 1e-9 * tau * t
    w = s.getReal([vrs[f"sc.w[{i}]"] for i in (1, 2, 3)])
    assert w[1] > 0 and abs(w[0]) < 1e-12 and abs(w[2]) < 1e-12
    s.terminate()
    s.freeInstance()


def test_simulate_fmu_runs_both_fmus(plant_fmu, controller_fmu):
    for fmu in (plant_fmu, controller_fmu):
        result = simulate_fmu(str(fmu), stop_time=0.2, output_interval=0.02)
        assert len(result) == 11
        assert np.isclose(result["time"][-1], 0.2)
        for name in result.dtype.names:
            assert np.all(np.isfinite(result[name].astype(float))), name


# ---------------------------------------------------------------- error paths


def _error_logged(log: LogCapture, *words: str) -> bool:
    errors = [r for r in log.records if r["status"] >= FMI2_STATUS_ERROR]
    return any(all(w.lower() in (r["message"] or "").lower() for w in words) for r in errors)


def test_do_step_before_initialisation_is_an_error(plant_dir, log_capture):
    s = slave(plant_dir)
    s.instantiate(callbacks=log_capture.callbacks, loggingOn=True)
    with pytest.raises(FMICallException) as err:
        s.doStep(0.0, 0.1)
    assert err.value.status == fmi2Error
    assert _error_logged(log_capture, "fmi2DoStep")
    s.freeInstance()


def test_unknown_value_reference_is_an_error(plant_dir, log_capture):
    s = started(plant_dir, log_capture)
    with pytest.raises(FMICallException) as err:
        s.getReal([987654])
    assert err.value.status == fmi2Error
    assert _error_logged(log_capture, "987654")
    s.freeInstance()


def test_fixed_parameter_after_initialisation_is_refused_by_name(plant_dir, log_capture):
    vrs = value_references(plant_dir)
    s = started(plant_dir, log_capture)
    with pytest.raises(FMICallException) as err:
        s.setReal([vrs["sc.mass"]], [1000.0])
    assert err.value.status == fmi2Error
    assert _error_logged(log_capture, "sc.mass")
    s.freeInstance()


def test_setting_an_output_is_refused_by_name(plant_dir, log_capture):
    vrs = value_references(plant_dir)
    s = started(plant_dir, log_capture)
    with pytest.raises(FMICallException):
        s.setReal([vrs["sc.w[1]"]], [1.0])
    assert _error_logged(log_capture, "sc.w[1]")
    s.freeInstance()


def test_null_pointers_are_errors_not_crashes(plant_dir, log_capture):
    vrs = value_references(plant_dir)
    s = started(plant_dir, log_capture)
    vr = (ctypes.c_uint * 1)(vrs["sc.w[1]"])
    value = (ctypes.c_double * 1)()
    assert s.dll.fmi2GetReal(s.component, None, 1, value) == fmi2Error
    assert s.dll.fmi2GetReal(s.component, vr, 1, None) == fmi2Error
    assert s.dll.fmi2SetReal(s.component, None, 1, value) == fmi2Error
    assert s.dll.fmi2GetReal(None, vr, 1, value) == fmi2Error
    assert s.dll.fmi2GetFMUstate(s.component, None) == fmi2Error
    assert _error_logged(log_capture, "null")
    s.freeInstance()


def test_wrong_guid_is_refused_with_a_reason(plant_dir, log_capture):
    s = slave(plant_dir, guid="{00000000-0000-0000-0000-000000000000}")
    with pytest.raises(Exception, match="instantiate"):
        s.instantiate(callbacks=log_capture.callbacks, loggingOn=True)
    assert _error_logged(log_capture, "guid")
    s.freeLibrary()


def test_step_not_at_current_time_is_an_error_and_reset_recovers(plant_dir, log_capture):
    s = started(plant_dir, log_capture)
    s.doStep(0.0, 0.1)
    with pytest.raises(FMICallException) as err:
        s.doStep(0.5, 0.1)
    assert err.value.status == fmi2Error
    assert _error_logged(log_capture, "0.5")
    # after fmi2Error only reset and free are legal; reset brings back a usable instance
    with pytest.raises(FMICallException):
        s.doStep(0.1, 0.1)
    s.reset()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    s.doStep(0.0, 0.1)
    assert s.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(0.1)
    s.freeInstance()


def test_logger_receives_environment_and_categories_and_escapes_percent(plant_dir, log_capture):
    s = started(plant_dir, log_capture)
    with pytest.raises(FMICallException):
        s.getReal([4242])
    s.freeInstance()
    assert log_capture.records
    for r in log_capture.records:
        assert r["env"] == LogCapture.SENTINEL
        assert r["category"], r
        assert r["instance"] == "instance"
        # the message is a printf format: every '%' is part of an escape '%%'
        assert "%" not in (r["message"] or "").replace("%%", "")


def test_debug_logging_categories(plant_dir, log_capture):
    md = read_model_description(str(plant_dir))
    s = slave(plant_dir)
    s.instantiate(callbacks=log_capture.callbacks, loggingOn=False)
    cats = [c.name if hasattr(c, "name") else c for c in md.logCategories]
    assert "logStatusError" in cats or "logError" in cats
    s.setDebugLogging(True, cats)
    with pytest.raises(FMICallException):
        s.setDebugLogging(True, ["noSuchCategory"])
    assert _error_logged(log_capture, "noSuchCategory")
    s.freeInstance()


def resource_uri_forms(resources: pathlib.Path) -> list[bytes | None]:
    from urllib.parse import quote

    p = str(resources)
    return [
        ("file:///" + quote(p.lstrip("/"))).encode(),  # file:///a%20b/resources
        ("file:" + quote(p)).encode(),                 # file:/a%20b/resources
        ("file://localhost" + quote(p)).encode(),
        None,
    ]


def test_all_resource_location_forms_are_accepted(plant_dir, log_capture):
    md = read_model_description(str(plant_dir))
    for uri in resource_uri_forms(plant_dir / "resources"):
        s = slave(plant_dir)
        comp = s.dll.fmi2Instantiate(b"res", fmi2CoSimulation, md.guid.encode(), uri,
                                     ctypes.byref(log_capture.callbacks), 0, 1)
        assert comp, f"refused resource location {uri!r}: {log_capture.messages()}"
        s.dll.fmi2FreeInstance(ctypes.c_void_p(comp))
        s.freeLibrary()


# ---------------------------------------------------------------- FMU state


def _outputs(s: FMU2Slave, vrs: dict[str, int]) -> list[float]:
    md_outputs = [vr for name, vr in sorted(vrs.items()) if name.startswith("sc.")]
    return s.getReal(md_outputs)


def _run(s, t0, n, h, torque_vr):
    t = t0
    for k in range(n):
        s.setReal([torque_vr], [10.0 * np.sin(0.7 * t)])
        s.doStep(t, h)
        t += h
    return t


def test_fmu_state_get_set_serialize_and_reset_are_bit_identical(plant_dir, log_capture):
    vrs = value_references(plant_dir)
    tq = vrs["torque[2]"]
    s = started(plant_dir, log_capture)
    t = _run(s, 0.0, 5, 0.05, tq)
    state = s.getFMUstate()
    t_end = _run(s, t, 5, 0.05, tq)
    first = _outputs(s, vrs)
    s.setFMUstate(state)
    assert s.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(t)
    _run(s, t, 5, 0.05, tq)
    assert _outputs(s, vrs) == first  # bit-identical

    blob = s.serializeFMUstate(state)
    other = started(plant_dir, LogCapture(), name="other")
    other_state = other.deSerializeFMUstate(blob)
    other.setFMUstate(other_state)
    _run(other, t, 5, 0.05, tq)
    assert _outputs(other, vrs) == first

    # a corrupted buffer is an error, not a crash
    bad = bytearray(blob)
    bad[len(bad) // 2] ^= 0xFF
    with pytest.raises(FMICallException):
        other.deSerializeFMUstate(bytes(bad))
    with pytest.raises(FMICallException):
        other.deSerializeFMUstate(blob[: len(blob) // 2])
    other.freeFMUstate(other_state)
    other.freeInstance()

    # reset: the same as a fresh instance
    s.freeFMUstate(state)
    s.reset()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    _run(s, 0.0, 10, 0.05, tq)
    after_reset = _outputs(s, vrs)
    fresh = started(plant_dir, LogCapture(), name="fresh")
    _run(fresh, 0.0, 10, 0.05, tq)
    assert after_reset == _outputs(fresh, vrs) == first
    assert t_end == pytest.approx(0.5)
    fresh.freeInstance()
    s.freeInstance()


# ---------------------------------------------------------------- instances, threads, memory


def test_two_instances_in_two_threads_match_sequential_runs(plant_dir):
    vrs = value_references(plant_dir)
    tq = vrs["torque[1]"]

    def run(result: list, name: str):
        s = started(plant_dir, LogCapture(), name=name)
        _run(s, 0.0, 40, 0.05, tq)
        result.append(_outputs(s, vrs))
        s.freeInstance()

    sequential: list = []
    run(sequential, "seq")
    a: list = []
    b: list = []
    threads = [threading.Thread(target=run, args=(a, "a")),
               threading.Thread(target=run, args=(b, "b"))]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert a == b == sequential


def _rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def test_instantiate_free_cycles_do_not_grow_memory(plant_dir):
    """1,000 instantiate/free cycles on one loaded library: resident memory grows by less
    than 8 MiB after a warm-up of 100 cycles (a leak of one instance per cycle would exceed
    it for any model holding more than 8 KiB)."""
    md = read_model_description(str(plant_dir))
    s = slave(plant_dir)
    log = LogCapture()

    def cycle():
        comp = s.dll.fmi2Instantiate(b"cycle", fmi2CoSimulation, md.guid.encode(), None,
                                     ctypes.byref(log.callbacks), 0, 0)
        assert comp
        s.dll.fmi2FreeInstance(ctypes.c_void_p(comp))

    for _ in range(100):
        cycle()
    before = _rss_bytes()
    for _ in range(1000):
        cycle()
    assert _rss_bytes() - before < 8 * 2**20
    s.freeLibrary()


def test_load_unload_cycles_do_not_grow_memory(plant_dir):
    """100 load/instantiate/free/unload cycles (fmpy's sweep pattern): resident memory grows
    by less than 16 MiB after a warm-up of 10 cycles."""
    def cycle():
        s = started(plant_dir, LogCapture())
        s.doStep(0.0, 0.01)
        s.terminate()
        s.freeInstance()  # also unloads the library

    for _ in range(10):
        cycle()
    before = _rss_bytes()
    for _ in range(100):
        cycle()
    assert _rss_bytes() - before < 16 * 2**20
