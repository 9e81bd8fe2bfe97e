"""Fixed-step co-simulation master for the NetPocket plant and the AttitudeController.

Scheme (default ``"gauss-seidel"``, controller first), one communication step [t_k, t_k + h]:

1. read the plant outputs y(t_k) (sc.q, sc.w, sc.r, sc.v, contact.torque_est, ...);
2. set them as controller inputs, ``doStep(t_k, h)`` the controller, read its outputs u_k;
3. set u_k as plant inputs (held constant over the step: zero-order hold), ``doStep(t_k, h)``
   the plant;
4. record the row at t_k + h: the plant outputs y(t_{k+1}) and the controller outputs u_k
   (the torque/force applied during the step that ends there).

For a feedthrough law (the PD placeholder) u_k = f(y(t_k)): the classic sampled-data loop.
``scheme="jacobi"`` steps both FMUs in parallel on the values exchanged at t_k (the plant
gets the controller outputs read after the previous step) and exchanges after both steps:
one extra step of delay in the loop, but both FMUs could step concurrently.

Initialisation: both FMUs are instantiated, set up (start/stop time), given their parameters
(while Instantiated, as fmpy does), the plant is initialised, its outputs are set as the
controller's inputs inside the controller's initialisation mode, then the controller's
outputs are set as the plant's inputs. Row 0 of the record is t_0.

fmi2Discard from a doStep ends the run at ``fmi2LastSuccessfulTime`` (when the FMU reports
it, else t_k): a fixed-step master has no smaller step to retry, so the result carries
``status="discarded"`` and the reason. With ``discard_state_dir`` set, the master keeps a
snapshot of each FMU (fmi2GetFMUstate) taken just before its doStep, inputs set, and on a
discard writes the discarding FMU's one there (fmi2SerializeFMUstate, ``<name>.fmustate``):
an instance restored from it and stepped from t_k by h replays the failing step offline. fmi2Error/fmi2Fatal raise :class:`SimulationError`
with the FMU's last log messages. Both instances are always terminated (when legal) and
freed, also on exceptions.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Discard, fmi2LastSuccessfulTime

from .component import Component, SimulationError
from .interface import FmuInterface, Scalar
from .wiring import CONTROLLER, PLANT, Wiring, system_wiring

SCHEMES = ("gauss-seidel", "jacobi")


@dataclass(frozen=True)
class MasterOptions:
    """Options of one co-simulation run.

    Attributes:
        stop_time: end of the run, s (> start_time).
        step_size: communication step h, s (> 0). The last step is shortened to land on
            stop_time exactly if (stop - start) / h is not an integer.
        start_time: start of the run, s.
        plant_parameters: plant parameter name -> value (must be declared; see
            :mod:`netpocket_sim.scenarios` for the tolerant layer).
        controller_parameters: controller parameter name -> value.
        record: names to record (outputs of either FMU, plant names first); None records
            every output of both.
        scheme: "gauss-seidel" (default) or "jacobi", see the module doc.
        logging_on: pass loggingOn to fmi2Instantiate (debug logging of the FMUs).
        wall_limit: s of wall time after which the run stops at the last communication point
            reached (status "wall-limit", the rows so far kept); None: no limit.
        discard_state_dir: folder for the serialized state of an FMU that discards a step,
            as it was just before that step (``<name>.fmustate``, created if missing); None:
            not written (and no snapshots taken).
        progress: called as ``progress(t, start_time, stop_time)`` after each communication
            step (e.g. :class:`~.progress.TerminalProgress`); None: nothing.
    """

    stop_time: float
    step_size: float
    start_time: float = 0.0
    plant_parameters: Mapping[str, Scalar] = field(default_factory=dict)
    controller_parameters: Mapping[str, Scalar] = field(default_factory=dict)
    record: Sequence[str] | None = None
    scheme: str = "gauss-seidel"
    logging_on: bool = False
    wall_limit: float | None = None
    discard_state_dir: str | Path | None = None
    progress: Callable[[float, float, float], None] | None = None

    def validate(self) -> None:
        """Raise ValueError naming the offending option."""
        for name in ("stop_time", "step_size", "start_time"):
            x = getattr(self, name)
            if not isinstance(x, (int, float)) or not math.isfinite(x):
                raise ValueError(f"{name}: must be a finite number, got {x!r}")
        if self.step_size <= 0.0:
            raise ValueError(f"step_size: must be > 0 s, got {self.step_size}")
        if self.stop_time <= self.start_time:
            raise ValueError(
                f"stop_time: must exceed start_time ({self.start_time} s), got {self.stop_time}"
            )
        if self.wall_limit is not None and not (
            isinstance(self.wall_limit, (int, float)) and math.isfinite(self.wall_limit) and self.wall_limit > 0
        ):
            raise ValueError(f"wall_limit: must be a positive number of s or None, got {self.wall_limit!r}")
        if self.scheme not in SCHEMES:
            raise ValueError(f"scheme: must be one of {SCHEMES}, got {self.scheme!r}")
        n = (self.stop_time - self.start_time) / self.step_size
        if n > 50_000_000:
            raise ValueError(f"step_size: {self.step_size} s gives {n:.3g} steps; too many")


@dataclass
class SimulationResult:
    """What a run produced.

    Attributes:
        data: structured array, field ``time`` (s) then one field per recorded variable
            (float64 for Real, int32 for Integer, bool for Boolean), one row per communication
            point actually reached.
        status: "completed", "discarded" or "wall-limit" (stopped by
            :attr:`MasterOptions.wall_limit`).
        last_time: the last time reached, s.
        message: the reason of a discard or a wall-limit stop ("" otherwise).
        unwired: connections of docs/design/system.md §7 one FMU lacks (see :class:`~.wiring.Wiring`).
        logs: component name -> the FMU's log messages.
        plant: the plant's interface; controller: the controller's.
        discard_state: the file holding the discarding FMU's serialized state (see
            :attr:`MasterOptions.discard_state_dir`), else None.
    """

    data: np.ndarray
    status: str
    last_time: float
    message: str
    unwired: tuple[str, ...]
    logs: dict[str, list[str]]
    plant: FmuInterface
    controller: FmuInterface
    discard_state: Path | None = None

    def column(self, name: str) -> np.ndarray:
        """One recorded column; KeyError naming the variable if it was not recorded."""
        if name not in (self.data.dtype.names or ()):
            raise KeyError(f"{name}: not recorded in this result")
        return self.data[name]

    def vector(self, base: str) -> np.ndarray:
        """Columns ``base[1]``, ``base[2]``, ... stacked as an (N, n) float array."""
        names = [n for n in (self.data.dtype.names or ()) if n.startswith(base + "[")]
        names.sort(key=lambda s: int(s[len(base) + 1 : -1]) if s[len(base) + 1 : -1].isdigit() else 0)
        if not names:
            raise KeyError(f"{base}: no element {base}[i] recorded in this result")
        return np.column_stack([self.data[n].astype(float) for n in names])

    def has(self, name: str) -> bool:
        """True if ``name`` (a column, or a vector base name) was recorded."""
        names = self.data.dtype.names or ()
        return name in names or any(n.startswith(name + "[") for n in names)


def _dtype_of(iface: FmuInterface, name: str) -> type:
    t = iface.variables[name].type
    if t == "Real":
        return np.float64
    if t in ("Integer", "Enumeration"):
        return np.int32
    return np.bool_


def _record_plan(
    plant: FmuInterface, controller: FmuInterface, record: Sequence[str] | None
) -> tuple[list[str], list[str], list[tuple[str, type]]]:
    """Which outputs of each FMU to record, and the dtype of a row."""
    p_out, c_out = plant.outputs, controller.outputs
    if record is None:
        p_rec, c_rec = list(p_out), [n for n in c_out if n not in p_out]
    else:
        p_rec, c_rec = [], []
        for n in record:
            if n in p_out:
                p_rec.append(n)
            elif n in c_out:
                c_rec.append(n)
            else:
                raise ValueError(
                    f"record: {n} is an output of neither {plant.model_name} nor "
                    f"{controller.model_name}"
                )
    dtype: list[tuple[str, type]] = [("time", np.float64)]
    dtype += [(n, _dtype_of(plant, n)) for n in p_rec]
    dtype += [(n, _dtype_of(controller, n)) for n in c_rec]
    return p_rec, c_rec, dtype


def communication_points(start: float, stop: float, step: float) -> np.ndarray:
    """t_0 = start, t_k = start + k h (no accumulated rounding), the last one = stop exactly."""
    n = math.ceil((stop - start) / step - 1e-9)
    t = start + step * np.arange(n + 1, dtype=float)
    t[-1] = stop
    return t


def simulate(
    plant_fmu: str | Path,
    controller_fmu: str | Path,
    options: MasterOptions,
    wiring: Wiring | None = None,
) -> SimulationResult:
    """Run the closed loop of docs/design/system.md §7 from ``options.start_time`` to ``options.stop_time``.

    Args:
        plant_fmu: NetPocket.fmu (or its extracted folder).
        controller_fmu: AttitudeController.fmu (or its extracted folder).
        options: see :class:`MasterOptions`.
        wiring: the connections; those of docs/design/system.md §7 (:func:`~.wiring.system_wiring`) if None.

    Raises:
        ValueError: a bad option or parameter (naming it).
        SimulationError: an FMU failed (fmi2Error/fmi2Fatal) or could not be instantiated.
    """
    options.validate()
    plant = FmuInterface.read(plant_fmu)
    controller = FmuInterface.read(controller_fmu)
    plant.check_settable(options.plant_parameters)
    controller.check_settable(options.controller_parameters)
    if wiring is None:
        wiring = system_wiring(plant, controller)
    p_rec, c_rec, dtype = _record_plan(plant, controller, options.record)
    times = communication_points(options.start_time, options.stop_time, options.step_size)
    data = np.zeros(len(times), dtype=dtype)

    p = Component(plant, PLANT, options.logging_on)
    c = Component(controller, CONTROLLER, options.logging_on)
    try:
        with p, c:
            status, last, message, rows, state_file = _run(
                p, c, wiring, options, times, p_rec, c_rec, data
            )
    except (_Discarded, FMICallException) as exc:
        raise SimulationError(
            f"{exc} (outside a communication step)\n{PLANT} log:\n{p.log.tail()}\n"
            f"{CONTROLLER} log:\n{c.log.tail()}"
        ) from exc
    return SimulationResult(
        data=data[:rows],
        status=status,
        last_time=last,
        message=message,
        unwired=wiring.unwired,
        logs={PLANT: list(p.log.messages), CONTROLLER: list(c.log.messages)},
        plant=plant,
        controller=controller,
        discard_state=state_file,
    )


class _Snapshots:
    """The last pre-step FMU state of each component (fmi2GetFMUstate), when asked for."""

    def __init__(self, folder: str | Path | None) -> None:
        self.folder = None if folder is None else Path(folder)
        self.states: dict[str, tuple[Component, object]] = {}
        self.failed: dict[str, str] = {}

    def take(self, comp: Component) -> None:
        """Replace ``comp``'s snapshot by its current state (an FMU that cannot is noted)."""
        if self.folder is None or comp.name in self.failed:
            return
        self.free(comp.name)
        try:
            self.states[comp.name] = (comp, comp.fmu.getFMUstate())
        except Exception as exc:  # noqa: BLE001 - optional FMI capability
            self.failed[comp.name] = str(exc)

    def free(self, name: str) -> None:
        if name in self.states:
            comp, state = self.states.pop(name)
            try:
                comp.fmu.freeFMUstate(state)
            except Exception:  # noqa: BLE001 - an instance in error frees it with itself
                pass

    def free_all(self) -> None:
        for name in list(self.states):
            self.free(name)

    def save(self, comp: Component, t: float) -> tuple[Path | None, str]:
        """Serialize ``comp``'s snapshot to ``folder/<name>.fmustate``; the file (None if there
        is none) and a line for the run's message."""
        if self.folder is None:
            return None, ""
        if comp.name not in self.states:
            why = self.failed.get(comp.name, "no snapshot")
            return None, f"; its state could not be saved ({why})"
        path = self.folder / f"{comp.name}.fmustate"
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            path.write_bytes(bytes(comp.fmu.serializeFMUstate(self.states[comp.name][1])))
        except Exception as exc:  # noqa: BLE001 - the discard is the news, not this
            return None, f"; its state could not be saved ({exc})"
        return path, f"; its state before that step (t = {t:.9g} s, inputs set): {path}"


