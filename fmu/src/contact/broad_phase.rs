//! Broad phase: which net elements can touch the target this step.
//!
//! Each element gets an axis-aligned bounding box (AABB) from its four nodes, inflated to
//! cover the bulge of the Hermite surface between them ([`element_aabb`]); the target is
//! enclosed in its bounding sphere. Only elements whose box meets the sphere (plus a margin)
//! go on to the narrow phase, so the expensive work (shape functions at the sample points,
//! point queries, force Jacobians) grows with the number of elements near the target, not
//! with the size of the net. The box test itself is a few comparisons per element.
//!
//! A bounding-volume hierarchy would pay off for net self-contact or many targets; for one
//! target a linear sweep over boxes is cheaper than maintaining one.

use nalgebra::Vector3;

/// Axis-aligned bounding box (m, inertial frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Lower corner (m).
    pub min: Vector3<f64>,
    /// Upper corner (m).
    pub max: Vector3<f64>,
}

impl Aabb {
    /// The smallest box holding all `points`.
    pub fn from_points<'a>(points: impl IntoIterator<Item = &'a Vector3<f64>>) -> Self {
        let mut b = Aabb {
            min: Vector3::repeat(f64::INFINITY),
            max: Vector3::repeat(f64::NEG_INFINITY),
        };
        for p in points {
            b.min = b.min.inf(p);
            b.max = b.max.sup(p);
        }
        b
    }

    /// The box grown by `margin` (m) on every side.
    pub fn inflated(&self, margin: f64) -> Self {
        Aabb {
            min: self.min - Vector3::repeat(margin),
            max: self.max + Vector3::repeat(margin),
        }
    }

    /// Whether the box and the sphere of `centre` and `radius` (m) overlap (Arvo's test:
    /// squared distance from the centre to the box against the squared radius).
    pub fn intersects_sphere(&self, centre: &Vector3<f64>, radius: f64) -> bool {
        let closest = centre.sup(&self.min).inf(&self.max);
        (closest - centre).norm_squared() <= radius * radius
    }

    /// Whether `p` lies inside the box (boundary included).
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        (0..3).all(|i| p[i] >= self.min[i] && p[i] <= self.max[i])
    }
}

/// Bounding box of an ANCF plate element of size `a` × `b` (m) from its nodal coordinates
/// `[r, r_x, r_y]` at the four nodes (m, m/m, m/m).
///
/// The surface `r(ξ, η) = Σ S_i e_i` is the nodal positions blended by the corner functions
/// (which sum to one) plus the slope terms `a S_2k r_x + b S_3k r_y`. Each slope shape function
/// is bounded by `|S| ≤ (4/27) a` or `(4/27) b` (the cubic Hermite bound, `max ξ(1-ξ)² = 4/27`),
/// but the corner functions of this non-tensor-product element overshoot [0, 1] by up to about
/// 1/8, so the box of the nodes is inflated by `0.5 max|a r_x| + 0.5 max|b r_y| + 0.25 d`
/// where `d` is the largest node-to-node span: generous, verified by dense sampling in the
/// contact tests.
pub fn element_aabb(nodes: &[[Vector3<f64>; 3]; 4], a: f64, b: f64) -> Aabb {
    let boxed = Aabb::from_points(nodes.iter().map(|n| &n[0]));
    let slope = nodes
        .iter()
        .map(|n| a * n[1].norm() + b * n[2].norm())
        .fold(0.0, f64::max);
    let span = (boxed.max - boxed.min).norm();
    boxed.inflated(0.5 * slope + 0.25 * span)
}

/// Broad phase against one target: indices of the elements whose box meets the target's
/// bounding sphere (`centre`, `radius` + `margin`, m), in increasing order, written to `near`.
pub fn elements_near_sphere(
    boxes: &[Aabb],
    centre: &Vector3<f64>,
    radius: f64,
    margin: f64,
    near: &mut Vec<usize>,
) {
    near.clear();
    let r = radius + margin;
    near.extend(
        boxes
            .iter()
            .enumerate()
            .filter(|(_, b)| b.intersects_sphere(centre, r))
            .map(|(i, _)| i),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_box_overlap_matches_distance() {
        let b = Aabb {
            min: Vector3::new(0.0, 0.0, 0.0),
            max: Vector3::new(1.0, 1.0, 1.0),
        };
        // Corner region: distance from (2,2,2) to the box is sqrt(3).
        let c = Vector3::new(2.0, 2.0, 2.0);
        assert!(b.intersects_sphere(&c, 3.0_f64.sqrt() + 1e-12));
        assert!(!b.intersects_sphere(&c, 3.0_f64.sqrt() - 1e-9));
        // Centre inside.
        assert!(b.intersects_sphere(&Vector3::new(0.5, 0.5, 0.5), 1e-3));
    }

    #[test]
    fn selection_is_exactly_the_boxes_within_reach_and_local() {
        // A 100 × 100 grid of unit boxes in z = 0; a sphere of radius 2.5 at height 1 above
        // (50.5, 50.5): only boxes with a point within 2.5 m are kept, checked by brute force.
        let mut boxes = Vec::new();
        for i in 0..100 {
            for j in 0..100 {
                let min = Vector3::new(i as f64, j as f64, 0.0);
                boxes.push(Aabb {
                    min,
                    max: min + Vector3::new(1.0, 1.0, 0.0),
                });
            }
        }
        let c = Vector3::new(50.5, 50.5, 1.0);
        let mut near = Vec::new();
        elements_near_sphere(&boxes, &c, 2.0, 0.5, &mut near);
        let brute: Vec<usize> = (0..boxes.len())
            .filter(|&k| {
                let b = &boxes[k];
                let dx = (b.min.x - c.x).max(0.0).max(c.x - b.max.x);
                let dy = (b.min.y - c.y).max(0.0).max(c.y - b.max.y);
                (dx * dx + dy * dy + 1.0).sqrt() <= 2.5
            })
            .collect();
        assert_eq!(near, brute);
        // A disc of radius sqrt(2.5² - 1) = 2.29 m around the centre: 5 × 5 boxes, not 10 000.
        assert_eq!(near.len(), 25);
    }
}
