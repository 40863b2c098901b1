//! The command line: a thin layer over the library, one file per subcommand.

use std::borrow::Cow;
use std::io::{self, Write};

/// `println!` that returns a write error on stdout (a closed pipe, a full disk) instead of
/// panicking: `outln!("{x}")?`.
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::cli::write_stdout_line(format_args!($($arg)*))
    };
}

/// `eprintln!` that never panics: a message that cannot reach stderr (`2>/dev/full`) is dropped,
/// and the exit status still tells the outcome.
macro_rules! errln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

pub mod bench;
pub mod compare;
pub mod features;
pub mod preprocess;
pub mod robot;
pub mod run;
pub mod scenario;
pub mod scenarios;
pub mod sensitivity;
pub mod stream;
pub mod study;

/// Whether `e` is the refusal of an output folder that holds a previous output of the command
/// (the command line then names the option that replaces it).
pub fn is_previous_output(e: &anyhow::Error) -> bool {
    use ibvs::outdir::OutDirError;
    e.chain().any(|c| {
        let folder = c
            .downcast_ref::<OutDirError>()
            .or_else(|| match c.downcast_ref::<ibvs::sim::SimError>() {
                Some(ibvs::sim::SimError::OutputFolder(f)) => Some(f),
                _ => None,
            })
            .or_else(|| match c.downcast_ref::<ibvs::study::StudyError>() {
                Some(ibvs::study::StudyError::Folder(f)) => Some(f),
                _ => None,
            });
        matches!(folder, Some(OutDirError::PreviousOutput { .. }))
    })
}

/// Writes one line to stdout; see `outln!`.
pub fn write_stdout_line(args: std::fmt::Arguments) -> anyhow::Result<()> {
    let mut out = io::stdout().lock();
    out.write_fmt(args)
        .and_then(|()| out.write_all(b"\n"))
        .map_err(stdout_error)
}

/// Writes `text` to stdout as it is (no line break added); see `outln!`.
pub fn write_stdout(text: &str) -> anyhow::Result<()> {
    io::stdout()
        .lock()
        .write_all(text.as_bytes())
        .map_err(stdout_error)
}

/// The error of a failed write on stdout, naming a reader that went away plainly.
pub fn stdout_error(e: io::Error) -> anyhow::Error {
    if e.kind() == io::ErrorKind::BrokenPipe {
        anyhow::anyhow!("stdout was closed by its reader (broken pipe); output is incomplete")
    } else {
        anyhow::Error::new(e).context("writing stdout")
    }
}

/// `text` with its control characters (escape sequences, bells, line breaks) written as Rust
/// escapes, for echoing user strings (scenario names, paths, messages) on a terminal.
pub fn escaped(text: &str) -> Cow<'_, str> {
    if !text.chars().any(char::is_control) {
        return Cow::Borrowed(text);
    }
    Cow::Owned(
        text.chars()
            .map(|c| {
                if c.is_control() {
                    c.escape_default().to_string()
                } else {
                    c.to_string()
                }
            })
            .collect(),
    )
}

/// The longest word (a run without white space: a path, a name) an error message prints whole;
/// a longer one is shortened to its start and end around the count of bytes left out.
pub const MAX_MESSAGE_WORD: usize = 200;

/// `text` with every word longer than [`MAX_MESSAGE_WORD`] bytes shortened to its first 100
/// and last 60 bytes around `...[N bytes]...`, so that a 4 KB path or a 900 KB name cannot
/// flood the terminal; the start and the end (the file name) still say which it was.
pub fn shortened(text: &str) -> Cow<'_, str> {
    let long = |w: &str| w.len() > MAX_MESSAGE_WORD;
    if !text.split_whitespace().any(long) {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(MAX_MESSAGE_WORD * 4);
    let mut rest = text;
    while !rest.is_empty() {
        let end = rest.find(char::is_whitespace).unwrap_or(rest.len());
        let (word, tail) = rest.split_at(end);
        if long(word) {
            let mut head = 100;
            while !word.is_char_boundary(head) {
                head -= 1;
            }
            let mut foot = word.len() - 60;
            while !word.is_char_boundary(foot) {
                foot += 1;
            }
            out.push_str(&word[..head]);
            out.push_str(&format!("...[{} bytes]...", foot - head));
            out.push_str(&word[foot..]);
        } else {
            out.push_str(word);
        }
        let space = tail.len() - tail.trim_start().len();
        out.push_str(&tail[..space]);
        rest = &tail[space..];
    }
    Cow::Owned(out)
}

/// [`escaped`] for a path.
pub fn escaped_path(path: &std::path::Path) -> String {
    escaped(&path.display().to_string()).into_owned()
}

/// Prints on stderr the stale temporary folders that preparing an output removed.
pub fn report_removed_stale(removed: &[std::path::PathBuf]) {
    for p in removed {
        errln!(
            "note: removed {}, the temporary folder of an interrupted earlier run",
            escaped_path(p)
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_words_are_shortened_and_short_ones_kept() {
        assert_eq!(shortened("a b  c"), "a b  c");
        let path = format!("/tmp/{}/out", "d".repeat(4000));
        let text = format!("error: {path}: is a file");
        let short = shortened(&text);
        assert!(short.len() < 200 + MAX_MESSAGE_WORD, "{short}");
        assert!(short.starts_with("error: /tmp/ddd"), "{short}");
        assert!(short.ends_with("ddd/out: is a file"), "{short}");
        assert!(short.contains("...[3850 bytes]..."), "{short}");
        // Multi-byte characters are cut at their boundaries.
        let wide = "é".repeat(300);
        assert!(shortened(&wide).contains("bytes]"));
    }

    #[test]
    fn control_characters_are_escaped_and_the_rest_kept() {
        assert_eq!(escaped("task1 ü"), "task1 ü");
        assert_eq!(escaped("a\u{1b}[31mb\u{7}\nc"), "a\\u{1b}[31mb\\u{7}\\nc");
    }
}
