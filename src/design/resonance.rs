//! Resonance (bifurcation) curves of the forced oscillations of a magnetically stabilised satellite,
//! by the asymptotic formula the paper uses (its section 1.1, after Sarychev and Ovchinnikov):
//!
//! ```text
//! eta_k = (pi^2 k^2 +- pi pbar k + pbar^2 / 4 + q1bar / 4) / a^2 + O(1/k),   k = 1, 2, ...
//! a     = int_0^{pi/2} sqrt(N) du,   pbar = int_0^{pi/2} sqrt(p) du,   q1bar = int_0^{pi/2} q1 du
//! p     = 6 (1 + sin^2 u) cos i / (N N1^2)
//! q1    = (sqrt N)'' / N^{3/2} - 3 ((sqrt N)')^2 / N^2 - p^2 / (4 N)
//! N     = sqrt(1 + 3 sin^2 i sin^2 u),   N1 = sqrt(1 + 3 sin^2 u)
//! ```
//!
//! with i the inclination and u the argument of latitude (primes: d/du). The derivatives of
//! sqrt(N) = g^(1/4), g = 1 + 3 sin^2 i sin^2 u, are analytic; the integrals are composite Simpson
//! sums over [`SIMPSON_INTERVALS`] intervals.

use serde::Serialize;

/// Intervals of the Simpson sums (the integrands are smooth: the sums converge to 1e-12).
pub const SIMPSON_INTERVALS: usize = 2000;

/// The three integrals of the formula at one inclination.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CurveIntegrals {
    /// a = int sqrt(N) du.
    pub a: f64,
    /// pbar = int sqrt(p) du.
    pub pbar: f64,
    /// q1bar = int q1 du.
    pub q1bar: f64,
}

/// One resonance curve's value at an inclination.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CurvePoint {
    /// The integer k.
    pub k: u32,
    /// +1 or -1: the sign of the pbar term.
    pub sign: i8,
    /// eta on the curve.
    pub eta: f64,
}

fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    let n = SIMPSON_INTERVALS;
    let h = (b - a) / n as f64;
    let inner: f64 = (1..n)
        .map(|j| f(a + j as f64 * h) * if j % 2 == 1 { 4.0 } else { 2.0 })
        .sum();
    (f(a) + f(b) + inner) * h / 3.0
}

/// The integrals a, pbar, q1bar at inclination `inc_rad` (0 < i < pi/2).
pub fn integrals(inc_rad: f64) -> CurveIntegrals {
    let c = 3.0 * inc_rad.sin().powi(2);
    let cos_i = inc_rad.cos();
    let g = move |u: f64| 1.0 + c * u.sin().powi(2);
    let n = move |u: f64| g(u).sqrt();
    let p = move |u: f64| {
        let n1_sq = 1.0 + 3.0 * u.sin().powi(2);
        6.0 * (1.0 + u.sin().powi(2)) * cos_i / (n(u) * n1_sq)
    };
    let q1 = |u: f64| {
        let (gu, g1, g2) = (g(u), c * (2.0 * u).sin(), 2.0 * c * (2.0 * u).cos());
        let f1 = 0.25 * gu.powf(-0.75) * g1; // (sqrt N)'
        let f2 = -0.1875 * gu.powf(-1.75) * g1 * g1 + 0.25 * gu.powf(-0.75) * g2; // (sqrt N)''
        f2 / gu.powf(0.75) - 3.0 * f1 * f1 / gu - p(u).powi(2) / (4.0 * gu.sqrt())
    };
    let half_pi = std::f64::consts::FRAC_PI_2;
    CurveIntegrals {
        a: simpson(|u| n(u).sqrt(), 0.0, half_pi),
        pbar: simpson(|u| p(u).max(0.0).sqrt(), 0.0, half_pi),
        q1bar: simpson(q1, 0.0, half_pi),
    }
}

/// eta on curve (k, sign) for the integrals of one inclination.
pub fn curve_eta(ints: &CurveIntegrals, k: u32, sign: i8) -> f64 {
    let pi = std::f64::consts::PI;
    let k = f64::from(k);
    (pi * pi * k * k
        + f64::from(sign) * pi * ints.pbar * k
        + ints.pbar * ints.pbar / 4.0
        + ints.q1bar / 4.0)
        / (ints.a * ints.a)
}

/// All curve values up to `k_max` at one inclination, sorted by eta.
pub fn curves_at(inc_rad: f64, k_max: u32) -> Vec<CurvePoint> {
    let ints = integrals(inc_rad);
    let mut points: Vec<CurvePoint> = (1..=k_max)
        .flat_map(|k| {
            [-1i8, 1].map(|sign| CurvePoint {
                k,
                sign,
                eta: curve_eta(&ints, k, sign),
            })
        })
        .collect();
    points.sort_by(|x, y| x.eta.total_cmp(&y.eta));
    points
}

/// The neighbouring curves below and above `eta` at `inc_rad`.
pub fn bracket(eta: f64, inc_rad: f64) -> (Option<CurvePoint>, Option<CurvePoint>) {
    let ints = integrals(inc_rad);
    let k_max = ((eta * 4.0).sqrt() * ints.a / std::f64::consts::PI).ceil() as u32 + 3;
    let points = curves_at(inc_rad, k_max.max(3));
    let below = points.iter().rev().find(|p| p.eta <= eta).copied();
    let above = points.iter().find(|p| p.eta > eta).copied();
    (below, above)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equatorial_orbit_has_the_closed_form_integrals() {
        // At i = 0: N = 1, so a = pi/2, p = 6 (1 + sin^2 u) / (1 + 3 sin^2 u), q1 = -p^2/4.
        let ints = integrals(1e-9);
        assert!((ints.a - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        let pbar = simpson(
            |u| (6.0 * (1.0 + u.sin().powi(2)) / (1.0 + 3.0 * u.sin().powi(2))).sqrt(),
            0.0,
            std::f64::consts::FRAC_PI_2,
        );
        assert!((ints.pbar - pbar).abs() < 1e-9);
    }

    #[test]
    fn curves_grow_like_k_squared_and_bracket() {
        let inc = 51.7f64.to_radians();
        let ints = integrals(inc);
        let e10 = curve_eta(&ints, 10, 1);
        let e20 = curve_eta(&ints, 20, 1);
        assert!((e20 / e10 - 4.0).abs() < 0.25, "{e10} {e20}");
        let (lo, hi) = bracket(700.0, inc);
        assert!(lo.unwrap().eta <= 700.0 && hi.unwrap().eta > 700.0);
    }
}
