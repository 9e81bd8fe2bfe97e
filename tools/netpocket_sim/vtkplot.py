"""The plant's ParaView series drawn without ParaView: a `capture.pvd` (written by the plant when
its String parameter `vtk_dir` is set, one frame every `vtk_interval` s) read with the standard
library's xml.etree, and one or more frames rendered with matplotlib's mplot3d.

Each frame of the series is three ASCII `.vtu` unstructured grids (format of
fmu/src/capture/vtk.rs): `net` (quads, cell data `tension`: the mean membrane resultant
(N11 + N22) / 2 at the element centre, N/m), `target` and `spacecraft` (surface polygons, cell
data `speed`, m/s). Coordinates are inertial, in metres; y is the pocket axis and the pocket
opens along -y, so the default view looks at the pocket from its side (camera on +x, y
horizontal, z up).

Usage::

    netpocket-sim vtkplot out/vtk/capture.pvd out/capture.png            # last frame
    netpocket-sim vtkplot out/vtk/capture.pvd out/fig.png --time 6.5 --time 20

Bad input (a missing file, XML that is not a series or a grid, a frame without one of the three
parts, a grid without its points, cells or the expected cell array) raises :class:`VtkError`
naming the file and what is missing.
"""

from __future__ import annotations

import argparse
import sys
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

import numpy as np

PARTS = ("net", "target", "spacecraft")
"""The three grids of one frame, as the plant names them in the `.pvd`."""

FIELDS = {"net": "tension", "target": "speed", "spacecraft": "speed"}
"""The cell array each part must carry (tension in N/m, speed in m/s)."""

TENSION_FLOOR = 1.0
"""Lower end (N/m) of the logarithmic colour scale of the net tension: a face below it (slack,
or compressed down to the plant's buckling load `net.buckling_load`, -5 N/m by default) is
drawn grey, taut faces spread over the decades above it."""


NET_ALPHA = (0.75, 0.3)
"""Opacity of the net's taut and of its slack faces: translucent enough to show the target
inside the pocket."""


class VtkError(ValueError):
    """A series or grid that cannot be drawn; the message names the file and what is missing."""


def _parse(path: Path, what: str) -> ET.Element:
    if not path.is_file():
        raise VtkError(f"{path}: {what} file not found")
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as e:
        raise VtkError(f"{path}: not well-formed XML ({e})") from None


def read_series(pvd: str | Path) -> list[tuple[float, dict[str, Path]]]:
    """The frames of a `.pvd` collection, sorted by time.

    Returns:
        ``[(time_s, {part_name: vtu_path}), ...]``; paths are resolved against the `.pvd`'s
        folder, parts named by the DataSet's ``name`` (else ``part``) attribute.
    """
    pvd = Path(pvd)
    root = _parse(pvd, "series (.pvd)")
    coll = root.find("Collection")
    if root.tag != "VTKFile" or root.get("type") != "Collection" or coll is None:
        raise VtkError(f"{pvd}: not a ParaView series (no VTKFile type=\"Collection\" with a "
                       "<Collection>)")
    frames: dict[float, dict[str, Path]] = {}
    for k, ds in enumerate(coll.findall("DataSet")):
        missing = [a for a in ("timestep", "file") if ds.get(a) is None]
        if missing:
            raise VtkError(f"{pvd}: DataSet {k} has no {' or '.join(missing)} attribute")
        try:
            t = float(ds.get("timestep"))
        except ValueError:
            raise VtkError(f"{pvd}: DataSet {k} timestep {ds.get('timestep')!r} is not a "
                           "number") from None
        if not np.isfinite(t):
            raise VtkError(f"{pvd}: DataSet {k} timestep {t} is not finite")
        name = ds.get("name") or ds.get("part") or str(k)
        frames.setdefault(t, {})[name] = pvd.parent / ds.get("file")
    if not frames:
        raise VtkError(f"{pvd}: the series has no DataSet (no frame written yet?)")
    return sorted(frames.items())


def _array(path: Path, el: ET.Element | None, what: str, dtype) -> np.ndarray:
    if el is None:
        raise VtkError(f"{path}: no {what} DataArray")
    fmt = el.get("format", "ascii")
    if fmt != "ascii":
        raise VtkError(f"{path}: {what} DataArray is format={fmt!r}; only ascii is read")
    try:
        return np.array((el.text or "").split(), dtype=float).astype(dtype)
    except ValueError:
        raise VtkError(f"{path}: {what} DataArray holds a value that is not a number") from None


