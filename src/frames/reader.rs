//! Reading a stream of same-size frames (raw gray8 or concatenated binary PGM) into a frame
//! buffer, with every header field bounded before anything is allocated or read past it.

use std::io::{self, BufRead, ErrorKind, Read};

/// The most bytes a PGM header may take (magic, sizes, maxval, comments and whitespace): a
/// stream of endless comments is an error, not an endless read.
pub const MAX_PGM_HEADER_BYTES: usize = 4096;
/// The longest PGM header token (a size of 20 digits is already beyond `u32`).
const MAX_TOKEN: usize = 20;

/// How frames are laid out in a stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum StreamFormat {
    /// Raw 8-bit gray frames of exactly `width * height` bytes, back to back
    /// (`ffmpeg ... -f rawvideo -pix_fmt gray -`).
    Gray8,
    /// Concatenated binary PGM (P5, maxval 255) frames of the declared size.
    Pgm,
}

/// Why a frame could not be read. Messages name the frame and the stream.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The input failed.
    #[error("reading {stream}")]
    Io {
        /// The stream's name.
        stream: String,
        /// What the operating system said.
        #[source]
        source: io::Error,
    },
    /// The input ended inside a frame.
    #[error(
        "truncated frame {index} on {stream}: {got} of {expected} {what}bytes arrived before the end of the input"
    )]
    Truncated {
        /// The stream's name.
        stream: String,
        /// The frame (from 0).
        index: u64,
        /// Bytes read.
        got: usize,
        /// Bytes a frame has.
        expected: usize,
        /// `"pixel "` for a PGM frame, empty for raw frames.
        what: &'static str,
    },
    /// A PGM header is malformed: wrong magic, a missing or non-numeric field, a field too
    /// long, a header above [`MAX_PGM_HEADER_BYTES`].
    #[error("frame {index} on {stream}: {problem}")]
    Header {
        /// The stream's name.
        stream: String,
        /// The frame (from 0).
        index: u64,
        /// What is wrong.
        problem: String,
    },
    /// A PGM frame's size differs from the stream's.
    #[error(
        "frame {index} on {stream} is {w}x{h}, but the stream's frame size is {width}x{height}"
    )]
    SizeMismatch {
        /// The stream's name.
        stream: String,
        /// The frame (from 0).
        index: u64,
        /// The frame's width.
        w: u32,
        /// The frame's height.
        h: u32,
        /// The stream's width.
        width: u32,
        /// The stream's height.
        height: u32,
    },
}

/// Reads same-size frames from a byte stream, one [`FrameReader::read_into`] per frame.
///
/// ```
/// use ibvs::frames::{FrameReader, StreamFormat};
/// let data = b"P5 2 1 255\n\x10\x20P5\n# a comment\n2 1\n255\n\x30\x40".to_vec();
/// let mut reader = FrameReader::new(&data[..], StreamFormat::Pgm, 2, 1, "stdin");
/// let mut frame = [0u8; 2];
/// assert!(reader.read_into(&mut frame)?);
/// assert_eq!(frame, [0x10, 0x20]);
/// assert!(reader.read_into(&mut frame)?);
/// assert_eq!(frame, [0x30, 0x40]);
/// assert!(!reader.read_into(&mut frame)?);
/// # Ok::<(), ibvs::frames::ReadError>(())
/// ```
pub struct FrameReader<R> {
    input: R,
    format: StreamFormat,
    width: u32,
    height: u32,
    name: String,
    index: u64,
}

impl<R: BufRead> FrameReader<R> {
    /// A reader of `width x height` frames in `format` from `input`; `name` names the stream in
    /// errors (`"stdin"`).
    pub fn new(input: R, format: StreamFormat, width: u32, height: u32, name: &str) -> Self {
        Self {
            input,
            format,
            width,
            height,
            name: name.to_string(),
            index: 0,
        }
    }

    /// Frames read so far.
    pub fn frames_read(&self) -> u64 {
        self.index
    }

    /// Reads the next frame into `frame` (which must hold `width * height` bytes): `Ok(true)`
    /// for a frame, `Ok(false)` at the end of the input between frames.
    pub fn read_into(&mut self, frame: &mut [u8]) -> Result<bool, ReadError> {
        let got = match self.format {
            StreamFormat::Gray8 => self.gray8(frame)?,
            StreamFormat::Pgm => self.pgm(frame)?,
        };
        if got {
            self.index += 1;
        }
        Ok(got)
    }

    fn io(&self, source: io::Error) -> ReadError {
        ReadError::Io {
            stream: self.name.clone(),
            source,
        }
    }

    fn header(&self, problem: String) -> ReadError {
        ReadError::Header {
            stream: self.name.clone(),
            index: self.index,
            problem,
        }
    }

    fn truncated(&self, got: usize, expected: usize, what: &'static str) -> ReadError {
        ReadError::Truncated {
            stream: self.name.clone(),
            index: self.index,
            got,
            expected,
            what,
        }
    }

