//! The line of a telemetry file a time stands on, to name it in an error found after reading.

use std::path::Path;

use crate::time::Epoch;

/// The 1-based line of the first telemetry row stamped `time` (0 when it cannot be found): read
/// again, only to name the line of an error.
pub fn line_of_time(path: &Path, time_column: &str, time: &Epoch) -> u64 {
    let Ok(mut reader) = csv::ReaderBuilder::new()
        .flexible(true)
        .trim(csv::Trim::All)
        .from_path(path)
    else {
        return 0;
    };
    let Some(index) = reader
        .headers()
        .ok()
        .and_then(|h| h.iter().position(|c| c == time_column))
    else {
        return 0;
    };
    reader
        .records()
        .map_while(std::result::Result::ok)
        .find(|r| {
            r.get(index)
                .and_then(|cell| Epoch::parse_iso8601(cell).ok())
                .is_some_and(|t| t == *time)
        })
        .and_then(|r| r.position().map(csv::Position::line))
        .unwrap_or(0)
}
