//! Scatter and line plots as 8-bit images, for the study's report (error vs. bake time, PSNR
//! vs. table size, …): axes, ticks with numbers, light grid lines, a title, axis labels, a
//! legend, and one colour and marker shape per series (the Okabe–Ito colour-blind-safe palette).
//!
//! Drawn here with the same bitmap font as [`crate::figure`] rather than with `plotters`:
//! plotters' bitmap backend needs a TrueType font for any text (system fonts through
//! `font-kit`, or an embedded TTF through `ab_glyph`), and would bring tens of crates for a
//! plot this simple.
//!
//! ```
//! use mirrorbake_render::plot::{scatter_plot, Series};
//! let s = Series { label: "table-pixel".into(), points: vec![(1.0, 30.0), (10.0, 38.0), (100.0, 45.0)] };
//! let img = scatter_plot("PSNR vs bake time", "bake time (s)", "PSNR (dB)", &[s], true);
//! assert_eq!((img.width, img.height), (800, 500));
//! ```

use crate::figure::{draw_text, draw_text_vertical, text_width, RgbImage8, GLYPH_SIZE};

/// One named set of (x, y) points. Non-finite points, and points with x ≤ 0 (y ≤ 0) on a log
/// x (y) axis, are skipped.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

/// How [`plot`] draws.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotOptions {
    /// Image size in pixels. Default 800 × 500.
    pub width: u32,
    pub height: u32,
    /// Logarithmic (base 10) axes. Default linear.
    pub log_x: bool,
    pub log_y: bool,
    /// Join each series' points, in the order given, with a line. Default off (scatter).
    pub lines: bool,
    /// Draw a marker at each point. Default on.
    pub markers: bool,
    /// Font scale (glyphs are 8 · scale pixels). Default 2.
    pub text_scale: u32,
}

impl Default for PlotOptions {
    fn default() -> PlotOptions {
        PlotOptions { width: 800, height: 500, log_x: false, log_y: false, lines: false, markers: true, text_scale: 2 }
    }
}

/// Series colours, in order: Okabe & Ito's palette without its yellow (too pale on white).
pub const PALETTE: [[u8; 3]; 7] = [
    [0, 114, 178],   // blue
    [213, 94, 0],    // vermillion
    [0, 158, 115],   // bluish green
    [204, 121, 167], // reddish purple
    [230, 159, 0],   // orange
    [86, 180, 233],  // sky blue
    [0, 0, 0],       // black
];

const WHITE: [u8; 3] = [255, 255, 255];
const INK: [u8; 3] = [30, 30, 30];
const GRID: [u8; 3] = [225, 225, 225];
const FRAME: [u8; 3] = [150, 150, 150];

/// A scatter plot of `series` at 800 × 500 ([`PlotOptions::default`]), x optionally logarithmic.
pub fn scatter_plot(title: &str, x_label: &str, y_label: &str, series: &[Series], log_x: bool) -> RgbImage8 {
    plot(title, x_label, y_label, series, &PlotOptions { log_x, ..PlotOptions::default() })
}

/// Like [`scatter_plot`], with each series' points joined in order.
pub fn line_plot(title: &str, x_label: &str, y_label: &str, series: &[Series], log_x: bool) -> RgbImage8 {
    plot(title, x_label, y_label, series, &PlotOptions { log_x, lines: true, ..PlotOptions::default() })
}

