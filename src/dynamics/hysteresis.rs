//! Parallelogram hysteresis model of permalloy rods, with demagnetisation by the rod's shape.
//!
//! # Model
//! A rod's material loop (induction B against the internal field H_in along the rod) is a
//! parallelogram: two straight branches of slope k = B_r / H_c through (H_in = +H_c, B = 0)
//! (ascending) and (H_in = -H_c, B = 0) (descending), flat at +-B_s.
//!
//! Demagnetisation: the internal field is H_in = H - N M with H = H_ext . e_rod the external field
//! along the rod, M ~ B / mu0 the magnetisation and N the demagnetising factor of a long rod of
//! elongation p = length / width (width = sqrt(cross-section)), taken from the prolate-ellipsoid
//! limit
//!
//! ```text
//! N(p) = (ln(2 p) - 1) / p^2                                  (p >> 1)
//! ```
//!
//! Substituting H_in into a branch B = k (H_in -+ H_c) gives the APPARENT loop in the external field:
//! the same coercive force H_c, the apparent slope
//!
//! ```text
//! k_app = 1 / (1/k + N/mu0)          [T / (A/m)]
//! ```
//!
//! and saturation B_s reached at |H| = H_c + B_s / k_app. The rod state is its induction B (tesla);
//! the branch it is on follows from B and H. The update is a rate-independent play operator:
//!
//! ```text
//! B_asc(H)  = clamp(k_app (H - H_c), -B_s, B_s)
//! B_desc(H) = clamp(k_app (H + H_c), -B_s, B_s)
//! B_new     = clamp(B_old, B_asc(H), B_desc(H))
//! ```
//!
//! so B rides the ascending branch while H rises, the descending one while H falls, and moves
//! horizontally (B constant) inside the loop after the field reverses. The rod's magnetic moment is
//! m = (B / mu0 - H) V e_rod; the neglected factor 1 / (1 - N) changes it by less than 0.2 % for
//! p > 40, and the rods feel only the geomagnetic field (the magnet's own field at the rods and
//! rod-rod interaction are not modelled).
//!
//! Loss per symmetric cycle of amplitude H_a along the rod (loop area times volume):
//! E = 4 H_c min(B_s, k_app (H_a - H_c)) V for H_a > H_c, and 0 otherwise (the rod then stays on a
//! horizontal chord of the loop).
//!
//! # Units
//! H in A/m, B in T, k and k_app in T/(A/m), volume in m^3, moments in A m^2, energy in J.
//!
//! # Frames
//! Rod axes and moments are in body axes.
//!
//! # References
//! - Paper eq. (1) (parallelogram model of the rods of TNS-0 No. 2): Ivanov, Ovchinnikov et
//!   al., Cosmic Research 57 (2019).
//! - Osborn, "Demagnetizing factors of the general ellipsoid", Phys. Rev. 67, 351 (1945): the
//!   prolate-spheroid factor, whose long-axis limit is (ln(2p) - 1)/p^2.
//! - Levesque, "Hysteresis rods for passive magnetic attitude control" and Ovchinnikov & Penkov,
//!   "Passive magnetic attitude control of small satellites: a survey" (the parallelogram loop and
//!   the apparent permeability of rods).

use nalgebra::Vector3;
use thiserror::Error;

use crate::spacecraft::{HysteresisRod, RodMaterial, Spacecraft};

/// Vacuum permeability (CODATA 2018), T m / A.
pub const MU0_T_M_PER_A: f64 = 1.256_637_062_12e-6;

/// Smallest elongation for which the long-rod demagnetising formula is used.
pub const MIN_ELONGATION: f64 = 10.0;

