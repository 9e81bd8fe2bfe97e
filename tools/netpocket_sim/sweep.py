"""Parameter sweeps of a scenario, from a laptop to a Dask cluster.

A sweep is a base scenario plus a list of runs, each a dict of plant and controller parameter
overrides (given as a list, or as the Cartesian product of per-parameter value lists: a grid).
Each run loads the FMUs, runs, computes the metrics and unloads them again in its worker
process (fmpy's parameter-sweep pattern: no FMU instance or library handle crosses processes).

Executors:
- ``"serial"``: in this process, one after the other (the reference for the others);
- ``"local"``: :class:`concurrent.futures.ProcessPoolExecutor`, a fresh process per run
  (``max_tasks_per_child=1``, spawn), so a crashing FMU takes only its own run down;
- ``"dask"``: a :class:`dask.distributed.Client` connected to ``address`` (a scheduler such as
  ``tcp://host:8786``), or to a :class:`~dask.distributed.LocalCluster` for ``"local"``.

A failing run is recorded with its error (``status`` = ``failed``) and the sweep goes on. The
table (one row per run: id, status, error, parameters, metrics) is written as CSV.
"""

from __future__ import annotations

import csv
import itertools
import traceback
import warnings
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from .capture import run_capture
from .interface import FmuInterface
from .scenarios import Scenario, expand_vectors
from .wiring import CONTROLLER, PLANT

