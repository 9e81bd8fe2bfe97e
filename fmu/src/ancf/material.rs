//! Plate materials behind one interface: the isotropic Kirchhoff plate and the net's equivalent
//! plate (`docs/design/net-physics.md` §2).
//!
//! Strains are the membrane Green-Lagrange strains `eps = [eps_xx, eps_yy, gamma_xy]`
//! (`gamma_xy = 2 eps_xy`, engineering shear) and curvatures `kappa = [k_xx, k_yy, 2 k_xy]`, both
//! measured from the reference configuration. A material returns the stress resultants
//! `N` (N/m, second Piola-Kirchhoff per unit reference length) and moments `M` (N m/m = N) with
//! their tangents, and the stored energy per unit area (J/m^2).

use super::error::{non_negative, positive, AncfError};

/// A 3x3 matrix in Voigt order (xx, yy, xy).
pub type Voigt3 = [[f64; 3]; 3];

/// The constitutive law of a thin plate (membrane and bending resultants per unit area).
pub trait PlateMaterial: Send + Sync + std::fmt::Debug {
    /// Mass per unit reference area `rho_A` (kg/m^2).
    fn areal_density(&self) -> f64;
    /// Membrane resultants `N` (N/m) and tangent `dN/deps` (N/m) at strain `eps`.
    fn membrane(&self, eps: &[f64; 3]) -> ([f64; 3], Voigt3);
    /// Bending moments `M` (N) and tangent `dM/dkappa` (N m) at curvature `kappa` (1/m).
    fn bending(&self, kappa: &[f64; 3]) -> ([f64; 3], Voigt3);
    /// Membrane energy per unit area (J/m^2), with `dW/deps = N`.
    fn membrane_energy(&self, eps: &[f64; 3]) -> f64;
    /// Bending energy per unit area (J/m^2), with `dW/dkappa = M`.
    fn bending_energy(&self, kappa: &[f64; 3]) -> f64;
    /// The rate of the membrane tangent along a strain rate, `D_ik = Σ_j (∂²N_i/∂eps_j ∂eps_k)
    /// eps_dot_j` (N/m): the position derivative of the Kelvin-Voigt damping resultant
    /// `beta (∂N/∂eps) eps_dot` is `beta D`. Must be symmetric. Zero (the default) for a law
    /// linear in the strain.
    fn membrane_tangent_rate(&self, _eps: &[f64; 3], _eps_dot: &[f64; 3]) -> Voigt3 {
        [[0.0; 3]; 3]
    }
}

fn mat_vec(c: &Voigt3, v: &[f64; 3]) -> [f64; 3] {
    [
        c[0][0] * v[0] + c[0][1] * v[1] + c[0][2] * v[2],
        c[1][0] * v[0] + c[1][1] * v[1] + c[1][2] * v[2],
        c[2][0] * v[0] + c[2][1] * v[1] + c[2][2] * v[2],
    ]
}

fn quad(c: &Voigt3, v: &[f64; 3]) -> f64 {
    let cv = mat_vec(c, v);
    0.5 * (cv[0] * v[0] + cv[1] * v[1] + cv[2] * v[2])
}

/// A homogeneous isotropic Kirchhoff plate: `A = E h/(1-nu^2) C`, `D = E h^3/(12(1-nu^2)) C`,
/// `C = [[1, nu, 0], [nu, 1, 0], [0, 0, (1-nu)/2]]`.
#[derive(Clone, Debug, PartialEq)]
pub struct IsotropicPlate {
    /// Young's modulus (Pa).
    pub youngs_modulus: f64,
    /// Poisson's ratio (-).
    pub poisson_ratio: f64,
    /// Thickness (m).
    pub thickness: f64,
    /// Density (kg/m^3).
    pub density: f64,
    membrane_c: Voigt3,
    bending_c: Voigt3,
}

