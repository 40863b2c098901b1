//! Writing a report directory atomically: every file goes into a temporary directory next to
//! the destination, which is renamed into place only when everything has been written. A failed
//! run leaves nothing half-written behind.

use super::StudyError;
use std::path::{Path, PathBuf};

/// A report directory being written. Call [`OutputDir::commit`] when every file is written;
/// dropping it without committing removes the temporary directory.
pub struct OutputDir {
    tmp: tempfile::TempDir,
    dest: PathBuf,
}

impl OutputDir {
    /// Prepares to write `dest`. It must not exist, or be an empty directory (it is replaced):
    /// an existing report is never overwritten silently.
    pub fn create(dest: &Path) -> Result<Self, StudyError> {
        let err = |reason: String| StudyError::Output {
            path: dest.to_path_buf(),
            reason,
        };
        if dest.as_os_str().is_empty() {
            return Err(err("the path is empty".into()));
        }
        if dest.exists() {
            if !dest.is_dir() {
                return Err(err("exists and is not a directory".into()));
            }
            let mut entries = std::fs::read_dir(dest).map_err(|e| err(e.to_string()))?;
            if entries.next().is_some() {
                return Err(err(
                    "exists and is not empty; remove it or choose another directory".into(),
                ));
            }
        }
        let parent = match dest.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if !parent.is_dir() {
            return Err(err(format!(
                "parent directory {} does not exist",
                parent.display()
            )));
        }
        let tmp = tempfile::Builder::new()
            .prefix(".ibvs-report-")
            .tempdir_in(&parent)
            .map_err(|e| err(format!("cannot create a temporary directory: {e}")))?;
        Ok(Self {
            tmp,
            dest: dest.to_path_buf(),
        })
    }

    /// The temporary directory the files are written into before the commit.
    pub fn dir(&self) -> &Path {
        self.tmp.path()
    }

    /// Where a file named `name` is written before the commit.
    pub fn path(&self, name: &str) -> PathBuf {
        self.tmp.path().join(name)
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
        let dest = self.dest.clone();
        if dest.is_dir() {
            // Checked empty in `create`; a directory filled meanwhile makes this fail, which is right.
            std::fs::remove_dir(&dest).map_err(|e| StudyError::Output {
                path: dest.clone(),
                reason: format!("cannot replace the empty directory: {e}"),
            })?;
        }
        let tmp = self.tmp.keep();
        std::fs::rename(&tmp, &dest).map_err(|e| {
            let _ = std::fs::remove_dir_all(&tmp);
            StudyError::Output {
                path: dest.clone(),
                reason: format!("cannot move the report into place: {e}"),
            }
        })?;
        Ok(dest)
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
        assert!(matches!(again, Err(StudyError::Output { .. })));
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
