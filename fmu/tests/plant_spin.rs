//! The spin scenario's friction (docs/design/system.md §8: target w0 = (0, 2, 0) deg/s): the spinning sphere,
//! thrown into the open pocket's +x panel, loses spin to the net's friction only. A sphere's
//! normal contact forces pass through its centre, so with friction off its spin must stay
//! exactly what it was; with the default mu = 0.25 it must decay.

use netpocket::capture::params::{NetParams, PlantParams, TargetParams};
use netpocket::plant::Plant;

/// Runs 0.5 s of the spinning target pressed into the panel; returns (spin at the end (rad/s),
/// largest contact point count).
fn spin_after_contact(friction: f64) -> (f64, usize) {
    let base = PlantParams {
        net: NetParams::with_element_size(2.0),
        ..PlantParams::default()
    };
    let radius = base.target.shape.bounding_radius();
    let face = base.rods.inradius();
    let mut params = PlantParams {
        target: TargetParams {
            r0: [face - radius - 0.02, -7.0, 0.0],
            v0: [0.2, 0.0, 0.0],
            w0: [0.0, 2f64.to_radians(), 0.0],
            ..base.target.clone()
        },
        ..base
    };
    params.contact.friction = friction;
    let mut plant = Plant::new(params).unwrap();
    let mut points = 0;
    let mut t = 0.0;
    while t < 0.5 - 1e-9 {
        t += 0.05;
        plant.step_to(t).unwrap();
        points = points.max(plant.outputs().contact.points);
    }
    (plant.state().target.w.y, points)
}

#[test]
fn spin_decays_through_friction_and_only_through_friction() {
    let w0 = 2f64.to_radians();
    let (w_free, pts_free) = spin_after_contact(0.0);
    let (w_fric, pts_fric) = spin_after_contact(0.25);
    println!(
        "spin after 0.5 s: frictionless {w_free:.9} rad/s ({pts_free} points), mu 0.25 {w_fric:.9} rad/s ({pts_fric} points), start {w0:.9}"
    );
    assert!(pts_free > 0 && pts_fric > 0, "no contact");
    // Frictionless: normal forces through the centre, no moment (Newton tolerance only).
    assert!(
        (w_free - w0).abs() < 1e-9 * w0.max(1.0),
        "frictionless spin changed by {:.3e} rad/s",
        w_free - w0
    );
    // With friction the spin decays (and does not reverse).
    assert!(
        w_fric < w0 * (1.0 - 1e-3) && w_fric > 0.0,
        "spin {w_fric} from {w0}"
    );
}
