//! The paths of a command, checked before any work: every input is a readable file, no output is an
//! input (compared as canonical paths), no two outputs are the same file, and every output folder
//! (the `--out` folder, the history folder, the folder of an output file) is writable or can be
//! created. Every command calls [`check`] once, with all its inputs and outputs, before it computes
//! anything; so a wrong path costs no time and overwrites nothing.

use std::path::{Component, Path, PathBuf};

use thiserror::Error;

/// Errors of a command's paths. Each names the path and the command-line role it came from.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum PathError {
    /// An input does not exist or cannot be opened.
    #[error("{}: cannot read ({role}): {source}", path.display())]
    CannotRead {
        /// The input as given.
        path: PathBuf,
        /// Where it came from (`--telemetry`, `[orbit] tle`, ...).
        role: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// An input that should be a file is a folder.
    #[error("{}: cannot read ({role}): it is a folder, expected a file", path.display())]
    InputIsFolder {
        /// The input as given.
        path: PathBuf,
        /// Where it came from.
        role: String,
    },
    /// An output would replace an input of the same command.
    #[error(
        "{}: cannot write ({role}): it is the input {} ({input_role}); choose another output",
        path.display(),
        input.display()
    )]
    OutputIsInput {
        /// The output file as it would be written.
        path: PathBuf,
        /// Its role (`--out`, `--out folder: result.json`, ...).
        role: String,
        /// The input it would replace, as given.
        input: PathBuf,
        /// The input's role.
        input_role: String,
    },
    /// Two outputs of one command are the same file.
    #[error("{}: cannot write ({role}): it is also the output {other_role}", path.display())]
    OutputTwice {
        /// The output file.
        path: PathBuf,
        /// Its role.
        role: String,
        /// The other output's role.
        other_role: String,
    },
    /// An output file is a folder, or an output folder is a file.
    #[error("{}: cannot write ({role}): {what}", path.display())]
    WrongKind {
        /// The path.
        path: PathBuf,
        /// Its role.
        role: String,
        /// `it is a folder, expected a file`, ...
        what: &'static str,
    },
    /// An output folder (or the folder of an output file) cannot be created or written.
    #[error("{}: cannot write ({role}): {source}", path.display())]
    CannotWrite {
        /// The folder that was tried.
        path: PathBuf,
        /// The role of the output.
        role: String,
        /// The underlying error.
        source: std::io::Error,
    },
}

/// Result alias of this module.
pub type Result<T> = std::result::Result<T, PathError>;

/// An input file of a command with its role, e.g. `("--telemetry", "pass/tel.csv")`.
#[derive(Debug, Clone)]
pub struct InputPath {
    /// How the command got it: `--telemetry`, `[orbit] tle of the spacecraft file`, ...
    pub role: String,
    /// The path as given.
    pub path: PathBuf,
}

impl InputPath {
    /// An input file.
    pub fn new(role: impl Into<String>, path: impl Into<PathBuf>) -> Self {
        Self {
            role: role.into(),
            path: path.into(),
        }
    }
}

/// An output of a command.
#[derive(Debug, Clone)]
pub enum OutputPath {
    /// One file; its folder must exist.
    File {
        /// The role, e.g. `--out`.
        role: String,
        /// The file.
        path: PathBuf,
    },
    /// A folder, created if missing, into which the command writes the files `writes` (and, for a
    /// history folder, new files of names that never replace one: `writes` is then empty).
    Folder {
        /// The role, e.g. `--out` or `--history-dir`.
        role: String,
        /// The folder.
        path: PathBuf,
        /// The names of the files the command writes there.
        writes: Vec<String>,
    },
}

impl OutputPath {
    /// An output file.
    pub fn file(role: impl Into<String>, path: impl Into<PathBuf>) -> Self {
        Self::File {
            role: role.into(),
            path: path.into(),
        }
    }

