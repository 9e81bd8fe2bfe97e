//! The FMI 2.0 layer shared by the NetPocket FMUs.
//!
//! - [`variable`], [`units`], [`description`]: typed declarations of an FMU's variables, unit
//!   and type definitions, log categories, default experiment, capability flags, validated by
//!   [`DescriptionBuilder::build`] against the FMI 2.0 rules.
//! - [`xml`]: `modelDescription.xml` written and read back with quick-xml; [`guid`]: the guid
//!   derived from the description's content; [`markdown`]: the description as a Markdown page
//!   of its variables (the packer's `docs/variables/`).
//! - [`model`]: the [`Model`] trait a model author implements; [`export_fmi2!`] exports every
//!   FMI 2.0 function (common, co-simulation, model exchange) over it as C symbols.
//! - [`instance`] (state machine, checks, FMU state), [`machine`] (call-sequence states),
//!   [`logger`] (with [`ModelLog`], a model's own categories), [`resource`], [`fmu_state`],
//!   [`state_io`], [`ffi`] (the generic C ABI).
//! - [`conformance`]: checks of an FMU against its description through the C ABI (a recording
//!   logger, a harness, the declared-bounds check) for the FMU crates' tests.
//! - [`library_static`] (statics freed at unload) and [`own_thread`] (the thread an instance
//!   may run on): what keeps a load/unload cycle from leaving anything in the importer.
//!
//! See `modelDescription/README.md` for how to write a model.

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

pub mod conformance;
pub mod description;
mod export;
pub mod ffi;
pub mod fmu_state;
pub mod guid;
pub mod instance;
pub mod library_static;
pub mod logger;
pub mod machine;
pub mod markdown;
pub mod model;
pub mod own_thread;
pub mod resource;
pub mod state_io;
pub mod units;
pub mod variable;
pub mod xml;

pub use description::{
    CoSimulationCaps, DescriptionBuilder, DescriptionError, ModelDescription, ModelExchangeCaps,
    ModelStructure, Unknown, GENERATION_TOOL,
};
pub use ffi::Status;
pub use library_static::LibraryStatic;
pub use logger::ModelLog;
pub use model::{
    EventUpdate, FmuKind, InstantiateContext, IntegratorStepAction, Model, StepOutcome,
};
pub use state_io::{StateError, StateReader, StateWriter};
pub use units::{BaseUnit, DefaultExperiment, LogCategory, SimpleType, Unit};
pub use variable::{
    Causality, Initial, IntegerAttributes, RealAttributes, ScalarVariable, TypedAttributes,
    ValueReference, VarType, Variability,
};
