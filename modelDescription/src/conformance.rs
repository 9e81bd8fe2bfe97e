//! Checks of an FMU built on this layer against the FMI 2.0 rules and its own model
//! description, made through the C ABI ([`crate::ffi`]) as an importer makes them:
//!
//! - [`Recorder`] and [`callbacks`]: an `fmi2CallbackLogger` that keeps every message, so a
//!   test can ask whether a refusal named its cause.
//! - [`Harness`]: one co-simulation instance driven by variable name.
//! - [`check_declared_bounds`]: FMI 2.0 bounds are inclusive (section 2.2.7, `min` and
//!   `max` of a `Real` or `Integer`), so every parameter must accept its declared `min` and
//!   `max` (setting them and initialising), and a value just outside must be refused at
//!   `fmi2SetReal`/`fmi2SetInteger` with a message naming the variable.
//!
//! The FMU crates use these in their tests; the two FMU crates cannot be linked into one test
//! binary (both export the `fmi2` symbols), so the checks live here, generic over the model.

use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::marker::PhantomData;
use std::sync::Mutex;

use crate::ffi::{self, CallbackFunctions, LoggerFn, Status};
use crate::model::Model;
use crate::variable::{Causality, ScalarVariable, TypedAttributes, Variability};

/// One logged message.
#[derive(Debug, Clone, PartialEq)]
pub struct LogLine {
    /// `instanceName` the FMU passed.
    pub instance: String,
    /// `fmi2Status` of the message.
    pub status: i32,
    /// Log category.
    pub category: String,
    /// The message (with `%` escaped as `%%`, as the layer passes it).
    pub message: String,
    /// The thread the logger was called on (a model on its own thread must still log on the
    /// host's).
    pub thread: std::thread::ThreadId,
}

/// What the recording logger's `componentEnvironment` points to.
#[derive(Default)]
pub struct Recorder {
    /// Every message so far.
    pub lines: Mutex<Vec<LogLine>>,
}

impl Recorder {
    /// Takes the messages so far.
    pub fn take(&self) -> Vec<LogLine> {
        std::mem::take(&mut *self.lock())
    }
    /// Whether any message contains `needle`.
    pub fn any(&self, needle: &str) -> bool {
        self.lock().iter().any(|l| l.message.contains(needle))
    }
    /// Every message, for an assertion's report.
    pub fn dump(&self) -> String {
        format!("{:#?}", *self.lock())
    }
    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<LogLine>> {
        self.lines.lock().unwrap_or_else(|p| p.into_inner())
    }
}

extern "C" fn record(
    env: *mut c_void,
    instance: *const c_char,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    if env.is_null() || instance.is_null() || category.is_null() || message.is_null() {
        return;
    }
    // SAFETY: the layer passes the Recorder given in `callbacks` and valid C strings.
    let (rec, i, c, m) = unsafe {
        (
            &*(env as *const Recorder),
            CStr::from_ptr(instance).to_string_lossy().into_owned(),
            CStr::from_ptr(category).to_string_lossy().into_owned(),
            CStr::from_ptr(message).to_string_lossy().into_owned(),
        )
    };
    rec.lock().push(LogLine {
        instance: i,
        status,
        category: c,
        message: m,
        thread: std::thread::current().id(),
    });
}

/// Callbacks logging into `rec` (which must outlive every instance given them).
pub fn callbacks(rec: &Recorder) -> CallbackFunctions {
    // SAFETY: on x86_64 SysV and aarch64 Linux a non-variadic C function with the same fixed
    // parameters is called correctly through a variadic pointer when only the fixed
    // arguments are passed (which is all the layer does).
    let logger: LoggerFn = unsafe {
        std::mem::transmute::<
            extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char),
            LoggerFn,
        >(record)
    };
    CallbackFunctions {
        logger: Some(logger),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: rec as *const Recorder as *mut c_void,
    }
}

/// One co-simulation instance of `M`, instantiated with logging on, its messages recorded;
/// freed on drop.
pub struct Harness<M: Model> {
    component: *mut c_void,
    /// The messages of this instance.
    pub log: Box<Recorder>,
    _model: PhantomData<M>,
}

fn cstring(s: &str) -> CString {
    CString::new(s).expect("names hold no NUL")
}

impl<M: Model> Harness<M> {
    /// Instantiates (co-simulation) and calls `fmi2SetupExperiment(start_time)`; None if
    /// either is refused.
    pub fn new(start_time: f64) -> Option<Self> {
        let log = Box::<Recorder>::default();
        let cb = callbacks(&log);
        let (name, guid) = (cstring("harness"), cstring(&M::description().guid));
        // SAFETY: valid C strings and callbacks; the recorder outlives the instance (dropped
        // after it in `drop`).
        let c = unsafe {
            ffi::fmi2Instantiate::<M>(name.as_ptr(), 1, guid.as_ptr(), std::ptr::null(), &cb, 0, 1)
        };
        if c.is_null() {
            return None;
        }
        let h = Harness {
            component: c,
            log,
            _model: PhantomData,
        };
        (h.setup_experiment(start_time) == Status::Ok).then_some(h)
    }

