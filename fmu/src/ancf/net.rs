//! The net as an [`ImplicitSystem`]: a mesh of ANCF plate elements with one material, structural
//! damping, constraints, loads and extra force contributors.
//!
//! Residual: `r = M a + Q_int(q) + Q_damp(q, v) - Q_ext(q, t) + Σ contributors`, with the constant
//! consistent mass `M = rho_A ∫ Sᵀ S dA`, the elastic force and Kelvin-Voigt stiffness-proportional
//! damping of [`crate::ancf::element`], optional mass-proportional damping `alpha M v`, the
//! [`Loads`] and any [`ForceContributor`]. The configuration is additive (`q = q_n + d`).
//!
//! The element loop can run on several threads ([`NetSystem::set_threads`]): each thread
//! accumulates into its own residual and matrix buffer, allocated once, summed at the end. The
//! default is 1: on the shared 2-core machine the bench measured no gain (1 m pocket assembly
//! 28.8 ms on 1 thread, 32.6 ms on 2; residual 2.1 vs 2.2 ms), the second core being busy.

use super::assembly::{MatrixValues, PatternBuilder, SparsePattern};
use super::constraints::{Constraints, NodeCoordinates};
use super::element::{
    internal_force_with, BendingTangent, ElementCoords, ElementMatrix, TangentRequest,
};
use super::error::{non_negative, AncfError};
use super::loads::Loads;
use super::material::PlateMaterial;
use super::mesh::{Mesh, NODE_DOFS};
use super::shape::{N_DOF, N_SHAPE};
use super::system::{Evaluation, ImplicitSystem, IterationCoefficients, PrescribedMotion};
use std::sync::Arc;

/// Structural damping parameters.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StructuralDamping {
    /// Stiffness-proportional (Kelvin-Voigt) coefficient `beta` (s): damping force
    /// `beta K_material v`.
    pub stiffness_proportional: f64,
    /// Mass-proportional coefficient `alpha` (1/s): damping force `alpha M v` (note: it also
    /// damps rigid motion).
    pub mass_proportional: f64,
}

/// The state a [`ForceContributor`] sees.
#[derive(Debug)]
pub struct NetState<'a> {
    /// Time (s).
    pub time: f64,
    /// Load factor (1 in dynamics).
    pub load_factor: f64,
    /// Nodal coordinates.
    pub q: &'a [f64],
    /// Nodal velocities.
    pub v: &'a [f64],
    /// The mesh.
    pub mesh: &'a Mesh,
}

/// Where a [`ForceContributor`] writes: forces *on the net* and their derivatives.
#[derive(Debug)]
pub struct ForceOutput<'a, 'b> {
    residual: &'a mut [f64],
    matrix: Option<(&'a mut MatrixValues<'b>, IterationCoefficients)>,
}

impl ForceOutput<'_, '_> {
    /// Adds a generalised force `f` acting on the net at `dof`.
    #[inline]
    pub fn add_force(&mut self, dof: usize, f: f64) {
        self.residual[dof] -= f;
    }
    /// Whether the solver wants the matrix in this evaluation.
    pub fn wants_matrix(&self) -> bool {
        self.matrix.is_some()
    }
    /// Adds `∂F_row/∂q_col = dfdq` (a stiffness of the applied force; ignored when no matrix is
    /// requested; an error if `(row, col)` is not in the pattern).
    pub fn add_stiffness(&mut self, row: usize, col: usize, dfdq: f64) -> Result<(), AncfError> {
        if let Some((m, c)) = self.matrix.as_mut() {
            m.add(row, col, -c.stiffness * dfdq)?;
        }
        Ok(())
    }
    /// Adds `∂F_row/∂v_col = dfdv` (a damping of the applied force).
    pub fn add_damping(&mut self, row: usize, col: usize, dfdv: f64) -> Result<(), AncfError> {
        if let Some((m, c)) = self.matrix.as_mut() {
            m.add(row, col, -c.damping * dfdv)?;
        }
        Ok(())
    }
    /// As [`ForceOutput::add_stiffness`] and [`ForceOutput::add_damping`] at a precomputed slot.
    #[inline]
    pub fn add_at_slot(&mut self, slot: usize, dfdq: f64, dfdv: f64) {
        if let Some((m, c)) = self.matrix.as_mut() {
            m.add_at_slot(slot, -(c.stiffness * dfdq + c.damping * dfdv));
        }
    }
}

