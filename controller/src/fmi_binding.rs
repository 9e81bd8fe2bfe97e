//! FMI 2.0 binding of the AttitudeController (co-simulation and model exchange), thin: it
//! declares the variables of `docs/design/system.md` §6 and every parameter of [`crate::params`], and maps
//! them onto [`Controller`]. No control law lives here.
//!
//! - Inputs `q[1..4]`, `w[1..3]`, `r[1..3]`, `v[1..3]`, `torque_est[1..3]`; outputs
//!   `torque[1..3]`, `force[1..3]`, `S[1..3]`, `d_hat[1..3]`, `att_err_deg[1..3]`,
//!   `att_err_angle_deg`, `saturated`; Integer parameter `mode`; the Real and Boolean
//!   parameters of [`REAL_PARAMETERS`] and [`BOOLEAN_PARAMETERS`] with their units and ranges.
//! - Outputs are evaluated from the current inputs and state when read (direct feedthrough).
//! - Co-simulation: `fmi2DoStep` is [`Controller::step`]. Model exchange: six continuous
//!   states `eso.y1[1..3]` (rad/s), `eso.y2[1..3]` (rad/s2), the time event T, one event
//!   indicator (the error-sign hysteresis).

use std::borrow::Cow;
use std::cell::Cell;

use netpocket_fmi::{
    Causality, EventUpdate, Initial, InstantiateContext, IntegratorStepAction, LibraryStatic,
    Model, ModelDescription, RealAttributes, ScalarVariable, StateError, StateReader, StateWriter,
    StepOutcome, TypedAttributes, Unit, Variability,
};

use crate::actuators::PwpfState;
use crate::controller::{Controller, Inputs, Mode, Outputs};
use crate::params::{ControllerParams, BOOLEAN_PARAMETERS, REAL_PARAMETERS};

/// Value references.
pub mod vr {
    /// Real `q[1..4]`.
    pub const Q: u32 = 0;
    /// Real `w[1..3]`.
    pub const W: u32 = 4;
    /// Real `r[1..3]`.
    pub const R: u32 = 7;
    /// Real `v[1..3]`.
    pub const V: u32 = 10;
    /// Real `torque_est[1..3]`.
    pub const TORQUE_EST: u32 = 13;
    /// Real `torque[1..3]`.
    pub const TORQUE: u32 = 20;
    /// Real `force[1..3]`.
    pub const FORCE: u32 = 23;
    /// Real `S[1..3]`.
    pub const S: u32 = 26;
    /// Real `d_hat[1..3]`.
    pub const D_HAT: u32 = 29;
    /// Real `att_err_deg[1..3]`.
    pub const ATT_ERR_DEG: u32 = 32;
    /// Real `att_err_angle_deg`.
    pub const ATT_ERR_ANGLE_DEG: u32 = 35;
    /// Real states `eso.y1[1..3]`, `eso.y2[1..3]`.
    pub const STATES: u32 = 40;
    /// Real derivatives `der(eso.y1[1..3])`, `der(eso.y2[1..3])`.
    pub const DERIVATIVES: u32 = 46;
    /// Real parameters: `PARAMETERS + i` is `REAL_PARAMETERS[i]`.
    pub const PARAMETERS: u32 = 100;
    /// Integer `mode`.
    pub const MODE: u32 = 0;
    /// Boolean `saturated`.
    pub const SATURATED: u32 = 0;
    /// Boolean parameters: `BOOLEANS + i` is `BOOLEAN_PARAMETERS[i]`.
    pub const BOOLEANS: u32 = 1;
}

const STATE_NAMES: [&str; 6] = [
    "eso.y1[1]",
    "eso.y1[2]",
    "eso.y1[3]",
    "eso.y2[1]",
    "eso.y2[2]",
    "eso.y2[3]",
];

fn fmi_unit(unit: &str) -> &str {
    if unit == "1" {
        ""
    } else {
        unit
    }
}

