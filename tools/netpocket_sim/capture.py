"""One capture run of a scenario, end to end: resolve the scenario against the FMUs, run the
master, compute the metrics (the pipeline shared by the CLI and the sweeps)."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .interface import FmuInterface
from .master import MasterOptions, SimulationResult, simulate
from .outcome import pocket_geometry_for
from .report import TowReference, Windows, attitude_reference_for, run_metrics, tow_reference_for
from .scenarios import Resolved, Scenario, resolve


@dataclass
class CaptureRun:
    """A finished run: the result, its metrics, what of the scenario was applied, the
    position reference (None: the origin) and the attitude reference q_d (None: identity)
    the errors were taken against."""

    scenario: Scenario
    result: SimulationResult
    metrics: dict[str, float | bool | str]
    resolved: Resolved
    reference: TowReference | None
    attitude_reference: np.ndarray | None = None
    wall_time: float = 0.0
    """s of wall time of the co-simulation (loading, initialisation and stepping)."""


def run_capture(
    plant_fmu: str | Path,
    controller_fmu: str | Path,
    scenario: Scenario,
    *,
    stop_time: float | None = None,
    step_size: float | None = None,
    record: Sequence[str] | None = None,
    scheme: str = "gauss-seidel",
    windows: Windows = Windows(),
    wall_limit: float | None = None,
    discard_state_dir: str | Path | None = None,
    progress: Callable[[float, float, float], None] | None = None,
) -> CaptureRun:
    """Run ``scenario`` on the two FMUs and compute the metrics of docs/design/system.md §9: the attitude error
    from the plant's quaternion ``sc.q`` against the controller's q_d, the position error of
    ``sc.r`` against the controller's tow reference (:func:`~.report.tow_reference_for`), and
    the capture outcome against the run's pocket (:func:`~.outcome.pocket_geometry_for`).

    Args:
        stop_time, step_size: s; override the scenario's (which override the plant's defaults).
        record: outputs to record (None: all).
        scheme: the master's coupling scheme.
        wall_limit: s of wall time after which the run stops (metrics of the part run).
        discard_state_dir: where a discarding FMU's serialized state goes (see
            :class:`~.master.MasterOptions`).
        progress: the master's progress callback (:class:`~.master.MasterOptions`).
    """
    plant = FmuInterface.read(plant_fmu)
    controller = FmuInterface.read(controller_fmu)
    resolved = resolve(scenario, plant, controller)
    stop, step = scenario.times(plant)
    options = MasterOptions(
        stop_time=stop if stop_time is None else stop_time,
        step_size=step if step_size is None else step_size,
        plant_parameters=resolved.plant,
        controller_parameters=resolved.controller,
        record=record,
        scheme=scheme,
        wall_limit=wall_limit,
        discard_state_dir=discard_state_dir,
        progress=progress,
    )
    started = time.perf_counter()
    result = simulate(plant_fmu, controller_fmu, options)
    wall = time.perf_counter() - started
    reference = tow_reference_for(controller, resolved.controller)
    q_d = attitude_reference_for(controller, resolved.controller)
    pocket = pocket_geometry_for(plant, resolved.plant)
    values = run_metrics(result.data, windows, q_ref=q_d, r_ref=reference, pocket=pocket)
    return CaptureRun(scenario, result, values, resolved, reference, q_d, wall)
