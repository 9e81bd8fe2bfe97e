"""The master's fmi2Discard and fmi2Error paths, on the two tiny C stand-in FMUs of
``standins.py`` (a rigid body with RK4 substeps that discards past a set time, and a PD
controller), since the shipped FMUs cannot be made to discard on demand. Skipped where no C
compiler exists."""

from __future__ import annotations

import pathlib
import sys
import zipfile

import numpy as np
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tools"))

from netpocket_sim.master import MasterOptions, SimulationError, simulate  # noqa: E402
from netpocket_sim.report import run_metrics  # noqa: E402
from standins import stand_ins  # noqa: E402,F401 - the fixture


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


def test_a_real_plant_discard_carries_the_plant_s_reason(plant_fmu, controller_fmu):
    """The shipped plant logs why it discards only under its ``logStatusDiscard`` category; the
    master switches that category on (fmi2SetDebugLogging) although debug logging is off, so
    the run's message says why. Newton is made to fail at the first step."""
    res = simulate(
        plant_fmu,
        controller_fmu,
        MasterOptions(
            stop_time=0.05,
            step_size=0.01,
            plant_parameters={
                "solver.newton_tol": 1e-300,
                "solver.max_newton_iter": 1,
                "solver.max_step_halvings": 0,
            },
        ),
    )
    assert res.status == "discarded" and res.last_time == 0.0
    assert "NetPocket discarded the step from t = 0 s" in res.message
    assert "newton: no convergence in 1 iterations" in res.message, res.message
