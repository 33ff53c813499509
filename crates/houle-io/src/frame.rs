//! Rendering particle snapshots into PNG images.
//!
//! [`render`] draws fluid particles as discs coloured by a field, wall
//! particles in grey, and a legend strip on the right with a colour bar,
//! tick labels, the field's title and the time. [`RgbImage`] is the plain
//! RGB8 raster it draws into, with PNG encoding.

use std::path::Path;

use crate::IoError;
use crate::atomic::write_atomic;
use crate::colormap::Colormap;
use crate::font::{self, draw_text, text_height, text_width};

/// Simple RGB8 raster, row-major from the top-left corner, 3 bytes per pixel.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RgbImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 3` bytes, rows top to bottom, `[r, g, b]` per pixel.
    pub data: Vec<u8>,
}

impl RgbImage {
    /// An image of `w` x `h` pixels filled with `bg`.
    pub fn new(w: u32, h: u32, bg: [u8; 3]) -> Self {
        let n = w as usize * h as usize;
        let mut data = Vec::with_capacity(n * 3);
        for _ in 0..n {
            data.extend_from_slice(&bg);
        }
        RgbImage {
            width: w,
            height: h,
            data,
        }
    }

    fn index(&self, x: i64, y: i64) -> Option<usize> {
        if x < 0 || y < 0 || x >= i64::from(self.width) || y >= i64::from(self.height) {
            return None;
        }
        let i = (y as usize * self.width as usize + x as usize) * 3;
        (i + 3 <= self.data.len()).then_some(i)
    }

    /// The colour at (`x`, `y`), or `None` outside the image.
    pub fn get(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        let i = self.index(i64::from(x), i64::from(y))?;
        Some([self.data[i], self.data[i + 1], self.data[i + 2]])
    }

    /// Sets the pixel at (`x`, `y`); coordinates outside the image are ignored.
    pub fn put(&mut self, x: i32, y: i32, c: [u8; 3]) {
        if let Some(i) = self.index(i64::from(x), i64::from(y)) {
            self.data[i..i + 3].copy_from_slice(&c);
        }
    }

    /// Fills the `w` x `h` rectangle with top-left corner (`x`, `y`),
    /// clipped to the image.
    pub fn fill_rect(&mut self, x: i32, y: i32, w: u32, h: u32, c: [u8; 3]) {
        let x0 = i64::from(x).max(0);
        let y0 = i64::from(y).max(0);
        let x1 = (i64::from(x) + i64::from(w)).min(i64::from(self.width));
        let y1 = (i64::from(y) + i64::from(h)).min(i64::from(self.height));
        for py in y0..y1 {
            for px in x0..x1 {
                if let Some(i) = self.index(px, py) {
                    self.data[i..i + 3].copy_from_slice(&c);
                }
            }
        }
    }

    /// Fills a disc of radius `r` pixels centred at (`cx`, `cy`) in pixel
    /// coordinates (pixel (i, j) covers `[i, i+1) x [j, j+1)`).
    ///
    /// Pixels whose centre lies within the disc are painted; a disc too small
    /// to cover any pixel centre still paints the pixel containing its centre.
    /// Non-finite centres or radii draw nothing.
    pub fn fill_disc(&mut self, cx: f64, cy: f64, r: f64, c: [u8; 3]) {
        self.fill_disc_clipped(cx, cy, r, c, self.width);
    }

    /// [`fill_disc`](Self::fill_disc) restricted to the columns `0..clip_w`.
    fn fill_disc_clipped(&mut self, cx: f64, cy: f64, r: f64, c: [u8; 3], clip_w: u32) {
        if !(cx.is_finite() && cy.is_finite() && r.is_finite()) {
            return;
        }
        let r = r.max(0.0);
        let (w, h) = (f64::from(clip_w.min(self.width)), f64::from(self.height));
        // Entirely off the image (also keeps the casts below in range).
        if w == 0.0 || cx + r < 0.0 || cy + r < 0.0 || cx - r > w || cy - r > h {
            return;
        }
        let x0 = (cx - r - 0.5).ceil().max(0.0) as i64;
        let x1 = (cx + r - 0.5).floor().min(w - 1.0) as i64;
        let y0 = (cy - r - 0.5).ceil().max(0.0) as i64;
        let y1 = (cy + r - 0.5).floor().min(h - 1.0) as i64;
        let r2 = r * r;
        let mut painted = false;
        for py in y0..=y1 {
            let dy = py as f64 + 0.5 - cy;
            let rem = r2 - dy * dy;
            if rem < 0.0 {
                continue;
            }
            // Span of pixel centres on this row inside the disc.
            let half = rem.sqrt();
            let sx0 = ((cx - half - 0.5).ceil() as i64).max(x0);
            let sx1 = ((cx + half - 0.5).floor() as i64).min(x1);
            if sx0 > sx1 {
                continue;
            }
            let row = py as usize * self.width as usize;
            let a = (row + sx0 as usize) * 3;
            let b = (row + sx1 as usize + 1) * 3;
            if let Some(span) = self.data.get_mut(a..b) {
                for px in span.chunks_exact_mut(3) {
                    px.copy_from_slice(&c);
                }
                painted = true;
            }
        }
        if !painted && cx < w && cy < h {
            self.put(cx.floor() as i32, cy.floor() as i32, c);
        }
    }