impl IsotropicPlate {
    /// A plate of modulus `youngs_modulus` (Pa), `poisson_ratio` in [0, 0.5), `thickness` (m),
    /// `density` (kg/m^3).
    pub fn new(
        youngs_modulus: f64,
        poisson_ratio: f64,
        thickness: f64,
        density: f64,
    ) -> Result<Self, AncfError> {
        positive("youngs_modulus", youngs_modulus)?;
        positive("thickness", thickness)?;
        positive("density", density)?;
        if !(poisson_ratio.is_finite() && (0.0..0.5).contains(&poisson_ratio)) {
            return Err(AncfError::invalid(
                "poisson_ratio",
                format!("must be in [0, 0.5), got {poisson_ratio}"),
            ));
        }
        let nu = poisson_ratio;
        let c = [[1.0, nu, 0.0], [nu, 1.0, 0.0], [0.0, 0.0, 0.5 * (1.0 - nu)]];
        let am = youngs_modulus * thickness / (1.0 - nu * nu);
        let dm = youngs_modulus * thickness.powi(3) / (12.0 * (1.0 - nu * nu));
        let scale = |s: f64| c.map(|row| row.map(|v| v * s));
        Ok(Self {
            youngs_modulus,
            poisson_ratio,
            thickness,
            density,
            membrane_c: scale(am),
            bending_c: scale(dm),
        })
    }

    /// Flexural rigidity `D = E h^3 / (12 (1 - nu^2))` (N m).
    pub fn flexural_rigidity(&self) -> f64 {
        self.bending_c[0][0]
    }
}

impl PlateMaterial for IsotropicPlate {
    fn areal_density(&self) -> f64 {
        self.density * self.thickness
    }
    fn membrane(&self, eps: &[f64; 3]) -> ([f64; 3], Voigt3) {
        (mat_vec(&self.membrane_c, eps), self.membrane_c)
    }
    fn bending(&self, kappa: &[f64; 3]) -> ([f64; 3], Voigt3) {
        (mat_vec(&self.bending_c, kappa), self.bending_c)
    }
    fn membrane_energy(&self, eps: &[f64; 3]) -> f64 {
        quad(&self.membrane_c, eps)
    }
    fn bending_energy(&self, kappa: &[f64; 3]) -> f64 {
        quad(&self.bending_c, kappa)
    }
}

