//! Fig. 5: agent tracks with the flock outline at several instants.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::draw::{
    chart_text, draw_legend, equal_aspect, finite_range, legend_width, mesh, padded, polyline,
    render_png, segments, tick_fmt, write_file, Area, Layout, LegendEntry,
};
use crate::error::{draw_err, PlotError, Result};
use crate::style::{agent_colour, PlotStyle};

/// Sampled trajectory of one agent in the world frame (ENU).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AgentTrack {
    /// Agent name shown in the legend.
    pub id: String,
    /// Sample times, s. Need not be uniform; used to place snapshot markers.
    pub t: Vec<f64>,
    /// East position, m (world frame).
    pub x: Vec<f64>,
    /// North position, m (world frame).
    pub y: Vec<f64>,
}

/// Input of [`plot_tracks`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tracks {
    /// One entry per agent; colours follow this order.
    pub agents: Vec<AgentTrack>,
    /// Instants, s, at which the flock outline (black polyline through the
    /// agents sorted along the axis lateral to the flock's travel) is drawn.
    /// Non-finite times and agents without data around a time are skipped.
    pub snapshot_times: Vec<f64>,
    /// A box drawn dashed behind the tracks and kept in view, `((x_min, y_min), (x_max, y_max))`
    /// in m: a lab's arena.
    pub outline: Option<((f64, f64), (f64, f64))>,
}

impl Tracks {
    fn validate(&self) -> Result<()> {
        if self.agents.is_empty() {
            return Err(PlotError::Empty {
                what: "tracks.agents".into(),
            });
        }
        let mut any = false;
        for a in &self.agents {
            for (name, len) in [("x", a.x.len()), ("y", a.y.len())] {
                if len != a.t.len() {
                    return Err(PlotError::LengthMismatch {
                        what: format!("track '{}' {name} vs t", a.id),
                        expected: a.t.len(),
                        got: len,
                    });
                }
            }
            any |=
                a.x.iter()
                    .zip(&a.y)
                    .any(|(x, y)| x.is_finite() && y.is_finite());
        }
        if !any {
            return Err(PlotError::NoFiniteData {
                what: "tracks".into(),
            });
        }
        Ok(())
    }
}

/// Position of `a` at time `ts` by linear interpolation between the first
/// pair of consecutive finite samples bracketing it (no extrapolation).
fn position_at(a: &AgentTrack, ts: f64) -> Option<(f64, f64)> {
    let finite = |i: usize| a.t[i].is_finite() && a.x[i].is_finite() && a.y[i].is_finite();
    for i in 0..a.t.len() {
        if !finite(i) {
            continue;
        }
        if a.t[i] == ts {
            return Some((a.x[i], a.y[i]));
        }
        if i + 1 < a.t.len() && finite(i + 1) {
            let (t0, t1) = (a.t[i], a.t[i + 1]);
            if t0 < ts && ts < t1 {
                let s = (ts - t0) / (t1 - t0);
                return Some((
                    a.x[i] + s * (a.x[i + 1] - a.x[i]),
                    a.y[i] + s * (a.y[i + 1] - a.y[i]),
                ));
            }
        }
    }
    None
}

/// Unit vector of the flock's overall travel (first to last centroid);
/// +x if the flock did not move.
fn travel_direction(tr: &Tracks) -> (f64, f64) {
    let centroid = |pick: &dyn Fn(&AgentTrack) -> Option<(f64, f64)>| {
        let pts: Vec<_> = tr.agents.iter().filter_map(pick).collect();
        let n = pts.len().max(1) as f64;
        let (sx, sy) = pts.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
        (sx / n, sy / n)
    };
    let ok = |a: &AgentTrack, i: usize| a.x[i].is_finite() && a.y[i].is_finite();
    let first = centroid(&|a| (0..a.x.len()).find(|&i| ok(a, i)).map(|i| (a.x[i], a.y[i])));
    let last = centroid(&|a| {
        (0..a.x.len())
            .rev()
            .find(|&i| ok(a, i))
            .map(|i| (a.x[i], a.y[i]))
    });
    let (dx, dy) = (last.0 - first.0, last.1 - first.1);
    let n = dx.hypot(dy);
    if n.is_finite() && n > 1e-9 {
        (dx / n, dy / n)
    } else {
        (1.0, 0.0)
    }
}

/// Renders [`plot_tracks`] to PNG bytes.
pub fn render_tracks(tracks: &Tracks, style: &PlotStyle) -> Result<Vec<u8>> {
    tracks.validate()?;
    render_png(style, |area, style| draw_tracks(area, tracks, style))
}

