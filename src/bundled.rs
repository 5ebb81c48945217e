//! The data compiled into calval, so that an installed binary needs no source checkout: the TNS-0
//! No. 2 spacecraft file, the ISS element sets it names and the steady-pass scenarios of `calval
//! demo` and `calval bench`.
//!
//! Each file keeps its path in the repository. [`write_tree`] writes copies under a folder at those
//! same relative paths, so that the relative paths inside them (the spacecraft file's `[orbit] tle`,
//! a scenario's `tle`) resolve to the written copy of the bundled element sets; the ordinary readers
//! then read the copies, and their errors name the copy's file and line.

use std::path::{Path, PathBuf};

use crate::io::staging::create_folders;
use crate::io::{WriteError, write_atomic};

/// One file compiled into the binary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BundledFile {
    /// Its path in the repository (relative, `/`-separated).
    pub path: &'static str,
    /// Its text.
    pub text: &'static str,
}

impl BundledFile {
    /// Where [`write_tree`] puts it under `root`.
    pub fn path_in(&self, root: &Path) -> PathBuf {
        self.path.split('/').fold(root.to_owned(), |p, c| p.join(c))
    }

    /// The file name.
    pub fn file_name(&self) -> &'static str {
        self.path.rsplit('/').next().unwrap_or(self.path)
    }
}

/// A [`BundledFile`] of the repository file at `$path`, its path written once.
macro_rules! bundled {
    ($path:literal) => {
        BundledFile {
            path: $path,
            text: include_str!(concat!("../", $path)),
        }
    };
}

/// The TNS-0 No. 2 spacecraft file (its `[orbit] tle` names [`ISS_2017_TLE`]).
pub const TNS0_2_SPACECRAFT: BundledFile = bundled!("calib/tns0-2/spacecraft.toml");

/// Real ISS element sets of Aug-Oct 2017, standing in for TNS-0 No. 2.
pub const ISS_2017_TLE: BundledFile = bundled!("fixtures/tle/iss-2017.tle");

/// The 2017-10-02 steady pass (`calval bench`).
pub const STEADY_SCENARIO: BundledFile = bundled!("fixtures/scenarios/steady-2017-10-02.toml");

/// The 2017-10-02 steady pass with the faults of real telemetry (`calval demo`).
pub const STEADY_FAULTY_SCENARIO: BundledFile =
    bundled!("fixtures/scenarios/steady-2017-10-02-faulty.toml");

/// Every bundled file.
pub const ALL: [BundledFile; 4] = [
    TNS0_2_SPACECRAFT,
    ISS_2017_TLE,
    STEADY_SCENARIO,
    STEADY_FAULTY_SCENARIO,
];

/// The folders under `root` that [`write_tree`] writes into, each with the names of its files
/// (for the path checks made before any work).
pub fn folders(root: &Path) -> Vec<(PathBuf, Vec<&'static str>)> {
    let mut out: Vec<(PathBuf, Vec<&'static str>)> = Vec::new();
    for f in &ALL {
        let folder = f
            .path_in(root)
            .parent()
            .map_or_else(|| root.to_owned(), Path::to_owned);
        match out.iter_mut().find(|(p, _)| *p == folder) {
            Some((_, names)) => names.push(f.file_name()),
            None => out.push((folder, vec![f.file_name()])),
        }
    }
    out
}

/// Writes every bundled file under `root` at its repository path. The folders it creates are
/// appended to `created` (parents first) and the files to `written`, so that a caller can remove
/// them again when a later step fails.
pub fn write_tree(
    root: &Path,
    created: &mut Vec<PathBuf>,
    written: &mut Vec<PathBuf>,
) -> Result<(), WriteError> {
    for f in &ALL {
        let path = f.path_in(root);
        let folder = path.parent().unwrap_or(root);
        create_folders(folder, created).map_err(|source| WriteError::Io {
            path: folder.to_owned(),
            source,
        })?;
        write_atomic(&path, f.text.as_bytes())?;
        written.push(path);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simulate::Scenario;
    use crate::spacecraft::Spacecraft;

    #[test]
    fn written_tree_resolves_the_relative_paths_to_the_bundled_element_sets() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("bundled");
        let (mut created, mut written) = (Vec::new(), Vec::new());
        write_tree(&root, &mut created, &mut written).unwrap();
        assert_eq!(written.len(), ALL.len());
        assert_eq!(created.first(), Some(&root));
        let tle = ISS_2017_TLE.path_in(&root);
        let sc = Spacecraft::read_toml(&TNS0_2_SPACECRAFT.path_in(&root)).unwrap();
        let named = sc.orbit.tle.expect("the bundled spacecraft names its TLE");
        assert_eq!(named.canonicalize().unwrap(), tle.canonicalize().unwrap());
        for s in [STEADY_SCENARIO, STEADY_FAULTY_SCENARIO] {
            let scenario = Scenario::read(&s.path_in(&root)).unwrap();
            assert_eq!(
                scenario.tle.canonicalize().unwrap(),
                tle.canonicalize().unwrap()
            );
        }
        let listed: usize = folders(&root).iter().map(|(_, n)| n.len()).sum();
        assert_eq!(listed, ALL.len());
    }
}
