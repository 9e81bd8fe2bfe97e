"""The metrics of docs/design/system.md §9 against closed forms on synthetic signals (the reference test reads the
real controller's declared tow and attitude parameters; no simulation)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from netpocket_sim import metrics as m


def axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Quaternions (scalar first) of rotations by ``angle`` (rad) about unit ``axis``."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    half = np.asarray(angle, float)[:, None] / 2
    return np.hstack([np.cos(half), np.sin(half) * axis])


def test_attitude_error_small_angle_and_exact_single_axis():
    # About one body axis, 2 sign(q0) q_i = 2 sin(theta / 2): exact closed form, and ~theta.
    theta = np.radians(np.linspace(-5, 5, 41))
    for i in range(3):
        axis = np.eye(3)[i]
        e = m.attitude_error_deg(axis_angle(axis, theta))
        np.testing.assert_allclose(e[:, i], np.degrees(2 * np.sin(theta / 2)), rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.delete(e, i, axis=1), 0.0, atol=1e-12)
        # small angle: within theta^3 / 24 of the angle itself
        assert np.max(np.abs(np.radians(e[:, i]) - theta)) <= np.max(np.abs(theta)) ** 3 / 24 + 1e-15


def test_attitude_error_sign_flip_and_reference():
    theta = np.radians([3.0])
    q = axis_angle([0, 1, 0], theta)
    # -q is the same attitude: sign(q_e0) makes the error identical
    np.testing.assert_allclose(m.attitude_error_deg(-q), m.attitude_error_deg(q), atol=1e-14)
    # the reference itself gives zero error; a reference rotated by phi gives theta - phi
    np.testing.assert_allclose(m.attitude_error_deg(q, q[0]), 0.0, atol=1e-12)
    phi = np.radians(1.0)
    ref = axis_angle([0, 1, 0], np.array([phi]))[0]
    e = m.attitude_error_deg(q, ref)
    assert e[0, 1] == pytest.approx(math.degrees(2 * math.sin((theta[0] - phi) / 2)), abs=1e-12)


def test_attitude_error_rejects_bad_quaternions():
    with pytest.raises(ValueError, match="q: not a unit quaternion at sample 1"):
        m.attitude_error_deg(np.array([[1, 0, 0, 0], [0.5, 0, 0, 0]], float))
    with pytest.raises(ValueError, match="q: non-finite"):
        m.attitude_error_deg(np.array([[np.nan, 0, 0, 0]]))
    with pytest.raises(ValueError, match="q: must have 4 columns"):
        m.attitude_error_deg(np.zeros((3, 3)))


def test_position_error_and_tow_profile():
    t = np.linspace(0, 20, 20001)
    ref = m.sustained_tow_profile(t, 10.0, 10.0, 1.0, 2.0)
    # at rest before the start, 1 m at start + duration
    assert np.all(ref[t <= 10.0] == 0) and ref[-1] == pytest.approx(1.0, rel=1e-12)
    # held acceleration a0 = d / (0.15 R^2 + R (T - R) / 2 + (T - R)^2 / 2) = 1 / 40.6 m/s^2,
    # half of it at mid-ramp (smoothstep at 1/2); differentiated numerically
    acc = np.gradient(np.gradient(ref, t), t)
    held = (t > 12.1) & (t < 19.9)
    np.testing.assert_allclose(acc[held], 1 / 40.6, rtol=1e-4)
    assert acc[11000] == pytest.approx(0.5 / 40.6, rel=1e-3)
    assert np.all(np.diff(acc[(t > 10.0) & (t < 12.0)]) > -1e-9)  # no overshoot on the ramp
    r = np.column_stack([0 * t, ref + 0.01 * np.sin(t), 0 * t])
    e = m.position_error(r, np.column_stack([0 * t, ref, 0 * t]))
    np.testing.assert_allclose(e[:, 1], 0.01 * np.sin(t), atol=1e-15)
    with pytest.raises(ValueError, match="ramp: must be a positive"):
        m.sustained_tow_profile(t, 10.0, 10.0, 1.0, 0.0)


def test_jitter_amplitude_of_a_sine_is_its_amplitude():
    t = np.linspace(0, 10, 10001)
    e = np.column_stack([0.3 + 2e-3 * np.sin(2 * np.pi * t), -1e-3 * np.cos(4 * np.pi * t), 0 * t])
    j = m.jitter_amplitude(t, e, 2.0, 8.0)
    np.testing.assert_allclose(j, [2e-3, 1e-3, 0.0], rtol=1e-6, atol=1e-15)


def test_windowed_rms_of_sine_plus_offset_and_ramp():
    # 101 samples per period, the window spans one period (101 samples, odd): the moving mean
    # of the sine is exactly 0, of the offset and ramp exactly themselves; RMS = A / sqrt(2).
    period, n = 0.5, 101
    dt = period / n
    t = np.arange(10 * n + n - 1) * dt
    a = 4e-3
    e = np.column_stack([a * np.sin(2 * np.pi * t / period) + 7.0 + 0.2 * t, 0.5 * t - 1.0])
    rms = m.windowed_rms(t, e, period)
    assert rms[0] == pytest.approx(a / math.sqrt(2), rel=1e-9)
    assert rms[1] == pytest.approx(0.0, abs=1e-12)


def test_windowed_rms_rejects_bad_windows():
    t = np.linspace(0, 1, 11)
    e = np.zeros((11, 3))
    with pytest.raises(ValueError, match="window: must be a positive"):
        m.windowed_rms(t, e, -1.0)
    with pytest.raises(ValueError, match="longer than"):
        m.windowed_rms(t, e, 5.0)
    with pytest.raises(ValueError, match="uniform"):
        m.windowed_rms(np.array([0, 0.1, 0.3, 0.4, 0.5]), np.zeros(5), 0.2)
    with pytest.raises(ValueError, match="t: must be strictly increasing"):
        m.jitter_amplitude(np.array([0.0, 0.0, 1.0]), np.zeros(3))


def test_impact_excursion_of_a_damped_step():
    # after contact at t_c the error follows d (1 - exp(-(t - t_c) / tau)) + tiny noise-free
    # wiggle; its excursion over a window W is d (1 - exp(-W / tau)) (monotone rise).
    t = np.linspace(0, 20, 20001)
    contact = (t >= 9.2).astype(float) * 35.0  # contact.force_norm, N
    tc = m.first_contact_time(t, contact)
    assert tc == pytest.approx(9.2, abs=1e-9)
    d, tau, w = 3e-3, 0.7, 2.0
    e = np.where(t >= tc, d * (1 - np.exp(-(t - tc) / tau)), 0.0) + 1e-3
    ex = m.impact_excursion(t, np.column_stack([e, -2 * e]), tc, w)
    np.testing.assert_allclose(ex, [d * (1 - math.exp(-w / tau)), 2 * d * (1 - math.exp(-w / tau))], rtol=1e-12)
    assert m.first_contact_time(t, 0 * t) is None


def test_peak_and_force_stats_closed_forms():
    t = np.linspace(0, 20, 4001)
    e = np.column_stack([np.sin(t), -3 * np.exp(-t), 0 * t])
    np.testing.assert_allclose(m.peak(e), [1.0, 3.0, 0.0], atol=1e-6)
    # force |F| = 50 (1 + sin(2 pi t)) on [10, 20]: mean 50, max 100, RMS 50 sqrt(3/2)
    f = 50 * (1 + np.sin(2 * np.pi * t))
    vec = np.column_stack([f * 0.6, f * 0.8, 0 * t])  # same magnitude as a vector
    for force in (f, vec):
        s = m.force_stats(t, force, 10.0, 20.0)
        assert s.max == pytest.approx(100.0, rel=1e-6)
        assert s.mean == pytest.approx(50.0, rel=1e-3)
        assert s.rms == pytest.approx(50 * math.sqrt(1.5), rel=1e-3)
        assert s.samples == 2001
    with pytest.raises(ValueError, match="window: no sample"):
        m.force_stats(t, f, 30.0, 40.0)


def test_quaternion_product_against_rotation_composition():
    rng = np.random.default_rng(7)
    a = rng.normal(size=(5, 4))
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    b = rng.normal(size=(5, 4))
    b /= np.linalg.norm(b, axis=1, keepdims=True)

    def rot(q):
        q0, q1, q2, q3 = q
        return np.array(
            [
                [1 - 2 * (q2**2 + q3**2), 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)],
                [2 * (q1 * q2 + q0 * q3), 1 - 2 * (q1**2 + q3**2), 2 * (q2 * q3 - q0 * q1)],
                [2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), 1 - 2 * (q1**2 + q2**2)],
            ]
        )

    ab = m.quat_multiply(a, b)
    for k in range(5):
        np.testing.assert_allclose(rot(ab[k]), rot(a[k]) @ rot(b[k]), atol=1e-12)


def _run_record(t: np.ndarray, q: np.ndarray, r: np.ndarray, force: np.ndarray, phase: np.ndarray) -> np.ndarray:
    """A recorded run as the master writes it (time, sc.q[1..4], sc.r[1..3], contact.force_norm, phase)."""
    names = ["time"] + [f"sc.q[{i}]" for i in (1, 2, 3, 4)] + [f"sc.r[{i}]" for i in (1, 2, 3)]
    dtype = [(n, np.float64) for n in names] + [("contact.force_norm", np.float64), ("phase", np.int32)]
    data = np.zeros(len(t), dtype=dtype)
    data["time"] = t
    for i in range(4):
        data[f"sc.q[{i + 1}]"] = q[:, i]
    for i in range(3):
        data[f"sc.r[{i + 1}]"] = r[:, i]
    data["contact.force_norm"] = force
    data["phase"] = phase
    return data


def test_run_metrics_take_errors_against_the_controllers_references(controller_fmu):
    """docs/design/system.md §9: the attitude error from the plant quaternion against the controller's q_d,
    the position error relative to the tow reference r0 + d n s(tau) (n normalised). The
    synthetic spacecraft follows both references exactly except for a known wobble about and
    along y; every other error component must vanish, and the metrics must be the wobble's."""
    from netpocket_sim.interface import FmuInterface
    from netpocket_sim.report import attitude_reference_for, run_metrics, tow_reference_for

    ctl = FmuInterface.read(controller_fmu)
    half = math.radians(30.0) / 2
    q_d = attitude_reference_for(ctl, {"q_d[1]": math.cos(half), "q_d[4]": math.sin(half)})
    np.testing.assert_allclose(q_d, [math.cos(half), 0, 0, math.sin(half)], atol=1e-15)
    np.testing.assert_array_equal(attitude_reference_for(ctl, {}), [1.0, 0.0, 0.0, 0.0])  # start values
    ref = tow_reference_for(ctl, {"tow.direction[1]": 1.0, "tow.r0[1]": 0.1, "tow.r0[3]": -0.2})
    # the rest from the FMU's declared start values (10 s, 10 s, 1 m, 2 s, +y)
    assert (ref.t_start, ref.duration, ref.distance, ref.ramp) == tuple(ctl.start_value(n) for n in ("tow.t_start", "tow.duration", "tow.distance", "tow.ramp"))
    assert ref.direction == (1.0, ctl.start_value("tow.direction[2]"), 0.0) and ref.origin == (0.1, 0.0, -0.2)

    t = np.arange(2001) * 0.01
    a_pos, a_att = 3e-3, math.radians(0.02)
    theta = a_att * np.sin(2 * np.pi * t)  # rotation about body y relative to q_d
    wobble = np.column_stack([np.cos(theta / 2), 0 * t, np.sin(theta / 2), 0 * t])
    q = m.quat_multiply(np.broadcast_to(q_d, wobble.shape), wobble)
    r_ref = ref(t)
    s = m.sustained_tow_profile(t, ref.t_start, ref.duration, ref.distance, ref.ramp)
    np.testing.assert_allclose(r_ref, np.column_stack([0.1 + s / math.sqrt(2), s / math.sqrt(2), -0.2 + 0 * t]), atol=1e-15)
    r = r_ref + np.column_stack([0 * t, a_pos * np.sin(2 * np.pi * t), 0 * t])
    force = np.where(t >= 9.2, 40.0, 0.0)
    phase = (t >= 10.0).astype(np.int32)
    out = run_metrics(_run_record(t, q, r, force, phase), q_ref=q_d, r_ref=ref)

    assert out["t_tow_s"] == 10.0 and out["first_contact_s"] == pytest.approx(9.2, abs=1e-12)
    assert out["att_peak_deg.y"] == pytest.approx(math.degrees(2 * math.sin(a_att / 2)), rel=1e-9)
    assert out["att_jitter_deg.y"] == pytest.approx(math.degrees(2 * math.sin(a_att / 2)), rel=1e-9)
    assert out["pos_peak_m.y"] == pytest.approx(a_pos, rel=1e-9)
    assert out["pos_jitter_m.y"] == pytest.approx(a_pos, rel=1e-9)
    # over whole periods the windowed RMS of a sine is A / sqrt(2) (1 s window = 101 samples)
    assert out["pos_rms_m.y"] == pytest.approx(a_pos / math.sqrt(2), rel=2e-2)
    for k in ("att_peak_deg", "att_jitter_deg", "att_rms_deg", "pos_peak_m", "pos_jitter_m", "pos_rms_m"):
        for axis in "xz":
            assert abs(out[f"{k}.{axis}"]) < 1e-12, (k, axis, out[f"{k}.{axis}"])
    # impact excursion over 2 s after the first contact: the wobble's full swing
    assert out["pos_impact_m.y"] == pytest.approx(abs(a_pos * np.sin(2 * np.pi * t[920:1121]) - a_pos * np.sin(2 * np.pi * 9.2)).max(), rel=1e-9)
    assert out["tow_force_max_N"] == out["tow_force_mean_N"] == 40.0
    # without the references the same run shows the tow itself and the 30 deg offset as error
    raw = run_metrics(_run_record(t, q, r, force, phase))
    assert raw["pos_peak_m.x"] == pytest.approx(0.1 + 1 / math.sqrt(2), rel=1e-9)
    assert raw["att_peak_deg.z"] > 29.0


