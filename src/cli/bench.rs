//! `calval bench`: `calibrate` end to end on simulated steady passes of growing length, each in a
//! child process so that its time and peak memory are its own; shows how the cost grows with the
//! pass length, and where the time of each pass goes, stage by stage (the figures in
//! docs/benchmarks.md come from here). `--campaign N` instead times `calval campaign` on N simulated
//! two-orbit passes (one child process, both cores), with its peak memory.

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
    /// Time a campaign of this many simulated two-orbit steady passes instead (each its own seed,
    /// 6 h apart).
    #[arg(long)]
    campaign: Option<usize>,
    /// Internal: run the campaign of the passes in this folder and print its figures.
    #[arg(long, hide = true)]
    child_campaign: Option<PathBuf>,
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

/// The campaign of `tmp/passes` into `tmp/campaign` in this process: its time and peak memory.
fn child_campaign(tmp: &Path) -> Result<Outcome, CliError> {
    let root = bundled_root(tmp);
    let spacecraft = bundled::TNS0_2_SPACECRAFT.path_in(&root);
    let sc = Spacecraft::read_toml(&spacecraft)?;
    let specs = calval::campaign::passes::find(&tmp.join("passes"), &sc.columns.time)?;
    let settings = calval::campaign::CampaignSettings {
        spacecraft,
        tle: Some(bundled::ISS_2017_TLE.path_in(&root)),
        out_dir: tmp.join("campaign"),
        jobs: std::thread::available_parallelism().map_or(1, std::num::NonZero::get),
        fit: Default::default(),
        max_tle_age_days: calval::orbit::tle::DEFAULT_MAX_TLE_AGE_DAYS,
        flag_sigmas: calval::campaign::DEFAULT_FLAG_SIGMAS,
    };
    let start = Instant::now();
    let rows = calval::campaign::calibrate_passes(&settings, &specs, &|_| {})?;
    let doc = calval::campaign::trends_of(&sc, rows, settings.flag_sigmas);
    calval::campaign::html::write(&doc, &settings.out_dir)?;
    println!(
        "{} {:.2} {} {}",
        doc.summary.passes,
        start.elapsed().as_secs_f64(),
        peak_rss_kb().unwrap_or(0),
        doc.summary.validated
    );
    Ok(Outcome::Success)
}

/// `--campaign N`: simulates the passes (on both cores), then times the campaign in a child.
fn campaign_bench(
    n: usize,
    tmp: &Path,
    sc: &Spacecraft,
    scenario: &Scenario,
) -> Result<(), CliError> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let failed = std::sync::Mutex::new(None);
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| {
                loop {
                    let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    if k >= n {
                        break;
                    }
                    let mut scenario = scenario.clone();
                    scenario.seed += k as u64;
                    scenario.start = scenario
                        .start
                        .add_seconds(-21_600.0 * k as f64)
                        .unwrap_or(scenario.start);
                    let dir = tmp.join("passes").join(format!("pass{k:03}"));
                    if let Err(e) = simulate(sc, &scenario).and_then(|p| p.write(&dir, sc)) {
                        *failed
                            .lock()
                            .unwrap_or_else(std::sync::PoisonError::into_inner) =
                            Some(e.to_string());
                    }
                }
            });
        }
    });
    if let Some(e) = failed.into_inner().unwrap_or_default() {
        return Err(CliError(format!("bench campaign: simulating: {e}")));
    }
    let out = Command::new(std::env::current_exe()?)
        .args(["bench", "--child-campaign"])
        .arg(tmp)
        .output()?;
    let text = String::from_utf8_lossy(&out.stdout);
    let f: Vec<&str> = text.split_whitespace().collect();
    if !out.status.success() || f.len() < 4 {
        return Err(CliError(format!(
            "bench campaign failed: {}",
            String::from_utf8_lossy(&out.stderr)
        )));
    }
    let kb: f64 = f[2].parse().unwrap_or(f64::NAN);
    println!("passes campaign_s s_per_pass peak_rss_mb validated");
    let secs: f64 = f[1].parse().unwrap_or(f64::NAN);
    println!(
        "{} {secs:.1} {:.2} {:.0} {}",
        f[0],
        secs / n as f64,
        kb / 1024.0,
        f[3]
    );
    Ok(())
}

pub fn run_bench(args: &BenchArgs) -> Result<Outcome, CliError> {
    if let Some(t) = &args.child_telemetry {
        return child(t);
    }
    if let Some(tmp) = &args.child_campaign {
        return child_campaign(tmp);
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
    if let Some(n) = args.campaign {
        let result = campaign_bench(n.max(1), &tmp, &sc, &scenario);
        let _ = std::fs::remove_dir_all(&tmp);
        result?;
        return Ok(Outcome::Success);
    }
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
