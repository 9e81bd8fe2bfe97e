"""Mesh-convergence study of a scenario: the same run at several net element sizes, its capture
outcome per mesh and whether each mesh agrees with the next finer one.

An element size h (m) sets ``net.n_around`` = ceil(a / h) elements around a module of width
a = ``ring.side`` (5.78 m) and ``net.n_along`` = ceil(L / h) along its length L =
``rod.length`` (12 m), overriding the scenario's; the pocket has one module per rod (8), so
8 n_around n_along elements. The runs go one after the other through
:func:`~.capture.run_capture`.

Agreement of a mesh with the next finer one (the finer run is the reference): the same
verdict, first contacts within :data:`FIRST_CONTACT_TOL_S`, and the tow's largest net-target
force and the end depth each within :data:`RELATIVE_TOL` of the finer run's; both runs must
have completed.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .outcome import PocketGeometry, pocket_coordinates
from .scenarios import Scenario

FIRST_CONTACT_TOL_S = 0.25
"""Agreement: the first net-target contacts of two meshes differ by at most this, s."""
RELATIVE_TOL = 0.20
"""Agreement: the tow's largest net-target force and the end depth of a mesh lie within this
fraction of the next finer mesh's."""


@dataclass(frozen=True)
class Mesh:
    """One net resolution: element size (m) and the element counts per module."""

    size: float
    n_around: int
    n_along: int
    n_modules: int = 8

    @property
    def elements(self) -> int:
        """Elements of the whole pocket: n_modules n_around n_along."""
        return self.n_modules * self.n_around * self.n_along

    @property
    def label(self) -> str:
        return f"{self.size:g} m"


def mesh_for(size: float, pocket: PocketGeometry | None = None) -> Mesh:
    """The mesh of element size ``size`` (m): n_around = ceil(ring side / size - 1e-9),
    n_along = ceil(rod length / size - 1e-9) (the 1e-9 keeps an exact division from rounding
    up).

    Raises:
        ValueError: ``size`` is not a positive finite number.
    """
    if not (math.isfinite(size) and size > 0):
        raise ValueError(f"--mesh: element size must be a positive number of m, got {size}")
    pocket = pocket or PocketGeometry()
    return Mesh(
        size=float(size),
        n_around=math.ceil(pocket.ring_side / size - 1e-9),
        n_along=math.ceil(pocket.rod_length / size - 1e-9),
        n_modules=pocket.n_rods,
    )


@dataclass
class MeshRun:
    """One mesh's run: status, wall time, metrics (with the outcome) and the histories the
    figure overlays (contact force and target depth; None if not recorded)."""

    mesh: Mesh
    status: str
    wall_time: float
    metrics: Mapping[str, float | bool | str] = field(default_factory=dict)
    time: np.ndarray | None = None
    force: np.ndarray | None = None
    depth: np.ndarray | None = None
    message: str = ""

    @property
    def completed(self) -> bool:
        return self.status == "completed"

    def value(self, *keys: str) -> float | bool | str | None:
        """The first of ``keys`` the metrics hold, else None."""
        for k in keys:
            if k in self.metrics:
                return self.metrics[k]
        return None


# The table's quantities: (heading, metric keys in order of preference, format).
COLUMNS: tuple[tuple[str, tuple[str, ...], str], ...] = (
    ("verdict", ("verdict",), "s"),
    ("first contact (s)", ("closure_first_contact_s", "first_contact_s"), ".3f"),
    ("closure peak force (N)", ("closure_force_peak_N",), ".4g"),
    ("tow contact-force max (N)", ("tow_net_force_peak_N", "tow_force_max_N"), ".4g"),
    ("tow contact fraction", ("tow_contact_fraction",), ".3f"),
    ("dy ratio", ("tow_dy_ratio",), ".4f"),
    ("end depth (m)", ("end_depth_m",), ".4f"),
    ("face force max (N)", ("face_force_peak_N", "face_force_max_N"), ".4g"),
)


def first_contact(run: MeshRun) -> float | None:
    v = run.value(*COLUMNS[1][1])
    return None if v is None else float(v)


def tow_force_max(run: MeshRun) -> float | None:
    v = run.value(*COLUMNS[3][1])
    return None if v is None else float(v)


def end_depth(run: MeshRun) -> float | None:
    v = run.value("end_depth_m")
    return None if v is None else float(v)


@dataclass(frozen=True)
class Check:
    """One quantity's comparison: whether it agrees and what was compared (for the table)."""

    ok: bool
    detail: str


@dataclass(frozen=True)
class Agreement:
    """A mesh against the next finer one."""

    coarse: Mesh
    fine: Mesh
    completed: Check
    verdict: Check
    first_contact: Check
    tow_force: Check
    end_depth: Check

    @property
    def checks(self) -> tuple[Check, ...]:
        return (self.completed, self.verdict, self.first_contact, self.tow_force, self.end_depth)

    @property
    def agrees(self) -> bool:
        return all(c.ok for c in self.checks)


