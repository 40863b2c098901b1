//! Output folders written whole or not at all: the one way every command that writes a folder
//! (`run`, `preprocess`, `compare`, `sensitivity`, `study`) puts its files on disk.
//!
//! [`Staging::prepare`] checks the destination before any work starts; the files are then
//! written into a temporary sibling folder ([`Staging::dir`]); [`Staging::publish`] moves that
//! folder into place with one rename that cannot replace anything that was not checked:
//!
//! - The destination may be absent, an empty folder, or, with `overwrite`, a previous output of
//!   the same command: a folder holding the marker file [`MARKER`] that names the command and
//!   lists every file it wrote, and nothing else. Anything else (a plain file, a symbolic link, a
//!   folder with other files, another command's output) is refused and left alone.
//! - On Linux an absent destination is taken with `renameat2(RENAME_NOREPLACE)` and an empty one
//!   with `rename(2)` (which fails with `ENOTEMPTY` once it holds anything). A previous output is
//!   swapped with `renameat2(RENAME_EXCHANGE)`; the folder swapped out is checked again and
//!   deleted only if it is still that previous output, and swapped back otherwise.
//! - A destination that appeared, filled or changed while the files were written is left as it
//!   is, and the finished output is kept beside it under a visible name
//!   (`NAME.unpublished-PID-XXXXXX`) that the error reports.
//! - Temporary folders are named `.NAME.ibvs-tmp-PID-XXXXXX`, beside the destination. A process
//!   killed while writing leaves its folder behind; the next [`Staging::prepare`] for the same
//!   destination removes every such folder whose process no longer runs, and reports it in
//!   [`Staging::removed_stale`]. A folder whose process still runs is left alone.
//!
//! Elsewhere than Linux the publication is weaker (a plain `rename`, which may replace an empty
//! folder that appeared meanwhile; a previous output is first moved aside, so the destination is
//! briefly absent), and stale temporary folders are only removed where the process table can be
//! asked (Unix). The rules are documented for users in `docs/outputs.md`.

use std::collections::BTreeSet;
use std::io;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The marker file written into every output folder: JSON naming the command and the files.
pub const MARKER: &str = ".ibvs-output";

/// What marks a temporary folder, between the destination's name and the process id.
const TMP_TAG: &str = ".ibvs-tmp-";

/// Why an output folder cannot be prepared or published. The destination is never changed by
/// a refusal.
#[derive(Debug, Error)]
pub enum OutDirError {
    /// The path names no folder (empty, a root, or ending in `..`).
    #[error("{path}: not a folder name to create")]
    NoName {
        /// The destination as given.
        path: String,
    },
    /// The destination is a plain file (or another non-folder): it is never replaced.
    #[error("{path} is a file, not a folder; it was left alone (choose a folder name)")]
    NotAFolder {
        /// The destination.
        path: String,
    },
    /// The destination is a symbolic link: it is never replaced or followed.
    #[error("{path} is a symbolic link; it was left alone (give the folder itself)")]
    Symlink {
        /// The destination.
        path: String,
    },
    /// The destination holds a previous output of the same command and `overwrite` was not set.
    #[error("{path} holds a previous output of `{command}`; it was left alone")]
    PreviousOutput {
        /// The destination.
        path: String,
        /// The command.
        command: String,
    },
    /// The destination is a folder that is not empty and not a previous output of the command.
    #[error("{path} is a folder that is not empty and {why}; it was left alone")]
    Occupied {
        /// The destination.
        path: String,
        /// Why it is not a previous output of the command.
        why: String,
    },
    /// The destination appeared, filled or changed while the output was written.
    #[error(
        "{path} appeared or changed while the output was being written; it was left alone and {kept}"
    )]
    Changed {
        /// The destination.
        path: String,
        /// Where the finished output is, or that it was removed.
        kept: String,
    },
    /// A file-system operation failed (the OS error is the source).
    #[error("{what} {path}")]
    Io {
        /// What was being done ("creating the temporary folder", ...).
        what: &'static str,
        /// The file or folder.
        path: String,
        /// The OS error.
        source: io::Error,
    },
}

