//! Two-line element sets: reading files of 2-line and 3-line sets, checking them, choosing one.
//!
//! # Format
//! Each set is an optional name line (3-line form, up to 24 characters, may start with `0 `) followed by
//! line 1 and line 2 of 69 characters each, whose last character is the modulo-10 checksum (digits
//! count their value, `-` counts 1). Blank lines and lines starting with `#` are comments.
//!
//! # References
//! CelesTrak, "NORAD Two-Line Element Set Format"; Vallado et al., "Revisiting Spacetrack Report #3".

use std::path::{Path, PathBuf};

use super::{OrbitError, Result};
use crate::io::{TextReadError, read_text};
use crate::time::Epoch;

/// Age of the nearest earlier set beyond which a nearer later set is chosen instead, days.
pub const TLE_MAX_AGE_DAYS: f64 = 3.0;

/// Distance between an element set's epoch and the pass start beyond which a warning is raised,
/// days: SGP4's along-track error grows by a few km a day, so a week-old set is already tens of km
/// off, which is still a fraction of a degree of field direction in low Earth orbit.
pub const TLE_WARN_AGE_DAYS: f64 = 7.0;

/// Distance between an element set's epoch and the pass start beyond which the set is refused by
/// default, days (`--max-tle-age-days`): after a month the along-track error of a low orbit reaches
/// hundreds of km and the drag term may have diverged, so the field and Sun along the orbit would
/// be those of another place.
pub const DEFAULT_MAX_TLE_AGE_DAYS: f64 = 30.0;

/// One element set with where it came from.
#[derive(Debug, Clone)]
pub struct TleSet {
    /// Satellite name from the 3-line form, if any.
    pub name: Option<String>,
    /// The parsed elements.
    pub elements: sgp4::Elements,
    /// The element epoch (UTC).
    pub epoch: Epoch,
    /// Line 1 as read.
    pub line1: String,
    /// Line 2 as read.
    pub line2: String,
    /// 1-based line number of line 1 in its file.
    pub line_no: usize,
}

/// All element sets of one file, in file order.
#[derive(Debug, Clone)]
pub struct TleFile {
    /// The file the sets were read from (or a label for text parsed from memory).
    pub path: PathBuf,
    /// The sets, in file order: at least one (private, so that only the readers, which refuse a
    /// file without a set, build a `TleFile`, and [`TleFile::choose_for`] always has one to choose).
    sets: Vec<TleSet>,
}

/// The set chosen for a pass, with its age relative to the pass start.
#[derive(Debug, Clone)]
pub struct TleChoice<'a> {
    /// The chosen set.
    pub set: &'a TleSet,
    /// Pass start minus element epoch, days (negative when the epoch is after the start).
    pub age_days: f64,
    /// A warning to show the user, when the set is more than [`TLE_WARN_AGE_DAYS`] from the start
    /// or later than it.
    pub warning: Option<String>,
}

/// The modulo-10 checksum of the first 68 characters of a TLE line.
pub fn checksum(line: &str) -> u32 {
    line.bytes()
        .take(68)
        .map(|c| match c {
            b'0'..=b'9' => u32::from(c - b'0'),
            b'-' => 1,
            _ => 0,
        })
        .sum::<u32>()
        % 10
}

impl TleFile {
    /// The sets, in file order (never empty).
    pub fn sets(&self) -> &[TleSet] {
        &self.sets
    }

    /// Reads and checks every set of a TLE file.
    pub fn read(path: &Path) -> Result<Self> {
        let text = read_text(path).map_err(|e| match e {
            TextReadError::Io(source) => OrbitError::Io {
                path: path.to_owned(),
                source,
            },
            TextReadError::NotUtf8 { line, column } => OrbitError::NotUtf8 {
                path: path.to_owned(),
                line,
                column,
            },
        })?;
        Self::parse(&text, path)
    }

