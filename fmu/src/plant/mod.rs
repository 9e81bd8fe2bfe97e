//! The NetPocket plant: the spacecraft with its eight rods, the net hung from the root ring and
//! the rods, the optional winch line, the target and the net-target contact, advanced by one
//! coupled implicit step (issue 6).
//!
//! # The coupled step (θ-method in momentum form)
//! Unknowns are the end-of-step velocities `u = [v_f, v_sc, w_sc, v_t, w_t]` of the free net
//! slots, the spacecraft and the target. Positions follow `x1 = x0 + h ((1 - θ) v0 + θ v1)`
//! (attitudes by `q1 = q0 ⊗ exp(h w_θ)`); the net's slave slots (attachment) are set exactly
//! from the spacecraft pose and the rod angle at `t1`. Every force is evaluated at the θ-point
//! `x_θ = (1 - θ) x0 + θ x1`, `v_θ` likewise:
//!
//! - net, every slot: `r_net = M (v1 - v0) + h Q(x_θ, v_θ) - h F_contact(θ) - h F_winch(θ)`;
//!   free slots: `r_net = 0`; slave slots: `r_net / h` is the force the spacecraft exerts on the
//!   net through the ring and the rods;
//! - spacecraft: `m (v1 - v0) - h F_in + sum_s r_net,s = 0`,
//!   `J (w1 - w0) + h w_θ x J w_θ - h τ_in + sum_s p_s x (R1ᵀ r_net,s) = 0` (`Gᵀ r_net`, G the
//!   slave map);
//! - target: `m_t (v1 - v0) - h F_t(θ) = 0`, `J_t (w1 - w0) + h w_θ x J_t w_θ - h τ_t(θ) = 0`.
//!
//! Summing the linear rows, internal forces (element forces are translation invariant, contact
//! and winch forces act in equal and opposite pairs) cancel, so the total linear momentum changes
//! by exactly `h F_in` per step, up to the Newton tolerance. `θ = 1 / (1 + rho_inf)`: 1/2 is the
//! implicit midpoint rule; above it the scheme damps high frequencies (spectral radius at infinite
//! frequency `(1 - θ)/θ = rho_inf`), which the net's 6.5 km/s membrane waves need.
//!
//! Newton on the whole system: the matrix is `Gᵀ (M + hθ C + h²θ² K) G` plus the rigid-body
//! blocks and the contact coupling (faer sparse LU), reused while the residual falls fast enough
//! (modified Newton, its iterates mixed by Anderson acceleration), refactorised when it does
//! not. Terms of the rotation's geometric stiffness are left out of the matrix (not of the
//! residual): they only slow convergence slightly.

pub mod anderson;
pub mod attachment;
pub mod body;
mod elements;
pub mod helpers;
pub mod linear_solver;
pub mod net_contact;
pub mod root_face;
mod state_io;
pub mod symmetric_lu;
mod trace;

use std::sync::Arc;

use nalgebra::{Matrix3, SMatrix, Vector3};

use crate::ancf::element::{membrane_resultants, strain_energy, BendingTangent, TangentRequest};
use crate::ancf::material::{NetPlate, PlateMaterial};
use crate::ancf::mesh::{Mesh, PocketGeometry};
use crate::ancf::shape::N_GAUSS;
use crate::capture::params::{ParamError, PlantParams, TargetShape};
use crate::capture::sequence::Phase;
use crate::capture::torque_estimate::{contact_torque_body, TorqueEstimator};
use crate::capture::vtk::{BodyFrame, NetFrame, VtkWriter};
use crate::capture::winch::ClosingLine;

use anderson::Anderson;
use attachment::{Attachment, Motions, SlaveMotions, SlotKind, SlotRole};
use body::{BodyState, MassProperties};
use helpers::Helpers;
use linear_solver::{pattern_key, unkey, Assembly, Factorised, SymbolicCache};
use net_contact::{apply_contact, ContactModel, ContactSummary};
use root_face::RootFace;
use trace::Trace;

pub use elements::ELEMENT_RUNS;
use elements::{element_entries, push_block, NetElements, VALUES_PER_ELEMENT};
pub use state_io::STATE_VERSION;

/// Why the plant refused or stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum PlantError {
    /// A parameter was refused at construction.
    Param(ParamError),
    /// A step could not be completed even with the smallest retried step; the state is the one
    /// before the step (FMI: fmi2Discard).
    Discard(String),
}

impl std::fmt::Display for PlantError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Param(e) => write!(f, "{e}"),
            Self::Discard(r) => write!(f, "step discarded: {r}"),
        }
    }
}

impl std::error::Error for PlantError {}

impl From<ParamError> for PlantError {
    fn from(e: ParamError) -> Self {
        Self::Param(e)
    }
}

/// Everything that evolves: the FMU state (apart from the estimator and the VTK progress).
#[derive(Debug, Clone, PartialEq)]
pub struct PlantState {
    /// Time t (s).
    pub t: f64,
    /// Net coordinates (9 per node: r m, r_x -, r_y -), inertial.
    pub x: Vec<f64>,
    /// Net velocities (9 per node).
    pub v: Vec<f64>,
    /// Spacecraft.
    pub sc: BodyState,
    /// Target.
    pub target: BodyState,
    /// Input force on the spacecraft (N, inertial), held over a communication step.
    pub force: Vector3<f64>,
    /// Input torque on the spacecraft (N m, body), held.
    pub torque: Vector3<f64>,
    /// Contact memory: approach speed at first touch per sample point (m/s), 0 if not touching.
    pub contact_v0: Vec<f64>,
}

/// Quantities of the last completed step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepOutputs {
    /// Force of the net (and rods) on the spacecraft (N, inertial), mean over the step.
    pub net_force_on_sc: Vector3<f64>,
    /// Torque of the net on the spacecraft about its centre of mass (N m, body), mean over the step.
    pub net_torque_on_sc: Vector3<f64>,
    /// Contact.
    pub contact: ContactSummary,
    /// True contact torque on the spacecraft-side estimate (N m, body): sum (r_c - r_sc) x F_c.
    pub contact_torque_true: Vector3<f64>,
    /// Winch tension (N).
    pub winch_tension: f64,
    /// Normal force of the spacecraft's front face on the target (N), 0 when apart
    /// ([`root_face`]).
    pub face_force: f64,
}

/// Largest forces over the internal steps since the last [`Plant::step_to`] began: what a
/// communication-point sample of [`StepOutputs`] misses between two samples.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct IntervalPeaks {
    /// Largest magnitude of the net's force on the target (N).
    pub contact_force: f64,
    /// Largest normal force of the spacecraft's front face on the target (N).
    pub face_force: f64,
}

/// Where the target is in the pocket: the spacecraft body frame, whose -y axis is the pocket's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PocketPosition {
    /// Depth of the target's centre below the root ring plane along the pocket axis (m).
    pub depth: f64,
    /// Distance of the target's centre from the pocket axis (m).
    pub radial: f64,
    /// Target velocity minus spacecraft velocity, in the spacecraft body frame (m/s).
    pub velocity: Vector3<f64>,
}

/// Solver statistics.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SolverStats {
    /// Internal steps taken.
    pub steps: u64,
    /// Newton iterations in total.
    pub newton_iterations: u64,
    /// LU factorisations in total.
    pub factorisations: u64,
    /// Failed step attempts that were retried smaller.
    pub retries: u64,
    /// Newton iterations (residual evaluations) spent in failed step attempts, discarded with
    /// them: work on top of `newton_iterations`, which counts completed steps only.
    pub rejected_iterations: u64,
    /// Factorisations spent in failed step attempts (on top of `factorisations`).
    pub rejected_factorisations: u64,
    /// Newton iterations of the last step.
    pub last_iterations: u64,
    /// Residual norm at the end of the last step (N s).
    pub last_residual: f64,
}

/// Energies (J).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Energies {
    /// Spacecraft kinetic energy.
    pub spacecraft_kinetic: f64,
    /// Target kinetic energy.
    pub target_kinetic: f64,
    /// Net kinetic energy ½ vᵀ M v.
    pub net_kinetic: f64,
    /// Net strain energy.
    pub net_strain: f64,
}

impl Energies {
    /// Sum of all terms (J).
    pub fn total(&self) -> f64 {
        self.spacecraft_kinetic + self.target_kinetic + self.net_kinetic + self.net_strain
    }
}

/// The capture plant.
#[derive(Debug, Clone)]
pub struct Plant {
    /// Parameters (validated).
    pub params: PlantParams,
    mesh: Arc<Mesh>,
    material: NetPlate,
    attach: Attachment,
    theta: f64,
    sc_mass: MassProperties,
    target_mass: MassProperties,
    contact: ContactModel,
    root_face: RootFace,
    winch: Vec<(Vec<usize>, ClosingLine)>,
    state: PlantState,
    estimator: TorqueEstimator,
    vtk: Option<VtkWriter>,
    outputs: StepOutputs,
    peaks: IntervalPeaks,
    stats: SolverStats,
    symbolic: SymbolicCache,
    /// The `(row, col)` of every value the element loop assembles, in its order (fixed by the
    /// mesh and the slot roles).
    element_pattern: Arc<Vec<u64>>,
    matrix: MatrixBuffer,
    jacobian: Option<Jacobian>,
    /// Per unknown, the largest displacement (m) of a point of the net, or the rotation (rad) of
    /// a body, per unit of `h Δu` ([`increment_reach`]): the increment test's weights.
    increment_reach: Vec<f64>,
    /// The net's consistent mass by slot rows ([`SlotMass`], [`Plant::mass_times`]).
    mass: SlotMass,
    /// The element loop's helper threads (`solver.threads - 1`, started on first use).
    helpers: Helpers,
    /// The slaves' motions at the step's end, shared by the step's Newton iterates.
    slave_motions: SlaveMotions,
}

