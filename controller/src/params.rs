//! Every parameter of the controller as a named value with unit, range and description
//! (`docs/design/control.md` §9; paper Table 1), the defaults, and the table the FMI binding
//! declares. `controller/docs/controller.md` justifies each default the paper does not give.
//!
//! Table 1 as given: K = [1, 1, 1]; k1 = 10, k2 = 2, a1 = 11/5, a2 = 11/19; beta1 = 4,
//! beta2 = 2, gamma2 = 7.5, eta = 15; o1 = 0.99, zeta = 1.01, a3 = 11/5, a4 = 11/19.
//! Not given (defaults here): k3, k4, k5, psi, T, l1, l2 and the units of the reaching law.

use nalgebra::Vector3;

use crate::actuators::PwpfParams;
use crate::control_error::ControlError;
use crate::controller::Mode;
use crate::eso::{EsoGainSet, EsoParams};
use crate::ftsmc::{ReachingLaw, ReachingUnits};
use crate::guidance::TowProfile;
use crate::pd::PdParams;
use crate::position::PositionParams;
use crate::quaternion::Quaternion;
use crate::sliding_surface::SurfaceParams;
use crate::smc::SmcParams;

/// All controller parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerParams {
    /// The control law (see [`Mode`]).
    pub mode: Mode,
    /// Principal inertia J = diag(J1, J2, J3) the laws use (kg m²).
    pub inertia: Vector3<f64>,
    /// Feedforward gain K per axis (dimensionless).
    pub feedforward_gain: Vector3<f64>,
    /// The attitude to hold, q_d (unit quaternion).
    pub attitude_reference: Quaternion,
    /// Sliding surface.
    pub surface: SurfaceParams,
    /// Reaching law.
    pub reaching: ReachingLaw,
    /// Observer.
    pub eso: EsoParams,
    /// Internal RK4 step of the observer (s).
    pub eso_step: f64,
    /// Hysteresis half-width on q_e0 of the error-quaternion sign (dimensionless).
    pub sign_hysteresis: f64,
    /// Standard SMC baseline.
    pub smc: SmcParams,
    /// PD baseline.
    pub pd: PdParams,
    /// Torque limit per body axis (N m; [`UNBOUNDED`] by default).
    pub torque_max: Vector3<f64>,
    /// Force limit per inertial axis (N; [`UNBOUNDED`] by default).
    pub force_max: Vector3<f64>,
    /// PWPF modulator of the torque.
    pub pwpf: PwpfParams,
    /// Tow reference profile.
    pub tow: TowProfile,
    /// Position loop.
    pub position: PositionParams,
    /// Accepted deviation of |q| from 1 for the attitude input (dimensionless).
    pub quaternion_norm_tolerance: f64,
}

/// The surface pole near zero, k2 iota1 (1/s), used to match the SMC baseline to the FTSMC.
fn default_surface() -> SurfaceParams {
    SurfaceParams {
        k1: 10.0,
        k2: 2.0,
        a1: 11.0 / 5.0,
        a2: 11.0 / 19.0,
        psi: 0.01,
        q0_guard: 1e-3,
    }
}

