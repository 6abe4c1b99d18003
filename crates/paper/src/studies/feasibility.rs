//! Feasible parameters (the paper's conclusion: "the parameter ranges that make flocking
//! feasible"): two slices of (b, κ, Γ/Ω, μ/σ), each cell asking
//! - *Theorem 2*: does a follower's equilibrium exist? Behind the leader's wake peak
//!   (∂E/∂x = 0 there, g being log-concave with its maximum at the peak), a y > √2 b where
//!   ∂E/∂y = 0 and E = κ|M| − W < 0: the minimum of κ|m₀(y)| − w₀(y) over y is negative and
//!   interior (m₀, w₀ the span integrals at the peak; g > 0 scales both);
//! - *simulation*: from testbed5's line abreast, in how many seeds the flock ends in a V or
//!   echelon in which every follower saves energy.

use super::common::{figure_err, StudyFile};
use super::StudyContext;
use crate::{Claim, PaperError, Section, Verdict};
use model::config::ParamsConfig;
use sim::run::RunResult;
use sim::sweep::par_map;
use sim::Scenario;

/// The scenario file, under `config/studies/`.
pub const FILE: &str = "feasibility.yaml";
/// The plot file name.
pub const FIGURE: &str = "study_feasibility.png";
/// Seeds per cell.
pub const SEEDS: [u64; 3] = [1, 2, 3];
/// Half spans of slice A, m.
pub const B_M: [f64; 5] = [0.1, 0.15, 0.2, 0.25, 0.3];
/// κ of slice A as multiples of κ* of the file's parameters (the largest κ with an
/// equilibrium, [`kappa_star`]).
pub const KAPPA_OF_STAR: [f64; 6] = [0.0, 0.5, 0.9, 1.1, 1.5, 3.0];
/// Γ/Ω of slice B as multiples of the file's (core radius r* from 0.5× to 2×).
pub const GAMMA_OMEGA_OF_FILE: [f64; 5] = [0.25, 0.5, 1.0, 2.0, 4.0];
/// μ/σ of slice B (σ = μ / this; the file's is 0.4 / 0.26 = 1.54).
pub const MU_OVER_SIGMA: [f64; 5] = [0.75, 1.0, 1.54, 2.0, 3.0];
/// Line spacing in half spans (testbed5's 0.5 m at b = 0.2 m).
pub const SPACING_B: f64 = 2.5;
/// Points of the lateral scan of Theorem 2, from √2 b to [`SCAN_TO_B`] b.
const SCAN_POINTS: usize = 4000;
const SCAN_TO_B: f64 = 12.0;

/// Theorem 2 at one parameter set: the equilibrium's lateral offset y*/b and E there
/// (m²/s, at the wake peak g = 2), or None when it does not exist.
///
/// M changes sign once outside the wing tip (Lemma 4), so κ|M| has a corner where M = 0, and
/// for a large κ the least E sits on that corner: E < 0 there, but no ∇E = 0, which the
/// theorem asks for. Only smooth local minima count: a grid minimum with M of one sign
/// around it.
pub fn equilibrium(p: &ParamsConfig) -> Result<Option<(f64, f64)>, model::ModelError> {
    let m = p.to_model()?;
    let (b, kappa) = (m.b(), m.params.kappa);
    let (y0, y1) = (2f64.sqrt() * b, SCAN_TO_B * b);
    let scan: Vec<(f64, f64, f64)> = (0..SCAN_POINTS)
        .map(|k| {
            let y = y0 + (y1 - y0) * k as f64 / (SCAN_POINTS - 1) as f64;
            let (w0, m0) = m.wake.span_integrals(b, y);
            (y, kappa * m0.abs() - w0, m0)
        })
        .collect();
    let best = scan
        .windows(3)
        .filter(|w| {
            let smooth = w[0].2.signum() == w[1].2.signum() && w[1].2.signum() == w[2].2.signum();
            smooth && w[1].1 < w[0].1 && w[1].1 <= w[2].1 && w[1].1 < 0.0
        })
        .map(|w| w[1])
        .min_by(|a, b| a.1.total_cmp(&b.1));
    Ok(best.map(|(y, h, _)| (y / b, 2.0 * h)))
}

