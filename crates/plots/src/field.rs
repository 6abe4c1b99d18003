//! Fig. 1 backdrop: a scalar wake field (e.g. upwash w or roll tendency m
//! of the leader) as a diverging heat map with a colour bar.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::draw::{chart_text, mesh, render_png, tick_fmt, write_file, Area, Layout};
use crate::error::{draw_err, PlotError, Result};
use crate::style::PlotStyle;

/// A scalar field sampled on a rectilinear grid, in the frame of the agent
/// that creates it (the leader sits at the origin).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FieldGrid {
    /// Cell-centre x coordinates, m, strictly increasing (>= 2). In the
    /// leader's body frame x is streamwise (forward positive).
    pub xs: Vec<f64>,
    /// Cell-centre y coordinates, m, strictly increasing (>= 2); spanwise,
    /// left of the leader positive (REP-103).
    pub ys: Vec<f64>,
    /// Row-major values: `values[j * xs.len() + i]` is the value at
    /// `(xs[i], ys[j])`. Non-finite cells are drawn grey.
    pub values: Vec<f64>,
    /// Colour-bar label including units, e.g. "upwash w (m²/s)".
    pub label: String,
    /// Colour limit L: the map spans -L (blue) .. 0 (white) .. +L (red).
    /// `None` uses the 99th percentile of |value| so the singular peaks at
    /// the wing tips do not wash out the rest of the wake.
    pub limit: Option<f64>,
    /// Extra labelled markers, m, same frame (e.g. the follower).
    pub markers: Vec<Marker>,
}

/// A labelled point drawn on the field map.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Marker {
    /// Text next to the point.
    pub label: String,
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
}

/// NaN cells.
const MISSING: RGBColor = RGBColor(190, 190, 190);

/// ColorBrewer RdBu (11 classes), blue = negative (downwash) to red = positive.
const DIVERGING: [(u8, u8, u8); 11] = [
    (0x05, 0x30, 0x61),
    (0x21, 0x66, 0xac),
    (0x43, 0x93, 0xc3),
    (0x92, 0xc5, 0xde),
    (0xd1, 0xe5, 0xf0),
    (0xf7, 0xf7, 0xf7),
    (0xfd, 0xdb, 0xc7),
    (0xf4, 0xa5, 0x82),
    (0xd6, 0x60, 0x4d),
    (0xb2, 0x18, 0x2b),
    (0x67, 0x00, 0x1f),
];

