"""SSP 1.0 file of the system: write, read back (schema-validated), run it with this package's
master (identical to a direct run) and with fmpy's SSP runner.

The exact checks (round trip, run equality, fmpy's runner against the master) run on the
stand-in rigid-body plant of ``standins.py`` with the REAL AttitudeController bound to mode 0
(PD) through the SSD's ParameterBindings (so an unapplied binding would show); the SSP of the
escape scenario for the REAL FMUs is written and run by the master at the end."""

from __future__ import annotations

import math
import pathlib
import zipfile

import numpy as np
import pytest

from netpocket_sim.interface import FmuInterface
from netpocket_sim.master import MasterOptions, simulate
from netpocket_sim.scenarios import load_scenario, resolve
from netpocket_sim.ssp import read_ssp, run_ssp, run_with_fmpy, system_structure, write_ssp
from netpocket_sim.wiring import system_wiring

THETA0 = math.radians(0.5)


@pytest.fixture(scope="module")
def fmus(standin_plant, controller_fmu) -> tuple[pathlib.Path, pathlib.Path]:
    """The stand-in rigid body and the real controller."""
    return standin_plant, controller_fmu


@pytest.fixture(scope="module")
def bindings(fmus):
    """A 0.5 deg tilt about z of the stand-in's sc.q0 (so the loop has something to do) and
    the real controller's mode 0 (PD, an Integer binding)."""
    plant = FmuInterface.read(fmus[0])
    q0 = plant.vector_names("sc.q0", "parameter")
    assert len(q0) == 4, f"the stand-in plant declares no sc.q0[1..4]: {plant.parameters}"
    pp = dict(zip(q0, [math.cos(THETA0 / 2), 0.0, 0.0, math.sin(THETA0 / 2)]))
    return pp, {"mode": 0}


@pytest.fixture(scope="module")
def ssp_file(fmus, bindings, tmp_path_factory):
    path = tmp_path_factory.mktemp("ssp") / "escape.ssp"
    return write_ssp(path, fmus[0], fmus[1], bindings[0], bindings[1], "escape", stop_time=2.0)


def test_ssp_round_trip(fmus, bindings, ssp_file):
    plant, ctl = FmuInterface.read(fmus[0]), FmuInterface.read(fmus[1])
    with zipfile.ZipFile(ssp_file) as zf:
        names = set(zf.namelist())
        assert {"SystemStructure.ssd", "resources/NetPocket.fmu", "resources/AttitudeController.fmu"} <= names
        assert zf.read("resources/NetPocket.fmu") == pathlib.Path(fmus[0]).read_bytes()
    c = read_ssp(ssp_file)
    assert set(c.connections) == set(system_wiring(plant, ctl).all)
    # every docs/design/system.md §7 pair both FMUs declare is there: q (4), w, r, v (3 each), torque, force
    ends = {x.end for x in c.connections}
    assert {"q[1]", "q[4]", "w[3]", "r[2]", "v[1]", "torque[3]", "force[1]"} <= ends
    assert ("torque_est[1]" in ends) == plant.has("contact.torque_est[1]", "output")
    assert c.stop_time == 2.0
    for comp, expected in zip(("NetPocket", "AttitudeController"), bindings):
        got = c.parameters[comp]
        assert set(got) == set(expected)
        for k, v in expected.items():
            assert float(got[k]) == float(v)  # repr() round trip: exact
    with zipfile.ZipFile(ssp_file) as zf:
        ssd = zf.read("SystemStructure.ssd").decode()
    assert '<ssv:Parameter name="mode">' in ssd and '<ssv:Integer value="0"' in ssd


def test_ssd_rejects_undeclared_parameters(fmus):
    plant, ctl = FmuInterface.read(fmus[0]), FmuInterface.read(fmus[1])
    with pytest.raises(ValueError, match="no.such: not declared"):
        system_structure(plant, ctl, {"no.such": 1.0})


