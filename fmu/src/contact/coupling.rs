//! Coupling of the contact into the implicit Newton system of the net and a rigid target.
//!
//! For every contact point (element `e`, sample `s`, material position `p = S e_e`, velocity
//! `ṗ = S ė_e`) inside the target, the force on the net `F(p, ṗ, x, R, v, ω)` is the normal law
//! ([`super::law`]) along the target's outward normal `n` plus friction ([`super::friction`]) on
//! the slip velocity `v_t = (I - n nᵀ)(ṗ - v - ω_I × (p - x))`. It enters:
//!
//! - the element's generalised force `Q = Sᵀ F` (the seed's `N(p)ᵀ F`), with the consistent
//!   stiffness `Sᵀ (∂F/∂p) S` and damping `Sᵀ (∂F/∂ṗ) S` in the Newton matrix;
//! - the target, which receives `-F` **at the net point `p`**: force `-F` and torque
//!   `(p - x) × (-F)` about its centre of mass `x`. Action and reaction are equal, opposite and
//!   collinear, so contact creates no net force or moment: total linear and angular momentum of
//!   net + target are untouched by it;
//! - the cross blocks `∂F/∂(x, ψ, v, ω)` and `∂τ/∂(p, ṗ, x, ψ, v, ω)`, ψ the target's body-frame
//!   rotation increment (chain rule through `exp(ψ)`'s tangent operator).
//!
//! Every derivative is exact (tested against finite differences), so Newton converges
//! quadratically through impacts. The approach speed `v0` of the damping law is a property of a
//! contact episode: it is the normal approach speed `δ̇` at the first Newton iterate of the step
//! that finds the point inside the target (the predictor, or the first iterate that reaches it),
//! frozen from then until the point leaves the target, so the Newton matrix, which treats it as
//! a constant, is the exact derivative of the residual at every iterate. (Re-reading `δ̇` at
//! every iterate made `v0` a hidden function of the unknowns: with the light Kevlar net Newton
//! then stalled at a residual of about 1e-2 N.)
//!
//! [`step_coupled`] steps a [`DynamicSolver`] of a [`NetTargetSystem`] and answers in
//! [`ContactError`]: the solver's failures become [`ContactError::NewtonDivergence`].
//!
//! [`NetTargetContact`] is the piece the plant composes: it adds its residual and matrix entries
//! at given DOF offsets. [`NetTargetSystem`] is the reference composition (net + one free
//! target) as an [`ImplicitSystem`].

use super::broad_phase::{elements_near, BoundingSphere};
use super::friction::Friction;
use super::law::NormalLaw;
use super::points::{interpolate, ContactSampling, SampleTable};
use super::shape::TargetShape;
use super::ContactError;
use crate::ancf::assembly::{MatrixValues, PatternBuilder, SparsePattern};
use crate::ancf::dynamics::DynamicSolver;
use crate::ancf::error::AncfError;
use crate::ancf::mesh::{Mesh, NODE_DOFS};
use crate::ancf::net::NetSystem;
use crate::ancf::shape::{N_DOF, N_SHAPE};
use crate::ancf::system::{Evaluation, ImplicitSystem, IterationCoefficients, PrescribedMotion};
use crate::rigid_body::{tangent_operator, RigidBody, RigidBodyState, RIGID_BODY_DOFS};
use nalgebra::{Matrix3, Vector3};
use std::collections::HashMap;

/// Default tunnelling limit (m): a point deeper than this in the target is an error.
pub const DEFAULT_PENETRATION_LIMIT: f64 = 0.05;

/// Parameters of the net-target contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactParameters {
    /// Normal force law.
    pub law: NormalLaw,
    /// Friction.
    pub friction: Friction,
    /// Contact points per element.
    pub sampling: ContactSampling,
    /// Deepest admissible penetration (m); deeper is reported as tunnelling.
    pub penetration_limit: f64,
}

impl Default for ContactParameters {
    fn default() -> Self {
        Self {
            law: NormalLaw::default(),
            friction: Friction::default(),
            sampling: ContactSampling::default(),
            penetration_limit: DEFAULT_PENETRATION_LIMIT,
        }
    }
}

impl ContactParameters {
    /// Checks every parameter; the error names the offending one.
    pub fn validate(&self) -> Result<(), ContactError> {
        self.law.validate()?;
        self.friction.validate()?;
        if !(self.penetration_limit.is_finite() && self.penetration_limit > 0.0) {
            return Err(ContactError::invalid(
                "contact.penetration_limit",
                format!("must be finite and > 0 m, got {}", self.penetration_limit),
            ));
        }
        Ok(())
    }
}

/// One net point in contact with the target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActivePoint {
    /// Element index.
    pub element: usize,
    /// Sample index within the element.
    pub point: usize,
    /// Position of the net point (m, inertial).
    pub position: Vector3<f64>,
    /// Penetration `δ` (m).
    pub penetration: f64,
    /// Outward normal of the target there (inertial).
    pub normal: Vector3<f64>,
    /// Force the net applies to the target at this point (N, inertial).
    pub force_on_target: Vector3<f64>,
}

/// What the contact did at the last evaluation (after a converged step: over that step's end).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ContactReport {
    /// Resultant force of the net on the target (N, inertial).
    pub force_on_target: Vector3<f64>,
    /// Its moment about the target's centre of mass (N m, inertial).
    pub torque_on_target: Vector3<f64>,
    /// Number of net points inside the target.
    pub active_points: usize,
    /// Largest penetration (m), 0 without contact.
    pub max_penetration: f64,
    /// The points in contact.
    pub points: Vec<ActivePoint>,
}

impl ContactReport {
    /// Moment of the contact forces on the target about `point` (N m, inertial), e.g. about
    /// the spacecraft's centre of mass for the torque estimate: `Σ (p_i - point) × F_i`.
    pub fn torque_about(&self, point: &Vector3<f64>) -> Vector3<f64> {
        self.points
            .iter()
            .map(|a| (a.position - point).cross(&a.force_on_target))
            .sum()
    }
}