/// One assembly of the Newton matrix: the net elements' values over the plant's fixed
/// element pattern ([`Plant::element_keys`]) and the other terms as triplets (see
/// [`linear_solver::Assembly`]).
#[derive(Default)]
struct MatrixParts {
    /// `G_aᵀ (M + h (h θ² K + θ C)) G_b` per element slot pair, in the element loop's order.
    values: Vec<f64>,
    /// Contact, front face, winch line and rigid-body terms.
    triplets: Vec<(usize, usize, f64)>,
    /// The helper threads' value buffers, kept so that they are not allocated (and their pages
    /// faulted in) at every assembly; their contents are appended to `values`.
    helper_values: Vec<Vec<f64>>,
}

impl MatrixParts {
    fn clear(&mut self) {
        self.values.clear();
        self.triplets.clear();
    }

    fn assembly<'a>(&'a self, pattern: &'a Arc<Vec<u64>>) -> Assembly<'a> {
        Assembly {
            pattern,
            values: &self.values,
            triplets: &self.triplets,
        }
    }

    /// Both parts as one triplet list (the fixed part first).
    fn into_triplets(self, pattern: &[u64]) -> Vec<(usize, usize, f64)> {
        let mut out: Vec<(usize, usize, f64)> = pattern
            .iter()
            .zip(&self.values)
            .map(|(&k, &v)| {
                let (i, j) = unkey(k);
                (i, j, v)
            })
            .collect();
        out.extend(self.triplets);
        out
    }
}

/// The Newton matrix's buffers, kept from step to step so that their 3 MB (2 m mesh) are not
/// grown again each step (interior mutability: the step is `&self`). Cloning gives empty ones.
#[derive(Default)]
struct MatrixBuffer(std::sync::Mutex<MatrixParts>);

impl MatrixBuffer {
    fn take(&self) -> MatrixParts {
        std::mem::take(&mut *self.0.lock().unwrap_or_else(|e| e.into_inner()))
    }
    fn keep(&self, mut parts: MatrixParts) {
        parts.clear();
        *self.0.lock().unwrap_or_else(|e| e.into_inner()) = parts;
    }
}

impl Clone for MatrixBuffer {
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl std::fmt::Debug for MatrixBuffer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "MatrixBuffer")
    }
}

/// Where the reused Newton matrix was built: the step's start state, length and unknowns.
#[derive(Debug, Clone, PartialEq)]
struct JacobianOrigin {
    state: PlantState,
    h: f64,
    u: Vec<f64>,
    /// The step's contact approach speeds when it was built.
    memory: Vec<f64>,
}

/// The iterate a Newton increment started from.
struct NewtonBase {
    u: Vec<f64>,
    delta: Vec<f64>,
    /// Residual 2-norm and largest entry at `u`.
    l2: f64,
    inf: f64,
    /// Step fraction taken along `-delta`.
    alpha: f64,
    /// Whether `delta` came from a matrix built at `u` (full Newton).
    fresh: bool,
    /// The step's contact approach speeds as they stood at `u`.
    memory: Vec<f64>,
}

impl NewtonBase {
    /// Newton's iterate back on its last step, `u - alpha delta` (`alpha` 0: the base itself),
    /// and the contact approach speeds back to the base's: the points a rejected iterate found
    /// inside the target for the first time are forgotten with it. Without this, a wild iterate
    /// (a reused matrix's step after the contact set changed went 1.6 m deep) froze approach
    /// speeds of its own for the rest of the step; on the 2 m escape scenario's 7.5-8.5 s window
    /// that made 16 more attempts fail (51 against 35, and 5,100 against 3,500 iterations
    /// spent in failed attempts).
    fn retreat(&self, alpha: f64, u: &mut [f64], memory: &mut [f64]) {
        for ((ui, bi), d) in u.iter_mut().zip(&self.u).zip(&self.delta) {
            *ui = bi - alpha * d;
        }
        memory.copy_from_slice(&self.memory);
    }
}

/// Cost of one factorisation in residual evaluations, as the refactorisation rule counts it
/// (2 m mesh: a factorisation about 8.5 ms, a residual about 0.5 ms, but 20, 80 and 160 were
/// all slower on the escape scenario, with and without Anderson mixing; a fixed figure keeps the
/// solver's decisions deterministic, so a restored FMU state resumes bit-identically).
pub const FACTOR_COST_EVALS: f64 = 40.0;

/// Relative difference of two step lengths (s) that counts as roundoff: a Newton matrix built
/// for the one serves the other (modified Newton; the matrix need not be exact).
pub const SAME_STEP: f64 = 1e-9;

/// The bending part of the element tangent in the Newton matrix: none
/// ([`BendingTangent::Dropped`]). The net's bending stiffness (`D11` = 0.12 N m against
/// `A11` = 1.95e6 N/m) puts about `h² θ² D / a²` = 3e-7 kg on a node's diagonal, where its mass
/// puts about 0.05 kg, so the Newton matrix loses nothing Newton can feel, and the element
/// tangent half its outer products (damped force and tangent 22.7 -> 16.5 us an element,
/// `cargo bench --bench net`). The residual keeps the exact bending force, so only the Newton
/// path changes. On the 2 m escape scenario's 8.0-8.5 s window (one thread, CPU time, two
/// alternating runs, 2026-12-17, 2d366a5): 6.70 and 6.35 s against 8.39 and 7.91 s with the
/// Gauss-Newton bending tangent (`B_bᵀ D B_b`), 1,795 iterations, 352
/// factorisations and no halving against 1,887, 374 and 2; the tow window 12-14 s 16.97 s
/// against 17.85 s, 5,975 iterations and 984 factorisations against 5,944 and 986.
pub const NEWTON_BENDING_TANGENT: BendingTangent = BendingTangent::Dropped;

/// Smallest backtracking fraction of a full-Newton step.
const ALPHA_MIN: f64 = 1.0 / 32.0;

/// A factorised Newton matrix kept for the next steps, with its origin.
#[derive(Debug, Clone)]
struct Jacobian {
    factor: Arc<Factorised>,
    origin: JacobianOrigin,
}

/// What one residual evaluation produces.
struct Evaluation {
    residual: Vec<f64>,
    /// Impulse scale (N s, N m s): the largest single term of any row.
    scale: f64,
    end: PlantState,
    outputs: StepOutputs,
}

/// The θ-point `(1 - θ) a + θ b` of a step's start and end values `a`, `b`.
fn theta_point(theta: f64, a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter()
        .zip(b)
        .map(|(a, b)| (1.0 - theta) * a + theta * b)
        .collect()
}

/// Column map of one net slot into the unknowns: `col`, width 3 (free) or 6 (slave of the
/// spacecraft's [v, w]), and the 3 x 6 map G.
#[derive(Clone, Copy)]
struct SlotMap {
    col: usize,
    free: bool,
    g: SMatrix<f64, 3, 6>,
}

/// Shortest internal step a halving may reach (s): 1 ns, or 1024 units in the last place of
/// the time at `t_end` (so that the step moves the time by at least 1024 representable
/// values). A shorter step makes no progress worth its work: the step is discarded instead.
pub const MIN_INTERNAL_STEP: f64 = 1e-9;

/// Most work the failed step attempts of one [`Plant::step_to`] call (one `fmi2DoStep`) may
/// spend, in residual evaluations with each factorisation counted as [`FACTOR_COST_EVALS`]:
/// 6,000, about six failed attempts at the default `solver.max_newton_iter` (100 iterations
/// and some 25 factorisations each when Newton stagnates), 4 s of CPU on the default 1 m mesh.
/// Beyond it the call ends with [`PlantError::Discard`] naming the work spent. Without it a
/// state in which Newton fails at every step length retried each of the call's internal steps
/// up to `max_step_halvings` times: a target thrown in at 1,000 m/s spent 85,000 such
/// evaluations (64 s of CPU) in one 10 ms step. The main scenarios' failed attempts (10 ms
/// communication steps, 1 m mesh) cost at most 1,140 in one call (escape) and 3,180 (spin,
/// three attempts in the call ending at 9.29 s): the bound is about twice the largest. A
/// count, not a clock: the answer does not depend on the machine, so a restored FMU state
/// replays it exactly.
pub const MAX_REJECTED_WORK_PER_CALL: f64 = 6000.0;

/// The internal-step floor at the end time `t_end` (s), see [`MIN_INTERNAL_STEP`].
pub fn internal_step_floor(t_end: f64) -> f64 {
    let a = t_end.abs();
    MIN_INTERNAL_STEP.max(1024.0 * (a.next_up() - a))
}

fn param_err(variable: &str, reason: impl std::fmt::Display) -> PlantError {
    PlantError::Param(ParamError::new(variable, reason.to_string()))
}

