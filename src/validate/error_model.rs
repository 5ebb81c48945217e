//! The error model of a residual check: each sample's expected spread, the residuals normalised by
//! it, and the threshold on their 95th percentile at a stated false-alarm probability.
//!
//! # The model
//! A residual sample k (measured minus predicted, in the check's unit) is, for healthy sensors,
//!
//! ```text
//! r_k = c_k + e_k,   e_k ~ N(0, s_ind_k^2) independent from sample to sample (sensor noise),
//!                    c_k ~ N(0, s_com_k^2) common to the whole pass (attitude, calibration, model)
//! ```
//!
//! and `z_k = r_k / sqrt(s_ind_k^2 + s_com_k^2)` is standard normal (a [`Dof::One`] residual) or,
//! for an angle between two directions, the norm of a standard normal 2-vector (a [`Dof::Two`]
//! residual, Rayleigh). The common part is the worst case for a quantile check: it moves every sample
//! the same way, so it is taken as one draw for the whole pass at its own `1 - P/2` quantile. With
//! `rho = s_com^2 / (s_ind^2 + s_com^2)` the samples then spread as `|sqrt(rho) a + sqrt(1 - rho) N|`,
//! whose 95th percentile is the population threshold; the other `P/2` covers the sampling spread of
//! the 95th percentile of n samples (`sqrt(0.05 0.95 / n) / f(q95)`, f the density there).
//!
//! A check fails when the q95 of `|z|` exceeds that threshold: for healthy sensors, with probability
//! at most P per check ([`DEFAULT_FALSE_ALARM_PROBABILITY`], or the spacecraft file's
//! `[validation] false_alarm_probability`). The campaigns of `tests/verdict_campaign.rs` measure it.

/// Default false-alarm probability of one check for healthy sensors.
pub const DEFAULT_FALSE_ALARM_PROBABILITY: f64 = 1e-3;

/// Relative uncertainty of a noise sigma the spacecraft file declares: the independent part of
/// every expected spread is taken this much larger (a declared noise is itself an estimate, from
/// ground tests or an earlier pass; 10 % is a chi2 factor of 1.21).
pub const NOISE_SIGMA_REL: f64 = 0.10;

/// Width of the window in which a stretch of excess noise is looked for, samples.
pub const BURST_WINDOW: usize = 11;
/// A stretch is noisier than its sensor when the median of its normalised sample-to-sample
/// differences exceeds this many times their median for the declared noise (0.674).
pub const BURST_FACTOR: f64 = 3.0;
/// Largest share of a series left out as noise bursts: beyond it the sensor itself is noisier than
/// declared, which its check must show, not hide. A third: a minute-long burst is a quarter of the
/// UV samples of a 20-minute pass (measured on the settling pass, seed 1006).
pub const BURST_SHARE_MAX: f64 = 1.0 / 3.0;
/// Median of |N(0, 1)|.
const HALF_NORMAL_MEDIAN: f64 = 0.674_489_750_196_081_7;

/// The distribution of a normalised residual sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dof {
    /// A signed scalar: |z| is half-normal.
    One,
    /// The angle between two directions, normalised by the per-axis sigma: Rayleigh.
    Two,
}

impl Dof {
    /// The probability density of `|z|` at `x >= 0` for a healthy sensor without common error:
    /// half-normal `2 phi(x)` for [`Dof::One`], Rayleigh `x exp(-x^2 / 2)` for [`Dof::Two`]
    /// (0 for a negative `x`).
    pub fn abs_density(self, x: f64) -> f64 {
        if x < 0.0 {
            return 0.0;
        }
        match self {
            Dof::One => (2.0 / std::f64::consts::PI).sqrt() * (-0.5 * x * x).exp(),
            Dof::Two => x * (-0.5 * x * x).exp(),
        }
    }
}

/// A residual series with the expected spread of each sample, in one unit.
#[derive(Debug, Clone, Default)]
pub struct ResidualSeries {
    /// Residual per sample (NaN where not compared): signed for [`Dof::One`], an angle (>= 0) for
    /// [`Dof::Two`].
    pub residual: Vec<f64>,
    /// Independent part of each sample's sigma (per axis for [`Dof::Two`]).
    pub sigma_independent: Vec<f64>,
    /// Common part of each sample's sigma.
    pub sigma_common: Vec<f64>,
    /// When each sample was taken, s since the pass's first sample (NaN for a value that stands
    /// for the whole pass, or for a series without times): where the report draws it.
    pub time_s: Vec<f64>,
}

impl ResidualSeries {
    /// An empty series.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a sample without a time; a non-finite residual or sigma is skipped (not compared).
    pub fn push(&mut self, residual: f64, sigma_independent: f64, sigma_common: f64) {
        self.push_at(f64::NAN, residual, sigma_independent, sigma_common);
    }

