//! A small raster canvas that writes PNG files, with a built-in 5x7 bitmap font, used for every
//! figure of the repository (workspace, trials, arm responses). It needs no system font or
//! graphics library (only the `png` encoder), so it builds on a bare CI machine.

use std::io::BufWriter;
use std::path::Path;

use crate::{PlotError, Result};

/// An RGB colour.
pub type Rgb = [u8; 3];

/// White.
pub const WHITE: Rgb = [255, 255, 255];
/// Black.
pub const BLACK: Rgb = [0, 0, 0];
/// Light grey (grid lines).
pub const GREY: Rgb = [200, 200, 200];
/// Red (maxima).
pub const RED: Rgb = [220, 30, 30];
/// A palette for several series.
pub const PALETTE: [Rgb; 6] =
    [[31, 119, 180], [44, 160, 44], [255, 127, 14], [148, 103, 189], [140, 86, 75], [23, 190, 207]];

/// An RGB image in memory.
#[derive(Debug, Clone)]
pub struct Canvas {
    width_px: u32,
    height_px: u32,
    rgb: Vec<u8>,
}

impl Canvas {
    /// A white canvas.
    pub fn new(width_px: u32, height_px: u32) -> Self {
        Self { width_px, height_px, rgb: vec![255; (width_px * height_px * 3) as usize] }
    }

    /// Width (px).
    pub fn width_px(&self) -> u32 {
        self.width_px
    }

    /// Height (px).
    pub fn height_px(&self) -> u32 {
        self.height_px
    }

    /// Colour at a pixel (`None` outside).
    pub fn pixel(&self, x: i64, y: i64) -> Option<Rgb> {
        if x < 0 || y < 0 || x >= self.width_px as i64 || y >= self.height_px as i64 {
            return None;
        }
        let i = ((y as u32 * self.width_px + x as u32) * 3) as usize;
        Some([self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]])
    }

    /// Set one pixel (ignored outside the canvas).
    pub fn set(&mut self, x: i64, y: i64, c: Rgb) {
        if x < 0 || y < 0 || x >= self.width_px as i64 || y >= self.height_px as i64 {
            return;
        }
        let i = ((y as u32 * self.width_px + x as u32) * 3) as usize;
        self.rgb[i..i + 3].copy_from_slice(&c);
    }

    /// Filled axis-aligned rectangle, corners inclusive.
    pub fn fill_rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Rgb) {
        for y in y0.min(y1)..=y0.max(y1) {
            for x in x0.min(x1)..=x0.max(x1) {
                self.set(x, y, c);
            }
        }
    }

    /// Rectangle outline.
    pub fn rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Rgb) {
        self.line(x0, y0, x1, y0, c);
        self.line(x1, y0, x1, y1, c);
        self.line(x1, y1, x0, y1, c);
        self.line(x0, y1, x0, y0, c);
    }

    /// One-pixel line (Bresenham).
    pub fn line(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Rgb) {
        let (dx, dy) = ((x1 - x0).abs(), -(y1 - y0).abs());
        let (sx, sy) = (if x0 < x1 { 1 } else { -1 }, if y0 < y1 { 1 } else { -1 });
        let (mut x, mut y, mut err) = (x0, y0, dx + dy);
        loop {
            self.set(x, y, c);
            if x == x1 && y == y1 {
                break;
            }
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

    /// Filled disc.
    pub fn disc(&mut self, cx: i64, cy: i64, r: i64, c: Rgb) {
        for y in -r..=r {
            for x in -r..=r {
                if x * x + y * y <= r * r {
                    self.set(cx + x, cy + y, c);
                }
            }
        }
    }

    /// Text with the built-in 5x7 font, top-left at (x, y), each font pixel `scale` px wide.
    /// Lower-case letters are drawn as capitals; unknown characters as blanks.
    pub fn text(&mut self, x: i64, y: i64, s: &str, scale: i64, c: Rgb) {
        let mut cx = x;
        for ch in s.chars() {
            if let Some(rows) = glyph(ch.to_ascii_uppercase()) {
                for (r, bits) in rows.iter().enumerate() {
                    for b in 0..5 {
                        if bits & (0x10 >> b) != 0 {
                            self.fill_rect(
                                cx + b * scale,
                                y + r as i64 * scale,
                                cx + (b + 1) * scale - 1,
                                y + (r as i64 + 1) * scale - 1,
                                c,
                            );
                        }
                    }
                }
            }
            cx += 6 * scale;
        }
    }

    /// Width in px of `s` drawn by [`Canvas::text`].
    pub fn text_width(s: &str, scale: i64) -> i64 {
        s.chars().count() as i64 * 6 * scale
    }

    /// Write as an 8-bit RGB PNG.
    pub fn save_png(&self, path: &Path) -> Result<()> {
        let file = std::fs::File::create(path).map_err(|source| PlotError::Io { path: path.to_path_buf(), source })?;
        let mut enc = png::Encoder::new(BufWriter::new(file), self.width_px, self.height_px);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let png_err = |e: png::EncodingError| PlotError::Png { path: path.to_path_buf(), message: e.to_string() };
        let mut writer = enc.write_header().map_err(png_err)?;
        writer.write_image_data(&self.rgb).map_err(png_err)?;
        writer.finish().map_err(png_err)
    }
}

/// A round tick step (1, 2 or 5 x 10^k) of at least `span / divisions`.
pub fn nice_tick(span: f64, divisions: f64) -> f64 {
    let raw = span / divisions;
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * p).find(|t| *t >= raw).unwrap_or(10.0 * p)
}

