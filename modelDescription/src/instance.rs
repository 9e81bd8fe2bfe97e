//! One FMU instance and the generic implementation of every instance-level FMI 2.0 function
//! over a [`Model`]: call-sequence check, argument and value-reference checks, causality and
//! variability rules on set, logging of every refusal with its reason, panic catching, FMU
//! state. The C entry points in [`crate::ffi`] only convert the component pointer.

use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::description::ModelDescription;
use crate::ffi::{CallbackFunctions, EventInfo, Status};
use crate::fmu_state::{self, guid_tag, LayerState, Snapshot, SNAPSHOT_MAGIC};
use crate::library_static;
use crate::logger::{Logger, ModelLog};
use crate::machine::{Fmi2Function as F, MachineState as S};
use crate::model::{FmuKind, InstantiateContext, Model, StepOutcome};
use crate::own_thread::OwnedThread;
use crate::resource::parse_resource_location;
use crate::variable::{
    Causality, ScalarVariable, TypedAttributes, ValueReference, VarType, Variability,
};

/// Marks a live instance (guards against foreign or freed component pointers).
pub const INSTANCE_MAGIC: u64 = 0x4e50_464d_4932_494e;

/// Why a function refused: the message is logged, the instance enters the error (or fatal)
/// state.
#[derive(Debug, Clone, PartialEq)]
pub enum Refusal {
    /// fmi2Error with the reason.
    Error(String),
    /// fmi2Fatal with the reason.
    Fatal(String),
}

/// Result of a function body: Ok(status) for OK/Warning/Discard.
pub type Outcome = Result<Status, Refusal>;

fn refuse<T>(msg: impl Into<String>) -> Result<T, Refusal> {
    Err(Refusal::Error(msg.into()))
}

/// The text of a caught panic payload.
pub fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "panic with a non-string payload".to_string()
    }
}

/// A slice from a C array, checking NULL when `n > 0`.
///
/// # Safety
/// If non-NULL, `ptr` must point to `n` valid `T`.
pub unsafe fn c_slice<'a, T>(ptr: *const T, n: usize, what: &str) -> Result<&'a [T], Refusal> {
    if n == 0 {
        Ok(&[])
    } else if ptr.is_null() {
        refuse(format!("{what} is NULL (n = {n})"))
    } else {
        // SAFETY: caller guarantees n valid elements.
        Ok(unsafe { std::slice::from_raw_parts(ptr, n) })
    }
}

/// A mutable slice from a C array, checking NULL when `n > 0`.
///
/// # Safety
/// If non-NULL, `ptr` must point to `n` writable `T`.
pub unsafe fn c_slice_mut<'a, T>(
    ptr: *mut T,
    n: usize,
    what: &str,
) -> Result<&'a mut [T], Refusal> {
    if n == 0 {
        Ok(&mut [])
    } else if ptr.is_null() {
        refuse(format!("{what} is NULL (n = {n})"))
    } else {
        // SAFETY: caller guarantees n valid elements.
        Ok(unsafe { std::slice::from_raw_parts_mut(ptr, n) })
    }
}

/// # Safety
/// `p` NULL or a NUL-terminated string.
unsafe fn c_str_opt(p: *const c_char) -> Option<String> {
    // SAFETY: checked non-NULL; caller guarantees termination.
    (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
}

/// One instance of an FMU (`repr(C)`: the magic is at offset 0).
#[repr(C)]
pub struct Instance<M: Model> {
    magic: u64,
    /// The model.
    pub model: M,
    /// The layer's bookkeeping (time, call-sequence state, ...).
    pub layer: LayerState,
    ctx: InstantiateContext,
    logger: Logger,
    strings: Vec<CString>,
    desc: &'static ModelDescription,
    /// With [`Model::OWN_THREAD`]: the thread the calls run on, from the first call on;
    /// dropped last (joined), after the model.
    own_thread: Option<OwnedThread>,
}

fn kind_name(k: FmuKind) -> &'static str {
    match k {
        FmuKind::ModelExchange => "model-exchange",
        FmuKind::CoSimulation => "co-simulation",
    }
}

fn var_label(v: &ScalarVariable) -> String {
    format!("'{}' (vr {})", v.name, v.value_reference)
}

impl<M: Model> Instance<M> {
    /// Whether `c` points to a live instance of this layer (checks the magic).
    ///
    /// # Safety
    /// `c` must be NULL or point to readable memory of at least 8 bytes.
    pub unsafe fn from_component<'a>(c: *mut c_void) -> Result<&'a mut Self, Status> {
        if c.is_null() {
            return Err(Status::Error);
        }
        let inst = c as *mut Self;
        // SAFETY: the magic is the first field (repr(Rust) keeps no such promise, so we read it
        // through the typed pointer the importer got from fmi2Instantiate).
        let magic = unsafe { std::ptr::addr_of!((*inst).magic).read() };
        if magic != INSTANCE_MAGIC {
            return Err(Status::Fatal);
        }
        // SAFETY: a live instance created by `instantiate`.
        Ok(unsafe { &mut *inst })
    }

