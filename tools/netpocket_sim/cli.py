"""Command line: ``netpocket-sim {capture,sweep,ssp,convergence,vtkplot,scenarios} ...`` (the
same as ``python -m netpocket_sim ...``).

- ``capture --scenario escape --out out/``: run a scenario end to end; writes
  ``out/<scenario>.csv`` (every recorded output), ``out/<scenario>_*.png`` (figures),
  ``out/metrics.md`` (the metrics table, the run status and its wall time) and prints the
  table. ``--wall-limit S`` stops the run after S s of wall time and writes what was reached
  (exit code 3). ``--scenario quick`` is the 1.5 s check with a contact and a tow.
- ``sweep --scenario escape --grid NetPocket.target.v0[2]=-0.005,-0.01 --out out/``: a
  parameter sweep (``--executor serial|local|dask``, ``--address local|tcp://...``); writes
  ``out/sweep_<scenario>.csv``.
- ``ssp --scenario escape --out out/ [--run]``: writes ``out/<scenario>.ssp`` and, with
  ``--run``, runs it with this package's master and with fmpy's SSP runner.
- ``convergence --scenario escape --mesh 2 1 0.5 --out docs/``: the scenario at each net
  element size (m), one run after the other; writes ``docs/convergence_<scenario>.md`` (per
  mesh the outcome and wall time, and each mesh's agreement with the next finer one) and
  ``docs/img/convergence_<scenario>.png`` (contact force and target depth of every mesh),
  both rewritten after each run.
- ``vtkplot out/vtk/capture.pvd out/capture.png --time 9 --time 20``: frames of the plant's
  ParaView series drawn with matplotlib (:mod:`.vtkplot`).
- ``reliability --out docs/``: the FMI reliability suite on both FMUs (random call sequences
  judged against the FMI 2.0 state machine, bad values per variable, hostile probes,
  load/unload cycles, determinism), each batch in a subprocess; writes
  ``docs/fmi_reliability_run.md`` (``tools/netpocket_sim/reliability_run.py``).
- ``scenarios``: list the built-in scenarios.

``capture`` also writes ``out/metrics.json`` (the same metrics, the capture outcome and its
verdict included; docs/outcome.md).
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .component import SimulationError
from .progress import TerminalProgress
from .wiring import CONTROLLER, PLANT


def _fmus(fmu_dir: str) -> tuple[Path, Path]:
    d = Path(fmu_dir)
    p, c = d / f"{PLANT}.fmu", d / f"{CONTROLLER}.fmu"
    for f in (p, c):
        if not f.is_file():
            raise FileNotFoundError(f"--fmu-dir: {f} is missing (build them: cargo run -p netpocket-tools --release --bin pack)")
    return p, c


def write_data_csv(data: np.ndarray, path: Path) -> Path:
    """Write a recorded run as CSV (header: the column names; floats with 17 digits)."""
    names = list(data.dtype.names or ())
    cols = [data[n].astype(float) if data[n].dtype != np.bool_ else data[n].astype(int) for n in names]
    table = np.column_stack(cols) if cols else np.zeros((0, 0))
    np.savetxt(path, table, delimiter=",", header=",".join(names), comments="", fmt="%.17g")
    return path


def _parse_value(text: str) -> float | int | bool:
    low = text.strip().lower()
    if low in ("true", "false"):
        return low == "true"
    try:
        return int(text)
    except ValueError:
        return float(text)


def _cmd_capture(a: argparse.Namespace) -> int:
    from .capture import run_capture
    from .plots import plot_run
    from .report import metrics_json, metrics_markdown
    from .scenarios import load_scenario

    plant, ctl = _fmus(a.fmu_dir)
    scenario = load_scenario(a.scenario)
    progress = TerminalProgress.for_terminal(scenario.name)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            run = run_capture(
                plant,
                ctl,
                scenario,
                stop_time=a.stop_time,
                step_size=a.step_size,
                scheme=a.scheme,
                wall_limit=a.wall_limit,
                discard_state_dir=a.out,
                progress=progress,
            )
        finally:
            if progress is not None:
                progress.close()
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    for u in run.result.unwired:
        print(f"note: {u}", file=sys.stderr)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    write_data_csv(run.result.data, out / f"{scenario.name}.csv")
    figures = plot_run(run.result.data, out, scenario.name, run.reference, run.attitude_reference)
    title = f"{scenario.name}: {scenario.description}"
    table = metrics_markdown(run.metrics, title)
    status = f"\nrun status: {run.result.status} at t = {run.result.last_time:.6g} s\n"
    if run.result.message:
        status += f"\n{run.result.message}\n"
    if run.resolved.missing:
        status += f"\nnot applied (not declared by the FMUs): {', '.join(run.resolved.missing)}\n"
    if scenario.expected:
        status += "\npaper's bounds: " + ", ".join(f"{k} = {v:g}" for k, v in scenario.expected.items()) + "\n"
    status += f"\nwall time of the run: {run.wall_time:.1f} s\n"
    (out / "metrics.md").write_text(table + status)
    (out / "metrics.json").write_text(
        metrics_json(
            run.metrics,
            scenario=scenario.name,
            status=run.result.status,
            last_time_s=run.result.last_time,
            wall_time_s=run.wall_time,
            message=run.result.message,
        )
    )
    print(table + status)
    print(f"wrote {out / (scenario.name + '.csv')}, {out / 'metrics.md'}, {out / 'metrics.json'}, {len(figures)} figures")
    return 0 if run.result.status == "completed" else 3


def _cmd_sweep(a: argparse.Namespace) -> int:
    from .scenarios import load_scenario
    from .sweep import SweepDefinition, grid, load_sweep, run_sweep, write_csv

    plant, ctl = _fmus(a.fmu_dir)
    scenario = load_scenario(a.scenario)
    if a.sweep_file:
        defn = load_sweep(a.sweep_file, scenario)
    else:
        if not a.grid:
            raise ValueError("sweep: give --sweep-file or at least one --grid COMPONENT.NAME=v1,v2,...")
        axes: dict[str, dict[str, list]] = {"plant": {}, "controller": {}}
        for item in a.grid:
            name, _, values = item.partition("=")
            comp, _, var = name.partition(".")
            key = {PLANT: "plant", CONTROLLER: "controller"}.get(comp)
            if key is None or not var or not values:
                raise ValueError(f"--grid {item!r}: expected {PLANT}.<name>=v1,v2 or {CONTROLLER}.<name>=v1,v2")
            axes[key][var] = [_parse_value(v) for v in values.split(",")]
        defn = SweepDefinition(scenario, grid(axes["plant"], axes["controller"]))
    if a.stop_time is not None or a.step_size is not None:
        defn = SweepDefinition(defn.scenario, defn.runs, a.stop_time or defn.stop_time, a.step_size or defn.step_size)
    rows = run_sweep(defn, plant, ctl, executor=a.executor, address=a.address, workers=a.workers)
    path = write_csv(rows, Path(a.out) / f"sweep_{scenario.name}.csv")
    failed = sum(r["status"] == "failed" for r in rows)
    print(f"{len(rows)} runs, {failed} failed; wrote {path}")
    return 0 if failed == 0 else 3


def _cmd_ssp(a: argparse.Namespace) -> int:
    from .interface import FmuInterface
    from .scenarios import load_scenario, resolve
    from .ssp import run_ssp, run_with_fmpy, write_ssp

    plant, ctl = _fmus(a.fmu_dir)
    scenario = load_scenario(a.scenario)
    pi, ci = FmuInterface.read(plant), FmuInterface.read(ctl)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = resolve(scenario, pi, ci)
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    stop, step = scenario.times(pi)
    stop = a.stop_time or stop
    step = a.step_size or step
    path = write_ssp(Path(a.out) / f"{scenario.name}.ssp", plant, ctl, res.plant, res.controller, scenario.name, stop)
    print(f"wrote {path} (validated against the SSP 1.0 schema)")
    if a.run:
        r = run_ssp(path, step, stop)
        print(f"this package's master: {r.status} at t = {r.last_time:.6g} s, {len(r.data)} rows")
        try:
            d = run_with_fmpy(path, step, stop)
            print(f"fmpy.ssp simulate_ssp: {len(d)} rows")
        except Exception as exc:  # noqa: BLE001 - report why fmpy's runner fails
            print(f"fmpy.ssp simulate_ssp failed: {type(exc).__name__}: {exc}")
    return 0


def _cmd_convergence(a: argparse.Namespace) -> int:
    from .convergence import mesh_for, run_convergence, write_convergence
    from .scenarios import load_scenario

    for size in a.mesh:
        mesh_for(size)  # bad sizes fail before any run
    plant, ctl = _fmus(a.fmu_dir)
    scenario = load_scenario(a.scenario)
    command = "netpocket-sim convergence " + " ".join(
        [f"--scenario {a.scenario}", "--mesh " + " ".join(f"{s:g}" for s in a.mesh)]
        + ([f"--stop-time {a.stop_time:g}"] if a.stop_time is not None else [])
        + ([f"--step-size {a.step_size:g}"] if a.step_size is not None else [])
    )
    written: list = []

    def write(runs) -> None:
        written[:] = write_convergence(a.out, scenario.name, scenario.description, runs, command)

    def keep(mesh, data) -> None:
        if a.keep_data:
            Path(a.keep_data).mkdir(parents=True, exist_ok=True)
            write_data_csv(data, Path(a.keep_data) / f"{scenario.name}_{mesh.size:g}m.csv")

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        runs = run_convergence(
            plant, ctl, scenario, a.mesh, stop_time=a.stop_time, step_size=a.step_size,
            scheme=a.scheme, wall_limit=a.wall_limit, after_each=write, keep_data=keep,
            run_progress=TerminalProgress.for_terminal,
        )
    for message in sorted({str(w.message) for w in caught}):
        print(f"warning: {message}", file=sys.stderr)
    print(Path(written[0]).read_text())
    print(f"wrote {written[0]}, {written[1]}")
    return 0 if all(r.completed for r in runs) else 3


def _cmd_reliability(a: argparse.Namespace) -> int:
    import datetime
    import subprocess
    import time

    from .reliability_run import SuiteOptions, report_markdown, run_suite

    o = SuiteOptions(Path(a.fmu_dir), profile=a.profile, seed=a.seed, timeout=a.timeout,
                     bad_values=not a.no_bad_values, nice=a.nice)
    o.sequences = {"AttitudeController": a.controller_sequences, "NetPocket": a.plant_sequences}
    o.cycles = {"AttitudeController": a.cycles, "NetPocket": a.cycles}
    t0 = time.perf_counter()
    figures = run_suite(o, log=lambda m: print(m, flush=True))

    def git(*args: str) -> str:
        return subprocess.run(["git", *args], capture_output=True, text=True).stdout.strip()

    dirty = " (with uncommitted changes)" if git("status", "--porcelain", "--untracked-files=no") else ""
    command = (f"python -m netpocket_sim reliability --controller-sequences {a.controller_sequences} "
               f"--plant-sequences {a.plant_sequences} --cycles {a.cycles} --profile {a.profile} --seed {a.seed}"
               + (" --no-bad-values" if a.no_bad_values else ""))
    figures.update(date=datetime.date.today().isoformat(), commit=git("rev-parse", "--short", "HEAD") + dirty,
                   command=command, wall_s=time.perf_counter() - t0, nice=a.nice)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    text = report_markdown(figures)
    (out / "fmi_reliability_run.md").write_text(text)
    print(text)
    print(f"wrote {out / 'fmi_reliability_run.md'}")
    bad = sum(len(s["hangs"]) + len(s["crashes"]) + s["findings"].get("accepted_illegal", 0)
              for s in figures["sequences"].values())
    return 0 if bad == 0 else 3


def _cmd_scenarios(a: argparse.Namespace) -> int:
    from .scenarios import list_scenarios, load_scenario

    for name in list_scenarios():
        s = load_scenario(name)
        print(f"{name:12s} {s.description}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (one sub-command per job)."""
    ap = argparse.ArgumentParser(prog="netpocket-sim", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)

    def common(p: argparse.ArgumentParser, out: str = "out") -> None:
        p.add_argument("--scenario", default="escape", help="built-in name or a .toml/.json file (default escape)")
        p.add_argument("--fmu-dir", default="dist", help="folder with NetPocket.fmu and AttitudeController.fmu")
        p.add_argument("--out", default=out, help=f"output folder (default {out})")
        p.add_argument("--stop-time", type=float, default=None, help="s (default: the scenario's)")
        p.add_argument("--step-size", type=float, default=None, help="communication step, s")

    p = sub.add_parser("capture", help="run a scenario end to end")
    common(p)
    p.add_argument("--scheme", default="gauss-seidel", choices=["gauss-seidel", "jacobi"])
    p.add_argument(
        "--wall-limit", type=float, default=None,
        help="s of wall time after which the run stops and what was reached is written (exit code 3)",
    )
    p.set_defaults(func=_cmd_capture)
    p = sub.add_parser("sweep", help="parameter sweep of a scenario")
    common(p)
    p.add_argument("--grid", action="append", default=[], help="COMPONENT.NAME=v1,v2,... (repeatable)")
    p.add_argument("--sweep-file", default=None, help="a .toml/.json sweep file (grid or runs)")
    p.add_argument("--executor", default="local", choices=["serial", "local", "dask"])
    p.add_argument("--address", default=None, help='dask scheduler address, or "local"')
    p.add_argument("--workers", type=int, default=2)
    p.set_defaults(func=_cmd_sweep)
    p = sub.add_parser("ssp", help="write (and optionally run) the SSP file of a scenario")
    common(p)
    p.add_argument("--run", action="store_true", help="also run it (this master and fmpy's runner)")
    p.set_defaults(func=_cmd_ssp)
    p = sub.add_parser("convergence", help="mesh-convergence study of a scenario")
    common(p, out="docs")
    p.add_argument(
        "--mesh", type=float, nargs="+", default=[2.0, 1.0, 0.5],
        help="net element sizes, m (default 2 1 0.5); run coarse to fine",
    )
    p.add_argument("--scheme", default="gauss-seidel", choices=["gauss-seidel", "jacobi"])
    p.add_argument("--wall-limit", type=float, default=None, help="s of wall time per run")
    p.add_argument(
        "--keep-data", default=None, metavar="DIR",
        help="also write each mesh's recorded signals to DIR/<scenario>_<h>m.csv",
    )
    p.set_defaults(func=_cmd_convergence)
    from . import vtkplot

    p = sub.add_parser("vtkplot", help="render frames of the plant's ParaView series (PNG)")
    vtkplot.add_arguments(p)
    p.set_defaults(func=vtkplot.run)
    p = sub.add_parser("reliability", help="the FMI reliability suite (long version), report in docs/")
    p.add_argument("--fmu-dir", default="dist", help="folder with NetPocket.fmu and AttitudeController.fmu")
    p.add_argument("--out", default="docs", help="folder of fmi_reliability_run.md (default docs)")
    p.add_argument("--controller-sequences", type=int, default=47_500, help="random sequences on the controller (2 ms each)")
    p.add_argument("--plant-sequences", type=int, default=2_500, help="random sequences on the plant (about 90 ms each)")
    p.add_argument("--profile", default="standard", choices=["standard", "hostile"],
                   help="hostile: also bad values, huge steps and start times inside the sequences")
    p.add_argument("--seed", type=int, default=0, help="first seed (sequences use seed, seed+1, ...)")
    p.add_argument("--timeout", type=float, default=60.0, help="s without progress that count as a hang")
    p.add_argument("--cycles", type=int, default=1000, help="load/unload cycles per FMU")
    p.add_argument("--no-bad-values", action="store_true", help="skip the bad values per variable")
    p.add_argument("--nice", type=int, default=19, help="niceness of the worker processes (default 19)")
    p.set_defaults(func=_cmd_reliability)
    p = sub.add_parser("scenarios", help="list the built-in scenarios")
    p.set_defaults(func=_cmd_scenarios)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code (2 bad input, 3 a run failed or was discarded)."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (ValueError, FileNotFoundError, KeyError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except SimulationError as exc:
        print(f"simulation failed: {exc}", file=sys.stderr)
        return 3
