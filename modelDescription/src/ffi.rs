//! The C ABI of FMI 2.0 (`fmi2TypesPlatform.h`, `fmi2FunctionTypes.h`) and the generic
//! `extern "C"` implementation of every function over a [`Model`]. [`crate::export_fmi2!`]
//! exports them under their C names; tests call them directly as `fmi2DoStep::<MyModel>`.
//!
//! Every function checks its component pointer (NULL: fmi2Error; not a live instance:
//! fmi2Fatal) and runs its body inside `catch_unwind` (see [`Instance::run`]), so no panic
//! crosses the C boundary.
#![allow(non_snake_case)]

use std::ffi::{c_char, c_int, c_void};
use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::instance::Instance;
use crate::machine::Fmi2Function as F;
use crate::model::Model;

/// `fmi2Status`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Status {
    /// fmi2OK
    Ok = 0,
    /// fmi2Warning
    Warning = 1,
    /// fmi2Discard
    Discard = 2,
    /// fmi2Error
    Error = 3,
    /// fmi2Fatal
    Fatal = 4,
    /// fmi2Pending
    Pending = 5,
}

/// `fmi2CallbackLogger` (variadic; the layer passes a pre-formatted message with `%` escaped).
pub type LoggerFn = unsafe extern "C" fn(
    component_environment: *mut c_void,
    instance_name: *const c_char,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
    ...
);

/// `fmi2CallbackFunctions`.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct CallbackFunctions {
    /// `logger`.
    pub logger: Option<LoggerFn>,
    /// `allocateMemory` (unused: canNotUseMemoryManagementFunctions=true).
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    /// `freeMemory` (unused).
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    /// `stepFinished` (unused: no asynchronous steps).
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, c_int)>,
    /// `componentEnvironment`, passed back to the logger.
    pub component_environment: *mut c_void,
}

/// `fmi2EventInfo`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EventInfo {
    /// newDiscreteStatesNeeded
    pub new_discrete_states_needed: c_int,
    /// terminateSimulation
    pub terminate_simulation: c_int,
    /// nominalsOfContinuousStatesChanged
    pub nominals_of_continuous_states_changed: c_int,
    /// valuesOfContinuousStatesChanged
    pub values_of_continuous_states_changed: c_int,
    /// nextEventTimeDefined
    pub next_event_time_defined: c_int,
    /// nextEventTime, s
    pub next_event_time: f64,
}

/// `fmi2StatusKind` values.
pub mod status_kind {
    /// fmi2DoStepStatus
    pub const DO_STEP_STATUS: i32 = 0;
    /// fmi2PendingStatus
    pub const PENDING_STATUS: i32 = 1;
    /// fmi2LastSuccessfulTime
    pub const LAST_SUCCESSFUL_TIME: i32 = 2;
    /// fmi2Terminated
    pub const TERMINATED: i32 = 3;
}

/// The 44 FMI 2.0 functions (25 common, 9 co-simulation, 10 model exchange) the export
/// macro defines; the packer checks a binary exports exactly these.
pub const FMI2_FUNCTIONS: [&str; 44] = [
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
    "fmi2EnterEventMode",
    "fmi2NewDiscreteStates",
    "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep",
    "fmi2SetTime",
    "fmi2SetContinuousStates",
    "fmi2GetDerivatives",
    "fmi2GetEventIndicators",
    "fmi2GetContinuousStates",
    "fmi2GetNominalsOfContinuousStates",
];

/// Runs `f` on the instance behind `c` (NULL: fmi2Error; foreign pointer: fmi2Fatal).
///
/// # Safety
/// `c` NULL or a component returned by [`fmi2Instantiate`] for the same `M`.
unsafe fn with<M: Model>(c: *mut c_void, f: impl FnOnce(&mut Instance<M>) -> Status) -> Status {
    // SAFETY: caller contract.
    match unsafe { Instance::<M>::from_component(c) } {
        Ok(inst) => match catch_unwind(AssertUnwindSafe(|| f(inst))) {
            Ok(s) => s,
            Err(_) => Status::Error,
        },
        Err(s) => s,
    }
}

/// `fmi2GetTypesPlatform`.
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`.
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2Instantiate`.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe extern "C" fn fmi2Instantiate<M: Model>(
    instance_name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    resource_location: *const c_char,
    functions: *const CallbackFunctions,
    _visible: c_int,
    logging_on: c_int,
) -> *mut c_void {
    // SAFETY: forwarded contract.
    catch_unwind(|| unsafe {
        Instance::<M>::instantiate(
            instance_name,
            fmu_type,
            guid,
            resource_location,
            functions,
            logging_on,
        )
    })
    .unwrap_or(std::ptr::null_mut())
}

