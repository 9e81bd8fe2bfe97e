//! The winch cords: lines that run along the net's modules from the root ring to the mouth,
//! each reeled in by a torque-controlled winch (seed paper, section 3: "the rope net is kept in
//! a tensioned state through the contraction of the winches at the ends").
//!
//! A torque-controlled winch holds its cord at the commanded tension `T(t)` whatever the rods
//! and the target do: it reels in any slack that appears and pays line out when the net is
//! pulled harder than `T`. The closure is force-limited (what the target can feel through a
//! cord is bounded by `T`), unlike a kinematically shortened line, whose tension follows the
//! stretch it imposes.
//! `T(t) = T_hold s((t - t_start) / ramp)`, `s` the smoothstep `3 x² - 2 x³` clamped to
//! [0, 1], so the tension rises without a jerk.
//!
//! A cord slides freely through the nodes `r_0 .. r_{m-1}` of its path (an open path: its ends
//! are anchored at the root ring and at the winch on the mouth), so one tension acts all along
//! it. Its length is `L = sum_k l_k`, each segment's `l_k = sqrt(|e_k|² + ε²)` with
//! `e_k = r_{k+1} - r_k` and the softening `ε` = [`SEGMENT_SOFTENING`]; with
//! `w_k = e_k / l_k` and `g_k = dL/dr_k = w_{k-1} - w_k` (one term at either end), the force on
//! node k is `F_k = -T g_k`, the gradient of the winch's potential `V = T L`. Its stiffness is
//! the geometric one, `dF/dr = -T d²L/dr²`, which couples only neighbouring nodes.
//!
//! Why the softening: a cord's end node lies in slack cloth (the closed mouth's edge is folded
//! many times over), so nothing stops the tension pulling it onto its neighbour. With the
//! plain length `|e_k|` the force keeps its full magnitude `T` down to `|e_k| = 0` and flips
//! direction there: a jump that no Newton iteration can resolve (measured: the spin scenario
//! on the 1 m mesh stalled at a residual of 1e-3 N s on the mouth-edge nodes of the cords at
//! 9.3 s, at every step down to 3e-5 s). Softened, the force fades to zero over `|e_k| < ε`,
//! and is within 0.13 % of `T` for segments of 1 m (20 ε) or more.

use nalgebra::{Matrix3, Vector3};

use super::params::ParamError;

/// Softening length ε of the cord's segments (m): the net's mesh spacing (5 cm), below which a
/// cord between two nodes is not a straight line anyway.
pub const SEGMENT_SOFTENING: f64 = 0.05;

/// Parameters of the closing line.
#[derive(Debug, Clone, PartialEq)]
pub struct WinchParams {
    /// Whether the line exists.
    pub enabled: bool,
    /// Tension the winches hold once reeled in, T_hold (N), > 0.
    pub hold_tension: f64,
    /// When the winches start reeling in, t_start (s), >= 0.
    pub t_start: f64,
    /// Rise time of the tension from 0 to T_hold (s), > 0.
    pub ramp: f64,
}

impl Default for WinchParams {
    fn default() -> Self {
        Self {
            enabled: true,
            hold_tension: 20.0,
            t_start: 5.0,
            ramp: 3.0,
        }
    }
}

impl WinchParams {
    /// Checks the parameters; the error names the variable.
    pub fn validate(&self) -> Result<(), ParamError> {
        ParamError::positive("winch.hold_tension", self.hold_tension)?;
        ParamError::non_negative("winch.t_start", self.t_start)?;
        ParamError::positive("winch.ramp", self.ramp)
    }

    /// The commanded tension T(t) (N).
    pub fn tension_at(&self, t: f64) -> f64 {
        let x = ((t - self.t_start) / self.ramp).clamp(0.0, 1.0);
        self.hold_tension * x * x * (3.0 - 2.0 * x)
    }
}

/// A winch cord through net nodes (local indices 0..m in path order, an open path).
#[derive(Debug, Clone, PartialEq)]
pub struct ClosingLine {
    /// The cord parameters.
    pub params: WinchParams,
}

/// Forces of the line at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct LineForces {
    /// Current (softened) length L (m).
    pub length: f64,
    /// Tension T (N), >= 0.
    pub tension: f64,
    /// Force on each node of the path (N), same order as the positions.
    pub forces: Vec<Vector3<f64>>,
}

