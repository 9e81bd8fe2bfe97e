//! FMI binding of the NetPocket plant (placeholder behind the final variable names of
//! `system.md`): the spacecraft rigid body alone, integrated with RK4 at the internal step
//! `h`, sub-stepping exactly to each communication point (the last sub-step shortened).
//!
//! Equations (body rates `w`, Hamilton scalar-first `q` body->inertial, principal inertia
//! `J = diag(J1, J2, J3)`):
//! - Euler: `J w' = tau - w x (J w)` (torque in the body frame, N m);
//! - kinematics: `q' = 1/2 q (x) [0, w]`;
//! - translation: `r' = v`, `m v' = F` (force in the inertial frame, N).
//!
//! `q` is renormalised after every RK4 sub-step.

use std::sync::OnceLock;

use netpocket_fmi::{
    InstantiateContext, Model, ModelDescription, ScalarVariable, StateError, StateReader,
    StateWriter, StepOutcome,
};

/// Value references: inputs 0..5, outputs 10..22, parameters 100..113.
pub mod vr {
    /// `torque[1..3]`, N m, body frame.
    pub const TORQUE: u32 = 0;
    /// `force[1..3]`, N, inertial frame.
    pub const FORCE: u32 = 3;
    /// `sc.q[1..4]`.
    pub const Q: u32 = 10;
    /// `sc.w[1..3]`, rad/s.
    pub const W: u32 = 14;
    /// `sc.r[1..3]`, m.
    pub const R: u32 = 17;
    /// `sc.v[1..3]`, m/s.
    pub const V: u32 = 20;
    /// `sc.mass`, kg.
    pub const MASS: u32 = 100;
    /// `sc.inertia[1..3]`, kg m2.
    pub const INERTIA: u32 = 101;
    /// `sc.r0[1..3]`, m.
    pub const R0: u32 = 104;
    /// `sc.v0[1..3]`, m/s.
    pub const V0: u32 = 107;
    /// `sc.w0[1..3]`, rad/s.
    pub const W0: u32 = 110;
    /// `h`, s.
    pub const H: u32 = 113;
}

/// Rigid-body state: attitude, body rates, position, velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    /// Hamilton quaternion, scalar first, body -> inertial.
    pub q: [f64; 4],
    /// Body rates, rad/s.
    pub w: [f64; 3],
    /// Position of the centre of mass, m, inertial.
    pub r: [f64; 3],
    /// Velocity, m/s, inertial.
    pub v: [f64; 3],
}

/// Parameters of the rigid body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyParams {
    /// Mass, kg.
    pub mass: f64,
    /// Principal inertia, kg m2.
    pub inertia: [f64; 3],
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Time derivative of the state under body torque `tau` and inertial force `f`.
pub fn derivative(p: &BodyParams, s: &BodyState, tau: [f64; 3], f: [f64; 3]) -> BodyState {
    let jw = [
        p.inertia[0] * s.w[0],
        p.inertia[1] * s.w[1],
        p.inertia[2] * s.w[2],
    ];
    let g = cross(s.w, jw);
    let wd = [0, 1, 2].map(|i| (tau[i] - g[i]) / p.inertia[i]);
    let [q0, q1, q2, q3] = s.q;
    let [wx, wy, wz] = s.w;
    let qd = [
        0.5 * (-q1 * wx - q2 * wy - q3 * wz),
        0.5 * (q0 * wx + q2 * wz - q3 * wy),
        0.5 * (q0 * wy + q3 * wx - q1 * wz),
        0.5 * (q0 * wz + q1 * wy - q2 * wx),
    ];
    BodyState {
        q: qd,
        w: wd,
        r: s.v,
        v: f.map(|x| x / p.mass),
    }
}

fn axpy(s: &BodyState, a: f64, d: &BodyState) -> BodyState {
    BodyState {
        q: [0, 1, 2, 3].map(|i| s.q[i] + a * d.q[i]),
        w: [0, 1, 2].map(|i| s.w[i] + a * d.w[i]),
        r: [0, 1, 2].map(|i| s.r[i] + a * d.r[i]),
        v: [0, 1, 2].map(|i| s.v[i] + a * d.v[i]),
    }
}

