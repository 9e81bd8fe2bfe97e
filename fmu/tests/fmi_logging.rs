//! The plant's Newton trace through the C ABI: the FMU prints nothing, and its trace reaches the
//! importer's logger under `logNewton` (declared in the description) while that category is on,
//! with loggingOn and then by `fmi2SetDebugLogging`; tracing changes no result.

use std::ffi::{c_char, CString};

use netpocket::fmi_binding::{NetPocket, LOG_NEWTON};
use netpocket_fmi::conformance::Harness;
use netpocket_fmi::{ffi, Model, Status};

/// An initialised plant on the coarse 2 m mesh (the harness instantiates with loggingOn).
fn started() -> Harness<NetPocket> {
    let h = Harness::<NetPocket>::new(0.0).expect("instantiates");
    assert_eq!(h.set_integer("net.n_around", 3), Status::Ok);
    assert_eq!(h.set_integer("net.n_along", 6), Status::Ok);
    assert_eq!(h.initialise(), Status::Ok, "{}", h.messages(Status::Error));
    h
}

/// `fmi2SetDebugLogging(on, ["logNewton"])`.
fn newton_logging(h: &Harness<NetPocket>, on: bool) -> Status {
    let name = CString::new(LOG_NEWTON).unwrap();
    let names: [*const c_char; 1] = [name.as_ptr()];
    // SAFETY: a live component and one valid C string.
    unsafe { ffi::fmi2SetDebugLogging::<NetPocket>(h.component(), on as i32, 1, names.as_ptr()) }
}

/// The messages under `logNewton` since the last call (each checked to be fmi2OK).
fn newton_lines(h: &Harness<NetPocket>) -> Vec<String> {
    h.log
        .take()
        .into_iter()
        .filter(|l| l.category == LOG_NEWTON)
        .inspect(|l| assert_eq!(l.status, Status::Ok as i32, "{l:?}"))
        .map(|l| l.message)
        .collect()
}

#[test]
fn the_newton_trace_reaches_the_logger_only_while_log_newton_is_on() {
    let declared = &NetPocket::description().log_categories;
    assert!(
        declared.iter().any(|c| c.name == LOG_NEWTON),
        "{declared:?}"
    );
    let h = started();
    h.log.take();
    // loggingOn switched every category on: two internal steps of 5 ms, each from iteration 0.
    assert_eq!(h.do_step(0.0, 0.01), Status::Ok);
    let on = newton_lines(&h);
    let starts: Vec<&String> = on.iter().filter(|l| l.contains(" it 0 |r| ")).collect();
    assert_eq!(starts.len(), 2, "{on:#?}");
    assert!(
        starts[0].starts_with("t 0.0000 h 5.00e-3 it 0 |r| "),
        "{on:#?}"
    );
    assert!(on.iter().any(|l| l.starts_with("  factor ")), "{on:#?}");
    assert_eq!(newton_logging(&h, false), Status::Ok);
    assert_eq!(h.do_step(0.01, 0.01), Status::Ok);
    assert!(newton_lines(&h).is_empty(), "switched off");
    assert_eq!(newton_logging(&h, true), Status::Ok);
    assert_eq!(h.do_step(0.02, 0.01), Status::Ok);
    assert!(
        newton_lines(&h).iter().any(|l| l.starts_with("t 0.0200 ")),
        "on again"
    );
}

#[test]
fn tracing_changes_no_result() {
    let quiet = started();
    assert_eq!(newton_logging(&quiet, false), Status::Ok);
    let traced = started();
    for k in 0..10 {
        let t = k as f64 * 0.01;
        assert_eq!(quiet.do_step(t, 0.01), Status::Ok);
        assert_eq!(traced.do_step(t, 0.01), Status::Ok);
    }
    assert!(newton_lines(&quiet).is_empty());
    assert!(!newton_lines(&traced).is_empty());
    for name in [
        "solver.newton_iterations",
        "solver.factorizations",
        "solver.steps",
    ] {
        assert_eq!(quiet.get_integer(name), traced.get_integer(name), "{name}");
    }
    for name in [
        "rods.angle",
        "energy.total",
        "net.force_on_sc[2]",
        "target.r[2]",
    ] {
        let (a, b) = (
            quiet.get_real(name).unwrap(),
            traced.get_real(name).unwrap(),
        );
        assert_eq!(a.to_bits(), b.to_bits(), "{name}: {a} vs {b}");
    }
}
