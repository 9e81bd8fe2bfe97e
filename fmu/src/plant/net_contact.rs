//! Net-target contact inside the coupled step (docs/design/net-physics.md §5): sample points at
//! fixed `(xi, eta)` on every element (an `m x m` grid of cell centres), each pushed out of the
//! target by the normal law `F_n = K δ^1.5 + χ δ^1.5 δ̇` (crate::contact::law) with regularised
//! Coulomb friction (crate::contact::friction), the target's surface queried through
//! crate::contact::shape. The force `F` on a net point at `p = S(xi, eta) e` enters the net as
//! the generalised force `Sᵀ F` and the target as `-F` at `p` (equal and opposite: linear
//! momentum is untouched). The approach speed `v0` of each point is remembered from its first
//! touch until it separates (state of the FMU). Within a step it is frozen at the first Newton
//! iterate that finds the point inside the target (the step's `memory`, seeded with the
//! committed values; an iterate Newton rejects, by backtracking or by returning from a reused
//! matrix's step that raised the residual, takes its entries with it): re-reading it from later iterates would make it a hidden function of the
//! unknowns that the Newton matrix does not see, and Newton stalls (contact::coupling's finding).
//! Friction uses the smooth tanh regularisation: the linear one's kink at `|v_t| = v_s` made
//! full Newton cycle between two iterates when many net points slide at about `v_s`.

use nalgebra::{Matrix3, SMatrix, Vector3};

use crate::ancf::mesh::Mesh;
use crate::ancf::shape::shape_values;
use crate::capture::params::{ContactDampingModel, ContactParams, TargetShape};
use crate::capture::state_bytes::{StateReader, StateWriter};
use crate::contact::friction::{Friction, Regularisation};
use crate::contact::law::{DampingLaw, NormalLaw};
use crate::contact::shape::TargetShape as ContactShape;

use super::body::BodyState;
use super::{elements::push_block, SlotMap};

/// Matrix entries (row, col, value), duplicates summed.
pub type Triplets = Vec<(usize, usize, f64)>;

/// Penetration beyond which a step is refused as tunnelling (m).
pub const PENETRATION_LIMIT: f64 = 0.1;

/// Contact at the end of a step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ContactSummary {
    /// Total force of the net on the target (N, inertial).
    pub force: Vector3<f64>,
    /// Sum of the normal force magnitudes (N).
    pub normal_sum: f64,
    /// Points in contact.
    pub points: usize,
    /// Largest penetration (m), 0 without contact.
    pub max_penetration: f64,
}

impl ContactSummary {
    /// Appends the summary.
    pub fn write_state(&self, w: &mut StateWriter) {
        w.vec3(&self.force);
        w.f64(self.normal_sum);
        w.u64(self.points as u64);
        w.f64(self.max_penetration);
    }
    /// Reads it back.
    pub fn read_state(r: &mut StateReader) -> Result<Self, String> {
        Ok(Self {
            force: r.vec3("contact force")?,
            normal_sum: r.f64("contact normal sum")?,
            points: r.u64("contact points")? as usize,
            max_penetration: r.f64("contact penetration")?,
        })
    }
}

/// The contact model: laws, target surface and the sample points.
#[derive(Debug, Clone)]
pub struct ContactModel {
    law: NormalLaw,
    friction: Friction,
    shape: ContactShape,
    /// Shape-function values at the sample points, per element table.
    samples: Vec<Vec<[f64; 12]>>,
    per_element: usize,
    n_points: usize,
}

impl ContactModel {
    /// The normal law, the friction law and the target's shape (shared with the face contact).
    pub(super) fn laws(&self) -> (&NormalLaw, &Friction, &ContactShape) {
        (&self.law, &self.friction, &self.shape)
    }

    /// The model for `params`, target `shape` and the sample grid on `mesh`'s elements.
    pub fn new(params: &ContactParams, shape: &TargetShape, mesh: &Mesh) -> Result<Self, String> {
        let damping = match params.damping_model {
            ContactDampingModel::LankaraniNikravesh => DampingLaw::LankaraniNikravesh,
            ContactDampingModel::Flores => DampingLaw::Flores,
            ContactDampingModel::HuntCrossley => DampingLaw::HuntCrossley,
        };
        if (params.exponent - 1.5).abs() > 1e-12 {
            return Err("contact.exponent: the contact law is Hertz's n = 1.5".into());
        }
        let law = NormalLaw {
            stiffness: params.stiffness,
            restitution: params.restitution,
            damping,
            ..NormalLaw::default()
        };
        let friction = Friction {
            coefficient: params.friction,
            slip_speed: params.stick_speed,
            regularisation: Regularisation::Tanh,
        };
        let shape = match *shape {
            TargetShape::Sphere { radius } => ContactShape::sphere(radius),
            TargetShape::Box { half_extents } => ContactShape::cuboid(Vector3::from(half_extents)),
            TargetShape::Cylinder {
                radius,
                half_height,
            } => ContactShape::cylinder(half_height, radius),
        }
        .map_err(|e| e.to_string())?;
        let m = params.samples_per_edge;
        let samples = mesh
            .tables
            .iter()
            .map(|t| {
                let mut v = Vec::with_capacity(m * m);
                for i in 0..m {
                    for j in 0..m {
                        let (xi, eta) = ((i as f64 + 0.5) / m as f64, (j as f64 + 0.5) / m as f64);
                        v.push(shape_values(xi, eta, t.a, t.b));
                    }
                }
                v
            })
            .collect();
        let n_points = m * m * mesh.elements.len();
        Ok(Self {
            law,
            friction,
            shape,
            samples,
            per_element: m * m,
            n_points,
        })
    }