/// Force on the net at one point and its derivatives (all 3 × 3, inertial components).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointForce {
    /// Penetration `δ` (m).
    pub penetration: f64,
    /// Penetration rate `δ̇` (m/s).
    pub penetration_rate: f64,
    /// Outward target normal (inertial).
    pub normal: Vector3<f64>,
    /// Force on the net `F` (N).
    pub force: Vector3<f64>,
    /// `∂F/∂p` (N/m).
    pub d_point: Matrix3<f64>,
    /// `∂F/∂ṗ` (N s/m).
    pub d_point_velocity: Matrix3<f64>,
    /// `∂F/∂x` (N/m).
    pub d_target_position: Matrix3<f64>,
    /// `∂F/∂θ` for `R → R exp(θ)` (N/rad).
    pub d_target_rotation: Matrix3<f64>,
    /// `∂F/∂v` (N s/m).
    pub d_target_velocity: Matrix3<f64>,
    /// `∂F/∂ω` (body rates; N s/rad).
    pub d_target_rates: Matrix3<f64>,
}

/// The contact force on a net point at `p` moving at `ṗ` (m, m/s, inertial) against the target
/// `shape` in `target` state, with approach speed at first contact `approach_speed` (m/s);
/// `None` when the point is outside the target.
pub fn point_force(
    shape: &TargetShape,
    law: &NormalLaw,
    friction: &Friction,
    target: &RigidBodyState,
    p: &Vector3<f64>,
    p_dot: &Vector3<f64>,
    approach_speed: f64,
) -> Option<PointForce> {
    let r = *target.orientation.to_rotation_matrix().matrix();
    let d = p - target.position;
    let pl = r.transpose() * d;
    let probe = shape.probe(&pl);
    if probe.penetration <= 0.0 {
        return None;
    }
    let (delta, nl, gl) = (probe.penetration, probe.normal, probe.normal_gradient);
    let n = r * nl;
    let g = r * gl * r.transpose();
    let w = target.body_rates;
    let wi = r * w;
    let vrel = p_dot - target.velocity - wi.cross(&d);
    let delta_dot = -n.dot(&vrel);
    let normal = law.force(delta, delta_dot, approach_speed);
    let vt = vrel + n * delta_dot;
    let fr = friction.force(normal.force, &vt);
    let force = n * normal.force + fr.force;

    // Partials of F with respect to δ, n and v_rel.
    let a = n + fr.d_normal_force;
    let f_delta = a * normal.d_penetration;
    let i3 = Matrix3::identity();
    let dvt_dn = -(i3 * n.dot(&vrel) + n * vrel.transpose());
    let dvt_dv = i3 - n * n.transpose();
    let f_n = i3 * normal.force - a * vrel.transpose() * normal.d_penetration_rate
        + fr.d_slip_velocity * dvt_dn;
    let f_v = -a * n.transpose() * normal.d_penetration_rate + fr.d_slip_velocity * dvt_dv;

    // Geometry: ∂δ/∂p = -nᵀ, ∂n/∂p = G, ∂v_rel/∂p = -ω̃_I; target rotation R exp(θ):
    // ∂p_L/∂θ = p̃_L, ∂δ/∂θ = -n_Lᵀ p̃_L, ∂n/∂θ = R(-ñ_L + G_L p̃_L), ∂v_rel/∂θ = -R p̃_L ω̃.
    let d_point = -f_delta * n.transpose() + f_n * g - f_v * wi.cross_matrix();
    let (pls, ws) = (pl.cross_matrix(), w.cross_matrix());
    let d_target_rotation = -f_delta * (nl.transpose() * pls)
        + f_n * r * (gl * pls - nl.cross_matrix())
        - f_v * r * pls * ws;
    Some(PointForce {
        penetration: delta,
        penetration_rate: delta_dot,
        normal: n,
        force,
        d_point,
        d_point_velocity: f_v,
        d_target_position: -d_point,
        d_target_rotation,
        d_target_velocity: -f_v,
        d_target_rates: f_v * d.cross_matrix() * r,
    })
}

/// Slots of the matrix entries the contact writes, precomputed on the frozen pattern.
#[derive(Clone, Debug, Default)]
struct Slots {
    /// `n_el × 36 × 36`, row-major per element.
    element: Vec<u32>,
    /// `n_el × 36 × 6`: rows net DOFs, columns target DOFs.
    net_target: Vec<u32>,
    /// `n_el × 6 × 36`: rows target DOFs, columns net DOFs.
    target_net: Vec<u32>,
    /// `6 × 6`.
    target: Vec<u32>,
}

/// The contact between a net (ANCF mesh) and one rigid target: broad phase, points, forces, and
/// their residual and Newton-matrix contributions at given DOF offsets.
#[derive(Clone, Debug)]
pub struct NetTargetContact {
    shape: TargetShape,
    parameters: ContactParameters,
    tables: Vec<SampleTable>,
    net_offset: usize,
    target_offset: usize,
    slots: Slots,
    spheres: Vec<BoundingSphere>,
    near: Vec<usize>,
    committed: HashMap<(u32, u32), f64>,
    tentative: HashMap<(u32, u32), f64>,
    report: ContactReport,
}

fn element_dofs(mesh: &Mesh, el: usize, offset: usize) -> [usize; N_DOF] {
    let mut d = [0; N_DOF];
    for (k, &n) in mesh.elements[el].nodes.iter().enumerate() {
        for j in 0..NODE_DOFS {
            d[NODE_DOFS * k + j] = offset + NODE_DOFS * n + j;
        }
    }
    d
}

fn to_ancf(e: ContactError) -> AncfError {
    match e {
        ContactError::InvalidParameter { name, reason } => {
            AncfError::InvalidParameter { name, reason }
        }
        ContactError::NewtonDivergence { .. } => AncfError::NonFinite {
            what: "contact force",
        },
        other => AncfError::InvalidParameter {
            name: "contact",
            reason: other.to_string(),
        },
    }
}