    /// The component pointer, for calls this harness does not wrap.
    pub fn component(&self) -> *mut c_void {
        self.component
    }

    fn setup_experiment(&self, start_time: f64) -> Status {
        // SAFETY: a live component of M.
        unsafe { ffi::fmi2SetupExperiment::<M>(self.component, 0, 0.0, start_time, 0, 0.0) }
    }

    fn variable(name: &str) -> &'static ScalarVariable {
        M::description().variable_by_name(name).unwrap_or_else(|| {
            panic!(
                "{} declares no variable {name}",
                M::description().model_name
            )
        })
    }

    /// `fmi2SetReal` of the variable `name`.
    pub fn set_real(&self, name: &str, x: f64) -> Status {
        let vr = Self::variable(name).value_reference;
        // SAFETY: one value reference and one value.
        unsafe { ffi::fmi2SetReal::<M>(self.component, &vr, 1, &x) }
    }

    /// `fmi2SetInteger` of the variable `name`.
    pub fn set_integer(&self, name: &str, x: i32) -> Status {
        let vr = Self::variable(name).value_reference;
        // SAFETY: one value reference and one value.
        unsafe { ffi::fmi2SetInteger::<M>(self.component, &vr, 1, &x) }
    }

    /// `fmi2GetReal` of the variable `name` (None unless fmi2OK).
    pub fn get_real(&self, name: &str) -> Option<f64> {
        let vr = Self::variable(name).value_reference;
        let mut x = f64::NAN;
        // SAFETY: one value reference and one slot.
        let s = unsafe { ffi::fmi2GetReal::<M>(self.component, &vr, 1, &mut x) };
        (s == Status::Ok).then_some(x)
    }

    /// `fmi2GetInteger` of the variable `name` (None unless fmi2OK).
    pub fn get_integer(&self, name: &str) -> Option<i32> {
        let vr = Self::variable(name).value_reference;
        let mut x = 0;
        // SAFETY: one value reference and one slot.
        let s = unsafe { ffi::fmi2GetInteger::<M>(self.component, &vr, 1, &mut x) };
        (s == Status::Ok).then_some(x)
    }

    /// `fmi2EnterInitializationMode` then `fmi2ExitInitializationMode`: the worse status.
    pub fn initialise(&self) -> Status {
        // SAFETY: a live component of M.
        let a = unsafe { ffi::fmi2EnterInitializationMode::<M>(self.component) };
        if a != Status::Ok {
            return a;
        }
        // SAFETY: as above.
        unsafe { ffi::fmi2ExitInitializationMode::<M>(self.component) }
    }

    /// `fmi2DoStep(t, h)`.
    pub fn do_step(&self, t: f64, h: f64) -> Status {
        // SAFETY: a live component of M.
        unsafe { ffi::fmi2DoStep::<M>(self.component, t, h, 1) }
    }

    /// The messages logged with `status` so far, joined by newlines.
    pub fn messages(&self, status: Status) -> String {
        let lines = self.log.lock();
        let m: Vec<&str> = lines
            .iter()
            .filter(|l| l.status == status as i32)
            .map(|l| l.message.as_str())
            .collect();
        m.join("\n")
    }
}

impl<M: Model> Drop for Harness<M> {
    fn drop(&mut self) {
        // SAFETY: a live component of M, freed once.
        unsafe { ffi::fmi2FreeInstance::<M>(self.component) };
    }
}

/// A value of a parameter to set before initialising.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Setting {
    /// A Real value.
    Real(f64),
    /// An Integer value.
    Integer(i32),
}

/// The settings `(variable, value)` a bound of the variable needs beside it: the other
/// variables of a joint constraint (empty for most variables).
pub type Context = dyn Fn(&str, Setting) -> Vec<(String, Setting)>;

/// The declared bounds of a Real or Integer parameter or input (None: not one).
fn declared_bounds(v: &ScalarVariable) -> Option<(Option<Setting>, Option<Setting>)> {
    let settable = matches!(v.causality, Causality::Parameter | Causality::Input)
        && v.variability != Variability::Constant;
    if !settable {
        return None;
    }
    match &v.attributes {
        TypedAttributes::Real(a) => Some((a.min.map(Setting::Real), a.max.map(Setting::Real))),
        TypedAttributes::Integer(a) => {
            Some((a.min.map(Setting::Integer), a.max.map(Setting::Integer)))
        }
        _ => None,
    }
}

