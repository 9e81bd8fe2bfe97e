//! AttitudeController: collision feedforward, fixed-time extended state observer and fast
//! terminal sliding mode attitude control of the netted-pocket spacecraft, with its baselines
//! (standard SMC, PD), the tow guidance and position loop, and actuator models.
//!
//! The control laws are pure Rust and know nothing of FMI; `controller/docs/controller.md` gives the
//! equations, the parameters and the defaults with their reasons.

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

pub mod actuators;
pub mod control_error;
pub mod controller;
pub mod error;
pub mod eso;
pub mod feedforward;
pub mod ftsmc;
pub mod guidance;
pub mod params;
pub mod pd;
pub mod position;
pub mod quaternion;
pub mod sig;
pub mod sliding_surface;
pub mod smc;

pub use control_error::ControlError;
pub use controller::{Controller, Inputs, Mode, Outputs};
pub use params::ControllerParams;
pub mod fmi_binding;
netpocket_fmi::export_fmi2!(crate::fmi_binding::AttitudeController);