/// Errors of this module.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum HysteresisError {
    /// A rod's axis is zero or not finite.
    #[error("rod {index}: axis {axis:?} is not a finite non-zero vector")]
    BadAxis {
        /// Rod index in the spacecraft description.
        index: usize,
        /// The axis given.
        axis: [f64; 3],
    },
    /// A dimension or material constant is not finite and positive.
    #[error("rod {index}: {name} = {value} must be finite and positive")]
    NotPositive {
        /// Rod index.
        index: usize,
        /// Which quantity.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// The remanence exceeds the saturation induction.
    #[error("rod {index}: remanence {remanence_t} T exceeds saturation {saturation_t} T")]
    RemanenceAboveSaturation {
        /// Rod index.
        index: usize,
        /// B_r, T.
        remanence_t: f64,
        /// B_s, T.
        saturation_t: f64,
    },
    /// The rod is too short for the long-rod demagnetising formula.
    #[error(
        "rod {index}: elongation {elongation} is below {MIN_ELONGATION} (long-rod formula invalid)"
    )]
    ShortRod {
        /// Rod index.
        index: usize,
        /// length / sqrt(cross-section).
        elongation: f64,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, HysteresisError>;

/// Demagnetising factor along the axis of a long rod of elongation p (prolate-ellipsoid limit,
/// Osborn 1945): N = (ln(2p) - 1) / p^2.
pub fn demagnetising_factor(elongation: f64) -> f64 {
    ((2.0 * elongation).ln() - 1.0) / (elongation * elongation)
}

/// One rod with its apparent (shape-corrected) parallelogram loop.
#[derive(Debug, Clone, PartialEq)]
pub struct RodLoop {
    /// Unit axis, body axes.
    pub axis_body: Vector3<f64>,
    /// Volume, m^3.
    pub volume_m3: f64,
    /// Coercive force H_c, A/m.
    pub coercive_force_a_m: f64,
    /// Apparent branch slope k_app, T/(A/m).
    pub slope_app_t_per_a_m: f64,
    /// Saturation induction B_s, T.
    pub saturation_t: f64,
}

impl RodLoop {
    /// The apparent loop of a rod; `index` only labels errors.
    pub fn from_rod(index: usize, rod: &HysteresisRod) -> Result<Self> {
        let axis = rod.axis_body;
        let axis_body = axis
            .try_normalize(1e-12)
            .filter(|a| a.iter().all(|c| c.is_finite()))
            .ok_or(HysteresisError::BadAxis {
                index,
                axis: [axis.x, axis.y, axis.z],
            })?;
        let RodMaterial {
            coercive_force_a_m: hc,
            remanence_t: br,
            saturation_t: bs,
            ..
        } = &rod.material;
        let checks = [
            ("length_m", rod.length_m),
            ("cross_section_m2", rod.cross_section_m2),
            ("coercive_force_a_m", *hc),
            ("remanence_t", *br),
            ("saturation_t", *bs),
        ];
        for (name, value) in checks {
            if !(value.is_finite() && value > 0.0) {
                return Err(HysteresisError::NotPositive { index, name, value });
            }
        }
        if br > bs {
            return Err(HysteresisError::RemanenceAboveSaturation {
                index,
                remanence_t: *br,
                saturation_t: *bs,
            });
        }
        let elongation = rod.length_m / rod.cross_section_m2.sqrt();
        if elongation < MIN_ELONGATION {
            return Err(HysteresisError::ShortRod { index, elongation });
        }
        let slope_material = br / hc;
        let n = demagnetising_factor(elongation);
        let slope_app_t_per_a_m = 1.0 / (1.0 / slope_material + n / MU0_T_M_PER_A);
        Ok(Self {
            axis_body,
            volume_m3: rod.volume_m3(),
            coercive_force_a_m: *hc,
            slope_app_t_per_a_m,
            saturation_t: *bs,
        })
    }

    /// Ascending branch B_asc(H) = clamp(k_app (H - H_c), -B_s, B_s), T.
    #[inline]
    pub fn ascending_t(&self, h_a_m: f64) -> f64 {
        (self.slope_app_t_per_a_m * (h_a_m - self.coercive_force_a_m))
            .clamp(-self.saturation_t, self.saturation_t)
    }

    /// Descending branch B_desc(H) = clamp(k_app (H + H_c), -B_s, B_s), T.
    #[inline]
    pub fn descending_t(&self, h_a_m: f64) -> f64 {
        (self.slope_app_t_per_a_m * (h_a_m + self.coercive_force_a_m))
            .clamp(-self.saturation_t, self.saturation_t)
    }

    /// The play operator: the induction after the field along the rod moves to `h_a_m` from a state
    /// of induction `b_old_t`, B_new = clamp(B_old, B_asc(H), B_desc(H)), T.
    #[inline]
    pub fn play_t(&self, b_old_t: f64, h_a_m: f64) -> f64 {
        // B_asc <= B_desc always (H - H_c < H + H_c), so min/max is a valid clamp.
        b_old_t
            .max(self.ascending_t(h_a_m))
            .min(self.descending_t(h_a_m))
    }

    /// Magnetic moment along the axis, m = (B / mu0 - H) V, A m^2.
    #[inline]
    pub fn moment_a_m2(&self, b_t: f64, h_a_m: f64) -> f64 {
        (b_t / MU0_T_M_PER_A - h_a_m) * self.volume_m3
    }

    /// Energy lost per symmetric cycle of amplitude `h_amplitude_a_m` along the rod, J:
    /// 4 H_c min(B_s, k_app (H_a - H_c)) V when H_a > H_c, else 0.
    pub fn loss_per_cycle_j(&self, h_amplitude_a_m: f64) -> f64 {
        let h_excess = h_amplitude_a_m.abs() - self.coercive_force_a_m;
        if h_excess <= 0.0 {
            return 0.0;
        }
        let b_peak_t = (self.slope_app_t_per_a_m * h_excess).min(self.saturation_t);
        4.0 * self.coercive_force_a_m * b_peak_t * self.volume_m3
    }
}

/// All the rods of a spacecraft.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RodSet {
    rods: Vec<RodLoop>,
}

