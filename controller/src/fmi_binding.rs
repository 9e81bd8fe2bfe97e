//! FMI binding of the AttitudeController (placeholder behind the final variable names of
//! `system.md`): a PD attitude law and a PD position law, algebraic (no continuous states),
//! exported for co-simulation and model exchange.
//!
//! - Error quaternion `q_e = q_d* (x) q`, sign chosen so that `q_e0 >= 0`.
//! - Torque (body frame, N m): `u = -Kp q_e,v - Kd w - ff_gain torque_est`.
//! - Force (inertial, N): `F = -Kp_r (r - r_ref) - Kd_r v`.
//! - Attitude error per axis (deg): `e_i = 2 sign(q_e0) q_e,i`, in degrees; the angle
//!   `2 acos(|q_e0|)` in degrees.

use std::sync::OnceLock;

use netpocket_fmi::{
    InstantiateContext, Model, ModelDescription, ScalarVariable, StateError, StateReader,
    StateWriter, StepOutcome,
};

/// Value references.
pub mod vr {
    /// `q[1..4]` input.
    pub const Q: u32 = 0;
    /// `w[1..3]` input, rad/s.
    pub const W: u32 = 4;
    /// `r[1..3]` input, m.
    pub const R: u32 = 7;
    /// `v[1..3]` input, m/s.
    pub const V: u32 = 10;
    /// `torque_est[1..3]` input, N m.
    pub const TORQUE_EST: u32 = 13;
    /// `torque[1..3]` output, N m.
    pub const TORQUE: u32 = 20;
    /// `force[1..3]` output, N.
    pub const FORCE: u32 = 23;
    /// `att_err_deg[1..3]` output, deg.
    pub const ATT_ERR: u32 = 26;
    /// `att_err_angle_deg` output, deg.
    pub const ATT_ANGLE: u32 = 29;
    /// `Kp`, N m.
    pub const KP: u32 = 100;
    /// `Kd`, N m s/rad.
    pub const KD: u32 = 101;
    /// `Kp_r`, N/m.
    pub const KP_R: u32 = 102;
    /// `Kd_r`, N s/m.
    pub const KD_R: u32 = 103;
    /// `q_d[1..4]`.
    pub const Q_D: u32 = 104;
    /// `r_ref[1..3]`, m.
    pub const R_REF: u32 = 108;
    /// `ff_gain`.
    pub const FF_GAIN: u32 = 111;
}

/// Gains and references of the PD laws.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdParams {
    /// Attitude proportional gain, N m (per unit quaternion vector part).
    pub kp: f64,
    /// Attitude derivative gain, N m s/rad.
    pub kd: f64,
    /// Position proportional gain, N/m.
    pub kp_r: f64,
    /// Position derivative gain, N s/m.
    pub kd_r: f64,
    /// Desired attitude (Hamilton, scalar first).
    pub q_d: [f64; 4],
    /// Reference position, m.
    pub r_ref: [f64; 3],
    /// Gain on the collision torque estimate (0: pure PD).
    pub ff_gain: f64,
}

/// Inputs of the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdInputs {
    /// Attitude.
    pub q: [f64; 4],
    /// Body rates, rad/s.
    pub w: [f64; 3],
    /// Position, m.
    pub r: [f64; 3],
    /// Velocity, m/s.
    pub v: [f64; 3],
    /// Collision torque estimate, N m, body.
    pub torque_est: [f64; 3],
}

/// Outputs of the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdOutputs {
    /// Torque command, N m, body.
    pub torque: [f64; 3],
    /// Force command, N, inertial.
    pub force: [f64; 3],
    /// Small-angle attitude error per axis, deg.
    pub att_err_deg: [f64; 3],
    /// Attitude error angle, deg.
    pub att_err_angle_deg: f64,
}

/// Error quaternion `q_d* (x) q` with `q_e0 >= 0`.
pub fn error_quaternion(q_d: [f64; 4], q: [f64; 4]) -> [f64; 4] {
    let [a0, a1, a2, a3] = [q_d[0], -q_d[1], -q_d[2], -q_d[3]];
    let [b0, b1, b2, b3] = q;
    let e = [
        a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
        a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
        a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
        a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0,
    ];
    if e[0] < 0.0 {
        e.map(|x| -x)
    } else {
        e
    }
}

