//! All or nothing: the outputs of a command are written into a temporary staging folder first, and
//! moved into place together only when every one of them was written. An error before the move
//! leaves no new file; an error after it (the history document, written last) is undone with
//! [`Committed::rollback`], which puts back any file the move replaced and removes the folders it
//! created.
//!
//! The staging folder, `.calval-staging.<pid>.<key>.<n>` ([`super::unique_suffix`]: threads of one
//! process and processes of several machines writing into one folder keep apart), sits in the nearest existing folder of each
//! destination (the destination folder itself when it exists), so that every move is a rename on
//! one file system. Files go through [`write_atomic`], the one file writer.

use std::path::{Path, PathBuf};

use super::{WriteError, write_atomic_with};

/// Outputs written but not yet in place. Dropping it removes what was staged.
#[derive(Debug, Default)]
pub struct Staging {
    entries: Vec<Entry>,
    folders: Vec<PathBuf>,
    /// The name part of this staging's folders ([`super::unique_suffix`]), made on first use.
    suffix: Option<String>,
}

#[derive(Debug)]
struct Entry {
    dest: PathBuf,
    staged: PathBuf,
    folder: PathBuf,
}

/// Outputs in place, with what is needed to undo the move. Dropping it without
/// [`Committed::finish`] rolls the move back, so that an early return on error undoes it.
#[derive(Debug)]
pub struct Committed {
    moved: Vec<(PathBuf, Option<PathBuf>)>,
    created: Vec<PathBuf>,
    folders: Vec<PathBuf>,
    done: bool,
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> WriteError + '_ {
    move |source| WriteError::Io {
        path: path.to_owned(),
        source,
    }
}

/// The folder of a file path (`.` for a bare name).
fn folder_of(path: &Path) -> &Path {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// The nearest existing ancestor of `folder` (itself when it exists).
fn existing_ancestor(folder: &Path) -> PathBuf {
    let mut f = folder;
    while !f.exists() {
        f = match f.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => return PathBuf::from("."),
        };
    }
    f.to_owned()
}

impl Staging {
    /// Nothing staged yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Writes `bytes` for `dest` into the staging folder (created on first use).
    pub fn stage(&mut self, dest: &Path, bytes: &[u8]) -> Result<(), WriteError> {
        self.stage_with(dest, |w| w.write_all(bytes))
    }

    /// [`Self::stage`] of what `write` writes (a long document is not held whole).
    pub fn stage_with(
        &mut self,
        dest: &Path,
        write: impl FnOnce(&mut dyn std::io::Write) -> std::io::Result<()>,
    ) -> Result<(), WriteError> {
        let ancestor = existing_ancestor(folder_of(dest));
        let suffix = self.suffix.get_or_insert_with(super::unique_suffix);
        let folder = ancestor.join(format!(".calval-staging.{suffix}"));
        if !self.folders.contains(&folder) {
            std::fs::create_dir(&folder).map_err(io_error(dest))?;
            self.folders.push(folder.clone());
        }
        let name = dest
            .file_name()
            .ok_or_else(|| io_error(dest)(std::io::Error::other("no file name")))?;
        let staged = folder.join(format!("{}.{}", self.entries.len(), name.to_string_lossy()));
        write_atomic_with(&staged, write).map_err(|e| match e {
            WriteError::Io { source, .. } => io_error(dest)(source),
        })?;
        self.entries.push(Entry {
            dest: dest.to_owned(),
            staged,
            folder: folder_of(dest).to_owned(),
        });
        Ok(())
    }

    /// Moves every staged file into place, creating the destination folders; a file already there
    /// is kept aside until [`Committed::finish`]. On error, everything is put back as it was.
    pub fn commit(mut self) -> Result<Committed, WriteError> {
        let mut committed = Committed {
            moved: Vec::new(),
            created: Vec::new(),
            folders: std::mem::take(&mut self.folders),
            done: false,
        };
        for (k, entry) in std::mem::take(&mut self.entries).into_iter().enumerate() {
            committed.move_in(&entry, k)?;
        }
        Ok(committed)
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        for folder in &self.folders {
            let _ = std::fs::remove_dir_all(folder);
        }
    }
}

