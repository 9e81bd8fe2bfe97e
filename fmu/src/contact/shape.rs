//! Target shapes and the point query the contact needs: how deep a point of the net is inside
//! the target, the outward surface normal there, and how that normal turns as the point moves.
//!
//! - [`TargetShape::Sphere`] is analytic (the paper's target, a 2.13 m sphere).
//! - [`TargetShape::Box`], [`TargetShape::Cylinder`] and [`TargetShape::ConvexMesh`] are
//!   answered by parry3d-f64 0.31 point projections (`PointQuery::project_local_point` with
//!   `solid = false`, so a point inside is projected onto the boundary; GJK/EPA for the mesh).
//!
//! **Why a conversion boundary.** parry3d-f64 0.31 speaks glam types (`DVec3`, `Pose`); the
//! rest of NetPocket (the ANCF net, rigid bodies, the Newton system) speaks nalgebra 0.35. The
//! older parry 0.25 line would speak nalgebra, but pinning it would drag a second, older
//! nalgebra into the build and freeze us on an unmaintained parry. So parry's types appear in
//! this module only, inside [`TargetShape::probe`]: a query point is converted to `DVec3`, the
//! projection back to nalgebra, three numbers each way. Everything is in the target's body
//! frame, so no pose crosses the boundary.
//!
//! All queries here are in the **target body frame** (origin at its centre of mass);
//! `coupling` rotates them into the inertial frame.

use super::ContactError;
use nalgebra::{Matrix3, Vector3};
use parry3d_f64::math::Vector as PVec;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::{ConvexPolyhedron, Cuboid, Cylinder, Shape, SupportMap};

/// The geometry of a rigid target, in its body frame (origin at the centre of mass).
#[derive(Clone, Debug)]
pub enum TargetShape {
    /// Sphere of `radius` (m) centred on the body origin.
    Sphere {
        /// Radius (m).
        radius: f64,
    },
    /// Box with the given half extents (m) along the body axes.
    Box(Cuboid),
    /// Cylinder along the body y axis (parry's convention).
    Cylinder(Cylinder),
    /// Convex polyhedron (the hull of the given vertices).
    ConvexMesh(ConvexPolyhedron),
}

/// The answer of a point query against a target, in the target body frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceProbe {
    /// Penetration `δ` (m): distance from the point to the surface, positive inside.
    pub penetration: f64,
    /// Outward unit normal `n` of the surface at the closest surface point.
    pub normal: Vector3<f64>,
    /// `∂n/∂p` (1/m): how the normal turns as the query point moves (meaningful when `δ > 0`;
    /// zero on flat faces, `(I - n nᵀ)/|p|` for the sphere).
    pub normal_gradient: Matrix3<f64>,
}

fn to_parry(v: &Vector3<f64>) -> PVec {
    PVec::new(v.x, v.y, v.z)
}

fn from_parry(v: PVec) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

fn check_length(name: &'static str, value: f64) -> Result<(), ContactError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ContactError::invalid(
            name,
            format!("must be finite and > 0 m, got {value}"),
        ))
    }
}

impl TargetShape {
    /// A sphere of `radius` (m).
    pub fn sphere(radius: f64) -> Result<Self, ContactError> {
        check_length("target.radius", radius)?;
        Ok(Self::Sphere { radius })
    }

    /// A box of half extents `(hx, hy, hz)` (m) along the body axes.
    pub fn cuboid(half_extents: Vector3<f64>) -> Result<Self, ContactError> {
        check_length("target.half_extents.x", half_extents.x)?;
        check_length("target.half_extents.y", half_extents.y)?;
        check_length("target.half_extents.z", half_extents.z)?;
        Ok(Self::Box(Cuboid::new(to_parry(&half_extents))))
    }

    /// A cylinder along the body y axis of `half_height` and `radius` (m).
    pub fn cylinder(half_height: f64, radius: f64) -> Result<Self, ContactError> {
        check_length("target.half_height", half_height)?;
        check_length("target.radius", radius)?;
        Ok(Self::Cylinder(Cylinder::new(half_height, radius)))
    }

