//! The plant parameters, with units, defaults (docs/design/system.md, net-physics.md) and validation: every
//! refusal is a [`ParamError`] naming the variable (as the FMU names it) and the reason.

use std::fmt;

use super::rods::RodGeometry;
use super::sequence::SequenceParams;
use super::torque_estimate::TorqueEstimateParams;
use super::winch::WinchParams;

/// A refused parameter: which variable and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParamError {
    /// The variable's name, as the FMU declares it (e.g. `target.mass`).
    pub variable: String,
    /// Why it was refused.
    pub reason: String,
}

impl ParamError {
    /// An error for `variable` with `reason`.
    pub fn new(variable: impl Into<String>, reason: impl Into<String>) -> Self {
        Self {
            variable: variable.into(),
            reason: reason.into(),
        }
    }
    /// Refuses NaN and infinities.
    pub fn finite(variable: &str, x: f64) -> Result<(), ParamError> {
        if x.is_finite() {
            Ok(())
        } else {
            Err(Self::new(
                variable,
                format!("must be a finite number, got {x}"),
            ))
        }
    }
    /// Refuses anything not finite and > 0.
    pub fn positive(variable: &str, x: f64) -> Result<(), ParamError> {
        if x.is_finite() && x > 0.0 {
            Ok(())
        } else {
            Err(Self::new(
                variable,
                format!("must be finite and > 0, got {x}"),
            ))
        }
    }
    /// Refuses anything not finite and >= 0.
    pub fn non_negative(variable: &str, x: f64) -> Result<(), ParamError> {
        if x.is_finite() && x >= 0.0 {
            Ok(())
        } else {
            Err(Self::new(
                variable,
                format!("must be finite and >= 0, got {x}"),
            ))
        }
    }
    /// Refuses anything outside `[lo, hi]` (or NaN).
    pub fn in_range(variable: &str, x: f64, lo: f64, hi: f64) -> Result<(), ParamError> {
        if x >= lo && x <= hi {
            Ok(())
        } else {
            Err(Self::new(
                variable,
                format!("must lie in [{lo}, {hi}], got {x}"),
            ))
        }
    }
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "parameter {}: {}", self.variable, self.reason)
    }
}

impl std::error::Error for ParamError {}

/// The spacecraft rigid body (paper, section 4).
#[derive(Debug, Clone, PartialEq)]
pub struct SpacecraftParams {
    /// Mass (kg), 1210.
    pub mass: f64,
    /// Principal inertia about the body axes (kg m^2), [4282, 12736, 14498].
    pub inertia: [f64; 3],
    /// Half-extents of the box drawn for it in the VTK output (m); visual only.
    pub half_extents: [f64; 3],
}

impl Default for SpacecraftParams {
    fn default() -> Self {
        Self {
            mass: 1210.0,
            inertia: [4282.0, 12736.0, 14498.0],
            half_extents: [1.5, 1.0, 1.5],
        }
    }
}

