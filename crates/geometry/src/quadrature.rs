//! Gauss-Legendre quadrature with an a-priori error rule, for integrals over `b` of the
//! norm of a vector polynomial of degree at most two, `|P(b)| = |C + b B + b^2 A|`.
//!
//! **The rule.** On an interval with midpoint `m` and half-width `h`, write
//! `P(m + h s) = P_m + s u + s^2 v` (`u = h P'(m)`, `v = h^2 A`) and
//! `r_u = |u| / |P_m|`, `r_v = |v| / |P_m|`. For complex `s` with `|s| <= sigma`,
//! `q(s) = P . P` (bilinear) satisfies `|q(s) / |P_m|^2 - 1| <= (1 + sigma r_u + sigma^2 r_v)^2 - 1`,
//! so `sqrt(q)` is analytic and `|sqrt(q)| <= 1.3 |P_m|` wherever `sigma r_u + sigma^2 r_v <= 0.3`.
//! That disc holds the Bernstein ellipse `E_rho` with `(rho + 1/rho) / 2 = sigma`, and the
//! `n`-point Gauss-Legendre error is then at most `(64/15) 1.3 rho^(-2n) / (rho^2 - 1)`
//! times `h |P_m|`, while the integral is at least `0.7 * 2 h |P_m|` (as
//! `|P| >= (1 - r_u - r_v) |P_m| >= 0.7 |P_m|` on the real interval). The smallest `n` of [`NODES`] whose bound is below
//! `REL_TOL = 1e-15` is used; where none is (`rho` too small: `P` nearly vanishes near the
//! interval, a triangle nearly collapsing), the interval is halved, which shrinks `r_u`
//! by 2 and `r_v` by 4, down to a depth of [`MAX_DEPTH`] (an interval of width `2^-48`,
//! whose contribution is below round-off of the whole).

use nalgebra::Vector3;
use std::sync::OnceLock;

/// Point counts of the Gauss-Legendre rules used.
pub const NODES: [usize; 8] = [2, 3, 4, 6, 8, 12, 16, 24];

/// [`choose_rule`]'s answer for a constant `|P|`: no rule needed.
const CONSTANT: usize = usize::MAX;

/// Relative error target of one interval's rule.
const REL_TOL: f64 = 1e-15;

/// Deepest interval halving.
pub const MAX_DEPTH: u32 = 48;

/// Nodes and weights of the `n`-point Gauss-Legendre rule on `[-1, 1]` (Newton's method
/// on the Legendre polynomial from Tricomi's initial guesses; exact to round-off).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n.div_ceil(2) {
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, z);
            for j in 2..=n {
                let p2 = ((2 * j - 1) as f64 * z * p1 - (j - 1) as f64 * p0) / j as f64;
                p0 = p1;
                p1 = p2;
            }
            let pn = if n == 1 { z } else { p1 };
            let pm = if n == 1 { 1.0 } else { p0 };
            dp = n as f64 * (z * pn - pm) / (z * z - 1.0);
            let dz = pn / dp;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        x[i] = -z;
        x[n - 1 - i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
        w[n - 1 - i] = w[i];
    }
    (x, w)
}

struct Rule {
    x: Vec<f64>,
    w: Vec<f64>,
    /// The smallest `sigma` at which this rule's bound is at most `REL_TOL`.
    sigma: f64,
}

/// `ln` of the `n`-point bound `(64/15) 1.3 rho^(-2n) / ((rho^2 - 1) 1.4)`.
fn ln_bound(n: usize, rho: f64) -> f64 {
    ((64.0_f64 / 15.0) * 1.3 / 1.4).ln() - (rho * rho - 1.0).ln() - 2.0 * n as f64 * rho.ln()
}