impl Plant {
    /// Builds the plant at t = 0 from validated parameters: the net in its reference (open
    /// pocket) configuration at rest, the spacecraft at rest at the origin, the target at
    /// `target.r0` with `target.v0` and `target.w0`.
    pub fn new(params: PlantParams) -> Result<Self, PlantError> {
        params.validate()?;
        let p = &params;
        let n = &p.net;
        let geometry = PocketGeometry {
            side: p.rods.ring_side,
            depth: p.rods.rod_length,
            root_offset: p.rods.y_root,
            element_size: (p.rods.ring_side / n.n_around as f64)
                .max(p.rods.rod_length / n.n_along as f64),
        };
        let mesh = Mesh::pocket_divided(&geometry, n.n_around, n.n_along)
            .map_err(|e| param_err("net.n_around", e))?;
        let material = NetPlate::with_regularisation(
            n.thread_diameter,
            n.mesh_spacing,
            n.youngs_modulus,
            n.density,
            n.compression_fraction,
            n.slack_band.max(1e-12),
            n.shear_fraction,
            n.shear_fraction,
        )
        .and_then(|m| m.with_buckling_load(n.buckling_load))
        .map_err(|e| param_err("net.thread_diameter", e))?;
        let attach = Attachment::new(&mesh, &p.rods).map_err(|e| param_err("ring.side", e))?;
        let x = mesh.reference_vector();
        let v = vec![0.0; x.len()];
        let diag = |j: [f64; 3]| Matrix3::from_diagonal(&Vector3::new(j[0], j[1], j[2]));
        let sc_mass = MassProperties {
            mass: p.spacecraft.mass,
            inertia: diag(p.spacecraft.inertia),
        };
        let target_mass = MassProperties {
            mass: p.target.mass,
            inertia: diag(p.target.inertia),
        };
        let t = &p.target;
        let mut target = BodyState::at(Vector3::from(t.r0));
        target.v = Vector3::from(t.v0);
        target.w = Vector3::from(t.w0);
        let root_face = RootFace {
            y_root: p.rods.y_root,
            radius: p.rods.circumradius(),
        };
        let contact = ContactModel::new(&p.contact, &t.shape, &mesh)
            .map_err(|e| param_err("contact.stiffness", e))?;
        let winch = if p.winch.enabled {
            (0..)
                .map_while(|k| mesh.node_set(&format!("cord_{k}")).ok())
                .map(|path| (path.to_vec(), ClosingLine::new(p.winch.clone())))
                .collect()
        } else {
            Vec::new()
        };
        let vtk = if p.vtk.dir.is_empty() {
            None
        } else {
            Some(VtkWriter::new(&p.vtk.dir, p.vtk.interval).map_err(|e| param_err("vtk_dir", e))?)
        };
        // One approach speed per net sample point, and the last for the spacecraft's face.
        let n_points = contact.point_count() + 1;
        let state = PlantState {
            t: 0.0,
            x,
            v,
            sc: BodyState::at(Vector3::zeros()),
            target,
            force: Vector3::zeros(),
            torque: Vector3::zeros(),
            contact_v0: vec![0.0; n_points],
        };
        let estimator = TorqueEstimator::new(p.torque_estimate.clone());
        let theta = 1.0 / (1.0 + p.solver.rho_inf);
        let mut plant = Self {
            params,
            mesh: Arc::new(mesh),
            material,
            attach,
            theta,
            sc_mass,
            target_mass,
            contact,
            root_face,
            winch,
            state,
            estimator,
            vtk,
            outputs: StepOutputs::default(),
            peaks: IntervalPeaks::default(),
            stats: SolverStats::default(),
            symbolic: SymbolicCache::default(),
            element_pattern: Arc::new(Vec::new()),
            matrix: MatrixBuffer::default(),
            jacobian: None,
            increment_reach: Vec::new(),
            mass: SlotMass::default(),
            helpers: Helpers::default(),
            slave_motions: SlaveMotions::default(),
        };
        plant.element_pattern = Arc::new(plant.element_keys());
        plant.increment_reach = increment_reach(&plant.mesh, &plant.attach, plant.unknowns());
        plant.mass = SlotMass::new(&plant.mesh, plant.material.areal_density());
        plant.write_vtk()?;
        Ok(plant)
    }

    /// The current state.
    pub fn state(&self) -> &PlantState {
        &self.state
    }

    /// Time (s).
    pub fn time(&self) -> f64 {
        self.state.t
    }

    /// The net mesh.
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// Outputs of the last step.
    pub fn outputs(&self) -> &StepOutputs {
        &self.outputs
    }

    /// Solver statistics.
    pub fn stats(&self) -> &SolverStats {
        &self.stats
    }

    /// Largest forces over the internal steps of the last [`Self::step_to`].
    pub fn interval_peaks(&self) -> IntervalPeaks {
        self.peaks
    }

    /// The target's place in the pocket now: `p = R_scᵀ (r_t - r_sc)` in the spacecraft body
    /// frame, depth `-p_y - y_root`, radial offset `sqrt(p_x² + p_z²)`.
    pub fn pocket_position(&self) -> PocketPosition {
        let s = &self.state;
        let p = s.sc.q.inverse() * (s.target.r - s.sc.r);
        PocketPosition {
            depth: -p.y - self.params.rods.y_root,
            radial: (p.x * p.x + p.z * p.z).sqrt(),
            velocity: s.sc.q.inverse() * (s.target.v - s.sc.v),
        }
    }

    /// Phase of the sequence now.
    pub fn phase(&self) -> Phase {
        self.params.sequence.phase(self.state.t)
    }

    /// The degraded contact-torque estimate `contact.torque_est` (N m, body).
    pub fn torque_estimate(&self) -> Vector3<f64> {
        self.estimator.output()
    }

    /// Sets the inputs: force on the spacecraft (N, inertial) and torque (N m, body); an error
    /// naming the input if not finite.
    pub fn set_inputs(
        &mut self,
        force: Vector3<f64>,
        torque: Vector3<f64>,
    ) -> Result<(), ParamError> {
        for i in 0..3 {
            ParamError::finite(&format!("force[{}]", i + 1), force[i])?;
            ParamError::finite(&format!("torque[{}]", i + 1), torque[i])?;
        }
        self.state.force = force;
        self.state.torque = torque;
        Ok(())
    }

    /// Total linear momentum of spacecraft, target and net (N s, inertial): the net's is
    /// `sum_pos (M v)`, the position rows of its consistent momentum.
    pub fn linear_momentum(&self) -> Vector3<f64> {
        let s = &self.state;
        let mv = self.mass_times(&s.v);
        let mut p = self.sc_mass.mass * s.sc.v + self.target_mass.mass * s.target.v;
        for node in 0..self.mesh.node_count() {
            p += Vector3::new(mv[9 * node], mv[9 * node + 1], mv[9 * node + 2]);
        }
        p
    }

    /// Total angular momentum about the inertial origin (N m s, inertial), the net's from its
    /// consistent mass: `sum over elements of ∫ rho_A r x v dA` (4x4 Gauss).
    pub fn angular_momentum(&self) -> Vector3<f64> {
        let s = &self.state;
        let mut l = s.sc.r.cross(&(self.sc_mass.mass * s.sc.v))
            + s.sc.q * (self.sc_mass.inertia * s.sc.w)
            + s.target.r.cross(&(self.target_mass.mass * s.target.v))
            + s.target.q * (self.target_mass.inertia * s.target.w);
        let rho = self.material.areal_density();
        for el in 0..self.mesh.elements.len() {
            let t = &self.mesh.tables[self.mesh.elements[el].table];
            let e = self.mesh.element_coords(&s.x, el);
            let ed = self.mesh.element_coords(&s.v, el);
            for a in 0..12 {
                for b in 0..12 {
                    let m = rho * t.unit_mass[a][b];
                    if m != 0.0 {
                        l += m * Vector3::from(e[a]).cross(&Vector3::from(ed[b]));
                    }
                }
            }
        }
        l
    }

    /// Energies now (J).
    pub fn energies(&self) -> Energies {
        let s = &self.state;
        let mv = self.mass_times(&s.v);
        let net_kinetic = 0.5 * mv.iter().zip(&s.v).map(|(a, b)| a * b).sum::<f64>();
        let mut net_strain = 0.0;
        for el in 0..self.mesh.elements.len() {
            let t = &self.mesh.tables[self.mesh.elements[el].table];
            let e = self.mesh.element_coords(&s.x, el);
            net_strain += strain_energy(t, &self.mesh.element_references[el], &self.material, &e);
        }
        Energies {
            spacecraft_kinetic: self.sc_mass.kinetic_energy(&s.sc),
            target_kinetic: self.target_mass.kinetic_energy(&s.target),
            net_kinetic,
            net_strain,
        }
    }

    /// `M v` for the net (consistent mass), per DOF.
    fn mass_times(&self, v: &[f64]) -> Vec<f64> {
        self.mass.times(v)
    }

    /// Number of unknowns of the coupled step.
    fn unknowns(&self) -> usize {
        3 * self.attach.n_free + 12
    }

    /// Advances to `t_end` (s) with internal steps of at most `solver.step`, the last one ending
    /// exactly at `t_end`. A failed step is retried with halved steps (up to
    /// `solver.max_step_halvings` times, and not below [`internal_step_floor`]); if it still
    /// fails, or once the call's failed attempts have spent more than
    /// [`MAX_REJECTED_WORK_PER_CALL`], the plant keeps the state of the last completed
    /// internal step and returns [`PlantError::Discard`] with the reason.
    pub fn step_to(&mut self, t_end: f64) -> Result<(), PlantError> {
        self.advance(t_end, Trace::off())
    }

    /// [`Plant::step_to`] with the Newton solver's trace passed to `sink`, one line per event
    /// (each iteration's residual and where it is largest, refactorisations and why, the
    /// factorisations' cost, the increments, failed attempts). The trace changes nothing the
    /// plant computes.
    pub fn step_to_traced(
        &mut self,
        t_end: f64,
        sink: &mut dyn FnMut(&str),
    ) -> Result<(), PlantError> {
        self.advance(t_end, Trace::to(sink))
    }