impl OutDirError {
    fn io(what: &'static str, path: &Path) -> impl FnOnce(io::Error) -> Self {
        let path = path.display().to_string();
        move |source| Self::Io { what, path, source }
    }
}

/// What the destination held when it was checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Found {
    Absent,
    Empty,
    Previous,
}

/// An output folder being written: check with [`Staging::prepare`], write into
/// [`Staging::dir`], then [`Staging::publish`]. Dropped without publishing, it removes its
/// temporary folder.
#[derive(Debug)]
pub struct Staging {
    dest: PathBuf,
    tmp: PathBuf,
    command: String,
    found: Found,
    removed_stale: Vec<PathBuf>,
    done: bool,
}

impl Staging {
    /// Checks `dest` for an output of `ibvs COMMAND` (`command` is e.g. `"run"`) and creates
    /// the temporary folder beside it (creating missing parent folders). `dest` must be absent,
    /// an empty folder, or with `overwrite` a previous output of the same command. Stale
    /// temporary folders of `dest` left by processes that no longer run are removed first.
    pub fn prepare(dest: &Path, command: &str, overwrite: bool) -> Result<Self, OutDirError> {
        let shown = dest.display().to_string();
        let name = dest
            .file_name()
            .filter(|_| !dest.ends_with(".."))
            .ok_or_else(|| OutDirError::NoName {
                path: shown.clone(),
            })?
            .to_string_lossy()
            .into_owned();
        let found = check(dest, command, overwrite)?;
        let parent = parent_of(dest);
        std::fs::create_dir_all(&parent)
            .map_err(OutDirError::io("creating the parent folder", &parent))?;
        let removed_stale = remove_stale(&parent, &name)?;
        let pid = std::process::id();
        let tmp = loop {
            let candidate = parent.join(format!(".{name}{TMP_TAG}{pid}-{}", suffix()));
            match std::fs::create_dir(&candidate) {
                Ok(()) => break candidate,
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
                Err(e) => {
                    return Err(OutDirError::io("creating the temporary folder", &candidate)(e));
                }
            }
        };
        Ok(Self {
            dest: dest.to_path_buf(),
            tmp,
            command: command.to_string(),
            found,
            removed_stale,
            done: false,
        })
    }

    /// The temporary folder the files are written into before [`Staging::publish`].
    pub fn dir(&self) -> &Path {
        &self.tmp
    }

    /// The destination.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// Stale temporary folders of interrupted runs that [`Staging::prepare`] removed.
    pub fn removed_stale(&self) -> &[PathBuf] {
        &self.removed_stale
    }

    /// Writes the marker file and moves the folder into place; returns the destination. A
    /// destination that is no longer what [`Staging::prepare`] found is refused with
    /// [`OutDirError::Changed`] and left alone.
    pub fn publish(mut self) -> Result<PathBuf, OutDirError> {
        self.publish_with(&mut || {})
    }

    /// [`Staging::publish`], calling `between` after the marker is written and before the
    /// rename: how tests put a competitor at the worst moment.
    #[doc(hidden)]
    pub fn publish_with(&mut self, between: &mut dyn FnMut()) -> Result<PathBuf, OutDirError> {
        write_marker(&self.tmp, &self.command)?;
        between();
        let outcome = match self.found {
            Found::Absent => rename_noreplace(&self.tmp, &self.dest),
            // rename(2) replaces an empty folder and fails once it holds anything.
            Found::Empty => std::fs::rename(&self.tmp, &self.dest),
            Found::Previous => return self.replace_previous(),
        };
        self.settle(outcome)
    }

    /// The outcome of the rename that publishes: done, refused (the output is kept aside), or
    /// another failure.
    fn settle(&mut self, outcome: io::Result<()>) -> Result<PathBuf, OutDirError> {
        match outcome {
            Ok(()) => {
                self.done = true;
                Ok(self.dest.clone())
            }
            Err(e) if refused(&e) => Err(self.keep_aside()),
            Err(e) => Err(OutDirError::io(
                "moving the output into place at",
                &self.dest,
            )(e)),
        }
    }

