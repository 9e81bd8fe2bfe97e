//! Normal contact law: the nonlinear spring-damper `F_n = K_c δⁿ + C_c δ̇`, `n = 3/2`.
//!
//! The seed paper calls this its "Hertz" contact (its text lost the square root; see
//! `docs/design/net-physics.md` §5). The damping coefficient is hysteretic,
//! `C_c = χ δⁿ`, so the force starts and ends at zero, and `χ` follows one of three published
//! laws chosen by [`DampingLaw`]; each law maps the coefficient of restitution `e` and the
//! normal approach speed at first contact `v0` to `χ`:
//!
//! | law | `χ` | valid for |
//! | --- | --- | --- |
//! | Hunt-Crossley (1975) | `3 K (1 - e) / (2 v0)` | `e ≥ 0.8` (under-damps below) |
//! | Lankarani-Nikravesh (1990) | `3 K (1 - e²) / (4 v0)` | `e ≥ 0.85` (under-damps below) |
//! | Flores et al. (2011) | `8 K (1 - e) / (5 e v0)` | `e ≥ 0.6` (over-damps below: 0.94 e at e = 0.5) |
//! | Gonthier et al. (2004) | `K (1 - e²) / (e v0)` | `0.2 ≤ e ≤ 0.95`: the default, as `e` = 0.5 |
//!
//! The ranges are where the rebound speed of a single impact comes out within 5 % of `e v0`
//! (measured by the tests below; the laws are first-order expansions in `1 - e`, which is why
//! the first two fail at low `e`).
//!
//! The force never pulls: when `K δⁿ + χ δⁿ δ̇ < 0` (fast separation) it is clamped to zero.
//!
//! The material (Hertz) stiffness of two elastic spheres, `K = (4/3) E* sqrt(R*)`, is
//! [`hertz_stiffness`]; for a net of 1 mm threads it is meaningless (about 5e10 N/m^1.5 with
//! Kevlar's bulk modulus), so the contact stiffness is an explicit parameter whose default,
//! [`DEFAULT_CONTACT_STIFFNESS`], gives about 3 mm of penetration at 1 kN.

use super::ContactError;

/// Exponent of the penetration in the normal law (Hertz, point contact of curved bodies).
pub const HERTZ_EXPONENT: f64 = 1.5;

/// Default contact stiffness `K_c` (N/m^1.5): 1 kN at 3 mm of penetration,
/// `K_c = 1000 / 0.003^1.5 ≈ 6.09e6`. A net parameter, not a material value.
pub const DEFAULT_CONTACT_STIFFNESS: f64 = 6.085_806_194_501_846e6;

/// Default coefficient of restitution `e` (dimensionless).
pub const DEFAULT_RESTITUTION: f64 = 0.5;

/// Default floor on the approach speed `v0` (m/s) used in `χ`: a point that comes to rest on
/// the target (resting contact, `v0 → 0`) would otherwise get an infinite damping coefficient.
pub const DEFAULT_MIN_APPROACH_SPEED: f64 = 1e-3;

/// How the hysteretic damping coefficient `χ` follows from the restitution `e` and the
/// approach speed `v0`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum DampingLaw {
    /// Hunt and Crossley 1975: `χ = 3 K (1 - e) / (2 v0)`.
    HuntCrossley,
    /// Lankarani and Nikravesh 1990 (the seed's form): `χ = 3 K (1 - e²) / (4 v0)`.
    LankaraniNikravesh,
    /// Flores, Machado, Silva and Martins 2011: `χ = 8 K (1 - e) / (5 e v0)`.
    Flores,
    /// Gonthier, McPhee, Lange and Piedbœuf 2004 (*Multibody Syst. Dyn.* 11, 209-233):
    /// `χ = K (1 - e²) / (e v0)`; valid over the whole usual range of `e`.
    #[default]
    Gonthier,
}

/// Normal force and its partial derivatives at one contact point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalForce {
    /// Normal force magnitude `F_n` (N), pushing the bodies apart, never negative.
    pub force: f64,
    /// `∂F_n/∂δ` (N/m).
    pub d_penetration: f64,
    /// `∂F_n/∂δ̇` (N s/m).
    pub d_penetration_rate: f64,
}

