//! Broad phase: which net elements can touch the target now.
//!
//! Each element's contact points are enclosed in a sphere computed from its four nodes in a few
//! flops ([`SampleBound::element_sphere`]); the target is enclosed in its bounding sphere
//! ([`super::shape::TargetShape::bounding_radius`]). Only elements whose sphere meets the
//! target's go on to the narrow phase, so the expensive work (points, point queries, force
//! Jacobians) grows with the number of elements near the target, not with the size of the net;
//! the sphere test itself is a handful of operations per element.
//!
//! The element sphere is rigorous, not a heuristic. A point is `p = Σ_k S_k e_k`; the four
//! position functions sum to one, so with `c` the mean of the node positions,
//! `p - c = Σ_k S^r_k (r_k - c) + Σ_k (S^x_k r_x,k + S^y_k r_y,k)` and
//! `|p - c| ≤ Σ|S^r| max|r_k - c| + Σ|S^x| max|r_x| + Σ|S^y| max|r_y|`, the three sums taken
//! at their largest over the element's sample points ([`SampleBound`], tabulated once).
//!
//! A bounding-volume hierarchy would pay off for mesh targets with many faces or for net
//! self-contact; for one convex target a linear sweep over spheres is cheaper than keeping one.

use crate::ancf::shape::N_SHAPE;
use nalgebra::Vector3;

/// Largest sums of shape-function magnitudes over the sample points of one element size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleBound {
    /// `max Σ_k |S^r_k|` over the points (dimensionless, ≥ 1).
    pub position: f64,
    /// `max Σ_k |S^x_k|` (m).
    pub slope_x: f64,
    /// `max Σ_k |S^y_k|` (m).
    pub slope_y: f64,
}

/// A sphere (m, inertial frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoundingSphere {
    /// Centre (m).
    pub centre: Vector3<f64>,
    /// Radius (m).
    pub radius: f64,
}

impl SampleBound {
    /// The bound of points with shape values `shape` (slots ordered node by node:
    /// position, slope x, slope y).
    pub fn new(shape: &[[f64; N_SHAPE]]) -> Self {
        let mut b = SampleBound {
            position: 0.0,
            slope_x: 0.0,
            slope_y: 0.0,
        };
        for s in shape {
            let sum = |j: usize| (0..4).map(|k| s[3 * k + j].abs()).sum::<f64>();
            b.position = b.position.max(sum(0));
            b.slope_x = b.slope_x.max(sum(1));
            b.slope_y = b.slope_y.max(sum(2));
        }
        b
    }

    /// A sphere holding all the sample points of the element with nodal vectors `nodes`
    /// (`[r, r_x, r_y]` per node, element node order).
    pub fn element_sphere(&self, nodes: &[[Vector3<f64>; 3]; 4]) -> BoundingSphere {
        let centre = (nodes[0][0] + nodes[1][0] + nodes[2][0] + nodes[3][0]) * 0.25;
        let (mut dr, mut sx, mut sy) = (0.0_f64, 0.0_f64, 0.0_f64);
        for n in nodes {
            dr = dr.max((n[0] - centre).norm());
            sx = sx.max(n[1].norm());
            sy = sy.max(n[2].norm());
        }
        BoundingSphere {
            centre,
            radius: self.position * dr + self.slope_x * sx + self.slope_y * sy,
        }
    }
}

/// Indices (ascending) of the elements whose sphere meets the sphere of `centre` and
/// `radius` (m), written to `near`.
pub fn elements_near(
    spheres: &[BoundingSphere],
    centre: &Vector3<f64>,
    radius: f64,
    near: &mut Vec<usize>,
) {
    near.clear();
    near.extend(spheres.iter().enumerate().filter_map(|(i, s)| {
        let r = s.radius + radius;
        ((s.centre - centre).norm_squared() <= r * r).then_some(i)
    }));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ancf::mesh::Mesh;
    use crate::ancf::shape::ElementTable;
    use crate::contact::points::{interpolate, ContactSampling, SampleTable};

    fn nodes_of(e: &crate::ancf::element::ElementCoords) -> [[Vector3<f64>; 3]; 4] {
        std::array::from_fn(|k| std::array::from_fn(|j| Vector3::from(e[3 * k + j])))
    }

    #[test]
    fn element_sphere_holds_every_sample_point_of_a_distorted_element() {
        let table = ElementTable::new(1.0, 0.8);
        let samples = SampleTable::new(&table, ContactSampling { per_side: 6 }).unwrap();
        // A strongly distorted element: nodes moved and slopes twisted and stretched.
        let mut e = [[0.0; 3]; 12];
        let pos = [
            [0.0, 0.0, 0.0],
            [1.2, 0.1, 0.3],
            [0.9, 1.0, -0.4],
            [-0.1, 0.7, 0.2],
        ];
        for k in 0..4 {
            e[3 * k] = pos[k];
            e[3 * k + 1] = [1.5 - 0.3 * k as f64, 0.4, -0.8 + 0.5 * k as f64];
            e[3 * k + 2] = [0.3 * k as f64, -1.2, 0.9];
        }
        let s = samples.bound.element_sphere(&nodes_of(&e));
        let mut worst = 0.0_f64;
        for sh in &samples.shape {
            worst = worst.max((interpolate(sh, &e) - s.centre).norm() / s.radius);
        }
        assert!(worst <= 1.0, "a point lies {worst} radii from the centre");
        assert!(worst > 0.2, "bound uselessly loose: {worst}");
    }

    #[test]
    fn selection_is_exactly_the_elements_within_reach_and_local() {
        // A 40 m × 40 m flat plate of 1 m elements; sphere of radius 2 m 1.5 m above its middle.
        let mesh = Mesh::rectangular_plate(40.0, 40.0, 40, 40).unwrap();
        let samples = SampleTable::new(&mesh.tables[0], ContactSampling::default()).unwrap();
        let q = mesh.reference_vector();
        let spheres: Vec<_> = (0..mesh.elements.len())
            .map(|el| {
                samples
                    .bound
                    .element_sphere(&nodes_of(&mesh.element_coords(&q, el)))
            })
            .collect();
        let c = Vector3::new(20.0, 20.0, 1.5);
        let mut near = Vec::new();
        elements_near(&spheres, &c, 2.0, &mut near);
        let brute: Vec<usize> = (0..spheres.len())
            .filter(|&i| (spheres[i].centre - c).norm() <= spheres[i].radius + 2.0)
            .collect();
        assert_eq!(near, brute);
        // Every element holding a point within 2 m of the centre is selected...
        for el in 0..mesh.elements.len() {
            let e = mesh.element_coords(&q, el);
            if samples
                .shape
                .iter()
                .any(|s| (interpolate(s, &e) - c).norm() <= 2.0)
            {
                assert!(near.contains(&el), "element {el} missed");
            }
        }
        // ...and the selection is local: a few dozen of the 1600 elements.
        assert!(near.len() < 40, "{} elements selected", near.len());
    }
}
