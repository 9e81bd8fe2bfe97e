"""AttitudeController through fmpy (issue 3): every mode runs, and the two FMI interfaces
(model exchange integrated by CVode, co-simulation with its internal sub-steps) give the same
trajectories for the same inputs."""

from __future__ import annotations

import ctypes

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Model, FMU2Slave

from conftest import value_references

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


# ------------------------------------------------------------------ closed loop, ME against CS
#
# Open loop (constant inputs, no plant) the observer winds up without bound in modes 3 and 5: it
# "sees" a rate that no torque ever changes. The interfaces are therefore compared in closed loop,
# against an independent rigid body integrated here (Euler's equations and quaternion kinematics,
# RK4 at 1 ms, the paper's inertia), under a collision torque pulse the feedforward sees 20 % low
# and 20 ms late.

J = np.array([4282.0, 12736.0, 14498.0])  # kg m^2, spacecraft principal inertia (paper, sec. 4)
DT = 1e-3                                  # s, plant integration step
H_COMM = 1e-2                              # s, co-simulation communication step
T_END = 2.5                                # s


def collision_torque(t: float) -> np.ndarray:
    """Half-sine pulse of 50 N m over 0.3 s from t = 0.5 s about a tilted axis (body frame)."""
    if 0.5 <= t <= 0.8:
        return 50.0 * np.sin(np.pi * (t - 0.5) / 0.3) * np.array([0.6, 0.0, 0.8])
    return np.zeros(3)


def torque_estimate(t: float) -> np.ndarray:
    return 0.8 * collision_torque(t - 0.02)


def qmul(a, b):
    return np.array([a[0] * b[0] - a[1:] @ b[1:], *(a[0] * b[1:] + b[0] * a[1:] + np.cross(a[1:], b[1:]))])


def body_rhs(x, u, t):
    q, w = x[:4], x[4:]
    dq = 0.5 * qmul(q, np.array([0.0, *w]))
    dw = (-np.cross(w, J * w) + u + collision_torque(t)) / J
    return np.concatenate([dq, dw])


def rk4(f, x, t, h):
    k1 = f(x, t)
    k2 = f(x + 0.5 * h * k1, t + 0.5 * h)
    k3 = f(x + 0.5 * h * k2, t + 0.5 * h)
    k4 = f(x + h * k3, t + h)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def _controller_vrs(fmu_dir):
    return value_references(fmu_dir)


def _set_inputs(fmu, vrs, x, t):
    names = [f"q[{i}]" for i in range(1, 5)] + [f"w[{i}]" for i in range(1, 4)] + \
        [f"torque_est[{i}]" for i in range(1, 4)]
    fmu.setReal([vrs[n] for n in names], [*x[:4], *x[4:], *torque_estimate(t)])


def _get(fmu, vrs, base):
    return np.array(fmu.getReal([vrs[f"{base}[{i}]"] for i in (1, 2, 3)]))


X0 = np.array([1.0, 0, 0, 0, 0, 0, 0])
N_COMM = int(round(T_END / H_COMM))
SUB = int(round(H_COMM / DT))


def closed_loop_cs(fmu_dir, mode, h_comm=H_COMM):
    """Controller on its co-simulation interface, torque held over each communication step."""
    vrs = _controller_vrs(fmu_dir)
    md = read_model_description(str(fmu_dir))
    c = FMU2Slave(guid=md.guid, unzipDirectory=str(fmu_dir),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="cs")
    c.instantiate()
    c.setupExperiment(startTime=0.0)
    c.setInteger([vrs["mode"]], [mode])
    x = X0.copy()
    _set_inputs(c, vrs, x, 0.0)
    c.enterInitializationMode()
    c.exitInitializationMode()
    n_comm, sub = int(round(T_END / h_comm)), int(round(h_comm / DT))
    err = [_get(c, vrs, "att_err_deg")]
    for k in range(n_comm):
        t = k * h_comm
        _set_inputs(c, vrs, x, t)
        u = _get(c, vrs, "torque")
        c.doStep(t, h_comm)
        for j in range(sub):
            x = rk4(lambda y, s: body_rhs(y, u, s), x, t + j * DT, DT)
        x[:4] /= np.linalg.norm(x[:4])
        _set_inputs(c, vrs, x, t + h_comm)
        err.append(_get(c, vrs, "att_err_deg"))
    c.terminate()
    c.freeInstance()
    return np.array(err)


