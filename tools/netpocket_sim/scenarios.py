"""Capture scenarios as data: parameter dicts for the plant and the controller.

The built-in scenarios are TOML files in ``tools/scenarios/`` (one source of truth; JSON with
the same keys works too): the paper's ``escape`` (target.v0 = (0, -0.005, 0) m/s) and ``spin``
(target.w0 = (0, 2, 0) deg/s in rad/s), and the "beyond the paper" ones of docs/design/system.md §8
(``tumble``, ``escape_spin``, ``heavy``, ``box``, ``cylinder``) plus ``escape_smc`` (the
paper's SMC baseline). A file holds::

    name = "escape"
    description = "..."
    stop_time = 20.0          # s, optional (else the plant's DefaultExperiment)
    step_size = 0.01          # s, optional (else the plant's DefaultExperiment, else 0.01)
    [plant]                   # plant parameter -> value; a list v sets name[1..len(v)]
    "target.v0" = [0.0, -0.005, 0.0]
    [controller]              # controller parameter -> value
    mode = 5
    [expected]                # the paper's bounds, for reports (free-form numbers)

A scenario is applied only for the variables an FMU declares: :func:`resolve` returns the
declared ones and warns once (one warning listing every missing name) about the rest.
"""

from __future__ import annotations

import json
import math
import tomllib
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from .interface import FmuInterface, Scalar

DEFAULT_STEP_SIZE = 0.01
"""Communication step (s) when neither the scenario nor the plant's DefaultExperiment gives one."""
DEFAULT_STOP_TIME = 20.0
"""Stop time (s) when neither the scenario nor the plant gives one: 10 s capture + 10 s tow."""


class ScenarioWarning(UserWarning):
    """A scenario names variables that an FMU does not declare (they are not applied)."""


@dataclass(frozen=True)
class Scenario:
    """One capture scenario.

    Attributes:
        name: short name (file stem).
        description: one line.
        plant: plant parameter name -> value (scalar names, vectors already expanded).
        controller: controller parameter name -> value.
        stop_time: s, or None for the plant's default.
        step_size: communication step, s, or None for the plant's default.
        expected: the paper's bounds for reports (name -> number).
    """

    name: str
    description: str = ""
    plant: Mapping[str, Scalar] = field(default_factory=dict)
    controller: Mapping[str, Scalar] = field(default_factory=dict)
    stop_time: float | None = None
    step_size: float | None = None
    expected: Mapping[str, float] = field(default_factory=dict)

    def with_parameters(
        self,
        plant: Mapping[str, Any] | None = None,
        controller: Mapping[str, Any] | None = None,
        name: str | None = None,
    ) -> Scenario:
        """A copy with extra (overriding) parameters; vector values are expanded."""
        p = dict(self.plant)
        p.update(expand_vectors(plant or {}, "plant"))
        c = dict(self.controller)
        c.update(expand_vectors(controller or {}, "controller"))
        return replace(self, plant=p, controller=c, name=name or self.name)

    def times(self, plant: FmuInterface | None = None) -> tuple[float, float]:
        """(stop_time, step_size) in s: the scenario's, else the plant's DefaultExperiment,
        else :data:`DEFAULT_STOP_TIME` / :data:`DEFAULT_STEP_SIZE`."""
        stop = self.stop_time
        if stop is None and plant is not None:
            stop = plant.default_stop_time
        step = self.step_size
        if step is None and plant is not None:
            step = plant.default_step_size
        return (
            float(stop if stop is not None else DEFAULT_STOP_TIME),
            float(step if step is not None else DEFAULT_STEP_SIZE),
        )


def scenario_dir() -> Path:
    """The folder of the built-in scenario files (``tools/scenarios``)."""
    return Path(__file__).resolve().parent.parent / "scenarios"


def list_scenarios(directory: Path | None = None) -> list[str]:
    """Names of the scenario files (TOML or JSON) in ``directory`` (default: built-ins)."""
    d = directory or scenario_dir()
    return sorted({p.stem for p in d.iterdir() if p.suffix in (".toml", ".json")})


