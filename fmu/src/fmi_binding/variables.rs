//! The NetPocket FMU's variable tables: every Real and Integer parameter with its name, unit,
//! accepted range, variability and where it lives in [`Settings`], and every output with how
//! it is read from the plant. The model description, the value references and the generated
//! variable tables (docs/variables/) all come from these.

use nalgebra::Vector3;

use super::{Settings, MAX_POSITION, MAX_SPEED};
use crate::capture::params::{
    ContactDampingModel, MAX_NEWTON_ITER, MAX_N_ALONG, MAX_N_AROUND, MAX_SOLVER_STEP,
    MIN_SOLVER_STEP,
};
use crate::plant::{Energies, Plant};

/// A Real parameter (scalar or vector): its FMU name, unit, bounds (infinite: none),
/// variability and where it lives in [`Settings`].
pub struct RealParameter {
    /// FMU name (vectors get `[1..n]`).
    pub name: &'static str,
    /// Unit ("" dimensionless).
    pub unit: &'static str,
    /// Lower bound (inclusive; -inf: none). Strict bounds are checked by validation.
    pub min: f64,
    /// Upper bound (inclusive; +inf: none).
    pub max: f64,
    /// Settable between steps (the plant reads it at each step).
    pub tunable: bool,
    /// What it is.
    pub description: &'static str,
    /// The value(s).
    pub get: fn(&Settings) -> &[f64],
    /// The value(s), mutable.
    pub get_mut: fn(&mut Settings) -> &mut [f64],
}

macro_rules! real {
    ($name:literal, $unit:literal, $min:expr, $max:expr, $tunable:expr, $desc:literal, scalar $($f:ident).+) => {{
        fn get(s: &Settings) -> &[f64] {
            std::slice::from_ref(&s.$($f).+)
        }
        fn get_mut(s: &mut Settings) -> &mut [f64] {
            std::slice::from_mut(&mut s.$($f).+)
        }
        RealParameter { name: $name, unit: $unit, min: $min, max: $max, tunable: $tunable, description: $desc, get, get_mut }
    }};
    ($name:literal, $unit:literal, $min:expr, $max:expr, $tunable:expr, $desc:literal, array $($f:ident).+) => {{
        fn get(s: &Settings) -> &[f64] {
            &s.$($f).+[..]
        }
        fn get_mut(s: &mut Settings) -> &mut [f64] {
            &mut s.$($f).+[..]
        }
        RealParameter { name: $name, unit: $unit, min: $min, max: $max, tunable: $tunable, description: $desc, get, get_mut }
    }};
}