/// The inputs: name, first value reference, start values, unit, bound B of the accepted
/// range [-B, B] per component, description. The bounds are the physical envelope the laws
/// are meant for, far beyond the scenarios: |q_i| <= 1.5 (the largest |q| any q_norm_tol
/// admits; the norm is checked jointly), body rates 10 rad/s (573 deg/s; the spin scenario's
/// target turns at 2 deg/s), positions 1e7 m, speeds 1e4 m/s, torque estimates 1e9 N m. A
/// value outside is refused at fmi2SetReal naming the input, before the observer or the
/// laws integrate it.
#[allow(clippy::type_complexity)]
pub static INPUTS: [(&str, u32, &[f64], &str, f64, &str); 5] = [
    ("q", vr::Q, &[1.0, 0.0, 0.0, 0.0], "", 1.5, "spacecraft attitude quaternion (Hamilton, scalar first, body to inertial; |q| within q_norm_tol of 1 jointly)"),
    ("w", vr::W, &[0.0; 3], "rad/s", 10.0, "spacecraft body rates"),
    ("r", vr::R, &[0.0; 3], "m", 1e7, "spacecraft position, inertial"),
    ("v", vr::V, &[0.0; 3], "m/s", 1e4, "spacecraft velocity, inertial"),
    ("torque_est", vr::TORQUE_EST, &[0.0; 3], "N.m", 1e9, "model-based collision torque estimate on the spacecraft, body frame, about its centre of mass"),
];

/// Most observer RK4 steps one `fmi2DoStep` takes (about 0.1 s of CPU time at 0.1 us per
/// step): a communication step longer than this many `eso_step`s (1,000 s at the default
/// 1 ms) is discarded before any work, so that every call returns promptly.
pub const MAX_OBSERVER_STEPS_PER_CALL: f64 = 1e6;

fn build_description() -> ModelDescription {
    let d = ControllerParams::default();
    let mut b = ModelDescription::builder("AttitudeController", "AttitudeController")
        .description("Attitude and tow controller of the netted-pocket spacecraft: collision feedforward, fixed-time ESO and fast terminal sliding mode control (mode 5, the paper's hybrid), with FTSMC, SMC and PD baselines, per-axis limits, PWPF, tow guidance and position PD")
        .model_exchange(true)
        .event_indicators(1)
        .default_experiment(0.0, 20.0, 1e-3)
        .unit(Unit::si("1/s2", [0, 0, -2, 0, 0, 0, 0, 0]))
        .unit(Unit::si("rad/s2", [0, 0, -2, 0, 0, 0, 0, 1]))
        .unit(Unit::si("rad/s3", [0, 0, -3, 0, 0, 0, 0, 1]))
        .unit(Unit::si("N.m/s", [1, 2, -3, 0, 0, 0, 0, 0]))
        .unit(Unit::si("N.m.s", [1, 2, -1, 0, 0, 0, 0, 0]));
    for (name, base, starts, unit, bound, desc) in INPUTS {
        for (i, s) in starts.iter().enumerate() {
            let n = format!("{name}[{}]", i + 1);
            b = b.variable(
                ScalarVariable::real_input(&n, base + i as u32, *s, unit, desc)
                    .min(-bound)
                    .max(bound)
                    .range_in_description(),
            );
        }
    }
    let outputs: [(&str, u32, usize, &str, &str); 5] = [
        (
            "torque",
            vr::TORQUE,
            3,
            "N.m",
            "control torque on the spacecraft, body frame",
        ),
        (
            "force",
            vr::FORCE,
            3,
            "N",
            "control force on the spacecraft, inertial frame",
        ),
        (
            "S",
            vr::S,
            3,
            "rad/s",
            "sliding variable (FTSMC surface; standard SMC s in mode 1)",
        ),
        (
            "d_hat",
            vr::D_HAT,
            3,
            "N.m",
            "observer disturbance estimate J y2, body frame",
        ),
        (
            "att_err_deg",
            vr::ATT_ERR_DEG,
            3,
            "deg",
            "small-angle attitude error 2 sign(q_e0) q_e,i",
        ),
    ];
    for (name, base, n, unit, desc) in outputs {
        for i in 0..n {
            let nm = format!("{name}[{}]", i + 1);
            b = b.variable(ScalarVariable::real_output(
                &nm,
                base + i as u32,
                unit,
                desc,
            ));
        }
    }
    b = b.variable(ScalarVariable::real_output(
        "att_err_angle_deg",
        vr::ATT_ERR_ANGLE_DEG,
        "deg",
        "attitude error rotation angle",
    ));
    b = b.variable(ScalarVariable::boolean_output(
        "saturated",
        vr::SATURATED,
        "a torque or force limit clipped the command",
    ));
    let state_units = ["rad/s", "rad/s", "rad/s", "rad/s2", "rad/s2", "rad/s2"];
    for (i, n) in STATE_NAMES.iter().enumerate() {
        let what = if i < 3 {
            "observer estimate y1 of the body rate"
        } else {
            "observer estimate y2 of the residual angular acceleration"
        };
        b = b.variable(ScalarVariable::custom(
            n,
            vr::STATES + i as u32,
            Causality::Local,
            Variability::Continuous,
            Some(Initial::Calculated),
            TypedAttributes::Real(RealAttributes {
                unit: Some(state_units[i].to_string()),
                ..RealAttributes::default()
            }),
            what,
        ));
    }
    let der_units = ["rad/s2", "rad/s2", "rad/s2", "rad/s3", "rad/s3", "rad/s3"];
    for (i, n) in STATE_NAMES.iter().enumerate() {
        let der = format!("der({n})");
        b = b.variable(ScalarVariable::real_local(
            &der,
            vr::DERIVATIVES + i as u32,
            der_units[i],
            "observer state derivative",
        ));
        b = b.continuous_state(n, &der);
    }
    b = b.variable(
        ScalarVariable::integer_parameter("mode", vr::MODE, d.mode.index(), "control law: 0 PD, 1 standard SMC, 2 FTSMC, 3 FTSMC + ESO, 4 FF + FTSMC, 5 FF + FTSMC + ESO (the paper)")
            .min(0.0)
            .max(5.0)
            .range_in_description(),
    );
    for (i, p) in REAL_PARAMETERS.iter().enumerate() {
        b = b.variable(
            ScalarVariable::real_parameter(
                p.name,
                vr::PARAMETERS + i as u32,
                (p.get)(&d),
                fmi_unit(p.unit),
                p.description,
            )
            .min(p.min)
            .max(p.max)
            .range_in_description(),
        );
    }
    for (i, p) in BOOLEAN_PARAMETERS.iter().enumerate() {
        b = b.variable(ScalarVariable::boolean_parameter(
            p.name,
            vr::BOOLEANS + i as u32,
            (p.get)(&d),
            p.description,
        ));
    }
    b.build()
        .expect("AttitudeController description is valid (unit-tested)")
}