/// Colour of `v` on the diverging map with limit `lim` (> 0); saturates
/// outside ±lim, grey for non-finite values.
fn colour_of(v: f64, lim: f64) -> RGBColor {
    if !v.is_finite() {
        return MISSING;
    }
    let s = ((v / lim).clamp(-1.0, 1.0) + 1.0) / 2.0 * (DIVERGING.len() - 1) as f64;
    let k = (s.floor() as usize).min(DIVERGING.len() - 2);
    let f = s - k as f64;
    let (a, b) = (DIVERGING[k], DIVERGING[k + 1]);
    let mix = |p: u8, q: u8| (f64::from(p) + f * (f64::from(q) - f64::from(p))).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Cell edges from strictly increasing centres (midpoints, ends mirrored).
fn edges(c: &[f64]) -> Vec<f64> {
    let n = c.len();
    let mut e = Vec::with_capacity(n + 1);
    e.push(c[0] - (c[1] - c[0]) / 2.0);
    e.extend(c.windows(2).map(|w| (w[0] + w[1]) / 2.0));
    e.push(c[n - 1] + (c[n - 1] - c[n - 2]) / 2.0);
    e
}

impl FieldGrid {
    fn validate(&self) -> Result<f64> {
        for (name, v) in [("xs", &self.xs), ("ys", &self.ys)] {
            if v.len() < 2 {
                return Err(PlotError::InvalidInput(format!(
                    "field grid {name} needs >= 2 cell centres, got {}",
                    v.len()
                )));
            }
            if !v.iter().all(|x| x.is_finite()) || v.windows(2).any(|w| w[1] <= w[0]) {
                return Err(PlotError::InvalidInput(format!(
                    "field grid {name} must be finite and strictly increasing"
                )));
            }
        }
        let n = self.xs.len() * self.ys.len();
        if self.values.len() != n {
            return Err(PlotError::LengthMismatch {
                what: "field grid values vs xs.len() * ys.len()".into(),
                expected: n,
                got: self.values.len(),
            });
        }
        let mut mags: Vec<f64> = self
            .values
            .iter()
            .filter(|v| v.is_finite())
            .map(|v| v.abs())
            .collect();
        if mags.is_empty() {
            return Err(PlotError::NoFiniteData {
                what: "field grid values".into(),
            });
        }
        let lim = match self.limit {
            Some(l) if l.is_finite() && l > 0.0 => l,
            Some(l) => {
                return Err(PlotError::InvalidInput(format!(
                    "field colour limit {l} must be > 0"
                )))
            }
            None => {
                mags.sort_by(f64::total_cmp);
                let k = ((mags.len() - 1) as f64 * 0.99).round() as usize;
                mags[k]
            }
        };
        // An all-zero field still gets a valid (symmetric) colour bar.
        Ok(if lim > 0.0 { lim } else { 1.0 })
    }
}

/// Renders [`plot_field_map`] to PNG bytes.
pub fn render_field_map(field: &FieldGrid, style: &PlotStyle) -> Result<Vec<u8>> {
    let lim = field.validate()?;
    render_png(style, |area, style| draw_field(area, field, lim, style))
}

/// Heat map of `field` with a diverging colour map centred on zero
/// (blue < 0 < red), a colour bar labelled `field.label`, the leader as a
/// black arrowhead at the origin pointing along +x, and `field.markers`.
/// Axes in metres. Writes a PNG.
pub fn plot_field_map(path: impl AsRef<Path>, field: &FieldGrid, style: &PlotStyle) -> Result<()> {
    write_file(path.as_ref(), &render_field_map(field, style)?)
}

fn draw_field(area: &Area<'_>, g: &FieldGrid, lim: f64, style: &PlotStyle) -> Result<()> {
    let (w, _) = area.dim_in_pixel();
    let bar_w = style.px(7.2).min(w / 3);
    let (map_area, bar_area) = area.split_horizontally(w - bar_w);
    let ex = edges(&g.xs);
    let ey = edges(&g.ys);
    let layout = Layout::new(style);
    let xr = ex[0]..ex[ex.len() - 1];
    let yr = ey[0]..ey[ey.len() - 1];
    let mut chart = layout
        .builder(&map_area)
        .build_cartesian_2d(xr, yr)
        .map_err(draw_err)?;
    let nx = g.xs.len();
    chart
        .draw_series((0..g.ys.len()).flat_map(|j| {
            let (ex, ey) = (&ex, &ey);
            (0..nx).map(move |i| {
                Rectangle::new(
                    [(ex[i], ey[j]), (ex[i + 1], ey[j + 1])],
                    colour_of(g.values[j * nx + i], lim).filled(),
                )
            })
        }))
        .map_err(draw_err)?;
    // Grid on top of the map, faint so it does not fight the colours.
    let (fx, fy) = (tick_fmt(&chart.x_range()), tick_fmt(&chart.y_range()));
    mesh(
        &mut chart,
        style,
        "x, streamwise (m)",
        "y, spanwise (m)",
        (&fx, &fy),
    )
    .light_line_style(TRANSPARENT)
    .bold_line_style(BLACK.mix(0.12))
    .draw()
    .map_err(draw_err)?;

    let s = style.px(0.55) as i32;
    let arrow = |fill: RGBColor| {
        Polygon::new(
            vec![(s, 0), (-s, -(s * 2) / 3), (-s / 2, 0), (-s, (s * 2) / 3)],
            fill.filled(),
        )
    };
    let outline = style.thin() as i32;
    chart
        .draw_series(std::iter::once(
            EmptyElement::at((0.0, 0.0))
                + Polygon::new(
                    vec![
                        (s + 2 * outline, 0),
                        (-s - outline, -(s * 2) / 3 - outline),
                        (-s / 2, 0),
                        (-s - outline, (s * 2) / 3 + outline),
                    ],
                    WHITE.filled(),
                )
                + arrow(BLACK),
        ))
        .map_err(draw_err)?;
    let label_font = style.small_font().pos(Pos::new(HPos::Left, VPos::Bottom));
    let leader = chart.backend_coord(&(0.0, 0.0));
    chart_text(
        &chart,
        "leader",
        (leader.0 + s, leader.1 - s),
        label_font.clone(),
    )?;
    for m in g
        .markers
        .iter()
        .filter(|m| m.x.is_finite() && m.y.is_finite())
    {
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((m.x, m.y))
                    + Circle::new((0, 0), style.px(0.3) + style.thin(), WHITE.filled())
                    + Circle::new((0, 0), style.px(0.3), BLACK.filled()),
            ))
            .map_err(draw_err)?;
        let p = chart.backend_coord(&(m.x, m.y));
        chart_text(&chart, &m.label, (p.0 + s, p.1 - s), label_font.clone())?;
    }

    draw_colour_bar(&bar_area, &layout, g, lim, style)
}

