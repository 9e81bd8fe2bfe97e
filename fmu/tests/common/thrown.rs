//! A target thrown into the coarse (2 m) pocket's +x panel at 0.5 m/s from 2 cm off it: contact
//! within a few steps, cheap enough for tests that compare whole runs (included by `#[path]`).

use netpocket::capture::params::{NetParams, PlantParams, TargetParams};
use netpocket::plant::Plant;

/// The thrown-target parameters, with `solver` changed by `tune`.
pub fn thrown_params(tune: impl FnOnce(&mut PlantParams)) -> PlantParams {
    let mut p = PlantParams {
        net: NetParams::with_element_size(2.0),
        ..PlantParams::default()
    };
    tune(&mut p);
    let radius = p.target.shape.bounding_radius();
    p.target = TargetParams {
        r0: [p.rods.inradius() - radius - 0.02, -7.0, 0.0],
        v0: [0.5, 0.0, 0.0],
        ..p.target.clone()
    };
    p
}

/// The plant after 0.3 s (30 communication steps of 0.01 s) and the number of those steps that
/// ended in contact.
pub fn run_thrown(params: PlantParams) -> (Plant, usize) {
    let mut plant = Plant::new(params).unwrap();
    let mut contact_steps = 0;
    for k in 1..=30 {
        plant.step_to(0.01 * k as f64).unwrap();
        contact_steps += usize::from(plant.outputs().contact.points > 0);
    }
    (plant, contact_steps)
}
