//! Every figure renders to a valid PNG of the requested size from synthetic
//! data, and malformed input is reported as an error instead of a panic.

use std::path::PathBuf;

use plots::*;

fn small() -> PlotStyle {
    PlotStyle {
        width_px: 480,
        height_px: 320,
        font_px: 12.0,
        line_px: 2,
        title: Some("test".into()),
    }
}

fn tmp(name: &str) -> PathBuf {
    std::env::temp_dir()
        .join(format!("anseroids-plots-test-{}", std::process::id()))
        .join(name)
}

/// Reads the file back and checks PNG signature + IHDR width/height.
fn assert_png(path: &PathBuf, w: u32, h: u32) -> Vec<u8> {
    let bytes = std::fs::read(path).unwrap();
    assert_png_bytes(&bytes, w, h);
    bytes
}

/// Checks PNG signature + IHDR width/height of encoded bytes.
fn assert_png_bytes(bytes: &[u8], w: u32, h: u32) {
    assert!(
        bytes.len() > 1000,
        "suspiciously small PNG: {} bytes",
        bytes.len()
    );
    assert_eq!(bytes[..8], PNG_SIGNATURE);
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    assert_eq!((be(16), be(20)), (w, h));
}

/// Decodes to RGB pixels.
fn pixels(bytes: &[u8]) -> Vec<[u8; 3]> {
    let mut dec = png::Decoder::new(bytes).read_info().unwrap();
    let mut buf = vec![0; dec.output_buffer_size()];
    let info = dec.next_frame(&mut buf).unwrap();
    buf[..info.buffer_size()]
        .chunks(3)
        .map(|p| [p[0], p[1], p[2]])
        .collect()
}

/// Pixels that are clearly not white.
fn ink(bytes: &[u8]) -> usize {
    pixels(bytes)
        .iter()
        .filter(|p| p.iter().any(|&c| c < 200))
        .count()
}

/// Columns (x, px) holding a pixel in a clear colour ([`colour`]), sorted.
fn colour_columns(bytes: &[u8], width: usize) -> Vec<usize> {
    let mut xs: Vec<usize> = pixels(bytes)
        .iter()
        .enumerate()
        .filter(|(_, p)| p.iter().max().unwrap_or(&0) - p.iter().min().unwrap_or(&0) > 80)
        .map(|(k, _)| k % width)
        .collect();
    xs.sort_unstable();
    xs.dedup();
    xs
}

/// Pixels in a clear colour (not white, grey or black): the data, never the axes, grid or
/// text, which are drawn in greys.
fn colour(bytes: &[u8]) -> usize {
    pixels(bytes)
        .iter()
        .filter(|p| p.iter().max().unwrap_or(&0) - p.iter().min().unwrap_or(&0) > 80)
        .count()
}

fn tracks() -> Tracks {
    let t: Vec<f64> = (0..50).map(|k| k as f64 * 0.2).collect();
    let agents = (0..5)
        .map(|i| AgentTrack {
            id: format!("cf{i}"),
            t: t.clone(),
            x: t.iter().map(|t| t - (i as f64 - 2.0).abs() * 0.5).collect(),
            y: t.iter().map(|_| i as f64).collect(),
        })
        .collect();
    Tracks {
        agents,
        snapshot_times: vec![0.0, 5.0, 9.8, f64::NAN, 100.0],
        outline: None,
    }
}

#[test]
fn tracks_render_png_of_requested_size() {
    let p = tmp("tracks.png");
    plot_tracks(&p, &tracks(), &small()).unwrap();
    let bytes = assert_png(&p, 480, 320);
    assert!(ink(&bytes) > 2000);
}

#[test]
fn tracks_skip_nan_samples() {
    let mut tr = tracks();
    tr.agents[0].x[3] = f64::NAN;
    tr.agents[1].y[10] = f64::INFINITY;
    let png = render_tracks(&tr, &small()).unwrap();
    assert_png_bytes(&png, 480, 320);
    // The tracks around the dropped samples are still drawn.
    let full = render_tracks(&tracks(), &small()).unwrap();
    assert!(
        colour(&png) > colour(&full) / 2,
        "{} vs {}",
        colour(&png),
        colour(&full)
    );
}