/// The net as an equivalent orthotropic plate (square mesh of round threads along the material
/// x and y directions), `docs/design/net-physics.md` §2:
/// `rho_A = 2 rho (pi d^2/4)/s`, `A11 = A22 = E (pi d^2/4)/s`, `A12 = 0`,
/// `A66 = shear_fraction A11` (a square net trellises: regularised), `D11 = D22 = E (pi d^4/64)/s`,
/// `D12 = 0`, `D66 = twist_fraction D11`.
///
/// Threads carry no compression: per thread direction the resultant is
/// `N = A11 (c eps + (1 - c) ramp(eps))` for `eps >= 0`, with `c = compression_fraction`,
/// `delta = smoothing_strain` and the ramp's slope rising as a smoothstep over the band:
/// `ramp' = 3 x^2 - 2 x^3`, `ramp = delta (x^3 - x^4/2)` with `x = eps/delta` for
/// `0 < eps < delta`, `ramp = eps - delta/2` beyond (energy `delta^2 (x^4/4 - x^5/10)`, then
/// `0.15 delta^2 + (eps^2 - delta^2)/2 - delta (eps - delta)/2`). The law is C2: its tangent has
/// no kink at either end of the band, so neither has the Kelvin-Voigt resultant, which is the
/// tangent times the strain rate (docs/design/net-physics.md §2: a kink stalls Newton when many
/// points sit near zero strain). The former quadratic ramp `eps^2/(2 delta)` had one at both
/// ends; the 2 m escape scenario's capture window (8.0-8.5 s) took 1,795 Newton iterations and
/// 352 factorisations with it, 1,736 and 299 with the smoothstep, its tow window (12-13 s) 2,706
/// and 407 against 2,470 and 309 (measured 2026-12-17, 1b52403).
///
/// In compression the threads buckle, so the residual compressive resultant saturates at the
/// buckling load `N_b = buckling_load` (N/m) instead of growing linearly:
/// `N = -N_b tanh(c A11 |eps| / N_b)` for `eps < 0` (slope `c A11` at 0, so the law stays C1;
/// energy `W = N_b^2/(c A11) ln cosh(c A11 eps / N_b)`). `N_b = inf` gives the linear
/// `N = c A11 eps` of a plain regularisation. A thread of diameter `d` and free length `s`
/// buckles at the Euler load `pi^2 E I / s^2` (`I = pi d^4/64`), i.e. per unit width
/// `pi^2 E I / s^3` = 480 N/m for the default Kevlar net ([`NetPlate::euler_buckling_load`]).
#[derive(Clone, Debug, PartialEq)]
pub struct NetPlate {
    /// Thread diameter `d` (m).
    pub thread_diameter: f64,
    /// Mesh spacing `s` (m).
    pub mesh_spacing: f64,
    /// Thread Young's modulus (Pa), Kevlar 49: 124 GPa.
    pub youngs_modulus: f64,
    /// Thread density (kg/m^3), Kevlar 49: 1440.
    pub density: f64,
    /// Residual compressive stiffness as a fraction of `A11` (-).
    pub compression_fraction: f64,
    /// Width of the smoothed tension/compression switch (strain, -).
    pub smoothing_strain: f64,
    /// In-plane shear stiffness `A66 / A11` (-).
    pub shear_fraction: f64,
    /// Twisting stiffness `D66 / D11` (-).
    pub twist_fraction: f64,
    /// Saturation of the compressive resultant, the thread buckling load per unit width `N_b`
    /// (N/m); `f64::INFINITY` (the default) keeps the compressive branch linear.
    pub buckling_load: f64,
    a11: f64,
    d11: f64,
    rho_a: f64,
}

impl NetPlate {
    /// Kevlar 49 Young's modulus (Pa).
    pub const KEVLAR_E: f64 = 124e9;
    /// Kevlar 49 density (kg/m^3).
    pub const KEVLAR_DENSITY: f64 = 1440.0;

    /// A net of `thread_diameter` (m) at `mesh_spacing` (m) made of a fibre of
    /// `youngs_modulus` (Pa) and `density` (kg/m^3), with the default regularisation
    /// (compression 1e-2, smoothing strain 1e-4, shear 1e-2, twist 1e-2).
    ///
    /// The regularisation defaults are a measured trade-off: on the free spinning 2 m pocket
    /// (5 ms steps, rho_inf = 0.8) Newton needs about 19 iterations and 9 factorisations per step
    /// with (1e-3, 1e-5), 6 and 0.7 with (1e-2, 1e-4), 3.7 and 0.2 with (1e-2, 1e-3).
    pub fn new(
        thread_diameter: f64,
        mesh_spacing: f64,
        youngs_modulus: f64,
        density: f64,
    ) -> Result<Self, AncfError> {
        Self::with_regularisation(
            thread_diameter,
            mesh_spacing,
            youngs_modulus,
            density,
            1e-2,
            1e-4,
            1e-2,
            1e-2,
        )
    }

    /// The default net: Kevlar 49, d = 1 mm, s = 50 mm (rho_A = 0.045 kg/m^2, A11 = 1.95e6 N/m,
    /// D11 = 0.12 N m).
    pub fn kevlar_default() -> Self {
        Self::new(1e-3, 50e-3, Self::KEVLAR_E, Self::KEVLAR_DENSITY)
            .expect("the default net parameters are valid")
    }

