//! The interface between an implicit integrator and what it integrates.
//!
//! An [`ImplicitSystem`] is a second-order system in residual form
//!
//! ```text
//! r(q, v, a, t) = M(q) a + g(q, v, t) = 0,      g = internal - external generalised forces
//! ```
//!
//! over `n = dof_count()` velocity-space DOFs. The configuration `q` is owned by the system and
//! may live on a manifold: the solver never adds to `q` itself, it hands the system a
//! displacement `d` (a vector of the velocity space, measured from the configuration at the start
//! of the step) and the system applies its retraction, `q = q_n ⊕ d`: additive for the net's
//! nodal coordinates, `quat_n ⊗ exp(d_rot / 2)` for a rigid body's attitude with body-frame rates
//! (the Lie-group generalized-alpha of Brüls and Cardona 2010).
//!
//! Newton's iteration matrix is `S = c_M M + c_C ∂g/∂v + c_K ∂g/∂q`
//! ([`IterationCoefficients`]); systems add their entries into [`MatrixValues`] on a sparsity
//! pattern they declared once ([`ImplicitSystem::add_pattern`]), using slot indices they
//! precompute in [`ImplicitSystem::bind_pattern`].
//!
//! Prescribed DOFs (nodes driven by the spacecraft or a rod; fixed supports) are declared once by
//! [`ImplicitSystem::prescribed_dofs`] and given per step by [`ImplicitSystem::prescribed_motion`].
//! The solver removes their rows and columns from the Newton system and reports the residual
//! left at those rows as the reaction: the generalised force the constraint applies *to* the
//! system (`R = M a + g` at the prescribed DOFs). The system's force on whatever drives it is `-R`.
//!
//! To couple several systems (net + rigid bodies + contact), write one `ImplicitSystem` that
//! owns them, concatenates their DOFs, offsets their pattern entries and adds the coupling
//! blocks; the net's [`crate::ancf::net::NetSystem`] takes extra
//! [`crate::ancf::net::ForceContributor`]s for forces that only act on the net.

use super::assembly::{MatrixValues, PatternBuilder, SparsePattern};
use super::error::AncfError;

/// Coefficients of the iteration matrix `S = mass M + damping C + stiffness K`, where
/// `C = ∂g/∂v` and `K = ∂g/∂q` (w.r.t. the displacement `d`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IterationCoefficients {
    /// Coefficient of `M` (1/s^2 in dynamics: `(1 - alpha_m) / (beta h^2 (1 - alpha_f))`).
    pub mass: f64,
    /// Coefficient of `∂g/∂v` (1/s in dynamics: `gamma / (beta h)`).
    pub damping: f64,
    /// Coefficient of `∂g/∂q` (1).
    pub stiffness: f64,
}

/// The prescribed motion of one DOF over the step: displacement from the step-start
/// configuration, velocity and acceleration at the end of the step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PrescribedMotion {
    /// Displacement `d` from the configuration at the start of the step (the DOF's unit).
    pub displacement: f64,
    /// Velocity at the end of the step (unit/s).
    pub velocity: f64,
    /// Acceleration at the end of the step (unit/s^2).
    pub acceleration: f64,
}

/// One evaluation request from the solver.
#[derive(Debug)]
pub struct Evaluation<'a> {
    /// Time at which to evaluate (s).
    pub time: f64,
    /// Scale of the external loads (1 in dynamics; the load step in statics).
    pub load_factor: f64,
    /// Velocities `v` (velocity space).
    pub velocity: &'a [f64],
    /// Accelerations `a` (velocity space).
    pub acceleration: &'a [f64],
    /// Output: the residual `M a + g`, zeroed by the solver before the call.
    pub residual: &'a mut [f64],
    /// Output: the iteration matrix, zeroed by the solver, if requested.
    pub matrix: Option<(MatrixValues<'a>, IterationCoefficients)>,
}

/// A mechanical system that an implicit integrator can step. See the module docs for the
/// conventions.
pub trait ImplicitSystem {
    /// Number of velocity-space DOFs `n`.
    fn dof_count(&self) -> usize;

    /// Declares every matrix entry that may ever be non-zero (mass, damping, stiffness, coupling).
    /// Called once when a solver is built.
    fn add_pattern(&self, pattern: &mut PatternBuilder) -> Result<(), AncfError>;

    /// Receives the frozen pattern (to precompute slot indices). Called once after `add_pattern`.
    fn bind_pattern(&mut self, pattern: &SparsePattern) -> Result<(), AncfError>;

    /// Whether the iteration matrix is symmetric (then it is factorised by Cholesky, falling back
    /// to LU when not positive definite; otherwise LU).
    fn is_symmetric(&self) -> bool {
        true
    }

    /// Makes the current configuration the base `q_n` of the next step's displacements.
    fn begin_step(&mut self);

    /// Sets the configuration to `q_n ⊕ d` (`d` of length `n`); `d = 0` restores `q_n`.
    fn set_displacement(&mut self, d: &[f64]);

    /// The prescribed DOFs, sorted ascending, without duplicates. Queried once per solver build.
    fn prescribed_dofs(&self) -> Vec<usize>;

    /// The motion of each prescribed DOF (same order as `prescribed_dofs`) over the step that
    /// ends at `time`, relative to the step-start configuration.
    fn prescribed_motion(
        &mut self,
        time: f64,
        out: &mut [PrescribedMotion],
    ) -> Result<(), AncfError>;

    /// Evaluates the residual (and the matrix if requested) at the current configuration.
    fn evaluate(&mut self, evaluation: &mut Evaluation<'_>) -> Result<(), AncfError>;

    /// The velocities the system starts with (length `n`), which [`crate::ancf::dynamics::DynamicSolver::new`]
    /// starts from: a system that carries velocities of its own (a rigid body's) writes them
    /// here, so that they are not lost. Default: at rest.
    fn initial_velocity(&self) -> Vec<f64> {
        vec![0.0; self.dof_count()]
    }

    /// Called after each converged step or static solve with the reactions at the prescribed DOFs
    /// (same order as `prescribed_dofs`), so a system can keep them. Default: ignore.
    fn store_reactions(&mut self, _reactions: &[f64]) {}
}
