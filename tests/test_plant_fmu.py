"""NetPocket, the whole plant, through fmpy (issue 6), with a simple PD loop written here.

Runs on the coarse 2 m mesh (the plant's fast mode). Checks: the README's fmpy example works
as printed; total linear momentum changes by exactly the input impulse, with and without
contact; the spin scenario runs and friction takes spin out of the target; FMU state
save/restore mid-capture is bit-identical; bad parameters are refused naming the variable.
The capture and tow themselves are judged in test_capture.py, at the default mesh."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from conftest import ROOT, LogCapture, value_references

COARSE = {"net.n_around": 3, "net.n_along": 6}  # elements per module: 2 m elements
SYSTEM_OUTPUTS = (
    [f"sc.q[{i}]" for i in range(1, 5)] + [f"target.q[{i}]" for i in range(1, 5)]
    + [f"{b}[{i}]" for b in ("sc.w", "sc.r", "sc.v", "target.w", "target.r", "target.v",
                             "contact.force", "contact.torque_est", "net.force_on_sc",
                             "net.torque_on_sc", "momentum.linear", "momentum.angular")
       for i in (1, 2, 3)]
    + ["contact.force_norm", "contact.max_penetration"]
)


def _md(plant_dir):
    return read_model_description(str(plant_dir))


def _start(plant_dir, name):
    v = next(v for v in _md(plant_dir).modelVariables if v.name == name)
    return float(v.start)


def coarse(plant_dir) -> dict:
    """The mesh parameter the plant declares, set to its coarse (2 m) mode."""
    names = {v.name for v in _md(plant_dir).modelVariables}
    assert set(COARSE) <= names, sorted(n for n in names if n.startswith("net."))
    return dict(COARSE)


class Plant:
    """One NetPocket instance in step mode, driven by a PD loop (or fixed inputs)."""

    def __init__(self, plant_dir, params: dict | None = None, name="plant", log=None):
        self.dir = plant_dir
        self.vr = value_references(plant_dir)
        md = _md(plant_dir)
        self.types = {v.name: v.type for v in md.modelVariables}
        self.log = log or LogCapture()
        self.s = FMU2Slave(guid=md.guid, unzipDirectory=str(plant_dir),
                           modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.s.instantiate(callbacks=self.log.callbacks, loggingOn=False)
        self.s.setupExperiment(startTime=0.0)
        for k, v in (params or {}).items():
            self.set(k, v)
        self.s.enterInitializationMode()
        self.s.exitInitializationMode()
        self.t = 0.0

    def set(self, name, value):
        kind = self.types[name]
        if kind == "Real":
            self.s.setReal([self.vr[name]], [float(value)])
        elif kind == "Integer":
            self.s.setInteger([self.vr[name]], [int(value)])
        elif kind == "Boolean":
            self.s.setBoolean([self.vr[name]], [bool(value)])
        else:
            self.s.setString([self.vr[name]], [str(value)])

    def get(self, names):
        return np.array(self.s.getReal([self.vr[n] for n in names]))

    def vec(self, base, n=3):
        return self.get([f"{base}[{i}]" for i in range(1, n + 1)])

    def integer(self, name):
        return self.s.getInteger([self.vr[name]])[0]

    def apply(self, force, torque):
        self.s.setReal([self.vr[f"force[{i}]"] for i in (1, 2, 3)], list(map(float, force)))
        self.s.setReal([self.vr[f"torque[{i}]"] for i in (1, 2, 3)], list(map(float, torque)))

    def step(self, h):
        self.s.doStep(self.t, h)
        self.t = round(self.t + h, 12)

    def free(self):
        self.s.terminate()
        self.s.freeInstance()


class PdLoop:
    """Attitude PD (natural frequency 1 rad/s, critically damped, per principal axis) and a
    position PD holding the spacecraft at the origin (gains from the mass of spacecraft + net
    + target). The capture and the tow under the AttitudeController are in test_capture.py."""

    def __init__(self, plant: Plant):
        self.j = np.array([_start(plant.dir, f"sc.inertia[{i}]") for i in (1, 2, 3)])
        m = _start(plant.dir, "sc.mass") + _start(plant.dir, "target.mass") + 25.0
        self.m, self.kp, self.kd = m, 0.25 * m, 1.0 * m   # wn = 0.5 rad/s, zeta = 1

    def __call__(self, p: Plant, t: float):
        q, w = p.vec("sc.q", 4), p.vec("sc.w")
        sign = 1.0 if q[0] >= 0 else -1.0
        torque = -2 * self.j * sign * q[1:] - 2 * self.j * w   # u = -Kp q_v - Kd w
        force = -self.kp * p.vec("sc.r") - self.kd * p.vec("sc.v")
        return force, torque


def run(plant: Plant, stop: float, h: float = 0.05, loop=None, force=None, torque=None):
    """Advance to `stop`; record SYSTEM_OUTPUTS, contact points and inputs at every step."""
    rows, points, inputs = [], [], []
    while plant.t < stop - 1e-9:
        f, tq = loop(plant, plant.t) if loop else (force, torque)
        plant.apply(f, tq)
        plant.step(h)
        rows.append([plant.t, *plant.get(SYSTEM_OUTPUTS)])
        points.append(plant.integer("contact.points"))
        inputs.append((np.array(f), np.array(tq)))
    data = np.array(rows)
    col = {n: data[:, i + 1] for i, n in enumerate(SYSTEM_OUTPUTS)}
    col["time"] = data[:, 0]
    col["contact.points"] = np.array(points)
    return col, inputs


def test_readme_fmpy_example_runs_as_printed(plant_fmu):
    readme = (ROOT / "README.md").read_text()
    block = re.search(r"```python\n(.*?)```", readme, re.S).group(1)
    import os
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        exec(compile(block, "README.md", "exec"), {})
    finally:
        os.chdir(cwd)


@pytest.mark.parametrize("contact", [False, True])
def test_total_linear_momentum_changes_by_the_input_impulse(plant_dir, contact):
    """Constant input force and torque on the spacecraft. Without contact the target drifts
    freely; with contact it starts 0.35 m from a panel moving towards it at 0.5 m/s."""
    params = dict(coarse(plant_dir))
    if contact:
        params.update({"target.r0[1]": 4.5, "target.v0[1]": 0.5})
    p = Plant(plant_dir, params)
    force, torque = np.array([30.0, -20.0, 50.0]), np.array([5.0, -3.0, 2.0])
    p0 = p.vec("momentum.linear")
    out, _ = run(p, 1.5, h=0.05, force=force, torque=torque)
    p.free()
    dp = np.array([out[f"momentum.linear[{i}]"][-1] for i in (1, 2, 3)]) - p0
    impulse = force * out["time"][-1]
    assert np.allclose(dp, impulse, rtol=1e-6, atol=1e-6 * np.abs(impulse).max()), (dp, impulse)
    if contact:
        assert out["contact.points"].max() > 0, "the target must reach the panel"


def test_spin_scenario_runs_and_keeps_the_free_target_spin(plant_dir):
    """The paper's spinning target (2 deg/s about y), 2 s of closing under the PD loop:
    before contact the target is a torque-free sphere, so its spin stays exactly w0."""
    w0 = math.radians(2.0)
    p = Plant(plant_dir, {**coarse(plant_dir), "target.w0[2]": w0})
    out, _ = run(p, 2.0, loop=PdLoop(p))
    p.free()
    for name in SYSTEM_OUTPUTS:
        assert np.all(np.isfinite(out[name])), name
    assert out["contact.points"].max() == 0
    assert np.abs(out["target.w[2]"] - w0).max() < 1e-12
    assert np.abs(out["target.w[1]"]).max() < 1e-12 and np.abs(out["target.w[3]"]).max() < 1e-12


def _spin_after_panel_contact(plant_dir, friction: float):
    """The spinning sphere started 2 cm from the +x panel, moving into it at 0.2 m/s; no
    input; 0.5 s (the rods have barely moved)."""
    face = 7.552 * math.cos(math.pi / 8)  # inradius of the root octagon, m
    radius = _start(plant_dir, "target.radius")
    p = Plant(plant_dir, {**coarse(plant_dir), "target.r0[1]": face - radius - 0.02,
                          "target.r0[2]": -7.0, "target.v0[1]": 0.2, "target.v0[2]": 0.0,
                          "target.w0[2]": math.radians(2.0), "contact.friction": friction})
    out, _ = run(p, 0.5, force=np.zeros(3), torque=np.zeros(3))
    p.free()
    return out["target.w[2]"][-1], out["contact.points"].max()


def test_friction_and_only_friction_takes_spin_out_of_the_target(plant_dir):
    w0 = math.radians(2.0)
    w_free, n_free = _spin_after_panel_contact(plant_dir, 0.0)
    w_fric, n_fric = _spin_after_panel_contact(plant_dir, 0.25)
    assert n_free > 0 and n_fric > 0, "the target must touch the panel"
    assert abs(w_free - w0) < 1e-9, w_free - w0
    assert 0.0 < w_fric < (1 - 1e-3) * w0, (w_fric, w0)


def test_state_saved_mid_capture_resumes_bit_identically(plant_dir):
    params = {**coarse(plant_dir), "target.r0[1]": 4.5, "target.v0[1]": 0.5}
    force, torque = np.array([10.0, 0.0, -5.0]), np.array([1.0, 2.0, -1.0])
    p = Plant(plant_dir, params)
    run(p, 0.8, force=force, torque=torque)
    state = p.s.getFMUstate()
    first, _ = run(p, 1.2, force=force, torque=torque)
    p.s.setFMUstate(state)
    p.t = 0.8
    again, _ = run(p, 1.2, force=force, torque=torque)
    blob = p.s.serializeFMUstate(state)
    other = Plant(plant_dir, params, name="other")
    other.s.setFMUstate(other.s.deSerializeFMUstate(blob))
    other.t = 0.8
    third, _ = run(other, 1.2, force=force, torque=torque)
    assert first["contact.points"].max() > 0, "the saved state must be mid-contact"
    for name in SYSTEM_OUTPUTS:
        assert np.array_equal(first[name], again[name]), name
        assert np.array_equal(first[name], third[name]), name
    p.s.freeFMUstate(state)
    p.free()
    other.free()


BAD_PARAMETERS = [
    ("sc.mass", -1.0),
    ("target.mass", 0.0),
    ("contact.stiffness", -5.0),
    ("net.n_around", 0),
    ("target.radius", 9.0),   # larger than the pocket
    ("sc.inertia[2]", float("nan")),
]


@pytest.mark.parametrize("name,value", BAD_PARAMETERS)
def test_bad_parameter_is_refused_naming_it(plant_dir, name, value):
    log = LogCapture()
    with pytest.raises(FMICallException):
        Plant(plant_dir, {**coarse(plant_dir), name: value}, log=log)
    errors = [r["message"] for r in log.records if r["status"] >= 3]
    assert any(name in (m or "") for m in errors), errors


def test_nan_input_is_refused_at_the_step_naming_it(plant_dir):
    log = LogCapture()
    p = Plant(plant_dir, coarse(plant_dir), log=log)
    with pytest.raises(FMICallException):   # refused when set, or at the latest at the step
        p.apply([0.0, float("nan"), 0.0], [0.0, 0.0, 0.0])
        p.step(0.05)
    assert any("force[2]" in (r["message"] or "") for r in log.records if r["status"] >= 3)
    p.s.freeInstance()
