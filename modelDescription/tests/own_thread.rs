//! A model with [`Model::OWN_THREAD`]: its calls run on one thread the instance owns, the
//! importer's logger is still called on the importer's thread, panics there are caught, and
//! `fmi2FreeInstance` joins the thread, so the thread-locals the model created are dropped
//! (what lets `dlclose` unmap the library: glibc keeps a library with live thread-local
//! destructors mapped).

mod common;

use std::sync::atomic::Ordering;

use common::*;
use netpocket_fmi::ffi::{self as f, Status};
use netpocket_fmi::Model;

type P = ThreadProbe;

/// The tests share [`STEP_THREADS`] and [`PROBE_BUFFERS_DROPPED`]: one at a time.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// A co-simulation instance of the probe that logs into `rec` (which must outlive it).
fn instance(rec: &Recorder) -> *mut std::ffi::c_void {
    let cb = callbacks(rec);
    let name = cstr("probe");
    let guid = cstr(&P::description().guid);
    // SAFETY: valid C strings and callbacks (the layer copies the callback struct).
    let c = unsafe {
        f::fmi2Instantiate::<P>(name.as_ptr(), 1, guid.as_ptr(), std::ptr::null(), &cb, 0, 1)
    };
    assert!(!c.is_null(), "{}", rec.dump());
    c
}

#[test]
fn calls_run_on_one_owned_thread_logs_reach_the_caller_and_free_joins_it() {
    let _one = serial();
    let rec = Recorder::default();
    let dropped_before = PROBE_BUFFERS_DROPPED.load(Ordering::SeqCst);
    let caller = std::thread::current().id();
    // SAFETY: a live instance, freed once at the end.
    unsafe {
        let c = instance(&rec);
        assert_eq!(
            f::fmi2SetupExperiment::<P>(c, 0, 0.0, 0.0, 0, 0.0),
            Status::Ok
        );
        assert_eq!(f::fmi2EnterInitializationMode::<P>(c), Status::Ok);
        assert_eq!(f::fmi2ExitInitializationMode::<P>(c), Status::Ok);
        STEP_THREADS.lock().unwrap().clear();
        for k in 0..3 {
            assert_eq!(f::fmi2DoStep::<P>(c, k as f64 * 0.5, 0.5, 1), Status::Ok);
        }
        // A discarded step logs its reason (FMI 2.0 section 4.2.2: fmi2Discard), from the
        // owned thread's call, on the caller's thread.
        rec.take();
        assert_eq!(f::fmi2DoStep::<P>(c, 1.5, 2.0, 1), Status::Discard);
        let lines = rec.take();
        let discard = lines
            .iter()
            .find(|l| l.message.contains("probe steps are at most 1 s, not 2 s"))
            .unwrap_or_else(|| panic!("{lines:#?}"));
        assert_eq!(discard.thread, caller);
        let threads = STEP_THREADS.lock().unwrap().clone();
        assert_eq!(threads.len(), 4);
        assert!(
            threads.iter().all(|&t| t == threads[0] && t != caller),
            "{threads:?}"
        );
        assert_eq!(
            PROBE_BUFFERS_DROPPED.load(Ordering::SeqCst),
            dropped_before,
            "the owned thread's buffer lives while the instance does"
        );
        f::fmi2FreeInstance::<P>(c);
    }
    assert_eq!(
        PROBE_BUFFERS_DROPPED.load(Ordering::SeqCst),
        dropped_before + 1,
        "fmi2FreeInstance joined the owned thread and its thread-local was dropped"
    );
}

#[test]
fn a_panic_on_the_owned_thread_is_an_error_with_its_message() {
    let _one = serial();
    let rec = Recorder::default();
    // SAFETY: as above.
    unsafe {
        let c = instance(&rec);
        f::fmi2EnterInitializationMode::<P>(c);
        f::fmi2ExitInitializationMode::<P>(c);
        assert_eq!(f::fmi2DoStep::<P>(c, 0.0, 13.0, 1), Status::Error);
        assert!(
            rec.any("fmi2DoStep: panic caught: probe step of 13 s"),
            "{}",
            rec.dump()
        );
        // FMI 2.0 section 2.1.3 (state table): after fmi2Error only reset, free and the
        // getters; reset gives a working instance again.
        assert_eq!(f::fmi2Reset::<P>(c), Status::Ok);
        f::fmi2EnterInitializationMode::<P>(c);
        f::fmi2ExitInitializationMode::<P>(c);
        assert_eq!(f::fmi2DoStep::<P>(c, 0.0, 0.5, 1), Status::Ok);
        f::fmi2FreeInstance::<P>(c);
    }
}
