//! FMI 2.0 co-simulation binding of the NetPocket plant, thin: it declares the variables of
//! `docs/design/system.md` §6 (NetPocket) and every field of [`PlantParams`], and maps them
//! onto [`Plant`]. No physics lives here.
//!
//! - Inputs `torque[1..3]` (N m, body) and `force[1..3]` (N, inertial), held over a step and
//!   checked for finiteness at the step ([`Plant::set_inputs`]).
//! - Outputs: the spacecraft and target states, contact, the torque estimate (and its true
//!   value), the net's load on the spacecraft, `phase`, energies, total momentum, solver
//!   statistics and the rod angle ([`REAL_OUTPUTS`], [`INTEGER_OUTPUTS`]).
//! - Parameters: [`REAL_PARAMETERS`], [`INTEGER_PARAMETERS`], `winch.enabled` (Boolean) and
//!   `vtk_dir` (String), named as [`PlantParams::validate`] names them, so a refusal at
//!   `fmi2ExitInitializationMode` names the FMU variable. The initial spacecraft motion
//!   (`sc.q0`, `sc.r0`, `sc.v0`, `sc.w0`) and `target.q0` go to [`Plant::set_initial_motion`].
//!   Tunable (settable between steps): the solver's step, tolerance, iteration and halving
//!   limits, `net.rayleigh_beta` and the sequence timing, all read by the plant at each step;
//!   everything structural (mesh, shapes, materials, masses) is fixed.
//! - Time: the plant integrates the time since `fmi2SetupExperiment`'s start time t0, so
//!   `fmi2DoStep(t, h)` is [`Plant::step_to`]`(t + h - t0)` and every schedule parameter
//!   counts from the start. A step needing more than [`MAX_INTERNAL_STEPS_PER_CALL`] internal
//!   steps is `fmi2Discard` before any work; a [`PlantError::Discard`] is `fmi2Discard` with
//!   the plant's last good time.
//! - Ranges: every parameter and input declares the closed range it accepts (`min`, `max`,
//!   and the same in its description); the layer refuses a value outside at `fmi2SetReal`
//!   naming the variable; joint constraints are checked at `fmi2ExitInitializationMode`. FMU state: `Clone`, and for serialisation
//!   the parameters followed by the plant's own bytes ([`Plant::write_state`]).
//! - Logging: the Newton solver's trace ([`Plant::step_to_traced`]) goes to the importer's
//!   logger under [`LOG_NEWTON`] while `fmi2SetDebugLogging` has it on; nothing is printed.

use std::cell::{Cell, OnceCell};

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use netpocket_fmi::{
    InstantiateContext, LibraryStatic, Model, ModelDescription, ModelLog, ScalarVariable,
    StateError, StateReader, StateWriter, StepOutcome, Unit,
};

use crate::capture::params::{ParamError, PlantParams, TargetShape, VtkParams};
use crate::capture::state_bytes;
use crate::plant::{Plant, PlantError};

mod variables;
pub use variables::*;

/// Value references (per base type).
pub mod vr {
    /// Real `torque[1..3]`, N m, body frame.
    pub const TORQUE: u32 = 0;
    /// Real `force[1..3]`, N, inertial frame.
    pub const FORCE: u32 = 3;
    /// Real outputs: `OUTPUTS + k` is the k-th component of [`super::REAL_OUTPUTS`] in order
    /// (`sc.q[1..4]` = 10..13, `sc.w` 14..16, `sc.r` 17..19, `sc.v` 20..22, as before).
    pub const OUTPUTS: u32 = 10;
    /// Real parameters: `PARAMETERS + k` is the k-th component of [`super::REAL_PARAMETERS`].
    pub const PARAMETERS: u32 = 200;
    /// Integer outputs: `INTEGER_OUTPUTS + k` is [`super::INTEGER_OUTPUTS`]`[k]`.
    pub const INTEGER_OUTPUTS: u32 = 0;
    /// Integer parameters: `INTEGER_PARAMETERS + k` is [`super::INTEGER_PARAMETERS`]`[k]`.
    pub const INTEGER_PARAMETERS: u32 = 100;
    /// Boolean `winch.enabled`.
    pub const WINCH_ENABLED: u32 = 0;
    /// String `vtk_dir`.
    pub const VTK_DIR: u32 = 0;
}

/// The log category of the Newton solver's trace: one message per iteration, refactorisation,
/// factorisation and increment, tens to hundreds per communication step.
pub const LOG_NEWTON: &str = "logNewton";

/// Bound of the input `force[1..3]` (N): 1e6, four orders of magnitude beyond the commands
/// of the scenarios (55 N at most) on a 1210 kg spacecraft (an input beyond it is refused at
/// fmi2SetReal naming it, rather than failing Newton later).
pub const MAX_FORCE: f64 = 1e6;

/// Bound of the input `torque[1..3]` (N m): 1e5, three orders of magnitude beyond the
/// commands of the scenarios (36 N m at most), 23 rad/s^2 on the smallest paper moment
/// (4282 kg m^2). Two 10 ms steps from rest at 1e5 N m take 119 Newton iterations; at 1e6 N m
/// the whipped net makes Newton fail at every step length.
pub const MAX_TORQUE: f64 = 1e5;

/// Bound of the initial positions `sc.r0` and `target.r0` (m): 100. The plant's inertial
/// frame is local: it leaves out the orbital (Hill) accelerations, about `3 n^2 r`
/// (3.6e-4 m/s^2 at 100 m in low Earth orbit, 7 cm over a 20 s capture, the escape
/// scenario's drift), which grow with the distance from the frame's origin. The roundoff of
/// the net's coordinates grows with it too: from 1 km Newton retries and needs five times the
/// iterations, from 10 km it fails at every step length.
pub const MAX_POSITION: f64 = 100.0;

/// Bound of the initial velocities `sc.v0` and `target.v0` (m/s): 10, a hundred times the
/// fastest approach the scenarios study (0.1 m/s, the quick scenario; the paper's escape is
/// 5 mm/s). At 1,000 m/s a body crosses 5 m in one default internal step and the contact
/// makes Newton fail at every step length.
pub const MAX_SPEED: f64 = 10.0;

/// Most internal steps one `fmi2DoStep` takes: 4,000 (20 s, the whole scenario, at the
/// default 5 ms step). A communication step that needs more is discarded before any work, so
/// that every call returns within a bounded time whatever step the importer asks for.
pub const MAX_INTERNAL_STEPS_PER_CALL: f64 = 4000.0;

/// Accepted deviation of |q| from 1 for `sc.q0` and `target.q0` (then normalised).
pub const QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

