//! `calval spacecraft check` and `calval spacecraft template` (issue 14: spacecraft files for new
//! users).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn calval(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_calval"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

/// Asserts exit code 0, showing the command's stderr otherwise.
fn succeeded(o: &Output) {
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn bundled() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("calib/tns0-2/spacecraft.toml")
}

#[test]
fn check_summarises_the_bundled_file_in_its_units() {
    let dir = tempfile::tempdir().unwrap();
    let o = calval(
        &["spacecraft", "check", bundled().to_str().unwrap()],
        dir.path(),
    );
    let out = String::from_utf8_lossy(&o.stdout);
    succeeded(&o);
    assert!(out.contains("a valid spacecraft file"), "{out}");
    assert!(out.contains("spacecraft `tns0-2` (TNS-0 No. 2)"), "{out}");
    assert!(
        out.contains("magnet: 2.200 A m^2 along [+0.000, +0.000, +1.000]"),
        "{out}"
    );
    assert!(out.contains("hysteresis rods: 24 of"), "{out}");
    assert!(out.contains("photodiode `pd6`"), "{out}");
    assert!(
        out.contains("(nT)") && out.contains("launch 2017-08-17T15:21:00.000Z"),
        "{out}"
    );
}

#[test]
fn a_template_checks_and_is_never_written_over_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let o = calval(
        &["spacecraft", "template", "--out", "mine.toml"],
        dir.path(),
    );
    succeeded(&o);
    let text = std::fs::read_to_string(dir.path().join("mine.toml")).unwrap();
    assert!(text.starts_with("# calval spacecraft file template"));
    assert!(text.contains("# tle = \"elements.tle\""));
    let o = calval(&["spacecraft", "check", "mine.toml"], dir.path());
    let out = String::from_utf8_lossy(&o.stdout);
    succeeded(&o);
    assert!(
        out.contains("orbit: element sets given with --tle"),
        "{out}"
    );
    // a second template onto the same file: refused, the file unchanged
    std::fs::write(dir.path().join("mine.toml"), "edited").unwrap();
    let o = calval(
        &["spacecraft", "template", "--out", "mine.toml"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("mine.toml: cannot write the template: the file exists")
    );
    assert_eq!(
        std::fs::read_to_string(dir.path().join("mine.toml")).unwrap(),
        "edited"
    );
    // a bad file: exit 2 naming the file, line and key
    let bad = text.replace("noise_sigma_nt = 100.0", "noise_sigma_nt = -1.0");
    std::fs::write(dir.path().join("bad.toml"), &bad).unwrap();
    let o = calval(&["spacecraft", "check", "bad.toml"], dir.path());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let line = 1 + bad
        .lines()
        .position(|l| l.contains("noise_sigma_nt = -1.0"))
        .unwrap();
    assert!(
        err.contains(&format!(
            "bad.toml:{line}: key `magnetometer.noise_sigma_nt`"
        )),
        "{err}"
    );
}