impl RodSet {
    /// The rods of a spacecraft description.
    pub fn from_spacecraft(spacecraft: &Spacecraft) -> Result<Self> {
        Self::from_rods(&spacecraft.rods)
    }

    /// A set from rod descriptions.
    pub fn from_rods(rods: &[HysteresisRod]) -> Result<Self> {
        let rods = rods
            .iter()
            .enumerate()
            .map(|(i, r)| RodLoop::from_rod(i, r))
            .collect::<Result<_>>()?;
        Ok(Self { rods })
    }

    /// The rods' loops.
    pub fn rods(&self) -> &[RodLoop] {
        &self.rods
    }

    /// Number of rods.
    pub fn len(&self) -> usize {
        self.rods.len()
    }

    /// True when there are no rods.
    pub fn is_empty(&self) -> bool {
        self.rods.is_empty()
    }

    /// Applies the play operator to every rod for the external field `h_body_a_m` (body axes, A/m),
    /// writing the new inductions (T) into `b_t` in place.
    pub fn play_in_place(&self, b_t: &mut [f64], h_body_a_m: &Vector3<f64>) {
        for (rod, b) in self.rods.iter().zip(b_t.iter_mut()) {
            *b = rod.play_t(*b, rod.axis_body.dot(h_body_a_m));
        }
    }

    /// Inductions of demagnetised rods (B = 0) brought onto the loop at the field `h_body_a_m`, T.
    pub fn demagnetised_b_t(&self, h_body_a_m: &Vector3<f64>) -> Vec<f64> {
        let mut b_t = vec![0.0; self.rods.len()];
        self.play_in_place(&mut b_t, h_body_a_m);
        b_t
    }

    /// Magnetic energy exchanged with the rotation, J: sum of V (B^2 / (2 k_app) - B H + mu0 H^2 / 2)
    /// at the field `h_body_a_m`. Kinetic energy plus this never increases under the rods' torque
    /// (its rate is -H_c |dB/dt| V per rod), while kinetic energy alone swings by about
    /// V B^2 / (2 k_app) within a cycle as the rods store and return energy.
    pub fn exchange_energy_j(&self, b_t: &[f64], h_body_a_m: &Vector3<f64>) -> f64 {
        let per_rod = |(rod, b): (&RodLoop, &f64)| {
            let h = rod.axis_body.dot(h_body_a_m);
            let stored = b * b / (2.0 * rod.slope_app_t_per_a_m);
            rod.volume_m3 * (stored - b * h + 0.5 * MU0_T_M_PER_A * h * h)
        };
        self.rods.iter().zip(b_t).map(per_rod).sum()
    }

