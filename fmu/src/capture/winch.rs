//! The winch closing line: an optional tension-only line threaded along the mouth edge of the
//! net, whose rest length the winches shorten at a set rate (system.md: "winches keep the net
//! taut"; seed paper, Figure 4).
//!
//! The line runs through the mouth-edge nodes `r_0 .. r_{m-1}` (a closed loop around the mouth)
//! and slides freely through them, so one tension `T` acts all along it. Length
//! `L = sum_k |r_{k+1} - r_k|`, rest length `L0(t) = max(L0_start - speed t, L0_min)`,
//! tension `T = max(0, k (L - L0) + c dL/dt)` when `L > L0`, else 0 (a line cannot push).
//! With `u_k` the unit vector of segment k (from node k to k+1) and `g_k = dL/dr_k = u_{k-1} - u_k`,
//! the force on node k is `F_k = -T g_k` (the gradient of `V = k (L - L0)^2 / 2` for c = 0) and
//! `dL/dt = sum_k g_k . v_k`.
//!
//! Off by default in the plant (see [`WinchParams::enabled`]): the rods alone bring the mouth to
//! `r_tip_closed`, and the line's tangent `k g g^T` couples every mouth-edge DOF with every other
//! one (a dense block outside the net's element sparsity pattern).

use nalgebra::{Matrix3, Vector3};

use super::params::ParamError;

/// Parameters of the closing line.
#[derive(Debug, Clone, PartialEq)]
pub struct WinchParams {
    /// Whether the line exists. Default false: the rods close the mouth kinematically; a line that
    /// keeps a 46 m mouth taut while it shortens by metres per second adds a dense tangent block
    /// and stiff, tension-only dynamics for no gain in the escape and spin scenarios.
    pub enabled: bool,
    /// Axial stiffness k of the line (N/m), >= 0.
    pub stiffness: f64,
    /// Axial damping c of the line (N s/m), >= 0.
    pub damping: f64,
    /// Winch reel-in speed (m/s), >= 0.
    pub speed: f64,
    /// Shortest rest length the winches reach (m), >= 0.
    pub min_rest_length: f64,
}

impl Default for WinchParams {
    fn default() -> Self {
        // 4.3 m/s takes the 46.2 m open mouth perimeter to the 3.67 m closed one in about 10 s.
        Self {
            enabled: false,
            stiffness: 2.0e3,
            damping: 50.0,
            speed: 4.3,
            min_rest_length: 3.674,
        }
    }
}

impl WinchParams {
    /// Checks the parameters; the error names the variable.
    pub fn validate(&self) -> Result<(), ParamError> {
        ParamError::non_negative("winch.stiffness", self.stiffness)?;
        ParamError::non_negative("winch.damping", self.damping)?;
        ParamError::non_negative("winch.speed", self.speed)?;
        ParamError::non_negative("winch.min_rest_length", self.min_rest_length)
    }
}

/// The closing line between the mouth-edge nodes (local indices 0..m, in order around the mouth).
#[derive(Debug, Clone, PartialEq)]
pub struct ClosingLine {
    /// The line parameters.
    pub params: WinchParams,
    /// Rest length at t = 0 (m): the line's initial length, so it starts just taut.
    pub rest_length_start: f64,
}

/// Forces of the line at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct LineForces {
    /// Current length L (m).
    pub length: f64,
    /// Rest length L0 (m).
    pub rest_length: f64,
    /// Tension T (N), >= 0.
    pub tension: f64,
    /// Force on each mouth-edge node (N), same order as the positions.
    pub forces: Vec<Vector3<f64>>,
}

/// Unit vectors and lengths of the segments of the closed loop through `r`.
fn segments(r: &[Vector3<f64>]) -> Vec<(Vector3<f64>, f64)> {
    let m = r.len();
    (0..m)
        .map(|k| {
            let e = r[(k + 1) % m] - r[k];
            let l = e.norm();
            (if l > 0.0 { e / l } else { Vector3::zeros() }, l)
        })
        .collect()
}