def _relative(coarse: float | None, fine: float | None, tol: float) -> Check:
    """|coarse - fine| <= tol |fine| (to 1e-12, so that roundoff does not decide a value on
    the bound); both zero agree; a missing value does not."""
    if coarse is None or fine is None:
        return Check(False, "n/a")
    diff = abs(coarse - fine)
    if fine == 0.0:
        return Check(diff == 0.0, "0 %" if diff == 0.0 else "inf %")
    rel = diff / abs(fine)
    return Check(rel <= tol + 1e-12, f"{100 * rel:.1f} %")


def agreement(coarse: MeshRun, fine: MeshRun) -> Agreement:
    """Compare a mesh's run with the next finer mesh's (module docstring)."""
    both = coarse.completed and fine.completed
    completed = Check(both, "yes" if both else f"{coarse.status} / {fine.status}")
    vc, vf = coarse.value("verdict"), fine.value("verdict")
    if vc is None or vf is None:
        verdict = Check(False, "n/a")
    else:
        verdict = Check(vc == vf, f"{vc} / {vf}")
    tc, tf = first_contact(coarse), first_contact(fine)
    if tc is None and tf is None:
        contact = Check(True, "none in either")
    elif tc is None or tf is None:
        contact = Check(False, "in one only")
    else:
        d = abs(tc - tf)
        contact = Check(d <= FIRST_CONTACT_TOL_S + 1e-12, f"{d:.3f} s")
    return Agreement(
        coarse=coarse.mesh,
        fine=fine.mesh,
        completed=completed,
        verdict=verdict,
        first_contact=contact,
        tow_force=_relative(tow_force_max(coarse), tow_force_max(fine), RELATIVE_TOL),
        end_depth=_relative(end_depth(coarse), end_depth(fine), RELATIVE_TOL),
    )


def agreements(runs: Sequence[MeshRun]) -> list[Agreement]:
    """Each run against the next finer one (``runs`` coarse to fine)."""
    return [agreement(a, b) for a, b in itertools.pairwise(runs)]


def _fmt(value: float | bool | str | None, spec: str) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, str):
        return value
    if not math.isfinite(float(value)):
        return "n/a"
    return format(float(value), spec)


def convergence_markdown(
    scenario_name: str,
    description: str,
    runs: Sequence[MeshRun],
    figure: str | None = None,
    command: str | None = None,
) -> str:
    """The study as Markdown: per mesh one row of the table, then the agreement of each mesh
    with the next finer one, then the figure (``figure``: its path relative to the file)."""
    lines = [f"# Mesh convergence: {scenario_name}", ""]
    if description:
        lines += [description, ""]
    if command:
        lines += ["```sh", command, "```", ""]
    lines += [
        (
            "Element size h sets `net.n_around` = ceil(`ring.side` / h) and `net.n_along` ="
            " ceil(`rod.length` / h) per module (5.78 m and 12 m by default), one module per rod."
            " The outcome columns follow docs/outcome.md."
        ),
        "",
        "| mesh | n_around x n_along | elements | wall time (s) | status | "
        + " | ".join(c[0] for c in COLUMNS)
        + " |",
        "| ---: | ---: | ---: | ---: | --- | " + " | ".join("---" if c[2] == "s" else "---:" for c in COLUMNS) + " |",
    ]
    for r in runs:
        cells = [
            r.mesh.label,
            f"{r.mesh.n_around} x {r.mesh.n_along}",
            str(r.mesh.elements),
            f"{r.wall_time:.1f}",
            r.status,
        ] + [_fmt(r.value(*keys), spec) for _, keys, spec in COLUMNS]
        lines.append("| " + " | ".join(cells) + " |")
    pairs = agreements(runs)
    if pairs:
        lines += [
            "",
            "## Agreement with the next finer mesh",
            "",
            (
                f"Both runs completed, the same verdict, first contact within {FIRST_CONTACT_TOL_S:g} s,"
                f" tow contact-force max and end depth within {100 * RELATIVE_TOL:g} % of the finer"
                " mesh's."
            ),
            "",
            "| mesh | finer | completed | verdict | first contact | tow contact-force max | end depth | agrees |",
            "| ---: | ---: | --- | --- | ---: | ---: | ---: | --- |",
        ]
        for a in pairs:
            cells = [a.coarse.label, a.fine.label] + [
                f"{c.detail} ({'ok' if c.ok else 'differs'})" for c in a.checks
            ] + ["yes" if a.agrees else "no"]
            lines.append("| " + " | ".join(cells) + " |")
    failed = [r for r in runs if r.message]
    if failed:
        lines += [""] + [f"- {r.mesh.label}: {r.message.splitlines()[0]}" for r in failed]
    if figure:
        lines += ["", f"![contact force and target depth per mesh]({figure})"]
    return "\n".join(lines) + "\n"


