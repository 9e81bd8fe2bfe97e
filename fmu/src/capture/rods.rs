//! The eight closing rods, hinged at the vertices of the root ring (docs/design/system.md §4).
//!
//! Spacecraft body frame B: the pocket axis is -y. Rod `i` is hinged at the octagon vertex
//! `h_i = (R cos phi_i, -y_root, R sin phi_i)`, `phi_i = (2 i + 1) pi / n` (the pocket mesh's rod
//! `i`, `crate::ancf::mesh::PocketGeometry::rod_angle`), with `R` the circumradius
//! of the ring (side `a`: `R = a / (2 sin(pi/n))`, 7.552 m for a = 5.78 m). Open, the rod points
//! along -y; it turns by `theta(t)` about the hinge axis `t_i = y x e_r,i`, tangent to the ring,
//! so that it folds inwards:
//!
//! `d_i(theta) = -cos(theta) y - sin(theta) e_r,i`, `r_i(s, t) = h_i + s d_i(theta(t))`,
//! with `s` the arc length from the hinge (0..L). `theta` follows the quintic from 0 to
//! `theta_close = asin((R - r_tip_closed) / L)` over `0..t_close`.

use nalgebra::Vector3;

use super::params::ParamError;
use super::quintic::QuinticStep;

/// Geometry and closing schedule of the rods.
#[derive(Debug, Clone, PartialEq)]
pub struct RodGeometry {
    /// Number of rods = net modules around the ring (8).
    pub n_rods: usize,
    /// Side of the regular root polygon a (m), 5.78 by default: the width of one net module.
    pub ring_side: f64,
    /// Distance of the root ring plane from the spacecraft centre of mass along -y (m), 1.0.
    pub y_root: f64,
    /// Rod length L (m), 12.0: the depth of a net module.
    pub rod_length: f64,
    /// Radius of the rod tips at full closure (m), 0.6.
    pub r_tip_closed: f64,
    /// Closing duration t_close (s), 10.0.
    pub t_close: f64,
}

impl Default for RodGeometry {
    fn default() -> Self {
        Self {
            n_rods: 8,
            ring_side: 5.78,
            y_root: 1.0,
            rod_length: 12.0,
            r_tip_closed: 0.6,
            t_close: 10.0,
        }
    }
}

/// Position, velocity and acceleration of a point on a rod, and the rod's direction (the slope
/// `dr/ds` prescribed on the net nodes along the rod) with its time derivatives. Body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RodPointMotion {
    /// Position r (m).
    pub position: Vector3<f64>,
    /// Velocity dr/dt (m/s).
    pub velocity: Vector3<f64>,
    /// Acceleration d2r/dt2 (m/s^2).
    pub acceleration: Vector3<f64>,
    /// Unit rod direction d = dr/ds (-).
    pub slope: Vector3<f64>,
    /// dd/dt (1/s).
    pub slope_rate: Vector3<f64>,
    /// d2d/dt2 (1/s^2).
    pub slope_accel: Vector3<f64>,
}

impl RodGeometry {
    /// Circumradius R = a / (2 sin(pi/n)) of the root polygon (m).
    pub fn circumradius(&self) -> f64 {
        self.ring_side / (2.0 * (std::f64::consts::PI / self.n_rods as f64).sin())
    }

    /// Inradius R cos(pi/n) of the root polygon (m): the widest sphere that fits the open pocket.
    pub fn inradius(&self) -> f64 {
        self.circumradius() * (std::f64::consts::PI / self.n_rods as f64).cos()
    }

    /// Checks the geometry; the error names the variable and the reason.
    pub fn validate(&self) -> Result<(), ParamError> {
        if self.n_rods < 3 {
            return Err(ParamError::new(
                "rods.n",
                format!("{} rods cannot form a ring (need >= 3)", self.n_rods),
            ));
        }
        ParamError::positive("ring.side", self.ring_side)?;
        ParamError::finite("ring.y_root", self.y_root)?;
        ParamError::positive("rod.length", self.rod_length)?;
        ParamError::positive("rod.t_close", self.t_close)?;
        if !self.r_tip_closed.is_finite() || self.r_tip_closed < 0.0 {
            return Err(ParamError::new(
                "rod.r_tip_closed",
                format!("must be finite and >= 0 m, got {}", self.r_tip_closed),
            ));
        }
        let r = self.circumradius();
        if self.r_tip_closed > r {
            return Err(ParamError::new(
                "rod.r_tip_closed",
                format!(
                    "{} m is beyond the ring circumradius {r:.4} m (ring.side = {} m): the rods would open outwards",
                    self.r_tip_closed, self.ring_side
                ),
            ));
        }
        if r - self.r_tip_closed > self.rod_length {
            return Err(ParamError::new(
                "rod.r_tip_closed",
                format!(
                    "rods of rod.length = {} m cannot reach radius {} m from the ring circumradius {r:.4} m (ring.side = {} m)",
                    self.rod_length, self.r_tip_closed, self.ring_side
                ),
            ));
        }
        Ok(())
    }

