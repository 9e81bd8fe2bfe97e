"""The FMI 2.0 co-simulation call rules a random importer is judged against.

Written from the standard (FMI 2.0.4), not from the FMUs:

- section 4.2.4, the state machine of a co-simulation slave and its table of which function
  may be called in which state ([`ALLOWED`]); a call in a state where the table has no cross
  is a programming error of the importer, which the FMU must refuse (fmi2Error), never
  answer fmi2OK;
- the table's footnotes on fmi2SetXXX (section 4.2.4 and the causality/variability/initial
  rules of section 2.2.7): which variables may be set in which state ([`settable`]);
- section 2.1.3 (status codes): after fmi2Error the slave is in the error state, after
  fmi2Fatal in the fatal state, whatever the function.

The state the oracle tracks is a set of possible states: after fmi2SetFMUstate the standard
does not say whether the call-sequence state is part of the restored FMU state, so the oracle
keeps both the current and the saved state and only judges what is wrong in every one of them.
"""

from __future__ import annotations

from dataclasses import dataclass

INSTANTIATED = "instantiated"
INIT = "initializationMode"
STEP_COMPLETE = "stepComplete"
STEP_FAILED = "stepFailed"
STEP_CANCELED = "stepCanceled"
TERMINATED = "terminated"
ERROR = "error"
FATAL = "fatal"

#: fmi2Status codes (section 2.1.3).
OK, WARNING, DISCARD, ERROR_STATUS, FATAL_STATUS, PENDING = range(6)
STATUS_NAMES = ("ok", "warning", "discard", "error", "fatal", "pending")

_SETUP = frozenset({INSTANTIATED})
_FMU_STATE = frozenset({INSTANTIATED, INIT, STEP_COMPLETE, STEP_FAILED, STEP_CANCELED, TERMINATED, ERROR})
_GETTERS = frozenset({INIT, STEP_COMPLETE, STEP_FAILED, STEP_CANCELED, TERMINATED, ERROR})
_SETTERS = frozenset({INSTANTIATED, INIT, STEP_COMPLETE})
_STATUS = frozenset({STEP_COMPLETE, STEP_FAILED, TERMINATED})  # and stepInProgress

#: FMI 2.0 section 4.2.4, the co-simulation table: function -> states in which it may be
#: called (stepInProgress is left out: fmi2DoStep here never returns fmi2Pending, so the
#: state is never observable from the importer).
ALLOWED: dict[str, frozenset[str]] = {
    "fmi2SetDebugLogging": _FMU_STATE,
    "fmi2SetupExperiment": _SETUP,
    "fmi2EnterInitializationMode": _SETUP,
    "fmi2ExitInitializationMode": frozenset({INIT}),
    "fmi2Terminate": frozenset({STEP_COMPLETE, STEP_FAILED}),
    "fmi2Reset": _FMU_STATE,
    "fmi2GetReal": _GETTERS,
    "fmi2GetInteger": _GETTERS,
    "fmi2GetBoolean": _GETTERS,
    "fmi2GetString": _GETTERS,
    "fmi2SetReal": _SETTERS,
    "fmi2SetInteger": _SETTERS,
    "fmi2SetBoolean": _SETTERS,
    "fmi2SetString": _SETTERS,
    "fmi2GetFMUstate": _FMU_STATE,
    "fmi2SetFMUstate": _FMU_STATE,
    "fmi2FreeFMUstate": _FMU_STATE,
    "fmi2SerializedFMUstateSize": _FMU_STATE,
    "fmi2SerializeFMUstate": _FMU_STATE,
    "fmi2DeSerializeFMUstate": _FMU_STATE,
    "fmi2GetDirectionalDerivative": _GETTERS,
    "fmi2SetRealInputDerivatives": _SETTERS,
    "fmi2GetRealOutputDerivatives": frozenset({STEP_COMPLETE, STEP_FAILED, STEP_CANCELED, TERMINATED, ERROR}),
    "fmi2DoStep": frozenset({STEP_COMPLETE}),
    "fmi2CancelStep": frozenset(),  # stepInProgress only
    "fmi2GetStatus": _STATUS,
    "fmi2GetRealStatus": _STATUS,
    "fmi2GetIntegerStatus": _STATUS,
    "fmi2GetBooleanStatus": _STATUS,
    "fmi2GetStringStatus": _STATUS,
}


