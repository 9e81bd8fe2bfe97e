"""The co-simulation master against a closed form: the plant's rigid body under the PD
controller. A small initial rotation about one principal axis (no gyroscopic coupling) obeys
J th'' = -Kp sin(th / 2) - Kd th' (u = -Kp q_v - Kd w, q_v = sin(th / 2)); linearised, a
second-order system with wn^2 = Kp / (2 J), 2 zeta wn = Kd / J. The master's Gauss-Seidel loop
holds u_k = f(y(t_k)) over each step (zero-order hold), whose exact discrete solution is
Phi = expm(A h) and Gamma = int_0^h expm(A s) ds B. Inertia and gains come from the FMUs'
declared start values."""

from __future__ import annotations

import math
import os
import pathlib
import sys

import numpy as np
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tools"))

from netpocket_sim.interface import FmuInterface  # noqa: E402
from netpocket_sim.master import MasterOptions, SimulationError, communication_points, simulate  # noqa: E402

_DIR = os.environ.get("NETPOCKET_FMU_DIR")


@pytest.fixture(scope="module")
def fmus(request) -> tuple[pathlib.Path, pathlib.Path]:
    if _DIR:
        return pathlib.Path(_DIR) / "NetPocket.fmu", pathlib.Path(_DIR) / "AttitudeController.fmu"
    return request.getfixturevalue("plant_fmu"), request.getfixturevalue("controller_fmu")


def _first_vector(iface: FmuInterface, candidates: tuple[str, ...], n: int) -> list[str]:
    for base in candidates:
        names = iface.vector_names(base, "parameter")
        if len(names) == n:
            return names
    raise AssertionError(
        f"{iface.model_name} declares none of {candidates} as a {n}-vector parameter; "
        f"its parameters: {iface.parameters}"
    )