/// The net as an equivalent plate (docs/design/net-physics.md §2) and its mesh (§3).
#[derive(Debug, Clone, PartialEq)]
pub struct NetParams {
    /// Elements around each module (between two rods), >= 1: 6 (1 m elements, the default: the
    /// coarsest mesh that captures, docs/convergence_escape.md), 3 for 2 m.
    pub n_around: usize,
    /// Elements along each module (hinge to mouth), >= 1: 12 (1 m elements, the default), 6 for 2 m.
    pub n_along: usize,
    /// Thread diameter d (m), 1e-3.
    pub thread_diameter: f64,
    /// Mesh spacing s between threads (m), 0.05.
    pub mesh_spacing: f64,
    /// Young's modulus of the thread E (Pa), Kevlar 49: 124e9.
    pub youngs_modulus: f64,
    /// Density of the thread rho (kg/m^3), Kevlar 49: 1440.
    pub density: f64,
    /// In-plane shear stiffness as a fraction of A11 (-): a square net trellises, 1e-3 (the
    /// docs/design/net-physics.md §2: 1e-2 stored most of the folded pocket's strain energy, 400 J at 5.5 s of
    /// the escape scenario, and fed a twisting of the pocket that grew 18,000x over 5-5.75 s).
    pub shear_fraction: f64,
    /// Compressive stiffness as a fraction of the tensile one (-): threads buckle, 1e-2 (at 1e-3
    /// the slack, wrinkling net stalls Newton and triples the run time of the escape scenario).
    pub compression_fraction: f64,
    /// Buckling load of the threads per unit width N_b (N/m): the compressive resultant
    /// saturates at -N_b (`N = -N_b tanh(c A11 |eps| / N_b)`, ancf/material.rs), since a real
    /// net cannot push. Default 5 N/m (assumption): about 1 % of the 480 N/m Euler load of a
    /// solid 1 mm Kevlar rod over one 50 mm mesh, which bounds a twisted yarn's from above; the
    /// linear law (1e30) let the closing rods squeeze ~10 kJ into the folded pocket, which threw
    /// the target out at 3 m/s at first contact.
    pub buckling_load: f64,
    /// Strain band over which the tension-only law switches smoothly (-), 1e-3 (same reason).
    pub slack_band: f64,
    /// Stiffness-proportional (Rayleigh beta) damping of the net (s), 1e-3.
    pub rayleigh_beta: f64,
}

impl Default for NetParams {
    fn default() -> Self {
        Self {
            n_around: 6,
            n_along: 12,
            thread_diameter: 1e-3,
            mesh_spacing: 0.05,
            youngs_modulus: 124e9,
            density: 1440.0,
            shear_fraction: 1e-3,
            compression_fraction: 1e-2,
            buckling_load: 5.0,
            slack_band: 1e-3,
            rayleigh_beta: 1e-3,
        }
    }
}

impl NetParams {
    /// Mesh counts for square-ish elements of about `size` m on the default 5.78 m x 12 m module:
    /// 2 m -> 3 x 6, 1 m -> 6 x 12, 0.5 m -> 12 x 24.
    pub fn with_element_size(size: f64) -> Self {
        let n = |len: f64| ((len / size) - 1e-9).ceil().max(1.0) as usize;
        Self {
            n_around: n(5.78),
            n_along: n(12.0),
            ..Self::default()
        }
    }
    /// Thread cross-section pi d^2 / 4 (m^2).
    pub fn thread_area(&self) -> f64 {
        std::f64::consts::PI * self.thread_diameter * self.thread_diameter / 4.0
    }
    /// Areal density rho_A = 2 rho (pi d^2/4) / s (kg/m^2); 0.045 by default.
    pub fn areal_density(&self) -> f64 {
        2.0 * self.density * self.thread_area() / self.mesh_spacing
    }
    /// Membrane stiffness per thread direction A11 = A22 = E (pi d^2/4) / s (N/m); 1.95e6 by default.
    pub fn membrane_stiffness(&self) -> f64 {
        self.youngs_modulus * self.thread_area() / self.mesh_spacing
    }
    /// Bending stiffness per direction D = E (pi d^4/64) / s (N m); 0.12 by default.
    pub fn bending_stiffness(&self) -> f64 {
        self.youngs_modulus * std::f64::consts::PI * self.thread_diameter.powi(4)
            / 64.0
            / self.mesh_spacing
    }
}

/// How the contact damping coefficient is formed (docs/design/net-physics.md §5).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactDampingModel {
    /// 0: Lankarani-Nikravesh, C = 3 K (1 - e^2) delta^n / (4 v0).
    LankaraniNikravesh = 0,
    /// 1: Flores, C = 8 K (1 - e) delta^n / (5 e v0).
    Flores = 1,
    /// 2: Hunt-Crossley, C = 3 K (1 - e) delta^n / (2 v0).
    HuntCrossley = 2,
}

