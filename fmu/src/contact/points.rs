//! Contact points: material points sampled on every net element at fixed `(ξ, η)`.
//!
//! An element of size `a × b` carries `n × n` points at the cell centres
//! `ξ_i = (i + ½)/n`, `η_j = (j + ½)/n` (`n` = [`ContactSampling::per_side`], default 4, as the
//! `docs/design/net-physics.md` §5). A point's position is `r = S(ξ, η) e` and its velocity `ṙ = S ė`
//! (`S = [S1 I, ..., S12 I]`, the element's shape functions, `crate::ancf::shape`); the same
//! `S` maps its contact force to the element's generalised force `Q = Sᵀ F`. Sampling at fixed
//! points keeps `S` constant, so the contact tangent is exactly `Sᵀ (∂F/∂r) S`.
//!
//! Cell-centre points never sit on an element edge, so no point is shared by two elements and no
//! force is counted twice. Their spacing `a/n` should stay below the size of the contact patch
//! expected on the target, or the target can slip between points.

use super::ContactError;
use crate::ancf::element::ElementCoords;
use crate::ancf::shape::{ElementTable, N_SHAPE};
use nalgebra::Vector3;

/// Default number of contact points per element side.
pub const DEFAULT_POINTS_PER_SIDE: usize = 4;

/// How contact points are placed on each element.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ContactSampling {
    /// Points per element side `n` (`n²` points per element), 1 to 16.
    pub per_side: usize,
}

impl Default for ContactSampling {
    fn default() -> Self {
        Self {
            per_side: DEFAULT_POINTS_PER_SIDE,
        }
    }
}

/// Shape-function values at the contact points of one element size.
#[derive(Clone, Debug)]
pub struct SampleTable {
    /// `(ξ, η)` of each point.
    pub xi_eta: Vec<(f64, f64)>,
    /// `S_k(ξ, η)` for the 12 slots at each point (position slots dimensionless, slope slots m).
    pub shape: Vec<[f64; N_SHAPE]>,
    /// Bound of the points' spread used by the broad phase (see
    /// [`super::broad_phase::SampleBound`]).
    pub bound: super::broad_phase::SampleBound,
}

impl SampleTable {
    /// Tabulates the points of `sampling` on elements of `table`'s size.
    pub fn new(table: &ElementTable, sampling: ContactSampling) -> Result<Self, ContactError> {
        let n = sampling.per_side;
        if !(1..=16).contains(&n) {
            return Err(ContactError::invalid(
                "contact.points_per_side",
                format!("must lie in 1..=16, got {n}"),
            ));
        }
        let mut xi_eta = Vec::with_capacity(n * n);
        let mut shape = Vec::with_capacity(n * n);
        for j in 0..n {
            for i in 0..n {
                let (xi, eta) = ((i as f64 + 0.5) / n as f64, (j as f64 + 0.5) / n as f64);
                xi_eta.push((xi, eta));
                shape.push(table.polynomials.sample(xi, eta).s);
            }
        }
        let bound = super::broad_phase::SampleBound::new(&shape);
        Ok(Self {
            xi_eta,
            shape,
            bound,
        })
    }

    /// Number of points per element.
    pub fn len(&self) -> usize {
        self.shape.len()
    }

    /// Whether there are no points (never, for a valid sampling).
    pub fn is_empty(&self) -> bool {
        self.shape.is_empty()
    }
}

/// `Σ_k S_k e_k`: the point's position (from nodal coordinates) or velocity (from their rates).
#[inline]
pub fn interpolate(shape: &[f64; N_SHAPE], e: &ElementCoords) -> Vector3<f64> {
    let mut r = Vector3::zeros();
    for k in 0..N_SHAPE {
        r += Vector3::from(e[k]) * shape[k];
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ancf::mesh::Mesh;

    #[test]
    fn points_of_a_flat_element_sit_at_their_material_coordinates() {
        // Undeformed flat 2 m x 1 m element: r(ξ, η) = (a ξ, b η, 0) exactly (the element
        // reproduces linear fields), and a rigid translation moves every point with it.
        let mesh = Mesh::rectangular_plate(2.0, 1.0, 1, 1).unwrap();
        let table = SampleTable::new(&mesh.tables[0], ContactSampling { per_side: 3 }).unwrap();
        let mut q = mesh.reference_vector();
        let e = mesh.element_coords(&q, 0);
        for (s, &(xi, eta)) in table.shape.iter().zip(&table.xi_eta) {
            let r = interpolate(s, &e);
            assert!((r - Vector3::new(2.0 * xi, eta, 0.0)).norm() < 1e-13);
        }
        for n in 0..mesh.node_count() {
            q[9 * n + 2] += 0.7;
        }
        let e = mesh.element_coords(&q, 0);
        let r = interpolate(&table.shape[4], &e);
        assert!((r - Vector3::new(1.0, 0.5, 0.7)).norm() < 1e-13);
        assert_eq!(table.len(), 9);
        assert!(SampleTable::new(&mesh.tables[0], ContactSampling { per_side: 0 }).is_err());
    }
}
