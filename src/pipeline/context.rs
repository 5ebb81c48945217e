//! What every step of a pass reads: the spacecraft, the telemetry, the orbit and the environment at
//! every telemetry time, loaded once.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::validate::pass::PassData;

use sha2::{Digest, Sha256};

use super::timing::{Stage, StageTimes};
use super::{PipelineError, Result};
use crate::environment::{EnvironmentModel, EnvironmentSample};
use crate::geomag::IgrfModel;
use crate::io::paths::{self, InputPath, OutputPath};
use crate::io::telemetry::{OpticalColumns, ReadReport, Telemetry};
use crate::orbit::tle::DEFAULT_MAX_TLE_AGE_DAYS;
use crate::orbit::{Orbit, TleFile};
use crate::spacecraft::Spacecraft;
use crate::time::Epoch;
use crate::validate::mask::{self, ExclusionMask, ExclusionReason, RawCell};
use crate::validate::screen::{self, Source};

/// An input file with its SHA-256, for the provenance of the result.
#[derive(Debug, Clone, serde::Serialize)]
pub struct InputFile {
    /// Path as given.
    pub path: String,
    /// SHA-256 of its bytes, hex.
    pub sha256: String,
}

impl InputFile {
    fn hash(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|source| PipelineError::Io {
            path: path.to_owned(),
            source,
        })?;
        let digest = Sha256::digest(&bytes);
        Ok(Self {
            path: path.display().to_string(),
            sha256: digest.iter().map(|b| format!("{b:02x}")).collect(),
        })
    }
}

/// The loaded pass.
pub struct PassContext {
    /// The spacecraft description.
    pub spacecraft: Spacecraft,
    /// Its file.
    pub spacecraft_path: PathBuf,
    /// The telemetry every estimator reads: the file's, with every cell of the exclusion mask
    /// missing.
    pub telemetry: Telemetry,
    /// The values as read of the cells the mask made missing in `telemetry`: with them,
    /// [`Self::raw_telemetry`] gives the telemetry as read without a second copy held.
    pub excluded_values: Vec<RawCell>,
    /// The cells left out, by the screening and then by each estimator.
    pub mask: ExclusionMask,
    /// What reading the file found beside the data (rows dropped as repeats, lines).
    pub read_report: ReadReport,
    /// Its file.
    pub telemetry_path: PathBuf,
    /// The TLE file used: the one given, else the spacecraft file's `[orbit] tle`.
    pub tle_path: PathBuf,
    /// The orbit of the element set chosen for the pass.
    pub orbit: Orbit,
    /// The field model.
    pub igrf: IgrfModel,
    /// The environment at every telemetry time.
    pub env: Vec<EnvironmentSample>,
    /// Line of the element set used in its file.
    pub tle_line: usize,
    /// A warning about the element set's age.
    pub tle_warning: Option<String>,
    /// The input files with their hashes.
    pub inputs: Vec<InputFile>,
    /// How long reading, screening and sampling the environment took.
    pub load_times: StageTimes,
}

/// The TLE file of a pass: `given` (a `--tle` argument) when present, else the spacecraft file's
/// `[orbit] tle`; an error when neither names one. A file named by the spacecraft file that cannot
/// be read or parsed is reported at that key's line of `spacecraft_path`.
pub fn read_tle(
    given: Option<&Path>,
    spacecraft: &Spacecraft,
    spacecraft_path: &Path,
) -> Result<(PathBuf, TleFile)> {
    if let Some(path) = given {
        return Ok((path.to_owned(), TleFile::read(path)?));
    }
    let Some(path) = &spacecraft.orbit.tle else {
        return Err(PipelineError::NoTle {
            spacecraft: spacecraft_path.to_owned(),
        });
    };
    let file = TleFile::read(path).map_err(|source| PipelineError::SpacecraftTle {
        spacecraft: spacecraft_path.to_owned(),
        line: spacecraft.orbit.tle_line,
        source,
    })?;
    Ok((path.clone(), file))
}

/// The telemetry column names of a spacecraft in the mask's order: mag x, y, z, photodiodes, uv, ir.
pub fn column_names(sc: &Spacecraft) -> Vec<String> {
    sc.columns.in_mask_order()
}

/// What a command adds to the reading of a pass: its other inputs and its outputs, checked with the
/// pass's own files before any work, and the largest element-set age it accepts.
#[derive(Debug, Clone)]
pub struct LoadOptions {
    /// Inputs besides the spacecraft, telemetry and TLE files (a prior, an attitude file, ...).
    pub extra_inputs: Vec<InputPath>,
    /// Every output of the command (files and folders).
    pub outputs: Vec<OutputPath>,
    /// Largest |pass start - element epoch| accepted, days.
    pub max_tle_age_days: f64,
    /// Whether the telemetry must have the photodiode columns.
    pub optical_columns: OpticalColumns,
}

