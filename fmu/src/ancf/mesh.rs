//! Meshes of ANCF plate elements: a rectangular plate and the octagonal pocket of `docs/design/system.md` §4.
//!
//! Global coordinates: node `n` owns DOFs `9 n .. 9 n + 9` = `[r (m), r_x (-), r_y (-)]`, where x and
//! y are the element material coordinates (x around the ring, y along the pocket axis for the
//! pocket). An element's 36 DOFs are its four nodes' 9-vectors in element node order
//! (0,0), (a,0), (a,b), (0,b).

use super::element::{ElementCoords, ElementReference};
use super::error::{positive, AncfError};
use super::shape::{ElementTable, N_SHAPE};
use std::collections::BTreeMap;

/// Number of DOFs per node: position, slope along x, slope along y.
pub const NODE_DOFS: usize = 9;

/// One element: its four nodes and the index of its size table in [`Mesh::tables`].
#[derive(Clone, Debug, PartialEq)]
pub struct MeshElement {
    /// Node indices in element order (0,0), (a,0), (a,b), (0,b).
    pub nodes: [usize; 4],
    /// Index into [`Mesh::tables`].
    pub table: usize,
}

/// A mesh: reference nodal coordinates, elements, per-size tables, per-element reference states
/// and named node sets.
#[derive(Clone, Debug)]
pub struct Mesh {
    /// Reference coordinates per node `[r, r_x, r_y]` (stress-free state).
    pub reference: Vec<[f64; NODE_DOFS]>,
    /// The elements.
    pub elements: Vec<MeshElement>,
    /// Shape-function tables, one per distinct element size.
    pub tables: Vec<ElementTable>,
    /// Reference metric and curvature per element (from `reference`).
    pub element_references: Vec<ElementReference>,
    /// Named node sets (see the constructors for the names).
    pub node_sets: BTreeMap<String, Vec<usize>>,
}

impl Mesh {
    /// Builds a mesh from reference nodal coordinates and elements of one size `a x b` (m).
    pub fn from_parts(
        reference: Vec<[f64; NODE_DOFS]>,
        element_nodes: Vec<[usize; 4]>,
        a: f64,
        b: f64,
        node_sets: BTreeMap<String, Vec<usize>>,
    ) -> Result<Self, AncfError> {
        positive("element size a", a)?;
        positive("element size b", b)?;
        if reference.iter().flatten().any(|v| !v.is_finite()) {
            return Err(AncfError::invalid(
                "reference",
                "non-finite nodal coordinate",
            ));
        }
        let table = ElementTable::new(a, b);
        let n = reference.len();
        let mut elements = Vec::with_capacity(element_nodes.len());
        let mut element_references = Vec::with_capacity(element_nodes.len());
        for nodes in element_nodes {
            if nodes.iter().any(|&k| k >= n) {
                return Err(AncfError::invalid(
                    "element nodes",
                    "node index out of range",
                ));
            }
            let e = gather(&reference, &nodes);
            element_references.push(ElementReference::new(&table, &e)?);
            elements.push(MeshElement { nodes, table: 0 });
        }
        for (name, set) in &node_sets {
            if set.iter().any(|&k| k >= n) {
                return Err(AncfError::invalid(
                    "node_sets",
                    format!("set `{name}` has a node out of range"),
                ));
            }
        }
        Ok(Self {
            reference,
            elements,
            tables: vec![table],
            element_references,
            node_sets,
        })
    }