    /// `fmi2Instantiate`: checks every argument, the guid and the interface; NULL on refusal
    /// (with the reason logged when a logger is available).
    ///
    /// # Safety
    /// Pointer arguments NULL or valid as the FMI standard defines them.
    pub unsafe fn instantiate(
        instance_name: *const c_char,
        fmu_type: c_int,
        guid: *const c_char,
        resource_location: *const c_char,
        functions: *const CallbackFunctions,
        logging_on: c_int,
    ) -> *mut c_void {
        if functions.is_null() {
            return std::ptr::null_mut();
        }
        // SAFETY: non-NULL, points to the importer's callback struct; copied.
        let cb = unsafe { std::ptr::read(functions) };
        let desc = M::description();
        let cats: Vec<&str> = desc
            .log_categories
            .iter()
            .map(|c| c.name.as_str())
            .collect();
        // SAFETY: NUL-terminated or NULL per the standard.
        let name = unsafe { c_str_opt(instance_name) };
        let logger = Logger::new(
            cb.logger,
            cb.component_environment,
            name.as_deref().unwrap_or("(null)"),
            logging_on != 0,
            &cats,
        );
        let fail = |msg: String| {
            logger.log(Status::Error, &format!("fmi2Instantiate: {msg}"));
            std::ptr::null_mut()
        };
        let Some(name) = name else {
            return fail("instanceName is NULL".into());
        };
        let kind = match fmu_type {
            0 => FmuKind::ModelExchange,
            1 => FmuKind::CoSimulation,
            k => {
                return fail(format!(
                    "fmuType {k} is neither fmi2ModelExchange (0) nor fmi2CoSimulation (1)"
                ))
            }
        };
        let supported = match kind {
            FmuKind::ModelExchange => desc.model_exchange.is_some(),
            FmuKind::CoSimulation => desc.co_simulation.is_some(),
        };
        if !supported {
            return fail(format!(
                "{} does not provide the {} interface",
                desc.model_name,
                kind_name(kind)
            ));
        }
        // SAFETY: as above.
        let Some(g) = (unsafe { c_str_opt(guid) }) else {
            return fail("fmuGUID is NULL".into());
        };
        if g != desc.guid {
            return fail(format!(
                "GUID mismatch: the importer passed {g}, this binary of {} is {} (modelDescription.xml and binary differ)",
                desc.model_name, desc.guid
            ));
        }
        // SAFETY: as above.
        let loc = unsafe { c_str_opt(resource_location) };
        let resource_dir = match parse_resource_location(loc.as_deref()) {
            Ok(p) => p,
            Err(e) => {
                logger.log(
                    Status::Warning,
                    &format!("fmi2Instantiate: {e}; continuing without resources"),
                );
                None
            }
        };
        let ctx = InstantiateContext {
            instance_name: name,
            kind,
            resource_dir,
            logging_on: logging_on != 0,
        };
        let built = catch_unwind(AssertUnwindSafe(|| Self::fresh_model(&ctx)));
        let model = match built {
            Ok(Ok(m)) => m,
            Ok(Err(e)) => return fail(e),
            Err(p) => return fail(format!("panic: {}", panic_message(p.as_ref()))),
        };
        let inst = Box::new(Instance {
            magic: INSTANCE_MAGIC,
            model,
            layer: LayerState::fresh(kind),
            ctx,
            logger,
            strings: Vec::new(),
            desc,
            own_thread: None,
        });
        library_static::instance_created();
        Box::into_raw(inst) as *mut c_void
    }

    /// A model from `instantiate` with every declared parameter/input start value applied.
    fn fresh_model(ctx: &InstantiateContext) -> Result<M, String> {
        let mut m = M::instantiate(ctx)?;
        for v in &M::description().variables {
            let settable = matches!(v.causality, Causality::Parameter | Causality::Input)
                && v.variability != Variability::Constant;
            if !settable {
                continue;
            }
            let vr = v.value_reference;
            let r = match &v.attributes {
                TypedAttributes::Real(a) => a.start.map(|s| m.set_real(vr, s)),
                TypedAttributes::Integer(a) => a.start.map(|s| m.set_integer(vr, s)),
                TypedAttributes::Boolean { start } => start.map(|s| m.set_boolean(vr, s)),
                TypedAttributes::String { start } => start.as_deref().map(|s| m.set_string(vr, s)),
            };
            if let Some(Err(e)) = r {
                return Err(format!(
                    "start value of {} refused by the model: {e}",
                    var_label(v)
                ));
            }
        }
        Ok(m)
    }