/// Advances the coupled net-target solver by one step and returns the contact report of the
/// converged step. Errors: the solver's failures mapped by `From<AncfError>`
/// ([`ContactError::NewtonDivergence`] with the iterations, residual and reason; the state is
/// left at the step start), or [`ContactError::Tunnelling`] when a point went deeper than the
/// penetration limit.
pub fn step_coupled(
    solver: &mut DynamicSolver<NetTargetSystem>,
) -> Result<&ContactReport, ContactError> {
    solver.step()?;
    solver.system().checked_report()
}

impl NetTargetContact {
    /// Contact of the net `mesh` (its DOFs start at `net_offset` in the system) with a target of
    /// `shape` (its 6 DOFs `[Δx, ψ]` start at `target_offset`).
    pub fn new(
        mesh: &Mesh,
        shape: TargetShape,
        parameters: ContactParameters,
        net_offset: usize,
        target_offset: usize,
    ) -> Result<Self, ContactError> {
        parameters.validate()?;
        let n_net = mesh.dof_count();
        if target_offset < net_offset + n_net && net_offset < target_offset + RIGID_BODY_DOFS {
            return Err(ContactError::invalid(
                "contact.target_offset",
                format!(
                    "target DOFs {target_offset}.. overlap the net's {net_offset}..{}",
                    net_offset + n_net
                ),
            ));
        }
        let tables = mesh
            .tables
            .iter()
            .map(|t| SampleTable::new(t, parameters.sampling))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            shape,
            parameters,
            tables,
            net_offset,
            target_offset,
            slots: Slots::default(),
            spheres: Vec::with_capacity(mesh.elements.len()),
            near: Vec::new(),
            committed: HashMap::new(),
            tentative: HashMap::new(),
            report: ContactReport::default(),
        })
    }

    /// The target's shape.
    pub fn shape(&self) -> &TargetShape {
        &self.shape
    }

    /// The parameters.
    pub fn parameters(&self) -> &ContactParameters {
        &self.parameters
    }

    /// What the contact did at the last evaluation.
    pub fn report(&self) -> &ContactReport {
        &self.report
    }

    /// The report of the last evaluation, or [`ContactError::Tunnelling`] if a point is deeper
    /// than the penetration limit. Call after each converged step.
    pub fn checked_report(&self) -> Result<&ContactReport, ContactError> {
        if self.report.max_penetration > self.parameters.penetration_limit {
            let deepest = self
                .report
                .points
                .iter()
                .max_by(|a, b| a.penetration.total_cmp(&b.penetration))
                .copied();
            if let Some(a) = deepest {
                return Err(ContactError::Tunnelling {
                    element: a.element,
                    point: a.point,
                    penetration: a.penetration,
                    limit: self.parameters.penetration_limit,
                });
            }
        }
        Ok(&self.report)
    }

    fn target_dofs(&self) -> [usize; RIGID_BODY_DOFS] {
        std::array::from_fn(|i| self.target_offset + i)
    }

    /// Declares the entries the contact may write: every net DOF against the target's 6
    /// (any element may touch it) and the target block. The element blocks are the net's.
    pub fn add_pattern(&self, mesh: &Mesh, pattern: &mut PatternBuilder) -> Result<(), AncfError> {
        let t = self.target_dofs();
        for dof in self.net_offset..self.net_offset + mesh.dof_count() {
            for &td in &t {
                pattern.add(dof, td)?;
                pattern.add(td, dof)?;
            }
        }
        for el in 0..mesh.elements.len() {
            pattern.add_block(&element_dofs(mesh, el, self.net_offset))?;
        }
        pattern.add_block(&t)
    }

    /// Precomputes the slots of its entries on the frozen pattern.
    pub fn bind_pattern(&mut self, mesh: &Mesh, pattern: &SparsePattern) -> Result<(), AncfError> {
        let t = self.target_dofs();
        let n_el = mesh.elements.len();
        let mut s = Slots {
            element: Vec::with_capacity(n_el * N_DOF * N_DOF),
            net_target: Vec::with_capacity(n_el * N_DOF * RIGID_BODY_DOFS),
            target_net: Vec::with_capacity(n_el * N_DOF * RIGID_BODY_DOFS),
            target: Vec::with_capacity(36),
        };
        let slot = |r: usize, c: usize| {
            pattern.slot(r, c).map(|x| x as u32).ok_or_else(|| {
                AncfError::invalid("pattern", format!("contact entry ({r}, {c}) missing"))
            })
        };
        for el in 0..n_el {
            let dofs = element_dofs(mesh, el, self.net_offset);
            pattern.block_slots(&dofs, &mut s.element)?;
            for &r in &dofs {
                for &c in &t {
                    s.net_target.push(slot(r, c)?);
                }
            }
            for &r in &t {
                for &c in &dofs {
                    s.target_net.push(slot(r, c)?);
                }
            }
        }
        pattern.block_slots(&t, &mut s.target)?;
        self.slots = s;
        Ok(())
    }

    /// Makes the approach speeds of the points in contact at the last evaluation permanent for
    /// their contact episode and forgets points that left. Call when a step is accepted (the
    /// solver's `begin_step` of the next step).
    pub fn commit_step(&mut self) {
        let mut kept = HashMap::with_capacity(self.report.points.len());
        for a in &self.report.points {
            let key = (a.element as u32, a.point as u32);
            if let Some(v0) = self
                .committed
                .get(&key)
                .or_else(|| self.tentative.get(&key))
            {
                kept.insert(key, *v0);
            }
        }
        self.committed = kept;
        self.tentative.clear();
    }

    /// Adds the contact's residual and (when `matrix` is given) Newton-matrix entries.
    ///
    /// `q`, `v`: the net's nodal coordinates and velocities (net numbering); `target`: the
    /// target's state; `rotation_increment`: the target's current rotation displacement ψ over
    /// the step (its tangent operator maps `∂/∂θ` to `∂/∂ψ`); `residual`: the system's
    /// residual `M a + g` (global numbering), to which the contact adds `-Sᵀ F` on the net,
    /// `+F` on the target's linear rows and `-τ_body` on its rotational rows.
    #[allow(clippy::too_many_arguments)]
    pub fn evaluate(
        &mut self,
        mesh: &Mesh,
        q: &[f64],
        v: &[f64],
        target: &RigidBodyState,
        rotation_increment: &Vector3<f64>,
        residual: &mut [f64],
        mut matrix: Option<(&mut MatrixValues<'_>, IterationCoefficients)>,
    ) -> Result<(), ContactError> {
        // Broad phase.
        self.spheres.clear();
        for (el, element) in mesh.elements.iter().enumerate() {
            let nodes: [[Vector3<f64>; 3]; 4] = std::array::from_fn(|k| {
                let base = NODE_DOFS * element.nodes[k];
                std::array::from_fn(|j| {
                    Vector3::new(q[base + 3 * j], q[base + 3 * j + 1], q[base + 3 * j + 2])
                })
            });
            let _ = el;
            self.spheres
                .push(self.tables[element.table].bound.element_sphere(&nodes));
        }
        elements_near(
            &self.spheres,
            &target.position,
            self.shape.bounding_radius(),
            &mut self.near,
        );

        let r = *target.orientation.to_rotation_matrix().matrix();
        let rt = r.transpose();
        let tangent = tangent_operator(rotation_increment);
        self.report.points.clear();
        self.report.force_on_target = Vector3::zeros();
        self.report.torque_on_target = Vector3::zeros();
        self.report.max_penetration = 0.0;
        let (law, friction) = (self.parameters.law, self.parameters.friction);
        let near = std::mem::take(&mut self.near);
        for &el in &near {
            let table = &self.tables[mesh.elements[el].table];
            let e = mesh.element_coords(q, el);
            let ed = mesh.element_coords(v, el);
            for (sp, s) in table.shape.iter().enumerate() {
                let p = interpolate(s, &e);
                let key = (el as u32, sp as u32);
                // Quick reject before the velocity and the full query.
                if (p - target.position).norm_squared() > self.shape.bounding_radius().powi(2) {
                    continue;
                }
                let p_dot = interpolate(s, &ed);
                let v0 = match self
                    .committed
                    .get(&key)
                    .or_else(|| self.tentative.get(&key))
                {
                    Some(v0) => *v0,
                    None => {
                        // First contact of this episode: the approach speed at the first iterate
                        // of the step that finds the point inside, frozen for the rest of the
                        // step so that the Newton matrix (which treats v0 as a constant) stays
                        // the exact derivative of the residual.
                        let Some(trial) =
                            point_force(&self.shape, &law, &friction, target, &p, &p_dot, 1.0)
                        else {
                            continue;
                        };
                        let v0 = trial.penetration_rate.max(0.0);
                        self.tentative.insert(key, v0);
                        v0
                    }
                };
                let Some(pf) = point_force(&self.shape, &law, &friction, target, &p, &p_dot, v0)
                else {
                    continue;
                };
                let f = pf.force;
                let d = p - target.position;
                let tau_body = -(rt * d.cross(&f));
                self.report.points.push(ActivePoint {
                    element: el,
                    point: sp,
                    position: p,
                    penetration: pf.penetration,
                    normal: pf.normal,
                    force_on_target: -f,
                });
                self.report.force_on_target -= f;
                self.report.torque_on_target -= d.cross(&f);
                self.report.max_penetration = self.report.max_penetration.max(pf.penetration);

                let dofs = element_dofs(mesh, el, self.net_offset);
                for k in 0..N_SHAPE {
                    for c in 0..3 {
                        residual[dofs[3 * k + c]] -= s[k] * f[c];
                    }
                }
                for i in 0..3 {
                    residual[self.target_offset + i] += f[i];
                    residual[self.target_offset + 3 + i] -= tau_body[i];
                }
                let Some((m, coef)) = matrix.as_mut() else {
                    continue;
                };
                let (ck, cc) = (coef.stiffness, coef.damping);
                // Target-side derivatives of F (columns [x, ψ]) and (v, ω).
                let f_psi = pf.d_target_rotation * tangent;
                let fx = pf.d_target_position;
                // Torque on the target, body frame: τ = -Rᵀ (d × F).
                let dx = d.cross_matrix();
                let fs = f.cross_matrix();
                let u = rt * d.cross(&f);
                let tau_p = rt * (fs - dx * pf.d_point);
                let tau_vp = -(rt * dx * pf.d_point_velocity);
                let tau_x = -(rt * (fs + dx * fx));
                let tau_psi = (-u.cross_matrix() - rt * dx * pf.d_target_rotation) * tangent;
                let tau_v = -(rt * dx * pf.d_target_velocity);
                let tau_w = -(rt * dx * pf.d_target_rates);
                let kq = pf.d_point * ck + pf.d_point_velocity * cc;
                let tq = tau_p * ck + tau_vp * cc;
                // ∂(row)/∂(target DOF j) combined: [x | ψ] with c_K, [v | ω] with c_C.
                let f_t: [Matrix3<f64>; 2] = [
                    fx * ck + pf.d_target_velocity * cc,
                    f_psi * ck + pf.d_target_rates * cc,
                ];
                let tau_t: [Matrix3<f64>; 2] = [tau_x * ck + tau_v * cc, tau_psi * ck + tau_w * cc];
                let vals = m.values_mut();
                let eb = &self.slots.element[el * N_DOF * N_DOF..(el + 1) * N_DOF * N_DOF];
                let nt = &self.slots.net_target
                    [el * N_DOF * RIGID_BODY_DOFS..(el + 1) * N_DOF * RIGID_BODY_DOFS];
                let tn = &self.slots.target_net
                    [el * N_DOF * RIGID_BODY_DOFS..(el + 1) * N_DOF * RIGID_BODY_DOFS];
                for a in 0..N_SHAPE {
                    if s[a] == 0.0 {
                        continue;
                    }
                    for b in 0..N_SHAPE {
                        let sab = s[a] * s[b];
                        if sab == 0.0 {
                            continue;
                        }
                        for c in 0..3 {
                            let row = (3 * a + c) * N_DOF;
                            for c2 in 0..3 {
                                vals[eb[row + 3 * b + c2] as usize] -= sab * kq[(c, c2)];
                            }
                        }
                    }
                    for c in 0..3 {
                        let row = (3 * a + c) * RIGID_BODY_DOFS;
                        for blk in 0..2 {
                            for j in 0..3 {
                                vals[nt[row + 3 * blk + j] as usize] -= s[a] * f_t[blk][(c, j)];
                            }
                        }
                    }
                }
                for i in 0..3 {
                    for b in 0..N_SHAPE {
                        if s[b] == 0.0 {
                            continue;
                        }
                        for c2 in 0..3 {
                            let col = 3 * b + c2;
                            vals[tn[i * N_DOF + col] as usize] += s[b] * kq[(i, c2)];
                            vals[tn[(3 + i) * N_DOF + col] as usize] -= s[b] * tq[(i, c2)];
                        }
                    }
                    for blk in 0..2 {
                        for j in 0..3 {
                            vals[self.slots.target[i * 6 + 3 * blk + j] as usize] +=
                                f_t[blk][(i, j)];
                            vals[self.slots.target[(3 + i) * 6 + 3 * blk + j] as usize] -=
                                tau_t[blk][(i, j)];
                        }
                    }
                }
            }
        }
        self.near = near;
        self.report.active_points = self.report.points.len();
        if !self.report.force_on_target.iter().all(|x| x.is_finite()) {
            return Err(ContactError::NewtonDivergence {
                iterations: 0,
                residual: f64::NAN,
                reason: "non-finite contact force".into(),
            });
        }
        Ok(())
    }
}