fn draw_colour_bar(
    area: &Area<'_>,
    main: &Layout,
    g: &FieldGrid,
    lim: f64,
    style: &PlotStyle,
) -> Result<()> {
    // Same top/bottom insets as the map so the bar spans its plotting height.
    let mut b = ChartBuilder::on(area);
    b.margin_top(main.margin)
        .margin_bottom(main.margin + main.x_label)
        .margin_left(style.px(0.6))
        .margin_right(main.margin)
        .right_y_label_area_size(style.px(5.4));
    let mut bar = b
        .build_cartesian_2d(0.0..1.0, -lim..lim)
        .map_err(draw_err)?;
    let steps = 256;
    bar.draw_series((0..steps).map(|k| {
        let v0 = -lim + 2.0 * lim * k as f64 / steps as f64;
        let v1 = -lim + 2.0 * lim * (k + 1) as f64 / steps as f64;
        Rectangle::new(
            [(0.0, v0), (1.0, v1)],
            colour_of((v0 + v1) / 2.0, lim).filled(),
        )
    }))
    .map_err(draw_err)?;
    let fy = tick_fmt(&(-lim..lim));
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_label_formatter(&fy)
        .axis_style(BLACK.stroke_width(style.thin()))
        .label_style(style.tick_font())
        .axis_desc_style(style.label_font())
        .set_all_tick_mark_size(style.px(0.25))
        .y_labels(7)
        .y_desc(g.label.as_str())
        .draw()
        .map_err(draw_err)?;
    bar.draw_series(std::iter::once(Rectangle::new(
        [(0.0, -lim), (1.0, lim)],
        BLACK.stroke_width(style.thin()),
    )))
    .map_err(draw_err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_map_is_white_at_zero_and_saturates_beyond_limit() {
        assert_eq!(colour_of(0.0, 1.0), RGBColor(0xf7, 0xf7, 0xf7));
        assert_eq!(colour_of(5.0, 1.0), RGBColor(0x67, 0x00, 0x1f));
        assert_eq!(colour_of(-5.0, 1.0), RGBColor(0x05, 0x30, 0x61));
        assert_eq!(colour_of(f64::NAN, 1.0), MISSING);
    }

    #[test]
    fn edges_bracket_centres() {
        assert_eq!(edges(&[0.0, 1.0, 3.0]), vec![-0.5, 0.5, 2.0, 4.0]);
    }
}
