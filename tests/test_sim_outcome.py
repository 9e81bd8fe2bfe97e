"""The capture outcome (docs/outcome.md) on synthetic signals: the pocket's closed forms, each
verdict, each threshold on both sides, the precedence of the verdicts, the stand-in signals of
a plant without the outcome outputs, and the outcome in the metrics table and JSON."""

from __future__ import annotations

import json
import math
import pathlib

import numpy as np
import pytest

from netpocket_sim import outcome as oc
from netpocket_sim.interface import FmuInterface, Variable

POCKET = oc.PocketGeometry()
R = 5.78 / (2 * math.sin(math.pi / 8))  # circumradius of the root ring, 7.552 m
C8 = math.cos(math.pi / 8)
DEPTH_CLOSED = math.sqrt(12.0**2 - (R - 0.6) ** 2)  # 9.781 m


def quintic(t: np.ndarray, t0: float, duration: float, distance: float) -> np.ndarray:
    tau = np.clip((t - t0) / duration, 0.0, 1.0)
    return distance * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)


def record(n: int = 2000, dt: float = 0.01, t_tow: float = 10.0, **columns: np.ndarray) -> np.ndarray:
    """A recorded run (time, phase and the given columns, float unless named phase/points)."""
    t = np.arange(n) * dt
    dtype = [("time", np.float64), ("phase", np.int32)] + [
        (name, np.int32 if name == "contact.points" else np.float64) for name in columns
    ]
    data = np.zeros(n, dtype=dtype)
    data["time"] = t
    data["phase"] = (t >= t_tow - 1e-9).astype(np.int32)
    for name, values in columns.items():
        data[name] = values
    return data


def captured_columns(n: int = 2000, dt: float = 0.01) -> dict[str, np.ndarray]:
    """A clean capture: contact from 3 s, a 400 N closure peak at 4 s decaying with a 0.5 s
    time constant, 40 N while towing, no face force; the target 7 m deep and 0.1 m off the axis
    follows the spacecraft's 1 m quintic tow along y exactly."""
    t = np.arange(n) * dt
    y_sc = quintic(t, 10.0, 10.0, 1.0)
    force = np.where(t < 3.0, 0.0, np.where(t < 4.0, 400.0 * (t - 3.0), 400.0 * np.exp(-(t - 4.0) / 0.5)))
    force = np.where(t >= 10.0, 40.0, force)
    return {
        "contact.points": np.where(t >= 3.0, 5, 0),
        "contact.force_peak": force,
        "contact.face_force_peak": np.zeros(n),
        "sc.r[2]": y_sc,
        "target.r[2]": y_sc - 8.0,
        "target.depth": np.full(n, 7.0),
        "target.radial": np.full(n, 0.1),
    }


def verdict_of(**changes: np.ndarray) -> str:
    cols = captured_columns()
    cols.update(changes)
    return oc.outcome_metrics(record(**cols))["verdict"]


T = np.arange(2000) * 0.01
TOW = T >= 10.0 - 1e-9


# -- the pocket ---------------------------------------------------------------------------


def test_pocket_geometry_closed_forms():
    assert POCKET.circumradius == pytest.approx(R, rel=1e-15)
    assert POCKET.inradius == pytest.approx(R * C8, rel=1e-15) == pytest.approx(6.977, abs=5e-4)
    assert POCKET.depth_closed == pytest.approx(DEPTH_CLOSED, rel=1e-14) == pytest.approx(9.78, abs=5e-3)
    assert math.degrees(POCKET.theta_close) == pytest.approx(35.4, abs=0.05)
    # linear from the ring's inradius at depth 0 to the tips' r_tip cos(22.5 deg)
    assert POCKET.inner_radius(0.0) == pytest.approx(R * C8, rel=1e-15)
    assert POCKET.inner_radius(DEPTH_CLOSED) == pytest.approx(0.6 * C8, rel=1e-12)
    mid = POCKET.inner_radius(DEPTH_CLOSED / 2)
    assert mid == pytest.approx((R * C8 + 0.6 * C8) / 2, rel=1e-12)
    # the rods' schedule: open (a cylinder of the inradius down to L) at 0, closed from t_close
    assert POCKET.rod_angle(0.0) == 0.0 and POCKET.rod_angle(10.0) == pytest.approx(POCKET.theta_close, rel=1e-15)
    assert POCKET.rod_angle(15.0) == pytest.approx(POCKET.theta_close, rel=1e-15)
    assert POCKET.tip_depth(0.0) == 12.0 and POCKET.inner_radius(11.0, 0.0) == pytest.approx(R * C8, rel=1e-15)
    with pytest.raises(ValueError, match="r_tip_closed must lie"):
        oc.PocketGeometry(r_tip_closed=8.0)
    with pytest.raises(ValueError, match="cannot reach"):
        oc.PocketGeometry(rod_length=6.0)


