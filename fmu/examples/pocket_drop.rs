//! The default pocket (2 m elements, fast mode) held at its root ring and rods while the whole
//! system accelerates: a uniform body acceleration of 0.5 m/s^2 along the axis (-y) pulls the net
//! out. Generalized-alpha (rho_inf = 0.8), 5 ms steps, 2 s; prints the mouth's sag, the energies,
//! the reaction force on the holders (which the plant turns into force and torque on the
//! spacecraft) and the solver's work.
//!
//! Run: `cargo run --release -p netpocket --example pocket_drop [element_size_m]`

use netpocket::ancf::constraints::NodeCoordinates;
use netpocket::ancf::dynamics::{DynamicSolver, GeneralizedAlpha};
use netpocket::ancf::loads::Loads;
use netpocket::ancf::material::NetPlate;
use netpocket::ancf::mesh::{Mesh, PocketGeometry};
use netpocket::ancf::net::{NetSystem, StructuralDamping};
use netpocket::ancf::newton::NewtonOptions;
use netpocket::ancf::AncfError;
use std::sync::Arc;
use std::time::Instant;

fn main() -> Result<(), AncfError> {
    let size: f64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(2.0);
    let mesh = Mesh::pocket(&PocketGeometry::with_element_size(size))?;
    let mut net = NetSystem::new(mesh, Arc::new(NetPlate::kevlar_default()));
    net.set_damping(StructuralDamping {
        stiffness_proportional: 1e-4,
        mass_proportional: 0.0,
    })?;
    // rods: position and the slope along the rod follow; root ring: position and the slope
    // along the ring (the attached edge); the other slope stays free
    for k in 0..8 {
        net.fix_node_set(&format!("rod_{k}"), NodeCoordinates::PositionAndSlopeY)?;
    }
    net.fix_node_set("root_ring", NodeCoordinates::PositionAndSlopeX)?;
    net.set_loads(Loads {
        body_acceleration: [0.0, -0.5, 0.0],
        ..Loads::default()
    })?;
    let mouth: Vec<usize> = net.mesh().node_set("mouth")?.to_vec();
    let mid_panel = mouth[mouth.len() / 16]; // a mouth node between two rods
    let y0 = net.node_position(mid_panel)[1];
    println!(
        "pocket: {} nodes, {} DOF, {} elements, {:.2} kg",
        net.mesh().node_count(),
        net.mesh().dof_count(),
        net.mesh().elements.len(),
        net.total_mass()
    );
    let mut solver = DynamicSolver::new(
        net,
        0.0,
        5e-3,
        GeneralizedAlpha::new(0.8)?,
        NewtonOptions::default(),
    )?;
    let t0 = Instant::now();
    for step in 1..=400 {
        solver.step()?;
        if step % 80 == 0 {
            let net = solver.system();
            let v = solver.velocity();
            let fy: f64 = solver
                .prescribed_dofs()
                .iter()
                .zip(solver.reactions())
                .filter(|(&d, _)| d % 9 == 1)
                .map(|(_, r)| *r)
                .sum();
            println!(
                "t = {:.2} s: mouth mid-panel sag {:+.3e} m, kinetic {:.3e} J, strain {:.3e} J, holders' y force on the net {:+.3} N",
                solver.time(),
                net.node_position(mid_panel)[1] - y0,
                net.kinetic_energy(v),
                net.strain_energy(),
                fy
            );
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    println!(
        "2 s simulated in {wall:.2} s wall ({:.2} ms per step); {:?}",
        wall / 400.0 * 1e3,
        solver.stats()
    );
    println!(
        "weight m a = {:.3} N (the holders' force tends to it as the net settles)",
        solver.system().total_mass() * 0.5
    );
    Ok(())
}
