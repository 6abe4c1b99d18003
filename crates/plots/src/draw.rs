//! Shared rendering plumbing: pixel buffer -> PNG, file output, ranges,
//! NaN-aware line splitting, axes styling and the side legend.

use std::ops::Range;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use plotters::backend::BitMapBackend;
use plotters::chart::{ChartContext, MeshStyle};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::error::{draw_err, PlotError, Result};
use crate::font::ensure_fonts;
use crate::style::PlotStyle;

pub(crate) type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
pub(crate) type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Light grey for minor grid lines.
pub(crate) const GRID_LIGHT: RGBColor = RGBColor(238, 238, 238);
/// Darker grey for major grid lines.
pub(crate) const GRID_BOLD: RGBColor = RGBColor(214, 214, 214);

/// Renders into an RGB buffer and encodes it as PNG bytes.
///
/// plotters is third-party code drawing arbitrary data; any panic inside it
/// is turned into [`PlotError::Draw`] so callers never see one.
///
/// plotters draws without anti-aliasing, so the figure is drawn at
/// [`SUPERSAMPLE`] times the size and box-filtered down: `draw` receives the
/// enlarged style and must take every pixel size from it.
pub(crate) fn render_png<F>(user_style: &PlotStyle, draw: F) -> Result<Vec<u8>>
where
    F: FnOnce(&Area<'_>, &PlotStyle) -> Result<()>,
{
    user_style.validate()?;
    ensure_fonts()?;
    // Keep the oversized buffer bounded (4000 x 4000 px output -> 192 MB).
    let k = if u64::from(user_style.width_px) * u64::from(user_style.height_px) <= 16_000_000 {
        SUPERSAMPLE
    } else {
        1
    };
    let style = &user_style.scaled(k);
    let (w, h) = (style.width_px, style.height_px);
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    let drawn = catch_unwind(AssertUnwindSafe(|| -> Result<()> {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let area = match &style.title {
            Some(t) => {
                // Own title strip: plotters' `titled` puts the glyph tops at
                // y = 0, which clips them with the ab_glyph renderer.
                let th = style.px(1.9);
                let (title, rest) = root.split_vertically(th);
                title
                    .draw_text(
                        t,
                        &style.title_font().pos(Pos::new(HPos::Center, VPos::Center)),
                        ((w / 2) as i32, (th / 2) as i32 + style.px(0.15) as i32),
                    )
                    .map_err(draw_err)?;
                rest
            }
            None => root.clone(),
        };
        draw(&area, style)?;
        root.present().map_err(draw_err)
    }));
    match drawn {
        Ok(r) => r?,
        Err(_) => return Err(PlotError::Draw("plotters panicked while drawing".into())),
    }
    let (out, ow, oh) = downsample(&buf, w, h, k);
    encode_png(&out, ow, oh)
}

/// Output is drawn at this multiple of the requested size, then averaged.
const SUPERSAMPLE: u32 = 2;

/// Averages k x k pixel blocks of an RGB buffer.
fn downsample(rgb: &[u8], w: u32, h: u32, k: u32) -> (Vec<u8>, u32, u32) {
    if k <= 1 {
        return (rgb.to_vec(), w, h);
    }
    let (ow, oh) = (w / k, h / k);
    if k == 2 {
        return (
            downsample2(rgb, w as usize, ow as usize, oh as usize),
            ow,
            oh,
        );
    }
    (downsample_any(rgb, w, k, ow, oh), ow, oh)
}

/// [`downsample`] for any k: the definition [`downsample2`] is tested against.
fn downsample_any(rgb: &[u8], w: u32, k: u32, ow: u32, oh: u32) -> Vec<u8> {
    let (w, k) = (w as usize, k as usize);
    let mut out = vec![0u8; ow as usize * oh as usize * 3];
    for oy in 0..oh as usize {
        for ox in 0..ow as usize {
            for c in 0..3 {
                let mut sum = 0u32;
                for dy in 0..k {
                    let row = (oy * k + dy) * w;
                    for dx in 0..k {
                        sum += u32::from(rgb[(row + ox * k + dx) * 3 + c]);
                    }
                }
                out[(oy * ow as usize + ox) * 3 + c] =
                    ((sum + (k * k / 2) as u32) / (k * k) as u32) as u8;
            }
        }
    }
    out
}

/// [`downsample`] for k = 2 (the [`SUPERSAMPLE`] in use): the same rounded means, row pair by
/// row pair over slices, so the compiler can vectorise it (the generic loop was a third of
/// all the figures' time).
fn downsample2(rgb: &[u8], w: usize, ow: usize, oh: usize) -> Vec<u8> {
    let mut out = vec![0u8; ow * oh * 3];
    // Row pair summed first (contiguous, so it vectorises), then neighbouring pixels.
    let mut col = vec![0u16; w * 3];
    let rows = rgb.chunks_exact(2 * w * 3);
    for (pair, orow) in rows.zip(out.chunks_exact_mut(ow * 3)) {
        let (r0, r1) = pair.split_at(w * 3);
        for ((s, &a), &b) in col.iter_mut().zip(r0).zip(r1) {
            *s = u16::from(a) + u16::from(b);
        }
        for (o, px) in orow.chunks_exact_mut(3).zip(col.chunks_exact(6)) {
            o[0] = ((px[0] + px[3] + 2) / 4) as u8;
            o[1] = ((px[1] + px[4] + 2) / 4) as u8;
            o[2] = ((px[2] + px[5] + 2) / 4) as u8;
        }
    }
    out
}

fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>> {
    let mut out = Vec::with_capacity(rgb.len() / 8);
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header()?;
        writer.write_image_data(rgb)?;
        writer.finish()?;
    }
    Ok(out)
}

