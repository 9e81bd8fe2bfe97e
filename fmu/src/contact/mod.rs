//! Contact between the net and a rigid target (`docs/design/net-physics.md` §5).
//!
//! One concept per module:
//! - [`law`]: the normal force `F_n = K_c δ^1.5 + C_c δ̇` with selectable hysteretic damping
//!   (Hunt-Crossley, Lankarani-Nikravesh, Flores) and the Hertz stiffness helper;
//! - [`friction`]: regularised Coulomb friction (`μ`, slip threshold `v_s`);
//! - [`shape`]: target shapes (analytic sphere; box, cylinder, convex mesh through parry3d-f64);
//! - [`broad_phase`]: element bounding spheres against the target's bounding sphere;
//! - [`points`]: contact points at fixed `(ξ, η)` on every element;
//! - [`coupling`]: forces `Sᵀ F` and their exact Jacobians in the Newton system of the net and a
//!   rigid target, the reaction on the target, the per-step [`coupling::ContactReport`].
//!
//! Failures are values: [`ContactError`] names the variable and the reason.

pub mod broad_phase;
pub mod coupling;
pub mod friction;
pub mod law;
pub mod points;
pub mod shape;

use crate::ancf::error::AncfError;
use std::fmt;

/// Why a contact computation refused to go on.
#[derive(Clone, Debug, PartialEq)]
pub enum ContactError {
    /// A parameter is out of its domain.
    InvalidParameter {
        /// The parameter's name, as the FMU exposes it.
        name: &'static str,
        /// What is wrong with its value.
        reason: String,
    },
    /// A net point went deeper into the target than the stated limit: the step was too long
    /// for the approach speed (the point tunnelled), or the contact is far too soft.
    Tunnelling {
        /// Element index.
        element: usize,
        /// Sample point index within the element.
        point: usize,
        /// Penetration reached (m).
        penetration: f64,
        /// The limit (m).
        limit: f64,
    },
    /// Newton's method on the coupled system did not converge (or met a non-finite value or a
    /// singular matrix on the way).
    NewtonDivergence {
        /// Iterations done (0 when the failure came before the first one).
        iterations: usize,
        /// Residual infinity norm at the last iteration (N); NaN when no residual was formed.
        residual: f64,
        /// What went wrong (non-finite residual, no convergence, ...).
        reason: String,
    },
}

impl ContactError {
    pub(crate) fn invalid(name: &'static str, reason: String) -> Self {
        Self::InvalidParameter { name, reason }
    }
}

impl fmt::Display for ContactError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidParameter { name, reason } => write!(f, "{name}: {reason}"),
            Self::Tunnelling { element, point, penetration, limit } => write!(
                f,
                "contact.max_penetration: point {point} of element {element} is {penetration:.4e} m \
                 inside the target, beyond the limit {limit:.4e} m (tunnelling: shorten the step \
                 or stiffen the contact)"
            ),
            Self::NewtonDivergence { iterations, residual, reason } => write!(
                f,
                "newton: no convergence after {iterations} iterations (residual {residual:.3e}): {reason}"
            ),
        }
    }
}

impl std::error::Error for ContactError {}

/// The solver's failures seen from the contact API: a Newton failure, a non-finite value or a
/// failed factorisation is [`ContactError::NewtonDivergence`] with the solver's reason; an
/// invalid parameter stays one, under the same name.
impl From<AncfError> for ContactError {
    fn from(e: AncfError) -> Self {
        match e {
            AncfError::InvalidParameter { name, reason } => Self::InvalidParameter { name, reason },
            AncfError::NewtonFailed {
                iterations,
                residual,
                increment,
                reason,
            } => Self::NewtonDivergence {
                iterations,
                residual,
                reason: format!("{reason} (last increment {increment:e})"),
            },
            AncfError::NonFinite { what } => Self::NewtonDivergence {
                iterations: 0,
                residual: f64::NAN,
                reason: format!("non-finite value in {what}"),
            },
            AncfError::Factorization { reason } => Self::NewtonDivergence {
                iterations: 0,
                residual: f64::NAN,
                reason: format!("sparse factorisation failed: {reason}"),
            },
        }
    }
}
