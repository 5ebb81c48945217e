//! End-to-end tests of `calval env`: the real binary in a temporary folder.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use calval::orbit::tle::checksum;

const HEADER: &str = "time,r_teme_x_km,r_teme_y_km,r_teme_z_km,v_teme_x_km_s,v_teme_y_km_s,v_teme_z_km_s,lat_gd_deg,lon_deg,alt_km,b_ned_n_nt,b_ned_e_nt,b_ned_d_nt,b_orb_x_nt,b_orb_y_nt,b_orb_z_nt,sun_teme_x,sun_teme_y,sun_teme_z,illum";
const L1: &str = "1 25544U 98067A   17274.41604447  .00005547  00000-0  91265-4 0  9999";
const L2: &str = "2 25544  51.6420 228.7574 0004090 331.2642 175.1476 15.54036648 78276";

fn bundled_tle() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/tle/iss-2017.tle")
}

fn env(tle: &Path, start: &str, out: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_calval"))
        .args(["env", "--tle"])
        .arg(tle)
        .args([
            "--start",
            start,
            "--duration-s",
            "60",
            "--step-s",
            "10",
            "--out",
        ])
        .arg(out)
        .output()
        .unwrap()
}

fn with_checksum(line: &str) -> String {
    format!("{}{}", &line[..68], checksum(line))
}

#[test]
fn writes_the_contract_columns() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("env.csv");
    let o = env(&bundled_tle(), "2017-10-02T12:02:27Z", &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(HEADER));
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 7);
    assert!(rows[0].starts_with("2017-10-02T12:02:27.000Z,"));
    assert!(rows[6].starts_with("2017-10-02T12:03:27.000Z,"));
    for row in rows {
        let cells: Vec<f64> = row.split(',').skip(1).map(|c| c.parse().unwrap()).collect();
        assert_eq!(cells.len(), 19);
        let sun = nalgebra::Vector3::new(cells[15], cells[16], cells[17]);
        assert!((sun.norm() - 1.0).abs() < 1e-9);
        assert!((0.0..=1.0).contains(&cells[18]));
    }
}

/// Runs `env` on a TLE text and expects exit code 2, a message with `needle`, and no output file.
fn fails(tle_text: &str, start: &str, needle: &str) {
    let dir = tempfile::tempdir().unwrap();
    let tle = dir.path().join("bad.tle");
    std::fs::write(&tle, tle_text).unwrap();
    let out = dir.path().join("env.csv");
    let o = env(&tle, start, &out);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains(needle), "expected `{needle}` in: {stderr}");
    assert!(!out.exists());
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "only the input is left"
    );
}

#[test]
fn bad_input_exits_2_naming_file_and_line() {
    let bad_sum = format!("{}0", &L1[..68]);
    fails(
        &format!("ISS\n{bad_sum}\n{L2}\n"),
        "2017-10-02T12:02:27Z",
        "bad.tle:2: checksum",
    );
    fails(
        &format!("ISS\n{}\n{L2}\n", &L1[..50]),
        "2017-10-02T12:02:27Z",
        "bad.tle:2: line 1 has 50 characters",
    );
    fails(
        &format!("{L2}\n{L1}\n"),
        "2017-10-02T12:02:27Z",
        "bad.tle:1:",
    );
    fails(
        &format!("{L1}\n{L2}\n"),
        "2017-10-02 12:02",
        "argument --start",
    );
    // An element set of late 2030 propagated into 2031: outside IGRF-14.
    let l1_2030 = with_checksum(&L1.replace("17274.41604447", "30360.00000000"));
    fails(
        &format!("{l1_2030}\n{L2}\n"),
        "2031-01-02T00:00:00Z",
        "IGRF-14 is valid from 1900 to 2030",
    );
}
