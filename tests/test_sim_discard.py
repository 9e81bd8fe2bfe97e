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
