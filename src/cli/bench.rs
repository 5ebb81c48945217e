//! `calval bench`: `calibrate` end to end on simulated steady passes of growing length, each in a
//! child process so that its time and peak memory are its own; shows how the cost grows with the
//! pass length, and where the time of each pass goes, stage by stage (the figures in
//! docs/benchmarks.md come from here).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use calval::bundled;
use calval::pipeline::{PipelineInputs, Quiet, run};
use calval::simulate::{Scenario, simulate};
use calval::spacecraft::Spacecraft;
use clap::Args;

use super::{CliError, Outcome};

#[derive(Args)]
pub struct BenchArgs {
    /// Longest pass, hours (the passes are one orbit, two orbits, then doubling up to this).
    #[arg(long, default_value_t = 24.0)]
    hours: f64,
    /// Internal: run one pass on this telemetry in this process and print its figures.
    #[arg(long, hide = true)]
    child_telemetry: Option<PathBuf>,
}

const ORBIT_S: f64 = 5_560.0;

/// Peak resident memory of this process, kB (Linux `VmHWM`).
fn peak_rss_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}

/// The bundled files' folder of a bench run: `bundled/` in its temporary folder, beside the folder
/// of each pass.
fn bundled_root(tmp: &Path) -> PathBuf {
    tmp.join("bundled")
}

fn child(telemetry: &Path) -> Result<Outcome, CliError> {
    let dir = telemetry.parent().unwrap_or(Path::new("."));
    let tmp = dir.parent().unwrap_or(Path::new("."));
    let root = bundled_root(tmp);
    let inputs = PipelineInputs::in_folder(
        &bundled::TNS0_2_SPACECRAFT.path_in(&root),
        telemetry,
        &bundled::ISS_2017_TLE.path_in(&root),
        dir,
    );
    let start = Instant::now();
    let o = run(&inputs, &mut Quiet)?;
    println!(
        "{} {:.3} {} {}",
        o.ctx.telemetry.times.len(),
        start.elapsed().as_secs_f64(),
        peak_rss_kb().unwrap_or(0),
        o.attitude.status.name()
    );
    println!("{}", o.timings.words());
    Ok(Outcome::Success)
}

pub fn run_bench(args: &BenchArgs) -> Result<Outcome, CliError> {
    if let Some(t) = &args.child_telemetry {
        return child(t);
    }
    if !(args.hours > 0.0 && args.hours <= 48.0) {
        return Err(CliError(format!(
            "argument --hours: {} is not in (0, 48]",
            args.hours
        )));
    }
    let mut durations = vec![ORBIT_S, 2.0 * ORBIT_S];
    let mut d = 4.0 * ORBIT_S;
    while d < args.hours * 3600.0 {
        durations.push(d);
        d *= 2.0;
    }
    durations.push(args.hours * 3600.0);
    durations.retain(|d| *d <= args.hours * 3600.0 + 1.0);
    let tmp = std::env::temp_dir().join(format!("calval-bench-{}", std::process::id()));
    calval::io::paths::check(
        &[],
        &[calval::io::paths::OutputPath::folder(
            "temporary folder",
            &tmp,
            &[],
        )],
    )?;
    let root = bundled_root(&tmp);
    bundled::write_tree(&root, &mut Vec::new(), &mut Vec::new())?;
    let sc = Spacecraft::read_toml(&bundled::TNS0_2_SPACECRAFT.path_in(&root))?;
    let mut scenario = Scenario::read(&bundled::STEADY_SCENARIO.path_in(&root))?;
    println!("pass_h samples calibrate_s us_per_sample peak_rss_mb status");
    for duration_s in durations {
        scenario.duration_s = duration_s;
        let dir = tmp.join(format!("{duration_s:.0}"));
        simulate(&sc, &scenario)?.write(&dir, &sc)?;
        let out = Command::new(std::env::current_exe()?)
            .args(["bench", "--child-telemetry"])
            .arg(dir.join("telemetry.csv"))
            .output()?;
        let text = String::from_utf8_lossy(&out.stdout);
        let mut lines = text.lines();
        let f: Vec<&str> = lines.next().unwrap_or("").split_whitespace().collect();
        let stages = lines.next().unwrap_or("");
        if !out.status.success() || f.len() < 4 {
            return Err(CliError(format!(
                "bench pass of {duration_s} s failed: {}",
                String::from_utf8_lossy(&out.stderr)
            )));
        }
        let (n, secs, kb): (f64, f64, f64) = (
            f[0].parse().unwrap_or(f64::NAN),
            f[1].parse().unwrap_or(f64::NAN),
            f[2].parse().unwrap_or(f64::NAN),
        );
        println!(
            "{:.2} {n:.0} {secs:.2} {:.0} {:.0} {}",
            duration_s / 3600.0,
            1e6 * secs / n,
            kb / 1024.0,
            f[3]
        );
        println!("  stages, {stages}");
        let _ = std::fs::remove_dir_all(&dir);
    }
    let _ = std::fs::remove_dir_all(&tmp);
    Ok(Outcome::Success)
}