/// Everything the FMU's parameters set: the plant's parameters plus what the binding composes
/// (the target shape from its Integer kind and dimensions, the initial motion).
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// The plant parameters (the target shape is composed from the fields below at build).
    pub plant: PlantParams,
    /// `target.shape`: 0 sphere, 1 box, 2 cylinder.
    pub target_shape: i32,
    /// `target.radius` (m): sphere and cylinder radius.
    pub target_radius: f64,
    /// `target.half_extents[1..3]` (m): box half-extents along the target body axes.
    pub target_half_extents: [f64; 3],
    /// `target.half_height` (m): cylinder half-height along the target body y axis.
    pub target_half_height: f64,
    /// `sc.q0[1..4]`: initial spacecraft attitude (Hamilton, scalar first, body to inertial).
    pub sc_q0: [f64; 4],
    /// `sc.r0[1..3]` (m, inertial).
    pub sc_r0: [f64; 3],
    /// `sc.v0[1..3]` (m/s, inertial).
    pub sc_v0: [f64; 3],
    /// `sc.w0[1..3]` (rad/s, body).
    pub sc_w0: [f64; 3],
    /// `target.q0[1..4]`: initial target attitude (Hamilton, scalar first, body to inertial).
    pub target_q0: [f64; 4],
}

impl Default for Settings {
    fn default() -> Self {
        // VtkParams' interval is 0 (no output); 0.1 s makes `vtk_dir` alone enough.
        let plant = PlantParams {
            vtk: VtkParams {
                dir: String::new(),
                interval: 0.1,
            },
            ..PlantParams::default()
        };
        let radius = match plant.target.shape {
            TargetShape::Sphere { radius } => radius,
            _ => 2.0,
        };
        Self {
            plant,
            target_shape: 0,
            target_radius: radius,
            target_half_extents: [1.5; 3],
            target_half_height: 1.5,
            sc_q0: [1.0, 0.0, 0.0, 0.0],
            sc_r0: [0.0; 3],
            sc_v0: [0.0; 3],
            sc_w0: [0.0; 3],
            target_q0: [1.0, 0.0, 0.0, 0.0],
        }
    }
}

fn unit_quaternion(name: &str, q: &[f64; 4]) -> Result<UnitQuaternion<f64>, ParamError> {
    for (i, x) in q.iter().enumerate() {
        ParamError::finite(&format!("{name}[{}]", i + 1), *x)?;
    }
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    if (n - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
        return Err(ParamError::new(
            format!("{name}[1..4]"),
            format!("quaternion norm {n} is not within {QUATERNION_NORM_TOLERANCE} of 1"),
        ));
    }
    Ok(UnitQuaternion::from_quaternion(Quaternion::new(
        q[0], q[1], q[2], q[3],
    )))
}

fn finite_vector(name: &str, v: &[f64; 3]) -> Result<Vector3<f64>, ParamError> {
    for (i, x) in v.iter().enumerate() {
        ParamError::finite(&format!("{name}[{}]", i + 1), *x)?;
    }
    Ok(Vector3::from(*v))
}

/// The initial motion of [`Plant::set_initial_motion`].
struct InitialMotion {
    sc_q: UnitQuaternion<f64>,
    sc_r: Vector3<f64>,
    sc_v: Vector3<f64>,
    sc_w: Vector3<f64>,
    target_q: UnitQuaternion<f64>,
}

impl Settings {
    /// The plant parameters with the target shape composed from `target.shape` and its
    /// dimensions; an error naming `target.shape` if the kind is not 0, 1 or 2.
    pub fn plant_params(&self) -> Result<PlantParams, ParamError> {
        let mut p = self.plant.clone();
        p.target.shape = match self.target_shape {
            0 => TargetShape::Sphere {
                radius: self.target_radius,
            },
            1 => TargetShape::Box {
                half_extents: self.target_half_extents,
            },
            2 => TargetShape::Cylinder {
                radius: self.target_radius,
                half_height: self.target_half_height,
            },
            k => {
                return Err(ParamError::new(
                    "target.shape",
                    format!("must be 0 (sphere), 1 (box) or 2 (cylinder), got {k}"),
                ))
            }
        };
        Ok(p)
    }

    fn initial_motion(&self) -> Result<Option<InitialMotion>, ParamError> {
        let d = Settings::default();
        let m = InitialMotion {
            sc_q: unit_quaternion("sc.q0", &self.sc_q0)?,
            sc_r: finite_vector("sc.r0", &self.sc_r0)?,
            sc_v: finite_vector("sc.v0", &self.sc_v0)?,
            sc_w: finite_vector("sc.w0", &self.sc_w0)?,
            target_q: unit_quaternion("target.q0", &self.target_q0)?,
        };
        let at_rest = (
            self.sc_q0,
            self.sc_r0,
            self.sc_v0,
            self.sc_w0,
            self.target_q0,
        ) == (d.sc_q0, d.sc_r0, d.sc_v0, d.sc_w0, d.target_q0);
        Ok((!at_rest).then_some(m))
    }

    /// Builds the plant at t = 0 (with `vtk` false, without ParaView output: a preview).
    pub fn build_plant(&self, vtk: bool) -> Result<Plant, String> {
        let mut p = self.plant_params().map_err(|e| e.to_string())?;
        if !vtk {
            p.vtk.dir.clear();
        }
        let motion = self.initial_motion().map_err(|e| e.to_string())?;
        let mut plant = Plant::new(p).map_err(|e| e.to_string())?;
        if let Some(m) = motion {
            plant
                .set_initial_motion(m.sc_q, m.sc_r, m.sc_v, m.sc_w, m.target_q)
                .map_err(|e| e.to_string())?;
        }
        Ok(plant)
    }
}

fn components(name: &str, n: usize) -> Vec<String> {
    if n == 1 {
        vec![name.to_string()]
    } else {
        (1..=n).map(|i| format!("{name}[{i}]")).collect()
    }
}

/// (table index, component) of each Real parameter value reference, in order.
fn real_parameter_slots() -> &'static [(usize, usize)] {
    static S: LibraryStatic<Vec<(usize, usize)>> = LibraryStatic::new();
    S.get_or_init(|| {
        let d = Settings::default();
        REAL_PARAMETERS
            .iter()
            .enumerate()
            .flat_map(|(k, p)| (0..(p.get)(&d).len()).map(move |i| (k, i)))
            .collect()
    })
}