impl ClosingLine {
    /// A line that is just taut through the initial mouth-edge positions `r0` (m).
    pub fn new(params: WinchParams, r0: &[Vector3<f64>]) -> Self {
        let length = segments(r0).iter().map(|s| s.1).sum();
        Self {
            params,
            rest_length_start: length,
        }
    }

    /// Rest length L0(t) = max(L0_start - speed t, L0_min) (m); never lengthens past the start.
    pub fn rest_length(&self, t: f64) -> f64 {
        let p = &self.params;
        (self.rest_length_start - p.speed * t.max(0.0))
            .max(p.min_rest_length.min(self.rest_length_start))
    }

    /// Length dL/dr_k gradient `g_k = u_{k-1} - u_k` for every node.
    fn gradient(seg: &[(Vector3<f64>, f64)]) -> Vec<Vector3<f64>> {
        let m = seg.len();
        (0..m).map(|k| seg[(k + m - 1) % m].0 - seg[k].0).collect()
    }

    /// Line force on each node at time `t` (s) for positions `r` (m) and velocities `v` (m/s).
    pub fn forces(&self, t: f64, r: &[Vector3<f64>], v: &[Vector3<f64>]) -> LineForces {
        let seg = segments(r);
        let g = Self::gradient(&seg);
        let length: f64 = seg.iter().map(|s| s.1).sum();
        let rest_length = self.rest_length(t);
        let rate: f64 = g.iter().zip(v).map(|(g, v)| g.dot(v)).sum();
        let tension = if length > rest_length {
            (self.params.stiffness * (length - rest_length) + self.params.damping * rate).max(0.0)
        } else {
            0.0
        };
        LineForces {
            length,
            rest_length,
            tension,
            forces: g.iter().map(|g| -tension * g).collect(),
        }
    }

