//! Speckle removal (thesis step 4): opening of the object mask with disk(rs) (docs/reference.md 2.6).
//!
//! Opening = erosion then dilation, with the same border rule as the closing. In the thesis the
//! object is black, so its "closing" of the image is this opening of the object mask.

use super::closing::{dilate, erode};
use image::GrayImage;

/// Opens a 0/255 object mask with the disk of radius `rs`; `rs = 0` is the identity.
pub fn open_mask(mask: &GrayImage, rs: u32) -> GrayImage {
    if rs == 0 {
        return mask.clone();
    }
    dilate(&erode(mask, rs), rs)
}
