//! External loads on the net: point forces at nodes, uniform pressure, body force.
//!
//! All loads are scaled by the evaluation's load factor (1 in dynamics; the load step in statics).
//! - Point force `F` (N) at a node's position DOFs.
//! - Uniform pressure `p` (Pa) per unit *reference* area, either
//!   [`PressureDirection::Follower`]: along the current area-weighted normal `r_x × r_y`
//!   (follows the surface; its tangent `-p ∫ S_kᵀ ∂(r_x × r_y)/∂e_l` is not symmetric), or
//!   [`PressureDirection::Fixed`]: a dead load along a fixed unit direction.
//! - Body force: a uniform acceleration field `g` (m/s^2) acting on the areal mass,
//!   `Q_k = rho_A g ∫ S_k dA`.

use super::assembly::MatrixValues;
use super::element::ElementCoords;
use super::error::AncfError;
use super::material::PlateMaterial;
use super::mesh::{Mesh, NODE_DOFS};
use super::shape::{N_GAUSS, N_SHAPE};
use super::system::IterationCoefficients;

/// Direction of a uniform pressure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PressureDirection {
    /// Along the current normal `r_x × r_y` (a follower load; area change included).
    Follower,
    /// Along a fixed direction (normalised on use) in the inertial frame (a dead load).
    Fixed([f64; 3]),
}

/// A uniform pressure on all elements.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pressure {
    /// Pressure (Pa), positive along the direction.
    pub value: f64,
    /// Direction rule.
    pub direction: PressureDirection,
}

/// The external loads on the net.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Loads {
    /// Point forces `(node, F (N))` at node positions.
    pub point_forces: Vec<(usize, [f64; 3])>,
    /// Uniform pressure on every element, if any.
    pub pressure: Option<Pressure>,
    /// Uniform body acceleration field (m/s^2), e.g. gravity or a frame acceleration.
    pub body_acceleration: [f64; 3],
}

impl Loads {
    /// Checks the loads against the mesh (node indices, finiteness, a non-zero fixed direction).
    pub fn validate(&self, mesh: &Mesh) -> Result<(), AncfError> {
        for &(n, f) in &self.point_forces {
            if n >= mesh.node_count() {
                return Err(AncfError::invalid(
                    "point_forces",
                    format!("node {n} out of range"),
                ));
            }
            if f.iter().any(|v| !v.is_finite()) {
                return Err(AncfError::invalid("point_forces", "non-finite force"));
            }
        }
        if self.body_acceleration.iter().any(|v| !v.is_finite()) {
            return Err(AncfError::invalid("body_acceleration", "non-finite"));
        }
        if let Some(p) = &self.pressure {
            if !p.value.is_finite() {
                return Err(AncfError::invalid("pressure", "non-finite value"));
            }
            if let PressureDirection::Fixed(d) = p.direction {
                let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                if !(n.is_finite() && n > 0.0) {
                    return Err(AncfError::invalid(
                        "pressure direction",
                        "must be a non-zero finite vector",
                    ));
                }
            }
        }
        Ok(())
    }

    /// Whether the loads make the iteration matrix non-symmetric (follower pressure).
    pub fn is_symmetric(&self) -> bool {
        !matches!(
            self.pressure,
            Some(Pressure {
                direction: PressureDirection::Follower,
                ..
            })
        )
    }