    fn advance(&mut self, t_end: f64, mut trace: Trace<'_>) -> Result<(), PlantError> {
        if !t_end.is_finite() || t_end < self.state.t - 1e-12 {
            return Err(PlantError::Discard(format!(
                "communication point {t_end} s is before the plant time {} s",
                self.state.t
            )));
        }
        let h_max = self.params.solver.step;
        self.peaks = IntervalPeaks::default();
        // Iterations and factorisations of this call's failed attempts.
        let (mut failed_iterations, mut failed_factorisations) = (0u64, 0u64);
        while t_end - self.state.t > 1e-12 * t_end.abs().max(1.0) {
            let remaining = t_end - self.state.t;
            let mut h = if remaining <= h_max * (1.0 + 1e-6) {
                remaining
            } else {
                h_max
            };
            let mut last_err = String::new();
            let mut done = false;
            let floor = internal_step_floor(t_end);
            for attempt in 0..=self.params.solver.max_step_halvings {
                if attempt > 0 && h < floor {
                    return Err(PlantError::Discard(format!(
                        "at t = {:.6} s, the step halved to {h:.3e} s is below the floor {floor:.3e} s (no progress) after {attempt} halvings: {last_err}",
                        self.state.t
                    )));
                }
                let mut work = AttemptWork::default();
                match self.try_step(h, &mut work, &mut trace) {
                    Ok((end, outputs, iterations, factorisations, residual, jacobian)) => {
                        let exact_end = h == remaining;
                        self.jacobian = jacobian;
                        self.commit(
                            end,
                            outputs,
                            iterations,
                            factorisations,
                            residual,
                            if exact_end { Some(t_end) } else { None },
                        )?;
                        done = true;
                        break;
                    }
                    Err(e) => {
                        trace.line(|| {
                            format!(
                                "t {:.4} h {h:.2e} attempt {attempt} failed: {e}",
                                self.state.t
                            )
                        });
                        last_err = e;
                        self.stats.rejected_iterations += work.iterations;
                        self.stats.rejected_factorisations += work.factorisations;
                        failed_iterations += work.iterations;
                        failed_factorisations += work.factorisations;
                        let spent = failed_iterations as f64
                            + FACTOR_COST_EVALS * failed_factorisations as f64;
                        if spent > MAX_REJECTED_WORK_PER_CALL {
                            return Err(PlantError::Discard(format!(
                                "at t = {:.6} s, the failed step attempts of this communication step spent {failed_iterations} Newton iterations and {failed_factorisations} factorisations ({spent} residual evaluations, a factorisation counted as {FACTOR_COST_EVALS}), more than the {MAX_REJECTED_WORK_PER_CALL} one fmi2DoStep may spend on failed attempts; the last, step {h:.3e} s after {attempt} halvings: {last_err}",
                                self.state.t
                            )));
                        }
                        if attempt < self.params.solver.max_step_halvings {
                            self.stats.retries += 1;
                            h *= 0.5;
                        }
                    }
                }
            }
            if !done {
                return Err(PlantError::Discard(format!(
                    "at t = {:.6} s, step {h:.3e} s after {} halvings: {last_err}",
                    self.state.t, self.params.solver.max_step_halvings
                )));
            }
        }
        Ok(())
    }

    fn commit(
        &mut self,
        mut end: PlantState,
        outputs: StepOutputs,
        iterations: u64,
        factorisations: u64,
        residual: f64,
        exact_t: Option<f64>,
    ) -> Result<(), PlantError> {
        if let Some(t) = exact_t {
            end.t = t;
        }
        self.state = end;
        self.peaks.contact_force = self.peaks.contact_force.max(outputs.contact.force.norm());
        self.peaks.face_force = self.peaks.face_force.max(outputs.face_force);
        self.outputs = outputs;
        self.stats.steps += 1;
        self.stats.newton_iterations += iterations;
        self.stats.factorisations += factorisations;
        self.stats.last_iterations = iterations;
        self.stats.last_residual = residual;
        self.estimator
            .update(self.state.t, &self.outputs.contact_torque_true);
        self.write_vtk()
    }

    fn write_vtk(&mut self) -> Result<(), PlantError> {
        let Some(vtk) = self.vtk.as_mut() else {
            return Ok(());
        };
        if !vtk.due(self.state.t) {
            return Ok(());
        }
        let s = &self.state;
        let nodes: Vec<Vector3<f64>> = (0..self.mesh.node_count())
            .map(|k| Vector3::new(s.x[9 * k], s.x[9 * k + 1], s.x[9 * k + 2]))
            .collect();
        let quads: Vec<[usize; 4]> = self.mesh.elements.iter().map(|e| e.nodes).collect();
        let tension: Vec<f64> = (0..self.mesh.elements.len())
            .map(|el| {
                let t = &self.mesh.tables[self.mesh.elements[el].table];
                let e = self.mesh.element_coords(&s.x, el);
                // Centre Gauss point (index 4 of 3 x 3) membrane resultants, mean of N11 and N22.
                let (eps, _) = crate::ancf::element::gauss_point_strains(
                    t,
                    &self.mesh.element_references[el],
                    &e,
                    4,
                );
                let (nres, _) = self.material.membrane(&eps);
                0.5 * (nres[0] + nres[1])
            })
            .collect();
        let half = self.params.spacecraft.half_extents;
        let target = BodyFrame {
            shape: self.params.target.shape,
            position: s.target.r,
            orientation: s.target.q,
            speed: s.target.v.norm(),
        };
        let sc = BodyFrame {
            shape: TargetShape::Box { half_extents: half },
            position: s.sc.r,
            orientation: s.sc.q,
            speed: s.sc.v.norm(),
        };
        let net = NetFrame {
            nodes: &nodes,
            quads: &quads,
            tension: &tension,
        };
        vtk.write(s.t, &net, &target, &sc)
            .map_err(|e| param_err("vtk_dir", e))
    }

    fn slot_map(&self, slot: usize, sc1: &BodyState, motions: &Motions) -> SlotMap {
        let isc = 3 * self.attach.n_free;
        match self.attach.roles[slot] {
            SlotRole::Free(k) => {
                let mut g = SMatrix::<f64, 3, 6>::zeros();
                g.fixed_view_mut::<3, 3>(0, 0)
                    .copy_from(&Matrix3::identity());
                SlotMap {
                    col: 3 * k,
                    free: true,
                    g,
                }
            }
            SlotRole::Slave(k) => {
                let (p, _) = motions[k];
                let mut g = SMatrix::<f64, 3, 6>::zeros();
                if self.attach.slaves[k].kind == SlotKind::Position {
                    g.fixed_view_mut::<3, 3>(0, 0)
                        .copy_from(&Matrix3::identity());
                }
                let rot = sc1.q.to_rotation_matrix().into_inner();
                g.fixed_view_mut::<3, 3>(0, 3)
                    .copy_from(&(-rot * p.cross_matrix()));
                SlotMap {
                    col: isc,
                    free: false,
                    g,
                }
            }
        }
    }

    /// The `(row, col)` keys ([`pattern_key`]) of the values the element loop assembles, in its
    /// order: for each element, the entries of [`element_entries`]. The columns
    /// and widths of the slot maps depend only on the slot roles, so the pattern is fixed.
    fn element_keys(&self) -> Vec<u64> {
        let motions = self
            .slave_motions
            .at(&self.attach, &self.params.rods, self.state.t);
        let maps: Vec<SlotMap> = (0..self.state.x.len() / 3)
            .map(|slot| self.slot_map(slot, &self.state.sc, &motions))
            .collect();
        let mut keys = Vec::with_capacity(self.mesh.elements.len() * VALUES_PER_ELEMENT);
        for me in &self.mesh.elements {
            element_entries(
                &maps,
                me,
                |_, _| Matrix3::zeros(),
                |i, j, _| keys.push(pattern_key(i, j)),
            );
        }
        keys
    }

    /// Newton's starting point for a step from the current state: every velocity unknown at its
    /// start-of-step value; with the rows whose sum is the step's linear-momentum defect (free
    /// position slots and the two bodies' linear rows; slave position slots are summed into the
    /// spacecraft's).
    fn initial_guess(&self) -> (Vec<f64>, Vec<usize>) {
        let s0 = &self.state;
        let nf = self.attach.n_free;
        let isc = 3 * nf;
        let itg = isc + 6;
        let mut u = vec![0.0; self.unknowns()];
        let mut linear_rows = Vec::with_capacity(nf + 6);
        for (slot, role) in self.attach.roles.iter().enumerate() {
            if let SlotRole::Free(k) = *role {
                u[3 * k..3 * k + 3].copy_from_slice(&s0.v[3 * slot..3 * slot + 3]);
                if slot % 3 == 0 {
                    linear_rows.push(3 * k);
                }
            }
        }
        linear_rows.push(isc);
        linear_rows.push(itg);
        u[isc..isc + 3].copy_from_slice(s0.sc.v.as_slice());
        u[isc + 3..isc + 6].copy_from_slice(s0.sc.w.as_slice());
        u[itg..itg + 3].copy_from_slice(s0.target.v.as_slice());
        u[itg + 3..itg + 6].copy_from_slice(s0.target.w.as_slice());
        (u, linear_rows)
    }

    /// The coupled Newton matrix of the next internal step at its starting point: the number of
    /// unknowns and the `(row, col, value)` triplets (duplicates to be summed) that
    /// [`linear_solver::Factorised::new`] factorises. For benchmarks and tests of the linear
    /// solver on the plant's real matrices.
    pub fn newton_matrix(&self) -> (usize, Vec<(usize, usize, f64)>) {
        self.newton_matrix_at(&self.initial_guess().0)
    }

    /// As [`Plant::newton_matrix`], at the unknowns `u` instead of Newton's starting point.
    pub fn newton_matrix_at(&self, u: &[f64]) -> (usize, Vec<(usize, usize, f64)>) {
        let mut memory = self.state.contact_v0.clone();
        self.newton_matrix_with_memory(u, &mut memory)
    }

    /// The coupled residual of the next internal step at unknowns `u` (the end-of-step
    /// velocities, ordered as [`Plant::newton_matrix`]'s columns), with the contact approach
    /// speeds of a fresh step. With [`Plant::newton_matrix`], for finite-difference checks of the
    /// Jacobian.
    pub fn newton_residual(&self, u: &[f64]) -> Vec<f64> {
        let mut memory = self.state.contact_v0.clone();
        self.evaluate(&self.state, self.params.solver.step, u, &mut memory, None)
            .residual
    }

    /// As [`Plant::newton_residual`] with the step's contact approach speeds in `memory`
    /// (start from [`Plant::contact_memory`]; points met for the first time are filled in and
    /// then stay frozen, as within the plant's own Newton iteration).
    pub fn newton_residual_with_memory(&self, u: &[f64], memory: &mut [f64]) -> Vec<f64> {
        self.evaluate(&self.state, self.params.solver.step, u, memory, None)
            .residual
    }

