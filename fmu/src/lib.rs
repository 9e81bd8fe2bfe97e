//! NetPocket plant (being built).
pub mod ancf;
pub mod capture;