/// The largest κ (1/m) with an equilibrium ([`equilibrium`]), by bisection to 0.1 %.
pub fn kappa_star(p: &ParamsConfig) -> Result<f64, model::ModelError> {
    let exists = |kappa: f64| equilibrium(&ParamsConfig { kappa, ..*p }).map(|e| e.is_some());
    if !exists(0.0)? {
        return Ok(0.0);
    }
    let mut hi = 1.0;
    while exists(hi)? && hi < 1e9 {
        hi *= 2.0;
    }
    let mut lo = if hi > 1.0 { hi / 2.0 } else { 0.0 };
    while hi - lo > 1e-3 * hi {
        let mid = 0.5 * (lo + hi);
        if exists(mid)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(lo)
}

/// One cell of a slice.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    /// The cell's two parameter values (slice A: b m, κ 1/m; slice B: Γ/Ω m², μ/σ).
    pub x: f64,
    pub y: f64,
    /// Theorem 2's equilibrium (y*/b, E), None if it does not exist.
    pub equilibrium: Option<(f64, f64)>,
    /// Seeds ending in a formation with every follower saving, of [`SEEDS`].
    pub formed: usize,
}

/// One slice: cells row by row (y outer, x inner).
#[derive(Debug, Clone, PartialEq)]
pub struct Slice {
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    pub cells: Vec<Cell>,
}

impl Slice {
    pub fn cell(&self, i: usize, j: usize) -> Option<&Cell> {
        self.cells.get(j * self.xs.len() + i)
    }
}

/// Everything the study measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Feasibility {
    /// κ* of the file's parameters, 1/m.
    pub kappa_star: f64,
    /// (b, κ).
    pub a: Slice,
    /// (Γ/Ω, μ/σ).
    pub b: Slice,
}

/// A V or echelon with every follower saving.
fn formed(r: &RunResult) -> bool {
    super::common::ends_formed(r, sim::Shape::is_formation)
}

fn model_err(file: &StudyFile, e: model::ModelError) -> PaperError {
    PaperError::Config(model::config::ConfigError::Invalid {
        file: file.path.clone(),
        field: format!("params.{}", e.field),
        reason: format!("{} (got {})", e.reason, e.value),
    })
}

/// A cell to run: in slice A?, its two values, its parameters and its settings of the file.
type PlannedCell = (bool, f64, f64, ParamsConfig, Vec<(String, String)>);

/// In how many of `seeds` the study's file with `setting` ends in a formation with every
/// follower saving (one cell of a slice).
pub fn formed_in(
    ctx: &StudyContext,
    setting: &[(String, String)],
    seeds: &[u64],
) -> Result<usize, PaperError> {
    let file = StudyFile::load(ctx, FILE)?;
    let runs: Vec<Scenario> = seeds
        .iter()
        .map(|&s| file.scenario(setting, s))
        .collect::<Result<_, _>>()?;
    let done = par_map(&runs, ctx.jobs, |sc| {
        sim::run(sc, &mut |_, _| {}).map(|r| formed(&r))
    });
    let mut n = 0;
    for r in done {
        n += usize::from(r.map_err(|source| PaperError::Sim {
            what: FILE.into(),
            source,
        })?);
    }
    Ok(n)
}