def plot_convergence(runs: Sequence[MeshRun], path: Path, title: str = "") -> Path:
    """The contact force history and the target depth of every mesh, overlaid (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_f, ax_d) = plt.subplots(2, 1, sharex=True, figsize=(8.0, 6.0))
    for r in runs:
        if r.time is None:
            continue
        label = f"{r.mesh.label} ({r.mesh.elements} elements)"
        if r.force is not None:
            ax_f.plot(r.time, r.force, lw=0.8, label=label)
        if r.depth is not None:
            ax_d.plot(r.time, r.depth, lw=0.9, label=label)
    ax_f.set_ylabel("net-target force (N)")
    ax_d.set_ylabel("target depth (m)")
    ax_d.set_xlabel("time (s)")
    for ax in (ax_f, ax_d):
        ax.grid(True, lw=0.3)
    if any(r.time is not None for r in runs):
        ax_f.legend(fontsize=8)
    if title:
        ax_f.set_title(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_convergence(
    out_dir: str | Path,
    scenario_name: str,
    description: str,
    runs: Sequence[MeshRun],
    command: str | None = None,
) -> tuple[Path, Path]:
    """Write ``convergence_<scenario>.md`` and ``img/convergence_<scenario>.png`` into
    ``out_dir``; returns both paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figure = Path("img") / f"convergence_{scenario_name}.png"
    png = plot_convergence(runs, out / figure, f"{scenario_name}: mesh convergence")
    md = out / f"convergence_{scenario_name}.md"
    md.write_text(convergence_markdown(scenario_name, description, runs, figure.as_posix(), command))
    return md, png


def _histories(data: np.ndarray, pocket: PocketGeometry) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    names = data.dtype.names or ()
    t = data["time"].astype(float)
    force = None
    for n in ("contact.force_peak", "contact.force_norm"):
        if n in names:
            force = data[n].astype(float)
            break
    if "target.depth" in names:
        return t, force, data["target.depth"].astype(float)
    coords = pocket_coordinates(data, pocket)
    return t, force, None if coords is None else coords[0]


def run_convergence(
    plant_fmu: str | Path,
    controller_fmu: str | Path,
    scenario: Scenario,
    sizes: Sequence[float],
    *,
    stop_time: float | None = None,
    step_size: float | None = None,
    scheme: str = "gauss-seidel",
    wall_limit: float | None = None,
    progress: Callable[[str], None] = print,
    after_each: Callable[[list[MeshRun]], None] | None = None,
    keep_data: Callable[[Mesh, np.ndarray], None] | None = None,
    run_progress: Callable[[str], Callable[[float, float, float], None] | None] | None = None,
) -> list[MeshRun]:
    """Run ``scenario`` at every element size of ``sizes`` (coarse to fine, one after the
    other); a run that raises is recorded as ``failed`` and the study goes on.

    Args:
        after_each: called with the runs so far after each one (e.g. to write the table).
        keep_data: called with each completed or stopped run's mesh and recorded signals (e.g.
            to write them as CSV, so that the outcome can be recomputed without the run).
        run_progress: given a run's label, the master's progress callback for it (e.g.
            :meth:`~.progress.TerminalProgress.for_terminal`), or None.
    """
    from .capture import run_capture
    from .interface import FmuInterface
    from .outcome import pocket_geometry_for

    pocket = pocket_geometry_for(FmuInterface.read(plant_fmu), scenario.plant)
    meshes = [mesh_for(s, pocket) for s in sorted({float(s) for s in sizes}, reverse=True)]
    runs: list[MeshRun] = []
    for i, mesh in enumerate(meshes, start=1):
        progress(
            f"[{i}/{len(meshes)}] {scenario.name}, mesh {mesh.label}: {mesh.n_around} x {mesh.n_along} "
            f"per module, {mesh.elements} elements ..."
        )
        s = scenario.with_parameters(plant={"net.n_around": mesh.n_around, "net.n_along": mesh.n_along})
        started = time.perf_counter()
        line = run_progress(f"mesh {mesh.label}") if run_progress is not None else None
        end_line = getattr(line, "close", lambda: None)
        try:
            run = run_capture(
                plant_fmu, controller_fmu, s, stop_time=stop_time, step_size=step_size,
                scheme=scheme, wall_limit=wall_limit, progress=line,
            )
        except Exception as exc:  # noqa: BLE001 - a failing mesh is a result of the study
            end_line()
            wall = time.perf_counter() - started
            runs.append(MeshRun(mesh, "failed", wall, message=f"{type(exc).__name__}: {exc}"))
            progress(f"    failed after {wall:.1f} s: {type(exc).__name__}: {exc}")
        else:
            end_line()
            if keep_data is not None:
                keep_data(mesh, run.result.data)
            t, force, depth = _histories(run.result.data, pocket)
            runs.append(
                MeshRun(mesh, run.result.status, run.wall_time, run.metrics, t, force, depth, run.result.message)
            )
            progress(
                f"    {run.result.status} at t = {run.result.last_time:.6g} s in {run.wall_time:.1f} s; "
                f"verdict {run.metrics.get('verdict', 'n/a')}"
            )
        if after_each is not None:
            after_each(runs)
    return runs
