//! `calval design` on the bundled TNS-0 No. 2 description against the paper's section 1.1.

use std::path::PathBuf;
use std::process::Command;

use calval::design::design;
use calval::spacecraft::Spacecraft;

const PAPER_ETA: f64 = 708.0; // m B0 / (A w0^2) with the paper's numbers (it rounds to 710)
const ETA_TOL_REL: f64 = 0.01; // issue budget
const PAPER_DIPOLE_A_M2: f64 = 2.2; // V B / mu0, rounded in the paper
const DIPOLE_TOL_REL: f64 = 0.03; // the paper rounds 2.24 to 2.2

fn file() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("calib/tns0-2/spacecraft.toml")
}

#[test]
fn eta_and_its_resonance_bracket_match_the_paper() {
    let sc = Spacecraft::read_toml(&file()).unwrap();
    let r = design(&sc, &file()).unwrap();
    assert!(
        (r.eta / PAPER_ETA - 1.0).abs() < ETA_TOL_REL,
        "eta {}",
        r.eta
    );
    let (lo, hi) = (r.resonance_below.unwrap(), r.resonance_above.unwrap());
    assert!(
        r.between_resonances && lo.eta < r.eta && r.eta < hi.eta,
        "{lo:?} {hi:?}"
    );
    let dipole = r.magnet_dipole_from_geometry_a_m2.unwrap();
    assert!(
        (dipole / PAPER_DIPOLE_A_M2 - 1.0).abs() < DIPOLE_TOL_REL,
        "{dipole}"
    );
    // The IGRF-14 dipole of 2017 is weaker than the design constant: eta about 3 % lower.
    let igrf = r.eta_igrf_dipole.unwrap();
    assert!(igrf < r.eta && igrf / r.eta > 0.95, "{igrf}");
    assert!(r.rod_loss_per_cycle_j > 1e-6 && r.rod_loss_per_cycle_j < 1e-5);
}

#[test]
fn cli_writes_json_and_plot_and_rejects_unknown_design_keys() {
    let dir = tempfile::tempdir().unwrap();
    let (json, svg) = (
        dir.path().join("design.json"),
        dir.path().join("resonance.svg"),
    );
    let o = Command::new(env!("CARGO_BIN_EXE_calval"))
        .args(["design", "--spacecraft"])
        .arg(file())
        .arg("--out")
        .arg(&json)
        .arg("--plot")
        .arg(&svg)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!(v["design"]["eta"].as_f64().unwrap() > 700.0);
    assert!(
        std::fs::read_to_string(&svg)
            .unwrap()
            .contains("spacecraft")
    );

    let text = std::fs::read_to_string(file())
        .unwrap()
        .replace("orbit_height_km = 420.0", "orbit_hight_km = 420.0");
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, &text).unwrap();
    let line = text
        .lines()
        .position(|l| l.starts_with("orbit_hight_km"))
        .unwrap()
        + 1;
    let o = Command::new(env!("CARGO_BIN_EXE_calval"))
        .args(["design", "--spacecraft"])
        .arg(&bad)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        // The spacecraft loader refuses it, as any unknown key, for every command.
        stderr.contains(&format!(
            "bad.toml:{line}: unknown key `design.orbit_hight_km`"
        )),
        "{stderr}"
    );
}

/// Issue 14: `calval design` prints a text summary; `--json` prints the JSON of `--out`.
#[test]
fn cli_prints_a_text_summary_or_the_json() {
    let o = Command::new(env!("CARGO_BIN_EXE_calval"))
        .args(["design", "--spacecraft"])
        .arg(file())
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        out.contains("magnetic parameter: eta = 712 at 420 km"),
        "{out}"
    );
    assert!(
        out.contains("k = 15 (+), eta = 695 and k = 16 (-), eta = 724"),
        "{out}"
    );
    assert!(out.contains("off resonance") && !out.contains('{'), "{out}");
    let o = Command::new(env!("CARGO_BIN_EXE_calval"))
        .args(["design", "--json", "--spacecraft"])
        .arg(file())
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!((v["design"]["eta"].as_f64().unwrap() - 712.0).abs() < 1.0);
}
