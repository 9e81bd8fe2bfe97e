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
    assert!(contact_steps > 5, "only {contact_steps} steps in contact");
    plant
}

#[test]
fn mixing_reaches_the_plain_solution_in_fewer_iterations() {
    let plain = thrown(0);
    let mixed = thrown(6);
    let (a, b) = (plain.state(), mixed.state());
    // The net slows the 400 kg target by about 1 mm/s over the run; both runs solve every step
    // to newton_tol (1e-8) of the impulse scale, so they agree to far better than 1e-6 of that
    // (measured: 2e-10 m/s, net coordinates 5e-10 m; 421 iterations against 762).
    let dv = (a.target.v - b.target.v).norm();
    let change = (a.target.v - nalgebra::Vector3::new(0.5, 0.0, 0.0)).norm();
    eprintln!("target dv {change:e} m/s, runs differ by {dv:e} m/s");
    assert!(
        change > 1e-4,
        "the contact did not slow the target ({change} m/s)"
    );
    assert!(dv <= 1e-6 * change, "target velocity differs by {dv:e} m/s");
    let dx =
        a.x.iter()
            .zip(&b.x)
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
    eprintln!(
        "net coordinates differ by {dx:e}; iterations {} and {}",
        plain.stats().newton_iterations,
        mixed.stats().newton_iterations
    );
    assert!(dx < 1e-8, "net coordinates differ by {dx:e}");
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
