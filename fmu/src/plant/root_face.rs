//! Contact between the target and the spacecraft's front face: the plane of the root ring
//! (`y = -y_root` in the spacecraft body frame), a rigid disc of the ring's circumradius that
//! closes the pocket's bottom. Without it a target pushed back through the pocket would pass
//! through the spacecraft.
//!
//! One contact point: the target's support point towards the face, `p = r_t + R_t s(R_tᵀ n)`
//! with `n = R_sc ŷ` (the face's inward normal points along -y_sc, into the pocket; `s` the
//! shape's support function, [`TargetShape::support_point`]). Penetration
//! `δ = ŷ · R_scᵀ (p - r_sc) + y_root` (m), counted when `δ > 0` and `p` lies within the ring's
//! circumradius of the axis. The normal force is the net-target law (Hertz `K δ^1.5` with the
//! hysteretic damping of `contact.damping_model`, the same stiffness and restitution) and
//! friction the same regularised Coulomb law. The approach speed `v0` that scales the damping
//! is the penetration rate at first contact, kept by the plant for the contact's duration.
//!
//! Exact for a sphere; a box face or cylinder cap parallel to the plane is represented by one
//! of its deepest points (the force is right, its line of action may be off by up to the face's
//! half-size).

use nalgebra::{Matrix3, Vector3};

use super::body::BodyState;
use crate::contact::friction::Friction;
use crate::contact::law::NormalLaw;
use crate::contact::shape::TargetShape;

/// The front face of the spacecraft as a contact surface.
#[derive(Debug, Clone)]
pub struct RootFace {
    /// Distance of the face plane ahead of the spacecraft's centre of mass (m).
    pub y_root: f64,
    /// Radius of the face about the axis (m), the root ring's circumradius.
    pub radius: f64,
}

/// Forces of one face contact (inertial frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaceContact {
    /// Contact point (m).
    pub point: Vector3<f64>,
    /// Penetration (m).
    pub penetration: f64,
    /// Normal force magnitude (N).
    pub normal_force: f64,
    /// Force of the face on the target (N); the spacecraft gets its opposite at `point`.
    pub on_target: Vector3<f64>,
}

impl FaceContact {
    /// Torque on the target about its centre, in its body frame (N m).
    pub fn target_torque_body(&self, target: &BodyState) -> Vector3<f64> {
        target
            .q
            .inverse_transform_vector(&(self.point - target.r).cross(&self.on_target))
    }

    /// Torque on the spacecraft about its centre, in its body frame (N m).
    pub fn spacecraft_torque_body(&self, sc: &BodyState) -> Vector3<f64> {
        sc.q.inverse_transform_vector(&(self.point - sc.r).cross(&(-self.on_target)))
    }
}

impl RootFace {
    /// Penetration (m) of `target` (shape `shape`) into the face of `sc`, the contact point
    /// (inertial, m) and the face normal `n` (inertial, pointing from the pocket to the face);
    /// `None` when the deepest point lies outside the face's radius.
    fn penetration(
        &self,
        shape: &TargetShape,
        sc: &BodyState,
        target: &BodyState,
    ) -> Option<(f64, Vector3<f64>, Vector3<f64>)> {
        let n = sc.q * Vector3::y();
        let s = shape.support_point(&target.q.inverse_transform_vector(&n));
        let p = target.r + target.q * s;
        let local = sc.q.inverse_transform_vector(&(p - sc.r));
        if local.x.hypot(local.z) > self.radius {
            return None;
        }
        Some((local.y + self.y_root, p, n))
    }

    /// The contact at the given (θ-point) body states, or `None` when apart. `v0_start`: the
    /// approach speed at first contact (m/s), if known; else the current penetration rate.
    pub fn contact(
        &self,
        shape: &TargetShape,
        law: &NormalLaw,
        friction: &Friction,
        sc: &BodyState,
        target: &BodyState,
        v0_start: Option<f64>,
    ) -> Option<FaceContact> {
        let (delta, p, n) = self.penetration(shape, sc, target)?;
        if delta <= 0.0 {
            return None;
        }
        // Velocity of the target's material point at p relative to the spacecraft's.
        let v_rel = target.point_velocity(&p) - sc.point_velocity(&p);
        let rate = n.dot(&v_rel);
        let v0 = v0_start.unwrap_or(rate).max(law.min_approach_speed);
        let nf = law.force(delta, rate, v0);
        let slip = (Matrix3::identity() - n * n.transpose()) * v_rel;
        let fr = friction.force(nf.force, &slip);
        Some(FaceContact {
            point: p,
            penetration: delta,
            normal_force: nf.force,
            on_target: -nf.force * n + fr.force,
        })
    }

