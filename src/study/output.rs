//! Writing a report folder atomically through [`crate::outdir`]: every file goes into a
//! temporary folder beside the destination, which is moved into place only when everything has
//! been written. A failed run leaves nothing half-written behind, and nothing that was there
//! before is replaced unless it is a previous output of the same command and `overwrite` is set.

use super::StudyError;
use crate::outdir::Staging;
use std::path::{Path, PathBuf};

/// A report folder being written. Call [`OutputDir::commit`] when every file is written;
/// dropping it without committing removes the temporary folder.
pub struct OutputDir {
    staging: Staging,
}

impl OutputDir {
    /// Prepares to write `dest` as an output of `ibvs study`, replacing nothing; see
    /// [`OutputDir::for_command`].
    pub fn create(dest: &Path) -> Result<Self, StudyError> {
        Self::for_command(dest, "study", false)
    }

    /// Prepares to write `dest` as an output of `ibvs COMMAND`. It must not exist, or be an
    /// empty folder, or with `overwrite` a previous output of the same command (the rules of
    /// [`crate::outdir`]); it is checked now, before any work.
    pub fn for_command(dest: &Path, command: &str, overwrite: bool) -> Result<Self, StudyError> {
        Ok(Self {
            staging: Staging::prepare(dest, command, overwrite)?,
        })
    }

    /// The temporary folder the files are written into before the commit.
    pub fn dir(&self) -> &Path {
        self.staging.dir()
    }

    /// Stale temporary folders of interrupted runs removed while preparing.
    pub fn removed_stale(&self) -> &[PathBuf] {
        self.staging.removed_stale()
    }

    /// Where a file named `name` is written before the commit.
    pub fn path(&self, name: &str) -> PathBuf {
        self.dir().join(name)
    }

    /// Writes a text file into the report.
    pub fn write(&self, name: &str, contents: &str) -> Result<(), StudyError> {
        let path = self.path(name);
        std::fs::write(&path, contents).map_err(|source| StudyError::Io { path, source })
    }

    /// Writes a value as pretty JSON into the report.
    pub fn write_json<T: serde::Serialize>(&self, name: &str, value: &T) -> Result<(), StudyError> {
        let text = serde_json::to_string_pretty(value)
            .map_err(|e| StudyError::Measurement(format!("serializing {name}: {e}")))?;
        self.write(name, &(text + "\n"))
    }

    /// Moves the finished report into place and returns its path.
    pub fn commit(self) -> Result<PathBuf, StudyError> {
        Ok(self.staging.publish()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commit_moves_files_and_refuses_a_full_directory() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("report");
        let out = OutputDir::create(&dest).unwrap();
        out.write("a.txt", "hello").unwrap();
        assert!(!dest.exists(), "nothing visible before the commit");
        out.commit().unwrap();
        assert_eq!(
            std::fs::read_to_string(dest.join("a.txt")).unwrap(),
            "hello"
        );
        let again = OutputDir::create(&dest);
        assert!(matches!(again, Err(StudyError::Folder(_))));
    }

    #[test]
    fn dropping_without_commit_leaves_nothing() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("report");
        {
            let out = OutputDir::create(&dest).unwrap();
            out.write("a.txt", "x").unwrap();
        }
        assert!(!dest.exists());
        assert_eq!(std::fs::read_dir(root.path()).unwrap().count(), 0);
    }
}
