"""The capture itself, judged as a user of the paper would: the escape and the spin scenarios,
20 s each, through fmpy with the AttitudeController FMU in its hybrid mode (5), at the
scenarios' (default) mesh. Each run must be the paper's capture (docs/capture.md):

- a net-target collision during the closure (0-10 s) whose force stays bounded;
- from 10 s to 20 s the target's centre inside the closed pocket, net contact in at least half
  of the tow's samples, its displacement along y within 15 % of the spacecraft's;
- no strike on the spacecraft (any target-face force below 100 N) and the net-target force
  below the paper's 100 N while towing;
- the one-word verdict ``captured`` (docs/outcome.md).

The bounds are the paper's (100 N) and the issue's (half the tow samples, 15 %); none comes
from what the code produces."""

from __future__ import annotations

import math

import numpy as np
import pytest

from netpocket_sim.capture import run_capture
from netpocket_sim.interface import FmuInterface
from netpocket_sim.scenarios import load_scenario

PAPER_FORCE_BOUND_N = 100.0  # the paper: tow collision force below 100 N
CONTACT_FRACTION = 0.5
DY_TOLERANCE = 0.15


@pytest.fixture(scope="module", params=["escape", "spin"])
def capture(request, plant_fmu, controller_fmu):
    scenario = load_scenario(request.param)
    ctl = FmuInterface.read(controller_fmu)
    assert int(scenario.controller.get("mode", ctl.start_value("mode"))) == 5, "the hybrid controller"
    run = run_capture(plant_fmu, controller_fmu, scenario)
    print(f"{request.param}: {run.wall_time:.0f} s wall, verdict {run.metrics['verdict']}")
    return request.param, run


@pytest.mark.long
def test_the_target_is_caught_held_and_towed(capture):
    name, run = capture
    m = run.metrics
    assert run.result.status == "completed", (name, run.result.message)
    assert run.result.last_time == pytest.approx(20.0)
    # a collision during the closure, bounded
    assert m["closure_first_contact_s"] < 10.0, name
    # the tow: inside the pocket, held, moving with the spacecraft
    assert m["tow_inside_pocket"] is True, (name, m["tow_pocket_margin_m"])
    assert m["tow_contact_fraction"] >= CONTACT_FRACTION, (name, m["tow_contact_fraction"])
    assert abs(m["tow_dy_ratio"] - 1.0) <= DY_TOLERANCE, (name, m["tow_dy_target_m"], m["tow_dy_sc_m"])
    # no strike on the spacecraft, a gentle tow
    assert m["face_force_peak_N"] < PAPER_FORCE_BOUND_N, (name, m["face_force_peak_N"])
    assert m["tow_net_force_peak_N"] < PAPER_FORCE_BOUND_N, (name, m["tow_net_force_peak_N"])
    assert m["force_peaks_from"] == "internal steps"  # the peaks, not samples that could miss one
    assert m["verdict"] == "captured", name
    # the jitter metrics exist and are finite (reported, met or not: docs/capture.md)
    for key in ("pos_jitter_m.y", "att_jitter_deg.x"):
        assert math.isfinite(m[key]), key


@pytest.mark.long
def test_the_held_target_stays_deep_in_the_pocket(capture):
    """Through the tow the target's centre stays between the root ring plane and the rod tips,
    closer to its start depth than to either (the net holds it where it was caught; a target
    squeezed out or drifting to the face would cross half the way)."""
    name, run = capture
    col = run.result.column
    # the plant's pocket outputs are the spacecraft-body-frame position of the target:
    # p = R(q)^T (r_t - r_sc), depth = -p_y - y_root (1 m), radial = |(p_x, p_z)|
    q = np.column_stack([col(f"sc.q[{i}]") for i in (1, 2, 3, 4)])
    d = np.column_stack([col(f"target.r[{i}]") - col(f"sc.r[{i}]") for i in (1, 2, 3)])
    q0, qv = q[:, :1], q[:, 1:]
    p = d * (q0**2 - (qv * qv).sum(1, keepdims=True)) + 2 * qv * (qv * d).sum(1, keepdims=True) - 2 * q0 * np.cross(qv, d)
    np.testing.assert_allclose(col("target.depth"), -p[:, 1] - 1.0, atol=1e-9)
    np.testing.assert_allclose(col("target.radial"), np.hypot(p[:, 0], p[:, 2]), atol=1e-9)
    depth_all = col("target.depth")
    depth = depth_all[run.result.column("phase") >= 1]
    start = float(depth_all[0])
    tip = run.metrics["pocket_depth_closed_m"]
    assert np.all(depth > start / 2) and np.all(depth < (start + tip) / 2), (name, depth.min(), depth.max())