    /// Encodes the image as an 8-bit RGB PNG.
    ///
    /// Fails for an empty image or one whose `data` length is not
    /// `width * height * 3`.
    pub fn encode_png(&self) -> Result<Vec<u8>, IoError> {
        let expected = self.width as usize * self.height as usize * 3;
        if self.data.len() != expected {
            return Err(IoError::LengthMismatch {
                what: "RGB image data".into(),
                expected,
                found: self.data.len(),
            });
        }
        if self.width == 0 || self.height == 0 {
            return Err(IoError::Png(format!(
                "image must not be empty ({} x {})",
                self.width, self.height
            )));
        }
        let mut out = Vec::with_capacity(expected / 4 + 1024);
        let png_err = |e: png::EncodingError| IoError::Png(e.to_string());
        {
            let mut enc = png::Encoder::new(&mut out, self.width, self.height);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut writer = enc.write_header().map_err(png_err)?;
            writer.write_image_data(&self.data).map_err(png_err)?;
            writer.finish().map_err(png_err)?;
        }
        Ok(out)
    }

    /// Encodes the image as PNG and writes it to `path` atomically.
    pub fn write_png(&self, path: &Path) -> Result<(), IoError> {
        let bytes = self.encode_png()?;
        write_atomic(path, &bytes)
    }
}

/// What to draw in one frame image.
#[derive(Clone, Debug)]
pub struct FrameSpec<'a> {
    /// Width of the whole image, legend strip included, in pixels.
    pub width: u32,
    /// Height of the whole image in pixels.
    pub height: u32,
    /// Lower-left corner of the world region shown.
    pub world_min: [f64; 2],
    /// Upper-right corner of the world region shown. The region keeps its
    /// aspect ratio and is centred (letterboxed) in the plot area.
    pub world_max: [f64; 2],
    /// Fluid particle positions.
    pub fluid: &'a [[f64; 2]],
    /// The field that colours the fluid particles, one value per particle
    /// (missing values are drawn as NaN, extra ones ignored).
    pub values: &'a [f64],
    /// Wall/obstacle particle positions, drawn in grey.
    pub solid: &'a [[f64; 2]],
    /// Particle drawing radius in world units (at least 1 pixel is drawn).
    pub radius: f64,
    /// Colormap for `values`.
    pub colormap: Colormap,
    /// Value range mapped onto the colormap; `None` for automatic (min..max
    /// of the finite values; a constant field gets a widened range).
    pub range: Option<(f64, f64)>,
    /// Legend title, e.g. `"kinetic energy [J]"`.
    pub title: &'a str,
    /// Simulation time, shown as `t = 0.500 s` at the bottom of the legend.
    pub time: f64,
}

/// Background of the plot area outside the world region.
pub const LETTERBOX: [u8; 3] = [10, 10, 12];
/// Background of the world region.
pub const BACKGROUND: [u8; 3] = [24, 24, 30];
/// Background of the legend strip.
pub const LEGEND_BACKGROUND: [u8; 3] = [16, 16, 20];
/// Colour of wall/obstacle particles.
pub const SOLID: [u8; 3] = [150, 150, 150];
/// Colour of particles whose value is NaN (or missing).
pub const NAN_COLOR: [u8; 3] = [255, 0, 255];
/// Colour of legend text and outlines.
pub const TEXT: [u8; 3] = [230, 230, 230];

