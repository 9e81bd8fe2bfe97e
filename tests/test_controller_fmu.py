"""AttitudeController through fmpy (issue 3): every mode runs, and the two FMI interfaces
(model exchange integrated by CVode, co-simulation with its internal sub-steps) give the same
trajectories for the same inputs."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

# An attitude 10 deg off about a tilted axis, tumbling slowly, with a collision-torque estimate:
# every term of the hybrid law (surface, reaching law, observer, feedforward) is active.
_AXIS = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
_ANGLE = np.radians(10.0)
INPUTS = {
    "q[1]": float(np.cos(_ANGLE / 2)),
    **{f"q[{i + 2}]": float(np.sin(_ANGLE / 2) * _AXIS[i]) for i in range(3)},
    "w[1]": 0.002, "w[2]": -0.001, "w[3]": 0.0015,
    "torque_est[1]": 3.0, "torque_est[2]": -1.0, "torque_est[3]": 2.0,
}


def _outputs(fmu) -> list[str]:
    md = read_model_description(str(fmu))
    return [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]


def _mode_values(fmu) -> list[int]:
    md = read_model_description(str(fmu))
    mode = next(v for v in md.modelVariables if v.name == "mode")
    return list(range(int(mode.min), int(mode.max) + 1))


def test_the_controller_declares_both_interfaces(controller_fmu):
    md = read_model_description(str(controller_fmu))
    assert md.coSimulation is not None and md.modelExchange is not None
    assert len(md.derivatives) > 0, "the observer states are continuous states in ME"
    assert _mode_values(controller_fmu) == [0, 1, 2, 3, 4, 5]


@pytest.mark.parametrize("mode", [0, 1, 2, 3, 4, 5])
def test_every_mode_runs_and_answers_finite_torques(controller_fmu, mode):
    res = simulate_fmu(str(controller_fmu), stop_time=2.0, output_interval=0.01,
                       start_values={**INPUTS, "mode": mode})
    for name in _outputs(controller_fmu):
        assert np.all(np.isfinite(res[name])), (mode, name)
    torque = np.stack([res[f"torque[{i}]"] for i in (1, 2, 3)])
    assert np.abs(torque).max() > 0.0, "a 10 deg error must be answered with torque"
    # the attitude error output is the small-angle error e_i = 2 sign(q_e0) q_e,i in degrees
    for i in range(3):
        expected = np.degrees(2 * np.sin(_ANGLE / 2) * _AXIS[i])
        assert res[f"att_err_deg[{i + 1}]"][0] == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("mode", [3, 5])
def test_model_exchange_and_co_simulation_agree(controller_fmu, mode):
    """Same constant inputs; CVode (rtol 1e-8) on the ME interface against the CS interface's
    own fixed-step integration. The observer output d_hat and the torque agree within 1 % of
    their range (the two integrators differ, the equations do not)."""
    common = dict(stop_time=3.0, output_interval=0.01, start_values={**INPUTS, "mode": mode})
    cs = simulate_fmu(str(controller_fmu), fmi_type="CoSimulation", **common)
    me = simulate_fmu(str(controller_fmu), fmi_type="ModelExchange", solver="CVode",
                      relative_tolerance=1e-8, **common)
    assert np.allclose(cs["time"], me["time"])
    for name in [f"d_hat[{i}]" for i in (1, 2, 3)] + [f"torque[{i}]" for i in (1, 2, 3)]:
        scale = max(np.ptp(cs[name]), np.abs(cs[name]).max(), 1e-9)
        assert np.abs(cs[name] - me[name]).max() <= 0.01 * scale, name