/// The AttitudeController FMU model.
#[derive(Debug, Clone)]
pub struct AttitudeController {
    params: ControllerParams,
    inputs: Inputs,
    controller: Option<Controller>,
    /// The instance time (s), as the importer counts it.
    time: f64,
    /// `fmi2SetupExperiment`'s start time (s). The controller runs on the time since the
    /// start, `time - start_time`: its schedules (`tow.t_start`, the observer switch `T`)
    /// count from the start of the experiment, as the plant's do.
    start_time: f64,
    cache: Cell<Option<Outputs>>,
}

fn idx(v: u32, base: u32, n: u32) -> Option<usize> {
    (v >= base && v < base + n).then(|| (v - base) as usize)
}

impl AttitudeController {
    fn input_slot(&mut self, v: u32) -> Option<&mut f64> {
        let i = &mut self.inputs;
        if let Some(k) = idx(v, vr::Q, 4) {
            Some(&mut i.q[k])
        } else if let Some(k) = idx(v, vr::W, 3) {
            Some(&mut i.w[k])
        } else if let Some(k) = idx(v, vr::R, 3) {
            Some(&mut i.r[k])
        } else if let Some(k) = idx(v, vr::V, 3) {
            Some(&mut i.v[k])
        } else if let Some(k) = idx(v, vr::TORQUE_EST, 3) {
            Some(&mut i.torque_est[k])
        } else {
            None
        }
    }