/// The reference coupled system: a net and one free rigid target in contact, in one Newton
/// system. DOFs: the net's (first), then the target's `[Δx (inertial), ψ (body)]`; velocities
/// `[v (inertial), ω (body)]`. The target's attitude retraction is `q = q_n ⊗ exp(ψ)`.
pub struct NetTargetSystem {
    net: NetSystem,
    target: RigidBody,
    target_state: RigidBodyState,
    target_base: RigidBodyState,
    rotation_increment: Vector3<f64>,
    target_force: Vector3<f64>,
    target_torque: Vector3<f64>,
    contact: NetTargetContact,
    pattern: Option<SparsePattern>,
}

impl std::fmt::Debug for NetTargetSystem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NetTargetSystem")
            .field("net", &self.net)
            .field("target", &self.target)
            .field("target_state", &self.target_state)
            .finish()
    }
}

impl NetTargetSystem {
    /// Couples `net` with the rigid `target` of `shape`, starting in `target_state`.
    pub fn new(
        net: NetSystem,
        target: RigidBody,
        shape: TargetShape,
        target_state: RigidBodyState,
        parameters: ContactParameters,
    ) -> Result<Self, ContactError> {
        let n = net.dof_count();
        let contact = NetTargetContact::new(net.mesh(), shape, parameters, 0, n)?;
        Ok(Self {
            net,
            target,
            target_state,
            target_base: target_state,
            rotation_increment: Vector3::zeros(),
            target_force: Vector3::zeros(),
            target_torque: Vector3::zeros(),
            contact,
            pattern: None,
        })
    }

