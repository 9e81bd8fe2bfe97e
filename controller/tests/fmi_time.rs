//! The controller's time through the C ABI: its schedules count from `fmi2SetupExperiment`'s
//! start time, and every step request returns promptly.

use std::time::{Duration, Instant};

use attitude_controller::fmi_binding::AttitudeController;
use netpocket_fmi::conformance::Harness;
use netpocket_fmi::Status;

fn started(t0: f64) -> Harness<AttitudeController> {
    let h = Harness::<AttitudeController>::new(t0).expect("instantiates");
    assert_eq!(h.initialise(), Status::Ok, "{}", h.messages(Status::Error));
    h
}

/// The tow starts `tow.t_start` (10 s) after the start time: at rest on the tow origin the
/// position loop commands no force before it and a force along the tow direction (+y) after,
/// for a run started at 8.9 s as for one started at 0.
#[test]
fn the_tow_starts_tow_t_start_after_the_start_time() {
    for t0 in [0.0, 8.9] {
        let h = started(t0);
        let dt = 0.01;
        let mut force_y = Vec::new();
        for k in 0..1100 {
            let t = t0 + k as f64 * dt;
            assert_eq!(h.do_step(t, dt), Status::Ok);
            force_y.push((t + dt - t0, h.get_real("force[2]").unwrap()));
        }
        let before = force_y.iter().filter(|(s, _)| *s < 9.99);
        assert!(
            before.clone().all(|(_, f)| *f == 0.0),
            "t0 = {t0}: force before the tow"
        );
        let after = force_y.iter().find(|(s, _)| *s > 10.5).unwrap();
        assert!(
            after.1 > 0.0,
            "t0 = {t0}: no tow force 10.5 s after the start: {after:?}"
        );
    }
}

/// A communication step of more observer steps than one call takes (1e30 s, and 1e5 s: 1e8
/// RK4 steps at the default eso_step) is fmi2Discard at once, naming the condition and the
/// value.
#[test]
fn a_huge_step_is_discarded_promptly_with_its_reason() {
    for big in [1e30, 1e5] {
        let h = started(0.0);
        let clock = Instant::now();
        assert_eq!(h.do_step(0.0, big), Status::Discard);
        let wall = clock.elapsed();
        println!("doStep(0, {big:e}): discarded in {wall:?}");
        assert!(wall < Duration::from_secs(1), "{wall:?}");
        let msg = h.messages(Status::Discard);
        assert!(
            msg.contains("communicationStepSize") && msg.contains("observer steps"),
            "{msg}"
        );
    }
}