/// An extra force on the net (contact, a winch line, aerodynamic drag ...), evaluated with the
/// net's residual. It declares its matrix entries once and adds forces and tangents per
/// evaluation. Sign convention: forces *on the net*; the stiffness is `∂F/∂q`.
pub trait ForceContributor: Send {
    /// Declares matrix entries (indices are net DOFs). Default: none.
    fn add_pattern(&self, _mesh: &Mesh, _pattern: &mut PatternBuilder) -> Result<(), AncfError> {
        Ok(())
    }
    /// Receives the frozen pattern to precompute slots. Default: nothing.
    fn bind_pattern(&mut self, _pattern: &SparsePattern) -> Result<(), AncfError> {
        Ok(())
    }
    /// Whether `∂F/∂q` and `∂F/∂v` are symmetric. Default: true.
    fn is_symmetric(&self) -> bool {
        true
    }
    /// Adds the force (and its derivatives when requested) at `state`.
    fn contribute(
        &mut self,
        state: &NetState<'_>,
        out: &mut ForceOutput<'_, '_>,
    ) -> Result<(), AncfError>;
}

struct ThreadBuffers {
    residual: Vec<f64>,
    values: Vec<f64>,
}

/// The net: mesh, material, damping, configuration, constraints, loads and contributors.
pub struct NetSystem {
    mesh: Mesh,
    material: Arc<dyn PlateMaterial>,
    damping: StructuralDamping,
    q: Vec<f64>,
    q_base: Vec<f64>,
    constraints: Constraints,
    loads: Loads,
    contributors: Vec<Box<dyn ForceContributor>>,
    element_slots: Vec<u32>,
    threads: usize,
    buffers: Vec<ThreadBuffers>,
    last_strain_energy: f64,
    bending_tangent: BendingTangent,
}

impl std::fmt::Debug for NetSystem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NetSystem")
            .field("nodes", &self.mesh.node_count())
            .field("elements", &self.mesh.elements.len())
            .field("material", &self.material)
            .field("damping", &self.damping)
            .field("constraints", &self.constraints)
            .finish()
    }
}

impl NetSystem {
    /// The net `mesh` made of `material`, in its reference configuration, undamped, unloaded,
    /// unconstrained.
    pub fn new(mesh: Mesh, material: Arc<dyn PlateMaterial>) -> Self {
        let q = mesh.reference_vector();
        let threads = 1;
        Self {
            q_base: q.clone(),
            q,
            mesh,
            material,
            damping: StructuralDamping::default(),
            constraints: Constraints::default(),
            loads: Loads::default(),
            contributors: Vec::new(),
            element_slots: Vec::new(),
            threads,
            buffers: Vec::new(),
            last_strain_energy: 0.0,
            bending_tangent: BendingTangent::Exact,
        }
    }

