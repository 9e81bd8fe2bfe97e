//! The FMI 2.0 C API of the layer, driven through the generic extern "C" functions of the
//! test models: call sequence, argument checks, set rules, panics, FMU state, logger,
//! resources, model exchange against the closed form.

mod common;

use std::ffi::{c_char, c_int, c_void};
use std::ptr::{null, null_mut};

use common::*;
use netpocket_fmi::ffi::{self as f, status_kind, EventInfo, Status};
use netpocket_fmi::resource::parse_resource_location;
use netpocket_fmi::Model;

type L = Lag;

fn inst<M: Model>(rec: &Recorder, kind: c_int, resources: Option<&str>) -> *mut c_void {
    let cb = callbacks(rec);
    let name = cstr("inst1");
    let guid = cstr(&M::description().guid);
    let res = resources.map(cstr);
    // SAFETY: valid C strings and callbacks that outlive the call (copied by the layer).
    unsafe {
        f::fmi2Instantiate::<M>(
            name.as_ptr(),
            kind,
            guid.as_ptr(),
            res.as_ref().map_or(null(), |r| r.as_ptr()),
            &cb,
            0,
            1,
        )
    }
}

fn initialised(rec: &Recorder, kind: c_int) -> *mut c_void {
    let c = inst::<L>(rec, kind, None);
    assert!(!c.is_null(), "{}", rec.dump());
    unsafe {
        assert_eq!(
            f::fmi2SetupExperiment::<L>(c, 0, 0.0, 0.0, 0, 0.0),
            Status::Ok
        );
        assert_eq!(f::fmi2EnterInitializationMode::<L>(c), Status::Ok);
        assert_eq!(f::fmi2ExitInitializationMode::<L>(c), Status::Ok);
    }
    c
}

fn get_real(c: *mut c_void, vr: u32) -> (Status, f64) {
    let mut v = f64::NAN;
    let s = unsafe { f::fmi2GetReal::<L>(c, &vr, 1, &mut v) };
    (s, v)
}

fn set_real(c: *mut c_void, vr: u32, v: f64) -> Status {
    unsafe { f::fmi2SetReal::<L>(c, &vr, 1, &v) }
}

#[test]
fn co_simulation_run_matches_closed_form() {
    let rec = Recorder::default();
    let c = inst::<L>(&rec, 1, None);
    unsafe {
        assert_eq!(set_real(c, VR_TAU, 0.5), Status::Ok);
        assert_eq!(set_real(c, VR_X0, 2.0), Status::Ok);
        assert_eq!(
            f::fmi2SetupExperiment::<L>(c, 0, 0.0, 0.0, 1, 1.0),
            Status::Ok
        );
        assert_eq!(f::fmi2EnterInitializationMode::<L>(c), Status::Ok);
        assert_eq!(f::fmi2ExitInitializationMode::<L>(c), Status::Ok);
        // u = 1: x(t) = 1 + (2 - 1) exp(-t / 0.5). Steps of 0.1 accumulated by addition.
        assert_eq!(set_real(c, VR_U, 1.0), Status::Ok);
        let mut t = 0.0;
        for _ in 0..10 {
            assert_eq!(
                f::fmi2DoStep::<L>(c, t, 0.1, 1),
                Status::Ok,
                "{}",
                rec.dump()
            );
            t += 0.1; // 0.1 added ten times is 0.9999999999999999: accepted within 1e-12
        }
        let (s, y) = get_real(c, VR_Y);
        assert_eq!(s, Status::Ok);
        assert!((y - (1.0 + (-2.0f64).exp())).abs() < 1e-12, "{y}");
        let mut n = 0;
        assert_eq!(f::fmi2GetInteger::<L>(c, &VR_EVENTS, 1, &mut n), Status::Ok);
        assert_eq!(n, 2, "time events at 0.5 and 1.0");
        let mut lst = 0.0;
        assert_eq!(
            f::fmi2GetRealStatus::<L>(c, status_kind::LAST_SUCCESSFUL_TIME, &mut lst),
            Status::Ok
        );
        assert!((lst - 1.0).abs() < 1e-12);
        // Past the stop time: refused.
        assert_eq!(f::fmi2DoStep::<L>(c, t, 0.1, 1), Status::Error);
        assert!(rec.any("passes the stop time 1 s"), "{}", rec.dump());
        f::fmi2FreeInstance::<L>(c);
    }
}

#[test]
fn do_step_checks_time_and_step() {
    let rec = Recorder::default();
    let c = initialised(&rec, 1);
    unsafe {
        assert_eq!(f::fmi2DoStep::<L>(c, 0.0, 0.0, 1), Status::Error);
        assert!(rec.any("communicationStepSize 0 must be finite and > 0"));
        f::fmi2FreeInstance::<L>(c);
        let c = initialised(&rec, 1);
        assert_eq!(f::fmi2DoStep::<L>(c, 1e-9, 0.1, 1), Status::Error);
        assert!(
            rec.any("differs from the instance time 0 s"),
            "{}",
            rec.dump()
        );
        f::fmi2FreeInstance::<L>(c);
        // A large time with rounding noise well inside 1e-12 relative is accepted.
        let c = inst::<L>(&rec, 1, None);
        assert_eq!(
            f::fmi2SetupExperiment::<L>(c, 0, 0.0, 1e6, 0, 0.0),
            Status::Ok
        );
        f::fmi2EnterInitializationMode::<L>(c);
        f::fmi2ExitInitializationMode::<L>(c);
        assert_eq!(
            f::fmi2DoStep::<L>(c, 1e6 + 1e-7, 0.1, 1),
            Status::Ok,
            "{}",
            rec.dump()
        );
        f::fmi2FreeInstance::<L>(c);
    }
}