    /// The description.
    pub fn description(&self) -> &'static ModelDescription {
        self.desc
    }

    /// Logs a message (escaped, categorised) through the importer's logger.
    pub fn log(&self, status: Status, message: &str) {
        self.logger.log(status, message);
    }

    /// Runs a function body: call-sequence check, panic catching, refusal logging and the
    /// transition to the error/fatal state.
    pub fn run(&mut self, f: F, body: impl FnOnce(&mut Self) -> Outcome) -> Status {
        let name = f.c_name();
        if !f.allowed_in(self.layer.state) {
            self.logger.log(
                Status::Error,
                &format!(
                    "illegal call sequence: {name} in state {}",
                    self.layer.state
                ),
            );
            if self.layer.state != S::Fatal {
                self.layer.state = S::Error;
            }
            return Status::Error;
        }
        match self.call(body) {
            Ok(Ok(s)) => s,
            Ok(Err(Refusal::Error(msg))) => {
                self.logger.log(Status::Error, &format!("{name}: {msg}"));
                self.layer.state = S::Error;
                Status::Error
            }
            Ok(Err(Refusal::Fatal(msg))) => {
                self.logger.log(Status::Fatal, &format!("{name}: {msg}"));
                self.layer.state = S::Fatal;
                Status::Fatal
            }
            Err(p) => {
                self.logger.log(
                    Status::Error,
                    &format!("{name}: panic caught: {}", panic_message(p.as_ref())),
                );
                self.layer.state = S::Error;
                Status::Error
            }
        }
    }

    /// Runs `body` with panics caught: on the instance's own thread if the model asks for one
    /// (and one could be started), else here. Messages it logs reach the importer's logger
    /// on this thread, before this returns.
    fn call(&mut self, body: impl FnOnce(&mut Self) -> Outcome) -> std::thread::Result<Outcome> {
        if !M::OWN_THREAD {
            return catch_unwind(AssertUnwindSafe(|| body(self)));
        }
        let Some(thread) = self.own_thread.take().or_else(OwnedThread::start) else {
            return catch_unwind(AssertUnwindSafe(|| body(self)));
        };
        self.logger.defer();
        let mut body = Some(body);
        let mut outcome = None;
        {
            let me = &mut *self;
            let mut job = || {
                if let Some(b) = body.take() {
                    outcome = Some(catch_unwind(AssertUnwindSafe(|| b(me))));
                }
            };
            // SAFETY: the job uses the instance (a `Send` model, the layer's plain data, the
            // logger in deferred mode) and the importer's argument arrays, all valid from any
            // thread while this one waits; FMI 2.0 forbids concurrent calls on one instance.
            unsafe { thread.run(&mut job) };
        }
        self.own_thread = Some(thread);
        self.logger.flush();
        outcome.unwrap_or_else(|| Err(Box::new("the instance's thread did not run the call")))
    }

    fn require_kind(&self, k: FmuKind) -> Result<(), Refusal> {
        if self.layer.kind == k {
            Ok(())
        } else {
            refuse(format!(
                "not available in a {} instance",
                kind_name(self.layer.kind)
            ))
        }
    }

    /// `fmi2SetDebugLogging`.
    ///
    /// # Safety
    /// `categories` NULL or `n` valid C strings.
    pub unsafe fn set_debug_logging(
        &mut self,
        on: c_int,
        n: usize,
        categories: *const *const c_char,
    ) -> Status {
        self.run(F::SetDebugLogging, |s| {
            // SAFETY: caller contract.
            let cats = unsafe { c_slice(categories, n, "categories[]") }?;
            let mut names = Vec::with_capacity(n);
            for (i, &p) in cats.iter().enumerate() {
                // SAFETY: caller contract.
                match unsafe { c_str_opt(p) } {
                    Some(x) => names.push(x),
                    None => return refuse(format!("categories[{i}] is NULL")),
                }
            }
            s.logger
                .set_debug_logging(on != 0, &names)
                .map_err(Refusal::Error)?;
            Ok(Status::Ok)
        })
    }

    /// `fmi2SetupExperiment`.
    pub fn setup_experiment(
        &mut self,
        tol_defined: bool,
        tol: f64,
        start: f64,
        stop_defined: bool,
        stop: f64,
    ) -> Status {
        self.run(F::SetupExperiment, |s| {
            if !start.is_finite() {
                return refuse(format!("startTime {start} is not finite"));
            }
            if stop_defined && !(stop.is_finite() && stop >= start) {
                return refuse(format!(
                    "stopTime {stop} must be finite and >= startTime {start}"
                ));
            }
            if tol_defined && !(tol.is_finite() && tol > 0.0) {
                return refuse(format!("tolerance {tol} must be finite and > 0"));
            }
            s.model
                .setup_experiment(
                    start,
                    stop_defined.then_some(stop),
                    tol_defined.then_some(tol),
                )
                .map_err(Refusal::Error)?;
            s.layer.time = start;
            s.layer.start_time = start;
            s.layer.last_successful_time = start;
            s.layer.stop_time = stop_defined.then_some(stop);
            Ok(Status::Ok)
        })
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization_mode(&mut self) -> Status {
        self.run(F::EnterInitializationMode, |s| {
            s.model.enter_initialization().map_err(Refusal::Error)?;
            s.layer.state = S::InitializationMode;
            Ok(Status::Ok)
        })
    }

    /// `fmi2ExitInitializationMode`: the model validates its parameters.
    pub fn exit_initialization_mode(&mut self) -> Status {
        self.run(F::ExitInitializationMode, |s| {
            s.model
                .exit_initialization()
                .map_err(|e| Refusal::Error(format!("initialisation refused: {e}")))?;
            s.layer.state = match s.layer.kind {
                FmuKind::ModelExchange => S::EventMode,
                FmuKind::CoSimulation => S::StepComplete,
            };
            s.logger.log(
                Status::Ok,
                &format!("initialised at t = {} s", s.layer.time),
            );
            Ok(Status::Ok)
        })
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Status {
        self.run(F::Terminate, |s| {
            s.model.terminate().map_err(Refusal::Error)?;
            s.layer.state = S::Terminated;
            Ok(Status::Ok)
        })
    }

    /// `fmi2Reset`: a fresh model (instantiate + start values), time 0, state Instantiated.
    pub fn reset(&mut self) -> Status {
        self.run(F::Reset, |s| {
            let m = Self::fresh_model(&s.ctx)
                .map_err(|e| Refusal::Error(format!("cannot rebuild the model: {e}")))?;
            s.model = m;
            s.layer = LayerState::fresh(s.layer.kind);
            s.strings.clear();
            s.logger.log(Status::Ok, "reset to start values, t = 0 s");
            Ok(Status::Ok)
        })
    }

    fn lookup(&self, t: VarType, vr: ValueReference) -> Result<&'static ScalarVariable, Refusal> {
        if let Some((_, v)) = self.desc.variable(t, vr) {
            return Ok(v);
        }
        let other = [
            VarType::Real,
            VarType::Integer,
            VarType::Boolean,
            VarType::String,
        ]
        .into_iter()
        .find_map(|o| self.desc.variable(o, vr).map(|(_, v)| (o, v)));
        match other {
            Some((o, v)) => refuse(format!(
                "value reference {vr} is not a {t} variable ({} is {o})",
                var_label(v)
            )),
            None => refuse(format!(
                "value reference {vr} is not a {t} variable of {}",
                self.desc.model_name
            )),
        }
    }

    /// Checks that the variable may be set in the current state (FMI 2.0 sections 3.2.3 and
    /// 4.2.4 tables): constants, outputs, locals, calculated parameters never; fixed
    /// parameters only before the end of initialisation; tunable parameters not in
    /// continuous-time mode; discrete inputs not in continuous-time mode.
    fn check_settable(&self, v: &ScalarVariable) -> Result<(), Refusal> {
        let st = self.layer.state;
        let before_init = matches!(st, S::Instantiated | S::InitializationMode);
        let why = if v.variability == Variability::Constant {
            Some("it is a constant".to_string())
        } else {
            match v.causality {
                Causality::Parameter => match v.variability {
                    Variability::Fixed if !before_init => Some(format!(
                        "it is a fixed parameter and the instance is initialised (state {st})"
                    )),
                    Variability::Tunable if st == S::ContinuousTimeMode => Some(
                        "tunable parameters are set in event mode, not continuous-time mode".into(),
                    ),
                    _ => None,
                },
                Causality::Input => {
                    (v.variability == Variability::Discrete && st == S::ContinuousTimeMode).then(
                        || "discrete inputs are set in event mode, not continuous-time mode".into(),
                    )
                }
                Causality::CalculatedParameter => Some("it is a calculated parameter".into()),
                Causality::Output => Some("it is an output".into()),
                Causality::Local => Some("it is a local variable".into()),
                Causality::Independent => Some("it is the independent variable".into()),
            }
        };
        match why {
            Some(w) => refuse(format!("cannot set {}: {w}", var_label(v))),
            None => Ok(()),
        }
    }

    /// `fmi2GetReal`.
    ///
    /// # Safety
    /// Arrays NULL or of length `n`.
    pub unsafe fn get_real(&mut self, vr: *const u32, n: usize, value: *mut f64) -> Status {
        self.run(F::GetReal, |s| {
            // SAFETY: caller contract.
            let (vrs, out) =
                unsafe { (c_slice(vr, n, "vr[]")?, c_slice_mut(value, n, "value[]")?) };
            for (r, o) in vrs.iter().zip(out.iter_mut()) {
                let v = s.lookup(VarType::Real, *r)?;
                let x = s
                    .model
                    .get_real(*r)
                    .map_err(|e| Refusal::Error(format!("{}: {e}", var_label(v))))?;
                if !x.is_finite() {
                    return refuse(format!(
                        "{} is {x} (the model produced a non-finite value)",
                        var_label(v)
                    ));
                }
                *o = x;
            }
            Ok(Status::Ok)
        })
    }

    /// `fmi2GetInteger`.
    ///
    /// # Safety
    /// Arrays NULL or of length `n`.
    pub unsafe fn get_integer(&mut self, vr: *const u32, n: usize, value: *mut c_int) -> Status {
        self.run(F::GetInteger, |s| {
            // SAFETY: caller contract.
            let (vrs, out) =
                unsafe { (c_slice(vr, n, "vr[]")?, c_slice_mut(value, n, "value[]")?) };
            for (r, o) in vrs.iter().zip(out.iter_mut()) {
                let v = s.lookup(VarType::Integer, *r)?;
                *o = s
                    .model
                    .get_integer(*r)
                    .map_err(|e| Refusal::Error(format!("{}: {e}", var_label(v))))?;
            }
            Ok(Status::Ok)
        })
    }

    /// `fmi2GetBoolean`.
    ///
    /// # Safety
    /// Arrays NULL or of length `n`.
    pub unsafe fn get_boolean(&mut self, vr: *const u32, n: usize, value: *mut c_int) -> Status {
        self.run(F::GetBoolean, |s| {
            // SAFETY: caller contract.
            let (vrs, out) =
                unsafe { (c_slice(vr, n, "vr[]")?, c_slice_mut(value, n, "value[]")?) };
            for (r, o) in vrs.iter().zip(out.iter_mut()) {
                let v = s.lookup(VarType::Boolean, *r)?;
                let x = s
                    .model
                    .get_boolean(*r)
                    .map_err(|e| Refusal::Error(format!("{}: {e}", var_label(v))))?;
                *o = c_int::from(x);
            }
            Ok(Status::Ok)
        })
    }

    /// `fmi2GetString`: the pointers stay valid until the next fmi2GetString on this instance.
    ///
    /// # Safety
    /// Arrays NULL or of length `n`.
    pub unsafe fn get_string(
        &mut self,
        vr: *const u32,
        n: usize,
        value: *mut *const c_char,
    ) -> Status {
        self.run(F::GetString, |s| {
            // SAFETY: caller contract.
            let (vrs, out) =
                unsafe { (c_slice(vr, n, "vr[]")?, c_slice_mut(value, n, "value[]")?) };
            let mut fresh = Vec::with_capacity(n);
            for r in vrs {
                let v = s.lookup(VarType::String, *r)?;
                let x = s
                    .model
                    .get_string(*r)
                    .map_err(|e| Refusal::Error(format!("{}: {e}", var_label(v))))?;
                fresh.push(CString::new(x.replace('\0', "\u{FFFD}")).expect("NULs replaced"));
            }
            s.strings = fresh;
            for (o, cs) in out.iter_mut().zip(&s.strings) {
                *o = cs.as_ptr();
            }
            Ok(Status::Ok)
        })
    }

    /// `fmi2SetReal`: legality per variable, finite values, the declared bounds of parameters
    /// and inputs (inclusive, FMI 2.0 section 2.2.7), each refusal naming the variable.
    ///
    /// # Safety
    /// Arrays NULL or of length `n`.
    pub unsafe fn set_real(&mut self, vr: *const u32, n: usize, value: *const f64) -> Status {
        self.run(F::SetReal, |s| {
            // SAFETY: caller contract.
            let (vrs, vals) = unsafe { (c_slice(vr, n, "vr[]")?, c_slice(value, n, "value[]")?) };
            for (r, &x) in vrs.iter().zip(vals) {
                let v = s.lookup(VarType::Real, *r)?;
                s.check_settable(v)?;
                if !x.is_finite() {
                    return refuse(format!("cannot set {} to {x}: not finite", var_label(v)));
                }
                if let (Causality::Parameter | Causality::Input, Some(a)) = (v.causality, v.real())
                {
                    if let Some(lo) = a.min.filter(|&lo| x < lo) {
                        return refuse(format!(
                            "cannot set {} to {x}: below its min {lo}",
                            var_label(v)
                        ));
                    }
                    if let Some(hi) = a.max.filter(|&hi| x > hi) {
                        return refuse(format!(
                            "cannot set {} to {x}: above its max {hi}",
                            var_label(v)
                        ));
                    }
                }
                s.model
                    .set_real(*r, x)
                    .map_err(|e| Refusal::Error(format!("{} = {x} refused: {e}", var_label(v))))?;
            }
            Ok(Status::Ok)
        })
    }

    /// `fmi2SetInteger`.
    ///
    /// # Safety
    /// Arrays NULL or of length `n`.
    pub unsafe fn set_integer(&mut self, vr: *const u32, n: usize, value: *const c_int) -> Status {
        self.run(F::SetInteger, |s| {
            // SAFETY: caller contract.
            let (vrs, vals) = unsafe { (c_slice(vr, n, "vr[]")?, c_slice(value, n, "value[]")?) };
            for (r, &x) in vrs.iter().zip(vals) {
                let v = s.lookup(VarType::Integer, *r)?;
                s.check_settable(v)?;
                if let (Causality::Parameter | Causality::Input, TypedAttributes::Integer(a)) =
                    (v.causality, &v.attributes)
                {
                    if a.min.is_some_and(|lo| x < lo) || a.max.is_some_and(|hi| x > hi) {
                        return refuse(format!(
                            "cannot set {} to {x}: outside [{:?}, {:?}]",
                            var_label(v),
                            a.min,
                            a.max
                        ));
                    }
                }
                s.model
                    .set_integer(*r, x)
                    .map_err(|e| Refusal::Error(format!("{} = {x} refused: {e}", var_label(v))))?;
            }
            Ok(Status::Ok)
        })
    }

    /// `fmi2SetBoolean`.
    ///
    /// # Safety
    /// Arrays NULL or of length `n`.
    pub unsafe fn set_boolean(&mut self, vr: *const u32, n: usize, value: *const c_int) -> Status {
        self.run(F::SetBoolean, |s| {
            // SAFETY: caller contract.
            let (vrs, vals) = unsafe { (c_slice(vr, n, "vr[]")?, c_slice(value, n, "value[]")?) };
            for (r, &x) in vrs.iter().zip(vals) {
                let v = s.lookup(VarType::Boolean, *r)?;
                s.check_settable(v)?;
                s.model
                    .set_boolean(*r, x != 0)
                    .map_err(|e| Refusal::Error(format!("{} = {x} refused: {e}", var_label(v))))?;
            }
            Ok(Status::Ok)
        })
    }

    /// `fmi2SetString`.
    ///
    /// # Safety
    /// Arrays NULL or of length `n`; strings NUL-terminated.
    pub unsafe fn set_string(
        &mut self,
        vr: *const u32,
        n: usize,
        value: *const *const c_char,
    ) -> Status {
        self.run(F::SetString, |s| {
            // SAFETY: caller contract.
            let (vrs, vals) = unsafe { (c_slice(vr, n, "vr[]")?, c_slice(value, n, "value[]")?) };
            for (i, (r, &p)) in vrs.iter().zip(vals).enumerate() {
                let v = s.lookup(VarType::String, *r)?;
                s.check_settable(v)?;
                // SAFETY: caller contract.
                let Some(x) = (unsafe { c_str_opt(p) }) else {
                    return refuse(format!("value[{i}] for {} is NULL", var_label(v)));
                };
                s.model.set_string(*r, &x).map_err(|e| {
                    Refusal::Error(format!("{} = '{x}' refused: {e}", var_label(v)))
                })?;
            }
            Ok(Status::Ok)
        })
    }

    /// `fmi2DoStep`: `t` must equal the instance time (relative tolerance
    /// `1e-12 max(1, |t|)`), `h > 0`, and the step must not pass a defined stop time. A step
    /// that does not move the time (`t + h == t` in f64, `h` below the resolution of `t`) is
    /// `fmi2Discard` with the reason, before the model is called.
    pub fn do_step(&mut self, t: f64, h: f64) -> Status {
        self.run(F::DoStep, |s| {
            s.require_kind(FmuKind::CoSimulation)?;
            if !(h.is_finite() && h > 0.0) {
                return refuse(format!("communicationStepSize {h} must be finite and > 0"));
            }
            if !t.is_finite() {
                return refuse(format!("currentCommunicationPoint {t} is not finite"));
            }
            let tol = 1e-12 * t.abs().max(1.0);
            if (t - s.layer.time).abs() > tol {
                return refuse(format!(
                    "currentCommunicationPoint {t} s differs from the instance time {} s by {:e} s",
                    s.layer.time,
                    t - s.layer.time
                ));
            }
            let end = t + h;
            if let Some(stop) = s.layer.stop_time {
                if end > stop + 1e-12 * stop.abs().max(1.0) {
                    return refuse(format!("step to {end} s passes the stop time {stop} s"));
                }
            }
            if end <= t {
                s.layer.state = S::StepFailed;
                s.logger.log(
                    Status::Discard,
                    &format!(
                        "fmi2DoStep: communicationStepSize {h:e} s does not move the time {t} s (below its f64 resolution {:e} s): no progress",
                        t.abs().next_up() - t.abs()
                    ),
                );
                return Ok(Status::Discard);
            }
            match s.model.do_step_with_log(t, h, ModelLog::new(&s.logger)) {
                StepOutcome::Completed => {
                    s.layer.time = end;
                    s.layer.last_successful_time = end;
                    Ok(Status::Ok)
                }
                StepOutcome::Discard {
                    reason,
                    last_successful_time,
                } => {
                    let lst = if last_successful_time.is_finite() {
                        last_successful_time.clamp(t, end)
                    } else {
                        t
                    };
                    s.layer.time = lst;
                    s.layer.last_successful_time = lst;
                    s.layer.state = S::StepFailed;
                    s.logger.log(
                        Status::Discard,
                        &format!("fmi2DoStep: step {t} s + {h} s discarded at {lst} s: {reason}"),
                    );
                    Ok(Status::Discard)
                }
                StepOutcome::Error(e) => refuse(format!("step {t} s + {h} s failed: {e}")),
            }
        })
    }

    /// `fmi2CancelStep` (never legal: no asynchronous steps).
    pub fn cancel_step(&mut self) -> Status {
        self.run(F::CancelStep, |_| {
            refuse("no asynchronous step to cancel (canRunAsynchronuously=false)")
        })
    }

    /// `fmi2GetStatus`, `fmi2GetRealStatus`, ... : `kind` is the `fmi2StatusKind`.
    ///
    /// # Safety
    /// `out` NULL or writable.
    pub unsafe fn get_status<T>(
        &mut self,
        f: F,
        kind: c_int,
        out: *mut T,
        value: impl FnOnce(&Self, c_int) -> Result<T, String>,
    ) -> Status {
        self.run(f, |s| {
            if out.is_null() {
                return refuse("value pointer is NULL");
            }
            let v = value(s, kind).map_err(Refusal::Error)?;
            // SAFETY: non-NULL, caller contract.
            unsafe { out.write(v) };
            Ok(Status::Ok)
        })
    }

    /// `fmi2LastSuccessfulTime` for fmi2GetRealStatus.
    pub fn last_successful_time(&self) -> f64 {
        self.layer.last_successful_time
    }

    /// `fmi2GetFMUstate`: a deep copy into `*state` (reused if it is one of ours).
    ///
    /// # Safety
    /// `state` NULL or writable; `*state` NULL or an FMU state of this FMU.
    pub unsafe fn get_fmu_state(&mut self, state: *mut *mut c_void) -> Status {
        self.run(F::GetFMUstate, |s| {
            if state.is_null() {
                return refuse("FMUstate pointer is NULL");
            }
            let tag = guid_tag(&s.desc.guid);
            // SAFETY: non-NULL.
            let cur = unsafe { *state };
            if cur.is_null() {
                let b = Box::new(Snapshot {
                    magic: SNAPSHOT_MAGIC,
                    guid_tag: tag,
                    layer: s.layer,
                    model: s.model.clone(),
                });
                // SAFETY: non-NULL.
                unsafe { *state = Box::into_raw(b) as *mut c_void };
            } else {
                // SAFETY: caller contract; checked by magic.
                let snap = unsafe { Self::snapshot(cur, tag) }?;
                snap.layer = s.layer;
                snap.model = s.model.clone();
            }
            s.logger.log(
                Status::Ok,
                &format!("FMU state saved at t = {} s", s.layer.time),
            );
            Ok(Status::Ok)
        })
    }

    /// # Safety
    /// `p` non-NULL and readable.
    unsafe fn snapshot<'a>(p: *mut c_void, tag: u64) -> Result<&'a mut Snapshot<M>, Refusal> {
        let sp = p as *mut Snapshot<M>;
        // SAFETY: Snapshot is repr(C) with the magic and tag first.
        let (magic, t) = unsafe { ((*sp).magic, (*sp).guid_tag) };
        if magic != SNAPSHOT_MAGIC {
            return refuse("FMUstate is not a live FMU state of this layer (freed or foreign)");
        }
        if t != tag {
            return refuse("FMUstate belongs to another FMU (guid differs)");
        }
        // SAFETY: checked.
        Ok(unsafe { &mut *sp })
    }

    /// `fmi2SetFMUstate`.
    ///
    /// # Safety
    /// `state` NULL or an FMU state.
    pub unsafe fn set_fmu_state(&mut self, state: *mut c_void) -> Status {
        self.run(F::SetFMUstate, |s| {
            if state.is_null() {
                return refuse("FMUstate is NULL");
            }
            // SAFETY: caller contract.
            let snap = unsafe { Self::snapshot(state, guid_tag(&s.desc.guid)) }?;
            if snap.layer.kind != s.layer.kind {
                return refuse(format!(
                    "FMUstate is of a {} instance",
                    kind_name(snap.layer.kind)
                ));
            }
            s.model = snap.model.clone();
            s.layer = snap.layer;
            s.logger.log(
                Status::Ok,
                &format!("FMU state restored: t = {} s", s.layer.time),
            );
            Ok(Status::Ok)
        })
    }

    /// `fmi2FreeFMUstate`: frees `*state` and sets it NULL.
    ///
    /// # Safety
    /// `state` NULL or writable; `*state` NULL or an FMU state.
    pub unsafe fn free_fmu_state(&mut self, state: *mut *mut c_void) -> Status {
        self.run(F::FreeFMUstate, |s| {
            // SAFETY: checked non-NULL.
            if state.is_null() || unsafe { (*state).is_null() } {
                return Ok(Status::Ok);
            }
            // SAFETY: non-NULL.
            let p = unsafe { *state };
            // SAFETY: caller contract; checked.
            let snap = unsafe { Self::snapshot(p, guid_tag(&s.desc.guid)) }?;
            snap.magic = 0;
            // SAFETY: created by Box::into_raw in get/deserialize.
            drop(unsafe { Box::from_raw(p as *mut Snapshot<M>) });
            // SAFETY: non-NULL.
            unsafe { *state = std::ptr::null_mut() };
            Ok(Status::Ok)
        })
    }

    fn serialized(&self, state: *mut c_void) -> Result<Vec<u8>, Refusal> {
        if state.is_null() {
            return refuse("FMUstate is NULL");
        }
        // SAFETY: caller of the public fn guarantees an FMU state.
        let snap = unsafe { Self::snapshot(state, guid_tag(&self.desc.guid)) }?;
        Ok(fmu_state::serialize(
            &snap.layer,
            &snap.model,
            &self.desc.guid,
        ))
    }

    /// `fmi2SerializedFMUstateSize`.
    ///
    /// # Safety
    /// `state` an FMU state; `size` writable.
    pub unsafe fn serialized_fmu_state_size(
        &mut self,
        state: *mut c_void,
        size: *mut usize,
    ) -> Status {
        self.run(F::SerializedFMUstateSize, |s| {
            if size.is_null() {
                return refuse("size pointer is NULL");
            }
            let b = s.serialized(state)?;
            // SAFETY: non-NULL.
            unsafe { *size = b.len() };
            Ok(Status::Ok)
        })
    }

    /// `fmi2SerializeFMUstate`.
    ///
    /// # Safety
    /// `state` an FMU state; `buf` writable for `size` bytes.
    pub unsafe fn serialize_fmu_state(
        &mut self,
        state: *mut c_void,
        buf: *mut c_char,
        size: usize,
    ) -> Status {
        self.run(F::SerializeFMUstate, |s| {
            let b = s.serialized(state)?;
            if size != b.len() {
                return refuse(format!(
                    "size {size} differs from fmi2SerializedFMUstateSize {}",
                    b.len()
                ));
            }
            // SAFETY: caller contract.
            let out = unsafe { c_slice_mut(buf as *mut u8, size, "serializedState[]") }?;
            out.copy_from_slice(&b);
            Ok(Status::Ok)
        })
    }

    /// `fmi2DeSerializeFMUstate`: checks magic, version, guid, length and checksum.
    ///
    /// # Safety
    /// `buf` readable for `size` bytes; `state` writable, `*state` NULL or an FMU state.
    pub unsafe fn deserialize_fmu_state(
        &mut self,
        buf: *const c_char,
        size: usize,
        state: *mut *mut c_void,
    ) -> Status {
        self.run(F::DeSerializeFMUstate, |s| {
            if state.is_null() {
                return refuse("FMUstate pointer is NULL");
            }
            // SAFETY: caller contract.
            let bytes = unsafe { c_slice(buf as *const u8, size, "serializedState[]") }?;
            let (layer, model) = fmu_state::deserialize(bytes, &s.desc.guid, s.model.clone())
                .map_err(Refusal::Error)?;
            if layer.kind != s.layer.kind {
                return refuse(format!(
                    "serialized state is of a {} instance",
                    kind_name(layer.kind)
                ));
            }
            let tag = guid_tag(&s.desc.guid);
            // SAFETY: non-NULL.
            let cur = unsafe { *state };
            if cur.is_null() {
                let b = Box::new(Snapshot {
                    magic: SNAPSHOT_MAGIC,
                    guid_tag: tag,
                    layer,
                    model,
                });
                // SAFETY: non-NULL.
                unsafe { *state = Box::into_raw(b) as *mut c_void };
            } else {
                // SAFETY: caller contract; checked.
                let snap = unsafe { Self::snapshot(cur, tag) }?;
                snap.layer = layer;
                snap.model = model;
            }
            Ok(Status::Ok)
        })
    }

    /// A function the FMU does not provide (directional derivatives, input/output
    /// derivatives): fmi2Error with the reason.
    pub fn not_provided(&mut self, f: F, why: &str) -> Status {
        let why = why.to_string();
        self.run(f, move |_| refuse(why))
    }

    fn n_states(&self) -> usize {
        self.desc.number_of_continuous_states()
    }

    fn check_n(&self, n: usize, expected: usize, what: &str) -> Result<(), Refusal> {
        if n == expected {
            Ok(())
        } else {
            refuse(format!("{what} = {n}, the model has {expected}"))
        }
    }

    /// `fmi2EnterEventMode`.
    pub fn enter_event_mode(&mut self) -> Status {
        self.run(F::EnterEventMode, |s| {
            s.require_kind(FmuKind::ModelExchange)?;
            s.layer.state = S::EventMode;
            Ok(Status::Ok)
        })
    }

    /// `fmi2EnterContinuousTimeMode`.
    pub fn enter_continuous_time_mode(&mut self) -> Status {
        self.run(F::EnterContinuousTimeMode, |s| {
            s.require_kind(FmuKind::ModelExchange)?;
            s.layer.state = S::ContinuousTimeMode;
            Ok(Status::Ok)
        })
    }

    /// `fmi2NewDiscreteStates`.
    ///
    /// # Safety
    /// `info` NULL or writable.
    pub unsafe fn new_discrete_states(&mut self, info: *mut EventInfo) -> Status {
        self.run(F::NewDiscreteStates, |s| {
            s.require_kind(FmuKind::ModelExchange)?;
            if info.is_null() {
                return refuse("fmi2EventInfo pointer is NULL");
            }
            let t = s.layer.time;
            let u = s.model.event_update(t).map_err(Refusal::Error)?;
            if let Some(te) = u.next_event_time {
                if !(te.is_finite() && te >= t) {
                    return refuse(format!(
                        "the model announced a time event at {te} s, before the current time {t} s"
                    ));
                }
            }
            s.layer.next_event_time = u.next_event_time;
            s.logger.log(
                Status::Ok,
                &format!(
                    "event update at t = {t} s, next time event {:?}",
                    u.next_event_time
                ),
            );
            let e = EventInfo {
                new_discrete_states_needed: c_int::from(u.new_discrete_states_needed),
                terminate_simulation: c_int::from(u.terminate_simulation),
                nominals_of_continuous_states_changed: c_int::from(
                    u.nominals_of_continuous_states_changed,
                ),
                values_of_continuous_states_changed: c_int::from(
                    u.values_of_continuous_states_changed,
                ),
                next_event_time_defined: c_int::from(u.next_event_time.is_some()),
                next_event_time: u.next_event_time.unwrap_or(0.0),
            };
            // SAFETY: non-NULL, caller contract.
            unsafe { info.write(e) };
            Ok(Status::Ok)
        })
    }

    /// `fmi2CompletedIntegratorStep`.
    ///
    /// # Safety
    /// Pointers NULL or writable.
    pub unsafe fn completed_integrator_step(
        &mut self,
        enter_event_mode: *mut c_int,
        terminate: *mut c_int,
    ) -> Status {
        self.run(F::CompletedIntegratorStep, |s| {
            s.require_kind(FmuKind::ModelExchange)?;
            if enter_event_mode.is_null() || terminate.is_null() {
                return refuse("enterEventMode or terminateSimulation pointer is NULL");
            }
            let a = s
                .model
                .completed_integrator_step(s.layer.time)
                .map_err(Refusal::Error)?;
            // SAFETY: non-NULL.
            unsafe {
                *enter_event_mode = c_int::from(a.enter_event_mode);
                *terminate = c_int::from(a.terminate_simulation);
            }
            Ok(Status::Ok)
        })
    }

    /// `fmi2SetTime`.
    pub fn set_time(&mut self, t: f64) -> Status {
        self.run(F::SetTime, |s| {
            s.require_kind(FmuKind::ModelExchange)?;
            if !t.is_finite() {
                return refuse(format!("time {t} is not finite"));
            }
            s.layer.time = t;
            Ok(Status::Ok)
        })
    }

    /// `fmi2SetContinuousStates`.
    ///
    /// # Safety
    /// `x` NULL or of length `nx`.
    pub unsafe fn set_continuous_states(&mut self, x: *const f64, nx: usize) -> Status {
        self.run(F::SetContinuousStates, |s| {
            s.require_kind(FmuKind::ModelExchange)?;
            s.check_n(nx, s.n_states(), "nx")?;
            // SAFETY: caller contract.
            let xs = unsafe { c_slice(x, nx, "x[]") }?;
            if let Some(i) = xs.iter().position(|v| !v.is_finite()) {
                return refuse(format!("x[{i}] = {} is not finite", xs[i]));
            }
            s.model.set_continuous_states(xs).map_err(Refusal::Error)?;
            Ok(Status::Ok)
        })
    }

    /// `fmi2GetContinuousStates`, `fmi2GetDerivatives`, `fmi2GetEventIndicators`,
    /// `fmi2GetNominalsOfContinuousStates`.
    ///
    /// # Safety
    /// `out` NULL or of length `n`.
    pub unsafe fn get_me_vector(&mut self, f: F, out: *mut f64, n: usize) -> Status {
        self.run(f, |s| {
            s.require_kind(FmuKind::ModelExchange)?;
            let (expected, what) = match f {
                F::GetEventIndicators => (s.desc.number_of_event_indicators, "ni"),
                _ => (s.n_states(), "nx"),
            };
            s.check_n(n, expected, what)?;
            // SAFETY: caller contract.
            let o = unsafe { c_slice_mut(out, n, "array") }?;
            let t = s.layer.time;
            match f {
                F::GetContinuousStates => s.model.continuous_states(o),
                F::GetDerivatives => s.model.derivatives(t, o),
                F::GetEventIndicators => s.model.event_indicators(t, o),
                _ => s.model.nominals_of_continuous_states(o),
            }
            .map_err(Refusal::Error)?;
            if let Some(i) = o.iter().position(|v| !v.is_finite()) {
                let label = if f == F::GetDerivatives {
                    s.desc.variables[s.desc.model_structure.derivatives[i].index - 1]
                        .name
                        .clone()
                } else {
                    format!("[{i}]")
                };
                return refuse(format!("{label} = {} is not finite", o[i]));
            }
            Ok(Status::Ok)
        })
    }

    /// `fmi2FreeInstance` (after the caller took the instance out of its box).
    pub fn free(self: Box<Self>) {
        let mut me = self;
        me.magic = 0;
        drop(me);
        library_static::instance_freed();
    }
}