/// `fmi2FreeInstance`: frees in any state (also after fmi2Fatal), so nothing leaks.
///
/// # Safety
/// `c` NULL or a live component.
pub unsafe extern "C" fn fmi2FreeInstance<M: Model>(c: *mut c_void) {
    let _ = catch_unwind(|| {
        // SAFETY: caller contract.
        if let Ok(inst) = unsafe { Instance::<M>::from_component(c) } {
            // SAFETY: created by Box::into_raw in instantiate.
            let b = unsafe { Box::from_raw(inst as *mut Instance<M>) };
            b.free();
        }
    });
}

macro_rules! simple {
    ($(#[$doc:meta] $name:ident => $method:ident;)*) => {$(
        #[$doc]
        ///
        /// # Safety
        /// `c` NULL or a live component.
        pub unsafe extern "C" fn $name<M: Model>(c: *mut c_void) -> Status {
            // SAFETY: caller contract.
            unsafe { with::<M>(c, |i| i.$method()) }
        }
    )*};
}

simple! {
    /// `fmi2EnterInitializationMode`.
    fmi2EnterInitializationMode => enter_initialization_mode;
    /// `fmi2ExitInitializationMode`.
    fmi2ExitInitializationMode => exit_initialization_mode;
    /// `fmi2Terminate`.
    fmi2Terminate => terminate;
    /// `fmi2Reset`.
    fmi2Reset => reset;
    /// `fmi2CancelStep`.
    fmi2CancelStep => cancel_step;
    /// `fmi2EnterEventMode`.
    fmi2EnterEventMode => enter_event_mode;
    /// `fmi2EnterContinuousTimeMode`.
    fmi2EnterContinuousTimeMode => enter_continuous_time_mode;
}

/// `fmi2SetDebugLogging`.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe extern "C" fn fmi2SetDebugLogging<M: Model>(
    c: *mut c_void,
    on: c_int,
    n: usize,
    cats: *const *const c_char,
) -> Status {
    // SAFETY: forwarded.
    unsafe { with::<M>(c, |i| i.set_debug_logging(on, n, cats)) }
}

/// `fmi2SetupExperiment`.
///
/// # Safety
/// `c` NULL or a live component.
pub unsafe extern "C" fn fmi2SetupExperiment<M: Model>(
    c: *mut c_void,
    tol_def: c_int,
    tol: f64,
    start: f64,
    stop_def: c_int,
    stop: f64,
) -> Status {
    // SAFETY: forwarded.
    unsafe {
        with::<M>(c, |i| {
            i.setup_experiment(tol_def != 0, tol, start, stop_def != 0, stop)
        })
    }
}

macro_rules! getset {
    ($(#[$doc:meta] $name:ident => $method:ident($t:ty);)*) => {$(
        #[$doc]
        ///
        /// # Safety
        /// FMI 2.0 pointer contract.
        pub unsafe extern "C" fn $name<M: Model>(c: *mut c_void, vr: *const u32, n: usize, value: $t) -> Status {
            // SAFETY: forwarded.
            unsafe { with::<M>(c, |i| i.$method(vr, n, value)) }
        }
    )*};
}

getset! {
    /// `fmi2GetReal`.
    fmi2GetReal => get_real(*mut f64);
    /// `fmi2GetInteger`.
    fmi2GetInteger => get_integer(*mut c_int);
    /// `fmi2GetBoolean`.
    fmi2GetBoolean => get_boolean(*mut c_int);
    /// `fmi2GetString`.
    fmi2GetString => get_string(*mut *const c_char);
    /// `fmi2SetReal`.
    fmi2SetReal => set_real(*const f64);
    /// `fmi2SetInteger`.
    fmi2SetInteger => set_integer(*const c_int);
    /// `fmi2SetBoolean`.
    fmi2SetBoolean => set_boolean(*const c_int);
    /// `fmi2SetString`.
    fmi2SetString => set_string(*const *const c_char);
}

/// `fmi2GetFMUstate`.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe extern "C" fn fmi2GetFMUstate<M: Model>(
    c: *mut c_void,
    state: *mut *mut c_void,
) -> Status {
    // SAFETY: forwarded.
    unsafe { with::<M>(c, |i| i.get_fmu_state(state)) }
}

/// `fmi2SetFMUstate`.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe extern "C" fn fmi2SetFMUstate<M: Model>(c: *mut c_void, state: *mut c_void) -> Status {
    // SAFETY: forwarded.
    unsafe { with::<M>(c, |i| i.set_fmu_state(state)) }
}

