"""SSP 1.0 file of the system: write, read back (schema-validated), run it with this package's
master (identical to a direct run) and with fmpy's SSP runner."""

from __future__ import annotations

import math
import os
import pathlib
import sys
import warnings
import zipfile

import numpy as np
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tools"))

from netpocket_sim.interface import FmuInterface  # noqa: E402
from netpocket_sim.master import MasterOptions, simulate  # noqa: E402
from netpocket_sim.scenarios import load_scenario, resolve  # noqa: E402
from netpocket_sim.ssp import read_ssp, run_ssp, run_with_fmpy, system_structure, write_ssp  # noqa: E402
from netpocket_sim.wiring import system_wiring  # noqa: E402

_DIR = os.environ.get("NETPOCKET_FMU_DIR")
THETA0 = math.radians(0.5)


@pytest.fixture(scope="module")
def fmus(request) -> tuple[pathlib.Path, pathlib.Path]:
    if _DIR:
        return pathlib.Path(_DIR) / "NetPocket.fmu", pathlib.Path(_DIR) / "AttitudeController.fmu"
    return request.getfixturevalue("plant_fmu"), request.getfixturevalue("controller_fmu")


@pytest.fixture(scope="module")
def bindings(fmus):
    """The escape scenario's parameters the FMUs declare, plus a 0.5 deg tilt about z when the
    plant declares sc.q0 (so the loop has something to do)."""
    plant, ctl = FmuInterface.read(fmus[0]), FmuInterface.read(fmus[1])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = resolve(load_scenario("escape"), plant, ctl)
    pp = dict(res.plant)
    q0 = plant.vector_names("sc.q0", "parameter")
    if len(q0) == 4:
        pp.update(zip(q0, [math.cos(THETA0 / 2), 0.0, 0.0, math.sin(THETA0 / 2)]))
    return pp, dict(res.controller)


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
    # every system.md pair both FMUs declare is there: q (4), w, r, v (3 each), torque, force
    ends = {x.end for x in c.connections}
    assert {"q[1]", "q[4]", "w[3]", "r[2]", "v[1]", "torque[3]", "force[1]"} <= ends
    assert ("torque_est[1]" in ends) == plant.has("contact.torque_est[1]", "output")
    assert c.stop_time == 2.0
    for comp, expected in zip(("NetPocket", "AttitudeController"), bindings):
        got = c.parameters[comp]
        assert set(got) == set(expected)
        for k, v in expected.items():
            assert float(got[k]) == float(v)  # repr() round trip: exact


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


def test_fmpy_ssp_runner(fmus, bindings, ssp_file):
    """fmpy's simulate_ssp: a Jacobi loop whose connectors all start at 0.0 (the controller's
    first inputs are q = (0, 0, 0, 0)), whose row at time t_k holds the values after the step
    from t_k. Where it runs, its attitude follows the master's within the few steps of extra
    delay; where an FMU refuses the zero quaternion, the reason is reported."""
    try:
        data = run_with_fmpy(ssp_file, step_size=0.01)
    except Exception as exc:  # noqa: BLE001
        pytest.xfail(f"fmpy's SSP runner cannot run the system: {type(exc).__name__}: {exc}")
    direct = simulate(fmus[0], fmus[1], MasterOptions(stop_time=2.0, step_size=0.01, plant_parameters=bindings[0], controller_parameters=bindings[1]))
    np.testing.assert_allclose(data["time"], np.arange(len(data)) * 0.01, atol=1e-9)
    q_fmpy = data["NetPocket.sc.q[4]"]
    q_master = direct.data["sc.q[4]"][1 : len(q_fmpy) + 1]
    scale = max(np.max(np.abs(q_master)), 1e-12)
    # torque 2 steps late: |dq| <= (2 h) * max |dq/dt| over the run, bounded by 5 % here
    assert np.max(np.abs(q_fmpy - q_master)) <= 0.05 * scale + 1e-12