/// Writes `bytes` to `path` (creating parent directories) via a temporary
/// file + rename, so a reader never sees a half-written PNG.
pub(crate) fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| PlotError::Io { path: p, source }
    };
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(io(parent))?;
    }
    let name = path
        .file_name()
        .ok_or_else(|| PlotError::InvalidInput(format!("{} has no file name", path.display())))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(".tmp");
    let tmp = path.with_file_name(tmp_name);
    std::fs::write(&tmp, bytes).map_err(io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io(path))?;
    tracing::debug!(path = %path.display(), bytes = bytes.len(), "wrote PNG");
    Ok(())
}

/// Smallest and largest finite value, if any.
pub(crate) fn finite_range(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// Widens `(lo, hi)` by `frac` of its width on each side; a degenerate range
/// gets a sensible width so plotters never sees an empty axis.
pub(crate) fn padded(what: &str, (lo, hi): (f64, f64), frac: f64) -> Result<Range<f64>> {
    let width = hi - lo;
    if !width.is_finite() {
        return Err(PlotError::InvalidInput(format!(
            "{what}: value range {lo}..{hi} is too large to plot"
        )));
    }
    if width <= f64::EPSILON * lo.abs().max(hi.abs()).max(1e-300) {
        let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        return Ok(lo - d..hi + d);
    }
    Ok(lo - frac * width..hi + frac * width)
}

/// Includes `v` in a range (used to keep the zero line / reference lines visible).
pub(crate) fn include(r: (f64, f64), v: f64) -> (f64, f64) {
    (r.0.min(v), r.1.max(v))
}

/// Splits a polyline into runs of finite points; non-finite samples break
/// the line instead of being joined across.
pub(crate) fn segments(points: impl IntoIterator<Item = (f64, f64)>) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur = Vec::new();
    for (x, y) in points {
        if x.is_finite() && y.is_finite() {
            cur.push((x, y));
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Expands one of the ranges so one metre spans the same number of pixels
/// on both axes of a `pw` x `ph` px plotting area.
pub(crate) fn equal_aspect(
    x: Range<f64>,
    y: Range<f64>,
    pw: u32,
    ph: u32,
) -> (Range<f64>, Range<f64>) {
    let (pw, ph) = (f64::from(pw.max(1)), f64::from(ph.max(1)));
    let (dx, dy) = (x.end - x.start, y.end - y.start);
    let s = (dx / pw).max(dy / ph);
    let (cx, cy) = ((x.start + x.end) / 2.0, (y.start + y.end) / 2.0);
    let (hx, hy) = (s * pw / 2.0, s * ph / 2.0);
    (cx - hx..cx + hx, cy - hy..cy + hy)
}

/// Label-area sizes shared by all charts so the layout is predictable
/// (needed for the equal-aspect computation).
pub(crate) struct Layout {
    pub margin: u32,
    pub x_label: u32,
    pub y_label: u32,
    pub right_label: u32,
    /// Extra right margin with no labels (aligns stacked panels).
    pub right_blank: u32,
}

impl Layout {
    pub(crate) fn new(style: &PlotStyle) -> Self {
        Self {
            margin: style.px(0.8),
            x_label: style.px(2.6),
            y_label: style.px(4.4),
            right_label: 0,
            right_blank: 0,
        }
    }

    /// Pixel size of the plotting area of a chart built with this layout.
    pub(crate) fn plot_px(&self, area: &Area<'_>) -> (u32, u32) {
        let (w, h) = area.dim_in_pixel();
        (
            w.saturating_sub(2 * self.margin + self.y_label + self.right_label + self.right_blank),
            h.saturating_sub(2 * self.margin + self.x_label),
        )
    }

    pub(crate) fn builder<'a, 'b>(
        &self,
        area: &'a Area<'b>,
    ) -> ChartBuilder<'a, 'b, BitMapBackend<'b>> {
        let mut b = ChartBuilder::on(area);
        b.margin(self.margin)
            .margin_right(self.margin + self.right_blank)
            .x_label_area_size(self.x_label)
            .y_label_area_size(self.y_label);
        if self.right_label > 0 {
            b.right_y_label_area_size(self.right_label);
        }
        b
    }
}

/// Tick label formatter: shortest decimal ("5", "0.25", "-1.5"), exact
/// "0" for values that are zero up to rounding, exponent form when extreme.
pub(crate) fn tick_fmt(range: &Range<f64>) -> impl Fn(&f64) -> String {
    let span = (range.end - range.start).abs();
    move |v: &f64| {
        if v.abs() <= span * 1e-9 {
            return "0".into();
        }
        // Round to 10 significant digits to drop float noise of tick steps.
        let r: f64 = format!("{v:.9e}").parse().unwrap_or(*v);
        let text = if r.abs() >= 1e6 || r.abs() < 1e-4 {
            format!("{r:e}")
        } else {
            format!("{r}")
        };
        // Typographic minus sign (DejaVu has it), as in printed figures.
        text.replace('-', "\u{2212}")
    }
}

/// Tick formatter signature expected by plotters' mesh.
pub(crate) type TickFmt<'f> = &'f dyn Fn(&f64) -> String;

/// Grid/axes styled alike on every figure.
pub(crate) fn mesh<'a, 'b, 'c>(
    chart: &'c mut Chart<'a, 'b>,
    style: &PlotStyle,
    x_desc: &str,
    y_desc: &str,
    fmt: (TickFmt<'c>, TickFmt<'c>),
) -> MeshStyle<'a, 'c, RangedCoordf64, RangedCoordf64, BitMapBackend<'b>> {
    let mut m = chart.configure_mesh();
    m.light_line_style(GRID_LIGHT)
        .bold_line_style(GRID_BOLD)
        .x_label_formatter(fmt.0)
        .y_label_formatter(fmt.1)
        .axis_style(BLACK.stroke_width(style.thin()))
        .label_style(style.tick_font())
        .axis_desc_style(style.label_font())
        .set_all_tick_mark_size(style.px(0.25))
        .x_labels(8)
        .y_labels(7)
        .max_light_lines(4)
        .x_desc(x_desc)
        .y_desc(y_desc);
    m
}