    /// The net.
    pub fn net(&self) -> &NetSystem {
        &self.net
    }
    /// The net, to change loads or constraints (before building a solver for new DOFs).
    pub fn net_mut(&mut self) -> &mut NetSystem {
        &mut self.net
    }
    /// The target's mass properties.
    pub fn target(&self) -> &RigidBody {
        &self.target
    }
    /// The target's state (pose at the current configuration; velocities at the last evaluation).
    pub fn target_state(&self) -> &RigidBodyState {
        &self.target_state
    }
    /// Index of the target's first DOF.
    pub fn target_offset(&self) -> usize {
        self.net.dof_count()
    }
    /// Sets the external load on the target: force (N, inertial) and torque (N m, body frame).
    pub fn set_target_load(&mut self, force_inertial: Vector3<f64>, torque_body: Vector3<f64>) {
        self.target_force = force_inertial;
        self.target_torque = torque_body;
    }
    /// The contact.
    pub fn contact(&self) -> &NetTargetContact {
        &self.contact
    }
    /// The contact report after a converged step, or the tunnelling error.
    pub fn checked_report(&self) -> Result<&ContactReport, ContactError> {
        self.contact.checked_report()
    }
}

impl ImplicitSystem for NetTargetSystem {
    fn dof_count(&self) -> usize {
        self.net.dof_count() + RIGID_BODY_DOFS
    }

    fn add_pattern(&self, pattern: &mut PatternBuilder) -> Result<(), AncfError> {
        self.net.add_pattern(pattern)?;
        self.contact.add_pattern(self.net.mesh(), pattern)
    }

    fn bind_pattern(&mut self, pattern: &SparsePattern) -> Result<(), AncfError> {
        self.net.bind_pattern(pattern)?;
        self.contact.bind_pattern(self.net.mesh(), pattern)?;
        self.pattern = Some(pattern.clone());
        Ok(())
    }

    /// Gyroscopic, friction and rigid-body cross terms make the matrix unsymmetric.
    fn is_symmetric(&self) -> bool {
        false
    }

    fn begin_step(&mut self) {
        self.net.begin_step();
        self.target_base = self.target_state;
        self.rotation_increment = Vector3::zeros();
        self.contact.commit_step();
    }

    fn set_displacement(&mut self, d: &[f64]) {
        let n = self.net.dof_count();
        self.net.set_displacement(&d[..n]);
        let dx = Vector3::new(d[n], d[n + 1], d[n + 2]);
        let psi = Vector3::new(d[n + 3], d[n + 4], d[n + 5]);
        self.rotation_increment = psi;
        self.target_state = self.target_base.advanced(
            &dx,
            &psi,
            self.target_state.velocity,
            self.target_state.body_rates,
        );
    }

    fn prescribed_dofs(&self) -> Vec<usize> {
        self.net.prescribed_dofs()
    }

    /// The net's, then the target's velocity (inertial) and body rates from its state.
    fn initial_velocity(&self) -> Vec<f64> {
        let mut v = self.net.initial_velocity();
        v.extend_from_slice(self.target_state.velocity.as_slice());
        v.extend_from_slice(self.target_state.body_rates.as_slice());
        v
    }