    /// The convex hull of `vertices` (m, body frame; the origin should be the centre of mass).
    pub fn convex_hull(vertices: &[Vector3<f64>]) -> Result<Self, ContactError> {
        if let Some((i, _)) = vertices
            .iter()
            .enumerate()
            .find(|(_, v)| !v.iter().all(|c| c.is_finite()))
        {
            return Err(ContactError::invalid(
                "target.vertices",
                format!("vertex {i} is not finite"),
            ));
        }
        let pts: Vec<PVec> = vertices.iter().map(to_parry).collect();
        ConvexPolyhedron::from_convex_hull(&pts)
            .map(Self::ConvexMesh)
            .ok_or_else(|| {
                ContactError::invalid(
                    "target.vertices",
                    format!(
                        "the {} vertices span no volume (degenerate hull)",
                        vertices.len()
                    ),
                )
            })
    }

    /// Radius (m) of a sphere about the body origin that contains the shape: the broad phase
    /// tests net elements against it.
    pub fn bounding_radius(&self) -> f64 {
        match self {
            Self::Sphere { radius } => *radius,
            Self::Box(c) => c.half_extents.length(),
            Self::Cylinder(c) => c.half_height.hypot(c.radius),
            Self::ConvexMesh(m) => m.points().iter().map(|p| p.length()).fold(0.0, f64::max),
        }
    }

    /// Whether the body-frame point `p` (m) is certainly not inside the shape, without the
    /// probe's normal: for the sphere exactly when [`TargetShape::probe`] would report no
    /// penetration (`radius - |p| <= 0`), for the other shapes when `p` lies beyond
    /// `bounding_radius` (m, [`TargetShape::bounding_radius`], passed in because a convex
    /// mesh's is a loop over its vertices). The contact loop skips its far samples with it.
    pub fn certainly_outside(&self, p: &Vector3<f64>, bounding_radius: f64) -> bool {
        match self {
            Self::Sphere { radius } => p.norm() >= *radius,
            _ => p.norm() > bounding_radius,
        }
    }

    /// The point of the shape farthest along `dir` (body frame, m; `dir` need not be a unit
    /// vector): the support function, parry's `SupportMap::local_support_point` (analytic for
    /// the sphere). On a face or edge normal to `dir` any point of it may be returned.
    pub fn support_point(&self, dir: &Vector3<f64>) -> Vector3<f64> {
        match self {
            Self::Sphere { radius } => {
                let d = dir.norm();
                if d > 0.0 {
                    dir * (*radius / d)
                } else {
                    Vector3::zeros()
                }
            }
            Self::Box(c) => from_parry(c.local_support_point(to_parry(dir))),
            Self::Cylinder(c) => from_parry(c.local_support_point(to_parry(dir))),
            Self::ConvexMesh(m) => from_parry(m.local_support_point(to_parry(dir))),
        }
    }

    /// Penetration, outward normal and normal gradient at the body-frame point `p` (m).
    pub fn probe(&self, p: &Vector3<f64>) -> SurfaceProbe {
        match self {
            Self::Sphere { radius } => {
                let d = p.norm();
                let normal = if d > 1e-12 * radius {
                    p / d
                } else {
                    Vector3::z()
                };
                let normal_gradient = if d > 1e-12 * radius {
                    (Matrix3::identity() - normal * normal.transpose()) / d
                } else {
                    Matrix3::zeros()
                };
                SurfaceProbe {
                    penetration: radius - d,
                    normal,
                    normal_gradient,
                }
            }
            Self::Box(c) => flat_faced_probe(c, p),
            Self::ConvexMesh(m) => flat_faced_probe(m, p),
            Self::Cylinder(c) => {
                let probe = flat_faced_probe(c, p);
                // On the curved side the normal is radial, n = (x, 0, z)/ρ, so
                // ∂n/∂p = (I - e_y e_yᵀ - n nᵀ)/ρ; on the caps it is constant.
                let rho = p.x.hypot(p.z);
                if probe.penetration > 0.0 && probe.normal.y.abs() < 0.5 && rho > 0.0 {
                    let n = probe.normal;
                    let ey = Vector3::y();
                    let g = (Matrix3::identity() - ey * ey.transpose() - n * n.transpose()) / rho;
                    SurfaceProbe {
                        normal_gradient: g,
                        ..probe
                    }
                } else {
                    probe
                }
            }
        }
    }
}