def _interface(starts: dict[str, str]) -> FmuInterface:
    variables = {
        n: Variable(n, i, "Real", "parameter", "fixed", s, "m", None, None, None) for i, (n, s) in enumerate(starts.items())
    }
    return FmuInterface(pathlib.Path("NetPocket.fmu"), "NetPocket", "NetPocket", "{0}", variables, 0.01, 20.0)


def test_pocket_geometry_for_takes_the_run_s_parameters_then_the_plant_s_starts():
    plant = _interface({"ring.side": "6.0", "rod.length": "13.0", "rod.r_tip_closed": "0.5", "rod.t_close": "8.0"})
    g = oc.pocket_geometry_for(plant, {"rod.length": 12.5})
    assert (g.ring_side, g.rod_length, g.r_tip_closed, g.t_close, g.y_root) == (6.0, 12.5, 0.5, 8.0, 1.0)
    assert oc.pocket_geometry_for(None, {}) == POCKET


# -- the verdicts -------------------------------------------------------------------------


def test_a_clean_capture_is_captured_with_its_figures():
    out = oc.outcome_metrics(record(**captured_columns()))
    assert out["verdict"] == "captured"
    assert next(iter(out)) == "verdict"
    assert out["closure_first_contact_s"] == pytest.approx(3.0)
    assert out["closure_force_peak_N"] == pytest.approx(400.0)
    # the last closure second, [9, 10) s: 400 exp(-5 / 0.5) N at 9.00 s
    assert out["closure_last_s_force_peak_N"] == pytest.approx(400.0 * math.exp(-10.0), rel=1e-9)
    assert out["closure_force_decayed"] is True
    assert out["tow_contact_fraction"] == 1.0
    assert out["tow_net_force_peak_N"] == 40.0 and out["tow_face_force_peak_N"] == 0.0
    assert out["face_force_peak_N"] == 0.0
    # the tow runs over the samples 10.00-19.99 s: both move s(0.999) m
    dy = float(quintic(np.array([19.99]), 10.0, 10.0, 1.0)[0])
    assert out["tow_dy_sc_m"] == pytest.approx(dy) and out["tow_dy_ratio"] == pytest.approx(1.0, rel=1e-12)
    assert out["end_depth_m"] == 7.0 and out["end_radial_m"] == 0.1
    assert out["tow_inside_pocket"] is True and "escape_s" not in out
    # margin: the side wall at 7 m, R cos(pi/8) + (0.6 - R) cos(pi/8) 7 / D - 0.1 (the tips are farther)
    wall = R * C8 + (0.6 - R) * C8 * 7.0 / DEPTH_CLOSED - 0.1
    assert wall < DEPTH_CLOSED - 7.0
    assert out["tow_pocket_margin_m"] == pytest.approx(wall, rel=1e-12)
    assert out["pocket_depth_closed_m"] == pytest.approx(DEPTH_CLOSED, rel=1e-14)
    assert out["force_peaks_from"] == "internal steps"


def test_escaped_on_each_wall_of_the_closed_pocket_and_not_just_inside():
    depth = np.full(len(T), 7.0)
    # the side wall: radial equal to the inner radius at one tow sample is out; just under it is in
    wall = float(POCKET.inner_radius(7.0))
    radial = np.full(len(T), 0.1)
    radial[1500] = wall
    cols = captured_columns()
    out = oc.outcome_metrics(record(**{**cols, "target.radial": radial}))
    assert out["verdict"] == "escaped" and out["tow_inside_pocket"] is False
    assert out["escape_s"] == pytest.approx(15.0) and out["tow_pocket_margin_m"] == pytest.approx(0.0, abs=1e-12)
    radial[1500] = np.nextafter(wall, 0.0)
    assert verdict_of(**{"target.radial": radial}) == "captured"
    # the root ring plane (depth 0) and the tips' depth are out; just inside them is in
    for boundary, inside in ((0.0, 1e-9), (DEPTH_CLOSED, DEPTH_CLOSED - 1e-9)):
        d = depth.copy()
        d[1200] = boundary
        r = np.full(len(T), 0.1)
        r[1200] = 0.0  # on the axis: only the depth decides
        assert verdict_of(**{"target.depth": d, "target.radial": r}) == "escaped", boundary
        d[1200] = inside
        assert verdict_of(**{"target.depth": d, "target.radial": r}) == "captured", boundary
    # leaving before the tow does not count (the verdict judges the tow)
    early = radial.copy()
    early[:] = 0.1
    early[500] = 6.0
    assert verdict_of(**{"target.radial": early}) == "captured"


