//! How the net hangs on the spacecraft: the net DOFs on the root ring and on the rods are slave
//! DOFs, functions of the spacecraft pose and of the rod angle (docs/design/net-physics.md §3),
//! not unknowns of their own.
//!
//! Per node the net has three 3-vector slots: `r`, `r_x`, `r_y` (crate::ancf::mesh). In the
//! spacecraft body frame B a slave slot follows a prescribed body vector `p_B(t)`:
//! - root-ring nodes: `r` and `r_x` (along the ring) fixed at their reference values;
//! - rod nodes at arc length `s` from the hinge: `r = h_i + s d_i(theta(t))`, `r_y = d_i(theta(t))`
//!   (capture::rods); a rod's root node is both.
//!
//! In the inertial frame a position slot is `r_sc + R p_B`, a direction slot `R p_B`; their
//! velocities `v_sc + R (w x p_B + dp_B/dt)` and `R (w x p_B + dp_B/dt)` (w: body rates). The
//! remaining slots are free unknowns.

use std::sync::Arc;

use nalgebra::Vector3;

use crate::ancf::mesh::Mesh;
use crate::capture::rods::RodGeometry;

/// Whether a slave slot translates with the spacecraft (a point) or only turns with it (a slope).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SlotKind {
    /// A position r: follows the spacecraft's translation and rotation.
    Position,
    /// A slope r_x or r_y: follows the rotation only.
    Direction,
}

/// What drives a slave slot, in the body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Drive {
    /// A body-fixed vector (m for positions, - for slopes).
    Fixed(Vector3<f64>),
    /// The point at arc length `s` (m) on rod `rod`.
    RodPoint {
        /// Rod index 0..8.
        rod: usize,
        /// Arc length from the hinge (m).
        s: f64,
    },
    /// The direction of rod `rod`.
    RodSlope {
        /// Rod index 0..8.
        rod: usize,
    },
}

/// One slave slot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlaveSlot {
    /// Net node.
    pub node: usize,
    /// Slot within the node: 0 r, 1 r_x, 2 r_y.
    pub slot: usize,
    /// Point or direction.
    pub kind: SlotKind,
    /// Its body-frame motion.
    pub drive: Drive,
}

/// The role of each net slot (`3 node + slot`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SlotRole {
    /// Free unknown number `k` (its velocity is unknowns `3k..3k+3`).
    Free(usize),
    /// Slave number `k` in [`Attachment::slaves`].
    Slave(usize),
}

/// The attachment of a pocket mesh to the spacecraft and its rods.
#[derive(Debug, Clone, PartialEq)]
pub struct Attachment {
    /// The slave slots.
    pub slaves: Vec<SlaveSlot>,
    /// Role of every net slot.
    pub roles: Vec<SlotRole>,
    /// Number of free slots.
    pub n_free: usize,
}

impl Attachment {
    /// The attachment of `mesh` (a `Mesh::pocket` with node sets `root_ring`, `rod_0..rod_7`) to
    /// rods of geometry `rods`. Errors name the missing node set or the mismatch.
    pub fn new(mesh: &Mesh, rods: &RodGeometry) -> Result<Self, String> {
        let n_slots = 3 * mesh.node_count();
        let mut drive: Vec<Option<(SlotKind, Drive)>> = vec![None; n_slots];
        let reference = |n: usize, slot: usize| {
            let r = &mesh.reference[n];
            Vector3::new(r[3 * slot], r[3 * slot + 1], r[3 * slot + 2])
        };
        let root = mesh.node_set("root_ring").map_err(|e| e.to_string())?;
        for &n in root {
            drive[3 * n] = Some((SlotKind::Position, Drive::Fixed(reference(n, 0))));
            drive[3 * n + 1] = Some((SlotKind::Direction, Drive::Fixed(reference(n, 1))));
        }
        for k in 0..rods.n_rods {
            let set = mesh
                .node_set(&format!("rod_{k}"))
                .map_err(|e| e.to_string())?;
            let hinge = rods.hinge_point(k);
            if (reference(set[0], 0) - hinge).norm() > 1e-6 {
                return Err(format!(
                    "rod {k}: the mesh's rod root {:?} is not at the hinge {:?} (ring.side, ring.y_root disagree with the mesh)",
                    reference(set[0], 0),
                    hinge
                ));
            }
            for &n in set {
                let s = (reference(n, 0) - hinge).norm();
                drive[3 * n] = Some((SlotKind::Position, Drive::RodPoint { rod: k, s }));
                drive[3 * n + 2] = Some((SlotKind::Direction, Drive::RodSlope { rod: k }));
            }
        }
        let mut slaves = Vec::new();
        let mut roles = Vec::with_capacity(n_slots);
        let mut n_free = 0;
        for (i, d) in drive.into_iter().enumerate() {
            match d {
                Some((kind, drive)) => {
                    roles.push(SlotRole::Slave(slaves.len()));
                    slaves.push(SlaveSlot {
                        node: i / 3,
                        slot: i % 3,
                        kind,
                        drive,
                    });
                }
                None => {
                    roles.push(SlotRole::Free(n_free));
                    n_free += 1;
                }
            }
        }
        Ok(Self {
            slaves,
            roles,
            n_free,
        })
    }

