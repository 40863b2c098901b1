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
//! - A previous output is replaced only if the folder swapped out is the very folder the check
//!   found: the same inode and the same marker (each marker holds a random `id`), so an output
//!   published by a concurrent writer meanwhile is never deleted: it is swapped back and this
//!   writer's output is kept aside.
//! - Temporary folders are named `.SHORT.ibvs-tmp-HASH-PID-XXXXXX`, beside the destination
//!   (`SHORT` is the start of its name, `HASH` a hash of the whole name, so the name stays short
//!   however long the destination's is). A process killed while writing leaves its folder
//!   behind; the next [`Staging::prepare`] for the same destination removes every such folder
//!   whose process no longer runs, and reports it in [`Staging::removed_stale`]. A folder whose
//!   process still runs is left alone. A temporary folder whose parent folder was moved away
//!   meanwhile is found through the parent folder held open, and removed there.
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

/// What marks a temporary folder, between the destination's short name and its hash.
const TMP_TAG: &str = ".ibvs-tmp-";

/// The most bytes of the destination's name a temporary folder's name starts with.
const SHORT_NAME: usize = 32;

/// The longest file name most file systems take (`NAME_MAX`).
const NAME_MAX: usize = 255;

/// The largest marker file read: a list of a million files is about 40 MB.
const MAX_MARKER_BYTES: u64 = 64 << 20;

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

/// Which folder the check found as a previous output: its inode and its marker's text.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Identity {
    dev: u64,
    ino: u64,
    marker: String,
}

impl Identity {
    fn of(meta: &std::fs::Metadata, marker: String) -> Self {
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            Self {
                dev: meta.dev(),
                ino: meta.ino(),
                marker,
            }
        }
        #[cfg(not(unix))]
        {
            let _ = meta;
            Self {
                dev: 0,
                ino: 0,
                marker,
            }
        }
    }
}

/// What the destination held when it was checked.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Found {
    Absent,
    Empty,
    /// A previous output of the command, with the identity it had.
    Previous(Identity),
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
    /// The folder holding `tmp`, held open so that `tmp` is found again if it is moved.
    parent_dir: Option<std::fs::File>,
    done: bool,
}