    /// As [`Plant::newton_matrix_at`] with the step's contact approach speeds in `memory` (see
    /// [`Plant::newton_residual_with_memory`]).
    pub fn newton_matrix_with_memory(
        &self,
        u: &[f64],
        memory: &mut [f64],
    ) -> (usize, Vec<(usize, usize, f64)>) {
        let mut parts = MatrixParts::default();
        self.evaluate(
            &self.state,
            self.params.solver.step,
            u,
            memory,
            Some(&mut parts),
        );
        (self.unknowns(), parts.into_triplets(&self.element_pattern))
    }

    /// The committed contact approach speeds (m/s per sample point, then the front face's).
    pub fn contact_memory(&self) -> Vec<f64> {
        self.state.contact_v0.clone()
    }

    /// Newton's starting point of the next step (see [`Plant::newton_residual`]).
    pub fn newton_start(&self) -> Vec<f64> {
        self.initial_guess().0
    }

    /// One internal step of `h` (s) from the current state; the state is untouched.
    ///
    /// Newton on the coupled residual with a reused factorisation (modified Newton) while it
    /// contracts fast enough, a fresh one (full Newton, with backtracking) when it does not:
    ///
    /// - converged when the largest residual entry and the momentum defect (each component of
    ///   the sum of all linear-momentum rows, i.e. the step's error in `Δp = h F_in`) are at most
    ///   `solver.newton_tol` times the impulse scale (the largest single term of any row; at
    ///   least the roundoff floor `100 eps A11 a h` of the element forces), and the
    ///   last increment moved no point of the net by more than `solver.newton_dx_tol` (m; rad for
    ///   the bodies' rotations): `h max_k w_k |Δu_k|`, a slope weighted by the reach of its shape
    ///   function ([`increment_reach`]);
    /// - after a step with a fresh matrix the residual 2-norm must fall (Armijo,
    ///   `|r(u - α Δ)| ≤ (1 - 1e-4 α) |r(u)|`), else `α` is halved (down to 1/32): the
    ///   tension-only net law and the contact switch make full Newton cycle otherwise;
    /// - after a step with a reused matrix that raised the residual, Newton returns to the
    ///   previous iterate and refactorises there; when it contracts (ratio `ρ`), it refactorises
    ///   only if the iterations still needed, `ln(tol / |r|) / ln ρ`, would cost more than a
    ///   factorisation ([`FACTOR_COST_EVALS`] residual evaluations);
    /// - the iterates of one matrix are mixed by Anderson acceleration over the last
    ///   `solver.anderson_depth` differences ([`anderson`]): on the 2 m escape scenario's
    ///   8.0-8.5 s window 2,242 iterations and 523 factorisations at depth 6 against 3,157
    ///   and 546 for plain modified Newton (depth 0, which is the old solver to the last bit);
    /// - once the residual test is met and only the increment test is not, the residual is
    ///   within its tolerance (on the fine meshes at its roundoff floor) and its rises are
    ///   noise: the current matrix iterates on without backtracking or refactorising. On the 0.5 m mesh's free flight (0-0.3 s) that test had
    ///   drawn 62 of 74 factorisations and 44 % of the residual evaluations.
    ///
    /// `work` counts the attempt's residual evaluations and factorisations as they are spent, so
    /// that a failed attempt's cost is known too.
    #[allow(clippy::type_complexity)]
    fn try_step(
        &self,
        h: f64,
        work: &mut AttemptWork,
        trace: &mut Trace<'_>,
    ) -> Result<(PlantState, StepOutputs, u64, u64, f64, Option<Jacobian>), String> {
        let mut parts = self.matrix.take();
        let result = self.newton_step(h, &mut parts, work, trace);
        self.matrix.keep(parts);
        result
    }

    /// [`Plant::try_step`] with the matrix buffers `parts` (their contents are overwritten).
    #[allow(clippy::type_complexity)]
    fn newton_step(
        &self,
        h: f64,
        parts: &mut MatrixParts,
        work: &mut AttemptWork,
        trace: &mut Trace<'_>,
    ) -> Result<(PlantState, StepOutputs, u64, u64, f64, Option<Jacobian>), String> {
        let s0 = &self.state;
        let n = self.unknowns();
        let (mut u, linear_rows) = self.initial_guess();
        let rtol = self.params.solver.newton_tol;
        let dx_tol = self.params.solver.newton_dx_tol;
        // Roundoff floor of the residual (N s): an element force carries the roundoff of its
        // strains, eps A11 a per Gauss point; 100 eps A11 a h bounds the sum at a node.
        let size = self
            .mesh
            .tables
            .iter()
            .fold(0.0f64, |m, t| m.max(t.a).max(t.b));
        let floor = 100.0 * f64::EPSILON * self.params.net.membrane_stiffness() * size * h;
        let mut memory = s0.contact_v0.clone();
        let damping_start = self.damping_start(s0);
        // Modified Newton across steps: start from the last step's matrix if it was built for
        // this step length, to roundoff (the matrix's origin is part of the state, so a
        // restored plant rebuilds the very same factorisation). The last step of a
        // communication interval is its remainder, `t_end - t`, which misses `solver.step` by
        // the roundoff of the plant's time: compared exactly, it and the step after it found
        // no matrix (18 factorisations on the 0.5 m mesh's first 0.1 s in 10 ms communication
        // steps, 1 with the tolerance).
        let mut current: Option<Jacobian> = self
            .jacobian
            .as_ref()
            .filter(|j| (j.origin.h - h).abs() <= SAME_STEP * h)
            .cloned();
        let mut factor: Option<Arc<Factorised>> = current.as_ref().map(|j| j.factor.clone());
        let mut base: Option<NewtonBase> = None;
        let mut last_dx = f64::INFINITY;
        let mut last = (f64::INFINITY, f64::INFINITY);
        // Iterates of the current matrix, for Anderson's mixing (cleared at each new matrix).
        let mut mixing = Anderson::new(self.params.solver.anderson_depth);
        for iter in 0..self.params.solver.max_newton_iter {
            work.iterations = iter as u64 + 1;
            let clock = std::time::Instant::now();
            let ev = self.evaluate_from(s0, &damping_start, h, &u, &mut memory, None);
            let inf = inf_norm(&ev.residual);
            let mut defect = Vector3::zeros();
            for &row in &linear_rows {
                defect +=
                    Vector3::new(ev.residual[row], ev.residual[row + 1], ev.residual[row + 2]);
            }
            let defect = defect.amax();
            let l2 = if inf.is_finite() {
                ev.residual.iter().map(|r| r * r).sum::<f64>().sqrt()
            } else {
                f64::INFINITY
            };
            let tol = (rtol * ev.scale).max(floor);
            last = (inf, tol);
            trace.line(|| {
                format!(
                    "t {:.4} h {h:.2e} it {iter} |r| {inf:.3e} at {} of {n} tol {tol:.2e} dp {defect:.2e} dx {last_dx:.2e} eval {:?} pts {} pen {:.2e}",
                    s0.t,
                    largest_entry(&ev.residual).0,
                    clock.elapsed(),
                    ev.outputs.contact.points,
                    ev.outputs.contact.max_penetration,
                )
            });
            let residual_met = inf <= tol && defect <= tol;
            if residual_met && (last_dx <= dx_tol || inf == 0.0) {
                self.contact.check_penetration(&ev.outputs.contact)?;
                return Ok((
                    ev.end,
                    ev.outputs,
                    iter as u64,
                    work.factorisations,
                    inf,
                    current,
                ));
            }
            let mut refactor = factor.is_none();
            // With the residual test met, only the increment test keeps Newton going: the
            // residual is within its tolerance (on the fine meshes at its roundoff floor) and
            // no longer measures progress, so its rises neither backtrack nor refactorise; the
            // current matrix iterates on until the increment is small enough (a rise above the
            // tolerance brings the checks back).
            if let Some(b) = base.as_mut().filter(|_| !residual_met) {
                // NaN-explicit: a non-finite residual counts as no decrease.
                let sufficient = l2 <= (1.0 - 1e-4 * b.alpha) * b.l2;
                let decreased = l2 <= b.l2;
                if b.fresh && !sufficient && b.alpha > ALPHA_MIN {
                    // Backtrack along the full-Newton direction.
                    b.alpha *= 0.5;
                    b.retreat(b.alpha, &mut u, &mut memory);
                    last_dx = f64::INFINITY;
                    continue;
                }
                if !b.fresh && !decreased {
                    // The reused matrix made it worse: back to the previous iterate, fresh matrix.
                    b.retreat(0.0, &mut u, &mut memory);
                    refactor = true;
                    trace.line(|| format!("  refactor (worse): {} iterates mixed", mixing.len()));
                } else {
                    let rho = inf / b.inf;
                    let needed = if rho < 1.0 {
                        (tol.max(f64::MIN_POSITIVE) / inf).ln() / rho.ln()
                    } else {
                        f64::INFINITY
                    };
                    if needed > FACTOR_COST_EVALS && !refactor {
                        trace.line(|| {
                            format!(
                                "  refactor (slow): rho {rho:.3} after a fresh matrix {}",
                                b.fresh
                            )
                        });
                    }
                    refactor |= needed > FACTOR_COST_EVALS;
                }
            }
            if !inf.is_finite() && !refactor {
                return Err(format!("newton: non-finite residual at iteration {iter}"));
            }
            let mut residual = ev.residual;
            if refactor {
                mixing.clear();
                let clock = std::time::Instant::now();
                parts.clear();
                let ev = self.evaluate_from(s0, &damping_start, h, &u, &mut memory, Some(parts));
                if !inf_norm(&ev.residual).is_finite() {
                    return Err(format!("newton: non-finite residual at iteration {iter}"));
                }
                residual = ev.residual;
                let assembled = clock.elapsed();
                let f = Arc::new(Factorised::assembled(
                    n,
                    &parts.assembly(&self.element_pattern),
                    &self.symbolic,
                )?);
                factor = Some(f.clone());
                current = Some(Jacobian {
                    factor: f,
                    origin: JacobianOrigin {
                        state: s0.clone(),
                        h,
                        u: u.clone(),
                        memory: memory.clone(),
                    },
                });
                work.factorisations += 1;
                trace.line(|| {
                    format!(
                        "  factor {:?} (assembly {assembled:?}) values {} triplets {}",
                        clock.elapsed(),
                        parts.values.len(),
                        parts.triplets.len()
                    )
                });
            }
            let (inf_b, l2_b) = if refactor {
                let i = inf_norm(&residual);
                (i, residual.iter().map(|r| r * r).sum::<f64>().sqrt())
            } else {
                (inf, l2)
            };
            let mut delta = residual;
            factor
                .as_ref()
                .expect("factorised above")
                .solve(&mut delta)?;
            let base_u = u.clone();
            let increment: Vec<f64> = delta.iter().map(|d| -d).collect();
            match mixing.next(&base_u, &increment) {
                Some(mixed) => {
                    for ((d, b), x) in delta.iter_mut().zip(&base_u).zip(&mixed) {
                        *d = b - x;
                    }
                    u = mixed;
                }
                None => {
                    for (ui, d) in u.iter_mut().zip(&delta) {
                        *ui -= d;
                    }
                }
            }
            last_dx = h * weighted_inf_norm(&delta, &self.increment_reach);
            trace.line(|| {
                let (j, d) = largest_entry(&delta);
                format!("  increment max {d:.3e} at {j} (fresh {refactor})")
            });
            base = Some(NewtonBase {
                u: base_u,
                delta,
                l2: l2_b,
                inf: inf_b,
                alpha: 1.0,
                fresh: refactor,
                memory: memory.clone(),
            });
        }
        Err(format!(
            "newton: no convergence in {} iterations (residual {:.3e} above {:.3e} = solver.newton_tol x impulse scale)",
            self.params.solver.max_newton_iter, last.0, last.1
        ))
    }

