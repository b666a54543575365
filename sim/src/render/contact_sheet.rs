//! [`ContactSheet`]: several images side by side in one PNG, for people to
//! look at, labelled (view titles, object ids at their pixels, a caption such
//! as the formula) in `font8x8` glyphs, with a narrow slashed zero and a
//! round capital O so that object ids such as `O0` read as a letter and a
//! digit; marks that would cover each other are moved apart; and the PNG
//! encoding used everywhere.

use std::path::Path;

use image::{Rgb, RgbImage};

use super::Result;

/// Gap between images on a sheet, in pixels (default: 4).
pub const SHEET_GAP: u32 = 4;

/// Glyph scale of sheet labels: each 8 x 8 glyph is drawn `LABEL_SCALE`
/// times larger (16 x 16 pixels).
pub const LABEL_SCALE: u32 = 2;

/// Height of one text line on a sheet, in pixels.
pub const LINE_HEIGHT: u32 = 8 * LABEL_SCALE + 4;

/// A label drawn on an image at a pixel of the unscaled image (an object id
/// at its centre, say).
#[derive(Clone, Debug, PartialEq)]
pub struct Mark {
    /// `(u, v)` in pixels of the image as pushed.
    pub pixel: [f64; 2],
    /// Text (ASCII).
    pub text: String,
}

#[derive(Clone, Debug)]
struct Tile {
    image: RgbImage,
    title: String,
    marks: Vec<Mark>,
}

/// A row of images (each upscaled by an integer factor with nearest-neighbour
/// sampling, so pixels stay visible) on a grey background, optionally with a
/// title over each image, marks on them and a caption under the row.
#[derive(Clone, Debug, Default)]
pub struct ContactSheet {
    tiles: Vec<Tile>,
    caption: String,
}

impl ContactSheet {
    /// An empty sheet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds an image to the right.
    pub fn push(&mut self, image: RgbImage) {
        self.push_labelled(image, "", Vec::new());
    }

    /// Adds an image to the right with a title above it and `marks` on it.
    pub fn push_labelled(&mut self, image: RgbImage, title: &str, marks: Vec<Mark>) {
        self.tiles.push(Tile {
            image,
            title: title.to_owned(),
            marks,
        });
    }

    /// Sets the text under the row (wrapped to the sheet's width).
    pub fn set_caption(&mut self, text: &str) {
        text.clone_into(&mut self.caption);
    }

    /// Composes the sheet with every image scaled to `tile` pixels high
    /// (integer factor, at least 1).
    pub fn compose(&self, tile: u32) -> RgbImage {
        let scaled: Vec<(RgbImage, u32)> = self
            .tiles
            .iter()
            .map(|t| {
                let img = &t.image;
                let k = (tile / img.height().max(1)).max(1);
                let scaled = image::imageops::resize(
                    img,
                    img.width() * k,
                    img.height() * k,
                    image::imageops::FilterType::Nearest,
                );
                (scaled, k)
            })
            .collect();
        let titled = self.tiles.iter().any(|t| !t.title.is_empty());
        let top = SHEET_GAP + if titled { LINE_HEIGHT } else { 0 };
        let row_h = scaled.iter().map(|(i, _)| i.height()).max().unwrap_or(0);
        let w = scaled
            .iter()
            .map(|(i, _)| i.width() + SHEET_GAP)
            .sum::<u32>()
            + SHEET_GAP;
        let per_line = ((w.saturating_sub(2 * SHEET_GAP)) / (8 * LABEL_SCALE)).max(1) as usize;
        let lines = wrap(&self.caption, per_line);
        let h = top + row_h + SHEET_GAP + LINE_HEIGHT * lines.len() as u32;
        let mut sheet = RgbImage::from_pixel(w, h, Rgb([128, 128, 128]));
        let mut x = SHEET_GAP;
        for (t, (img, k)) in self.tiles.iter().zip(&scaled) {
            image::imageops::replace(&mut sheet, img, i64::from(x), i64::from(top));
            draw_text(
                &mut sheet,
                i64::from(x),
                i64::from(top - LINE_HEIGHT + 2),
                &t.title,
                Rgb([255, 255, 255]),
            );
            // Small white boxes with black text, each with its top-left at
            // its point unless that covers an earlier box.
            let wanted: Vec<LabelBox> = t
                .marks
                .iter()
                .map(|m| LabelBox {
                    x: i64::from(x) + (m.pixel[0] * f64::from(*k)).round() as i64,
                    y: i64::from(top) + (m.pixel[1] * f64::from(*k)).round() as i64,
                    w: 8 * LABEL_SCALE * m.text.chars().count() as u32 + 2,
                    h: MARK_HEIGHT,
                })
                .collect();
            let tile = LabelBox {
                x: i64::from(x),
                y: i64::from(top),
                w: img.width(),
                h: img.height(),
            };
            for (m, b) in t.marks.iter().zip(place_labels(&wanted, &tile)) {
                fill(&mut sheet, b.x, b.y, b.w, b.h, Rgb([255, 255, 255]));
                draw_text(&mut sheet, b.x + 1, b.y + 1, &m.text, Rgb([0, 0, 0]));
            }
            x += img.width() + SHEET_GAP;
        }
        for (i, line) in lines.iter().enumerate() {
            let y = top + row_h + SHEET_GAP + 2 + LINE_HEIGHT * i as u32;
            draw_text(
                &mut sheet,
                i64::from(SHEET_GAP),
                i64::from(y),
                line,
                Rgb([255, 255, 255]),
            );
        }
        sheet
    }
}

