//! Time: UTC epochs, Julian dates, decimal years and Greenwich mean sidereal time.
//!
//! Timestamps cross module boundaries as [`Epoch`], never as bare floats.
//!
//! # Time scales
//! An [`Epoch`] is a UTC instant on a uniform calendar without leap seconds, the same convention as
//! the `sgp4` crate and as TLE epochs. Where a model needs another scale the conversion is explicit:
//! - UT1 is taken equal to UTC (|UT1 - UTC| < 0.9 s by definition); the Earth-fixed frame therefore
//!   carries an along-track rotation error of up to 0.9 s of Earth rotation (about 0.4 km at the
//!   equator), which is negligible for the geomagnetic field and the Sun.
//! - TT = UTC + (TAI - UTC) + 32.184 s, with TAI - UTC from the leap-second table below (10 s is used
//!   before 1972, when UTC had no integer offset; the table ends with the leap second of 2017-01-01).
//!
//! # References
//! - IAU-1982 GMST: Aoki et al. (1982), as used for TEME in Vallado et al., "Revisiting Spacetrack
//!   Report #3" (2006), and Vallado, "Fundamentals of Astrodynamics and Applications", eq. 3-47.

use std::fmt;

use sgp4::chrono::{self, Datelike, NaiveDate, NaiveDateTime, Timelike};
use thiserror::Error;

/// Julian date of the J2000 epoch, 2000-01-01T12:00:00 (TT for astronomy; here used on each scale).
pub const JD_J2000: f64 = 2_451_545.0;
/// Seconds in a day.
pub const SECONDS_PER_DAY: f64 = 86_400.0;

