//! The telemetry simulator: the committed small passes regenerate byte for byte, the same seed gives
//! the same bytes, and the telemetry is consistent with the truth and the sensor error models.

use std::path::PathBuf;
use std::process::Command;

use calval::io::telemetry::Telemetry;
use calval::simulate::{Scenario, SimulatedPass, simulate};
use calval::spacecraft::Spacecraft;
use nalgebra::{Matrix3, Vector3};

const SMALL_PASSES: [&str; 3] = [
    "fast-tumble-2017-08-19",
    "rotation-y-2017-08-28",
    "settling-2017-09-24",
];
const MAG_CSV_ROUNDING_NT: f64 = 0.05; // the CSV keeps 0.1 nT

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn spacecraft() -> Spacecraft {
    Spacecraft::read_toml(&root().join("calib/tns0-2/spacecraft.toml")).unwrap()
}

fn run(name: &str) -> (Spacecraft, SimulatedPass) {
    let sc = spacecraft();
    let scenario = Scenario::read(&root().join(format!("fixtures/scenarios/{name}.toml"))).unwrap();
    let pass = simulate(&sc, &scenario).unwrap();
    (sc, pass)
}

#[test]
fn committed_small_passes_regenerate_unchanged() {
    for name in SMALL_PASSES {
        let (sc, pass) = run(name);
        let committed =
            std::fs::read_to_string(root().join(format!("fixtures/passes/{name}/telemetry.csv")))
                .unwrap();
        assert!(
            pass.telemetry.to_csv_string(&sc.columns) == committed,
            "{name}: regenerated telemetry differs from fixtures/passes/{name}/telemetry.csv \
             (regenerate with `calval simulate` if the change is intended)"
        );
    }
}

#[test]
fn same_seed_same_bytes() {
    let (sc, a) = run("fast-tumble-2017-08-19");
    let (_, b) = run("fast-tumble-2017-08-19");
    assert_eq!(
        a.telemetry.to_csv_string(&sc.columns),
        b.telemetry.to_csv_string(&sc.columns)
    );
    assert_eq!(a.truth.to_json(), b.truth.to_json());
}

#[test]
fn magnetometer_readings_follow_the_error_model() {
    let (sc, pass) = run("settling-2017-09-24");
    let t = &pass.truth;
    let m = Matrix3::from_fn(|r, c| t.magnetometer.matrix[r][c]);
    let b = Vector3::from(t.magnetometer.bias_nt);
    let mut sum_sq = 0.0;
    let mut n = 0;
    for (k, cells) in pass.telemetry.mag_nt.iter().enumerate() {
        let model =
            m * (sc.magnetometer.dcm_body_to_mag * Vector3::from(t.samples.b_body_nt[k])) + b;
        for axis in 0..3 {
            let d = cells[axis].unwrap() - model[axis];
            sum_sq += d * d;
            n += 1;
        }
    }
    let rms = (sum_sq / f64::from(n)).sqrt();
    // 3603 draws of a 100 nT Gaussian: the sample rms is within 5 % of sigma (about 4 standard errors).
    assert!(
        (rms / t.magnetometer.noise_sigma_nt - 1.0).abs() < 0.05,
        "rms {rms} nT"
    );
}