/// Draws the plot at exactly `options.width` × `options.height`. With no drawable point the
/// axes span [0, 1] (or [1, 10] when logarithmic).
pub fn plot(title: &str, x_label: &str, y_label: &str, series: &[Series], options: &PlotOptions) -> RgbImage8 {
    let mut img = RgbImage8::filled(options.width, options.height, WHITE);
    let s = options.text_scale.max(1);
    let line_h = (GLYPH_SIZE * s) as i64;
    let pad = 4 * s as i64;

    // Keep the drawable points, in axis space (log10 on log axes)
    let to_axis = |v: f64, log: bool| if log { (v > 0.0).then(|| v.log10()) } else { Some(v) };
    let pts: Vec<Vec<(f64, f64)>> = series
        .iter()
        .map(|se| {
            se.points
                .iter()
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .filter_map(|&(x, y)| Some((to_axis(x, options.log_x)?, to_axis(y, options.log_y)?)))
                .collect()
        })
        .collect();
    let xs = pts.iter().flatten().map(|p| p.0);
    let ys = pts.iter().flatten().map(|p| p.1);
    let x_axis = Axis::fit(xs, options.log_x);
    let y_axis = Axis::fit(ys, options.log_y);

    // Lay out the margins around the plot area
    let y_tick_w = y_axis.ticks.iter().map(|t| text_width(&t.1, s)).max().unwrap_or(0) as i64;
    let left = pad + if y_label.is_empty() { 0 } else { line_h + pad } + y_tick_w + pad + 6;
    let top = pad + if title.is_empty() { 0 } else { line_h + pad } + 6;
    let bottom = 6 + pad + line_h + if x_label.is_empty() { 0 } else { pad + line_h } + pad;
    let right = pad + text_width(&x_axis.ticks.last().map(|t| t.1.clone()).unwrap_or_default(), s) as i64 / 2;
    let (w, h) = (options.width as i64, options.height as i64);
    let area = Rect { x0: left, y0: top, x1: (w - right).max(left + 1), y1: (h - bottom).max(top + 1) };
    let px = |v: f64| area.x0 as f64 + (v - x_axis.lo) / (x_axis.hi - x_axis.lo) * (area.x1 - area.x0) as f64;
    let py = |v: f64| area.y1 as f64 - (v - y_axis.lo) / (y_axis.hi - y_axis.lo) * (area.y1 - area.y0) as f64;

    // Draw grid lines, ticks and tick numbers
    for &(v, ref label, major) in &x_axis.ticks_all() {
        let x = px(v).round() as i64;
        if major {
            draw_line(&mut img, (x, area.y0), (x, area.y1), GRID, 1, None);
            draw_text(&mut img, x - text_width(label, s) as i64 / 2, area.y1 + 6 + pad, label, INK, s);
        }
        draw_line(&mut img, (x, area.y1), (x, area.y1 + if major { 5 } else { 3 }), INK, 1, None);
    }
    for &(v, ref label, major) in &y_axis.ticks_all() {
        let y = py(v).round() as i64;
        if major {
            draw_line(&mut img, (area.x0, y), (area.x1, y), GRID, 1, None);
            let tw = text_width(label, s) as i64;
            draw_text(&mut img, area.x0 - 6 - pad - tw, y - line_h / 2, label, INK, s);
        }
        draw_line(&mut img, (area.x0 - if major { 5 } else { 3 }, y), (area.x0, y), INK, 1, None);
    }

    // Draw the frame, the title and the axis labels
    draw_rect_outline(&mut img, &area, FRAME);
    draw_line(&mut img, (area.x0, area.y0), (area.x0, area.y1), INK, 1, None);
    draw_line(&mut img, (area.x0, area.y1), (area.x1, area.y1), INK, 1, None);
    let centre_x = (area.x0 + area.x1) / 2;
    draw_text(&mut img, centre_x - text_width(title, s) as i64 / 2, pad, title, INK, s);
    draw_text(&mut img, centre_x - text_width(x_label, s) as i64 / 2, h - pad - line_h, x_label, INK, s);
    let ylw = text_width(y_label, s) as i64;
    draw_text_vertical(&mut img, pad, (area.y0 + area.y1) / 2 - ylw / 2, y_label, INK, s);

    // Draw each series: lines first, then markers on top
    let screen_points: Vec<Vec<(i64, i64)>> =
        pts.iter().map(|p| p.iter().map(|&(x, y)| (px(x).round() as i64, py(y).round() as i64)).collect()).collect();
    for (i, screen) in screen_points.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        if options.lines {
            for seg in screen.windows(2) {
                draw_line(&mut img, seg[0], seg[1], color, 2, Some(&area));
            }
        }
        if options.markers || !options.lines {
            for &c in screen {
                draw_marker(&mut img, c, i, color, 3 + s as i64, &area);
            }
        }
    }

    // Draw the legend in the corner of the plot area that hides the fewest points
    let named: Vec<(usize, &Series)> = series.iter().enumerate().filter(|(_, se)| !se.label.is_empty()).collect();
    if !named.is_empty() {
        let swatch = 3 * line_h / 2;
        let lw = named.iter().map(|(_, se)| text_width(&se.label, s)).max().unwrap_or(0) as i64 + swatch + 3 * pad;
        let lh = named.len() as i64 * (line_h + pad) + pad;
        let (lx, ly) = legend_corner(&area, lw, lh, pad, &screen_points);
        img.fill_rect(lx, ly, lw as u32, lh as u32, WHITE);
        draw_rect_outline(&mut img, &Rect { x0: lx, y0: ly, x1: lx + lw, y1: ly + lh }, FRAME);
        for (row, &(i, se)) in named.iter().enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            let y = ly + pad + row as i64 * (line_h + pad);
            let cy = y + line_h / 2;
            if options.lines {
                draw_line(&mut img, (lx + pad, cy), (lx + pad + swatch, cy), color, 2, None);
            }
            let full = Rect { x0: 0, y0: 0, x1: w, y1: h };
            draw_marker(&mut img, (lx + pad + swatch / 2, cy), i, color, 3 + s as i64, &full);
            draw_text(&mut img, lx + 2 * pad + swatch, y, &se.label, INK, s);
        }
    }
    img
}