    /// The live controller, or before `fmi2ExitInitializationMode` one built and initialised
    /// from the current parameters and inputs (initial unknowns may be read in
    /// initialisation mode).
    fn controller(&self) -> Result<Cow<'_, Controller>, String> {
        match &self.controller {
            Some(c) => Ok(Cow::Borrowed(c)),
            None => {
                let mut c = Controller::new(self.params).map_err(|e| e.to_string())?;
                c.initialise(&self.inputs).map_err(|e| e.to_string())?;
                Ok(Cow::Owned(c))
            }
        }
    }

    /// The time since the start of the experiment (s) at the instance time `t` (s).
    fn since_start(&self, t: f64) -> f64 {
        t - self.start_time
    }

    fn outputs(&self) -> Result<Outputs, String> {
        if let Some(o) = self.cache.get() {
            return Ok(o);
        }
        let o = self
            .controller()?
            .outputs(self.since_start(self.time), &self.inputs)
            .map_err(|e| e.to_string())?;
        self.cache.set(Some(o));
        Ok(o)
    }

    fn controller_mut(&mut self) -> Result<&mut Controller, String> {
        self.cache.set(None);
        self.controller.as_mut().ok_or_else(|| {
            "the controller is not initialised (call fmi2ExitInitializationMode first)".to_string()
        })
    }
}