    /// Adds a sample taken `time_s` after the pass's first sample; a non-finite residual or sigma
    /// is skipped (not compared).
    pub fn push_at(
        &mut self,
        time_s: f64,
        residual: f64,
        sigma_independent: f64,
        sigma_common: f64,
    ) {
        let finite = residual.is_finite()
            && sigma_independent.is_finite()
            && sigma_common.is_finite()
            && sigma_independent + sigma_common > 0.0;
        if finite {
            self.residual.push(residual);
            self.sigma_independent.push(sigma_independent);
            self.sigma_common.push(sigma_common);
            self.time_s.push(time_s);
        }
    }

    /// Frees the spare capacity of the growth (a long pass's series are held to its report).
    pub fn shrink_to_fit(&mut self) {
        self.residual.shrink_to_fit();
        self.sigma_independent.shrink_to_fit();
        self.sigma_common.shrink_to_fit();
        self.time_s.shrink_to_fit();
    }

    /// Number of compared samples.
    pub fn len(&self) -> usize {
        self.residual.len()
    }

    /// True without compared samples.
    pub fn is_empty(&self) -> bool {
        self.residual.is_empty()
    }

    /// Total sigma of each sample, the independent part enlarged by [`NOISE_SIGMA_REL`].
    pub fn sigma_total(&self) -> Vec<f64> {
        self.sigma_independent
            .iter()
            .zip(&self.sigma_common)
            .map(|(i, c)| ((i * (1.0 + NOISE_SIGMA_REL)).powi(2) + c * c).sqrt())
            .collect()
    }

    /// `|r_k| / sigma_k` of each sample.
    pub fn normalised(&self) -> Vec<f64> {
        self.residual
            .iter()
            .zip(self.sigma_total())
            .map(|(r, s)| r.abs() / s)
            .collect()
    }

    /// The common share `rho` of each sample's variance.
    pub fn common_share(&self) -> Vec<f64> {
        self.sigma_common
            .iter()
            .zip(self.sigma_total())
            .map(|(c, s)| (c / s).powi(2))
            .collect()
    }

    /// The series without its stretches of excess noise (telemetry noise bursts: a fault of the
    /// downlink, not of the sensor's declaration), and how many samples that left out.
    ///
    /// A sample is in a burst when the median, over the [`BURST_WINDOW`] differences around it, of
    /// `|r_k - r_(k-1)| / sqrt(s_ind_k^2 + s_ind_(k-1)^2)` exceeds [`BURST_FACTOR`] times its value
    /// for the declared noise (the common part hardly changes from one sample to the next, and a
    /// single jump, at a cone edge or a gap, does not move a median); the flagged stretches are
    /// widened by half a window. A wrong declaration (an axis off, an I0 fallen) moves the residuals
    /// smoothly and is not a burst; a sensor noisier than declared over more than
    /// [`BURST_SHARE_MAX`] of the series keeps every sample.
    pub fn without_noise_bursts(&self) -> (ResidualSeries, usize) {
        let n = self.len();
        if n < BURST_WINDOW + 1 {
            return (self.clone(), 0);
        }
        let diff: Vec<f64> = (1..n)
            .map(|k| {
                let s = self.sigma_independent[k].hypot(self.sigma_independent[k - 1]);
                (self.residual[k] - self.residual[k - 1]).abs() / s
            })
            .collect();
        let half = BURST_WINDOW / 2;
        let limit = BURST_FACTOR * HALF_NORMAL_MEDIAN;
        let mut noisy = vec![false; n];
        for c in 0..diff.len() {
            let (lo, hi) = (c.saturating_sub(half), (c + half + 1).min(diff.len()));
            let mut w: Vec<f64> = diff[lo..hi].to_vec();
            w.sort_by(f64::total_cmp);
            if w[w.len() / 2] > limit {
                // difference c joins samples c and c + 1; widen by half a window
                for flag in &mut noisy[c.saturating_sub(half)..(c + half + 2).min(n)] {
                    *flag = true;
                }
            }
        }
        let left_out = noisy.iter().filter(|f| **f).count();
        if left_out as f64 > BURST_SHARE_MAX * n as f64 {
            return (self.clone(), 0);
        }
        let mut kept = ResidualSeries::new();
        for k in (0..n).filter(|&k| !noisy[k]) {
            kept.push_at(
                self.time_s[k],
                self.residual[k],
                self.sigma_independent[k],
                self.sigma_common[k],
            );
        }
        (kept, left_out)
    }

    /// The threshold on the q95 of the normalised residuals at false-alarm probability
    /// `probability` (the largest over the spread of the samples' common shares, q05 to q95); `None`
    /// without samples.
    pub fn threshold(&self, dof: Dof, probability: f64) -> Option<f64> {
        let mut rho = self.common_share();
        if rho.is_empty() {
            return None;
        }
        if rho.len() == 1 {
            // one value: |z| itself at its two-sided quantile
            return Some(common_quantile(dof, probability));
        }
        rho.sort_by(f64::total_cmp);
        let at = |p: f64| rho[((rho.len() - 1) as f64 * p).round() as usize];
        let (lo, hi) = (at(0.05), at(0.95));
        let steps = 8;
        (0..=steps)
            .map(|i| lo + (hi - lo) * f64::from(i) / f64::from(steps))
            .map(|r| q95_threshold(dof, r, self.len(), probability))
            .reduce(f64::max)
    }
}

