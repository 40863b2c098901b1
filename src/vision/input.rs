//! Reading frames from image files: every format the `image` crate decodes here (PNG, PNM, BMP,
//! JPEG, TIFF), colour converted to luma (docs/reference.md 2.1), with errors that name the file.

use super::{LoadError, check_frame_size};
use image::{GrayImage, ImageError, ImageReader};
use std::io::ErrorKind;
use std::path::Path;

/// Reads an image file as an 8-bit gray frame that the front end can process.
///
/// The format is guessed from the content (not the extension); colour is converted to luma.
/// A missing, unreadable, unsupported, truncated, empty or oversized image is an error naming
/// the file.
///
/// ```
/// let err = ibvs::vision::load_gray("no/such/frame.png").unwrap_err();
/// assert_eq!(err.to_string(), "no/such/frame.png: no such file");
/// ```
pub fn load_gray(path: impl AsRef<Path>) -> Result<GrayImage, LoadError> {
    let path = path.as_ref();
    let name = path.display().to_string();
    let unreadable = |e: std::io::Error| match e.kind() {
        ErrorKind::NotFound => LoadError::Missing { path: name.clone() },
        _ => LoadError::Unreadable {
            path: name.clone(),
            reason: e.to_string(),
        },
    };
    // Read the bytes first, so that a directory or a permission problem is reported as such
    // rather than as a decoding failure.
    let bytes = std::fs::read(path).map_err(unreadable)?;
    let reader = ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(unreadable)?;
    if reader.format().is_none() {
        return Err(LoadError::Unsupported {
            path: name,
            reason: "the content is not PNG, PNM, BMP, JPEG or TIFF".into(),
        });
    }
    let img = reader.decode().map_err(|e| decode_error(&name, e))?;
    let gray = img.to_luma8();
    check_frame_size(&gray).map_err(|problem| LoadError::Frame {
        path: name,
        problem,
    })?;
    Ok(gray)
}

/// Reads an object mask: any nonzero pixel is object (returned as 255), zero is background.
///
/// The same errors as [`load_gray`].
pub fn load_mask(path: impl AsRef<Path>) -> Result<GrayImage, LoadError> {
    let mut mask = load_gray(path)?;
    for p in mask.iter_mut() {
        if *p != 0 {
            *p = 255;
        }
    }
    Ok(mask)
}

fn decode_error(name: &str, e: ImageError) -> LoadError {
    let path = name.to_string();
    match e {
        ImageError::Unsupported(u) => LoadError::Unsupported {
            path,
            reason: u.to_string(),
        },
        ImageError::IoError(io) if io.kind() == ErrorKind::UnexpectedEof => LoadError::Corrupt {
            path,
            reason: "unexpected end of file".into(),
        },
        ImageError::Limits(l) => LoadError::TooLarge {
            path,
            reason: l.to_string(),
        },
        // Decoding and parameter errors (bad headers, zero dimensions, short data) and other
        // I/O errors while decoding all mean the content is not a valid image.
        other => LoadError::Corrupt {
            path,
            reason: other.to_string(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::VisionError;

    fn kind(bytes: &[u8]) -> LoadError {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("frame");
        std::fs::write(&path, bytes).unwrap();
        load_gray(&path).unwrap_err()
    }

    #[test]
    fn each_bad_file_has_its_own_error() {
        assert!(matches!(kind(b"plain text"), LoadError::Unsupported { .. }));
        assert!(matches!(
            kind(b"P5\n4 4\n255\nab"),
            LoadError::Corrupt { .. }
        ));
        match kind(b"P5\n0 3\n255\n") {
            LoadError::Corrupt { .. } => {}
            LoadError::Frame { problem, .. } => {
                assert!(matches!(problem, VisionError::EmptyImage { .. }))
            }
            other => panic!("{other}"),
        }
        let dir = tempfile::tempdir().unwrap();
        assert!(matches!(
            load_gray(dir.path()),
            Err(LoadError::Unreadable { .. })
        ));
    }

    #[test]
    fn colour_becomes_luma_and_masks_become_0_255() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.png");
        let rgb = image::RgbImage::from_fn(3, 1, |u, _| image::Rgb([0, (u * 100) as u8, 0]));
        rgb.save(&path).unwrap();
        let gray = load_gray(&path).unwrap();
        let want = image::DynamicImage::ImageRgb8(rgb).to_luma8();
        assert_eq!(gray, want);
        assert_eq!(load_mask(&path).unwrap().into_raw(), vec![0, 255, 255]);
    }
}
