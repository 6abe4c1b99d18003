//! A labelled heat map: a value per cell of a (column, row) table, each cell annotated with
//! its own text. For parameter maps and per-agent tables (the future-work studies).

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::draw::{chart_text, render_png, write_file, Area, Layout};
use crate::error::{draw_err, PlotError, Result};
use crate::style::PlotStyle;

/// Input of [`plot_heatmap`]: `values[row * columns.len() + col]`, drawn on a sequential
/// colour scale from `range.0` (white) to `range.1` (dark red); non-finite cells are grey.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Heatmap {
    /// Column labels, left to right (>= 1).
    pub columns: Vec<String>,
    /// Row labels, bottom to top (>= 1).
    pub rows: Vec<String>,
    /// Row-major values, `rows.len() * columns.len()` of them.
    pub values: Vec<f64>,
    /// Text written in each cell (same layout as `values`); empty for none.
    pub cell_text: Vec<String>,
    /// Axis titles, with units.
    pub x_label: String,
    pub y_label: String,
    /// Colour-scale ends (finite, low < high).
    pub range: (f64, f64),
}

/// Sequential scale, ColorBrewer Reds (9 classes).
const SEQUENTIAL: [(u8, u8, u8); 9] = [
    (0xff, 0xf5, 0xf0),
    (0xfe, 0xe0, 0xd2),
    (0xfc, 0xbb, 0xa1),
    (0xfc, 0x92, 0x72),
    (0xfb, 0x6a, 0x4a),
    (0xef, 0x3b, 0x2c),
    (0xcb, 0x18, 0x1d),
    (0xa5, 0x0f, 0x15),
    (0x67, 0x00, 0x0d),
];

const MISSING: RGBColor = RGBColor(190, 190, 190);

fn colour_of(v: f64, (lo, hi): (f64, f64)) -> RGBColor {
    if !v.is_finite() {
        return MISSING;
    }
    let s = ((v - lo) / (hi - lo)).clamp(0.0, 1.0) * (SEQUENTIAL.len() - 1) as f64;
    let k = (s.floor() as usize).min(SEQUENTIAL.len() - 2);
    let f = s - k as f64;
    let (a, b) = (SEQUENTIAL[k], SEQUENTIAL[k + 1]);
    let mix = |p: u8, q: u8| (f64::from(p) + f * (f64::from(q) - f64::from(p))).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

impl Heatmap {
    fn validate(&self) -> Result<()> {
        if self.columns.is_empty() || self.rows.is_empty() {
            return Err(PlotError::Empty {
                what: "heatmap columns or rows".into(),
            });
        }
        let n = self.columns.len() * self.rows.len();
        if self.values.len() != n {
            return Err(PlotError::LengthMismatch {
                what: "heatmap values vs rows × columns".into(),
                expected: n,
                got: self.values.len(),
            });
        }
        if !self.cell_text.is_empty() && self.cell_text.len() != n {
            return Err(PlotError::LengthMismatch {
                what: "heatmap cell_text vs rows × columns".into(),
                expected: n,
                got: self.cell_text.len(),
            });
        }
        let (lo, hi) = self.range;
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(PlotError::InvalidInput(format!(
                "heatmap range ({lo}, {hi}) must be finite with low < high"
            )));
        }
        Ok(())
    }
}

/// Renders [`plot_heatmap`] to PNG bytes.
pub fn render_heatmap(map: &Heatmap, style: &PlotStyle) -> Result<Vec<u8>> {
    map.validate()?;
    render_png(style, |area, style| draw_heatmap(area, map, style))
}

/// A table of coloured cells with the column labels under the x axis, the row labels
/// beside the y axis and each cell's text in it. Writes a PNG.
pub fn plot_heatmap(path: impl AsRef<Path>, map: &Heatmap, style: &PlotStyle) -> Result<()> {
    write_file(path.as_ref(), &render_heatmap(map, style)?)
}