/// `fmi2FreeFMUstate`.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe extern "C" fn fmi2FreeFMUstate<M: Model>(
    c: *mut c_void,
    state: *mut *mut c_void,
) -> Status {
    // SAFETY: forwarded.
    unsafe { with::<M>(c, |i| i.free_fmu_state(state)) }
}

/// `fmi2SerializedFMUstateSize`.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe extern "C" fn fmi2SerializedFMUstateSize<M: Model>(
    c: *mut c_void,
    state: *mut c_void,
    size: *mut usize,
) -> Status {
    // SAFETY: forwarded.
    unsafe { with::<M>(c, |i| i.serialized_fmu_state_size(state, size)) }
}

/// `fmi2SerializeFMUstate`.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe extern "C" fn fmi2SerializeFMUstate<M: Model>(
    c: *mut c_void,
    state: *mut c_void,
    buf: *mut c_char,
    size: usize,
) -> Status {
    // SAFETY: forwarded.
    unsafe { with::<M>(c, |i| i.serialize_fmu_state(state, buf, size)) }
}

/// `fmi2DeSerializeFMUstate`.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe extern "C" fn fmi2DeSerializeFMUstate<M: Model>(
    c: *mut c_void,
    buf: *const c_char,
    size: usize,
    state: *mut *mut c_void,
) -> Status {
    // SAFETY: forwarded.
    unsafe { with::<M>(c, |i| i.deserialize_fmu_state(buf, size, state)) }
}

/// `fmi2GetDirectionalDerivative`: not provided (providesDirectionalDerivative=false).
///
/// # Safety
/// `c` NULL or a live component.
pub unsafe extern "C" fn fmi2GetDirectionalDerivative<M: Model>(
    c: *mut c_void,
    _unknown: *const u32,
    _n_unknown: usize,
    _known: *const u32,
    _n_known: usize,
    _dv_known: *const f64,
    _dv_unknown: *mut f64,
) -> Status {
    // SAFETY: forwarded.
    unsafe {
        with::<M>(c, |i| {
            i.not_provided(
                F::GetDirectionalDerivative,
                "directional derivatives are not provided (providesDirectionalDerivative=false)",
            )
        })
    }
}

/// `fmi2SetRealInputDerivatives`: not supported (canInterpolateInputs=false).
///
/// # Safety
/// `c` NULL or a live component.
pub unsafe extern "C" fn fmi2SetRealInputDerivatives<M: Model>(
    c: *mut c_void,
    _vr: *const u32,
    _n: usize,
    _order: *const c_int,
    _value: *const f64,
) -> Status {
    // SAFETY: forwarded.
    unsafe {
        with::<M>(c, |i| {
            i.not_provided(
                F::SetRealInputDerivatives,
                "input derivatives are not supported (canInterpolateInputs=false)",
            )
        })
    }
}

/// `fmi2GetRealOutputDerivatives`: not supported (maxOutputDerivativeOrder=0).
///
/// # Safety
/// `c` NULL or a live component.
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives<M: Model>(
    c: *mut c_void,
    _vr: *const u32,
    _n: usize,
    _order: *const c_int,
    _value: *mut f64,
) -> Status {
    // SAFETY: forwarded.
    unsafe {
        with::<M>(c, |i| {
            i.not_provided(
                F::GetRealOutputDerivatives,
                "output derivatives are not provided (maxOutputDerivativeOrder=0)",
            )
        })
    }
}

/// `fmi2DoStep`.
///
/// # Safety
/// `c` NULL or a live component.
pub unsafe extern "C" fn fmi2DoStep<M: Model>(
    c: *mut c_void,
    t: f64,
    h: f64,
    _no_set_prior: c_int,
) -> Status {
    // SAFETY: forwarded.
    unsafe { with::<M>(c, |i| i.do_step(t, h)) }
}

fn no_kind(kind: c_int, f: &str) -> String {
    format!("status kind {kind} is not defined for {f} (no asynchronous steps)")
}

/// `fmi2GetStatus`.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe extern "C" fn fmi2GetStatus<M: Model>(
    c: *mut c_void,
    kind: c_int,
    value: *mut Status,
) -> Status {
    // SAFETY: forwarded.
    unsafe {
        with::<M>(c, |i| {
            i.get_status(F::GetStatus, kind, value, |_, k| {
                Err(no_kind(k, "fmi2GetStatus"))
            })
        })
    }
}

