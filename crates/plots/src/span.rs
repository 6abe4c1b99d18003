//! Figs. 2 and 3: the spanwise upwash f(y) and its span integrals w, m.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::draw::{
    chart_text, finite_range, hline, include, mesh, padded, polyline, render_png, segments,
    tick_fmt, vline, write_file, Area, Chart, Layout,
};
use crate::error::{draw_err, PlotError, Result};
use crate::style::PlotStyle;

/// Colour of f and w (left axes).
const LEFT: RGBColor = RGBColor(0x1f, 0x77, 0xb4);
/// Colour of m (right axis).
const RIGHT: RGBColor = RGBColor(0xd6, 0x27, 0x28);
/// Zero line.
const ZERO: RGBColor = RGBColor(170, 170, 170);

/// Input of [`plot_span_profile`], sampled on a common spanwise grid.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SpanProfile {
    /// Relative spanwise position y / b (dimensionless; b = half-span, m).
    pub y_over_b: Vec<f64>,
    /// Upwash velocity f(y) = u(y - b) - u(y + b), m/s (positive up).
    pub f: Vec<f64>,
    /// Span-integrated upwash w(y) = ∫_{y-b}^{y+b} f dξ, m²/s (at g(x) = 1).
    pub w: Vec<f64>,
    /// Tendency to roll m(y) = ∫_{y-b}^{y+b} (ξ - y) f dξ, m³/s (at g(x) = 1).
    pub m: Vec<f64>,
}

impl SpanProfile {
    fn validate(&self) -> Result<()> {
        if self.y_over_b.is_empty() {
            return Err(PlotError::Empty {
                what: "span profile y_over_b".into(),
            });
        }
        for (name, v) in [("f", &self.f), ("w", &self.w), ("m", &self.m)] {
            if v.len() != self.y_over_b.len() {
                return Err(PlotError::LengthMismatch {
                    what: format!("span profile {name} vs y_over_b"),
                    expected: self.y_over_b.len(),
                    got: v.len(),
                });
            }
        }
        Ok(())
    }
}

/// Renders [`plot_span_profile`] to PNG bytes.
pub fn render_span_profile(p: &SpanProfile, style: &PlotStyle) -> Result<Vec<u8>> {
    p.validate()?;
    let range_of = |name: &str, v: &[f64]| {
        finite_range(
            p.y_over_b
                .iter()
                .zip(v)
                .filter(|(y, _)| y.is_finite())
                .map(|(_, v)| *v),
        )
        .ok_or_else(|| PlotError::NoFiniteData {
            what: format!("span profile {name}"),
        })
    };
    let yr = finite_range(p.y_over_b.iter().copied()).ok_or_else(|| PlotError::NoFiniteData {
        what: "span profile y_over_b".into(),
    })?;
    let fr = range_of("f", &p.f)?;
    let wr = range_of("w", &p.w)?;
    let mr = range_of("m", &p.m)?;
    render_png(style, |area, style| {
        let (top, bottom) = area.split_vertically(area.dim_in_pixel().1 / 2);
        draw_f(&top, style, p, yr, fr)?;
        draw_wm(&bottom, style, p, yr, wr, mr)
    })
}

/// Two stacked panels sharing the spanwise axis y/b: (a) upwash velocity
/// f(y) (paper Fig. 2); (b) span-integrated upwash w (left axis) and tendency
/// to roll m (right axis) (paper Fig. 3). Dashed verticals mark y = ±b (the
/// wing tips) and y = ±√2 b. Writes a PNG.
pub fn plot_span_profile(path: impl AsRef<Path>, p: &SpanProfile, style: &PlotStyle) -> Result<()> {
    write_file(path.as_ref(), &render_span_profile(p, style)?)
}

/// Both panels reserve the right axis width so their x axes line up; only
/// the lower one (m) draws labels there.
fn layout(style: &PlotStyle, right_axis: bool) -> Layout {
    let mut l = Layout::new(style);
    if right_axis {
        l.right_label = style.px(4.4);
    } else {
        l.right_blank = style.px(4.4);
    }
    l
}