#[test]
fn telemetry_reads_back_and_faults_are_where_the_truth_says() {
    let sc = spacecraft();
    let scenario_path = root().join("fixtures/scenarios/tumble-orbit-2017-08-23.toml");
    let mut scenario = Scenario::read(&scenario_path).unwrap();
    scenario.duration_s = 1200.0; // a fifth of the orbit keeps the test short
    scenario.faults.missing_rate = 0.02;
    scenario.faults.outlier_rate = 0.01;
    let pass = simulate(&sc, &scenario).unwrap();
    let dir = tempfile::tempdir().unwrap();
    pass.write(dir.path(), &sc).unwrap();
    let back = Telemetry::read(&dir.path().join("telemetry.csv"), &sc.columns).unwrap();
    assert_eq!(back.times, pass.telemetry.times);
    for (a, b) in back.mag_nt.iter().zip(&pass.telemetry.mag_nt) {
        for axis in 0..3 {
            match (a[axis], b[axis]) {
                (Some(x), Some(y)) => assert!((x - y).abs() <= MAG_CSV_ROUNDING_NT + 1e-9),
                (None, None) => {}
                other => panic!("cell differs: {other:?}"),
            }
        }
    }
    let truth = &pass.truth;
    let cells = truth.missing.len() as f64;
    let expected = 0.02 * (back.times.len() * (3 + sc.photodiodes.len() + 2)) as f64;
    assert!(
        (cells - expected).abs() < 4.0 * expected.sqrt(),
        "{cells} missing, expected about {expected}"
    );
    for cell in &truth.missing {
        let k = cell.row;
        let value = match cell.column.as_str() {
            "mag_x" => back.mag_nt[k][0],
            "mag_y" => back.mag_nt[k][1],
            "mag_z" => back.mag_nt[k][2],
            "uv" => back.uv[k],
            "ir" => back.ir[k],
            pd => back.photodiodes[k][sc.photodiodes.iter().position(|p| p.name == pd).unwrap()],
        };
        assert!(value.is_none(), "{cell:?} should be empty");
    }
    assert!(!truth.outliers.is_empty());
}

#[test]
fn ir_output_is_high_on_the_earth_and_low_on_space() {
    let (sc, pass) = run("rotation-y-2017-08-28");
    let ir = sc.ir.as_ref().unwrap();
    let mid = 0.5 * (ir.earth_level_counts + ir.space_level_counts);
    let fov_deg = ir.fov_half_width_rad.to_degrees();
    let (mut on, mut off) = (0, 0);
    for (k, a) in pass.truth.samples.ir_alpha_minus_rho_deg.iter().enumerate() {
        let sun_in_fov = pass.truth.samples.sun_body_unit[k]
            .iter()
            .zip(ir.axis_body.iter())
            .map(|(s, x)| s * x)
            .sum::<f64>()
            > (2.0 * ir.fov_half_width_rad).cos();
        let out = pass.telemetry.ir[k].unwrap();
        match a.unwrap() {
            a if a < -fov_deg => {
                assert!(out > mid, "row {k}: on the disk but {out}");
                on += 1;
            }
            a if a > fov_deg && !sun_in_fov => {
                assert!(out < mid, "row {k}: on space but {out}");
                off += 1;
            }
            _ => {}
        }
    }
    assert!(on > 50 && off > 50, "{on} on the disk, {off} on space");
    assert!(!pass.truth.ir_crossings.is_empty());
}

#[test]
fn bad_scenario_exits_2_naming_file_line_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let text =
        std::fs::read_to_string(root().join("fixtures/scenarios/fast-tumble-2017-08-19.toml"))
            .unwrap();
    for (bad, line_needle) in [
        (
            text.replace("duration_s = 60.0", "duration_s = 60.0\ndurtion_s = 1.0"),
            ":8: key `durtion_s`: unknown key",
        ),
        (
            text.replace("sample_rate_hz = 10.0", "sample_rate_hz = -1.0"),
            ":8: key `sample_rate_hz`: must be positive",
        ),
        (
            text.replace("2017-08-19T17:11:00Z", "2017-08-19 17h11"),
            ":6: key `start`",
        ),
    ] {
        let scenario = dir.path().join("bad.toml");
        std::fs::write(
            &scenario,
            bad.replace("../tle/", &format!("{}/fixtures/tle/", root().display())),
        )
        .unwrap();
        let out = dir.path().join("out");
        let o = Command::new(env!("CARGO_BIN_EXE_calval"))
            .args(["simulate", "--spacecraft"])
            .arg(root().join("calib/tns0-2/spacecraft.toml"))
            .arg("--scenario")
            .arg(&scenario)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{stderr}");
        assert!(
            stderr.contains(&format!("bad.toml{line_needle}")),
            "{stderr}"
        );
        assert!(!out.exists());
    }
}