def test_the_tow_is_judged_against_the_rods_shape_at_the_time():
    """A tow before the rods have closed (the quick scenario's 0.8-1.5 s): the sphere at 6.8 m
    depth and 4.797 m off the axis is inside the nearly open pocket, outside the closed one."""
    n = 151
    t = np.arange(n) * 0.01
    cols = {
        "contact.points": np.full(n, 3),
        "contact.force_peak": np.full(n, 20.0),
        "contact.face_force_peak": np.zeros(n),
        "sc.r[2]": quintic(t, 0.8, 0.7, 0.05),
        "target.r[2]": quintic(t, 0.8, 0.7, 0.05) - 7.8,
        "target.depth": np.full(n, 6.8),
        "target.radial": np.full(n, 4.797),
    }
    out = oc.outcome_metrics(record(n=n, t_tow=0.8, **cols))
    assert not POCKET.inside(6.8, 4.797)  # the closed pocket
    assert out["verdict"] == "captured" and out["tow_inside_pocket"] is True
    theta = POCKET.rod_angle(1.5)
    assert out["tow_pocket_margin_m"] == pytest.approx(float(POCKET.inner_radius(6.8, theta)) - 4.797, rel=1e-12)


def test_struck_from_100_N_on_the_face_anywhere_in_the_run():
    face = np.zeros(len(T))
    face[1900] = 100.0
    assert verdict_of(**{"contact.face_force_peak": face}) == "struck"
    face[1900] = np.nextafter(100.0, 0.0)
    assert verdict_of(**{"contact.face_force_peak": face}) == "captured"
    face[:] = 0.0
    face[600] = 150.0  # during the closure
    out = oc.outcome_metrics(record(**{**captured_columns(), "contact.face_force_peak": face}))
    assert out["verdict"] == "struck" and out["face_force_peak_N"] == 150.0 and out["tow_face_force_peak_N"] == 0.0


def test_lost_below_half_the_tow_samples_in_contact():
    # 1000 tow samples: 500 in contact is half (held), 499 is fewer (lost)
    k = np.flatnonzero(TOW)
    assert k.size == 1000
    points = np.where(T >= 3.0, 5, 0)
    points[k[500:]] = 0
    out = oc.outcome_metrics(record(**{**captured_columns(), "contact.points": points}))
    assert out["tow_contact_fraction"] == 0.5 and out["verdict"] == "captured"
    points[k[499]] = 0
    out = oc.outcome_metrics(record(**{**captured_columns(), "contact.points": points}))
    assert out["tow_contact_fraction"] == 0.499 and out["verdict"] == "lost"


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_lost_when_the_target_does_not_follow_the_tow_within_15_percent(sign):
    y_sc = quintic(T, 10.0, 10.0, 1.0)
    for excess, verdict in ((-1e-6, "captured"), (1e-6, "lost")):
        factor = 1.0 + sign * (oc.DY_RATIO_TOLERANCE + excess)
        out = oc.outcome_metrics(record(**{**captured_columns(), "target.r[2]": factor * y_sc - 8.0}))
        assert out["tow_dy_ratio"] == pytest.approx(factor, rel=1e-12)
        assert out["verdict"] == verdict, (sign, excess)


def test_the_ratio_rule_waits_for_a_tow_of_at_least_a_millimetre():
    still = np.full(len(T), -8.0)
    for distance, verdict in ((0.5e-3, "captured"), (2e-3, "lost")):
        y_sc = quintic(T, 10.0, 10.0, distance)
        out = oc.outcome_metrics(record(**{**captured_columns(), "sc.r[2]": y_sc, "target.r[2]": still}))
        assert out["verdict"] == verdict, distance
        assert ("tow_dy_ratio" in out) == (distance > oc.MIN_TOW_DISPLACEMENT_M)


