//! Newton's stopping rules (`Plant::step_to`, solver.newton_tol and solver.newton_dx_tol): what
//! they accept is within the tolerances, and what is left after the residual test is met, or
//! the roundoff of a communication interval's last step, costs no new matrix.

use netpocket::capture::params::{NetParams, PlantParams};
use netpocket::plant::{Plant, SLOPE_REACH};

/// The plant on `size` (m) elements after `t` s of the escape scenario's start (the net's free
/// flight, no contact), with `adjust` applied to the parameters.
fn free_flight(size: f64, t: f64, adjust: impl Fn(&mut PlantParams)) -> Plant {
    let mut p = PlantParams {
        net: NetParams::with_element_size(size),
        ..PlantParams::default()
    };
    p.solver.threads = 1;
    adjust(&mut p);
    let mut plant = Plant::new(p).unwrap();
    let mut k = 0;
    while plant.time() < t - 1e-12 {
        k += 1;
        plant.step_to(0.01 * k as f64).unwrap();
    }
    plant
}

fn max_difference(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()))
}

/// The largest displacement of a point of the net between two configurations `a` and `b` (9
/// coordinates per node) whose elements' sides are at most `side` (m), as the increment test
/// weighs it: a position difference as is, a slope difference times its reach `4 side / 27`.
fn point_difference(a: &[f64], b: &[f64], side: f64) -> f64 {
    a.iter().zip(b).enumerate().fold(0.0f64, |m, (i, (p, q))| {
        let w = if i % 9 < 3 { 1.0 } else { SLOPE_REACH * side };
        m.max(w * (p - q).abs())
    })
}

#[test]
fn an_accepted_step_is_within_the_increment_tolerance() {
    let t = 0.1;
    let run = free_flight(1.0, t, |_| {});
    let exact = free_flight(1.0, t, |p| {
        p.solver.newton_tol = 1e-13;
        p.solver.newton_dx_tol = 1e-14;
    });
    assert_eq!((run.stats().steps, exact.stats().steps), (20, 20));
    // The 1 m mesh's elements: 12 m / 12 along, 5.78 m / 6 around.
    let side = 1.0;
    let dx = point_difference(&run.state().x, &exact.state().x, side);
    let dv = max_difference(&run.state().v, &exact.state().v);
    eprintln!(
        "{} and {} iterations: points apart by {dx:e} m, coordinates by {:e}, rates by {dv:e}",
        run.stats().newton_iterations,
        exact.stats().newton_iterations,
        max_difference(&run.state().x, &exact.state().x),
    );
    // An accepted step's last correction moved no point of the net by more than dx_tol
    // (1e-10 m), and the corrections contract fast (by 0.1-0.5 each), so what is left of each
    // step's error is well under it: over the 20 steps the points end 3.0e-12 m apart (measured).
    // With dx_tol 100 times looser the same run ends 3.2e-10 m apart, and this test fails.
    let dx_tol = PlantParams::default().solver.newton_dx_tol;
    assert!(dx <= dx_tol, "points apart by {dx:e} m");
}

#[test]
fn the_increment_test_alone_draws_no_new_matrix() {
    // On the 0.5 m mesh (19,860 unknowns) the residual reaches its roundoff floor (1e-10 N s)
    // a few iterations into each step of the free flight, while the slopes' last corrections
    // still exceed newton_dx_tol. Two rules keep those steps on one matrix, measured on these
    // 0.1 s in 10 ms communication steps (factorisations of 0.2-0.3 s each):
    // - with the residual test met, its noise-level rises neither backtrack nor refactorise
    //   (without this rule: 17 factorisations);
    // - a step whose length differs from the matrix's by roundoff, the remainder that ends
    //   each communication interval and the step after it, reuses the matrix (without: 18).
    // With both: 1.
    let plant = free_flight(0.5, 0.1, |_| {});
    let s = plant.stats();
    eprintln!(
        "{} steps, {} iterations, {} factorisations",
        s.steps, s.newton_iterations, s.factorisations
    );
    assert_eq!(s.steps, 20);
    assert!(s.factorisations <= 3, "{} factorisations", s.factorisations);
}