/// The value range that [`render`] uses for `values` and `range`.
///
/// A given finite range is used as is (swapped if reversed); otherwise the
/// min..max of the finite values (0..1 if there are none). An empty range
/// `(v, v)` is widened to `v ± 10 %` (`± 1` for zero).
pub fn color_range(values: &[f64], range: Option<(f64, f64)>) -> (f64, f64) {
    let (lo, hi) = match range {
        Some((a, b)) if a.is_finite() && b.is_finite() => (a.min(b), a.max(b)),
        _ => {
            let mut lo = f64::INFINITY;
            let mut hi = f64::NEG_INFINITY;
            for &v in values.iter().filter(|v| v.is_finite()) {
                lo = lo.min(v);
                hi = hi.max(v);
            }
            if lo > hi { (0.0, 1.0) } else { (lo, hi) }
        }
    };
    if hi > lo && (hi - lo).is_finite() {
        (lo, hi)
    } else if hi > lo {
        // Span overflows f64: shrink symmetrically.
        (lo / 2.0, hi / 2.0)
    } else {
        let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        (lo - d, lo + d)
    }
}

/// Compact tick label for `v` on an axis with tick spacing `step`, for
/// ticks of magnitude up to `max_abs`: plain decimals like `0.25` or `1500`,
/// or exponent form like `1.2e3` / `-5e-4` for very large or small scales.
pub fn format_tick(v: f64, step: f64, max_abs: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let step = if step > 0.0 && step.is_finite() {
        step
    } else {
        v.abs().max(1.0)
    };
    if v.abs() < step * 1e-9 {
        return "0".into();
    }
    let step_exp = step.log10().floor() as i32;
    if !(1e-3..1e5).contains(&max_abs) {
        let v_exp = v.abs().log10().floor() as i32;
        let digits = (v_exp - step_exp + 1).clamp(1, 6) as usize;
        let s = format!("{:.*e}", digits, v);
        // Trim trailing zeros of the mantissa: "1.200e3" -> "1.2e3".
        match s.split_once('e') {
            Some((m, e)) => format!("{}e{e}", trim_decimals(m)),
            None => s,
        }
    } else {
        let decimals = (2 - step_exp).clamp(0, 8) as usize;
        let s = trim_decimals(&format!("{v:.decimals$}")).to_string();
        if s == "-0" { "0".into() } else { s }
    }
}

fn trim_decimals(s: &str) -> &str {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        s
    }
}

/// Splits `text` into lines of at most `max_chars` characters, at spaces
/// where possible.
fn wrap(text: &str, max_chars: usize) -> Vec<String> {
    let max_chars = max_chars.max(1);
    let mut lines = Vec::new();
    let mut cur = String::new();
    for word in text.split_whitespace() {
        let mut word: Vec<char> = word.chars().collect();
        let cur_len = cur.chars().count();
        if cur_len > 0 && cur_len + 1 + word.len() <= max_chars {
            cur.push(' ');
            cur.extend(&word);
            continue;
        }
        if !cur.is_empty() {
            lines.push(std::mem::take(&mut cur));
        }
        while word.len() > max_chars {
            lines.push(word.drain(..max_chars).collect());
        }
        cur = word.into_iter().collect();
    }
    if !cur.is_empty() {
        lines.push(cur);
    }
    lines
}

/// Legend strip layout, in pixels.
struct Legend {
    /// Left edge of the legend strip.
    x: i32,
    /// Text scale.
    scale: u32,
    /// Inner margin.
    margin: i32,
}

/// Render a particle snapshot.
///
/// Dark background, fluid discs coloured by value (NaN in magenta), solids
/// grey, and a legend strip on the right: vertical colour bar with 5 tick
/// labels, the title, and the time label. The returned image is exactly
/// `spec.width` x `spec.height`.
pub fn render(spec: &FrameSpec) -> RgbImage {
    let (w, h) = (spec.width, spec.height);
    let mut img = RgbImage::new(w, h, LETTERBOX);
    if w == 0 || h == 0 {
        return img;
    }
    let (lo, hi) = color_range(spec.values, spec.range);
    let step = (hi - lo) / 4.0;
    let max_abs = lo.abs().max(hi.abs());
    let ticks: Vec<String> = (0..5)
        .map(|i| format_tick(lo + step * f64::from(i), step, max_abs))
        .collect();
    let time_label = format!("t = {:.3} s", spec.time);

    // Legend width from its content, capped at half the image.
    let scale = (h / 540).max(1);
    let margin = 6 * scale as i32;
    let bar_w = 14 * scale;
    let tick_len = 4 * scale;
    let label_w = ticks
        .iter()
        .map(|t| text_width(t, scale))
        .max()
        .unwrap_or(0);
    let content_w = (bar_w + tick_len + 2 * scale + label_w)
        .max(text_width(&time_label, scale))
        .max(text_width(spec.title, scale).min(w / 4));
    let legend_w = (content_w + 2 * margin as u32).min(w / 2);
    let legend = Legend {
        x: (w - legend_w) as i32,
        scale,
        margin,
    };

    draw_particles(&mut img, spec, w - legend_w, lo, hi);
    draw_legend(&mut img, spec, &legend, legend_w, &ticks, &time_label);
    img
}