    /// Replaces a previous output: swap, check what was swapped out, delete it or swap back.
    fn replace_previous(&mut self) -> Result<PathBuf, OutDirError> {
        match exchange(&self.tmp, &self.dest) {
            Ok(()) => {}
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                // Removed meanwhile: take the now absent destination.
                let outcome = rename_noreplace(&self.tmp, &self.dest);
                return self.settle(outcome);
            }
            Err(e) if unsupported(&e) => return self.replace_previous_by_moving_aside(),
            Err(e) => {
                return Err(OutDirError::io(
                    "swapping the output into place at",
                    &self.dest,
                )(e));
            }
        }
        // `tmp` now holds what was at the destination.
        if previous_output(&self.tmp, &self.command).is_ok() {
            self.done = true;
            std::fs::remove_dir_all(&self.tmp).map_err(OutDirError::io(
                "removing the previous output, now at",
                &self.tmp,
            ))?;
            return Ok(self.dest.clone());
        }
        if let Err(e) = exchange(&self.tmp, &self.dest) {
            // Nothing is deleted: what was found stays where the swap put it, and says so.
            self.done = true;
            return Err(OutDirError::Changed {
                path: self.dest.display().to_string(),
                kept: format!(
                    "swapping it back failed ({e}): what was there is now at {}, and the \
                     finished output at {}",
                    self.tmp.display(),
                    self.dest.display()
                ),
            });
        }
        Err(self.keep_aside())
    }

    /// The weaker replacement where `RENAME_EXCHANGE` does not exist: the previous output is
    /// moved aside, checked, and deleted once the new output is in place.
    fn replace_previous_by_moving_aside(&mut self) -> Result<PathBuf, OutDirError> {
        let aside = sibling(
            &self.dest,
            &format!(".ibvs-old-{}-{}", std::process::id(), suffix()),
        );
        match std::fs::rename(&self.dest, &aside) {
            Ok(()) => {}
            Err(e) if e.kind() == io::ErrorKind::NotFound => {}
            Err(e) => {
                return Err(OutDirError::io(
                    "moving the previous output aside",
                    &self.dest,
                )(e));
            }
        }
        if aside.exists() && previous_output(&aside, &self.command).is_err() {
            let _ = std::fs::rename(&aside, &self.dest);
            return Err(self.keep_aside());
        }
        match rename_noreplace(&self.tmp, &self.dest) {
            Ok(()) => {
                self.done = true;
                if aside.exists() {
                    std::fs::remove_dir_all(&aside).map_err(OutDirError::io(
                        "removing the previous output, now at",
                        &aside,
                    ))?;
                }
                Ok(self.dest.clone())
            }
            Err(e) => {
                let _ = std::fs::rename(&aside, &self.dest);
                if refused(&e) {
                    Err(self.keep_aside())
                } else {
                    Err(OutDirError::io(
                        "moving the output into place at",
                        &self.dest,
                    )(e))
                }
            }
        }
    }

    /// Keeps the finished output under a visible name beside the destination and builds the
    /// refusal that says where it is.
    fn keep_aside(&mut self) -> OutDirError {
        let kept = sibling(
            &self.dest,
            &format!(".unpublished-{}-{}", std::process::id(), suffix()),
        );
        let kept = match rename_noreplace(&self.tmp, &kept) {
            Ok(()) => {
                self.done = true;
                format!("the finished output is in {}", kept.display())
            }
            Err(_) => {
                let _ = std::fs::remove_dir_all(&self.tmp);
                self.done = true;
                "the finished output was removed".to_string()
            }
        };
        OutDirError::Changed {
            path: self.dest.display().to_string(),
            kept,
        }
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_dir_all(&self.tmp);
        }
    }
}

