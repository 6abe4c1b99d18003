//! Time series: per-agent cost (Fig. 4) and speeds.

use std::path::Path;

use plotters::prelude::*;

use crate::draw::{
    draw_legend, finite_range, hline, include, legend_width, mesh, padded, polyline, render_png,
    segments, tick_fmt, write_file, Area, Layout, LegendEntry,
};
use crate::error::{draw_err, PlotError, Result};
use crate::style::{agent_colour, PlotStyle};

/// Input of [`plot_costs`]: the anseroid cost E of each agent over time.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CostSeries {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// (agent id, cost E at each `t`), dimensionless; E = 0 is flight in
    /// isolation, E < 0 means the agent gains from the wake of others.
    pub agents: Vec<(String, Vec<f64>)>,
}

/// Input of [`plot_speeds`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SpeedSeries {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// Flock speed at each `t`, m/s (e.g. speed of the centroid); empty = none.
    pub flock: Vec<f64>,
    /// (agent id, airspeed at each `t`), m/s.
    pub agents: Vec<(String, Vec<f64>)>,
    /// Horizontal reference lines (label, speed in m/s), e.g. v_min, v_max, v*.
    pub references: Vec<(String, f64)>,
}

fn check_parallel(what: &str, t: &[f64], series: &[(String, Vec<f64>)]) -> Result<()> {
    if t.is_empty() {
        return Err(PlotError::Empty {
            what: format!("{what}.t"),
        });
    }
    for (id, v) in series {
        if v.len() != t.len() {
            return Err(PlotError::LengthMismatch {
                what: format!("{what} '{id}' vs t"),
                expected: t.len(),
                got: v.len(),
            });
        }
    }
    Ok(())
}

/// Finite (t, v) range over all series, or NoFiniteData.
fn xy_range<'a>(
    what: &str,
    t: &[f64],
    series: impl Iterator<Item = &'a [f64]>,
) -> Result<((f64, f64), (f64, f64))> {
    let mut tr: Option<(f64, f64)> = None;
    let mut vr: Option<(f64, f64)> = None;
    for v in series {
        let pts = t
            .iter()
            .zip(v)
            .filter(|(a, b)| a.is_finite() && b.is_finite());
        if let Some(r) = finite_range(pts.clone().map(|(a, _)| *a)) {
            tr = Some(tr.map_or(r, |q| (q.0.min(r.0), q.1.max(r.1))));
        }
        if let Some(r) = finite_range(pts.map(|(_, b)| *b)) {
            vr = Some(vr.map_or(r, |q| (q.0.min(r.0), q.1.max(r.1))));
        }
    }
    match (tr, vr) {
        (Some(a), Some(b)) => Ok((a, b)),
        _ => Err(PlotError::NoFiniteData { what: what.into() }),
    }
}

/// Renders [`plot_costs`] to PNG bytes.
pub fn render_costs(costs: &CostSeries, style: &PlotStyle) -> Result<Vec<u8>> {
    if costs.agents.is_empty() {
        return Err(PlotError::Empty {
            what: "costs.agents".into(),
        });
    }
    check_parallel("costs", &costs.t, &costs.agents)?;
    let (tr, vr) = xy_range(
        "costs",
        &costs.t,
        costs.agents.iter().map(|(_, v)| v.as_slice()),
    )?;
    render_png(style, |area, style| {
        let mut entries = entries_from(&costs.agents, style);
        entries.push(LegendEntry {
            label: "isolated (E = 0)".into(),
            colour: BLACK,
            line_px: style.thin(),
            dot: false,
            dashed: true,
        });
        let vr = include(vr, 0.0);
        let n = costs.agents.len();
        draw_time_chart(
            area,
            style,
            &costs.t,
            &costs.agents,
            &entries[..n],
            &entries,
            tr,
            vr,
            "cost to flock E (m²/s)",
            |chart| {
                // Zero = flying in isolation, the reference of the paper's Fig. 4.
                hline(chart, style, 0.0, BLACK)
            },
        )
    })
}

/// Fig. 4 style: cost E of each agent over time with the E = 0 line
/// (= flying in isolation). x: time (s); y: cost (dimensionless). Writes a PNG.
pub fn plot_costs(path: impl AsRef<Path>, costs: &CostSeries, style: &PlotStyle) -> Result<()> {
    write_file(path.as_ref(), &render_costs(costs, style)?)
}

