//! The ANCF Kirchhoff plate element: strains, internal force, strain energy and the analytic tangent
//! (`docs/design/net-physics.md` §1).
//!
//! At each of the 3x3 Gauss points, with `r_x = S_x e` etc.:
//! - membrane Green-Lagrange strain from the reference metric `G`:
//!   `eps = [(r_x·r_x - G_xx)/2, (r_y·r_y - G_yy)/2, r_x·r_y - G_xy]`;
//! - curvature from the reference curvature `k0`, `n̂ = r_x × r_y / |r_x × r_y|`:
//!   `kappa = [r_xx·n̂, r_yy·n̂, 2 r_xy·n̂] - k0`;
//! - `U = ∫ W_m(eps) + W_b(kappa) dA` over the material area, `Q = ∂U/∂e`
//!   `= ∫ B_mᵀ N + B_bᵀ M dA`, summed slot by slot from `r_x`, `r_y`, `n̂` and
//!   `ũ = Σ f_i P r_(i) / |n|` without forming the 3 x 36 rows of `B` (they are built only for
//!   the tangent): the damped force 5.44 -> 3.51 us an element (`cargo bench --bench net`);
//! - tangent `K = ∂Q/∂e`: material parts `B_mᵀ (∂N/∂eps) B_m + B_bᵀ (∂M/∂kappa) B_b`, the membrane
//!   geometric part `(N_xx S_xᵀS_x + N_yy S_yᵀS_y + N_xy (S_xᵀS_y + S_yᵀS_x)) ⊗ I3` and the exact
//!   bending geometric part `Σ M_i ∂²kappa_i/∂e²` (not the Gauss-Newton shortcut).
//!
//! Structural damping is stiffness-proportional in the Kelvin-Voigt sense: the resultants gain
//! `beta (∂N/∂eps) eps_dot` and `beta (∂M/∂kappa) kappa_dot` with `eps_dot = B_m e_dot`,
//! `kappa_dot = B_b e_dot`, so the damping force is `beta K_material(e) e_dot`. Its velocity
//! tangent `beta K_material` is exact. Its position derivative keeps the geometric terms and the
//! change of the membrane tangent with strain, `beta B_mᵀ D B_m` (`D` from
//! [`PlateMaterial::membrane_tangent_rate`]): on the net's slack/taut switch the tangent changes
//! a thousandfold within 1e-3 of strain, and without that term the plant's Jacobian was 10-30 %
//! off on slack elements and Newton converged only linearly. Dropped: the change of the strain
//! rate `B_m(e) e_dot` with `e` at fixed `e_dot`, `beta B_mᵀ C (∂eps_dot/∂e)` (relative size
//! `beta |ṙ_x|`: about 1e-4 in free flight, but up to 13 % of single entries at the crumpled
//! mouth rim of the 2 m capture, whose slopes turn at several 1/s). It is not symmetric, so
//! with it the net block takes LU instead of Cholesky. Measured with it (2026-12-18, 91cd645, 2 m
//! escape scenario, one thread): the 7.5-8.5 s capture window 7,308 iterations and 1,930
//! factorisations against 7,296 and 1,922 without, the 3-4 s free flight 2.6 s against 2.2 s.
//! So it stays out.
//!
//! That is the tangent form ([`MembraneDamping::Tangent`]), which the generalized-alpha
//! reference stack uses. The plant takes the membrane damping in its stress-rate form instead
//! ([`MembraneDamping::StressRate`]): the elastic resultants' change since the step's start over
//! the time since then, with no tangent rate in its position derivative
//! (docs/design/net-physics.md §1).

use super::error::AncfError;
use super::material::PlateMaterial;
use super::shape::{ElementTable, ShapeSample, N_DOF, N_GAUSS, N_SHAPE};
use super::tangent_product::TangentPairs;
use nalgebra::{Matrix3, Vector3};
use std::cell::RefCell;

thread_local! {
    /// The element tangent's outer-product pairs, a buffer per thread.
    static PAIRS: RefCell<TangentPairs> = RefCell::new(TangentPairs::default());
}

/// Runs `f` with this thread's buffer of tangent pairs, the one [`element_force`] takes (its
/// contents are scratch; a kernel clears it before use).
pub fn with_tangent_pairs<R>(f: impl FnOnce(&mut TangentPairs) -> R) -> R {
    PAIRS.with_borrow_mut(f)
}

/// Nodal coordinates of one element by shape slot: `e[3 k + j]` is node `k`'s vector `j`
/// (0: position r (m), 1: slope r_x (-), 2: slope r_y (-)).
pub type ElementCoords = [[f64; 3]; N_SHAPE];
/// A 36-vector in element DOF order (`3 slot + component`).
pub type ElementVector = [f64; N_DOF];
/// A 36x36 matrix in element DOF order (row-major).
pub type ElementMatrix = [[f64; N_DOF]; N_DOF];

/// Reference (stress-free) metric and curvature of one element at its Gauss points.
#[derive(Clone, Debug, PartialEq)]
pub struct ElementReference {
    /// `[G_xx, G_yy, G_xy] = [r0_x·r0_x, r0_y·r0_y, r0_x·r0_y]` per Gauss point (-).
    pub metric: [[f64; 3]; N_GAUSS],
    /// `[r0_xx·n̂0, r0_yy·n̂0, 2 r0_xy·n̂0]` per Gauss point (1/m).
    pub curvature: [[f64; 3]; N_GAUSS],
}

impl ElementReference {
    /// The reference state of coordinates `e0`; an error if the surface is degenerate
    /// (`r0_x × r0_y = 0`) at a Gauss point.
    pub fn new(table: &ElementTable, e0: &ElementCoords) -> Result<Self, AncfError> {
        let mut metric = [[0.0; 3]; N_GAUSS];
        let mut curvature = [[0.0; 3]; N_GAUSS];
        for g in 0..N_GAUSS {
            let k = Kinematics::new(&table.gauss[g], e0, 0.0);
            if !(k.nlen.is_finite() && k.nlen > 1e-12) {
                return Err(AncfError::invalid(
                    "reference coordinates",
                    "degenerate element: r_x × r_y vanishes at a Gauss point",
                ));
            }
            metric[g] = [k.rx.dot(&k.rx), k.ry.dot(&k.ry), k.rx.dot(&k.ry)];
            // With the same regularised normal as the current state's, so that the reference
            // (and any rigid motion of it) is free of curvature strain.
            let floored = Kinematics::new(&table.gauss[g], e0, collapse_floor(&metric[g]));
            curvature[g] = floored.raw_curvature();
        }
        Ok(Self { metric, curvature })
    }
}

