//! NetPocket: the space netted-pocket capture plant, as an FMI 2.0 co-simulation FMU.
//!
//! Pure physics modules that know nothing of FMI, and one thin binding:
//! - [`ancf`]: the net as ANCF thin-plate elements (shape functions, element, materials, meshes,
//!   constraints, loads, sparse assembly, static and generalized-alpha solvers);
//! - [`contact`]: Hertz spring-damper contact with friction between the net and a target shape;
//! - [`rigid_body`]: 6-DOF rigid bodies (quaternion attitude, body rates);
//! - [`capture`]: the capture sequence (rods, tow, winch), the collision-torque estimate,
//!   parameters and their validation, ParaView output;
//! - [`plant`]: the whole system advanced by one coupled implicit step;
//! - [`fmi_binding`]: the FMI variables mapped onto the plant.
// The shipped library prints nothing and reads no environment variable (docs/design/fmi.md
// §5): its messages go to the importer's logger. Test modules may print.
#![cfg_attr(
    not(test),
    deny(
        clippy::print_stdout,
        clippy::print_stderr,
        clippy::dbg_macro,
        clippy::disallowed_methods
    )
)]

pub mod ancf;
pub mod capture;
pub mod contact;
pub mod fmi_binding;
pub mod plant;
pub mod rigid_body;

netpocket_fmi::export_fmi2!(crate::fmi_binding::NetPocket);