#[test]
fn illegal_call_sequences_are_errors_with_a_log_line() {
    let rec = Recorder::default();
    type Call = fn(*mut c_void) -> Status;
    let mut v = 0.0f64;
    let vp = &mut v as *mut f64 as usize;
    // (name, call) pairs that are illegal in state Instantiated.
    type Boxed<'a> = Box<dyn Fn(*mut c_void) -> Status + 'a>;
    let calls: Vec<(&str, Boxed)> = vec![
        (
            "fmi2ExitInitializationMode",
            Box::new(|c| unsafe { f::fmi2ExitInitializationMode::<L>(c) }),
        ),
        (
            "fmi2DoStep",
            Box::new(|c| unsafe { f::fmi2DoStep::<L>(c, 0.0, 0.1, 0) }),
        ),
        (
            "fmi2Terminate",
            Box::new(|c| unsafe { f::fmi2Terminate::<L>(c) }),
        ),
        (
            "fmi2GetReal",
            Box::new(move |c| unsafe { f::fmi2GetReal::<L>(c, &VR_Y, 1, vp as *mut f64) }),
        ),
        (
            "fmi2EnterEventMode",
            Box::new(|c| unsafe { f::fmi2EnterEventMode::<L>(c) }),
        ),
        (
            "fmi2NewDiscreteStates",
            Box::new(|c| unsafe { f::fmi2NewDiscreteStates::<L>(c, &mut EventInfo::default()) }),
        ),
        (
            "fmi2SetTime",
            Box::new(|c| unsafe { f::fmi2SetTime::<L>(c, 0.0) }),
        ),
        (
            "fmi2CancelStep",
            Box::new(|c| unsafe { f::fmi2CancelStep::<L>(c) }),
        ),
        (
            "fmi2GetDerivatives",
            Box::new(|c| unsafe { f::fmi2GetDerivatives::<L>(c, vp as *mut f64, 1) }),
        ),
        (
            "fmi2GetStatus",
            Box::new(|c| unsafe { f::fmi2GetStatus::<L>(c, 0, &mut Status::Ok) }),
        ),
        (
            "fmi2CompletedIntegratorStep",
            Box::new(|c| unsafe { f::fmi2CompletedIntegratorStep::<L>(c, 0, &mut 0, &mut 0) }),
        ),
    ];
    for (name, call) in &calls {
        let c = inst::<L>(&rec, 1, None);
        rec.take();
        assert_eq!(call(c), Status::Error, "{name}");
        let lines = rec.take();
        assert!(
            lines.iter().any(|l| l.message
                == format!("illegal call sequence: {name} in state Instantiated")
                && l.status == 3
                && l.category == "logStatusError"),
            "{name}: {lines:#?}"
        );
        // After an error only free/reset (and getters) are legal.
        let again: Call = |c| unsafe { f::fmi2EnterInitializationMode::<L>(c) };
        assert_eq!(again(c), Status::Error);
        assert!(rec.any("fmi2EnterInitializationMode in state Error"));
        let mut x = 0.0;
        assert_eq!(
            unsafe { f::fmi2GetReal::<L>(c, &VR_Y, 1, &mut x) },
            Status::Ok,
            "getter in Error"
        );
        assert_eq!(unsafe { f::fmi2Reset::<L>(c) }, Status::Ok);
        assert_eq!(
            unsafe { f::fmi2EnterInitializationMode::<L>(c) },
            Status::Ok,
            "legal after reset"
        );
        unsafe { f::fmi2FreeInstance::<L>(c) };
    }
    // A setter after terminate, a DoStep in a model-exchange instance.
    let c = initialised(&rec, 1);
    unsafe {
        assert_eq!(f::fmi2Terminate::<L>(c), Status::Ok);
        assert_eq!(set_real(c, VR_U, 1.0), Status::Error);
        assert!(rec.any("illegal call sequence: fmi2SetReal in state Terminated"));
        f::fmi2FreeInstance::<L>(c);
        let c = initialised(&rec, 0);
        assert_eq!(f::fmi2DoStep::<L>(c, 0.0, 0.1, 0), Status::Error);
        assert!(rec.any("illegal call sequence: fmi2DoStep in state EventMode"));
        f::fmi2FreeInstance::<L>(c);
    }
}