    /// As [`NetPlate::new`] with every regularisation parameter explicit.
    pub fn with_regularisation(
        thread_diameter: f64,
        mesh_spacing: f64,
        youngs_modulus: f64,
        density: f64,
        compression_fraction: f64,
        smoothing_strain: f64,
        shear_fraction: f64,
        twist_fraction: f64,
    ) -> Result<Self, AncfError> {
        positive("thread_diameter", thread_diameter)?;
        positive("mesh_spacing", mesh_spacing)?;
        positive("youngs_modulus", youngs_modulus)?;
        positive("density", density)?;
        non_negative("compression_fraction", compression_fraction)?;
        if compression_fraction > 1.0 {
            return Err(AncfError::invalid("compression_fraction", "must be <= 1"));
        }
        positive("smoothing_strain", smoothing_strain)?;
        non_negative("shear_fraction", shear_fraction)?;
        non_negative("twist_fraction", twist_fraction)?;
        if thread_diameter > mesh_spacing {
            return Err(AncfError::invalid(
                "thread_diameter",
                "must not exceed mesh_spacing",
            ));
        }
        let area = std::f64::consts::PI * thread_diameter.powi(2) / 4.0;
        let inertia = std::f64::consts::PI * thread_diameter.powi(4) / 64.0;
        Ok(Self {
            thread_diameter,
            mesh_spacing,
            youngs_modulus,
            density,
            compression_fraction,
            smoothing_strain,
            shear_fraction,
            twist_fraction,
            buckling_load: f64::INFINITY,
            a11: youngs_modulus * area / mesh_spacing,
            d11: youngs_modulus * inertia / mesh_spacing,
            rho_a: 2.0 * density * area / mesh_spacing,
        })
    }

    /// The same net with its compressive resultant saturated at the buckling load
    /// `buckling_load` (N/m, > 0; `f64::INFINITY` for the linear compressive branch).
    pub fn with_buckling_load(mut self, buckling_load: f64) -> Result<Self, AncfError> {
        if buckling_load.is_nan() || buckling_load <= 0.0 {
            return Err(AncfError::invalid(
                "buckling_load",
                format!("must be > 0 (N/m), got {buckling_load}"),
            ));
        }
        self.buckling_load = buckling_load;
        Ok(self)
    }

    /// The Euler buckling load per unit width of the threads between two crossings,
    /// `pi^2 E I / s^3` with `I = pi d^4 / 64` (N/m).
    pub fn euler_buckling_load(&self) -> f64 {
        std::f64::consts::PI.powi(2) * self.d11 / (self.mesh_spacing * self.mesh_spacing)
    }

    /// Membrane stiffness per thread direction `A11` (N/m).
    pub fn membrane_stiffness(&self) -> f64 {
        self.a11
    }

    /// Bending stiffness per thread direction `D11` (N m).
    pub fn bending_stiffness(&self) -> f64 {
        self.d11
    }

    /// Membrane wave speed `sqrt(A11 / rho_A) = sqrt(E / 2 rho)` (m/s).
    pub fn wave_speed(&self) -> f64 {
        (self.a11 / self.rho_a).sqrt()
    }

    /// Tension-only thread law: (N/A11, dN/deps / A11, W/A11) at strain `e`.
    #[inline(always)]
    fn thread(&self, e: f64) -> (f64, f64, f64) {
        let (c, d) = (self.compression_fraction, self.smoothing_strain);
        if e <= 0.0 {
            return self.compressed(e);
        }
        let (r, dr, w) = if e < d {
            let x = e / d;
            let (x2, x3) = (x * x, x * x * x);
            (
                d * (x3 - 0.5 * x3 * x),
                3.0 * x2 - 2.0 * x3,
                d * d * x2 * x2 * (0.25 - 0.1 * x),
            )
        } else {
            (
                e - 0.5 * d,
                1.0,
                0.15 * d * d + 0.5 * (e * e - d * d) - 0.5 * d * (e - d),
            )
        };
        (
            c * e + (1.0 - c) * r,
            c + (1.0 - c) * dr,
            0.5 * c * e * e + (1.0 - c) * w,
        )
    }