    /// The mesh.
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }
    /// The material.
    pub fn material(&self) -> &dyn PlateMaterial {
        self.material.as_ref()
    }
    /// The bending tangent of the element matrices (default exact; Gauss-Newton is cheaper and,
    /// for the net, changes the tangent by less than 1e-6 of its size).
    pub fn set_bending_tangent(&mut self, bending: BendingTangent) {
        self.bending_tangent = bending;
    }
    /// Number of element-loop threads (1 or more); takes effect when the next solver is built.
    pub fn set_threads(&mut self, threads: usize) {
        self.threads = threads.max(1);
    }
    /// Sets the structural damping; an error names a negative or non-finite coefficient.
    pub fn set_damping(&mut self, damping: StructuralDamping) -> Result<(), AncfError> {
        non_negative("stiffness_proportional", damping.stiffness_proportional)?;
        non_negative("mass_proportional", damping.mass_proportional)?;
        self.damping = damping;
        Ok(())
    }
    /// The current nodal coordinates (9 per node).
    pub fn q(&self) -> &[f64] {
        &self.q
    }
    /// Replaces the configuration (and the step base); an error on wrong length or non-finite.
    pub fn set_configuration(&mut self, q: &[f64]) -> Result<(), AncfError> {
        if q.len() != self.q.len() {
            return Err(AncfError::invalid(
                "q",
                format!("length {} != {}", q.len(), self.q.len()),
            ));
        }
        if q.iter().any(|v| !v.is_finite()) {
            return Err(AncfError::invalid("q", "non-finite coordinate"));
        }
        self.q.copy_from_slice(q);
        self.q_base.copy_from_slice(q);
        Ok(())
    }
    /// Position of node `n` (m).
    pub fn node_position(&self, n: usize) -> [f64; 3] {
        [self.q[9 * n], self.q[9 * n + 1], self.q[9 * n + 2]]
    }
    /// Slope `r_x` of node `n`.
    pub fn node_slope_x(&self, n: usize) -> [f64; 3] {
        [self.q[9 * n + 3], self.q[9 * n + 4], self.q[9 * n + 5]]
    }
    /// Slope `r_y` of node `n`.
    pub fn node_slope_y(&self, n: usize) -> [f64; 3] {
        [self.q[9 * n + 6], self.q[9 * n + 7], self.q[9 * n + 8]]
    }
    /// Constrains the `which` coordinates of `node` at their current values.
    pub fn fix_node(&mut self, node: usize, which: NodeCoordinates) -> Result<(), AncfError> {
        self.constraints.add_node(&self.q, node, which)
    }
    /// Constrains the `which` coordinates of every node of the named set.
    pub fn fix_node_set(&mut self, name: &str, which: NodeCoordinates) -> Result<(), AncfError> {
        let nodes = self.mesh.node_set(name)?.to_vec();
        for n in nodes {
            self.constraints.add_node(&self.q, n, which)?;
        }
        Ok(())
    }
    /// Constrains one DOF at its current value.
    pub fn fix_dof(&mut self, dof: usize) -> Result<(), AncfError> {
        if dof >= self.q.len() {
            return Err(AncfError::invalid("dof", format!("{dof} out of range")));
        }
        self.constraints.add(dof, self.q[dof]);
        Ok(())
    }
    /// The constraints (prescribed values, reactions).
    pub fn constraints(&self) -> &Constraints {
        &self.constraints
    }
    /// The constraints, to update prescribed values or set a motion closure. Adding DOFs after a
    /// solver was built requires building a new solver.
    pub fn constraints_mut(&mut self) -> &mut Constraints {
        &mut self.constraints
    }
    /// The loads.
    pub fn loads(&self) -> &Loads {
        &self.loads
    }
    /// Sets the loads after checking them against the mesh.
    pub fn set_loads(&mut self, loads: Loads) -> Result<(), AncfError> {
        loads.validate(&self.mesh)?;
        self.loads = loads;
        Ok(())
    }
    /// Adds an extra force contributor (before building a solver).
    pub fn add_contributor(&mut self, c: Box<dyn ForceContributor>) {
        self.contributors.push(c);
    }
    /// Membrane strain `[eps_xx, eps_yy, gamma_xy]` and curvature `[k_xx, k_yy, 2 k_xy]` (1/m)
    /// of element `el` at its Gauss point `g` (0..9, `g = 3 i + j` for `xi_i`, `eta_j`), measured
    /// from the reference; an error names an index out of range.
    pub fn gauss_point_strains(
        &self,
        el: usize,
        g: usize,
    ) -> Result<([f64; 3], [f64; 3]), AncfError> {
        if el >= self.mesh.elements.len() {
            return Err(AncfError::invalid("element", format!("{el} out of range")));
        }
        if g >= super::shape::N_GAUSS {
            return Err(AncfError::invalid(
                "gauss point",
                format!("{g} out of range (0..9)"),
            ));
        }
        let e = self.mesh.element_coords(&self.q, el);
        Ok(super::element::gauss_point_strains(
            &self.mesh.tables[self.mesh.elements[el].table],
            &self.mesh.element_references[el],
            &e,
            g,
        ))
    }
    /// Strain energy at the last evaluation (J).
    pub fn last_strain_energy(&self) -> f64 {
        self.last_strain_energy
    }

    fn element_dofs(&self, el: usize) -> [usize; N_DOF] {
        let mut d = [0; N_DOF];
        for (k, &n) in self.mesh.elements[el].nodes.iter().enumerate() {
            for j in 0..NODE_DOFS {
                d[9 * k + j] = NODE_DOFS * n + j;
            }
        }
        d
    }
}