#[test]
fn set_rules_by_causality_and_variability() {
    let rec = Recorder::default();
    let c = inst::<L>(&rec, 1, None);
    unsafe {
        // Outputs, locals, constants never; wrong type and unknown VRs named.
        assert_eq!(set_real(c, VR_Y, 1.0), Status::Error);
        assert!(
            rec.any("cannot set 'y' (vr 5): it is an output"),
            "{}",
            rec.dump()
        );
        f::fmi2Reset::<L>(c);
        assert_eq!(set_real(c, VR_CONST, 1.0), Status::Error);
        assert!(rec.any("cannot set 'c' (vr 8): it is a constant"));
        f::fmi2Reset::<L>(c);
        assert_eq!(set_real(c, 77, 1.0), Status::Error);
        assert!(rec.any("value reference 77 is not a Real variable of Lag"));
        f::fmi2Reset::<L>(c);
        let one: c_int = 1;
        assert_eq!(
            f::fmi2SetInteger::<L>(c, &VR_EVENTS, 1, &one),
            Status::Error
        );
        assert!(rec.any("cannot set 'events' (vr 0): it is an output"));
        f::fmi2Reset::<L>(c);
        // Bounds and finiteness.
        assert_eq!(set_real(c, VR_TAU, -1.0), Status::Error);
        assert!(
            rec.any("cannot set 'tau' (vr 0) to -1: below its min 0.000001"),
            "{}",
            rec.dump()
        );
        f::fmi2Reset::<L>(c);
        assert_eq!(set_real(c, VR_U, f64::NAN), Status::Error);
        assert!(rec.any("cannot set 'u' (vr 4) to NaN: not finite"));
        f::fmi2Reset::<L>(c);
        // Fixed parameter after initialisation, tunable one fine.
        f::fmi2SetupExperiment::<L>(c, 0, 0.0, 0.0, 0, 0.0);
        f::fmi2EnterInitializationMode::<L>(c);
        assert_eq!(
            set_real(c, VR_TAU, 2.0),
            Status::Ok,
            "fixed parameter in initialisation mode"
        );
        f::fmi2ExitInitializationMode::<L>(c);
        assert_eq!(
            set_real(c, VR_PERIOD, 0.25),
            Status::Ok,
            "tunable between steps"
        );
        assert_eq!(set_real(c, VR_U, 0.5), Status::Ok, "input between steps");
        assert_eq!(set_real(c, VR_TAU, 3.0), Status::Error);
        assert!(rec.any("cannot set 'tau' (vr 0): it is a fixed parameter and the instance is initialised (state StepComplete)"), "{}", rec.dump());
        f::fmi2FreeInstance::<L>(c);
        // The model refuses a parameter at initialisation with its reason.
        let c = inst::<L>(&rec, 1, None);
        f::fmi2EnterInitializationMode::<L>(c);
        let mut m = netpocket_fmi::instance::Instance::<L>::from_component(c).unwrap();
        m.model.tau = 0.0;
        m = netpocket_fmi::instance::Instance::<L>::from_component(c).unwrap();
        let _ = &m;
        assert_eq!(f::fmi2ExitInitializationMode::<L>(c), Status::Error);
        assert!(rec.any("fmi2ExitInitializationMode: initialisation refused: tau = 0 must be > 0"));
        f::fmi2FreeInstance::<L>(c);
    }
}

#[test]
fn null_pointers_are_errors_not_crashes() {
    let rec = Recorder::default();
    unsafe {
        assert_eq!(f::fmi2DoStep::<L>(null_mut(), 0.0, 0.1, 0), Status::Error);
        assert_eq!(f::fmi2Reset::<L>(null_mut()), Status::Error);
        f::fmi2FreeInstance::<L>(null_mut());
        let garbage = Box::into_raw(Box::new([0u64; 64])) as *mut c_void;
        assert_eq!(
            f::fmi2Terminate::<L>(garbage),
            Status::Fatal,
            "foreign pointer"
        );
        drop(Box::from_raw(garbage as *mut [u64; 64]));
        let guid = cstr(&L::description().guid);
        assert!(f::fmi2Instantiate::<L>(
            cstr("a").as_ptr(),
            1,
            guid.as_ptr(),
            null(),
            null(),
            0,
            0
        )
        .is_null());
        let cb = callbacks(&rec);
        assert!(f::fmi2Instantiate::<L>(null(), 1, guid.as_ptr(), null(), &cb, 0, 0).is_null());
        assert!(rec.any("instanceName is NULL"));
        assert!(
            f::fmi2Instantiate::<L>(cstr("a").as_ptr(), 1, null(), null(), &cb, 0, 0).is_null()
        );
        assert!(rec.any("fmuGUID is NULL"));
        assert!(
            f::fmi2Instantiate::<L>(cstr("a").as_ptr(), 7, guid.as_ptr(), null(), &cb, 0, 0)
                .is_null()
        );
        assert!(rec.any("fmuType 7"));
        // A NULL logger is tolerated (messages dropped).
        let mut quiet = cb;
        quiet.logger = None;
        let c = f::fmi2Instantiate::<L>(cstr("a").as_ptr(), 1, guid.as_ptr(), null(), &quiet, 0, 0);
        assert!(!c.is_null());
        f::fmi2FreeInstance::<L>(c);

        let c = initialised(&rec, 1);
        let mut v = [0.0; 2];
        assert_eq!(
            f::fmi2GetReal::<L>(c, null(), 2, v.as_mut_ptr()),
            Status::Error
        );
        assert!(rec.any("fmi2GetReal: vr[] is NULL (n = 2)"));
        f::fmi2Reset::<L>(c);
        assert_eq!(
            f::fmi2SetReal::<L>(c, [VR_U].as_ptr(), 1, null()),
            Status::Error
        );
        assert!(rec.any("fmi2SetReal: value[] is NULL (n = 1)"));
        f::fmi2Reset::<L>(c);
        // n = 0 with NULL arrays is fine.
        assert_eq!(f::fmi2SetReal::<L>(c, null(), 0, null()), Status::Ok);
        assert_eq!(f::fmi2GetFMUstate::<L>(c, null_mut()), Status::Error);
        f::fmi2Reset::<L>(c);
        assert_eq!(f::fmi2SetDebugLogging::<L>(c, 1, 1, null()), Status::Error);
        f::fmi2FreeInstance::<L>(c);
    }
}