impl Default for ControllerParams {
    fn default() -> Self {
        let inertia = Vector3::new(4282.0, 12736.0, 14498.0);
        let surface = default_surface();
        // PD: J theta'' = -Kp theta / 2 - Kd theta' (q_v ≈ theta / 2): w_n = 2 rad/s, zeta = 1.
        let w_pd: f64 = 2.0;
        ControllerParams {
            mode: Mode::FfFtsmcEso,
            inertia,
            feedforward_gain: Vector3::repeat(1.0),
            attitude_reference: Quaternion::IDENTITY,
            surface,
            reaching: ReachingLaw {
                k3: 0.5,
                k4: 0.1,
                k5: 5.0,
                a3: 11.0 / 5.0,
                a4: 11.0 / 19.0,
                units: ReachingUnits::Acceleration,
            },
            eso: EsoParams {
                // Observer bandwidth w_o = 50 rad/s: l1 = 2 w_o, l2 = w_o².
                l1: 100.0,
                l2: 2500.0,
                zeta: 1.01,
                o1: 0.99,
                switch_time: 1.0,
                gain_set: EsoGainSet::Bandwidth,
                beta1: 4.0,
                beta2: 2.0,
                gamma2: 7.5,
                eta: 15.0,
            },
            eso_step: 1e-3,
            sign_hysteresis: 0.02,
            smc: SmcParams {
                // Matched to the FTSMC's linearisation at zero: lambda / 2 = k2 iota1, k = k5.
                lambda: 2.0 * surface.k2 * surface.iota1(),
                k: 5.0,
                epsilon: 1e-3,
                boundary_layer: 1e-3,
            },
            pd: PdParams {
                kp: inertia * (2.0 * w_pd * w_pd),
                kd: inertia * (2.0 * w_pd),
            },
            torque_max: Vector3::repeat(UNBOUNDED),
            force_max: Vector3::repeat(UNBOUNDED),
            pwpf: PwpfParams {
                enabled: false,
                gain: 4.5,
                time_constant: 0.15,
                u_on: 0.45,
                u_off: 0.15,
                min_on_time: 0.02,
            },
            tow: TowProfile::default(),
            position: PositionParams {
                mass: 1610.0,
                kp: 1.0,
                kd: 2.0,
            },
            quaternion_norm_tolerance: 0.01,
        }
    }
}

/// A Real parameter: name (as in the FMU), unit, inclusive range, description, accessors.
pub struct RealParameter {
    /// FMI variable name.
    pub name: &'static str,
    /// SI unit ("1" for dimensionless).
    pub unit: &'static str,
    /// Smallest admissible value (inclusive, declared as the FMI `min`: a strict inequality of
    /// a law, such as alpha1 > 1, is a closed range inside it).
    pub min: f64,
    /// Largest admissible value (inclusive).
    pub max: f64,
    /// What it is.
    pub description: &'static str,
    /// Reads the value.
    pub get: fn(&ControllerParams) -> f64,
    /// Writes the value (unchecked; call [`ControllerParams::validate`]).
    pub set: fn(&mut ControllerParams, f64),
}

/// A Boolean parameter.
pub struct BooleanParameter {
    /// FMI variable name.
    pub name: &'static str,
    /// What it is.
    pub description: &'static str,
    /// Reads the value.
    pub get: fn(&ControllerParams) -> bool,
    /// Writes the value.
    pub set: fn(&mut ControllerParams, bool),
}

/// The torque or force limit that means "unbounded" (N m or N): finite, so that it can be an
/// FMI start and max value, and far beyond any thruster.
pub const UNBOUNDED: f64 = 1e15;

macro_rules! real_parameters {
    ($($name:literal, $unit:literal, $min:expr, $max:expr, $desc:literal, |$p:ident| $field:expr;)*) => {
        /// Every Real parameter, in declaration order.
        pub static REAL_PARAMETERS: &[RealParameter] = &[$(
            RealParameter {
                name: $name,
                unit: $unit,
                min: $min,
                max: $max,
                description: $desc,
                get: |$p: &ControllerParams| $field,
                set: |$p: &mut ControllerParams, value: f64| $field = value,
            },
        )*];
    };
}