/// Parameters of the normal contact law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalLaw {
    /// Contact stiffness `K_c` (N/m^1.5).
    pub stiffness: f64,
    /// Coefficient of restitution `e` (dimensionless, in (0, 1]).
    pub restitution: f64,
    /// Damping law mapping `e` and `v0` to `χ`.
    pub damping: DampingLaw,
    /// Floor on the approach speed `v0` (m/s) used in `χ`.
    pub min_approach_speed: f64,
}

impl Default for NormalLaw {
    fn default() -> Self {
        Self {
            stiffness: DEFAULT_CONTACT_STIFFNESS,
            restitution: DEFAULT_RESTITUTION,
            damping: DampingLaw::default(),
            min_approach_speed: DEFAULT_MIN_APPROACH_SPEED,
        }
    }
}

impl NormalLaw {
    /// Checks the parameters; the error names the offending one and why.
    pub fn validate(&self) -> Result<(), ContactError> {
        if !(self.stiffness.is_finite() && self.stiffness > 0.0) {
            return Err(ContactError::invalid(
                "contact.stiffness",
                format!("must be finite and > 0 N/m^1.5, got {}", self.stiffness),
            ));
        }
        if !(self.restitution > 0.0 && self.restitution <= 1.0) {
            return Err(ContactError::invalid(
                "contact.restitution",
                format!("must lie in (0, 1], got {}", self.restitution),
            ));
        }
        if !(self.min_approach_speed.is_finite() && self.min_approach_speed > 0.0) {
            return Err(ContactError::invalid(
                "contact.min_approach_speed",
                format!(
                    "must be finite and > 0 m/s, got {}",
                    self.min_approach_speed
                ),
            ));
        }
        Ok(())
    }

    /// Hysteretic damping factor `χ` (N s/m^2.5) for approach speed `v0` (m/s) at first
    /// contact; `C_c = χ δⁿ`. `v0` is floored at [`NormalLaw::min_approach_speed`].
    pub fn hysteresis_factor(&self, approach_speed: f64) -> f64 {
        let v0 = approach_speed.abs().max(self.min_approach_speed);
        let (k, e) = (self.stiffness, self.restitution);
        match self.damping {
            DampingLaw::HuntCrossley => 1.5 * k * (1.0 - e) / v0,
            DampingLaw::LankaraniNikravesh => 0.75 * k * (1.0 - e * e) / v0,
            DampingLaw::Flores => 1.6 * k * (1.0 - e) / (e * v0),
            DampingLaw::Gonthier => k * (1.0 - e * e) / (e * v0),
        }
    }

    /// Normal force `F_n = max(0, K δ^1.5 + χ δ^1.5 δ̇)` for penetration `δ` (m, > 0 when the
    /// bodies overlap), penetration rate `δ̇` (m/s, > 0 while approaching) and approach speed
    /// at first contact `v0` (m/s). Zero with zero derivatives when `δ ≤ 0`.
    pub fn force(
        &self,
        penetration: f64,
        penetration_rate: f64,
        approach_speed: f64,
    ) -> NormalForce {
        if penetration <= 0.0 {
            return NormalForce {
                force: 0.0,
                d_penetration: 0.0,
                d_penetration_rate: 0.0,
            };
        }
        let chi = self.hysteresis_factor(approach_speed);
        let sqrt_d = penetration.sqrt();
        let d15 = penetration * sqrt_d;
        let force = d15 * (self.stiffness + chi * penetration_rate);
        if force <= 0.0 {
            return NormalForce {
                force: 0.0,
                d_penetration: 0.0,
                d_penetration_rate: 0.0,
            };
        }
        NormalForce {
            force,
            d_penetration: 1.5 * sqrt_d * (self.stiffness + chi * penetration_rate),
            d_penetration_rate: chi * d15,
        }
    }
}

/// Effective modulus `E*` (Pa) of two elastic bodies: `1/E* = (1-ν1²)/E1 + (1-ν2²)/E2`.
pub fn effective_modulus(
    youngs_1: f64,
    poisson_1: f64,
    youngs_2: f64,
    poisson_2: f64,
) -> Result<f64, ContactError> {
    for (name, e) in [
        ("youngs_modulus_1", youngs_1),
        ("youngs_modulus_2", youngs_2),
    ] {
        if !(e.is_finite() && e > 0.0) {
            return Err(ContactError::invalid(
                name,
                format!("must be finite and > 0 Pa, got {e}"),
            ));
        }
    }
    for (name, nu) in [
        ("poisson_ratio_1", poisson_1),
        ("poisson_ratio_2", poisson_2),
    ] {
        if !(nu > -1.0 && nu < 0.5) {
            return Err(ContactError::invalid(
                name,
                format!("must lie in (-1, 0.5), got {nu}"),
            ));
        }
    }
    Ok(1.0 / ((1.0 - poisson_1 * poisson_1) / youngs_1 + (1.0 - poisson_2 * poisson_2) / youngs_2))
}

