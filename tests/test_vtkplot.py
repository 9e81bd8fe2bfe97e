"""netpocket_sim.vtkplot on the plant's own ParaView series (issue 6).

The plant FMU runs 0.3 s on the coarse 2 m mesh with `vtk_dir` set and `vtk_interval` 0.1 s;
the series is read back and checked against the plant: frame count and times, the net grid's
node count from the mesh rule, quad indices in range, the target polygons on the target sphere
about the FMU's `target.r` output, the spacecraft box about `sc.r`; then a frame is rendered.
Bad input (missing files, a frame without its arrays) must raise VtkError naming the file and
what is missing."""

from __future__ import annotations

import math
import re
import shutil

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description

from netpocket_sim import vtkplot
from netpocket_sim.vtkplot import VtkError

N_AROUND, N_ALONG = 3, 6     # the coarse mesh: 2 m elements
MODULES = 8                  # the octagonal pocket: 8 modules between 8 rods
STEP, STOP, INTERVAL = 0.05, 0.3, 0.1


def _start(plant_dir, name) -> float:
    md = read_model_description(str(plant_dir))
    return float(next(v for v in md.modelVariables if v.name == name).start)


@pytest.fixture(scope="module")
def series(plant_dir, tmp_path_factory):
    """The plant's series of a 0.3 s free drift (no input) and its recorded outputs."""
    out = tmp_path_factory.mktemp("vtk series")
    names = [f"{b}[{i}]" for b in ("target.r", "sc.r") for i in (1, 2, 3)]
    res = fmpy.simulate_fmu(
        str(plant_dir), stop_time=STOP, output_interval=STEP, output=names,
        start_values={"net.n_around": N_AROUND, "net.n_along": N_ALONG,
                      "vtk_dir": str(out), "vtk_interval": INTERVAL})
    return out / "capture.pvd", res


def test_series_has_one_frame_per_interval_with_all_three_parts(series):
    pvd, _ = series
    frames = vtkplot.read_series(pvd)
    n = round(STOP / INTERVAL) + 1        # t = 0 (written at initialisation) to 0.3 s
    assert len(frames) == n, [t for t, _ in frames]
    assert np.allclose([t for t, _ in frames], INTERVAL * np.arange(n), atol=1e-9)
    for _, files in frames:
        assert set(files) == set(vtkplot.PARTS)
        assert all(f.is_file() for f in files.values())


def test_net_grid_is_the_plants_mesh(series):
    """8 modules of n_around x n_along quads; a module's nodes are (n_around + 1) x
    (n_along + 1), the rod column shared with its neighbour (fmu/src/ancf/mesh.rs), so
    8 n_around (n_along + 1) nodes and 8 n_around n_along quads."""
    pvd, _ = series
    nodes = MODULES * (N_AROUND + 1 - 1) * (N_ALONG + 1)
    quads = MODULES * N_AROUND * N_ALONG
    for t, files in vtkplot.read_series(pvd):
        g = vtkplot.read_vtu(files["net"])
        assert g["points"].shape == (nodes, 3), (t, g["points"].shape)
        assert len(g["cells"]) == quads
        cells = np.array(g["cells"])
        assert cells.shape == (quads, 4)
        assert cells.min() >= 0 and cells.max() < nodes
        assert len(np.unique(cells)) == nodes, "every net node belongs to a quad"
        assert all(len(set(c)) == 4 for c in cells.tolist()), "no degenerate quad"
        tension = g["cell_data"]["tension"]
        assert tension.shape == (quads,) and np.all(np.isfinite(tension))
        assert np.all(np.isfinite(g["points"]))