/// The PD laws.
pub fn pd_law(p: &PdParams, u: &PdInputs) -> PdOutputs {
    let qe = error_quaternion(p.q_d, u.q);
    let torque = [0, 1, 2].map(|i| -p.kp * qe[i + 1] - p.kd * u.w[i] - p.ff_gain * u.torque_est[i]);
    let force = [0, 1, 2].map(|i| -p.kp_r * (u.r[i] - p.r_ref[i]) - p.kd_r * u.v[i]);
    // q_e0 >= 0 already, so sign(q_e0) = 1.
    let att_err_deg = [0, 1, 2].map(|i| (2.0 * qe[i + 1]).to_degrees());
    let att_err_angle_deg = (2.0 * qe[0].clamp(-1.0, 1.0).acos()).to_degrees();
    PdOutputs {
        torque,
        force,
        att_err_deg,
        att_err_angle_deg,
    }
}

/// The AttitudeController FMU model (placeholder: PD).
#[derive(Debug, Clone, PartialEq)]
pub struct AttitudeController {
    params: PdParams,
    inputs: PdInputs,
}

fn arr(name: &str, n: usize) -> impl Iterator<Item = (u32, String)> + '_ {
    (1..=n).map(move |i| (i as u32 - 1, format!("{name}[{i}]")))
}

fn build_description() -> ModelDescription {
    let mut b = ModelDescription::builder("AttitudeController", "AttitudeController")
        .description("AttitudeController (placeholder): PD attitude and position laws")
        .model_exchange(true)
        .default_experiment(0.0, 20.0, 0.01);
    let inputs: [(&str, u32, usize, &str, &str, f64); 5] = [
        (
            "q",
            vr::Q,
            4,
            "",
            "measured attitude quaternion (Hamilton, scalar first, body to inertial)",
            0.0,
        ),
        ("w", vr::W, 3, "rad/s", "measured body rates", 0.0),
        ("r", vr::R, 3, "m", "measured position, inertial", 0.0),
        ("v", vr::V, 3, "m/s", "measured velocity, inertial", 0.0),
        (
            "torque_est",
            vr::TORQUE_EST,
            3,
            "N.m",
            "collision torque estimate, body frame",
            0.0,
        ),
    ];
    let mut input_names = Vec::new();
    for (name, base, n, unit, desc, start) in inputs {
        for (i, nm) in arr(name, n) {
            let s = if name == "q" && i == 0 { 1.0 } else { start };
            b = b.variable(ScalarVariable::real_input(&nm, base + i, s, unit, desc));
            input_names.push(nm);
        }
    }
    let names = |p: &str| -> Vec<String> {
        input_names
            .iter()
            .filter(|n| n.starts_with(&format!("{p}[")))
            .cloned()
            .collect()
    };
    let att: Vec<String> = [names("q"), names("w"), names("torque_est")].concat();
    let pos: Vec<String> = [names("r"), names("v")].concat();
    let qn: Vec<String> = names("q");
    let mut deps: Vec<(String, Vec<String>)> = Vec::new();
    for (i, nm) in arr("torque", 3) {
        b = b.variable(ScalarVariable::real_output(
            &nm,
            vr::TORQUE + i,
            "N.m",
            "torque command, body frame",
        ));
        deps.push((nm, att.clone()));
    }
    for (i, nm) in arr("force", 3) {
        b = b.variable(ScalarVariable::real_output(
            &nm,
            vr::FORCE + i,
            "N",
            "force command, inertial frame",
        ));
        deps.push((nm, pos.clone()));
    }
    for (i, nm) in arr("att_err_deg", 3) {
        b = b.variable(ScalarVariable::real_output(
            &nm,
            vr::ATT_ERR + i,
            "deg",
            "small-angle attitude error 2 sign(q_e0) q_e,i",
        ));
        deps.push((nm, qn.clone()));
    }
    b = b.variable(ScalarVariable::real_output(
        "att_err_angle_deg",
        vr::ATT_ANGLE,
        "deg",
        "attitude error angle 2 acos|q_e0|",
    ));
    deps.push(("att_err_angle_deg".into(), qn.clone()));
    for (o, d) in &deps {
        let refs: Vec<&str> = d.iter().map(String::as_str).collect();
        b = b.output_dependencies(o, &refs);
    }
    b = b
        .variable(
            ScalarVariable::real_parameter(
                "Kp",
                vr::KP,
                500.0,
                "N.m",
                "attitude proportional gain",
            )
            .min(0.0)
            .tunable(),
        )
        .variable(
            ScalarVariable::real_parameter(
                "Kd",
                vr::KD,
                3000.0,
                "N.m.s/rad",
                "attitude derivative gain",
            )
            .min(0.0)
            .tunable(),
        )
        .variable(
            ScalarVariable::real_parameter(
                "Kp_r",
                vr::KP_R,
                50.0,
                "N/m",
                "position proportional gain",
            )
            .min(0.0)
            .tunable(),
        )
        .variable(
            ScalarVariable::real_parameter(
                "Kd_r",
                vr::KD_R,
                500.0,
                "N.s/m",
                "position derivative gain",
            )
            .min(0.0)
            .tunable(),
        );
    for (i, nm) in arr("q_d", 4) {
        b = b.variable(
            ScalarVariable::real_parameter(
                &nm,
                vr::Q_D + i,
                if i == 0 { 1.0 } else { 0.0 },
                "",
                "desired attitude quaternion",
            )
            .tunable(),
        );
    }
    for (i, nm) in arr("r_ref", 3) {
        b = b.variable(
            ScalarVariable::real_parameter(
                &nm,
                vr::R_REF + i,
                0.0,
                "m",
                "reference position, inertial",
            )
            .tunable(),
        );
    }
    b = b.variable(
        ScalarVariable::real_parameter(
            "ff_gain",
            vr::FF_GAIN,
            0.0,
            "",
            "gain on the collision torque estimate (0: pure PD)",
        )
        .tunable(),
    );
    b.build()
        .expect("AttitudeController description is valid (unit-tested)")
}