    /// The spacecraft and the target at the θ-point of the unknowns `u`:
    /// `x_θ = x0 + h θ v_θ`, `v_θ = (1 - θ) v0 + θ v1` (rates likewise).
    fn bodies_at_theta(&self, s0: &PlantState, h: f64, u: &[f64]) -> (BodyState, BodyState) {
        let th = self.theta;
        let isc = 3 * self.attach.n_free;
        let itg = isc + 6;
        let v3 = |i: usize| Vector3::new(u[i], u[i + 1], u[i + 2]);
        let at = |b: &BodyState, v: Vector3<f64>, w: Vector3<f64>| {
            b.advanced(
                h * th,
                1.0,
                &((1.0 - th) * b.v + th * v),
                &((1.0 - th) * b.w + th * w),
            )
        };
        (
            at(&s0.sc, v3(isc), v3(isc + 3)),
            at(&s0.target, v3(itg), v3(itg + 3)),
        )
    }

    /// The front-face contact at the unknowns `u` (approach speed `v0`, m/s) and its impulses
    /// on the rows `[v_sc, w_sc, v_t, w_t]` (N s; N m s), to be added to the residual.
    fn face_impulses(
        &self,
        s0: &PlantState,
        h: f64,
        u: &[f64],
        v0: f64,
    ) -> (Option<root_face::FaceContact>, [f64; 12]) {
        let mut rows = [0.0; 12];
        let (sc, tg) = self.bodies_at_theta(s0, h, u);
        let (law, friction, shape) = self.contact.laws();
        let Some(c) = self
            .root_face
            .contact(shape, law, friction, &sc, &tg, Some(v0))
        else {
            return (None, rows);
        };
        let parts = [
            h * c.on_target,
            -h * c.spacecraft_torque_body(&sc),
            -h * c.on_target,
            -h * c.target_torque_body(&tg),
        ];
        for (k, part) in parts.iter().enumerate() {
            rows[3 * k..3 * k + 3].copy_from_slice(part.as_slice());
        }
        (Some(c), rows)
    }

    /// The net's end-of-step coordinates and velocities (every slot) for unknowns `u`: free
    /// slots by the θ-method, slave slots from the spacecraft's end pose `sc1` and the rods.
    fn net_end(&self, s0: &PlantState, h: f64, u: &[f64], sc1: &BodyState) -> (Vec<f64>, Vec<f64>) {
        let th = self.theta;
        let t1 = s0.t + h;
        let rot1 = sc1.q.to_rotation_matrix().into_inner();
        let n_dof = s0.x.len();
        let mut x1 = vec![0.0; n_dof];
        let mut v1 = vec![0.0; n_dof];
        let motions = self.slave_motions.at(&self.attach, &self.params.rods, t1);
        for (slot, role) in self.attach.roles.iter().enumerate() {
            let i = 3 * slot;
            match *role {
                SlotRole::Free(k) => {
                    for c in 0..3 {
                        v1[i + c] = u[3 * k + c];
                        x1[i + c] =
                            s0.x[i + c] + h * ((1.0 - th) * s0.v[i + c] + th * u[3 * k + c]);
                    }
                }
                SlotRole::Slave(k) => {
                    let (p, pd) = motions[k];
                    let (mut x, mut v) = (rot1 * p, rot1 * (sc1.w.cross(&p) + pd));
                    if self.attach.slaves[k].kind == SlotKind::Position {
                        x += sc1.r;
                        v += sc1.v;
                    }
                    x1[i..i + 3].copy_from_slice(x.as_slice());
                    v1[i..i + 3].copy_from_slice(v.as_slice());
                }
            }
        }
        (x1, v1)
    }

    /// The global slot (node `slot / 3`, coordinate `slot % 3`: r, r_x, r_y) of the free unknowns
    /// `3k..3k+3` (`usize::MAX` if there is no such block). For solver diagnostics.
    #[doc(hidden)]
    pub fn free_slot(&self, k: usize) -> usize {
        self.attach
            .roles
            .iter()
            .position(|r| matches!(r, SlotRole::Free(j) if *j == k))
            .unwrap_or(usize::MAX)
    }

    /// Residual of the coupled step at unknowns `u` and, if asked, the matrix triplets.
    ///
    /// `memory`: the step's contact approach speeds (see [`apply_contact`]), filled in
    /// for points met for the first time in this step.
    fn evaluate(
        &self,
        s0: &PlantState,
        h: f64,
        u: &[f64],
        memory: &mut [f64],
        jac: Option<&mut MatrixParts>,
    ) -> Evaluation {
        self.evaluate_from(s0, &self.damping_start(s0), h, u, memory, jac)
    }

    /// The net's elastic membrane resultants at the step's start `s0`, per element and Gauss
    /// point (N/m): the start of its stress-rate damping (`MembraneDamping::StressRate`,
    /// docs/design/net-physics.md §1), whose resultant is their change to the θ-point over
    /// θ h. It is as smooth in the coordinates as the law; the tangent form's position
    /// derivative, A11 / slack_band on the slack/taut switch, stalled Newton on the finer
    /// meshes at every step length.
    fn damping_start(&self, s0: &PlantState) -> Arc<Vec<[[f64; 3]; N_GAUSS]>> {
        Arc::new(
            (0..self.mesh.elements.len())
                .map(|el| {
                    membrane_resultants(
                        &self.mesh.tables[self.mesh.elements[el].table],
                        &self.mesh.element_references[el],
                        &self.material,
                        &self.mesh.element_coords(&s0.x, el),
                    )
                })
                .collect(),
        )
    }