/// Fig. 5 style: one colour per agent (line = track, dots = positions at the
/// snapshot times and at the end), black polylines for the flock shape at
/// each snapshot time, equal aspect ratio, axes in metres (world frame:
/// x east, y north), legend with agent ids on the right. Writes a PNG.
pub fn plot_tracks(path: impl AsRef<Path>, tracks: &Tracks, style: &PlotStyle) -> Result<()> {
    write_file(path.as_ref(), &render_tracks(tracks, style)?)
}

fn draw_tracks(area: &Area<'_>, tr: &Tracks, style: &PlotStyle) -> Result<()> {
    let entries: Vec<LegendEntry> = tr
        .agents
        .iter()
        .enumerate()
        .map(|(i, a)| LegendEntry {
            label: a.id.clone(),
            colour: agent_colour(i),
            line_px: style.line_px,
            dot: true,
            dashed: false,
        })
        .collect();
    let (w, _) = area.dim_in_pixel();
    let lw = legend_width(style, &entries).min(w / 3);
    let (plot_area, legend_area) = area.split_horizontally(w - lw);

    let corners: Vec<(f64, f64)> = tr.outline.iter().flat_map(|&(lo, hi)| [lo, hi]).collect();
    let xs = tr
        .agents
        .iter()
        .flat_map(|a| a.x.iter().copied().zip(a.y.iter().copied()))
        .chain(corners.iter().copied());
    let finite = || xs.clone().filter(|(x, y)| x.is_finite() && y.is_finite());
    let xr = finite_range(finite().map(|(x, _)| x)).ok_or_else(|| PlotError::NoFiniteData {
        what: "tracks".into(),
    })?;
    let yr = finite_range(finite().map(|(_, y)| y)).ok_or_else(|| PlotError::NoFiniteData {
        what: "tracks".into(),
    })?;
    // Pad by a share of the larger extent so a flat line-abreast flock still
    // gets breathing room.
    let ext = (xr.1 - xr.0).max(yr.1 - yr.0).max(1e-6);
    let xr = padded("tracks x", (xr.0 - 0.06 * ext, xr.1 + 0.06 * ext), 0.0)?;
    let yr = padded("tracks y", (yr.0 - 0.06 * ext, yr.1 + 0.06 * ext), 0.0)?;
    let layout = Layout::new(style);
    let (pw, ph) = layout.plot_px(&plot_area);
    let (xr, yr) = equal_aspect(xr, yr, pw, ph);

    let mut chart = layout
        .builder(&plot_area)
        .build_cartesian_2d(xr, yr)
        .map_err(draw_err)?;
    let (fx, fy) = (tick_fmt(&chart.x_range()), tick_fmt(&chart.y_range()));
    mesh(&mut chart, style, "x, east (m)", "y, north (m)", (&fx, &fy))
        .draw()
        .map_err(draw_err)?;

    if let Some(((x0, y0), (x1, y1))) = tr.outline {
        let ring = [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)];
        chart
            .draw_series(DashedLineSeries::new(
                ring,
                style.px(0.6),
                style.px(0.4),
                BLACK.stroke_width(style.thin() * 2),
            ))
            .map_err(draw_err)?;
    }
    for (i, a) in tr.agents.iter().enumerate() {
        let c = agent_colour(i);
        for seg in segments(a.x.iter().copied().zip(a.y.iter().copied())) {
            polyline(&mut chart, &seg, c, style.line_px)?;
        }
    }

    // Flock outline at each snapshot: sort by lateral coordinate so the
    // polyline reads as the formation's shape (a V, a line abreast...).
    let (dx, dy) = travel_direction(tr);
    let lateral = |p: &(f64, f64)| -dy * p.0 + dx * p.1;
    let dot_r = style.px(0.25);
    let mut dots: Vec<((f64, f64), RGBColor)> = Vec::new();
    let mut labels: Vec<(f64, f64)> = Vec::new();
    for &ts in tr.snapshot_times.iter().filter(|t| t.is_finite()) {
        let mut pts: Vec<((f64, f64), RGBColor)> = tr
            .agents
            .iter()
            .enumerate()
            .filter_map(|(i, a)| position_at(a, ts).map(|p| (p, agent_colour(i))))
            .collect();
        if pts.is_empty() {
            continue;
        }
        pts.sort_by(|a, b| lateral(&a.0).total_cmp(&lateral(&b.0)));
        let outline: Vec<(f64, f64)> = pts.iter().map(|p| p.0).collect();
        polyline(&mut chart, &outline, BLACK, style.line_px)?;
        // Time label beyond the outline's last (most lateral) agent; when snapshots coincide
        // on screen (the formation view, a flock that holds its shape) the labels line up
        // along the flight direction instead of printing over each other.
        if let Some(&(p, _)) = pts.last() {
            let off = style.font_px * 0.9;
            let (px, py) = chart.backend_coord(&p);
            // Screen y grows downward, so the lateral offset flips sign in y.
            let (lx0, ly0) = (px as f64 - dy * off, py as f64 - dx * off);
            let clash = |x: f64, y: f64, placed: &[(f64, f64)]| {
                placed.iter().any(|&(qx, qy)| {
                    (qx - x).abs() < style.font_px * 5.5 && (qy - y).abs() < style.font_px
                })
            };
            // Slots along the flight direction, alternating ahead and behind the first one.
            let step = style.font_px * 6.0;
            let (mut lx, mut ly) = (lx0, ly0);
            for k in 0..=tr.snapshot_times.len() {
                let j = k.div_ceil(2) as f64;
                let sgn = if k % 2 == 1 { 1.0 } else { -1.0 };
                // Screen y grows downward.
                (lx, ly) = (lx0 + sgn * j * step * dx, ly0 - sgn * j * step * dy);
                if !clash(lx, ly, &labels) {
                    break;
                }
            }
            labels.push((lx, ly));
            chart_text(
                &chart,
                &format!("t = {}", fmt_time(ts)),
                (lx as i32, ly as i32),
                style.small_font().pos(Pos::new(HPos::Center, VPos::Center)),
            )?;
        }
        dots.extend(pts);
    }
    for (i, a) in tr.agents.iter().enumerate() {
        let last = (0..a.x.len())
            .rev()
            .find(|&k| a.x[k].is_finite() && a.y[k].is_finite());
        if let Some(k) = last {
            dots.push(((a.x[k], a.y[k]), agent_colour(i)));
        }
    }
    chart
        .draw_series(dots.iter().map(|&(p, c)| {
            EmptyElement::at(p)
                + Circle::new((0, 0), dot_r + style.thin(), WHITE.filled())
                + Circle::new((0, 0), dot_r, c.filled())
        }))
        .map_err(draw_err)?;

    draw_legend(&legend_area, style, &entries)
}

