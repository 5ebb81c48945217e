//! Output files of the reconstruction: `attitude.csv`, the JSON result under `attitude`, and a CCSDS
//! Attitude Ephemeris Message (AEM, KVN form).
//!
//! # attitude.csv
//! The format and its one writer and reader are in [`crate::io::attitude_csv`].
//!
//! # AEM
//! CCSDS 504.0-B-1 (and -B-2) keywords, `ATTITUDE_TYPE = QUATERNION`, `QUATERNION_TYPE = LAST`. The
//! orbital frame of the paper (Zo radial, Yo along r x v) is not a standard `REF_FRAME`: it is
//! labelled `REF_FRAME_A = LVLH_ZR_YN` with a COMMENT explaining the axes, `REF_FRAME_B = SC_BODY_1`,
//! `ATTITUDE_DIR = A2B` (the quaternion takes components in frame A to frame B). The data lines carry
//! the epoch and (q1, q2, q3, qc) of the same rotation as `attitude.csv`.

use std::path::Path;

use serde::Serialize;

use super::{AttitudeFit, Result};
use crate::frames::paper_components;
use crate::io::attitude_csv::AttitudeRow;

/// The columns of `attitude.csv`, in order.
pub use crate::io::attitude_csv::ATTITUDE_COLUMNS;

/// `attitude.csv` as text ([`crate::io::attitude_csv`]).
pub fn attitude_csv(fit: &AttitudeFit) -> String {
    crate::io::attitude_csv::to_text(attitude_rows(fit))
}

/// [`attitude_csv`] written into `out` (a file: a long pass's text is not held).
pub fn write_attitude_csv(out: &mut impl std::fmt::Write, fit: &AttitudeFit) -> std::fmt::Result {
    crate::io::attitude_csv::write_text(out, attitude_rows(fit))
}

/// The rows of `attitude.csv`.
fn attitude_rows(fit: &AttitudeFit) -> impl ExactSizeIterator<Item = AttitudeRow> + '_ {
    fit.history.iter().map(|s| AttitudeRow {
        time: s.time,
        q_orb_to_body: paper_components(&s.q_orb_to_body),
        w_rel_body_deg_s: s.w_rel_body_rad_s.map(f64::to_degrees).into(),
        sigma_deg: s.sigma_deg,
    })
}

/// Identification of the object in the AEM header.
#[derive(Debug, Clone)]
pub struct AemHeader {
    /// OBJECT_NAME.
    pub object_name: String,
    /// OBJECT_ID (international designator), e.g. `1998-067NC`.
    pub object_id: String,
    /// ORIGINATOR.
    pub originator: String,
}

/// The AEM (KVN) of the history.
pub fn aem(fit: &AttitudeFit, header: &AemHeader, creation_date: &str) -> String {
    let mut o = String::new();
    let _ = write_aem(&mut o, fit, header, creation_date);
    o
}

/// [`aem`] written into `o` (a file: a long pass's text is not held); nothing without a history.
pub fn write_aem(
    o: &mut impl std::fmt::Write,
    fit: &AttitudeFit,
    header: &AemHeader,
    creation_date: &str,
) -> std::fmt::Result {
    let (Some(first), Some(last)) = (fit.history.first(), fit.history.last()) else {
        return Ok(());
    };
    let iso = |t: &crate::time::Epoch| t.to_iso8601_ms().trim_end_matches('Z').to_owned();
    writeln!(o, "CCSDS_AEM_VERS = 1.0")?;
    writeln!(o, "CREATION_DATE = {creation_date}")?;
    writeln!(o, "ORIGINATOR = {}", header.originator)?;
    o.write_str("\nMETA_START\n")?;
    o.write_str(
        "COMMENT Attitude reconstructed by calval from the magnetometer (paper eq. (6)).\n",
    )?;
    o.write_str(
        "COMMENT REF_FRAME_A LVLH_ZR_YN is the orbital frame: Z along the radius vector,\n",
    )?;
    o.write_str("COMMENT Y along the orbit normal r x v, X = Y x Z (along the velocity on a circular orbit).\n")?;
    writeln!(o, "OBJECT_NAME = {}", header.object_name)?;
    writeln!(o, "OBJECT_ID = {}", header.object_id)?;
    o.write_str("CENTER_NAME = EARTH\nREF_FRAME_A = LVLH_ZR_YN\nREF_FRAME_B = SC_BODY_1\n")?;
    o.write_str("ATTITUDE_DIR = A2B\nTIME_SYSTEM = UTC\n")?;
    writeln!(o, "START_TIME = {}", iso(&first.time))?;
    writeln!(o, "STOP_TIME = {}", iso(&last.time))?;
    o.write_str("ATTITUDE_TYPE = QUATERNION\nQUATERNION_TYPE = LAST\nMETA_STOP\n\nDATA_START\n")?;
    for s in &fit.history {
        let q = paper_components(&s.q_orb_to_body);
        writeln!(
            o,
            "{} {:.9} {:.9} {:.9} {:.9}",
            iso(&s.time),
            q[0],
            q[1],
            q[2],
            q[3]
        )?;
    }
    o.write_str("DATA_STOP\n")
}

#[derive(Serialize)]
struct Wrapped<'a> {
    attitude: &'a AttitudeFit,
}

/// The JSON result, `{"attitude": {...}}`.
pub fn result_json(fit: &AttitudeFit) -> String {
    let mut s = serde_json::to_string_pretty(&Wrapped { attitude: fit }).unwrap_or_default();
    s.push('\n');
    s
}

/// Writes `attitude.csv`, `attitude.json` and `attitude.aem` into `dir` (each atomically).
pub fn write_outputs(
    fit: &AttitudeFit,
    dir: &Path,
    header: &AemHeader,
    creation_date: &str,
) -> Result<()> {
    crate::io::write_atomic(&dir.join("attitude.csv"), attitude_csv(fit).as_bytes())?;
    crate::io::write_atomic(&dir.join("attitude.json"), result_json(fit).as_bytes())?;
    crate::io::write_atomic(
        &dir.join("attitude.aem"),
        aem(fit, header, creation_date).as_bytes(),
    )?;
    Ok(())
}