    /// Jacobians of the line forces: calls `add(j, k, dF_j/dr_k, dF_j/dv_k)` for every pair of
    /// nodes the line couples. Stiffness `dF_j/dr_k = -k g_j g_k^T - T dg_j/dr_k` (the damping
    /// term's dependence of dL/dt on the geometry is left out: a Newton approximation of order c v);
    /// damping `dF_j/dv_k = -c g_j g_k^T`. Nothing is added while the line is slack.
    pub fn jacobians(
        &self,
        t: f64,
        r: &[Vector3<f64>],
        v: &[Vector3<f64>],
        mut add: impl FnMut(usize, usize, Matrix3<f64>, Matrix3<f64>),
    ) {
        let m = r.len();
        let state = self.forces(t, r, v);
        if state.tension <= 0.0 {
            return;
        }
        let seg = segments(r);
        let g = Self::gradient(&seg);
        let (k, c, tension) = (self.params.stiffness, self.params.damping, state.tension);
        for j in 0..m {
            for i in 0..m {
                let outer = g[j] * g[i].transpose();
                add(j, i, -k * outer, -c * outer);
            }
        }
        // Second derivative of each segment length: blocks +-P/l, P = I - u u^T.
        for (a, (u, l)) in seg.iter().enumerate() {
            if *l <= 0.0 {
                continue;
            }
            let b = (a + 1) % m;
            let p = (Matrix3::identity() - u * u.transpose()) * (tension / l);
            add(a, a, -p, Matrix3::zeros());
            add(b, b, -p, Matrix3::zeros());
            add(a, b, p, Matrix3::zeros());
            add(b, a, p, Matrix3::zeros());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ring(m: usize, radius: f64) -> Vec<Vector3<f64>> {
        (0..m)
            .map(|k| {
                let a = 2.0 * std::f64::consts::PI * k as f64 / m as f64;
                // A slightly irregular loop so every segment differs.
                Vector3::new(
                    radius * a.cos(),
                    0.1 * (3.0 * a).sin(),
                    (radius + 0.2 * a.sin()) * a.sin(),
                )
            })
            .collect()
    }

    fn line(c: f64) -> ClosingLine {
        let p = WinchParams {
            enabled: true,
            stiffness: 1e3,
            damping: c,
            speed: 0.5,
            min_rest_length: 1.0,
        };
        ClosingLine::new(p, &ring(12, 2.0))
    }

    #[test]
    fn tension_is_hooke_law_and_forces_balance() {
        let l = line(0.0);
        let r = ring(12, 2.0);
        let v = vec![Vector3::zeros(); 12];
        let f = l.forces(1.0, &r, &v);
        assert!((f.rest_length - (l.rest_length_start - 0.5)).abs() < 1e-12);
        assert!((f.tension - 1e3 * 0.5).abs() < 1e-9, "{}", f.tension);
        // An internal force: zero resultant and zero moment.
        let sum: Vector3<f64> = f.forces.iter().sum();
        let moment: Vector3<f64> = r.iter().zip(&f.forces).map(|(r, f)| r.cross(f)).sum();
        assert!(sum.norm() < 1e-9 && moment.norm() < 1e-9);
        // It pulls the loop inwards: the force does negative work on a uniform expansion.
        let work: f64 = r.iter().zip(&f.forces).map(|(r, f)| r.dot(f)).sum();
        assert!(work < 0.0);
        // Slack before the winches start, and the rest length stops at its minimum.
        assert_eq!(l.forces(0.0, &ring(12, 1.9), &v).tension, 0.0);
        assert!((l.rest_length(1e6) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn force_is_minus_the_energy_gradient() {
        let l = line(0.0);
        let r = ring(12, 2.0);
        let v = vec![Vector3::zeros(); 12];
        let energy = |r: &[Vector3<f64>]| {
            let f = l.forces(1.0, r, &v);
            0.5 * 1e3 * (f.length - f.rest_length).max(0.0).powi(2)
        };
        let f = l.forces(1.0, &r, &v).forces;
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
    fn jacobians_match_finite_differences() {
        let l = line(20.0);
        let r = ring(12, 2.0);
        let v: Vec<Vector3<f64>> = (0..12)
            .map(|k| Vector3::new(0.01 * k as f64, -0.02, 0.005))
            .collect();
        // Freeze the damping-rate geometry coupling the Jacobian leaves out: use v = 0 for dF/dr.
        let v0 = vec![Vector3::zeros(); 12];
        let m = r.len();
        let mut kmat = vec![vec![Matrix3::zeros(); m]; m];
        let mut cmat = vec![vec![Matrix3::zeros(); m]; m];
        l.jacobians(1.0, &r, &v0, |j, i, dk, _| kmat[j][i] += dk);
        l.jacobians(1.0, &r, &v, |j, i, _, dc| cmat[j][i] += dc);
        let h = 1e-6;
        for i in [0, 4, 11] {
            for d in 0..3 {
                let mut rp = r.clone();
                let mut rm = r.clone();
                rp[i][d] += h;
                rm[i][d] -= h;
                let fp = l.forces(1.0, &rp, &v0).forces;
                let fm = l.forces(1.0, &rm, &v0).forces;
                let mut vp = v.clone();
                let mut vm = v.clone();
                vp[i][d] += h;
                vm[i][d] -= h;
                let gp = l.forces(1.0, &r, &vp).forces;
                let gm = l.forces(1.0, &r, &vm).forces;
                for j in 0..m {
                    let fd_k = (fp[j] - fm[j]) / (2.0 * h);
                    let fd_c = (gp[j] - gm[j]) / (2.0 * h);
                    let an_k = kmat[j][i].column(d).into_owned();
                    let an_c = cmat[j][i].column(d).into_owned();
                    assert!(
                        (fd_k - an_k).norm() < 1e-4 * (1.0 + fd_k.norm()),
                        "K {j},{i},{d}"
                    );
                    assert!(
                        (fd_c - an_c).norm() < 1e-4 * (1.0 + fd_c.norm()),
                        "C {j},{i},{d}"
                    );
                }
            }
        }
    }
}