def test_precedence_escaped_then_struck_then_lost():
    radial = np.full(len(T), 0.1)
    radial[-1] = 6.0
    face = np.zeros(len(T))
    face[-1] = 500.0
    points = np.zeros(len(T), dtype=int)
    assert verdict_of(**{"target.radial": radial, "contact.face_force_peak": face, "contact.points": points}) == "escaped"
    assert verdict_of(**{"contact.face_force_peak": face, "contact.points": points}) == "struck"
    assert verdict_of(**{"contact.points": points}) == "lost"
    assert oc.decide(True, 0.0, 1.0, None) == "captured"
    assert oc.VERDICTS == ("escaped", "struck", "lost", "captured")


def test_the_closure_force_decays_below_10_percent_of_its_peak_in_the_last_second():
    base = captured_columns()
    force = base["contact.force_peak"].copy()
    last = (T >= 9.0 - 1e-9) & (T < 10.0 - 1e-9)
    force[last] = 40.0  # exactly 10 % of the 400 N peak: not decayed
    out = oc.outcome_metrics(record(**{**base, "contact.force_peak": force}))
    assert out["closure_last_s_force_peak_N"] == 40.0 and out["closure_force_decayed"] is False
    force[last] = np.nextafter(40.0, 0.0)
    assert oc.outcome_metrics(record(**{**base, "contact.force_peak": force}))["closure_force_decayed"] is True
    # the decay does not enter the verdict
    force[last] = 300.0
    out = oc.outcome_metrics(record(**{**base, "contact.force_peak": force}))
    assert out["closure_force_decayed"] is False and out["verdict"] == "captured"
    # no contact in the closure: nothing to decay, no first contact
    quiet = np.where(T >= 10.0 - 1e-9, 40.0, 0.0)
    out = oc.outcome_metrics(record(**{**base, "contact.force_peak": quiet, "contact.points": np.where(TOW, 5, 0)}))
    assert out["closure_force_decayed"] is True and "closure_first_contact_s" not in out


def test_the_capture_collision_decay_time_is_the_start_of_the_first_half_second_below_10_percent():
    # the clean capture: 400 exp(-(t - 4) / 0.5) N falls below 40 N after 0.5 ln 10 = 1.151 s;
    # the 10 ms samples hold the peak of their interval, so the span starts at the last sample
    # at or above 40 N, 5.15 s
    out = oc.outcome_metrics(record(**captured_columns()))
    assert out["collision_peak_s"] == pytest.approx(4.0)
    assert out["collision_decay_s"] == pytest.approx(1.15, abs=1e-9)
    # bounces: 0.4 s gaps do not count, the first 0.5 s gap does (from 6.0 s)
    base = captured_columns()
    force = np.where(T < 10.0 - 1e-9, 0.0, 40.0)
    force[(T > 3.999) & (T < 4.001)] = 100.0
    for t0 in (4.4, 5.0, 5.6):
        force[(T > t0 - 1e-9) & (T < t0 + 0.2 - 1e-9)] = 50.0
    out = oc.outcome_metrics(record(**{**base, "contact.force_peak": force}))
    assert out["collision_peak_s"] == pytest.approx(4.0)
    assert out["collision_decay_s"] == pytest.approx(5.79 - 4.0, abs=1e-9)
    # a force that never falls below 10 % of the peak: no decay time
    out = oc.outcome_metrics(record(**{**base, "contact.force_peak": np.maximum(base["contact.force_peak"], 41.0)}))
    assert "collision_decay_s" not in out


def test_a_run_that_ends_before_the_tow_has_no_verdict():
    cols = {k: v[:800] for k, v in captured_columns().items()}
    out = oc.outcome_metrics(record(n=800, **cols))
    assert "verdict" not in out and "closure_force_decayed" not in out and "tow_contact_fraction" not in out
    assert out["closure_first_contact_s"] == pytest.approx(3.0) and out["closure_force_peak_N"] == pytest.approx(400.0)


# -- stand-in signals of a plant without the outcome outputs -------------------------------