impl Staging {
    /// Checks `dest` for an output of `ibvs COMMAND` (`command` is e.g. `"run"`) and creates
    /// the temporary folder beside it (creating missing parent folders). `dest` must be absent,
    /// an empty folder, or with `overwrite` a previous output of the same command. Stale
    /// temporary folders of `dest` left by processes that no longer run are removed first.
    ///
    /// `dest` is normalised first: `X/sd/.` and `X/sd/` name the folder `X/sd`.
    pub fn prepare(dest: &Path, command: &str, overwrite: bool) -> Result<Self, OutDirError> {
        let shown = dest.display().to_string();
        // `X/sd/.` is `X/sd`: renaming onto a path that ends in `.` fails, so it is normalised
        // here, before any work, rather than refused after it.
        let dest: PathBuf = dest.components().collect();
        let dest = dest.as_path();
        let name = dest
            .file_name()
            .filter(|_| !dest.ends_with(".."))
            .ok_or_else(|| OutDirError::NoName {
                path: shown.clone(),
            })?
            .to_string_lossy()
            .into_owned();
        let found = check(dest, &shown, command, overwrite)?;
        let parent = parent_of(dest);
        std::fs::create_dir_all(&parent)
            .map_err(OutDirError::io("creating the parent folder", &parent))?;
        let removed_stale = remove_stale(&parent, &name)?;
        let parent_dir = std::fs::File::open(&parent).ok();
        let pid = std::process::id();
        let tmp_prefix = tmp_prefix(&name);
        let tmp = loop {
            let candidate = parent.join(format!("{tmp_prefix}{pid}-{}", suffix()));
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
            parent_dir,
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
            Found::Previous(_) => return self.replace_previous(),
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
        // `tmp` now holds what was at the destination: deleted only if it is the very folder
        // the check found (another writer's output published meanwhile is not).
        if self.is_what_was_found(&self.tmp) {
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
        if aside.exists() && !self.is_what_was_found(&aside) {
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

    /// Whether `dir` is the previous output the check found, unchanged: the same folder (inode),
    /// the same marker, and nothing added that the marker does not list.
    fn is_what_was_found(&self, dir: &Path) -> bool {
        let Found::Previous(expected) = &self.found else {
            return false;
        };
        let Ok(meta) = std::fs::symlink_metadata(dir) else {
            return false;
        };
        match previous_output(dir, &self.command) {
            Ok(marker) => Identity::of(&meta, marker) == *expected,
            Err(_) => false,
        }
    }

    /// Where the temporary folder is now: its path, or where its parent folder was moved to
    /// (found through the parent folder held open; Linux).
    fn tmp_now(&self) -> Option<PathBuf> {
        if std::fs::symlink_metadata(&self.tmp).is_ok() {
            return Some(self.tmp.clone());
        }
        #[cfg(target_os = "linux")]
        {
            use std::os::fd::AsRawFd;
            let fd = self.parent_dir.as_ref()?.as_raw_fd();
            let parent = std::fs::read_link(format!("/proc/self/fd/{fd}")).ok()?;
            let moved = parent.join(self.tmp.file_name()?);
            if std::fs::symlink_metadata(&moved).is_ok_and(|m| m.is_dir()) {
                return Some(moved);
            }
        }
        None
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
        if !self.done
            && let Some(tmp) = self.tmp_now()
        {
            let _ = std::fs::remove_dir_all(tmp);
        }
    }
}

/// Checks the destination (`shown` as the user gave it); see [`Staging::prepare`].
fn check(dest: &Path, shown: &str, command: &str, overwrite: bool) -> Result<Found, OutDirError> {
    let shown = shown.to_string();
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
        Ok(marker) if overwrite => Ok(Found::Previous(Identity::of(&meta, marker))),
        Ok(_) => Err(OutDirError::PreviousOutput {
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
    /// Random, new for every output: two outputs never have the same marker.
    #[serde(default)]
    id: String,
}

/// The marker's text, read only if it is a regular file (a FIFO in its place would block the
/// read; a device could be read forever) and at most [`MAX_MARKER_BYTES`] of it.
fn read_marker(dir: &Path, command: &str) -> Result<String, String> {
    use std::io::Read;
    let path = dir.join(MARKER);
    let not_output = |what: String| format!("is not an output of `ibvs {command}` ({what})");
    match std::fs::symlink_metadata(&path) {
        Err(_) => return Err(not_output(format!("no {MARKER} file"))),
        Ok(m) if !m.is_file() => {
            return Err(not_output(format!(
                "its {MARKER} is {}, not a file",
                crate::files::kind_phrase(&m.file_type())
            )));
        }
        Ok(_) => {}
    }
    let unreadable = |e: io::Error| not_output(format!("{MARKER} cannot be read: {e}"));
    let file = crate::files::open_regular(&path).map_err(unreadable)?;
    let mut bytes = Vec::new();
    file.take(MAX_MARKER_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(unreadable)?;
    if bytes.len() as u64 > MAX_MARKER_BYTES {
        return Err(not_output(format!(
            "its {MARKER} is larger than {MAX_MARKER_BYTES} bytes"
        )));
    }
    String::from_utf8(bytes).map_err(|_| not_output(format!("unreadable {MARKER}")))
}

/// The marker's text when `dir` is an output of `ibvs COMMAND` holding nothing its marker does
/// not list; otherwise why not, as a phrase.
fn previous_output(dir: &Path, command: &str) -> Result<String, String> {
    let text = read_marker(dir, command)?;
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
    Ok(text)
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
        id: (0..3).map(|_| suffix()).collect(),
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

/// The first bytes of `text`, at most `max`, cut at a character boundary.
fn head(text: &str, max: usize) -> &str {
    let mut end = text.len().min(max);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    &text[..end]
}

/// `dest` with `tail` appended to its name, the name cut so that the whole fits a file name.
fn sibling(dest: &Path, tail: &str) -> PathBuf {
    let name = dest.file_name().unwrap_or_default().to_string_lossy();
    let name = head(&name, NAME_MAX.saturating_sub(tail.len()));
    parent_of(dest).join(format!("{name}{tail}"))
}

/// How the names of the temporary folders of destination `name` start, up to the process id:
/// `.SHORT.ibvs-tmp-HASH-`, at most 52 bytes whatever the length of `name`.
fn tmp_prefix(name: &str) -> String {
    // FNV-1a: stable across runs and versions, unlike the standard library's hasher.
    let hash = name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    });
    format!(
        ".{}{TMP_TAG}{:08x}-",
        head(name, SHORT_NAME),
        (hash ^ (hash >> 32)) as u32
    )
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
    let prefix = tmp_prefix(name);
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
        let stale = root
            .path()
            .join(format!("{}{dead}-abcdef", tmp_prefix("out")));
        std::fs::create_dir(&stale).unwrap();
        std::fs::write(stale.join("partial"), "x").unwrap();
        let live = root.path().join(format!("{}1-abcdef", tmp_prefix("out")));
        std::fs::create_dir(&live).unwrap();
        let other = root
            .path()
            .join(format!("{}{dead}-abcdef", tmp_prefix("else")));
        std::fs::create_dir(&other).unwrap();
        let s = Staging::prepare(&dest, "run", false).unwrap();
        assert_eq!(s.removed_stale(), std::slice::from_ref(&stale));
        assert!(!stale.exists());
        assert!(live.exists(), "pid 1 runs: its folder is left alone");
        assert!(other.exists(), "another destination's folder is left alone");
        drop(s);
    }

    #[test]
    fn of_two_overwriters_of_one_previous_output_the_later_never_deletes_the_first() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("out");
        staged(&dest, "study", false, "old.txt").publish().unwrap();
        // Both checked the same previous output; `first` publishes, then `second`.
        let first = staged(&dest, "study", true, "first.txt");
        let second = staged(&dest, "study", true, "second.txt");
        first.publish().unwrap();
        let e = second.publish().unwrap_err();
        assert!(matches!(e, OutDirError::Changed { .. }), "{e}");
        assert_eq!(
            names(&dest),
            [MARKER, "first.txt", "sub"],
            "first's output kept"
        );
        let kept: Vec<String> = names(root.path())
            .into_iter()
            .filter(|n| n.starts_with("out.unpublished-"))
            .collect();
        assert_eq!(kept.len(), 1, "{:?}", names(root.path()));
        assert!(root.path().join(&kept[0]).join("second.txt").is_file());
        // Another output of the command moved in place meanwhile is not deleted either.
        let other = root.path().join("other");
        let third = staged(&dest, "study", true, "third.txt");
        staged(&other, "study", false, "moved.txt")
            .publish()
            .unwrap();
        std::fs::remove_dir_all(&dest).unwrap();
        std::fs::rename(&other, &dest).unwrap();
        assert!(matches!(third.publish(), Err(OutDirError::Changed { .. })));
        assert_eq!(names(&dest), [MARKER, "moved.txt", "sub"]);
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_in_place_of_the_marker_is_refused_without_blocking() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("out");
        std::fs::create_dir(&dest).unwrap();
        let marker = dest.join(MARKER);
        rustix::fs::mkfifoat(rustix::fs::CWD, &marker, rustix::fs::Mode::RUSR).unwrap();
        let t0 = std::time::Instant::now();
        for overwrite in [false, true] {
            let e = Staging::prepare(&dest, "run", overwrite).unwrap_err();
            assert!(
                e.to_string()
                    .contains("its .ibvs-output is a FIFO (named pipe)"),
                "{e}"
            );
        }
        assert!(t0.elapsed().as_secs() < 5);
    }

    #[test]
    fn a_destination_name_of_255_bytes_and_a_trailing_dot_are_written() {
        let root = tempfile::tempdir().unwrap();
        for len in [233, 255] {
            let dest = root.path().join("n".repeat(len));
            let s = staged(&dest, "run", false, "a.txt");
            assert!(
                s.dir().file_name().unwrap().len() <= 52 + 17,
                "{:?}",
                s.dir()
            );
            s.publish().unwrap();
            assert!(dest.join("a.txt").is_file());
            // Kept aside under a name that fits too.
            let mut s = staged(&dest, "run", true, "b.txt");
            let e = s
                .publish_with(&mut || std::fs::write(dest.join("theirs"), "").unwrap())
                .unwrap_err();
            assert!(e.to_string().contains("the finished output is in"), "{e}");
        }
        let sd = root.path().join("sd");
        let given = root.path().join("sd/.");
        staged(&given, "run", false, "a.txt").publish().unwrap();
        assert!(sd.join("a.txt").is_file());
        staged(&given, "run", true, "b.txt").publish().unwrap();
        assert_eq!(names(&sd), [MARKER, "b.txt", "sub"]);
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn a_temporary_folder_whose_parent_moved_is_removed_there() {
        let root = tempfile::tempdir().unwrap();
        let parent = root.path().join("p");
        let dest = parent.join("out");
        let s = staged(&dest, "run", false, "a.txt");
        let moved = root.path().join("moved");
        std::fs::rename(&parent, &moved).unwrap();
        // Listing the folder for its marker fails: it is no longer where it was.
        let e = s.publish().unwrap_err();
        assert!(matches!(e, OutDirError::Io { .. }), "{e}");
        assert_eq!(
            names(&moved),
            Vec::<String>::new(),
            "no temporary folder left"
        );
    }

    #[test]
    fn dropping_without_publishing_leaves_nothing() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("out");
        drop(staged(&dest, "run", false, "a.txt"));
        assert_eq!(std::fs::read_dir(root.path()).unwrap().count(), 0);
    }
}
