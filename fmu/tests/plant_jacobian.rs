//! The plant's Newton matrix against central finite differences of its residual, mid-contact
//! on the coarse pocket with the rods closing and the net partly slack (the regime in which an
//! inexact Jacobian made Newton converge only linearly: 40 iterations and step halvings per
//! step in the escape scenario, before the damping term's position derivative was added).

use netpocket::capture::params::{NetParams, PlantParams, TargetParams};
use netpocket::plant::Plant;

#[test]
fn newton_matrix_matches_finite_differences_mid_contact() {
    let mut net = NetParams::with_element_size(2.0);
    net.buckling_load = 5.0;
    net.shear_fraction = 1e-3;
    let base = PlantParams {
        net,
        ..PlantParams::default()
    };
    let radius = base.target.shape.bounding_radius();
    let face = base.rods.inradius();
    let mut plant = Plant::new(PlantParams {
        // Thrown into the +x panel from 2 cm clear, spinning.
        target: TargetParams {
            r0: [face - radius - 0.02, -7.0, 0.0],
            v0: [0.2, 0.0, 0.0],
            w0: [0.0, 0.05, 0.02],
            ..base.target.clone()
        },
        ..base
    })
    .unwrap();
    plant.step_to(0.3).unwrap();
    assert!(plant.outputs().contact.points > 0, "not in contact");

    let (n, triplets) = plant.newton_matrix();
    let mut a = vec![0.0; n * n];
    for (i, j, v) in triplets {
        a[i * n + j] += v;
    }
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
