//! A simply supported square plate under uniform pressure, solved statically, against Kirchhoff
//! plate theory (Timoshenko: w_centre = 0.00406 q a^4 / D).
//!
//! Run: `cargo run -p netpocket --example plate_static`

use netpocket::ancf::constraints::NodeCoordinates;
use netpocket::ancf::element::gauss_point_strains;
use netpocket::ancf::loads::{Loads, Pressure, PressureDirection};
use netpocket::ancf::material::IsotropicPlate;
use netpocket::ancf::mesh::Mesh;
use netpocket::ancf::net::NetSystem;
use netpocket::ancf::newton::NewtonOptions;
use netpocket::ancf::statics::StaticSolver;
use netpocket::ancf::AncfError;
use std::sync::Arc;

fn main() -> Result<(), AncfError> {
    let (a, n, q) = (1.0, 16, 100.0);
    let plate = IsotropicPlate::new(70e9, 0.3, 0.01, 2700.0)?;
    let d = plate.flexural_rigidity();
    let mut net = NetSystem::new(Mesh::rectangular_plate(a, a, n, n)?, Arc::new(plate));
    // in-plane DOFs held everywhere (a pure bending problem); on the edges w and the slope
    // along the edge (simple support of this non-conforming element)
    for node in 0..net.mesh().node_count() {
        for off in [0, 1, 3, 4, 6, 7] {
            net.fix_dof(9 * node + off)?;
        }
    }
    for (set, along) in [
        ("edge_x0", 8),
        ("edge_x1", 8),
        ("edge_y0", 5),
        ("edge_y1", 5),
    ] {
        for node in net.mesh().node_set(set)?.to_vec() {
            net.fix_dof(9 * node + 2)?;
            net.fix_dof(9 * node + along)?;
        }
    }
    // a clamped edge would be: net.fix_node_set("edge_x0", NodeCoordinates::All)
    let _ = NodeCoordinates::All;
    net.set_loads(Loads {
        pressure: Some(Pressure {
            value: q,
            direction: PressureDirection::Fixed([0.0, 0.0, 1.0]),
        }),
        ..Loads::default()
    })?;
    let mut solver = StaticSolver::new(net, NewtonOptions::default())?;
    let report = solver.solve(0.0, 1)?;
    let net = solver.system();
    let centre = n / 2 + (n + 1) * (n / 2);
    let w = net.node_position(centre)[2];
    let exact = 0.00406 * q * a.powi(4) / d;
    println!("{report:?}");
    println!(
        "centre deflection {w:.6e} m, Kirchhoff {exact:.6e} m, error {:.2} %",
        100.0 * (w - exact) / exact
    );
    println!("centre slope r_x = {:?}", net.node_slope_x(centre));
    // strains at the centre Gauss point of an element next to the centre
    let el = (n / 2) + n * (n / 2);
    let e = net.mesh().element_coords(net.q(), el);
    let (eps, kappa) = gauss_point_strains(
        &net.mesh().tables[0],
        &net.mesh().element_references[el],
        &e,
        4,
    );
    println!("element {el}: membrane strain {eps:?}, curvature {kappa:?} 1/m");
    let u = net.strain_energy();
    // Clapeyron: U = W / 2 for a linear problem (work of the pressure = Σ F·u)
    let reactions: f64 = solver.reactions().iter().map(|r| r.abs()).sum();
    println!("strain energy {u:.6e} J; Σ|reactions| {reactions:.3} (N and N m)");
    Ok(())
}
