//! The signed power sig^a(x) = |x|^a sign(x) and the boundary-layer saturation, element-wise.
//!
//! These are the nonlinearities of the fast terminal sliding surface, its reaching law and the
//! fixed-time observer (`controller/docs/controller.md`, `docs/design/control.md`).

use nalgebra::Vector3;

/// sig^a(x) = |x|^a sign(x) for a scalar; sig^a(0) = 0 for every a > 0.
#[inline]
pub fn sig(x: f64, a: f64) -> f64 {
    if x == 0.0 {
        0.0
    } else {
        x.abs().powf(a).copysign(x)
    }
}

/// sig^a applied to each element of a 3-vector.
#[inline]
pub fn sig3(x: &Vector3<f64>, a: f64) -> Vector3<f64> {
    x.map(|xi| sig(xi, a))
}

/// sign(x) with sign(0) = 0 (the a = 0 limit of sig^a).
#[inline]
pub fn sign0(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Boundary-layer saturation sat(x) = x for |x| <= 1, sign(x) otherwise.
#[inline]
pub fn sat(x: f64) -> f64 {
    x.clamp(-1.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sig_is_odd_and_matches_power() {
        for &(x, a) in &[(0.3, 11.0 / 5.0), (2.0, 11.0 / 19.0), (1e-8, 0.99)] {
            assert!((sig(x, a) - f64::powf(x, a)).abs() <= 1e-15 * f64::powf(x, a).max(1.0));
            assert_eq!(sig(-x, a), -sig(x, a));
        }
        assert_eq!(sig(0.0, 0.5), 0.0);
        assert_eq!(sign0(0.0), 0.0);
        assert_eq!(sat(3.0), 1.0);
        assert_eq!(sat(-0.25), -0.25);
    }
}