real_parameters! {
    "J[1]", "kg.m2", 1e-6, 1e9, "principal inertia about x_B used by the control laws", |p| p.inertia.x;
    "J[2]", "kg.m2", 1e-6, 1e9, "principal inertia about y_B used by the control laws", |p| p.inertia.y;
    "J[3]", "kg.m2", 1e-6, 1e9, "principal inertia about z_B used by the control laws", |p| p.inertia.z;
    "K[1]", "1", 0.0, 10.0, "feedforward gain K on the collision torque estimate, x_B (Table 1: 1)", |p| p.feedforward_gain.x;
    "K[2]", "1", 0.0, 10.0, "feedforward gain K, y_B (Table 1: 1)", |p| p.feedforward_gain.y;
    "K[3]", "1", 0.0, 10.0, "feedforward gain K, z_B (Table 1: 1)", |p| p.feedforward_gain.z;
    "q_d[1]", "1", -1.0, 1.0, "attitude to hold, quaternion scalar part q0 (normalised when used; |q_d| >= 0.5 jointly)", |p| p.attitude_reference.w;
    "q_d[2]", "1", -1.0, 1.0, "attitude to hold, quaternion q1", |p| p.attitude_reference.v.x;
    "q_d[3]", "1", -1.0, 1.0, "attitude to hold, quaternion q2", |p| p.attitude_reference.v.y;
    "q_d[4]", "1", -1.0, 1.0, "attitude to hold, quaternion q3", |p| p.attitude_reference.v.z;
    "k1", "1/s", 1e-3, 1e4, "sliding surface gain k1 of sig^alpha1(q_v) (Table 1: 10)", |p| p.surface.k1;
    "k2", "1/s", 1e-3, 1e4, "sliding surface gain k2 of beta(q_v) (Table 1: 2)", |p| p.surface.k2;
    "alpha1", "1", 1.001, 5.0, "surface exponent alpha1 > 1 (Table 1: 11/5)", |p| p.surface.a1;
    "alpha2", "1", 0.001, 0.999, "surface exponent 0 < alpha2 < 1 (Table 1: 11/19)", |p| p.surface.a2;
    "psi", "1", 1e-6, 0.999, "singularity-avoidance threshold 0 < psi < 1 on |q_e,i| (not in the paper)", |p| p.surface.psi;
    "q0_guard", "1", 1e-9, 0.5, "lower bound on |q_e0| inside phi^-1 (surface singular at 180 deg)", |p| p.surface.q0_guard;
    "k3", "1", 1e-6, 1e6, "reaching-law gain k3 of sig^alpha3(S) (rad/s2 per (rad/s)^alpha3, or N.m per (rad/s)^alpha3 in torque units; not in the paper)", |p| p.reaching.k3;
    "k4", "1", 1e-6, 1e6, "reaching-law gain k4 of sig^alpha4(S) (units as k3; not in the paper)", |p| p.reaching.k4;
    "k5", "1", 1e-6, 1e6, "reaching-law gain k5 of S (1/s, or N.m.s in torque units; not in the paper)", |p| p.reaching.k5;
    "alpha3", "1", 1.001, 5.0, "reaching-law exponent alpha3 > 1 (Table 1: 11/5)", |p| p.reaching.a3;
    "alpha4", "1", 0.001, 0.999, "reaching-law exponent 0 < alpha4 < 1 (Table 1: 11/19)", |p| p.reaching.a4;
    "l1", "1/s", 1e-3, 1e6, "observer gain l1 of sig^a(omega - y1) in dy1/dt (not in the paper; 2 w_o)", |p| p.eso.l1;
    "l2", "1/s2", 1e-3, 1e9, "observer gain l2 of sig^(2a-1)(omega - y1) in dy2/dt (not in the paper; w_o^2)", |p| p.eso.l2;
    "zeta", "1", 1.001, 1.5, "observer exponent a > 1 while t <= T (Table 1: 1.01)", |p| p.eso.zeta;
    "o1", "1", 0.501, 0.999, "observer exponent 0.5 < a < 1 after T (Table 1: 0.99)", |p| p.eso.o1;
    "T", "s", 0.0, 1e6, "observer time switch T after the start time of the experiment: exponent zeta up to T, o1 after (not in the paper)", |p| p.eso.switch_time;
    "beta1", "1/s", 1e-3, 1e6, "Table 1 beta1 (4): y1 gain after T when eso_table1_gains", |p| p.eso.beta1;
    "beta2", "1/s2", 1e-3, 1e9, "Table 1 beta2 (2): y2 gain after T when eso_table1_gains", |p| p.eso.beta2;
    "gamma2", "1/s2", 1e-3, 1e9, "Table 1 gamma2 (7.5): y2 gain up to T when eso_table1_gains", |p| p.eso.gamma2;
    "eta", "N.m/s", 0.0, 1e9, "Table 1 eta (15): switching gain eta sign(e) of dy2/dt (divided by J) when eso_table1_gains", |p| p.eso.eta;
    "eso_step", "s", 1e-6, 1.0, "internal RK4 step of the observer within a communication step", |p| p.eso_step;
    "sign_hysteresis", "1", 0.0, 0.5, "hysteresis half-width on q_e0 before the error quaternion's sign flips", |p| p.sign_hysteresis;
    "smc.lambda", "1/s", 1e-6, 1e6, "standard SMC surface slope lambda in s = omega_e + lambda q_v", |p| p.smc.lambda;
    "smc.k", "1/s", 1e-6, 1e6, "standard SMC linear reaching gain k", |p| p.smc.k;
    "smc.epsilon", "rad/s2", 0.0, 1e6, "standard SMC switching gain epsilon", |p| p.smc.epsilon;
    "smc.Phi", "rad/s", 1e-12, 1e3, "standard SMC boundary layer Phi of sat(s/Phi)", |p| p.smc.boundary_layer;
    "pd.Kp[1]", "N.m", 0.0, 1e12, "PD gain Kp on q_v, x_B", |p| p.pd.kp.x;
    "pd.Kp[2]", "N.m", 0.0, 1e12, "PD gain Kp on q_v, y_B", |p| p.pd.kp.y;
    "pd.Kp[3]", "N.m", 0.0, 1e12, "PD gain Kp on q_v, z_B", |p| p.pd.kp.z;
    "pd.Kd[1]", "N.m.s", 0.0, 1e12, "PD gain Kd on omega_e, x_B", |p| p.pd.kd.x;
    "pd.Kd[2]", "N.m.s", 0.0, 1e12, "PD gain Kd on omega_e, y_B", |p| p.pd.kd.y;
    "pd.Kd[3]", "N.m.s", 0.0, 1e12, "PD gain Kd on omega_e, z_B", |p| p.pd.kd.z;
    "torque_max[1]", "N.m", 0.0, UNBOUNDED, "torque limit about x_B (1e15: unbounded; the PWPF on-level, then < 1e15 and > 0 with pwpf.enabled)", |p| p.torque_max.x;
    "torque_max[2]", "N.m", 0.0, UNBOUNDED, "torque limit about y_B (1e15: unbounded; the PWPF on-level, then < 1e15 and > 0 with pwpf.enabled)", |p| p.torque_max.y;
    "torque_max[3]", "N.m", 0.0, UNBOUNDED, "torque limit about z_B (1e15: unbounded; the PWPF on-level, then < 1e15 and > 0 with pwpf.enabled)", |p| p.torque_max.z;
    "force_max[1]", "N", 0.0, UNBOUNDED, "force limit along x_I (1e15: unbounded)", |p| p.force_max.x;
    "force_max[2]", "N", 0.0, UNBOUNDED, "force limit along y_I (1e15: unbounded)", |p| p.force_max.y;
    "force_max[3]", "N", 0.0, UNBOUNDED, "force limit along z_I (1e15: unbounded)", |p| p.force_max.z;
    "pwpf.Km", "1", 1e-6, 1e3, "PWPF filter gain K_m", |p| p.pwpf.gain;
    "pwpf.tau", "s", 1e-6, 1e3, "PWPF filter time constant tau_m", |p| p.pwpf.time_constant;
    "pwpf.U_on", "1", 0.0, 1e3, "PWPF on threshold U_on; with pwpf.enabled also > pwpf.U_off", |p| p.pwpf.u_on;
    "pwpf.U_off", "1", 0.0, 1e3, "PWPF off threshold U_off; with pwpf.enabled also < pwpf.U_on", |p| p.pwpf.u_off;
    "pwpf.t_on_min", "s", 0.0, 10.0, "PWPF minimum on-time (minimum impulse bit = torque_max * t_on_min)", |p| p.pwpf.min_on_time;
    "tow.t_start", "s", -1e9, 1e9, "start time of the tow after the start time of the experiment (docs/design/system.md, section 5: 10 s)", |p| p.tow.start_time;
    "tow.duration", "s", 1e-6, 1e9, "time after tow.t_start at which the sustained tow has moved tow.distance", |p| p.tow.duration;
    "tow.distance", "m", -1e6, 1e6, "distance the sustained tow moves along tow.direction by tow.t_start + tow.duration", |p| p.tow.distance;
    "tow.ramp", "s", 1e-6, 1e9, "rise time of the tow acceleration from 0 to its held value (smoothstep)", |p| p.tow.ramp;
    "tow.direction[1]", "1", -1.0, 1.0, "tow direction, x_I (normalised when used; not the zero vector jointly)", |p| p.tow.direction.x;
    "tow.direction[2]", "1", -1.0, 1.0, "tow direction, y_I", |p| p.tow.direction.y;
    "tow.direction[3]", "1", -1.0, 1.0, "tow direction, z_I", |p| p.tow.direction.z;
    "tow.r0[1]", "m", -1e9, 1e9, "reference position before the tow, x_I", |p| p.tow.origin.x;
    "tow.r0[2]", "m", -1e9, 1e9, "reference position before the tow, y_I", |p| p.tow.origin.y;
    "tow.r0[3]", "m", -1e9, 1e9, "reference position before the tow, z_I", |p| p.tow.origin.z;
    "pos.mass", "kg", 1e-6, 1e9, "mass the position loop accelerates (spacecraft + target: 1610 kg)", |p| p.position.mass;
    "pos.kp", "1/s2", 0.0, 1e6, "position loop stiffness kp (natural frequency squared)", |p| p.position.kp;
    "pos.kd", "1/s", 0.0, 1e6, "position loop damping kd (2 zeta w_n)", |p| p.position.kd;
    "q_norm_tol", "1", 1e-12, 0.5, "accepted deviation of |q| from 1 for the attitude input", |p| p.quaternion_norm_tolerance;
}

