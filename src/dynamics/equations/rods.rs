//! The hysteresis rods of the equations of motion: the runs of rods along one axis, and the play operator
//! of [`RodLoop::play_t`] decided on the values and applied in the fit's scalar.
//!
//! The play operator is piecewise linear in the field: a rod keeps its induction, follows one of
//! its two branches, or sits at saturation. Which of these holds is decided once on the values
//! (`f64`), with the comparisons of `max(b_old, asc).min(desc)`, and only the branch taken is
//! evaluated in the scalar. The moment of a run of rods is then one sum of the held inductions
//! plus one linear function of the field: a handful of scalar operations per run, not a dozen per
//! rod, which matters in jets (the rods were most of the derivative's cost).
//!
//! # Units
//! Inductions in T, field strengths in A/m, volumes in m^3, moments in A m^2.

use super::Scalar;
use crate::dynamics::hysteresis::{MU0_T_M_PER_A, RodLoop};

/// Consecutive rods along one axis.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct RodRun {
    pub(super) axis_body: [f64; 3],
    pub(super) rods: std::ops::Range<usize>,
    /// Total volume of the run's rods, m^3.
    volume_m3: f64,
    /// Per rod of the run: `V / mu0` and `k_app V / mu0` (the weights of its moment), and
    /// `1 / k_app`, A/m per T.
    weights: Vec<(f64, f64, f64)>,
}

/// The runs of consecutive rods with the same axis.
pub(super) fn rod_runs(rods: &[RodLoop]) -> Vec<RodRun> {
    let mut runs: Vec<RodRun> = vec![];
    for (k, rod) in rods.iter().enumerate() {
        let a = [rod.axis_body.x, rod.axis_body.y, rod.axis_body.z];
        match runs.last_mut() {
            // the same axis, to the bit (one group of the spacecraft file)
            Some(run) if run.axis_body.map(f64::to_bits) == a.map(f64::to_bits) => {
                run.rods.end = k + 1;
                run.volume_m3 += rod.volume_m3;
                run.weights.push(weights(rod));
            }
            _ => runs.push(RodRun {
                axis_body: a,
                rods: k..k + 1,
                volume_m3: rod.volume_m3,
                weights: vec![weights(rod)],
            }),
        }
    }
    runs
}

fn weights(rod: &RodLoop) -> (f64, f64, f64) {
    let w = rod.volume_m3 / MU0_T_M_PER_A;
    (
        w,
        rod.slope_app_t_per_a_m * w,
        rod.slope_app_t_per_a_m.recip(),
    )
}

/// Where the play operator leaves a rod.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Branch {
    /// The induction at the step start is kept.
    Held,
    /// On a branch, `B = k_app (H + offset_a_m)`: `offset_a_m` is `-H_c` ascending, `+H_c`
    /// descending.
    Line { offset_a_m: f64 },
    /// At the induction `b_t` (plus or minus saturation).
    Saturated { b_t: f64 },
}

/// One branch of the loop, ascending (`offset_a_m = -H_c`) or descending (`+H_c`), clamped to
/// saturation with the comparisons of `b.max(-B_s).min(B_s)`; with its value, T.
fn branch_of(rod: &RodLoop, h_a_m: f64, offset_a_m: f64) -> (Branch, f64) {
    let bs = rod.saturation_t;
    let raw = (h_a_m + offset_a_m) * rod.slope_app_t_per_a_m;
    if raw < -bs {
        (Branch::Saturated { b_t: -bs }, -bs)
    } else if raw > bs {
        (Branch::Saturated { b_t: bs }, bs)
    } else {
        (Branch::Line { offset_a_m }, raw)
    }
}