    /// Closing angle theta_close = asin((R - r_tip_closed) / L) (rad); 35.4 deg by default.
    pub fn theta_close(&self) -> f64 {
        ((self.circumradius() - self.r_tip_closed) / self.rod_length)
            .clamp(-1.0, 1.0)
            .asin()
    }

    /// The closing profile theta(t): quintic from 0 to theta_close over 0..t_close (rad).
    pub fn closing_profile(&self) -> QuinticStep {
        QuinticStep {
            t_start: 0.0,
            duration: self.t_close,
            amplitude: self.theta_close(),
        }
    }

    /// Azimuth phi_i = (2 i + 1) pi / n of hinge `i` about the y axis, measured from +x towards +z
    /// (rad): the same vertices as the pocket mesh's rods.
    pub fn hinge_azimuth(&self, i: usize) -> f64 {
        std::f64::consts::PI * (2 * i + 1) as f64 / self.n_rods as f64
    }

    /// Outward radial unit vector e_r,i = (cos phi_i, 0, sin phi_i) at hinge `i`.
    pub fn radial(&self, i: usize) -> Vector3<f64> {
        let phi = self.hinge_azimuth(i);
        Vector3::new(phi.cos(), 0.0, phi.sin())
    }

    /// Hinge point h_i (m, body frame): octagon vertex `i` in the plane y = -y_root.
    pub fn hinge_point(&self, i: usize) -> Vector3<f64> {
        self.circumradius() * self.radial(i) - self.y_root * Vector3::y()
    }

    /// Unit hinge axis t_i = y x e_r,i, tangent to the ring; a positive turn folds the rod inwards.
    pub fn hinge_axis(&self, i: usize) -> Vector3<f64> {
        Vector3::y().cross(&self.radial(i))
    }

    /// Rod angle theta (rad), rate (rad/s), acceleration (rad/s^2) at time `t` (s).
    pub fn rod_angle(&self, t: f64) -> super::quintic::ProfileSample {
        self.closing_profile().sample(t)
    }

    /// Motion of the point at arc length `s` (m, 0 at the hinge) on rod `i` at time `t` (s), body frame.
    ///
    /// With `d = -cos(theta) y - sin(theta) e_r` and `d' = dd/dtheta = sin(theta) y - cos(theta) e_r`
    /// (`d'' = -d`): `dd/dt = theta' d'`, `d2d/dt2 = theta'' d' - theta'^2 d`, and `r = h + s d`.
    pub fn rod_point(&self, i: usize, s: f64, t: f64) -> RodPointMotion {
        let th = self.rod_angle(t);
        self.rod_point_at_angle(i, s, th.value, th.rate, th.accel)
    }