/// Every Boolean parameter.
pub static BOOLEAN_PARAMETERS: &[BooleanParameter] = &[
    BooleanParameter {
        name: "reaching_torque_units",
        description: "true: k3, k4, k5 act in torque units (N m, the paper's eq. 50 as printed); false: in acceleration units, multiplied by J",
        get: |p| p.reaching.units == ReachingUnits::Torque,
        set: |p, v| {
            p.reaching.units = if v { ReachingUnits::Torque } else { ReachingUnits::Acceleration }
        },
    },
    BooleanParameter {
        name: "eso_table1_gains",
        description: "true: observer gains from Table 1 (l1 and gamma2 up to T, beta1 and beta2 after, plus eta); false: l1, l2 throughout",
        get: |p| p.eso.gain_set == EsoGainSet::Table1,
        set: |p, v| p.eso.gain_set = if v { EsoGainSet::Table1 } else { EsoGainSet::Bandwidth },
    },
    BooleanParameter {
        name: "pwpf.enabled",
        description: "pulse-width pulse-frequency modulation of the torque at the level torque_max (co-simulation only)",
        get: |p| p.pwpf.enabled,
        set: |p, v| p.pwpf.enabled = v,
    },
];

/// Looks up a Real parameter by its FMI name.
pub fn real_parameter(name: &str) -> Option<&'static RealParameter> {
    REAL_PARAMETERS.iter().find(|p| p.name == name)
}

