//! PNG figures for anseroids, shaped after the figures of Beaver et al.,
//! "A Constraint-Driven Approach to Line Flocking":
//!
//! | function | paper figure |
//! | --- | --- |
//! | [`plot_span_profile`] | Fig. 2 (upwash f across the span) and Fig. 3 (span-integrated w, m) |
//! | [`plot_field_map`] | Fig. 1 snapshots (wake contours under the leader) |
//! | [`plot_costs`] | Fig. 4 (cost of each agent over time, 0 = isolated flight) |
//! | [`plot_tracks`] | Fig. 5 (tracks of N agents, black lines = flock shape at instants) |
//! | [`plot_speeds`] | flock and per-agent speed over time |
//! | [`plot_heatmap`] | parameter maps and per-agent tables (future-work studies) |
//!
//! Every `plot_*` function writes a PNG file; the matching `render_*`
//! function returns the PNG bytes instead. Inputs are plain data types
//! defined here so callers (the simulator, bag tools) only convert.
//!
//! Text is rendered with an embedded DejaVu Sans font through plotters'
//! `ab_glyph` backend, so no system fonts or fontconfig are needed.
//!
//! Robustness: non-finite samples (NaN, ±inf) are skipped (lines break at
//! them); malformed input (length mismatch, nothing finite to draw, bad
//! style) returns a [`PlotError`]. Nothing reachable from input panics.

mod draw;
mod error;
mod field;
mod font;
mod heatmap;
mod series;
mod span;
mod style;
mod tracks;

pub use error::PlotError;
pub use field::{plot_field_map, render_field_map, FieldGrid, Marker};
pub use heatmap::{plot_heatmap, render_heatmap, Heatmap};
pub use series::{plot_costs, plot_speeds, render_costs, render_speeds, CostSeries, SpeedSeries};
pub use span::{plot_span_profile, render_span_profile, SpanProfile};
pub use style::{PlotStyle, PALETTE};
pub use tracks::{plot_tracks, render_tracks, AgentTrack, Tracks};

/// PNG file signature (first 8 bytes of every PNG), handy for tests.
pub const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A];
