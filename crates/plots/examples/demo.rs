//! Renders every figure from synthetic data into /tmp/plots-demo/ (or the
//! directory given as the first argument):
//!
//!     cargo run -p plots --example demo [-- OUT_DIR]
//!
//! The wake numbers follow the paper's vortex model (notes/model.md) with
//! illustrative constants; the tracks/costs/speeds are made up shapes.

use std::f64::consts::{PI, SQRT_2};
use std::path::PathBuf;

use plots::{
    plot_costs, plot_field_map, plot_span_profile, plot_speeds, plot_tracks, AgentTrack,
    CostSeries, FieldGrid, Marker, PlotError, PlotStyle, SpanProfile, SpeedSeries, Tracks,
};

/// Half-span b, m.
const B: f64 = 0.5;
/// Circulation Γ, m²/s.
const GAMMA: f64 = 1.0;
/// Core radius r*, m (Ω follows from r* = sqrt(Γ / 2πΩ)).
const R_CORE: f64 = 0.05 * B;

/// Induced vertical speed of one vortex at signed distance r, m/s.
fn u(r: f64) -> f64 {
    let omega = GAMMA / (2.0 * PI * R_CORE * R_CORE);
    if r.abs() >= R_CORE {
        GAMMA / (2.0 * PI * r)
    } else {
        omega * r
    }
}

/// ∫₀ʳ u, m²/s.
fn big_u(r: f64) -> f64 {
    let omega = GAMMA / (2.0 * PI * R_CORE * R_CORE);
    let a = r.abs();
    if a <= R_CORE {
        omega * a * a / 2.0
    } else {
        GAMMA / (4.0 * PI) + GAMMA / (2.0 * PI) * (a / R_CORE).ln()
    }
}

/// ∫₀ʳ s u(s) ds, m³/s.
fn big_v(r: f64) -> f64 {
    let omega = GAMMA / (2.0 * PI * R_CORE * R_CORE);
    let a = r.abs();
    let v = if a <= R_CORE {
        omega * a.powi(3) / 3.0
    } else {
        omega * R_CORE.powi(3) / 3.0 + GAMMA / (2.0 * PI) * (a - R_CORE)
    };
    v * r.signum()
}

fn f(y: f64) -> f64 {
    u(y - B) - u(y + B)
}

fn w(y: f64) -> f64 {
    2.0 * big_u(y) - big_u(y - 2.0 * B) - big_u(y + 2.0 * B)
}

fn m(y: f64) -> f64 {
    (big_v(y) - big_v(y - 2.0 * B)) + (B - y) * (big_u(y) - big_u(y - 2.0 * B))
        - (big_v(y + 2.0 * B) - big_v(y))
        + (B + y) * (big_u(y + 2.0 * B) - big_u(y))
}

/// Streamwise decay, peak one span behind the leader (x < 0).
fn g(x: f64) -> f64 {
    let (mu, sigma) = (2.0 * B, 1.5 * B);
    2.0 * (-(x + mu).powi(2) / (2.0 * sigma * sigma)).exp()
}

fn main() -> Result<(), PlotError> {
    let out: PathBuf = std::env::args_os()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/tmp/plots-demo"));
    let style = PlotStyle::default();

    // Figs. 2 and 3.
    let y_over_b: Vec<f64> = (0..=1200).map(|k| -3.0 + 6.0 * k as f64 / 1200.0).collect();
    let span = SpanProfile {
        f: y_over_b.iter().map(|s| f(s * B)).collect(),
        w: y_over_b.iter().map(|s| w(s * B)).collect(),
        m: y_over_b.iter().map(|s| m(s * B)).collect(),
        y_over_b,
    };
    plot_span_profile(
        out.join("span_profile.png"),
        &span,
        &style
            .clone()
            .with_title("Wake of one agent across the span"),
    )?;

    // Fig. 1 backdrop: w(x, y) = g(x) w(y) of the leader.
    let xs: Vec<f64> = (0..240).map(|k| -4.0 + 5.0 * k as f64 / 239.0).collect();
    let ys: Vec<f64> = (0..200).map(|k| -2.0 + 4.0 * k as f64 / 199.0).collect();
    let values = ys
        .iter()
        .flat_map(|&y| xs.iter().map(move |&x| g(x) * w(y)))
        .collect();
    let field = FieldGrid {
        xs,
        ys,
        values,
        label: "upwash w (m²/s)".into(),
        limit: None,
        markers: vec![Marker {
            label: "follower".into(),
            x: -2.0 * B,
            y: SQRT_2 * B * 1.05,
        }],
    };
    plot_field_map(out.join("wake_map.png"), &field, &style)?;

    // Fig. 5: 11 agents from line abreast into a V, flying east.
    let n = 11;
    let t: Vec<f64> = (0..=600).map(|k| k as f64 * 0.1).collect();
    let agents: Vec<AgentTrack> = (0..n)
        .map(|i| {
            let k = i as f64 - (n as f64 - 1.0) / 2.0;
            let (x, y) = t
                .iter()
                .map(|&t| {
                    let s = 1.0 - (-t / 15.0).exp();
                    let x = 0.5 * t - s * 0.9 * k.abs() + 0.05 * (0.3 * t + k).sin();
                    let y = k * (1.0 - 0.3 * s) + 0.03 * (0.2 * t * k).cos();
                    (x, y)
                })
                .unzip();
            AgentTrack {
                id: format!("cf{:02}", i + 1),
                t: t.clone(),
                x,
                y,
            }
        })
        .collect();
    let tracks = Tracks {
        agents,
        snapshot_times: vec![0.0, 15.0, 30.0, 45.0, 60.0],
        outline: None,
    };
    plot_tracks(
        out.join("tracks.png"),
        &tracks,
        &style.clone().with_title("N = 11 agents over 60 s"),
    )?;

    // Fig. 4: front and rear agent cost, with a NaN gap (dropped samples).
    let t: Vec<f64> = (0..=400).map(|k| k as f64 * 0.05).collect();
    let front: Vec<f64> = t
        .iter()
        .map(|&t| 0.02 * (-t / 3.0).exp() * (3.0 * t).sin())
        .collect();
    let rear: Vec<f64> = t
        .iter()
        .enumerate()
        .map(|(k, &t)| {
            if (200..210).contains(&k) {
                f64::NAN
            } else {
                0.15 * (-t / 2.0).exp() - 0.42 * (1.0 - (-t / 4.0).exp())
            }
        })
        .collect();
    let costs = CostSeries {
        t: t.clone(),
        agents: vec![("front".into(), front), ("rear".into(), rear)],
    };
    plot_costs(out.join("costs.png"), &costs, &style)?;

    // Speeds.
    let per: Vec<(String, Vec<f64>)> = (0..4)
        .map(|i| {
            let v = t
                .iter()
                .map(|&t| {
                    1.0 - 0.08 * i as f64 * (1.0 - (-t / 3.0).exp())
                        + 0.05 * (-t / 2.0).exp() * (2.0 * t + i as f64).sin()
                })
                .collect();
            (format!("cf{:02}", i + 1), v)
        })
        .collect();
    let flock = (0..t.len())
        .map(|k| per.iter().map(|(_, v)| v[k]).sum::<f64>() / per.len() as f64)
        .collect();
    let speeds = SpeedSeries {
        t,
        flock,
        agents: per,
        references: vec![("v* (isolated)".into(), 1.0), ("v_min".into(), 0.6)],
    };
    plot_speeds(out.join("speeds.png"), &speeds, &style)?;

    println!("wrote figures to {}", out.display());
    Ok(())
}