/// Renders [`plot_speeds`] to PNG bytes.
pub fn render_speeds(speeds: &SpeedSeries, style: &PlotStyle) -> Result<Vec<u8>> {
    if speeds.agents.is_empty() && speeds.flock.is_empty() {
        return Err(PlotError::Empty {
            what: "speeds (no flock or agent series)".into(),
        });
    }
    let mut all: Vec<(String, Vec<f64>)> = Vec::new();
    if !speeds.flock.is_empty() {
        all.push(("flock".into(), speeds.flock.clone()));
    }
    all.extend(speeds.agents.iter().cloned());
    check_parallel("speeds", &speeds.t, &all)?;
    let (tr, mut vr) = xy_range("speeds", &speeds.t, all.iter().map(|(_, v)| v.as_slice()))?;
    for (name, v) in &speeds.references {
        if !v.is_finite() {
            return Err(PlotError::InvalidInput(format!(
                "speed reference '{name}' is {v}"
            )));
        }
        vr = include(vr, *v);
    }
    let has_flock = !speeds.flock.is_empty();
    render_png(style, |area, style| {
        let mut entries = Vec::new();
        if has_flock {
            entries.push(LegendEntry {
                label: "flock".into(),
                colour: BLACK,
                line_px: style.line_px * 5 / 3,
                dot: false,
                dashed: false,
            });
        }
        entries.extend(entries_from(&speeds.agents, style));
        let n = entries.len();
        for (k, (name, _)) in speeds.references.iter().enumerate() {
            entries.push(LegendEntry {
                label: name.clone(),
                colour: REFERENCE[k % REFERENCE.len()],
                line_px: style.thin(),
                dot: false,
                dashed: true,
            });
        }
        draw_time_chart(
            area,
            style,
            &speeds.t,
            &all,
            &entries[..n],
            &entries,
            tr,
            vr,
            "speed (m/s)",
            |chart| {
                for (k, (_, v)) in speeds.references.iter().enumerate() {
                    hline(chart, style, *v, REFERENCE[k % REFERENCE.len()])?;
                }
                Ok(())
            },
        )
    })
}

/// Dash colours of reference speeds (neutral, distinct from agent colours).
const REFERENCE: [RGBColor; 3] = [
    RGBColor(40, 40, 40),
    RGBColor(140, 140, 140),
    RGBColor(150, 110, 60),
];

/// Flock speed (thick black) and per-agent speeds (thin, agent colours)
/// over time, with optional dashed reference speeds. x: time (s);
/// y: speed (m/s). Writes a PNG.
pub fn plot_speeds(path: impl AsRef<Path>, speeds: &SpeedSeries, style: &PlotStyle) -> Result<()> {
    write_file(path.as_ref(), &render_speeds(speeds, style)?)
}

fn entries_from(series: &[(String, Vec<f64>)], style: &PlotStyle) -> Vec<LegendEntry> {
    series
        .iter()
        .enumerate()
        .map(|(i, (id, _))| LegendEntry {
            label: id.clone(),
            colour: agent_colour(i),
            line_px: style.line_px,
            dot: false,
            dashed: false,
        })
        .collect()
}

/// Time on x, `series` drawn as `series_style` (same order), `legend` on
/// the right; `extra` draws reference lines on top of the grid.
#[allow(clippy::too_many_arguments)]
fn draw_time_chart(
    area: &Area<'_>,
    style: &PlotStyle,
    t: &[f64],
    series: &[(String, Vec<f64>)],
    series_style: &[LegendEntry],
    legend: &[LegendEntry],
    tr: (f64, f64),
    vr: (f64, f64),
    y_desc: &str,
    extra: impl FnOnce(&mut crate::draw::Chart<'_, '_>) -> Result<()>,
) -> Result<()> {
    let (w, _) = area.dim_in_pixel();
    let lw = legend_width(style, legend).min(w / 3);
    let (plot_area, legend_area) = area.split_horizontally(w - lw);
    let layout = Layout::new(style);
    let x = padded("time", tr, 0.0)?;
    let y = padded("values", vr, 0.08)?;
    let mut chart = layout
        .builder(&plot_area)
        .build_cartesian_2d(x, y)
        .map_err(draw_err)?;
    let (fx, fy) = (tick_fmt(&chart.x_range()), tick_fmt(&chart.y_range()));
    mesh(&mut chart, style, "time t (s)", y_desc, (&fx, &fy))
        .draw()
        .map_err(draw_err)?;
    extra(&mut chart)?;
    for ((_, v), e) in series.iter().zip(series_style) {
        for seg in segments(t.iter().copied().zip(v.iter().copied())) {
            polyline(&mut chart, &seg, e.colour, e.line_px)?;
        }
    }
    draw_legend(&legend_area, style, legend)
}