    /// The penetration rate (m/s) of `target` into the face of `sc` when they overlap.
    pub fn approach_rate(
        &self,
        shape: &TargetShape,
        sc: &BodyState,
        target: &BodyState,
    ) -> Option<f64> {
        let (delta, p, n) = self.penetration(shape, sc, target)?;
        if delta <= 0.0 {
            return None;
        }
        Some(n.dot(&(target.point_velocity(&p) - sc.point_velocity(&p))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::friction::Regularisation;
    use nalgebra::UnitQuaternion;

    fn law() -> NormalLaw {
        NormalLaw {
            stiffness: 1e8,
            restitution: 0.5,
            ..NormalLaw::default()
        }
    }

    fn friction(mu: f64) -> Friction {
        Friction {
            coefficient: mu,
            slip_speed: 1e-3,
            regularisation: Regularisation::Tanh,
        }
    }

    #[test]
    fn a_sphere_pressed_on_the_face_gets_the_hertz_force_along_the_axis() {
        let face = RootFace {
            y_root: 1.0,
            radius: 7.5,
        };
        let shape = TargetShape::sphere(2.0).unwrap();
        // Spacecraft turned 30 deg about z, at an offset; the sphere 1 mm into its face.
        let q = UnitQuaternion::from_scaled_axis(Vector3::z() * std::f64::consts::FRAC_PI_6);
        let sc = BodyState {
            r: Vector3::new(1.0, 2.0, -1.0),
            v: Vector3::zeros(),
            q,
            w: Vector3::zeros(),
        };
        let axis = q * Vector3::y();
        let target = BodyState::at(sc.r - axis * (1.0 + 2.0 - 1e-3));
        let c = face
            .contact(&shape, &law(), &friction(0.3), &sc, &target, None)
            .expect("in contact");
        assert!((c.penetration - 1e-3).abs() < 1e-12);
        let k = law().stiffness * 1e-3f64.powf(1.5);
        assert!(
            (c.normal_force - k).abs() < 1e-9 * k,
            "{} vs {k}",
            c.normal_force
        );
        // Pushed back into the pocket, along -y_sc; no torque on a sphere.
        assert!((c.on_target + axis * k).norm() < 1e-9 * k);
        assert!(c.target_torque_body(&target).norm() < 1e-9 * k);
        // The spacecraft's torque about its centre: the point lies on its axis, so none.
        assert!(c.spacecraft_torque_body(&sc).norm() < 1e-6 * k);
        // Apart: 1 mm clear, or outside the face's radius.
        let clear = BodyState::at(sc.r - axis * (1.0 + 2.0 + 1e-3));
        assert!(face
            .contact(&shape, &law(), &friction(0.3), &sc, &clear, None)
            .is_none());
        let off = BodyState::at(target.r + q * Vector3::x() * 8.0);
        assert!(face
            .contact(&shape, &law(), &friction(0.3), &sc, &off, None)
            .is_none());
    }

    #[test]
    fn a_box_corner_touches_first_and_sliding_gives_coulomb_friction() {
        let face = RootFace {
            y_root: 1.0,
            radius: 7.5,
        };
        let shape = TargetShape::cuboid(Vector3::new(0.5, 0.5, 0.5)).unwrap();
        let sc = BodyState::at(Vector3::zeros());
        // A box turned 45 deg about z: its deepest edge points at the face; 2 mm in.
        let q = UnitQuaternion::from_scaled_axis(Vector3::z() * std::f64::consts::FRAC_PI_4);
        let reach = 0.5 * std::f64::consts::SQRT_2;
        let mut target = BodyState {
            r: Vector3::new(0.0, -1.0 - reach + 2e-3, 0.0),
            v: Vector3::new(0.0, 0.0, 0.5),
            q,
            w: Vector3::zeros(),
        };
        let c = face
            .contact(&shape, &law(), &friction(0.3), &sc, &target, Some(0.0))
            .expect("in contact");
        assert!((c.penetration - 2e-3).abs() < 1e-12);
        // Sliding along z at 0.5 m/s >> the 1 mm/s slip speed: friction is mu F_n against it.
        let mu_fn = 0.3 * c.normal_force;
        assert!(
            (c.on_target.z + mu_fn).abs() < 1e-6 * mu_fn,
            "{:?}",
            c.on_target
        );
        assert!((c.on_target.y + c.normal_force).abs() < 1e-9 * c.normal_force);
        target.v = Vector3::zeros();
        assert_eq!(face.approach_rate(&shape, &sc, &target), Some(0.0));
    }
}