#[test]
fn guid_mismatch_returns_null_with_reason() {
    let rec = Recorder::default();
    let cb = callbacks(&rec);
    let wrong = cstr("{00000000-0000-0000-0000-000000000000}");
    let c = unsafe {
        f::fmi2Instantiate::<L>(cstr("a").as_ptr(), 1, wrong.as_ptr(), null(), &cb, 0, 0)
    };
    assert!(c.is_null());
    assert!(
        rec.any("GUID mismatch: the importer passed {00000000-0000-0000-0000-000000000000}"),
        "{}",
        rec.dump()
    );
    // Panicker has only co-simulation.
    let g = cstr(&Panicker::description().guid);
    let c = unsafe {
        f::fmi2Instantiate::<Panicker>(cstr("p").as_ptr(), 0, g.as_ptr(), null(), &cb, 0, 0)
    };
    assert!(c.is_null());
    assert!(rec.any("does not provide the model-exchange interface"));
}

#[test]
fn panics_become_errors_with_a_log_line() {
    let rec = Recorder::default();
    let c = inst::<Panicker>(&rec, 1, None);
    unsafe {
        let v = 13.0;
        assert_eq!(f::fmi2SetReal::<Panicker>(c, &0, 1, &v), Status::Error);
        assert!(
            rec.any("fmi2SetReal: panic caught: setter panics on 13"),
            "{}",
            rec.dump()
        );
        assert_eq!(f::fmi2Reset::<Panicker>(c), Status::Ok);
        f::fmi2EnterInitializationMode::<Panicker>(c);
        f::fmi2ExitInitializationMode::<Panicker>(c);
        rec.take();
        assert_eq!(f::fmi2DoStep::<Panicker>(c, 0.0, 0.1, 0), Status::Error);
        let lines = rec.take();
        let l = lines
            .iter()
            .find(|l| l.message.contains("panic caught"))
            .expect("logged");
        // The `%` of the panic message is escaped for the printf-style logger.
        assert_eq!(
            l.message,
            "fmi2DoStep: panic caught: do_step exploded at t = 0 (50%% done)"
        );
        assert_eq!(l.category, "logStatusError");
        assert_eq!(l.instance, "inst1");
        f::fmi2FreeInstance::<Panicker>(c);
    }
}

#[test]
fn logger_escapes_percent_and_honours_debug_logging() {
    let rec = Recorder::default();
    let c = initialised(&rec, 1);
    unsafe {
        // Printed through printf with no arguments the escaped message reproduces the text.
        let msg = netpocket_fmi::logger::escape_percent("100% of %s and %d");
        let fmt = cstr(&msg);
        let mut buf = [0 as c_char; 64];
        libc::snprintf(buf.as_mut_ptr(), buf.len(), fmt.as_ptr());
        let printed = std::ffi::CStr::from_ptr(buf.as_ptr()).to_str().unwrap();
        assert_eq!(printed, "100% of %s and %d");
        // String getter: value with '%', pointer valid until the next call.
        let mut p: *const c_char = null();
        assert_eq!(f::fmi2GetString::<L>(c, &VR_LABEL, 1, &mut p), Status::Ok);
        assert_eq!(std::ffi::CStr::from_ptr(p).to_str().unwrap(), "lag 100%");
        // Events are logged under logEvents while it is on, not after it is switched off.
        rec.take();
        assert_eq!(f::fmi2SetDebugLogging::<L>(c, 0, 0, null()), Status::Ok);
        let mut s: *mut c_void = null_mut();
        assert_eq!(f::fmi2GetFMUstate::<L>(c, &mut s), Status::Ok);
        assert!(rec.take().is_empty(), "all categories off");
        let cats = [cstr("logEvents")];
        let ptrs: Vec<*const c_char> = cats.iter().map(|c| c.as_ptr()).collect();
        assert_eq!(
            f::fmi2SetDebugLogging::<L>(c, 1, 1, ptrs.as_ptr()),
            Status::Ok
        );
        assert_eq!(f::fmi2GetFMUstate::<L>(c, &mut s), Status::Ok);
        let lines = rec.take();
        assert!(
            lines
                .iter()
                .any(|l| l.category == "logEvents" && l.message.contains("FMU state saved")),
            "{lines:#?}"
        );
        f::fmi2FreeFMUstate::<L>(c, &mut s);
        assert!(s.is_null());
        // Unknown category.
        let bad = [cstr("logNonsense")];
        let ptrs: Vec<*const c_char> = bad.iter().map(|c| c.as_ptr()).collect();
        assert_eq!(
            f::fmi2SetDebugLogging::<L>(c, 1, 1, ptrs.as_ptr()),
            Status::Error
        );
        assert!(rec.any("unknown log category 'logNonsense'"));
        f::fmi2FreeInstance::<L>(c);
    }
}

