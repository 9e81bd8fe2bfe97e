//! AttitudeController (being built).
