"""One FMU instance driven through fmpy's FMU2Slave: load, log capture, typed get/set by name,
and a teardown that always frees the instance and the unpacked folder."""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Mapping, Sequence

from fmpy import calloc, extract, free
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

from .interface import FmuInterface, Scalar, convert, group_by_type

_STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]

#: Log categories a :class:`Component` switches on even without debug logging (when the FMU
#: declares them): the FMI 2.0 standard categories of warnings and discards, whose messages say
#: why (errors and fatal errors are always logged).
REASON_CATEGORIES = ("logStatusWarning", "logStatusDiscard")


class SimulationError(RuntimeError):
    """An FMU returned fmi2Error or fmi2Fatal, or could not be loaded or instantiated; the
    message names the FMU, the call, the time and the FMU's last log messages."""


class LogBook:
    """fmi2 callbacks whose logger keeps every message the FMU sends (status, category, text)."""

    def __init__(self) -> None:
        self.messages: list[str] = []
        self.callbacks = fmi2CallbackFunctions()
        # The ctypes function objects must outlive the instance: keep them on self.
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        self._alloc = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._free = fmi2CallbackFreeMemoryTYPE(free)
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = self._alloc
        self.callbacks.freeMemory = self._free
        self.callbacks.componentEnvironment = None

    def _log(self, env, instance_name, status, category, message) -> None:
        label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
        cat = category.decode(errors="replace") if category else "-"
        text = message.decode(errors="replace") if message else ""
        self.messages.append(f"[{label}] [{cat}] {text}")

    def tail(self, n: int = 8) -> str:
        """The last ``n`` messages, one a line."""
        return "\n".join(self.messages[-n:])


class Component:
    """An instantiated FMU: unpacks the archive, loads the library, instantiates it.

    Use as a context manager; leaving it terminates (when legal) and frees the instance and
    removes the unpacked folder, also when an exception is propagating.
    """

    def __init__(self, interface: FmuInterface, instance_name: str, logging_on: bool = False):
        self.interface = interface
        self.name = instance_name
        self.log = LogBook()
        self._dir: str | None = None
        self.fmu: FMU2Slave | None = None
        self._instantiated = False
        self._initialized = False
        self.failed = False
        self._logging_on = logging_on

    def __enter__(self) -> Component:
        try:
            src = self.interface.path
            if src.is_dir():
                unzip = str(src)
            else:
                self._dir = tempfile.mkdtemp(prefix=f"netpocket_{self.name}_")
                unzip = extract(str(src), self._dir)
            self.fmu = FMU2Slave(
                guid=self.interface.guid,
                unzipDirectory=unzip,
                modelIdentifier=self.interface.model_identifier,
                instanceName=self.name,
            )
            self.fmu.instantiate(callbacks=self.log.callbacks, loggingOn=self._logging_on)
            self._instantiated = True
            if not self._logging_on:
                self._log_reasons()
        except BaseException as exc:
            self.close()
            if isinstance(exc, Exception):
                raise SimulationError(
                    f"{self.name}: cannot load or instantiate {self.interface.path}: {exc}\n"
                    f"log:\n{self.log.tail()}"
                ) from exc
            raise
        return self

    def _log_reasons(self) -> None:
        """Switch on the declared categories of :data:`REASON_CATEGORIES` (fmi2SetDebugLogging)
        when debug logging is off, so that a discard or a warning carries the FMU's own reason
        into the run's message; an FMU that refuses keeps running without them (noted in its
        log book)."""
        wanted = [c for c in REASON_CATEGORIES if c in self.interface.log_categories]
        if not wanted:
            return
        try:
            self.fmu.setDebugLogging(True, wanted)
        except Exception as exc:  # noqa: BLE001 - optional for the run
            self.log.messages.append(f"[master] fmi2SetDebugLogging({wanted}) failed: {exc}")

    def __exit__(self, *exc: object) -> None:
        self.close()

    def mark_initialized(self) -> None:
        """Record that the FMU left initialisation mode (terminate is then legal)."""
        self._initialized = True

    def close(self) -> None:
        """Terminate (if initialised and not failed), free the instance, unload the library
        and delete the unpacked folder. Safe to call twice."""
        fmu, self.fmu = self.fmu, None
        try:
            if fmu is not None and self._instantiated:
                if self._initialized and not self.failed:
                    try:
                        fmu.terminate()
                    except Exception as exc:  # noqa: BLE001 - teardown must go on
                        self.log.messages.append(f"[master] terminate failed: {exc}")
                fmu.freeInstance()  # also unloads the shared library
            elif fmu is not None:
                fmu.freeLibrary()
        finally:
            self._instantiated = False
            if self._dir is not None:
                shutil.rmtree(self._dir, ignore_errors=True)
                self._dir = None

    # -- typed access by name --------------------------------------------------------------

    def _require(self) -> FMU2Slave:
        if self.fmu is None:
            raise RuntimeError(f"{self.name}: not instantiated")
        return self.fmu

    def set_values(self, values: Mapping[str, Scalar]) -> None:
        """Set variables by name (batched per type)."""
        fmu = self._require()
        iface = self.interface
        groups = group_by_type(iface, values.keys())
        try:
            for kind, (names, vrs) in groups.items():
                vals = [convert(iface.variables[n], values[n]) for n in names]
                if kind == "Real":
                    fmu.setReal(vrs, vals)
                elif kind == "Integer":
                    fmu.setInteger(vrs, vals)
                elif kind == "String":
                    fmu.setString(vrs, vals)
                else:
                    fmu.setBoolean(vrs, vals)
        except FMICallException as exc:
            self.failed = self.failed or exc.status >= 3  # after fmi2Error only free is legal
            raise

    def get_values(self, names: Sequence[str]) -> dict[str, Scalar]:
        """Get variables by name (batched per type)."""
        fmu = self._require()
        out: dict[str, Scalar] = {}
        try:
            for kind, (ns, vrs) in group_by_type(self.interface, names).items():
                if kind == "Real":
                    vals = fmu.getReal(vrs)
                elif kind == "Integer":
                    vals = fmu.getInteger(vrs)
                elif kind == "String":
                    vals = [x.decode() if isinstance(x, bytes) else x for x in fmu.getString(vrs)]
                else:
                    vals = [bool(x) for x in fmu.getBoolean(vrs)]
                out.update(zip(ns, vals))
        except FMICallException as exc:
            self.failed = self.failed or exc.status >= 3
            raise
        return out