/// (table index, component) of each Real output value reference, in order.
fn real_output_slots() -> &'static [(usize, usize)] {
    static S: LibraryStatic<Vec<(usize, usize)>> = LibraryStatic::new();
    S.get_or_init(|| {
        REAL_OUTPUTS
            .iter()
            .enumerate()
            .flat_map(|(k, o)| (0..o.len).map(move |i| (k, i)))
            .collect()
    })
}

fn build_description() -> ModelDescription {
    let d = Settings::default();
    let mut b = ModelDescription::builder("NetPocket", "NetPocket")
        .description("NetPocket plant: the spacecraft with eight closing rods, the ANCF net pocket hung from its root ring and rods, the optional winch line, the target rigid body and Hertz-type net-target contact with friction, advanced by one coupled implicit step; capture from the start time of the experiment over rod.t_close, then tow; every schedule time counts from the start time")
        .default_experiment(0.0, 20.0, 0.01)
        .log_category(LOG_NEWTON, "Newton solver trace of the plant's internal steps: every iteration's residual, each refactorisation and why, factorisation cost, increments and failed attempts (verbose: tens to hundreds of messages per communication step)")
        .unit(Unit::si("N.s", [1, 1, -1, 0, 0, 0, 0, 0]))
        .unit(Unit::si("N.m.s", [1, 2, -1, 0, 0, 0, 0, 0]));
    for (base, name, unit, desc, bound) in [
        (
            vr::TORQUE,
            "torque",
            "N.m",
            "control torque on the spacecraft, body frame",
            MAX_TORQUE,
        ),
        (
            vr::FORCE,
            "force",
            "N",
            "control force on the spacecraft, inertial frame",
            MAX_FORCE,
        ),
    ] {
        for (i, n) in components(name, 3).iter().enumerate() {
            b = b.variable(
                ScalarVariable::real_input(n, base + i as u32, 0.0, unit, desc)
                    .min(-bound)
                    .max(bound)
                    .range_in_description(),
            );
        }
    }
    let mut k = 0u32;
    for o in REAL_OUTPUTS {
        for n in components(o.name, o.len) {
            b = b.variable(ScalarVariable::real_output(
                &n,
                vr::OUTPUTS + k,
                o.unit,
                o.description,
            ));
            b = b.output_dependencies(&n, &[]);
            k += 1;
        }
    }
    for (j, o) in INTEGER_OUTPUTS.iter().enumerate() {
        b = b.variable(ScalarVariable::integer_output(
            o.name,
            vr::INTEGER_OUTPUTS + j as u32,
            o.description,
        ));
        b = b.output_dependencies(o.name, &[]);
    }
    let mut k = 0u32;
    for p in REAL_PARAMETERS {
        let starts = (p.get)(&d);
        for (i, n) in components(p.name, starts.len()).iter().enumerate() {
            let mut v = ScalarVariable::real_parameter(
                n,
                vr::PARAMETERS + k,
                starts[i],
                p.unit,
                p.description,
            );
            if p.min.is_finite() {
                v = v.min(p.min);
            }
            if p.max.is_finite() {
                v = v.max(p.max);
            }
            v = v.range_in_description();
            if p.tunable {
                v = v.tunable();
            }
            b = b.variable(v);
            k += 1;
        }
    }
    for (j, p) in INTEGER_PARAMETERS.iter().enumerate() {
        let mut v = ScalarVariable::integer_parameter(
            p.name,
            vr::INTEGER_PARAMETERS + j as u32,
            (p.get)(&d),
            p.description,
        )
        .min(p.min as f64)
        .max(p.max as f64)
        .range_in_description();
        if p.tunable {
            v = v.tunable();
        }
        b = b.variable(v);
    }
    b = b.variable(ScalarVariable::boolean_parameter(
        "winch.enabled",
        vr::WINCH_ENABLED,
        d.plant.winch.enabled,
        "whether the winch cords exist: two per module from the root ring to the mouth, each held at winch.hold_tension (off: the rods alone close the mouth)",
    ));
    b = b.variable(ScalarVariable::string_parameter(
        "vtk_dir",
        vr::VTK_DIR,
        &d.plant.vtk.dir,
        "directory of the ParaView output (capture.pvd and .vtu frames every vtk_interval); empty: no output",
    ));
    b.build()
        .expect("NetPocket description is valid (unit-tested)")
}

fn idx(v: u32, base: u32, n: usize) -> Option<usize> {
    (v >= base && ((v - base) as usize) < n).then(|| (v - base) as usize)
}

/// The NetPocket FMU model.
#[derive(Debug, Clone)]
pub struct NetPocket {
    settings: Settings,
    torque: [f64; 3],
    force: [f64; 3],
    /// The plant, from `fmi2ExitInitializationMode` on.
    plant: Option<Plant>,
    /// Before initialisation: the plant the current parameters build, for reading initial
    /// outputs (without ParaView output); rebuilt after any parameter change.
    preview: OnceCell<Result<Box<Plant>, String>>,
    /// Energies and momenta of the current state.
    derived: Cell<Option<Derived>>,
    /// `fmi2SetupExperiment`'s start time t0 (s). The plant integrates the time since the
    /// start, `t - t0`, from 0: its schedules (rod closure, winch start, tow phase, the
    /// estimate's delay, ParaView frames) count from the start, as the paper's scenario
    /// times count from the capture start, and a run started at any t0 takes the internal
    /// steps of one started at 0.
    start_time: f64,
}

impl NetPocket {
    /// The parameters as set.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// The plant (after initialisation).
    pub fn plant(&self) -> Option<&Plant> {
        self.plant.as_ref()
    }

    fn view(&self) -> Result<&Plant, String> {
        if let Some(p) = &self.plant {
            return Ok(p);
        }
        self.preview
            .get_or_init(|| self.settings.build_plant(false).map(Box::new))
            .as_deref()
            .map_err(|e| e.clone())
    }

    fn derived(&self, p: &Plant) -> Derived {
        if let Some(d) = self.derived.get() {
            return d;
        }
        let d = Derived::of(p);
        self.derived.set(Some(d));
        d
    }

    fn parameters_changed(&mut self) {
        self.preview = OnceCell::new();
        self.derived.set(None);
    }

    /// After a tunable parameter changed with the plant running: hand the new parameters to
    /// the plant if they validate, else restore the old value (`undo`) and refuse.
    fn retune(&mut self, undo: impl FnOnce(&mut Settings)) -> Result<(), String> {
        let Some(plant) = self.plant.as_mut() else {
            self.parameters_changed();
            return Ok(());
        };
        match self
            .settings
            .plant_params()
            .and_then(|p| p.validate().map(|_| p))
        {
            Ok(p) => {
                plant.params = p;
                Ok(())
            }
            Err(e) => {
                undo(&mut self.settings);
                Err(e.to_string())
            }
        }
    }