/// Height of a mark's box: one glyph and a pixel of margin above and below.
const MARK_HEIGHT: u32 = 8 * LABEL_SCALE + 2;

/// A label's box on the sheet: top-left corner and size in pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct LabelBox {
    x: i64,
    y: i64,
    w: u32,
    h: u32,
}

impl LabelBox {
    /// Whether the two boxes share a pixel.
    fn overlaps(&self, o: &LabelBox) -> bool {
        self.x < o.x + i64::from(o.w)
            && o.x < self.x + i64::from(self.w)
            && self.y < o.y + i64::from(o.h)
            && o.y < self.y + i64::from(self.h)
    }

    /// Whether the box lies inside `area`.
    fn inside(&self, area: &LabelBox) -> bool {
        self.x >= area.x
            && self.y >= area.y
            && self.x + i64::from(self.w) <= area.x + i64::from(area.w)
            && self.y + i64::from(self.h) <= area.y + i64::from(area.h)
    }
}

/// Where the label boxes `wanted` go, in order: each at its wanted place
/// unless it would cover a box placed before it, then at the nearest free
/// place a whole box height (plus a pixel) above or below, preferring
/// places inside `tile` (the image the labels are on), else left where
/// wanted.
fn place_labels(wanted: &[LabelBox], tile: &LabelBox) -> Vec<LabelBox> {
    let mut placed: Vec<LabelBox> = Vec::with_capacity(wanted.len());
    for b in wanted {
        let step = i64::from(b.h) + 1;
        let tries = || {
            (0..2 * wanted.len() as i64 + 1).map(|i| {
                // 0, +1, -1, +2, -2, ... box heights.
                let k = if i % 2 == 1 { (i + 1) / 2 } else { -(i / 2) };
                LabelBox {
                    y: b.y + k * step,
                    ..*b
                }
            })
        };
        let free = |c: &LabelBox| !placed.iter().any(|p| p.overlaps(c));
        let spot = tries()
            .find(|c| free(c) && c.inside(tile))
            .or_else(|| tries().find(|c| free(c)))
            .unwrap_or(*b);
        placed.push(spot);
    }
    placed
}

/// The 8 x 8 glyph of ASCII `code`: `font8x8`'s, except a narrow slashed
/// zero (as wide as the other digits) and a taller, round capital O, so
/// that `O0` does not read `00`.
fn glyph(code: usize) -> [u8; 8] {
    match code as u8 {
        b'0' => [0x1E, 0x33, 0x33, 0x3B, 0x37, 0x33, 0x1E, 0x00],
        b'O' => [0x1C, 0x36, 0x63, 0x63, 0x63, 0x63, 0x36, 0x1C],
        _ => font8x8::legacy::BASIC_LEGACY[code],
    }
}

/// Splits `text` into lines of at most `n` characters, at spaces where it can.
fn wrap(text: &str, n: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    for word in text.split_whitespace() {
        let mut word = word.to_owned();
        while word.chars().count() > n {
            let head: String = word.chars().take(n).collect();
            word = word.chars().skip(n).collect();
            if !cur.is_empty() {
                lines.push(std::mem::take(&mut cur));
            }
            lines.push(head);
        }
        if !cur.is_empty() && cur.chars().count() + 1 + word.chars().count() > n {
            lines.push(std::mem::take(&mut cur));
        }
        if !cur.is_empty() {
            cur.push(' ');
        }
        cur.push_str(&word);
    }
    if !cur.is_empty() {
        lines.push(cur);
    }
    lines
}

fn fill(img: &mut RgbImage, x: i64, y: i64, w: u32, h: u32, c: Rgb<u8>) {
    for yy in y..y + i64::from(h) {
        for xx in x..x + i64::from(w) {
            if let (Ok(px), Ok(py)) = (u32::try_from(xx), u32::try_from(yy))
                && px < img.width()
                && py < img.height()
            {
                img.put_pixel(px, py, c);
            }
        }
    }
}