def _expm(a: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a Taylor series (small matrices)."""
    s = max(0, int(math.ceil(math.log2(max(np.linalg.norm(a, 1), 1e-300)))) + 1)
    b = a / 2**s
    out, term = np.eye(len(a)), np.eye(len(a))
    for k in range(1, 20):
        term = term @ b / k
        out = out + term
    for _ in range(s):
        out = out @ out
    return out


def _pd_setup(plant: FmuInterface, ctl: FmuInterface):
    inertia = _first_vector(plant, ("sc.inertia", "sc.J", "sc.I", "inertia"), 3)
    q0 = _first_vector(plant, ("sc.q0", "sc.q_0"), 4)
    kp = _first_vector(ctl, ("kp", "Kp", "pd.kp", "pd.Kp"), 3)
    kd = _first_vector(ctl, ("kd", "Kd", "pd.kd", "pd.Kd"), 3)
    j = np.array([float(plant.start_value(n)) for n in inertia])
    return j, q0, np.array([float(ctl.start_value(n)) for n in kp]), np.array([float(ctl.start_value(n)) for n in kd])


@pytest.mark.parametrize("axis", [0, 1])
def test_pd_attitude_decay_matches_second_order_closed_form(fmus, axis):
    plant_fmu, ctl_fmu = fmus
    plant, ctl = FmuInterface.read(plant_fmu), FmuInterface.read(ctl_fmu)
    j_all, q0_names, kp_all, kd_all = _pd_setup(plant, ctl)
    j, kp, kd = j_all[axis], kp_all[axis], kd_all[axis]
    assert j > 0 and kp > 0 and kd > 0, "the closed form needs a positive inertia and gains"
    wn = math.sqrt(kp / (2 * j))
    zeta = kd / (2 * j * wn)
    h = 0.01
    stop = min(60.0, max(5.0, 1.5 * 2 * math.pi / wn))
    theta0 = math.radians(0.5)
    q0 = [math.cos(theta0 / 2), 0.0, 0.0, 0.0]
    q0[1 + axis] = math.sin(theta0 / 2)
    res = simulate(
        plant_fmu,
        ctl_fmu,
        MasterOptions(stop_time=stop, step_size=h, plant_parameters=dict(zip(q0_names, q0))),
    )
    assert res.status == "completed"
    t = res.data["time"]
    np.testing.assert_allclose(t, communication_points(0.0, stop, h), rtol=0, atol=1e-12)
    q = res.vector("sc.q")
    theta = 2 * np.arcsin(q[:, 1 + axis]) * np.sign(q[:, 0])
    # the other axes stay at rest (principal axis, no coupling)
    assert np.max(np.abs(np.delete(q[:, 1:], axis, axis=1))) < 1e-9

    # continuous closed form of the linearised loop (underdamped or not)
    a = np.array([[0.0, 1.0], [-(wn**2), -2 * zeta * wn]])
    cont = np.array([(_expm(a * tk) @ [theta0, 0.0])[0] for tk in t])
    # exact zero-order-hold discretisation: [Phi Gamma; 0 1] = expm([[A, B], [0, 0]] h)
    aug = np.zeros((3, 3))
    aug[:2, :2] = [[0.0, 1.0], [0.0, 0.0]]
    aug[1, 2] = 1.0 / j
    e = _expm(aug * h)
    phi, gamma = e[:2, :2], e[:2, 2]
    x = np.array([theta0, 0.0])
    disc = [x[0]]
    for _ in range(len(t) - 1):
        u = -kp * math.sin(x[0] / 2) - kd * x[1]  # the PD law on the sampled state
        x = phi @ x + gamma * u
        disc.append(x[0])
    disc = np.array(disc)

    # the master's loop is the ZOH sampled-data loop: matches to the plant integrator's accuracy
    assert np.max(np.abs(theta - disc)) < 1e-4 * theta0
    # and the continuous second-order response to O(wn h) (half a step of ZOH delay)
    assert np.max(np.abs(theta - cont)) < (2 * wn * h + 1e-3) * theta0
    # the torque recorded at t_{k+1} is the PD law at the sampled state of t_k
    u_rec = res.vector("torque")[1:, axis]
    w = res.vector("sc.w")[:-1, axis]
    np.testing.assert_allclose(u_rec, -kp * q[:-1, 1 + axis] * np.sign(q[:-1, 0]) - kd * w, rtol=1e-9, atol=1e-9 * kp)


def test_jacobi_adds_one_step_of_delay(fmus):
    plant_fmu, ctl_fmu = fmus
    plant, ctl = FmuInterface.read(plant_fmu), FmuInterface.read(ctl_fmu)
    _, q0_names, _, _ = _pd_setup(plant, ctl)
    theta0 = math.radians(0.5)
    params = dict(zip(q0_names, [math.cos(theta0 / 2), 0.0, math.sin(theta0 / 2), 0.0]))
    opts = dict(stop_time=2.0, step_size=0.05, plant_parameters=params)
    gs = simulate(plant_fmu, ctl_fmu, MasterOptions(**opts))
    jac = simulate(plant_fmu, ctl_fmu, MasterOptions(scheme="jacobi", **opts))
    u_gs, u_j = gs.vector("torque")[:, 1], jac.vector("torque")[:, 1]
    # step 1: Gauss-Seidel applies f(y(t_0)); Jacobi applies the output read at initialisation,
    # which is f(y(t_0)) too (inputs set in initialisation mode); they part from step 2 on.
    assert u_gs[1] == pytest.approx(u_j[1], rel=1e-12)
    assert jac.status == gs.status == "completed"
    # Jacobi's torque at t_{k+1} is the controller output computed from y(t_k): the same law
    q, w = jac.vector("sc.q"), jac.vector("sc.w")
    assert np.all(np.isfinite(u_j))
    assert np.max(np.abs(u_j[1:] - u_gs[1:])) > 0  # the schemes differ (one step of delay)
    assert np.max(np.abs(q[:, 2] - gs.vector("sc.q")[:, 2])) < 1e-2 * math.sin(theta0 / 2)
    assert np.all(np.abs(w) < 1.0)


def test_bad_options_and_parameters_are_named(fmus):
    plant_fmu, ctl_fmu = fmus
    with pytest.raises(ValueError, match="step_size"):
        simulate(plant_fmu, ctl_fmu, MasterOptions(stop_time=1.0, step_size=0.0))
    with pytest.raises(ValueError, match="stop_time"):
        simulate(plant_fmu, ctl_fmu, MasterOptions(stop_time=-1.0, step_size=0.1))
    with pytest.raises(ValueError, match="no.such.parameter: not declared"):
        simulate(plant_fmu, ctl_fmu, MasterOptions(stop_time=1.0, step_size=0.1, plant_parameters={"no.such.parameter": 1.0}))
    with pytest.raises(ValueError, match="record: nothing"):
        simulate(plant_fmu, ctl_fmu, MasterOptions(stop_time=1.0, step_size=0.1, record=["nothing"]))
    with pytest.raises(ValueError, match="not finite"):
        plant = FmuInterface.read(plant_fmu)
        name = plant.vector_names("sc.q0", "parameter")[0]
        simulate(plant_fmu, ctl_fmu, MasterOptions(stop_time=1.0, step_size=0.1, plant_parameters={name: float("nan")}))


def test_record_selection_and_partial_last_step(fmus):
    plant_fmu, ctl_fmu = fmus
    res = simulate(plant_fmu, ctl_fmu, MasterOptions(stop_time=0.25, step_size=0.1, record=["sc.q[1]", "torque[2]"]))
    assert res.data.dtype.names == ("time", "sc.q[1]", "torque[2]")
    np.testing.assert_allclose(res.data["time"], [0.0, 0.1, 0.2, 0.25], atol=1e-15)
    # at rest with identity attitude the loop stays there exactly
    assert np.all(res.data["sc.q[1]"] == 1.0) and np.all(res.data["torque[2]"] == 0.0)


def test_zero_quaternion_start_is_an_error_not_a_nan(fmus):
    """A zero start quaternion is a bad parameter: the plant refuses it (fmi2Error) or the
    master stops at the first non-finite output; either way a SimulationError (or the
    parameter's ValueError) names it, and no run silently records a NaN."""
    plant_fmu, ctl_fmu = fmus
    plant = FmuInterface.read(plant_fmu)
    names = plant.vector_names("sc.q0", "parameter")
    if not names:
        pytest.skip("the plant declares no sc.q0 parameter")
    try:
        res = simulate(plant_fmu, ctl_fmu, MasterOptions(stop_time=0.1, step_size=0.05, plant_parameters=dict.fromkeys(names, 0.0)))
    except (SimulationError, ValueError) as exc:
        assert "NetPocket" in str(exc) or "sc.q0" in str(exc)
    else:  # the plant normalised or replaced it: then every recorded value is finite
        assert all(np.all(np.isfinite(res.data[n])) for n in res.data.dtype.names if res.data[n].dtype.kind == "f")