/// The play operator's case for a rod of induction `b_old_t` at the field `h_a_m` along it: the
/// same comparisons, in the same order, as `b_old.max(asc).min(desc)` on the values.
fn play_branch(rod: &RodLoop, b_old_t: f64, h_a_m: f64) -> Branch {
    let hc = rod.coercive_force_a_m;
    let (asc, asc_t) = branch_of(rod, h_a_m, -hc);
    let (desc, desc_t) = branch_of(rod, h_a_m, hc);
    let (kept, kept_t) = if b_old_t < asc_t {
        (asc, asc_t)
    } else {
        (Branch::Held, b_old_t)
    };
    if kept_t > desc_t { desc } else { kept }
}

/// The induction of a rod after the play operator: `branch` applied in the scalar.
fn apply<T: Scalar>(rod: &RodLoop, branch: Branch, b_old_t: T, h_a_m: T) -> T {
    match branch {
        Branch::Held => b_old_t,
        Branch::Line { offset_a_m } => (h_a_m + offset_a_m) * rod.slope_app_t_per_a_m,
        Branch::Saturated { b_t } => T::from(b_t),
    }
}

/// The play operator of one rod in the scalar (see [`RodLoop::play_t`]).
pub(super) fn play<T: Scalar>(rod: &RodLoop, b_old_t: T, h_a_m: T) -> T {
    apply(
        rod,
        play_branch(rod, b_old_t.re(), h_a_m.re()),
        b_old_t,
        h_a_m,
    )
}

/// Relative margin by which [`HeldRun`]'s interval lies inside the one where the play holds every
/// rod, against the round-off of the play's own comparisons (of order 1e-16 relative).
const HELD_MARGIN_REL: f64 = 1e-9;

/// Where every rod of a run keeps its induction: an interval of the field along the axis inside
/// the one where the play operator holds them all (rod by rod `|H - B / k_app| < H_c`, with the
/// margin [`HELD_MARGIN_REL`], so that the play's comparisons in rounded arithmetic agree), and
/// the sum of `V B / mu0` over the rods there. Between two plays the rods' inductions do not
/// change while the stages of a step evaluate the moment several times: within the interval, a
/// stage's moment is one product (most of a slow pass's evaluations, half a fast tumble's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct HeldRun<T> {
    lo_a_m: f64,
    hi_a_m: f64,
    held: T,
}

/// The [`HeldRun`] of a run of rods of inductions `b_t` (one per rod of the spacecraft), with
/// each rod's own interval (the same margin) pushed to `intervals_a_m`; an empty interval for a
/// rod whose induction is beyond saturation or not finite.
pub(super) fn held_run<T: Scalar>(
    rods: &[RodLoop],
    run: &RodRun,
    b_t: &[T],
    intervals_a_m: &mut Vec<[f64; 2]>,
) -> HeldRun<T> {
    let mut held = T::from(0.0);
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    let range = run.rods.clone();
    for ((rod, b), &(w, _, inv_k)) in rods[range.clone()]
        .iter()
        .zip(&b_t[range])
        .zip(&run.weights)
    {
        // the same sum, in the same order, as the held rods' in `run_moment_a_m2`
        held += *b * w;
        let centre = b.re() * inv_k;
        let hc = rod.coercive_force_a_m;
        let rod_interval = if b.re().abs() <= rod.saturation_t && (centre + hc).is_finite() {
            let margin = HELD_MARGIN_REL * (centre.abs() + hc);
            [centre - hc + margin, centre + hc - margin]
        } else {
            [f64::INFINITY, f64::NEG_INFINITY]
        };
        lo = lo.max(rod_interval[0]);
        hi = hi.min(rod_interval[1]);
        intervals_a_m.push(rod_interval);
    }
    HeldRun {
        lo_a_m: lo,
        hi_a_m: hi,
        held,
    }
}

