"""An FMU's declared interface: its variables, read from its own modelDescription.xml.

Everything the package wires, sets or records is looked up here by name, so the same code
works with the placeholder FMUs (spacecraft rigid body, PD controller) and the full ones
(target, contact, net, mode parameter ...). Names follow FMI 2.0's structured naming
convention (``sc.q[1]``); :func:`vector_names` expands a base name to its elements.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from fmpy import read_model_description

Scalar = float | int | bool | str
"""A value of a Real, Integer or Boolean FMI variable."""

_INDEX = re.compile(r"^(?P<base>.+)\[(?P<index>\d+)\]$")

SUPPORTED_TYPES = ("Real", "Integer", "Boolean", "Enumeration", "String")


@dataclass(frozen=True)
class Variable:
    """One scalar variable of an FMU (the parts of fmpy's ScalarVariable this package uses)."""

    name: str
    value_reference: int
    type: str
    causality: str
    variability: str
    start: str | None
    unit: str | None
    description: str | None
    min: str | None
    max: str | None


@dataclass(frozen=True)
class FmuInterface:
    """The variables and identity of one co-simulation FMU.

    Attributes:
        path: the .fmu file (or extracted folder) the description was read from.
        model_name: ``modelName`` of the description.
        model_identifier: the co-simulation ``modelIdentifier`` (the shared library's name).
        guid: the description's ``guid``.
        variables: name -> :class:`Variable`, in declaration order.
        default_step_size: DefaultExperiment stepSize in s, or None.
        default_stop_time: DefaultExperiment stopTime in s, or None.
        log_categories: the names the description declares under ``LogCategories``.
    """

    path: Path
    model_name: str
    model_identifier: str
    guid: str
    variables: Mapping[str, Variable]
    default_step_size: float | None
    default_stop_time: float | None
    log_categories: tuple[str, ...] = ()

    @classmethod
    def read(cls, path: str | Path) -> FmuInterface:
        """Read the interface of the FMU at ``path``.

        Raises:
            FileNotFoundError: the file does not exist.
            ValueError: the FMU has no co-simulation interface.
        """
        path = Path(path)
        if not path.exists():
            raise FileNotFoundError(f"fmu: {path} does not exist")
        md = read_model_description(str(path), validate=False)
        if md.coSimulation is None:
            raise ValueError(f"fmu: {path} has no co-simulation interface (FMI 2.0 CS needed)")
        if md.fmiVersion != "2.0":
            raise ValueError(f"fmu: {path} is FMI {md.fmiVersion}; this master drives FMI 2.0")
        variables: dict[str, Variable] = {}
        for v in md.modelVariables:
            variables[v.name] = Variable(
                name=v.name,
                value_reference=int(v.valueReference),
                type=v.type,
                causality=v.causality,
                variability=v.variability,
                start=None if v.start is None else str(v.start),
                unit=v.unit if v.unit is not None else (v.declaredType.unit if v.declaredType else None),
                description=v.description,
                min=None if v.min is None else str(v.min),
                max=None if v.max is None else str(v.max),
            )
        de = md.defaultExperiment
        return cls(
            path=path,
            model_name=md.modelName,
            model_identifier=md.coSimulation.modelIdentifier,
            guid=md.guid,
            variables=variables,
            default_step_size=None if de is None or de.stepSize is None else float(de.stepSize),
            default_stop_time=None if de is None or de.stopTime is None else float(de.stopTime),
            log_categories=tuple(c.name for c in md.logCategories),
        )

    def names(self, causality: str) -> list[str]:
        """Names of the variables of one causality ("input", "output", "parameter", ...)."""
        return [n for n, v in self.variables.items() if v.causality == causality]

    @property
    def inputs(self) -> list[str]:
        """Input variable names, in declaration order."""
        return self.names("input")

    @property
    def outputs(self) -> list[str]:
        """Output variable names, in declaration order."""
        return self.names("output")

    @property
    def parameters(self) -> list[str]:
        """Names of parameters (causality parameter), in declaration order."""
        return self.names("parameter")

    def has(self, name: str, causality: str | None = None) -> bool:
        """True if ``name`` is declared (with the given causality, if one is given)."""
        v = self.variables.get(name)
        return v is not None and (causality is None or v.causality == causality)

    def vector_names(self, base: str, causality: str | None = None) -> list[str]:
        """Element names ``base[1]``, ``base[2]``, ... declared by the FMU, in index order.

        A scalar variable named exactly ``base`` gives ``[base]``; nothing declared gives [].
        """
        found: list[tuple[int, str]] = []
        for name, v in self.variables.items():
            if causality is not None and v.causality != causality:
                continue
            m = _INDEX.match(name)
            if m and m.group("base") == base:
                found.append((int(m.group("index")), name))
        if found:
            return [n for _, n in sorted(found)]
        if self.has(base, causality):
            return [base]
        return []

    def start_value(self, name: str) -> Scalar:
        """The declared start value of ``name``, converted to its Python type.

        Raises:
            KeyError: ``name`` is not declared, or has no start value.
        """
        v = self.variables.get(name)
        if v is None:
            raise KeyError(f"{name}: not declared by {self.model_name}")
        if v.start is None:
            raise KeyError(f"{name}: {self.model_name} declares no start value")
        return convert(v, v.start)

    def start_vector(self, base: str) -> list[Scalar]:
        """Start values of the elements of ``base`` (see :meth:`vector_names`)."""
        names = self.vector_names(base)
        if not names:
            raise KeyError(f"{base}: not declared by {self.model_name}")
        return [self.start_value(n) for n in names]

    def check_settable(self, values: Mapping[str, Scalar]) -> None:
        """Check that every name in ``values`` is a settable parameter of a supported type and
        that every value is finite and within the declared min/max.

        Raises:
            ValueError: naming the first offending variable and the reason.
        """
        for name, value in values.items():
            v = self.variables.get(name)
            if v is None:
                raise ValueError(f"{name}: not declared by {self.model_name}")
            if v.causality not in ("parameter", "input"):
                raise ValueError(
                    f"{name}: causality {v.causality} in {self.model_name}; only parameters "
                    "and inputs can be set"
                )
            if v.variability == "constant":
                raise ValueError(f"{name}: a constant in {self.model_name}")
            if v.type not in SUPPORTED_TYPES:
                raise ValueError(f"{name}: type {v.type} is not supported by this master")
            x = convert(v, value)
            if isinstance(x, str):
                continue  # a String has no range
            if isinstance(x, float) and not math.isfinite(x):
                raise ValueError(f"{name}: value {value!r} is not finite")
            if v.min is not None and float(x) < float(v.min):
                raise ValueError(f"{name}: value {x} is below its minimum {v.min}")
            if v.max is not None and float(x) > float(v.max):
                raise ValueError(f"{name}: value {x} is above its maximum {v.max}")

    def split_declared(
        self, values: Mapping[str, Scalar]
    ) -> tuple[dict[str, Scalar], list[str]]:
        """Split ``values`` into those the FMU declares as parameters and the names it lacks."""
        declared = {k: v for k, v in values.items() if self.has(k, "parameter")}
        missing = [k for k in values if k not in declared]
        return declared, missing


def convert(variable: Variable, value: object) -> Scalar:
    """Convert ``value`` (a number, bool or the string of a start value) to the variable's type.

    Raises:
        ValueError: the value cannot represent the variable's type.
    """
    try:
        if variable.type == "Real":
            return float(value)  # type: ignore[arg-type]
        if variable.type in ("Integer", "Enumeration"):
            if isinstance(value, float) and not value.is_integer():
                raise ValueError("not an integer")
            return int(value)  # type: ignore[call-overload]
        if variable.type == "Boolean":
            if isinstance(value, str):
                low = value.strip().lower()
                if low in ("true", "1"):
                    return True
                if low in ("false", "0"):
                    return False
                raise ValueError("not a boolean literal")
            return bool(value)
        if variable.type == "String":
            if not isinstance(value, str):
                raise ValueError("not a string")
            return value
    except (TypeError, ValueError) as exc:
        raise ValueError(
            f"{variable.name}: value {value!r} is not a valid {variable.type} ({exc})"
        ) from None
    raise ValueError(f"{variable.name}: type {variable.type} is not supported")


def group_by_type(
    interface: FmuInterface, names: Iterable[str]
) -> dict[str, tuple[list[str], list[int]]]:
    """Group variable names by FMI base type: type -> (names, value references).

    Enumerations are grouped with Integer (they are read and written as Integer).
    """
    groups: dict[str, tuple[list[str], list[int]]] = {}
    for name in names:
        v = interface.variables[name]
        kind = "Integer" if v.type == "Enumeration" else v.type
        if kind not in ("Real", "Integer", "Boolean", "String"):
            continue
        ns, vrs = groups.setdefault(kind, ([], []))
        ns.append(name)
        vrs.append(v.value_reference)
    return groups


def parameter_table(interface: FmuInterface, names: Sequence[str] | None = None) -> str:
    """A plain-text table of parameters (name, start, unit, description) for ``--help`` style
    listings."""
    rows = []
    for n in names if names is not None else interface.parameters:
        v = interface.variables[n]
        rows.append(f"{n:32s} {v.start or '':>14s} {v.unit or '':8s} {v.description or ''}")
    return "\n".join(rows)