/// Draws ASCII `text` with its top-left corner at `(x, y)` in the 8 x 8
/// glyphs of `font8x8` (zero and capital O redrawn, see the module docs),
/// scaled by [`LABEL_SCALE`]; other characters as `?`.
/// Pixels outside the image are skipped.
pub fn draw_text(img: &mut RgbImage, x: i64, y: i64, text: &str, colour: Rgb<u8>) {
    let s = i64::from(LABEL_SCALE);
    for (i, ch) in text.chars().enumerate() {
        let code = if ch.is_ascii() {
            ch as usize
        } else {
            '?' as usize
        };
        let gx = x + 8 * s * i as i64;
        for (row, bits) in glyph(code).iter().enumerate() {
            for col in 0..8 {
                // Bit 0 is the leftmost pixel of a glyph row.
                if bits >> col & 1 == 1 {
                    fill(
                        img,
                        gx + s * col,
                        y + s * row as i64,
                        LABEL_SCALE,
                        LABEL_SCALE,
                        colour,
                    );
                }
            }
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Whether the glyph of `ch` is drawn in `c` at `(x, y)`, and only there
    /// within its cell.
    fn glyph_at(img: &RgbImage, x: u32, y: u32, ch: char, c: Rgb<u8>) -> bool {
        let glyph = glyph(ch as usize);
        (0..8 * LABEL_SCALE).all(|dy| {
            (0..8 * LABEL_SCALE).all(|dx| {
                let on = glyph[(dy / LABEL_SCALE) as usize] >> (dx / LABEL_SCALE) & 1 == 1;
                (*img.get_pixel(x + dx, y + dy) == c) == on
            })
        })
    }

    #[test]
    fn regress_sheet_carries_titles_marks_and_caption() {
        let mut sheet = ContactSheet::new();
        let img = RgbImage::from_pixel(32, 32, Rgb([40, 40, 40]));
        let mark = Mark {
            pixel: [10.0, 12.0],
            text: "O7".into(),
        };
        sheet.push_labelled(img.clone(), "map", vec![mark]);
        sheet.push_labelled(img, "targets", Vec::new());
        sheet.set_caption("F[0,5] O7");
        let out = sheet.compose(64);
        let (white, black) = (Rgb([255, 255, 255]), Rgb([0, 0, 0]));
        // Titles above each tile (tiles are 64 px: scale 2).
        let top = SHEET_GAP + LINE_HEIGHT;
        let title_y = top - LINE_HEIGHT + 2;
        for (i, ch) in "map".chars().enumerate() {
            let x = SHEET_GAP + 8 * LABEL_SCALE * i as u32;
            assert!(glyph_at(&out, x, title_y, ch, white), "title glyph {ch}");
        }
        let x2 = SHEET_GAP + 64 + SHEET_GAP;
        assert!(glyph_at(&out, x2, title_y, 't', white));
        // The mark: its text one pixel inside its box at 2 x (10, 12).
        let (mx, my) = (SHEET_GAP + 20 + 1, top + 24 + 1);
        assert!(glyph_at(&out, mx, my, 'O', black));
        assert!(glyph_at(&out, mx + 8 * LABEL_SCALE, my, '7', black));
        // The caption under the row.
        let cy = top + 64 + SHEET_GAP + 2;
        assert!(glyph_at(&out, SHEET_GAP, cy, 'F', white));
        assert!(glyph_at(&out, SHEET_GAP + 8 * LABEL_SCALE, cy, '[', white));
        // 140 px hold 8 glyphs: "O7" wraps onto a second line.
        assert!(glyph_at(&out, SHEET_GAP, cy + LINE_HEIGHT, 'O', white));
        assert_eq!(out.height(), top + 64 + SHEET_GAP + 2 * LINE_HEIGHT);
    }

    /// The letter O and the digit zero differ in at least a quarter of
    /// their pixels, and zero keeps the width of the other digits.
    #[test]
    fn letter_o_and_zero_differ() {
        let (o, z) = (glyph(b'O' as usize), glyph(b'0' as usize));
        let differ: u32 = o.iter().zip(&z).map(|(a, b)| (a ^ b).count_ones()).sum();
        let on: u32 = o.iter().map(|r| r.count_ones()).sum();
        assert!(4 * differ >= on, "{differ} of {on}");
        let width = |g: [u8; 8]| g.iter().fold(0u8, |a, r| a | r);
        assert_eq!(width(z), width(glyph(b'3' as usize)));
    }

    /// Marks at one point are stacked apart, inside their tile; a free mark
    /// stays where it was wanted.
    #[test]
    fn labels_do_not_overlap() {
        let tile = LabelBox {
            x: 0,
            y: 0,
            w: 128,
            h: 128,
        };
        let at = |x, y| LabelBox { x, y, w: 34, h: 18 };
        let wanted = [at(40, 40), at(44, 42), at(40, 40), at(90, 0)];
        let got = place_labels(&wanted, &tile);
        assert_eq!(got[0], wanted[0]);
        assert_eq!(got[3], wanted[3]);
        for (i, a) in got.iter().enumerate() {
            assert!(a.inside(&tile), "{a:?}");
            assert_eq!(a.x, wanted[i].x);
            for b in &got[i + 1..] {
                assert!(!a.overlaps(b), "{a:?} {b:?}");
            }
        }
        // At the bottom edge the second box goes above.
        let low = place_labels(&[at(10, 110), at(10, 110)], &tile);
        assert!(low[1].y < low[0].y);
    }

    #[test]
    fn captions_wrap_at_spaces() {
        assert_eq!(wrap("ab cd ef", 5), ["ab cd", "ef"]);
        assert_eq!(wrap("abcdefg", 3), ["abc", "def", "g"]);
        assert!(wrap("", 4).is_empty());
    }
}