impl Model for AttitudeController {
    fn description() -> &'static ModelDescription {
        static D: LibraryStatic<ModelDescription> = LibraryStatic::new();
        D.get_or_init(build_description)
    }

    fn instantiate(_ctx: &InstantiateContext) -> Result<Self, String> {
        Ok(AttitudeController {
            params: ControllerParams::default(),
            inputs: Inputs::default(),
            controller: None,
            time: 0.0,
            start_time: 0.0,
            cache: Cell::new(None),
        })
    }

    fn get_real(&self, v: u32) -> Result<f64, String> {
        let i = &self.inputs;
        if let Some(k) = idx(v, vr::Q, 4) {
            return Ok(i.q[k]);
        }
        for (base, arr) in [
            (vr::W, &i.w),
            (vr::R, &i.r),
            (vr::V, &i.v),
            (vr::TORQUE_EST, &i.torque_est),
        ] {
            if let Some(k) = idx(v, base, 3) {
                return Ok(arr[k]);
            }
        }
        if let Some(k) = idx(v, vr::PARAMETERS, REAL_PARAMETERS.len() as u32) {
            return Ok((REAL_PARAMETERS[k].get)(&self.params));
        }
        if let Some(k) = idx(v, vr::STATES, 6) {
            return Ok(self.controller()?.states()[k]);
        }
        if let Some(k) = idx(v, vr::DERIVATIVES, 6) {
            return Ok(self
                .controller()?
                .derivatives(self.since_start(self.time), &self.inputs)
                .map_err(|e| e.to_string())?[k]);
        }
        let o = self.outputs()?;
        let x = if let Some(k) = idx(v, vr::TORQUE, 3) {
            o.torque[k]
        } else if let Some(k) = idx(v, vr::FORCE, 3) {
            o.force[k]
        } else if let Some(k) = idx(v, vr::S, 3) {
            o.s[k]
        } else if let Some(k) = idx(v, vr::D_HAT, 3) {
            o.d_hat[k]
        } else if let Some(k) = idx(v, vr::ATT_ERR_DEG, 3) {
            o.att_err_deg[k]
        } else if v == vr::ATT_ERR_ANGLE_DEG {
            o.att_err_angle_deg
        } else {
            return Err(format!("no Real variable with value reference {v}"));
        };
        Ok(x)
    }

    fn set_real(&mut self, v: u32, value: f64) -> Result<(), String> {
        self.cache.set(None);
        if let Some(slot) = self.input_slot(v) {
            *slot = value;
            return Ok(());
        }
        if let Some(k) = idx(v, vr::PARAMETERS, REAL_PARAMETERS.len() as u32) {
            let p = &REAL_PARAMETERS[k];
            if value < p.min || value > p.max {
                return Err(format!(
                    "{} = {value} is outside [{}, {}]",
                    p.name, p.min, p.max
                ));
            }
            (p.set)(&mut self.params, value);
            return Ok(());
        }
        Err(format!(
            "no settable Real variable with value reference {v}"
        ))
    }

    fn get_integer(&self, v: u32) -> Result<i32, String> {
        match v {
            vr::MODE => Ok(self.params.mode.index()),
            _ => Err(format!("no Integer variable with value reference {v}")),
        }
    }

    fn set_integer(&mut self, v: u32, value: i32) -> Result<(), String> {
        match v {
            vr::MODE => {
                self.params.mode = Mode::from_index(value).map_err(|e| e.to_string())?;
                self.cache.set(None);
                Ok(())
            }
            _ => Err(format!(
                "no settable Integer variable with value reference {v}"
            )),
        }
    }

    fn get_boolean(&self, v: u32) -> Result<bool, String> {
        if v == vr::SATURATED {
            return Ok(self.outputs()?.saturated);
        }
        match idx(v, vr::BOOLEANS, BOOLEAN_PARAMETERS.len() as u32) {
            Some(k) => Ok((BOOLEAN_PARAMETERS[k].get)(&self.params)),
            None => Err(format!("no Boolean variable with value reference {v}")),
        }
    }

    fn set_boolean(&mut self, v: u32, value: bool) -> Result<(), String> {
        match idx(v, vr::BOOLEANS, BOOLEAN_PARAMETERS.len() as u32) {
            Some(k) => {
                (BOOLEAN_PARAMETERS[k].set)(&mut self.params, value);
                self.cache.set(None);
                Ok(())
            }
            None => Err(format!(
                "no settable Boolean variable with value reference {v}"
            )),
        }
    }

    fn setup_experiment(
        &mut self,
        start_time: f64,
        _stop: Option<f64>,
        _tol: Option<f64>,
    ) -> Result<(), String> {
        self.time = start_time;
        self.start_time = start_time;
        self.cache.set(None);
        Ok(())
    }

    fn exit_initialization(&mut self) -> Result<(), String> {
        let mut c = Controller::new(self.params).map_err(|e| e.to_string())?;
        c.initialise(&self.inputs).map_err(|e| e.to_string())?;
        self.controller = Some(c);
        self.cache.set(None);
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64) -> StepOutcome {
        let steps = h / self.params.eso_step;
        if steps > MAX_OBSERVER_STEPS_PER_CALL {
            return StepOutcome::Discard {
                reason: format!(
                    "communicationStepSize {h} s is {steps:.3e} observer steps of eso_step = {} s, more than the {MAX_OBSERVER_STEPS_PER_CALL:e} one fmi2DoStep takes; use communication steps of at most {:e} s",
                    self.params.eso_step,
                    MAX_OBSERVER_STEPS_PER_CALL * self.params.eso_step
                ),
                last_successful_time: t,
            };
        }
        let inputs = self.inputs;
        let since_start = self.since_start(t);
        let result = match self.controller_mut() {
            Ok(c) => c.step(since_start, h, &inputs).map_err(|e| e.to_string()),
            Err(e) => Err(e),
        };
        match result {
            Ok(_) => {
                self.time = t + h;
                StepOutcome::Completed
            }
            Err(e) => StepOutcome::Error(e),
        }
    }

    fn write_state(&self, w: &mut StateWriter) {
        for p in REAL_PARAMETERS {
            w.f64((p.get)(&self.params));
        }
        for p in BOOLEAN_PARAMETERS {
            w.bool((p.get)(&self.params));
        }
        w.i32(self.params.mode.index());
        let i = &self.inputs;
        for x in
            i.q.iter()
                .chain(&i.w)
                .chain(&i.r)
                .chain(&i.v)
                .chain(&i.torque_est)
        {
            w.f64(*x);
        }
        w.f64(self.time);
        w.f64(self.start_time);
        w.bool(self.controller.is_some());
        if let Some(c) = &self.controller {
            w.f64_slice(&c.states());
            let (sigma, pwpf, initialised) = c.discrete_state();
            w.f64(sigma);
            w.f64_slice(pwpf.filter.as_slice());
            w.f64_slice(pwpf.output.as_slice());
            w.f64_slice(pwpf.on_since.as_slice());
            w.bool(initialised);
        }
    }

    fn read_state(&mut self, r: &mut StateReader<'_>) -> Result<(), StateError> {
        let mut params = ControllerParams::default();
        for p in REAL_PARAMETERS {
            (p.set)(&mut params, r.f64(p.name)?);
        }
        for p in BOOLEAN_PARAMETERS {
            (p.set)(&mut params, r.bool(p.name)?);
        }
        params.mode = Mode::from_index(r.i32("mode")?).map_err(|e| StateError(e.to_string()))?;
        let mut inputs = Inputs::default();
        for x in inputs
            .q
            .iter_mut()
            .chain(&mut inputs.w)
            .chain(&mut inputs.r)
            .chain(&mut inputs.v)
            .chain(&mut inputs.torque_est)
        {
            *x = r.f64("inputs")?;
        }
        let time = r.f64("time")?;
        let start_time = r.f64("start time")?;
        let controller = if r.bool("controller present")? {
            let mut c = Controller::new(params).map_err(|e| StateError(e.to_string()))?;
            let mut states = [0.0; 6];
            r.f64_into(&mut states, "observer states")?;
            c.set_states(&states)
                .map_err(|e| StateError(e.to_string()))?;
            let sigma = r.f64("error sign")?;
            let mut pwpf = PwpfState::default();
            r.f64_into(pwpf.filter.as_mut_slice(), "pwpf filter")?;
            r.f64_into(pwpf.output.as_mut_slice(), "pwpf output")?;
            r.f64_into(pwpf.on_since.as_mut_slice(), "pwpf on_since")?;
            let initialised = r.bool("initialised")?;
            c.set_discrete_state(sigma, pwpf, initialised)
                .map_err(|e| StateError(e.to_string()))?;
            Some(c)
        } else {
            None
        };
        *self = AttitudeController {
            params,
            inputs,
            controller,
            time,
            start_time,
            cache: Cell::new(None),
        };
        Ok(())
    }

    fn continuous_states(&self, x: &mut [f64]) -> Result<(), String> {
        x.copy_from_slice(&self.controller()?.states());
        Ok(())
    }

    fn set_continuous_states(&mut self, x: &[f64]) -> Result<(), String> {
        self.controller_mut()?
            .set_states(x)
            .map_err(|e| e.to_string())
    }

    fn derivatives(&mut self, t: f64, dx: &mut [f64]) -> Result<(), String> {
        self.time = t;
        self.cache.set(None);
        dx.copy_from_slice(
            &self
                .controller()?
                .derivatives(self.since_start(t), &self.inputs)
                .map_err(|e| e.to_string())?,
        );
        Ok(())
    }

    fn event_indicators(&mut self, t: f64, z: &mut [f64]) -> Result<(), String> {
        self.time = t;
        self.cache.set(None);
        z.copy_from_slice(
            &self
                .controller()?
                .event_indicators(&self.inputs)
                .map_err(|e| e.to_string())?,
        );
        Ok(())
    }

    fn completed_integrator_step(&mut self, t: f64) -> Result<IntegratorStepAction, String> {
        // The layer passes the instance time (set by fmi2SetTime): outputs read after the
        // integrator step (the tow force depends on t) are evaluated at it.
        self.time = t;
        self.cache.set(None);
        Ok(IntegratorStepAction::default())
    }

    fn event_update(&mut self, t: f64) -> Result<EventUpdate, String> {
        self.time = t;
        let (inputs, t0) = (self.inputs, self.start_time);
        let c = self.controller_mut()?;
        c.update_discrete(&inputs).map_err(|e| e.to_string())?;
        Ok(EventUpdate {
            next_event_time: c.next_time_event(t - t0).map(|te| te + t0),
            ..EventUpdate::default()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use netpocket_fmi::{FmuKind, VarType};

    fn ctx() -> InstantiateContext {
        InstantiateContext {
            instance_name: "test".into(),
            kind: FmuKind::CoSimulation,
            resource_dir: None,
            logging_on: false,
        }
    }

    #[test]
    fn description_declares_the_system_md_interface_and_every_parameter() {
        let d = AttitudeController::description();
        for (name, causality) in [
            ("q[4]", Causality::Input),
            ("w[3]", Causality::Input),
            ("r[1]", Causality::Input),
            ("v[2]", Causality::Input),
            ("torque_est[3]", Causality::Input),
            ("torque[1]", Causality::Output),
            ("force[3]", Causality::Output),
            ("S[2]", Causality::Output),
            ("d_hat[1]", Causality::Output),
            ("att_err_deg[3]", Causality::Output),
            ("att_err_angle_deg", Causality::Output),
            ("saturated", Causality::Output),
            ("mode", Causality::Parameter),
        ] {
            let v = d
                .variable_by_name(name)
                .unwrap_or_else(|| panic!("{name} not declared"));
            assert_eq!(v.causality, causality, "{name}");
        }
        let defaults = ControllerParams::default();
        for p in REAL_PARAMETERS {
            let v = d.variable_by_name(p.name).unwrap();
            let a = v.real().unwrap();
            assert_eq!(a.start, Some((p.get)(&defaults)), "{}", p.name);
            assert_eq!((a.min, a.max), (Some(p.min), Some(p.max)), "{}", p.name);
            assert!(!v.description.is_empty());
        }
        for p in BOOLEAN_PARAMETERS {
            assert_eq!(
                d.variable_by_name(p.name).unwrap().var_type(),
                VarType::Boolean
            );
        }
        assert_eq!(d.number_of_continuous_states(), 6);
        assert_eq!(d.number_of_event_indicators, 1);
    }

    #[test]
    fn binding_maps_onto_the_controller() {
        let mut m = AttitudeController::instantiate(&ctx()).unwrap();
        let inputs = [0.999_95, 0.01, -0.002, 0.003];
        for (i, q) in inputs.iter().enumerate() {
            m.set_real(vr::Q + i as u32, *q).unwrap();
        }
        m.set_real(vr::TORQUE_EST + 1, -4.0).unwrap();
        m.set_integer(vr::MODE, 4).unwrap();
        assert!(m.set_integer(vr::MODE, 9).is_err());
        m.exit_initialization().unwrap();
        let direct = Controller::new(ControllerParams {
            mode: Mode::FfFtsmc,
            ..ControllerParams::default()
        })
        .unwrap()
        .outputs(0.0, &m.inputs)
        .unwrap();
        assert_eq!(m.get_real(vr::TORQUE + 1).unwrap(), direct.torque[1]);
        assert_eq!(
            m.get_real(vr::ATT_ERR_ANGLE_DEG).unwrap(),
            direct.att_err_angle_deg
        );
        // A new input invalidates the cached outputs.
        m.set_real(vr::TORQUE_EST + 1, 6.0).unwrap();
        assert!((m.get_real(vr::TORQUE + 1).unwrap() - (direct.torque[1] - 10.0)).abs() < 1e-9);
        // Model exchange: the next time event is T, derivatives are the controller's.
        let u = m.event_update(0.0).unwrap();
        assert_eq!(
            u.next_event_time,
            Some(ControllerParams::default().eso.switch_time)
        );
        let mut dx = [0.0; 6];
        m.derivatives(0.0, &mut dx).unwrap();
        assert_eq!(
            dx,
            m.controller
                .as_ref()
                .unwrap()
                .derivatives(0.0, &m.inputs)
                .unwrap()
        );
        assert_eq!(m.get_real(vr::DERIVATIVES + 4).unwrap(), dx[4]);
    }

    #[test]
    fn state_bytes_round_trip() {
        let mut m = AttitudeController::instantiate(&ctx()).unwrap();
        m.set_real(vr::W, 0.01).unwrap();
        m.set_real(vr::TORQUE_EST, 3.0).unwrap();
        m.exit_initialization().unwrap();
        for k in 0..20 {
            assert_eq!(m.do_step(k as f64 * 0.01, 0.01), StepOutcome::Completed);
        }
        let mut w = StateWriter::new();
        m.write_state(&mut w);
        let bytes = w.into_bytes();
        let mut copy = AttitudeController::instantiate(&ctx()).unwrap();
        copy.read_state(&mut StateReader::new(&bytes)).unwrap();
        for k in 20..40 {
            m.do_step(k as f64 * 0.01, 0.01);
            copy.do_step(k as f64 * 0.01, 0.01);
        }
        for v in [vr::TORQUE, vr::D_HAT, vr::S + 2, vr::STATES + 3] {
            assert_eq!(m.get_real(v).unwrap(), copy.get_real(v).unwrap());
        }
    }
}