fn gather(mesh: &Mesh, x: &[f64], el: usize) -> ElementCoords {
    mesh.element_coords(x, el)
}

/// Evaluates elements `range` into `residual` and (optionally) `values`. Returns strain energy.
#[allow(clippy::too_many_arguments)]
fn element_loop(
    mesh: &Mesh,
    material: &dyn PlateMaterial,
    damping: StructuralDamping,
    bending: BendingTangent,
    slots: &[u32],
    range: std::ops::Range<usize>,
    q: &[f64],
    v: &[f64],
    acc: &[f64],
    residual: &mut [f64],
    mut values: Option<(&mut [f64], IterationCoefficients)>,
) -> f64 {
    let rho = material.areal_density();
    let beta = damping.stiffness_proportional;
    let alpha = damping.mass_proportional;
    let mut energy = 0.0;
    let mut kmat: Box<ElementMatrix> = Box::new([[0.0; N_DOF]; N_DOF]);
    for el in range {
        let element = &mesh.elements[el];
        let t = &mesh.tables[element.table];
        let e = gather(mesh, q, el);
        let ed = gather(mesh, v, el);
        let ea = gather(mesh, acc, el);
        let mut f = [0.0; N_DOF];
        let tangent = values.as_ref().map(|(_, c)| TangentRequest {
            stiffness: c.stiffness,
            damping: c.damping,
        });
        if tangent.is_some() {
            for row in kmat.iter_mut() {
                row.iter_mut().for_each(|x| *x = 0.0);
            }
        }
        energy += internal_force_with(
            t,
            &mesh.element_references[el],
            material,
            &e,
            Some(&ed),
            beta,
            &mut f,
            tangent.map(|r| (&mut *kmat, r)),
            bending,
        );
        // inertia and mass-proportional damping: rho m ⊗ I3 (a + alpha v)
        for k in 0..N_SHAPE {
            for l in 0..N_SHAPE {
                let m = rho * t.unit_mass[k][l];
                if m == 0.0 {
                    continue;
                }
                for c in 0..3 {
                    f[3 * k + c] += m * (ea[l][c] + alpha * ed[l][c]);
                }
            }
        }
        for (k, &n) in element.nodes.iter().enumerate() {
            for j in 0..NODE_DOFS {
                residual[NODE_DOFS * n + j] += f[9 * k + j];
            }
        }
        if let Some((vals, c)) = values.as_mut() {
            let mc = rho * (c.mass + alpha * c.damping);
            for k in 0..N_SHAPE {
                for l in 0..N_SHAPE {
                    let m = mc * t.unit_mass[k][l];
                    for d in 0..3 {
                        kmat[3 * k + d][3 * l + d] += m;
                    }
                }
            }
            let base = &slots[el * N_DOF * N_DOF..(el + 1) * N_DOF * N_DOF];
            for i in 0..N_DOF {
                let row = &kmat[i];
                let bs = &base[N_DOF * i..N_DOF * (i + 1)];
                for j in 0..N_DOF {
                    vals[bs[j] as usize] += row[j];
                }
            }
        }
    }
    energy
}

impl ImplicitSystem for NetSystem {
    fn dof_count(&self) -> usize {
        self.q.len()
    }