/// Every Real parameter, in value-reference order (defaults from [`crate::capture::params::PlantParams::default`]).
pub static REAL_PARAMETERS: &[RealParameter] = &[
    real!("sc.mass", "kg", 1.0, 1e6, false, "spacecraft mass (paper: 1210 kg)", scalar plant.spacecraft.mass),
    real!("sc.inertia", "kg.m2", 1e-2, 1e8, false, "spacecraft principal moments of inertia about its body axes (paper: 4282, 12736, 14498 kg m2); jointly none may exceed the sum of the other two", array plant.spacecraft.inertia),
    real!("sc.half_extents", "m", 1e-3, 100.0, false, "half-extents of the box drawn for the spacecraft in the VTK output (visual only)", array plant.spacecraft.half_extents),
    real!("sc.q0", "", -1.001, 1.001, false, "initial spacecraft attitude quaternion (Hamilton, scalar first, body to inertial; jointly |q| within 1e-3 of 1; normalised); the rods and the net turn with it", array sc_q0),
    real!("sc.r0", "m", -MAX_POSITION, MAX_POSITION, false, "initial spacecraft position, inertial; the rods and the net move with it", array sc_r0),
    real!("sc.v0", "m/s", -MAX_SPEED, MAX_SPEED, false, "initial spacecraft velocity, inertial; the net moves rigidly with it", array sc_v0),
    real!("sc.w0", "rad/s", -1.0, 1.0, false, "initial spacecraft body rates; the net turns rigidly with it", array sc_w0),
    real!("ring.side", "m", 0.5, 50.0, false, "side a of the regular octagonal root ring = width of one net module (5.78 m); jointly the ring must hold the target and the rods reach rod.r_tip_closed", scalar plant.rods.ring_side),
    real!("ring.y_root", "m", -20.0, 20.0, false, "distance of the root ring plane from the spacecraft centre of mass along -y (the front face)", scalar plant.rods.y_root),
    real!("rod.length", "m", 1.0, 100.0, false, "rod length L = depth of a net module (12 m); jointly the rods must reach rod.r_tip_closed and the closed pocket be deeper than the target", scalar plant.rods.rod_length),
    real!("rod.r_tip_closed", "m", 0.0, 50.0, false, "radius of the rod tips at full closure; jointly at most the ring circumradius (of ring.side) and within rod.length of it", scalar plant.rods.r_tip_closed),
    real!("rod.t_close", "s", 0.1, 1e4, false, "closing duration t_close of the rods' quintic profile, which starts at the start time of the experiment", scalar plant.rods.t_close),
    real!("sequence.t_tow_start", "s", 0.0, 1e6, true, "start of the tow phase after the start time of the experiment (phase = 1 from then on)", scalar plant.sequence.t_tow_start),
    real!("net.thread_diameter", "m", 1e-5, 0.1, false, "thread diameter d of the net; jointly below net.mesh_spacing", scalar plant.net.thread_diameter),
    real!("net.mesh_spacing", "m", 1e-3, 1.0, false, "spacing s between the threads of the net; jointly above net.thread_diameter", scalar plant.net.mesh_spacing),
    real!("net.youngs_modulus", "Pa", 1e6, 1e12, false, "Young's modulus E of the thread (Kevlar 49: 124 GPa)", scalar plant.net.youngs_modulus),
    real!("net.density", "kg/m3", 10.0, 1e5, false, "density of the thread (Kevlar 49: 1440 kg/m3)", scalar plant.net.density),
    real!("net.shear_fraction", "", 0.0, 1.0, false, "in-plane shear stiffness of the equivalent plate as a fraction of A11", scalar plant.net.shear_fraction),
    real!("net.compression_fraction", "", 0.0, 1.0, false, "compressive stiffness as a fraction of the tensile one (regularisation of the tension-only threads)", scalar plant.net.compression_fraction),
    real!("net.buckling_load", "N/m", 1e-6, 1e30, false, "buckling load per unit width N_b at which the compressive resultant of the threads saturates (N = -N_b tanh(c A11 |eps| / N_b))", scalar plant.net.buckling_load),
    real!("net.slack_band", "", 0.0, 0.1, false, "strain band over which the tension-only law switches smoothly (regularisation)", scalar plant.net.slack_band),
    real!("net.rayleigh_beta", "s", 0.0, 1.0, true, "stiffness-proportional (Rayleigh beta) damping of the net", scalar plant.net.rayleigh_beta),
    real!("contact.stiffness", "", 1e3, 1e10, false, "contact stiffness K_c per contact point, N/m^n (6e6: 1 kN at 3 mm)", scalar plant.contact.stiffness),
    real!("contact.exponent", "", 1.5, 1.5, false, "contact force exponent n: the contact law is Hertz's, n = 1.5 only", scalar plant.contact.exponent),
    real!("contact.restitution", "", 0.01, 1.0, false, "coefficient of restitution e", scalar plant.contact.restitution),
    real!("contact.friction", "", 0.0, 10.0, false, "Coulomb friction coefficient mu", scalar plant.contact.friction),
    real!("contact.stick_speed", "m/s", 1e-6, 1.0, false, "friction regularisation (stick) speed v_s", scalar plant.contact.stick_speed),
    real!("target.radius", "m", 0.01, 40.0, false, "target radius (sphere, cylinder); the default sphere is the hollow shell of 400 kg and 1210 kg m2; jointly the target's bounding sphere must fit inside the root ring (of ring.side) and the closed pocket (of rod.length)", scalar target_radius),
    real!("target.half_extents", "m", 0.01, 40.0, false, "target box half-extents along its body axes (target.shape = 1); jointly the box must fit the pocket as target.radius does", array target_half_extents),
    real!("target.half_height", "m", 0.01, 40.0, false, "target cylinder half-height along its body y axis (target.shape = 2); jointly the cylinder must fit the pocket as target.radius does", scalar target_half_height),
    real!("target.mass", "kg", 0.1, 1e6, false, "target mass (paper: 400 kg)", scalar plant.target.mass),
    real!("target.inertia", "kg.m2", 1e-3, 1e8, false, "target principal moments of inertia about its body axes (paper: 1210 kg m2 each); jointly none may exceed the sum of the other two", array plant.target.inertia),
    real!("target.q0", "", -1.001, 1.001, false, "initial target attitude quaternion (Hamilton, scalar first, body to inertial; jointly |q| within 1e-3 of 1; normalised)", array target_q0),
    real!("target.r0", "m", -MAX_POSITION, MAX_POSITION, false, "initial position of the target centre, inertial", array plant.target.r0),
    real!("target.v0", "m/s", -MAX_SPEED, MAX_SPEED, false, "initial target velocity, inertial (escape scenario: 0, -0.005, 0)", array plant.target.v0),
    real!("target.w0", "rad/s", -1.0, 1.0, false, "initial target body rates (spin scenario: 0, 2 deg/s, 0)", array plant.target.w0),
    real!("winch.hold_tension", "N", 1e-3, 1e5, false, "tension each torque-controlled winch holds on its cord once reeled in", scalar plant.winch.hold_tension),
    real!("winch.t_start", "s", 0.0, 1e6, false, "time after the start time of the experiment at which the winches start reeling in their cords", scalar plant.winch.t_start),
    real!("winch.ramp", "s", 1e-3, 1e4, false, "rise time of the cord tension from 0 to winch.hold_tension (smoothstep)", scalar plant.winch.ramp),
    real!("torque_est.gain_error", "", -0.99, 100.0, false, "relative gain error g of contact.torque_est per body axis (0.1 reads 10 % high; a gain 1 + g <= 0 would flip the estimate)", array plant.torque_estimate.gain_error),
    real!("torque_est.bias", "N.m", -1e6, 1e6, false, "bias b of contact.torque_est per body axis", array plant.torque_estimate.bias),
    real!("torque_est.noise_std", "N.m", 0.0, 1e6, false, "standard deviation of the white noise on contact.torque_est per body axis (one draw per internal step)", array plant.torque_estimate.noise_std),
    real!("torque_est.delay", "s", 0.0, 100.0, false, "delay of contact.torque_est (sample and hold)", scalar plant.torque_estimate.delay),
    real!("solver.step", "s", MIN_SOLVER_STEP, MAX_SOLVER_STEP, true, "internal step h of the coupled implicit integrator (the last one of a communication step is shortened to land on it)", scalar plant.solver.step),
    real!("solver.rho_inf", "", 0.0, 1.0, false, "spectral radius at infinite frequency rho_inf of the theta-method (theta = 1 / (1 + rho_inf); 1 = midpoint rule)", scalar plant.solver.rho_inf),
    real!("solver.newton_tol", "", 1e-15, 1e-2, true, "Newton tolerance on the scaled residual", scalar plant.solver.newton_tol),
    real!("solver.newton_dx_tol", "m", 1e-15, 1.0, true, "Newton increment tolerance: the last correction may move no point of the net by more than this (rad for the bodies' rotations)", scalar plant.solver.newton_dx_tol),
    real!("vtk_interval", "s", 0.0, 1e4, false, "interval between ParaView frames written to vtk_dir (jointly > 0 when vtk_dir is set)", scalar plant.vtk.interval),
];