/// Runs both slices over `seeds` (the report: [`SEEDS`]).
pub fn measure(ctx: &StudyContext, seeds: &[u64]) -> Result<Feasibility, PaperError> {
    let file = StudyFile::load(ctx, FILE)?;
    let base = file.scenario(&[], seeds.first().copied().unwrap_or(1))?;
    let p = base.file.params;
    let ks = kappa_star(&p).map_err(|e| model_err(&file, e))?;
    let ratio = p.gamma / p.omega_core;
    let slice_a = (
        B_M.to_vec(),
        KAPPA_OF_STAR.iter().map(|f| f * ks).collect::<Vec<_>>(),
    );
    let slice_b = (
        GAMMA_OMEGA_OF_FILE
            .iter()
            .map(|f| f * ratio)
            .collect::<Vec<_>>(),
        MU_OVER_SIGMA.to_vec(),
    );
    // Each cell's parameters and its settings of the file.
    let mut cells: Vec<PlannedCell> = Vec::new();
    for &kappa in &slice_a.1 {
        for &b in &slice_a.0 {
            let q = ParamsConfig { b, kappa, ..p };
            let set = vec![
                ("params.b".to_string(), format!("{b}")),
                ("params.kappa".to_string(), format!("{kappa}")),
                (
                    "line_abreast.spacing_m".to_string(),
                    format!("{}", SPACING_B * b),
                ),
            ];
            cells.push((true, b, kappa, q, set));
        }
    }
    for &ms in &slice_b.1 {
        for &go in &slice_b.0 {
            let (omega_core, sigma) = (p.gamma / go, p.mu / ms);
            let q = ParamsConfig {
                omega_core,
                sigma,
                ..p
            };
            let set = vec![
                ("params.omega_core".to_string(), format!("{omega_core}")),
                ("params.sigma".to_string(), format!("{sigma}")),
            ];
            cells.push((false, go, ms, q, set));
        }
    }
    let mut runs: Vec<Scenario> = Vec::new();
    for (_, _, _, _, set) in &cells {
        for &s in seeds {
            runs.push(file.scenario(set, s)?);
        }
    }
    let results = par_map(&runs, ctx.jobs, |sc| {
        sim::run(sc, &mut |_, _| {})
            .map(|r| formed(&r))
            .map_err(|source| PaperError::Sim {
                what: format!("{FILE} ({})", sc.file.seed),
                source,
            })
    });
    let results: Vec<bool> = results.into_iter().collect::<Result<_, _>>()?;
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for (k, (in_a, x, y, q, _)) in cells.iter().enumerate() {
        let cell = Cell {
            x: *x,
            y: *y,
            equilibrium: equilibrium(q).map_err(|e| model_err(&file, e))?,
            formed: results[k * seeds.len()..(k + 1) * seeds.len()]
                .iter()
                .filter(|f| **f)
                .count(),
        };
        if *in_a {
            a.push(cell);
        } else {
            b.push(cell);
        }
    }
    Ok(Feasibility {
        kappa_star: ks,
        a: Slice {
            xs: slice_a.0,
            ys: slice_a.1,
            cells: a,
        },
        b: Slice {
            xs: slice_b.0,
            ys: slice_b.1,
            cells: b,
        },
    })
}

fn heatmap(
    s: &Slice,
    seeds: usize,
    x_label: &str,
    y_label: &str,
    fx: &dyn Fn(f64) -> String,
    fy: &dyn Fn(f64) -> String,
) -> plots::Heatmap {
    plots::Heatmap {
        columns: s.xs.iter().map(|&x| fx(x)).collect(),
        rows: s.ys.iter().map(|&y| fy(y)).collect(),
        values: s
            .cells
            .iter()
            .map(|c| c.formed as f64 / seeds.max(1) as f64)
            .collect(),
        cell_text: s
            .cells
            .iter()
            .map(|c| {
                format!(
                    "{}/{seeds} {}",
                    c.formed,
                    if c.equilibrium.is_some() {
                        "eq"
                    } else {
                        "no eq"
                    }
                )
            })
            .collect(),
        x_label: x_label.into(),
        y_label: y_label.into(),
        range: (0.0, 1.0),
    }
}

/// "lo–hi" of `v` at 2 decimals, "–" for none.
fn span_text(v: &[f64]) -> String {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    match v.len() {
        0 => "–".into(),
        _ if format!("{lo:.2}") == format!("{hi:.2}") => format!("{lo:.2}"),
        _ => format!("{lo:.2}–{hi:.2}"),
    }
}