/// The smallest `sigma = (rho + 1/rho) / 2` whose `n`-point bound is at most `REL_TOL`
/// (bisection on `rho`; the bound decreases in `rho`; the end kept is the certified one).
fn threshold_sigma(n: usize) -> f64 {
    let (mut lo, mut hi): (f64, f64) = (1.0 + 1e-12, 1e16);
    for _ in 0..200 {
        let mid = (lo * hi).sqrt();
        if ln_bound(n, mid) <= REL_TOL.ln() {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    (hi + 1.0 / hi) / 2.0 * (1.0 + 1e-12)
}

fn rules() -> &'static [Rule] {
    static RULES: OnceLock<Vec<Rule>> = OnceLock::new();
    RULES.get_or_init(|| {
        NODES
            .iter()
            .map(|&n| {
                let (x, w) = gauss_legendre(n);
                Rule { x, w, sigma: threshold_sigma(n) }
            })
            .collect()
    })
}

/// A vector polynomial `P(b) = c + b bb + b^2 a` in R^3.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VectorQuadratic {
    /// Constant term.
    pub c: Vector3<f64>,
    /// Linear term.
    pub b: Vector3<f64>,
    /// Quadratic term.
    pub a: Vector3<f64>,
}

impl VectorQuadratic {
    /// `P(s)`.
    #[inline]
    pub fn at(&self, s: f64) -> Vector3<f64> {
        self.c + (self.b + self.a * s) * s
    }

    /// `P'(s)`.
    #[inline]
    pub fn derivative(&self, s: f64) -> Vector3<f64> {
        self.b + self.a * (2.0 * s)
    }
}

/// Index into [`NODES`] of the cheapest rule meeting the bound on this interval, if any.
///
/// `sigma r_u + sigma^2 r_v` increases with `sigma`, so the largest admissible `sigma`
/// reaches rule `i`'s threshold `sigma_i` exactly when
/// `sigma_i |u| + sigma_i^2 |v| <= 0.3 |P_m|`, tested squared: one square root, no
/// division, no logarithm.
#[inline]
pub(crate) fn choose_rule(p: &VectorQuadratic, m: f64, h: f64) -> Option<usize> {
    let pm2 = p.at(m).norm_squared();
    if pm2 == 0.0 {
        return None;
    }
    let u2 = h * h * p.derivative(m).norm_squared();
    let v2 = h.powi(4) * p.a.norm_squared();
    if u2 == 0.0 && v2 == 0.0 {
        return Some(CONSTANT);
    }
    let uv = (u2 * v2).sqrt();
    let limit2 = 0.09 * pm2;
    rules().iter().position(|r| {
        let s2 = r.sigma * r.sigma;
        s2 * (u2 + 2.0 * r.sigma * uv + s2 * v2) <= limit2
    })
}

#[inline]
fn apply(p: &VectorQuadratic, m: f64, h: f64, rule: &Rule) -> f64 {
    let mut s = 0.0;
    for (x, w) in rule.x.iter().zip(&rule.w) {
        s += w * p.at(m + h * x).norm();
    }
    s * h
}

/// `integral_{b0}^{b1} |c + b bb| db` by one Gauss-Legendre rule on the whole interval,
/// if the bound certifies one there (`None`: `|P|` nearly vanishes near the interval).
/// The linear case (`a = 0`) of [`choose_rule`] and its rule, without the quadratic
/// term's arithmetic: the same rule and the same bits.
#[inline]
pub(crate) fn integrate_norm_linear_unsplit(c: &Vector3<f64>, bb: &Vector3<f64>, b0: f64, b1: f64) -> Option<f64> {
    let (m, h) = ((b0 + b1) / 2.0, (b1 - b0) / 2.0);
    let pm2 = (c + bb * m).norm_squared();
    if pm2 == 0.0 {
        return None;
    }
    let u2 = h * h * bb.norm_squared();
    if !(pm2.is_finite() && u2.is_finite()) {
        return Some(f64::NAN);
    }
    if u2 == 0.0 {
        return Some(c.norm() * (b1 - b0));
    }
    let limit2 = 0.09 * pm2;
    let rule = rules().iter().find(|r| r.sigma * r.sigma * u2 <= limit2)?;
    let mut s = 0.0;
    for (x, w) in rule.x.iter().zip(&rule.w) {
        s += w * (c + bb * (m + h * x)).norm();
    }
    Some(s * h)
}