/// The fault-free twin on a faulty pass's samples (the fault campaign's comparison): the same rows,
/// the same true values wherever the faults left a cell alone, the stamps the grid gave.
#[test]
fn fault_free_twin_on_the_rows_a_faulty_pass_kept() {
    let (_, clean) = run("fast-tumble-2017-08-19");
    let (_, faulty) = run("fast-tumble-2017-08-19-faulty");
    assert!(
        faulty.grid_rows.len() < clean.grid_rows.len(),
        "rows left out"
    );
    assert_eq!(
        clean.grid_rows,
        (0..clean.telemetry.times.len()).collect::<Vec<_>>()
    );
    let twin = clean.on_grid_rows(&faulty.grid_rows);
    assert_eq!(twin.grid_rows, faulty.grid_rows);
    let (t, f) = (&twin.telemetry, &faulty.telemetry);
    assert_eq!(t.times.len(), f.times.len());
    let shifted = faulty.truth.faults.stamp_offsets.len();
    let same_stamp = t.times.iter().zip(&f.times).filter(|(a, b)| a == b).count();
    assert_eq!(same_stamp, t.times.len() - shifted);
    // Every cell the faults left alone reads the same in both.
    let (mut same, mut present) = (0, 0);
    for k in 0..t.times.len() {
        for a in 0..3 {
            if let (Some(x), Some(y)) = (t.mag_nt[k][a], f.mag_nt[k][a]) {
                present += 1;
                same += usize::from(x.to_bits() == y.to_bits());
            }
        }
    }
    // The spikes, and at most the three axes of a stuck run (20 samples) and a burst (5 s at 10 Hz).
    let mag_faults = faulty.truth.faults.mag_spikes.len() + 3 * (20 + 50);
    assert!(
        present - same <= mag_faults,
        "{} of {present} cells differ",
        present - same
    );
    assert!(same > 0);
}

/// `albedo_map = "latitude-bands"`: the same motion and direct Sun, another albedo share (the bands'
/// global mean is the scenario's albedo, their pattern is not the uniform Earth's); an unknown map
/// is refused naming the key.
#[test]
fn a_latitude_band_earth_changes_the_albedo_share_only() {
    let path = root().join("fixtures/scenarios/fast-tumble-2017-08-19.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let banded = text.replace(
        "albedo = 0.3",
        "albedo = 0.3\nalbedo_map = \"latitude-bands\"",
    );
    let scenario = Scenario::from_toml_str(&banded, &path).unwrap();
    assert_eq!(
        scenario.albedo_map,
        calval::simulate::AlbedoMap::LatitudeBands
    );
    let sc = spacecraft();
    let (_, uniform) = run("fast-tumble-2017-08-19");
    let bands = simulate(&sc, &scenario).unwrap();
    assert_eq!(bands.truth.albedo_map, "latitude-bands");
    assert_eq!(uniform.truth.albedo_map, "uniform");
    assert_eq!(
        bands.truth.samples.q_orb_to_body,
        uniform.truth.samples.q_orb_to_body
    );
    let shares = |p: &SimulatedPass| -> Vec<f64> {
        p.truth
            .samples
            .photodiode_albedo_counts
            .iter()
            .flatten()
            .copied()
            .collect()
    };
    let (a, b) = (shares(&uniform), shares(&bands));
    let differ = a
        .iter()
        .zip(&b)
        .filter(|(x, y)| (*x - *y).abs() > 1.0)
        .count();
    assert!(
        differ > a.len() / 10,
        "{differ} of {} albedo shares differ",
        a.len()
    );
    let bad = text.replace("albedo = 0.3", "albedo = 0.3\nalbedo_map = \"clouds\"");
    let e = Scenario::from_toml_str(&bad, &path)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("albedo_map") && e.contains("latitude-bands"),
        "{e}"
    );
}
