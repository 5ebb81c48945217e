//! Running calval on the repository's own data leaves the checkout as it was (issue 14): `calval
//! demo` writes only into its output folder, and `calval calibrate` on a bundled pass with the
//! repository's spacecraft file writes its history beside that file, under `calib/*/history/`,
//! which `.gitignore` covers. The test removes the history file it made, so that no later run
//! takes it as a prior.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `git status --porcelain` of the checkout (untracked files listed), or `None` outside a git work
/// tree.
fn status() -> Option<String> {
    let o = Command::new("git")
        .args(["status", "--porcelain", "--untracked-files=all"])
        .current_dir(root())
        .output()
        .ok()?;
    o.status
        .success()
        .then(|| String::from_utf8_lossy(&o.stdout).into_owned())
}

fn files_in(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .map(|d| d.flatten().map(|e| e.path()).collect())
        .unwrap_or_default()
}

#[test]
fn calibrating_a_bundled_pass_leaves_git_status_as_it_was() {
    let Some(before) = status() else {
        eprintln!("not a git work tree: nothing to compare");
        return;
    };
    let history = root().join("calib/tns0-2/history");
    let existed = history.exists();
    let earlier = files_in(&history);
    let out = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_calval"))
        .args(["calibrate", "--spacecraft"])
        .arg(root().join("calib/tns0-2/spacecraft.toml"))
        .arg("--telemetry")
        .arg(root().join("fixtures/passes/fast-tumble-2017-08-19/telemetry.csv"))
        .arg("--out")
        .arg(out.path().join("out"))
        .output()
        .unwrap();
    let after = status();
    // Clean up first, whatever the assertions say.
    let made: Vec<PathBuf> = files_in(&history)
        .into_iter()
        .filter(|p| !earlier.contains(p))
        .collect();
    for p in &made {
        std::fs::remove_file(p).unwrap();
    }
    if !existed {
        let _ = std::fs::remove_dir(&history);
    }
    assert!(
        o.status.code().is_some_and(|c| c <= 1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(
        made.len(),
        1,
        "one history document beside the spacecraft file: {made:?}"
    );
    assert_eq!(
        after.as_deref(),
        Some(before.as_str()),
        "git status changed"
    );
}

#[test]
fn the_demo_leaves_git_status_as_it_was() {
    let Some(before) = status() else {
        eprintln!("not a git work tree: nothing to compare");
        return;
    };
    let out = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_calval"))
        .args(["demo", "--out"])
        .arg(out.path().join("demo"))
        .current_dir(root())
        .output()
        .unwrap();
    assert!(
        o.status.code().is_some_and(|c| c <= 1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.path().join("demo/report.html").exists());
    assert_eq!(
        status().as_deref(),
        Some(before.as_str()),
        "git status changed"
    );
}
