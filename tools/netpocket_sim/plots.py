"""Figures like the paper's (section 4), as PNG files: attitude error per axis (deg), position
error per axis (m), collision force (N), control torque (N m), target position relative to the
spacecraft (m). A figure whose signals were not recorded is skipped (and reported)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt
import numpy as np

from . import metrics as m

AXES = ("x", "y", "z")


def _vector(data: np.ndarray, base: str) -> np.ndarray | None:
    names = [n for n in data.dtype.names or () if n.startswith(base + "[")]
    if not names:
        return None
    names.sort(key=lambda s: int(s[len(base) + 1 : -1]))
    return np.column_stack([data[n].astype(float) for n in names])


def _axes_figure(t: np.ndarray, y: np.ndarray, ylabel: str, title: str, path: Path,
                 components: tuple[str, ...] | None = None) -> Path:
    """One panel per column of y; `components` names the columns (default x, y, z or 1..n)."""
    fig, axs = plt.subplots(y.shape[1], 1, sharex=True, figsize=(7.0, 1.9 * y.shape[1] + 0.6))
    axs = np.atleast_1d(axs)
    for i, ax in enumerate(axs):
        ax.plot(t, y[:, i], lw=0.9)
        name = components[i] if components else (AXES[i] if y.shape[1] == 3 else i + 1)
        ax.set_ylabel(f"{ylabel} {name}")
        ax.grid(True, lw=0.3)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3))
    axs[-1].set_xlabel("time (s)")
    axs[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_run(
    data: np.ndarray,
    out_dir: str | Path,
    prefix: str,
    r_ref: Callable[[np.ndarray], np.ndarray] | None = None,
    q_ref: np.ndarray | None = None,
) -> dict[str, Path]:
    """Write the figures of one run into ``out_dir`` as ``<prefix>_<figure>.png``.

    Args:
        data: a recorded run (``time`` plus output columns).
        r_ref: the position reference (as in :func:`~.report.run_metrics`), zero if None.
        q_ref: the attitude reference (scalar-first quaternion), identity if None.

    Returns:
        figure name -> file, for the figures whose signals were recorded.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t = data["time"].astype(float)
    made: dict[str, Path] = {}
    q = _vector(data, "sc.q")
    if q is not None:
        e = m.attitude_error_deg(q, q_ref)
        made["attitude_error"] = _axes_figure(
            t, e, "e (deg)", f"{prefix}: spacecraft attitude error", out / f"{prefix}_attitude_error.png"
        )
    r = _vector(data, "sc.r")
    if r is not None:
        e = m.position_error(r, None if r_ref is None else r_ref(t))
        made["position_error"] = _axes_figure(
            t, e, "e (m)", f"{prefix}: spacecraft position error", out / f"{prefix}_position_error.png"
        )
    f = _vector(data, "contact.force")
    if f is not None:
        norm = np.linalg.norm(f, axis=1)[:, None]
        made["collision_force"] = _axes_figure(
            t, np.hstack([f, norm]), "F (N)", f"{prefix}: collision force (x, y, z, |F|)",
            out / f"{prefix}_collision_force.png", components=("x", "y", "z", "|F|"),
        )
    elif "contact.force_norm" in (data.dtype.names or ()):
        made["collision_force"] = _axes_figure(
            t, data["contact.force_norm"].astype(float)[:, None], "|F| (N)",
            f"{prefix}: collision force", out / f"{prefix}_collision_force.png",
        )
    u = _vector(data, "torque")
    if u is not None:
        made["control_torque"] = _axes_figure(
            t, u, "u (N m)", f"{prefix}: control torque", out / f"{prefix}_control_torque.png"
        )
    rt = _vector(data, "target.r")
    if rt is not None and r is not None:
        made["target_relative"] = _axes_figure(
            t, rt - r, "r_t - r_s (m)", f"{prefix}: target position relative to the spacecraft",
            out / f"{prefix}_target_relative.png",
        )
    return made