impl ContactDampingModel {
    /// The model for an FMU Integer, or an error naming `contact.damping_model`.
    pub fn from_integer(i: i32) -> Result<Self, ParamError> {
        match i {
            0 => Ok(Self::LankaraniNikravesh),
            1 => Ok(Self::Flores),
            2 => Ok(Self::HuntCrossley),
            _ => Err(ParamError::new(
                "contact.damping_model",
                format!("must be 0, 1 or 2, got {i}"),
            )),
        }
    }
}

/// Net-target contact (docs/design/net-physics.md §5).
#[derive(Debug, Clone, PartialEq)]
pub struct ContactParams {
    /// Contact stiffness K_c (N/m^n), per contact point: 6e6 gives 1 kN at 3 mm.
    pub stiffness: f64,
    /// Force exponent n (-), 1.5 (Hertz).
    pub exponent: f64,
    /// Coefficient of restitution e (-), in (0, 1].
    pub restitution: f64,
    /// Damping law.
    pub damping_model: ContactDampingModel,
    /// Coulomb friction coefficient mu (-), 0.25.
    pub friction: f64,
    /// Friction regularisation speed v_s (m/s), 1e-3.
    pub stick_speed: f64,
    /// Contact sample points per element edge (m x m per element), 4.
    pub samples_per_edge: usize,
}

impl Default for ContactParams {
    fn default() -> Self {
        Self {
            stiffness: 6.0e6,
            exponent: 1.5,
            restitution: 0.5,
            damping_model: ContactDampingModel::Flores,
            friction: 0.25,
            stick_speed: 1e-3,
            samples_per_edge: 4,
        }
    }
}

/// Shape of the target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TargetShape {
    /// A sphere of `radius` (m).
    Sphere {
        /// Radius (m).
        radius: f64,
    },
    /// A box of `half_extents` (m) along its body axes.
    Box {
        /// Half-extents (m).
        half_extents: [f64; 3],
    },
    /// A cylinder of `radius` (m) and `half_height` (m) along its body y axis.
    Cylinder {
        /// Radius (m).
        radius: f64,
        /// Half-height (m).
        half_height: f64,
    },
}