    fn add_pattern(&self, pattern: &mut PatternBuilder) -> Result<(), AncfError> {
        for el in 0..self.mesh.elements.len() {
            pattern.add_block(&self.element_dofs(el))?;
        }
        for c in &self.contributors {
            c.add_pattern(&self.mesh, pattern)?;
        }
        Ok(())
    }

    fn bind_pattern(&mut self, pattern: &SparsePattern) -> Result<(), AncfError> {
        let mut slots = Vec::with_capacity(self.mesh.elements.len() * N_DOF * N_DOF);
        for el in 0..self.mesh.elements.len() {
            pattern.block_slots(&self.element_dofs(el), &mut slots)?;
        }
        if pattern.nnz() > u32::MAX as usize {
            return Err(AncfError::invalid("pattern", "more than 2^32 entries"));
        }
        self.element_slots = slots;
        for c in self.contributors.iter_mut() {
            c.bind_pattern(pattern)?;
        }
        self.buffers = (1..self.threads)
            .map(|_| ThreadBuffers {
                residual: vec![0.0; self.q.len()],
                values: vec![0.0; pattern.nnz()],
            })
            .collect();
        Ok(())
    }

    fn is_symmetric(&self) -> bool {
        self.loads.is_symmetric() && self.contributors.iter().all(|c| c.is_symmetric())
    }

    fn begin_step(&mut self) {
        self.q_base.copy_from_slice(&self.q);
    }

    fn set_displacement(&mut self, d: &[f64]) {
        for ((q, b), d) in self.q.iter_mut().zip(&self.q_base).zip(d) {
            *q = b + d;
        }
    }

    fn prescribed_dofs(&self) -> Vec<usize> {
        self.constraints.dofs().to_vec()
    }

    fn prescribed_motion(
        &mut self,
        time: f64,
        out: &mut [PrescribedMotion],
    ) -> Result<(), AncfError> {
        self.constraints.update(time)?;
        for ((o, &dof), v) in out
            .iter_mut()
            .zip(self.constraints.dofs())
            .zip(self.constraints.values())
        {
            *o = PrescribedMotion {
                displacement: v.value - self.q_base[dof],
                velocity: v.velocity,
                acceleration: v.acceleration,
            };
        }
        Ok(())
    }

    fn evaluate(&mut self, ev: &mut Evaluation<'_>) -> Result<(), AncfError> {
        let n_el = self.mesh.elements.len();
        let threads = if self.buffers.len() + 1 >= self.threads {
            self.threads
        } else {
            1
        };
        let chunk = n_el.div_ceil(threads);
        let coeffs = ev.matrix.as_ref().map(|(_, c)| *c);
        let (mesh, material, damping, slots) = (
            &self.mesh,
            self.material.as_ref(),
            self.damping,
            &self.element_slots[..],
        );
        let bending = self.bending_tangent;
        let (q, v, acc) = (&self.q[..], ev.velocity, ev.acceleration);
        let want_matrix = ev.matrix.is_some();
        let mut energy = 0.0;
        {
            let main_values = ev.matrix.as_mut().map(|(m, _)| m.values_mut());
            let residual = &mut *ev.residual;
            std::thread::scope(|scope| {
                let mut handles = Vec::new();
                for (i, buf) in self.buffers.iter_mut().enumerate().take(threads - 1) {
                    let range = ((i + 1) * chunk).min(n_el)..((i + 2) * chunk).min(n_el);
                    handles.push(scope.spawn(move || {
                        buf.residual.iter_mut().for_each(|x| *x = 0.0);
                        if want_matrix {
                            buf.values.iter_mut().for_each(|x| *x = 0.0);
                        }
                        let vals = coeffs.map(|c| (&mut buf.values[..], c));
                        element_loop(
                            mesh,
                            material,
                            damping,
                            bending,
                            slots,
                            range,
                            q,
                            v,
                            acc,
                            &mut buf.residual,
                            vals,
                        )
                    }));
                }
                let vals = main_values.map(|m| (m, coeffs.expect("matrix implies coefficients")));
                energy += element_loop(
                    mesh,
                    material,
                    damping,
                    bending,
                    slots,
                    0..chunk.min(n_el),
                    q,
                    v,
                    acc,
                    residual,
                    vals,
                );
                for h in handles {
                    energy += h.join().unwrap_or(f64::NAN);
                }
            });
        }
        for buf in self.buffers.iter().take(threads - 1) {
            for (r, b) in ev.residual.iter_mut().zip(&buf.residual) {
                *r += b;
            }
            if let Some((m, _)) = ev.matrix.as_mut() {
                for (r, b) in m.values_mut().iter_mut().zip(&buf.values) {
                    *r += b;
                }
            }
        }
        self.last_strain_energy = energy;
        let loads_matrix = ev
            .matrix
            .as_mut()
            .map(|(m, c)| (m, *c, &self.element_slots[..]));
        self.loads.apply(
            &self.mesh,
            self.material.as_ref(),
            &self.q,
            ev.load_factor,
            ev.residual,
            loads_matrix,
        );
        let state = NetState {
            time: ev.time,
            load_factor: ev.load_factor,
            q: &self.q,
            v: ev.velocity,
            mesh: &self.mesh,
        };
        for c in self.contributors.iter_mut() {
            let mut out = ForceOutput {
                residual: ev.residual,
                matrix: ev.matrix.as_mut().map(|(m, c)| (m, *c)),
            };
            c.contribute(&state, &mut out)?;
        }
        if !energy.is_finite() || ev.residual.iter().any(|x| !x.is_finite()) {
            return Err(AncfError::NonFinite {
                what: "net residual",
            });
        }
        Ok(())
    }