/// Marks y = ±b and ±√2 b, labelled along the top edge.
fn span_marks(chart: &mut Chart<'_, '_>, style: &PlotStyle, labels: bool) -> Result<()> {
    let r2 = std::f64::consts::SQRT_2;
    let xr = chart.x_range();
    let top = chart.y_range().end;
    for (x, label) in [
        (-r2, "\u{2212}√2b"),
        (-1.0, "\u{2212}b"),
        (1.0, "b"),
        (r2, "√2b"),
    ] {
        if !(xr.start..=xr.end).contains(&x) {
            continue;
        }
        let colour = if label.contains('√') {
            RGBColor(150, 150, 150)
        } else {
            RGBColor(60, 60, 60)
        };
        vline(chart, style, x, colour)?;
        if labels {
            let at = chart.backend_coord(&(x, top));
            chart_text(
                chart,
                label,
                (at.0 + style.px(0.15) as i32, at.1 + style.px(0.2) as i32),
                style
                    .small_font()
                    .color(&colour)
                    .pos(Pos::new(HPos::Left, VPos::Top)),
            )?;
        }
    }
    Ok(())
}

fn draw_f(
    area: &Area<'_>,
    style: &PlotStyle,
    p: &SpanProfile,
    yr: (f64, f64),
    fr: (f64, f64),
) -> Result<()> {
    let l = layout(style, false);
    let x = padded("y/b", yr, 0.0)?;
    let y = padded("f", include(fr, 0.0), 0.1)?;
    let mut chart = l.builder(area).build_cartesian_2d(x, y).map_err(draw_err)?;
    let (fx, fy) = (tick_fmt(&chart.x_range()), tick_fmt(&chart.y_range()));
    mesh(
        &mut chart,
        style,
        "spanwise position y/b (-)",
        "upwash velocity f (m/s)",
        (&fx, &fy),
    )
    .draw()
    .map_err(draw_err)?;
    hline(&mut chart, style, 0.0, ZERO)?;
    span_marks(&mut chart, style, true)?;
    for seg in segments(p.y_over_b.iter().copied().zip(p.f.iter().copied())) {
        polyline(&mut chart, &seg, LEFT, style.line_px)?;
    }
    Ok(())
}

fn draw_wm(
    area: &Area<'_>,
    style: &PlotStyle,
    p: &SpanProfile,
    yr: (f64, f64),
    wr: (f64, f64),
    mr: (f64, f64),
) -> Result<()> {
    let l = layout(style, true);
    let x = padded("y/b", yr, 0.0)?;
    let y = padded("w", include(wr, 0.0), 0.1)?;
    let y2 = padded("m", include(mr, 0.0), 0.1)?;
    let y2_range = y2.clone();
    let mut chart = l
        .builder(area)
        .build_cartesian_2d(x.clone(), y)
        .map_err(draw_err)?
        .set_secondary_coord(x, y2);
    let (fx, fy) = (tick_fmt(&chart.x_range()), tick_fmt(&chart.y_range()));
    let fy2 = tick_fmt(&y2_range);
    mesh(
        &mut chart,
        style,
        "spanwise position y/b (-)",
        "upwash w (m²/s), solid",
        (&fx, &fy),
    )
    .y_label_style(style.tick_font().color(&LEFT))
    .draw()
    .map_err(draw_err)?;
    chart
        .configure_secondary_axes()
        .axis_style(BLACK.stroke_width(style.thin()))
        .y_label_formatter(&fy2)
        .label_style(style.tick_font().color(&RIGHT))
        .axis_desc_style(style.label_font().color(&RIGHT))
        .set_all_tick_mark_size(style.px(0.25))
        .y_labels(7)
        .y_desc("roll tendency m (m³/s), dashed")
        .draw()
        .map_err(draw_err)?;
    {
        // Secondary chart derefs to the primary one for plain drawing.
        let primary: &mut Chart<'_, '_> = &mut chart;
        hline(primary, style, 0.0, ZERO)?;
        span_marks(primary, style, false)?;
    }
    let lw = style.line_px;
    for seg in segments(p.y_over_b.iter().copied().zip(p.w.iter().copied())) {
        polyline(&mut chart, &seg, LEFT, lw)?;
    }
    for seg in segments(p.y_over_b.iter().copied().zip(p.m.iter().copied())) {
        chart
            .draw_secondary_series(DashedLineSeries::new(
                seg,
                style.px(0.45),
                style.px(0.22),
                RIGHT.stroke_width(lw),
            ))
            .map_err(draw_err)?;
    }
    Ok(())
}