    fn prescribed_motion(
        &mut self,
        time: f64,
        out: &mut [PrescribedMotion],
    ) -> Result<(), AncfError> {
        self.net.prescribed_motion(time, out)
    }

    fn evaluate(&mut self, ev: &mut Evaluation<'_>) -> Result<(), AncfError> {
        let n = self.net.dof_count();
        let t = &ev.velocity[n..n + RIGID_BODY_DOFS];
        self.target_state.velocity = Vector3::new(t[0], t[1], t[2]);
        self.target_state.body_rates = Vector3::new(t[3], t[4], t[5]);
        let pattern = self
            .pattern
            .as_ref()
            .ok_or_else(|| AncfError::invalid("pattern", "evaluate before bind_pattern"))?;
        {
            let (head, _) = ev.residual.split_at_mut(n);
            let mut sub = Evaluation {
                time: ev.time,
                load_factor: ev.load_factor,
                velocity: &ev.velocity[..n],
                acceleration: &ev.acceleration[..n],
                residual: head,
                matrix: ev
                    .matrix
                    .as_mut()
                    .map(|(m, c)| (MatrixValues::new(pattern, m.values_mut()), *c)),
            };
            self.net.evaluate(&mut sub)?;
        }
        let rb = self.target.residual(
            &self.target_state,
            &ev.acceleration[n..n + RIGID_BODY_DOFS],
            &(self.target_force * ev.load_factor),
            &(self.target_torque * ev.load_factor),
        );
        for i in 0..RIGID_BODY_DOFS {
            ev.residual[n + i] += rb[i];
        }
        if let Some((m, c)) = ev.matrix.as_mut() {
            let block = self.target.iteration_block(&self.target_state, c);
            for i in 0..RIGID_BODY_DOFS {
                for j in 0..RIGID_BODY_DOFS {
                    m.add(n + i, n + j, block[i][j])?;
                }
            }
        }
        let q = self.net.q().to_vec();
        let v = &ev.velocity[..n];
        let matrix = ev.matrix.as_mut().map(|(m, c)| (m, *c));
        self.contact
            .evaluate(
                self.net.mesh(),
                &q,
                v,
                &self.target_state,
                &self.rotation_increment,
                ev.residual,
                matrix,
            )
            .map_err(to_ancf)?;
        if ev.residual.iter().any(|x| !x.is_finite()) {
            return Err(AncfError::NonFinite {
                what: "net-target residual",
            });
        }
        Ok(())
    }