def expand_vectors(values: Mapping[str, Any], where: str) -> dict[str, Scalar]:
    """Expand ``{"x": [a, b, c]}`` into ``{"x[1]": a, "x[2]": b, "x[3]": c}``; check values.

    Raises:
        ValueError: a value is not a finite number, a bool, a string or a list of them
            (naming it).
    """
    out: dict[str, Scalar] = {}

    def check(name: str, v: Any) -> Scalar:
        if isinstance(v, (bool, str)):
            return v
        if isinstance(v, (int, float)):
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError(f"{where}.{name}: value {v} is not finite")
            return v
        raise ValueError(f"{where}.{name}: value {v!r} is not a number, a boolean or a string")

    for name, v in values.items():
        if isinstance(v, (list, tuple)):
            if not v:
                raise ValueError(f"{where}.{name}: empty list")
            for i, x in enumerate(v, start=1):
                out[f"{name}[{i}]"] = check(f"{name}[{i}]", x)
        else:
            out[name] = check(name, v)
    return out


def parse_scenario(data: Mapping[str, Any], default_name: str) -> Scenario:
    """Build a :class:`Scenario` from a parsed TOML/JSON table.

    Raises:
        ValueError: an unknown key, or a bad value (naming it and the reason).
    """
    known = {"name", "description", "plant", "controller", "stop_time", "step_size", "expected"}
    extra = set(data) - known
    if extra:
        raise ValueError(f"scenario {default_name}: unknown keys {sorted(extra)}")
    for key in ("stop_time", "step_size"):
        v = data.get(key)
        if v is not None and (
            isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0
        ):
            raise ValueError(f"scenario {default_name}: {key} must be a positive number of s, got {v!r}")
    for key in ("plant", "controller", "expected"):
        if not isinstance(data.get(key, {}), Mapping):
            raise ValueError(f"scenario {default_name}: [{key}] must be a table")
    return Scenario(
        name=str(data.get("name", default_name)),
        description=str(data.get("description", "")),
        plant=expand_vectors(data.get("plant", {}), "plant"),
        controller=expand_vectors(data.get("controller", {}), "controller"),
        stop_time=None if data.get("stop_time") is None else float(data["stop_time"]),
        step_size=None if data.get("step_size") is None else float(data["step_size"]),
        expected={k: float(v) for k, v in data.get("expected", {}).items()},
    )


def load_scenario(name_or_path: str | Path, directory: Path | None = None) -> Scenario:
    """Load a scenario by built-in name (``"escape"``) or from a .toml/.json file path.

    Raises:
        ValueError: unknown name (listing the known ones) or a malformed file.
    """
    p = Path(name_or_path)
    if p.suffix not in (".toml", ".json"):
        d = directory or scenario_dir()
        for suffix in (".toml", ".json"):
            if (d / f"{p.name}{suffix}").is_file():
                p = d / f"{p.name}{suffix}"
                break
        else:
            raise ValueError(
                f"scenario: no scenario named {name_or_path!r}; known: {', '.join(list_scenarios(d))}"
            )
    if not p.is_file():
        raise ValueError(f"scenario: file {p} does not exist")
    try:
        if p.suffix == ".toml":
            data = tomllib.loads(p.read_text())
        else:
            data = json.loads(p.read_text())
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"scenario: cannot parse {p}: {exc}") from None
    if not isinstance(data, Mapping):
        raise ValueError(f"scenario: {p} must hold a table")
    return parse_scenario(data, p.stem)


@dataclass(frozen=True)
class Resolved:
    """The part of a scenario two given FMUs declare.

    Attributes:
        plant: declared plant parameters -> value.
        controller: declared controller parameters -> value.
        missing: "<component>.<name>" of every scenario variable that was not applied.
    """

    plant: dict[str, Scalar]
    controller: dict[str, Scalar]
    missing: tuple[str, ...]


def resolve(scenario: Scenario, plant: FmuInterface, controller: FmuInterface) -> Resolved:
    """Keep the scenario's parameters each FMU declares; warn once about the others.

    The warning (a :class:`ScenarioWarning`) lists every missing name in one message, so a
    run warns once however many names are missing.
    """
    p, p_missing = plant.split_declared(scenario.plant)
    c, c_missing = controller.split_declared(scenario.controller)
    missing = tuple([f"{plant.model_name}.{n}" for n in p_missing] + [f"{controller.model_name}.{n}" for n in c_missing])
    if missing:
        warnings.warn(
            f"scenario {scenario.name}: not applied (the FMUs do not declare them as "
            f"parameters): {', '.join(missing)}",
            ScenarioWarning,
            stacklevel=2,
        )
    return Resolved(p, c, missing)