    fn gray8(&mut self, frame: &mut [u8]) -> Result<bool, ReadError> {
        let got = read_full(&mut self.input, frame).map_err(|e| self.io(e))?;
        raw_frame(got, frame.len(), &self.name, self.index)
    }

    /// One byte of the header, counted against [`MAX_PGM_HEADER_BYTES`]; `None` at the end.
    fn header_byte(&mut self, used: &mut usize) -> Result<Option<u8>, ReadError> {
        let byte = match self.input.fill_buf() {
            Ok(b) => b.first().copied(),
            Err(e) if e.kind() == ErrorKind::Interrupted => return self.header_byte(used),
            Err(e) => return Err(self.io(e)),
        };
        if byte.is_some() {
            self.input.consume(1);
            *used += 1;
            if *used > MAX_PGM_HEADER_BYTES {
                return Err(self.header(format!(
                    "the PGM header is longer than {MAX_PGM_HEADER_BYTES} bytes"
                )));
            }
        }
        Ok(byte)
    }

    /// One whitespace-separated header token (skipping `#` comments, which are not stored);
    /// `None` at the end of the input.
    fn token(&mut self, used: &mut usize) -> Result<Option<String>, ReadError> {
        let mut tok = Vec::new();
        while let Some(byte) = self.header_byte(used)? {
            if byte == b'#' && tok.is_empty() {
                while let Some(c) = self.header_byte(used)? {
                    if c == b'\n' {
                        break;
                    }
                }
            } else if byte.is_ascii_whitespace() {
                if !tok.is_empty() {
                    break;
                }
            } else {
                tok.push(byte);
                if tok.len() > MAX_TOKEN {
                    return Err(self.header(format!(
                        "malformed PGM header: token longer than {MAX_TOKEN} bytes"
                    )));
                }
            }
        }
        Ok((!tok.is_empty()).then(|| String::from_utf8_lossy(&tok).into_owned()))
    }

    fn pgm(&mut self, frame: &mut [u8]) -> Result<bool, ReadError> {
        let mut used = 0;
        let Some(magic) = self.token(&mut used)? else {
            return Ok(false);
        };
        if magic != "P5" {
            return Err(self.header(format!(
                "not a binary PGM: magic {magic:?}, expected \"P5\""
            )));
        }
        let mut field = |name: &str| -> Result<u32, ReadError> {
            let tok = self
                .token(&mut used)?
                .ok_or_else(|| self.header(format!("truncated PGM header: no {name}")))?;
            tok.parse().map_err(|_| {
                self.header(format!(
                    "PGM header: {name} {tok:?} is not a number from 0 to {}",
                    u32::MAX
                ))
            })
        };
        let (w, h, maxval) = (field("width")?, field("height")?, field("maxval")?);
        if (w, h) != (self.width, self.height) {
            return Err(ReadError::SizeMismatch {
                stream: self.name.clone(),
                index: self.index,
                w,
                h,
                width: self.width,
                height: self.height,
            });
        }
        if maxval != 255 {
            return Err(self.header(format!(
                "PGM maxval {maxval}; only 255 (8-bit gray) is supported"
            )));
        }
        let got = read_full(&mut self.input, frame).map_err(|e| self.io(e))?;
        if got < frame.len() {
            return Err(self.truncated(got, frame.len(), "pixel "));
        }
        Ok(true)
    }
}

/// The outcome of reading a raw frame of `expected` bytes, of which `got` arrived: `Ok(false)`
/// for none (the input ended between frames), frame `index` truncated for some, `Ok(true)` for
/// all.
fn raw_frame(got: usize, expected: usize, stream: &str, index: u64) -> Result<bool, ReadError> {
    match got {
        0 => Ok(false),
        n if n < expected => Err(ReadError::Truncated {
            stream: stream.to_string(),
            index,
            got: n,
            expected,
            what: "",
        }),
        _ => Ok(true),
    }
}

/// Fills `buf` completely; `Ok(n)` with `n < buf.len()` only at the end of the input.
fn read_full(input: &mut impl Read, buf: &mut [u8]) -> io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match input.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

/// Raw gray8 frames read by position from a regular file, so that several threads can read
/// frames at once ([`FramePool::run_indexed`](super::FramePool::run_indexed)): frame `i` is
/// the `width * height` bytes at `start + i * width * height`, `start` being the file's
/// position when it was given here. Reading never moves that position.
///
/// ```
/// use ibvs::frames::FrameFile;
/// use std::io::{Seek, SeekFrom, Write};
///
/// let mut file = tempfile::tempfile()?;
/// file.write_all(&[9, 1, 2, 3, 4, 5, 6, 7])?; // one byte of something else, then frames
/// file.seek(SeekFrom::Start(1))?;
/// let frames = FrameFile::new(file, 2, 1, "frames.gray")?.expect("a regular file");
/// let mut frame = [0u8; 2];
/// assert!(frames.read_at(2, &mut frame)?);
/// assert_eq!(frame, [5, 6]);
/// assert!(frames.read_at(0, &mut frame)?);
/// assert_eq!(frame, [1, 2]);
/// let e = frames.read_at(3, &mut frame).unwrap_err(); // one byte of frame 3
/// assert_eq!(e.to_string(), "truncated frame 3 on frames.gray: 1 of 2 bytes arrived before the end of the input");
/// assert!(!frames.read_at(4, &mut frame)?);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[cfg(any(unix, windows))]
#[derive(Debug)]
pub struct FrameFile {
    file: std::fs::File,
    start: u64,
    frame_bytes: u64,
    name: String,
}

