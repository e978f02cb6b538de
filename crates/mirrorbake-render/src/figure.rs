//! Pictures for reports: 8-bit RGB images, labelled side-by-side panels and grids (the layout of
//! the paper's Figure 3, "environment mapping | ours | ray tracing"), bitmap text, and PNG /
//! base64 encoding for self-contained HTML reports.
//!
//! Text uses the public-domain `font8x8` glyphs (ASCII and Latin-1), drawn at an integer scale
//! (×2 by default, so 16 px per line), white on a dark strip.
//!
//! ```
//! use mirrorbake_render::figure::{side_by_side, FigureStyle, RgbImage8};
//! let a = RgbImage8::filled(64, 48, [200, 40, 40]);
//! let b = RgbImage8::filled(64, 48, [40, 200, 40]);
//! let style = FigureStyle::default();
//! let fig = side_by_side(&[("envmap", &a), ("raytrace", &b)], &style);
//! assert_eq!(fig.width, 64 + style.gap + 64);
//! assert_eq!(fig.height, 48 + style.label_strip_height());
//! let png = mirrorbake_render::figure::to_png_bytes(&fig);
//! assert_eq!(&png[1..4], b"PNG");
//! ```

use base64::Engine as _;
use mirrorbake_core::image::RgbImage;

/// An 8-bit RGB image: `data` is interleaved R, G, B, row-major, row 0 at the top,
/// `data.len() == 3 · width · height`. Values are display-ready (sRGB-encoded).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RgbImage8 {
    pub width: u32,
    pub height: u32,
    pub data: Vec<u8>,
}

impl RgbImage8 {
    /// A black image.
    pub fn new(width: u32, height: u32) -> RgbImage8 {
        RgbImage8::filled(width, height, [0, 0, 0])
    }

    /// An image filled with one colour.
    pub fn filled(width: u32, height: u32, color: [u8; 3]) -> RgbImage8 {
        let n = width as usize * height as usize;
        RgbImage8 { width, height, data: color.iter().copied().cycle().take(3 * n).collect() }
    }

    /// Tone-maps a linear image with the SPEC's 8-bit mapping: linear × 2^exposure, clamp to
    /// [0, 1], sRGB transfer function (see [`RgbImage::to_srgb8`]).
    pub fn from_linear(image: &RgbImage, exposure: f32) -> RgbImage8 {
        RgbImage8 { width: image.width, height: image.height, data: image.to_srgb8(exposure) }
    }

    /// The pixel at (x, y).
    ///
    /// # Panics
    /// If (x, y) is outside the image.
    #[inline]
    pub fn get(&self, x: u32, y: u32) -> [u8; 3] {
        assert!(x < self.width && y < self.height, "pixel ({x}, {y}) outside {}x{}", self.width, self.height);
        let i = 3 * (y as usize * self.width as usize + x as usize);
        [self.data[i], self.data[i + 1], self.data[i + 2]]
    }

    /// Sets the pixel at (x, y).
    ///
    /// # Panics
    /// If (x, y) is outside the image.
    #[inline]
    pub fn set(&mut self, x: u32, y: u32, color: [u8; 3]) {
        assert!(x < self.width && y < self.height, "pixel ({x}, {y}) outside {}x{}", self.width, self.height);
        let i = 3 * (y as usize * self.width as usize + x as usize);
        self.data[i..i + 3].copy_from_slice(&color);
    }

    /// Sets the pixel at (x, y) if it lies inside the image; does nothing otherwise.
    #[inline]
    pub fn put(&mut self, x: i64, y: i64, color: [u8; 3]) {
        if x >= 0 && y >= 0 && x < self.width as i64 && y < self.height as i64 {
            self.set(x as u32, y as u32, color);
        }
    }

    /// Fills the rectangle with top-left (x, y) and size w × h, clipped to the image.
    pub fn fill_rect(&mut self, x: i64, y: i64, w: u32, h: u32, color: [u8; 3]) {
        let (x0, y0) = (x.max(0), y.max(0));
        let x1 = (x + w as i64).min(self.width as i64);
        let y1 = (y + h as i64).min(self.height as i64);
        for yy in y0..y1 {
            for xx in x0..x1 {
                self.set(xx as u32, yy as u32, color);
            }
        }
    }