/// Errors of this module.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum TimeError {
    /// The text is not an ISO 8601 UTC timestamp of the form `YYYY-MM-DDTHH:MM:SS[.fff][Z]`.
    #[error(
        "`{text}` is not an ISO 8601 UTC time (expected YYYY-MM-DDTHH:MM:SS[.fff][Z]): {reason}"
    )]
    Parse {
        /// The text that failed.
        text: String,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// An offset in seconds that does not fit the calendar.
    #[error("time offset of {seconds} s is out of range")]
    OutOfRange {
        /// The offending offset.
        seconds: f64,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, TimeError>;

/// A UTC instant (leap seconds ignored, as in TLEs and SGP4), with nanosecond resolution.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Epoch(NaiveDateTime);

impl Epoch {
    /// Wraps a chrono UTC date and time.
    pub fn from_naive_utc(datetime: NaiveDateTime) -> Self {
        Self(datetime)
    }

    /// The chrono UTC date and time, for crates that speak chrono (sgp4).
    pub fn as_naive_utc(&self) -> NaiveDateTime {
        self.0
    }

    /// Builds an epoch from calendar fields; `None` when a field is out of range.
    pub fn from_calendar(
        year: i32,
        month: u32,
        day: u32,
        hour: u32,
        min: u32,
        sec_f: f64,
    ) -> Option<Self> {
        if !(0.0..60.0).contains(&sec_f) {
            return None;
        }
        let whole = sec_f.floor();
        let nanos = ((sec_f - whole) * 1e9).round().min(999_999_999.0) as u32;
        NaiveDate::from_ymd_opt(year, month, day)?
            .and_hms_nano_opt(hour, min, whole as u32, nanos)
            .map(Self)
    }

    /// Parses `YYYY-MM-DDTHH:MM:SS`, optionally with a fraction of a second (any number of digits,
    /// kept to the nanosecond) and a trailing `Z`; a space may stand for the `T`.
    pub fn parse_iso8601(text: &str) -> Result<Self> {
        let fail = |reason| TimeError::Parse {
            text: text.to_owned(),
            reason,
        };
        let s = text.trim();
        let s = s
            .strip_suffix('Z')
            .or_else(|| s.strip_suffix("+00:00"))
            .unwrap_or(s);
        let b = s.as_bytes();
        if !s.is_ascii() {
            // Found by the reader fuzzing: a multi-byte character made the fixed-position slices
            // below panic off a character boundary.
            return Err(fail("not ASCII"));
        }
        if b.len() < 19 {
            return Err(fail("too short"));
        }
        if b[4] != b'-' || b[7] != b'-' || b[13] != b':' || b[16] != b':' {
            return Err(fail("separators must be YYYY-MM-DD and HH:MM:SS"));
        }
        if b[10] != b'T' && b[10] != b't' && b[10] != b' ' {
            return Err(fail("date and time must be separated by 'T'"));
        }
        let digits = |from: usize, to: usize| -> Result<u32> {
            let part = &s[from..to];
            if part.bytes().all(|c| c.is_ascii_digit()) {
                part.parse().map_err(|_| fail("bad number"))
            } else {
                Err(fail("expected digits"))
            }
        };
        let (year, month, day) = (digits(0, 4)? as i32, digits(5, 7)?, digits(8, 10)?);
        let (hour, min, sec) = (digits(11, 13)?, digits(14, 16)?, digits(17, 19)?);
        let nanos = match &s[19..] {
            "" => 0,
            frac if frac.starts_with('.') && frac.len() > 1 => {
                let frac_digits = &frac[1..];
                if !frac_digits.bytes().all(|c| c.is_ascii_digit()) {
                    return Err(fail("fraction of a second must be digits"));
                }
                let kept: String = frac_digits
                    .chars()
                    .chain(std::iter::repeat('0'))
                    .take(9)
                    .collect();
                kept.parse::<u32>().map_err(|_| fail("bad fraction"))?
            }
            _ => return Err(fail("unexpected text after the seconds")),
        };
        if hour > 23 || min > 59 || sec > 59 {
            return Err(fail("hour, minute or second out of range"));
        }
        NaiveDate::from_ymd_opt(year, month, day)
            .ok_or_else(|| fail("no such calendar date"))?
            .and_hms_nano_opt(hour, min, sec, nanos)
            .map(Self)
            .ok_or_else(|| fail("bad time of day"))
    }

    /// ISO 8601 UTC with milliseconds and `Z`, e.g. `2017-10-02T12:02:27.000Z`.
    pub fn to_iso8601_ms(&self) -> String {
        // Round to the nearest millisecond, carrying into the seconds when needed.
        let t = self.0 + chrono::Duration::microseconds(500);
        format!(
            "{}.{:03}Z",
            t.format("%Y-%m-%dT%H:%M:%S"),
            t.nanosecond() / 1_000_000
        )
    }

    /// This epoch shifted by `seconds` (may be negative or fractional).
    pub fn add_seconds(&self, seconds: f64) -> Result<Self> {
        let nanos = seconds * 1e9;
        if !nanos.is_finite() || nanos.abs() > 9.0e18 {
            return Err(TimeError::OutOfRange { seconds });
        }
        self.0
            .checked_add_signed(chrono::Duration::nanoseconds(nanos.round() as i64))
            .map(Self)
            .ok_or(TimeError::OutOfRange { seconds })
    }

    /// Seconds from `earlier` to `self` (positive when `self` is later).
    pub fn seconds_since(&self, earlier: &Epoch) -> f64 {
        let d = self.0 - earlier.0;
        d.num_seconds() as f64 + f64::from(d.subsec_nanos()) * 1e-9
    }

    /// Julian date on the UTC scale split as (whole day at noon, fraction of day), for precision.
    pub fn julian_date_utc_split(&self) -> (f64, f64) {
        // 2000-01-01T12:00:00 is JD 2451545.0.
        let j2000 = NaiveDate::from_ymd_opt(2000, 1, 1).and_then(|d| d.and_hms_opt(12, 0, 0));
        let since = self.seconds_since(&Epoch(j2000.expect("valid constant date")));
        let days = (since / SECONDS_PER_DAY).floor();
        (
            JD_J2000 + days,
            (since - days * SECONDS_PER_DAY) / SECONDS_PER_DAY,
        )
    }

    /// Julian date on the UTC scale.
    pub fn julian_date_utc(&self) -> f64 {
        let (day, frac) = self.julian_date_utc_split();
        day + frac
    }

    /// Julian centuries of TT since J2000, for ephemerides.
    pub fn julian_centuries_tt(&self) -> f64 {
        let (day, frac) = self.julian_date_utc_split();
        let tt_minus_utc_s = tai_minus_utc_s(self) + 32.184;
        ((day - JD_J2000) + frac + tt_minus_utc_s / SECONDS_PER_DAY) / 36_525.0
    }

    /// Decimal year: the year plus the elapsed fraction of that calendar year (365 or 366 days),
    /// the convention IGRF uses for interpolating its coefficients.
    pub fn decimal_year(&self) -> f64 {
        let year = self.0.year();
        let start = |y: i32| {
            NaiveDate::from_ymd_opt(y, 1, 1)
                .and_then(|d| d.and_hms_opt(0, 0, 0))
                .map(Epoch)
        };
        match (start(year), start(year + 1)) {
            (Some(a), Some(b)) => f64::from(year) + self.seconds_since(&a) / b.seconds_since(&a),
            _ => f64::from(year),
        }
    }

    /// Greenwich mean sidereal time, IAU-1982 model, with UT1 = UTC, in radians in [0, 2 pi).
    /// This is the angle that turns TEME into the pseudo Earth-fixed frame (Vallado eq. 3-47).
    pub fn gmst_rad(&self) -> f64 {
        let (day, frac) = self.julian_date_utc_split();
        gmst82_rad(day, frac)
    }
}

/// Serialises an epoch as [`Epoch::to_iso8601_ms`] (for `#[serde(serialize_with)]` on typed
/// results written to documents).
pub fn serialize_iso_ms<S: serde::Serializer>(
    e: &Epoch,
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_str(&e.to_iso8601_ms())
}

/// [`serialize_iso_ms`] of an optional epoch (`null` when absent).
pub fn serialize_iso_ms_option<S: serde::Serializer>(
    e: &Option<Epoch>,
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    match e {
        Some(e) => s.serialize_str(&e.to_iso8601_ms()),
        None => s.serialize_none(),
    }
}

impl fmt::Display for Epoch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.to_iso8601_ms())
    }
}