/// Checks the destination; see [`Staging::prepare`].
fn check(dest: &Path, command: &str, overwrite: bool) -> Result<Found, OutDirError> {
    let shown = dest.display().to_string();
    let meta = match std::fs::symlink_metadata(dest) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Found::Absent),
        Err(e) => return Err(OutDirError::io("looking at", dest)(e)),
        Ok(m) => m,
    };
    if meta.file_type().is_symlink() {
        return Err(OutDirError::Symlink { path: shown });
    }
    if !meta.is_dir() {
        return Err(OutDirError::NotAFolder { path: shown });
    }
    let mut entries = std::fs::read_dir(dest).map_err(OutDirError::io("reading", dest))?;
    if entries.next().is_none() {
        return Ok(Found::Empty);
    }
    match previous_output(dest, command) {
        Ok(()) if overwrite => Ok(Found::Previous),
        Ok(()) => Err(OutDirError::PreviousOutput {
            path: shown,
            command: command.to_string(),
        }),
        Err(why) => Err(OutDirError::Occupied { path: shown, why }),
    }
}

/// The marker's contents.
#[derive(serde::Serialize, serde::Deserialize)]
struct Marker {
    command: String,
    files: Vec<String>,
}

/// `Ok` when `dir` is an output of `ibvs COMMAND` holding nothing its marker does not list;
/// otherwise why not, as a phrase.
fn previous_output(dir: &Path, command: &str) -> Result<(), String> {
    let text = std::fs::read_to_string(dir.join(MARKER))
        .map_err(|_| format!("is not an output of `ibvs {command}` (no {MARKER} file)"))?;
    let marker: Marker = serde_json::from_str(&text)
        .map_err(|_| format!("is not an output of `ibvs {command}` (unreadable {MARKER})"))?;
    if marker.command != command {
        return Err(format!(
            "is an output of `ibvs {}`, not of `ibvs {command}`",
            marker.command.escape_debug()
        ));
    }
    let mut allowed: BTreeSet<&str> = BTreeSet::new();
    for f in &marker.files {
        allowed.insert(f);
        let mut p = f.as_str();
        while let Some(i) = p.rfind('/') {
            p = &p[..i];
            allowed.insert(p);
        }
    }
    let found = list(dir).map_err(|e| format!("cannot be read ({e})"))?;
    let extra: Vec<&String> = found
        .iter()
        .filter(|f| f.as_str() != MARKER && !allowed.contains(f.as_str()))
        .collect();
    if let Some(first) = extra.first() {
        return Err(format!(
            "holds {} file{} that `ibvs {command}` did not write (such as {})",
            extra.len(),
            if extra.len() == 1 { "" } else { "s" },
            first.escape_debug()
        ));
    }
    Ok(())
}

