//! AttitudeController: collision feedforward, fixed-time extended state observer and fast
//! terminal sliding mode attitude control of the netted-pocket spacecraft, with its baselines
//! (standard SMC, PD), the tow guidance and position loop, and actuator models.
//!
//! The control laws are pure Rust and know nothing of FMI; `docs/controller.md` gives the
//! equations, the parameters and the defaults with their reasons.

pub mod control_error;
pub mod error;
pub mod eso;
pub mod feedforward;
pub mod ftsmc;
pub mod pd;
pub mod quaternion;
pub mod sig;
pub mod sliding_surface;
pub mod smc;