/// A model's own category: declared in the description, on with `loggingOn`, switched by
/// `fmi2SetDebugLogging` like the layer's, its messages passed on with fmi2OK under it.
#[test]
fn a_model_logs_under_its_own_category_only_while_it_is_on() {
    let declared = &L::description().log_categories;
    assert!(declared.iter().any(|c| c.name == LOG_STEP), "{declared:?}");
    let rec = Recorder::default();
    let c = initialised(&rec, 1);
    let steps = |rec: &Recorder| -> Vec<String> {
        rec.take()
            .into_iter()
            .filter(|l| l.category == LOG_STEP)
            .inspect(|l| assert_eq!(l.status, Status::Ok as i32))
            .map(|l| l.message)
            .collect()
    };
    unsafe {
        rec.take();
        assert_eq!(f::fmi2DoStep::<L>(c, 0.0, 0.1, 1), Status::Ok);
        let on = steps(&rec);
        assert_eq!(on.len(), 1, "loggingOn switches it on: {on:?}");
        assert!(on[0].starts_with("step 0 s + 0.1 s: x = "), "{on:?}");
        let cat = [cstr(LOG_STEP)];
        let ptrs: Vec<*const c_char> = cat.iter().map(|c| c.as_ptr()).collect();
        assert_eq!(
            f::fmi2SetDebugLogging::<L>(c, 0, 1, ptrs.as_ptr()),
            Status::Ok
        );
        assert_eq!(f::fmi2DoStep::<L>(c, 0.1, 0.1, 1), Status::Ok);
        assert!(steps(&rec).is_empty(), "switched off by name");
        assert_eq!(
            f::fmi2SetDebugLogging::<L>(c, 1, 1, ptrs.as_ptr()),
            Status::Ok
        );
        assert_eq!(f::fmi2DoStep::<L>(c, 0.2, 0.1, 1), Status::Ok);
        assert_eq!(steps(&rec).len(), 1, "on again by name");
        assert_eq!(f::fmi2SetDebugLogging::<L>(c, 0, 0, null()), Status::Ok);
        assert_eq!(f::fmi2DoStep::<L>(c, 0.3, 0.1, 1), Status::Ok);
        assert!(steps(&rec).is_empty(), "all categories off");
        f::fmi2FreeInstance::<L>(c);
    }
}

#[test]
fn resource_locations_of_all_forms() {
    let p = |s: &str| parse_resource_location(Some(s));
    assert_eq!(
        p("file:///tmp/fmu/resources").unwrap().unwrap().to_str(),
        Some("/tmp/fmu/resources")
    );
    assert_eq!(
        p("file:/tmp/fmu/resources/").unwrap().unwrap().to_str(),
        Some("/tmp/fmu/resources/")
    );
    assert_eq!(
        p("file://localhost/tmp/x").unwrap().unwrap().to_str(),
        Some("/tmp/x")
    );
    assert_eq!(
        p("file:///tmp/my%20dir/r%25s").unwrap().unwrap().to_str(),
        Some("/tmp/my dir/r%s")
    );
    assert_eq!(
        p("file:///tmp/%C3%A9t%C3%A9").unwrap().unwrap().to_str(),
        Some("/tmp/été")
    );
    assert_eq!(
        p("/plain/path").unwrap().unwrap().to_str(),
        Some("/plain/path")
    );
    assert_eq!(parse_resource_location(None).unwrap(), None);
    assert_eq!(p("").unwrap(), None);
    assert!(p("file://remotehost/x")
        .unwrap_err()
        .contains("host 'remotehost' is not local"));
    assert!(p("http://x/y").is_err());
    assert!(p("file:///bad%2")
        .unwrap_err()
        .contains("truncated percent-escape"));
    assert!(p("file:///bad%zz")
        .unwrap_err()
        .contains("bad percent-escape"));
    // A bad location is a warning at instantiate, not a failure.
    let rec = Recorder::default();
    let c = inst::<L>(&rec, 1, Some("http://nowhere"));
    assert!(!c.is_null());
    assert!(rec.any("continuing without resources"));
    unsafe { f::fmi2FreeInstance::<L>(c) };
}

