//! The net structural model: ANCF Kirchhoff plate elements (Dufva and Shabana 2005, corrected in
//! `docs/design/net-physics.md` §1), the net's equivalent plate material (§2), meshes of a plate and of
//! the octagonal pocket of `docs/design/system.md` §4 (§3), constraints, loads, and the static and
//! generalized-alpha solvers (§4) on a fixed sparsity pattern.
//!
//! | module | concept |
//! | --- | --- |
//! | [`shape`] | the 12 corrected shape functions, Gauss rules, per-size tables (3x3 Gauss samples, exact 4x4 mass) |
//! | [`element`] | strains, internal force, energy, exact tangent, Kelvin-Voigt damping of one element |
//! | [`material`] | [`material::PlateMaterial`]: [`material::IsotropicPlate`], [`material::NetPlate`] (tension-only threads) |
//! | [`mesh`] | [`mesh::Mesh`]: rectangular plate, [`mesh::PocketGeometry`] pocket, named node sets |
//! | [`constraints`] | fixed / prescribed nodal coordinates (table or closure), reactions |
//! | [`loads`] | point forces, dead or follower pressure, body force |
//! | [`assembly`] | sparsity pattern, slot maps, faer sparse Cholesky (LU fallback) reusing the symbolic analysis |
//! | [`system`] | [`system::ImplicitSystem`]: the integrator's interface (for coupling rigid bodies and contact) |
//! | [`net`] | [`net::NetSystem`]: the net as an `ImplicitSystem`, [`net::ForceContributor`] for extra forces |
//! | [`newton`] | Newton options, the modified-Newton reuse policy, statistics |
//! | [`statics`] | load-stepping static solver |
//! | [`dynamics`] | generalized-alpha (Chung-Hulbert) solver |
//! | [`energies`] | kinetic and strain energy, linear and angular momentum |
//! | [`modal`] | lowest natural frequency by inverse iteration |
//!
//! Units: SI. Node `n` owns DOFs `9n..9n+9` = `[r, r_x, r_y]`.
//!
//! ```
//! use netpocket::ancf::{constraints::NodeCoordinates, loads::Loads, material::NetPlate};
//! use netpocket::ancf::{mesh::Mesh, net::NetSystem, newton::NewtonOptions};
//! use netpocket::ancf::dynamics::{DynamicSolver, GeneralizedAlpha};
//! use std::sync::Arc;
//!
//! // a 2 m x 1 m net strip hanging from one edge, pulled by a body force along -y
//! let mesh = Mesh::rectangular_plate(1.0, 2.0, 2, 4).unwrap();
//! let mut net = NetSystem::new(mesh, Arc::new(NetPlate::kevlar_default()));
//! net.fix_node_set("edge_y1", NodeCoordinates::All).unwrap();
//! net.set_loads(Loads { body_acceleration: [0.0, -1.0, 0.0], ..Loads::default() }).unwrap();
//! let mass = net.total_mass();
//! let alpha = GeneralizedAlpha::new(0.8).unwrap();
//! let mut solver = DynamicSolver::new(net, 0.0, 5e-3, alpha, NewtonOptions::default()).unwrap();
//! for _ in 0..10 {
//!     solver.step().unwrap();
//! }
//! // reactions at the held DOFs (generalised forces the holder applies to the net)
//! let held_y: f64 = solver.prescribed_dofs().iter().zip(solver.reactions())
//!     .filter(|(&d, _)| d % 9 == 1).map(|(_, r)| *r).sum();
//! assert!(held_y > 0.0 && held_y < 2.0 * mass * 1.0);
//! let tip = solver.system().node_position(0);
//! assert!(tip[1] < 1e-3);
//! ```

pub mod assembly;
pub mod constraints;
pub mod dynamics;
pub mod element;
pub mod energies;
pub mod error;
pub mod loads;
pub mod material;
pub mod mesh;
pub mod modal;
pub mod net;
pub mod newton;
pub mod shape;
pub mod statics;
pub mod system;
pub mod tangent_product;

pub use error::AncfError;