/// GMST IAU-1982 from a split Julian date on the UT1 scale, radians in [0, 2 pi).
///
/// theta = 67310.54841 s + (876600 h + 8640184.812866 s) Tu + 0.093104 s Tu^2 - 6.2e-6 s Tu^3,
/// Tu in Julian centuries of UT1 since J2000 (Vallado eq. 3-47). The large term is split so that
/// the whole-day part, which is a whole number of solar days, adds no round-off.
pub fn gmst82_rad(jd_ut1_day: f64, jd_ut1_frac: f64) -> f64 {
    let tu = ((jd_ut1_day - JD_J2000) + jd_ut1_frac) / 36_525.0;
    // 876600 h * Tu in seconds is 86400 * 36525 * Tu = seconds since J2000; keep its fractional day.
    let days_since = (jd_ut1_day - JD_J2000) + jd_ut1_frac;
    let frac_of_day_s = (days_since - days_since.floor()) * SECONDS_PER_DAY;
    let gmst_s =
        67_310.548_41 + frac_of_day_s + (8_640_184.812_866 + (0.093_104 - 6.2e-6 * tu) * tu) * tu;
    let gmst_rad = (gmst_s / SECONDS_PER_DAY).rem_euclid(1.0) * std::f64::consts::TAU;
    gmst_rad.rem_euclid(std::f64::consts::TAU)
}

/// Leap-second table: (first UTC day it applies, as days since 1970-01-01; TAI - UTC in s).
const LEAP_SECONDS: [(i64, f64); 28] = [
    (730, 10.0),   // 1972-01-01
    (912, 11.0),   // 1972-07-01
    (1096, 12.0),  // 1973-01-01
    (1461, 13.0),  // 1974-01-01
    (1826, 14.0),  // 1975-01-01
    (2191, 15.0),  // 1976-01-01
    (2557, 16.0),  // 1977-01-01
    (2922, 17.0),  // 1978-01-01
    (3287, 18.0),  // 1979-01-01
    (3652, 19.0),  // 1980-01-01
    (4199, 20.0),  // 1981-07-01
    (4564, 21.0),  // 1982-07-01
    (4929, 22.0),  // 1983-07-01
    (5660, 23.0),  // 1985-07-01
    (6574, 24.0),  // 1988-01-01
    (7305, 25.0),  // 1990-01-01
    (7670, 26.0),  // 1991-01-01
    (8216, 27.0),  // 1992-07-01
    (8581, 28.0),  // 1993-07-01
    (8946, 29.0),  // 1994-07-01
    (9496, 30.0),  // 1996-01-01
    (10043, 31.0), // 1997-07-01
    (10592, 32.0), // 1999-01-01
    (13149, 33.0), // 2006-01-01
    (14245, 34.0), // 2009-01-01
    (15522, 35.0), // 2012-07-01
    (16617, 36.0), // 2015-07-01
    (17167, 37.0), // 2017-01-01
];