/// A new FMU state of `c` and its serialised bytes.
unsafe fn saved(c: *mut c_void) -> (*mut c_void, Vec<c_char>) {
    let mut s: *mut c_void = null_mut();
    let mut size = 0usize;
    // SAFETY: a live component; `bytes` has the size the FMU asked for.
    unsafe {
        assert_eq!(f::fmi2GetFMUstate::<L>(c, &mut s), Status::Ok);
        assert_eq!(
            f::fmi2SerializedFMUstateSize::<L>(c, s, &mut size),
            Status::Ok
        );
        let mut bytes = vec![0 as c_char; size];
        assert_eq!(
            f::fmi2SerializeFMUstate::<L>(c, s, bytes.as_mut_ptr(), size),
            Status::Ok
        );
        (s, bytes)
    }
}

/// FMI 2.0 section 2.1.8: after fmi2Error an importer may restart from an FMU state saved
/// before the error, with `fmi2SetFMUstate`, and may deserialise a saved state first. The
/// restored instance is back in the saved state (stepComplete at the saved time) and steps on
/// to the same values as the instance that never failed.
#[test]
fn a_state_saved_before_an_error_restores_the_instance() {
    let rec = Recorder::default();
    let c = initialised(&rec, 1);
    unsafe {
        set_real(c, VR_U, 0.2);
        assert_eq!(f::fmi2DoStep::<L>(c, 0.0, 0.3, 0), Status::Ok);
        let (mut s, bytes) = saved(c);
        let size = bytes.len();
        assert_eq!(f::fmi2DoStep::<L>(c, 0.3, 0.4, 0), Status::Ok);
        let (_, y_ref) = get_real(c, VR_Y);
        // Set the state back, then fail: a step from the wrong communication point.
        assert_eq!(f::fmi2SetFMUstate::<L>(c, s), Status::Ok);
        assert_eq!(f::fmi2DoStep::<L>(c, 5.0, 0.4, 0), Status::Error);
        assert_eq!(
            f::fmi2DoStep::<L>(c, 0.3, 0.4, 0),
            Status::Error,
            "error state"
        );
        assert_eq!(f::fmi2SetFMUstate::<L>(c, s), Status::Ok, "{}", rec.dump());
        assert_eq!(
            f::fmi2DoStep::<L>(c, 0.3, 0.4, 0),
            Status::Ok,
            "{}",
            rec.dump()
        );
        assert_eq!(get_real(c, VR_Y).1, y_ref);
        // The same from the serialised bytes, deserialised in the error state.
        assert_eq!(f::fmi2DoStep::<L>(c, 0.0, 0.1, 0), Status::Error);
        let mut s2: *mut c_void = null_mut();
        assert_eq!(
            f::fmi2DeSerializeFMUstate::<L>(c, bytes.as_ptr(), size, &mut s2),
            Status::Ok,
            "{}",
            rec.dump()
        );
        assert_eq!(f::fmi2SetFMUstate::<L>(c, s2), Status::Ok);
        assert_eq!(f::fmi2DoStep::<L>(c, 0.3, 0.4, 0), Status::Ok);
        assert_eq!(get_real(c, VR_Y).1, y_ref);
        assert_eq!(f::fmi2FreeFMUstate::<L>(c, &mut s), Status::Ok);
        assert_eq!(f::fmi2FreeFMUstate::<L>(c, &mut s2), Status::Ok);
        f::fmi2FreeInstance::<L>(c);
    }
}

#[test]
fn fmu_state_round_trip_and_corruption() {
    let rec = Recorder::default();
    let c = initialised(&rec, 1);
    unsafe {
        set_real(c, VR_U, 0.2);
        f::fmi2DoStep::<L>(c, 0.0, 0.3, 0);
        let (_, y_saved) = get_real(c, VR_Y);
        let (mut s, mut bytes) = saved(c);
        let size = bytes.len();
        assert_eq!(
            &bytes[..8].iter().map(|&b| b as u8).collect::<Vec<_>>(),
            b"NPFMUST\0"
        );
        // Move on, then restore the live snapshot: same output, same time.
        f::fmi2DoStep::<L>(c, 0.3, 0.4, 0);
        let (_, y_later) = get_real(c, VR_Y);
        assert!(y_later != y_saved);
        assert_eq!(f::fmi2SetFMUstate::<L>(c, s), Status::Ok);
        assert_eq!(get_real(c, VR_Y).1, y_saved);
        assert_eq!(
            f::fmi2DoStep::<L>(c, 0.3, 0.4, 0),
            Status::Ok,
            "time restored to 0.3"
        );
        assert_eq!(get_real(c, VR_Y).1, y_later, "deterministic replay");
        // Deserialize into a new state object and restore it.
        let mut s2: *mut c_void = null_mut();
        assert_eq!(
            f::fmi2DeSerializeFMUstate::<L>(c, bytes.as_ptr(), size, &mut s2),
            Status::Ok
        );
        assert_eq!(f::fmi2SetFMUstate::<L>(c, s2), Status::Ok);
        assert_eq!(get_real(c, VR_Y).1, y_saved);
        let m = &netpocket_fmi::instance::Instance::<L>::from_component(c)
            .unwrap()
            .model;
        assert_eq!(m.label, "lag 100%");
        assert!((m.x - (0.2 + 0.8 * (-0.3f64).exp())).abs() < 1e-15);
        // Corruptions: each a refusal with its reason, never a crash.
        let cases: Vec<(Vec<c_char>, &str)> = vec![
            (
                {
                    let mut b = bytes.clone();
                    b[0] = b'X' as c_char;
                    b
                },
                "wrong magic",
            ),
            (
                {
                    let mut b = bytes.clone();
                    b[8] = 9;
                    b
                },
                "format version 9",
            ),
            (
                {
                    let mut b = bytes.clone();
                    b[30] ^= 1;
                    b
                },
                "belongs to guid",
            ),
            (
                {
                    let mut b = bytes.clone();
                    let n = b.len();
                    b[n - 3] ^= 0x40;
                    b
                },
                "checksum mismatch",
            ),
            (bytes[..bytes.len() - 1].to_vec(), "buffer has"),
            (bytes[..5].to_vec(), "truncated"),
        ];
        for (b, why) in cases {
            rec.take();
            let mut s3: *mut c_void = null_mut();
            assert_eq!(
                f::fmi2DeSerializeFMUstate::<L>(c, b.as_ptr(), b.len(), &mut s3),
                Status::Error,
                "{why}"
            );
            assert!(s3.is_null());
            assert!(rec.any(why), "{why}: {}", rec.dump());
            f::fmi2Reset::<L>(c);
        }
        // Size mismatch on serialize.
        assert_eq!(
            f::fmi2SerializeFMUstate::<L>(c, s, bytes.as_mut_ptr(), size - 1),
            Status::Error
        );
        assert!(rec.any("differs from fmi2SerializedFMUstateSize"));
        f::fmi2Reset::<L>(c);
        // A freed state is refused, freeing sets the pointer NULL.
        let s_copy = s;
        assert_eq!(f::fmi2FreeFMUstate::<L>(c, &mut s), Status::Ok);
        assert!(s.is_null());
        let _ = s_copy; // dangling now: not used
        assert_eq!(f::fmi2FreeFMUstate::<L>(c, &mut s2), Status::Ok);
        f::fmi2FreeInstance::<L>(c);
    }
}

