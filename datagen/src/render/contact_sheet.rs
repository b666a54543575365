//! [`ContactSheet`]: several images side by side in one PNG, for people to
//! look at; and the PNG encoding used everywhere.

use std::path::Path;

use image::{Rgb, RgbImage};

use super::Result;

/// Gap between images on a sheet, in pixels (default: 4).
pub const SHEET_GAP: u32 = 4;

/// A row of images (each upscaled by an integer factor with nearest-neighbour
/// sampling, so pixels stay visible) on a grey background.
#[derive(Clone, Debug, Default)]
pub struct ContactSheet {
    images: Vec<RgbImage>,
}

impl ContactSheet {
    /// An empty sheet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds an image to the right.
    pub fn push(&mut self, image: RgbImage) {
        self.images.push(image);
    }

    /// Composes the sheet with every image scaled to `tile` pixels high
    /// (integer factor, at least 1).
    pub fn compose(&self, tile: u32) -> RgbImage {
        let scaled: Vec<RgbImage> = self
            .images
            .iter()
            .map(|img| {
                let k = (tile / img.height().max(1)).max(1);
                image::imageops::resize(
                    img,
                    img.width() * k,
                    img.height() * k,
                    image::imageops::FilterType::Nearest,
                )
            })
            .collect();
        let h = scaled.iter().map(RgbImage::height).max().unwrap_or(0) + 2 * SHEET_GAP;
        let w = scaled.iter().map(|i| i.width() + SHEET_GAP).sum::<u32>() + SHEET_GAP;
        let mut sheet = RgbImage::from_pixel(w, h, Rgb([128, 128, 128]));
        let mut x = SHEET_GAP;
        for img in &scaled {
            image::imageops::replace(&mut sheet, img, i64::from(x), i64::from(SHEET_GAP));
            x += img.width() + SHEET_GAP;
        }
        sheet
    }
}

/// Encodes an image as PNG bytes (default compression and filter of the
/// `image` crate; deterministic).
pub fn encode_png(img: &RgbImage) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)?;
    Ok(out)
}

/// Writes `img` as a PNG to `path`, via a temporary file renamed on success
/// (a crash never leaves a half file under the final name).
pub fn write_png(img: &RgbImage, path: &Path) -> Result<()> {
    let bytes = encode_png(img)?;
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path)?;
    Ok(())
}