/// `integral_{b0}^{b1} |P(b)| db`, by the rule of this module (relative error ~1e-15).
///
/// NaN, at once, where a coefficient or its square is not finite: no rule could be
/// certified there, and the halving would otherwise run to [`MAX_DEPTH`] everywhere
/// (`2^48` intervals). Callers check their results for finiteness.
///
/// The first interval's rule is tried inline (most intervals need no halving); the
/// halving runs out of line.
#[inline]
pub fn integrate_norm(p: &VectorQuadratic, b0: f64, b1: f64) -> f64 {
    let squares = p.c.norm_squared() + p.b.norm_squared() + p.a.norm_squared();
    if !(squares.is_finite() && b0.is_finite() && b1.is_finite()) {
        return f64::NAN;
    }
    integrate_rec(p, b0, b1, 0)
}

/// One interval: its rule, or its two halves ([`halves`]).
#[inline]
fn integrate_rec(p: &VectorQuadratic, b0: f64, b1: f64, depth: u32) -> f64 {
    let (m, h) = ((b0 + b1) / 2.0, (b1 - b0) / 2.0);
    match choose_rule(p, m, h) {
        Some(CONSTANT) => p.c.norm() * (b1 - b0),
        Some(i) => apply(p, m, h, &rules()[i]),
        None if depth >= MAX_DEPTH => apply(p, m, h, &rules()[NODES.len() - 1]),
        None => halves(p, b0, m, b1, depth + 1),
    }
}