    /// Copies `src` with its top-left corner at (x, y), clipped to this image.
    pub fn blit(&mut self, src: &RgbImage8, x: i64, y: i64) {
        for sy in 0..src.height {
            let dy = y + sy as i64;
            if dy < 0 || dy >= self.height as i64 {
                continue;
            }
            // Copy the visible part of one row
            let sx0 = (-x).clamp(0, src.width as i64) as u32;
            let sx1 = (self.width as i64 - x).clamp(0, src.width as i64) as u32;
            if sx0 >= sx1 {
                continue;
            }
            let s = 3 * (sy as usize * src.width as usize + sx0 as usize);
            let d = 3 * (dy as usize * self.width as usize + (x + sx0 as i64) as usize);
            let n = 3 * (sx1 - sx0) as usize;
            self.data[d..d + n].copy_from_slice(&src.data[s..s + n]);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Bitmap text
// ---------------------------------------------------------------------------------------------

/// Height and advance of one glyph of the 8×8 font at scale 1, in pixels.
pub const GLYPH_SIZE: u32 = 8;

/// The 8×8 glyph of a character: ASCII and Latin-1 (U+00A0..U+00FF) from `font8x8`; anything
/// else draws as `?`. Row r is byte r, bit c (LSB first) is column c.
fn glyph(ch: char) -> [u8; 8] {
    let c = ch as u32;
    match c {
        0x20..=0x7e => font8x8::legacy::BASIC_LEGACY[c as usize],
        0xa0..=0xff => font8x8::legacy::LATIN_LEGACY[(c - 0xa0) as usize],
        _ => font8x8::legacy::BASIC_LEGACY[b'?' as usize],
    }
}

/// Width in pixels of `text` drawn at `scale` (one line; every glyph advances 8 · scale).
pub fn text_width(text: &str, scale: u32) -> u32 {
    text.chars().count() as u32 * GLYPH_SIZE * scale
}

/// Draws one line of `text` with its top-left corner at (x, y), each font pixel a
/// `scale` × `scale` block, clipped to the image. Returns the width drawn.
pub fn draw_text(image: &mut RgbImage8, x: i64, y: i64, text: &str, color: [u8; 3], scale: u32) -> u32 {
    draw_text_clipped(image, x, y, text, color, scale, (0, image.width as i64))
}

/// Draws `text` rotated 90° counter-clockwise (reading bottom to top, as a y-axis label), with
/// the bottom-left corner of its first glyph at (x, y + width). `(x, y)` is the top-left of the
/// text's bounding box, which is 8 · scale wide and `text_width(text, scale)` tall.
pub fn draw_text_vertical(image: &mut RgbImage8, x: i64, y: i64, text: &str, color: [u8; 3], scale: u32) {
    let s = scale.max(1) as i64;
    let g = GLYPH_SIZE as i64;
    let bottom = y + text_width(text, scale) as i64;
    for (i, ch) in text.chars().enumerate() {
        let rows = glyph(ch);
        for (r, bits) in rows.iter().enumerate() {
            for c in 0..8 {
                if bits & (1 << c) == 0 {
                    continue;
                }
                // Glyph pixel (c, r) → rotated: column r, row counted up from the bottom
                let px = x + r as i64 * s;
                let py = bottom - (i as i64 * g + c as i64 + 1) * s;
                image.fill_rect(px, py, s as u32, s as u32, color);
            }
        }
    }
}

/// Like [`draw_text`], but nothing is drawn outside the columns `clip.0 .. clip.1`.
fn draw_text_clipped(
    image: &mut RgbImage8,
    x: i64,
    y: i64,
    text: &str,
    color: [u8; 3],
    scale: u32,
    clip: (i64, i64),
) -> u32 {
    let s = scale.max(1) as i64;
    let g = GLYPH_SIZE as i64;
    for (i, ch) in text.chars().enumerate() {
        let rows = glyph(ch);
        let gx = x + i as i64 * g * s;
        for (r, bits) in rows.iter().enumerate() {
            for c in 0..8i64 {
                if bits & (1 << c) == 0 {
                    continue;
                }
                let (px, py) = (gx + c * s, y + r as i64 * s);
                for yy in py..py + s {
                    for xx in px.max(clip.0)..(px + s).min(clip.1) {
                        image.put(xx, yy, color);
                    }
                }
            }
        }
    }
    text_width(text, scale)
}

// ---------------------------------------------------------------------------------------------
// Labelled panels
// ---------------------------------------------------------------------------------------------

/// Where the label strip of each panel goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LabelPosition {
    /// Under the panel, as figure captions in papers.
    Below,
    /// Over the panel.
    Above,
}

/// Layout and colours of [`side_by_side`] and [`grid`].
#[derive(Clone, Debug, PartialEq)]
pub struct FigureStyle {
    /// Pixels between neighbouring panels, horizontally and vertically. Default 8.
    pub gap: u32,
    /// Font scale of the labels (glyphs are 8 · scale pixels). Default 2.
    pub text_scale: u32,
    /// Pixels above and below the text inside the label strip. Default 4.
    pub label_padding: u32,
    /// Label strip above or below each panel. Default below.
    pub label_position: LabelPosition,
    /// Colour of the label strips, gaps and empty space. Default near-black (24, 24, 24).
    pub background: [u8; 3],
    /// Colour of the label text. Default white.
    pub text_color: [u8; 3],
}

impl Default for FigureStyle {
    fn default() -> FigureStyle {
        FigureStyle {
            gap: 8,
            text_scale: 2,
            label_padding: 4,
            label_position: LabelPosition::Below,
            background: [24, 24, 24],
            text_color: [255, 255, 255],
        }
    }
}

impl FigureStyle {
    /// Height of the label strip under (or over) each panel.
    pub fn label_strip_height(&self) -> u32 {
        GLYPH_SIZE * self.text_scale.max(1) + 2 * self.label_padding
    }
}

/// Panels in one row, `style.gap` apart, each with its label centred in a dark strip below (or
/// above) it: width = Σ panel widths + gap · (n − 1), height = tallest panel + label strip.
/// Shorter panels are top-aligned; a label wider than its panel is clipped to the panel.
pub fn side_by_side(panels: &[(&str, &RgbImage8)], style: &FigureStyle) -> RgbImage8 {
    grid(&[panels.to_vec()], style)
}

/// Rows of labelled panels. Column c is as wide as the widest panel in column c, row r as tall
/// as its tallest panel plus the label strip; panels sit centred horizontally and top-aligned in
/// their cells; rows may have different lengths. Width = Σ column widths + gap · (columns − 1),
/// height = Σ row heights + gap · (rows − 1).
pub fn grid(rows: &[Vec<(&str, &RgbImage8)>], style: &FigureStyle) -> RgbImage8 {
    let strip = style.label_strip_height();
    let columns = rows.iter().map(Vec::len).max().unwrap_or(0);

    // Size columns and rows by their largest panel
    let mut col_w = vec![0u32; columns];
    for row in rows {
        for (c, (_, p)) in row.iter().enumerate() {
            col_w[c] = col_w[c].max(p.width);
        }
    }
    let row_h: Vec<u32> = rows.iter().map(|row| row.iter().map(|(_, p)| p.height).max().unwrap_or(0) + strip).collect();
    let gaps = |n: usize| style.gap * n.saturating_sub(1) as u32;
    let width = col_w.iter().sum::<u32>() + gaps(columns);
    let height = row_h.iter().sum::<u32>() + gaps(rows.len());
    let mut out = RgbImage8::filled(width, height, style.background);

    // Place each panel and its label in its cell
    let mut y = 0i64;
    for (row, &rh) in rows.iter().zip(&row_h) {
        let (panel_y, label_y) = match style.label_position {
            LabelPosition::Below => (y, y + (rh - strip) as i64),
            LabelPosition::Above => (y + strip as i64, y),
        };
        let mut x = 0i64;
        for ((label, panel), &cw) in row.iter().zip(&col_w) {
            let px = x + ((cw - panel.width) / 2) as i64;
            out.blit(panel, px, panel_y);
            let tw = text_width(label, style.text_scale) as i64;
            let tx = if tw <= panel.width as i64 { px + (panel.width as i64 - tw) / 2 } else { px };
            let clip = (px, px + panel.width as i64);
            draw_text_clipped(
                &mut out,
                tx,
                label_y + style.label_padding as i64,
                label,
                style.text_color,
                style.text_scale,
                clip,
            );
            x += (cw + style.gap) as i64;
        }
        y += (rh + style.gap) as i64;
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Encoding
// ---------------------------------------------------------------------------------------------

/// Encodes the image as an 8-bit RGB PNG.
///
/// # Panics
/// If the image has zero width or height (PNG cannot hold it), or `data` has the wrong length.
pub fn to_png_bytes(image: &RgbImage8) -> Vec<u8> {
    use image::ImageEncoder as _;
    assert!(image.width > 0 && image.height > 0, "a PNG cannot be {}x{}", image.width, image.height);
    assert_eq!(image.data.len(), 3 * image.width as usize * image.height as usize, "RgbImage8 data length");
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(&image.data, image.width, image.height, image::ExtendedColorType::Rgb8)
        .expect("PNG encoding into memory cannot fail for a well-formed image");
    bytes
}

/// Decodes a PNG (any bit depth or colour type) into 8-bit RGB, dropping alpha.
pub fn from_png_bytes(bytes: &[u8]) -> Result<RgbImage8, image::ImageError> {
    let rgb = image::load_from_memory_with_format(bytes, image::ImageFormat::Png)?.into_rgb8();
    Ok(RgbImage8 { width: rgb.width(), height: rgb.height(), data: rgb.into_raw() })
}

/// The PNG of [`to_png_bytes`] in standard base64 (with padding), for embedding in HTML.
pub fn to_base64_png(image: &RgbImage8) -> String {
    base64::engine::general_purpose::STANDARD.encode(to_png_bytes(image))
}

/// A `data:image/png;base64,…` URI, ready for `<img src="…">` in a self-contained report.
pub fn to_png_data_uri(image: &RgbImage8) -> String {
    format!("data:image/png;base64,{}", to_base64_png(image))
}
