"""The co-simulation master against a closed form: a bare rigid-body plant (the compiled C
stand-in of ``standins.py``: the real NetPocket plant carries the net, rods and target, so no
closed form holds for it) under the REAL AttitudeController in mode 0 (PD, gains ``pd.Kp``,
``pd.Kd``). A small initial rotation about one principal axis (no gyroscopic coupling) obeys
J th'' = -Kp sin(th / 2) - Kd th' (u = -Kp q_v - Kd w, q_v = sin(th / 2)); linearised, a
second-order system with wn^2 = Kp / (2 J), 2 zeta wn = Kd / J. The master's Gauss-Seidel loop
holds u_k = f(y(t_k)) over each step (zero-order hold), whose exact discrete solution is
Phi = expm(A h) and Gamma = int_0^h expm(A s) ds B. Inertia and gains come from the FMUs'
declared start values (the stand-in's sc.inertia, the controller's pd.Kp and pd.Kd).
The checks of the master's option and parameter errors run on the real FMUs."""

from __future__ import annotations

import math
import pathlib
import re

import numpy as np
import pytest

from netpocket_sim.interface import FmuInterface
from netpocket_sim.master import MasterOptions, SimulationError, communication_points, simulate

PD_MODE = {"mode": 0}
"""The real controller's PD baseline (docs/design/control.md §6): u = -(Kp q_v + Kd w)."""


@pytest.fixture(scope="module")
def fmus(plant_fmu, controller_fmu) -> tuple[pathlib.Path, pathlib.Path]:
    """The real FMUs (dist/)."""
    return plant_fmu, controller_fmu


@pytest.fixture(scope="module")
def pd_fmus(standin_plant, controller_fmu) -> tuple[pathlib.Path, pathlib.Path]:
    """The stand-in rigid body and the real controller (run with :data:`PD_MODE`)."""
    return standin_plant, controller_fmu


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


