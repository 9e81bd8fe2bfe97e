//! NetPocket plant (being built).
pub mod ancf;
pub mod capture;
pub mod contact;
pub mod rigid_body;
pub mod fmi_binding;
netpocket_fmi::export_fmi2!(crate::fmi_binding::NetPocket);
pub mod plant;