/// Point query of a parry shape whose interior points project onto flat faces (box, convex
/// polyhedron; cylinder caps and sides, the side's curvature added by the caller).
fn flat_faced_probe<S: PointQuery + Shape>(shape: &S, p: &Vector3<f64>) -> SurfaceProbe {
    let proj = shape.project_local_point(to_parry(p), false);
    let q = from_parry(proj.point);
    let gap = q - p;
    let dist = gap.norm();
    let scale = shape.compute_local_bounding_sphere().radius();
    let normal = if dist > 1e-12 * scale {
        if proj.is_inside {
            gap / dist
        } else {
            -gap / dist
        }
    } else {
        // On the surface: take the normal from a point nudged towards the shape's centre.
        let centre = from_parry(shape.compute_local_bounding_sphere().center());
        let inner = p + (centre - p) * 1e-6;
        let proj_in = shape.project_local_point(to_parry(&inner), false);
        let g = from_parry(proj_in.point) - inner;
        if g.norm() > 0.0 {
            g.normalize()
        } else {
            (p - centre).normalize()
        }
    };
    SurfaceProbe {
        penetration: if proj.is_inside { dist } else { -dist },
        normal,
        normal_gradient: Matrix3::zeros(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fd_normal_gradient(shape: &TargetShape, p: &Vector3<f64>) -> Matrix3<f64> {
        let h = 1e-6;
        let mut g = Matrix3::zeros();
        for j in 0..3 {
            let mut pp = *p;
            pp[j] += h;
            let mut pm = *p;
            pm[j] -= h;
            g.set_column(
                j,
                &((shape.probe(&pp).normal - shape.probe(&pm).normal) / (2.0 * h)),
            );
        }
        g
    }

    #[test]
    fn sphere_probe_is_radius_minus_distance() {
        let s = TargetShape::sphere(2.13).unwrap();
        let p = Vector3::new(1.0, -1.5, 0.8);
        let pr = s.probe(&p);
        assert!((pr.penetration - (2.13 - p.norm())).abs() < 1e-15);
        assert!((pr.normal - p / p.norm()).norm() < 1e-15);
        assert!((pr.normal_gradient - fd_normal_gradient(&s, &p)).norm() < 1e-7);
        assert!(s.probe(&Vector3::new(3.0, 0.0, 0.0)).penetration < 0.0);
    }

    #[test]
    fn support_points_are_the_farthest_points_along_a_direction() {
        let dir = Vector3::new(0.3, 1.0, -0.2);
        let s = TargetShape::sphere(2.0).unwrap().support_point(&dir);
        assert!((s - dir.normalize() * 2.0).norm() < 1e-15);
        // Box: the vertex with the signs of dir.
        let b = TargetShape::cuboid(Vector3::new(1.0, 2.0, 3.0))
            .unwrap()
            .support_point(&dir);
        assert!((b - Vector3::new(1.0, 2.0, -3.0)).norm() < 1e-12);
        // Cylinder about y: the rim point of the +y cap in the direction of dir's xz part.
        let c = TargetShape::cylinder(1.5, 0.5).unwrap().support_point(&dir);
        let xz = Vector3::new(0.3, 0.0, -0.2).normalize() * 0.5;
        assert!((c - Vector3::new(xz.x, 1.5, xz.z)).norm() < 1e-12, "{c:?}");
    }

    #[test]
    fn box_penetration_and_face_normal() {
        let b = TargetShape::cuboid(Vector3::new(1.0, 2.0, 0.5)).unwrap();
        let pr = b.probe(&Vector3::new(0.2, 0.3, 0.49));
        assert!((pr.penetration - 0.01).abs() < 1e-12);
        assert!((pr.normal - Vector3::z()).norm() < 1e-12);
        assert_eq!(pr.normal_gradient, Matrix3::zeros());
        let out = b.probe(&Vector3::new(0.2, 0.3, 0.6));
        assert!((out.penetration + 0.1).abs() < 1e-12);
        assert!((out.normal - Vector3::z()).norm() < 1e-12);
        assert!((b.bounding_radius() - (1.0f64 + 4.0 + 0.25).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn cylinder_side_curvature_matches_finite_differences() {
        let c = TargetShape::cylinder(1.0, 0.5).unwrap();
        let p = Vector3::new(0.3, 0.1, 0.38); // ρ = 0.484: 16 mm deep in the side
        let pr = c.probe(&p);
        let rho = p.x.hypot(p.z);
        assert!((pr.penetration - (0.5 - rho)).abs() < 1e-12);
        assert!((pr.normal - Vector3::new(p.x, 0.0, p.z) / rho).norm() < 1e-12);
        assert!((pr.normal_gradient - fd_normal_gradient(&c, &p)).norm() < 1e-6);
        let cap = c.probe(&Vector3::new(0.1, 0.99, 0.0));
        assert!(
            (cap.penetration - 0.01).abs() < 1e-12 && (cap.normal - Vector3::y()).norm() < 1e-12
        );
    }

    #[test]
    fn convex_mesh_of_a_cube_agrees_with_the_box() {
        let mut v = Vec::new();
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    v.push(Vector3::new(sx * 0.7, sy * 0.4, sz * 0.3));
                }
            }
        }
        let mesh = TargetShape::convex_hull(&v).unwrap();
        let cube = TargetShape::cuboid(Vector3::new(0.7, 0.4, 0.3)).unwrap();
        for p in [
            Vector3::new(0.1, 0.38, -0.1),
            Vector3::new(-0.65, 0.0, 0.1),
            Vector3::new(0.0, 0.0, -0.29),
        ] {
            let (a, b) = (mesh.probe(&p), cube.probe(&p));
            assert!(
                (a.penetration - b.penetration).abs() < 1e-9,
                "{p:?}: {a:?} vs {b:?}"
            );
            assert!((a.normal - b.normal).norm() < 1e-9);
        }
        assert!(TargetShape::convex_hull(&v[..2]).is_err());
    }

    #[test]
    fn bad_dimensions_are_named() {
        assert!(TargetShape::sphere(-1.0)
            .unwrap_err()
            .to_string()
            .contains("target.radius"));
        assert!(TargetShape::cuboid(Vector3::new(1.0, f64::NAN, 1.0))
            .unwrap_err()
            .to_string()
            .contains("target.half_extents.y"));
    }

    #[test]
    fn certainly_outside_agrees_with_the_probe() {
        let shapes = [
            TargetShape::sphere(0.7).unwrap(),
            TargetShape::cuboid(Vector3::new(0.4, 0.3, 0.5)).unwrap(),
            TargetShape::cylinder(0.5, 0.3).unwrap(),
        ];
        for shape in &shapes {
            let mut outside = 0;
            for i in 0..2000 {
                let f = i as f64;
                let p = Vector3::new((f * 0.37).sin(), (f * 0.73).cos(), (f * 1.31).sin()) * 1.2;
                if shape.certainly_outside(&p, shape.bounding_radius()) {
                    outside += 1;
                    assert!(shape.probe(&p).penetration <= 0.0, "{p:?} inside {shape:?}");
                }
            }
            assert!(outside > 100, "the test points reach outside: {outside}");
        }
        // The sphere's test is exact: a point just inside is not skipped.
        let s = TargetShape::Sphere { radius: 0.7 };
        let p = Vector3::new(0.0, 0.7 * (1.0 - 1e-15), 0.0);
        assert!(!s.certainly_outside(&p, 0.7) && s.probe(&p).penetration > 0.0);
    }
}
