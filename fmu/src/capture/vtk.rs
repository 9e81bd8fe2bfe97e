//! Optional ParaView output: a `capture.pvd` series indexing, per frame, three ASCII `.vtu`
//! unstructured grids: the net (its quads, with the membrane tension as cell data, N/m), the
//! target and the spacecraft (their surfaces as polygons, with the body's speed as cell data).
//! A frame is written every `interval` seconds of simulated time; the `.pvd` is rewritten after
//! each frame so an interrupted run still leaves a readable series.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::{UnitQuaternion, Vector3};

use super::params::TargetShape;
use super::state_bytes::{StateReader, StateWriter};

/// The net at one instant.
#[derive(Debug, Clone, Copy)]
pub struct NetFrame<'a> {
    /// Node positions (m, inertial).
    pub nodes: &'a [Vector3<f64>],
    /// Quads as four node indices, counter-clockwise in the material plane.
    pub quads: &'a [[usize; 4]],
    /// Membrane tension of each quad (N/m), e.g. the mean of N11 and N22.
    pub tension: &'a [f64],
}

/// A rigid body drawn by its surface.
#[derive(Debug, Clone, Copy)]
pub struct BodyFrame {
    /// Shape (m).
    pub shape: TargetShape,
    /// Centre (m, inertial).
    pub position: Vector3<f64>,
    /// Orientation (body to inertial).
    pub orientation: UnitQuaternion<f64>,
    /// Speed of the centre (m/s), written as cell data.
    pub speed: f64,
}

/// Surface polygons of a shape in its body frame: (points, polygons).
fn tessellate(shape: &TargetShape) -> (Vec<Vector3<f64>>, Vec<Vec<usize>>) {
    match *shape {
        TargetShape::Box { half_extents: h } => {
            let mut pts = Vec::new();
            for k in 0..8 {
                let s = |bit: usize| if k & bit != 0 { 1.0 } else { -1.0 };
                pts.push(Vector3::new(s(1) * h[0], s(2) * h[1], s(4) * h[2]));
            }
            let faces = vec![
                vec![0, 2, 3, 1],
                vec![4, 5, 7, 6],
                vec![0, 1, 5, 4],
                vec![2, 6, 7, 3],
                vec![0, 4, 6, 2],
                vec![1, 3, 7, 5],
            ];
            (pts, faces)
        }
        TargetShape::Sphere { radius } => {
            let (n_lat, n_lon) = (8, 16);
            let mut pts = Vec::new();
            for i in 0..=n_lat {
                let th = std::f64::consts::PI * i as f64 / n_lat as f64;
                for j in 0..n_lon {
                    let ph = 2.0 * std::f64::consts::PI * j as f64 / n_lon as f64;
                    pts.push(
                        radius * Vector3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin()),
                    );
                }
            }
            let mut faces = Vec::new();
            for i in 0..n_lat {
                for j in 0..n_lon {
                    let a = i * n_lon + j;
                    let b = i * n_lon + (j + 1) % n_lon;
                    faces.push(vec![a, b, b + n_lon, a + n_lon]);
                }
            }
            (pts, faces)
        }
        TargetShape::Cylinder {
            radius,
            half_height,
        } => {
            let n = 16;
            let mut pts = Vec::new();
            for &y in &[-half_height, half_height] {
                for j in 0..n {
                    let ph = 2.0 * std::f64::consts::PI * j as f64 / n as f64;
                    pts.push(Vector3::new(radius * ph.cos(), y, radius * ph.sin()));
                }
            }
            let mut faces: Vec<Vec<usize>> = (0..n)
                .map(|j| vec![j, (j + 1) % n, (j + 1) % n + n, j + n])
                .collect();
            faces.push((0..n).rev().collect());
            faces.push((n..2 * n).collect());
            (pts, faces)
        }
    }
}