    /// [`Plant::evaluate`] with the step's damping start computed once by the caller.
    fn evaluate_from(
        &self,
        s0: &PlantState,
        damping_start: &Arc<Vec<[[f64; 3]; N_GAUSS]>>,
        h: f64,
        u: &[f64],
        memory: &mut [f64],
        jac: Option<&mut MatrixParts>,
    ) -> Evaluation {
        let (element_values, mut jac) = match jac {
            Some(p) => (
                Some((&mut p.values, &mut p.helper_values)),
                Some(&mut p.triplets),
            ),
            None => (None, None),
        };
        let th = self.theta;
        let t1 = s0.t + h;
        let nf = self.attach.n_free;
        let isc = 3 * nf;
        let itg = isc + 6;
        let v3 = |i: usize| Vector3::new(u[i], u[i + 1], u[i + 2]);
        let sc1 = s0.sc.advanced(h, th, &v3(isc), &v3(isc + 3));
        let tg1 = s0.target.advanced(h, th, &v3(itg), &v3(itg + 3));
        let rot1 = sc1.q.to_rotation_matrix().into_inner();
        let n_dof = s0.x.len();
        let (x1, v1) = self.net_end(s0, h, u, &sc1);
        let xt = theta_point(th, &s0.x, &x1);
        let vt = theta_point(th, &s0.v, &v1);
        let dv: Vec<f64> = v1.iter().zip(&s0.v).map(|(a, b)| a - b).collect();

        // Net rows over every slot: M dv + h Q(x_θ, v_θ) - h F, summed in that order. The mass
        // product and the contact at the θ-point run on this thread while the element loop
        // starts on the helpers ([`NetElements::forces`]); the contact's forces on the net are
        // kept and subtracted after the element forces, as when everything ran in turn.
        let rho = self.material.areal_density();
        let beta = self.params.net.rayleigh_beta;
        let maps: Option<Arc<Vec<SlotMap>>> = jac.as_ref().map(|_| {
            let motions = self.slave_motions.at(&self.attach, &self.params.rods, t1);
            Arc::new(
                (0..n_dof / 3)
                    .map(|slot| self.slot_map(slot, &sc1, &motions))
                    .collect(),
            )
        });
        let req = TangentRequest {
            stiffness: h * th * th,
            damping: th,
        };
        let net = NetElements {
            mesh: self.mesh.clone(),
            material: self.material.clone(),
            beta,
            rho,
            h,
            req,
            damping_start: damping_start.clone(),
            damping_elapsed: th * h,
        };
        let (xt, vt) = (Arc::new(xt), Arc::new(vt));
        let tgt = s0.target.advanced(
            h * th,
            1.0,
            &((1.0 - th) * s0.target.v + th * tg1.v),
            &((1.0 - th) * s0.target.w + th * tg1.w),
        );
        let mut outputs = StepOutputs::default();
        let mut target_force = Vector3::zeros();
        let mut target_torque_body = Vector3::zeros();
        let mut contact_v0 = vec![0.0; s0.contact_v0.len()];
        let mut contact_pairs: Vec<(Vector3<f64>, Vector3<f64>)> = Vec::new();
        let mut contact_on_net: Vec<(usize, Vector3<f64>)> = Vec::new();
        let meanwhile = || {
            let r_mass = self.mass_times(&dv);
            let f_contact = apply_contact(
                &self.contact,
                &self.mesh,
                &xt,
                &vt,
                &tgt,
                memory,
                &mut contact_v0,
                h,
                th,
                itg,
                match (maps.as_deref().map(Vec::as_slice), jac.as_deref_mut()) {
                    (Some(m), Some(t)) => Some((m, t)),
                    _ => None,
                },
                &mut |g: usize, f: Vector3<f64>| contact_on_net.push((g, f)),
                &mut target_force,
                &mut target_torque_body,
                &mut outputs.contact,
                &mut contact_pairs,
            );
            (r_mass, f_contact)
        };
        let (parts, (mut r_net, f_contact)) = net.forces(
            &self.helpers,
            self.params.solver.threads,
            &xt,
            &vt,
            maps.as_ref(),
            element_values,
            meanwhile,
        );
        // Impulse scale (N s): the largest term entering any row.
        let mut scale = inf_norm(&r_net);
        for part in parts {
            for (r, p) in r_net.iter_mut().zip(&part.impulse) {
                *r += p;
            }
            scale = scale.max(part.scale);
        }
        for (g, f) in contact_on_net {
            for c in 0..3 {
                r_net[g + c] -= h * f[c];
            }
        }
        scale = scale.max(h * f_contact);

        // Contact of the target with the spacecraft's front face, at the θ-point. The approach
        // speed at first contact is frozen for the contact's duration (the last slot of the
        // contact memory), as for the net's sample points.
        let face_slot = memory.len() - 1;
        let face_v0 = {
            let (sc, tg) = self.bodies_at_theta(s0, h, u);
            let (law, _, shape) = self.contact.laws();
            match self.root_face.approach_rate(shape, &sc, &tg) {
                Some(_) if memory[face_slot] > 0.0 => memory[face_slot],
                Some(rate) => {
                    memory[face_slot] = rate.max(law.min_approach_speed);
                    memory[face_slot]
                }
                None => 0.0,
            }
        };
        if face_v0 > 0.0 {
            contact_v0[face_slot] = face_v0;
        }
        let (face, face_impulse) = self.face_impulses(s0, h, u, face_v0);
        if let Some(c) = &face {
            // Its 12x12 Jacobian block over the two bodies' unknowns by central differences.
            outputs.face_force = c.normal_force;
            contact_pairs.push((c.point, -c.on_target));
            scale = scale.max(h * c.on_target.norm());
            if let Some(trip) = jac.as_deref_mut() {
                let mut up = u.to_vec();
                for col in 0..12 {
                    let j = isc + col;
                    let du = 1e-7 * (1.0 + u[j].abs());
                    up[j] = u[j] + du;
                    let (_, rp) = self.face_impulses(s0, h, &up, face_v0);
                    up[j] = u[j] - du;
                    let (_, rm) = self.face_impulses(s0, h, &up, face_v0);
                    up[j] = u[j];
                    for row in 0..12 {
                        let d = (rp[row] - rm[row]) / (2.0 * du);
                        if d != 0.0 {
                            trip.push((isc + row, j, d));
                        }
                    }
                }
            }
        }

        // Winch cords along the modules, each at its commanded tension.
        for (nodes, line) in &self.winch {
            let r: Vec<Vector3<f64>> = nodes
                .iter()
                .map(|&k| Vector3::new(xt[9 * k], xt[9 * k + 1], xt[9 * k + 2]))
                .collect();
            let tt = s0.t + th * h;
            let lf = line.forces(tt, &r);
            outputs.winch_tension = outputs.winch_tension.max(lf.tension);
            for (j, &k) in nodes.iter().enumerate() {
                for c in 0..3 {
                    r_net[9 * k + c] -= h * lf.forces[j][c];
                }
                scale = scale.max(h * lf.forces[j].norm());
            }
            if let (Some(trip), Some(maps)) = (jac.as_deref_mut(), maps.as_ref()) {
                line.stiffness(tt, &r, |j, i, dk| {
                    let blk = -h * (dk * (h * th * th));
                    push_block(trip, &maps[3 * nodes[j]], &maps[3 * nodes[i]], &blk);
                });
            }
        }

        // Reduce to the unknowns.
        let n = self.unknowns();
        let mut res = vec![0.0; n];
        let mut sc_lin = Vector3::zeros();
        let mut sc_rot = Vector3::zeros();
        let motions = self.slave_motions.at(&self.attach, &self.params.rods, t1);
        for (slot, role) in self.attach.roles.iter().enumerate() {
            let r = Vector3::new(r_net[3 * slot], r_net[3 * slot + 1], r_net[3 * slot + 2]);
            match *role {
                SlotRole::Free(k) => res[3 * k..3 * k + 3].copy_from_slice(r.as_slice()),
                SlotRole::Slave(k) => {
                    let (p, _) = motions[k];
                    if self.attach.slaves[k].kind == SlotKind::Position {
                        sc_lin += r;
                    }
                    sc_rot += p.cross(&(rot1.transpose() * r));
                }
            }
        }
        outputs.net_force_on_sc = -sc_lin / h;
        outputs.net_torque_on_sc = -sc_rot / h;
        let (m, j) = (self.sc_mass.mass, self.sc_mass.inertia);
        let wt = (1.0 - th) * s0.sc.w + th * sc1.w;
        let rl = m * (sc1.v - s0.sc.v) - h * s0.force + sc_lin;
        let rr = j * (sc1.w - s0.sc.w) + h * wt.cross(&(j * wt)) - h * s0.torque + sc_rot;
        res[isc..isc + 3].copy_from_slice(rl.as_slice());
        res[isc + 3..isc + 6].copy_from_slice(rr.as_slice());
        let (mt, jt) = (self.target_mass.mass, self.target_mass.inertia);
        let wtt = (1.0 - th) * s0.target.w + th * tg1.w;
        let tl = mt * (tg1.v - s0.target.v) - h * target_force;
        let tr = jt * (tg1.w - s0.target.w) + h * wtt.cross(&(jt * wtt)) - h * target_torque_body;
        res[itg..itg + 3].copy_from_slice(tl.as_slice());
        res[itg + 3..itg + 6].copy_from_slice(tr.as_slice());
        for (k, f) in face_impulse.iter().enumerate() {
            res[isc + k] += f;
        }
        for part in [
            m * (sc1.v - s0.sc.v),
            h * s0.force,
            j * (sc1.w - s0.sc.w),
            h * s0.torque,
            h * wt.cross(&(j * wt)),
            mt * (tg1.v - s0.target.v),
            jt * (tg1.w - s0.target.w),
            h * wtt.cross(&(jt * wtt)),
        ] {
            scale = scale.max(part.amax());
        }
        if let Some(trip) = jac {
            for i in 0..3 {
                trip.push((isc + i, isc + i, m));
                trip.push((itg + i, itg + i, mt));
            }
            let gyro = |j: &Matrix3<f64>, w: &Vector3<f64>| {
                *j + h * th * (w.cross_matrix() * j - (j * w).cross_matrix())
            };
            let (gs, gt) = (gyro(&j, &wt), gyro(&jt, &wtt));
            for a in 0..3 {
                for b in 0..3 {
                    trip.push((isc + 3 + a, isc + 3 + b, gs[(a, b)]));
                    trip.push((itg + 3 + a, itg + 3 + b, gt[(a, b)]));
                }
            }
        }
        outputs.contact_torque_true = contact_torque_body(&sc1.q, &sc1.r, contact_pairs);
        let end = PlantState {
            t: t1,
            x: x1,
            v: v1,
            sc: sc1,
            target: tg1,
            force: s0.force,
            torque: s0.torque,
            contact_v0,
        };
        Evaluation {
            residual: res,
            scale,
            end,
            outputs,
        }
    }
}

/// The residual evaluations and factorisations one step attempt has spent so far.
#[derive(Debug, Default)]
struct AttemptWork {
    iterations: u64,
    factorisations: u64,
}

/// The index and magnitude of the entry of `v` largest in magnitude (the first of equals;
/// `(0, 0)` for an empty or all-zero `v`), for the solver's trace.
fn largest_entry(v: &[f64]) -> (usize, f64) {
    v.iter().enumerate().fold(
        (0, 0.0f64),
        |m, (i, x)| {
            if x.abs() > m.1 {
                (i, x.abs())
            } else {
                m
            }
        },
    )
}

/// `max_k |v_k| w_k` for positive weights `w`; infinite if any `v_k` is not finite.
fn weighted_inf_norm(v: &[f64], w: &[f64]) -> f64 {
    largest_magnitude(v.iter().zip(w).map(|(r, w)| r * w))
}

/// Peak of the cubic Hermite slope shape function `ξ (1 - ξ)²` over `ξ ∈ [0, 1]` (at `ξ = 1/3`):
/// a slope change `δ` at a node moves a point of an element of side `a` by at most
/// `SLOPE_REACH a |δ|` along that side.
pub const SLOPE_REACH: f64 = 4.0 / 27.0;