def test_bodies_sit_where_the_plant_says(series, plant_dir):
    """Target: the sphere of radius `target.radius` about `target.r` (the tessellation's
    vertices lie on the sphere, so only the ASCII round trip separates them); its faces'
    centroids lie inside it by at most the polygonisation sag. Spacecraft: the box of
    `sc.half_extents` about `sc.r` (vertices at the half-diagonal)."""
    pvd, res = series
    radius = _start(plant_dir, "target.radius")
    half = np.array([_start(plant_dir, f"sc.half_extents[{i}]") for i in (1, 2, 3)])
    assert math.isclose(radius, 2.13, rel_tol=1e-2)
    for t, files in vtkplot.read_series(pvd):
        row = res[np.argmin(np.abs(res["time"] - t))]
        assert abs(row["time"] - t) < 1e-9
        centre = np.array([row[f"target.r[{i}]"] for i in (1, 2, 3)])
        g = vtkplot.read_vtu(files["target"])
        d = np.linalg.norm(g["points"] - centre, axis=1)
        assert np.abs(d - radius).max() < 1e-9 * radius, (t, np.abs(d - radius).max())
        # sag of a quad of the 8 x 16 latitude-longitude grid (pi/8 by pi/8 at the equator):
        # its corner mean lies at least cos^2(pi/16) R from the centre
        sag = radius * (1 - math.cos(math.pi / 16) ** 2)
        dc = np.array([np.linalg.norm(g["points"][c].mean(axis=0) - centre)
                       for c in g["cells"]])
        assert np.all(dc < radius) and np.all(dc > radius - sag), (dc.min(), radius - sag)
        sc = np.array([row[f"sc.r[{i}]"] for i in (1, 2, 3)])
        b = vtkplot.read_vtu(files["spacecraft"])
        assert b["points"].shape == (8, 3) and len(b["cells"]) == 6
        assert np.allclose(b["points"].mean(axis=0), sc, atol=1e-12)
        assert np.allclose(np.linalg.norm(b["points"] - sc, axis=1), np.linalg.norm(half),
                           rtol=1e-12)


def test_render_writes_a_png_of_the_last_frame_by_default(series, tmp_path):
    pvd, _ = series
    png = tmp_path / "frame.png"
    assert vtkplot.render(pvd, png) == pytest.approx([STOP])
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    two = tmp_path / "two.png"
    assert vtkplot.main([str(pvd), str(two), "--time", "0.09", "--time", "0.21"]) == 0
    # the same through the command's sub-command
    from netpocket_sim.cli import main

    three = tmp_path / "three.png"
    assert main(["vtkplot", str(pvd), str(three), "--time", "0.09"]) == 0 and three.stat().st_size > 5000
    assert two.stat().st_size > len(data) // 2
    assert vtkplot.load_frame(pvd, 0.09)[0] == pytest.approx(0.1)


def test_bad_input_names_the_file_and_what_is_missing(series, tmp_path):
    pvd, _ = series
    with pytest.raises(VtkError, match=r"nothing\.pvd: series \(\.pvd\) file not found"):
        vtkplot.read_series(tmp_path / "nothing.pvd")
    copy = tmp_path / "copy"
    shutil.copytree(pvd.parent, copy)
    # a frame whose net grid lost its tension array
    net = copy / "net_00002.vtu"
    net.write_text(re.sub(r'<CellData.*?</CellData>', "", net.read_text(), flags=re.S))
    with pytest.raises(VtkError, match=r"net_00002\.vtu: the net grid has no CellData array "
                                       r"`tension`"):
        vtkplot.load_frame(copy / "capture.pvd", 0.2)
    # a frame whose target file is gone
    (copy / "target_00001.vtu").unlink()
    with pytest.raises(VtkError, match=r"target_00001\.vtu: grid \(\.vtu\) file not found"):
        vtkplot.render(copy / "capture.pvd", tmp_path / "x.png", time=0.1)
    # a grid without its points, and a quad index out of range
    sc = copy / "spacecraft_00000.vtu"
    text = sc.read_text()
    sc.write_text(re.sub(r"<Points>.*?</Points>", "", text, flags=re.S))
    with pytest.raises(VtkError, match=r"spacecraft_00000\.vtu: no Points DataArray"):
        vtkplot.read_vtu(sc)
    sc.write_text(text.replace('Name="connectivity" format="ascii">\n0 ',
                               'Name="connectivity" format="ascii">\n99 '))
    with pytest.raises(VtkError, match=r"spacecraft_00000\.vtu: Cells connectivity index 99 "
                                       r"out of range for 8 points"):
        vtkplot.read_vtu(sc)
    # a frame without the spacecraft DataSet
    p = copy / "capture.pvd"
    p.write_text(re.sub(r'<DataSet timestep="0" part="2"[^>]*/>\n', "", p.read_text()))
    with pytest.raises(VtkError, match=r"capture\.pvd: the frame at t = 0 s has no "
                                       r"`spacecraft` DataSet"):
        vtkplot.load_frame(p, 0.0)
    assert vtkplot.main([str(p), str(tmp_path / "y.png"), "--time", "0"]) == 2