impl Default for LoadOptions {
    fn default() -> Self {
        Self {
            extra_inputs: Vec::new(),
            outputs: Vec::new(),
            max_tle_age_days: DEFAULT_MAX_TLE_AGE_DAYS,
            optical_columns: OpticalColumns::Required,
        }
    }
}

impl PassContext {
    /// Reads and checks the inputs and samples the environment; without `tle`, the spacecraft
    /// file's `[orbit] tle` is used.
    pub fn load(spacecraft: &Path, telemetry: &Path, tle: Option<&Path>) -> Result<Self> {
        Self::load_with(spacecraft, telemetry, tle, &LoadOptions::default())
    }

    /// As [`PassContext::load`], checking first the paths of the command (`options`: no output is
    /// an input, every output folder writable) and refusing an element set more than
    /// `options.max_tle_age_days` from the pass start, both before any computing.
    pub fn load_with(
        spacecraft: &Path,
        telemetry: &Path,
        tle: Option<&Path>,
        options: &LoadOptions,
    ) -> Result<Self> {
        let mut inputs = vec![
            InputPath::new("--spacecraft", spacecraft),
            InputPath::new("--telemetry", telemetry),
        ];
        inputs.extend(tle.map(|t| InputPath::new("--tle", t)));
        inputs.extend(options.extra_inputs.iter().cloned());
        paths::check(&inputs, &options.outputs)?;
        let mut load_times = StageTimes::default();
        let clock = Instant::now();
        let sc = Spacecraft::read_toml(spacecraft)?;
        let (tle_path, file) = read_tle(tle, &sc, spacecraft)?;
        if tle.is_none() {
            let role = format!(
                "key `orbit.tle` at {}:{}",
                spacecraft.display(),
                sc.orbit.tle_line
            );
            inputs.push(InputPath::new(role, &tle_path));
            paths::check(&inputs, &options.outputs)?;
        }
        let (raw, read_report) = read_usable_telemetry(telemetry, &sc, options.optical_columns)?;
        let source = Source {
            path: telemetry,
            lines: &read_report.lines,
        };
        load_times.add(Stage::Read, clock.elapsed().as_secs_f64());
        let clock = Instant::now();
        let mask = screen::screen(&raw, &sc, &column_names(&sc), &source)?;
        load_times.add(Stage::Screening, clock.elapsed().as_secs_f64());
        let clock = Instant::now();
        let mut t = raw;
        let excluded_values = mask.apply_in_place(&mut t);
        let first = *t.times.first().ok_or_else(|| PipelineError::Input {
            path: telemetry.to_owned(),
            reason: "no data rows".into(),
        })?;
        let tle = tle_path;
        let choice = file.choose_for(&first);
        choice.check_age(&file, &first, options.max_tle_age_days)?;
        let orbit = Orbit::new(choice.set).map_err(|source| PipelineError::TleSet {
            path: tle.clone(),
            source,
        })?;
        let (tle_line, tle_warning) = (choice.set.line_no, choice.warning.clone());
        let igrf = IgrfModel::igrf14()?;
        let env = sample_environment(&t.times, &orbit, &igrf, (telemetry, &sc), (&tle, tle_line))?;
        load_times.add(Stage::Environment, clock.elapsed().as_secs_f64());
        let clock = Instant::now();
        let inputs = input_hashes(spacecraft, telemetry, &tle)?;
        load_times.add(Stage::Read, clock.elapsed().as_secs_f64());
        Ok(Self {
            spacecraft: sc,
            spacecraft_path: spacecraft.to_owned(),
            telemetry: t,
            excluded_values,
            mask,
            read_report,
            telemetry_path: telemetry.to_owned(),
            tle_path: tle,
            orbit,
            igrf,
            env,
            tle_line,
            tle_warning,
            inputs,
            load_times,
        })
    }

    /// Days from the element set's epoch to the pass start (negative: the set is newer than the
    /// pass).
    pub fn tle_age_days(&self) -> f64 {
        self.telemetry.times.first().map_or(f64::NAN, |t| {
            t.seconds_since(&self.orbit.epoch()) / 86_400.0
        })
    }

    /// The telemetry as read, every excluded cell with its value again (for the screening's
    /// checks and the raw-data plots).
    pub fn raw_telemetry(&self) -> Telemetry {
        let mut raw = self.telemetry.clone();
        mask::restore(&mut raw, &self.excluded_values);
        raw
    }

