//! Cost of contact detection and forces per evaluation: the paper's target (a sphere of radius
//! 2.13 m) against the default pocket mesh (1 m elements, 4 × 4 points per element), both
//! separated (broad phase only) and pressed 20 mm into a panel (points, forces, exact Jacobian
//! scattered into the Newton matrix).

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use netpocket::ancf::assembly::{MatrixValues, PatternBuilder};
use netpocket::ancf::mesh::{Mesh, PocketGeometry};
use netpocket::ancf::system::IterationCoefficients;
use netpocket::contact::coupling::{ContactParameters, NetTargetContact};
use netpocket::contact::shape::TargetShape;
use netpocket::rigid_body::RigidBodyState;
use std::hint::black_box;

fn bench_contact(c: &mut Criterion) {
    let mesh = Mesh::pocket(&PocketGeometry::default()).unwrap();
    let n = mesh.dof_count();
    let radius = 2.13;
    let shape = TargetShape::sphere(radius).unwrap();
    let mut contact =
        NetTargetContact::new(&mesh, shape, ContactParameters::default(), 0, n).unwrap();
    let mut pb = PatternBuilder::new(n + 6);
    contact.add_pattern(&mesh, &mut pb).unwrap();
    let pattern = pb.build();
    contact.bind_pattern(&mesh, &pattern).unwrap();
    let q = mesh.reference_vector();
    let v = vec![0.0; n];
    // A panel: the middle of element 40's centre, radially outwards from the pocket axis (-y).
    let e = mesh.element_coords(&q, 40);
    let centre =
        (Vector3::from(e[0]) + Vector3::from(e[3]) + Vector3::from(e[6]) + Vector3::from(e[9]))
            * 0.25;
    let radial = Vector3::new(centre.x, 0.0, centre.z).normalize();
    let touching = centre - radial * (radius - 0.02);
    let on_axis = Vector3::new(0.0, centre.y, 0.0);
    let coef = IterationCoefficients {
        mass: 1e6,
        damping: 1e3,
        stiffness: 1.0,
    };
    let mut residual = vec![0.0; n + 6];
    let mut values = vec![0.0; pattern.nnz()];
    let mut group = c.benchmark_group(format!(
        "contact ({} elements, sphere r = 2.13 m)",
        mesh.elements.len()
    ));
    for (name, position) in [
        ("separated", on_axis),
        ("pressed 20 mm into a panel", touching),
    ] {
        let target = RigidBodyState::at_rest(position);
        contact
            .evaluate(
                &mesh,
                &q,
                &v,
                &target,
                &Vector3::zeros(),
                &mut residual,
                None,
            )
            .unwrap();
        eprintln!("{name}: {} active points", contact.report().active_points);
        group.bench_function(format!("{name}: residual"), |b| {
            b.iter(|| {
                contact
                    .evaluate(
                        &mesh,
                        black_box(&q),
                        &v,
                        &target,
                        &Vector3::zeros(),
                        &mut residual,
                        None,
                    )
                    .unwrap()
            })
        });
        group.bench_function(format!("{name}: residual + matrix"), |b| {
            b.iter(|| {
                let mut m = MatrixValues::new(&pattern, &mut values);
                contact
                    .evaluate(
                        &mesh,
                        black_box(&q),
                        &v,
                        &target,
                        &Vector3::zeros(),
                        &mut residual,
                        Some((&mut m, coef)),
                    )
                    .unwrap()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_contact);
criterion_main!(benches);
