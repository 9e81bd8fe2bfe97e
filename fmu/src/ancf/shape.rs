//! Shape functions of the 4-node, 36-DOF ANCF Kirchhoff plate element and their tables.
//!
//! Dufva and Shabana 2005 (the Kirchhoff element of Dmitrochenko and Pogorelov's family), with the
//! signs corrected in `docs/design/net-physics.md` §1. Each node `k` carries `e_k = [r_k, r_k,x, r_k,y]`;
//! nodes sit at material coordinates (0,0), (a,0), (a,b), (0,b); `xi = x/a`, `eta = y/b`, and
//! `r(x, y) = S(x, y) e` with `S = [S1 I, S2 I, ..., S12 I]`. Shape slot `3 k + j` belongs to node
//! `k`, coordinate `j` (0: position, 1: slope along x, 2: slope along y).
//!
//! The functions are polynomials of degree at most 3 in each of `xi`, `eta`, so they are held in the
//! monomial basis `xi^p eta^q` (p, q <= 3), obtained once by exact interpolation of the closed forms
//! on a 4x4 grid; derivatives are then exact.

/// Number of shape functions (slots) of the element: 4 nodes x 3 nodal vectors.
pub const N_SHAPE: usize = 12;
/// Number of scalar DOFs of the element (12 slots x 3 components).
pub const N_DOF: usize = 36;
/// Number of Gauss points for internal forces (3x3).
pub const N_GAUSS: usize = 9;

/// The closed-form shape functions `S1..S12` at `(xi, eta)` for an element of size `a x b` (m).
pub fn shape_values(xi: f64, eta: f64, a: f64, b: f64) -> [f64; N_SHAPE] {
    let (x, e) = (xi, eta);
    [
        -(x - 1.0) * (e - 1.0) * (2.0 * e * e - e + 2.0 * x * x - x - 1.0),
        -a * x * (x - 1.0).powi(2) * (e - 1.0),
        -b * e * (e - 1.0).powi(2) * (x - 1.0),
        x * (e - 1.0) * (2.0 * x * x - 3.0 * x + 2.0 * e * e - e),
        -a * x * x * (x - 1.0) * (e - 1.0),
        b * x * e * (e - 1.0).powi(2),
        -x * e * (2.0 * x * x - 3.0 * x + 2.0 * e * e - 3.0 * e + 1.0),
        a * x * x * e * (x - 1.0),
        b * x * e * e * (e - 1.0),
        e * (x - 1.0) * (2.0 * x * x - x + 2.0 * e * e - 3.0 * e),
        a * x * e * (x - 1.0).powi(2),
        -b * e * e * (x - 1.0) * (e - 1.0),
    ]
}

/// Shape functions and their derivatives with respect to the material coordinates at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapeSample {
    /// `S_i` (dimensionless for position slots, m for slope slots).
    pub s: [f64; N_SHAPE],
    /// `dS_i/dx` (1/m for position slots).
    pub sx: [f64; N_SHAPE],
    /// `dS_i/dy`.
    pub sy: [f64; N_SHAPE],
    /// `d2S_i/dx2`.
    pub sxx: [f64; N_SHAPE],
    /// `d2S_i/dy2`.
    pub syy: [f64; N_SHAPE],
    /// `d2S_i/dxdy`.
    pub sxy: [f64; N_SHAPE],
}

/// The shape functions of one element size in the monomial basis `xi^p eta^q`.
#[derive(Clone, Debug)]
pub struct ShapePolynomials {
    a: f64,
    b: f64,
    /// `coef[i][p][q]`: coefficient of `xi^p eta^q` in `S_i`.
    coef: [[[f64; 4]; 4]; N_SHAPE],
}

impl ShapePolynomials {
    /// Interpolates the closed forms exactly on the 4x4 grid `{0, 1/3, 2/3, 1}^2`.
    pub fn new(a: f64, b: f64) -> Self {
        let grid: [f64; 4] = [0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0];
        // 1-D Vandermonde inverse (exact interpolation in each direction).
        let v = nalgebra::Matrix4::from_fn(|i, p| grid[i].powi(p as i32));
        let vinv = v.try_inverse().unwrap_or_else(nalgebra::Matrix4::identity);
        let mut coef = [[[0.0; 4]; 4]; N_SHAPE];
        let mut values = [[[0.0; 4]; 4]; N_SHAPE];
        for (i, &xi) in grid.iter().enumerate() {
            for (j, &eta) in grid.iter().enumerate() {
                let s = shape_values(xi, eta, a, b);
                for k in 0..N_SHAPE {
                    values[k][i][j] = s[k];
                }
            }
        }
        // coef = Vinv * values * Vinv^T
        for k in 0..N_SHAPE {
            for p in 0..4 {
                for q in 0..4 {
                    let mut acc = 0.0;
                    for i in 0..4 {
                        for j in 0..4 {
                            acc += vinv[(p, i)] * values[k][i][j] * vinv[(q, j)];
                        }
                    }
                    coef[k][p][q] = acc;
                }
            }
        }
        Self { a, b, coef }
    }