    fn store_reactions(&mut self, reactions: &[f64]) {
        self.constraints.store_reactions(reactions);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ancf::assembly::SparseFactor;
    use crate::ancf::material::NetPlate;
    use crate::ancf::mesh::PocketGeometry;

    fn evaluate(threads: usize) -> (Vec<f64>, Vec<f64>) {
        let mesh = Mesh::pocket(&PocketGeometry::with_element_size(2.0)).unwrap();
        let mut net = NetSystem::new(mesh, Arc::new(NetPlate::kevlar_default()));
        net.set_threads(threads);
        net.set_damping(StructuralDamping {
            stiffness_proportional: 1e-3,
            mass_proportional: 0.1,
        })
        .unwrap();
        let mut q = net.q().to_vec();
        for (i, v) in q.iter_mut().enumerate() {
            *v += 1e-3 * ((i as f64) * 0.37).sin();
        }
        net.set_configuration(&q).unwrap();
        let n = net.dof_count();
        let mut b = PatternBuilder::new(n);
        net.add_pattern(&mut b).unwrap();
        let p = b.build();
        net.bind_pattern(&p).unwrap();
        let mut f = SparseFactor::new(p);
        let v: Vec<f64> = (0..n).map(|i| (i as f64 * 0.11).cos()).collect();
        let a: Vec<f64> = (0..n).map(|i| (i as f64 * 0.23).sin()).collect();
        let mut r = vec![0.0; n];
        let (pat, vals) = f.parts_mut();
        let c = IterationCoefficients {
            mass: 1e5,
            damping: 400.0,
            stiffness: 1.0,
        };
        let mut ev = Evaluation {
            time: 0.0,
            load_factor: 1.0,
            velocity: &v,
            acceleration: &a,
            residual: &mut r,
            matrix: Some((MatrixValues::new(pat, vals), c)),
        };
        net.evaluate(&mut ev).unwrap();
        (r, f.parts_mut().1.to_vec())
    }

    #[test]
    fn two_thread_element_loop_equals_one_thread() {
        let (r1, m1) = evaluate(1);
        let (r2, m2) = evaluate(2);
        let rs = r1.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let ms = m1.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(rs > 0.0 && ms > 0.0);
        for (x, y) in r1.iter().zip(&r2) {
            assert!((x - y).abs() <= 1e-12 * rs);
        }
        for (x, y) in m1.iter().zip(&m2) {
            assert!((x - y).abs() <= 1e-12 * ms);
        }
    }
}
