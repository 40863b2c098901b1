//! Opening input files without blocking: a FIFO with no writer, a socket or a device named as
//! an input (a URDF, a scenario, an image, an output folder's marker) is refused by its kind
//! instead of freezing the command or being read forever (docs/limits.md).

use std::fs::{File, FileType};
use std::io;
use std::path::Path;

/// What a file type is, as a phrase for messages: "a FIFO (named pipe)", "a folder", ...
pub fn kind_phrase(ft: &FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if ft.is_socket() {
            return "a socket";
        }
        if ft.is_char_device() {
            return "a character device";
        }
        if ft.is_block_device() {
            return "a block device";
        }
    }
    if ft.is_dir() {
        "a folder"
    } else if ft.is_symlink() {
        "a symbolic link"
    } else if ft.is_file() {
        "a regular file"
    } else {
        "not a regular file"
    }
}

/// The error for an input that is not a regular file: its kind, and that it was not read.
fn not_regular(ft: &FileType) -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidInput,
        format!(
            "is {}, not a regular file; it was not read",
            kind_phrase(ft)
        ),
    )
}

/// Opens `path` for reading if it is a regular file (a symbolic link to one is followed).
///
/// Its kind is looked at before it is opened, and it is opened with `O_NONBLOCK`, so that a
/// FIFO put in its place meanwhile cannot block the open either, and checked again on the open
/// file; a FIFO, socket, device or folder is an
/// [`io::ErrorKind::InvalidInput`] error saying what it is. On a regular file `O_NONBLOCK`
/// has no effect on reads.
///
/// ```
/// let e = ibvs::files::open_regular(std::path::Path::new("/dev/null")).unwrap_err();
/// assert_eq!(e.to_string(), "is a character device, not a regular file; it was not read");
/// ```
pub fn open_regular(path: &Path) -> io::Result<File> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(rustix::fs::OFlags::NONBLOCK.bits() as i32);
    }
    // Looked at first (a socket cannot even be opened), then again on the open file.
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(not_regular(&meta.file_type()));
    }
    let file = options.open(path)?;
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(not_regular(&meta.file_type()));
    }
    Ok(file)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(unix)]
    #[test]
    fn fifos_sockets_and_folders_are_refused_by_kind_without_blocking() {
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("fifo");
        rustix::fs::mkfifoat(
            rustix::fs::CWD,
            &fifo,
            rustix::fs::Mode::RUSR | rustix::fs::Mode::WUSR,
        )
        .unwrap();
        let e = open_regular(&fifo).unwrap_err();
        assert!(e.to_string().starts_with("is a FIFO (named pipe)"), "{e}");
        let sock = dir.path().join("sock");
        let _listener = std::os::unix::net::UnixListener::bind(&sock).unwrap();
        let e = open_regular(&sock).unwrap_err();
        assert!(e.to_string().starts_with("is a socket"), "{e}");
        let e = open_regular(dir.path()).unwrap_err();
        assert!(e.to_string().starts_with("is a folder"), "{e}");
        let file = dir.path().join("f");
        std::fs::write(&file, "x").unwrap();
        assert!(open_regular(&file).is_ok());
    }
}
