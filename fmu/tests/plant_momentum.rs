//! Momentum balance of the coupled plant: the change of total linear momentum (spacecraft, net,
//! target) equals the integral of the input force, with the rods closing (their drive is
//! internal) and with net-target contact.

use nalgebra::Vector3;
use netpocket::capture::params::{NetParams, PlantParams};
use netpocket::plant::Plant;

fn coarse() -> PlantParams {
    PlantParams {
        net: NetParams::with_element_size(2.0),
        ..PlantParams::default()
    }
}

#[test]
fn linear_momentum_changes_by_the_input_impulse_without_contact() {
    let mut plant = Plant::new(coarse()).unwrap();
    let p0 = plant.linear_momentum();
    let f = Vector3::new(10.0, 50.0, -20.0);
    plant.set_inputs(f, Vector3::new(5.0, -3.0, 2.0)).unwrap();
    plant.step_to(0.5).unwrap();
    // A changed input force over the second interval.
    let f2 = Vector3::new(-30.0, 5.0, 12.0);
    plant.set_inputs(f2, Vector3::zeros()).unwrap();
    plant.step_to(1.0).unwrap();
    let dp = plant.linear_momentum() - p0;
    let impulse = 0.5 * f + 0.5 * f2;
    let err = (dp - impulse).norm() / impulse.norm();
    println!(
        "dp {dp:?} impulse {impulse:?} rel err {err:.3e} stats {:?}",
        plant.stats()
    );
    assert!(err < 1e-6, "relative momentum error {err:.3e}");
    assert_eq!(plant.outputs().contact.points, 0);
    // The closing rods pull on the spacecraft: the net's force on it is not zero.
    assert!(plant.outputs().net_force_on_sc.norm() > 0.0);
}