#[cfg(any(unix, windows))]
impl FrameFile {
    /// The `width x height` frames of `file` from its current position on, or `None` when
    /// `file` is not a regular file (a pipe, a terminal, a socket: read those in order with a
    /// [`FrameReader`]). `name` names the file in errors.
    pub fn new(
        file: std::fs::File,
        width: u32,
        height: u32,
        name: &str,
    ) -> io::Result<Option<Self>> {
        use std::io::Seek;
        if !file.metadata()?.is_file() {
            return Ok(None);
        }
        let start = (&file).stream_position()?;
        Ok(Some(Self {
            file,
            start,
            frame_bytes: u64::from(width) * u64::from(height),
            name: name.to_string(),
        }))
    }

    /// Reads frame `index` into `frame` (which must hold `width * height` bytes): `Ok(true)`
    /// for a frame, `Ok(false)` when the file ends before it, a
    /// [`ReadError::Truncated`] when it ends inside it. Safe to call from several threads at
    /// once.
    pub fn read_at(&self, index: u64, frame: &mut [u8]) -> Result<bool, ReadError> {
        let Some(offset) = index
            .checked_mul(self.frame_bytes)
            .and_then(|o| o.checked_add(self.start))
        else {
            return Ok(false);
        };
        let mut at = At { file: self, offset };
        let got = read_full(&mut at, frame).map_err(|source| ReadError::Io {
            stream: self.name.clone(),
            source,
        })?;
        raw_frame(got, frame.len(), &self.name, index)
    }

    #[cfg(unix)]
    fn read_chunk(&self, buf: &mut [u8], offset: u64) -> io::Result<usize> {
        std::os::unix::fs::FileExt::read_at(&self.file, buf, offset)
    }

    #[cfg(windows)]
    fn read_chunk(&self, buf: &mut [u8], offset: u64) -> io::Result<usize> {
        std::os::windows::fs::FileExt::seek_read(&self.file, buf, offset)
    }
}

/// A [`FrameFile`] read from `offset` on, by position, as a [`Read`].
#[cfg(any(unix, windows))]
struct At<'a> {
    file: &'a FrameFile,
    offset: u64,
}

#[cfg(any(unix, windows))]
impl Read for At<'_> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.file.read_chunk(buf, self.offset)?;
        self.offset += n as u64;
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_all(data: &[u8], format: StreamFormat, w: u32, h: u32) -> Result<u64, ReadError> {
        let mut r = FrameReader::new(data, format, w, h, "stdin");
        let mut frame = vec![0u8; (w * h) as usize];
        while r.read_into(&mut frame)? {}
        Ok(r.frames_read())
    }

    #[test]
    fn endless_comments_stop_at_the_header_limit_without_being_stored() {
        let mut data = b"P5\n#".to_vec();
        data.resize(10 << 20, b'x');
        let e = read_all(&data, StreamFormat::Pgm, 2, 2).unwrap_err();
        assert!(e.to_string().contains("longer than 4096 bytes"), "{e}");
    }

    #[test]
    fn huge_or_odd_sizes_are_header_errors() {
        for (data, says) in [
            (&b"P5 99999999999 2 255 "[..], "is not a number"),
            (b"P5 2 2 65535 ", "maxval 65535"),
            (b"P6 2 2 255 ", "not a binary PGM"),
            (b"P5 2", "no height"),
            (b"P5 123456789012345678901234 ", "longer than 20"),
        ] {
            let e = read_all(data, StreamFormat::Pgm, 2, 2).unwrap_err();
            assert!(e.to_string().contains(says), "{e}");
        }
        let e = read_all(b"P5 3 2 255 ", StreamFormat::Pgm, 2, 2).unwrap_err();
        assert_eq!(
            e.to_string(),
            "frame 0 on stdin is 3x2, but the stream's frame size is 2x2"
        );
    }

    #[test]
    fn raw_frames_count_and_a_short_one_is_truncated() {
        assert_eq!(read_all(&[7; 12], StreamFormat::Gray8, 2, 3).unwrap(), 2);
        let e = read_all(&[7; 13], StreamFormat::Gray8, 2, 3).unwrap_err();
        assert_eq!(
            e.to_string(),
            "truncated frame 2 on stdin: 1 of 6 bytes arrived before the end of the input"
        );
    }
}