/// Writes one `.vtu` of points and polygon cells (VTK type 7) with one scalar per cell.
fn write_vtu(
    path: &Path,
    points: &[Vector3<f64>],
    cells: &[Vec<usize>],
    field: &str,
    values: &[f64],
) -> Result<(), String> {
    let mut s = String::new();
    let _ = writeln!(s, "<?xml version=\"1.0\"?>");
    let _ = writeln!(
        s,
        "<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">"
    );
    let _ = writeln!(s, "<UnstructuredGrid>");
    let _ = writeln!(
        s,
        "<Piece NumberOfPoints=\"{}\" NumberOfCells=\"{}\">",
        points.len(),
        cells.len()
    );
    let _ = writeln!(
        s,
        "<Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">"
    );
    for p in points {
        let _ = writeln!(s, "{:e} {:e} {:e}", p.x, p.y, p.z);
    }
    let _ = writeln!(s, "</DataArray></Points>");
    let _ = writeln!(
        s,
        "<Cells><DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">"
    );
    for c in cells {
        let line: Vec<String> = c.iter().map(|i| i.to_string()).collect();
        let _ = writeln!(s, "{}", line.join(" "));
    }
    let _ = writeln!(
        s,
        "</DataArray><DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">"
    );
    let mut off = 0;
    for c in cells {
        off += c.len();
        let _ = write!(s, "{off} ");
    }
    let _ = writeln!(
        s,
        "\n</DataArray><DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">"
    );
    for c in cells {
        let _ = write!(s, "{} ", if c.len() == 4 { 9 } else { 7 });
    }
    let _ = writeln!(s, "\n</DataArray></Cells>");
    let _ = writeln!(s, "<CellData Scalars=\"{field}\"><DataArray type=\"Float64\" Name=\"{field}\" format=\"ascii\">");
    for v in values {
        let _ = write!(s, "{v:e} ");
    }
    let _ = writeln!(s, "\n</DataArray></CellData>");
    let _ = writeln!(s, "</Piece></UnstructuredGrid></VTKFile>");
    std::fs::write(path, s).map_err(|e| format!("vtk_dir: cannot write {}: {e}", path.display()))
}

/// The series writer.
#[derive(Debug, Clone, PartialEq)]
pub struct VtkWriter {
    dir: PathBuf,
    interval: f64,
    /// Time of the next frame (s).
    next_time: f64,
    /// Times of the frames written so far (s).
    times: Vec<f64>,
}

impl VtkWriter {
    /// A writer into `dir` (created if missing) with frames every `interval` s from t = 0.
    pub fn new(dir: &str, interval: f64) -> Result<Self, String> {
        if !(interval.is_finite() && interval > 0.0) {
            return Err(format!(
                "vtk_interval must be finite and > 0 s, got {interval}"
            ));
        }
        std::fs::create_dir_all(dir).map_err(|e| format!("vtk_dir: cannot create {dir}: {e}"))?;
        Ok(Self {
            dir: PathBuf::from(dir),
            interval,
            next_time: 0.0,
            times: Vec::new(),
        })
    }

    /// Whether a frame is due at time `t` (s).
    pub fn due(&self, t: f64) -> bool {
        t >= self.next_time - 1e-9 * self.interval
    }

    /// Number of frames written.
    pub fn frames(&self) -> usize {
        self.times.len()
    }

    /// Writes the frame for time `t` (s) if one is due; returns whether it wrote.
    pub fn write_if_due(
        &mut self,
        t: f64,
        net: &NetFrame,
        target: &BodyFrame,
        spacecraft: &BodyFrame,
    ) -> Result<bool, String> {
        if !self.due(t) {
            return Ok(false);
        }
        self.write(t, net, target, spacecraft)?;
        Ok(true)
    }

    /// Writes the frame for time `t` (s) and rewrites `capture.pvd`.
    pub fn write(
        &mut self,
        t: f64,
        net: &NetFrame,
        target: &BodyFrame,
        spacecraft: &BodyFrame,
    ) -> Result<(), String> {
        let k = self.times.len();
        let cells: Vec<Vec<usize>> = net.quads.iter().map(|q| q.to_vec()).collect();
        write_vtu(
            &self.dir.join(format!("net_{k:05}.vtu")),
            net.nodes,
            &cells,
            "tension",
            net.tension,
        )?;
        for (name, body) in [("target", target), ("spacecraft", spacecraft)] {
            let (local, faces) = tessellate(&body.shape);
            let pts: Vec<Vector3<f64>> = local
                .iter()
                .map(|p| body.position + body.orientation * p)
                .collect();
            let speed = vec![body.speed; faces.len()];
            write_vtu(
                &self.dir.join(format!("{name}_{k:05}.vtu")),
                &pts,
                &faces,
                "speed",
                &speed,
            )?;
        }
        self.times.push(t);
        while self.next_time <= t + 1e-9 * self.interval {
            self.next_time += self.interval;
        }
        let mut s = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n");
        for (i, ti) in self.times.iter().enumerate() {
            for (part, name) in ["net", "target", "spacecraft"].iter().enumerate() {
                let _ = writeln!(s, "<DataSet timestep=\"{ti}\" part=\"{part}\" name=\"{name}\" file=\"{name}_{i:05}.vtu\"/>");
            }
        }
        s.push_str("</Collection>\n</VTKFile>\n");
        let pvd = self.dir.join("capture.pvd");
        std::fs::write(&pvd, s).map_err(|e| format!("vtk_dir: cannot write {}: {e}", pvd.display()))
    }

