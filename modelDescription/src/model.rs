//! The [`Model`] trait: everything a model author writes. The FMI bureaucracy (call-sequence
//! state machine, argument and value-reference checks, causality/variability rules on set,
//! logging, panic catching, FMU state, reset) lives once in the layer ([`crate::instance`]).
//!
//! # Lifecycle as the layer drives it
//! 1. `fmi2Instantiate`: [`Model::instantiate`], then the layer applies every declared start
//!    value of a parameter or input through the setters (so declarations stay the one source
//!    of truth).
//! 2. `fmi2SetupExperiment`: [`Model::setup_experiment`].
//! 3. `fmi2EnterInitializationMode` / `fmi2ExitInitializationMode`:
//!    [`Model::enter_initialization`] / [`Model::exit_initialization`] (validate parameters
//!    here and refuse with a reason naming the parameter).
//! 4. Co-simulation: [`Model::do_step_with_log`] (by default [`Model::do_step`]) per
//!    communication step. Model exchange: the continuous-state, derivative, event-indicator
//!    and event-update methods.
//! 5. `fmi2Reset` builds a fresh model (instantiate + start values, time 0): nothing can be
//!    forgotten. `fmi2GetFMUstate` clones the model; serialisation uses
//!    [`Model::write_state`] / [`Model::read_state`].
//!
//! Getters are called only with value references the description declares with that type,
//! setters only for variables the FMI rules let the importer set in the current state. The
//! model's own fallback arm (`_ => Err(..)`) is therefore a consistency guard.

use std::path::PathBuf;

use crate::description::ModelDescription;
use crate::logger::ModelLog;
use crate::state_io::{StateError, StateReader, StateWriter};
use crate::variable::ValueReference;

/// Which interface the importer instantiated (`fmi2Type`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmuKind {
    /// `fmi2ModelExchange` (0).
    ModelExchange,
    /// `fmi2CoSimulation` (1).
    CoSimulation,
}

/// What the model is told at instantiation.
#[derive(Debug, Clone, PartialEq)]
pub struct InstantiateContext {
    /// `instanceName` given by the importer.
    pub instance_name: String,
    /// The interface instantiated.
    pub kind: FmuKind,
    /// The FMU's `resources/` directory, parsed from `fmuResourceLocation` (None if absent).
    pub resource_dir: Option<PathBuf>,
    /// `loggingOn` given by the importer.
    pub logging_on: bool,
}

/// Result of one co-simulation communication step.
#[derive(Debug, Clone, PartialEq)]
pub enum StepOutcome {
    /// The step reached `t + h`.
    Completed,
    /// The step could not be completed but may be retried smaller (`fmi2Discard`): the model
    /// got as far as `last_successful_time` (s) and says why.
    Discard {
        /// Why the step stopped (logged under `logStatusDiscard`).
        reason: String,
        /// Time up to which the model's state is valid, s.
        last_successful_time: f64,
    },
    /// The step failed for good (`fmi2Error`), with the reason.
    Error(String),
}

/// Result of an event update (`fmi2NewDiscreteStates`, model exchange).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EventUpdate {
    /// Another event iteration is needed.
    pub new_discrete_states_needed: bool,
    /// The model asks the importer to stop.
    pub terminate_simulation: bool,
    /// The nominal values of the continuous states changed.
    pub nominals_of_continuous_states_changed: bool,
    /// The continuous states were re-initialised.
    pub values_of_continuous_states_changed: bool,
    /// Next time event, s (None: no time event pending).
    pub next_event_time: Option<f64>,
}

/// Result of `fmi2CompletedIntegratorStep` (model exchange).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IntegratorStepAction {
    /// The model asks for event mode (e.g. a step event).
    pub enter_event_mode: bool,
    /// The model asks the importer to stop.
    pub terminate_simulation: bool,
}

fn no_states(n: usize, what: &str) -> Result<(), String> {
    if n == 0 {
        Ok(())
    } else {
        Err(format!(
            "{what}: the model declares {n} entries but does not implement this method"
        ))
    }
}