    /// Number of sample points over the mesh (size of the contact memory).
    pub fn point_count(&self) -> usize {
        self.n_points
    }

    /// Number of sample points per element.
    pub fn points_per_element(&self) -> usize {
        self.per_element
    }

    /// Refuses a step whose deepest point went beyond [`PENETRATION_LIMIT`].
    pub fn check_penetration(&self, s: &ContactSummary) -> Result<(), String> {
        if s.max_penetration > PENETRATION_LIMIT {
            Err(format!(
                "contact.max_penetration: {:.4} m inside the target, beyond {PENETRATION_LIMIT} m (tunnelling: shorten the step or stiffen the contact)",
                s.max_penetration
            ))
        } else {
            Ok(())
        }
    }
}

/// Adds the contact forces at the θ-point: `add_net(dof, F)` for the net's generalised force
/// (per slot DOF index), the target's force (N, inertial) and torque (N m, body) into
/// `target_force`/`target_torque`, the summary, the (point, force-on-net) pairs, and, with
/// `jac`, the matrix of the residual rows (`-h Sᵀ F` for the net, `+h F` and
/// `h [rho]x Rᵀ F` for the target).
///
/// `memory`: the step's approach speeds (m/s, 0 = none yet), seeded with the committed ones;
/// a point found inside for the first time gets its current approach speed (floored at the
/// law's minimum) written there and keeps it for the rest of the step. `memory_out`: the
/// speeds of the points in contact at this evaluation (0 elsewhere), the end state's memory.
/// Returns the largest force magnitude met (N), for the Newton scale.
#[allow(clippy::too_many_arguments)]
///
/// Compiled also for AVX2 with FMA and chosen at run time (the `multiversion` crate; the same
/// operations in the same order, so the same bits).
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
pub(super) fn apply_contact(
    model: &ContactModel,
    mesh: &Mesh,
    x: &[f64],
    v: &[f64],
    target: &BodyState,
    memory: &mut [f64],
    memory_out: &mut [f64],
    h: f64,
    theta: f64,
    itg: usize,
    mut jac: Option<(&[SlotMap], &mut Triplets)>,
    add_net: &mut dyn FnMut(usize, Vector3<f64>),
    target_force: &mut Vector3<f64>,
    target_torque: &mut Vector3<f64>,
    summary: &mut ContactSummary,
    pairs: &mut Vec<(Vector3<f64>, Vector3<f64>)>,
) -> f64 {
    let mut largest: f64 = 0.0;
    for m in memory_out.iter_mut() {
        *m = 0.0;
    }
    let node = |k: usize| {
        let g = 9 * k;
        [
            Vector3::new(x[g], x[g + 1], x[g + 2]),
            Vector3::new(x[g + 3], x[g + 4], x[g + 5]),
            Vector3::new(x[g + 6], x[g + 7], x[g + 8]),
        ]
    };
    // Broad phase: a conservative sphere about each element (centre of its nodes; radius the
    // farthest node plus the slope terms' reach, generous against the corner overshoot of
    // the shape functions), against the target's bounding sphere.
    let reach = model.shape.bounding_radius();
    let near: Vec<usize> = (0..mesh.elements.len())
        .filter(|&el| {
            let e = &mesh.elements[el];
            let t = &mesh.tables[e.table];
            let nodes = e.nodes.map(node);
            let c = (nodes[0][0] + nodes[1][0] + nodes[2][0] + nodes[3][0]) / 4.0;
            let mut r: f64 = 0.0;
            for n in &nodes {
                r = r.max((n[0] - c).norm() * 1.25 + 0.5 * (t.a * n[1].norm() + t.b * n[2].norm()));
            }
            (c - target.r).norm() <= reach + r
        })
        .collect();
    let rot = target.q.to_rotation_matrix().into_inner();
    let id3 = |col: usize| {
        let mut g = SMatrix::<f64, 3, 6>::zeros();
        g.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&Matrix3::identity());
        SlotMap { col, free: true, g }
    };
    let (tmap_v, tmap_w) = (id3(itg), id3(itg + 3));
    for &el in &near {
        let me = &mesh.elements[el];
        // The element's 12 slot vectors, gathered once for its samples.
        let e = mesh.element_coords(x, el).map(Vector3::from);
        let mut e_dot: Option<[Vector3<f64>; 12]> = None;
        for (ip, s) in model.samples[me.table].iter().enumerate() {
            let mut p = Vector3::zeros();
            for a in 0..12 {
                p += s[a] * e[a];
            }
            let rho = p - target.r;
            let rho_b = rot.transpose() * rho;
            // Most samples of the near elements are outside: skip them before the probe's
            // normal and its gradient (for the sphere exactly the samples the probe would
            // report clear, for the other shapes those beyond the bounding sphere).
            if model.shape.certainly_outside(&rho_b, reach) {
                continue;
            }
            let probe = model.shape.probe(&rho_b);
            if probe.penetration <= 0.0 {
                continue;
            }
            let ed = e_dot.get_or_insert_with(|| mesh.element_coords(v, el).map(Vector3::from));
            let mut pv = Vector3::zeros();
            for a in 0..12 {
                pv += s[a] * ed[a];
            }
            let n = rot * probe.normal;
            let surf_v = target.v + rot * target.w.cross(&rho_b);
            let v_rel = pv - surf_v;
            let rate = -n.dot(&v_rel);
            let id = el * model.per_element + ip;
            let v0 = if memory[id] > 0.0 {
                memory[id]
            } else {
                let v0 = rate.max(model.law.min_approach_speed);
                memory[id] = v0;
                v0
            };
            memory_out[id] = v0;
            let nf = model.law.force(probe.penetration, rate, v0);
            let proj = Matrix3::identity() - n * n.transpose();
            let slip = proj * v_rel;
            let fr = model.friction.force(nf.force, &slip);
            let f = nf.force * n + fr.force;
            largest = largest.max(f.norm());
            summary.points += 1;
            summary.max_penetration = summary.max_penetration.max(probe.penetration);
            summary.normal_sum += nf.force;
            summary.force -= f;
            *target_force -= f;
            *target_torque -= rho_b.cross(&(rot.transpose() * f));
            pairs.push((p, f));
            for a in 0..12 {
                add_net(9 * me.nodes[a / 3] + 3 * (a % 3), s[a] * f);
            }
            let Some((maps, trip)) = jac.as_mut() else {
                continue;
            };
            // dF/dv: the relative velocity enters the rate `-n·v_rel` and the slip
            // `(I - n nᵀ) v_rel`.
            let dn = rot * probe.normal_gradient * rot.transpose();
            let fn_dir = n + fr.d_normal_force;
            let cv = fn_dir * (-nf.d_penetration_rate * n.transpose()) + fr.d_slip_velocity * proj;
            // dF/dp: the penetration, the turning normal (the force's direction, the rate
            // `-n·v_rel` and the slip's projection all turn with it), and the surface
            // velocity `v_t + ω × ρ` under the point (`d v_rel/dp = -[ω]x`).
            let rate_dn = dn.transpose() * v_rel;
            let kp = fn_dir * (-nf.d_penetration * n.transpose())
                + nf.force * dn
                + fn_dir * (-nf.d_penetration_rate * rate_dn.transpose())
                - fr.d_slip_velocity * (n.dot(&v_rel) * dn + n * rate_dn.transpose())
                - cv * (rot * target.w).cross_matrix();
            let d = h * theta * theta * kp + theta * cv;
            let dw = theta * cv * rot * rho_b.cross_matrix();
            let trq = rho_b.cross_matrix() * rot.transpose();
            // The lever arm turns with the point: d(ρ_b x Rᵀ F)/dp gains -[Rᵀ F]x Rᵀ.
            let lever =
                (rot.transpose() * f).cross_matrix() * rot.transpose() * (h * theta * theta);
            for a in 0..12 {
                if s[a] == 0.0 {
                    continue;
                }
                let ma = maps[3 * me.nodes[a / 3] + a % 3];
                for b in 0..12 {
                    if s[b] == 0.0 {
                        continue;
                    }
                    let mb = maps[3 * me.nodes[b / 3] + b % 3];
                    push_block(trip, &ma, &mb, &(-h * s[a] * s[b] * d));
                }
                push_block(trip, &ma, &tmap_v, &(h * s[a] * d));
                push_block(trip, &ma, &tmap_w, &(-h * s[a] * dw));
                push_block(trip, &tmap_v, &ma, &(h * s[a] * d));
                push_block(trip, &tmap_w, &ma, &(h * s[a] * (trq * d - lever)));
            }
            push_block(trip, &tmap_v, &tmap_v, &(-h * d));
            push_block(trip, &tmap_v, &tmap_w, &(h * dw));
            push_block(trip, &tmap_w, &tmap_v, &(-h * (trq * d - lever)));
            push_block(trip, &tmap_w, &tmap_w, &(h * trq * dw));
        }
    }
    largest
}