/// Directions `w_k = e_k / l_k` and softened lengths `l_k = sqrt(|e_k|² + ε²)` of the segments
/// of the path through `r` (segment k from node k to node k + 1).
fn segments(r: &[Vector3<f64>]) -> Vec<(Vector3<f64>, f64)> {
    r.windows(2)
        .map(|w| {
            let e = w[1] - w[0];
            let l = (e.norm_squared() + SEGMENT_SOFTENING * SEGMENT_SOFTENING).sqrt();
            (e / l, l)
        })
        .collect()
}

impl ClosingLine {
    /// A cord with the given parameters.
    pub fn new(params: WinchParams) -> Self {
        Self { params }
    }

    /// Length gradient `g_k = dL/dr_k = w_{k-1} - w_k` for each of the `m` nodes (the end
    /// nodes have one segment only).
    fn gradient(seg: &[(Vector3<f64>, f64)], m: usize) -> Vec<Vector3<f64>> {
        (0..m)
            .map(|k| {
                let before = if k > 0 {
                    seg[k - 1].0
                } else {
                    Vector3::zeros()
                };
                let after = seg.get(k).map_or(Vector3::zeros(), |s| s.0);
                before - after
            })
            .collect()
    }

    /// Cord force on each node at time `t` (s) for node positions `r` (m).
    pub fn forces(&self, t: f64, r: &[Vector3<f64>]) -> LineForces {
        let seg = segments(r);
        let g = Self::gradient(&seg, r.len());
        let length: f64 = seg.iter().map(|s| s.1).sum();
        let tension = self.params.tension_at(t);
        LineForces {
            length,
            tension,
            forces: g.iter().map(|g| -tension * g).collect(),
        }
    }