    /// Body-frame value `p_B` and rate `dp_B/dt` of slave `k` at time `t` (s).
    pub fn body_motion(
        &self,
        k: usize,
        rods: &RodGeometry,
        t: f64,
    ) -> (Vector3<f64>, Vector3<f64>) {
        match self.slaves[k].drive {
            Drive::Fixed(p) => (p, Vector3::zeros()),
            Drive::RodPoint { rod, s } => {
                let m = rods.rod_point(rod, s, t);
                (m.position, m.velocity)
            }
            Drive::RodSlope { rod } => {
                let m = rods.rod_point(rod, 0.0, t);
                (m.slope, m.slope_rate)
            }
        }
    }
}

/// The slaves' body-frame values and rates ([`Attachment::body_motion`]) at the last time and
/// rod geometry asked for: every Newton iterate of a step needs them at the step's end, where
/// the rods' closing profile (trigonometry per rod point) is the same for all of them. The
/// geometry is part of the key because `Plant::params` is public. Interior mutability, as the
/// step is `&self`; cloning gives an empty memo.
#[derive(Default)]
pub struct SlaveMotions(std::sync::Mutex<Option<Memo>>);

/// What [`SlaveMotions`] keeps: the time's bits, the geometry and the motions.
type Memo = (u64, RodGeometry, Arc<Motions>);

/// Per slave: body-frame value and rate (m and m/s for positions, - and 1/s for slopes).
pub type Motions = Vec<(Vector3<f64>, Vector3<f64>)>;

impl SlaveMotions {
    /// `body_motion(k, rods, t)` for every slave `k` of `attach`, computed once per `t` (s).
    pub fn at(&self, attach: &Attachment, rods: &RodGeometry, t: f64) -> Arc<Motions> {
        let mut memo = self.0.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((bits, geometry, motions)) = memo.as_ref() {
            if *bits == t.to_bits() && geometry == rods {
                return motions.clone();
            }
        }
        let motions = Arc::new(
            (0..attach.slaves.len())
                .map(|k| attach.body_motion(k, rods, t))
                .collect::<Vec<_>>(),
        );
        *memo = Some((t.to_bits(), rods.clone(), motions.clone()));
        motions
    }
}

impl Clone for SlaveMotions {
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl std::fmt::Debug for SlaveMotions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "SlaveMotions")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ancf::mesh::PocketGeometry;

    #[test]
    fn the_memo_follows_the_time_and_the_rod_geometry() {
        let mesh = Mesh::pocket(&PocketGeometry::with_element_size(2.0)).unwrap();
        let mut rods = RodGeometry::default();
        let a = Attachment::new(&mesh, &rods).unwrap();
        let memo = SlaveMotions::default();
        let direct = |rods: &RodGeometry, t: f64| -> Motions {
            (0..a.slaves.len())
                .map(|k| a.body_motion(k, rods, t))
                .collect()
        };
        for t in [0.0, 8.0, 8.0, 9.5] {
            assert_eq!(*memo.at(&a, &rods, t), direct(&rods, t), "t = {t}");
        }
        // Another closing schedule at the same time is recomputed, not served from the memo.
        rods.t_close *= 2.0;
        assert_ne!(
            direct(&rods, 9.5),
            *memo.at(&a, &RodGeometry::default(), 9.5)
        );
        assert_eq!(*memo.at(&a, &rods, 9.5), direct(&rods, 9.5));
    }

    #[test]
    fn slaves_match_the_mesh_reference_at_rest() {
        let mesh = Mesh::pocket(&PocketGeometry::with_element_size(2.0)).unwrap();
        let rods = RodGeometry::default();
        let a = Attachment::new(&mesh, &rods).unwrap();
        // 24 root nodes x 2 slots + 8 rods x 7 nodes x 2 slots - 8 shared root positions.
        assert_eq!(a.slaves.len(), 24 * 2 + 8 * 7 * 2 - 8);
        assert_eq!(a.n_free + a.slaves.len(), 3 * mesh.node_count());
        for (k, s) in a.slaves.iter().enumerate() {
            let (p, pd) = a.body_motion(k, &rods, 0.0);
            let r = &mesh.reference[s.node];
            let refv = Vector3::new(r[3 * s.slot], r[3 * s.slot + 1], r[3 * s.slot + 2]);
            assert!((p - refv).norm() < 1e-9, "slave {k}: {p} vs {refv}");
            assert_eq!(pd, Vector3::zeros());
        }
        // At closure the rod tips (mouth nodes on rods) sit at 0.6 m radius.
        let mouth = mesh.node_set("mouth").unwrap();
        for (k, s) in a.slaves.iter().enumerate() {
            if s.slot == 0 && mouth.contains(&s.node) {
                let (p, _) = a.body_motion(k, &rods, 10.0);
                assert!(((p.x * p.x + p.z * p.z).sqrt() - 0.6).abs() < 1e-9);
            }
        }
    }
}