    /// Values and derivatives (with respect to x = a xi, y = b eta) at `(xi, eta)`.
    pub fn sample(&self, xi: f64, eta: f64) -> ShapeSample {
        // powers and their derivatives
        let pw = |t: f64| [1.0, t, t * t, t * t * t];
        let dpw = |t: f64| [0.0, 1.0, 2.0 * t, 3.0 * t * t];
        let ddpw = |t: f64| [0.0, 0.0, 2.0, 6.0 * t];
        let (px, dx, ddx) = (pw(xi), dpw(xi), ddpw(xi));
        let (py, dy, ddy) = (pw(eta), dpw(eta), ddpw(eta));
        let (ia, ib) = (1.0 / self.a, 1.0 / self.b);
        let mut out = ShapeSample {
            s: [0.0; N_SHAPE],
            sx: [0.0; N_SHAPE],
            sy: [0.0; N_SHAPE],
            sxx: [0.0; N_SHAPE],
            syy: [0.0; N_SHAPE],
            sxy: [0.0; N_SHAPE],
        };
        for k in 0..N_SHAPE {
            let c = &self.coef[k];
            let (mut s, mut sx, mut sy, mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
            for p in 0..4 {
                for q in 0..4 {
                    let cpq = c[p][q];
                    s += cpq * px[p] * py[q];
                    sx += cpq * dx[p] * py[q];
                    sy += cpq * px[p] * dy[q];
                    sxx += cpq * ddx[p] * py[q];
                    syy += cpq * px[p] * ddy[q];
                    sxy += cpq * dx[p] * dy[q];
                }
            }
            out.s[k] = s;
            out.sx[k] = sx * ia;
            out.sy[k] = sy * ib;
            out.sxx[k] = sxx * ia * ia;
            out.syy[k] = syy * ib * ib;
            out.sxy[k] = sxy * ia * ib;
        }
        out
    }
}

/// Gauss-Legendre points on [0, 1] and weights summing to 1, for `n` = 1..=4 points.
pub fn gauss_legendre_unit(n: usize) -> Vec<(f64, f64)> {
    let (pts, wts): (Vec<f64>, Vec<f64>) = match n {
        1 => (vec![0.0], vec![2.0]),
        2 => {
            let g = 1.0 / 3f64.sqrt();
            (vec![-g, g], vec![1.0, 1.0])
        }
        3 => {
            let g = (0.6f64).sqrt();
            (vec![-g, 0.0, g], vec![5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0])
        }
        _ => {
            let s = (6.0f64 / 5.0).sqrt();
            let x1 = ((3.0 - 2.0 * s) / 7.0).sqrt();
            let x2 = ((3.0 + 2.0 * s) / 7.0).sqrt();
            let w1 = (18.0 + 30f64.sqrt()) / 36.0;
            let w2 = (18.0 - 30f64.sqrt()) / 36.0;
            (vec![-x2, -x1, x1, x2], vec![w2, w1, w1, w2])
        }
    };
    pts.iter()
        .zip(wts.iter())
        .map(|(&p, &w)| (0.5 * (p + 1.0), 0.5 * w))
        .collect()
}

/// Everything about an element that depends only on its size `a x b`: shape samples at the 3x3
/// Gauss points, their area weights, the unit-density consistent mass matrix (exact, 4x4 Gauss),
/// and the integrals of the shape functions (for body forces and dead pressure).
#[derive(Clone, Debug)]
pub struct ElementTable {
    /// Element size along x (m).
    pub a: f64,
    /// Element size along y (m).
    pub b: f64,
    /// The shape polynomials (for sampling at arbitrary points, e.g. contact).
    pub polynomials: ShapePolynomials,
    /// `(xi, eta)` of the 3x3 Gauss points.
    pub gauss_xi_eta: [(f64, f64); N_GAUSS],
    /// Shape samples at the Gauss points.
    pub gauss: [ShapeSample; N_GAUSS],
    /// Gauss weight times the material area `a b` (m^2).
    pub gauss_area: [f64; N_GAUSS],
    /// `m_ij = ∫ S_i S_j dA` (m^2 times slot units); the element mass matrix is
    /// `rho_A m ⊗ I3`.
    pub unit_mass: [[f64; N_SHAPE]; N_SHAPE],
    /// `∫ S_i dA`.
    pub shape_integrals: [f64; N_SHAPE],
}

impl ElementTable {
    /// Tabulates an element of size `a x b` (m), both positive and finite.
    pub fn new(a: f64, b: f64) -> Self {
        let polynomials = ShapePolynomials::new(a, b);
        let g3 = gauss_legendre_unit(3);
        let mut gauss_xi_eta = [(0.0, 0.0); N_GAUSS];
        let mut gauss_area = [0.0; N_GAUSS];
        let mut gauss = [polynomials.sample(0.0, 0.0); N_GAUSS];
        for (i, &(xi, wi)) in g3.iter().enumerate() {
            for (j, &(eta, wj)) in g3.iter().enumerate() {
                let g = 3 * i + j;
                gauss_xi_eta[g] = (xi, eta);
                gauss_area[g] = wi * wj * a * b;
                gauss[g] = polynomials.sample(xi, eta);
            }
        }
        let g4 = gauss_legendre_unit(4);
        let mut unit_mass = [[0.0; N_SHAPE]; N_SHAPE];
        let mut shape_integrals = [0.0; N_SHAPE];
        for &(xi, wi) in &g4 {
            for &(eta, wj) in &g4 {
                let s = shape_values(xi, eta, a, b);
                let w = wi * wj * a * b;
                for k in 0..N_SHAPE {
                    shape_integrals[k] += w * s[k];
                    for l in 0..N_SHAPE {
                        unit_mass[k][l] += w * s[k] * s[l];
                    }
                }
            }
        }
        Self {
            a,
            b,
            polynomials,
            gauss_xi_eta,
            gauss,
            gauss_area,
            unit_mass,
            shape_integrals,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hermite_conditions_at_the_nodes() {
        let (a, b) = (0.7, 1.3);
        let p = ShapePolynomials::new(a, b);
        let corners = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
        for (node, &(xi, eta)) in corners.iter().enumerate() {
            let s = p.sample(xi, eta);
            for k in 0..N_SHAPE {
                let pos = if k == 3 * node { 1.0 } else { 0.0 };
                let sx = if k == 3 * node + 1 { 1.0 } else { 0.0 };
                let sy = if k == 3 * node + 2 { 1.0 } else { 0.0 };
                assert!((s.s[k] - pos).abs() < 1e-12, "S{} at node {node}", k + 1);
                assert!((s.sx[k] - sx).abs() < 1e-11, "S{},x at node {node}", k + 1);
                assert!((s.sy[k] - sy).abs() < 1e-11, "S{},y at node {node}", k + 1);
            }
        }
    }

    #[test]
    fn polynomial_form_matches_closed_form_and_reproduces_x_y() {
        let (a, b) = (0.9, 0.4);
        let p = ShapePolynomials::new(a, b);
        for &(xi, eta) in &[(0.13, 0.71), (0.5, 0.5), (0.91, 0.07)] {
            let s = p.sample(xi, eta);
            let c = shape_values(xi, eta, a, b);
            for k in 0..N_SHAPE {
                assert!((s.s[k] - c[k]).abs() < 1e-12);
            }
            // partition of unity and exact r = (x, y): nodal positions (0,0),(a,0),(a,b),(0,b),
            // slopes r_x = (1,0), r_y = (0,1).
            let xs = [0.0, a, a, 0.0];
            let ys = [0.0, 0.0, b, b];
            let (mut one, mut x, mut y) = (0.0, 0.0, 0.0);
            for n in 0..4 {
                one += s.s[3 * n];
                x += s.s[3 * n] * xs[n] + s.s[3 * n + 1];
                y += s.s[3 * n] * ys[n] + s.s[3 * n + 2];
            }
            assert!((one - 1.0).abs() < 1e-12);
            assert!((x - xi * a).abs() < 1e-12);
            assert!((y - eta * b).abs() < 1e-12);
        }
    }

    #[test]
    fn exact_mass_coefficients() {
        let (a, b) = (0.8, 1.7);
        let t = ElementTable::new(a, b);
        assert!((t.unit_mass[0][0] - 1727.0 / 12600.0 * a * b).abs() < 1e-14);
        assert!((t.unit_mass[0][1] - 461.0 / 25200.0 * a * a * b).abs() < 1e-14);
        assert!((t.unit_mass[1][1] - a.powi(3) * b / 315.0).abs() < 1e-14);
        let total: f64 = (0..4).map(|n| t.shape_integrals[3 * n]).sum();
        assert!((total - a * b).abs() < 1e-13);
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let (a, b) = (1.1, 0.6);
        let p = ShapePolynomials::new(a, b);
        let (xi, eta, h) = (0.37, 0.61, 1e-6);
        let s = p.sample(xi, eta);
        let sp = p.sample(xi + h, eta);
        let sm = p.sample(xi - h, eta);
        let tp = p.sample(xi, eta + h);
        let tm = p.sample(xi, eta - h);
        for k in 0..N_SHAPE {
            assert!(((sp.s[k] - sm.s[k]) / (2.0 * h * a) - s.sx[k]).abs() < 1e-7);
            assert!(((tp.s[k] - tm.s[k]) / (2.0 * h * b) - s.sy[k]).abs() < 1e-7);
            assert!(((sp.sx[k] - sm.sx[k]) / (2.0 * h * a) - s.sxx[k]).abs() < 1e-6);
            assert!(((tp.sy[k] - tm.sy[k]) / (2.0 * h * b) - s.syy[k]).abs() < 1e-6);
            assert!(((tp.sx[k] - tm.sx[k]) / (2.0 * h * b) - s.sxy[k]).abs() < 1e-6);
        }
    }
}