impl Committed {
    fn move_in(&mut self, entry: &Entry, k: usize) -> Result<(), WriteError> {
        let fail = io_error(&entry.dest);
        create_folders(&entry.folder, &mut self.created).map_err(fail)?;
        if entry.dest.is_dir() {
            let what = "it is a folder, expected a file";
            return Err(io_error(&entry.dest)(std::io::Error::other(what)));
        }
        let backup = if entry.dest.exists() {
            let parked = folder_of(&entry.staged).join(format!("{k}.previous"));
            std::fs::rename(&entry.dest, &parked).map_err(io_error(&entry.dest))?;
            Some(parked)
        } else {
            None
        };
        if let Err(e) = std::fs::rename(&entry.staged, &entry.dest) {
            if let Some(b) = &backup {
                let _ = std::fs::rename(b, &entry.dest);
            }
            return Err(io_error(&entry.dest)(e));
        }
        self.moved.push((entry.dest.clone(), backup));
        Ok(())
    }

    /// Keeps the outputs: removes the staging folders and the files they replaced.
    pub fn finish(mut self) {
        self.done = true;
        for folder in &self.folders {
            let _ = std::fs::remove_dir_all(folder);
        }
    }

    /// Undoes the move: removes the new files, puts back those they replaced, removes the folders
    /// the move created and the staging folders.
    pub fn rollback(mut self) {
        self.undo();
    }

    fn undo(&mut self) {
        self.done = true;
        for (dest, backup) in self.moved.drain(..).rev() {
            let _ = std::fs::remove_file(&dest);
            if let Some(b) = backup {
                let _ = std::fs::rename(&b, &dest);
            }
        }
        for folder in self.created.drain(..).rev() {
            let _ = std::fs::remove_dir(&folder);
        }
        for folder in &self.folders {
            let _ = std::fs::remove_dir_all(folder);
        }
    }
}

impl Drop for Committed {
    fn drop(&mut self) {
        if !self.done {
            self.undo();
        }
    }
}

/// Creates `folder` and its missing parents, recording each one created (outermost first).
pub fn create_folders(folder: &Path, created: &mut Vec<PathBuf>) -> std::io::Result<()> {
    let mut missing = Vec::new();
    let mut f = folder;
    while !f.exists() {
        missing.push(f.to_owned());
        f = match f.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => break,
        };
    }
    for m in missing.into_iter().rev() {
        std::fs::create_dir(&m)?;
        created.push(m);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn listing(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = walk(dir)
            .iter()
            .map(|p| p.strip_prefix(dir).unwrap().display().to_string())
            .collect();
        names.sort();
        names
    }

    fn walk(dir: &Path) -> Vec<PathBuf> {
        let mut out = vec![];
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            out.push(e.path());
            if e.path().is_dir() {
                out.extend(walk(&e.path()));
            }
        }
        out
    }

    #[test]
    fn commit_then_finish_keeps_the_outputs_and_nothing_else() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("old.json"), "old").unwrap();
        let out = dir.path().join("a/b");
        let mut s = Staging::new();
        s.stage(&out.join("x.csv"), b"x").unwrap();
        s.stage(&dir.path().join("old.json"), b"new").unwrap();
        s.commit().unwrap().finish();
        assert_eq!(listing(dir.path()), ["a", "a/b", "a/b/x.csv", "old.json"]);
        assert_eq!(std::fs::read(dir.path().join("old.json")).unwrap(), b"new");
    }

    #[test]
    fn rollback_and_drop_leave_the_folder_as_it_was() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("old.json"), "old").unwrap();
        let before = listing(dir.path());
        let mut s = Staging::new();
        s.stage(&dir.path().join("a/b/x.csv"), b"x").unwrap();
        s.stage(&dir.path().join("old.json"), b"new").unwrap();
        s.commit().unwrap().rollback();
        assert_eq!(listing(dir.path()), before);
        assert_eq!(std::fs::read(dir.path().join("old.json")).unwrap(), b"old");
        // Staged, never committed.
        let mut s = Staging::new();
        s.stage(&dir.path().join("y.csv"), b"y").unwrap();
        drop(s);
        assert_eq!(listing(dir.path()), before);
        // A destination that is a folder fails the commit and undoes the files moved before it.
        std::fs::create_dir(dir.path().join("result.json")).unwrap();
        let before = listing(dir.path());
        let mut s = Staging::new();
        s.stage(&dir.path().join("z.csv"), b"z").unwrap();
        s.stage(&dir.path().join("result.json"), b"{}").unwrap();
        assert!(s.commit().is_err());
        assert_eq!(listing(dir.path()), before);
    }
}