    fn store_reactions(&mut self, reactions: &[f64]) {
        self.net.store_reactions(reactions);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ancf::material::IsotropicPlate;
    use crate::contact::friction::Regularisation;
    use nalgebra::UnitQuaternion;
    use std::sync::Arc;

    /// A 2 m × 2 m plate (2 × 2 elements), slightly deformed, and a rotating, moving sphere of
    /// radius 0.5 m pressed 3 cm into it.
    fn system(friction: Friction, centre: Vector3<f64>) -> NetTargetSystem {
        system_with(
            TargetShape::sphere(0.5).unwrap(),
            Vector3::new(0.3, -0.2, 0.5),
            friction,
            centre,
        )
    }

    /// The same plate against a target of `shape` at `centre`, rotated by `rotation` (rad).
    fn system_with(
        shape: TargetShape,
        rotation: Vector3<f64>,
        friction: Friction,
        centre: Vector3<f64>,
    ) -> NetTargetSystem {
        let mesh = Mesh::rectangular_plate(2.0, 2.0, 2, 2).unwrap();
        let material = Arc::new(IsotropicPlate::new(2e9, 0.3, 0.01, 1000.0).unwrap());
        let mut net = NetSystem::new(mesh, material);
        let mut q = net.q().to_vec();
        for n in 0..q.len() / 9 {
            let (x, y) = (q[9 * n], q[9 * n + 1]);
            q[9 * n + 2] += 0.004 * (x * 1.3).sin() * (y * 0.7).cos();
            q[9 * n + 5] += 0.003 * x;
            q[9 * n + 8] -= 0.002 * y;
        }
        net.set_configuration(&q).unwrap();
        let target = RigidBody::new(
            5.0,
            Matrix3::new(0.6, 0.02, 0.0, 0.02, 0.5, -0.01, 0.0, -0.01, 0.55),
        )
        .unwrap();
        let mut state = RigidBodyState::at_rest(centre);
        state.orientation = UnitQuaternion::from_scaled_axis(rotation);
        let parameters = ContactParameters {
            friction,
            ..ContactParameters::default()
        };
        NetTargetSystem::new(net, target, shape, state, parameters).unwrap()
    }

    struct Harness {
        sys: NetTargetSystem,
        pattern: SparsePattern,
        v: Vec<f64>,
        a: Vec<f64>,
        d: Vec<f64>,
    }

    impl Harness {
        fn new(sys: NetTargetSystem) -> Self {
            let mut sys = sys;
            let n = sys.dof_count();
            let mut pb = PatternBuilder::new(n);
            sys.add_pattern(&mut pb).unwrap();
            let pattern = pb.build();
            sys.bind_pattern(&pattern).unwrap();
            let v: Vec<f64> = (0..n).map(|i| 0.05 * ((i as f64) * 0.77).sin()).collect();
            let a: Vec<f64> = (0..n).map(|i| 0.3 * ((i as f64) * 1.31).cos()).collect();
            let mut d: Vec<f64> = (0..n).map(|i| 1e-3 * ((i as f64) * 0.53).sin()).collect();
            // A visible rotation increment so the tangent operator matters.
            d[n - 3..].copy_from_slice(&[0.05, -0.08, 0.03]);
            sys.begin_step();
            Self {
                sys,
                pattern,
                v,
                a,
                d,
            }
        }

        fn residual(&mut self, c: Option<IterationCoefficients>) -> (Vec<f64>, Vec<f64>) {
            let n = self.sys.dof_count();
            self.sys.set_displacement(&self.d);
            let mut r = vec![0.0; n];
            let mut vals = vec![0.0; self.pattern.nnz()];
            let mut ev = Evaluation {
                time: 0.0,
                load_factor: 1.0,
                velocity: &self.v,
                acceleration: &self.a,
                residual: &mut r,
                matrix: c.map(|c| (MatrixValues::new(&self.pattern, &mut vals), c)),
            };
            self.sys.evaluate(&mut ev).unwrap();
            (r, vals)
        }

        fn entry(&self, vals: &[f64], i: usize, j: usize) -> f64 {
            self.pattern.slot(i, j).map_or(0.0, |s| vals[s])
        }
    }

    /// Checks the matrix with coefficients `which` against central differences of the residual
    /// with respect to the displacements (`which = K`) or velocities (`which = C`).
    fn check_jacobian(h: &mut Harness, velocity: bool) -> f64 {
        let n = h.sys.dof_count();
        let coef = if velocity {
            IterationCoefficients {
                mass: 0.0,
                damping: 1.0,
                stiffness: 0.0,
            }
        } else {
            IterationCoefficients {
                mass: 0.0,
                damping: 0.0,
                stiffness: 1.0,
            }
        };
        let (_, vals) = h.residual(Some(coef));
        let scale = vals.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let mut worst = 0.0_f64;
        for j in 0..n {
            let step = if velocity { 1e-6 } else { 1e-7 };
            let x0 = if velocity { h.v[j] } else { h.d[j] };
            let set = |h: &mut Harness, x: f64| {
                if velocity {
                    h.v[j] = x
                } else {
                    h.d[j] = x
                }
            };
            set(h, x0 + step);
            let (rp, _) = h.residual(None);
            set(h, x0 - step);
            let (rm, _) = h.residual(None);
            set(h, x0);
            for i in 0..n {
                let fd = (rp[i] - rm[i]) / (2.0 * step);
                worst = worst.max((fd - h.entry(&vals, i, j)).abs() / scale);
            }
        }
        worst
    }

    #[test]
    fn contact_jacobian_matches_finite_differences() {
        for (regularisation, slip) in [(Regularisation::Linear, 0.02), (Regularisation::Tanh, 0.5)]
        {
            let friction = Friction {
                coefficient: 0.3,
                slip_speed: slip,
                regularisation,
            };
            let mut h = Harness::new(system(friction, Vector3::new(1.01, 0.98, 0.5 - 0.045)));
            let _ = h.residual(None);
            // Freeze the first-contact approach speeds, as a converged step would.
            h.sys.contact.commit_step();
            let _ = h.residual(None);
            let active = h.sys.contact.report().active_points;
            assert!(active >= 3, "only {active} points in contact");
            let k = check_jacobian(&mut h, false);
            let c = check_jacobian(&mut h, true);
            assert!(
                k < 1e-6 && c < 1e-6,
                "{regularisation:?}: stiffness error {k:e}, damping error {c:e}"
            );
        }
    }

    #[test]
    fn contact_jacobian_matches_finite_differences_for_box_cylinder_and_convex_mesh() {
        // Flat faces (box, convex hull: G = 0, the normal turns only with the target) and the
        // cylinder's curved side (G = (I - e_y e_yᵀ - n nᵀ)/ρ), each slightly tilted and
        // pressed about 3 cm into the plate, with friction.
        let hull: Vec<Vector3<f64>> = [
            [-0.6, -0.5, -0.3],
            [0.6, -0.45, -0.3],
            [0.55, 0.5, -0.32],
            [-0.6, 0.5, -0.28],
            [-0.4, -0.3, 0.3],
            [0.4, -0.3, 0.35],
            [0.3, 0.4, 0.3],
            [-0.35, 0.35, 0.3],
        ]
        .iter()
        .map(|v| Vector3::new(v[0], v[1], v[2]))
        .collect();
        let cases = [
            (
                "box",
                TargetShape::cuboid(Vector3::new(0.6, 0.5, 0.3)).unwrap(),
                0.3,
            ),
            ("cylinder", TargetShape::cylinder(0.6, 0.5).unwrap(), 0.5),
            ("convex mesh", TargetShape::convex_hull(&hull).unwrap(), 0.3),
        ];
        let friction = Friction {
            coefficient: 0.3,
            slip_speed: 0.02,
            regularisation: Regularisation::Linear,
        };
        for (name, shape, depth) in cases {
            let sys = system_with(
                shape,
                Vector3::new(0.04, -0.03, 0.4),
                friction,
                Vector3::new(1.01, 0.98, depth - 0.03),
            );
            let mut h = Harness::new(sys);
            let _ = h.residual(None);
            h.sys.contact.commit_step();
            let _ = h.residual(None);
            let active = h.sys.contact.report().active_points;
            let k = check_jacobian(&mut h, false);
            let c = check_jacobian(&mut h, true);
            eprintln!("{name}: {active} points, stiffness error {k:.2e}, damping error {c:.2e}");
            assert!(active >= 4, "{name}: only {active} points in contact");
            assert!(
                k < 1e-6 && c < 1e-6,
                "{name}: stiffness error {k:e}, damping error {c:e}"
            );
        }
    }

    #[test]
    fn no_force_when_separated() {
        // The same sphere 1 cm above the plate: the residual is the net's alone and the target's
        // rows are m a, J ω̇ + ω × J ω.
        let mut h = Harness::new(system(
            Friction::default(),
            Vector3::new(1.07, 0.9, 0.5 + 0.03),
        ));
        let (r, _) = h.residual(None);
        assert_eq!(h.sys.contact.report().active_points, 0);
        assert_eq!(h.sys.contact.report().force_on_target, Vector3::zeros());
        let n = h.sys.dof_count();
        let rb = h.sys.target.residual(
            h.sys.target_state(),
            &h.a[n - 6..],
            &Vector3::zeros(),
            &Vector3::zeros(),
        );
        for i in 0..6 {
            assert!((r[n - 6 + i] - rb[i]).abs() < 1e-14);
        }
        let mut net_only = vec![0.0; n - 6];
        let mut ev = Evaluation {
            time: 0.0,
            load_factor: 1.0,
            velocity: &h.v[..n - 6],
            acceleration: &h.a[..n - 6],
            residual: &mut net_only,
            matrix: None,
        };
        h.sys.net.evaluate(&mut ev).unwrap();
        assert_eq!(&r[..n - 6], &net_only[..]);
    }

    #[test]
    fn action_equals_reaction_in_force_and_moment() {
        // The generalised forces on the net sum to the force on the target, and their moment
        // (nodal positions; slopes carry none for a rigid sum) matches the target's moment.
        let mut h = Harness::new(system(
            Friction::default(),
            Vector3::new(1.01, 0.98, 0.5 - 0.045),
        ));
        let n = h.sys.dof_count();
        h.v[n - 4] = -0.2; // the sphere moves into the plate
        let (_, _) = h.residual(None);
        let rep = h.sys.contact.report().clone();
        assert!(rep.active_points >= 3);
        let sum: Vector3<f64> = rep.points.iter().map(|p| p.force_on_target).sum();
        assert!(sum.norm() > 100.0, "{sum:?}");
        assert!((sum - rep.force_on_target).norm() < 1e-9 * sum.norm());
        // Zero total moment of the action-reaction pairs about any point.
        let o = Vector3::new(3.0, -1.0, 2.0);
        let on_target = rep.torque_about(&o);
        let x = h.sys.target_state().position;
        let via_centre = rep.torque_on_target + (x - o).cross(&rep.force_on_target);
        assert!((on_target - via_centre).norm() < 1e-9 * on_target.norm());
        assert!(rep.max_penetration > 0.0 && rep.max_penetration < 0.05);
        assert!(h.sys.checked_report().is_ok());
    }

    #[test]
    fn tunnelling_is_an_error_naming_the_point() {
        let mut sys = system(Friction::default(), Vector3::new(1.07, 0.9, 0.5 - 0.08));
        sys.contact.parameters.penetration_limit = 0.05;
        let mut h = Harness::new(sys);
        let _ = h.residual(None);
        let err = h.sys.checked_report().unwrap_err();
        assert!(matches!(err, ContactError::Tunnelling { penetration, .. } if penetration > 0.05));
        assert!(err.to_string().contains("contact.max_penetration"));
    }

    #[test]
    fn a_solver_built_without_velocities_starts_from_the_target_s_own() {
        use crate::ancf::dynamics::GeneralizedAlpha;
        use crate::ancf::newton::NewtonOptions;
        // The target 3 m above the plate (no contact, no load) with a velocity and body rates
        // of its own: in free flight it moves x0 + v0 t and turns by about |w0| t.
        let mut sys = system(Friction::default(), Vector3::new(1.0, 1.0, 3.0));
        let (v0, w0) = (Vector3::new(0.2, -0.1, 0.3), Vector3::new(0.0, 0.0, 0.5));
        sys.target_state.velocity = v0;
        sys.target_state.body_rates = w0;
        let (x0, q0) = (sys.target_state.position, sys.target_state.orientation);
        let (h, steps) = (1e-3, 10);
        let opts = NewtonOptions::default();
        let mut solver =
            DynamicSolver::new(sys, 0.0, h, GeneralizedAlpha::new(0.8).unwrap(), opts).unwrap();
        for _ in 0..steps {
            step_coupled(&mut solver).unwrap();
        }
        let t = h * steps as f64;
        let s = solver.system().target_state();
        assert!(
            (s.position - (x0 + v0 * t)).norm() < 1e-9,
            "position {:?}, expected {:?}",
            s.position,
            x0 + v0 * t
        );
        let turned = q0.angle_to(&s.orientation);
        assert!(
            (turned - w0.norm() * t).abs() < 1e-3 * w0.norm() * t,
            "turned {turned} rad, expected {}",
            w0.norm() * t
        );
    }

    #[test]
    fn newton_failure_is_a_newton_divergence_with_the_reason() {
        use crate::ancf::dynamics::GeneralizedAlpha;
        use crate::ancf::newton::NewtonOptions;
        // The sphere pressed 4.5 cm into the plate, one Newton iteration allowed and tolerances
        // nobody meets: the step fails, the error says so, and the state stays at the step start.
        let sys = system(Friction::default(), Vector3::new(1.01, 0.98, 0.5 - 0.045));
        let opts = NewtonOptions {
            max_iterations: 1,
            residual_tolerance: 0.0,
            increment_tolerance: 0.0,
            relative_increment_tolerance: 0.0,
            ..NewtonOptions::default()
        };
        let mut solver =
            DynamicSolver::new(sys, 0.0, 1e-3, GeneralizedAlpha::new(0.8).unwrap(), opts).unwrap();
        let x0 = solver.system().target_state().position;
        match step_coupled(&mut solver) {
            Err(ContactError::NewtonDivergence {
                iterations,
                residual,
                ref reason,
            }) => {
                assert_eq!(iterations, 1);
                assert!(residual.is_finite() && residual > 0.0);
                assert!(reason.contains("max_iterations"), "{reason}");
                assert!(reason.contains("last increment"), "{reason}");
            }
            other => panic!("expected NewtonDivergence, got {other:?}"),
        }
        assert_eq!(solver.time(), 0.0);
        assert_eq!(solver.system().target_state().position, x0);
        // With the default options the same step converges and reports the contact.
        *solver.options_mut() = NewtonOptions::default();
        let rep = step_coupled(&mut solver).unwrap();
        assert!(rep.active_points >= 3);

        // The other solver failures map to the same variant, with their reason.
        let e = ContactError::from(AncfError::NonFinite { what: "residual" });
        assert!(
            matches!(&e, ContactError::NewtonDivergence { iterations: 0, reason, .. }
                if reason.contains("non-finite value in residual"))
        );
        let e = ContactError::from(AncfError::Factorization {
            reason: "singular".into(),
        });
        assert!(
            matches!(&e, ContactError::NewtonDivergence { reason, .. } if reason.contains("singular"))
        );
        let e = ContactError::from(AncfError::invalid("step_size", "must be > 0"));
        assert_eq!(
            e,
            ContactError::InvalidParameter {
                name: "step_size",
                reason: "must be > 0".into()
            }
        );
    }
}