    /// [`NetPlate::thread`] without the energy: (N/A11, dN/deps / A11) at strain `e` (the
    /// compressive branch's `ln cosh` is left out of the Newton loop).
    #[inline(always)]
    fn thread_force(&self, e: f64) -> (f64, f64) {
        let c = self.compression_fraction;
        if e <= 0.0 {
            if c == 0.0 {
                return (0.0, 0.0);
            }
            if !self.buckling_load.is_finite() {
                return (c * e, c);
            }
            let nb = self.buckling_load / self.a11;
            let t = (c * e / nb).tanh();
            return (nb * t, c * (1.0 - t * t));
        }
        let (n, k, _) = self.thread(e);
        (n, k)
    }

    /// `d^2 N / d eps^2` over A11 at strain `e` (1): `(1 - c) 6 x (1 - x) / delta` on the tension
    /// ramp (`x = e / delta`),
    /// `-2 c^2 t (1 - t^2) / n_b` on the saturating compressive branch (`t = tanh(c e / n_b)`,
    /// `n_b = N_b / A11`), zero where the law is linear.
    #[inline(always)]
    fn thread_curvature(&self, e: f64) -> f64 {
        let (c, d) = (self.compression_fraction, self.smoothing_strain);
        if e > 0.0 {
            return if e < d {
                let x = e / d;
                (1.0 - c) * 6.0 * x * (1.0 - x) / d
            } else {
                0.0
            };
        }
        if c == 0.0 || !self.buckling_load.is_finite() {
            return 0.0;
        }
        let nb = self.buckling_load / self.a11;
        let t = (c * e / nb).tanh();
        -2.0 * c * c * t * (1.0 - t * t) / nb
    }

    /// The compressive branch (`e <= 0`) over A11: `c e` saturated at `-N_b / A11` by a tanh.
    fn compressed(&self, e: f64) -> (f64, f64, f64) {
        let c = self.compression_fraction;
        if c == 0.0 {
            return (0.0, 0.0, 0.0);
        }
        if !self.buckling_load.is_finite() {
            return (c * e, c, 0.5 * c * e * e);
        }
        // nb: the buckling load over A11 (strain); x = c e / nb <= 0.
        let nb = self.buckling_load / self.a11;
        let x = c * e / nb;
        let t = x.tanh();
        // ln cosh x: ln(1 + 2 sinh^2(x/2)) without cancellation for small |x|,
        // |x| + ln(1 + exp(-2|x|)) - ln 2 without overflow for large |x|.
        let ax = x.abs();
        let lncosh = if ax < 1.0 {
            (2.0 * (0.5 * ax).sinh().powi(2)).ln_1p()
        } else {
            ax + (-2.0 * ax).exp().ln_1p() - std::f64::consts::LN_2
        };
        (nb * t, c * (1.0 - t * t), nb * nb / c * lncosh)
    }
}