/// Every entry under `dir` (files and folders), as `/`-separated relative paths.
fn list(dir: &Path) -> io::Result<Vec<String>> {
    fn walk(dir: &Path, prefix: &str, out: &mut Vec<String>) -> io::Result<()> {
        for entry in std::fs::read_dir(dir)? {
            let entry = entry?;
            let name = entry.file_name().to_string_lossy().into_owned();
            let rel = if prefix.is_empty() {
                name
            } else {
                format!("{prefix}/{name}")
            };
            let is_dir = entry.file_type()?.is_dir();
            out.push(rel.clone());
            if is_dir {
                walk(&entry.path(), &rel, out)?;
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    walk(dir, "", &mut out)?;
    out.sort();
    Ok(out)
}

/// Writes the marker listing every file now in `dir`.
fn write_marker(dir: &Path, command: &str) -> Result<(), OutDirError> {
    let files = list(dir).map_err(OutDirError::io("listing", dir))?;
    let marker = Marker {
        command: command.to_string(),
        files: files.into_iter().filter(|f| f != MARKER).collect(),
    };
    let path = dir.join(MARKER);
    let text = serde_json::to_string_pretty(&marker).unwrap_or_default() + "\n";
    std::fs::write(&path, text).map_err(OutDirError::io("writing", &path))
}

/// The folder that holds `dest` (`.` for a bare name).
fn parent_of(dest: &Path) -> PathBuf {
    match dest.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// `dest` with `tail` appended to its name.
fn sibling(dest: &Path, tail: &str) -> PathBuf {
    let mut name = dest.file_name().unwrap_or_default().to_os_string();
    name.push(tail);
    parent_of(dest).join(name)
}

/// Six random lower-case letters and digits.
fn suffix() -> String {
    use rand::Rng;
    const CHARS: &[u8] = b"abcdefghijklmnopqrstuvwxyz0123456789";
    let mut rng = rand::thread_rng();
    (0..6)
        .map(|_| CHARS[rng.gen_range(0..CHARS.len())] as char)
        .collect()
}

/// Removes the temporary folders of `name` in `parent` whose process no longer runs.
fn remove_stale(parent: &Path, name: &str) -> Result<Vec<PathBuf>, OutDirError> {
    let prefix = format!(".{name}{TMP_TAG}");
    let mut removed = Vec::new();
    let entries = std::fs::read_dir(parent).map_err(OutDirError::io("reading", parent))?;
    for entry in entries.flatten() {
        let file_name = entry.file_name();
        let Some(rest) = file_name.to_str().and_then(|n| n.strip_prefix(&prefix)) else {
            continue;
        };
        let Some(pid) = rest.split('-').next().and_then(|p| p.parse::<u32>().ok()) else {
            continue;
        };
        if pid == std::process::id() || process_runs(pid) {
            continue;
        }
        let path = entry.path();
        std::fs::remove_dir_all(&path).map_err(OutDirError::io(
            "removing the stale temporary folder",
            &path,
        ))?;
        removed.push(path);
    }
    Ok(removed)
}

/// Whether process `pid` may still run (when unsure: yes, so its folder is kept).
fn process_runs(pid: u32) -> bool {
    #[cfg(target_os = "linux")]
    if Path::new("/proc/self").exists() {
        // A zombie (killed, not yet reaped) writes nothing more.
        return match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
            Err(_) => false,
            Ok(stat) => stat
                .rsplit_once(')')
                .and_then(|(_, rest)| rest.split_whitespace().next())
                .is_none_or(|state| state != "Z" && state != "X"),
        };
    }
    #[cfg(unix)]
    {
        match i32::try_from(pid)
            .ok()
            .and_then(rustix::process::Pid::from_raw)
        {
            Some(p) => !matches!(
                rustix::process::test_kill_process(p),
                Err(rustix::io::Errno::SRCH)
            ),
            None => true,
        }
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        true
    }
}

/// Whether a rename failed because the destination exists, is not empty or is not a folder:
/// something else is there.
fn refused(e: &io::Error) -> bool {
    matches!(
        e.kind(),
        io::ErrorKind::AlreadyExists
            | io::ErrorKind::DirectoryNotEmpty
            | io::ErrorKind::NotADirectory
            | io::ErrorKind::IsADirectory
    )
}

/// Whether a `renameat2` flag is not supported by the system or the file system.
fn unsupported(e: &io::Error) -> bool {
    e.kind() == io::ErrorKind::Unsupported || e.raw_os_error() == Some(22) // EINVAL
}

/// Renames `from` to `to`, failing if `to` exists.
fn rename_noreplace(from: &Path, to: &Path) -> io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use rustix::fs::{CWD, RenameFlags, renameat_with};
        match renameat_with(CWD, from, CWD, to, RenameFlags::NOREPLACE) {
            Ok(()) => return Ok(()),
            Err(e) => {
                let e = io::Error::from(e);
                if !unsupported(&e) {
                    return Err(e);
                }
            }
        }
    }
    // Without the flag: rename(2) fails over a file or a folder that is not empty, and would
    // only replace an empty folder.
    if std::fs::symlink_metadata(to).is_ok() {
        return Err(io::Error::from(io::ErrorKind::AlreadyExists));
    }
    std::fs::rename(from, to)
}

/// Swaps `a` and `b` atomically (Linux); elsewhere `Unsupported`.
fn exchange(a: &Path, b: &Path) -> io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use rustix::fs::{CWD, RenameFlags, renameat_with};
        renameat_with(CWD, a, CWD, b, RenameFlags::EXCHANGE).map_err(io::Error::from)
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = (a, b);
        Err(io::Error::from(io::ErrorKind::Unsupported))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn staged(dest: &Path, command: &str, overwrite: bool, file: &str) -> Staging {
        let s = Staging::prepare(dest, command, overwrite).unwrap();
        std::fs::create_dir_all(s.dir().join("sub")).unwrap();
        std::fs::write(s.dir().join(file), "new").unwrap();
        std::fs::write(s.dir().join("sub/inner.txt"), "new").unwrap();
        s
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn publishes_an_absent_destination_with_its_marker() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("out");
        let s = staged(&dest, "run", false, "a.txt");
        assert!(!dest.exists(), "nothing visible before publishing");
        assert_eq!(s.publish().unwrap(), dest);
        assert_eq!(names(&dest), [MARKER, "a.txt", "sub"]);
        assert!(previous_output(&dest, "run").is_ok());
        assert_eq!(names(root.path()), ["out"], "no temporary folder left");
    }

    #[test]
    fn refuses_files_folders_and_other_outputs_and_leaves_them_alone() {
        let root = tempfile::tempdir().unwrap();
        let file = root.path().join("file");
        std::fs::write(&file, "mine").unwrap();
        for overwrite in [false, true] {
            let e = Staging::prepare(&file, "run", overwrite).unwrap_err();
            assert!(matches!(e, OutDirError::NotAFolder { .. }), "{e}");
        }
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");

        let full = root.path().join("full");
        std::fs::create_dir(&full).unwrap();
        std::fs::write(full.join("keep.txt"), "mine").unwrap();
        let e = Staging::prepare(&full, "run", true).unwrap_err();
        assert!(e.to_string().contains("no .ibvs-output file"), "{e}");

        let other = root.path().join("other");
        staged(&other, "study", false, "a.txt").publish().unwrap();
        let e = Staging::prepare(&other, "run", true).unwrap_err();
        assert!(e.to_string().contains("an output of `ibvs study`"), "{e}");
        let e = Staging::prepare(&other, "study", false).unwrap_err();
        assert!(matches!(e, OutDirError::PreviousOutput { .. }), "{e}");

        // A previous output with a file added by hand is not replaced.
        std::fs::write(other.join("notes.txt"), "mine").unwrap();
        let e = Staging::prepare(&other, "study", true).unwrap_err();
        assert!(e.to_string().contains("such as notes.txt"), "{e}");
        assert_eq!(
            std::fs::read_to_string(other.join("notes.txt")).unwrap(),
            "mine"
        );
        assert!(matches!(
            Staging::prepare(&root.path().join(".."), "run", false),
            Err(OutDirError::NoName { .. })
        ));
    }

    #[test]
    fn overwrite_replaces_a_previous_output_of_the_same_command() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("out");
        staged(&dest, "run", false, "old.txt").publish().unwrap();
        staged(&dest, "run", true, "new.txt").publish().unwrap();
        assert_eq!(names(&dest), [MARKER, "new.txt", "sub"]);
        assert_eq!(names(root.path()), ["out"]);
    }

    #[test]
    fn a_destination_that_appears_before_the_rename_is_left_alone() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("out");
        let mut s = staged(&dest, "run", false, "a.txt");
        let e = s
            .publish_with(&mut || {
                std::fs::create_dir(&dest).unwrap();
                std::fs::write(dest.join("theirs.txt"), "theirs").unwrap();
            })
            .unwrap_err();
        assert!(matches!(e, OutDirError::Changed { .. }), "{e}");
        assert_eq!(names(&dest), ["theirs.txt"]);
        let kept: Vec<String> = names(root.path())
            .into_iter()
            .filter(|n| n.starts_with("out.unpublished-"))
            .collect();
        assert_eq!(kept.len(), 1, "{:?}", names(root.path()));
        assert!(e.to_string().contains(&kept[0]), "{e}");
        assert!(root.path().join(&kept[0]).join("a.txt").is_file());
    }

    #[test]
    fn of_two_writers_past_the_check_exactly_one_publishes() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("out");
        let first = staged(&dest, "run", false, "first.txt");
        let second = staged(&dest, "run", false, "second.txt");
        first.publish().unwrap();
        let e = second.publish().unwrap_err();
        assert!(matches!(e, OutDirError::Changed { .. }), "{e}");
        assert_eq!(names(&dest), [MARKER, "first.txt", "sub"]);
        // Also when both found the destination an empty folder.
        let empty = root.path().join("empty");
        std::fs::create_dir(&empty).unwrap();
        let first = staged(&empty, "run", false, "first.txt");
        let second = staged(&empty, "run", false, "second.txt");
        first.publish().unwrap();
        assert!(matches!(second.publish(), Err(OutDirError::Changed { .. })));
        assert_eq!(names(&empty), [MARKER, "first.txt", "sub"]);
    }

    #[test]
    fn an_empty_destination_filled_before_the_rename_is_left_alone() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("out");
        std::fs::create_dir(&dest).unwrap();
        let mut s = staged(&dest, "preprocess", false, "a.txt");
        let e = s
            .publish_with(&mut || std::fs::write(dest.join("theirs.txt"), "theirs").unwrap())
            .unwrap_err();
        assert!(matches!(e, OutDirError::Changed { .. }), "{e}");
        assert_eq!(names(&dest), ["theirs.txt"]);
    }

    #[test]
    fn overwrite_swaps_back_a_folder_replaced_before_the_rename() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("out");
        staged(&dest, "run", false, "old.txt").publish().unwrap();
        let mut s = staged(&dest, "run", true, "new.txt");
        let e = s
            .publish_with(&mut || {
                std::fs::remove_dir_all(&dest).unwrap();
                std::fs::create_dir(&dest).unwrap();
                std::fs::write(dest.join("theirs.txt"), "theirs").unwrap();
            })
            .unwrap_err();
        assert!(matches!(e, OutDirError::Changed { .. }), "{e}");
        assert_eq!(names(&dest), ["theirs.txt"]);
        // A previous output that was given a foreign file meanwhile is swapped back too.
        let root2 = tempfile::tempdir().unwrap();
        let dest2 = root2.path().join("out");
        staged(&dest2, "run", false, "old.txt").publish().unwrap();
        let mut s = staged(&dest2, "run", true, "new.txt");
        let e = s
            .publish_with(&mut || std::fs::write(dest2.join("theirs.txt"), "theirs").unwrap())
            .unwrap_err();
        assert!(matches!(e, OutDirError::Changed { .. }), "{e}");
        assert_eq!(names(&dest2), [MARKER, "old.txt", "sub", "theirs.txt"]);
    }

    #[test]
    fn stale_temporary_folders_of_dead_processes_are_removed() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("out");
        // A process that has exited and been reaped.
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let dead = child.id();
        child.wait().unwrap();
        let stale = root.path().join(format!(".out{TMP_TAG}{dead}-abcdef"));
        std::fs::create_dir(&stale).unwrap();
        std::fs::write(stale.join("partial"), "x").unwrap();
        let live = root.path().join(format!(".out{TMP_TAG}1-abcdef"));
        std::fs::create_dir(&live).unwrap();
        let other = root.path().join(format!(".else{TMP_TAG}{dead}-abcdef"));
        std::fs::create_dir(&other).unwrap();
        let s = Staging::prepare(&dest, "run", false).unwrap();
        assert_eq!(s.removed_stale(), std::slice::from_ref(&stale));
        assert!(!stale.exists());
        assert!(live.exists(), "pid 1 runs: its folder is left alone");
        assert!(other.exists(), "another destination's folder is left alone");
        drop(s);
    }

    #[test]
    fn dropping_without_publishing_leaves_nothing() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("out");
        drop(staged(&dest, "run", false, "a.txt"));
        assert_eq!(std::fs::read_dir(root.path()).unwrap().count(), 0);
    }
}
