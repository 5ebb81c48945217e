//! The residual blocks of [`super::FitProblem`]: one per sample's field, Sun direction and
//! photodiode equation, then the priors, built one sample at a time and visited in order.

use nalgebra::{DVector, Matrix3, Vector3};

use super::{FitProblem, vec3};
use crate::attitude::model::Trajectory;

/// One sample's residual before the loss, in sigmas, with what it needs for the Jacobian: three
/// components (a field or a Sun direction), or one (a photodiode's Sun equation, in `r[0]`).
pub(super) struct Block {
    pub(super) k: usize,
    pub(super) r: Vector3<f64>,
    /// Components of the residual used: 3, or 1 for a photodiode.
    pub(super) rows: usize,
    pub(super) kind: Kind,
    /// Derivative of the residual with respect to the time offset, sigmas per second, negated.
    pub(super) p_dot: Vector3<f64>,
    /// Maps a body-axes difference (calibrated minus predicted) to the residual's axes: the
    /// identity, or for the vector residual the whitening `K^-1 D` (module docs).
    pub(super) white: Matrix3<f64>,
}

/// What the blocks of every sample share at one point ([`FitProblem::block_shared`]).
#[derive(Clone, Copy)]
struct BlockShared {
    sigma_nt: f64,
    dt: f64,
    white: Matrix3<f64>,
}

#[derive(Clone, Copy)]
pub(super) enum Kind {
    /// Vector residual (joint calibration): predicted = A b_orb_nt, sigma in nT.
    Vector { sigma_nt: f64 },
    /// Direction residual: predicted = A b_orb_unit, sigma in rad.
    Direction { sigma_rad: f64 },
    /// Sun residual.
    Sun { sigma_rad: f64 },
    /// A photodiode's Sun equation or bound (`sun_photodiodes`): predicted = A s_orb, projected
    /// on the normal by the block's `white`; `offset` the photodiode's fitted offset column, for a
    /// lit equation when offsets are fitted.
    Photodiode {
        sigma: f64,
        offset: Option<usize>,
        bias_orb: [f64; 3],
    },
    /// The Gaussian prior of a photodiode offset (parameter `column`): `r = b / sigma`.
    OffsetPrior { sigma: f64, column: usize },
}

impl FitProblem<'_> {
    /// What the blocks of every sample share at the parameters: the magnetometer's sigma (nT),
    /// the time offset (s) and the whitening of the vector residual.
    fn block_shared(&self, theta: &DVector<f64>) -> BlockShared {
        BlockShared {
            sigma_nt: self.calibration.noise_sigma_nt,
            dt: self.time_offset_s(theta),
            white: if self.layout.calib && self.whiten {
                self.whitening(theta)
            } else {
                Matrix3::identity()
            },
        }
    }

    /// The blocks of sample k: its field, its Sun direction, its photodiode equations.
    fn sample_blocks(
        &self,
        theta: &DVector<f64>,
        traj: &Trajectory<f64>,
        k: usize,
        shared: &BlockShared,
        out: &mut Vec<Block>,
    ) {
        let BlockShared {
            sigma_nt,
            dt,
            white,
        } = *shared;
        let mut push = |meas: Vector3<f64>, kind: Kind| {
            let sigma = self.target(k, kind).1;
            let (p, d) = self.predicted(traj, k, kind, dt);
            let w = match kind {
                Kind::Vector { .. } => white,
                _ => Matrix3::identity(),
            };
            out.push(Block {
                k,
                r: w * (meas - vec3(&p)) / sigma,
                rows: 3,
                kind,
                p_dot: w * vec3(&d) / sigma,
                white: w,
            });
        };
        if let Some(b_cal) = self.calibrated_body_nt(theta, k) {
            if self.layout.calib {
                push(b_cal, Kind::Vector { sigma_nt });
            } else {
                let sigma_rad = sigma_nt / self.input.b_orb_nt[k].norm();
                push(b_cal.normalize(), Kind::Direction { sigma_rad });
            }
        }
        if let Some(Some(s)) = self.input.sun_body.get(k) {
            push(
                s.sun_body_unit,
                Kind::Sun {
                    sigma_rad: s.sigma_rad,
                },
            );
        }
        self.photodiode_blocks(theta, traj, k, dt, out);
    }

    /// The number of blocks of sample k ([`Self::sample_blocks`]) and of their residual rows.
    fn sample_counts(&self, k: usize) -> (usize, usize) {
        let field = usize::from(self.input.reading(k).is_some());
        let sun = usize::from(matches!(self.input.sun_body.get(k), Some(Some(_))));
        let photodiodes = self.input.photodiode_equations(k).len();
        (field + sun + photodiodes, 3 * (field + sun) + photodiodes)
    }

    /// The number of blocks of the arc (its samples', then the priors') and of their rows.
    pub(super) fn block_counts(&self, theta: &DVector<f64>) -> (usize, usize) {
        let mut priors = vec![];
        self.prior_blocks(theta, &mut priors);
        (self.start..self.end)
            .map(|k| self.sample_counts(k))
            .fold((priors.len(), priors.len()), |(n, rows), (dn, dr)| {
                (n + dn, rows + dr)
            })
    }

    /// Visits the blocks `range` (indices among the samples' blocks in time order, then the
    /// priors'), each with its first residual row. They are built one sample at a time: a long
    /// pass's blocks are never all held.
    pub(super) fn each_block(
        &self,
        theta: &DVector<f64>,
        traj: &Trajectory<f64>,
        range: std::ops::Range<usize>,
        mut visit: impl FnMut(&Block, usize),
    ) {
        let shared = self.block_shared(theta);
        let (mut index, mut row) = (0, 0);
        let mut buf = Vec::with_capacity(8);
        let mut take = |buf: &[Block], index: &mut usize, row: &mut usize| {
            for b in buf {
                if range.contains(index) {
                    visit(b, *row);
                }
                *index += 1;
                *row += b.rows;
            }
        };
        for k in self.start..self.end {
            if index >= range.end {
                return;
            }
            let (n, rows) = self.sample_counts(k);
            if index + n <= range.start {
                (index, row) = (index + n, row + rows);
                continue;
            }
            buf.clear();
            self.sample_blocks(theta, traj, k, &shared, &mut buf);
            debug_assert_eq!(buf.len(), n);
            take(&buf, &mut index, &mut row);
        }
        buf.clear();
        self.prior_blocks(theta, &mut buf);
        take(&buf, &mut index, &mut row);
    }
}