def read_vtu(path: str | Path) -> dict:
    """One ASCII `.vtu` unstructured grid (first Piece).

    Returns:
        ``{"points": (n, 3) float array (m), "cells": list of int index arrays (one polygon
        each, into points), "cell_data": {name: (n_cells,) float array}}``.
    """
    path = Path(path)
    root = _parse(path, "grid (.vtu)")
    piece = root.find("UnstructuredGrid/Piece")
    if root.tag != "VTKFile" or piece is None:
        raise VtkError(f"{path}: not an unstructured grid (no VTKFile/UnstructuredGrid/Piece)")
    pts = _array(path, piece.find("Points/DataArray"), "Points", float)
    if pts.size % 3:
        raise VtkError(f"{path}: Points holds {pts.size} values, not a multiple of 3")
    points = pts.reshape(-1, 3)
    arrays = {a.get("Name"): a for a in piece.findall("Cells/DataArray")}
    conn = _array(path, arrays.get("connectivity"), "Cells connectivity", np.int64)
    offsets = _array(path, arrays.get("offsets"), "Cells offsets", np.int64)
    for attr, n in (("NumberOfPoints", len(points)), ("NumberOfCells", len(offsets))):
        declared = piece.get(attr)
        if declared is not None and int(declared) != n:
            raise VtkError(f"{path}: {attr}={declared} but the grid holds {n}")
    starts = np.concatenate([[0], offsets[:-1]]) if len(offsets) else offsets
    if len(offsets) and (np.any(offsets - starts <= 0) or offsets[-1] != len(conn)):
        raise VtkError(f"{path}: Cells offsets are not increasing up to the connectivity "
                       f"length {len(conn)}")
    if len(conn) and (conn.min() < 0 or conn.max() >= len(points)):
        raise VtkError(f"{path}: Cells connectivity index {int(conn.max())} out of range for "
                       f"{len(points)} points")
    cells = [conn[a:b] for a, b in zip(starts, offsets)]
    cell_data = {}
    for a in piece.findall("CellData/DataArray"):
        name = a.get("Name") or "?"
        v = _array(path, a, f"CellData {name}", float)
        if len(v) != len(cells):
            raise VtkError(f"{path}: CellData {name} has {len(v)} values for {len(cells)} cells")
        cell_data[name] = v
    return {"points": points, "cells": cells, "cell_data": cell_data}


def load_frame(pvd: str | Path, time: float | None = None) -> tuple[float, dict[str, dict]]:
    """The frame nearest to `time` (s; the last frame if None), its three grids read and
    checked for their cell arrays (`tension` on the net, `speed` on the bodies)."""
    series = read_series(pvd)
    if time is None:
        t, files = series[-1]
    else:
        if not np.isfinite(time):
            raise VtkError(f"{pvd}: requested time {time} is not finite")
        t, files = min(series, key=lambda f: abs(f[0] - time))
    grids = {}
    for part in PARTS:
        if part not in files:
            raise VtkError(f"{pvd}: the frame at t = {t:g} s has no `{part}` DataSet")
        g = read_vtu(files[part])
        if FIELDS[part] not in g["cell_data"]:
            raise VtkError(f"{files[part]}: the {part} grid has no CellData array "
                           f"`{FIELDS[part]}`")
        grids[part] = g
    return t, grids


def _polygons(g: dict) -> list[np.ndarray]:
    return [g["points"][c] for c in g["cells"]]


def _tension_scale(tension: np.ndarray):
    """Log colour scale of the tension (N/m) from TENSION_FLOOR to the largest value (at least
    one decade); faces below the floor take the colour map's grey `under` colour."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    hi = max(float(np.max(tension)), 10.0 * TENSION_FLOOR)
    cmap = plt.get_cmap("plasma").with_extremes(under=(0.78, 0.78, 0.78))
    return LogNorm(vmin=TENSION_FLOOR, vmax=hi, clip=False), cmap


def _tension_colours(tension: np.ndarray, norm, cmap) -> np.ndarray:
    """RGBA per net face: the log scale above the floor, the `under` grey below it (a log
    scale has no place for zero or negative tension)."""
    taut = tension >= norm.vmin
    rgba = cmap(norm(np.where(taut, tension, norm.vmin)))
    rgba[~taut, :3] = cmap.get_under()[:3]
    rgba[:, 3] = np.where(taut, NET_ALPHA[0], NET_ALPHA[1])
    return rgba


def _draw(ax, t: float, grids: dict, norm, cmap, elev: float, azim: float,
          bounds: tuple[np.ndarray, np.ndarray]) -> None:
    """One frame into a 3-D axes: net faces coloured by tension, bodies translucent, within
    the box `bounds` = (lower, upper corner, m). All faces go into one collection so mplot3d
    depth-sorts the net against the bodies."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    net = grids["net"]
    faces = _polygons(net) + _polygons(grids["target"]) + _polygons(grids["spacecraft"])
    colours = np.concatenate([
        _tension_colours(net["cell_data"]["tension"], norm, cmap),
        np.tile([0.85, 0.45, 0.15, 0.30], (len(grids["target"]["cells"]), 1)),
        np.tile([0.35, 0.45, 0.60, 0.40], (len(grids["spacecraft"]["cells"]), 1)),
    ])
    edges = np.concatenate([
        np.tile([0.1, 0.1, 0.1, 0.35], (len(net["cells"]), 1)),
        np.tile([0.5, 0.25, 0.05, 0.25], (len(grids["target"]["cells"]), 1)),
        np.tile([0.1, 0.15, 0.3, 0.6], (len(grids["spacecraft"]["cells"]), 1)),
    ])
    ax.add_collection3d(Poly3DCollection(faces, facecolors=colours, edgecolors=edges,
                                         linewidths=0.3))
    lo, hi = bounds
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo).max() * 1.02
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1), zoom=1.15)  # equal scaling: equal ranges in a cubic box
    ax.view_init(elev=elev, azim=azim)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m), pocket axis")
    ax.set_zlabel("z (m)")
    ax.tick_params(labelsize=7)
    ax.set_title(f"t = {t:.1f} s")