/// Maps data coordinates to pixels inside a plot rectangle.
#[derive(Debug, Clone, Copy)]
pub struct Axes {
    /// Plot area, px: left, top, right, bottom.
    pub px: (i64, i64, i64, i64),
    /// Data range shown horizontally (min, max).
    pub x_range: (f64, f64),
    /// Data range shown vertically (min at the bottom, max at the top).
    pub y_range: (f64, f64),
}

impl Axes {
    /// Pixel of a data point.
    pub fn to_px(&self, x: f64, y: f64) -> (i64, i64) {
        let (l, t, r, b) = self.px;
        let fx = (x - self.x_range.0) / (self.x_range.1 - self.x_range.0);
        let fy = (y - self.y_range.0) / (self.y_range.1 - self.y_range.0);
        ((l as f64 + fx * (r - l) as f64).round() as i64, (b as f64 - fy * (b - t) as f64).round() as i64)
    }

    /// Polyline through data points, `width_px` thick (each further pixel one row lower); with
    /// `clip`, the points are first clamped into the data ranges.
    pub fn polyline(&self, c: &mut Canvas, pts: &[(f64, f64)], color: Rgb, width_px: i64, clip: bool) {
        let px = |(x, y): (f64, f64)| {
            if clip {
                self.to_px(x.clamp(self.x_range.0, self.x_range.1), y.clamp(self.y_range.0, self.y_range.1))
            } else {
                self.to_px(x, y)
            }
        };
        for w in pts.windows(2) {
            let (a, b) = (px(w[0]), px(w[1]));
            for d in 0..width_px {
                c.line(a.0, a.1 + d, b.0, b.1 + d, color);
            }
        }
    }

    /// Frame, ticks every `x_tick` / `y_tick` with labels, and axis titles.
    pub fn draw_frame(&self, c: &mut Canvas, x_tick: f64, y_tick: f64, x_title: &str, y_title: &str) {
        let (l, t, r, b) = self.px;
        let ticks = |a: f64, b: f64, step: f64| {
            let (lo, hi) = (a.min(b), a.max(b));
            let mut v = (lo / step).ceil() * step;
            let mut out = Vec::new();
            while v <= hi + 1e-9 {
                out.push(if v.abs() < 1e-9 { 0.0 } else { v });
                v += step;
            }
            out
        };
        for v in ticks(self.x_range.0, self.x_range.1, x_tick) {
            let (x, _) = self.to_px(v, self.y_range.0);
            c.line(x, t, x, b, GREY);
            let s = if x_tick < 0.1 { format!("{v:.2}") } else { format!("{v:.1}") };
            c.text(x - Canvas::text_width(&s, 2) / 2, b + 6, &s, 2, BLACK);
        }
        for v in ticks(self.y_range.0, self.y_range.1, y_tick) {
            let (_, y) = self.to_px(self.x_range.0, v);
            c.line(l, y, r, y, GREY);
            let s = if y_tick < 0.1 { format!("{v:.2}") } else { format!("{v:.1}") };
            c.text(l - Canvas::text_width(&s, 2) - 6, y - 7, &s, 2, BLACK);
        }
        c.rect(l, t, r, b, BLACK);
        c.text((l + r) / 2 - Canvas::text_width(x_title, 2) / 2, b + 26, x_title, 2, BLACK);
        c.text(l, t - 20, y_title, 2, BLACK);
    }
}

fn glyph(c: char) -> Option<[u8; 7]> {
    Some(match c {
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        '.' => [0, 0, 0, 0, 0, 0x0C, 0x0C],
        '-' => [0, 0, 0, 0x1F, 0, 0, 0],
        '+' => [0, 0x04, 0x04, 0x1F, 0x04, 0x04, 0],
        ':' => [0, 0x0C, 0x0C, 0, 0x0C, 0x0C, 0],
        '=' => [0, 0, 0x1F, 0, 0x1F, 0, 0],
        '(' => [0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02],
        ')' => [0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08],
        '/' => [0, 0x01, 0x02, 0x04, 0x08, 0x10, 0],
        ',' => [0, 0, 0, 0, 0x0C, 0x04, 0x08],
        '%' => [0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03],
        '^' => [0x04, 0x0A, 0x11, 0, 0, 0, 0],
        'A' => [0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'B' => [0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E],
        'C' => [0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E],
        'D' => [0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C],
        'E' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F],
        'F' => [0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10],
        'G' => [0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F],
        'H' => [0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11],
        'I' => [0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'J' => [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C],
        'K' => [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11],
        'L' => [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F],
        'M' => [0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11],
        'N' => [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11],
        'O' => [0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'P' => [0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10],
        'Q' => [0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D],
        'R' => [0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11],
        'S' => [0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E],
        'T' => [0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04],
        'U' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E],
        'V' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04],
        'W' => [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A],
        'X' => [0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11],
        'Y' => [0x11, 0x11, 0x11, 0x0A, 0x04, 0x04, 0x04],
        'Z' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F],
        _ => return None,
    })
}