fn idx(v: u32, base: u32, n: u32) -> Option<usize> {
    (v >= base && v < base + n).then(|| (v - base) as usize)
}

impl AttitudeController {
    /// The outputs for the current inputs and parameters.
    pub fn outputs(&self) -> PdOutputs {
        pd_law(&self.params, &self.inputs)
    }
}

impl Model for AttitudeController {
    fn description() -> &'static ModelDescription {
        static D: OnceLock<ModelDescription> = OnceLock::new();
        D.get_or_init(build_description)
    }

    fn instantiate(_ctx: &InstantiateContext) -> Result<Self, String> {
        Ok(AttitudeController {
            params: PdParams {
                kp: 0.0,
                kd: 0.0,
                kp_r: 0.0,
                kd_r: 0.0,
                q_d: [1.0, 0.0, 0.0, 0.0],
                r_ref: [0.0; 3],
                ff_gain: 0.0,
            },
            inputs: PdInputs {
                q: [1.0, 0.0, 0.0, 0.0],
                w: [0.0; 3],
                r: [0.0; 3],
                v: [0.0; 3],
                torque_est: [0.0; 3],
            },
        })
    }

    fn get_real(&self, v: u32) -> Result<f64, String> {
        let (p, u) = (&self.params, &self.inputs);
        if let Some(i) = idx(v, vr::TORQUE, 3) {
            return Ok(self.outputs().torque[i]);
        }
        if let Some(i) = idx(v, vr::FORCE, 3) {
            return Ok(self.outputs().force[i]);
        }
        if let Some(i) = idx(v, vr::ATT_ERR, 3) {
            return Ok(self.outputs().att_err_deg[i]);
        }
        if v == vr::ATT_ANGLE {
            return Ok(self.outputs().att_err_angle_deg);
        }
        Ok(match v {
            vr::KP => p.kp,
            vr::KD => p.kd,
            vr::KP_R => p.kp_r,
            vr::KD_R => p.kd_r,
            vr::FF_GAIN => p.ff_gain,
            _ => {
                if let Some(i) = idx(v, vr::Q, 4) {
                    u.q[i]
                } else if let Some(i) = idx(v, vr::W, 3) {
                    u.w[i]
                } else if let Some(i) = idx(v, vr::R, 3) {
                    u.r[i]
                } else if let Some(i) = idx(v, vr::V, 3) {
                    u.v[i]
                } else if let Some(i) = idx(v, vr::TORQUE_EST, 3) {
                    u.torque_est[i]
                } else if let Some(i) = idx(v, vr::Q_D, 4) {
                    p.q_d[i]
                } else if let Some(i) = idx(v, vr::R_REF, 3) {
                    p.r_ref[i]
                } else {
                    return Err(format!("no Real variable {v}"));
                }
            }
        })
    }

    fn set_real(&mut self, v: u32, x: f64) -> Result<(), String> {
        let (p, u) = (&mut self.params, &mut self.inputs);
        match v {
            vr::KP => p.kp = x,
            vr::KD => p.kd = x,
            vr::KP_R => p.kp_r = x,
            vr::KD_R => p.kd_r = x,
            vr::FF_GAIN => p.ff_gain = x,
            _ => {
                if let Some(i) = idx(v, vr::Q, 4) {
                    u.q[i] = x;
                } else if let Some(i) = idx(v, vr::W, 3) {
                    u.w[i] = x;
                } else if let Some(i) = idx(v, vr::R, 3) {
                    u.r[i] = x;
                } else if let Some(i) = idx(v, vr::V, 3) {
                    u.v[i] = x;
                } else if let Some(i) = idx(v, vr::TORQUE_EST, 3) {
                    u.torque_est[i] = x;
                } else if let Some(i) = idx(v, vr::Q_D, 4) {
                    p.q_d[i] = x;
                } else if let Some(i) = idx(v, vr::R_REF, 3) {
                    p.r_ref[i] = x;
                } else {
                    return Err(format!("no settable Real variable {v}"));
                }
            }
        }
        Ok(())
    }

    fn exit_initialization(&mut self) -> Result<(), String> {
        let n: f64 = self.params.q_d.iter().map(|x| x * x).sum::<f64>().sqrt();
        if (n - 1.0).abs() > 1e-6 {
            return Err(format!("q_d has norm {n}, must be a unit quaternion"));
        }
        Ok(())
    }

    fn do_step(&mut self, _t: f64, _h: f64) -> StepOutcome {
        // Algebraic laws: outputs follow the inputs, nothing to integrate.
        StepOutcome::Completed
    }

    fn write_state(&self, w: &mut StateWriter) {
        let p = &self.params;
        for x in [p.kp, p.kd, p.kp_r, p.kd_r, p.ff_gain] {
            w.f64(x);
        }
        w.f64_slice(&p.q_d);
        w.f64_slice(&p.r_ref);
        let u = &self.inputs;
        w.f64_slice(&u.q);
        w.f64_slice(&u.w);
        w.f64_slice(&u.r);
        w.f64_slice(&u.v);
        w.f64_slice(&u.torque_est);
    }

    fn read_state(&mut self, r: &mut StateReader<'_>) -> Result<(), StateError> {
        let p = &mut self.params;
        p.kp = r.f64("Kp")?;
        p.kd = r.f64("Kd")?;
        p.kp_r = r.f64("Kp_r")?;
        p.kd_r = r.f64("Kd_r")?;
        p.ff_gain = r.f64("ff_gain")?;
        r.f64_into(&mut p.q_d, "q_d")?;
        r.f64_into(&mut p.r_ref, "r_ref")?;
        let u = &mut self.inputs;
        r.f64_into(&mut u.q, "q")?;
        r.f64_into(&mut u.w, "w")?;
        r.f64_into(&mut u.r, "r")?;
        r.f64_into(&mut u.v, "v")?;
        r.f64_into(&mut u.torque_est, "torque_est")?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> PdParams {
        PdParams {
            kp: 500.0,
            kd: 3000.0,
            kp_r: 50.0,
            kd_r: 500.0,
            q_d: [1.0, 0.0, 0.0, 0.0],
            r_ref: [0.0, 1.0, 0.0],
            ff_gain: 0.0,
        }
    }

    #[test]
    fn pd_law_on_a_rotation_about_z() {
        // q = rotation by 10 deg about z: q_e = q, e_z = 2 sin(5 deg) rad in degrees.
        let a = 10f64.to_radians();
        let q = [(a / 2.0).cos(), 0.0, 0.0, (a / 2.0).sin()];
        let u = PdInputs {
            q,
            w: [0.0, 0.0, 0.01],
            r: [0.2, 0.0, 0.0],
            v: [0.0, 0.1, 0.0],
            torque_est: [0.0; 3],
        };
        let o = pd_law(&params(), &u);
        assert!((o.torque[2] - (-500.0 * (a / 2.0).sin() - 3000.0 * 0.01)).abs() < 1e-12);
        assert_eq!(o.torque[0], 0.0);
        assert!((o.att_err_deg[2] - (2.0 * (a / 2.0).sin()).to_degrees()).abs() < 1e-12);
        assert!((o.att_err_angle_deg - 10.0).abs() < 1e-12);
        assert_eq!(o.force, [-10.0, 50.0 - 50.0, 0.0]);
        // -q is the same attitude: same torque (q_e0 >= 0 enforced).
        let u2 = PdInputs {
            q: q.map(|x| -x),
            ..u
        };
        assert_eq!(pd_law(&params(), &u2).torque, o.torque);
    }

    #[test]
    fn error_quaternion_of_equal_attitudes_is_identity() {
        let q = [0.5f64, 0.5, -0.5, 0.5];
        let e = error_quaternion(q, q);
        assert!((e[0] - 1.0).abs() < 1e-15 && e[1..].iter().all(|x| x.abs() < 1e-15));
    }

    #[test]
    fn description_builds_and_round_trips() {
        let d = AttitudeController::description();
        assert!(d.model_exchange.is_some() && d.co_simulation.is_some());
        assert_eq!(ModelDescription::from_xml(&d.to_xml()).unwrap(), *d);
        for n in [
            "q[4]",
            "w[1]",
            "r[2]",
            "v[3]",
            "torque_est[1]",
            "torque[3]",
            "force[1]",
            "att_err_deg[2]",
            "att_err_angle_deg",
        ] {
            assert!(d.variable_by_name(n).is_some(), "{n}");
        }
    }
}