/// Thick polyline drawn segment by segment with round joins.
///
/// plotters fills a wide multi-point path as one polygon, which leaves
/// gaps where the offset outline self-intersects (nearly collinear points);
/// separate two-point segments never self-intersect.
pub(crate) fn polyline<'a, 'b, X, Y>(
    chart: &mut ChartContext<'a, BitMapBackend<'b>, Cartesian2d<X, Y>>,
    pts: &[(f64, f64)],
    colour: RGBColor,
    width: u32,
) -> Result<()>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let style = colour.stroke_width(width);
    chart
        .draw_series(
            pts.windows(2)
                .map(|w| PathElement::new(vec![w[0], w[1]], style)),
        )
        .map_err(draw_err)?;
    if width >= 3 && pts.len() > 2 {
        chart
            .draw_series(
                pts[1..pts.len() - 1]
                    .iter()
                    .map(|p| Circle::new(*p, width / 2, colour.filled())),
            )
            .map_err(draw_err)?;
    }
    Ok(())
}

/// Horizontal dashed line across the chart at `y`.
pub(crate) fn hline(
    chart: &mut Chart<'_, '_>,
    style: &PlotStyle,
    y: f64,
    colour: RGBColor,
) -> Result<()> {
    let xr = chart.x_range();
    chart
        .draw_series(DashedLineSeries::new(
            [(xr.start, y), (xr.end, y)],
            style.px(0.4),
            style.px(0.27),
            colour.stroke_width(style.thin()),
        ))
        .map_err(draw_err)?;
    Ok(())
}

/// Vertical dashed line across the chart at `x`.
pub(crate) fn vline(
    chart: &mut Chart<'_, '_>,
    style: &PlotStyle,
    x: f64,
    colour: RGBColor,
) -> Result<()> {
    let yr = chart.y_range();
    chart
        .draw_series(DashedLineSeries::new(
            [(x, yr.start), (x, yr.end)],
            style.px(0.33),
            style.px(0.27),
            colour.stroke_width(style.thin()),
        ))
        .map_err(draw_err)?;
    Ok(())
}