#[test]
fn tracks_reject_empty_mismatched_and_all_nan() {
    let s = small();
    assert!(matches!(
        render_tracks(&Tracks::default(), &s),
        Err(PlotError::Empty { .. })
    ));
    let mut tr = tracks();
    tr.agents[2].y.pop();
    assert!(matches!(
        render_tracks(&tr, &s),
        Err(PlotError::LengthMismatch { .. })
    ));
    let nan = Tracks {
        agents: vec![AgentTrack {
            id: "a".into(),
            t: vec![0.0],
            x: vec![f64::NAN],
            y: vec![0.0],
        }],
        snapshot_times: vec![],
        outline: None,
    };
    assert!(matches!(
        render_tracks(&nan, &s),
        Err(PlotError::NoFiniteData { .. })
    ));
}

#[test]
fn single_point_track_still_renders() {
    let tr = Tracks {
        agents: vec![AgentTrack {
            id: "a".into(),
            t: vec![0.0],
            x: vec![1.0],
            y: vec![1.0],
        }],
        snapshot_times: vec![0.0],
        outline: None,
    };
    let png = render_tracks(&tr, &small()).unwrap();
    assert_png_bytes(&png, 480, 320);
    // The one sample sits mid-plot (the range is centred on it), left of the side legend.
    let xs = colour_columns(&png, 480);
    assert!(xs.iter().any(|x| (160..320).contains(x)), "{xs:?}");
}

fn costs() -> CostSeries {
    let t: Vec<f64> = (0..100).map(|k| k as f64 * 0.1).collect();
    CostSeries {
        agents: vec![
            ("front".into(), t.iter().map(|t| 0.01 * t.sin()).collect()),
            (
                "rear".into(),
                t.iter().map(|t| -0.3 * (1.0 - (-t).exp())).collect(),
            ),
        ],
        t,
    }
}

#[test]
fn costs_render_png_and_skip_nan() {
    let mut c = costs();
    c.agents[1].1[40] = f64::NAN;
    let p = tmp("costs.png");
    plot_costs(&p, &c, &small()).unwrap();
    assert_png(&p, 480, 320);
}

#[test]
fn costs_reject_bad_input() {
    let s = small();
    let mut c = costs();
    c.agents[0].1.truncate(10);
    assert!(matches!(
        render_costs(&c, &s),
        Err(PlotError::LengthMismatch {
            expected: 100,
            got: 10,
            ..
        })
    ));
    let empty = CostSeries {
        t: vec![0.0],
        agents: vec![],
    };
    assert!(matches!(
        render_costs(&empty, &s),
        Err(PlotError::Empty { .. })
    ));
    let nan = CostSeries {
        t: vec![0.0, 1.0],
        agents: vec![("a".into(), vec![f64::NAN; 2])],
    };
    assert!(matches!(
        render_costs(&nan, &s),
        Err(PlotError::NoFiniteData { .. })
    ));
}

#[test]
fn constant_series_gets_a_valid_axis() {
    let c = CostSeries {
        t: vec![0.0, 1.0],
        agents: vec![("a".into(), vec![0.0, 0.0])],
    };
    let png = render_costs(&c, &small()).unwrap();
    assert_png_bytes(&png, 480, 320);
    // The flat line is drawn across the plot: coloured pixels in over half the columns.
    let xs = colour_columns(&png, 480);
    assert!(xs.len() > 240, "{} columns", xs.len());
}

#[test]
fn speeds_render_png_with_references() {
    let t: Vec<f64> = (0..60).map(|k| k as f64 * 0.1).collect();
    let s = SpeedSeries {
        flock: t.iter().map(|t| 1.0 - 0.01 * t).collect(),
        agents: vec![("a".into(), t.iter().map(|_| 1.0).collect())],
        references: vec![("v*".into(), 1.05)],
        t,
    };
    let p = tmp("speeds.png");
    plot_speeds(&p, &s, &small()).unwrap();
    assert_png(&p, 480, 320);
}

#[test]
fn speeds_reject_bad_input() {
    let st = small();
    assert!(matches!(
        render_speeds(&SpeedSeries::default(), &st),
        Err(PlotError::Empty { .. })
    ));
    let s = SpeedSeries {
        t: vec![0.0, 1.0],
        flock: vec![1.0],
        ..Default::default()
    };
    assert!(matches!(
        render_speeds(&s, &st),
        Err(PlotError::LengthMismatch { .. })
    ));
    let s = SpeedSeries {
        t: vec![0.0, 1.0],
        flock: vec![1.0, 1.0],
        references: vec![("bad".into(), f64::NAN)],
        ..Default::default()
    };
    assert!(matches!(
        render_speeds(&s, &st),
        Err(PlotError::InvalidInput(_))
    ));
}