def test_tow_reference_rejects_bad_values():
    from netpocket_sim.report import TowReference

    with pytest.raises(ValueError, match="tow.direction: must be a finite non-zero"):
        TowReference(direction=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="tow.duration: must be a positive"):
        TowReference(duration=0.0)
    with pytest.raises(ValueError, match="tow.ramp: must be a positive"):
        TowReference(ramp=float("nan"))


def test_face_contact_metrics_report_the_strike_on_the_spacecraft():
    """A recorded contact.face_force (the target on the spacecraft's front face) gives the
    peak and the first strike time; a run without the column reports neither."""
    from numpy.lib import recfunctions as rfn

    from netpocket_sim.report import run_metrics

    t = np.linspace(0.0, 20.0, 2001)
    q = np.tile([1.0, 0.0, 0.0, 0.0], (len(t), 1))
    r = np.zeros((len(t), 3))
    base = _run_record(t, q, r, np.zeros(len(t)), (t >= 10.0).astype(np.int32))
    # a half-sine strike of 6.5 kN over 18.52-18.60 s
    face = np.where((t >= 18.52) & (t <= 18.60), 6500.0 * np.sin(np.pi * (t - 18.52) / 0.08), 0.0)
    face = np.maximum(face, 0.0)
    data = rfn.append_fields(base, "contact.face_force", face, usemask=False)
    out = run_metrics(data)
    assert out["face_force_max_N"] == pytest.approx(face.max(), rel=1e-12)
    assert out["first_face_contact_s"] == pytest.approx(18.53, abs=1e-9)  # 18.52 has sin(0) = 0
    assert "face_force_max_N" not in run_metrics(base)
    assert not any("prestrike" in k for k in run_metrics(base))