def closed_loop_me(fmu_dir, mode, h_comm=H_COMM):
    """Controller on its model-exchange interface: plant and observer states integrated
    together by RK4 at 1 ms, torque evaluated at every stage, the time event handled."""
    vrs = _controller_vrs(fmu_dir)
    md = read_model_description(str(fmu_dir))
    m = FMU2Model(guid=md.guid, unzipDirectory=str(fmu_dir),
                  modelIdentifier=md.modelExchange.modelIdentifier, instanceName="me")
    m.instantiate()
    m.setupExperiment(startTime=0.0)
    m.setInteger([vrs["mode"]], [mode])
    n = md.numberOfContinuousStates
    x = X0.copy()
    _set_inputs(m, vrs, x, 0.0)
    m.enterInitializationMode()
    m.exitInitializationMode()

    def update_events():
        needed, _, _, _, defined, t_next = m.newDiscreteStates()
        while needed:
            needed, _, _, _, defined, t_next = m.newDiscreteStates()
        return t_next if defined else np.inf

    buf = (ctypes.c_double * max(n, 1))()

    def get_states():
        m.getContinuousStates(buf, n)
        return np.array(buf[:n])

    def set_states(z):
        buf[:n] = list(z)
        m.setContinuousStates(buf, n)

    def derivatives():
        m.getDerivatives(buf, n)
        return np.array(buf[:n])

    next_event = update_events()
    m.enterContinuousTimeMode()
    z = get_states() if n else np.zeros(0)

    def rhs(y, t):
        m.setTime(t)
        if n:
            set_states(y[7:])
        _set_inputs(m, vrs, y[:7], t)
        dz = derivatives() if n else np.zeros(0)
        u = _get(m, vrs, "torque")
        return np.concatenate([body_rhs(y[:7], u, t), dz])

    y = np.concatenate([x, z])
    err = [_get(m, vrs, "att_err_deg")]
    steps = int(round(T_END / DT))
    for k in range(steps):
        t = k * DT
        y = rk4(rhs, y, t, DT)
        y[:4] /= np.linalg.norm(y[:4])
        t_new = (k + 1) * DT
        m.setTime(t_new)
        if n:
            set_states(y[7:])
        _set_inputs(m, vrs, y[:7], t_new)
        step_event, _ = m.completedIntegratorStep()
        if step_event or t_new >= next_event - 1e-12:
            m.enterEventMode()
            next_event = update_events()
            m.enterContinuousTimeMode()
            if n:
                y[7:] = get_states()
        if (k + 1) % int(round(h_comm / DT)) == 0:
            err.append(_get(m, vrs, "att_err_deg"))
    m.terminate()
    m.freeInstance()
    return np.array(err)


@pytest.mark.parametrize("mode", [1, 5])
def test_closed_loop_model_exchange_matches_co_simulation(controller_dir, mode):
    """The impact response (small-angle attitude error, deg) of the two interfaces differs only
    by the co-simulation's zero-order hold of the torque over a communication step: at 1 ms the
    difference is within 5 % of the peak, and it halves when the step halves (first order in the
    step, as a hold must be; measured 3.4 % at 1 ms and 6.6 % at 2 ms for mode 5, 0.3 % and
    0.6 % for mode 1)."""
    me = closed_loop_me(controller_dir, mode, h_comm=2e-3)
    cs2 = closed_loop_cs(controller_dir, mode, h_comm=2e-3)
    cs1 = closed_loop_cs(controller_dir, mode, h_comm=1e-3)[::2]
    peak = np.abs(me).max()
    assert peak > 0
    d2 = np.abs(cs2 - me).max() / peak
    d1 = np.abs(cs1 - me).max() / peak
    assert d1 <= 0.05, d1
    assert 1.6 <= d2 / d1 <= 2.4, (d1, d2)


def test_hybrid_rejects_the_impact_better_than_standard_smc_through_fmpy(controller_dir):
    smc = np.abs(closed_loop_cs(controller_dir, 1)).max()
    hybrid = np.abs(closed_loop_cs(controller_dir, 5)).max()
    print(f"impact excursion through fmpy: SMC {smc:.3e} deg, hybrid {hybrid:.3e} deg, "
          f"ratio {smc / hybrid:.1f}")
    assert smc >= 10 * hybrid


@pytest.mark.parametrize("mode", [3, 5])
def test_model_exchange_with_cvode_matches_co_simulation(controller_fmu, mode):
    """fmpy's CVode (rtol 1e-9) on the ME interface against the CS interface, same constant
    inputs, 2 s. Open loop the observer ramps (nothing closes the loop on the rate it sees),
    which makes a demanding comparison: the CS interface holds the torque entering the
    observer over a communication step, so the two differ at first order in that step.
    Measured: 12.4 % of the peak at 10 ms, 2.5 % at 2 ms, 1.25 % at 1 ms."""
    def run(h, fmi_type, **kw):
        return simulate_fmu(str(controller_fmu), fmi_type=fmi_type, stop_time=2.0,
                            output_interval=h, start_values={**INPUTS, "mode": mode}, **kw)

    def rel_diff(h):
        cs = run(h, "CoSimulation")
        me = run(h, "ModelExchange", solver="CVode", relative_tolerance=1e-9)
        worst = 0.0
        for name in [f"d_hat[{i}]" for i in (1, 2, 3)] + [f"torque[{i}]" for i in (1, 2, 3)]:
            b = np.interp(cs["time"], me["time"], me[name])
            worst = max(worst, np.abs(cs[name] - b).max() / np.abs(cs[name]).max())
        return worst

    d1, d2 = rel_diff(1e-3), rel_diff(2e-3)
    assert d1 <= 0.02, d1
    assert 1.6 <= d2 / d1 <= 2.4, (d1, d2)
