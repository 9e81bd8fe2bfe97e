//! Anderson mixing of the modified-Newton iterates (`solver.anderson_depth`) changes how a step
//! is solved, not what it converges to: with and without it the plant reaches the same state to
//! the Newton tolerance, through contact, in fewer iterations with it.

use netpocket::capture::params::{PlantParams, MAX_ANDERSON_DEPTH};
use netpocket::plant::Plant;

#[path = "common/thrown.rs"]
mod thrown;
use thrown::{run_thrown, thrown_params};

/// The plant after 0.3 s of the thrown target.
fn thrown(depth: usize) -> Plant {
    let (plant, contact_steps) = run_thrown(thrown_params(|p| p.solver.anderson_depth = depth));
    // The contact chatters, in and out between the 10 ms samples: 5 of the 30 samples catch it
    // with depth 0 (measured 2026-12-17, 1b52403) for the same slowing of the
    // target (about 0.9 mm/s, asserted below), so the count only guards against no contact.
    assert!(contact_steps >= 4, "only {contact_steps} steps in contact");
    plant
}

#[test]
fn mixing_reaches_the_plain_solution_in_fewer_iterations() {
    let plain = thrown(0);
    let mixed = thrown(6);
    let (a, b) = (plain.state(), mixed.state());
    // The net slows the 400 kg target by about 1 mm/s over the run; both runs solve every step
    // to newton_tol (1e-8) of the impulse scale, or to the residual's roundoff floor where that
    // is larger, and the chattering contact amplifies what is left. Measured 2026-12-18 at
    // 2ee58d8: the runs part by 4.0e-10 m/s and 1.2e-8 m, in 654 iterations without the mixing
    // and 444 with it. Tightening newton_tol to 1e-10 or 1e-12 leaves the gap where it is
    // (measured at 1b52403): the floor, not the tolerance. The trajectory is that sensitive:
    // perturbing net.slack_band by 1e-9 of itself moves the end state by 7.8e-11 m/s and
    // 2.4e-9 m (1b52403). A solver that converged to a different solution would miss by the
    // change itself.
    let dv = (a.target.v - b.target.v).norm();
    let change = (a.target.v - nalgebra::Vector3::new(0.5, 0.0, 0.0)).norm();
    let dx =
        a.x.iter()
            .zip(&b.x)
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
    eprintln!(
        "target dv {change:e} m/s, runs differ by {dv:e} m/s and net coordinates by {dx:e} m; \
         iterations {} and {}",
        plain.stats().newton_iterations,
        mixed.stats().newton_iterations
    );
    assert!(
        change > 1e-4,
        "the contact did not slow the target ({change} m/s)"
    );
    assert!(dv <= 5e-6 * change, "target velocity differs by {dv:e} m/s");
    assert!(dx < 1e-7, "net coordinates differ by {dx:e}");
    let (ip, im) = (
        plain.stats().newton_iterations,
        mixed.stats().newton_iterations,
    );
    assert!(im < ip, "mixed {im} iterations, plain {ip}");
}

#[test]
fn too_deep_a_history_is_refused_by_name() {
    let mut p = PlantParams::default();
    p.solver.anderson_depth = MAX_ANDERSON_DEPTH + 1;
    let err = Plant::new(p).unwrap_err().to_string();
    assert!(err.contains("solver.anderson_depth"), "{err}");
}