fn strict(
    name: &'static str,
    value: f64,
    ok: bool,
    range: &'static str,
) -> Result<(), ControlError> {
    if ok {
        Ok(())
    } else {
        Err(ControlError::OutOfRange { name, value, range })
    }
}

impl ControllerParams {
    /// Checks every parameter against its declared closed range (the strict inequalities of
    /// the laws, such as alpha1 > 1 or 0.5 < o1 < 1, are inside these ranges), then the joint
    /// constraints: |q_d| >= 0.5, a non-zero tow direction and, with the PWPF on, U_on > U_off
    /// and finite positive torque limits.
    pub fn validate(&self) -> Result<(), ControlError> {
        for p in REAL_PARAMETERS {
            let v = (p.get)(self);
            if !(v >= p.min && v <= p.max) {
                return Err(ControlError::Invalid {
                    name: p.name,
                    reason: format!("{v} is outside its range [{}, {}]", p.min, p.max),
                });
            }
        }
        if self.attitude_reference.norm() < 0.5 {
            return Err(ControlError::Invalid {
                name: "q_d",
                reason: format!(
                    "quaternion norm {} is too small to normalise",
                    self.attitude_reference.norm()
                ),
            });
        }
        if self.tow.direction.norm() < 1e-9 {
            return Err(ControlError::Invalid {
                name: "tow.direction",
                reason: "the tow direction must not be the zero vector".into(),
            });
        }
        if self.pwpf.enabled {
            let w = &self.pwpf;
            strict("pwpf.U_on", w.u_on, w.u_on > w.u_off, "(pwpf.U_off, 1e3]")?;
            for (i, name) in ["torque_max[1]", "torque_max[2]", "torque_max[3]"]
                .iter()
                .enumerate()
            {
                strict(
                    name,
                    self.torque_max[i],
                    self.torque_max[i] > 0.0 && self.torque_max[i] < UNBOUNDED,
                    "(0, 1e15) with pwpf.enabled",
                )?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_table1_values_are_kept() {
        let p = ControllerParams::default();
        p.validate().unwrap();
        assert_eq!((p.surface.k1, p.surface.k2), (10.0, 2.0));
        assert_eq!((p.surface.a1, p.surface.a2), (11.0 / 5.0, 11.0 / 19.0));
        assert_eq!((p.reaching.a3, p.reaching.a4), (11.0 / 5.0, 11.0 / 19.0));
        assert_eq!((p.eso.o1, p.eso.zeta), (0.99, 1.01));
        assert_eq!(
            (p.eso.beta1, p.eso.beta2, p.eso.gamma2, p.eso.eta),
            (4.0, 2.0, 7.5, 15.0)
        );
        assert_eq!(p.feedforward_gain, Vector3::repeat(1.0));
    }

    #[test]
    fn names_are_unique_and_accessors_round_trip() {
        let mut names: Vec<&str> = REAL_PARAMETERS.iter().map(|p| p.name).collect();
        names.extend(BOOLEAN_PARAMETERS.iter().map(|p| p.name));
        let n = names.len();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), n);
        for rp in REAL_PARAMETERS {
            let mut p = ControllerParams::default();
            let v = (rp.get)(&p);
            let probe = if v.is_finite() {
                v * 0.5 + 0.25 * rp.min.max(-1.0) + 0.125
            } else {
                7.0
            };
            (rp.set)(&mut p, probe);
            assert_eq!((rp.get)(&p), probe, "{}", rp.name);
        }
    }

    #[test]
    fn out_of_range_values_are_named() {
        let mut p = ControllerParams::default();
        (real_parameter("alpha2").unwrap().set)(&mut p, 1.0);
        match p.validate() {
            Err(ControlError::Invalid { name, .. }) => assert_eq!(name, "alpha2"),
            other => panic!("expected alpha2 out of range, got {other:?}"),
        }
        let mut p = ControllerParams::default();
        (real_parameter("k5").unwrap().set)(&mut p, f64::NAN);
        assert!(matches!(
            p.validate(),
            Err(ControlError::Invalid { name: "k5", .. })
        ));
        let mut p = ControllerParams::default();
        p.pwpf.enabled = true;
        assert!(matches!(
            p.validate(),
            Err(ControlError::OutOfRange {
                name: "torque_max[1]",
                ..
            })
        ));
    }
}
