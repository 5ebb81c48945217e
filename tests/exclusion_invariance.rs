//! Issue 11's property: a cell the screening leaves out is left out everywhere. Replacing its value
//! by any other value the screening also rejects leaves the telemetry every estimator reads (the
//! pass with its exclusion mask applied) identical, and the magnetometer calibration unchanged within
//! 1e-9 relative.
//!
//! On the bundled settling pass (1200 samples at 1 Hz), one magnetometer cell gets a spike of any
//! size from 20 000 nT to the physical range (and past it: out of range), and one photodiode cell
//! any value at or below 0 or at or above the ADC full scale.

use std::path::{Path, PathBuf};

use calval::io::telemetry::Telemetry;
use calval::pipeline::{PassContext, calibrate_pass};
use calval::spacecraft::Spacecraft;
use proptest::prelude::*;

/// Relative agreement of the calibrations (identical inputs give identical bits; the bound leaves
/// room for nothing but the summation order, which is fixed).
const SAME_REL: f64 = 1e-9;
const ROW: usize = 600;
const PD_ROW: usize = 700;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn spacecraft() -> (PathBuf, Spacecraft) {
    let path = root().join("calib/tns0-2/spacecraft.toml");
    let sc = Spacecraft::read_toml(&path).unwrap();
    (path, sc)
}

/// The settling pass with magnetometer cell (ROW, `axis`) shifted by `spike_nt` and photodiode 1's
/// cell at PD_ROW set to `pd_counts`, loaded as a pass.
fn load(dir: &Path, axis: usize, spike_nt: f64, pd_counts: f64) -> PassContext {
    let (sc_path, sc) = spacecraft();
    let tel_path = root().join("fixtures/passes/settling-2017-09-24/telemetry.csv");
    let mut t = Telemetry::read(&tel_path, &sc.columns).unwrap();
    t.mag_nt[ROW][axis] = t.mag_nt[ROW][axis].map(|v| v + spike_nt);
    t.photodiodes[PD_ROW][0] = Some(pd_counts);
    let path = dir.join(format!("t-{axis}-{spike_nt}-{pd_counts}.csv"));
    std::fs::write(&path, t.to_csv_string(&sc.columns)).unwrap();
    PassContext::load(
        &sc_path,
        &path,
        Some(&root().join("fixtures/tle/iss-2017.tle")),
    )
    .unwrap()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= SAME_REL * a.abs().max(b.abs()).max(1.0)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    #[test]
    fn an_excluded_cell_changes_nothing(
        axis in 0usize..3,
        size_nt in 20_000.0f64..2.0e6,
        negative in any::<bool>(),
        pd_counts in prop_oneof![-50.0f64..=0.0, 4095.0f64..6000.0],
    ) {
        let dir = tempfile::tempdir().unwrap();
        let spike_nt = if negative { -size_nt } else { size_nt };
        let mut reference = load(dir.path(), axis, 30_000.0, 0.0);
        let mut other = load(dir.path(), axis, spike_nt, pd_counts);
        prop_assert!(other.mask.mag_excluded(ROW), "the spike is left out");
        prop_assert!(other.mask.reason(3, PD_ROW).is_some(), "the photodiode cell is left out");
        let a = calibrate_pass(&mut reference, None).unwrap();
        let b = calibrate_pass(&mut other, None).unwrap();
        prop_assert_eq!(&reference.telemetry, &other.telemetry, "what the estimators read");
        for i in 0..3 {
            prop_assert!(close(a.bias_nt[i], b.bias_nt[i]), "bias {i}: {} vs {}", a.bias_nt[i], b.bias_nt[i]);
            for j in 0..3 {
                prop_assert!(close(a.matrix[(i, j)], b.matrix[(i, j)]), "matrix {i}{j}");
            }
        }
    }
}