#[test]
fn reset_gives_a_fresh_model_at_time_zero() {
    let rec = Recorder::default();
    let c = initialised(&rec, 1);
    unsafe {
        set_real(c, VR_U, 3.0);
        f::fmi2DoStep::<L>(c, 0.0, 0.7, 0);
        assert_eq!(f::fmi2Reset::<L>(c), Status::Ok);
        let i = netpocket_fmi::instance::Instance::<L>::from_component(c).unwrap();
        assert_eq!(i.layer.time, 0.0);
        let fresh = {
            let mut m = L::instantiate(&netpocket_fmi::InstantiateContext {
                instance_name: "x".into(),
                kind: netpocket_fmi::FmuKind::CoSimulation,
                resource_dir: None,
                logging_on: false,
            })
            .unwrap();
            m.tau = 1.0;
            m.x0 = 1.0;
            m.x = 1.0;
            m.period = 0.5;
            m.level = 0.5;
            m.label = "lag 100%".into();
            m
        };
        assert_eq!(
            i.model, fresh,
            "every start value re-applied, state and counters reset"
        );
        f::fmi2EnterInitializationMode::<L>(c);
        f::fmi2ExitInitializationMode::<L>(c);
        assert_eq!(f::fmi2DoStep::<L>(c, 0.0, 0.1, 0), Status::Ok);
        f::fmi2FreeInstance::<L>(c);
    }
}

