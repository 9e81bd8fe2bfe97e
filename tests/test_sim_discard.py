"""The master's fmi2Discard and fmi2Error paths, on the two tiny C stand-in FMUs of
``standins.py`` (a rigid body with RK4 substeps that discards past a set time, and a PD
controller), since the shipped FMUs cannot be made to discard on demand. Skipped where no C
compiler exists."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Discard

from netpocket_sim.master import MasterOptions, SimulationError, simulate
from netpocket_sim.report import run_metrics


def test_discard_ends_the_run_at_the_last_successful_time(stand_ins):
    res = simulate(
        stand_ins / "NetPocket.fmu",
        stand_ins / "AttitudeController.fmu",
        MasterOptions(stop_time=3.0, step_size=0.1, plant_parameters={"discard_at": 1.05, "sc.w0[2]": 1e-3}),
    )
    assert res.status == "discarded" and res.last_time == pytest.approx(1.0)
    np.testing.assert_allclose(res.data["time"], np.arange(11) * 0.1, atol=1e-12)
    assert "NetPocket discarded the step from t = 1 s" in res.message
    assert "discard_at reached" in res.message  # the FMU's own log line
    assert run_metrics(res.data)["t_end_s"] == pytest.approx(1.0)


def test_error_status_raises_naming_the_fmu_and_frees_both(stand_ins):
    # a value reference the stand-in does not have: fmi2GetReal returns fmi2Error
    broken = stand_ins / "broken"
    broken.mkdir(exist_ok=True)
    with zipfile.ZipFile(stand_ins / "AttitudeController.fmu") as zf:
        md = zf.read("modelDescription.xml").decode()
        so = zf.read("binaries/linux64/AttitudeController.so")
    md = md.replace('name="att_err_angle_deg" valueReference="25"', 'name="att_err_angle_deg" valueReference="99"')
    with zipfile.ZipFile(broken / "AttitudeController.fmu", "w") as zf:
        zf.writestr("modelDescription.xml", md)
        zf.writestr("binaries/linux64/AttitudeController.so", so)
    with pytest.raises(SimulationError, match="AttitudeController"):
        simulate(stand_ins / "NetPocket.fmu", broken / "AttitudeController.fmu", MasterOptions(stop_time=1.0, step_size=0.1))
    # the instances were freed and their unpacked folders removed: a new run works
    ok = simulate(stand_ins / "NetPocket.fmu", stand_ins / "AttitudeController.fmu", MasterOptions(stop_time=0.2, step_size=0.1))
    assert ok.status == "completed"


def test_wall_limit_stops_at_the_last_point_reached(stand_ins):
    plant, ctl = stand_ins / "NetPocket.fmu", stand_ins / "AttitudeController.fmu"
    opts = dict(stop_time=1.0, step_size=0.1, plant_parameters={"sc.w0[2]": 1e-3})
    res = simulate(plant, ctl, MasterOptions(wall_limit=1e-9, **opts))
    # the limit is checked before each step: spent before the first one, so only t_0 is kept
    assert res.status == "wall-limit" and res.last_time == 0.0 and len(res.data) == 1
    assert "wall-time limit of 1e-09 s" in res.message
    full = simulate(plant, ctl, MasterOptions(**opts))
    generous = simulate(plant, ctl, MasterOptions(wall_limit=600.0, **opts))
    assert full.status == generous.status == "completed"
    for n in full.data.dtype.names:
        np.testing.assert_array_equal(full.data[n], generous.data[n])
    assert res.data["sc.w[2]"][0] == full.data["sc.w[2]"][0] == 1e-3
    with pytest.raises(ValueError, match="wall_limit: must be a positive number"):
        simulate(plant, ctl, MasterOptions(wall_limit=0.0, **opts))


def test_a_real_plant_discard_carries_the_plant_s_reason_and_its_state(plant_fmu, controller_fmu, tmp_path):
    """The shipped plant logs why it discards only under its ``logStatusDiscard`` category; the
    master switches that category on (fmi2SetDebugLogging) although debug logging is off, so
    the run's message says why. Newton is made to fail at the first step. The plant's state
    just before that step is saved, and a fresh instance restored from it discards the same
    step again (the offline replay of a discard)."""
    failing = {
        "solver.newton_tol": 1e-15,
        "solver.max_newton_iter": 1,
        "solver.max_step_halvings": 0,
    }
    res = simulate(
        plant_fmu,
        controller_fmu,
        MasterOptions(stop_time=0.05, step_size=0.01, plant_parameters=failing, discard_state_dir=tmp_path),
    )
    assert res.status == "discarded" and res.last_time == 0.0
    assert "NetPocket discarded the step from t = 0 s" in res.message
    assert "newton: no convergence in 1 iterations" in res.message, res.message
    assert res.discard_state == tmp_path / "NetPocket.fmustate"
    assert f"its state before that step (t = 0 s, inputs set): {res.discard_state}" in res.message

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(plant_fmu))
    unzipped = extract(str(plant_fmu))
    replay = FMU2Slave(
        guid=md.guid,
        unzipDirectory=unzipped,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="replay",
    )
    replay.instantiate()
    try:
        replay.setupExperiment(startTime=0.0)
        replay.enterInitializationMode()
        replay.exitInitializationMode()
        state = replay.deSerializeFMUstate(res.discard_state.read_bytes())
        replay.setFMUstate(state)
        replay.freeFMUstate(state)
        names = {v.name: v.valueReference for v in md.modelVariables}
        # the failing solver settings came back with the state
        assert replay.getInteger([names["solver.max_newton_iter"]]) == [1]
        with pytest.raises(FMICallException) as failed:
            replay.doStep(0.0, 0.01)
        assert failed.value.status == fmi2Discard
    finally:
        replay.terminate()
        replay.freeInstance()