/// An Integer parameter: name, bounds, variability, accessors.
pub struct IntegerParameter {
    /// FMU name.
    pub name: &'static str,
    /// Lower bound (inclusive).
    pub min: i32,
    /// Upper bound (inclusive).
    pub max: i32,
    /// Settable between steps.
    pub tunable: bool,
    /// What it is.
    pub description: &'static str,
    /// The value.
    pub get: fn(&Settings) -> i32,
    /// Sets the value (Err: the reason, without the name).
    pub set: fn(&mut Settings, i32) -> Result<(), String>,
}

fn count(v: i32) -> Result<usize, String> {
    usize::try_from(v).map_err(|_| format!("must be >= 0, got {v}"))
}

fn saturate(x: usize) -> i32 {
    i32::try_from(x).unwrap_or(i32::MAX)
}

/// Every Integer parameter, in value-reference order.
pub static INTEGER_PARAMETERS: &[IntegerParameter] = &[
    IntegerParameter {
        name: "net.n_around",
        min: 1,
        max: MAX_N_AROUND as i32,
        tunable: false,
        description: "net elements around each module (between two rods): 6 for 1 m elements (the default: the coarsest mesh that captures), 3 for 2 m",
        get: |s| saturate(s.plant.net.n_around),
        set: |s, v| {
            s.plant.net.n_around = count(v)?;
            Ok(())
        },
    },
    IntegerParameter {
        name: "net.n_along",
        min: 1,
        max: MAX_N_ALONG as i32,
        tunable: false,
        description: "net elements along each module (hinge to mouth): 12 for 1 m elements (the default), 6 for 2 m",
        get: |s| saturate(s.plant.net.n_along),
        set: |s, v| {
            s.plant.net.n_along = count(v)?;
            Ok(())
        },
    },
    IntegerParameter {
        name: "contact.damping_model",
        min: 0,
        max: 2,
        tunable: false,
        description: "contact damping law: 0 Lankarani-Nikravesh, 1 Flores, 2 Hunt-Crossley",
        get: |s| s.plant.contact.damping_model as i32,
        set: |s, v| {
            s.plant.contact.damping_model =
                ContactDampingModel::from_integer(v).map_err(|e| e.reason)?;
            Ok(())
        },
    },
    IntegerParameter {
        name: "contact.samples_per_edge",
        min: 1,
        max: 16,
        tunable: false,
        description: "contact sample points per net element edge (m x m per element)",
        get: |s| saturate(s.plant.contact.samples_per_edge),
        set: |s, v| {
            s.plant.contact.samples_per_edge = count(v)?;
            Ok(())
        },
    },
    IntegerParameter {
        name: "target.shape",
        min: 0,
        max: 2,
        tunable: false,
        description: "target shape: 0 sphere (target.radius), 1 box (target.half_extents), 2 cylinder about its body y axis (target.radius, target.half_height)",
        get: |s| s.target_shape,
        set: |s, v| {
            s.target_shape = v;
            Ok(())
        },
    },
    IntegerParameter {
        name: "torque_est.seed",
        min: 0,
        max: i32::MAX,
        tunable: false,
        description: "seed of the noise generator of contact.torque_est (runs are reproducible)",
        get: |s| i32::try_from(s.plant.torque_estimate.seed).unwrap_or(i32::MAX),
        set: |s, v| {
            s.plant.torque_estimate.seed = count(v)? as u64;
            Ok(())
        },
    },
    IntegerParameter {
        name: "solver.max_newton_iter",
        min: 1,
        max: MAX_NEWTON_ITER as i32,
        tunable: true,
        description: "Newton iterations before an internal step counts as failed (and is retried halved)",
        get: |s| saturate(s.plant.solver.max_newton_iter),
        set: |s, v| {
            s.plant.solver.max_newton_iter = count(v)?;
            Ok(())
        },
    },
    IntegerParameter {
        name: "solver.max_step_halvings",
        min: 0,
        max: 30,
        tunable: true,
        description: "step halvings tried before a communication step is discarded (fmi2Discard); fewer once the failed attempts of one fmi2DoStep have spent 6000 residual evaluations, a factorisation counted as 40",
        get: |s| saturate(s.plant.solver.max_step_halvings),
        set: |s, v| {
            s.plant.solver.max_step_halvings = count(v)?;
            Ok(())
        },
    },
    IntegerParameter {
        name: "solver.anderson_depth",
        min: 0,
        max: crate::capture::params::MAX_ANDERSON_DEPTH as i32,
        tunable: true,
        description: "modified-Newton iterates mixed by Anderson acceleration (0: plain modified Newton; the converged step is the same to the Newton tolerance)",
        get: |s| saturate(s.plant.solver.anderson_depth),
        set: |s, v| {
            s.plant.solver.anderson_depth = count(v)?;
            Ok(())
        },
    },
    IntegerParameter {
        name: "solver.threads",
        min: 1,
        max: 64,
        tunable: false,
        description: "threads for the net's element loop (results do not depend on it; 1 when a sweep already runs one FMU per core)",
        get: |s| saturate(s.plant.solver.threads),
        set: |s, v| {
            s.plant.solver.threads = count(v)?;
            Ok(())
        },
    },
];

