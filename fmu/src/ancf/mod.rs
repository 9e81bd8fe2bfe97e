//! The net structural model: ANCF Kirchhoff plate elements (Dufva and Shabana 2005, corrected in
//! `design/net-physics.md`), the net's equivalent plate material, meshes of a plate and of the
//! octagonal pocket, constraints, loads, and the static and generalized-alpha solvers on a fixed
//! sparsity pattern.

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

pub use error::AncfError;
