//! Net model bench (a bench binary printing figures): element force and tangent cost, one
//! assembly, one factorisation and one solve on the pocket meshes (2 m, 1 m, 0.5 m elements), and
//! the DOF count of each. Run: `cargo bench -p netpocket --bench net`.

use netpocket::ancf::assembly::{MatrixValues, PatternBuilder, SparseFactor};
use netpocket::ancf::element::{
    internal_force_with, BendingTangent, ElementCoords, ElementReference, TangentRequest,
};
use netpocket::ancf::material::NetPlate;
use netpocket::ancf::mesh::{Mesh, PocketGeometry};
use netpocket::ancf::net::NetSystem;
use netpocket::ancf::shape::ElementTable;
use netpocket::ancf::system::{Evaluation, ImplicitSystem, IterationCoefficients};
use std::hint::black_box;
use std::sync::Arc;
use std::time::Instant;

fn time<F: FnMut()>(min_runs: usize, mut f: F) -> f64 {
    f();
    let t0 = Instant::now();
    let mut n = 0;
    while n < min_runs || t0.elapsed().as_secs_f64() < 0.3 {
        f();
        n += 1;
    }
    t0.elapsed().as_secs_f64() / n as f64
}

/// Mean time (s) of one element call: the force of the net element `e` (with the rates `e_dot`
/// and damping `beta` when given) and, if asked, the tangent with that bending part.
fn element_time(
    table: &ElementTable,
    reference: &ElementReference,
    material: &NetPlate,
    e: &ElementCoords,
    e_dot: Option<&ElementCoords>,
    beta: f64,
    tangent: Option<(TangentRequest, BendingTangent)>,
) -> f64 {
    let mut f = [0.0; 36];
    let mut k = Box::new([[0.0; 36]; 36]);
    let bending = tangent.map_or(BendingTangent::Exact, |(_, b)| b);
    time(if tangent.is_some() { 200 } else { 1000 }, || {
        f = [0.0; 36];
        black_box(internal_force_with(
            table,
            reference,
            material,
            black_box(e),
            e_dot,
            beta,
            &mut f,
            tangent.map(|(req, _)| (&mut *k, req)),
            bending,
        ));
    })
}

fn main() {
    let net_m = NetPlate::kevlar_default();
    // element cost
    let mesh = Mesh::pocket(&PocketGeometry::default()).unwrap();
    let q = mesh.reference_vector();
    let mut qp = q.clone();
    for (i, v) in qp.iter_mut().enumerate() {
        *v += 1e-3 * ((i as f64) * 0.37).sin();
    }
    let e = mesh.element_coords(&qp, 7);
    let t = &mesh.tables[0];
    let r = &mesh.element_references[7];
    let req = TangentRequest {
        stiffness: 1.0,
        damping: 0.0,
    };
    let call = |e_dot, beta, tangent| element_time(t, r, &net_m, &e, e_dot, beta, tangent);
    let tf = call(None, 0.0, None);
    let tk = call(None, 0.0, Some((req, BendingTangent::Exact)));
    let tg = call(None, 0.0, Some((req, BendingTangent::GaussNewton)));
    // What the plant's Newton loop calls: the Kelvin-Voigt damped force (beta = 1e-3 s, some
    // nodal rates), alone and with the Newton matrix's tangent (bending dropped).
    let mut ed = e;
    for (k, slot) in ed.iter_mut().enumerate() {
        for (c, v) in slot.iter_mut().enumerate() {
            *v = 1e-2 * ((3 * k + c) as f64 * 0.71).cos();
        }
    }
    let damped_req = TangentRequest {
        stiffness: 1.0,
        damping: 0.5,
    };
    let tfd = call(Some(&ed), 1e-3, None);
    let tkd = call(Some(&ed), 1e-3, Some((damped_req, BendingTangent::Dropped)));
    println!(
        "element internal force: {:.2} us; force + exact tangent: {:.2} us; force + Gauss-Newton bending tangent: {:.2} us",
        tf * 1e6,
        tk * 1e6,
        tg * 1e6
    );
    println!(
        "damped (the plant's calls): force {:.2} us; force + tangent without bending: {:.2} us",
        tfd * 1e6,
        tkd * 1e6
    );

    for size in [2.0, 1.0, 0.5] {
        let mesh = Mesh::pocket(&PocketGeometry::with_element_size(size)).unwrap();
        let n_el = mesh.elements.len();
        for threads in [1, 2] {
            let mut net = NetSystem::new(mesh.clone(), Arc::new(net_m.clone()));
            net.set_threads(threads);
            let mut q = net.q().to_vec();
            for (i, v) in q.iter_mut().enumerate() {
                *v += 1e-3 * ((i as f64) * 0.37).sin();
            }
            net.set_configuration(&q).unwrap();
            let n = net.dof_count();
            let mut b = PatternBuilder::new(n);
            net.add_pattern(&mut b).unwrap();
            let pattern = b.build();
            net.bind_pattern(&pattern).unwrap();
            let nnz = pattern.nnz();
            let mut factor = SparseFactor::new(pattern);
            let zero = vec![0.0; n];
            let mut res = vec![0.0; n];
            let coef = IterationCoefficients {
                mass: 4.0 / (2e-3f64).powi(2),
                damping: 1e3,
                stiffness: 1.0,
            };
            let tres = time(3, || {
                res.iter_mut().for_each(|x| *x = 0.0);
                let mut ev = Evaluation {
                    time: 0.0,
                    load_factor: 1.0,
                    velocity: &zero,
                    acceleration: &zero,
                    residual: &mut res,
                    matrix: None,
                };
                net.evaluate(&mut ev).unwrap();
            });
            let tasm = time(3, || {
                res.iter_mut().for_each(|x| *x = 0.0);
                factor.clear();
                let (p, v) = factor.parts_mut();
                let mut ev = Evaluation {
                    time: 0.0,
                    load_factor: 1.0,
                    velocity: &zero,
                    acceleration: &zero,
                    residual: &mut res,
                    matrix: Some((MatrixValues::new(p, v), coef)),
                };
                net.evaluate(&mut ev).unwrap();
            });
            if threads == 1 {
                let t0 = Instant::now();
                factor.factorize(true).unwrap();
                let tsym = t0.elapsed().as_secs_f64();
                let tfac = time(3, || {
                    factor.factorize(true).unwrap();
                });
                let mut x = res.clone();
                let tsol = time(10, || {
                    x.copy_from_slice(&res);
                    factor.solve_in_place(&mut x).unwrap();
                });
                println!(
                    "pocket {size} m: {n} DOF, {n_el} elements, nnz {nnz}; first factorisation (with symbolic) {:.1} ms, numeric factorisation {:.1} ms, solve {:.2} ms",
                    tsym * 1e3, tfac * 1e3, tsol * 1e3
                );
            }
            println!(
                "pocket {size} m, {threads} thread(s): residual (all element forces) {:.2} ms, assembly (forces + tangents + scatter) {:.2} ms",
                tres * 1e3, tasm * 1e3
            );
        }
    }
}
