//! The FMI 2.0 call-sequence state machine: the states of an instance and, per function, the
//! states in which it may be called (the masks of the Reference FMUs' `fmi2Functions.c`, after
//! the state-machine figures of FMI 2.0 sections 3.2.3 and 4.2.4). In the error state the
//! FMU-state functions stay legal, `fmi2SetFMUstate` and `fmi2DeSerializeFMUstate` included:
//! FMI 2.0 section 2.1.8 lets an importer restart from a state saved before the error
//! (`fmi2SetFMUstate` then restores the saved call-sequence state too).

use std::fmt;

/// The state of an instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u16)]
pub enum MachineState {
    /// Instantiated, before initialisation.
    Instantiated = 1 << 1,
    /// Between enter and exit initialisation mode.
    InitializationMode = 1 << 2,
    /// Model exchange: event mode.
    EventMode = 1 << 3,
    /// Model exchange: continuous-time mode.
    ContinuousTimeMode = 1 << 4,
    /// Co-simulation: between steps.
    StepComplete = 1 << 5,
    /// Co-simulation: a step is running (never observable: doStep is synchronous).
    StepInProgress = 1 << 6,
    /// Co-simulation: the last step returned fmi2Discard.
    StepFailed = 1 << 7,
    /// Co-simulation: a step was cancelled (never reached: no asynchronous steps).
    StepCanceled = 1 << 8,
    /// After fmi2Terminate.
    Terminated = 1 << 9,
    /// After fmi2Error: free, reset, getters and the FMU-state functions.
    Error = 1 << 10,
    /// After fmi2Fatal: only free.
    Fatal = 1 << 11,
}

impl MachineState {
    /// Encodes for the FMU-state bytes.
    pub fn to_u16(self) -> u16 {
        self as u16
    }

    /// Decodes from the FMU-state bytes.
    pub fn from_u16(x: u16) -> Option<Self> {
        use MachineState::*;
        [
            Instantiated,
            InitializationMode,
            EventMode,
            ContinuousTimeMode,
            StepComplete,
            StepInProgress,
            StepFailed,
            StepCanceled,
            Terminated,
            Error,
            Fatal,
        ]
        .into_iter()
        .find(|s| s.to_u16() == x)
    }
}

impl fmt::Display for MachineState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self, f)
    }
}

use MachineState as S;

const fn m(states: &[MachineState]) -> u16 {
    let mut x = 0;
    let mut i = 0;
    while i < states.len() {
        x |= states[i] as u16;
        i += 1;
    }
    x
}

const ANY_LIVE: u16 = m(&[
    S::Instantiated,
    S::InitializationMode,
    S::EventMode,
    S::ContinuousTimeMode,
    S::StepComplete,
    S::StepFailed,
    S::StepCanceled,
    S::Terminated,
    S::Error,
]);
const GETTERS: u16 = m(&[
    S::InitializationMode,
    S::EventMode,
    S::ContinuousTimeMode,
    S::StepComplete,
    S::StepFailed,
    S::StepCanceled,
    S::Terminated,
    S::Error,
]);
const STATUS: u16 = m(&[
    S::StepComplete,
    S::StepInProgress,
    S::StepFailed,
    S::Terminated,
]);

/// Every instance-level FMI 2.0 function, with its allowed-state mask.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum Fmi2Function {
    SetDebugLogging,
    FreeInstance,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetReal,
    GetInteger,
    GetBoolean,
    GetString,
    SetReal,
    SetInteger,
    SetBoolean,
    SetString,
    GetFMUstate,
    SetFMUstate,
    FreeFMUstate,
    SerializedFMUstateSize,
    SerializeFMUstate,
    DeSerializeFMUstate,
    GetDirectionalDerivative,
    EnterEventMode,
    NewDiscreteStates,
    EnterContinuousTimeMode,
    CompletedIntegratorStep,
    SetTime,
    SetContinuousStates,
    GetEventIndicators,
    GetContinuousStates,
    GetDerivatives,
    GetNominalsOfContinuousStates,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
    GetRealStatus,
    GetIntegerStatus,
    GetBooleanStatus,
    GetStringStatus,
}

impl Fmi2Function {
    /// The states in which the function may be called (bit mask of [`MachineState`]).
    pub fn mask(self) -> u16 {
        use Fmi2Function as F;
        match self {
            F::SetDebugLogging => ANY_LIVE | S::StepInProgress as u16,
            F::FreeInstance | F::Reset => ANY_LIVE,
            F::SetupExperiment | F::EnterInitializationMode => S::Instantiated as u16,
            F::ExitInitializationMode => S::InitializationMode as u16,
            F::Terminate => m(&[
                S::EventMode,
                S::ContinuousTimeMode,
                S::StepComplete,
                S::StepFailed,
            ]),
            F::GetReal | F::GetInteger | F::GetBoolean | F::GetString => GETTERS,
            F::SetReal => m(&[
                S::Instantiated,
                S::InitializationMode,
                S::EventMode,
                S::ContinuousTimeMode,
                S::StepComplete,
            ]),
            F::SetInteger | F::SetBoolean | F::SetString => m(&[
                S::Instantiated,
                S::InitializationMode,
                S::EventMode,
                S::StepComplete,
            ]),
            F::GetFMUstate
            | F::SetFMUstate
            | F::FreeFMUstate
            | F::SerializedFMUstateSize
            | F::SerializeFMUstate
            | F::DeSerializeFMUstate => ANY_LIVE,
            F::GetDirectionalDerivative => GETTERS,
            F::EnterEventMode => m(&[S::EventMode, S::ContinuousTimeMode]),
            F::NewDiscreteStates | F::EnterContinuousTimeMode => S::EventMode as u16,
            F::CompletedIntegratorStep | F::SetContinuousStates => S::ContinuousTimeMode as u16,
            F::SetTime => m(&[S::EventMode, S::ContinuousTimeMode]),
            F::GetEventIndicators | F::GetContinuousStates => m(&[
                S::InitializationMode,
                S::EventMode,
                S::ContinuousTimeMode,
                S::Terminated,
                S::Error,
            ]),
            F::GetDerivatives => m(&[S::EventMode, S::ContinuousTimeMode, S::Terminated, S::Error]),
            F::GetNominalsOfContinuousStates => m(&[
                S::Instantiated,
                S::EventMode,
                S::ContinuousTimeMode,
                S::Terminated,
                S::Error,
            ]),
            F::SetRealInputDerivatives => {
                m(&[S::Instantiated, S::InitializationMode, S::StepComplete])
            }
            F::GetRealOutputDerivatives => m(&[
                S::StepComplete,
                S::StepFailed,
                S::StepCanceled,
                S::Terminated,
                S::Error,
            ]),
            F::DoStep => S::StepComplete as u16,
            F::CancelStep => S::StepInProgress as u16,
            F::GetStatus
            | F::GetRealStatus
            | F::GetIntegerStatus
            | F::GetBooleanStatus
            | F::GetStringStatus => STATUS,
        }
    }

    /// Whether the function may be called in `state`.
    pub fn allowed_in(self, state: MachineState) -> bool {
        self.mask() & state.to_u16() != 0
    }

    /// The C name, e.g. `fmi2DoStep`.
    pub fn c_name(self) -> String {
        format!("fmi2{self:?}")
    }
}