def render(pvd: str | Path, out_png: str | Path, time: float | Sequence[float] | None = None,
           elev: float = 12.0, azim: float = 20.0, dpi: int = 110,
           titles: Sequence[str] | None = None) -> list[float]:
    """Draw frames of a series into a PNG, one panel per frame, with one tension colour bar.

    Args:
        pvd: the series (`capture.pvd`).
        out_png: the image written (its folder is created).
        time: a time (s) or a list of times, each drawn as the nearest frame; None: the last.
        elev, azim: camera elevation and azimuth (deg); the default looks at the pocket from
            its side, the camera on +x, the pocket axis y horizontal.
        titles: panel titles (default ``t = ... s``), one per time.

    Returns:
        The times (s) of the frames drawn.
    """
    import matplotlib

    matplotlib.use("Agg")  # files only, no display
    import matplotlib.pyplot as plt
    from matplotlib.cm import ScalarMappable

    times = [time] if time is None or np.isscalar(time) else list(time)
    if not times:
        raise VtkError(f"{pvd}: no frame time requested")
    if titles is not None and len(titles) != len(times):
        raise VtkError(f"{pvd}: {len(titles)} titles for {len(times)} frames")
    frames = [load_frame(pvd, t) for t in times]
    tension = np.concatenate([g["net"]["cell_data"]["tension"] for _, g in frames])
    norm, cmap = _tension_scale(tension)
    pts = np.vstack([g["points"] for _, grids in frames for g in grids.values()])
    if not np.all(np.isfinite(pts)):
        raise VtkError(f"{pvd}: a frame holds a point that is not finite")
    bounds = (pts.min(axis=0), pts.max(axis=0))  # one scale for every panel
    n = len(frames)
    fig = plt.figure(figsize=(4.6 * n + 1.2, 5.0))
    for k, (t, grids) in enumerate(frames):
        ax = fig.add_subplot(1, n, k + 1, projection="3d")
        _draw(ax, t, grids, norm, cmap, elev, azim, bounds)
        if titles is not None:
            ax.set_title(titles[k])
    bar = fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=fig.axes, shrink=0.6,
                       pad=0.04, fraction=0.03 if n > 1 else 0.05, extend="min")
    bar.set_label(f"net tension (N11 + N22)/2 (N/m)\ngrey: below {TENSION_FLOOR:g} N/m "
                  "(slack or compressed)")
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return [t for t, _ in frames]


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """The arguments of ``netpocket-sim vtkplot``."""
    ap.add_argument("pvd", help="the series, e.g. out/vtk/capture.pvd")
    ap.add_argument("png", help="the image to write")
    ap.add_argument("--time", type=float, action="append",
                    help="frame time (s), nearest frame drawn; repeat for several panels "
                         "(default: the last frame)")
    ap.add_argument("--title", action="append",
                    help="panel title, one per --time (default: t = ... s)")
    ap.add_argument("--elev", type=float, default=12.0, help="camera elevation (deg)")
    ap.add_argument("--azim", type=float, default=20.0, help="camera azimuth (deg)")
    ap.add_argument("--dpi", type=int, default=110)


def run(a: argparse.Namespace) -> int:
    """``netpocket-sim vtkplot``: render the frames; 2 on bad input (the reason on stderr)."""
    try:
        drawn = render(a.pvd, a.png, a.time, elev=a.elev, azim=a.azim, dpi=a.dpi,
                       titles=a.title)
    except VtkError as e:
        print(f"vtkplot: {e}", file=sys.stderr)
        return 2
    print(f"{a.png}: frames at t = {', '.join(f'{t:g}' for t in drawn)} s")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m netpocket_sim.vtkplot``, the same as ``netpocket-sim vtkplot``."""
    ap = argparse.ArgumentParser(prog="netpocket-sim vtkplot",
                                 description="Render frames of the plant's ParaView series.")
    add_arguments(ap)
    return run(ap.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