@dataclass(frozen=True)
class Var:
    """What the rules need of one declared variable (modelDescription.xml)."""

    name: str
    vr: int
    type: str  # Real, Integer, Boolean, String
    causality: str
    variability: str
    initial: str | None
    start: str | None = None
    min: float | None = None
    max: float | None = None


def effective_initial(v: Var) -> str | None:
    """The `initial` attribute, or its default when it is not given (section 2.2.7, the table
    of the default of `initial` per causality and variability)."""
    if v.initial:
        return v.initial
    if v.causality == "parameter":
        return "exact"
    if v.causality in ("calculatedParameter",):
        return "calculated"
    if v.causality in ("output", "local"):
        return "exact" if v.variability == "constant" else "calculated"
    return None  # input, independent: no initial attribute


def settable(v: Var, state: str) -> bool:
    """Whether fmi2SetXXX may be called for `v` in `state` (section 4.2.4, footnotes of the
    fmi2SetXXX row: instantiated, variability != constant with initial exact or approx;
    initialization mode, variability != constant with initial exact, or an input; stepComplete,
    an input or a tunable parameter). Inputs count as settable in the instantiated state too:
    they carry a start value, which the importer may change before initialisation."""
    if v.variability == "constant" or v.causality == "independent":
        return False
    initial = effective_initial(v)
    if state == INSTANTIATED:
        return v.causality == "input" or initial in ("exact", "approx")
    if state == INIT:
        return v.causality == "input" or initial == "exact"
    if state == STEP_COMPLETE:
        return v.causality == "input" or (v.causality == "parameter" and v.variability == "tunable")
    return False


class Oracle:
    """The possible states of one instance and what the standard requires of the next call."""

    def __init__(self) -> None:
        self.states: frozenset[str] = frozenset({INSTANTIATED})
        #: FMU-state handle key -> the possible states when it was taken.
        self.saved: dict[int, frozenset[str]] = {}

    def allowed_somewhere(self, fn: str) -> bool:
        """Whether `fn` may be called in at least one of the possible states."""
        return bool(ALLOWED[fn] & self.states)

    def allowed_everywhere(self, fn: str) -> bool:
        """Whether `fn` may be called in every possible state."""
        return self.states <= ALLOWED[fn]

    def must_refuse(self, fn: str, variables: list[Var | None] | None = None) -> str | None:
        """Why the standard requires `fn` (with `variables` for a setter; None for a value
        reference that is not declared) to be refused in every possible state; None if it
        may be accepted in one of them."""
        if not self.allowed_somewhere(fn):
            return f"{fn} is not allowed in state {'/'.join(sorted(self.states))} (FMI 2.0 section 4.2.4)"
        if variables is not None and fn.startswith("fmi2Set") and fn != "fmi2SetFMUstate":
            for v in variables:
                if v is None:
                    return f"{fn} of a value reference that is not declared"
                if not any(settable(v, s) for s in self.states & ALLOWED[fn]):
                    return (
                        f"{fn} of {v.name} ({v.causality}, {v.variability}, initial "
                        f"{effective_initial(v)}) in state {'/'.join(sorted(self.states))} "
                        "(FMI 2.0 section 4.2.4, footnotes of fmi2SetXXX)"
                    )
        return None

    def after(self, fn: str, status: int, restored: frozenset[str] | None = None) -> None:
        """Moves to the states the standard prescribes after `fn` returned `status`
        (`restored`: for fmi2SetFMUstate, the states of the handle)."""
        if status == ERROR_STATUS:
            self.states = frozenset({ERROR})
            return
        if status == FATAL_STATUS:
            self.states = frozenset({FATAL})
            return
        if status not in (OK, WARNING) and not (fn == "fmi2DoStep" and status == DISCARD):
            return
        target = {
            "fmi2EnterInitializationMode": INIT,
            "fmi2ExitInitializationMode": STEP_COMPLETE,
            "fmi2Terminate": TERMINATED,
            "fmi2Reset": INSTANTIATED,
        }.get(fn)
        if fn == "fmi2DoStep":
            target = STEP_FAILED if status == DISCARD else STEP_COMPLETE
        if target is not None:
            self.states = frozenset({target})
        elif fn == "fmi2SetFMUstate" and restored is not None:
            # Restored or unchanged: the standard leaves it open, so both stay possible.
            self.states = (self.states & ALLOWED[fn]) | restored
