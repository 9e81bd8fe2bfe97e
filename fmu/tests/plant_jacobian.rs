//! The plant's Newton matrix against central finite differences of its residual, mid-contact
//! on the coarse pocket with the rods closing and the net partly slack (the regime in which an
//! inexact Jacobian made Newton converge only linearly: 40 iterations and step halvings per
//! step in the escape scenario, before the damping term's position derivative was added).

use netpocket::capture::params::{NetParams, PlantParams, TargetParams};
use netpocket::plant::Plant;

/// The coarse pocket with a spinning target thrown into its +x panel, stepped to 0.3 s (in
/// contact); `friction` is the Coulomb coefficient.
fn plant_mid_contact(friction: f64) -> Plant {
    let plant = plant_thrown(friction, 0.2, 0.3);
    assert!(plant.outputs().contact.points > 0, "not in contact");
    plant
}

fn plant_thrown(friction: f64, speed: f64, t: f64) -> Plant {
    let mut net = NetParams::with_element_size(2.0);
    net.buckling_load = 5.0;
    net.shear_fraction = 1e-3;
    let mut base = PlantParams {
        net,
        ..PlantParams::default()
    };
    base.contact.friction = friction;
    let radius = base.target.shape.bounding_radius();
    let face = base.rods.inradius();
    let mut plant = Plant::new(PlantParams {
        // Thrown into the +x panel from 2 cm clear, spinning.
        target: TargetParams {
            r0: [face - radius - 0.02, -7.0, 0.0],
            v0: [speed, 0.0, 0.0],
            w0: [0.0, 0.05, 0.02],
            ..base.target.clone()
        },
        ..base
    })
    .unwrap();
    plant.step_to(t).unwrap();
    plant
}

/// The target's largest entry in the net's columns of the next step's Newton matrix (its
/// linear rows: the contact force's coupling), 0 when the net and the target are apart.
fn contact_coupling(plant: &Plant) -> f64 {
    let (n, triplets) = plant.newton_matrix();
    triplets
        .iter()
        .filter(|&&(i, j, _)| (n - 6..n - 3).contains(&i) && j < n - 12)
        .fold(0.0f64, |m, t| m.max(t.2.abs()))
}

/// A target thrown at 0.5 m/s into the panel, stepped on by 10 ms from 0.2 s until the next
/// step starts in contact (the light panel chatters on the heavy target: contact comes and goes).
fn plant_at_contact(friction: f64) -> Plant {
    let mut plant = plant_thrown(friction, 0.5, 0.2);
    for k in 1..=40 {
        if contact_coupling(&plant) > 0.0 {
            return plant;
        }
        plant.step_to(0.2 + 0.01 * k as f64).unwrap();
    }
    panic!("no contact at the start of a step within 0.2-0.6 s");
}

/// Dense row-major matrix of `n x n` from triplets (summed).
fn dense(n: usize, triplets: Vec<(usize, usize, f64)>) -> Vec<f64> {
    let mut a = vec![0.0; n * n];
    for (i, j, v) in triplets {
        a[i * n + j] += v;
    }
    a
}

#[test]
fn newton_matrix_matches_finite_differences_mid_contact() {
    let plant = plant_mid_contact(PlantParams::default().contact.friction);
    let (n, triplets) = plant.newton_matrix();
    let a = dense(n, triplets);
    let u0 = plant.newton_start();
    // The 12 rigid-body columns and every 7th net column.
    let mut cols: Vec<usize> = (n - 12..n).collect();
    cols.extend((0..n - 12).step_by(7));
    let mut worst: f64 = 0.0;
    for &j in &cols {
        let du = 1e-6 * (1.0 + u0[j].abs());
        let (mut up, mut um) = (u0.clone(), u0.clone());
        up[j] += du;
        um[j] -= du;
        let (rp, rm) = (plant.newton_residual(&up), plant.newton_residual(&um));
        let mut col_max: f64 = 0.0;
        let mut col_err: f64 = 0.0;
        for i in 0..n {
            let fd = (rp[i] - rm[i]) / (2.0 * du);
            col_max = col_max.max(fd.abs());
            col_err = col_err.max((fd - a[i * n + j]).abs());
        }
        worst = worst.max(col_err / col_max);
    }
    println!("worst column error relative to its largest entry: {worst:.3e}");
    assert!(
        worst < 1e-2,
        "Jacobian off by {worst:.3e} of a column's scale"
    );
}

/// A frictionless sphere feels no contact torque about its centre whatever the net does, so the
/// target's angular rows of the Newton matrix carry nothing in the net's columns: the lever arm's
/// turn must cancel the force's (it did not before the lever-arm term; entries of 1e-4 of the
/// net-target coupling then).
#[test]
fn frictionless_sphere_rows_have_no_contact_torque_coupling() {
    let plant = plant_at_contact(0.0);
    let (n, triplets) = plant.newton_matrix();
    let a = dense(n, triplets);
    // Scale: the target's linear rows in the net's columns (the contact force coupling).
    let nets = 0..n - 12;
    let force_scale = (n - 6..n - 3)
        .flat_map(|i| nets.clone().map(move |j| (i, j)))
        .fold(0.0f64, |m, (i, j)| m.max(a[i * n + j].abs()));
    let torque = (n - 3..n)
        .flat_map(|i| nets.clone().map(move |j| (i, j)))
        .fold(0.0f64, |m, (i, j)| m.max(a[i * n + j].abs()));
    println!("force coupling {force_scale:.3e}, torque coupling {torque:.3e}");
    assert!(force_scale > 0.0, "no contact coupling to check");
    assert!(
        torque <= 1e-9 * force_scale,
        "torque rows couple to the net by {torque:.3e} against {force_scale:.3e}"
    );
}

/// The contact's share of the target's linear columns (the net rows and the target's own, the
/// mass taken off the diagonal) against central differences of the residual with the step's
/// contact approach speeds frozen, as inside the plant's Newton iteration. Entry errors are
/// measured against the contact share, not the 400 kg mass that would hide them.
#[test]
fn contact_columns_match_finite_differences_with_frozen_approach_speeds() {
    let plant = plant_at_contact(PlantParams::default().contact.friction);
    let u0 = plant.newton_start();
    let mut memory = plant.contact_memory();
    let (n, triplets) = plant.newton_matrix_with_memory(&u0, &mut memory);
    let a = dense(n, triplets);
    let mass = plant.params.target.mass;
    let mut worst: f64 = 0.0;
    for j in n - 6..n - 3 {
        let du = 1e-6 * (1.0 + u0[j].abs());
        let (mut up, mut um) = (u0.clone(), u0.clone());
        up[j] += du;
        um[j] -= du;
        let rp = plant.newton_residual_with_memory(&up, &mut memory.clone());
        let rm = plant.newton_residual_with_memory(&um, &mut memory.clone());
        let contact = |i: usize, v: f64| if i == j { v - mass } else { v };
        let (mut scale, mut err): (f64, f64) = (0.0, 0.0);
        for i in (0..n - 12).chain(n - 6..n - 3) {
            let fd = contact(i, (rp[i] - rm[i]) / (2.0 * du));
            scale = scale.max(fd.abs());
            err = err.max((fd - contact(i, a[i * n + j])).abs());
        }
        assert!(scale > 0.0, "column {j}: no contact share");
        worst = worst.max(err / scale);
    }
    println!("worst contact-share error: {worst:.3e}");
    assert!(worst < 1e-5, "contact columns off by {worst:.3e}");
}