/// Position gradients at one point.
struct Kinematics {
    rx: Vector3<f64>,
    ry: Vector3<f64>,
    rxx: Vector3<f64>,
    ryy: Vector3<f64>,
    rxy: Vector3<f64>,
    nhat: Vector3<f64>,
    nlen: f64,
}

/// Share of the reference area element `|r0_x × r0_y|` added (in quadrature) to the current
/// one where the normal is normalised, `n̂ = n / sqrt(|n|² + (COLLAPSE_FLOOR |n0|)²)`.
///
/// A net crumples: where the rods gather the mouth an element can collapse (`r_x × r_y → 0`,
/// measured down to 1e-5 of its reference area at 14.6 s of the escape scenario), and the unit
/// normal and with it the curvature `r_xx·n̂` become singular; Newton then failed at any step
/// length. With the floor, a collapsed element's curvature fades out instead (a crumpled net has
/// no plate bending), and elsewhere the curvature changes by `(COLLAPSE_FLOOR |n0|/|n|)²/2`:
/// 5e-5 at the reference area, 0.5 % at a tenth of it. The force stays the exact gradient of
/// the energy with this normal, and the tangent its Jacobian.
pub const COLLAPSE_FLOOR: f64 = 1e-2;

/// The normal's floor at a Gauss point of reference metric `[G_xx, G_yy, G_xy]`.
fn collapse_floor(metric: &[f64; 3]) -> f64 {
    COLLAPSE_FLOOR
        * (metric[0] * metric[1] - metric[2] * metric[2])
            .max(0.0)
            .sqrt()
}

fn v3(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// The five position gradients `[r_x, r_y, r_xx, r_yy, r_xy] = Σ_k S_(·)[k] e_k` of coordinates
/// `e` at sample `s`, in one pass over the slots (each sum in slot order).
#[inline(always)]
fn gradients(s: &ShapeSample, e: &ElementCoords) -> [Vector3<f64>; 5] {
    let mut r = [[0.0; 3]; 5];
    for k in 0..N_SHAPE {
        let w = [s.sx[k], s.sy[k], s.sxx[k], s.syy[k], s.sxy[k]];
        for (ri, wi) in r.iter_mut().zip(w) {
            for c in 0..3 {
                ri[c] += wi * e[k][c];
            }
        }
    }
    r.map(|v| v3(&v))
}

/// The element tangent's parts that live on the 12 x 12 slot pairs `(a, b)`, summed over the
/// Gauss points: `geo[a][b] I3` (membrane geometric part) and `skew[a][b].cross_matrix()` (the exact
/// bending tangent's `(S_x S_yᵀ - S_y S_xᵀ) ⊗ ũ.cross_matrix()ᵀ`).
struct SlotPairParts {
    geo: [[f64; N_SHAPE]; N_SHAPE],
    skew: [[Vector3<f64>; N_SHAPE]; N_SHAPE],
}

/// Writes `of(a)` into slot `a` of the 36-vector `v` (`v[3 a + c]`), for every slot.
#[inline(always)]
fn fill_slots(v: &mut [f64], of: impl Fn(usize) -> Vector3<f64>) {
    for a in 0..N_SHAPE {
        v[3 * a..3 * a + 3].copy_from_slice(of(a).as_slice());
    }
}

/// The slot values `w[a] e_q` (`e_q` the unit vector along axis `q`).
fn unit_times(q: usize, w: &[f64; N_SHAPE]) -> impl Fn(usize) -> Vector3<f64> + '_ {
    move |a| {
        let mut v = Vector3::zeros();
        v[q] = w[a];
        v
    }
}

impl Kinematics {
    /// The kinematics at sample `s`; `floor` (the [`COLLAPSE_FLOOR`] share of the reference
    /// `|r0_x × r0_y|`, 0 for the reference itself) regularises the normal's length.
    #[inline(always)]
    fn new(s: &ShapeSample, e: &ElementCoords, floor: f64) -> Self {
        let [rx, ry, rxx, ryy, rxy] = gradients(s, e);
        let n = rx.cross(&ry);
        let nlen = (n.norm_squared() + floor * floor).sqrt();
        Self {
            rx,
            ry,
            rxx,
            ryy,
            rxy,
            nhat: n / nlen,
            nlen,
        }
    }
    fn raw_curvature(&self) -> [f64; 3] {
        [
            self.rxx.dot(&self.nhat),
            self.ryy.dot(&self.nhat),
            2.0 * self.rxy.dot(&self.nhat),
        ]
    }
}

/// The membrane Green-Lagrange strains `[eps_xx, eps_yy, gamma_xy]` of the position gradients
/// `rx`, `ry` against the reference metric `[G_xx, G_yy, G_xy]`.
#[inline(always)]
fn membrane_strain(rx: &Vector3<f64>, ry: &Vector3<f64>, metric: &[f64; 3]) -> [f64; 3] {
    [
        0.5 * (rx.dot(rx) - metric[0]),
        0.5 * (ry.dot(ry) - metric[1]),
        rx.dot(ry) - metric[2],
    ]
}

/// Membrane strain and curvature at Gauss point `g` of an element in configuration `e`.
pub fn gauss_point_strains(
    table: &ElementTable,
    reference: &ElementReference,
    e: &ElementCoords,
    g: usize,
) -> ([f64; 3], [f64; 3]) {
    let m = &reference.metric[g];
    let k = Kinematics::new(&table.gauss[g], e, collapse_floor(m));
    let eps = membrane_strain(&k.rx, &k.ry, m);
    let kr = k.raw_curvature();
    let k0 = &reference.curvature[g];
    (eps, [kr[0] - k0[0], kr[1] - k0[1], kr[2] - k0[2]])
}

/// How the Kelvin-Voigt membrane damping resultant is formed.
#[derive(Clone, Copy, Debug)]
pub enum MembraneDamping<'a> {
    /// `beta (∂N/∂eps)(eps) eps_dot`: the tangent times the strain rate, both at the
    /// evaluation point.
    Tangent,
    /// `beta (N(eps) - N_0) / elapsed`: the change of the elastic resultant since the step's
    /// start (`start[g]` = `N_0` at Gauss point `g`, N/m) over the time since then (`elapsed`,
    /// s), the stress rate of the step. It tends to the tangent form as the step shrinks,
    /// dissipates `beta (ΔN·Δeps) / elapsed >= 0` for a monotone law, and is as smooth in the
    /// coordinates as the law itself (the tangent form carries the tangent's own rate of
    /// change, which on the slack/taut switch is A11/slack_band).
    StressRate {
        start: &'a [[f64; 3]; N_GAUSS],
        elapsed: f64,
    },
}

