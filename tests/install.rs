//! Issue 14: the installed binary needs no source checkout. A copy of the repository's tracked files
//! is installed with `cargo install --locked` into a temporary root, the copy is then moved away, and
//! `calval demo` runs from another folder.
//!
//! Ignored in a plain `cargo test` (it compiles calval and its dependencies once more, with the
//! README's release build): `cargo test --locked --test install -- --ignored`. The build goes into
//! `install-test/` under the target folder (`CARGO_TARGET_DIR`, else `target/`), a folder of its
//! own so that it never waits for the lock of the running tests' build; the first run took 4.5
//! minutes on a 2-core machine, later ones only recompile calval (2 minutes).

use std::path::Path;
use std::process::Command;

fn copy_tracked_files(from: &Path, to: &Path) {
    let listed = Command::new("git")
        .arg("-C")
        .arg(from)
        .args([
            "ls-files",
            "-z",
            "--cached",
            "--others",
            "--exclude-standard",
        ])
        .output()
        .expect("git ls-files");
    assert!(listed.status.success(), "git ls-files failed");
    for name in listed.stdout.split(|b| *b == 0).filter(|n| !n.is_empty()) {
        let name = std::str::from_utf8(name).expect("a UTF-8 file name");
        let src = from.join(name);
        if !src.is_file() {
            continue; // removed in the working tree
        }
        let dest = to.join(name);
        std::fs::create_dir_all(dest.parent().unwrap()).unwrap();
        std::fs::copy(&src, &dest).unwrap();
    }
}

#[test]
#[ignore = "compiles and installs calval (4.5 minutes the first time); run with --ignored"]
fn installed_demo_runs_from_another_folder_without_the_source_tree() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tmp = tempfile::tempdir().unwrap();
    let clone = tmp.path().join("clone");
    copy_tracked_files(root, &clone);
    let install_root = tmp.path().join("install");
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map_or_else(|| root.join("target"), std::path::PathBuf::from)
        .join("install-test");
    let status = Command::new(env!("CARGO"))
        .args(["install", "--locked", "--offline", "--path"])
        .arg(&clone)
        .arg("--root")
        .arg(&install_root)
        .env("CARGO_TARGET_DIR", &target)
        .status()
        .expect("cargo install");
    assert!(status.success(), "cargo install failed");
    // The clone renamed away: nothing of the source tree is where the binary was built from.
    std::fs::rename(&clone, tmp.path().join("moved")).unwrap();
    let elsewhere = tmp.path().join("elsewhere");
    std::fs::create_dir(&elsewhere).unwrap();
    let o = Command::new(install_root.join("bin/calval"))
        .current_dir(&elsewhere)
        .args(["demo", "--out", "demo-out"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.code().is_some_and(|c| c <= 1), "{stderr}");
    let out = elsewhere.join("demo-out");
    for file in [
        "report.html",
        "result.json",
        "bundled/calib/tns0-2/spacecraft.toml",
    ] {
        assert!(out.join(file).is_file(), "{file} missing; {stderr}");
    }
    assert_eq!(std::fs::read_dir(out.join("history")).unwrap().count(), 1);
    assert!(!tmp.path().join("clone").exists());
}