fn draw_heatmap(area: &Area<'_>, m: &Heatmap, style: &PlotStyle) -> Result<()> {
    let (nx, ny) = (m.columns.len(), m.rows.len());
    let mut layout = Layout::new(style);
    // Row labels are words, not numbers: room for the longest.
    let longest = m.rows.iter().map(|r| r.chars().count()).max().unwrap_or(1) as f64;
    layout.y_label = layout.y_label.max(style.px(1.6 + 0.55 * longest));
    let mut chart = layout
        .builder(area)
        .build_cartesian_2d(0.0..nx as f64, 0.0..ny as f64)
        .map_err(draw_err)?;
    chart
        .draw_series((0..ny).flat_map(|j| {
            (0..nx).map(move |i| {
                Rectangle::new(
                    [(i as f64, j as f64), (i as f64 + 1.0, j as f64 + 1.0)],
                    colour_of(m.values[j * nx + i], m.range).filled(),
                )
            })
        }))
        .map_err(draw_err)?;
    let col = |v: &f64| {
        let k = v.floor();
        if (v - k - 0.5).abs() < 1e-6 && k >= 0.0 {
            m.columns.get(k as usize).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    };
    let row = |v: &f64| {
        let k = v.floor();
        if (v - k - 0.5).abs() < 1e-6 && k >= 0.0 {
            m.rows.get(k as usize).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    };
    let mut mesh = chart.configure_mesh();
    mesh.disable_mesh()
        .x_label_formatter(&col)
        .y_label_formatter(&row)
        .axis_style(BLACK.stroke_width(style.thin()))
        .label_style(style.tick_font())
        .axis_desc_style(style.label_font())
        .set_all_tick_mark_size(style.px(0.25))
        .x_desc(m.x_label.as_str())
        .y_desc(m.y_label.as_str());
    // plotters places ticks itself; labels are printed only where they fall on a centre,
    // so ask for a fine grid of them.
    mesh.x_labels(nx * 2 + 1).y_labels(ny * 2 + 1);
    mesh.draw().map_err(draw_err)?;
    let font = style.small_font().pos(Pos::new(HPos::Center, VPos::Center));
    if !m.cell_text.is_empty() {
        for j in 0..ny {
            for i in 0..nx {
                let text = &m.cell_text[j * nx + i];
                if text.is_empty() {
                    continue;
                }
                let p = chart.backend_coord(&(i as f64 + 0.5, j as f64 + 0.5));
                // White on the darkest third of the scale, where black would vanish.
                let v = m.values[j * nx + i];
                let dark = v.is_finite() && (v - m.range.0) / (m.range.1 - m.range.0) > 0.67;
                let f = if dark {
                    font.clone().color(&WHITE)
                } else {
                    font.clone()
                };
                chart_text(&chart, text, p, f)?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sequential_scale_runs_from_white_to_dark_and_greys_missing_cells() {
        assert_eq!(colour_of(0.0, (0.0, 1.0)), RGBColor(0xff, 0xf5, 0xf0));
        assert_eq!(colour_of(2.0, (0.0, 1.0)), RGBColor(0x67, 0x00, 0x0d));
        assert_eq!(colour_of(f64::NAN, (0.0, 1.0)), MISSING);
    }

    #[test]
    fn heatmap_with_wrong_cell_count_is_an_error_not_a_panic() {
        let m = Heatmap {
            columns: vec!["a".into(), "b".into()],
            rows: vec!["r".into()],
            values: vec![1.0],
            range: (0.0, 1.0),
            ..Heatmap::default()
        };
        assert!(matches!(
            render_heatmap(&m, &PlotStyle::default()),
            Err(PlotError::LengthMismatch { .. })
        ));
    }

    #[test]
    fn heatmap_renders_a_png() {
        let m = Heatmap {
            columns: vec!["0.1".into(), "0.2".into()],
            rows: vec!["x".into(), "y".into()],
            values: vec![0.0, 0.5, 1.0, f64::NAN],
            cell_text: vec!["0".into(), "½".into(), "1".into(), String::new()],
            x_label: "b (m)".into(),
            y_label: "case".into(),
            range: (0.0, 1.0),
        };
        let png = render_heatmap(&m, &PlotStyle::default()).expect("renders");
        assert_eq!(png[..8], crate::PNG_SIGNATURE);
    }
}