/// One classical RK4 step of length `dt` (s) with constant inputs, then `q` renormalised.
pub fn rk4_step(p: &BodyParams, s: &BodyState, tau: [f64; 3], f: [f64; 3], dt: f64) -> BodyState {
    let k1 = derivative(p, s, tau, f);
    let k2 = derivative(p, &axpy(s, dt / 2.0, &k1), tau, f);
    let k3 = derivative(p, &axpy(s, dt / 2.0, &k2), tau, f);
    let k4 = derivative(p, &axpy(s, dt, &k3), tau, f);
    let mut n = *s;
    for (k, c) in [(k1, 1.0), (k2, 2.0), (k3, 2.0), (k4, 1.0)] {
        n = axpy(&n, c * dt / 6.0, &k);
    }
    let norm = n.q.iter().map(|x| x * x).sum::<f64>().sqrt();
    n.q = n.q.map(|x| x / norm);
    n
}

/// The NetPocket FMU model (placeholder: the spacecraft rigid body).
#[derive(Debug, Clone, PartialEq)]
pub struct NetPocket {
    params: BodyParams,
    r0: [f64; 3],
    v0: [f64; 3],
    w0: [f64; 3],
    h: f64,
    torque: [f64; 3],
    force: [f64; 3],
    state: BodyState,
    initialised: bool,
}

fn arr(name: &str, n: usize) -> impl Iterator<Item = (usize, String)> + '_ {
    (1..=n).map(move |i| (i - 1, format!("{name}[{i}]")))
}

fn build_description() -> ModelDescription {
    let mut b = ModelDescription::builder("NetPocket", "NetPocket")
        .description("NetPocket plant (placeholder): the spacecraft rigid body under body torque and inertial force, RK4 at internal step h")
        .default_experiment(0.0, 20.0, 0.01);
    for (i, n) in arr("torque", 3) {
        b = b.variable(ScalarVariable::real_input(
            &n,
            vr::TORQUE + i as u32,
            0.0,
            "N.m",
            "control torque on the spacecraft, body frame",
        ));
    }
    for (i, n) in arr("force", 3) {
        b = b.variable(ScalarVariable::real_input(
            &n,
            vr::FORCE + i as u32,
            0.0,
            "N",
            "control force on the spacecraft, inertial frame",
        ));
    }
    let outs: [(&str, u32, usize, &str, &str); 4] = [
        (
            "sc.q",
            vr::Q,
            4,
            "",
            "spacecraft attitude quaternion (Hamilton, scalar first, body to inertial)",
        ),
        ("sc.w", vr::W, 3, "rad/s", "spacecraft body rates"),
        ("sc.r", vr::R, 3, "m", "spacecraft position, inertial"),
        ("sc.v", vr::V, 3, "m/s", "spacecraft velocity, inertial"),
    ];
    for (name, base, n, unit, desc) in outs {
        for (i, nm) in arr(name, n) {
            b = b.variable(ScalarVariable::real_output(
                &nm,
                base + i as u32,
                unit,
                desc,
            ));
            b = b.output_dependencies(&nm, &[]);
        }
    }
    b = b.variable(
        ScalarVariable::real_parameter("sc.mass", vr::MASS, 1210.0, "kg", "spacecraft mass")
            .min(1e-6),
    );
    for (i, n) in arr("sc.inertia", 3) {
        let v = [4282.0, 12736.0, 14498.0][i];
        b = b.variable(
            ScalarVariable::real_parameter(
                &n,
                vr::INERTIA + i as u32,
                v,
                "kg.m2",
                "spacecraft principal inertia",
            )
            .min(1e-9),
        );
    }
    for (name, base, unit, desc) in [
        (
            "sc.r0",
            vr::R0,
            "m",
            "initial spacecraft position, inertial",
        ),
        (
            "sc.v0",
            vr::V0,
            "m/s",
            "initial spacecraft velocity, inertial",
        ),
        ("sc.w0", vr::W0, "rad/s", "initial spacecraft body rates"),
    ] {
        for (i, n) in arr(name, 3) {
            b = b.variable(ScalarVariable::real_parameter(
                &n,
                base + i as u32,
                0.0,
                unit,
                desc,
            ));
        }
    }
    b = b.variable(
        ScalarVariable::real_parameter("h", vr::H, 1e-3, "s", "internal RK4 step")
            .min(1e-9)
            .max(10.0),
    );
    b.build()
        .expect("NetPocket description is valid (unit-tested)")
}