/// Energies and total momenta of one state, computed once per state on demand.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Derived {
    energies: Energies,
    linear: Vector3<f64>,
    angular: Vector3<f64>,
}

impl Derived {
    pub(super) fn of(p: &Plant) -> Self {
        Self {
            energies: p.energies(),
            linear: p.linear_momentum(),
            angular: p.angular_momentum(),
        }
    }
}

/// A Real output (scalar or vector): name, unit, description and its value from the plant.
pub struct RealOutput {
    /// FMU name (vectors get `[1..n]`).
    pub name: &'static str,
    /// Number of components.
    pub len: usize,
    /// Unit ("" dimensionless).
    pub unit: &'static str,
    /// What it is.
    pub description: &'static str,
    pub(super) value: fn(&Plant, &Derived, usize) -> f64,
}

/// Every Real output, in value-reference order from [`super::vr::OUTPUTS`].
pub static REAL_OUTPUTS: &[RealOutput] = &[
    RealOutput { name: "sc.q", len: 4, unit: "", description: "spacecraft attitude quaternion (Hamilton, scalar first, body to inertial)", value: |p, _, i| p.state().sc.q_scalar_first()[i] },
    RealOutput { name: "sc.w", len: 3, unit: "rad/s", description: "spacecraft body rates", value: |p, _, i| p.state().sc.w[i] },
    RealOutput { name: "sc.r", len: 3, unit: "m", description: "spacecraft centre of mass position, inertial", value: |p, _, i| p.state().sc.r[i] },
    RealOutput { name: "sc.v", len: 3, unit: "m/s", description: "spacecraft velocity, inertial", value: |p, _, i| p.state().sc.v[i] },
    RealOutput { name: "target.q", len: 4, unit: "", description: "target attitude quaternion (Hamilton, scalar first, body to inertial)", value: |p, _, i| p.state().target.q_scalar_first()[i] },
    RealOutput { name: "target.w", len: 3, unit: "rad/s", description: "target body rates", value: |p, _, i| p.state().target.w[i] },
    RealOutput { name: "target.r", len: 3, unit: "m", description: "target centre position, inertial", value: |p, _, i| p.state().target.r[i] },
    RealOutput { name: "target.v", len: 3, unit: "m/s", description: "target velocity, inertial", value: |p, _, i| p.state().target.v[i] },
    RealOutput { name: "contact.force", len: 3, unit: "N", description: "net contact force of the net on the target, inertial (last internal step)", value: |p, _, i| p.outputs().contact.force[i] },
    RealOutput { name: "contact.force_norm", len: 1, unit: "N", description: "magnitude of contact.force", value: |p, _, _| p.outputs().contact.force.norm() },
    RealOutput { name: "contact.max_penetration", len: 1, unit: "m", description: "largest penetration of a net sample point into the target (0 without contact)", value: |p, _, _| p.outputs().contact.max_penetration },
    RealOutput { name: "contact.torque_est", len: 3, unit: "N.m", description: "model-based collision torque estimate sum (r_c - r_sc) x F_c about the spacecraft centre of mass, body frame, degraded by the torque_est.* error model (for the controller's feedforward)", value: |p, _, i| p.torque_estimate()[i] },
    RealOutput { name: "contact.torque_true", len: 3, unit: "N.m", description: "contact.torque_est without the estimation error (for studies)", value: |p, _, i| p.outputs().contact_torque_true[i] },
    RealOutput { name: "net.force_on_sc", len: 3, unit: "N", description: "force of the net and rods on the spacecraft, inertial (mean over the last internal step)", value: |p, _, i| p.outputs().net_force_on_sc[i] },
    RealOutput { name: "net.torque_on_sc", len: 3, unit: "N.m", description: "torque of the net and rods on the spacecraft about its centre of mass, body frame (mean over the last internal step)", value: |p, _, i| p.outputs().net_torque_on_sc[i] },
    RealOutput { name: "energy.kinetic", len: 1, unit: "J", description: "kinetic energy of spacecraft, target and net", value: |_, d, _| d.energies.spacecraft_kinetic + d.energies.target_kinetic + d.energies.net_kinetic },
    RealOutput { name: "energy.strain", len: 1, unit: "J", description: "strain energy of the net", value: |_, d, _| d.energies.net_strain },
    RealOutput { name: "energy.total", len: 1, unit: "J", description: "energy.kinetic + energy.strain", value: |_, d, _| d.energies.total() },
    RealOutput { name: "momentum.linear", len: 3, unit: "N.s", description: "total linear momentum of spacecraft, target and net, inertial: changes only by the integral of force[]", value: |_, d, i| d.linear[i] },
    RealOutput { name: "momentum.angular", len: 3, unit: "N.m.s", description: "total angular momentum of spacecraft, target and net about the inertial origin, inertial", value: |_, d, i| d.angular[i] },
    RealOutput { name: "rods.angle", len: 1, unit: "rad", description: "rod fold angle theta(t) (0 open, theta_close at full closure)", value: |p, _, _| p.params.rods.rod_angle(p.time()).value },
    RealOutput { name: "winch.tension", len: 1, unit: "N", description: "tension of the winch cords (0 before winch.t_start and when winch.enabled is false)", value: |p, _, _| p.outputs().winch_tension },
    RealOutput { name: "solver.last_residual", len: 1, unit: "N.s", description: "Newton residual norm at the end of the last internal step", value: |p, _, _| p.stats().last_residual },
    RealOutput { name: "contact.face_force", len: 1, unit: "N", description: "normal force of the spacecraft's front face (the root-ring plane) on the target, 0 when apart", value: |p, _, _| p.outputs().face_force },
    RealOutput { name: "target.depth", len: 1, unit: "m", description: "depth of the target's centre below the root ring plane, along the pocket axis -y_B", value: |p, _, _| p.pocket_position().depth },
    RealOutput { name: "target.radial", len: 1, unit: "m", description: "distance of the target's centre from the pocket axis", value: |p, _, _| p.pocket_position().radial },
    RealOutput { name: "target.v_rel", len: 3, unit: "m/s", description: "target velocity minus spacecraft velocity, spacecraft body frame", value: |p, _, i| p.pocket_position().velocity[i] },
    RealOutput { name: "contact.force_peak", len: 1, unit: "N", description: "largest magnitude of the net's force on the target over the internal steps of the last communication step", value: |p, _, _| p.interval_peaks().contact_force },
    RealOutput { name: "contact.face_force_peak", len: 1, unit: "N", description: "largest normal force of the spacecraft's front face on the target over the internal steps of the last communication step", value: |p, _, _| p.interval_peaks().face_force },
];