def test_prestrike_jitter_leaves_out_the_face_strike_s_shake():
    """The jitter before the face strike: over the tow window up to the last sample before the
    first face contact. A 2 mm wobble along y all through the tow and a 30 mm jolt from the
    strike on: the tow jitter is the jolt's, the pre-strike jitter the wobble's amplitude; with
    no strike it is the tow jitter; with the strike before the tow there is none."""
    from numpy.lib import recfunctions as rfn

    from netpocket_sim.report import run_metrics

    t = np.linspace(0.0, 20.0, 2001)
    q = np.tile([1.0, 0.0, 0.0, 0.0], (len(t), 1))
    r = np.zeros((len(t), 3))
    r[:, 1] = 2e-3 * np.sin(2 * np.pi * t) + np.where(t >= 18.53, 0.03 * np.sin(np.pi * (t - 18.53) / 1.47), 0.0)
    base = _run_record(t, q, r, np.zeros(len(t)), (t >= 10.0).astype(np.int32))
    face = np.where((t >= 18.52) & (t <= 18.60), 6500.0 * np.sin(np.pi * (t - 18.52) / 0.08), 0.0)
    out = run_metrics(rfn.append_fields(base, "contact.face_force", np.maximum(face, 0.0), usemask=False))
    # [10, 18.52] s holds whole periods of the wobble: its peaks at +-2 mm are samples
    assert out["pos_jitter_prestrike_m.y"] == pytest.approx(2e-3, rel=1e-9)
    assert out["pos_jitter_m.y"] > 0.015
    assert out["pos_jitter_prestrike_m.x"] == 0.0 and out["att_jitter_prestrike_deg.y"] == 0.0
    none = run_metrics(rfn.append_fields(base, "contact.face_force", np.zeros(len(t)), usemask=False))
    assert none["pos_jitter_prestrike_m.y"] == none["pos_jitter_m.y"]
    early = np.where(t >= 9.5, 1000.0, 0.0)
    assert not any("prestrike" in k for k in run_metrics(rfn.append_fields(base, "contact.face_force", early, usemask=False)))