/// "20 s", "2.5 s": seconds without trailing zeros.
fn fmt_time(t: f64) -> String {
    let s = format!("{t:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    format!("{s} s")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(t: &[f64], x: &[f64], y: &[f64]) -> AgentTrack {
        AgentTrack {
            id: "a".into(),
            t: t.to_vec(),
            x: x.to_vec(),
            y: y.to_vec(),
        }
    }

    #[test]
    fn position_interpolates_between_samples_and_never_extrapolates() {
        let a = track(&[0.0, 1.0, 2.0], &[0.0, 10.0, 20.0], &[0.0, 0.0, 2.0]);
        assert_eq!(position_at(&a, 0.5), Some((5.0, 0.0)));
        assert_eq!(position_at(&a, 2.0), Some((20.0, 2.0)));
        assert_eq!(position_at(&a, 1.5), Some((15.0, 1.0)));
        assert_eq!(position_at(&a, 2.5), None);
        assert_eq!(position_at(&a, -0.1), None);
    }

    #[test]
    fn position_skips_nan_samples() {
        let a = track(&[0.0, 1.0, 2.0], &[0.0, f64::NAN, 20.0], &[0.0, 0.0, 0.0]);
        assert_eq!(position_at(&a, 0.5), None);
        assert_eq!(position_at(&a, 2.0), Some((20.0, 0.0)));
    }

    #[test]
    fn travel_direction_follows_centroid_motion() {
        let tr = Tracks {
            agents: vec![track(&[0.0, 1.0], &[0.0, 0.0], &[0.0, 5.0])],
            snapshot_times: vec![],
            outline: None,
        };
        let (dx, dy) = travel_direction(&tr);
        assert!(dx.abs() < 1e-12 && (dy - 1.0).abs() < 1e-12);
    }

    #[test]
    fn time_labels_drop_trailing_zeros() {
        assert_eq!(fmt_time(20.0), "20 s");
        assert_eq!(fmt_time(2.5), "2.5 s");
    }
}