/// An Integer output.
pub struct IntegerOutput {
    /// FMU name.
    pub name: &'static str,
    /// What it is.
    pub description: &'static str,
    pub(super) value: fn(&Plant) -> i32,
}

fn saturate64(x: u64) -> i32 {
    i32::try_from(x).unwrap_or(i32::MAX)
}

/// Every Integer output, in value-reference order from [`super::vr::INTEGER_OUTPUTS`].
pub static INTEGER_OUTPUTS: &[IntegerOutput] = &[
    IntegerOutput {
        name: "contact.points",
        description: "net sample points in contact with the target",
        value: |p| saturate(p.outputs().contact.points),
    },
    IntegerOutput {
        name: "phase",
        description: "phase of the sequence: 0 capture, 1 tow",
        value: |p| p.phase().as_integer(),
    },
    IntegerOutput {
        name: "solver.newton_iterations",
        description: "Newton iterations since the start (cumulative)",
        value: |p| saturate64(p.stats().newton_iterations),
    },
    IntegerOutput {
        name: "solver.factorizations",
        description: "LU factorisations of the Newton matrix since the start (cumulative)",
        value: |p| saturate64(p.stats().factorisations),
    },
    IntegerOutput {
        name: "solver.step_retries",
        description: "failed internal steps retried with a halved step since the start (cumulative)",
        value: |p| saturate64(p.stats().retries),
    },
    IntegerOutput {
        name: "solver.rejected_iterations",
        description: "Newton iterations spent in failed step attempts since the start, discarded with them (cumulative; not in solver.newton_iterations)",
        value: |p| saturate64(p.stats().rejected_iterations),
    },
    IntegerOutput {
        name: "solver.rejected_factorizations",
        description: "LU factorisations spent in failed step attempts since the start (cumulative; not in solver.factorizations)",
        value: |p| saturate64(p.stats().rejected_factorisations),
    },
    IntegerOutput {
        name: "solver.steps",
        description: "internal steps completed since the start (cumulative)",
        value: |p| saturate64(p.stats().steps),
    },
];
