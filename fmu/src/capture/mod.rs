//! The capture sequence around the net: rods and their closing profile, phases, the winch
//! closing line, the collision-torque estimate, the plant parameters, ParaView output.

pub mod params;
pub mod quintic;
pub mod rods;
pub mod sequence;
pub mod state_bytes;
pub mod torque_estimate;
pub mod vtk;
pub mod winch;