/// The elastic membrane resultants `N(eps)` (N/m) at every Gauss point of an element in
/// configuration `e`: the `start` of [`MembraneDamping::StressRate`].
pub fn membrane_resultants<M: PlateMaterial>(
    table: &ElementTable,
    reference: &ElementReference,
    material: &M,
    e: &ElementCoords,
) -> [[f64; 3]; N_GAUSS] {
    std::array::from_fn(|g| {
        let m = &reference.metric[g];
        let [rx, ry, ..] = gradients(&table.gauss[g], e);
        material.membrane(&membrane_strain(&rx, &ry, m)).0
    })
}

/// The strain energy of one element (J).
pub fn strain_energy(
    table: &ElementTable,
    reference: &ElementReference,
    material: &dyn PlateMaterial,
    e: &ElementCoords,
) -> f64 {
    (0..N_GAUSS)
        .map(|g| {
            let (eps, kappa) = gauss_point_strains(table, reference, e, g);
            table.gauss_area[g] * (material.membrane_energy(&eps) + material.bending_energy(&kappa))
        })
        .sum()
}

/// What to assemble into the element matrix: `stiffness ∂Q/∂e + damping ∂Q/∂e_dot`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TangentRequest {
    /// Coefficient of the stiffness `∂Q/∂e`.
    pub stiffness: f64,
    /// Coefficient of the damping matrix `∂Q/∂e_dot`.
    pub damping: f64,
}

/// Which bending tangent [`internal_force_with`] assembles.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BendingTangent {
    /// `B_bᵀ D B_b + Σ M_i ∂²kappa_i/∂e²`: the exact Jacobian.
    #[default]
    Exact,
    /// `B_bᵀ D B_b` only (second curvature derivatives dropped). For a net, whose bending
    /// stiffness is 1e-7 of its membrane stiffness, the dropped part is below the Newton
    /// tolerance's reach, and the element tangent is cheaper.
    GaussNewton,
    /// No bending part at all (membrane only). For the net, `B_bᵀ D B_b` is about 1e-6 of the
    /// largest stiffness entry of a 1 m element (a test) and a few 1e-6 of a node's mass in the
    /// Newton matrix (`D11 = E pi d^4 / 64 s` = 0.12 N m against
    /// `A11` = 1.95e6 N/m; `h² θ² D / a²` about 3e-7 kg against about 0.05 kg at 2 m, 5 ms), so
    /// a Newton matrix without it converges as with it, and half the outer products go.
    Dropped,
}

/// Internal force (elastic plus stiffness-proportional damping, `beta` in s) of one element,
/// added into `force`; if `tangent` is given, `stiffness K + damping C` is added into it.
/// Returns the strain energy (J). `e_dot` may be `None` (no damping force). Exact tangent.
pub fn internal_force(
    table: &ElementTable,
    reference: &ElementReference,
    material: &dyn PlateMaterial,
    e: &ElementCoords,
    e_dot: Option<&ElementCoords>,
    beta: f64,
    force: &mut ElementVector,
    tangent: Option<(&mut ElementMatrix, TangentRequest)>,
) -> f64 {
    internal_force_with(
        table,
        reference,
        material,
        e,
        e_dot,
        beta,
        force,
        tangent,
        BendingTangent::Exact,
    )
}

/// As [`internal_force`] with a choice of bending tangent.
pub fn internal_force_with(
    table: &ElementTable,
    reference: &ElementReference,
    material: &dyn PlateMaterial,
    e: &ElementCoords,
    e_dot: Option<&ElementCoords>,
    beta: f64,
    force: &mut ElementVector,
    tangent: Option<(&mut ElementMatrix, TangentRequest)>,
    bending: BendingTangent,
) -> f64 {
    with_tangent_pairs(|pairs| {
        forces_and_energy(
            table,
            reference,
            material,
            e,
            e_dot,
            beta,
            MembraneDamping::Tangent,
            force,
            tangent,
            bending,
            true,
            false,
            pairs,
        )
    })
}

/// As [`internal_force_with`] without the strain energy, for one concrete material (no dynamic
/// dispatch, and the energy's transcendental functions are not evaluated): the Newton loop's
/// element kernel. The force is added into `force`; the tangent is written into `tangent`
/// (its old contents are not read, so it need not be zeroed: the same bits as adding into a
/// zeroed matrix). `pairs` is the thread's tangent buffer ([`with_tangent_pairs`]).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn element_force<M: PlateMaterial>(
    table: &ElementTable,
    reference: &ElementReference,
    material: &M,
    e: &ElementCoords,
    e_dot: Option<&ElementCoords>,
    beta: f64,
    damping: MembraneDamping,
    force: &mut ElementVector,
    tangent: Option<(&mut ElementMatrix, TangentRequest)>,
    bending: BendingTangent,
    pairs: &mut TangentPairs,
) {
    forces_and_energy(
        table, reference, material, e, e_dot, beta, damping, force, tangent, bending, false, true,
        pairs,
    );
}

