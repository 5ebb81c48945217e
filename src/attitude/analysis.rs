//! Motion analysis of a reconstructed (or true) attitude history: the numbers the paper reports per
//! pass (section 3): angle of body Z from the local field, spin about Z, |w|, the dominant oscillation
//! period, the rotation axis relative to the principal axes.
//!
//! # Spectral estimate
//! A plain periodogram (a direct DFT at chosen frequencies, valid for uneven sampling as the
//! Schuster periodogram; Lomb-Scargle reduces to it for dense, even sampling) of the mean-removed
//! deviation angle, at periods from 8 samples to half the pass, oversampled 4 times; the period of
//! the highest peak, refined by a parabola through it and its neighbours.

pub use super::result::MotionAnalysis;
use super::{AttitudeInput, AttitudeSample};
use crate::frames::dcm_of;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// Frequencies of the periodogram at most (the grid is coarsened beyond it).
const MAX_FREQUENCIES: usize = 3000;
/// Oversampling of the frequency grid relative to 1 / (pass length).
const OVERSAMPLING: f64 = 4.0;

/// Periodogram powers of `x` (mean removed) at the frequencies `f_min_hz + j df_hz`, j < `count`:
/// per sample the phasor exp(i 2 pi f t) steps in frequency by the exact rotation exp(i 2 pi df t)
/// (a few `sin_cos` per sample instead of one per sample and frequency). The frequencies are cut
/// into [`LANES`] runs, each started from its exact phasor and stepped in lockstep with the others
/// (independent recurrences the processor overlaps, and vector registers hold); a run's rounding
/// grows as j epsilon over its `count / LANES` steps, below 1e-13 here.
fn powers(t_s: &[f64], x: &[f64], f_min_hz: f64, df_hz: f64, count: usize) -> Vec<f64> {
    // the two halves of the frequencies on the two cores (each its own lockstep runs)
    if count < 2 * PARALLEL_MIN_FREQUENCIES {
        return powers_in_runs(t_s, x, f_min_hz, df_hz, count);
    }
    let half = count / 2;
    let (mut low, high) = rayon::join(
        || powers_in_runs(t_s, x, f_min_hz, df_hz, half),
        || powers_in_runs(t_s, x, f_min_hz + half as f64 * df_hz, df_hz, count - half),
    );
    low.extend(high);
    low
}

/// Frequencies below which [`powers`] runs on one core.
const PARALLEL_MIN_FREQUENCIES: usize = 256;

/// [`powers`] on one core.
fn powers_in_runs(t_s: &[f64], x: &[f64], f_min_hz: f64, df_hz: f64, count: usize) -> Vec<f64> {
    let run = count.div_ceil(LANES);
    let (mut c, mut s) = (vec![[0.0; LANES]; run], vec![[0.0; LANES]; run]);
    for (t, v) in t_s.iter().zip(x) {
        let mut sn = [0.0; LANES];
        let mut cs = [0.0; LANES];
        for l in 0..LANES {
            let f = f_min_hz + (l * run) as f64 * df_hz;
            (sn[l], cs[l]) = (std::f64::consts::TAU * f * t).sin_cos();
        }
        let (ds, dc) = (std::f64::consts::TAU * df_hz * t).sin_cos();
        for (cj, sj) in c.iter_mut().zip(s.iter_mut()) {
            for l in 0..LANES {
                cj[l] += v * cs[l];
                sj[l] += v * sn[l];
                (cs[l], sn[l]) = (cs[l] * dc - sn[l] * ds, sn[l] * dc + cs[l] * ds);
            }
        }
    }
    (0..count)
        .map(|j| {
            let (i, l) = (j % run, j / run);
            c[i][l] * c[i][l] + s[i][l] * s[i][l]
        })
        .collect()
}

/// Runs of frequencies stepped together by [`powers`].
const LANES: usize = 4;

/// Dominant period (s) of a series, or None when it is too short.
pub fn dominant_period_s(t_s: &[f64], x: &[f64]) -> Option<f64> {
    let n = t_s.len();
    if n < 16 {
        return None;
    }
    let span = t_s[n - 1] - t_s[0];
    let dt = span / (n - 1) as f64;
    let mean = x.iter().sum::<f64>() / n as f64;
    let xc: Vec<f64> = x.iter().map(|v| v - mean).collect();
    let (f_min, f_max) = (2.0 / span, 1.0 / (8.0 * dt));
    if f_max <= f_min {
        return None;
    }
    let df = (1.0 / (span * OVERSAMPLING)).max((f_max - f_min) / MAX_FREQUENCIES as f64);
    let count = ((f_max - f_min) / df).floor() as usize + 1;
    let freqs: Vec<f64> = (0..count).map(|j| f_min + j as f64 * df).collect();
    let t0 = t_s[0];
    let t_rel: Vec<f64> = t_s.iter().map(|t| t - t0).collect();
    let p = powers(&t_rel, &xc, f_min, df, count);
    let i = (0..p.len()).max_by(|&a, &b| p[a].total_cmp(&p[b]))?;
    let f = if i > 0 && i + 1 < p.len() {
        let (a, b, c) = (p[i - 1], p[i], p[i + 1]);
        let den = a - 2.0 * b + c;
        freqs[i]
            + if den.abs() > 0.0 {
                0.5 * (a - c) / den * df
            } else {
                0.0
            }
    } else {
        freqs[i]
    };
    Some(1.0 / f)
}

