//! Files calval reads and writes, and the one way it writes them: atomically.

pub mod attitude_csv;
pub mod attitude_json;
pub mod iso_time;
pub mod magnetometer_json;
pub mod paths;
pub mod staging;
pub mod telemetry;
pub mod telemetry_line;
pub mod toml_doc;

use std::io::Write;
use std::path::{Path, PathBuf};

use thiserror::Error;

/// A [`std::fmt::Write`] into an [`std::io::Write`]: text written with `write!` goes straight to
/// the file. The first error of the writer is kept for [`Self::finish`].
pub struct TextWriter<'a> {
    out: &'a mut dyn Write,
    error: Option<std::io::Error>,
}

impl<'a> TextWriter<'a> {
    /// Text into `out`.
    pub fn new(out: &'a mut dyn Write) -> Self {
        Self { out, error: None }
    }

    /// The first error of the writer, if any.
    pub fn finish(self) -> std::io::Result<()> {
        self.error.map_or(Ok(()), Err)
    }

    /// Writes the text `format` makes into `out`.
    pub fn write(
        out: &mut dyn Write,
        format: impl FnOnce(&mut TextWriter<'_>) -> std::fmt::Result,
    ) -> std::io::Result<()> {
        let mut text = TextWriter::new(out);
        let formatted = format(&mut text);
        text.finish()?;
        formatted.map_err(|_| std::io::Error::other("a value could not be formatted"))
    }
}

impl std::fmt::Write for TextWriter<'_> {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        if self.error.is_some() {
            return Err(std::fmt::Error);
        }
        self.out.write_all(s.as_bytes()).map_err(|e| {
            self.error = Some(e);
            std::fmt::Error
        })
    }
}

/// Errors of writing an output file.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum WriteError {
    /// The file (or its temporary sibling) could not be written or renamed into place.
    #[error("{}: cannot write: {source}", path.display())]
    Io {
        /// The file being written.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}

/// Why a text input could not be read.
#[derive(Debug)]
pub enum TextReadError {
    /// The file could not be read.
    Io(std::io::Error),
    /// The bytes are not UTF-8: the 1-based line and column (in bytes) of the first bad byte.
    NotUtf8 {
        /// 1-based line.
        line: usize,
        /// 1-based column, bytes.
        column: usize,
    },
}

/// Reads a text file, locating the first invalid UTF-8 byte by line and column; each reader names
/// the file in its own error.
pub fn read_text(path: &Path) -> Result<String, TextReadError> {
    let bytes = std::fs::read(path).map_err(TextReadError::Io)?;
    String::from_utf8(bytes).map_err(|e| {
        let good = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line_start = good.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        TextReadError::NotUtf8 {
            line: good.iter().filter(|&&b| b == b'\n').count() + 1,
            column: good.len() - line_start + 1,
        }
    })
}

/// A name part no other writer uses at the same time: the process id, a count of this process (a
/// campaign writes several passes from several threads of one process) and a random key of the
/// process (tasks of a job array on several machines write into one shared folder, with pids that
/// may be equal).
pub fn unique_suffix() -> String {
    use std::hash::{BuildHasher, Hasher};
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    static KEY: std::sync::OnceLock<u32> = std::sync::OnceLock::new();
    let key = KEY.get_or_init(|| {
        let mut h = std::collections::hash_map::RandomState::new().build_hasher();
        h.write_u32(std::process::id());
        h.finish() as u32
    });
    let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    format!("{}.{key:08x}.{n}", std::process::id())
}

/// Writes `bytes` to `path` through a temporary file in the same folder that is renamed into place,
/// so that a reader never sees half a file and an error leaves no partial output behind.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// [`write_atomic`] of what `write` writes (buffered), so that a long document need not be held
/// whole in memory.
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), WriteError> {
    let fail = |source| WriteError::Io {
        path: path.to_owned(),
        source,
    };
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .ok_or_else(|| fail(std::io::Error::other("no file name")))?;
    let tmp = dir.join(format!(
        ".{}.{}.tmp",
        name.to_string_lossy(),
        unique_suffix()
    ));
    let result = (|| {
        let mut f = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        write(&mut f)?;
        let f = f
            .into_inner()
            .map_err(std::io::IntoInnerError::into_error)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(fail)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_and_replaces_without_leftovers() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.csv");
        write_atomic(&path, b"a\n").unwrap();
        write_atomic(&path, b"b\n").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"b\n");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        assert!(write_atomic(&dir.path().join("missing/out.csv"), b"x").is_err());
        std::fs::write(dir.path().join("bad.tle"), b"ok\nab\xffc\n").unwrap();
        let bad = read_text(&dir.path().join("bad.tle"));
        assert!(
            matches!(bad, Err(TextReadError::NotUtf8 { line: 2, column: 3 })),
            "{bad:?}"
        );
        std::fs::remove_file(dir.path().join("bad.tle")).unwrap();
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