/// A model exported as an FMI 2.0 FMU by [`crate::export_fmi2!`].
///
/// `Clone` is the FMU state (a deep copy: own every piece of state, no shared `Rc`/`Arc`
/// interior mutability). `Send` lets importers use instances from several threads.
///
/// # Example: a first-order lag `T dy/dt = u - y`, co-simulation only
/// ```
/// use netpocket_fmi::{LibraryStatic, Model, ModelDescription, ScalarVariable, StepOutcome,
///     InstantiateContext, StateWriter, StateReader, StateError};
///
/// #[derive(Clone)]
/// struct Lag { tau: f64, u: f64, y: f64 }
///
/// impl Model for Lag {
///     fn description() -> &'static ModelDescription {
///         static D: LibraryStatic<ModelDescription> = LibraryStatic::new();
///         D.get_or_init(|| {
///             ModelDescription::builder("Lag", "lag")
///                 .variable(ScalarVariable::real_parameter("tau", 0, 1.0, "s", "time constant").min(1e-9))
///                 .variable(ScalarVariable::real_input("u", 1, 0.0, "", "input"))
///                 .variable(ScalarVariable::real_output("y", 2, "", "output"))
///                 .output_dependencies("y", &[])
///                 .build()
///                 .expect("Lag description is valid (checked by its unit test)")
///         })
///     }
///     fn instantiate(_: &InstantiateContext) -> Result<Self, String> {
///         Ok(Lag { tau: 1.0, u: 0.0, y: 0.0 })
///     }
///     fn get_real(&self, vr: u32) -> Result<f64, String> {
///         match vr { 0 => Ok(self.tau), 1 => Ok(self.u), 2 => Ok(self.y), _ => Err(format!("no Real {vr}")) }
///     }
///     fn set_real(&mut self, vr: u32, v: f64) -> Result<(), String> {
///         match vr {
///             0 if v > 0.0 => self.tau = v,
///             0 => return Err(format!("must be > 0, got {v}")),
///             1 => self.u = v,
///             _ => return Err(format!("no settable Real {vr}")),
///         }
///         Ok(())
///     }
///     fn do_step(&mut self, _t: f64, h: f64) -> StepOutcome {
///         // exact solution over the step for a constant input
///         self.y = self.u + (self.y - self.u) * (-h / self.tau).exp();
///         StepOutcome::Completed
///     }
///     fn write_state(&self, w: &mut StateWriter) { w.f64(self.tau); w.f64(self.u); w.f64(self.y); }
///     fn read_state(&mut self, r: &mut StateReader<'_>) -> Result<(), StateError> {
///         self.tau = r.f64("tau")?; self.u = r.f64("u")?; self.y = r.f64("y")?; Ok(())
///     }
/// }
/// // In the FMU crate's lib.rs: netpocket_fmi::export_fmi2!(Lag);
/// # assert!(Lag::description().guid.starts_with('{'));
/// ```
pub trait Model: Clone + Send + Sized + 'static {
    /// Whether the instance's calls run on a thread the instance owns (started at the first
    /// call, joined in `fmi2FreeInstance`) instead of the importer's: for a model whose code or
    /// dependencies keep thread-local buffers with destructors, which on an importer's thread
    /// would keep the library mapped after `dlclose` (see [`crate::own_thread`]). Costs a
    /// hand-over between two threads per FMI call (tens of microseconds).
    const OWN_THREAD: bool = false;

    /// The FMU's validated description (build once, in a [`crate::LibraryStatic`], which is
    /// freed when the library is unloaded).
    fn description() -> &'static ModelDescription;

    /// Constructs a model with its default values (the layer then applies the declared start
    /// values of parameters and inputs). Err: instantiation fails with the reason logged.
    fn instantiate(ctx: &InstantiateContext) -> Result<Self, String>;

    /// Value of a Real variable.
    fn get_real(&self, vr: ValueReference) -> Result<f64, String>;
    /// Sets a Real parameter or input (the layer already checked that setting it is legal
    /// now and that the value is finite). Err(reason): the value is refused.
    fn set_real(&mut self, vr: ValueReference, value: f64) -> Result<(), String>;

    /// Value of an Integer variable.
    fn get_integer(&self, vr: ValueReference) -> Result<i32, String> {
        Err(format!("the model has no Integer variable {vr}"))
    }
    /// Sets an Integer parameter or input.
    fn set_integer(&mut self, vr: ValueReference, value: i32) -> Result<(), String> {
        let _ = value;
        Err(format!("the model has no settable Integer variable {vr}"))
    }
    /// Value of a Boolean variable.
    fn get_boolean(&self, vr: ValueReference) -> Result<bool, String> {
        Err(format!("the model has no Boolean variable {vr}"))
    }
    /// Sets a Boolean parameter or input.
    fn set_boolean(&mut self, vr: ValueReference, value: bool) -> Result<(), String> {
        let _ = value;
        Err(format!("the model has no settable Boolean variable {vr}"))
    }
    /// Value of a String variable.
    fn get_string(&self, vr: ValueReference) -> Result<String, String> {
        Err(format!("the model has no String variable {vr}"))
    }
    /// Sets a String parameter or input.
    fn set_string(&mut self, vr: ValueReference, value: &str) -> Result<(), String> {
        let _ = value;
        Err(format!("the model has no settable String variable {vr}"))
    }

    /// `fmi2SetupExperiment`: start time (s), optional stop time (s) and relative tolerance.
    fn setup_experiment(
        &mut self,
        start_time: f64,
        stop_time: Option<f64>,
        tolerance: Option<f64>,
    ) -> Result<(), String> {
        let _ = (start_time, stop_time, tolerance);
        Ok(())
    }

    /// `fmi2EnterInitializationMode`.
    fn enter_initialization(&mut self) -> Result<(), String> {
        Ok(())
    }

    /// `fmi2ExitInitializationMode`: validate parameters (Err naming the parameter and the
    /// reason refuses the initialisation) and compute the initial state and outputs.
    fn exit_initialization(&mut self) -> Result<(), String> {
        Ok(())
    }

    /// Co-simulation step from `t` to `t + h` (s); inputs were set before the call.
    fn do_step(&mut self, t: f64, h: f64) -> StepOutcome;

    /// `fmi2DoStep` as the layer calls it: [`Model::do_step`] with the importer's logger at
    /// hand, for a model that logs under its own categories while it steps (a model never
    /// writes to stdout or stderr). Override it to log, and let `do_step` call it with
    /// [`ModelLog::NONE`]; the default ignores `log`.
    fn do_step_with_log(&mut self, t: f64, h: f64, log: ModelLog<'_>) -> StepOutcome {
        let _ = log;
        self.do_step(t, h)
    }

    /// `fmi2Terminate`.
    fn terminate(&mut self) -> Result<(), String> {
        Ok(())
    }

    /// Writes the complete model state (parameters included) for `fmi2SerializeFMUstate`.
    fn write_state(&self, w: &mut StateWriter);

    /// Reads back what [`Model::write_state`] wrote, in the same order, overwriting `self`
    /// (which is a clone of the live model).
    fn read_state(&mut self, r: &mut StateReader<'_>) -> Result<(), StateError>;

    /// Model exchange: copies the continuous states into `x` (length = declared states).
    fn continuous_states(&self, x: &mut [f64]) -> Result<(), String> {
        no_states(x.len(), "continuous_states")
    }

    /// Model exchange: sets the continuous states from `x`.
    fn set_continuous_states(&mut self, x: &[f64]) -> Result<(), String> {
        no_states(x.len(), "set_continuous_states")
    }

    /// Model exchange: nominal values of the continuous states (default 1).
    fn nominals_of_continuous_states(&self, nominals: &mut [f64]) -> Result<(), String> {
        nominals.fill(1.0);
        Ok(())
    }

    /// Model exchange: state derivatives at time `t` (s) into `dx`.
    fn derivatives(&mut self, t: f64, dx: &mut [f64]) -> Result<(), String> {
        let _ = t;
        no_states(dx.len(), "derivatives")
    }

    /// Model exchange: event indicators at time `t` into `z` (length = numberOfEventIndicators).
    fn event_indicators(&mut self, t: f64, z: &mut [f64]) -> Result<(), String> {
        let _ = t;
        no_states(z.len(), "event_indicators")
    }

    /// Model exchange: event update at time `t` (`fmi2NewDiscreteStates`), also called once
    /// right after initialisation; report the next time event here.
    fn event_update(&mut self, t: f64) -> Result<EventUpdate, String> {
        let _ = t;
        Ok(EventUpdate::default())
    }

    /// Model exchange: `fmi2CompletedIntegratorStep` at time `t`.
    fn completed_integrator_step(&mut self, t: f64) -> Result<IntegratorStepAction, String> {
        let _ = t;
        Ok(IntegratorStepAction::default())
    }
}