/// Angle of body Z from the model field at each sample of the history (at most the input's), deg.
fn z_field_angles_deg(input: &AttitudeInput, history: &[AttitudeSample]) -> Vec<f64> {
    let n = history.len().min(input.b_orb_nt.len());
    (0..n)
        .map(|k| {
            let a = dcm_of(&history[k].q_orb_to_body);
            (a * input.b_orb_nt[k]).angle(&Vector3::z()).to_degrees()
        })
        .collect()
}

/// The dominant oscillation period of body Z's angle from the model field over the history, s.
pub fn oscillation_period_s(input: &AttitudeInput, history: &[AttitudeSample]) -> Option<f64> {
    let angles = z_field_angles_deg(input, history);
    dominant_period_s(&input.offsets_s()[..angles.len()], &angles)
}

/// A fit whose motion analysis left out the oscillation period
/// ([`super::FitSettings::oscillation_period`] off) with it: `input` is the one it was fitted to
/// (for a pass fitted as arcs, the arcs' inputs joined).
pub fn with_oscillation_period(
    mut fit: super::AttitudeFit,
    input: &AttitudeInput,
) -> super::AttitudeFit {
    fit.motion.oscillation_period_s = oscillation_period_s(input, &fit.history);
    fit
}

/// Analyses a history against the model field of the input; the oscillation period only when
/// `period` (the periodogram over the whole history is the analysis's cost).
pub fn analyse(
    input: &AttitudeInput,
    history: &[AttitudeSample],
    inertia_body_kg_m2: &Matrix3<f64>,
    period: bool,
) -> MotionAnalysis {
    let angles = z_field_angles_deg(input, history);
    let n = angles.len();
    let t = input.offsets_s();
    let w: Vec<Vector3<f64>> = history[..n]
        .iter()
        .map(|s| s.w_rel_body_rad_s.map(f64::to_degrees))
        .collect();
    let mean = |v: &mut dyn Iterator<Item = f64>| {
        let (s, c) = v.fold((0.0, 0usize), |(s, c), x| (s + x, c + 1));
        s / c.max(1) as f64
    };
    let eig = SymmetricEigen::new(*inertia_body_kg_m2);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let scatter: Matrix3<f64> = w.iter().map(|v| v * v.transpose()).sum();
    let se = SymmetricEigen::new(scatter);
    let lead = se.eigenvalues.imax();
    let axis_body: Vector3<f64> = se.eigenvectors.column(lead).into_owned();
    let axis_p = order.map(|i| eig.eigenvectors.column(i).dot(&axis_body));
    let big = (0..3)
        .max_by(|&a, &b| axis_p[a].abs().total_cmp(&axis_p[b].abs()))
        .unwrap_or(0);
    let sign = axis_p[big].signum();
    let rate_norm_mean_deg_s = mean(&mut w.iter().map(nalgebra::Matrix::norm));
    MotionAnalysis {
        z_field_angle_max_deg: angles.iter().copied().fold(0.0, f64::max),
        z_field_angle_mean_deg: mean(&mut angles.iter().copied()),
        spin_z_mean_deg_s: mean(&mut w.iter().map(|v| v.z)),
        rate_mean_deg_s: rate_norm_mean_deg_s,
        rate_norm_mean_deg_s,
        rate_norm_sigma_deg_s: None,
        rate_max_deg_s: w.iter().map(nalgebra::Matrix::norm).fold(0.0, f64::max),
        oscillation_period_s: if period {
            dominant_period_s(&t[..n], &angles)
        } else {
            None
        },
        principal_moments_kg_m2: order.map(|i| eig.eigenvalues[i]),
        rotation_axis_principal: axis_p.map(|c| c * sign),
        rotation_axis_angles_deg: axis_p.map(|c| c.abs().min(1.0).acos().to_degrees()),
    }
}

#[cfg(test)]
mod tests {
    use super::powers;

    /// The stepped phasors against the powers summed from one `sin_cos` per sample and frequency,
    /// on uneven times (a gap) and a count that does not divide into the lanes.
    #[test]
    fn stepped_powers_match_the_direct_sums() {
        let t: Vec<f64> = (0..4000)
            .map(|k| f64::from(k) + if k > 2500 { 700.0 } else { 0.0 })
            .collect();
        let x: Vec<f64> = t
            .iter()
            .map(|t| (t / 97.0).sin() + 0.3 * (t / 13.0).cos() + 1e-3 * (t * 1.7).sin())
            .collect();
        let (f_min, df, count) = (1e-4, 2.3e-5, 2999);
        let p = powers(&t, &x, f_min, df, count);
        let max = p.iter().copied().fold(0.0, f64::max);
        for (j, pj) in p.iter().enumerate() {
            let f = f_min + j as f64 * df;
            let (c, s) = t.iter().zip(&x).fold((0.0, 0.0), |(c, s), (t, v)| {
                let (sn, cs) = (std::f64::consts::TAU * f * t).sin_cos();
                (c + v * cs, s + v * sn)
            });
            let direct = c * c + s * s;
            assert!((pj - direct).abs() < 1e-11 * max, "{j}: {pj} vs {direct}");
        }
    }
}