/// Hertz stiffness `K = (4/3) E* sqrt(R*)` (N/m^1.5) of two spheres (Johnson, *Contact
/// Mechanics*, eq. 4.22), `1/R* = 1/R1 + 1/R2`; pass `f64::INFINITY` as a radius for a flat
/// body (a half-space).
pub fn hertz_stiffness(
    effective_modulus: f64,
    radius_1: f64,
    radius_2: f64,
) -> Result<f64, ContactError> {
    if !(effective_modulus.is_finite() && effective_modulus > 0.0) {
        return Err(ContactError::invalid(
            "effective_modulus",
            format!("must be finite and > 0 Pa, got {effective_modulus}"),
        ));
    }
    for (name, r) in [("radius_1", radius_1), ("radius_2", radius_2)] {
        if r.is_nan() || r <= 0.0 {
            return Err(ContactError::invalid(
                name,
                format!("must be > 0 m (or infinite), got {r}"),
            ));
        }
    }
    let inv = 1.0 / radius_1 + 1.0 / radius_2;
    if inv <= 0.0 {
        return Err(ContactError::invalid(
            "radius_1",
            "both bodies flat: no point contact".to_string(),
        ));
    }
    Ok(4.0 / 3.0 * effective_modulus * (1.0 / inv).sqrt())
}

/// Closed form of a Hertz impact with no damping (`F = K δ^1.5`) of mass `m` (kg) at speed
/// `v0` (m/s): returns `(δ_max, F_max, duration)` in (m, N, s), with
/// `δ_max = (5 m v0² / (4 K))^(2/5)` (energy balance), `F_max = K δ_max^1.5`, and duration
/// `t_c = 2 (δ_max / v0) ∫₀¹ dx / sqrt(1 - x^(5/2)) = 0.8 B(2/5, 1/2) δ_max / v0
/// = 2.94328 δ_max / v0` (Johnson, *Contact Mechanics*, eq. 11.24: `2.94 δ_max / v0`).
///
/// The factor 3.2145 sometimes quoted (and in the issue tracker) is not this integral: the
/// tests integrate the impact numerically and find 2.9433.
pub fn hertz_impact(stiffness: f64, mass: f64, speed: f64) -> (f64, f64, f64) {
    let d_max = (5.0 * mass * speed * speed / (4.0 * stiffness)).powf(0.4);
    (
        d_max,
        stiffness * d_max.powf(1.5),
        HERTZ_DURATION_FACTOR * d_max / speed,
    )
}

/// `0.8 B(2/5, 1/2) = 0.8 Γ(2/5) Γ(1/2) / Γ(9/10)`: Hertz impact duration in units of
/// `δ_max / v0`.
pub const HERTZ_DURATION_FACTOR: f64 = 2.943_275_184_324_705;

#[cfg(test)]
mod tests {
    use super::*;

    /// Integrates the 1-DOF impact `m ẍ = -F_n(x, ẋ)` (x = penetration) with RK4 and returns
    /// the rebound speed over the impact speed, the peak force and the contact duration.
    fn impact(law: &NormalLaw, m: f64, v0: f64) -> (f64, f64, f64) {
        let (d_max, _, t_c) = hertz_impact(law.stiffness, m, v0);
        let h = t_c / 20000.0;
        let acc = |x: f64, v: f64| -law.force(x, v, v0).force / m;
        let (mut x, mut v, mut t, mut f_max) = (0.0_f64, v0, 0.0, 0.0_f64);
        loop {
            let (k1x, k1v) = (v, acc(x, v));
            let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
            let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
            let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
            x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            t += h;
            f_max = f_max.max(law.force(x, v, v0).force);
            if x <= 0.0 || t > 10.0 * t_c {
                break;
            }
            assert!(x < 10.0 * d_max);
        }
        (-v / v0, f_max, t)
    }