    /// Stiffness of the cord forces: calls `add(a, b, dF_a/dr_b)` for every pair of nodes the
    /// cord couples, `-T d²L/dr_a dr_b`: per segment of direction `w` and softened length `l`,
    /// blocks `∓ T (I - w wᵀ) / l` (the tension itself does not depend on the geometry).
    pub fn stiffness(
        &self,
        t: f64,
        r: &[Vector3<f64>],
        mut add: impl FnMut(usize, usize, Matrix3<f64>),
    ) {
        let tension = self.params.tension_at(t);
        if tension <= 0.0 {
            return;
        }
        for (a, (u, l)) in segments(r).iter().enumerate() {
            let b = a + 1;
            let p = (Matrix3::identity() - u * u.transpose()) * (tension / l);
            add(a, a, -p);
            add(b, b, -p);
            add(a, b, p);
            add(b, a, p);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bent, twisted open path of `m` nodes, every segment different.
    fn path(m: usize) -> Vec<Vector3<f64>> {
        (0..m)
            .map(|k| {
                let a = 1.5 * std::f64::consts::PI * k as f64 / m as f64;
                Vector3::new(
                    2.0 * a.cos(),
                    0.1 * (3.0 * a).sin() + 0.3 * a,
                    (2.0 + 0.2 * a.sin()) * a.sin(),
                )
            })
            .collect()
    }

    fn cord() -> ClosingLine {
        ClosingLine::new(WinchParams {
            enabled: true,
            hold_tension: 30.0,
            t_start: 1.0,
            ramp: 2.0,
        })
    }

    #[test]
    fn tension_rises_along_the_smoothstep() {
        let p = cord().params;
        assert_eq!(p.tension_at(0.5), 0.0);
        assert_eq!(p.tension_at(1.0), 0.0);
        assert!((p.tension_at(2.0) - 15.0).abs() < 1e-12);
        assert_eq!(p.tension_at(3.0), 30.0);
        assert_eq!(p.tension_at(1e6), 30.0);
        // Zero rate at both ends: the tension rises without a jerk.
        let h = 1e-6;
        assert!((p.tension_at(1.0 + h) - p.tension_at(1.0)) / h < 1e-3);
        assert!((p.tension_at(3.0) - p.tension_at(3.0 - h)) / h < 1e-3);
    }

    #[test]
    fn forces_pull_the_path_straight_and_its_ends_together() {
        let r = path(12);
        let f = cord().forces(5.0, &r);
        assert_eq!(f.tension, 30.0);
        // The internal nodes' forces plus the anchors' balance: zero resultant and moment.
        let sum: Vector3<f64> = f.forces.iter().sum();
        let moment: Vector3<f64> = r.iter().zip(&f.forces).map(|(r, f)| r.cross(f)).sum();
        assert!(sum.norm() < 1e-9 && moment.norm() < 1e-9);
        // Each anchor is pulled along its segment with the tension, T |e| / sqrt(|e|² + ε²).
        let e0 = r[1] - r[0];
        let soft = (e0.norm_squared() + SEGMENT_SOFTENING.powi(2)).sqrt();
        assert!((f.forces[0] - 30.0 * e0 / soft).norm() < 1e-12);
        // A straight path of 1 m segments feels no force but at its ends: T / sqrt(1 + ε²).
        let straight: Vec<Vector3<f64>> =
            (0..5).map(|k| Vector3::new(k as f64, 0.0, 0.0)).collect();
        let f = cord().forces(5.0, &straight);
        let end = 30.0 / (1.0 + SEGMENT_SOFTENING.powi(2)).sqrt();
        assert!((end - 30.0).abs() < 0.04); // 0.12 % below T at 20 ε
        assert!((f.length - 4.0 * (1.0 + SEGMENT_SOFTENING.powi(2)).sqrt()).abs() < 1e-14);
        assert!((f.forces[0] - Vector3::new(end, 0.0, 0.0)).norm() < 1e-12);
        assert!((f.forces[4] + Vector3::new(end, 0.0, 0.0)).norm() < 1e-12);
        assert!(f.forces[1..4].iter().all(|f| f.norm() < 1e-12));
    }

    #[test]
    fn an_end_pulled_onto_its_neighbour_feels_a_force_that_fades_continuously() {
        // The end node of a two-node cord passes through its neighbour along x: the force on
        // it is T x / sqrt(x² + ε²), continuous through x = 0 (no jump from -T to +T).
        let force_at = |x: f64| {
            let r = [Vector3::new(x, 0.0, 0.0), Vector3::zeros()];
            cord().forces(5.0, &r).forces[0].x
        };
        assert_eq!(force_at(0.0), 0.0);
        for x in [1e-9, 1e-6, 1e-3] {
            assert!((force_at(x) + force_at(-x)).abs() < 1e-12);
            assert!(force_at(-x).abs() <= 30.0 * x / SEGMENT_SOFTENING);
        }
        let x = 22.0 * SEGMENT_SOFTENING;
        assert!((force_at(-x) - 30.0).abs() < 30.0 * 1.1e-3);
    }

    #[test]
    fn force_is_minus_the_gradient_of_tension_times_length() {
        let c = cord();
        let r = path(12);
        let energy = |r: &[Vector3<f64>]| 30.0 * c.forces(5.0, r).length;
        let f = c.forces(5.0, &r).forces;
        let h = 1e-6;
        for k in [0, 5, 11] {
            for d in 0..3 {
                let mut rp = r.clone();
                let mut rm = r.clone();
                rp[k][d] += h;
                rm[k][d] -= h;
                let fd = -(energy(&rp) - energy(&rm)) / (2.0 * h);
                assert!(
                    (fd - f[k][d]).abs() < 1e-5 * (1.0 + fd.abs()),
                    "node {k} dir {d}: {fd} vs {}",
                    f[k][d]
                );
            }
        }
    }

    #[test]
    fn stiffness_matches_finite_differences() {
        let c = cord();
        let r = path(12);
        let m = r.len();
        let mut kmat = vec![vec![Matrix3::zeros(); m]; m];
        c.stiffness(5.0, &r, |j, i, dk| kmat[j][i] += dk);
        let h = 1e-6;
        for i in [0, 4, 11] {
            for d in 0..3 {
                let mut rp = r.clone();
                let mut rm = r.clone();
                rp[i][d] += h;
                rm[i][d] -= h;
                let fp = c.forces(5.0, &rp).forces;
                let fm = c.forces(5.0, &rm).forces;
                for j in 0..m {
                    let fd = (fp[j] - fm[j]) / (2.0 * h);
                    let an = kmat[j][i].column(d).into_owned();
                    assert!((fd - an).norm() < 1e-4 * (1.0 + fd.norm()), "K {j},{i},{d}");
                }
            }
        }
        // Before the winches start there is nothing to add.
        let mut n = 0;
        c.stiffness(0.0, &r, |_, _, _| n += 1);
        assert_eq!(n, 0);
    }

    #[test]
    fn bad_parameters_are_named() {
        let mut p = cord().params;
        p.hold_tension = 0.0;
        assert_eq!(p.validate().unwrap_err().variable, "winch.hold_tension");
        p.hold_tension = 10.0;
        p.ramp = f64::NAN;
        assert_eq!(p.validate().unwrap_err().variable, "winch.ramp");
        p.ramp = 1.0;
        p.t_start = -1.0;
        assert_eq!(p.validate().unwrap_err().variable, "winch.t_start");
    }
}