fn apply<M: Model>(h: &Harness<M>, name: &str, s: Setting) -> Status {
    match s {
        Setting::Real(x) => h.set_real(name, x),
        Setting::Integer(x) => h.set_integer(name, x),
    }
}

/// The value one step beyond a bound: the next `f64` below a min / above a max, or the next
/// integer (None when the bound is the type's limit).
fn beyond(bound: Setting, below: bool) -> Option<Setting> {
    match bound {
        Setting::Real(x) => Some(Setting::Real(if below {
            x.next_down()
        } else {
            x.next_up()
        })),
        Setting::Integer(x) => if below {
            x.checked_sub(1)
        } else {
            x.checked_add(1)
        }
        .map(Setting::Integer),
    }
}

/// Every violation of "declared bounds = accepted bounds" over the Real and Integer
/// parameters and inputs of `M`, one line each (empty: none).
///
/// For each declared `min` and `max`: a fresh instance (start time 0), the settings
/// `context(name, bound)` (the other parameters a joint constraint involves, e.g. the other
/// principal moments of an inertia), then the bound itself must be accepted by the setter and
/// by `fmi2EnterInitializationMode`/`fmi2ExitInitializationMode`; a tunable parameter or an
/// input must also accept it after initialisation. The value just beyond the bound must be refused by
/// the setter with an error message naming the variable.
pub fn check_declared_bounds<M: Model>(context: &Context) -> Vec<String> {
    let mut failures = Vec::new();
    for v in &M::description().variables {
        let Some((min, max)) = declared_bounds(v) else {
            continue;
        };
        for (bound, below, what) in [(min, true, "min"), (max, false, "max")] {
            let Some(b) = bound else { continue };
            if let Some(f) = accepts::<M>(v, b, what, context) {
                failures.push(f);
            }
            if let Some(out) = beyond(b, below) {
                if let Some(f) = refuses::<M>(v, out, what) {
                    failures.push(f);
                }
            }
        }
    }
    failures
}

/// Runs [`check_declared_bounds`] and panics listing every violation.
pub fn assert_declared_bounds<M: Model>(context: &Context) {
    let failures = check_declared_bounds::<M>(context);
    assert!(
        failures.is_empty(),
        "{} of {}'s declared bounds are not what it enforces:\n{}",
        failures.len(),
        M::description().model_name,
        failures.join("\n")
    );
}

/// Panics unless setting the Real variable `name` to `x` on a fresh instance is refused with
/// fmi2Error and an error message naming both the variable and the value.
pub fn assert_refused_naming<M: Model>(name: &str, x: f64) {
    let h = Harness::<M>::new(0.0).expect("the model instantiates");
    assert_eq!(h.set_real(name, x), Status::Error, "{name} = {x} accepted");
    let msg = h.messages(Status::Error);
    assert!(
        msg.contains(name) && msg.contains(&format!("{x}")),
        "{name} = {x}: the refusal does not name the variable and the value: {msg}"
    );
}

fn accepts<M: Model>(
    v: &ScalarVariable,
    b: Setting,
    what: &str,
    context: &Context,
) -> Option<String> {
    let name = v.name.as_str();
    let Some(h) = Harness::<M>::new(0.0) else {
        return Some(format!("{name}: instantiation refused"));
    };
    for (other, s) in context(name, b) {
        if apply(&h, &other, s) != Status::Ok {
            return Some(format!(
                "{name} = {b:?}: the context {other} = {s:?} was refused: {}",
                h.messages(Status::Error)
            ));
        }
    }
    if apply(&h, name, b) != Status::Ok {
        return Some(format!(
            "{name} = {b:?} (declared {what}) refused by the setter: {}",
            h.messages(Status::Error)
        ));
    }
    if h.initialise() != Status::Ok {
        return Some(format!(
            "{name} = {b:?} (declared {what}) refused at initialisation: {}",
            h.messages(Status::Error)
        ));
    }
    let later = v.variability == Variability::Tunable || v.causality == Causality::Input;
    if later && apply(&h, name, b) != Status::Ok {
        return Some(format!(
            "{name} = {b:?} (declared {what}) refused after initialisation: {}",
            h.messages(Status::Error)
        ));
    }
    None
}

fn refuses<M: Model>(v: &ScalarVariable, out: Setting, what: &str) -> Option<String> {
    let name = v.name.as_str();
    let h = Harness::<M>::new(0.0)?;
    let status = apply(&h, name, out);
    let errors = h.messages(Status::Error);
    if status != Status::Error {
        Some(format!(
            "{name} = {out:?} (beyond its declared {what}) answered {status:?}, not fmi2Error"
        ))
    } else if !errors.contains(name) {
        Some(format!(
            "{name} = {out:?} (beyond its declared {what}) refused without naming it: {errors}"
        ))
    } else {
        None
    }
}