/// The threshold on the q95 of n normalised residuals with common share `rho` at false-alarm
/// probability `probability` (see the module doc).
pub fn q95_threshold(dof: Dof, rho: f64, n: usize, probability: f64) -> f64 {
    let rho = rho.clamp(0.0, 1.0);
    let half = probability / 2.0;
    let shift = rho.sqrt() * common_quantile(dof, half);
    let spread = (1.0 - rho).sqrt();
    let q = shifted_quantile(dof, shift, spread, 0.95);
    if spread == 0.0 || n == 0 {
        return q;
    }
    let h = 1e-3 * spread.max(1e-3);
    let density = (shifted_cdf(dof, shift, spread, q + h) - shifted_cdf(dof, shift, spread, q - h))
        / (2.0 * h);
    let sd = (0.05 * 0.95 / n as f64).sqrt() / density.max(1e-12);
    q + normal_quantile(1.0 - half) * sd
}

/// The `1 - tail` quantile of the common draw's size: `|N(0, 1)|` for [`Dof::One`], Rayleigh for
/// [`Dof::Two`].
fn common_quantile(dof: Dof, tail: f64) -> f64 {
    match dof {
        Dof::One => normal_quantile(1.0 - tail / 2.0),
        Dof::Two => (-2.0 * tail.ln()).sqrt(),
    }
}

/// P(|shift e + spread N| <= x) for a unit vector e and N standard normal of `dof` components.
pub fn shifted_cdf(dof: Dof, shift: f64, spread: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if spread == 0.0 {
        return if shift <= x { 1.0 } else { 0.0 };
    }
    match dof {
        Dof::One => normal_cdf((x - shift) / spread) - normal_cdf((-x - shift) / spread),
        Dof::Two => rice_cdf(shift / spread, x / spread),
    }
}

/// The `p` quantile of `|shift e + spread N|` (bisection on [`shifted_cdf`]).
pub fn shifted_quantile(dof: Dof, shift: f64, spread: f64, p: f64) -> f64 {
    if spread == 0.0 {
        return shift;
    }
    let (mut lo, mut hi) = (0.0, shift + 12.0 * spread);
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if shifted_cdf(dof, shift, spread, mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// P(|v + N| <= x) for |v| = `nu` and N a standard normal 2-vector (the Rice distribution of unit
/// scale): |v + N|^2 is a noncentral chi-square of 2 degrees of freedom and noncentrality nu^2, a
/// Poisson(nu^2 / 2) mixture of central chi-squares of 2 + 2j degrees of freedom, and
/// P(chi2_(2m) <= y) = P(Poisson(y / 2) >= m).
fn rice_cdf(nu: f64, x: f64) -> f64 {
    let (a, b) = (nu * nu / 2.0, x * x / 2.0);
    let (mut weight, mut weights) = ((-a).exp(), 0.0);
    // P(Poisson(b) <= j), grown term by term
    let (mut term_b, mut below) = ((-b).exp(), (-b).exp());
    let mut total = 0.0;
    for j in 0..2000 {
        total += weight * (1.0 - below).max(0.0);
        weights += weight;
        if weights > 1.0 - 1e-15 && f64::from(j) > a {
            break;
        }
        weight *= a / f64::from(j + 1);
        term_b *= b / f64::from(j + 1);
        below += term_b;
    }
    total.clamp(0.0, 1.0)
}

/// The standard normal distribution function.
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * erfc(-x / std::f64::consts::SQRT_2)
}

/// The standard normal quantile (bisection on [`normal_cdf`], to 1e-12).
pub fn normal_quantile(p: f64) -> f64 {
    let (mut lo, mut hi) = (-40.0, 40.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if normal_cdf(mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The complementary error function: the continued fraction for x > 2, the Maclaurin series of erf
/// below (both to about 1e-15 relative; negative x by erfc(-x) = 2 - erfc(x)).
pub fn erfc(x: f64) -> f64 {
    if x < 0.0 {
        return 2.0 - erfc(-x);
    }
    if x < 2.0 {
        // erf x = 2/sqrt(pi) sum_n (-1)^n x^(2n+1) / (n! (2n+1))
        let (mut term, mut sum) = (x, x);
        for n in 1..200 {
            term *= -x * x / f64::from(n);
            let add = term / f64::from(2 * n + 1);
            sum += add;
            if add.abs() < 1e-17 * sum.abs() {
                break;
            }
        }
        return 1.0 - 2.0 / std::f64::consts::PI.sqrt() * sum;
    }
    // erfc x = exp(-x^2)/sqrt(pi) * 1/(x + (1/2)/(x + 1/(x + (3/2)/(x + 2/(x + ...))))), evaluated
    // from the tail
    let mut f = x;
    for k in (1..60).rev() {
        f = x + (f64::from(k) / 2.0) / f;
    }
    (-x * x).exp() / std::f64::consts::PI.sqrt() / f
}

#[cfg(test)]
#[path = "error_model_tests.rs"]
mod tests;