/// The increment test's weight per unknown: 1 for a free position slot (m per m), for a free
/// slope slot `r_x` (`r_y`) [`SLOPE_REACH`] times the longest side `a` (`b`) of the elements
/// at its node (m per unit slope), 1 for the bodies' velocities and angular velocities (m, rad).
///
/// So `h max_k w_k |Δu_k| <= newton_dx_tol` says that the last Newton increment moved no point
/// of the net by more than `newton_dx_tol` metres. Measured as metres, a slope was held
/// `1 / (SLOPE_REACH a)` times tighter than a position: 3.4x at 2 m, 6.8x at 1 m, 13.5x at
/// 0.5 m, where 36 % of the residual evaluations served that test alone (measured 2026-12-17
/// on the 0.5 m free flight, 0-0.3 s, before e6dd619).
fn increment_reach(mesh: &Mesh, attach: &Attachment, unknowns: usize) -> Vec<f64> {
    // Longest element side along each slope direction, per node.
    let mut side = vec![[0.0f64; 2]; mesh.reference.len()];
    for e in &mesh.elements {
        let t = &mesh.tables[e.table];
        for &k in &e.nodes {
            side[k][0] = side[k][0].max(t.a);
            side[k][1] = side[k][1].max(t.b);
        }
    }
    let mut reach = vec![1.0; unknowns];
    for (slot, role) in attach.roles.iter().enumerate() {
        if let SlotRole::Free(k) = *role {
            let w = match slot % 3 {
                0 => 1.0,
                d => SLOPE_REACH * side[slot / 3][d - 1],
            };
            reach[3 * k..3 * k + 3].fill(w);
        }
    }
    reach
}

/// The net's consistent mass `rho_A ∫ S_aᵀ S_b dA` (kg, kg m, kg m²) by slot rows: for slot
/// `s` (node `s / 3`, coordinate `s % 3`), the columns (first DOF of the other slot) and values
/// of its slot pairs, each acting on the three components alike. Within a row the entries keep
/// the order of the element loop they come from (element, then local slot `a`, then `b`), so
/// [`SlotMass::times`] sums every component in the order that loop did, to the bit, while
/// reading and writing each row once.
#[derive(Debug, Clone, Default)]
struct SlotMass {
    /// Row `s`'s entries are `start[s]..start[s + 1]`.
    start: Vec<usize>,
    columns: Vec<u32>,
    values: Vec<f64>,
}

impl SlotMass {
    /// The mass of `mesh` at areal density `rho` (kg/m²).
    fn new(mesh: &Mesh, rho: f64) -> Self {
        let slots = 3 * mesh.node_count();
        let slot = |node: usize, a: usize| 3 * node + a % 3;
        let mut count = vec![0usize; slots + 1];
        for el in &mesh.elements {
            for a in 0..12 {
                count[slot(el.nodes[a / 3], a) + 1] += 12;
            }
        }
        for s in 0..slots {
            count[s + 1] += count[s];
        }
        let start = count.clone();
        let mut next = count;
        let mut columns = vec![0u32; start[slots]];
        let mut values = vec![0.0; start[slots]];
        for el in &mesh.elements {
            let t = &mesh.tables[el.table];
            for a in 0..12 {
                let row = slot(el.nodes[a / 3], a);
                for b in 0..12 {
                    let k = next[row];
                    columns[k] = (3 * slot(el.nodes[b / 3], b)) as u32;
                    values[k] = rho * t.unit_mass[a][b];
                    next[row] += 1;
                }
            }
        }
        Self {
            start,
            columns,
            values,
        }
    }

    /// `M v` per DOF.
    fn times(&self, v: &[f64]) -> Vec<f64> {
        slot_mass_times(self, v)
    }
}

/// [`SlotMass::times`], compiled also for AVX2 with FMA and chosen at run time (as
/// [`element_run`]; the same bits either way).
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn slot_mass_times(mass: &SlotMass, v: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; v.len()];
    for (s, row) in mass.start.windows(2).enumerate() {
        let mut acc = [0.0; 3];
        for k in row[0]..row[1] {
            let (g, m) = (mass.columns[k] as usize, mass.values[k]);
            for c in 0..3 {
                acc[c] += m * v[g + c];
            }
        }
        out[3 * s..3 * s + 3].copy_from_slice(&acc);
    }
    out
}

/// Largest absolute entry; infinite if any entry is not finite (f64::max would drop a NaN).
fn inf_norm(v: &[f64]) -> f64 {
    largest_magnitude(v.iter().copied())
}

/// Largest `|x|` of `values`; infinite if any is not finite.
fn largest_magnitude(values: impl Iterator<Item = f64>) -> f64 {
    values.fold(0.0f64, |m, r| {
        if r.is_finite() {
            m.max(r.abs())
        } else {
            f64::INFINITY
        }
    })
}

impl Plant {
    /// Sets an initial motion other than rest at the origin (the FMU parameters `sc.q0`,
    /// `sc.r0`, `sc.v0`, `sc.w0`, `target.q0`), at t = 0 before the first step: the spacecraft,
    /// with its rods and the net hung from them moved as one rigid body, at attitude `sc_q`
    /// (body to inertial), position `sc_r` (m, inertial), velocity `sc_v` (m/s, inertial) and
    /// body rate `sc_w` (rad/s); the target turned to `target_q`. With `R` the rotation of
    /// `sc_q` and `w_I = R sc_w`, a net coordinate `x_B` of the open-pocket reference (body
    /// frame) becomes `sc_r + R x_B` (node positions) or `R x_B` (slopes), with the rate
    /// `sc_v + w_I x (R x_B)` or `w_I x (R x_B)`: the rigid motion the root ring and the (still
    /// open, at rest) rods impose on their slave slots. The VTK frame of t = 0 is rewritten.
    pub fn set_initial_motion(
        &mut self,
        sc_q: nalgebra::UnitQuaternion<f64>,
        sc_r: Vector3<f64>,
        sc_v: Vector3<f64>,
        sc_w: Vector3<f64>,
        target_q: nalgebra::UnitQuaternion<f64>,
    ) -> Result<(), PlantError> {
        if self.state.t != 0.0 || self.stats.steps != 0 {
            return Err(param_err(
                "sc.q0",
                "the initial motion can only be set at t = 0, before the first step",
            ));
        }
        let rot = sc_q.to_rotation_matrix().into_inner();
        let w_inertial = rot * sc_w;
        let s = &mut self.state;
        for node in 0..self.mesh.node_count() {
            for part in 0..3 {
                let k = 9 * node + 3 * part;
                let body = Vector3::new(s.x[k], s.x[k + 1], s.x[k + 2]);
                let arm = rot * body;
                let (x, v) = if part == 0 {
                    (sc_r + arm, sc_v + w_inertial.cross(&arm))
                } else {
                    (arm, w_inertial.cross(&arm))
                };
                s.x[k..k + 3].copy_from_slice(x.as_slice());
                s.v[k..k + 3].copy_from_slice(v.as_slice());
            }
        }
        s.sc.q = sc_q;
        s.sc.r = sc_r;
        s.sc.v = sc_v;
        s.sc.w = sc_w;
        s.target.q = target_q;
        self.jacobian = None;
        if self.vtk.is_some() {
            self.vtk = Some(
                VtkWriter::new(&self.params.vtk.dir, self.params.vtk.interval)
                    .map_err(|e| param_err("vtk_dir", e))?,
            );
            self.write_vtk()?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A retreat puts the iterate on the base's line and forgets what a rejected iterate wrote
    /// into the approach speeds.
    #[test]
    fn retreat_restores_the_iterate_line_and_the_contact_memory() {
        let base = NewtonBase {
            u: vec![1.0, 2.0, 3.0],
            delta: vec![0.5, -1.0, 2.0],
            l2: 1.0,
            inf: 1.0,
            alpha: 1.0,
            fresh: true,
            memory: vec![0.0, 0.3, 0.0, 0.0],
        };
        // The rejected iterate and the speeds it froze (two points met for the first time).
        let mut u = vec![9.0, 9.0, 9.0];
        let mut memory = vec![1e-3, 0.3, 0.0, 7e3];
        base.retreat(0.25, &mut u, &mut memory);
        assert_eq!(u, vec![1.0 - 0.125, 2.0 + 0.25, 3.0 - 0.5]);
        assert_eq!(memory, base.memory);
        base.retreat(0.0, &mut u, &mut memory);
        assert_eq!(u, base.u);
    }

    /// The slot-row mass product equals, to the bit, the element-by-element loop it replaced,
    /// and a rigid translation of the net carries the momentum `rho_A A u` (A the reference
    /// area of the mesh, the sum of the elements' `a b`), on the 2 m pocket.
    #[test]
    fn slot_mass_product_is_the_element_loop_and_carries_a_translation_s_momentum() {
        let mesh = Mesh::pocket(&PocketGeometry::default()).unwrap();
        let rho = 0.045;
        let mass = SlotMass::new(&mesh, rho);
        let n = mesh.dof_count();
        let v: Vec<f64> = (0..n).map(|i| ((i as f64) * 0.731).sin()).collect();
        let mut reference = vec![0.0; n];
        for el in &mesh.elements {
            let t = &mesh.tables[el.table];
            for a in 0..12 {
                let ga = 9 * el.nodes[a / 3] + 3 * (a % 3);
                for b in 0..12 {
                    let gb = 9 * el.nodes[b / 3] + 3 * (b % 3);
                    let m = rho * t.unit_mass[a][b];
                    for c in 0..3 {
                        reference[ga + c] += m * v[gb + c];
                    }
                }
            }
        }
        let fast = mass.times(&v);
        assert!(fast
            .iter()
            .zip(&reference)
            .all(|(a, b)| a.to_bits() == b.to_bits()));
        // Rigid translation at (0.3, -1.2, 2.0) m/s: node velocities only, slope rates zero.
        let u = [0.3, -1.2, 2.0];
        let mut vt = vec![0.0; n];
        for node in 0..mesh.node_count() {
            vt[9 * node..9 * node + 3].copy_from_slice(&u);
        }
        let mv = mass.times(&vt);
        let area: f64 = mesh
            .elements
            .iter()
            .map(|e| mesh.tables[e.table].a * mesh.tables[e.table].b)
            .sum();
        for c in 0..3 {
            let momentum: f64 = (0..mesh.node_count()).map(|k| mv[9 * k + c]).sum();
            let expected = rho * area * u[c];
            assert!(
                (momentum - expected).abs() <= 1e-12 * expected.abs(),
                "component {c}: {momentum} against {expected}"
            );
        }
    }
}