    /// Leaves the given magnetometer samples out (an estimator's rejections) and updates the
    /// telemetry the estimators read; returns how many were newly excluded.
    pub fn exclude_mag_samples(&mut self, samples: &[usize], reason: ExclusionReason) -> usize {
        let new = samples
            .iter()
            .filter(|&&k| self.mask.exclude_mag_sample(k, reason))
            .count();
        if new > 0 {
            let taken = self.mask.apply_in_place(&mut self.telemetry);
            self.excluded_values.extend(taken);
        }
        new
    }

    /// Leaves the given cells (column index in [`column_names`] order, sample) out.
    pub fn exclude_cells(&mut self, cells: &[(usize, usize)], reason: ExclusionReason) -> usize {
        let new = cells
            .iter()
            .filter(|&&(c, k)| self.mask.exclude(c, k, reason))
            .count();
        if new > 0 {
            let taken = self.mask.apply_in_place(&mut self.telemetry);
            self.excluded_values.extend(taken);
        }
        new
    }

    /// An environment model over this pass's orbit and field.
    pub fn environment_model(&self) -> EnvironmentModel<'_> {
        EnvironmentModel::new(&self.orbit, &self.igrf)
    }

    /// The pass's data as the residual checks read them.
    pub fn pass_data(&self) -> PassData<'_> {
        PassData {
            spacecraft: &self.spacecraft,
            telemetry: &self.telemetry,
            env: &self.env,
        }
    }

    /// The median sample rate, Hz ([`PassData::sample_rate_hz`]).
    pub fn sample_rate_hz(&self) -> f64 {
        self.pass_data().sample_rate_hz()
    }

    /// Seconds of each sample since the first ([`PassData::offsets_s`]).
    pub fn offsets_s(&self) -> Vec<f64> {
        self.pass_data().offsets_s()
    }
}
/// The telemetry file read with the spacecraft's columns, refused when it cannot be a pass of the
/// spacecraft ([`Telemetry::check_usable`] with the plausible field magnitudes, nT).
fn read_usable_telemetry(
    telemetry: &Path,
    sc: &Spacecraft,
    optical: OpticalColumns,
) -> Result<(Telemetry, ReadReport)> {
    let unknown_scale =
        sc.columns.mag_unit == crate::spacecraft::MagUnit::Counts { nt_per_count: None };
    if unknown_scale && optical == OpticalColumns::Required {
        return Err(PipelineError::Input {
            path: telemetry.to_owned(),
            reason: "the spacecraft file's [telemetry] mag_unit = \"counts\" has no mag_nt_per_count: only `calval magcal` calibrates counts of an unknown scale; declare the nominal nT per count (e.g. the mean diagonal of magcal's matrix inverted) to run this command".to_owned(),
        });
    }
    let (raw, read_report) = Telemetry::read_reporting_with(telemetry, &sc.columns, optical)?;
    raw.check_usable(
        &read_report,
        telemetry,
        &sc.columns,
        crate::validate::quality::MAG_PLAUSIBLE_NT,
    )?;
    Ok((raw, read_report))
}

/// Orbit, field (IGRF) and Sun at each sample time; a sample that cannot be computed is an error
/// naming its telemetry file and line (`telemetry`: the file and the spacecraft whose time column
/// it has) and the element set (`tle`: file and line).
fn sample_environment(
    times: &[Epoch],
    orbit: &Orbit,
    igrf: &IgrfModel,
    telemetry: (&Path, &Spacecraft),
    tle: (&Path, usize),
) -> Result<Vec<EnvironmentSample>> {
    let ((telemetry, sc), (tle, tle_line)) = (telemetry, tle);
    let model = EnvironmentModel::new(orbit, igrf);
    // at its size: held to the pass's end, a long pass's largest table
    let mut env = Vec::with_capacity(times.len());
    for time in times {
        env.push(model.sample(time).map_err(|source| PipelineError::Sample {
            telemetry: telemetry.to_owned(),
            line: crate::io::telemetry_line::line_of_time(telemetry, &sc.columns.time, time),
            time: *time,
            tle: tle.to_owned(),
            tle_line,
            source: Box::new(source),
        })?);
    }
    Ok(env)
}

/// The SHA-256 of the pass's input files, as `result.json` lists them: spacecraft, telemetry, TLE.
fn input_hashes(spacecraft: &Path, telemetry: &Path, tle: &Path) -> Result<Vec<InputFile>> {
    Ok(vec![
        InputFile::hash(spacecraft)?,
        InputFile::hash(telemetry)?,
        InputFile::hash(tle)?,
    ])
}