    /// A flat rectangular plate `length_x x length_y` (m) in the plane z = 0, corner at the origin,
    /// `nx x ny` elements. Node `(i, j)` (i along x, j along y) has index `i + (nx + 1) j`.
    /// Node sets: `edge_x0`, `edge_x1` (x = 0, x = length_x), `edge_y0`, `edge_y1`, `all`.
    pub fn rectangular_plate(
        length_x: f64,
        length_y: f64,
        nx: usize,
        ny: usize,
    ) -> Result<Self, AncfError> {
        positive("length_x", length_x)?;
        positive("length_y", length_y)?;
        if nx == 0 || ny == 0 {
            return Err(AncfError::invalid(
                "nx, ny",
                "need at least one element each way",
            ));
        }
        let (a, b) = (length_x / nx as f64, length_y / ny as f64);
        let id = |i: usize, j: usize| i + (nx + 1) * j;
        let mut reference = Vec::with_capacity((nx + 1) * (ny + 1));
        for j in 0..=ny {
            for i in 0..=nx {
                reference.push([
                    i as f64 * a,
                    j as f64 * b,
                    0.0,
                    1.0,
                    0.0,
                    0.0,
                    0.0,
                    1.0,
                    0.0,
                ]);
            }
        }
        let mut elements = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            for i in 0..nx {
                elements.push([id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        let mut sets = BTreeMap::new();
        sets.insert("edge_x0".into(), (0..=ny).map(|j| id(0, j)).collect());
        sets.insert("edge_x1".into(), (0..=ny).map(|j| id(nx, j)).collect());
        sets.insert("edge_y0".into(), (0..=nx).map(|i| id(i, 0)).collect());
        sets.insert("edge_y1".into(), (0..=nx).map(|i| id(i, ny)).collect());
        sets.insert("all".into(), (0..reference.len()).collect());
        Self::from_parts(reference, elements, a, b, sets)
    }

    /// The octagonal pocket of `docs/design/system.md` §4; see [`PocketGeometry`].
    pub fn pocket(geometry: &PocketGeometry) -> Result<Self, AncfError> {
        positive("element_size", geometry.element_size)?;
        if geometry.element_size > geometry.side.min(geometry.depth) {
            return Err(AncfError::invalid(
                "element_size",
                "must not exceed the module side and depth",
            ));
        }
        let (nu, nv) = geometry.divisions();
        geometry.build(nu, nv)
    }

    /// The pocket of `geometry` with `nu` elements around and `nv` along each module (each at
    /// least 1), whatever `geometry.element_size`: rectangular elements of
    /// `side / nu` x `depth / nv`.
    pub fn pocket_divided(
        geometry: &PocketGeometry,
        nu: usize,
        nv: usize,
    ) -> Result<Self, AncfError> {
        if nu == 0 || nv == 0 {
            return Err(AncfError::invalid(
                "divisions",
                format!("{nu} x {nv} elements per module: need at least 1 x 1"),
            ));
        }
        geometry.build(nu, nv)
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.reference.len()
    }

    /// Number of generalised coordinates (9 per node).
    pub fn dof_count(&self) -> usize {
        NODE_DOFS * self.reference.len()
    }

    /// A named node set, or an error naming it.
    pub fn node_set(&self, name: &str) -> Result<&[usize], AncfError> {
        self.node_sets
            .get(name)
            .map(|v| v.as_slice())
            .ok_or_else(|| AncfError::invalid("node set", format!("no node set named `{name}`")))
    }

    /// The reference configuration as one global vector (`9 n` entries).
    pub fn reference_vector(&self) -> Vec<f64> {
        self.reference.iter().flatten().copied().collect()
    }

    /// Element coordinates of element `el` taken from the global vector `q`.
    pub fn element_coords(&self, q: &[f64], el: usize) -> ElementCoords {
        let mut e = [[0.0; 3]; N_SHAPE];
        for (k, &n) in self.elements[el].nodes.iter().enumerate() {
            for j in 0..3 {
                for c in 0..3 {
                    e[3 * k + j][c] = q[NODE_DOFS * n + 3 * j + c];
                }
            }
        }
        e
    }

    /// Total reference (material) area (m^2).
    pub fn area(&self) -> f64 {
        self.elements
            .iter()
            .map(|e| self.tables[e.table].a * self.tables[e.table].b)
            .sum()
    }
}

fn gather(reference: &[[f64; NODE_DOFS]], nodes: &[usize; 4]) -> ElementCoords {
    let mut e = [[0.0; 3]; N_SHAPE];
    for (k, &n) in nodes.iter().enumerate() {
        for j in 0..3 {
            for c in 0..3 {
                e[3 * k + j][c] = reference[n][3 * j + c];
            }
        }
    }
    e
}

/// The pocket of `docs/design/system.md` §4 in the pocket frame (the spacecraft body frame at t = 0): the axis is
/// -y, the root ring a regular octagon of side `side` in the plane `y = -root_offset`, centred on
/// the axis, 8 modules of `side x depth` each going from the root (y = -root_offset) to the mouth
/// (y = -root_offset - depth).
///
/// Vertex (rod) `k` sits at angle `phi_k = pi/8 + k pi/4` from +x towards +z, at the circumradius
/// `side / (2 sin(pi/8))`: module `k` spans vertices `k`, `k+1`, so module 7 faces +x.
/// Material x runs around the ring with increasing `phi`, material y along -y, so the surface
/// normal `r_x × r_y` points outwards.
///
/// Reference slopes: `r_y = (0, -1, 0)` everywhere (the open rod direction on the rods);
/// `r_x` is the unit side direction inside a module; on a rod (a seam node shared by two modules)
/// `r_x` is the unit tangent of the circumscribed circle, the bisector of the two panels, so the
/// seam elements have a gently curved reference, which is stress-free because strains are measured
/// from the per-Gauss-point reference metric and curvature.
///
/// Node `(i, j)` (i around, 0..8 n_u, periodic; j along, 0..=n_v from the root) has index
/// `i + 8 n_u j`. Node sets: `rod_0` .. `rod_7` (i = k n_u, all j), `root_ring` (j = 0),
/// `mouth` (j = n_v), `all`.
#[derive(Clone, Debug, PartialEq)]
pub struct PocketGeometry {
    /// Octagon side, the module width around the ring (m); default 5.78.
    pub side: f64,
    /// Module length along the axis (m); default 12.
    pub depth: f64,
    /// Distance of the root ring from the origin along -y (m); default 1.0.
    pub root_offset: f64,
    /// Target element size (m); default 1.0 (6 x 12 elements per module; 2.0: 3 x 6; 0.5: 12 x 24).
    pub element_size: f64,
}

impl Default for PocketGeometry {
    fn default() -> Self {
        Self {
            side: 5.78,
            depth: 12.0,
            root_offset: 1.0,
            element_size: 1.0,
        }
    }
}

impl PocketGeometry {
    /// The default pocket with element size `element_size` (m).
    pub fn with_element_size(element_size: f64) -> Self {
        Self {
            element_size,
            ..Self::default()
        }
    }

    /// Elements per module `(n_u around, n_v along)`: `round(side / size)`, `round(depth / size)`,
    /// at least 1 each.
    pub fn divisions(&self) -> (usize, usize) {
        let nu = (self.side / self.element_size).round().max(1.0) as usize;
        let nv = (self.depth / self.element_size).round().max(1.0) as usize;
        (nu, nv)
    }

    /// Circumradius of the root octagon (m).
    pub fn circumradius(&self) -> f64 {
        self.side / (2.0 * (std::f64::consts::PI / 8.0).sin())
    }

    /// Angle of rod (vertex) `k` from +x towards +z (rad).
    pub fn rod_angle(&self, k: usize) -> f64 {
        std::f64::consts::PI / 8.0 * (1.0 + 2.0 * k as f64)
    }

    fn build(&self, nu: usize, nv: usize) -> Result<Mesh, AncfError> {
        positive("side", self.side)?;
        positive("depth", self.depth)?;
        if !self.root_offset.is_finite() {
            return Err(AncfError::invalid("root_offset", "must be finite"));
        }
        if 8 * nu * (nv + 1) > 2_000_000 {
            return Err(AncfError::invalid(
                "element_size",
                "mesh too fine (over 2e6 nodes)",
            ));
        }
        let ring = 8 * nu;
        let radius = self.circumradius();
        let vertex = |k: usize| {
            let phi = self.rod_angle(k % 8);
            [radius * phi.cos(), radius * phi.sin()]
        };
        let mut reference = Vec::with_capacity(ring * (nv + 1));
        for j in 0..=nv {
            let y = -self.root_offset - self.depth * j as f64 / nv as f64;
            for i in 0..ring {
                let (m, l) = (i / nu, i % nu);
                let (v0, v1) = (vertex(m), vertex(m + 1));
                let t = l as f64 / nu as f64;
                let x = v0[0] + t * (v1[0] - v0[0]);
                let z = v0[1] + t * (v1[1] - v0[1]);
                let slope = if l == 0 {
                    let phi = self.rod_angle(m);
                    [-phi.sin(), phi.cos()]
                } else {
                    let (dx, dz) = (v1[0] - v0[0], v1[1] - v0[1]);
                    let len = (dx * dx + dz * dz).sqrt();
                    [dx / len, dz / len]
                };
                reference.push([x, y, z, slope[0], 0.0, slope[1], 0.0, -1.0, 0.0]);
            }
        }
        let id = |i: usize, j: usize| (i % ring) + ring * j;
        let mut elements = Vec::with_capacity(ring * nv);
        for j in 0..nv {
            for i in 0..ring {
                elements.push([id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        let mut sets = BTreeMap::new();
        for k in 0..8 {
            sets.insert(
                format!("rod_{k}"),
                (0..=nv).map(|j| id(k * nu, j)).collect(),
            );
        }
        // The winch cords' paths (capture::winch): per module, the threads at one and two
        // thirds of its width, root ring to mouth (one path when the module has fewer than
        // three elements around; none with one).
        let mut cord_columns: Vec<usize> = [1.0 / 3.0, 2.0 / 3.0]
            .iter()
            .map(|f| ((f * nu as f64).round() as usize).clamp(1, nu.max(2) - 1))
            .collect();
        cord_columns.dedup();
        if nu > 1 {
            for m in 0..8 {
                for (c, &l) in cord_columns.iter().enumerate() {
                    let i = m * nu + l;
                    let path = (0..=nv).map(|j| id(i, j)).collect();
                    sets.insert(format!("cord_{}", cord_columns.len() * m + c), path);
                }
            }
        }
        sets.insert("root_ring".into(), (0..ring).map(|i| id(i, 0)).collect());
        sets.insert("mouth".into(), (0..ring).map(|i| id(i, nv)).collect());
        sets.insert("all".into(), (0..reference.len()).collect());
        Mesh::from_parts(
            reference,
            elements,
            self.side / nu as f64,
            self.depth / nv as f64,
            sets,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ancf::element::gauss_point_strains;

    #[test]
    fn pocket_sizes_and_sets() {
        for (size, nu, nv) in [(1.0, 6, 12), (2.0, 3, 6), (0.5, 12, 24)] {
            let g = PocketGeometry::with_element_size(size);
            assert_eq!(g.divisions(), (nu, nv));
            let m = Mesh::pocket(&g).unwrap();
            assert_eq!(m.node_count(), 8 * nu * (nv + 1));
            assert_eq!(m.elements.len(), 8 * nu * nv);
            assert!((m.area() - 8.0 * 5.78 * 12.0).abs() < 1e-9);
            for k in 0..8 {
                let rod = m.node_set(&format!("rod_{k}")).unwrap();
                assert_eq!(rod.len(), nv + 1);
                let phi = g.rod_angle(k);
                for &n in rod {
                    let r = &m.reference[n];
                    assert!((r[0] - g.circumradius() * phi.cos()).abs() < 1e-12);
                    assert!((r[2] - g.circumradius() * phi.sin()).abs() < 1e-12);
                    assert_eq!(&r[6..9], &[0.0, -1.0, 0.0]);
                }
            }
            // Two cords per module, root ring to mouth along one thread at a third and two
            // thirds of the module's width.
            for k in 0..16 {
                let cord = m.node_set(&format!("cord_{k}")).unwrap();
                assert_eq!(cord.len(), nv + 1);
                let (m0, r0) = (k / 2, &m.reference[cord[0]]);
                let (v0, v1) = (g.rod_angle(m0), g.rod_angle(m0 + 1));
                let f = [1.0 / 3.0, 2.0 / 3.0][k % 2];
                let t = (f * nu as f64).round() / nu as f64;
                let x = g.circumradius() * (v0.cos() + t * (v1.cos() - v0.cos()));
                assert!(
                    (r0[0] - x).abs() < 1e-12 && (r0[1] + 1.0).abs() < 1e-12,
                    "cord {k}"
                );
                for w in cord.windows(2) {
                    let (a, b) = (&m.reference[w[0]], &m.reference[w[1]]);
                    assert!((a[0] - b[0]).abs() < 1e-12 && (a[2] - b[2]).abs() < 1e-12);
                    assert!((a[1] - b[1] - 12.0 / nv as f64).abs() < 1e-12);
                }
            }
            assert!(m.node_set("cord_16").is_err());
            for &n in m.node_set("root_ring").unwrap() {
                assert!((m.reference[n][1] + 1.0).abs() < 1e-12);
            }
            for &n in m.node_set("mouth").unwrap() {
                assert!((m.reference[n][1] + 13.0).abs() < 1e-12);
            }
        }
        assert!((PocketGeometry::default().circumradius() - 7.552).abs() < 1e-3);
    }

    #[test]
    fn pocket_reference_is_stress_free() {
        let m = Mesh::pocket(&PocketGeometry::with_element_size(2.0)).unwrap();
        let q = m.reference_vector();
        for el in 0..m.elements.len() {
            let e = m.element_coords(&q, el);
            let t = &m.tables[m.elements[el].table];
            for g in 0..9 {
                let (eps, kap) = gauss_point_strains(t, &m.element_references[el], &e, g);
                assert!(eps.iter().chain(kap.iter()).all(|v| v.abs() < 1e-14));
            }
        }
    }

    #[test]
    fn bad_mesh_input_is_named() {
        assert!(matches!(
            Mesh::rectangular_plate(1.0, -1.0, 2, 2),
            Err(AncfError::InvalidParameter {
                name: "length_y",
                ..
            })
        ));
        assert!(matches!(
            Mesh::pocket(&PocketGeometry::with_element_size(0.0)),
            Err(AncfError::InvalidParameter {
                name: "element_size",
                ..
            })
        ));
    }
}