fn draw_particles(img: &mut RgbImage, spec: &FrameSpec, plot_w: u32, lo: f64, hi: f64) {
    let plot_h = img.height;
    if plot_w == 0 {
        return;
    }
    let finite_or = |v: f64, d: f64| if v.is_finite() { v } else { d };
    let x_min = finite_or(spec.world_min[0], 0.0);
    let y_min = finite_or(spec.world_min[1], 0.0);
    let span = |a: f64, b: f64| {
        let s = finite_or(b, a + 1.0) - a;
        if s > 0.0 && s.is_finite() { s } else { 1.0 }
    };
    let wx = span(x_min, spec.world_max[0]);
    let wy = span(y_min, spec.world_max[1]);
    let px_per_m = (f64::from(plot_w) / wx).min(f64::from(plot_h) / wy);
    let ox = (f64::from(plot_w) - wx * px_per_m) / 2.0;
    let oy = (f64::from(plot_h) - wy * px_per_m) / 2.0;

    // World region background inside the letterbox.
    img.fill_rect(
        ox.round() as i32,
        oy.round() as i32,
        (wx * px_per_m).round() as u32,
        (wy * px_per_m).round() as u32,
        BACKGROUND,
    );

    let to_px = |p: [f64; 2]| {
        (
            ox + (p[0] - x_min) * px_per_m,
            oy + (wy - (p[1] - y_min)) * px_per_m,
        )
    };
    let r_px = finite_or(spec.radius, 0.0).max(0.0) * px_per_m;
    let inv = 1.0 / (hi - lo);

    // Discs are clipped to the plot area so they never spill into the legend.
    for &p in spec.solid {
        let (x, y) = to_px(p);
        img.fill_disc_clipped(x, y, r_px, SOLID, plot_w);
    }
    for (i, &p) in spec.fluid.iter().enumerate() {
        let v = spec.values.get(i).copied().unwrap_or(f64::NAN);
        let c = if v.is_nan() {
            NAN_COLOR
        } else {
            spec.colormap.rgb((v - lo) * inv)
        };
        let (x, y) = to_px(p);
        img.fill_disc_clipped(x, y, r_px, c, plot_w);
    }
}