/// Top-left of a `w` × `h` legend in the corner of `area` covering the fewest points (and,
/// roughly, line segments: their midpoints count too); ties go to top-right, top-left,
/// bottom-right, bottom-left, in that order.
fn legend_corner(area: &Rect, w: i64, h: i64, pad: i64, points: &[Vec<(i64, i64)>]) -> (i64, i64) {
    let corners = [
        (area.x1 - w - pad, area.y0 + pad),
        (area.x0 + pad, area.y0 + pad),
        (area.x1 - w - pad, area.y1 - h - pad),
        (area.x0 + pad, area.y1 - h - pad),
    ];
    let mids = points.iter().flat_map(|p| p.windows(2).map(|s| ((s[0].0 + s[1].0) / 2, (s[0].1 + s[1].1) / 2)));
    let all: Vec<(i64, i64)> = points.iter().flatten().copied().chain(mids).collect();
    let margin = 6;
    let hidden = |&(x, y): &(i64, i64)| {
        all.iter()
            .filter(|p| p.0 >= x - margin && p.0 <= x + w + margin && p.1 >= y - margin && p.1 <= y + h + margin)
            .count()
    };
    corners.iter().copied().min_by_key(hidden).unwrap_or(corners[0])
}

// ---------------------------------------------------------------------------------------------
// Axes and ticks
// ---------------------------------------------------------------------------------------------

struct Axis {
    /// Range in axis space (log10 of the data on a log axis).
    lo: f64,
    hi: f64,
    /// Major ticks: (axis-space value, label).
    ticks: Vec<(f64, String)>,
    /// Minor ticks (log axes: 2 · 10^k … 9 · 10^k).
    minor: Vec<f64>,
}

impl Axis {
    fn fit(values: impl Iterator<Item = f64>, log: bool) -> Axis {
        let (mut lo, mut hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        if !lo.is_finite() {
            (lo, hi) = (0.0, 1.0);
        }
        if log {
            Axis::fit_log(lo, hi)
        } else {
            Axis::fit_linear(lo, hi)
        }
    }

    /// Linear: pad the data range by 5 %, ticks at a 1-2-5 step giving 4 to 8 intervals.
    fn fit_linear(lo: f64, hi: f64) -> Axis {
        let (lo, hi) = if hi - lo > f64::EPSILON * lo.abs().max(hi.abs()).max(1e-300) {
            let m = 0.05 * (hi - lo);
            (lo - m, hi + m)
        } else {
            let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
            (lo - d, hi + d)
        };
        let step = nice_step((hi - lo) / 8.0);
        let decimals = (-step.log10().floor()).max(0.0) as usize;
        let first = (lo / step).ceil() as i64;
        let last = (hi / step).floor() as i64;
        let ticks = (first..=last)
            .map(|k| {
                let v = k as f64 * step;
                (v, format_tick(v, decimals, step))
            })
            .collect();
        Axis { lo, hi, ticks, minor: Vec::new() }
    }

    /// Logarithmic: whole decades, a label at every decade (every other one past 8 decades).
    fn fit_log(lo: f64, hi: f64) -> Axis {
        let (mut d0, mut d1) = (lo.floor(), hi.ceil());
        if d1 <= d0 {
            d1 = d0 + 1.0;
        }
        if d1 - d0 > 300.0 {
            d0 = d1 - 300.0;
        }
        let every = if d1 - d0 > 8.0 { 2 } else { 1 };
        let mut ticks = Vec::new();
        let mut minor = Vec::new();
        for k in d0 as i64..=d1 as i64 {
            if (k - d0 as i64) % every == 0 {
                ticks.push((k as f64, format_decade(k)));
            }
            if k < d1 as i64 && d1 - d0 <= 4.0 {
                minor.extend((2..10).map(|m| k as f64 + (m as f64).log10()));
            }
        }
        Axis { lo: d0, hi: d1, ticks, minor }
    }

    /// Major and minor ticks as (value, label, is_major).
    fn ticks_all(&self) -> Vec<(f64, String, bool)> {
        let major = self.ticks.iter().map(|(v, l)| (*v, l.clone(), true));
        major.chain(self.minor.iter().map(|&v| (v, String::new(), false))).collect()
    }
}

/// The smallest of 1, 2, 5 × 10^k not below `raw`.
fn nice_step(raw: f64) -> f64 {
    let raw = if raw.is_finite() && raw > 0.0 { raw } else { 1.0 };
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * p).find(|&s| s >= raw * (1.0 - 1e-9)).unwrap_or(10.0 * p)
}