    #[test]
    fn undamped_impact_matches_hertz_closed_form() {
        let law = NormalLaw {
            restitution: 1.0,
            ..NormalLaw::default()
        };
        let (m, v0) = (2.0, 0.8);
        let (_, f_max, t_c) = hertz_impact(law.stiffness, m, v0);
        let (e, f, t) = impact(&law, m, v0);
        assert!((e - 1.0).abs() < 1e-6, "e = {e}");
        assert!((f / f_max - 1.0).abs() < 1e-4, "F_max {f} vs {f_max}");
        assert!((t / t_c - 1.0).abs() < 1e-3, "duration {t} vs {t_c}");
    }

    #[test]
    fn each_damping_law_gives_its_restitution_in_its_valid_range() {
        let cases = [
            (DampingLaw::HuntCrossley, [0.8, 0.9, 0.98]),
            (DampingLaw::LankaraniNikravesh, [0.85, 0.9, 0.98]),
            (DampingLaw::Flores, [0.6, 0.8, 0.98]),
            (DampingLaw::Gonthier, [0.2, 0.5, 0.95]),
        ];
        for (damping, es) in cases {
            for e_set in es {
                let law = NormalLaw {
                    restitution: e_set,
                    damping,
                    ..NormalLaw::default()
                };
                let (e, _, _) = impact(&law, 1.0, 1.0);
                assert!(
                    (e / e_set - 1.0).abs() < 0.05,
                    "{damping:?}: e {e} vs set {e_set}"
                );
            }
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let law = NormalLaw::default();
        let (d, dd, v0) = (2.5e-3, 0.3, 0.7);
        let f = law.force(d, dd, v0);
        let h = 1e-8;
        let fd_d = (law.force(d + h, dd, v0).force - law.force(d - h, dd, v0).force) / (2.0 * h);
        let hv = 1e-6;
        let fd_v = (law.force(d, dd + hv, v0).force - law.force(d, dd - hv, v0).force) / (2.0 * hv);
        assert!((f.d_penetration / fd_d - 1.0).abs() < 1e-6);
        assert!((f.d_penetration_rate / fd_v - 1.0).abs() < 1e-6);
    }

    #[test]
    fn no_force_when_separated_or_separating_fast() {
        let law = NormalLaw::default();
        assert_eq!(law.force(-1e-3, 1.0, 1.0).force, 0.0);
        assert_eq!(law.force(0.0, 1.0, 1.0).force, 0.0);
        // χ δ̇ < -K: the damper would pull; the law clamps to zero.
        let v0 = 1.0;
        let chi = law.hysteresis_factor(v0);
        let f = law.force(1e-3, -2.0 * law.stiffness / chi, v0);
        assert_eq!(f.force, 0.0);
        assert_eq!(f.d_penetration, 0.0);
    }

    #[test]
    fn default_stiffness_gives_three_mm_at_one_kilonewton() {
        let law = NormalLaw::default();
        let f = law.force(3e-3, 0.0, 1.0).force;
        assert!((f - 1000.0).abs() < 1e-6, "F = {f}");
    }

    #[test]
    fn hertz_stiffness_of_kevlar_on_steel_sphere() {
        // Steel ball R = 2.13 m on a Kevlar half-space (bulk E, nu 0.36): K = 4/3 E* sqrt(R).
        let e_star = effective_modulus(124e9, 0.36, 200e9, 0.3).unwrap();
        let expected_e = 1.0 / ((1.0 - 0.36 * 0.36) / 124e9 + (1.0 - 0.09) / 200e9);
        assert!((e_star / expected_e - 1.0).abs() < 1e-14);
        let k = hertz_stiffness(e_star, 2.13, f64::INFINITY).unwrap();
        assert!((k / (4.0 / 3.0 * expected_e * 2.13_f64.sqrt()) - 1.0).abs() < 1e-14);
        // The order of magnitude of docs/design/net-physics.md §5: about 5e10..2e11 N/m^1.5.
        assert!(k > 5e10 && k < 2e11, "K = {k}");
        assert!(hertz_stiffness(e_star, -1.0, 1.0).is_err());
        assert!(effective_modulus(f64::NAN, 0.3, 1.0, 0.3).is_err());
        assert!(NormalLaw {
            restitution: 0.0,
            ..NormalLaw::default()
        }
        .validate()
        .is_err());
    }
}