fn span() -> SpanProfile {
    let y: Vec<f64> = (0..=120).map(|k| -3.0 + k as f64 * 0.05).collect();
    SpanProfile {
        f: y.iter().map(|y| 1.0 / (y * y - 1.0 + 0.05)).collect(),
        w: y.iter()
            .map(|y| (y * y / (4.0 - y * y + 0.1)).abs().ln())
            .collect(),
        m: y.iter().map(|y| y.sin() * 0.1).collect(),
        y_over_b: y,
    }
}

#[test]
fn span_profile_renders_png() {
    let mut sp = span();
    sp.f[7] = f64::NAN;
    let p = tmp("span.png");
    plot_span_profile(&p, &sp, &small()).unwrap();
    assert_png(&p, 480, 320);
}

#[test]
fn span_profile_rejects_bad_input() {
    let s = small();
    let mut sp = span();
    sp.m.pop();
    assert!(matches!(
        render_span_profile(&sp, &s),
        Err(PlotError::LengthMismatch { .. })
    ));
    assert!(matches!(
        render_span_profile(&SpanProfile::default(), &s),
        Err(PlotError::Empty { .. })
    ));
}

fn field() -> FieldGrid {
    let xs: Vec<f64> = (0..30).map(|k| -3.0 + k as f64 * 0.15).collect();
    let ys: Vec<f64> = (0..20).map(|k| -1.5 + k as f64 * 0.15).collect();
    let values = ys
        .iter()
        .flat_map(|y| {
            xs.iter()
                .map(move |x| (-(x + 1.0f64).powi(2)).exp() * (y * y - 0.5))
        })
        .collect();
    FieldGrid {
        xs,
        ys,
        values,
        label: "w (m²/s)".into(),
        limit: None,
        markers: vec![Marker {
            label: "f".into(),
            x: -1.0,
            y: 0.7,
        }],
    }
}

#[test]
fn field_map_renders_png_with_nan_cells() {
    let mut g = field();
    g.values[5] = f64::NAN;
    let p = tmp("field.png");
    plot_field_map(&p, &g, &small()).unwrap();
    let bytes = assert_png(&p, 480, 320);
    assert!(ink(&bytes) > 5000);
}

#[test]
fn field_map_rejects_bad_grids() {
    let s = small();
    let mut g = field();
    g.values.pop();
    assert!(matches!(
        render_field_map(&g, &s),
        Err(PlotError::LengthMismatch { .. })
    ));
    let mut g = field();
    g.xs.swap(0, 1);
    assert!(matches!(
        render_field_map(&g, &s),
        Err(PlotError::InvalidInput(_))
    ));
    let mut g = field();
    g.limit = Some(-1.0);
    assert!(matches!(
        render_field_map(&g, &s),
        Err(PlotError::InvalidInput(_))
    ));
    let mut g = field();
    g.values.iter_mut().for_each(|v| *v = f64::NAN);
    assert!(matches!(
        render_field_map(&g, &s),
        Err(PlotError::NoFiniteData { .. })
    ));
    let g = FieldGrid {
        xs: vec![0.0],
        ys: vec![0.0, 1.0],
        values: vec![0.0, 0.0],
        ..Default::default()
    };
    assert!(matches!(
        render_field_map(&g, &s),
        Err(PlotError::InvalidInput(_))
    ));
}

#[test]
fn bad_style_and_unwritable_path_are_errors() {
    let mut s = small();
    s.width_px = 10;
    assert!(matches!(
        render_costs(&costs(), &s),
        Err(PlotError::InvalidInput(_))
    ));
    let mut s = small();
    s.font_px = f64::NAN;
    assert!(matches!(
        render_costs(&costs(), &s),
        Err(PlotError::InvalidInput(_))
    ));
    // A regular file used as a directory cannot be created.
    let file = tmp("not-a-dir");
    std::fs::create_dir_all(file.parent().unwrap()).unwrap();
    std::fs::write(&file, b"x").unwrap();
    let err = plot_costs(file.join("costs.png"), &costs(), &small()).unwrap_err();
    assert!(matches!(err, PlotError::Io { .. }), "{err}");
}

#[test]
fn huge_values_are_an_error_not_a_panic() {
    let c = CostSeries {
        t: vec![0.0, 1.0],
        agents: vec![("a".into(), vec![-f64::MAX, f64::MAX])],
    };
    assert!(render_costs(&c, &small()).is_err());
}
