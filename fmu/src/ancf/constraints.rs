//! Fixed and prescribed nodal coordinates of the net.
//!
//! A constrained DOF follows a prescribed value `q(t)` with velocity and acceleration. Values are
//! held in an updatable table ([`Constraints::values_mut`]) or computed per step by a closure
//! ([`Constraints::set_motion`]); the plant drives rod and root nodes this way (position and the
//! slope along the rod follow, the slope around the ring stays free).

use super::error::AncfError;
use super::mesh::NODE_DOFS;

/// Which nodal vectors of a node to constrain.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NodeCoordinates {
    /// The position `r` (3 DOFs).
    Position,
    /// The slope `r_x` (3 DOFs).
    SlopeX,
    /// The slope `r_y` (3 DOFs).
    SlopeY,
    /// Position and slope `r_x`.
    PositionAndSlopeX,
    /// Position and slope `r_y`.
    PositionAndSlopeY,
    /// All 9 DOFs.
    All,
}

impl NodeCoordinates {
    /// Offsets (0..9) of the DOFs within a node.
    pub fn offsets(self) -> Vec<usize> {
        let v: &[usize] = match self {
            Self::Position => &[0],
            Self::SlopeX => &[1],
            Self::SlopeY => &[2],
            Self::PositionAndSlopeX => &[0, 1],
            Self::PositionAndSlopeY => &[0, 2],
            Self::All => &[0, 1, 2],
        };
        v.iter()
            .flat_map(|&j| (0..3).map(move |c| 3 * j + c))
            .collect()
    }
}

/// A prescribed value of one DOF at a time: value, velocity, acceleration.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PrescribedValue {
    /// Value (m for positions, - for slopes).
    pub value: f64,
    /// Rate (per s).
    pub velocity: f64,
    /// Second rate (per s^2).
    pub acceleration: f64,
}

/// A closure computing the prescribed values at time `t` (s) for the DOFs `dofs`.
pub type MotionFn = Box<dyn FnMut(f64, &[usize], &mut [PrescribedValue]) + Send>;

/// The constrained DOFs of the net, their prescribed values and their reactions.
#[derive(Default)]
pub struct Constraints {
    dofs: Vec<usize>,
    values: Vec<PrescribedValue>,
    reactions: Vec<f64>,
    motion: Option<MotionFn>,
}

impl std::fmt::Debug for Constraints {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Constraints")
            .field("dofs", &self.dofs.len())
            .field("has_motion", &self.motion.is_some())
            .finish()
    }
}

impl Constraints {
    /// Constrains `dof` at the value `current` (at rest), keeping the list sorted; a DOF already
    /// constrained keeps its value.
    pub fn add(&mut self, dof: usize, current: f64) {
        if let Err(pos) = self.dofs.binary_search(&dof) {
            self.dofs.insert(pos, dof);
            self.values.insert(
                pos,
                PrescribedValue {
                    value: current,
                    velocity: 0.0,
                    acceleration: 0.0,
                },
            );
            self.reactions.insert(pos, 0.0);
        }
    }

    /// Constrains the `which` coordinates of `node` at their values in `q`.
    pub fn add_node(
        &mut self,
        q: &[f64],
        node: usize,
        which: NodeCoordinates,
    ) -> Result<(), AncfError> {
        if NODE_DOFS * node + NODE_DOFS > q.len() {
            return Err(AncfError::invalid(
                "node",
                format!("node {node} out of range"),
            ));
        }
        for off in which.offsets() {
            let d = NODE_DOFS * node + off;
            self.add(d, q[d]);
        }
        Ok(())
    }

    /// The constrained DOFs, sorted.
    pub fn dofs(&self) -> &[usize] {
        &self.dofs
    }

    /// Index of `dof` in [`Constraints::dofs`].
    pub fn index_of(&self, dof: usize) -> Option<usize> {
        self.dofs.binary_search(&dof).ok()
    }

    /// The prescribed values table (same order as `dofs`), for updates per step.
    pub fn values_mut(&mut self) -> &mut [PrescribedValue] {
        &mut self.values
    }

    /// The prescribed values table.
    pub fn values(&self) -> &[PrescribedValue] {
        &self.values
    }

    /// Sets a closure that fills the table at each step's end time.
    pub fn set_motion(&mut self, motion: MotionFn) {
        self.motion = Some(motion);
    }

    /// Updates the table for time `t` from the closure (if any) and checks it is finite.
    pub fn update(&mut self, t: f64) -> Result<(), AncfError> {
        if let Some(m) = self.motion.as_mut() {
            m(t, &self.dofs, &mut self.values);
        }
        if self
            .values
            .iter()
            .any(|v| !(v.value.is_finite() && v.velocity.is_finite() && v.acceleration.is_finite()))
        {
            return Err(AncfError::invalid(
                "prescribed values",
                format!("non-finite prescribed value at t = {t}"),
            ));
        }
        Ok(())
    }

    /// Reaction generalised forces at the constrained DOFs (same order as `dofs`): the force the
    /// constraint applies to the net (N for positions, N m for slopes), from the last solve.
    pub fn reactions(&self) -> &[f64] {
        &self.reactions
    }

    pub(crate) fn store_reactions(&mut self, r: &[f64]) {
        self.reactions.copy_from_slice(r);
    }
}
