//! Closed loop against an independent rigid-body integrator: a collision torque pulse with a
//! feedforward estimate that is 20 % off and 20 ms late (`docs/design/system.md` §9, impact excursion).
//!
//! Plant (written here, independent of the crate): J omegȧ = -omega × J omega + u + M_c,
//! q̇ = ½ q ⊗ [0, omega], classical RK4 at 0.25 ms with u held over the communication step,
//! J = diag(4282, 12736, 14498) kg m² (paper, section 4). Collision: a half-sine of 50 N m
//! peak over 0.3 s about the body axis (0.3, 1, 0.5)/|.|, starting at t_c = 2 s.
//! Feedforward estimate: M̂_c(t) = 0.8 M_c(t - 0.02 s).

use attitude_controller::params::UNBOUNDED;
use attitude_controller::{Controller, ControllerParams, Inputs, Mode};

type V3 = [f64; 3];

const J: V3 = [4282.0, 12736.0, 14498.0];
const T_CONTACT: f64 = 2.0;
const PULSE: f64 = 0.3;
const PEAK: f64 = 50.0;

fn collision_torque(t: f64) -> V3 {
    let n = (0.09f64 + 1.0 + 0.25).sqrt();
    let axis = [0.3 / n, 1.0 / n, 0.5 / n];
    let s = t - T_CONTACT;
    let m = if (0.0..PULSE).contains(&s) {
        PEAK * (std::f64::consts::PI * s / PULSE).sin()
    } else {
        0.0
    };
    [axis[0] * m, axis[1] * m, axis[2] * m]
}