def test_a_discarded_run_s_partial_last_sample_leaves_the_windowed_rms_to_the_grid():
    """The master ends a discarded run with one sample at fmi2LastSuccessfulTime, off the
    communication grid: the metrics still come out, the windowed RMS over the uniform samples
    (the same as without that last sample), the end time the partial one."""
    from netpocket_sim.report import run_metrics

    t = np.linspace(0.0, 20.0, 2001)
    wobble = 1e-3 * np.sin(2.0 * np.pi * 0.5 * t)
    q = np.column_stack([np.cos(wobble / 2), np.zeros_like(t), np.sin(wobble / 2), np.zeros_like(t)])
    r = np.zeros((len(t), 3))
    whole = _run_record(t, q, r, np.zeros(len(t)), (t >= 10.0).astype(np.int32))
    grid = whole[:-1].copy()
    partial = whole.copy()
    partial["time"][-1] = t[-2] + 0.3 * (t[1] - t[0])  # discarded 0.3 of the way into the last step
    out_grid, out_partial = run_metrics(grid), run_metrics(partial)
    assert out_partial["t_end_s"] == pytest.approx(t[-2] + 0.003, abs=1e-12)
    assert out_partial["att_rms_deg.y"] == pytest.approx(out_grid["att_rms_deg.y"], rel=1e-12)
    assert out_partial["att_rms_deg.y"] > 0.0