    /// Parses TLE text; `path` names the source in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let bad = |line: usize, reason: String| OrbitError::Tle {
            path: path.to_owned(),
            line,
            reason,
        };
        let lines: Vec<(usize, &str)> = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim_end()))
            .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'))
            .collect();
        let mut sets = Vec::new();
        let mut i = 0;
        while i < lines.len() {
            let (no, line) = lines[i];
            let name = if line.starts_with("1 ") && line.len() == 69 {
                None
            } else if line.starts_with("2 ") && line.len() == 69 {
                return Err(bad(
                    no,
                    "line 2 without a line 1 before it (wrong line order?)".into(),
                ));
            } else {
                i += 1;
                Some(line.strip_prefix("0 ").unwrap_or(line).trim().to_owned())
            };
            let (no1, l1) = *lines
                .get(i)
                .ok_or_else(|| bad(no, "name line without an element set after it".into()))?;
            let (no2, l2) = *lines
                .get(i + 1)
                .ok_or_else(|| bad(no1, "line 1 without a line 2 after it".into()))?;
            check_line(l1, '1').map_err(|r| bad(no1, r))?;
            check_line(l2, '2').map_err(|r| bad(no2, r))?;
            if l1[2..7] != l2[2..7] {
                return Err(bad(
                    no2,
                    format!(
                        "catalogue number {} differs from line 1's {}",
                        &l2[2..7],
                        &l1[2..7]
                    ),
                ));
            }
            let elements = sgp4::Elements::from_tle(name.clone(), l1.as_bytes(), l2.as_bytes())
                .map_err(|e| bad(no1, format!("elements do not parse: {e}")))?;
            let epoch = Epoch::from_naive_utc(elements.datetime);
            sets.push(TleSet {
                name,
                elements,
                epoch,
                line1: l1.to_owned(),
                line2: l2.to_owned(),
                line_no: no1,
            });
            i += 2;
        }
        if sets.is_empty() {
            return Err(OrbitError::NoElements {
                path: path.to_owned(),
            });
        }
        Ok(Self {
            path: path.to_owned(),
            sets,
        })
    }

    /// The set for a pass starting at `start`: the one whose epoch is nearest before it; but when that
    /// one is more than [`TLE_MAX_AGE_DAYS`] old and a later set is nearer in time, the later one
    /// (SGP4 propagates backwards as well as forwards). A warning is raised when the chosen set is more
    /// than [`TLE_WARN_AGE_DAYS`] away from the start, or when it is later than the start.
    pub fn choose_for(&self, start: &Epoch) -> TleChoice<'_> {
        let age = |s: &TleSet| start.seconds_since(&s.epoch) / 86_400.0;
        let nearest = |later: bool| {
            self.sets
                .iter()
                .filter(|s| (age(s) < 0.0) == later)
                .min_by(|a, b| age(a).abs().total_cmp(&age(b).abs()))
        };
        let (before, after) = (nearest(false), nearest(true));
        let set = match (before, after) {
            (Some(b), Some(a)) if age(b) > TLE_MAX_AGE_DAYS && -age(a) < age(b) => a,
            (Some(b), _) => b,
            (None, Some(a)) => a,
            (None, None) => unreachable!("a TleFile always holds at least one set"),
        };
        let age_days = age(set);
        let warning = (age_days.abs() > TLE_WARN_AGE_DAYS || age_days < 0.0).then(|| {
            format!(
                "{}: the element set at line {} (epoch {}) is {:.2} days {} the pass start {}",
                self.path.display(),
                set.line_no,
                set.epoch,
                age_days.abs(),
                if age_days >= 0.0 { "before" } else { "after" },
                start
            )
        });
        TleChoice {
            set,
            age_days,
            warning,
        }
    }
}

impl TleChoice<'_> {
    /// Refuses the set when its epoch is more than `max_age_days` from `start` (either side), before
    /// SGP4 runs: the error names the file, the set's line, its epoch, the start, the age and the
    /// remedy. `file` is the file the set was chosen from.
    pub fn check_age(&self, file: &TleFile, start: &Epoch, max_age_days: f64) -> Result<()> {
        if self.age_days.abs() <= max_age_days {
            return Ok(());
        }
        Err(OrbitError::TleTooFar {
            path: file.path.clone(),
            line: self.set.line_no,
            epoch: self.set.epoch,
            start: *start,
            age_days: self.age_days,
            max_age_days,
        })
    }
}