fn cross(a: &V3, b: &V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Rigid-body state [q0..q3, w1..w3].
fn rhs(x: &[f64; 7], u: &V3, m: &V3) -> [f64; 7] {
    let (q, w) = ([x[0], x[1], x[2], x[3]], [x[4], x[5], x[6]]);
    let jw = [J[0] * w[0], J[1] * w[1], J[2] * w[2]];
    let gyro = cross(&w, &jw);
    let dq = [
        -0.5 * (q[1] * w[0] + q[2] * w[1] + q[3] * w[2]),
        0.5 * (q[0] * w[0] + q[2] * w[2] - q[3] * w[1]),
        0.5 * (q[0] * w[1] + q[3] * w[0] - q[1] * w[2]),
        0.5 * (q[0] * w[2] + q[1] * w[1] - q[2] * w[0]),
    ];
    let mut d = [0.0; 7];
    d[..4].copy_from_slice(&dq);
    for i in 0..3 {
        d[4 + i] = (u[i] + m[i] - gyro[i]) / J[i];
    }
    d
}

fn rk4(x: &[f64; 7], t: f64, h: f64, u: &V3) -> [f64; 7] {
    let add = |a: &[f64; 7], k: &[f64; 7], s: f64| {
        let mut r = *a;
        for i in 0..7 {
            r[i] += s * k[i];
        }
        r
    };
    let k1 = rhs(x, u, &collision_torque(t));
    let k2 = rhs(&add(x, &k1, 0.5 * h), u, &collision_torque(t + 0.5 * h));
    let k3 = rhs(&add(x, &k2, 0.5 * h), u, &collision_torque(t + 0.5 * h));
    let k4 = rhs(&add(x, &k3, h), u, &collision_torque(t + h));
    let mut r = *x;
    for i in 0..7 {
        r[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    let n = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3]).sqrt();
    for v in r.iter_mut().take(4) {
        *v /= n;
    }
    r
}

struct Run {
    /// Impact excursion: max over axes and over [t_c, t_c + 3 s] of |e_i(t) - e_i(t_c)| (deg).
    excursion_deg: f64,
    /// Largest |torque_i| applied (N m).
    peak_torque: f64,
    /// Communication steps with a clipped torque or force.
    saturated_steps: usize,
}

fn run(mode: Mode, torque_limit: f64, dt: f64) -> Run {
    run_ordered(mode, torque_limit, dt, false)
}

/// `read_after_step`: the plant gets the outputs read after the controller's doStep (the
/// project master's Gauss-Seidel order), instead of those read before it.
fn run_ordered(mode: Mode, torque_limit: f64, dt: f64, read_after_step: bool) -> Run {
    let params = ControllerParams {
        mode,
        torque_max: [torque_limit; 3].into(),
        ..ControllerParams::default()
    };
    run_params(params, dt, read_after_step)
}

fn run_params(params: ControllerParams, dt: f64, read_after_step: bool) -> Run {
    let mut c = Controller::new(params).unwrap();
    let mut x = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let sub = ((dt / 2.5e-4).round() as usize).max(1);
    let h = dt / sub as f64;
    let n = ((T_CONTACT + 3.0) / dt).round() as usize;
    let (mut e_contact, mut excursion, mut peak_torque, mut saturated_steps) =
        (None::<V3>, 0.0f64, 0.0f64, 0);
    for k in 0..n {
        let t = k as f64 * dt;
        let late = collision_torque(t - 0.02);
        let inputs = Inputs {
            q: [x[0], x[1], x[2], x[3]],
            w: [x[4], x[5], x[6]],
            r: [0.0; 3],
            v: [0.0; 3],
            torque_est: [0.8 * late[0], 0.8 * late[1], 0.8 * late[2]],
        };
        let out = c.outputs(t, &inputs).unwrap();
        if t >= T_CONTACT - 1e-12 {
            let e0 = *e_contact.get_or_insert(out.att_err_deg);
            for i in 0..3 {
                excursion = excursion.max((out.att_err_deg[i] - e0[i]).abs());
            }
        }
        for i in 0..3 {
            peak_torque = peak_torque.max(out.torque[i].abs());
        }
        saturated_steps += out.saturated as usize;
        let after = c.step(t, dt, &inputs).unwrap();
        let u = if read_after_step {
            after.torque
        } else {
            out.torque
        };
        for s in 0..sub {
            x = rk4(&x, t + s as f64 * h, h, &u);
        }
    }
    Run {
        excursion_deg: excursion,
        peak_torque,
        saturated_steps,
    }
}

#[test]
fn hybrid_impact_excursion_is_ten_times_smaller_than_standard_smc() {
    let dt = 1e-3;
    let smc = run(Mode::Smc, UNBOUNDED, dt);
    let hybrid = run(Mode::FfFtsmcEso, UNBOUNDED, dt);
    println!("unbounded torque, dt = 1 ms: impact excursion (deg) and peak torque (N m)");
    for mode in [Mode::Pd, Mode::Ftsmc, Mode::FtsmcEso, Mode::FfFtsmc] {
        let r = run(mode, UNBOUNDED, dt);
        println!(
            "  mode {} {:?}: {:.3e} deg, {:.1} N m",
            mode.index(),
            mode,
            r.excursion_deg,
            r.peak_torque
        );
    }
    println!(
        "  mode 1 Smc: {:.3e} deg, {:.1} N m",
        smc.excursion_deg, smc.peak_torque
    );
    println!(
        "  mode 5 FfFtsmcEso: {:.3e} deg, {:.1} N m",
        hybrid.excursion_deg, hybrid.peak_torque
    );
    let ratio = smc.excursion_deg / hybrid.excursion_deg;
    println!("  SMC / hybrid = {ratio:.2}");
    // The SMC excursion against its closed form: near zero the loop is J ṡ = M - J k s,
    // s = omega_e + lambda q_v, overdamped, so a pulse of peak M moves e_i = 2 q_i by at most
    // the static compliance 2 M_i / (J_i k lambda), and a 0.3 s pulse (time constants 0.2 s and
    // 0.05 s) by a sizeable fraction of it.
    let p = ControllerParams::default();
    let peak = collision_torque(T_CONTACT + 0.5 * PULSE);
    let static_deg = (0..3)
        .map(|i| (2.0 * peak[i] / (J[i] * p.smc.k * p.smc.lambda)).to_degrees())
        .fold(0.0, f64::max);
    println!("  SMC static compliance bound {static_deg:.3e} deg");
    assert!(smc.excursion_deg < static_deg && smc.excursion_deg > 0.2 * static_deg);
    assert!(ratio >= 10.0, "SMC / hybrid impact excursion ratio {ratio}");
}

#[test]
fn twenty_newton_metre_limit_and_ten_millisecond_step_figures() {
    // Printed, not asserted against the paper (docs/design/control.md §7: the advantage shrinks with limits).
    for (limit, dt) in [(20.0, 1e-3), (UNBOUNDED, 1e-2), (20.0, 1e-2)] {
        let smc = run(Mode::Smc, limit, dt);
        let hybrid = run(Mode::FfFtsmcEso, limit, dt);
        println!(
            "limit {} N m, dt {dt} s: SMC {:.3e} deg (saturated {} steps), hybrid {:.3e} deg (saturated {} steps), ratio {:.2}",
            if limit >= UNBOUNDED { "unbounded".to_string() } else { limit.to_string() },
            smc.excursion_deg,
            smc.saturated_steps,
            hybrid.excursion_deg,
            hybrid.saturated_steps,
            smc.excursion_deg / hybrid.excursion_deg
        );
        assert!(smc.excursion_deg.is_finite() && hybrid.excursion_deg.is_finite());
        if limit < UNBOUNDED {
            assert!(smc.peak_torque <= limit && hybrid.peak_torque <= limit);
        }
    }
    // On-off thrusters of 20 N m through the PWPF modulator (minimum on-time 20 ms).
    for mode in [Mode::Smc, Mode::FfFtsmcEso] {
        let mut params = ControllerParams {
            mode,
            torque_max: [20.0; 3].into(),
            ..ControllerParams::default()
        };
        params.pwpf.enabled = true;
        let r = run_params(params, 1e-3, false);
        println!(
            "PWPF at 20 N m, dt 1 ms, mode {}: excursion {:.3e} deg, peak torque {:.1} N m",
            mode.index(),
            r.excursion_deg,
            r.peak_torque
        );
        assert!(r.excursion_deg.is_finite() && r.peak_torque <= 20.0);
    }
}

#[test]
fn reading_outputs_after_the_step_changes_little() {
    // The project's master reads the controller after its doStep: the torque applied over
    // [t, t + dt] is then evaluated with the observer at t + dt and the inputs of t, while the
    // observer assumed the torque of t. Printed figures; the loop must stay as good within 20 %.
    for dt in [1e-3, 1e-2] {
        let before = run(Mode::FfFtsmcEso, UNBOUNDED, dt);
        let after = run_ordered(Mode::FfFtsmcEso, UNBOUNDED, dt, true);
        let smc_after = run_ordered(Mode::Smc, UNBOUNDED, dt, true);
        println!(
            "dt {dt} s: hybrid excursion read before step {:.3e} deg, after step {:.3e} deg; SMC after step {:.3e} deg (ratio {:.2})",
            before.excursion_deg,
            after.excursion_deg,
            smc_after.excursion_deg,
            smc_after.excursion_deg / after.excursion_deg
        );
        assert!(after.excursion_deg < 1.2 * before.excursion_deg);
    }
}

/// The same collision with the controller in model-exchange form: plant and observer states
/// integrated together by RK4 at 0.25 ms, the torque re-evaluated at every stage from
/// `outputs` and the observer's right-hand side from `derivatives`.
fn run_model_exchange(mode: Mode) -> f64 {
    let params = ControllerParams {
        mode,
        ..ControllerParams::default()
    };
    let mut c = Controller::new(params).unwrap();
    let inputs_of = |x: &[f64; 7], t: f64| {
        let late = collision_torque(t - 0.02);
        Inputs {
            q: [x[0], x[1], x[2], x[3]],
            w: [x[4], x[5], x[6]],
            r: [0.0; 3],
            v: [0.0; 3],
            torque_est: [0.8 * late[0], 0.8 * late[1], 0.8 * late[2]],
        }
    };
    let mut x = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    c.initialise(&inputs_of(&x, 0.0)).unwrap();
    let mut y = c.states();
    let h = 2.5e-4;
    let n = ((T_CONTACT + 3.0) / h).round() as usize;
    let (mut e_contact, mut excursion) = (None::<V3>, 0.0f64);
    let mut f = |t: f64, x: &[f64; 7], y: &[f64; 6]| {
        c.set_states(y).unwrap();
        let inputs = inputs_of(x, t);
        let out = c.outputs(t, &inputs).unwrap();
        let dy = c.derivatives(t, &inputs).unwrap();
        (
            rhs(x, &out.torque, &collision_torque(t)),
            dy,
            out.att_err_deg,
        )
    };
    for k in 0..n {
        let t = k as f64 * h;
        let (k1x, k1y, e) = f(t, &x, &y);
        if t >= T_CONTACT - 1e-12 {
            let e0 = *e_contact.get_or_insert(e);
            for i in 0..3 {
                excursion = excursion.max((e[i] - e0[i]).abs());
            }
        }
        let ax = |a: &[f64; 7], k: &[f64; 7], s: f64| {
            std::array::from_fn::<f64, 7, _>(|i| a[i] + s * k[i])
        };
        let ay = |a: &[f64; 6], k: &[f64; 6], s: f64| {
            std::array::from_fn::<f64, 6, _>(|i| a[i] + s * k[i])
        };
        let (k2x, k2y, _) = f(t + 0.5 * h, &ax(&x, &k1x, 0.5 * h), &ay(&y, &k1y, 0.5 * h));
        let (k3x, k3y, _) = f(t + 0.5 * h, &ax(&x, &k2x, 0.5 * h), &ay(&y, &k2y, 0.5 * h));
        let (k4x, k4y, _) = f(t + h, &ax(&x, &k3x, h), &ay(&y, &k3y, h));
        x = std::array::from_fn(|i| {
            x[i] + h / 6.0 * (k1x[i] + 2.0 * k2x[i] + 2.0 * k3x[i] + k4x[i])
        });
        y = std::array::from_fn(|i| {
            y[i] + h / 6.0 * (k1y[i] + 2.0 * k2y[i] + 2.0 * k3y[i] + k4y[i])
        });
        let qn = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3]).sqrt();
        for v in x.iter_mut().take(4) {
            *v /= qn;
        }
    }
    excursion
}

#[test]
fn model_exchange_closed_loop_agrees_with_co_simulation() {
    // The continuous loop has no sample-and-hold delay: its excursions are the dt -> 0 limit of
    // the co-simulation ones (within 10 % at dt = 1 ms), and the 10x claim holds there too.
    let me_hybrid = run_model_exchange(Mode::FfFtsmcEso);
    let me_smc = run_model_exchange(Mode::Smc);
    let cs_hybrid = run(Mode::FfFtsmcEso, UNBOUNDED, 1e-3).excursion_deg;
    let cs_smc = run(Mode::Smc, UNBOUNDED, 1e-3).excursion_deg;
    println!(
        "model exchange: hybrid {me_hybrid:.3e} deg, SMC {me_smc:.3e} deg (ratio {:.2}); co-simulation 1 ms: {cs_hybrid:.3e}, {cs_smc:.3e}",
        me_smc / me_hybrid
    );
    assert!((me_hybrid - cs_hybrid).abs() < 0.1 * cs_hybrid);
    assert!((me_smc - cs_smc).abs() < 0.1 * cs_smc);
    assert!(me_smc / me_hybrid >= 10.0);
}