/// Explicit Euler through the model-exchange C API against x(t) = u + (x0 - u) e^{-t/tau};
/// the error must shrink like h (first order) and the time events fire at k * period.
#[test]
fn model_exchange_euler_matches_closed_form() {
    fn run(h: f64) -> (f64, i32) {
        let rec = Recorder::default();
        let c = inst::<L>(&rec, 0, None);
        unsafe {
            assert_eq!(set_real(c, VR_TAU, 0.5), Status::Ok);
            assert_eq!(set_real(c, VR_U, 0.25), Status::Ok);
            f::fmi2SetupExperiment::<L>(c, 0, 0.0, 0.0, 1, 1.0);
            f::fmi2EnterInitializationMode::<L>(c);
            assert_eq!(f::fmi2ExitInitializationMode::<L>(c), Status::Ok);
            let mut info = EventInfo::default();
            assert_eq!(f::fmi2NewDiscreteStates::<L>(c, &mut info), Status::Ok);
            assert_eq!(info.next_event_time_defined, 1);
            assert_eq!(f::fmi2EnterContinuousTimeMode::<L>(c), Status::Ok);
            let mut x = [0.0];
            let mut dx = [0.0];
            let mut z = [0.0];
            let mut nominal = [0.0];
            assert_eq!(
                f::fmi2GetNominalsOfContinuousStates::<L>(c, nominal.as_mut_ptr(), 1),
                Status::Ok
            );
            assert_eq!(nominal[0], 1.0);
            assert_eq!(
                f::fmi2GetContinuousStates::<L>(c, x.as_mut_ptr(), 1),
                Status::Ok
            );
            assert_eq!(x[0], 1.0);
            let n = (1.0 / h).round() as usize;
            for k in 0..n {
                let t = k as f64 * h;
                assert_eq!(
                    f::fmi2GetDerivatives::<L>(c, dx.as_mut_ptr(), 1),
                    Status::Ok
                );
                x[0] += h * dx[0];
                let t1 = (k + 1) as f64 * h;
                assert_eq!(f::fmi2SetTime::<L>(c, t1), Status::Ok);
                assert_eq!(
                    f::fmi2SetContinuousStates::<L>(c, x.as_ptr(), 1),
                    Status::Ok
                );
                assert_eq!(
                    f::fmi2GetEventIndicators::<L>(c, z.as_mut_ptr(), 1),
                    Status::Ok
                );
                assert!((z[0] - (x[0] - 0.5)).abs() < 1e-15);
                let (mut enter, mut term) = (0, 0);
                assert_eq!(
                    f::fmi2CompletedIntegratorStep::<L>(c, 1, &mut enter, &mut term),
                    Status::Ok
                );
                let _ = t;
                if info.next_event_time_defined == 1 && t1 >= info.next_event_time - 1e-9 {
                    assert_eq!(f::fmi2EnterEventMode::<L>(c), Status::Ok);
                    assert_eq!(f::fmi2NewDiscreteStates::<L>(c, &mut info), Status::Ok);
                    assert_eq!(f::fmi2EnterContinuousTimeMode::<L>(c), Status::Ok);
                }
            }
            // Wrong sizes are refused.
            assert_eq!(
                f::fmi2GetDerivatives::<L>(c, dx.as_mut_ptr(), 2),
                Status::Error
            );
            assert!(rec.any("nx = 2, the model has 1"));
            let mut events = 0;
            f::fmi2GetInteger::<L>(c, &VR_EVENTS, 1, &mut events);
            f::fmi2FreeInstance::<L>(c);
            (x[0], events)
        }
    }
    let exact = 0.25 + 0.75 * (-2.0f64).exp();
    let (x1, ev1) = run(1e-3);
    let (x2, _) = run(5e-4);
    let (e1, e2) = ((x1 - exact).abs(), (x2 - exact).abs());
    // Leading Euler error: h t (x0-u) e^{-t/tau} / (2 tau^2) = 1e-3 * 0.75 * e^-2 * 2 = 2.03e-4 at h = 1e-3.
    let lead = 1e-3 * 0.75 * (-2.0f64).exp() / (2.0 * 0.25);
    assert!(
        (e1 - lead).abs() < 0.01 * lead,
        "e1 {e1} vs leading term {lead}"
    );
    assert!(
        (e1 / e2 - 2.0).abs() < 0.01,
        "first order: ratio {}",
        e1 / e2
    );
    assert_eq!(ev1, 2, "time events at 0.5 s and 1.0 s");
}

#[test]
fn status_functions() {
    let rec = Recorder::default();
    let c = initialised(&rec, 1);
    unsafe {
        let mut b = 7;
        assert_eq!(
            f::fmi2GetBooleanStatus::<L>(c, status_kind::TERMINATED, &mut b),
            Status::Ok
        );
        assert_eq!(b, 0);
        let mut st = Status::Ok;
        assert_eq!(
            f::fmi2GetStatus::<L>(c, status_kind::DO_STEP_STATUS, &mut st),
            Status::Error
        );
        assert!(rec.any("status kind 0 is not defined for fmi2GetStatus"));
        f::fmi2FreeInstance::<L>(c);
        let c = initialised(&rec, 1);
        let mut dv = [0.0];
        assert_eq!(
            f::fmi2GetDirectionalDerivative::<L>(
                c,
                &VR_Y,
                1,
                &VR_U,
                1,
                [1.0].as_ptr(),
                dv.as_mut_ptr()
            ),
            Status::Error
        );
        assert!(rec.any("directional derivatives are not provided"));
        f::fmi2FreeInstance::<L>(c);
    }
    let v = unsafe { std::ffi::CStr::from_ptr(f::fmi2GetVersion()) };
    assert_eq!(v.to_str().unwrap(), "2.0");
    let p = unsafe { std::ffi::CStr::from_ptr(f::fmi2GetTypesPlatform()) };
    assert_eq!(p.to_str().unwrap(), "default");
}

#[test]
fn many_instances_in_threads_are_independent() {
    let handles: Vec<_> = (0..4)
        .map(|k| {
            std::thread::spawn(move || {
                let rec = Recorder::default();
                for _ in 0..50 {
                    let c = inst::<L>(&rec, 1, None);
                    let u = k as f64;
                    unsafe {
                        set_real(c, VR_U, u);
                        f::fmi2EnterInitializationMode::<L>(c);
                        f::fmi2ExitInitializationMode::<L>(c);
                        assert_eq!(f::fmi2DoStep::<L>(c, 0.0, 1.0, 0), Status::Ok);
                        let y = get_real(c, VR_Y).1;
                        assert!((y - (u + (1.0 - u) * (-1.0f64).exp())).abs() < 1e-14);
                        f::fmi2FreeInstance::<L>(c);
                    }
                }
            })
        })
        .collect();
    for h in handles {
        h.join().unwrap();
    }
}