fn draw_legend(
    img: &mut RgbImage,
    spec: &FrameSpec,
    lg: &Legend,
    legend_w: u32,
    ticks: &[String],
    time_label: &str,
) {
    let h = img.height as i32;
    let s = lg.scale;
    let si = s as i32;
    img.fill_rect(lg.x, 0, legend_w, img.height, LEGEND_BACKGROUND);
    let left = lg.x + lg.margin;
    let inner_w = (legend_w as i32 - 2 * lg.margin).max(1) as u32;

    // Title at the top, wrapped to the strip width.
    let max_chars = ((inner_w + s) / (font::ADVANCE * s)).max(1) as usize;
    let title_lines = wrap(spec.title, max_chars);
    let mut y = lg.margin;
    for line in &title_lines {
        draw_text(img, left, y, line, s, TEXT);
        y += (font::LINE_HEIGHT * s) as i32;
    }

    // Time at the bottom.
    let time_h = text_height(time_label, s) as i32;
    let time_y = h - lg.margin - time_h;
    draw_text(img, left, time_y, time_label, s, TEXT);

    // Colour bar in between, leaving half a glyph above and below for the
    // labels centred on the end ticks.
    let glyph_h = (font::GLYPH_H * s) as i32;
    let bar_top = y + lg.margin / 2 + glyph_h / 2;
    let bar_bot = time_y - lg.margin - glyph_h / 2; // inclusive
    if bar_bot - bar_top < 4 {
        return;
    }
    let bar_w = (14 * s) as i32;
    let bar_h = bar_bot - bar_top;
    for row in bar_top..=bar_bot {
        let t = f64::from(bar_bot - row) / f64::from(bar_h);
        img.fill_rect(left, row, bar_w as u32, 1, spec.colormap.rgb(t));
    }
    // Outline.
    let ow = (bar_w + 2) as u32;
    img.fill_rect(left - 1, bar_top - 1, ow, 1, TEXT);
    img.fill_rect(left - 1, bar_bot + 1, ow, 1, TEXT);
    img.fill_rect(left - 1, bar_top - 1, 1, (bar_h + 3) as u32, TEXT);
    img.fill_rect(left + bar_w, bar_top - 1, 1, (bar_h + 3) as u32, TEXT);

    // Ticks and labels, lowest value at the bottom.
    let tick_len = 4 * si;
    for (i, label) in ticks.iter().enumerate() {
        let ty = bar_bot - (f64::from(bar_h) * i as f64 / 4.0).round() as i32;
        img.fill_rect(left + bar_w + 1, ty, tick_len as u32, s, TEXT);
        draw_text(
            img,
            left + bar_w + 1 + tick_len + 2 * si,
            ty - glyph_h / 2,
            label,
            s,
            TEXT,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atomic::test_dir::TestDir;

    fn spec<'a>(fluid: &'a [[f64; 2]], values: &'a [f64], solid: &'a [[f64; 2]]) -> FrameSpec<'a> {
        FrameSpec {
            width: 400,
            height: 200,
            world_min: [0.0, 0.0],
            world_max: [1.0, 1.0],
            fluid,
            values,
            solid,
            radius: 0.02,
            colormap: Colormap::Viridis,
            range: None,
            title: "kinetic energy [J]",
            time: 0.5,
        }
    }

    /// Pixel of world point `p` for the unit world box in a plot of
    /// `plot_w` x `plot_h` (square letterboxed region).
    fn world_to_pixel(p: [f64; 2], plot_w: u32, plot_h: u32) -> (u32, u32) {
        let side = f64::from(plot_w.min(plot_h));
        let ox = (f64::from(plot_w) - side) / 2.0;
        let oy = (f64::from(plot_h) - side) / 2.0;
        (
            (ox + p[0] * side).floor() as u32,
            (oy + (1.0 - p[1]) * side).floor() as u32,
        )
    }

    /// Width of the plot area: the first column of row 0 with the legend
    /// background.
    fn plot_width(img: &RgbImage) -> u32 {
        (0..img.width)
            .find(|&x| img.get(x, 0) == Some(LEGEND_BACKGROUND))
            .expect("legend strip present")
    }

    #[test]
    fn image_has_requested_size() {
        for (w, h) in [(400, 200), (1920, 1080), (37, 11), (1, 1), (0, 5)] {
            let mut sp = spec(&[[0.5, 0.5]], &[1.0], &[]);
            sp.width = w;
            sp.height = h;
            let img = render(&sp);
            assert_eq!((img.width, img.height), (w, h));
            assert_eq!(img.data.len(), (w * h * 3) as usize);
        }
    }

    #[test]
    fn max_value_particle_gets_top_colour() {
        let fluid = [[0.25, 0.75], [0.75, 0.25]];
        let values = [-3.0, 10.0];
        let img = render(&spec(&fluid, &values, &[]));
        let pw = plot_width(&img);
        assert!(pw > 200 && pw < 400, "plot width {pw}");
        let (x, y) = world_to_pixel(fluid[1], pw, 200);
        assert_eq!(img.get(x, y), Some(Colormap::Viridis.rgb(1.0)));
        let (x, y) = world_to_pixel(fluid[0], pw, 200);
        assert_eq!(img.get(x, y), Some(Colormap::Viridis.rgb(0.0)));
        // Far from any particle: world background.
        let (x, y) = world_to_pixel([0.5, 0.5], pw, 200);
        assert_eq!(img.get(x, y), Some(BACKGROUND));
        // Left of the square world region: letterbox.
        assert_eq!(img.get(1, 100), Some(LETTERBOX));
    }

    #[test]
    fn explicit_range_clamps_and_solids_are_grey_and_nan_is_magenta() {
        let fluid = [[0.2, 0.2], [0.5, 0.5], [0.8, 0.8]];
        let values = [100.0, f64::NAN, 0.5];
        let solid = [[0.1, 0.9], [0.9, 0.1]];
        let mut sp = spec(&fluid, &values, &solid);
        sp.range = Some((0.0, 1.0));
        sp.colormap = Colormap::Inferno;
        let img = render(&sp);
        let pw = plot_width(&img);
        let at = |p: [f64; 2]| {
            let (x, y) = world_to_pixel(p, pw, 200);
            img.get(x, y).unwrap()
        };
        assert_eq!(at(fluid[0]), Colormap::Inferno.rgb(1.0));
        assert_eq!(at(fluid[1]), NAN_COLOR);
        assert_eq!(at(fluid[2]), Colormap::Inferno.rgb(0.5));
        assert_eq!(at(solid[0]), SOLID);
        assert_eq!(at(solid[1]), SOLID);
    }

    #[test]
    fn legend_has_colour_bar_and_text() {
        let img = render(&spec(&[[0.5, 0.5]], &[2.0], &[]));
        let pw = plot_width(&img);
        let legend: Vec<[u8; 3]> = (0..img.height)
            .flat_map(|y| (pw..img.width).map(move |x| (x, y)))
            .map(|(x, y)| img.get(x, y).unwrap())
            .collect();
        let top = Colormap::Viridis.rgb(1.0);
        let bottom = Colormap::Viridis.rgb(0.0);
        assert!(legend.contains(&top), "colour bar top colour missing");
        assert!(legend.contains(&bottom), "colour bar bottom colour missing");
        assert!(legend.contains(&TEXT), "legend text missing");
        // The top of the bar is above its bottom.
        let first_row = |c: [u8; 3]| {
            (0..img.height)
                .find(|&y| (pw..img.width).any(|x| img.get(x, y) == Some(c)))
                .unwrap()
        };
        assert!(first_row(top) < first_row(bottom));
    }

    #[test]
    fn tiny_radius_still_draws_a_pixel() {
        let fluid = [[0.5, 0.5]];
        let mut sp = spec(&fluid, &[1.0], &[]);
        sp.radius = 1e-9;
        let img = render(&sp);
        let pw = plot_width(&img);
        let (x, y) = world_to_pixel(fluid[0], pw, 200);
        assert_eq!(img.get(x, y), Some(Colormap::Viridis.rgb(0.5)));
    }

    #[test]
    fn discs_do_not_spill_into_the_legend() {
        let fluid = [[1.0, 0.125]];
        // NaN draws magenta, a colour the legend never uses.
        let mut sp = spec(&fluid, &[f64::NAN], &[]);
        sp.world_min = [0.0, 0.0];
        sp.world_max = [1.0, 0.25]; // wide world: fills the plot width
        sp.radius = 0.2;
        let img = render(&sp);
        let pw = plot_width(&img);
        let c = NAN_COLOR;
        assert_eq!(img.get(pw - 1, 100), Some(c));
        assert!((pw..img.width).all(|x| (0..img.height).all(|y| img.get(x, y) != Some(c))));
    }

    #[test]
    fn color_range_rules() {
        assert_eq!(color_range(&[3.0, -1.0, f64::NAN, 2.0], None), (-1.0, 3.0));
        assert_eq!(color_range(&[1.0], Some((5.0, 2.0))), (2.0, 5.0));
        assert_eq!(color_range(&[], None), (0.0, 1.0));
        assert_eq!(color_range(&[f64::NAN, f64::INFINITY], None), (0.0, 1.0));
        assert_eq!(color_range(&[0.0, 0.0], None), (-1.0, 1.0));
        let (a, b) = color_range(&[50.0], None);
        assert!((a - 45.0).abs() < 1e-12 && (b - 55.0).abs() < 1e-12);
        assert_eq!(color_range(&[1.0, 2.0], Some((f64::NAN, 1.0))), (1.0, 2.0));
        let (a, b) = color_range(&[-f64::MAX, f64::MAX], None);
        assert!(b > a && (b - a).is_finite());
    }

    #[test]
    fn tick_labels_are_compact() {
        assert_eq!(format_tick(0.25, 0.25, 1.0), "0.25");
        assert_eq!(format_tick(0.5, 0.25, 1.0), "0.5");
        assert_eq!(format_tick(1.0, 0.25, 1.0), "1");
        assert_eq!(format_tick(0.125, 0.125, 0.5), "0.125");
        assert_eq!(format_tick(1500.0, 250.0, 2000.0), "1500");
        assert_eq!(format_tick(1200.0, 300.0, 1e5), "1.2e3");
        assert_eq!(format_tick(-0.0005, 0.00025, 0.0005), "-5e-4");
        assert_eq!(format_tick(1e-17, 0.25, 1.0), "0");
        assert_eq!(format_tick(-1e-17, 0.25, 1.0), "0");
        assert_eq!(format_tick(0.1 + 0.2, 0.1, 1.0), "0.3");
        assert_eq!(format_tick(1000.125, 0.125, 1000.5), "1000.125");
        assert_eq!(format_tick(2.5e6, 5e5, 2.5e6), "2.5e6");
    }

    #[test]
    fn title_wrapping() {
        assert_eq!(
            wrap("kinetic energy [J]", 10),
            vec!["kinetic", "energy [J]"]
        );
        assert_eq!(wrap("abcdefghij", 4), vec!["abcd", "efgh", "ij"]);
        assert!(wrap("", 5).is_empty());
    }

    #[test]
    fn fill_disc_shape() {
        let mut img = RgbImage::new(20, 20, [0, 0, 0]);
        img.fill_disc(10.0, 10.0, 3.0, [1, 2, 3]);
        let count = img.data.chunks(3).filter(|p| p == &[1, 2, 3]).count();
        // Area pi r^2 ~ 28.3 pixels.
        assert!((24..=32).contains(&count), "{count}");
        assert_eq!(img.get(10, 10), Some([1, 2, 3]));
        assert_eq!(img.get(13, 13), Some([0, 0, 0]));
        // Partly or wholly outside, or non-finite: no panic.
        img.fill_disc(-2.0, 5.0, 4.0, [7, 7, 7]);
        assert_eq!(img.get(0, 5), Some([7, 7, 7]));
        img.fill_disc(1e300, -1e300, 5.0, [9, 9, 9]);
        img.fill_disc(f64::NAN, 3.0, 5.0, [9, 9, 9]);
        img.fill_disc(3.0, 3.0, f64::INFINITY, [9, 9, 9]);
        assert!(!img.data.contains(&9));
    }

    #[test]
    fn put_and_fill_rect_ignore_out_of_range() {
        let mut img = RgbImage::new(4, 3, [0, 0, 0]);
        img.put(-1, 0, [5, 5, 5]);
        img.put(4, 0, [5, 5, 5]);
        img.put(0, 3, [5, 5, 5]);
        assert!(img.data.iter().all(|&v| v == 0));
        img.put(3, 2, [5, 6, 7]);
        assert_eq!(img.get(3, 2), Some([5, 6, 7]));
        assert_eq!(img.get(4, 2), None);
        img.fill_rect(-10, -10, 12, 11, [1, 1, 1]);
        assert_eq!(img.get(1, 0), Some([1, 1, 1]));
        assert_eq!(img.get(2, 0), Some([0, 0, 0]));
        assert_eq!(img.get(0, 1), Some([0, 0, 0]));
        img.fill_rect(i32::MAX, i32::MAX, u32::MAX, u32::MAX, [1, 1, 1]);
    }

    #[test]
    fn png_encodes_and_decodes_back() {
        let fluid: Vec<[f64; 2]> = (0..50).map(|i| [f64::from(i) / 50.0, 0.5]).collect();
        let values: Vec<f64> = (0..50).map(f64::from).collect();
        let img = render(&spec(&fluid, &values, &[[0.0, 0.0]]));
        let bytes = img.encode_png().unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");

        let decoder = png::Decoder::new(std::io::Cursor::new(bytes.as_slice()));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (400, 200));
        assert_eq!(info.color_type, png::ColorType::Rgb);
        assert_eq!(info.bit_depth, png::BitDepth::Eight);
        assert_eq!(&buf[..info.buffer_size()], img.data.as_slice());

        let dir = TestDir::new("png");
        let path = dir.path().join("frame.png");
        img.write_png(&path).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), bytes);
        assert_eq!(dir.entries(), vec!["frame.png".to_string()]);
    }

    #[test]
    fn png_rejects_bad_images() {
        assert!(matches!(
            RgbImage::new(0, 4, [0, 0, 0]).encode_png(),
            Err(IoError::Png(_))
        ));
        let mut img = RgbImage::new(2, 2, [0, 0, 0]);
        img.data.pop();
        assert!(matches!(
            img.encode_png(),
            Err(IoError::LengthMismatch { .. })
        ));
    }
}