    /// Subtracts `lambda` times the load vector from `residual` and, for a follower pressure,
    /// `lambda c_K ∂F/∂q` from the matrix (`element_slots`: 1296 slots per element, row-major).
    pub fn apply(
        &self,
        mesh: &Mesh,
        material: &dyn PlateMaterial,
        q: &[f64],
        lambda: f64,
        residual: &mut [f64],
        matrix: Option<(&mut MatrixValues<'_>, IterationCoefficients, &[u32])>,
    ) {
        if lambda == 0.0 {
            return;
        }
        for &(n, f) in &self.point_forces {
            for c in 0..3 {
                residual[NODE_DOFS * n + c] -= lambda * f[c];
            }
        }
        let g = self.body_acceleration;
        let body = g.iter().any(|&v| v != 0.0);
        let rho = material.areal_density();
        let mut dead = [0.0; 3];
        let mut follower = 0.0;
        match self.pressure {
            Some(Pressure {
                value,
                direction: PressureDirection::Fixed(d),
            }) => {
                let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                dead = [value * d[0] / n, value * d[1] / n, value * d[2] / n];
            }
            Some(Pressure {
                value,
                direction: PressureDirection::Follower,
            }) => follower = value,
            None => {}
        }
        let dead_any = dead.iter().any(|&v| v != 0.0);
        let mut matrix = matrix;
        for (el, element) in mesh.elements.iter().enumerate() {
            let t = &mesh.tables[element.table];
            let mut fe = [0.0; 36];
            if body || dead_any {
                for k in 0..N_SHAPE {
                    for c in 0..3 {
                        fe[3 * k + c] += t.shape_integrals[k] * (rho * g[c] + dead[c]);
                    }
                }
            }
            if follower != 0.0 {
                let e = mesh.element_coords(q, el);
                follower_force(t, &e, follower, &mut fe, None);
                if let Some((m, coef, slots)) = matrix.as_mut() {
                    let mut kf = [[0.0; 36]; 36];
                    follower_force(t, &e, follower, &mut [0.0; 36], Some(&mut kf));
                    let base = &slots[el * 1296..(el + 1) * 1296];
                    for i in 0..36 {
                        for j in 0..36 {
                            m.add_at_slot(
                                base[36 * i + j] as usize,
                                -lambda * coef.stiffness * kf[i][j],
                            );
                        }
                    }
                }
            }
            for (k, &n) in element.nodes.iter().enumerate() {
                for j in 0..NODE_DOFS {
                    residual[NODE_DOFS * n + j] -= lambda * fe[9 * k + j];
                }
            }
        }
    }
}

/// Follower pressure force `F_k = p ∫ S_k (r_x × r_y) dA` (3x3 Gauss) added into `force`, and
/// optionally `∂F/∂e` into `jac`.
pub fn follower_force(
    table: &super::shape::ElementTable,
    e: &ElementCoords,
    p: f64,
    force: &mut [f64; 36],
    mut jac: Option<&mut [[f64; 36]; 36]>,
) {
    for g in 0..N_GAUSS {
        let s = &table.gauss[g];
        let w = table.gauss_area[g] * p;
        let (mut rx, mut ry) = ([0.0; 3], [0.0; 3]);
        for k in 0..N_SHAPE {
            for c in 0..3 {
                rx[c] += s.sx[k] * e[k][c];
                ry[c] += s.sy[k] * e[k][c];
            }
        }
        let n = [
            rx[1] * ry[2] - rx[2] * ry[1],
            rx[2] * ry[0] - rx[0] * ry[2],
            rx[0] * ry[1] - rx[1] * ry[0],
        ];
        for k in 0..N_SHAPE {
            for c in 0..3 {
                force[3 * k + c] += w * s.s[k] * n[c];
            }
        }
        if let Some(j) = jac.as_mut() {
            // dn = sx_l dE × r_y + sy_l r_x × dE = (sy_l [r_x]× - sx_l [r_y]×) dE
            let (kx, ky) = (
                nalgebra::Vector3::from(rx).cross_matrix(),
                nalgebra::Vector3::from(ry).cross_matrix(),
            );
            for k in 0..N_SHAPE {
                for l in 0..N_SHAPE {
                    let f = w * s.s[k];
                    for r in 0..3 {
                        for c in 0..3 {
                            j[3 * k + r][3 * l + c] +=
                                f * (s.sy[l] * kx[(r, c)] - s.sx[l] * ky[(r, c)]);
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ancf::material::NetPlate;

    #[test]
    fn body_force_totals_mass_times_g_and_dead_pressure_totals_p_area() {
        let mesh = Mesh::rectangular_plate(2.0, 3.0, 4, 5).unwrap();
        let net = NetPlate::kevlar_default();
        let q = mesh.reference_vector();
        let loads = Loads {
            body_acceleration: [0.0, 0.0, -9.81],
            pressure: Some(Pressure {
                value: 2.0,
                direction: PressureDirection::Fixed([1.0, 0.0, 0.0]),
            }),
            point_forces: vec![(3, [0.0, 5.0, 0.0])],
        };
        loads.validate(&mesh).unwrap();
        let mut r = vec![0.0; mesh.dof_count()];
        loads.apply(&mesh, &net, &q, 1.0, &mut r, None);
        let mut total = [0.0; 3];
        for n in 0..mesh.node_count() {
            for c in 0..3 {
                total[c] -= r[9 * n + c];
            }
        }
        let area = 6.0;
        assert!((total[0] - 2.0 * area).abs() < 1e-12);
        assert!((total[1] - 5.0).abs() < 1e-12);
        assert!((total[2] + 9.81 * net.areal_density() * area).abs() < 1e-12);
    }

    #[test]
    fn follower_jacobian_matches_finite_differences() {
        let t = crate::ancf::shape::ElementTable::new(0.7, 0.9);
        let mut e = [[0.0; 3]; 12];
        let xs = [0.0, 0.7, 0.7, 0.0];
        let ys = [0.0, 0.0, 0.9, 0.9];
        for n in 0..4 {
            e[3 * n] = [xs[n], ys[n], 0.1 * n as f64];
            e[3 * n + 1] = [1.0, 0.05 * n as f64, 0.1];
            e[3 * n + 2] = [0.02, 1.0, -0.1 * n as f64];
        }
        let mut f = [0.0; 36];
        let mut j = [[0.0; 36]; 36];
        follower_force(&t, &e, 3.0, &mut f, Some(&mut j));
        let h = 1e-6;
        for d in 0..36 {
            let (mut ep, mut em) = (e, e);
            ep[d / 3][d % 3] += h;
            em[d / 3][d % 3] -= h;
            let (mut fp, mut fm) = ([0.0; 36], [0.0; 36]);
            follower_force(&t, &ep, 3.0, &mut fp, None);
            follower_force(&t, &em, 3.0, &mut fm, None);
            for i in 0..36 {
                assert!(((fp[i] - fm[i]) / (2.0 * h) - j[i][d]).abs() < 1e-7);
            }
        }
    }
}