impl TargetShape {
    /// Radius of the smallest sphere about the target centre holding the whole shape (m).
    pub fn bounding_radius(&self) -> f64 {
        match *self {
            Self::Sphere { radius } => radius,
            Self::Box { half_extents: h } => (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt(),
            Self::Cylinder {
                radius,
                half_height,
            } => (radius * radius + half_height * half_height).sqrt(),
        }
    }
}

/// The target rigid body and its initial motion (the scenario).
#[derive(Debug, Clone, PartialEq)]
pub struct TargetParams {
    /// Shape; default the 2.13 m sphere (hollow shell of the paper's mass and inertia).
    pub shape: TargetShape,
    /// Mass (kg), 400.
    pub mass: f64,
    /// Principal inertia (kg m^2), 1210 about each axis.
    pub inertia: [f64; 3],
    /// Initial position of the centre (m, inertial), (0, -7.8, 0).
    pub r0: [f64; 3],
    /// Initial velocity (m/s, inertial): escape (0, -0.005, 0).
    pub v0: [f64; 3],
    /// Initial body rate (rad/s): spin (0, 2 deg/s, 0).
    pub w0: [f64; 3],
}

impl Default for TargetParams {
    fn default() -> Self {
        let radius = (3.0f64 * 1210.0 / (2.0 * 400.0)).sqrt();
        Self {
            shape: TargetShape::Sphere { radius },
            mass: 400.0,
            inertia: [1210.0; 3],
            r0: [0.0, -7.8, 0.0],
            v0: [0.0, -0.005, 0.0],
            w0: [0.0; 3],
        }
    }
}

/// Smallest `solver.step` (s): 1 us, a thousandth of the net's fastest membrane time scale
/// (a 6.6 km/s wave crosses a 0.25 m element in 38 us). Smaller steps only cost work; a step
/// near the f64 resolution of the time (5e-324 s) makes no progress.
pub const MIN_SOLVER_STEP: f64 = 1e-6;
/// Largest `solver.step` (s): longer steps are too coarse for the net dynamics.
pub const MAX_SOLVER_STEP: f64 = 0.1;
/// Largest `net.n_around`: 0.24 m elements across the 5.78 m module, finer than the finest
/// mesh studied (0.5 m, docs/convergence_escape.md).
pub const MAX_N_AROUND: usize = 24;
/// Largest `net.n_along`: 0.25 m elements along the 12 m module.
pub const MAX_N_ALONG: usize = 48;
/// Largest `solver.max_newton_iter`: bounds the residual evaluations of one step attempt.
pub const MAX_NEWTON_ITER: usize = 1000;

/// Largest `solver.anderson_depth`: deeper histories only cost least-squares work (each
/// difference is a column of an `n x depth` QR factorisation per iteration).
pub const MAX_ANDERSON_DEPTH: usize = 50;

/// Time integration and Newton settings (docs/design/net-physics.md §4).
#[derive(Debug, Clone, PartialEq)]
pub struct SolverParams {
    /// Internal step h (s), 5e-3.
    pub step: f64,
    /// Generalized-alpha spectral radius at infinite frequency rho_inf (-), in [0, 1], 0.7.
    pub rho_inf: f64,
    /// Newton tolerance on the scaled residual (-), 1e-8: the largest residual entry and the
    /// step's linear-momentum defect must be at most this times the impulse scale (the largest
    /// single term of any row, N s).
    pub newton_tol: f64,
    /// Newton increment tolerance (m; rad for rotations), 1e-10: the last Newton correction may
    /// move no point of the net by more than this (`h |Δu|`, a slope correction weighted by the
    /// largest displacement it causes in its elements, `4 a / 27` for a side `a`).
    pub newton_dx_tol: f64,
    /// Newton iterations (residual evaluations) before a step counts as failed, 100 (modified
    /// Newton: cheap iterations).
    pub max_newton_iter: usize,
    /// Step halvings tried before a communication step is discarded, 6.
    pub max_step_halvings: usize,
    /// Depth of the Anderson mixing of modified-Newton iterates (differences kept), 6; 0 is
    /// plain modified Newton (see [`crate::plant::anderson`]).
    pub anderson_depth: usize,
    /// Threads for the net's element loop, 2 (at most [`crate::plant::ELEMENT_RUNS`] are
    /// used; results do not depend on it). 1 for sweeps that already run one FMU per core.
    pub threads: usize,
}

impl Default for SolverParams {
    fn default() -> Self {
        Self {
            step: 5e-3,
            rho_inf: 0.7,
            newton_tol: 1e-8,
            newton_dx_tol: 1e-10,
            max_newton_iter: 100,
            max_step_halvings: 6,
            anderson_depth: 6,
            threads: 2,
        }
    }
}

/// Optional ParaView output.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VtkParams {
    /// Directory of the .pvd/.vtu files; empty: no output.
    pub dir: String,
    /// Interval between frames (s), > 0 when `dir` is set.
    pub interval: f64,
}

/// Everything the plant needs.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlantParams {
    /// The spacecraft.
    pub spacecraft: SpacecraftParams,
    /// Root ring and rods.
    pub rods: RodGeometry,
    /// Sequence timing and tow reference.
    pub sequence: SequenceParams,
    /// Net material and mesh.
    pub net: NetParams,
    /// Contact law.
    pub contact: ContactParams,
    /// Target.
    pub target: TargetParams,
    /// Winch closing line.
    pub winch: WinchParams,
    /// Torque-estimate error model.
    pub torque_estimate: TorqueEstimateParams,
    /// Integrator.
    pub solver: SolverParams,
    /// VTK output.
    pub vtk: VtkParams,
}

fn finite3(name: &str, v: &[f64; 3]) -> Result<(), ParamError> {
    for (i, x) in v.iter().enumerate() {
        ParamError::finite(&format!("{name}[{}]", i + 1), *x)?;
    }
    Ok(())
}

