//! Energies and momenta of the net, from the consistent mass and the element energies:
//! `T = ½ vᵀ M v`, `U = Σ_e U_e`, `P = ∫ rho_A ṙ dA = Σ m_kl V_l`,
//! `L = ∫ rho_A r × ṙ dA = Σ m_kl E_k × V_l` (exact: the products are integrated exactly by the
//! 4x4 Gauss mass matrix), and the potential of the dead loads `V = -Q_deadᵀ q`.

use super::element::strain_energy;
use super::mesh::NODE_DOFS;
use super::net::NetSystem;
use super::shape::N_SHAPE;

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

impl NetSystem {
    /// Total mass `rho_A * area` (kg).
    pub fn total_mass(&self) -> f64 {
        self.material().areal_density() * self.mesh().area()
    }

    /// Kinetic energy `½ vᵀ M v` (J) for nodal velocities `v`.
    pub fn kinetic_energy(&self, v: &[f64]) -> f64 {
        let rho = self.material().areal_density();
        let mesh = self.mesh();
        let mut t = 0.0;
        for (el, e) in mesh.elements.iter().enumerate() {
            let tab = &mesh.tables[e.table];
            let ve = mesh.element_coords(v, el);
            for k in 0..N_SHAPE {
                for l in 0..N_SHAPE {
                    let m = tab.unit_mass[k][l];
                    t += m * (ve[k][0] * ve[l][0] + ve[k][1] * ve[l][1] + ve[k][2] * ve[l][2]);
                }
            }
        }
        0.5 * rho * t
    }

    /// Strain energy at the current configuration (J).
    pub fn strain_energy(&self) -> f64 {
        let mesh = self.mesh();
        let q = self.q();
        (0..mesh.elements.len())
            .map(|el| {
                let e = mesh.element_coords(q, el);
                strain_energy(
                    &mesh.tables[mesh.elements[el].table],
                    &mesh.element_references[el],
                    self.material(),
                    &e,
                )
            })
            .sum()
    }

    /// Linear momentum (kg m/s) for nodal velocities `v`.
    pub fn linear_momentum(&self, v: &[f64]) -> [f64; 3] {
        let rho = self.material().areal_density();
        let mesh = self.mesh();
        let mut p = [0.0; 3];
        for (el, e) in mesh.elements.iter().enumerate() {
            let tab = &mesh.tables[e.table];
            let ve = mesh.element_coords(v, el);
            for k in 0..N_SHAPE {
                for l in 0..N_SHAPE {
                    let m = rho * tab.unit_mass[k][l];
                    // only position slots k carry the unit weight ∫ S_l dA = Σ_k(pos) m_kl
                    if k % 3 == 0 {
                        for c in 0..3 {
                            p[c] += m * ve[l][c];
                        }
                    }
                }
            }
        }
        p
    }

    /// Angular momentum about the origin (kg m^2/s) for nodal velocities `v`.
    pub fn angular_momentum(&self, v: &[f64]) -> [f64; 3] {
        let rho = self.material().areal_density();
        let mesh = self.mesh();
        let q = self.q();
        let mut h = [0.0; 3];
        for (el, e) in mesh.elements.iter().enumerate() {
            let tab = &mesh.tables[e.table];
            let re = mesh.element_coords(q, el);
            let ve = mesh.element_coords(v, el);
            for k in 0..N_SHAPE {
                for l in 0..N_SHAPE {
                    let m = rho * tab.unit_mass[k][l];
                    let c = cross(re[k], ve[l]);
                    for i in 0..3 {
                        h[i] += m * c[i];
                    }
                }
            }
        }
        h
    }

    /// Nodal velocities of a rigid motion `v(r) = v0 + w × r` of the current configuration
    /// (slopes: `w × r_x`, `w × r_y`).
    pub fn rigid_velocity(&self, v0: [f64; 3], w: [f64; 3]) -> Vec<f64> {
        let q = self.q();
        let mut v = vec![0.0; q.len()];
        for n in 0..self.mesh().node_count() {
            for j in 0..3 {
                let b = NODE_DOFS * n + 3 * j;
                let c = cross(w, [q[b], q[b + 1], q[b + 2]]);
                for i in 0..3 {
                    v[b + i] = c[i] + if j == 0 { v0[i] } else { 0.0 };
                }
            }
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use crate::ancf::material::NetPlate;
    use crate::ancf::mesh::{Mesh, PocketGeometry};
    use crate::ancf::net::NetSystem;
    use std::sync::Arc;

    #[test]
    fn rigid_motion_momenta_match_the_rigid_body_formulas() {
        // a flat plate: P = m v0, L about the centre for a spin about the normal = I w
        let mesh = Mesh::rectangular_plate(2.0, 1.0, 4, 2).unwrap();
        let net = NetSystem::new(mesh, Arc::new(NetPlate::kevlar_default()));
        let m = net.total_mass();
        let v = net.rigid_velocity([1.0, -2.0, 0.5], [0.0, 0.0, 0.0]);
        let p = net.linear_momentum(&v);
        assert!((p[0] - m).abs() < 1e-12 && (p[1] + 2.0 * m).abs() < 1e-12);
        assert!((net.kinetic_energy(&v) - 0.5 * m * 5.25).abs() < 1e-12);
        // spin about z through the origin (a corner): I_z = m (a^2 + b^2)/3
        let v = net.rigid_velocity([0.0; 3], [0.0, 0.0, 0.3]);
        let l = net.angular_momentum(&v);
        let iz = m * (4.0 + 1.0) / 3.0;
        assert!((l[2] - iz * 0.3).abs() < 1e-12 * iz);
        // pocket mass: about 25 kg for the default net (docs/design/net-physics.md §2)
        let pocket = NetSystem::new(
            Mesh::pocket(&PocketGeometry::with_element_size(2.0)).unwrap(),
            Arc::new(NetPlate::kevlar_default()),
        );
        assert!((pocket.total_mass() - 25.0).abs() < 0.5);
    }
}