def _zoh(j: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of J th'' = u: [Phi Gamma; 0 1] = expm([[A, B], [0, 0]] h)."""
    aug = np.zeros((3, 3))
    aug[:2, :2] = [[0.0, 1.0], [0.0, 0.0]]
    aug[1, 2] = 1.0 / j
    e = _expm(aug * h)
    return e[:2, :2], e[:2, 2]


def _pd_setup(plant: FmuInterface, ctl: FmuInterface):
    inertia = _first_vector(plant, ("sc.inertia", "sc.J", "sc.I", "inertia"), 3)
    q0 = _first_vector(plant, ("sc.q0", "sc.q_0"), 4)
    kp = _first_vector(ctl, ("pd.Kp",), 3)
    kd = _first_vector(ctl, ("pd.Kd",), 3)
    j = np.array([float(plant.start_value(n)) for n in inertia])
    return j, q0, np.array([float(ctl.start_value(n)) for n in kp]), np.array([float(ctl.start_value(n)) for n in kd])


@pytest.mark.parametrize("axis", [0, 1])
def test_pd_attitude_decay_matches_second_order_closed_form(pd_fmus, axis):
    plant_fmu, ctl_fmu = pd_fmus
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
        MasterOptions(
            stop_time=stop, step_size=h, plant_parameters=dict(zip(q0_names, q0)), controller_parameters=PD_MODE
        ),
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
    phi, gamma = _zoh(j, h)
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


def test_jacobi_adds_one_step_of_delay(pd_fmus):
    """Jacobi: the plant steps from t_k with the controller output read after the previous
    step, f(y(t_{k-1})) (f(y(t_0)) on the first step, read in initialisation), so the loop is
    the ZOH sampled-data loop with one more step of delay; its exact discrete solution is
    computed independently and the master must match it to the plant integrator's accuracy."""
    plant_fmu, ctl_fmu = pd_fmus
    plant, ctl = FmuInterface.read(plant_fmu), FmuInterface.read(ctl_fmu)
    j_all, q0_names, kp_all, kd_all = _pd_setup(plant, ctl)
    j, kp, kd = j_all[1], kp_all[1], kd_all[1]
    theta0, h = math.radians(0.5), 0.05
    params = dict(zip(q0_names, [math.cos(theta0 / 2), 0.0, math.sin(theta0 / 2), 0.0]))
    opts = dict(stop_time=2.0, step_size=h, plant_parameters=params, controller_parameters=PD_MODE)
    gs = simulate(plant_fmu, ctl_fmu, MasterOptions(**opts))
    jac = simulate(plant_fmu, ctl_fmu, MasterOptions(scheme="jacobi", **opts))
    assert jac.status == gs.status == "completed"
    u_gs, u_j = gs.vector("torque")[:, 1], jac.vector("torque")[:, 1]
    # step 1: Gauss-Seidel applies f(y(t_0)); Jacobi applies the output read at initialisation,
    # which is f(y(t_0)) too (inputs set in initialisation mode); they part from step 2 on.
    assert u_gs[1] == pytest.approx(u_j[1], rel=1e-12)
    assert np.max(np.abs(u_j[1:] - u_gs[1:])) > 0  # the schemes differ (one step of delay)

    phi, gamma = _zoh(j, h)

    def law(x: np.ndarray) -> float:
        return -kp * math.sin(x[0] / 2) - kd * x[1]

    x, u_prev, jac_ref, gs_ref = np.array([theta0, 0.0]), law(np.array([theta0, 0.0])), [theta0], [theta0]
    xg = x.copy()
    for _ in range(len(jac.data) - 1):
        u_now = law(x)
        x = phi @ x + gamma * u_prev  # Jacobi: the output of the previous exchange
        u_prev = u_now
        jac_ref.append(x[0])
        xg = phi @ xg + gamma * law(xg)  # Gauss-Seidel: the output of this step's exchange
        gs_ref.append(xg[0])
    q = jac.vector("sc.q")
    theta_j = 2 * np.arcsin(q[:, 2]) * np.sign(q[:, 0])
    theta_gs = 2 * np.arcsin(gs.vector("sc.q")[:, 2])
    assert np.max(np.abs(theta_j - np.array(jac_ref))) < 1e-4 * theta0
    assert np.max(np.abs(theta_gs - np.array(gs_ref))) < 1e-4 * theta0
    # the delay matters at wn h = 0.1: the two references differ by far more than the tolerance
    assert np.max(np.abs(np.array(jac_ref) - np.array(gs_ref))) > 10 * 1e-4 * theta0
    # the torque recorded at t_{k+1} is the law at the state of t_k in both schemes
    w = jac.vector("sc.w")[:-1, 1]
    np.testing.assert_allclose(u_j[1:], -kp * q[:-1, 2] * np.sign(q[:-1, 0]) - kd * w, rtol=1e-9, atol=1e-9 * kp)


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
    plant = FmuInterface.read(plant_fmu)
    name = next(n for n in plant.parameters if plant.variables[n].type == "Real")
    with pytest.raises(ValueError, match=f"{re.escape(name)}: value nan is not finite"):
        simulate(plant_fmu, ctl_fmu, MasterOptions(stop_time=1.0, step_size=0.1, plant_parameters={name: float("nan")}))
    with pytest.raises(ValueError, match="mode: value 9 is above its maximum 5"):
        simulate(plant_fmu, ctl_fmu, MasterOptions(stop_time=1.0, step_size=0.1, controller_parameters={"mode": 9}))


def test_record_selection_and_partial_last_step(pd_fmus):
    """The rigid body at rest at the identity under the real controller's default law (the
    paper's hybrid, mode 5): the loop stays there exactly."""
    plant_fmu, ctl_fmu = pd_fmus
    res = simulate(plant_fmu, ctl_fmu, MasterOptions(stop_time=0.25, step_size=0.1, record=["sc.q[1]", "torque[2]"]))
    assert res.data.dtype.names == ("time", "sc.q[1]", "torque[2]")
    np.testing.assert_allclose(res.data["time"], [0.0, 0.1, 0.2, 0.25], atol=1e-15)
    assert np.all(res.data["sc.q[1]"] == 1.0) and np.all(res.data["torque[2]"] == 0.0)


def test_zero_quaternion_start_is_refused_by_the_controller_not_a_nan(pd_fmus):
    """A zero start quaternion of the rigid body reaches the real controller in its
    initialisation mode; it refuses it (fmi2Error naming q and the norm), the master raises a
    SimulationError naming the controller and the call, and no run records a NaN."""
    plant_fmu, ctl_fmu = pd_fmus
    names = FmuInterface.read(plant_fmu).vector_names("sc.q0", "parameter")
    assert len(names) == 4
    with pytest.raises(SimulationError) as info:
        simulate(plant_fmu, ctl_fmu, MasterOptions(stop_time=0.1, step_size=0.05, plant_parameters=dict.fromkeys(names, 0.0)))
    msg = str(info.value)
    assert "AttitudeController: fmi2ExitInitializationMode at t = 0 s" in msg
    assert "q: quaternion norm 0 is not close to 1" in msg