/// `fmi2GetRealStatus` (`fmi2LastSuccessfulTime`).
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe extern "C" fn fmi2GetRealStatus<M: Model>(
    c: *mut c_void,
    kind: c_int,
    value: *mut f64,
) -> Status {
    // SAFETY: forwarded.
    unsafe {
        with::<M>(c, |i| {
            i.get_status(F::GetRealStatus, kind, value, |s, k| {
                if k == status_kind::LAST_SUCCESSFUL_TIME {
                    Ok(s.last_successful_time())
                } else {
                    Err(no_kind(k, "fmi2GetRealStatus"))
                }
            })
        })
    }
}

/// `fmi2GetIntegerStatus` (no integer status kinds).
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe extern "C" fn fmi2GetIntegerStatus<M: Model>(
    c: *mut c_void,
    kind: c_int,
    value: *mut c_int,
) -> Status {
    // SAFETY: forwarded.
    unsafe {
        with::<M>(c, |i| {
            i.get_status(F::GetIntegerStatus, kind, value, |_, k| {
                Err(no_kind(k, "fmi2GetIntegerStatus"))
            })
        })
    }
}

/// `fmi2GetBooleanStatus` (`fmi2Terminated`: the slave never asks to terminate).
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe extern "C" fn fmi2GetBooleanStatus<M: Model>(
    c: *mut c_void,
    kind: c_int,
    value: *mut c_int,
) -> Status {
    // SAFETY: forwarded.
    unsafe {
        with::<M>(c, |i| {
            i.get_status(F::GetBooleanStatus, kind, value, |_, k| {
                if k == status_kind::TERMINATED {
                    Ok(0)
                } else {
                    Err(no_kind(k, "fmi2GetBooleanStatus"))
                }
            })
        })
    }
}

/// `fmi2GetStringStatus` (no string status kinds without asynchronous steps).
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe extern "C" fn fmi2GetStringStatus<M: Model>(
    c: *mut c_void,
    kind: c_int,
    value: *mut *const c_char,
) -> Status {
    // SAFETY: forwarded.
    unsafe {
        with::<M>(c, |i| {
            i.get_status(F::GetStringStatus, kind, value, |_, k| {
                Err(no_kind(k, "fmi2GetStringStatus"))
            })
        })
    }
}

/// `fmi2NewDiscreteStates`.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe extern "C" fn fmi2NewDiscreteStates<M: Model>(
    c: *mut c_void,
    info: *mut EventInfo,
) -> Status {
    // SAFETY: forwarded.
    unsafe { with::<M>(c, |i| i.new_discrete_states(info)) }
}

/// `fmi2CompletedIntegratorStep`.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe extern "C" fn fmi2CompletedIntegratorStep<M: Model>(
    c: *mut c_void,
    _no_set_prior: c_int,
    enter_event_mode: *mut c_int,
    terminate: *mut c_int,
) -> Status {
    // SAFETY: forwarded.
    unsafe {
        with::<M>(c, |i| {
            i.completed_integrator_step(enter_event_mode, terminate)
        })
    }
}

/// `fmi2SetTime`.
///
/// # Safety
/// `c` NULL or a live component.
pub unsafe extern "C" fn fmi2SetTime<M: Model>(c: *mut c_void, t: f64) -> Status {
    // SAFETY: forwarded.
    unsafe { with::<M>(c, |i| i.set_time(t)) }
}

/// `fmi2SetContinuousStates`.
///
/// # Safety
/// FMI 2.0 pointer contract.
pub unsafe extern "C" fn fmi2SetContinuousStates<M: Model>(
    c: *mut c_void,
    x: *const f64,
    nx: usize,
) -> Status {
    // SAFETY: forwarded.
    unsafe { with::<M>(c, |i| i.set_continuous_states(x, nx)) }
}

macro_rules! me_vec {
    ($(#[$doc:meta] $name:ident => $f:ident;)*) => {$(
        #[$doc]
        ///
        /// # Safety
        /// FMI 2.0 pointer contract.
        pub unsafe extern "C" fn $name<M: Model>(c: *mut c_void, out: *mut f64, n: usize) -> Status {
            // SAFETY: forwarded.
            unsafe { with::<M>(c, |i| i.get_me_vector(F::$f, out, n)) }
        }
    )*};
}

me_vec! {
    /// `fmi2GetDerivatives`.
    fmi2GetDerivatives => GetDerivatives;
    /// `fmi2GetEventIndicators`.
    fmi2GetEventIndicators => GetEventIndicators;
    /// `fmi2GetContinuousStates`.
    fmi2GetContinuousStates => GetContinuousStates;
    /// `fmi2GetNominalsOfContinuousStates`.
    fmi2GetNominalsOfContinuousStates => GetNominalsOfContinuousStates;
}
