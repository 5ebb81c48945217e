//! Running `calval calibrate` on simulated passes in a temporary folder (the pipeline tests).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use calval::simulate::{Scenario, simulate};
use calval::spacecraft::Spacecraft;

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn spacecraft_path() -> PathBuf {
    root().join("calib/tns0-2/spacecraft.toml")
}

/// Simulates `name` into `dir/pass` and returns the truth.
pub fn simulate_into(name: &str, dir: &Path) -> serde_json::Value {
    let sc = Spacecraft::read_toml(&spacecraft_path()).unwrap();
    let scenario = Scenario::read(&root().join(format!("fixtures/scenarios/{name}.toml"))).unwrap();
    let pass = simulate(&sc, &scenario).unwrap();
    pass.write(&dir.join("pass"), &sc).unwrap();
    serde_json::from_str(&pass.truth.to_json()).unwrap()
}

pub fn calibrate(dir: &Path, spacecraft: &Path, telemetry: &Path) -> Output {
    calibrate_with(
        dir,
        spacecraft,
        telemetry,
        Some(&root().join("fixtures/tle/iss-2017.tle")),
    )
}

/// `calval calibrate` into `dir/out` with the history in `dir/history`; without `tle`, no `--tle`.
pub fn calibrate_with(
    dir: &Path,
    spacecraft: &Path,
    telemetry: &Path,
    tle: Option<&Path>,
) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_calval"));
    c.args(["calibrate", "--spacecraft"])
        .arg(spacecraft)
        .arg("--telemetry")
        .arg(telemetry);
    if let Some(tle) = tle {
        c.arg("--tle").arg(tle);
    }
    c.arg("--out")
        .arg(dir.join("out"))
        .arg("--history-dir")
        .arg(dir.join("history"))
        .output()
        .unwrap()
}

pub fn read_result(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap()).unwrap()
}

/// Rust type names of the verdicts and statuses, which the console and the report never show.
pub const TYPE_NAMES: [&str; 7] = [
    "NotAvailable",
    "InsufficientData",
    "WeaklyObservable",
    "NotConverged",
    "Converged",
    "Ambiguous",
    "Unobservable",
];