/// The moment along the axis of a run of rods, A m^2: the sum of `(B / mu0 - H) V` over its rods,
/// each rod's induction `B` the play of `b_old_t` (its state at the step start) at the field
/// `h_a_m` along the axis; `held` the run's [`HeldRun`] at those inductions and `intervals_a_m`
/// each rod's (one per rod of the spacecraft, [`held_run`]'s).
pub(super) fn run_moment_a_m2<T: Scalar>(
    rods: &[RodLoop],
    run: &RodRun,
    b_old_t: &[T],
    (held_run, intervals_a_m): (&HeldRun<T>, &[[f64; 2]]),
    h_a_m: T,
) -> T {
    let h = h_a_m.re();
    if h >= held_run.lo_a_m && h <= held_run.hi_a_m {
        // every rod held: the loop's result with no rod on a branch or saturated, to the bit
        return held_run.held + h_a_m * (0.0 - run.volume_m3) + 0.0;
    }
    // sum of V B / mu0 over the held rods (in the scalar), of V k_app / mu0 over the rods on a
    // branch (the slope in H), and of the constant parts
    let mut held = T::from(0.0);
    let mut slope_m3_per_mu0 = 0.0;
    let mut constant_a_m2 = 0.0;
    let range = run.rods.clone();
    for (((rod, b_old), &(w, s, _)), &[lo, hi]) in rods[range.clone()]
        .iter()
        .zip(&b_old_t[range.clone()])
        .zip(&run.weights)
        .zip(&intervals_a_m[range])
    {
        // inside its own interval a rod is held: the play's comparisons need not be made
        let branch = if h >= lo && h <= hi {
            Branch::Held
        } else {
            play_branch(rod, b_old.re(), h)
        };
        match branch {
            Branch::Held => held += *b_old * w,
            Branch::Line { offset_a_m } => {
                slope_m3_per_mu0 += s;
                constant_a_m2 += s * offset_a_m;
            }
            Branch::Saturated { b_t } => constant_a_m2 += b_t * w,
        }
    }
    held + h_a_m * (slope_m3_per_mu0 - run.volume_m3) + constant_a_m2
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::jet::Jet;
    use proptest::prelude::*;

    fn rod(length_m: f64) -> RodLoop {
        RodLoop {
            axis_body: nalgebra::Vector3::x(),
            volume_m3: 1e-6 * length_m,
            coercive_force_a_m: 12.0,
            slope_app_t_per_a_m: 2e-3 / length_m.max(0.04),
            saturation_t: 0.75,
        }
    }

    /// The moment with the run's [`HeldRun`] at the inductions `b`.
    fn moment<T: Scalar>(rods: &[RodLoop], run: &RodRun, b: &[T], h: T) -> T {
        let mut intervals = vec![];
        let held = held_run(rods, run, b, &mut intervals);
        run_moment_a_m2(rods, run, b, (&held, &intervals), h)
    }

    /// The moment rod by rod: a [`HeldRun`] whose interval is empty.
    fn moment_rod_by_rod<T: Scalar>(rods: &[RodLoop], run: &RodRun, b: &[T], h: T) -> T {
        let none = HeldRun {
            lo_a_m: f64::INFINITY,
            hi_a_m: f64::NEG_INFINITY,
            held: T::from(0.0),
        };
        let empty = vec![[f64::INFINITY, f64::NEG_INFINITY]; b.len()];
        run_moment_a_m2(rods, run, b, (&none, &empty), h)
    }

    /// Four rods each `offsets_a_m` from a common centre `c_a_m` on the field axis (their
    /// inductions `k_app (c + offset)` within saturation): the jets of the inductions carry
    /// derivatives `(1, -1)` times the induction.
    fn rods_near(c_a_m: f64, offsets_a_m: &[f64]) -> (Vec<RodLoop>, Vec<Jet<2>>) {
        let rods: Vec<RodLoop> = [0.042, 0.075, 0.12, 0.164]
            .iter()
            .map(|&l| rod(l))
            .collect();
        let b = rods
            .iter()
            .zip(offsets_a_m)
            .map(|(r, d)| {
                let v = (r.slope_app_t_per_a_m * (c_a_m + d)).clamp(-0.75, 0.75);
                Jet {
                    re: v,
                    eps: [v, -v],
                }
            })
            .collect();
        (rods, b)
    }

    #[test]
    fn a_run_whose_rods_are_all_held_takes_the_held_sum() {
        let (rods, b) = rods_near(10.0, &[0.5, -0.5, 1.0, -1.0]);
        let runs = rod_runs(&rods);
        let held = held_run(&rods, &runs[0], &b, &mut vec![]);
        // every rod held for |H - B / k| < H_c = 12 A/m
        assert!(held.lo_a_m > -1.0 && held.lo_a_m < 0.0, "{held:?}");
        assert!(held.hi_a_m > 20.0 && held.hi_a_m < 21.0, "{held:?}");
        let h = Jet::<2>::variable(10.0, 1);
        let (fast, slow) = (
            moment(&rods, &runs[0], &b, h),
            moment_rod_by_rod(&rods, &runs[0], &b, h),
        );
        assert_eq!(fast.re.to_bits(), slow.re.to_bits());
        assert_eq!(fast.eps.map(f64::to_bits), slow.eps.map(f64::to_bits));
    }

    proptest! {
        /// Inside or outside its held interval, near its edges too, a run's moment is the one
        /// summed rod by rod, value and derivatives to the bit.
        #[test]
        fn the_held_sum_is_the_rod_by_rod_moment(c in -60.0f64..60.0,
                offsets in proptest::collection::vec(-8.0f64..8.0, 4), dh in -25.0f64..25.0) {
            let (rods, b) = rods_near(c, &offsets);
            let runs = rod_runs(&rods);
            let h = Jet::<2>::variable(c + dh, 0);
            let (fast, slow) = (moment(&rods, &runs[0], &b, h),
                moment_rod_by_rod(&rods, &runs[0], &b, h));
            prop_assert_eq!(fast.re.to_bits(), slow.re.to_bits());
            prop_assert_eq!(fast.eps.map(f64::to_bits), slow.eps.map(f64::to_bits));
        }

        /// The branch-decided play is `RodLoop::play_t` to the bit, on the loop, beyond
        /// saturation and on both branches.
        #[test]
        fn play_is_the_rods_play_operator(b_old in -0.75f64..0.75, h in -2000.0f64..2000.0,
                                          len in 0.04f64..0.2) {
            let r = rod(len);
            prop_assert_eq!(play(&r, b_old, h).to_bits(), r.play_t(b_old, h).to_bits());
        }

        /// The run's moment is the sum of the rods' `moment_a_m2` of their play (round-off), and
        /// its derivative in H is the finite difference's away from the kinks.
        #[test]
        fn run_moment_is_the_sum_of_the_rods_moments(
            b in proptest::collection::vec(-0.75f64..0.75, 4), h in -600.0f64..600.0) {
            let rods: Vec<RodLoop> = [0.042, 0.075, 0.12, 0.164].iter().map(|&l| rod(l)).collect();
            let runs = rod_runs(&rods);
            prop_assert_eq!(runs.len(), 1);
            let direct: f64 = rods.iter().zip(&b)
                .map(|(r, &b0)| r.moment_a_m2(r.play_t(b0, h), h)).sum();
            let m = moment(&rods, &runs[0], &b, h);
            prop_assert!((m - direct).abs() <= 1e-12 * (1.0 + direct.abs()), "{} vs {}", m, direct);
            let jet = moment(&rods, &runs[0], &b.iter().map(|&v| Jet::<1>::constant(v))
                .collect::<Vec<_>>(), Jet::<1>::variable(h, 0));
            prop_assert_eq!(jet.re.to_bits(), m.to_bits());
            let dh = 1e-4;
            let fd = (moment(&rods, &runs[0], &b, h + dh)
                - moment(&rods, &runs[0], &b, h - dh)) / (2.0 * dh);
            let same_case = rods.iter().zip(&b).all(|(r, &b0)|
                play_branch(r, b0, h - dh) == play_branch(r, b0, h + dh));
            if same_case {
                prop_assert!((jet.eps[0] - fd).abs() <= 1e-6 * (1.0 + fd.abs()), "{} vs {}", jet.eps[0], fd);
            }
        }
    }
}