    /// An output folder with the names of the files written there.
    pub fn folder(role: impl Into<String>, path: impl Into<PathBuf>, writes: &[&str]) -> Self {
        Self::Folder {
            role: role.into(),
            path: path.into(),
            writes: writes.iter().map(|s| (*s).to_owned()).collect(),
        }
    }

    /// Every file this output writes with its role, and the folder that must be writable.
    fn files(&self) -> (Vec<(PathBuf, String)>, &Path, &str) {
        match self {
            Self::File { role, path } => {
                let folder = path
                    .parent()
                    .filter(|p| !p.as_os_str().is_empty())
                    .unwrap_or(Path::new("."));
                (vec![(path.clone(), role.clone())], folder, role)
            }
            Self::Folder { role, path, writes } => {
                let files = writes
                    .iter()
                    .map(|name| (path.join(name), format!("{role} folder: {name}")))
                    .collect();
                (files, path, role)
            }
        }
    }
}

/// Checks the paths of one command before any work (see the module doc).
pub fn check(inputs: &[InputPath], outputs: &[OutputPath]) -> Result<()> {
    let mut canonical_inputs = Vec::with_capacity(inputs.len());
    for input in inputs {
        canonical_inputs.push((check_input(input)?, input));
    }
    let mut written: Vec<(PathBuf, String)> = Vec::new();
    for output in outputs {
        let (files, folder, role) = output.files();
        if let OutputPath::Folder { path, role, .. } = output {
            let resolved = resolve(path);
            if let Some((_, input)) = canonical_inputs.iter().find(|(c, _)| *c == resolved) {
                return Err(PathError::OutputIsInput {
                    path: path.clone(),
                    role: role.clone(),
                    input: input.path.clone(),
                    input_role: input.role.clone(),
                });
            }
        }
        check_folder(folder, role, matches!(output, OutputPath::Folder { .. }))?;
        for (file, file_role) in files {
            let resolved = resolve(&file);
            if resolved.is_dir() {
                return Err(PathError::WrongKind {
                    path: file,
                    role: file_role,
                    what: "it is a folder, expected a file",
                });
            }
            if let Some((_, input)) = canonical_inputs.iter().find(|(c, _)| *c == resolved) {
                return Err(PathError::OutputIsInput {
                    path: file,
                    role: file_role,
                    input: input.path.clone(),
                    input_role: input.role.clone(),
                });
            }
            if let Some((_, other_role)) = written.iter().find(|(w, _)| *w == resolved) {
                return Err(PathError::OutputTwice {
                    path: file,
                    role: file_role,
                    other_role: other_role.clone(),
                });
            }
            written.push((resolved, file_role));
        }
    }
    Ok(())
}

/// The input's canonical path, after checking it is a readable file.
fn check_input(input: &InputPath) -> Result<PathBuf> {
    let read_error = |source| PathError::CannotRead {
        path: input.path.clone(),
        role: input.role.clone(),
        source,
    };
    let meta = std::fs::metadata(&input.path).map_err(read_error)?;
    if meta.is_dir() {
        return Err(PathError::InputIsFolder {
            path: input.path.clone(),
            role: input.role.clone(),
        });
    }
    std::fs::File::open(&input.path).map_err(read_error)?;
    std::fs::canonicalize(&input.path).map_err(read_error)
}

/// Checks that `folder` is a writable folder, or (when `may_create`) that it can be created: its
/// nearest existing ancestor is a writable folder. Writability is tried with a temporary file that
/// is removed at once, so that permissions, read-only mounts and full quotas all show here.
fn check_folder(folder: &Path, role: &str, may_create: bool) -> Result<()> {
    let wrong = |path: &Path, what| PathError::WrongKind {
        path: path.to_owned(),
        role: role.to_owned(),
        what,
    };
    let mut existing = folder;
    while !existing.exists() {
        if !may_create {
            return Err(PathError::CannotWrite {
                path: folder.to_owned(),
                role: role.to_owned(),
                source: std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    "the folder does not exist",
                ),
            });
        }
        existing = match existing.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
    }
    if !existing.is_dir() {
        return Err(wrong(existing, "it is a file, expected a folder"));
    }
    let probe = existing.join(format!(".calval-write-check.{}", std::process::id()));
    match std::fs::File::create(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(source) => Err(PathError::CannotWrite {
            path: existing.to_owned(),
            role: role.to_owned(),
            source,
        }),
    }
}