/// Checks one line's number, length, characters and checksum; the reason as text when it fails.
fn check_line(line: &str, number: char) -> std::result::Result<(), String> {
    if !line.is_ascii() {
        return Err("non-ASCII characters".into());
    }
    if !line.starts_with(number) {
        let found = line.chars().next().unwrap_or(' ');
        return Err(format!(
            "expected line {number}, found a line starting with '{found}' (wrong line order?)"
        ));
    }
    if line.len() != 69 {
        return Err(format!(
            "line {number} has {} characters, expected 69",
            line.len()
        ));
    }
    let expected = checksum(line);
    let found = line.as_bytes()[68];
    if !found.is_ascii_digit() || u32::from(found - b'0') != expected {
        return Err(format!(
            "checksum of line {number} is '{}', expected {expected}",
            found as char
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const L1: &str = "1 25544U 98067A   17274.41604447  .00005547  00000-0  91265-4 0  9999";
    const L2: &str = "2 25544  51.6420 228.7574 0004090 331.2642 175.1476 15.54036648 78276";

    fn parse(text: &str) -> Result<TleFile> {
        TleFile::parse(text, Path::new("test.tle"))
    }

    #[test]
    fn two_and_three_line_forms() {
        let f = parse(&format!("{L1}\n{L2}\n")).unwrap();
        assert_eq!(f.sets.len(), 1);
        assert!(f.sets[0].name.is_none());
        let f = parse(&format!(
            "# comment\nISS (ZARYA)\n{L1}\n{L2}\n\n0 ISS\n{L1}\n{L2}\n"
        ))
        .unwrap();
        assert_eq!(f.sets.len(), 2);
        assert_eq!(f.sets[1].name.as_deref(), Some("ISS"));
        assert_eq!(f.sets[1].line_no, 7);
    }

    #[test]
    fn errors_name_the_line() {
        let bad_sum = format!("{}8", &L1[..68]);
        let cases = [
            (format!("ISS\n{bad_sum}\n{L2}\n"), 2, "checksum"),
            (format!("ISS\n{}\n{L2}\n", &L1[..60]), 2, "characters"),
            (format!("{L2}\n{L1}\n"), 1, "order"),
            (format!("ISS\n{L1}\n"), 2, "line 2"),
        ];
        for (text, line, what) in cases {
            match parse(&text) {
                Err(OrbitError::Tle {
                    line: l, reason, ..
                }) => {
                    assert_eq!(l, line, "{reason}");
                    assert!(reason.contains(what), "{reason}");
                }
                other => panic!("expected a TLE error, got {other:?}"),
            }
        }
        assert!(matches!(
            parse("# nothing\n"),
            Err(OrbitError::NoElements { .. })
        ));
    }

    #[test]
    fn chooses_the_nearest_set_before_and_warns_when_old() {
        let f = TleFile::read(Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/fixtures/tle/iss-2017.tle"
        )))
        .unwrap();
        let start = Epoch::parse_iso8601("2017-10-02T12:02:27Z").unwrap();
        let choice = f.choose_for(&start);
        assert!(choice.set.line1.contains("17274.41604447"));
        assert!(choice.warning.is_none());
        // The gap 2017-08-03..08-20 has no set: the 08-02 set is 17 days old, the 08-21 one is nearer.
        let choice = f.choose_for(&Epoch::parse_iso8601("2017-08-19T17:11:00Z").unwrap());
        assert!(choice.set.line1.contains("17233.89654113"));
        assert!(choice.age_days < 0.0 && choice.warning.is_some());
        // Long after the last set: the last one, with a warning.
        let choice = f.choose_for(&Epoch::parse_iso8601("2017-12-01T00:00:00Z").unwrap());
        assert!(choice.age_days > TLE_WARN_AGE_DAYS && choice.warning.is_some());
        // 60 days: refused at the default limit, with the file, line, epoch and start.
        let start = Epoch::parse_iso8601("2017-12-10T00:00:00Z").unwrap();
        let choice = f.choose_for(&start);
        let err = choice
            .check_age(&f, &start, DEFAULT_MAX_TLE_AGE_DAYS)
            .unwrap_err();
        let text = err.to_string();
        assert!(
            text.contains("iss-2017.tle:") && text.contains("2017-12-10"),
            "{text}"
        );
        assert!(choice.check_age(&f, &start, 90.0).is_ok());
    }
}