fn idx(v: u32, base: u32, n: u32) -> Option<usize> {
    (v >= base && v < base + n).then(|| (v - base) as usize)
}

impl NetPocket {
    fn initial_state(&self) -> BodyState {
        BodyState {
            q: [1.0, 0.0, 0.0, 0.0],
            w: self.w0,
            r: self.r0,
            v: self.v0,
        }
    }

    /// The current rigid-body state.
    pub fn state(&self) -> &BodyState {
        &self.state
    }
}

impl Model for NetPocket {
    fn description() -> &'static ModelDescription {
        static D: OnceLock<ModelDescription> = OnceLock::new();
        D.get_or_init(build_description)
    }

    fn instantiate(_ctx: &InstantiateContext) -> Result<Self, String> {
        let m = NetPocket {
            params: BodyParams {
                mass: 1210.0,
                inertia: [4282.0, 12736.0, 14498.0],
            },
            r0: [0.0; 3],
            v0: [0.0; 3],
            w0: [0.0; 3],
            h: 1e-3,
            torque: [0.0; 3],
            force: [0.0; 3],
            state: BodyState {
                q: [1.0, 0.0, 0.0, 0.0],
                w: [0.0; 3],
                r: [0.0; 3],
                v: [0.0; 3],
            },
            initialised: false,
        };
        Ok(m)
    }

    fn get_real(&self, v: u32) -> Result<f64, String> {
        // Before initialisation the outputs show the state the parameters define.
        let s = if self.initialised {
            self.state
        } else {
            self.initial_state()
        };
        let p = &self.params;
        Ok(if let Some(i) = idx(v, vr::TORQUE, 3) {
            self.torque[i]
        } else if let Some(i) = idx(v, vr::FORCE, 3) {
            self.force[i]
        } else if let Some(i) = idx(v, vr::Q, 4) {
            s.q[i]
        } else if let Some(i) = idx(v, vr::W, 3) {
            s.w[i]
        } else if let Some(i) = idx(v, vr::R, 3) {
            s.r[i]
        } else if let Some(i) = idx(v, vr::V, 3) {
            s.v[i]
        } else if v == vr::MASS {
            p.mass
        } else if let Some(i) = idx(v, vr::INERTIA, 3) {
            p.inertia[i]
        } else if let Some(i) = idx(v, vr::R0, 3) {
            self.r0[i]
        } else if let Some(i) = idx(v, vr::V0, 3) {
            self.v0[i]
        } else if let Some(i) = idx(v, vr::W0, 3) {
            self.w0[i]
        } else if v == vr::H {
            self.h
        } else {
            return Err(format!("no Real variable {v}"));
        })
    }

    fn set_real(&mut self, v: u32, x: f64) -> Result<(), String> {
        if let Some(i) = idx(v, vr::TORQUE, 3) {
            self.torque[i] = x;
        } else if let Some(i) = idx(v, vr::FORCE, 3) {
            self.force[i] = x;
        } else if v == vr::MASS {
            self.params.mass = x;
        } else if let Some(i) = idx(v, vr::INERTIA, 3) {
            self.params.inertia[i] = x;
        } else if let Some(i) = idx(v, vr::R0, 3) {
            self.r0[i] = x;
        } else if let Some(i) = idx(v, vr::V0, 3) {
            self.v0[i] = x;
        } else if let Some(i) = idx(v, vr::W0, 3) {
            self.w0[i] = x;
        } else if v == vr::H {
            self.h = x;
        } else {
            return Err(format!("no settable Real variable {v}"));
        }
        Ok(())
    }

    fn exit_initialization(&mut self) -> Result<(), String> {
        if !(self.params.mass > 0.0) {
            return Err(format!("sc.mass = {} kg must be > 0", self.params.mass));
        }
        for (i, j) in self.params.inertia.iter().enumerate() {
            if !(*j > 0.0) {
                return Err(format!("sc.inertia[{}] = {j} kg m2 must be > 0", i + 1));
            }
        }
        if !(self.h > 0.0) {
            return Err(format!("h = {} s must be > 0", self.h));
        }
        self.state = self.initial_state();
        self.initialised = true;
        Ok(())
    }

    fn do_step(&mut self, _t: f64, h_comm: f64) -> StepOutcome {
        // Sub-steps of h, the last one shortened to land exactly on t + h_comm.
        let mut done = 0.0;
        let mut s = self.state;
        let n_max = (h_comm / self.h).ceil() + 2.0;
        if n_max > 1e9 {
            return StepOutcome::Error(format!(
                "communication step {h_comm} s needs more than 1e9 sub-steps of h = {} s",
                self.h
            ));
        }
        while done < h_comm {
            let remaining = h_comm - done;
            // Avoid a sliver sub-step from rounding: finish within 1e-9 h.
            let dt = if remaining <= self.h * (1.0 + 1e-9) {
                remaining
            } else {
                self.h
            };
            s = rk4_step(&self.params, &s, self.torque, self.force, dt);
            done = if dt == remaining { h_comm } else { done + dt };
        }
        if s.q
            .iter()
            .chain(&s.w)
            .chain(&s.r)
            .chain(&s.v)
            .any(|x| !x.is_finite())
        {
            return StepOutcome::Error("the rigid-body state became non-finite".into());
        }
        self.state = s;
        StepOutcome::Completed
    }

    fn write_state(&self, w: &mut StateWriter) {
        w.f64(self.params.mass);
        w.f64_slice(&self.params.inertia);
        w.f64_slice(&self.r0);
        w.f64_slice(&self.v0);
        w.f64_slice(&self.w0);
        w.f64(self.h);
        w.f64_slice(&self.torque);
        w.f64_slice(&self.force);
        w.f64_slice(&self.state.q);
        w.f64_slice(&self.state.w);
        w.f64_slice(&self.state.r);
        w.f64_slice(&self.state.v);
        w.bool(self.initialised);
    }

    fn read_state(&mut self, r: &mut StateReader<'_>) -> Result<(), StateError> {
        self.params.mass = r.f64("sc.mass")?;
        r.f64_into(&mut self.params.inertia, "sc.inertia")?;
        r.f64_into(&mut self.r0, "sc.r0")?;
        r.f64_into(&mut self.v0, "sc.v0")?;
        r.f64_into(&mut self.w0, "sc.w0")?;
        self.h = r.f64("h")?;
        r.f64_into(&mut self.torque, "torque")?;
        r.f64_into(&mut self.force, "force")?;
        r.f64_into(&mut self.state.q, "sc.q")?;
        r.f64_into(&mut self.state.w, "sc.w")?;
        r.f64_into(&mut self.state.r, "sc.r")?;
        r.f64_into(&mut self.state.v, "sc.v")?;
        self.initialised = r.bool("initialised")?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use netpocket_fmi::FmuKind;

    fn model() -> NetPocket {
        let ctx = InstantiateContext {
            instance_name: "t".into(),
            kind: FmuKind::CoSimulation,
            resource_dir: None,
            logging_on: false,
        };
        NetPocket::instantiate(&ctx).unwrap()
    }

    #[test]
    fn description_builds_with_final_names() {
        let d = NetPocket::description();
        for n in [
            "torque[3]",
            "force[1]",
            "sc.q[4]",
            "sc.w[3]",
            "sc.r[1]",
            "sc.v[2]",
            "sc.mass",
            "sc.inertia[2]",
            "sc.r0[3]",
            "sc.v0[1]",
            "sc.w0[2]",
            "h",
        ] {
            assert!(d.variable_by_name(n).is_some(), "{n}");
        }
        assert!(d.model_exchange.is_none());
        assert_eq!(ModelDescription::from_xml(&d.to_xml()).unwrap(), *d);
    }

    /// Constant torque about the principal x axis from w0 along x: w(t) = w0 + tau/J1 t,
    /// angle phi = w0 t + tau t^2 / (2 J1), q = [cos(phi/2), sin(phi/2), 0, 0]; constant force:
    /// r = r0 + v0 t + F t^2 / (2 m). Communication steps of 0.03 s with h = 1e-2 s exercise
    /// the shortened last sub-step.
    #[test]
    fn rigid_body_matches_closed_form() {
        let mut m = model();
        let (tau, w0, j1, mass) = (50.0, 0.02, 4282.0, 1210.0);
        m.set_real(vr::TORQUE, tau).unwrap();
        m.set_real(vr::W0, w0).unwrap();
        m.set_real(vr::H, 1e-2).unwrap();
        let f = [12.0, -30.0, 5.0];
        let (r0, v0) = ([1.0, 2.0, 3.0], [0.1, -0.2, 0.05]);
        for i in 0..3 {
            m.set_real(vr::FORCE + i as u32, f[i]).unwrap();
            m.set_real(vr::R0 + i as u32, r0[i]).unwrap();
            m.set_real(vr::V0 + i as u32, v0[i]).unwrap();
        }
        m.exit_initialization().unwrap();
        let dt = 0.03;
        let mut t = 0.0;
        for _ in 0..400 {
            assert_eq!(m.do_step(t, dt), StepOutcome::Completed);
            t += dt;
        }
        let t = 400.0 * dt;
        let w = w0 + tau / j1 * t;
        let phi = w0 * t + tau * t * t / (2.0 * j1);
        let s = m.state();
        assert!((s.w[0] - w).abs() < 1e-12, "{} vs {w}", s.w[0]);
        assert!(s.w[1].abs() < 1e-15 && s.w[2].abs() < 1e-15);
        let q = [(phi / 2.0).cos(), (phi / 2.0).sin(), 0.0, 0.0];
        for i in 0..4 {
            assert!(
                (s.q[i] - q[i]).abs() < 1e-9,
                "q[{i}] {} vs {}",
                s.q[i],
                q[i]
            );
        }
        for i in 0..3 {
            let r = r0[i] + v0[i] * t + f[i] * t * t / (2.0 * mass);
            let v = v0[i] + f[i] / mass * t;
            assert!((s.r[i] - r).abs() < 1e-9, "r[{i}] {} vs {r}", s.r[i]);
            assert!((s.v[i] - v).abs() < 1e-11, "v[{i}]");
        }
    }

    #[test]
    fn sub_steps_land_exactly_and_torque_free_spin_conserves_energy() {
        // Torque-free spin about a tilted axis: rotational energy and |J w| are invariants.
        let mut m = model();
        for (i, w) in [0.01, 0.2, 0.03].iter().enumerate() {
            m.set_real(vr::W0 + i as u32, *w).unwrap();
        }
        m.exit_initialization().unwrap();
        let j = m.params.inertia;
        let energy = |w: [f64; 3]| 0.5 * (0..3).map(|i| j[i] * w[i] * w[i]).sum::<f64>();
        let hmag = |w: [f64; 3]| (0..3).map(|i| (j[i] * w[i]).powi(2)).sum::<f64>().sqrt();
        let (e0, h0) = (energy(m.state.w), hmag(m.state.w));
        let mut t = 0.0;
        for _ in 0..200 {
            // 0.0105 s = 10 full sub-steps and one of 0.5e-3 s.
            m.do_step(t, 0.0105);
            t += 0.0105;
        }
        assert!((energy(m.state.w) - e0).abs() < 1e-10 * e0);
        assert!((hmag(m.state.w) - h0).abs() < 1e-10 * h0);
        let qn: f64 = m.state.q.iter().map(|x| x * x).sum();
        assert!((qn - 1.0).abs() < 1e-14);
    }

    #[test]
    fn bad_parameters_are_refused_with_their_name() {
        let mut m = model();
        m.set_real(vr::INERTIA + 1, 0.0).unwrap();
        let e = m.exit_initialization().unwrap_err();
        assert!(e.contains("sc.inertia[2]"), "{e}");
    }

    #[test]
    fn state_bytes_round_trip() {
        let mut m = model();
        m.set_real(vr::W0, 0.1).unwrap();
        m.exit_initialization().unwrap();
        m.do_step(0.0, 0.5);
        let mut w = StateWriter::new();
        m.write_state(&mut w);
        let bytes = w.into_bytes();
        let mut back = model();
        let mut r = StateReader::new(&bytes);
        back.read_state(&mut r).unwrap();
        r.finish().unwrap();
        assert_eq!(back, m);
    }
}