fn positive3(name: &str, v: &[f64; 3]) -> Result<(), ParamError> {
    for (i, x) in v.iter().enumerate() {
        ParamError::positive(&format!("{name}[{}]", i + 1), *x)?;
    }
    Ok(())
}

/// Principal moments must satisfy the triangle inequality of a real body.
fn triangle(name: &str, j: &[f64; 3]) -> Result<(), ParamError> {
    positive3(name, j)?;
    for i in 0..3 {
        let (a, b, c) = (j[i], j[(i + 1) % 3], j[(i + 2) % 3]);
        if a > (b + c) * (1.0 + 1e-12) {
            return Err(ParamError::new(
                format!("{name}[{}]", i + 1),
                format!("{a} kg m^2 exceeds the sum of the other two principal moments ({b} + {c}): no real body has it"),
            ));
        }
    }
    Ok(())
}

impl PlantParams {
    /// Validates every parameter; the first refusal is returned.
    pub fn validate(&self) -> Result<(), ParamError> {
        let sc = &self.spacecraft;
        ParamError::positive("sc.mass", sc.mass)?;
        triangle("sc.inertia", &sc.inertia)?;
        positive3("sc.half_extents", &sc.half_extents)?;
        self.rods.validate()?;
        if self.rods.n_rods != 8 {
            return Err(ParamError::new(
                "rods.n",
                "the NetPocket mesh has 8 modules: 8 rods",
            ));
        }
        self.sequence.validate()?;
        let n = &self.net;
        for (name, count, max, what) in [
            ("net.n_around", n.n_around, MAX_N_AROUND, "around"),
            ("net.n_along", n.n_along, MAX_N_ALONG, "along"),
        ] {
            if count == 0 {
                return Err(ParamError::new(
                    name,
                    format!("zero mesh cells {what} a module"),
                ));
            }
            if count > max {
                return Err(ParamError::new(
                    name,
                    format!(
                        "{count} cells {what} a module is beyond the {max} this plant is sized for"
                    ),
                ));
            }
        }
        ParamError::positive("net.thread_diameter", n.thread_diameter)?;
        ParamError::positive("net.mesh_spacing", n.mesh_spacing)?;
        if n.thread_diameter >= n.mesh_spacing {
            return Err(ParamError::new(
                "net.thread_diameter",
                format!(
                    "{} m threads do not fit a net.mesh_spacing of {} m",
                    n.thread_diameter, n.mesh_spacing
                ),
            ));
        }
        ParamError::positive("net.youngs_modulus", n.youngs_modulus)?;
        ParamError::positive("net.density", n.density)?;
        ParamError::in_range("net.shear_fraction", n.shear_fraction, 0.0, 1.0)?;
        ParamError::in_range("net.compression_fraction", n.compression_fraction, 0.0, 1.0)?;
        if n.buckling_load.is_nan() || n.buckling_load <= 0.0 {
            return Err(ParamError::new(
                "net.buckling_load",
                format!(
                    "must be > 0 N/m (+inf: no saturation), got {}",
                    n.buckling_load
                ),
            ));
        }
        ParamError::non_negative("net.slack_band", n.slack_band)?;
        ParamError::non_negative("net.rayleigh_beta", n.rayleigh_beta)?;
        let c = &self.contact;
        ParamError::non_negative("contact.stiffness", c.stiffness)?;
        ParamError::in_range("contact.exponent", c.exponent, 1.0, 3.0)?;
        if !(c.restitution > 0.0 && c.restitution <= 1.0) {
            return Err(ParamError::new(
                "contact.restitution",
                format!("must lie in (0, 1], got {}", c.restitution),
            ));
        }
        ParamError::non_negative("contact.friction", c.friction)?;
        ParamError::positive("contact.stick_speed", c.stick_speed)?;
        if c.samples_per_edge == 0 || c.samples_per_edge > 16 {
            return Err(ParamError::new(
                "contact.samples_per_edge",
                format!("must be 1..16, got {}", c.samples_per_edge),
            ));
        }
        let t = &self.target;
        match t.shape {
            TargetShape::Sphere { radius } => ParamError::positive("target.radius", radius)?,
            TargetShape::Box { half_extents } => positive3("target.half_extents", &half_extents)?,
            TargetShape::Cylinder {
                radius,
                half_height,
            } => {
                ParamError::positive("target.radius", radius)?;
                ParamError::positive("target.half_height", half_height)?;
            }
        }
        ParamError::positive("target.mass", t.mass)?;
        triangle("target.inertia", &t.inertia)?;
        finite3("target.r0", &t.r0)?;
        finite3("target.v0", &t.v0)?;
        finite3("target.w0", &t.w0)?;
        let rb = t.shape.bounding_radius();
        let inr = self.rods.inradius();
        if rb >= inr {
            return Err(ParamError::new(
                "target.radius",
                format!("the target (bounding radius {rb:.3} m) is larger than the pocket (root ring inradius {inr:.3} m, ring.side = {} m)", self.rods.ring_side),
            ));
        }
        let depth = self.rods.rod_length * self.rods.theta_close().cos();
        if 2.0 * rb >= depth {
            return Err(ParamError::new(
                "target.radius",
                format!("the target (bounding diameter {:.3} m) is larger than the closed pocket ({depth:.3} m deep, rod.length = {} m)", 2.0 * rb, self.rods.rod_length),
            ));
        }
        self.winch.validate()?;
        self.torque_estimate.validate()?;
        let s = &self.solver;
        if !(MIN_SOLVER_STEP..=MAX_SOLVER_STEP).contains(&s.step) {
            return Err(ParamError::new(
                "solver.step",
                format!(
                    "must lie in [{MIN_SOLVER_STEP}, {MAX_SOLVER_STEP}] s (shorter steps make no progress, longer ones are too coarse for the net dynamics), got {}",
                    s.step
                ),
            ));
        }
        ParamError::in_range("solver.rho_inf", s.rho_inf, 0.0, 1.0)?;
        ParamError::positive("solver.newton_tol", s.newton_tol)?;
        ParamError::positive("solver.newton_dx_tol", s.newton_dx_tol)?;
        if s.max_newton_iter == 0 || s.max_newton_iter > MAX_NEWTON_ITER {
            return Err(ParamError::new(
                "solver.max_newton_iter",
                format!("must be 1 to {MAX_NEWTON_ITER}, got {}", s.max_newton_iter),
            ));
        }
        if s.max_step_halvings > 30 {
            return Err(ParamError::new(
                "solver.max_step_halvings",
                "more than 30 halvings is below f64 time resolution",
            ));
        }
        if s.anderson_depth > MAX_ANDERSON_DEPTH {
            return Err(ParamError::new(
                "solver.anderson_depth",
                format!(
                    "must be 0 to {MAX_ANDERSON_DEPTH} (0: plain modified Newton), got {}",
                    s.anderson_depth
                ),
            ));
        }
        if s.threads == 0 || s.threads > 64 {
            return Err(ParamError::new(
                "solver.threads",
                format!("must be 1 to 64, got {}", s.threads),
            ));
        }
        if !self.vtk.dir.is_empty() {
            ParamError::positive("vtk_interval", self.vtk.interval)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_match_the_design_notes() {
        let p = PlantParams::default();
        p.validate().unwrap();
        // docs/design/net-physics.md §2: rho_A = 0.045 kg/m^2, A11 = 1.95e6 N/m, D = 0.12 N m.
        assert!((p.net.areal_density() - 0.04524).abs() < 1e-4);
        assert!((p.net.membrane_stiffness() - 1.948e6).abs() < 1e3);
        assert!((p.net.bending_stiffness() - 0.1217).abs() < 1e-3);
        // The 555 m^2 net weighs about 25 kg.
        let area = 8.0 * 5.78 * 12.0;
        assert!((area * p.net.areal_density() - 25.1).abs() < 0.2);
        // Membrane wave speed sqrt(A11 / rho_A) = sqrt(E / 2 rho) = 6.56 km/s.
        let c = (p.net.membrane_stiffness() / p.net.areal_density()).sqrt();
        assert!((c - (124e9f64 / 2880.0).sqrt()).abs() < 1e-6 && (c - 6562.0).abs() < 1.0);
        // Hollow shell of 400 kg and 1210 kg m^2: radius 2.13 m.
        assert!((p.target.shape.bounding_radius() - 2.13).abs() < 1e-3);
        // 1 kN at 3 mm.
        assert!((p.contact.stiffness * 0.003f64.powf(1.5) - 986.0).abs() < 1.0);
        assert_eq!(
            (
                NetParams::with_element_size(1.0).n_around,
                NetParams::with_element_size(1.0).n_along
            ),
            (6, 12)
        );
        assert_eq!(
            (
                NetParams::with_element_size(0.5).n_around,
                NetParams::with_element_size(0.5).n_along
            ),
            (12, 24)
        );
        assert_eq!(
            (
                NetParams::with_element_size(2.0).n_around,
                NetParams::with_element_size(2.0).n_along
            ),
            (3, 6)
        );
    }

    fn refused(f: impl FnOnce(&mut PlantParams)) -> ParamError {
        let mut p = PlantParams::default();
        f(&mut p);
        p.validate().unwrap_err()
    }

    #[test]
    fn bad_parameters_name_the_variable() {
        assert_eq!(refused(|p| p.spacecraft.mass = -1.0).variable, "sc.mass");
        assert_eq!(refused(|p| p.target.mass = -400.0).variable, "target.mass");
        assert_eq!(
            refused(|p| p.net.youngs_modulus = -1.0).variable,
            "net.youngs_modulus"
        );
        assert_eq!(
            refused(|p| p.contact.stiffness = -5.0).variable,
            "contact.stiffness"
        );
        assert_eq!(refused(|p| p.net.n_around = 0).variable, "net.n_around");
        assert_eq!(refused(|p| p.net.n_along = 0).variable, "net.n_along");
        assert_eq!(
            refused(|p| p.net.buckling_load = 0.0).variable,
            "net.buckling_load"
        );
        assert_eq!(
            refused(|p| p.net.buckling_load = f64::NAN).variable,
            "net.buckling_load"
        );
        assert_eq!(
            refused(|p| p.target.v0[1] = f64::NAN).variable,
            "target.v0[2]"
        );
        assert_eq!(
            refused(|p| p.target.w0[2] = f64::INFINITY).variable,
            "target.w0[3]"
        );
        assert_eq!(
            refused(|p| p.spacecraft.inertia = [1.0, 1.0, 3.0]).variable,
            "sc.inertia[3]"
        );
        assert_eq!(
            refused(|p| p.solver.rho_inf = 1.5).variable,
            "solver.rho_inf"
        );
        assert_eq!(
            refused(|p| p.contact.restitution = 0.0).variable,
            "contact.restitution"
        );
        let big = refused(|p| p.target.shape = TargetShape::Sphere { radius: 7.5 });
        assert_eq!(big.variable, "target.radius");
        assert!(
            big.reason.contains("larger than the pocket"),
            "{}",
            big.reason
        );
        let long = refused(|p| {
            p.target.shape = TargetShape::Cylinder {
                radius: 1.0,
                half_height: 5.0,
            }
        });
        assert!(long.reason.contains("closed pocket"), "{}", long.reason);
        let e = refused(|p| {
            p.vtk = VtkParams {
                dir: "/tmp/x".into(),
                interval: 0.0,
            }
        });
        assert_eq!(e.variable, "vtk_interval");
        assert!(e.to_string().starts_with("parameter vtk_interval: "));
        assert_eq!(
            ContactDampingModel::from_integer(7).unwrap_err().variable,
            "contact.damping_model"
        );
    }
}
