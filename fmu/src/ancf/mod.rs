//! The net structural model: ANCF Kirchhoff plate elements (Dufva and Shabana 2005, corrected in
//! `design/net-physics.md`), the net's equivalent plate material, meshes of a plate and of the
//! octagonal pocket, constraints, loads, and the static and generalized-alpha solvers on a fixed
//! sparsity pattern.

pub mod element;
pub mod error;
pub mod material;
pub mod mesh;
pub mod shape;

pub use error::AncfError;