EXECUTORS = ("serial", "local", "dask")


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: its id and its parameter overrides (vectors expanded)."""

    run_id: int
    plant: Mapping[str, Any] = field(default_factory=dict)
    controller: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class SweepDefinition:
    """A base scenario and its runs.

    Attributes:
        scenario: the base scenario (its parameters apply to every run, overrides on top).
        runs: the runs.
        stop_time, step_size: s; override the scenario's for every run (None keeps them).
    """

    scenario: Scenario
    runs: tuple[RunSpec, ...]
    stop_time: float | None = None
    step_size: float | None = None


def grid(
    plant: Mapping[str, Sequence[Any]] | None = None,
    controller: Mapping[str, Sequence[Any]] | None = None,
) -> tuple[RunSpec, ...]:
    """The Cartesian product of per-parameter value lists, plant axes first.

    A value that is itself a list sets a vector (``"target.v0": [[0, -0.005, 0], [0, -0.01, 0]]``).

    Raises:
        ValueError: an axis with no values (naming it).
    """
    axes: list[tuple[str, str, Sequence[Any]]] = []
    for where, table in (("plant", plant or {}), ("controller", controller or {})):
        for name, values in table.items():
            if not isinstance(values, (list, tuple)) or len(values) == 0:
                raise ValueError(f"grid: {where}.{name} needs a non-empty list of values")
            axes.append((where, name, values))
    runs = []
    for k, combo in enumerate(itertools.product(*[a[2] for a in axes])):
        p = {n: v for (w, n, _), v in zip(axes, combo) if w == "plant"}
        c = {n: v for (w, n, _), v in zip(axes, combo) if w == "controller"}
        runs.append(RunSpec(k, expand_vectors(p, "plant"), expand_vectors(c, "controller")))
    return tuple(runs)


def runs_from_list(items: Sequence[Mapping[str, Any]]) -> tuple[RunSpec, ...]:
    """Runs from a list of ``{"plant": {...}, "controller": {...}}`` dicts."""
    runs = []
    for k, item in enumerate(items):
        extra = set(item) - {"plant", "controller"}
        if extra:
            raise ValueError(f"runs[{k}]: unknown keys {sorted(extra)} (plant, controller allowed)")
        runs.append(
            RunSpec(
                k,
                expand_vectors(item.get("plant", {}), f"runs[{k}].plant"),
                expand_vectors(item.get("controller", {}), f"runs[{k}].controller"),
            )
        )
    return tuple(runs)


@dataclass(frozen=True)
class _Task:
    """What a worker needs for one run (picklable: paths and plain data only)."""

    plant_fmu: str
    controller_fmu: str
    scenario: Scenario
    spec: RunSpec
    stop_time: float | None
    step_size: float | None
    #: Plant parameters set under the run's own (which win): the element-loop threads when
    #: the runs themselves run side by side.
    plant_defaults: Mapping[str, Any] = field(default_factory=dict)


def _base_row(task: _Task) -> dict[str, Any]:
    row: dict[str, Any] = {"run": task.spec.run_id, "status": "", "error": ""}
    for n, v in task.spec.plant.items():
        row[f"{PLANT}.{n}"] = v
    for n, v in task.spec.controller.items():
        row[f"{CONTROLLER}.{n}"] = v
    return row


def run_task(task: _Task) -> dict[str, Any]:
    """Run one sweep task and return its table row; never raises for a failing run."""
    row = _base_row(task)
    try:
        plant = {**task.plant_defaults, **task.spec.plant}
        scenario = task.scenario.with_parameters(plant, task.spec.controller)
        with warnings.catch_warnings(record=True):
            warnings.simplefilter("always")
            run = run_capture(
                task.plant_fmu,
                task.controller_fmu,
                scenario,
                stop_time=task.stop_time,
                step_size=task.step_size,
            )
        row["status"] = run.result.status
        row["error"] = run.result.message.splitlines()[0] if run.result.message else ""
        row["not_applied"] = " ".join(run.resolved.missing)
        row.update(run.metrics)
    except Exception as exc:  # noqa: BLE001 - the sweep records the failure and goes on
        row["status"] = "failed"
        row["error"] = f"{type(exc).__name__}: {exc}".splitlines()[0]
        row["traceback"] = traceback.format_exc(limit=3).replace("\n", " | ")
    return row


#: The plant's element-loop thread count (results do not depend on it).
THREADS = "solver.threads"


def _tasks(
    defn: SweepDefinition, plant_fmu: str | Path, controller_fmu: str | Path, parallel: bool = False
) -> list[_Task]:
    """The runs as tasks; ``parallel``: the runs go side by side, so each plant instance keeps
    to one thread (``solver.threads`` = 1, where the plant FMU has it and the run does not set
    it), one core per run instead of two threads per run competing for the cores."""
    p, c = str(Path(plant_fmu).resolve()), str(Path(controller_fmu).resolve())
    for f in (p, c):
        if not Path(f).exists():
            raise FileNotFoundError(f"fmu: {f} does not exist")
    defaults: dict[str, Any] = {}
    if parallel:
        if THREADS in FmuInterface.read(p).variables:
            defaults[THREADS] = 1
    return [
        _Task(p, c, defn.scenario, spec, defn.stop_time, defn.step_size, defaults)
        for spec in defn.runs
    ]


def _failed(task: _Task, reason: str) -> dict[str, Any]:
    row = _base_row(task)
    row.update(status="failed", error=reason)
    return row


def _run_local(tasks: list[_Task], workers: int) -> list[dict[str, Any]]:
    rows: dict[int, dict[str, Any]] = {}
    ctx = get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, max_tasks_per_child=1) as pool:
        futures = {pool.submit(run_task, t): t for t in tasks}
        broken: list[_Task] = []
        for fut, task in futures.items():
            try:
                rows[task.spec.run_id] = fut.result()
            except BrokenProcessPool:
                broken.append(task)
            except Exception as exc:  # noqa: BLE001
                rows[task.spec.run_id] = _failed(task, f"{type(exc).__name__}: {exc}")
    # A worker died (a crash inside an FMU): rerun the affected runs one per pool, so the run
    # that crashes is identified and the others still produce their rows.
    for task in broken:
        with ProcessPoolExecutor(max_workers=1, mp_context=ctx, max_tasks_per_child=1) as pool:
            try:
                rows[task.spec.run_id] = pool.submit(run_task, task).result()
            except BrokenProcessPool:
                rows[task.spec.run_id] = _failed(task, "worker process died (crash inside an FMU)")
    return [rows[t.spec.run_id] for t in tasks]


def _run_dask(tasks: list[_Task], address: str, workers: int) -> list[dict[str, Any]]:
    from dask.distributed import Client, LocalCluster

    cluster = None
    if address == "local":
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(address)
    try:
        futures = client.map(run_task, tasks, pure=False)
        rows = []
        for fut, task in zip(futures, tasks):
            try:
                rows.append(fut.result())
            except Exception as exc:  # noqa: BLE001 - a killed worker, a lost connection
                rows.append(_failed(task, f"{type(exc).__name__}: {exc}"))
        return rows
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_sweep(
    definition: SweepDefinition,
    plant_fmu: str | Path,
    controller_fmu: str | Path,
    executor: str = "local",
    address: str | None = None,
    workers: int = 2,
) -> list[dict[str, Any]]:
    """Run every run of ``definition``; rows in run order.

    Args:
        executor: "serial", "local" (process pool) or "dask".
        address: for "dask": a scheduler address, or "local" for a LocalCluster.
        workers: processes of the pool or of the LocalCluster.

    Raises:
        ValueError: a bad executor, address or worker count (naming it).
    """
    if executor not in EXECUTORS:
        raise ValueError(f"executor: must be one of {EXECUTORS}, got {executor!r}")
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers: must be a positive integer, got {workers!r}")
    if executor == "dask" and not address:
        raise ValueError('address: the dask executor needs a scheduler address or "local"')
    tasks = _tasks(definition, plant_fmu, controller_fmu, parallel=executor != "serial")
    if executor == "serial":
        return [run_task(t) for t in tasks]
    if executor == "local":
        return _run_local(tasks, workers)
    assert address is not None
    return _run_dask(tasks, address, workers)


def write_csv(rows: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    """Write the sweep table; columns: run, status, error, then every other key in first-seen
    order (a run missing a metric leaves its cell empty)."""
    cols: list[str] = []
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, restval="")
        w.writeheader()
        for r in rows:
            w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})
    return path


def load_sweep(path: str | Path, scenario: Scenario) -> SweepDefinition:
    """A sweep file (TOML or JSON): ``[grid.plant]`` / ``[grid.controller]`` tables of value
    lists, or a ``runs`` list of ``{plant = {...}, controller = {...}}``; optional
    ``stop_time``, ``step_size`` (s)."""
    import json
    import tomllib

    p = Path(path)
    text = p.read_text()
    data = tomllib.loads(text) if p.suffix == ".toml" else json.loads(text)
    extra = set(data) - {"grid", "runs", "stop_time", "step_size"}
    if extra:
        raise ValueError(f"sweep {p}: unknown keys {sorted(extra)}")
    if ("grid" in data) == ("runs" in data):
        raise ValueError(f"sweep {p}: give exactly one of grid or runs")
    if "grid" in data:
        runs = grid(data["grid"].get("plant"), data["grid"].get("controller"))
    else:
        runs = runs_from_list(data["runs"])
    return SweepDefinition(scenario, runs, data.get("stop_time"), data.get("step_size"))