/// The canonical form of a path that may not exist yet: its nearest existing ancestor canonicalised,
/// with the remaining components appended (`..` and `.` of the missing part resolved lexically).
pub fn resolve(path: &Path) -> PathBuf {
    let absolute = if path.is_absolute() {
        path.to_owned()
    } else {
        std::env::current_dir()
            .unwrap_or_else(|_| PathBuf::from("."))
            .join(path)
    };
    let mut head = absolute.as_path();
    let mut tail: Vec<Component<'_>> = Vec::new();
    loop {
        if let Ok(canonical) = std::fs::canonicalize(head) {
            let mut out = canonical;
            for c in tail.iter().rev() {
                match c {
                    Component::ParentDir => {
                        out.pop();
                    }
                    Component::CurDir => {}
                    other => out.push(other.as_os_str()),
                }
            }
            return out;
        }
        match (head.parent(), head.components().next_back()) {
            (Some(parent), Some(last)) => {
                tail.push(last);
                head = parent;
            }
            _ => return absolute,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_output_that_is_an_input_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let tel = dir.path().join("tel.csv");
        std::fs::write(&tel, "time\n").unwrap();
        let inputs = [InputPath::new("--telemetry", &tel)];
        let through_dots = dir.path().join("sub/../tel.csv");
        std::fs::create_dir(dir.path().join("sub")).unwrap();
        let err = check(&inputs, &[OutputPath::file("--out", &through_dots)]).unwrap_err();
        assert!(matches!(err, PathError::OutputIsInput { .. }), "{err}");
        assert!(err.to_string().contains("cannot write"), "{err}");
        // In an --out folder as one of the files written there.
        let err = check(
            &inputs,
            &[OutputPath::folder("--out", dir.path(), &["tel.csv"])],
        )
        .unwrap_err();
        assert!(matches!(err, PathError::OutputIsInput { .. }), "{err}");
        let ok = check(
            &inputs,
            &[OutputPath::folder("--out", dir.path(), &["result.json"])],
        );
        assert!(ok.is_ok(), "{ok:?}");
    }

    #[test]
    fn folders_files_and_missing_inputs() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("a.txt");
        std::fs::write(&file, "x").unwrap();
        let err = check(&[InputPath::new("--telemetry", dir.path())], &[]).unwrap_err();
        assert!(matches!(err, PathError::InputIsFolder { .. }), "{err}");
        let err = check(&[InputPath::new("--tle", dir.path().join("no"))], &[]).unwrap_err();
        assert!(matches!(err, PathError::CannotRead { .. }), "{err}");
        // A history folder below a file cannot be created.
        let err = check(
            &[],
            &[OutputPath::folder("--history-dir", file.join("h"), &[])],
        );
        assert!(matches!(err, Err(PathError::WrongKind { .. })), "{err:?}");
        // result.json is a folder in the output folder.
        std::fs::create_dir(dir.path().join("result.json")).unwrap();
        let err = check(
            &[],
            &[OutputPath::folder("--out", dir.path(), &["result.json"])],
        );
        assert!(matches!(err, Err(PathError::WrongKind { .. })), "{err:?}");
        // Two outputs that are one file.
        let twice = [
            OutputPath::file("--out", dir.path().join("x.json")),
            OutputPath::file("--plot", dir.path().join("./x.json")),
        ];
        assert!(matches!(
            check(&[], &twice),
            Err(PathError::OutputTwice { .. })
        ));
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }
}