/// TAI - UTC in seconds at `epoch` (10 s before 1972; see the module doc).
pub fn tai_minus_utc_s(epoch: &Epoch) -> f64 {
    let day = epoch.0.and_utc().timestamp().div_euclid(86_400);
    LEAP_SECONDS
        .iter()
        .rev()
        .find(|(start, _)| day >= *start)
        .map_or(10.0, |(_, s)| *s)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GMST_TOL_DEG: f64 = 1e-8; // double-precision evaluation of a polynomial

    #[test]
    fn parses_with_and_without_fraction_and_z() {
        let a = Epoch::parse_iso8601("2017-08-19T17:11:00Z").unwrap();
        let b = Epoch::parse_iso8601("2017-08-19T17:11:00.250").unwrap();
        let c = Epoch::parse_iso8601("2017-08-19 17:11:00.123456789Z").unwrap();
        assert!((b.seconds_since(&a) - 0.25).abs() < 1e-12);
        assert!((c.seconds_since(&a) - 0.123_456_789).abs() < 1e-12);
        assert_eq!(b.to_iso8601_ms(), "2017-08-19T17:11:00.250Z");
    }

    #[test]
    fn rejects_bad_text() {
        for bad in [
            "",
            "2017-08-19",
            "2017-13-01T00:00:00Z",
            "2017-02-30T00:00:00",
            "2017-08-19T25:00:00",
            "2017-08-19T17:11:00.Z",
            "2017-08-19T17:11:00x",
            "2017/08/19T17:11:00",
        ] {
            assert!(Epoch::parse_iso8601(bad).is_err(), "{bad} should fail");
        }
    }

    #[test]
    fn julian_date_of_known_instants() {
        // J2000.0 and the Unix epoch (JD 2440587.5).
        let j2000 = Epoch::parse_iso8601("2000-01-01T12:00:00Z").unwrap();
        let unix = Epoch::parse_iso8601("1970-01-01T00:00:00Z").unwrap();
        assert!((j2000.julian_date_utc() - 2_451_545.0).abs() < 1e-9);
        assert!((unix.julian_date_utc() - 2_440_587.5).abs() < 1e-9);
    }

    #[test]
    fn gmst_vallado_example_3_5() {
        // Vallado, Fundamentals of Astrodynamics, Example 3-5: 1992-08-20 12:14:00 UT1,
        // GMST = 152.578787886 deg.
        let t = Epoch::parse_iso8601("1992-08-20T12:14:00Z").unwrap();
        let gmst_deg = t.gmst_rad().to_degrees();
        assert!(
            (gmst_deg - 152.578_787_886).abs() < GMST_TOL_DEG * 100.0,
            "{gmst_deg}"
        );
    }

    #[test]
    fn decimal_year_in_leap_and_common_years() {
        let mid_2020 = Epoch::parse_iso8601("2020-07-02T00:00:00Z").unwrap(); // day 183 of 366
        assert!((mid_2020.decimal_year() - (2020.0 + 183.0 / 366.0)).abs() < 1e-12);
        let end_2017 = Epoch::parse_iso8601("2017-12-31T00:00:00Z").unwrap();
        assert!((end_2017.decimal_year() - (2017.0 + 364.0 / 365.0)).abs() < 1e-12);
    }

    #[test]
    fn leap_seconds() {
        let t2017 = Epoch::parse_iso8601("2017-08-19T00:00:00Z").unwrap();
        let t2016 = Epoch::parse_iso8601("2016-12-31T23:59:59Z").unwrap();
        assert!((tai_minus_utc_s(&t2017) - 37.0).abs() < 1e-12);
        assert!((tai_minus_utc_s(&t2016) - 36.0).abs() < 1e-12);
    }
}