/// One row of the side legend.
pub(crate) struct LegendEntry {
    pub label: String,
    pub colour: RGBColor,
    pub line_px: u32,
    pub dot: bool,
    pub dashed: bool,
}

/// Width in px a side legend needs for these labels.
pub(crate) fn legend_width(style: &PlotStyle, entries: &[LegendEntry]) -> u32 {
    let font = style.small_font();
    let text_w = entries
        .iter()
        .map(|e| {
            font.font
                .box_size(&e.label)
                .map(|(w, _)| w)
                .unwrap_or((e.label.chars().count() as f64 * style.font_px * 0.6) as u32)
        })
        .max()
        .unwrap_or(0);
    text_w + style.px(3.4)
}

/// Draws a legend column (line sample, optional dot, label) at the top of
/// `area`. Rows that do not fit are summarised as "+k more".
pub(crate) fn draw_legend(
    area: &Area<'_>,
    style: &PlotStyle,
    entries: &[LegendEntry],
) -> Result<()> {
    let font = style.small_font();
    let row = style.px(1.35) as i32;
    let (_, h) = area.dim_in_pixel();
    let x0 = style.px(0.4) as i32;
    let x1 = x0 + style.px(1.6) as i32;
    let top = style.px(1.6) as i32;
    let max_rows = ((h as i32 - top) / row).max(1) as usize;
    let shown = if entries.len() > max_rows {
        max_rows - 1
    } else {
        entries.len()
    };
    for (k, e) in entries.iter().take(shown).enumerate() {
        let y = top + k as i32 * row;
        let stroke = e.colour.stroke_width(e.line_px);
        if e.dashed {
            let mid = (x0 + x1) / 2;
            let gap = style.px(0.12) as i32;
            area.draw(&PathElement::new(vec![(x0, y), (mid - gap, y)], stroke))
                .map_err(draw_err)?;
            area.draw(&PathElement::new(vec![(mid + gap, y), (x1, y)], stroke))
                .map_err(draw_err)?;
        } else {
            area.draw(&PathElement::new(vec![(x0, y), (x1, y)], stroke))
                .map_err(draw_err)?;
        }
        if e.dot {
            area.draw(&Circle::new(
                ((x0 + x1) / 2, y),
                style.px(0.22),
                e.colour.filled(),
            ))
            .map_err(draw_err)?;
        }
        area.draw(&Text::new(
            e.label.clone(),
            (x1 + style.px(0.4) as i32, y),
            font.pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(draw_err)?;
    }
    if shown < entries.len() {
        let y = top + shown as i32 * row;
        area.draw(&Text::new(
            format!("+{} more", entries.len() - shown),
            (x0, y),
            font.pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(draw_err)?;
    }
    Ok(())
}

/// Draws `text` at absolute backend pixel `abs` (as returned by
/// `ChartContext::backend_coord`) inside the chart's plotting area.
pub(crate) fn chart_text(
    chart: &Chart<'_, '_>,
    text: &str,
    abs: (i32, i32),
    font: TextStyle<'_>,
) -> Result<()> {
    let area = chart.plotting_area().strip_coord_spec();
    let base = area.get_base_pixel();
    area.draw(&Text::new(
        text.to_string(),
        (abs.0 - base.0, abs.1 - base.1),
        font,
    ))
    .map_err(draw_err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_by_two_downsample_equals_the_generic_mean() {
        let (w, h) = (38u32, 22u32);
        // A level per 2 x 2 block, and inside each block the pixels a few steps apart (every
        // remainder of the rounded mean), in every channel.
        let rgb: Vec<u8> = (0..w * h * 3)
            .map(|i| {
                let (p, c) = (i / 3, i % 3);
                let (x, y) = (p % w, p / w);
                let level = ((x / 2) * 53 + (y / 2) * 97 + c * 31) % 250;
                (level + (x % 2) * (1 + x % 3) + (y % 2) * 2) as u8
            })
            .collect();
        let (fast, ow, oh) = downsample(&rgb, w, h, 2);
        assert_eq!((ow, oh), (19, 11));
        assert_eq!(fast, downsample_any(&rgb, w, 2, ow, oh));
        let (lo, hi) = (fast.iter().min(), fast.iter().max());
        assert!(
            lo < Some(&40) && hi > Some(&215),
            "a test image of some contrast"
        );
    }
}
