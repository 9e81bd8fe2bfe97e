//! NetPocket plant (being built).
pub mod ancf;
pub mod capture;
pub mod contact;
pub mod rigid_body;
