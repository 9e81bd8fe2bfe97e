//! The plant's time through the C ABI: it starts at `fmi2SetupExperiment`'s start time and
//! its schedules count from there, and every step request returns promptly.

use std::time::{Duration, Instant};

use netpocket::fmi_binding::{NetPocket, MAX_INTERNAL_STEPS_PER_CALL};
use netpocket_fmi::conformance::Harness;
use netpocket_fmi::Status;

/// An initialised plant on the coarse 2 m mesh started at `t0` (s).
fn started(t0: f64) -> Harness<NetPocket> {
    let h = Harness::<NetPocket>::new(t0).expect("instantiates and accepts the start time");
    assert_eq!(h.set_integer("net.n_around", 3), Status::Ok);
    assert_eq!(h.set_integer("net.n_along", 6), Status::Ok);
    assert_eq!(h.initialise(), Status::Ok, "{}", h.messages(Status::Error));
    h
}

/// (cumulative internal steps, cumulative Newton iterations, rod angle in rad) after each of
/// `n` communication steps of `dt` s from `t0`.
fn run(t0: f64, n: usize, dt: f64) -> Vec<(i32, i32, f64)> {
    let h = started(t0);
    (1..=n)
        .map(|k| {
            let t = t0 + (k - 1) as f64 * dt;
            assert_eq!(h.do_step(t, dt), Status::Ok, "t0 {t0}: step at {t} s");
            (
                h.get_integer("solver.steps").unwrap(),
                h.get_integer("solver.newton_iterations").unwrap(),
                h.get_real("rods.angle").unwrap(),
            )
        })
        .collect()
}

/// The rods start closing at the start time whatever it is (the scenario's times count from
/// the capture start), so runs started at -1, 2 and 8.9 s take the internal steps of the run
/// started at 0: two 5 ms steps per 10 ms communication step, the same Newton iterations,
/// and the rod angle of the same time since the start (to the roundoff of t - t0).
#[test]
fn a_run_takes_the_same_internal_steps_whatever_its_start_time() {
    let reference = run(0.0, 10, 0.01);
    for (k, r) in reference.iter().enumerate() {
        assert_eq!(r.0, 2 * (k as i32 + 1), "internal steps after step {k}");
    }
    assert!(reference[9].2 > 0.0, "the rods close from the start");
    for t0 in [-1.0, 2.0, 8.9] {
        let other = run(t0, 10, 0.01);
        println!("t0 = {t0} s: (steps, Newton, angle) {:?}", other.last());
        for (k, (a, b)) in reference.iter().zip(&other).enumerate() {
            assert_eq!((a.0, a.1), (b.0, b.1), "t0 = {t0}: step {k}");
            assert!(
                (a.2 - b.2).abs() <= 1e-12,
                "t0 = {t0}: rod angle {} vs {}",
                b.2,
                a.2
            );
        }
    }
}

fn timed(f: impl FnOnce() -> Status) -> (Status, Duration) {
    let clock = Instant::now();
    let s = f();
    (s, clock.elapsed())
}

/// A communication step that would need more internal steps than one call takes is
/// fmi2Discard at once, naming the condition and the value, the plant left at the start; the
/// same bound holds for any step size, 1e30 s included.
#[test]
fn a_huge_step_is_discarded_promptly_with_its_reason() {
    for h_big in [1e30, 1e9, MAX_INTERNAL_STEPS_PER_CALL * 5e-3 * (1.0 + 1e-6)] {
        let h = started(0.0);
        let (s, wall) = timed(|| h.do_step(0.0, h_big));
        println!("doStep(0, {h_big:e}): {s:?} in {wall:?}");
        assert_eq!(s, Status::Discard);
        assert!(wall < Duration::from_secs(1), "{wall:?}");
        let msg = h.messages(Status::Discard);
        assert!(
            msg.contains("communicationStepSize") && msg.contains("internal steps"),
            "{msg}"
        );
        assert_eq!(h.get_integer("solver.steps"), Some(0));
    }
}

/// A start time far out (1e15 s, where a 10 ms step is below the f64 resolution 0.125 s of
/// the time) makes no progress: fmi2Discard with the reason, promptly. At 1e9 s (resolution
/// 1.2e-7 s) the step runs as at 0: two internal steps.
#[test]
fn a_start_time_far_out_discards_a_step_that_cannot_move_the_time() {
    let h = started(1e15);
    let (s, wall) = timed(|| h.do_step(1e15, 0.01));
    assert_eq!(s, Status::Discard);
    assert!(wall < Duration::from_secs(1), "{wall:?}");
    assert!(h
        .messages(Status::Discard)
        .contains("does not move the time"));
    let h = started(1e9);
    assert_eq!(
        h.do_step(1e9, 0.01),
        Status::Ok,
        "{}",
        h.messages(Status::Discard)
    );
    assert_eq!(h.get_integer("solver.steps"), Some(2));
}