impl PlateMaterial for NetPlate {
    fn areal_density(&self) -> f64 {
        self.rho_a
    }
    #[inline(always)]
    fn membrane(&self, eps: &[f64; 3]) -> ([f64; 3], Voigt3) {
        let (n1, k1) = self.thread_force(eps[0]);
        let (n2, k2) = self.thread_force(eps[1]);
        let a66 = self.shear_fraction * self.a11;
        (
            [self.a11 * n1, self.a11 * n2, a66 * eps[2]],
            [
                [self.a11 * k1, 0.0, 0.0],
                [0.0, self.a11 * k2, 0.0],
                [0.0, 0.0, a66],
            ],
        )
    }
    #[inline(always)]
    fn bending(&self, kappa: &[f64; 3]) -> ([f64; 3], Voigt3) {
        let d66 = self.twist_fraction * self.d11;
        (
            [self.d11 * kappa[0], self.d11 * kappa[1], d66 * kappa[2]],
            [[self.d11, 0.0, 0.0], [0.0, self.d11, 0.0], [0.0, 0.0, d66]],
        )
    }
    fn membrane_energy(&self, eps: &[f64; 3]) -> f64 {
        let (_, _, w1) = self.thread(eps[0]);
        let (_, _, w2) = self.thread(eps[1]);
        self.a11 * (w1 + w2) + 0.5 * self.shear_fraction * self.a11 * eps[2] * eps[2]
    }
    fn bending_energy(&self, kappa: &[f64; 3]) -> f64 {
        0.5 * self.d11 * (kappa[0] * kappa[0] + kappa[1] * kappa[1])
            + 0.5 * self.twist_fraction * self.d11 * kappa[2] * kappa[2]
    }
    #[inline(always)]
    fn membrane_tangent_rate(&self, eps: &[f64; 3], eps_dot: &[f64; 3]) -> Voigt3 {
        // Each thread direction is its own law N_i(eps_i): D is diagonal.
        let mut d = [[0.0; 3]; 3];
        d[0][0] = self.a11 * self.thread_curvature(eps[0]) * eps_dot[0];
        d[1][1] = self.a11 * self.thread_curvature(eps[1]) * eps_dot[1];
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_net_matches_the_design_figures() {
        let n = NetPlate::kevlar_default();
        assert!((n.areal_density() - 0.045).abs() < 5e-4);
        assert!((n.membrane_stiffness() - 1.948e6).abs() < 1e4);
        assert!((n.bending_stiffness() - 0.1217).abs() < 1e-3);
        let c = (124e9f64 / (2.0 * 1440.0)).sqrt();
        assert!((n.wave_speed() - c).abs() < 1e-9 * c);
        assert!((n.wave_speed() - 6562.0).abs() < 5.0);
    }

    #[test]
    fn resultants_are_energy_gradients_and_tangents_their_jacobians() {
        let net = NetPlate::kevlar_default();
        let plate = IsotropicPlate::new(70e9, 0.3, 1e-3, 2700.0).unwrap();
        let mats: [&dyn PlateMaterial; 2] = [&net, &plate];
        for m in mats {
            for eps in [
                [2e-3, -1e-3, 4e-4],
                [4e-6, 7e-6, -1e-4],
                [-3e-3, 2e-5, 1e-3],
            ] {
                let (n, c) = m.membrane(&eps);
                for i in 0..3 {
                    let h = 1e-9;
                    let (mut p, mut q) = (eps, eps);
                    p[i] += h;
                    q[i] -= h;
                    let dw = (m.membrane_energy(&p) - m.membrane_energy(&q)) / (2.0 * h);
                    assert!((dw - n[i]).abs() <= 1e-6 * (1.0 + n[i].abs()) * 1e2);
                    let (np, _) = m.membrane(&p);
                    let (nq, _) = m.membrane(&q);
                    for j in 0..3 {
                        let fd = (np[j] - nq[j]) / (2.0 * h);
                        assert!((fd - c[j][i]).abs() <= 1e-4 * (1.0 + c[j][i].abs()));
                    }
                }
            }
        }
    }

    #[test]
    fn the_force_only_law_is_the_full_law_without_its_energy() {
        for nb in [5.0, f64::INFINITY] {
            let net = NetPlate::kevlar_default().with_buckling_load(nb).unwrap();
            for k in -40..=40 {
                let e = 1e-4 * f64::from(k) * (1.0 + 0.37 * f64::from(k).abs());
                let (n, dn, _) = net.thread(e);
                assert_eq!(net.thread_force(e), (n, dn), "strain {e}, N_b {nb}");
            }
        }
    }

    #[test]
    fn the_tension_switch_is_c2_with_the_smoothstep_closed_form() {
        let net = NetPlate::kevlar_default();
        let (c, d) = (net.compression_fraction, net.smoothing_strain);
        // Mid-band: ramp(delta/2) = delta (1/8 - 1/32), ramp' = 1/2, ramp'' = 1.5/delta.
        let (n, k, _) = net.thread(0.5 * d);
        assert!((n - (c * 0.5 * d + (1.0 - c) * 3.0 * d / 32.0)).abs() < 1e-15 * d);
        assert!((k - (c + (1.0 - c) * 0.5)).abs() < 1e-14);
        assert!((net.thread_curvature(0.5 * d) - (1.0 - c) * 1.5 / d).abs() < 1e-9 / d);
        // Value, slope and curvature are continuous across both ends of the band (the former
        // quadratic ramp's curvature jumped by (1 - c)/delta at each).
        for e in [0.0, d] {
            let h = 1e-9 * d;
            let (lo, hi) = (net.thread(e - h), net.thread(e + h));
            assert!((lo.0 - hi.0).abs() < 1e-8 * d, "force at {e}");
            assert!((lo.1 - hi.1).abs() < 1e-7, "slope at {e}");
            let (clo, chi) = (net.thread_curvature(e - h), net.thread_curvature(e + h));
            assert!(
                (clo - chi).abs() < 1e-5 * (1.0 - c) / d,
                "curvature at {e}: {clo} / {chi}"
            );
        }
        // Beyond the band the ramp is the shifted line eps - delta/2, its energy continuous.
        let (n2, k2, w2) = net.thread(3.0 * d);
        assert!((n2 - (c * 3.0 * d + (1.0 - c) * 2.5 * d)).abs() < 1e-15);
        assert_eq!(k2, 1.0);
        let (_, _, w_in) = net.thread(d * (1.0 - 1e-12));
        let (_, _, w_out) = net.thread(d);
        assert!((w_in - w_out).abs() < 1e-9 * w_out);
        assert!(w2 > w_out);
    }

    #[test]
    fn threads_carry_no_compression() {
        let net = NetPlate::kevlar_default();
        let (nt, _) = net.membrane(&[1e-3, 0.0, 0.0]);
        let (nc, kc) = net.membrane(&[-1e-3, 0.0, 0.0]);
        assert!(nt[0] > 0.94 * net.membrane_stiffness() * 1e-3);
        assert!(nc[0] < 0.0 && nc[0].abs() <= 1.1 * net.compression_fraction * nt[0]);
        assert!(kc[0][0] <= 1.001 * net.compression_fraction * net.membrane_stiffness());
    }

    #[test]
    fn saturated_compression_is_the_energy_gradient_with_its_exact_tangent() {
        let net = NetPlate::kevlar_default().with_buckling_load(5.0).unwrap();
        let c_a11 = net.compression_fraction * net.membrane_stiffness();
        // Linear (c A11 |eps| << N_b), knee (~ N_b), saturated (>> N_b), deep (ln cosh asymptote).
        for e in [-1e-6, -2.6e-4, -1e-3, -0.3] {
            // ln cosh energy against the quadrature of the closed-form N (Simpson, 2e5 panels).
            let f = |t: f64| -5.0 * (c_a11 * t.abs() / 5.0).tanh();
            let m = 200_000;
            let hs = e / m as f64;
            let simpson: f64 = (0..=m)
                .map(|i| {
                    let w = if i == 0 || i == m {
                        1.0
                    } else if i % 2 == 1 {
                        4.0
                    } else {
                        2.0
                    };
                    w * f(i as f64 * hs)
                })
                .sum::<f64>()
                * hs
                / 3.0;
            let w = net.membrane_energy(&[e, 0.0, 0.0]);
            assert!(
                (w - simpson).abs() <= 1e-9 * simpson.abs(),
                "{e}: W {w} vs {simpson}"
            );
            let eps = [e, 0.5 * e, 0.0];
            let (n, k) = net.membrane(&eps);
            // Closed form N = -N_b tanh(c A11 |eps| / N_b).
            let closed = -5.0 * (c_a11 * e.abs() / 5.0).tanh();
            assert!(
                (n[0] - closed).abs() <= 1e-12 * 5.0,
                "{e}: {} vs {closed}",
                n[0]
            );
            assert!(n[0] >= -5.0 && n[1] >= -5.0);
            for i in 0..2 {
                let h = 1e-7 * e.abs();
                let (mut p, mut q) = (eps, eps);
                p[i] += h;
                q[i] -= h;
                let dw = (net.membrane_energy(&p) - net.membrane_energy(&q)) / (2.0 * h);
                assert!(
                    (dw - n[i]).abs() <= 1e-6 * (1.0 + n[i].abs()),
                    "{e}: {dw} vs {}",
                    n[i]
                );
                let fd = (net.membrane(&p).0[i] - net.membrane(&q).0[i]) / (2.0 * h);
                assert!(
                    (fd - k[i][i]).abs() <= 1e-5 * c_a11,
                    "{e}: {fd} vs {}",
                    k[i][i]
                );
            }
        }
        // C1 at zero: the slope c A11 from both sides, and the unsaturated law for small strain.
        let (_, k0) = net.membrane(&[-1e-12, 1e-12, 0.0]);
        assert!((k0[0][0] - c_a11).abs() <= 1e-9 * c_a11);
        assert!((k0[1][1] - c_a11).abs() <= 1e-3 * c_a11);
        // Energy: W = N_b^2/(c A11) ln cosh(c A11 eps/N_b) -> N_b |eps| - N_b^2 ln2/(c A11) deep.
        let deep = net.membrane_energy(&[-0.3, 0.0, 0.0]);
        let asym = 5.0 * 0.3 - 25.0 * std::f64::consts::LN_2 / c_a11;
        assert!((deep - asym).abs() <= 1e-9 * asym, "{deep} vs {asym}");
        // The Euler load pi^2 E I / s^3 of the default net.
        let ei = NetPlate::KEVLAR_E * std::f64::consts::PI * 1e-12 / 64.0;
        let pe = std::f64::consts::PI.powi(2) * ei / 0.05f64.powi(3);
        assert!((net.euler_buckling_load() - pe).abs() <= 1e-9 * pe);
    }

    #[test]
    fn tangent_rate_is_the_strain_derivative_of_the_tangent() {
        for net in [
            NetPlate::kevlar_default(),
            NetPlate::kevlar_default().with_buckling_load(5.0).unwrap(),
        ] {
            let rate = [0.3, -0.2, 0.1];
            // Ramp, knee of the saturating branch, linear part, deep compression.
            for eps in [[4e-4, 2e-4, 1e-4], [-3e-4, -1e-4, 0.0], [2e-3, -2e-5, 0.0]] {
                let d = net.membrane_tangent_rate(&eps, &rate);
                for k in 0..3 {
                    let h = 1e-9;
                    let (mut p, mut q) = (eps, eps);
                    p[k] += h;
                    q[k] -= h;
                    let (_, cp) = net.membrane(&p);
                    let (_, cq) = net.membrane(&q);
                    for i in 0..3 {
                        let fd: f64 = (0..3)
                            .map(|j| (cp[i][j] - cq[i][j]) / (2.0 * h) * rate[j])
                            .sum();
                        let tol = 1e-5 * net.membrane_stiffness() / net.smoothing_strain;
                        assert!(
                            (fd - d[i][k]).abs() <= tol,
                            "{eps:?} {i}{k}: {fd} vs {}",
                            d[i][k]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn bad_parameters_are_named() {
        match NetPlate::kevlar_default().with_buckling_load(-1.0) {
            Err(AncfError::InvalidParameter { name, .. }) => assert_eq!(name, "buckling_load"),
            other => panic!("expected an error, got {other:?}"),
        }
        match IsotropicPlate::new(70e9, 0.6, 1e-3, 2700.0) {
            Err(AncfError::InvalidParameter { name, .. }) => assert_eq!(name, "poisson_ratio"),
            other => panic!("expected an error, got {other:?}"),
        }
        match NetPlate::new(1e-3, f64::NAN, 1e9, 1e3) {
            Err(AncfError::InvalidParameter { name, .. }) => assert_eq!(name, "mesh_spacing"),
            other => panic!("expected an error, got {other:?}"),
        }
    }
}