    /// As [`Self::rod_point`], for a given rod angle `theta` (rad), rate (rad/s) and acceleration (rad/s^2).
    pub fn rod_point_at_angle(
        &self,
        i: usize,
        s: f64,
        theta: f64,
        rate: f64,
        accel: f64,
    ) -> RodPointMotion {
        let y = Vector3::y();
        let er = self.radial(i);
        let (sn, cs) = theta.sin_cos();
        let d = -cs * y - sn * er;
        let dp = sn * y - cs * er;
        let slope_rate = rate * dp;
        let slope_accel = accel * dp - rate * rate * d;
        RodPointMotion {
            position: self.hinge_point(i) + s * d,
            velocity: s * slope_rate,
            acceleration: s * slope_accel,
            slope: d,
            slope_rate,
            slope_accel,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_ring_has_the_design_circumradius() {
        let g = RodGeometry::default();
        assert!(
            (g.circumradius() - 7.552).abs() < 5e-4,
            "{}",
            g.circumradius()
        );
        // Polygon side from consecutive hinge points equals the design side.
        let side = (g.hinge_point(1) - g.hinge_point(0)).norm();
        assert!((side - 5.78).abs() < 1e-12);
        assert!((g.hinge_point(3).y + 1.0).abs() < 1e-15);
    }

    #[test]
    fn closing_angle_and_tip_depth_match_the_design_notes() {
        let g = RodGeometry::default();
        let theta = g.theta_close();
        assert!(
            (theta.to_degrees() - 35.4).abs() < 0.05,
            "{}",
            theta.to_degrees()
        );
        for i in 0..8 {
            let tip = g.rod_point(i, g.rod_length, g.t_close);
            let depth = -tip.position.y - g.y_root;
            assert!((depth - 9.78).abs() < 5e-3, "depth {depth}");
            let radius = (tip.position.x.powi(2) + tip.position.z.powi(2)).sqrt();
            assert!((radius - 0.6).abs() < 1e-12, "tip radius {radius}");
            // Open at t = 0: the rod is parallel to -y.
            let open = g.rod_point(i, g.rod_length, 0.0);
            assert!((open.slope + Vector3::y()).norm() < 1e-15);
        }
    }

    #[test]
    fn hinge_axis_is_tangent_and_the_rod_turns_about_it() {
        let g = RodGeometry::default();
        for i in 0..8 {
            let a = g.hinge_axis(i);
            assert!(a.dot(&g.radial(i)).abs() < 1e-15 && a.y.abs() < 1e-15);
            assert!((a.norm() - 1.0).abs() < 1e-15);
            // Rodrigues rotation of -y by theta about a gives the rod direction.
            let th: f64 = 0.4;
            let v = -Vector3::y();
            let rot = v * th.cos() + a.cross(&v) * th.sin() + a * a.dot(&v) * (1.0 - th.cos());
            let p = g.rod_point_at_angle(i, 1.0, th, 0.0, 0.0);
            assert!((rot - p.slope).norm() < 1e-14);
            // The rod keeps its length and stays in the plane of the axis and the hinge.
            let tip = g.rod_point_at_angle(i, g.rod_length, th, 0.0, 0.0).position;
            assert!(((tip - g.hinge_point(i)).norm() - 12.0).abs() < 1e-12);
            assert!((tip - g.hinge_point(i)).dot(&a).abs() < 1e-12);
        }
    }

    #[test]
    fn velocity_acceleration_and_slope_match_finite_differences() {
        let g = RodGeometry::default();
        let (i, s) = (3, 7.5);
        let h = 1e-5;
        for &t in &[1.0, 4.3, 8.8] {
            let p = g.rod_point(i, s, t);
            let pp = g.rod_point(i, s, t + h);
            let pm = g.rod_point(i, s, t - h);
            let v_fd = (pp.position - pm.position) / (2.0 * h);
            let a_fd = (pp.velocity - pm.velocity) / (2.0 * h);
            assert!((v_fd - p.velocity).norm() < 1e-8, "velocity at {t}");
            assert!((a_fd - p.acceleration).norm() < 1e-8, "acceleration at {t}");
            let d_fd = (pp.slope - pm.slope) / (2.0 * h);
            let dd_fd = (pp.slope_rate - pm.slope_rate) / (2.0 * h);
            assert!((d_fd - p.slope_rate).norm() < 1e-9);
            assert!((dd_fd - p.slope_accel).norm() < 1e-9);
            // The slope is dr/ds.
            let ds = 1e-4;
            let r_s = (g.rod_point(i, s + ds, t).position - g.rod_point(i, s - ds, t).position)
                / (2.0 * ds);
            assert!((r_s - p.slope).norm() < 1e-10);
        }
    }

    #[test]
    fn bad_geometry_is_refused_with_the_variable_named() {
        let g = RodGeometry {
            r_tip_closed: 9.0,
            ..RodGeometry::default()
        };
        assert_eq!(g.validate().unwrap_err().variable, "rod.r_tip_closed");
        let g = RodGeometry {
            rod_length: f64::NAN,
            ..RodGeometry::default()
        };
        assert_eq!(g.validate().unwrap_err().variable, "rod.length");
        let g = RodGeometry {
            rod_length: 5.0,
            ..RodGeometry::default()
        };
        assert_eq!(g.validate().unwrap_err().variable, "rod.r_tip_closed");
        assert!(RodGeometry::default().validate().is_ok());
    }
}