def _call(comp: Component, what: str, t: float, fn, *args) -> None:
    """Call an fmi2 function; on error mark the component failed and raise SimulationError."""
    try:
        fn(*args)
    except FMICallException as exc:
        if exc.status != fmi2Discard:
            comp.failed = True
            raise SimulationError(
                f"{comp.name}: {what} at t = {t:.9g} s: {exc}\nlast log messages:\n"
                f"{comp.log.tail()}"
            ) from exc
        raise _Discarded(comp, what) from exc


class _Discarded(Exception):
    """A call of ``component`` returned fmi2Discard."""

    def __init__(self, component: Component, what: str) -> None:
        super().__init__(f"{component.name}: {what} returned fmi2Discard")
        self.component = component


def _finite(comp: Component, values: dict[str, Scalar], t: float) -> dict[str, Scalar]:
    """Raise SimulationError naming the first non-finite Real output (no silent NaN)."""
    for name, v in values.items():
        if isinstance(v, float) and not math.isfinite(v):
            raise SimulationError(
                f"{comp.name}: output {name} = {v} at t = {t:.9g} s is not finite\n"
                f"last log messages:\n{comp.log.tail()}"
            )
    return values


def _run(
    p: Component,
    c: Component,
    wiring: Wiring,
    options: MasterOptions,
    times: np.ndarray,
    p_rec: list[str],
    c_rec: list[str],
    data: np.ndarray,
) -> tuple[str, float, str, int, Path | None]:
    """The initialisation and the stepping loop; returns (status, last time, message, rows,
    the discarding FMU's saved state or None)."""
    t0, t_end = float(times[0]), float(times[-1])
    p2c = [(x.start, x.end) for x in wiring.plant_to_controller]
    c2p = [(x.start, x.end) for x in wiring.controller_to_plant]
    p_read = list(dict.fromkeys(p_rec + [a for a, _ in p2c]))
    c_read = list(dict.fromkeys(c_rec + [a for a, _ in c2p]))
    assert p.fmu is not None and c.fmu is not None

    for comp, params in ((p, options.plant_parameters), (c, options.controller_parameters)):
        _call(comp, "fmi2SetupExperiment", t0, comp.fmu.setupExperiment, None, t0, t_end)
        if params:
            _call(comp, "setting parameters", t0, comp.set_values, params)
        _call(comp, "fmi2EnterInitializationMode", t0, comp.fmu.enterInitializationMode)
        if comp is c:
            y = _finite(p, p.get_values(p_read), t0)
            _call(c, "setting inputs", t0, c.set_values, {b: y[a] for a, b in p2c})
        _call(comp, "fmi2ExitInitializationMode", t0, comp.fmu.exitInitializationMode)
        comp.mark_initialized()

    y = _finite(p, p.get_values(p_read), t0)
    u = _finite(c, c.get_values(c_read), t0)
    _call(p, "setting inputs", t0, p.set_values, {b: u[a] for a, b in c2p})

    def store(k: int, t: float) -> None:
        row = data[k]
        row["time"] = t
        for n in p_rec:
            row[n] = y[n]
        for n in c_rec:
            row[n] = u[n]

    store(0, t0)
    snapshots = _Snapshots(options.discard_state_dir)
    jacobi = options.scheme == "jacobi"
    try:
        started = time.perf_counter()
        for k in range(len(times) - 1):
            if options.wall_limit is not None and time.perf_counter() - started > options.wall_limit:
                t = float(times[k])
                msg = f"stopped at t = {t:.9g} s of {t_end:.9g} s: the wall-time limit of {options.wall_limit:g} s was reached"
                return "wall-limit", t, msg, k + 1, None
            t, h = float(times[k]), float(times[k + 1] - times[k])
            try:
                _call(c, "setting inputs", t, c.set_values, {b: y[a] for a, b in p2c})
                snapshots.take(c)
                _call(c, "fmi2DoStep", t, c.fmu.doStep, t, h)
                u_next = _finite(c, c.get_values(c_read), t + h)
                if not jacobi:
                    u = u_next
                    _call(p, "setting inputs", t, p.set_values, {b: u[a] for a, b in c2p})
                snapshots.take(p)
                _call(p, "fmi2DoStep", t, p.fmu.doStep, t, h)
            except _Discarded as exc:
                comp = exc.component
                last = t
                try:
                    last = float(comp.fmu.getRealStatus(fmi2LastSuccessfulTime))
                except Exception as exc2:  # noqa: BLE001 - optional in FMI 2.0
                    comp.log.messages.append(f"[master] fmi2GetRealStatus failed: {exc2}")
                rows = k + 1  # row k holds t_k; add a row only if the FMU got past t_k
                if last > t + 1e-12 * max(1.0, abs(t)):
                    y = _finite(p, p.get_values(p_read), last)
                    store(k + 1, last)
                    rows = k + 2
                state_file, saved = snapshots.save(comp, t)
                msg = (
                    f"{comp.name} discarded the step from t = {t:.9g} s (h = {h:.3g} s); "
                    f"fmi2LastSuccessfulTime = {last:.9g} s{saved}; last log messages:\n{comp.log.tail()}"
                )
                return "discarded", last, msg, rows, state_file
            y = _finite(p, p.get_values(p_read), t + h)
            if jacobi:
                u = u_next
                _call(p, "setting inputs", t, p.set_values, {b: u[a] for a, b in c2p})
            store(k + 1, float(times[k + 1]))
            if options.progress is not None:
                options.progress(float(times[k + 1]), t0, t_end)
        return "completed", t_end, "", len(times), None
    finally:
        snapshots.free_all()

