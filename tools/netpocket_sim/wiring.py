"""The connections between the plant (NetPocket) and the AttitudeController (docs/design/system.md §7).

plant ``sc.q`` -> controller ``q``, ``sc.w`` -> ``w``, ``sc.r`` -> ``r``, ``sc.v`` -> ``v``,
plant ``contact.torque_est`` -> controller ``torque_est``; controller ``torque`` -> plant
``torque`` and ``force`` -> ``force``. Only element pairs that both FMUs declare (an output on
the source, an input on the destination, same type) are wired; the rest is reported.
"""

from __future__ import annotations

from dataclasses import dataclass

from .interface import FmuInterface

PLANT = "NetPocket"
"""Component name of the plant in the master's records and in the SSP file."""
CONTROLLER = "AttitudeController"
"""Component name of the controller."""

PLANT_TO_CONTROLLER: tuple[tuple[str, str], ...] = (
    ("sc.q", "q"),
    ("sc.w", "w"),
    ("sc.r", "r"),
    ("sc.v", "v"),
    ("contact.torque_est", "torque_est"),
)
"""(plant output base name, controller input base name), docs/design/system.md §7."""

CONTROLLER_TO_PLANT: tuple[tuple[str, str], ...] = (
    ("torque", "torque"),
    ("force", "force"),
)
"""(controller output base name, plant input base name), docs/design/system.md §7."""


@dataclass(frozen=True)
class Connection:
    """One scalar connection: ``start_element.start`` (an output) feeds ``end_element.end``."""

    start_element: str
    start: str
    end_element: str
    end: str


@dataclass(frozen=True)
class Wiring:
    """The wired connections and what could not be wired (with the reason)."""

    plant_to_controller: tuple[Connection, ...]
    controller_to_plant: tuple[Connection, ...]
    unwired: tuple[str, ...]

    @property
    def all(self) -> tuple[Connection, ...]:
        """Every connection, plant to controller first."""
        return self.plant_to_controller + self.controller_to_plant


def _pairs(
    src: FmuInterface,
    src_name: str,
    dst: FmuInterface,
    dst_name: str,
    pairs: tuple[tuple[str, str], ...],
) -> tuple[list[Connection], list[str]]:
    wired: list[Connection] = []
    unwired: list[str] = []
    for a, b in pairs:
        outs = src.vector_names(a, "output")
        ins = dst.vector_names(b, "input")
        if not outs and not ins:
            continue
        if not outs:
            unwired.append(f"{dst_name}.{b}: {src_name} declares no output {a}; input keeps its start")
            continue
        if not ins:
            unwired.append(f"{src_name}.{a}: {dst_name} declares no input {b}; output is only recorded")
            continue
        if len(outs) != len(ins):
            raise ValueError(
                f"{src_name}.{a} has {len(outs)} elements but {dst_name}.{b} has {len(ins)}"
            )
        for o, i in zip(outs, ins):
            to, ti = src.variables[o].type, dst.variables[i].type
            if to != ti:
                raise ValueError(f"{src_name}.{o} is {to} but {dst_name}.{i} is {ti}")
            wired.append(Connection(src_name, o, dst_name, i))
    return wired, unwired


def system_wiring(plant: FmuInterface, controller: FmuInterface) -> Wiring:
    """The connections of docs/design/system.md §7 that both FMUs declare.

    Raises:
        ValueError: a pair exists on both sides with different sizes or types.
    """
    p2c, u1 = _pairs(plant, PLANT, controller, CONTROLLER, PLANT_TO_CONTROLLER)
    c2p, u2 = _pairs(controller, CONTROLLER, plant, PLANT, CONTROLLER_TO_PLANT)
    if not p2c or not c2p:
        raise ValueError(
            "wiring: the FMUs share no connection of docs/design/system.md §7 in one direction "
            f"(plant->controller {len(p2c)}, controller->plant {len(c2p)})"
        )
    return Wiring(tuple(p2c), tuple(c2p), tuple(u1 + u2))