def test_depth_radial_and_relative_velocity_from_positions_and_attitude():
    """Without target.depth / target.radial / target.v_rel: p = R(q)^T (r_t - r_sc), depth
    -p_y - y_root, radial |(p_x, p_z)|, v_rel = R(q)^T (v_t - v_sc). The spacecraft turned 30
    deg about x with a target placed at a known body-frame point."""
    n = 2000
    a = math.radians(30.0)
    q = np.tile([math.cos(a / 2), math.sin(a / 2), 0.0, 0.0], (n, 1))
    rot = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    p_body = np.array([0.3, -8.0, -0.4])  # depth 7 m, radial 0.5 m
    r_sc = np.array([1.0, 2.0, 3.0])
    r_t = r_sc + rot @ p_body
    v_body = np.array([0.01, -0.02, 0.03])
    cols = {k: v for k, v in captured_columns().items() if not k.startswith("target.")}
    cols.pop("sc.r[2]")
    for i in range(4):
        cols[f"sc.q[{i + 1}]"] = q[:, i]
    for i in range(3):
        cols[f"sc.r[{i + 1}]"] = np.full(n, r_sc[i])
        cols[f"target.r[{i + 1}]"] = np.full(n, r_t[i])
        cols[f"sc.v[{i + 1}]"] = np.zeros(n)
        cols[f"target.v[{i + 1}]"] = np.full(n, (rot @ v_body)[i])
    data = record(**cols)
    depth, radial = oc.pocket_coordinates(data, POCKET)
    np.testing.assert_allclose(depth, 7.0, rtol=1e-14)
    np.testing.assert_allclose(radial, 0.5, rtol=1e-14)
    np.testing.assert_allclose(oc.relative_velocity(data), np.tile(v_body, (n, 1)), rtol=0, atol=1e-15)
    out = oc.outcome_metrics(data)
    assert out["end_depth_m"] == pytest.approx(7.0) and out["end_v_rel_mps"] == pytest.approx(np.linalg.norm(v_body))
    # the plant's own outputs take precedence over the stand-ins
    with_outputs = record(**cols, **{"target.depth": np.full(n, 5.0), "target.radial": np.full(n, 1.0)})
    assert oc.outcome_metrics(with_outputs)["end_depth_m"] == 5.0


def test_sampled_forces_stand_in_for_the_peaks_and_say_so():
    cols = captured_columns()
    cols["contact.force_norm"] = cols.pop("contact.force_peak")
    cols["contact.face_force"] = cols.pop("contact.face_force_peak")
    cols.pop("contact.points")  # contact from force_norm > 0
    out = oc.outcome_metrics(record(**cols))
    assert out["force_peaks_from"] == "samples"
    assert out["verdict"] == "captured" and out["closure_first_contact_s"] == pytest.approx(3.01)
    # without the target's signals there is no verdict (the stand-in rigid-body plant)
    bare = {k: v for k, v in cols.items() if not k.startswith("target.")}
    out = oc.outcome_metrics(record(**bare))
    assert "verdict" not in out and "end_depth_m" not in out and "pocket_depth_closed_m" not in out


# -- in the metrics table and JSON --------------------------------------------------------


def test_run_metrics_table_and_json_carry_the_outcome():
    from netpocket_sim.report import metrics_json, metrics_markdown, run_metrics

    cols = captured_columns()
    q = np.tile([1.0, 0.0, 0.0, 0.0], (len(T), 1))
    for i in range(4):
        cols[f"sc.q[{i + 1}]"] = q[:, i]
    cols["sc.r[1]"] = np.zeros(len(T))
    cols["sc.r[3]"] = np.zeros(len(T))
    cols["contact.force_norm"] = cols["contact.force_peak"]
    values = run_metrics(record(**cols))
    assert values["verdict"] == "captured" and values["tow_inside_pocket"] is True
    md = metrics_markdown(values, "synthetic")
    assert "| capture outcome | value |" in md
    assert f"| {oc.LABELS['verdict']} | captured |" in md
    assert f"| {oc.LABELS['tow_inside_pocket']} | yes |" in md
    assert f"| {oc.LABELS['tow_dy_ratio']} | 1 |" in md
    # the outcome table comes after the other scalars
    assert md.index("| quantity | value |") < md.index("| capture outcome | value |")
    doc = json.loads(metrics_json({**values, "nan_metric": float("nan")}, scenario="synthetic", status="completed"))
    assert doc["scenario"] == "synthetic" and doc["status"] == "completed"
    assert doc["metrics"]["verdict"] == "captured" and doc["metrics"]["tow_inside_pocket"] is True
    assert doc["metrics"]["nan_metric"] is None
    assert doc["metrics"]["end_depth_m"] == 7.0
    # a pocket passed in is the one judged: 8 m rods close with their tips 3.96 m deep, above
    # the 7 m deep target
    short = run_metrics(record(**cols), pocket=oc.PocketGeometry(rod_length=8.0))
    assert short["verdict"] == "escaped"