    /// Total loss per cycle (J) when the field along EVERY rod cycles with amplitude `h_amplitude_a_m`.
    pub fn loss_per_cycle_j(&self, h_amplitude_a_m: f64) -> f64 {
        self.rods
            .iter()
            .map(|r| r.loss_per_cycle_j(h_amplitude_a_m))
            .sum()
    }
}

/// Test support: a plausible rod set of TNS-0 No. 2 (the real values live in the spacecraft file).
///
/// 24 rods of 79NM permalloy, 1 mm x 1 mm, 12 lengths equally spaced from 42 to 164 mm, one rod of
/// each length along body X and one along body Y. H_c = 2 A/m (paper), B_s = 0.75 T (79NM data
/// sheets give 0.7..0.8 T), B_r = 0.35 T (about half of B_s). With these the apparent slope is set by
/// demagnetisation (N/mu0 = 140..1550 (A/m)/T against 1/k = 5.7 (A/m)/T), so B_r hardly matters: the
/// set loses 3.0e-6 J per cycle at 40 A/m along every rod (paper: 1.9e-6 J), and B_r = 0.05 T would
/// still give 2.6e-6 J.
pub fn tns0_2_rods() -> Vec<HysteresisRod> {
    let material = RodMaterial {
        name: "79NM".into(),
        coercive_force_a_m: 2.0,
        remanence_t: 0.35,
        saturation_t: 0.75,
    };
    let lengths_m = (0..12).map(|i| (42.0 + f64::from(i) * (164.0 - 42.0) / 11.0) * 1e-3);
    lengths_m
        .flat_map(|length_m| {
            [Vector3::x(), Vector3::y()].map(|axis_body| HysteresisRod {
                axis_body,
                length_m,
                cross_section_m2: 1e-6,
                material: material.clone(),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Loss of the simulated cycle against the closed form: the trapezoid sum of H dB over 20000
    /// samples per cycle misses the corners of the loop by O(1/n^2) and the kinks by O(1/n).
    const LOSS_TOL_REL: f64 = 1e-3;
    /// Round-off of summing 10^4 products of ~1e-5 J terms; energy "gained" below this is noise, J.
    const ENERGY_NOISE_J: f64 = 1e-18;

    fn rod(length_m: f64) -> RodLoop {
        let r = tns0_2_rods()
            .into_iter()
            .find(|r| (r.length_m - length_m).abs() < 1e-9)
            .unwrap();
        RodLoop::from_rod(0, &r).unwrap()
    }

    /// V * sum(H dB) over the second cycle of a sinusoid of amplitude h_a, J (midpoint rule in H).
    fn simulated_cycle_loss_j(r: &RodLoop, h_a: f64, n: usize) -> f64 {
        let h_at = |k: usize| h_a * (std::f64::consts::TAU * k as f64 / n as f64).sin();
        let mut b = 0.0;
        for k in 0..=n {
            b = r.play_t(b, h_at(k));
        }
        let mut work = 0.0;
        for k in n + 1..=2 * n {
            let b_new = r.play_t(b, h_at(k));
            work += 0.5 * (h_at(k) + h_at(k - 1)) * (b_new - b);
            b = b_new;
        }
        work * r.volume_m3
    }

    #[test]
    fn slow_cycle_loses_the_loop_area() {
        for (length_m, h_a) in [(0.164, 40.0), (0.042, 40.0), (0.164, 3.0), (0.164, 4000.0)] {
            let r = rod(length_m);
            let expected = r.loss_per_cycle_j(h_a);
            let got = simulated_cycle_loss_j(&r, h_a, 20_000);
            assert!(expected > 0.0);
            assert!(
                (got - expected).abs() < LOSS_TOL_REL * expected,
                "L={length_m} Ha={h_a}: {got:e} vs {expected:e}"
            );
        }
    }

    #[test]
    fn loss_closed_form_cases() {
        let r = rod(0.164);
        assert!(
            r.loss_per_cycle_j(1.9).abs() < ENERGY_NOISE_J,
            "below Hc: no loss"
        );
        let saturated = 4.0 * r.coercive_force_a_m * r.saturation_t * r.volume_m3;
        assert!((r.loss_per_cycle_j(1e5) - saturated).abs() < 1e-12 * saturated);
    }

    #[test]
    fn tns0_2_set_loss_near_paper() {
        // Paper: 1.9e-6 J per cycle; the shape-limited model gives 3.0e-6 J (see tns0_2_rods).
        const SET_LOSS_J: f64 = 3.017e-6;
        const SET_LOSS_TOL_J: f64 = 0.01e-6; // the three digits quoted in the docs
        let set = RodSet::from_rods(&tns0_2_rods()).unwrap();
        assert_eq!(set.len(), 24);
        let loss = set.loss_per_cycle_j(40.0);
        assert!((loss - SET_LOSS_J).abs() < SET_LOSS_TOL_J, "{loss:e}");
    }

    #[test]
    fn rejects_bad_rods() {
        let mut r = tns0_2_rods()[0].clone();
        r.length_m = 0.005;
        assert!(matches!(
            RodLoop::from_rod(3, &r),
            Err(HysteresisError::ShortRod { index: 3, .. })
        ));
        let mut r = tns0_2_rods()[0].clone();
        r.material.remanence_t = 1.0;
        assert!(matches!(
            RodLoop::from_rod(0, &r),
            Err(HysteresisError::RemanenceAboveSaturation { .. })
        ));
        let mut r = tns0_2_rods()[0].clone();
        r.axis_body = Vector3::zeros();
        assert!(matches!(
            RodLoop::from_rod(0, &r),
            Err(HysteresisError::BadAxis { .. })
        ));
    }

    proptest! {
        /// Along any field history the rod only dissipates: the work done on it, sum of H dB, is at
        /// least the change of the stored energy B^2 / (2 k_app) (the play operator's dissipation
        /// inequality; equality would mean a lossless rod, a deficit an energy gain).
        #[test]
        fn field_histories_never_gain_energy(hs in proptest::collection::vec(-200.0f64..200.0, 2..40),
                b0 in -0.3f64..0.3, rod_i in 0usize..24) {
            const SUBSTEPS: u32 = 200;
            let r = RodLoop::from_rod(0, &tns0_2_rods()[rod_i]).unwrap();
            let stored_j_m3 = |b: f64| b * b / (2.0 * r.slope_app_t_per_a_m);
            let mut b = r.play_t(b0, hs[0]);
            let b_first = b;
            let (mut work, mut kink_tol) = (0.0, 0.0);
            for pair in hs.windows(2) {
                let dh = (pair[1] - pair[0]) / f64::from(SUBSTEPS);
                // The trapezoid rule errs only on a substep holding a kink (branch entry or exit),
                // by at most k_app dh^2 / 2; a segment holds at most two kinks.
                kink_tol += r.slope_app_t_per_a_m * dh * dh;
                for s in 1..=SUBSTEPS {
                    let (h0, h1) = (pair[0] + dh * f64::from(s - 1), pair[0] + dh * f64::from(s));
                    let b_new = r.play_t(b, h1);
                    work += 0.5 * (h0 + h1) * (b_new - b);
                    b = b_new;
                }
            }
            let dissipated = work - (stored_j_m3(b) - stored_j_m3(b_first));
            let margin_j = (dissipated + kink_tol) * r.volume_m3;
            prop_assert!(margin_j >= -ENERGY_NOISE_J, "{dissipated:e} J/m^3 (tol {kink_tol:e})");
        }
    }
}