    /// Appends the writer's progress (next frame time, frame times) to `w`.
    pub fn write_state(&self, w: &mut StateWriter) {
        w.f64(self.next_time);
        w.f64s(&self.times);
    }

    /// Restores the progress written by [`Self::write_state`].
    pub fn read_state(&mut self, r: &mut StateReader) -> Result<(), String> {
        let next = r.f64("vtk next frame time")?;
        self.times = r.f64s("vtk frame times", 1 << 24)?;
        self.next_time = next;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count(hay: &str, needle: &str) -> usize {
        hay.matches(needle).count()
    }

    #[test]
    fn series_holds_the_net_with_tension_and_both_bodies() {
        let dir = std::env::temp_dir().join(format!("netpocket_vtk_test_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut w = VtkWriter::new(dir.to_str().unwrap(), 0.5).unwrap();
        let nodes: Vec<Vector3<f64>> = (0..6)
            .map(|k| Vector3::new((k % 3) as f64, 0.0, (k / 3) as f64))
            .collect();
        let quads = [[0, 1, 4, 3], [1, 2, 5, 4]];
        let tension = [12.5, 7.25];
        let net = NetFrame {
            nodes: &nodes,
            quads: &quads,
            tension: &tension,
        };
        let target = BodyFrame {
            shape: TargetShape::Sphere { radius: 2.0 },
            position: Vector3::new(0.0, -7.8, 0.0),
            orientation: UnitQuaternion::identity(),
            speed: 0.005,
        };
        let sc = BodyFrame {
            shape: TargetShape::Box {
                half_extents: [1.5, 1.0, 1.5],
            },
            position: Vector3::zeros(),
            orientation: UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.3),
            speed: 0.0,
        };
        let mut written = 0;
        for k in 0..=20 {
            if w.write_if_due(k as f64 * 0.1, &net, &target, &sc).unwrap() {
                written += 1;
            }
        }
        // Frames at 0, 0.5, 1.0, 1.5, 2.0 s.
        assert_eq!((written, w.frames()), (5, 5));
        let pvd = std::fs::read_to_string(dir.join("capture.pvd")).unwrap();
        assert_eq!(count(&pvd, "<DataSet"), 15);
        assert!(pvd.contains("timestep=\"1.5\" part=\"0\" name=\"net\" file=\"net_00003.vtu\""));
        let vtu = std::fs::read_to_string(dir.join("net_00004.vtu")).unwrap();
        assert!(vtu.contains("NumberOfPoints=\"6\" NumberOfCells=\"2\""));
        assert!(vtu.contains("Name=\"tension\"") && vtu.contains("1.25e1 7.25e0"));
        let t = std::fs::read_to_string(dir.join("target_00000.vtu")).unwrap();
        assert!(t.contains("NumberOfPoints=\"144\" NumberOfCells=\"128\""));
        // Every sphere point lies on the sphere about the target centre.
        let body = t
            .split("<Points>")
            .nth(1)
            .unwrap()
            .split("</DataArray>")
            .next()
            .unwrap();
        for line in body.lines().skip(1) {
            let v: Vec<f64> = line
                .split_whitespace()
                .map(|x| x.parse().unwrap())
                .collect();
            let r = (v[0].powi(2) + (v[1] + 7.8).powi(2) + v[2].powi(2)).sqrt();
            assert!((r - 2.0).abs() < 1e-12, "{r}");
        }
        let s = std::fs::read_to_string(dir.join("spacecraft_00002.vtu")).unwrap();
        assert!(s.contains("NumberOfPoints=\"8\" NumberOfCells=\"6\""));
        // Progress round-trips.
        let mut st = StateWriter::default();
        w.write_state(&mut st);
        let mut w2 = VtkWriter::new(dir.to_str().unwrap(), 0.5).unwrap();
        w2.read_state(&mut StateReader::new(&st.bytes)).unwrap();
        assert_eq!(w2, w);
        let _ = std::fs::remove_dir_all(&dir);
        assert!(VtkWriter::new("/tmp/x", 0.0)
            .unwrap_err()
            .contains("vtk_interval"));
    }
}