/// What slice (b, κ) shows of the equilibrium along κ, read off its cells: where the seat
/// sits up to `kappa_star` (1/m), and whether a half span loses it and finds it again at a
/// larger κ (existence not monotone in κ).
fn kappa_text(a: &Slice, kappa_star: f64) -> String {
    let mut inner = Vec::new();
    let mut outer = Vec::new();
    let mut regained = 0;
    for i in 0..a.xs.len() {
        let column: Vec<&Cell> = (0..a.ys.len()).filter_map(|j| a.cell(i, j)).collect();
        let mut lost = false;
        let mut again = false;
        for c in column {
            match c.equilibrium {
                Some((y, _)) if lost => {
                    again = true;
                    outer.push(y);
                }
                Some((y, _)) if c.y <= kappa_star * (1.0 + 1e-9) => inner.push(y),
                Some(_) => {}
                None => lost = true,
            }
        }
        regained += usize::from(again);
    }
    let mut s = format!("up to κ* the seat sits at y*/b {}", span_text(&inner));
    if regained > 0 {
        s += &format!(
            "; past the corner of κ|M| where M changes sign (Lemma 4) a second, outer seat \
             (y*/b {}) appears at a larger κ for {} half spans, so existence is not monotone \
             in κ (tables below)",
            span_text(&outer),
            super::common::share_text(regained, a.xs.len()),
        );
    } else {
        s += "; no half span of the slice finds an equilibrium again at a larger κ once it \
              has lost it";
    }
    s
}

/// Writes the plots and returns the report section.
pub fn section(ctx: &StudyContext, f: &Feasibility, seeds: usize) -> Result<Section, PaperError> {
    let sc = StudyFile::load(ctx, FILE)?.scenario(&[], 1)?;
    let title =
        format!("V or echelon in seeds 1–{seeds} (colour), Theorem 2 equilibrium (eq / no eq)");
    let mut figures = Vec::new();
    for (name, slice, xl, yl, fx, fy) in [
        (
            "study_feasibility_b_kappa.png",
            &f.a,
            "half span b (m)",
            "κ (1/m)",
            &(|x: f64| format!("{x:.2}")) as &dyn Fn(f64) -> String,
            &(|y: f64| format!("{y:.3}")) as &dyn Fn(f64) -> String,
        ),
        (
            "study_feasibility_core_wake.png",
            &f.b,
            "Γ/Ω (m²)",
            "μ/σ",
            &(|x: f64| format!("{x:.4}")) as &dyn Fn(f64) -> String,
            &(|y: f64| format!("{y:.2}")) as &dyn Fn(f64) -> String,
        ),
    ] {
        let path = ctx.out.join(name);
        let style = plots::PlotStyle::default().with_title(title.as_str());
        plots::plot_heatmap(&path, &heatmap(slice, seeds, xl, yl, fx, fy), &style)
            .map_err(|e| figure_err(&path, e))?;
        figures.push(name.to_string());
    }
    let command = "cargo run --release -p paper --example studies -- --out DIR feasibility";
    let count = |s: &Slice, eq: bool| {
        let cells: Vec<&Cell> = s
            .cells
            .iter()
            .filter(|c| c.equilibrium.is_some() == eq)
            .collect();
        let formed: usize = cells.iter().map(|c| c.formed).sum();
        (cells.len(), formed, cells.len() * seeds)
    };
    let mut claims = Vec::new();
    for (id, name, s) in [
        ("b_kappa", "(b, κ)", &f.a),
        ("core_wake", "(Γ/Ω, μ/σ)", &f.b),
    ] {
        let (ne, fe, te) = count(s, true);
        let (nn, fn_, tn) = count(s, false);
        claims.push(Claim {
            id: format!("study.feasibility.{id}"),
            claim: format!(
                "where Theorem 2's equilibrium exists and where the V emerges, over {name}"
            ),
            paper: "– (future work; Theorem 2 needs κ small enough)".into(),
            ours: format!(
                "equilibrium in {ne} of {} cells, formation in {fe} of {te} runs there; \
                 no equilibrium in {nn} cells, formation in {fn_} of {tn} runs there",
                s.cells.len()
            ),
            command: command.into(),
            verdict: Verdict::Measured,
        });
    }
    let duration = sc.file.duration_s;
    let (b, ks) = (sc.file.params.b, f.kappa_star);
    let along_kappa = kappa_text(&f.a, ks);
    let kappa_lo = KAPPA_OF_STAR.iter().copied().fold(f64::INFINITY, f64::min);
    let kappa_hi = KAPPA_OF_STAR
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let b_eq = f.b.cells.iter().filter(|c| c.equilibrium.is_some()).count();
    let b_eq = super::common::share_text(b_eq, f.b.cells.len());
    let mut body = format!(
        "Two slices of the parameter space around testbed5, flown by its former controller \
         (pinned in the file: Theorem 2 is about the constraint-driven controller without our \
         seat seeking, heading hold or separation rows) (`config/studies/{FILE}`, \
         {duration:.0} s, seeds 1–{seeds} per cell). *Theorem 2*: the equilibrium exists \
         when, at the wake's streamwise peak, κ|m₀(y)| − w₀(y) has a negative interior \
         minimum over y ∈ (√2 b, {SCAN_TO_B} b) (scanned on {SCAN_POINTS} points); at the \
         file's parameters (b = {b} m) it exists up to κ* = {ks:.3} m⁻¹ (bisection from \
         κ = 0); {along_kappa}. The corner itself, where the least E sits for large κ, has no \
         ∇E = 0 and does not count. *Simulation*: the cell's colour is the share of seeds \
         ending in a V or echelon in which every follower saves energy. Slice 1 varies b \
         (the line's spacing kept at {SPACING_B} b) and κ ({kappa_lo}–{kappa_hi} κ*); slice \
         2 varies the core (Γ/Ω = 2π r*², Γ fixed) and the wake's streamwise shape (μ/σ, μ \
         fixed) at κ = 0, where Theorem 2's equilibrium exists in {b_eq} cells.",
    );
    for (name, s, fx) in [
        ("b (m) \\ κ (1/m)", &f.a, 3usize),
        ("Γ/Ω (m²) \\ μ/σ", &f.b, 2),
    ] {
        body += &format!(
            "\n\nTheorem 2's equilibrium y*/b (– none), {name}:\n\n| | {} |\n|---|{}\n",
            s.ys.iter()
                .map(|y| format!("{y:.fx$}"))
                .collect::<Vec<_>>()
                .join(" | "),
            "---|".repeat(s.ys.len())
        );
        for (i, x) in s.xs.iter().enumerate() {
            let row: Vec<String> = (0..s.ys.len())
                .map(|j| {
                    s.cell(i, j)
                        .and_then(|c| c.equilibrium)
                        .map_or("–".into(), |(y, _)| format!("{y:.2}"))
                })
                .collect();
            body += &format!("| {x:.4} | {} |\n", row.join(" | "));
        }
    }
    Ok(Section {
        id: "study.feasibility".into(),
        title: "Future work: feasible parameters (Theorem 2 and the simulated V)".into(),
        body,
        claims,
        figures,
    })
}

