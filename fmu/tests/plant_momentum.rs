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

/// The target thrown at 0.2 m/s into the open pocket's +x panel (its face at the ring's inradius
/// 6.98 m; the sphere starts 2 cm clear), with a constant input force on the spacecraft: the
/// net-target contact forces are internal, so the total linear momentum still changes by exactly
/// the input impulse.
#[test]
fn linear_momentum_changes_by_the_input_impulse_through_contact() {
    let base = coarse();
    let radius = base.target.shape.bounding_radius();
    let face = base.rods.inradius();
    let mut plant = Plant::new(PlantParams {
        target: netpocket::capture::params::TargetParams {
            r0: [face - radius - 0.02, -7.0, 0.0],
            v0: [0.2, 0.0, 0.0],
            ..base.target.clone()
        },
        ..base
    })
    .unwrap();
    let p0 = plant.linear_momentum();
    let f = Vector3::new(20.0, -40.0, 15.0);
    plant.set_inputs(f, Vector3::zeros()).unwrap();
    let (mut max_points, mut max_force) = (0, 0.0f64);
    let mut t = 0.0;
    while t < 0.6 - 1e-9 {
        t += 0.05;
        plant.step_to(t).unwrap();
        let c = &plant.outputs().contact;
        max_points = max_points.max(c.points);
        max_force = max_force.max(c.force.norm());
    }
    let dp = plant.linear_momentum() - p0;
    let impulse = 0.6 * f;
    let err = (dp - impulse).norm() / impulse.norm();
    println!(
        "contact: up to {max_points} points, {max_force:.1} N; target v {:?}; dp {dp:?} impulse {impulse:?} rel err {err:.3e} stats {:?}",
        plant.state().target.v.as_slice(),
        plant.stats()
    );
    assert!(max_points > 0, "the target never touched the net");
    // The slack panel gives way, but it pushes back: the target has slowed (by 0.95 mm/s in
    // 0.6 s with the default shear 1e-3 and buckling load 5 N/m; 1e-4 is 1e5 x the roundoff).
    assert!(
        plant.state().target.v.x < 0.2 - 1e-4,
        "target not slowed: {:?}",
        plant.state().target.v
    );
    assert!(err < 1e-6, "relative momentum error {err:.3e}");
}

/// The target sent back through the pocket at 0.3 m/s onto the spacecraft's front face (the
/// root plane): it rebounds with the contact law's restitution (relative normal speed), and the
/// total linear momentum is unchanged by the face contact (no input force).
#[test]
fn target_rebounds_off_the_spacecraft_face_and_momentum_is_kept() {
    let base = coarse();
    let radius = base.target.shape.bounding_radius();
    let y_face = -base.rods.y_root;
    let v_in = 0.3;
    let mut plant = Plant::new(PlantParams {
        target: netpocket::capture::params::TargetParams {
            r0: [0.0, y_face - radius - 0.01, 0.0],
            v0: [0.0, v_in, 0.0],
            ..base.target.clone()
        },
        ..base
    })
    .unwrap();
    let p0 = plant.linear_momentum();
    let mut max_face: f64 = 0.0;
    let mut t = 0.0;
    while t < 0.5 - 1e-9 {
        t += 0.01;
        plant.step_to(t).unwrap();
        max_face = max_face.max(plant.outputs().face_force);
    }
    let s = plant.state();
    let e = plant.params.contact.restitution;
    let rel_before = v_in;
    // Flores damping (the default) rebounds at 0.94 e for e = 0.5 (docs/validation.md).
    let rel_after = s.target.v.y - s.sc.v.y;
    let dp = (plant.linear_momentum() - p0).norm() / (plant.params.target.mass * v_in);
    println!(
        "face: peak {max_face:.1} N, relative speed after {rel_after:.4} m/s (e = {e}), dp {dp:.2e}"
    );
    assert!(max_face > 0.0, "the target never touched the face");
    assert!(
        (rel_after / rel_before + e).abs() < 0.1 * e,
        "rebound {rel_after} m/s for e = {e}"
    );
    assert!(dp < 1e-6, "momentum changed by {dp:.2e} of the target's");
}