fn format_tick(v: f64, decimals: usize, step: f64) -> String {
    let v = if v.abs() < step * 1e-6 { 0.0 } else { v };
    if v != 0.0 && (v.abs() >= 1e6 || step < 1e-4) {
        format!("{v:.1e}")
    } else {
        format!("{v:.decimals$}")
    }
}

fn format_decade(k: i64) -> String {
    match k {
        0..=5 => format!("{}", 10u64.pow(k as u32)),
        -3..=-1 => format!("{:.*}", (-k) as usize, 10f64.powi(k as i32)),
        _ => format!("1e{k}"),
    }
}

// ---------------------------------------------------------------------------------------------
// Rasterising
// ---------------------------------------------------------------------------------------------

struct Rect {
    x0: i64,
    y0: i64,
    x1: i64,
    y1: i64,
}

impl Rect {
    fn contains(&self, x: i64, y: i64) -> bool {
        x >= self.x0 && x <= self.x1 && y >= self.y0 && y <= self.y1
    }
}

fn draw_rect_outline(img: &mut RgbImage8, r: &Rect, color: [u8; 3]) {
    draw_line(img, (r.x0, r.y0), (r.x1, r.y0), color, 1, None);
    draw_line(img, (r.x1, r.y0), (r.x1, r.y1), color, 1, None);
    draw_line(img, (r.x1, r.y1), (r.x0, r.y1), color, 1, None);
    draw_line(img, (r.x0, r.y1), (r.x0, r.y0), color, 1, None);
}

/// Bresenham line, `thickness` × `thickness` pen, optionally clipped to a rectangle.
fn draw_line(img: &mut RgbImage8, a: (i64, i64), b: (i64, i64), color: [u8; 3], thickness: i64, clip: Option<&Rect>) {
    let (mut x, mut y) = a;
    let (dx, dy) = ((b.0 - x).abs(), -(b.1 - y).abs());
    let (sx, sy) = (if x < b.0 { 1 } else { -1 }, if y < b.1 { 1 } else { -1 });
    let mut err = dx + dy;
    // Guard against absurd coordinates from points far outside the axes
    let mut steps = 0;
    let max_steps = 4 * (img.width as i64 + img.height as i64) + dx - dy;
    loop {
        if clip.is_none_or(|r| r.contains(x, y)) {
            let o = (thickness - 1) / 2;
            for yy in y - o..y - o + thickness {
                for xx in x - o..x - o + thickness {
                    if clip.is_none_or(|r| r.contains(xx, yy)) {
                        img.put(xx, yy, color);
                    }
                }
            }
        }
        if (x, y) == b || steps > max_steps {
            break;
        }
        steps += 1;
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x += sx;
        }
        if e2 <= dx {
            err += dx;
            y += sy;
        }
    }
}

/// A filled marker of radius `r`, its shape chosen by the series index: disc, square,
/// triangle, diamond, then repeating.
fn draw_marker(img: &mut RgbImage8, c: (i64, i64), series: usize, color: [u8; 3], r: i64, clip: &Rect) {
    for dy in -r..=r {
        for dx in -r..=r {
            let inside = match series % 4 {
                0 => dx * dx + dy * dy <= r * r,
                1 => dx.abs() * 5 <= r * 4 && dy.abs() * 5 <= r * 4,
                2 => dy <= r * 3 / 4 && 2 * dx.abs() <= dy + r,
                _ => dx.abs() + dy.abs() <= r,
            };
            let (x, y) = (c.0 + dx, c.1 + dy);
            if inside && clip.contains(x, y) {
                img.put(x, y, color);
            }
        }
    }
}