/// The halves `[b0, m]` and `[m, b1]` at `depth`, out of line (rare).
#[inline(never)]
fn halves(p: &VectorQuadratic, b0: f64, m: f64, b1: f64, depth: u32) -> f64 {
    integrate_rec(p, b0, m, depth) + integrate_rec(p, m, b1, depth)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic stream in [-1, 1) ([`crate::fixtures::stream`]).
    fn stream(seed: u64) -> impl FnMut() -> f64 {
        let mut draw = crate::fixtures::stream(seed);
        move || 2.0 * draw() - 1.0
    }

    /// The rule the module doc states, evaluated literally: the largest `sigma`, its
    /// Bernstein `rho`, and the first `n` whose bound is at most `REL_TOL`.
    fn rule_by_the_formula(p: &VectorQuadratic, m: f64, h: f64) -> Option<usize> {
        let pm = p.at(m).norm();
        let (ru, rv) = (h * p.derivative(m).norm() / pm, h * h * p.a.norm() / pm);
        let sigma = if rv == 0.0 { 0.3 / ru } else { (-ru + (ru * ru + 1.2 * rv).sqrt()) / (2.0 * rv) };
        if sigma <= 1.0 {
            return None;
        }
        let rho = sigma + (sigma * sigma - 1.0).sqrt();
        NODES.iter().position(|&n| ln_bound(n, rho) <= REL_TOL.ln())
    }

    #[test]
    fn threshold_test_chooses_the_rule_of_the_formula() {
        // A deterministic spread of polynomials, from nearly constant to nearly vanishing.
        let mut next = stream(12345);
        let (mut agree, mut total) = (0, 0);
        for _ in 0..20_000 {
            let scale_b = 10f64.powf(3.0 * next() - 2.0);
            let scale_a = 10f64.powf(3.0 * next() - 2.0);
            let p = VectorQuadratic {
                c: Vector3::new(next(), next(), next()),
                b: Vector3::new(next(), next(), next()) * scale_b,
                a: Vector3::new(next(), next(), next()) * scale_a,
            };
            let (m, h) = (0.5 * next(), 0.25 * (1.0 + next()));
            let (fast, slow) = (choose_rule(&p, m, h), rule_by_the_formula(&p, m, h));
            total += 1;
            if fast == slow {
                agree += 1;
            } else {
                // Only at a threshold's rounding edge, and then never a cheaper rule.
                assert!(
                    fast.unwrap_or(NODES.len()) >= slow.unwrap_or(NODES.len()),
                    "{p:?} {m} {h}: {fast:?} vs {slow:?}"
                );
            }
        }
        assert!(agree + 2 >= total, "{agree} of {total}");
    }

    #[test]
    fn the_linear_path_is_the_general_rule_bit_for_bit() {
        let mut next = stream(99);
        let mut certified = 0;
        for _ in 0..5_000 {
            let c = Vector3::new(next(), next(), next());
            let bb = Vector3::new(next(), next(), next()) * 10f64.powf(3.0 * next() - 1.0);
            let (b0, b1) = if next() > 0.0 { (0.0, 0.5) } else { (0.5, 1.0) };
            let p = VectorQuadratic { c, b: bb, a: Vector3::zeros() };
            let (m, h) = ((b0 + b1) / 2.0, (b1 - b0) / 2.0);
            let general = choose_rule(&p, m, h).map(|i| apply(&p, m, h, &rules()[i]));
            let linear = integrate_norm_linear_unsplit(&c, &bb, b0, b1);
            assert_eq!(general.map(f64::to_bits), linear.map(f64::to_bits), "{p:?} on [{b0}, {b1}]");
            certified += linear.is_some() as usize;
        }
        assert!(certified > 1_000 && certified < 5_000, "{certified}");
    }

    #[test]
    fn rules_integrate_polynomials_exactly() {
        for &n in &NODES {
            let (x, w) = gauss_legendre(n);
            assert!((w.iter().sum::<f64>() - 2.0).abs() < 1e-14, "n = {n}");
            // Exact for degree 2n - 1: integral of x^(2n-2) over [-1, 1] is 2 / (2n - 1).
            let d = 2 * n - 2;
            let q: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(d as i32)).sum();
            assert!((q - 2.0 / (d + 1) as f64).abs() < 1e-14, "n = {n}: {q}");
        }
    }

    #[test]
    fn overflowing_coefficients_end_at_once() {
        // Squares of 1e200 overflow: no rule can be certified, and halving would run to
        // 2^48 intervals. The answer is NaN, at once (the callers' checks report it).
        let started = std::time::Instant::now();
        let big = Vector3::new(1e200, -3e199, 1e200);
        for p in [
            VectorQuadratic { c: big, b: big, a: big },
            VectorQuadratic { c: Vector3::new(1.0, 0.0, 0.0), b: big, a: Vector3::zeros() },
            VectorQuadratic { c: Vector3::new(f64::NAN, 0.0, 0.0), b: Vector3::zeros(), a: Vector3::zeros() },
        ] {
            assert!(integrate_norm(&p, 0.0, 1.0).is_nan());
        }
        assert!(integrate_norm_linear_unsplit(&Vector3::new(1.0, 0.0, 0.0), &big, 0.0, 1.0).unwrap().is_nan());
        assert!(started.elapsed().as_secs_f64() < 1.0);
    }

    #[test]
    fn norm_of_a_constant_and_of_a_kink() {
        let v = Vector3::new(3.0, 4.0, 0.0);
        let z = Vector3::zeros();
        let p = VectorQuadratic { c: v, b: z, a: z };
        assert_eq!(integrate_norm(&p, 0.0, 0.5), 2.5);
        // |b - 1/3| on [0, 1]: a kink inside, integral 1/18 + 4/18 = 5/18.
        let p = VectorQuadratic { c: Vector3::new(-1.0 / 3.0, 0.0, 0.0), b: Vector3::x(), a: z };
        let got = integrate_norm(&p, 0.0, 1.0);
        assert!((got - 5.0 / 18.0).abs() < 1e-15, "{got}");
    }
}