/// The element kernel behind [`internal_force_with`] and [`element_force`]; the strain energy
/// (J) is summed only `with_energy` (else 0 is returned); the tangent is written over
/// `tangent`'s contents with `overwrite_tangent`, else added into them.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn forces_and_energy<M: PlateMaterial + ?Sized>(
    table: &ElementTable,
    reference: &ElementReference,
    material: &M,
    e: &ElementCoords,
    e_dot: Option<&ElementCoords>,
    beta: f64,
    damping: MembraneDamping,
    force: &mut ElementVector,
    tangent: Option<(&mut ElementMatrix, TangentRequest)>,
    bending: BendingTangent,
    with_energy: bool,
    overwrite_tangent: bool,
    pairs: &mut TangentPairs,
) -> f64 {
    let mut energy = 0.0;
    // The tangent's parts of the form `A ⊗ I3` and `A_ab ⊗ v_ab.cross_matrix()` (slot pairs a, b), set
    // up only when a tangent is asked for (the residual-only call stays as lean as it was).
    let mut slot_parts = tangent.as_ref().map(|_| SlotPairParts {
        geo: [[0.0; N_SHAPE]; N_SHAPE],
        skew: [[Vector3::zeros(); N_SHAPE]; N_SHAPE],
    });
    if tangent.is_some() {
        // Pairs left by a call that did not finish (a panic unwinding through it) are dropped.
        pairs.clear();
    }
    for g in 0..N_GAUSS {
        let s = &table.gauss[g];
        let w = table.gauss_area[g];
        let m0 = &reference.metric[g];
        let k = Kinematics::new(s, e, collapse_floor(m0));
        let k0 = &reference.curvature[g];
        let eps = membrane_strain(&k.rx, &k.ry, m0);
        let kr = k.raw_curvature();
        let kappa = [kr[0] - k0[0], kr[1] - k0[1], kr[2] - k0[2]];
        let (mut nres, cm) = material.membrane(&eps);
        let (mut mres, cb) = material.bending(&kappa);
        if with_energy {
            energy += w * (material.membrane_energy(&eps) + material.bending_energy(&kappa));
        }

        let p = Matrix3::identity() - k.nhat * k.nhat.transpose();
        let u = [p * k.rxx / k.nlen, p * k.ryy / k.nlen, p * k.rxy / k.nlen];
        let ux = [u[0].cross(&k.rx), u[1].cross(&k.rx), u[2].cross(&k.rx)];
        let uy = [u[0].cross(&k.ry), u[1].cross(&k.ry), u[2].cross(&k.ry)];
        // The strain-rate derivative of the damping resultant's tangent (N/m), `beta D`.
        let mut damping_rate = [[0.0; 3]; 3];
        if let (Some(ed), true) = (e_dot, beta != 0.0) {
            // Strain and curvature rates `B e_dot` from the rates of the position gradients:
            // `eps_dot = [r_x·ṙ_x, r_y·ṙ_y, r_y·ṙ_x + r_x·ṙ_y]`,
            // `kappa_dot_i = ṙ_(i)·n̂ + (u_i × r_x)·ṙ_y - (u_i × r_y)·ṙ_x` (doubled for the twist),
            // the rows of `B_m` and `B_b` below contracted with `e_dot` slot by slot.
            let [rxd, ryd, rxxd, ryyd, rxyd] = gradients(s, ed);
            let rd = [rxxd, ryyd, rxyd];
            let epsd = [
                k.rx.dot(&rxd),
                k.ry.dot(&ryd),
                k.ry.dot(&rxd) + k.rx.dot(&ryd),
            ];
            let mut kapd = [0.0; 3];
            for i in 0..3 {
                kapd[i] = k.nhat.dot(&rd[i]) + ux[i].dot(&ryd) - uy[i].dot(&rxd);
            }
            kapd[2] *= 2.0;
            match damping {
                MembraneDamping::Tangent => {
                    if tangent.is_some() {
                        damping_rate = material.membrane_tangent_rate(&eps, &epsd);
                    }
                    for i in 0..3 {
                        for j in 0..3 {
                            nres[i] += beta * cm[i][j] * epsd[j];
                        }
                    }
                }
                MembraneDamping::StressRate { start, elapsed } => {
                    let elastic = nres;
                    for i in 0..3 {
                        nres[i] += beta * (elastic[i] - start[g][i]) / elapsed;
                    }
                }
            }
            for i in 0..3 {
                for j in 0..3 {
                    mres[i] += beta * cb[i][j] * kapd[j];
                }
            }
        }
        // The force `w (B_mᵀ N + B_bᵀ M)` slot by slot without forming B: the membrane rows give
        // `r_x (N_xx S_x + N_xy S_y) + r_y (N_yy S_y + N_xy S_x)`; the bending rows
        // `n̂ (M_xx S_xx + M_yy S_yy + 2 M_xy S_xy) + (ũ × r_x) S_y - (ũ × r_y) S_x` with
        // `ũ = Σ f_i u_i = P c̃ / |n|`, `c̃ = Σ f_i r_(i)`, `f = [M_xx, M_yy, 2 M_xy]`.
        let f = [mres[0], mres[1], 2.0 * mres[2]];
        let ct = k.rxx * f[0] + k.ryy * f[1] + k.rxy * f[2];
        let ut = p * ct / k.nlen;
        let (utx, uty) = (ut.cross(&k.rx), ut.cross(&k.ry));
        for a in 0..N_SHAPE {
            let (sx, sy) = (s.sx[a], s.sy[a]);
            let q = (k.rx * (nres[0] * sx + nres[2] * sy)
                + k.ry * (nres[1] * sy + nres[2] * sx)
                + k.nhat * (f[0] * s.sxx[a] + f[1] * s.syy[a] + f[2] * s.sxy[a])
                + utx * sy
                - uty * sx)
                * w;
            for c in 0..3 {
                force[3 * a + c] += q[c];
            }
        }

        let (Some((_, req)), Some(parts)) = (tangent.as_ref(), slot_parts.as_mut()) else {
            continue;
        };
        // Membrane B rows per slot: d eps_i / d E_k = bm[k][i] (a 3-vector).
        let mut bm = [[Vector3::zeros(); 3]; N_SHAPE];
        // Bending: d kappa_i / d E_k = bb[k][i].
        let mut bb = [[Vector3::zeros(); 3]; N_SHAPE];
        for a in 0..N_SHAPE {
            let (sx, sy) = (s.sx[a], s.sy[a]);
            bm[a][0] = k.rx * sx;
            bm[a][1] = k.ry * sy;
            bm[a][2] = k.ry * sx + k.rx * sy;
            if bending != BendingTangent::Dropped {
                bb[a][0] = k.nhat * s.sxx[a] + ux[0] * sy - uy[0] * sx;
                bb[a][1] = k.nhat * s.syy[a] + ux[1] * sy - uy[1] * sx;
                bb[a][2] = (k.nhat * s.sxy[a] + ux[2] * sy - uy[2] * sx) * 2.0;
            }
        }
        let mat_coef = w * (req.stiffness + req.damping * beta);
        let geo_coef = w * req.stiffness;
        // Membrane material matrix: C for the elastic and the damping parts (velocity tangent
        // beta C and position derivative beta D of the tangent form; position derivative
        // beta C / elapsed of the stress-rate form).
        let membrane_coef = match (e_dot, damping) {
            (Some(_), MembraneDamping::StressRate { elapsed, .. }) if beta != 0.0 => {
                w * req.stiffness * (1.0 + beta / elapsed)
            }
            _ => mat_coef,
        };
        let mut cme = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                cme[i][j] = membrane_coef * cm[i][j] + geo_coef * beta * damping_rate[i][j];
            }
        }
        let exact = bending == BendingTangent::Exact;
        // Bending geometric part (exact tangent only): Hessian of c̃·n̂ with
        // c̃ = Σ f_i M_i r_(i) (above), S̃ likewise.
        let phi = ct.dot(&k.nhat);
        let (skx, sky) = (k.rx.cross_matrix(), k.ry.cross_matrix());
        let mut gmat = [Matrix3::zeros(); N_SHAPE]; // P J_k
        let mut an = [Vector3::zeros(); N_SHAPE]; // J_kᵀ n̂
        let mut au = [Vector3::zeros(); N_SHAPE]; // J_kᵀ ũ
        let mut st = [0.0; N_SHAPE];
        if exact {
            for a in 0..N_SHAPE {
                let j = skx * s.sy[a] - sky * s.sx[a];
                gmat[a] = p * j;
                an[a] = j.transpose() * k.nhat;
                au[a] = j.transpose() * ut;
                st[a] = f[0] * s.sxx[a] + f[1] * s.syy[a] + f[2] * s.sxy[a];
            }
        }
        let il = 1.0 / k.nlen;
        // Membrane geometric part `(N_xx S_xᵀS_x + N_yy S_yᵀS_y + N_xy (S_xᵀS_y + S_yᵀS_x)) ⊗ I3`
        // and, exact only, the bending term `(S_x S_yᵀ - S_y S_xᵀ) ⊗ ũ.cross_matrix()ᵀ`, summed over the
        // Gauss points on the 12 x 12 slot pairs.
        // Pairs a <= b, mirrored, so that the sums are symmetric (geo) and antisymmetric (skew)
        // to the last bit.
        for a in 0..N_SHAPE {
            let (sxa, sya) = (s.sx[a], s.sy[a]);
            for b in a..N_SHAPE {
                let (sxb, syb) = (s.sx[b], s.sy[b]);
                let geo = geo_coef
                    * (nres[0] * sxa * sxb
                        + nres[1] * sya * syb
                        + nres[2] * (sxa * syb + sya * sxb));
                parts.geo[a][b] += geo;
                if b != a {
                    parts.geo[b][a] += geo;
                }
                if exact {
                    let v = ut * (geo_coef * (sxa * syb - sya * sxb));
                    parts.skew[a][b] -= v;
                    parts.skew[b][a] += v;
                }
            }
        }
        {
            // The tangent as Σ l rᵀ over 36-vectors (`v[3 a + c]`: slot a, component c).
            // Material parts: B_mᵀ C B_m + B_bᵀ D B_b, row i of B against row i of C B.
            for i in 0..3 {
                pairs.push(|l, r| {
                    fill_slots(l, |a| bm[a][i]);
                    fill_slots(r, |a| {
                        bm[a][0] * cme[i][0] + bm[a][1] * cme[i][1] + bm[a][2] * cme[i][2]
                    });
                });
                if bending == BendingTangent::Dropped {
                    continue;
                }
                pairs.push(|l, r| {
                    fill_slots(l, |a| bb[a][i]);
                    fill_slots(r, |a| {
                        (bb[a][0] * cb[i][0] + bb[a][1] * cb[i][1] + bb[a][2] * cb[i][2]) * mat_coef
                    });
                });
            }
            if exact {
                // (gmat[b] st[a] + gmat[a]ᵀ st[b]) / |n| - gmat[a]ᵀ gmat[b] phi / |n|²: rows
                // `st ⊗ e_q` against row q of gmat, and row q of gmat against the rest.
                for q in 0..3 {
                    pairs.push(|l, r| {
                        fill_slots(l, unit_times(q, &st));
                        fill_slots(r, |a| gmat[a].row(q).transpose() * (il * geo_coef));
                    });
                    pairs.push(|l, r| {
                        fill_slots(l, |a| gmat[a].row(q).transpose());
                        fill_slots(r, |a| {
                            let mut v = gmat[a].row(q).transpose() * (-phi * il * il * geo_coef);
                            v[q] += st[a] * il * geo_coef;
                            v
                        });
                    });
                }
                // -(an[a] au[b]ᵀ + au[a] an[b]ᵀ) / |n|.
                pairs.push(|l, r| {
                    fill_slots(l, |a| an[a]);
                    fill_slots(r, |a| au[a] * (-il * geo_coef));
                });
                pairs.push(|l, r| {
                    fill_slots(l, |a| au[a]);
                    fill_slots(r, |a| an[a] * (-il * geo_coef));
                });
            }
        }
    }
    if let (Some((kmat, _)), Some(parts)) = (tangent, slot_parts) {
        if overwrite_tangent {
            pairs.write_into(kmat);
        } else {
            pairs.add_into(kmat);
        }
        for a in 0..N_SHAPE {
            for b in 0..N_SHAPE {
                // ũ.cross_matrix()ᵀ = (-ũ).cross_matrix().
                let blk = parts.skew[a][b].cross_matrix() + Matrix3::identity() * parts.geo[a][b];
                for r in 0..3 {
                    for c in 0..3 {
                        kmat[3 * a + r][3 * b + c] += blk[(r, c)];
                    }
                }
            }
        }
    }
    energy
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ancf::material::{IsotropicPlate, NetPlate};

    fn flat_coords(a: f64, b: f64) -> ElementCoords {
        let xs = [0.0, a, a, 0.0];
        let ys = [0.0, 0.0, b, b];
        let mut e = [[0.0; 3]; N_SHAPE];
        for n in 0..4 {
            e[3 * n] = [xs[n], ys[n], 0.0];
            e[3 * n + 1] = [1.0, 0.0, 0.0];
            e[3 * n + 2] = [0.0, 1.0, 0.0];
        }
        e
    }

    /// A deterministic pseudo-random perturbation in [-1, 1].
    fn wobble(i: usize) -> f64 {
        let x = ((i as f64 + 1.0) * 12.9898).sin() * 43758.5453;
        2.0 * (x - x.floor()) - 1.0
    }

    /// Nodal velocities `amp * wobble(seed + 3 s + c)` (m/s, and 1/s for the slopes).
    fn wobbly_velocities(amp: f64, seed: usize) -> ElementCoords {
        let mut v = [[0.0; 3]; N_SHAPE];
        for s in 0..N_SHAPE {
            for c in 0..3 {
                v[s][c] = amp * wobble(seed + 3 * s + c);
            }
        }
        v
    }

    fn perturbed(e0: &ElementCoords, amp: f64, stretch: f64) -> ElementCoords {
        let mut e = *e0;
        for s in 0..N_SHAPE {
            for c in 0..3 {
                e[s][c] += amp * wobble(3 * s + c);
            }
            // uniform stretch: positions and slopes scaled in x and y
            e[s][0] *= stretch;
            e[s][1] *= stretch;
        }
        e
    }

    fn force_of(
        t: &ElementTable,
        r: &ElementReference,
        m: &dyn PlateMaterial,
        e: &ElementCoords,
    ) -> ElementVector {
        let mut f = [0.0; N_DOF];
        internal_force(t, r, m, e, None, 0.0, &mut f, None);
        f
    }

    fn rotation(axis: [f64; 3], angle: f64) -> Matrix3<f64> {
        *nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(v3(&axis)), angle)
            .matrix()
    }

    #[test]
    fn rigid_motion_gives_zero_strain_and_force() {
        let (a, b) = (0.9, 1.2);
        let t = ElementTable::new(a, b);
        // a curved reference (so the check is not trivially flat)
        let mut e0 = flat_coords(a, b);
        e0[6][2] = 0.05;
        e0[7][2] = 0.03;
        let r = ElementReference::new(&t, &e0).unwrap();
        let rot = rotation([0.3, -0.5, 0.8], 1.1);
        let shift = Vector3::new(3.0, -2.0, 7.0);
        let mut e = e0;
        for s in 0..N_SHAPE {
            let v = rot * v3(&e0[s]);
            e[s] = if s % 3 == 0 {
                (v + shift).into()
            } else {
                v.into()
            };
        }
        let net = NetPlate::kevlar_default();
        let plate = IsotropicPlate::new(70e9, 0.3, 2e-3, 2700.0).unwrap();
        for m in [&net as &dyn PlateMaterial, &plate] {
            for g in 0..N_GAUSS {
                let (eps, kap) = gauss_point_strains(&t, &r, &e, g);
                for i in 0..3 {
                    assert!(
                        eps[i].abs() < 1e-11 && kap[i].abs() < 1e-11,
                        "{eps:?} {kap:?}"
                    );
                }
            }
            let f = force_of(&t, &r, m, &e);
            let fmax = f.iter().fold(0.0f64, |x, y| x.max(y.abs()));
            assert!(fmax < 1e-4, "rigid motion force {fmax}");
        }
    }

    fn check_gradient_and_tangent(m: &dyn PlateMaterial, stretch: f64, amp: f64) {
        let (a, b) = (0.8, 1.1);
        let e0 = flat_coords(a, b);
        check_gradient_and_tangent_at(m, a, b, &perturbed(&e0, amp, stretch));
    }

    /// `e` gathered towards the x axis by `squash` (positions' and slopes' y and z scaled by
    /// it): `r_x × r_y` scales with `squash`, and vanishes at 0.
    fn squashed(e: &ElementCoords, squash: f64) -> ElementCoords {
        let mut e = *e;
        for slot in e.iter_mut() {
            slot[1] *= squash;
            slot[2] *= squash;
        }
        e
    }

    /// Force = energy gradient and tangent = force Jacobian (central differences) at `e`, for
    /// the flat `a x b` reference.
    fn check_gradient_and_tangent_at(m: &dyn PlateMaterial, a: f64, b: f64, e: &ElementCoords) {
        let t = ElementTable::new(a, b);
        let e0 = flat_coords(a, b);
        let r = ElementReference::new(&t, &e0).unwrap();
        let e = *e;
        let mut f = [0.0; N_DOF];
        let mut kmat = [[0.0; N_DOF]; N_DOF];
        let req = TangentRequest {
            stiffness: 1.0,
            damping: 0.0,
        };
        let u = internal_force(&t, &r, m, &e, None, 0.0, &mut f, Some((&mut kmat, req)));
        assert!((u - strain_energy(&t, &r, m, &e)).abs() <= 1e-12 * u.abs().max(1e-30));
        let fscale = f.iter().fold(0.0f64, |x, y| x.max(y.abs()));
        let kscale = kmat.iter().flatten().fold(0.0f64, |x, y| x.max(y.abs()));
        let h = 1e-6;
        for d in 0..N_DOF {
            let (s, c) = (d / 3, d % 3);
            let mut ep = e;
            let mut em = e;
            ep[s][c] += h;
            em[s][c] -= h;
            let du = (strain_energy(&t, &r, m, &ep) - strain_energy(&t, &r, m, &em)) / (2.0 * h);
            assert!(
                (du - f[d]).abs() <= 1e-6 * fscale,
                "dof {d}: dU/de {du} vs Q {}",
                f[d]
            );
            let fp = force_of(&t, &r, m, &ep);
            let fm = force_of(&t, &r, m, &em);
            for i in 0..N_DOF {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                assert!(
                    (fd - kmat[i][d]).abs() <= 1e-6 * kscale,
                    "K[{i}][{d}] = {} vs fd {fd} (scale {kscale})",
                    kmat[i][d]
                );
            }
        }
    }

    #[test]
    fn isotropic_force_is_energy_gradient_and_tangent_is_jacobian() {
        let plate = IsotropicPlate::new(70e9, 0.3, 5e-3, 2700.0).unwrap();
        check_gradient_and_tangent(&plate, 1.002, 0.02);
        check_gradient_and_tangent(&plate, 0.997, 0.05);
    }

    #[test]
    fn net_force_is_energy_gradient_and_tangent_is_jacobian_taut_and_slack() {
        let net = NetPlate::kevlar_default();
        // taut: 0.3 % stretch plus a wobble
        check_gradient_and_tangent(&net, 1.003, 2e-4);
        // slack: 0.5 % compression with folds
        check_gradient_and_tangent(&net, 0.995, 0.03);
    }

    /// A collapsing element (`|r_x × r_y|` down to 1e-4 of its reference, as the rods gather the
    /// mouth): with the normal's floor the force is still the energy's gradient and the tangent
    /// its Jacobian, for the bending-dominated isotropic plate and for the net.
    #[test]
    fn collapsing_element_keeps_an_exact_gradient_and_tangent() {
        let plate = IsotropicPlate::new(70e9, 0.3, 5e-3, 2700.0).unwrap();
        let net = NetPlate::kevlar_default();
        let (a, b) = (0.8, 1.1);
        let e0 = flat_coords(a, b);
        for squash in [0.3, 1e-2, 1e-4] {
            let e = squashed(&perturbed(&e0, 0.02, 1.0), squash);
            check_gradient_and_tangent_at(&plate, a, b, &e);
            check_gradient_and_tangent_at(&net, a, b, &e);
        }
    }

    /// Fully collapsed (`r_x × r_y = 0` at every Gauss point): the unit normal is undefined, the
    /// regularised one is zero, and the force is finite (it was NaN before the floor) with no
    /// bending part: the same force as a bending-free plate's.
    #[test]
    fn collapsed_element_has_a_finite_force_without_bending() {
        let (a, b) = (0.8, 1.1);
        let t = ElementTable::new(a, b);
        let e0 = flat_coords(a, b);
        let r = ElementReference::new(&t, &e0).unwrap();
        let e = squashed(&perturbed(&e0, 0.02, 1.0), 0.0);
        for g in 0..N_GAUSS {
            let (_, kappa) = gauss_point_strains(&t, &r, &e, g);
            assert!(kappa.iter().all(|k| *k == 0.0), "{kappa:?}");
        }
        let net = NetPlate::kevlar_default();
        let f = force_of(&t, &r, &net, &e);
        assert!(f.iter().all(|x| x.is_finite()), "{f:?}");
        assert!(
            f.iter().any(|x| *x != 0.0),
            "a collapsed element is strained"
        );
    }

    #[test]
    fn tangent_is_symmetric_to_the_last_bit() {
        // The plant's linear solver takes Cholesky only for a matrix symmetric to roundoff, so
        // the element tangent (stiffness and damping parts, both bending tangents) must be
        // exactly symmetric, on a stretched and bent element and on a slack, wrinkled one.
        let net = NetPlate::kevlar_default();
        let plate = IsotropicPlate::new(70e9, 0.3, 1e-3, 2700.0).unwrap();
        let (a, b) = (1.0, 0.8);
        let t = ElementTable::new(a, b);
        let e0 = flat_coords(a, b);
        let r = ElementReference::new(&t, &e0).unwrap();
        let req = TangentRequest {
            stiffness: 0.7,
            damping: 0.3,
        };
        let materials: [&dyn PlateMaterial; 2] = [&net, &plate];
        for m in materials {
            for (amp, stretch) in [(2e-3, 1.004), (0.05, 0.99)] {
                let e = perturbed(&e0, amp, stretch);
                let ed = wobbly_velocities(0.1, 3);
                for bending in [
                    BendingTangent::Exact,
                    BendingTangent::GaussNewton,
                    BendingTangent::Dropped,
                ] {
                    let mut f = [0.0; N_DOF];
                    let mut k = [[0.0; N_DOF]; N_DOF];
                    internal_force_with(
                        &t,
                        &r,
                        m,
                        &e,
                        Some(&ed),
                        1e-3,
                        &mut f,
                        Some((&mut k, req)),
                        bending,
                    );
                    assert!(k.iter().flatten().any(|&v| v != 0.0));
                    for i in 0..N_DOF {
                        for j in 0..i {
                            assert_eq!(k[i][j], k[j][i], "({i}, {j}), {bending:?}, {m:?}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn gauss_newton_and_dropped_bending_tangents_stay_near_the_exact_one_for_the_net() {
        let net = NetPlate::kevlar_default();
        let (a, b) = (1.0, 1.0);
        let t = ElementTable::new(a, b);
        let e0 = flat_coords(a, b);
        let r = ElementReference::new(&t, &e0).unwrap();
        let req = TangentRequest {
            stiffness: 1.0,
            damping: 0.0,
        };
        for (amp, stretch) in [(2e-4, 1.003), (0.03, 0.995)] {
            let e = perturbed(&e0, amp, stretch);
            let mut f = [0.0; N_DOF];
            let mut exact = [[0.0; N_DOF]; N_DOF];
            internal_force(&t, &r, &net, &e, None, 0.0, &mut f, Some((&mut exact, req)));
            let scale = exact.iter().flatten().fold(0.0f64, |x, y| x.max(y.abs()));
            let mut diffs = Vec::new();
            // Bounds relative to the largest stiffness entry, 1 m elements: the dropped material
            // part scales as D / (A11 a²) (1.1e-6 measured here, a quarter of it at 2 m).
            for (bending, bound) in [
                (BendingTangent::GaussNewton, 1e-6),
                (BendingTangent::Dropped, 1e-5),
            ] {
                let mut k = [[0.0; N_DOF]; N_DOF];
                internal_force_with(
                    &t,
                    &r,
                    &net,
                    &e,
                    None,
                    0.0,
                    &mut f,
                    Some((&mut k, req)),
                    bending,
                );
                let diff = exact
                    .iter()
                    .flatten()
                    .zip(k.iter().flatten())
                    .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
                assert!(
                    diff > 0.0 && diff < bound * scale,
                    "{bending:?}: {diff} vs {scale}"
                );
                diffs.push(diff);
            }
            // Dropping the material part too leaves out more than the geometric part alone.
            assert!(diffs[1] > diffs[0], "{diffs:?}");
        }
    }

    #[test]
    fn damped_stiffness_tangent_is_position_jacobian_on_the_slack_switch() {
        // Strains inside the 1e-3 slack band, where the membrane tangent changes fastest: the
        // damping resultant beta C(eps) eps_dot has a large position derivative beta D.
        let (net, t, r, e) = slack_band_case();
        let v = wobbly_velocities(0.5, 200);
        let beta = 1e-3;
        let force = |e: &ElementCoords| {
            let mut f = [0.0; N_DOF];
            internal_force(&t, &r, &net, e, Some(&v), beta, &mut f, None);
            f
        };
        let mut f0 = [0.0; N_DOF];
        let mut k = [[0.0; N_DOF]; N_DOF];
        let req = TangentRequest {
            stiffness: 1.0,
            damping: 0.0,
        };
        internal_force(
            &t,
            &r,
            &net,
            &e,
            Some(&v),
            beta,
            &mut f0,
            Some((&mut k, req)),
        );
        let kscale = k.iter().flatten().fold(0.0f64, |x, y| x.max(y.abs()));
        let h = 1e-9;
        let mut worst: f64 = 0.0;
        for d in 0..N_DOF {
            let (mut ep, mut em) = (e, e);
            ep[d / 3][d % 3] += h;
            em[d / 3][d % 3] -= h;
            let (fp, fm) = (force(&ep), force(&em));
            for i in 0..N_DOF {
                worst = worst.max(((fp[i] - fm[i]) / (2.0 * h) - k[i][d]).abs());
            }
        }
        // What remains is the dropped strain-rate term, relative size beta |r_x dot| ~ 5e-4.
        assert!(worst <= 2e-3 * kscale, "worst {worst:.3e} of {kscale:.3e}");
    }

    #[test]
    fn damping_tangent_is_velocity_jacobian() {
        let net = NetPlate::kevlar_default();
        let (a, b) = (1.0, 1.0);
        let t = ElementTable::new(a, b);
        let e0 = flat_coords(a, b);
        let r = ElementReference::new(&t, &e0).unwrap();
        let e = perturbed(&e0, 1e-3, 1.002);
        let v = wobbly_velocities(0.1, 100);
        let beta = 1e-3;
        let mut f0 = [0.0; N_DOF];
        let mut c = [[0.0; N_DOF]; N_DOF];
        let req = TangentRequest {
            stiffness: 0.0,
            damping: 1.0,
        };
        internal_force(
            &t,
            &r,
            &net,
            &e,
            Some(&v),
            beta,
            &mut f0,
            Some((&mut c, req)),
        );
        let cscale = c.iter().flatten().fold(0.0f64, |x, y| x.max(y.abs()));
        for d in 0..N_DOF {
            let mut vp = v;
            vp[d / 3][d % 3] += 1e-3;
            let mut fp = [0.0; N_DOF];
            internal_force(&t, &r, &net, &e, Some(&vp), beta, &mut fp, None);
            for i in 0..N_DOF {
                let fd = (fp[i] - f0[i]) / 1e-3;
                assert!((fd - c[i][d]).abs() <= 1e-6 * cscale);
            }
        }
    }

    /// The plant's net law (slack band 1e-3, shear 1e-3, N_b = 5 N/m) on a 1 m element strained
    /// inside the slack band, where the tangent changes fastest.
    fn slack_band_case() -> (NetPlate, ElementTable, ElementReference, ElementCoords) {
        let net = NetPlate::with_regularisation(
            1e-3,
            0.05,
            NetPlate::KEVLAR_E,
            NetPlate::KEVLAR_DENSITY,
            1e-2,
            1e-3,
            1e-3,
            1e-2,
        )
        .unwrap()
        .with_buckling_load(5.0)
        .unwrap();
        let t = ElementTable::new(1.0, 1.0);
        let e0 = flat_coords(1.0, 1.0);
        let r = ElementReference::new(&t, &e0).unwrap();
        (net, t, r, perturbed(&e0, 1e-4, 1.0004))
    }

    /// The force of `e` with velocities `v` and damping `beta` in the given form.
    fn damped_force(
        case: &(NetPlate, ElementTable, ElementReference, ElementCoords),
        e: &ElementCoords,
        v: &ElementCoords,
        beta: f64,
        damping: MembraneDamping,
        tangent: Option<(&mut ElementMatrix, TangentRequest)>,
    ) -> ElementVector {
        let (net, t, r, _) = case;
        let mut f = [0.0; N_DOF];
        with_tangent_pairs(|pairs| {
            element_force(
                t,
                r,
                net,
                e,
                Some(v),
                beta,
                damping,
                &mut f,
                tangent,
                BendingTangent::Exact,
                pairs,
            )
        });
        f
    }

    #[test]
    fn stress_rate_damping_tends_to_the_tangent_form_as_the_step_shrinks() {
        // From e0 moving at v for tau: (N(eps(e0 + tau v)) - N(eps(e0))) / tau is the stress
        // rate C(eps) eps_dot to O(tau); the damping forces of the two forms agree to O(tau).
        let case = slack_band_case();
        let e0 = case.3;
        let v = wobbly_velocities(0.5, 300);
        let beta = 1e-3;
        let start = membrane_resultants(&case.1, &case.2, &case.0, &e0);
        let zero = [[0.0; 3]; N_SHAPE];
        let mut gaps = Vec::new();
        for tau in [1e-7, 1e-8] {
            let mut e = e0;
            for s in 0..N_SHAPE {
                for c in 0..3 {
                    e[s][c] += tau * v[s][c];
                }
            }
            let elastic = damped_force(&case, &e, &zero, 0.0, MembraneDamping::Tangent, None);
            let tangent = damped_force(&case, &e, &v, beta, MembraneDamping::Tangent, None);
            let rate = MembraneDamping::StressRate {
                start: &start,
                elapsed: tau,
            };
            let stress_rate = damped_force(&case, &e, &v, beta, rate, None);
            let (mut gap, mut size) = (0.0f64, 0.0f64);
            for i in 0..N_DOF {
                gap = gap.max((stress_rate[i] - tangent[i]).abs());
                size = size.max((tangent[i] - elastic[i]).abs());
            }
            assert!(size > 0.0);
            gaps.push(gap / size);
        }
        // First order: ten times shorter, about ten times closer.
        assert!(gaps[0] < 1e-2, "{gaps:?}");
        assert!(gaps[1] < 0.2 * gaps[0], "{gaps:?}");
    }

    #[test]
    fn stress_rate_damping_tangent_is_its_position_jacobian() {
        // With the slopes at rest only the membrane's stress-rate damping moves with e: the
        // tangent (stiffness coefficient 1) is the exact Jacobian of the whole force.
        let case = slack_band_case();
        let e = case.3;
        let start = membrane_resultants(&case.1, &case.2, &case.0, &flat_coords(1.0, 1.0));
        let rate = MembraneDamping::StressRate {
            start: &start,
            elapsed: 2.5e-3,
        };
        let rest = [[0.0; 3]; N_SHAPE];
        let beta = 1e-3;
        let mut k = [[0.0; N_DOF]; N_DOF];
        let req = TangentRequest {
            stiffness: 1.0,
            damping: 0.0,
        };
        damped_force(&case, &e, &rest, beta, rate, Some((&mut k, req)));
        let kscale = k.iter().flatten().fold(0.0f64, |x, y| x.max(y.abs()));
        let step = 1e-9;
        let mut worst: f64 = 0.0;
        for d in 0..N_DOF {
            let (mut ep, mut em) = (e, e);
            ep[d / 3][d % 3] += step;
            em[d / 3][d % 3] -= step;
            let fp = damped_force(&case, &ep, &rest, beta, rate, None);
            let fm = damped_force(&case, &em, &rest, beta, rate, None);
            for i in 0..N_DOF {
                worst = worst.max(((fp[i] - fm[i]) / (2.0 * step) - k[i][d]).abs());
            }
        }
        assert!(worst <= 1e-6 * kscale, "worst {worst:.3e} of {kscale:.3e}");
    }

    #[test]
    fn the_net_law_is_monotone_so_the_stress_rate_damping_dissipates() {
        // The stress-rate damping's work at a Gauss point over a step is
        // beta (N(eps1) - N(eps0))·(eps1 - eps0) / elapsed: at least 0 when the law is monotone.
        let (net, ..) = slack_band_case();
        let strain = |i: usize| 3e-3 * wobble(i);
        for k in 0..2000 {
            let a = [strain(6 * k), strain(6 * k + 1), strain(6 * k + 2)];
            let b = [strain(6 * k + 3), strain(6 * k + 4), strain(6 * k + 5)];
            let (na, nb) = (net.membrane(&a).0, net.membrane(&b).0);
            let work: f64 = (0..3).map(|i| (na[i] - nb[i]) * (a[i] - b[i])).sum();
            assert!(work >= 0.0, "{a:?} {b:?}: {work}");
        }
    }
}