def test_run_ssp_equals_direct_run(fmus, bindings, ssp_file):
    res = run_ssp(ssp_file, step_size=0.01)
    direct = simulate(
        fmus[0], fmus[1], MasterOptions(stop_time=2.0, step_size=0.01, plant_parameters=bindings[0], controller_parameters=bindings[1])
    )
    assert res.status == direct.status == "completed"
    assert res.data.dtype == direct.data.dtype
    for n in direct.data.dtype.names:
        np.testing.assert_array_equal(res.data[n], direct.data[n])


def test_fmpy_ssp_runner_on_the_stand_ins(stand_ins, bindings, tmp_path):
    """fmpy's simulate_ssp: a Jacobi loop whose connectors all start at 0.0 (the controller's
    first inputs are q = (0, 0, 0, 0)), whose row at time t_k holds the values after the step
    from t_k. On both stand-ins (whose PD accepts a zero quaternion) it runs, and its attitude
    follows the master's within the few steps of extra delay."""
    plant_fmu, ctl_fmu = stand_ins / "NetPocket.fmu", stand_ins / "AttitudeController.fmu"
    path = write_ssp(tmp_path / "standins.ssp", plant_fmu, ctl_fmu, bindings[0], {}, "tilt", stop_time=2.0)
    data = run_with_fmpy(path, step_size=0.01)
    direct = simulate(plant_fmu, ctl_fmu, MasterOptions(stop_time=2.0, step_size=0.01, plant_parameters=bindings[0]))
    np.testing.assert_allclose(data["time"], np.arange(len(data)) * 0.01, atol=1e-9)
    assert len(data) in (200, 201)
    q_fmpy = data["NetPocket.sc.q[4]"]
    q_master = direct.data["sc.q[4]"][1 : len(q_fmpy) + 1]
    scale = direct.data["sc.q[4]"][0]
    assert scale == pytest.approx(math.sin(THETA0 / 2), rel=1e-12)  # the initial tilt
    # torque 2 steps late: |dq| <= (2 h) * max |dq/dt| over the run, bounded by 5 % here
    assert np.max(np.abs(q_fmpy - q_master)) <= 0.05 * scale + 1e-12


def test_fmpy_ssp_runner_feeds_the_real_controller_a_zero_quaternion(ssp_file, capfd):
    """fmpy's runner starts every connector at 0.0 and sets no inputs in initialisation, so
    the REAL controller's first doStep sees q = (0, 0, 0, 0) and refuses it (fmi2Error, with
    the reason in its log): fmpy 0.3.32's runner cannot drive this system. The project's
    master (run_ssp above) can."""
    from fmpy.fmi1 import FMICallException

    with pytest.raises(FMICallException, match="fmi2DoStep failed with status 3"):
        run_with_fmpy(ssp_file, step_size=0.01)
    out = capfd.readouterr()
    assert "q: quaternion norm 0 is not close to 1" in out.out + out.err


def test_real_fmus_escape_ssp_runs_with_the_master(plant_fmu, controller_fmu, tmp_path):
    """The SSP of the escape scenario for the REAL FMUs (every scenario parameter they
    declare bound in the SSD) runs with this package's master and gives the direct run."""
    plant, ctl = FmuInterface.read(plant_fmu), FmuInterface.read(controller_fmu)
    scenario = load_scenario("escape")
    res = resolve(scenario, plant, ctl)
    assert not res.missing, f"the escape scenario names variables the FMUs lack: {res.missing}"
    stop, step = 0.5, scenario.times(plant)[1]
    path = write_ssp(tmp_path / "escape.ssp", plant_fmu, controller_fmu, res.plant, res.controller, "escape", stop)
    c = read_ssp(path)
    assert set(c.connections) == set(system_wiring(plant, ctl).all)
    assert {k: float(v) for k, v in c.parameters["NetPocket"].items()} == {k: float(v) for k, v in res.plant.items()}
    via_ssp = run_ssp(path, step_size=step)
    direct = simulate(
        plant_fmu, controller_fmu,
        MasterOptions(stop_time=stop, step_size=step, plant_parameters=res.plant, controller_parameters=res.controller),
    )
    assert via_ssp.status == direct.status == "completed"
    assert via_ssp.data.dtype == direct.data.dtype and len(via_ssp.data) == round(stop / step) + 1
    for n in direct.data.dtype.names:
        np.testing.assert_array_equal(via_ssp.data[n], direct.data[n])