/// The study as the report shows it.
pub fn run(ctx: &StudyContext) -> Result<Section, PaperError> {
    let f = measure(ctx, &SEEDS)?;
    section(ctx, &f, SEEDS.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A slice of one half span over κ = 0, 1, 2, 3 (1/m) with these equilibria (y*/b).
    fn column(eq: [Option<f64>; 4]) -> Slice {
        Slice {
            xs: vec![0.2],
            ys: vec![0.0, 1.0, 2.0, 3.0],
            cells: eq
                .iter()
                .zip(0..)
                .map(|(e, j)| Cell {
                    x: 0.2,
                    y: f64::from(j),
                    equilibrium: e.map(|y| (y, -1.0)),
                    formed: 0,
                })
                .collect(),
        }
    }

    #[test]
    fn an_outer_seat_is_reported_only_when_a_half_span_finds_its_equilibrium_again() {
        let again = column([Some(1.9), Some(2.1), None, Some(3.5)]);
        let text = kappa_text(&again, 1.0);
        assert!(
            text.starts_with("up to κ* the seat sits at y*/b 1.90–2.10"),
            "{text}"
        );
        assert!(text.contains("outer seat (y*/b 3.50)"), "{text}");
        assert!(text.contains("not monotone"), "{text}");
        let monotone = column([Some(1.9), Some(2.1), None, None]);
        let text = kappa_text(&monotone, 1.0);
        assert!(!text.contains("not monotone"), "{text}");
        assert!(
            text.contains("no half span of the slice finds an equilibrium again"),
            "{text}"
        );
    }
}