    /// Restores `settings`' tunable values into a copy of `base` (to compare structure).
    fn with_tunables(base: &Settings, from: &Settings) -> Settings {
        let mut s = base.clone();
        for p in REAL_PARAMETERS.iter().filter(|p| p.tunable) {
            (p.get_mut)(&mut s).copy_from_slice((p.get)(from));
        }
        for p in INTEGER_PARAMETERS.iter().filter(|p| p.tunable) {
            (p.set)(&mut s, (p.get)(from)).expect("a value read from valid settings");
        }
        s
    }
}

impl Model for NetPocket {
    /// The net kernel's tangent buffer, faer's matrix product and the element helpers' channels
    /// keep thread-local buffers with destructors: on a thread of the instance's own, so that
    /// `dlclose` unmaps the library.
    const OWN_THREAD: bool = true;

    fn description() -> &'static ModelDescription {
        static D: LibraryStatic<ModelDescription> = LibraryStatic::new();
        D.get_or_init(build_description)
    }

    fn instantiate(_ctx: &InstantiateContext) -> Result<Self, String> {
        Ok(NetPocket {
            settings: Settings::default(),
            torque: [0.0; 3],
            force: [0.0; 3],
            plant: None,
            preview: OnceCell::new(),
            derived: Cell::new(None),
            start_time: 0.0,
        })
    }

    fn get_real(&self, v: u32) -> Result<f64, String> {
        if let Some(i) = idx(v, vr::TORQUE, 3) {
            return Ok(self.torque[i]);
        }
        if let Some(i) = idx(v, vr::FORCE, 3) {
            return Ok(self.force[i]);
        }
        if let Some(s) = idx(v, vr::PARAMETERS, real_parameter_slots().len()) {
            let (k, i) = real_parameter_slots()[s];
            return Ok((REAL_PARAMETERS[k].get)(&self.settings)[i]);
        }
        if let Some(s) = idx(v, vr::OUTPUTS, real_output_slots().len()) {
            let (k, i) = real_output_slots()[s];
            let p = self.view()?;
            let d = self.derived(p);
            return Ok((REAL_OUTPUTS[k].value)(p, &d, i));
        }
        Err(format!("no Real variable with value reference {v}"))
    }

    fn set_real(&mut self, v: u32, x: f64) -> Result<(), String> {
        if let Some(i) = idx(v, vr::TORQUE, 3) {
            self.torque[i] = x;
            return Ok(());
        }
        if let Some(i) = idx(v, vr::FORCE, 3) {
            self.force[i] = x;
            return Ok(());
        }
        if let Some(s) = idx(v, vr::PARAMETERS, real_parameter_slots().len()) {
            let (k, i) = real_parameter_slots()[s];
            let p = &REAL_PARAMETERS[k];
            if self.plant.is_some() && !p.tunable {
                return Err(format!("{} is fixed after initialisation", p.name));
            }
            let old = (p.get)(&self.settings)[i];
            (p.get_mut)(&mut self.settings)[i] = x;
            return self.retune(|s| (p.get_mut)(s)[i] = old);
        }
        Err(format!(
            "no settable Real variable with value reference {v}"
        ))
    }

    fn get_integer(&self, v: u32) -> Result<i32, String> {
        if let Some(k) = idx(v, vr::INTEGER_PARAMETERS, INTEGER_PARAMETERS.len()) {
            return Ok((INTEGER_PARAMETERS[k].get)(&self.settings));
        }
        if let Some(k) = idx(v, vr::INTEGER_OUTPUTS, INTEGER_OUTPUTS.len()) {
            return Ok((INTEGER_OUTPUTS[k].value)(self.view()?));
        }
        Err(format!("no Integer variable with value reference {v}"))
    }

    fn set_integer(&mut self, v: u32, x: i32) -> Result<(), String> {
        let Some(k) = idx(v, vr::INTEGER_PARAMETERS, INTEGER_PARAMETERS.len()) else {
            return Err(format!(
                "no settable Integer variable with value reference {v}"
            ));
        };
        let p = &INTEGER_PARAMETERS[k];
        if self.plant.is_some() && !p.tunable {
            return Err(format!("{} is fixed after initialisation", p.name));
        }
        let old = (p.get)(&self.settings);
        (p.set)(&mut self.settings, x).map_err(|e| format!("{} = {x}: {e}", p.name))?;
        self.retune(|s| {
            (p.set)(s, old).expect("the previous value was accepted");
        })
    }

    fn get_boolean(&self, v: u32) -> Result<bool, String> {
        match v {
            vr::WINCH_ENABLED => Ok(self.settings.plant.winch.enabled),
            _ => Err(format!("no Boolean variable with value reference {v}")),
        }
    }

    fn set_boolean(&mut self, v: u32, x: bool) -> Result<(), String> {
        match v {
            vr::WINCH_ENABLED if self.plant.is_none() => {
                self.settings.plant.winch.enabled = x;
                self.parameters_changed();
                Ok(())
            }
            vr::WINCH_ENABLED => Err("winch.enabled is fixed after initialisation".into()),
            _ => Err(format!(
                "no settable Boolean variable with value reference {v}"
            )),
        }
    }

    fn get_string(&self, v: u32) -> Result<String, String> {
        match v {
            vr::VTK_DIR => Ok(self.settings.plant.vtk.dir.clone()),
            _ => Err(format!("no String variable with value reference {v}")),
        }
    }

    fn set_string(&mut self, v: u32, x: &str) -> Result<(), String> {
        match v {
            vr::VTK_DIR if self.plant.is_none() => {
                self.settings.plant.vtk.dir = x.to_string();
                self.parameters_changed();
                Ok(())
            }
            vr::VTK_DIR => Err("vtk_dir is fixed after initialisation".into()),
            _ => Err(format!(
                "no settable String variable with value reference {v}"
            )),
        }
    }

    fn setup_experiment(
        &mut self,
        start_time: f64,
        _stop: Option<f64>,
        _tolerance: Option<f64>,
    ) -> Result<(), String> {
        self.start_time = start_time;
        Ok(())
    }

    fn exit_initialization(&mut self) -> Result<(), String> {
        let plant = self.settings.build_plant(true)?;
        self.plant = Some(plant);
        self.parameters_changed();
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64) -> StepOutcome {
        self.do_step_with_log(t, h, ModelLog::NONE)
    }

    fn do_step_with_log(&mut self, t: f64, h: f64, log: ModelLog<'_>) -> StepOutcome {
        let Some(plant) = self.plant.as_mut() else {
            return StepOutcome::Error(
                "the plant is not initialised (call fmi2ExitInitializationMode first)".into(),
            );
        };
        self.derived.set(None);
        if let Err(e) = plant.set_inputs(Vector3::from(self.force), Vector3::from(self.torque)) {
            return StepOutcome::Error(format!("input {}: {}", e.variable, e.reason));
        }
        // The plant's time is the time since the start; the end of the step in it.
        let t0 = self.start_time;
        let end = (t + h) - t0;
        let step = plant.params.solver.step;
        let internal = (end - plant.time()) / step;
        if internal > MAX_INTERNAL_STEPS_PER_CALL {
            return StepOutcome::Discard {
                reason: format!(
                    "communicationStepSize {h} s needs {internal:.3e} internal steps of solver.step = {step} s, more than the {MAX_INTERNAL_STEPS_PER_CALL} one fmi2DoStep takes; use communication steps of at most {} s",
                    MAX_INTERNAL_STEPS_PER_CALL * step
                ),
                last_successful_time: t,
            };
        }
        let stepped = if log.enabled(LOG_NEWTON) {
            plant.step_to_traced(end, &mut |line| log.log(LOG_NEWTON, line))
        } else {
            plant.step_to(end)
        };
        match stepped {
            Ok(()) => StepOutcome::Completed,
            Err(PlantError::Discard(reason)) => StepOutcome::Discard {
                reason,
                last_successful_time: t0 + plant.time(),
            },
            Err(e @ PlantError::Param(_)) => StepOutcome::Error(e.to_string()),
        }
    }

    fn write_state(&self, w: &mut StateWriter) {
        for p in REAL_PARAMETERS {
            w.f64_slice((p.get)(&self.settings));
        }
        for p in INTEGER_PARAMETERS {
            w.i32((p.get)(&self.settings));
        }
        w.bool(self.settings.plant.winch.enabled);
        w.str(&self.settings.plant.vtk.dir);
        w.f64_slice(&self.torque);
        w.f64_slice(&self.force);
        w.f64(self.start_time);
        w.bool(self.plant.is_some());
        if let Some(p) = &self.plant {
            let mut pw = state_bytes::StateWriter::default();
            p.write_state(&mut pw);
            w.bytes(&pw.bytes);
        }
    }

    fn read_state(&mut self, r: &mut StateReader<'_>) -> Result<(), StateError> {
        let mut s = Settings::default();
        for p in REAL_PARAMETERS {
            r.f64_into((p.get_mut)(&mut s), p.name)?;
        }
        for p in INTEGER_PARAMETERS {
            let x = r.i32(p.name)?;
            (p.set)(&mut s, x).map_err(|e| StateError(format!("{}: {e}", p.name)))?;
        }
        s.plant.winch.enabled = r.bool("winch.enabled")?;
        s.plant.vtk.dir = r.string("vtk_dir")?;
        let mut torque = [0.0; 3];
        let mut force = [0.0; 3];
        r.f64_into(&mut torque, "torque")?;
        r.f64_into(&mut force, "force")?;
        let start_time = r.f64("start time")?;
        let plant = if r.bool("plant present")? {
            let bytes = r.bytes("plant state")?;
            // Same structure as the live plant: restore into it (tunables from the state),
            // else build the plant the saved parameters describe.
            let mut plant = match &self.plant {
                Some(p) if Self::with_tunables(&self.settings, &s) == s => {
                    let mut p = p.clone();
                    p.params = s.plant_params().map_err(|e| StateError(e.to_string()))?;
                    p
                }
                _ => s.build_plant(true).map_err(StateError)?,
            };
            plant.read_state(bytes).map_err(StateError)?;
            Some(plant)
        } else {
            None
        };
        self.settings = s;
        self.torque = torque;
        self.force = force;
        self.start_time = start_time;
        self.plant = plant;
        self.parameters_changed();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use netpocket_fmi::{Causality, FmuKind, VarType, Variability};

    fn model() -> NetPocket {
        let ctx = InstantiateContext {
            instance_name: "t".into(),
            kind: FmuKind::CoSimulation,
            resource_dir: None,
            logging_on: false,
        };
        NetPocket::instantiate(&ctx).unwrap()
    }

    fn vr_of(name: &str) -> u32 {
        NetPocket::description()
            .variable_by_name(name)
            .unwrap_or_else(|| panic!("{name} not declared"))
            .value_reference
    }

    fn real(m: &NetPocket, name: &str) -> f64 {
        m.get_real(vr_of(name)).unwrap()
    }

    fn set(m: &mut NetPocket, name: &str, x: f64) {
        m.set_real(vr_of(name), x).unwrap();
    }

    fn set_int(m: &mut NetPocket, name: &str, x: i32) {
        m.set_integer(vr_of(name), x).unwrap();
    }

    fn vec3(m: &NetPocket, name: &str) -> Vector3<f64> {
        Vector3::from_fn(|i, _| real(m, &format!("{name}[{}]", i + 1)))
    }

    fn run(m: &mut NetPocket, t0: f64, t1: f64, dt: f64) {
        let n = ((t1 - t0) / dt).round() as usize;
        for k in 0..n {
            let t = t0 + k as f64 * dt;
            assert_eq!(m.do_step(t, dt), StepOutcome::Completed, "step at {t} s");
        }
    }

    /// Every Real and Integer output (value reference order).
    fn all_outputs(m: &NetPocket) -> (Vec<f64>, Vec<i32>) {
        let reals = (0..real_output_slots().len() as u32)
            .map(|k| m.get_real(vr::OUTPUTS + k).unwrap())
            .collect();
        let ints = (0..INTEGER_OUTPUTS.len() as u32)
            .map(|k| m.get_integer(vr::INTEGER_OUTPUTS + k).unwrap())
            .collect();
        (reals, ints)
    }

    #[test]
    fn description_declares_every_system_md_variable_and_every_parameter() {
        let d = NetPocket::description();
        let mut names: Vec<(String, Causality)> = Vec::new();
        for (n, len) in [("torque", 3), ("force", 3)] {
            names.extend(
                components(n, len)
                    .into_iter()
                    .map(|s| (s, Causality::Input)),
            );
        }
        for (n, len) in [
            ("sc.q", 4),
            ("sc.w", 3),
            ("sc.r", 3),
            ("sc.v", 3),
            ("target.q", 4),
            ("target.w", 3),
            ("target.r", 3),
            ("target.v", 3),
            ("contact.force", 3),
            ("contact.force_norm", 1),
            ("contact.points", 1),
            ("contact.max_penetration", 1),
            ("contact.torque_est", 3),
            ("contact.torque_true", 3),
            ("net.force_on_sc", 3),
            ("net.torque_on_sc", 3),
            ("phase", 1),
            ("energy.kinetic", 1),
            ("energy.strain", 1),
            ("energy.total", 1),
            ("momentum.linear", 3),
            ("momentum.angular", 3),
            ("solver.newton_iterations", 1),
            ("solver.factorizations", 1),
            ("solver.step_retries", 1),
            ("solver.rejected_iterations", 1),
            ("solver.rejected_factorizations", 1),
            ("solver.steps", 1),
            ("rods.angle", 1),
        ] {
            names.extend(
                components(n, len)
                    .into_iter()
                    .map(|s| (s, Causality::Output)),
            );
        }
        for (n, len) in [
            ("sc.mass", 1),
            ("sc.inertia", 3),
            ("sc.q0", 4),
            ("sc.r0", 3),
            ("sc.v0", 3),
            ("sc.w0", 3),
            ("target.q0", 4),
            ("target.r0", 3),
            ("target.v0", 3),
            ("target.w0", 3),
            ("target.shape", 1),
            ("target.radius", 1),
            ("target.half_extents", 3),
            ("target.mass", 1),
            ("target.inertia", 3),
            ("net.n_around", 1),
            ("net.n_along", 1),
            ("contact.stiffness", 1),
            ("contact.damping_model", 1),
            ("torque_est.seed", 1),
            ("solver.step", 1),
            ("vtk_dir", 1),
            ("vtk_interval", 1),
            ("winch.enabled", 1),
        ] {
            names.extend(
                components(n, len)
                    .into_iter()
                    .map(|s| (s, Causality::Parameter)),
            );
        }
        for (n, c) in &names {
            let v = d
                .variable_by_name(n)
                .unwrap_or_else(|| panic!("{n} not declared"));
            assert_eq!(v.causality, *c, "{n}");
        }
        for n in [
            "contact.points",
            "phase",
            "solver.steps",
            "net.n_along",
            "target.shape",
        ] {
            assert_eq!(
                d.variable_by_name(n).unwrap().var_type(),
                VarType::Integer,
                "{n}"
            );
        }
        // Every Real parameter: start = the PlantParams default, a description, its bounds.
        let s = Settings::default();
        let p = PlantParams::default();
        for par in REAL_PARAMETERS {
            for (i, n) in components(par.name, (par.get)(&s).len()).iter().enumerate() {
                let v = d.variable_by_name(n).unwrap();
                assert_eq!(v.real().unwrap().start, Some((par.get)(&s)[i]), "{n}");
                assert!(!v.description.is_empty(), "{n}");
                let var = if par.tunable {
                    Variability::Tunable
                } else {
                    Variability::Fixed
                };
                assert_eq!(v.variability, var, "{n}");
            }
        }
        assert_eq!(real(&model(), "sc.mass"), p.spacecraft.mass);
        assert_eq!(real(&model(), "target.v0[2]"), p.target.v0[1]);
        assert_eq!(real(&model(), "solver.step"), p.solver.step);
        assert_eq!(
            model().get_integer(vr_of("net.n_around")).unwrap() as usize,
            p.net.n_around
        );
        assert_eq!(ModelDescription::from_xml(&d.to_xml()).unwrap(), *d);
        let e = d.default_experiment.as_ref().unwrap();
        assert_eq!(
            (e.start_time, e.stop_time, e.step_size),
            (0.0, 20.0, Some(0.01))
        );
    }

    /// 0.2 s of capture on the coarse 2 m mesh with constant inputs: every output finite, and
    /// the total linear momentum output changed by the impulse F t of the input force (the
    /// rods' drive, net forces and contact are internal).
    #[test]
    fn short_run_conserves_momentum_up_to_the_input_impulse() {
        let mut m = model();
        let f = [10.0, 50.0, -20.0];
        for i in 0..3 {
            set(&mut m, &format!("force[{}]", i + 1), f[i]);
            set(&mut m, &format!("torque[{}]", i + 1), [5.0, -3.0, 2.0][i]);
        }
        m.exit_initialization().unwrap();
        let p0 = vec3(&m, "momentum.linear");
        run(&mut m, 0.0, 0.2, 0.02);
        let (reals, ints) = all_outputs(&m);
        assert!(reals.iter().all(|x| x.is_finite()), "{reals:?}");
        let dp = vec3(&m, "momentum.linear") - p0;
        let impulse = Vector3::from(f) * 0.2;
        let err = (dp - impulse).norm() / impulse.norm();
        println!("dp {dp:?}, impulse {impulse:?}, relative error {err:.3e}, ints {ints:?}");
        assert!(err < 1e-6, "relative momentum error {err:.3e}");
        // Statistics: 0.2 s at h = 5 ms is 40 internal steps; capture phase.
        assert_eq!(m.get_integer(vr_of("solver.steps")).unwrap(), 40);
        assert_eq!(m.get_integer(vr_of("phase")).unwrap(), 0);
        let q = [1, 2, 3, 4].map(|i| real(&m, &format!("sc.q[{i}]")));
        assert!((q.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-12);
        let angle = real(&m, "rods.angle");
        let plant = m.plant().unwrap();
        assert!((plant.time() - 0.2).abs() < 1e-15);
        assert_eq!(angle, plant.params.rods.rod_angle(plant.time()).value);
        assert!(angle > 0.0);
    }

    /// Tilting, moving and spinning the whole assembly at t = 0 (sc.q0, sc.r0, sc.v0, sc.w0)
    /// is a rigid motion: the initial linear momentum is (m_sc + m_net) v0 + m_t v_t0 with
    /// m_net = rho_A 8 a L (the eight flat a x L modules), and with no input the tilted,
    /// displaced run reproduces the upright run in body terms: q(t) = q0 (x) q_upright(t),
    /// strain and kinetic energy unchanged (frame invariance).
    #[test]
    fn initial_motion_is_a_rigid_motion_of_the_assembly() {
        // The target at rest where the pocket holds it, in both runs (placed with the pocket).
        let target_body = Vector3::new(0.0, -7.8, 0.0);
        let mut up = model();
        set(&mut up, "sc.w0[2]", 0.01);
        set(&mut up, "target.v0[2]", 0.0);
        up.exit_initialization().unwrap();
        let mut tilted = model();
        let half = 0.3f64 / 2.0;
        let (c, s) = (half.cos(), half.sin());
        let axis = Vector3::new(1.0, 2.0, -0.5).normalize();
        let q0 =
            UnitQuaternion::from_quaternion(Quaternion::new(c, s * axis.x, s * axis.y, s * axis.z));
        let r0 = Vector3::new(3.0, 0.0, 0.0);
        let target_r0 = r0 + q0 * target_body;
        for (i, q) in [c, s * axis.x, s * axis.y, s * axis.z].iter().enumerate() {
            set(&mut tilted, &format!("sc.q0[{}]", i + 1), *q);
            set(&mut tilted, &format!("target.q0[{}]", i + 1), *q);
        }
        for i in 0..3 {
            set(&mut tilted, &format!("sc.r0[{}]", i + 1), r0[i]);
            set(&mut tilted, &format!("target.r0[{}]", i + 1), target_r0[i]);
        }
        set(&mut tilted, "sc.w0[2]", 0.01);
        set(&mut tilted, "target.v0[2]", 0.0);
        tilted.exit_initialization().unwrap();

        let mut moving = model();
        let v0 = [0.02, -0.01, 0.03];
        for i in 0..3 {
            set(&mut moving, &format!("sc.v0[{}]", i + 1), v0[i]);
        }
        moving.exit_initialization().unwrap();
        let p = PlantParams::default();
        let m_net = p.net.areal_density() * 8.0 * p.rods.ring_side * p.rods.rod_length;
        let expected = (p.spacecraft.mass + m_net) * Vector3::from(v0)
            + p.target.mass * Vector3::from(p.target.v0);
        let got = vec3(&moving, "momentum.linear");
        assert!(
            (got - expected).norm() < 1e-9 * expected.norm(),
            "{got:?} vs {expected:?}"
        );

        run(&mut up, 0.0, 0.1, 0.05);
        run(&mut tilted, 0.0, 0.1, 0.05);
        let q_up = UnitQuaternion::from_quaternion(Quaternion::new(
            real(&up, "sc.q[1]"),
            real(&up, "sc.q[2]"),
            real(&up, "sc.q[3]"),
            real(&up, "sc.q[4]"),
        ));
        let q_t = [1, 2, 3, 4].map(|i| real(&tilted, &format!("sc.q[{i}]")));
        let want = q0 * q_up;
        let want = [want.w, want.i, want.j, want.k];
        for i in 0..4 {
            assert!(
                (q_t[i] - want[i]).abs() < 1e-8,
                "q[{i}] {} vs {}",
                q_t[i],
                want[i]
            );
        }
        let r_want = r0 + q0 * vec3(&up, "sc.r");
        let r_err = (vec3(&tilted, "sc.r") - r_want).norm();
        println!("attitude {q_t:?} vs {want:?}, position error {r_err:e} m");
        assert!(r_err < 1e-8, "{r_err}");
        for n in ["energy.strain", "energy.kinetic"] {
            let (a, b) = (real(&up, n), real(&tilted, n));
            println!("{n}: upright {a:e}, tilted {b:e}");
            assert!((a - b).abs() <= 1e-6 * a.abs().max(1e-9), "{n}: {a} vs {b}");
        }
    }

    fn refusal(f: impl FnOnce(&mut NetPocket)) -> String {
        let mut m = model();
        f(&mut m);
        m.exit_initialization().unwrap_err()
    }

    #[test]
    fn bad_parameters_and_inputs_are_refused_naming_the_variable() {
        let e = refusal(|m| set(m, "sc.mass", -1.0));
        assert!(e.contains("sc.mass") && e.contains("> 0"), "{e}");
        let e = refusal(|m| set(m, "contact.stiffness", -5.0));
        assert!(e.contains("contact.stiffness"), "{e}");
        let e = refusal(|m| set_int(m, "net.n_around", 0));
        assert!(
            e.contains("net.n_around") && e.contains("zero mesh cells"),
            "{e}"
        );
        let e = refusal(|m| set(m, "target.radius", 7.5));
        assert!(
            e.contains("target.radius") && e.contains("larger than the pocket"),
            "{e}"
        );
        let e = refusal(|m| {
            set_int(m, "target.shape", 1);
            set(m, "target.half_extents[2]", 7.0);
        });
        assert!(e.contains("larger than the pocket"), "{e}");
        let e = refusal(|m| set(m, "sc.q0[1]", 0.0));
        assert!(e.contains("sc.q0[1..4]") && e.contains("norm 0"), "{e}");
        let e = refusal(|m| set(m, "target.q0[1]", 2.0));
        assert!(e.contains("target.q0[1..4]"), "{e}");
        let e = model().set_integer(vr_of("target.shape"), 5);
        // Accepted into the settings (the layer enforces the declared 0..2), refused at build:
        assert!(e.is_ok());
        let e = refusal(|m| set_int(m, "target.shape", 5));
        assert!(e.contains("target.shape"), "{e}");
        // A NaN input is refused at the step, naming it; nothing was stepped.
        let mut m = model();
        m.exit_initialization().unwrap();
        set(&mut m, "force[2]", f64::NAN);
        match m.do_step(0.0, 0.01) {
            StepOutcome::Error(e) => assert!(e.contains("force[2]") && e.contains("NaN"), "{e}"),
            o => panic!("NaN force accepted: {o:?}"),
        }
        assert_eq!(m.plant().unwrap().time(), 0.0);
        set(&mut m, "force[2]", 0.0);
        set(&mut m, "torque[3]", f64::INFINITY);
        match m.do_step(0.0, 0.01) {
            StepOutcome::Error(e) => assert!(e.contains("torque[3]"), "{e}"),
            o => panic!("infinite torque accepted: {o:?}"),
        }
        // Fixed parameters are refused after initialisation, tunables validated.
        assert!(m
            .set_real(vr_of("sc.mass"), 1000.0)
            .unwrap_err()
            .contains("sc.mass"));
        let e = m.set_real(vr_of("solver.step"), 0.5).unwrap_err();
        assert!(e.contains("solver.step"), "{e}");
        assert_eq!(real(&m, "solver.step"), 5e-3);
        set(&mut m, "solver.step", 2e-3);
        assert_eq!(m.plant().unwrap().params.solver.step, 2e-3);
    }

    /// A Newton that cannot converge (tolerance 1e-300, one iteration, no halving) discards
    /// the step at the last good time, with the plant's reason.
    #[test]
    fn a_failed_step_is_a_discard_at_the_last_good_time() {
        let mut m = model();
        m.exit_initialization().unwrap();
        run(&mut m, 0.0, 0.02, 0.01);
        set(&mut m, "solver.newton_tol", 1e-300);
        set_int(&mut m, "solver.max_newton_iter", 1);
        set_int(&mut m, "solver.max_step_halvings", 0);
        match m.do_step(0.02, 0.01) {
            StepOutcome::Discard {
                reason,
                last_successful_time,
            } => {
                assert!(!reason.is_empty());
                assert_eq!(last_successful_time, 0.02);
                assert_eq!(m.plant().unwrap().time(), 0.02);
            }
            o => panic!("expected a discard, got {o:?}"),
        }
    }

    /// A step that cannot converge spends exactly `max_newton_iter` residual evaluations in
    /// each of its `max_step_halvings + 1` attempts; all of them are counted as rejected work
    /// (`solver.rejected_iterations`, at least one factorisation per halved attempt, which has
    /// no matrix of its length) and none as completed steps' iterations.
    #[test]
    fn failed_attempts_count_as_rejected_work() {
        let mut m = model();
        m.exit_initialization().unwrap();
        run(&mut m, 0.0, 0.02, 0.01);
        let int = |m: &NetPocket, name: &str| m.get_integer(vr_of(name)).unwrap();
        let done = int(&m, "solver.newton_iterations");
        assert!(done > 0);
        assert_eq!(int(&m, "solver.rejected_iterations"), 0);
        assert_eq!(int(&m, "solver.rejected_factorizations"), 0);
        set(&mut m, "solver.newton_tol", 1e-300);
        set(&mut m, "solver.newton_dx_tol", 1e-300);
        set_int(&mut m, "solver.max_newton_iter", 7);
        set_int(&mut m, "solver.max_step_halvings", 2);
        assert!(matches!(m.do_step(0.02, 0.01), StepOutcome::Discard { .. }));
        assert_eq!(int(&m, "solver.newton_iterations"), done);
        assert_eq!(int(&m, "solver.step_retries"), 2);
        assert_eq!(int(&m, "solver.rejected_iterations"), 3 * 7);
        let lu = int(&m, "solver.rejected_factorizations");
        assert!((2..=3 * 7).contains(&lu), "{lu} rejected factorisations");
        let st = m.plant().unwrap().stats();
        assert_eq!(st.rejected_iterations, 21);
        assert_eq!(st.rejected_factorisations, lu as u64);
    }

    /// A step that cannot converge at any length (a tolerance no residual meets), with the
    /// most iterations and halvings the parameters allow, answers fmi2Discard once the failed
    /// attempts of the call have spent more than [`crate::plant::MAX_REJECTED_WORK_PER_CALL`],
    /// naming it: at most one attempt beyond the bound (`max_newton_iter` iterations, a
    /// factorisation at most per iteration), instead of 31 attempts of 1,000 iterations.
    #[test]
    fn a_step_that_fails_at_every_length_ends_within_the_work_bound() {
        use crate::plant::{FACTOR_COST_EVALS, MAX_REJECTED_WORK_PER_CALL};
        let mut m = model();
        set_int(&mut m, "net.n_around", 3);
        set_int(&mut m, "net.n_along", 6);
        m.exit_initialization().unwrap();
        run(&mut m, 0.0, 0.02, 0.01);
        set(&mut m, "solver.newton_tol", 1e-300);
        set(&mut m, "solver.newton_dx_tol", 1e-300);
        set_int(&mut m, "solver.max_newton_iter", 1000);
        set_int(&mut m, "solver.max_step_halvings", 30);
        let reason = match m.do_step(0.02, 0.01) {
            StepOutcome::Discard { reason, .. } => reason,
            o => panic!("expected a discard, got {o:?}"),
        };
        assert!(
            reason.contains("failed step attempts") && reason.contains("more than the 6000"),
            "{reason}"
        );
        let st = m.plant().unwrap().stats();
        let spent =
            st.rejected_iterations as f64 + FACTOR_COST_EVALS * st.rejected_factorisations as f64;
        let attempt = 1000.0 * (1.0 + FACTOR_COST_EVALS);
        assert!(
            spent > MAX_REJECTED_WORK_PER_CALL && spent <= MAX_REJECTED_WORK_PER_CALL + attempt,
            "{spent} residual evaluations' worth of failed work: {st:?}"
        );
    }

    /// Serialise at 0.1 s, run on to 0.2 s; the state restored into a fresh instance (plant
    /// rebuilt from the saved parameters) and into a clone (plant reused) both resume to
    /// bit-identical outputs.
    #[test]
    fn state_round_trip_resumes_bit_identically() {
        let mut m = model();
        set(&mut m, "target.v0[2]", -0.05);
        set(&mut m, "torque_est.noise_std[1]", 0.5);
        set(&mut m, "force[1]", 4.0);
        m.exit_initialization().unwrap();
        run(&mut m, 0.0, 0.1, 0.02);
        let mut w = StateWriter::new();
        m.write_state(&mut w);
        let bytes = w.into_bytes();
        let mut clone = m.clone();
        run(&mut clone, 0.1, 0.14, 0.02);
        run(&mut m, 0.1, 0.2, 0.02);

        let mut fresh = model();
        let mut r = StateReader::new(&bytes);
        fresh.read_state(&mut r).unwrap();
        r.finish().unwrap();
        assert_eq!(fresh.settings(), m.settings());
        run(&mut fresh, 0.1, 0.2, 0.02);
        let mut r = StateReader::new(&bytes);
        clone.read_state(&mut r).unwrap();
        run(&mut clone, 0.1, 0.2, 0.02);
        let want = all_outputs(&m);
        for got in [all_outputs(&fresh), all_outputs(&clone)] {
            assert_eq!(got.1, want.1);
            for (a, b) in got.0.iter().zip(&want.0) {
                assert_eq!(a.to_bits(), b.to_bits(), "{a} vs {b}");
            }
        }
        // Truncated bytes are refused with a reason, not a panic.
        let mut r = StateReader::new(&bytes[..bytes.len() - 9]);
        assert!(model().read_state(&mut r).is_err());
    }

    #[test]
    fn outputs_before_initialisation_show_the_initial_state() {
        let mut m = model();
        set(&mut m, "target.r0[3]", 0.5);
        assert_eq!(real(&m, "target.r[3]"), 0.5);
        assert_eq!(real(&m, "target.r[2]"), -7.8);
        assert_eq!(real(&m, "sc.q[1]"), 1.0);
        assert_eq!(m.get_integer(vr_of("solver.steps")).unwrap(), 0);
        set(&mut m, "sc.mass", -1.0);
        assert!(m
            .get_real(vr_of("sc.q[1]"))
            .unwrap_err()
            .contains("sc.mass"));
    }
}
