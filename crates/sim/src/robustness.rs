//! The robustness matrix (issue 23): one controller setting flown from every start a lab
//! uses — lines abreast of 2 to 50 drones, other spacings, grids on the floor, scattered
//! drones — clean, with noisy delayed perception, and with a drone leaving and one joining
//! mid-flight, over seeds; per family the share of runs that form one V or echelon, the
//! seated share, the fronts, the time to formation, the closest approach, the steadiness
//! after formation and the followers' savings.
//!
//! Every run is an ordinary scenario ([`crate::Scenario`]) built from a base file (its
//! parameters and controller) with the family's agents placed explicitly, so a row of the
//! matrix can be rerun alone with `anseroids sim` on the file [`Family::scenario_yaml`] writes.

use crate::analysis::{Formation, Shape};
use crate::run::{pace_figures, paced_instants, RunResult};
use crate::scenario::{AgentConfig, LeaveEvent, Perception, Scenario, ScenarioFile};
use crate::sweep::par_map;
use model::config::ConfigError;
use rand::{Rng, SeedableRng};
use serde::Serialize;
use std::path::Path;

/// How the drones stand at the start (all headed along θ_g unless said otherwise).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Start {
    /// `n` drones side by side across θ_g, `spacing_m` apart.
    Line { n: usize, spacing_m: f64 },
    /// `rows` lines abreast one behind the other, `cols` drones each, `spacing_m` apart both
    /// ways (a lab's take-off grid).
    Grid {
        rows: usize,
        cols: usize,
        spacing_m: f64,
    },
    /// `n` drones at random in a square, at least `min_gap_m` apart, headings within
    /// ±[`SCATTER_HEADING_RAD`] of θ_g.
    Scattered { n: usize, min_gap_m: f64 },
}

/// Largest heading offset from θ_g of a scattered start, rad (issue 23: ±0.2).
pub const SCATTER_HEADING_RAD: f64 = 0.2;
/// Uniform jitter of every placed drone along and across θ_g, m: a lab places drones by hand
/// to about this, and an exact line is a symmetric start no lab has.
pub const PLACE_JITTER_M: f64 = 0.02;

impl Start {
    pub fn count(&self) -> usize {
        match *self {
            Start::Line { n, .. } | Start::Scattered { n, .. } => n,
            Start::Grid { rows, cols, .. } => rows * cols,
        }
    }

    /// Positions in the frame of θ_g (x along it, y to its left), m, and heading offsets, rad:
    /// the front row's centre at the origin.
    fn place(&self, rng: &mut impl Rng) -> Vec<(f64, f64, f64)> {
        let j = |rng: &mut dyn rand::RngCore| PLACE_JITTER_M * rng.gen_range(-1.0..=1.0);
        match *self {
            Start::Line { n, spacing_m } => Start::Grid {
                rows: 1,
                cols: n,
                spacing_m,
            }
            .place(rng),
            Start::Grid {
                rows,
                cols,
                spacing_m,
            } => {
                let half = (cols as f64 - 1.0) / 2.0;
                let mut out = Vec::with_capacity(rows * cols);
                for r in 0..rows {
                    for c in 0..cols {
                        let x = -(r as f64) * spacing_m + j(rng);
                        let y = (c as f64 - half) * spacing_m + j(rng);
                        out.push((x, y, 0.0));
                    }
                }
                out
            }
            Start::Scattered { n, min_gap_m } => {
                // A square three gaps² per drone in area: about half the density at which
                // random placement jams, so the rejection loop ends quickly.
                let side = min_gap_m * (3.0 * n as f64).sqrt();
                let mut out: Vec<(f64, f64, f64)> = Vec::with_capacity(n);
                let mut tries = 0;
                while out.len() < n && tries < 100_000 {
                    tries += 1;
                    let (x, y) = (
                        rng.gen_range(-side..=0.0),
                        rng.gen_range(-side / 2.0..=side / 2.0),
                    );
                    if out
                        .iter()
                        .all(|&(a, b, _)| (a - x).hypot(b - y) >= min_gap_m)
                    {
                        let h = rng.gen_range(-SCATTER_HEADING_RAD..=SCATTER_HEADING_RAD);
                        out.push((x, y, h));
                    }
                }
                out
            }
        }
    }
}

/// What happens on top of the start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Variant {
    /// The others seen exactly and at once.
    Clean,
    /// The others seen with [`NOISE_M`] noise and [`DELAY_S`] old (a mocap lab over Wi-Fi).
    Perception,
    /// One drone (seeded) leaves at a third of the flight; one joins at half of it, 2μ behind
    /// and 2b outside the rearmost drone of that instant.
    LeaveJoin,
}

/// Perception noise of [`Variant::Perception`], m (σ per coordinate).
pub const NOISE_M: f64 = 0.005;
/// Perception delay of [`Variant::Perception`], s.
pub const DELAY_S: f64 = 0.02;

/// One row of the matrix: a start and a variant, flown over the seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Family {
    pub name: String,
    pub start: Start,
    pub variant: Variant,
}

/// Above this many drones several V's count as success if nearly all the others are seated
/// (issue 23: "several V's are acceptable only above N = 15").
pub const ONE_FORMATION_MAX_N: usize = 15;
/// Seated share that counts as formed above [`ONE_FORMATION_MAX_N`] (issue 23: ≥ 90 %).
pub const SEATED_TARGET: f64 = 0.9;

impl Family {
    pub fn new(start: Start, variant: Variant) -> Self {
        let base = match start {
            Start::Line { n, spacing_m } => format!("line {n} @ {spacing_m} m"),
            Start::Grid {
                rows,
                cols,
                spacing_m,
            } => format!("grid {rows}x{cols} @ {spacing_m} m"),
            Start::Scattered { n, .. } => format!("scattered {n}"),
        };
        let name = match variant {
            Variant::Clean => base,
            Variant::Perception => format!("{base}, noise+delay"),
            Variant::LeaveJoin => format!("{base}, leave+join"),
        };
        Self {
            name,
            start,
            variant,
        }
    }

    /// Flight time, s: long enough for the formation time the issue allows (15 s at 11,
    /// growing linearly) plus steady flight after it.
    pub fn duration_s(&self) -> f64 {
        (40.0 + 2.0 * self.start.count() as f64).round()
    }

    /// Is this instant a success for the family's size: one V or echelon up to
    /// [`ONE_FORMATION_MAX_N`], else at least [`SEATED_TARGET`] seated (several V's allowed).
    pub fn formed(&self, f: &Formation) -> bool {
        if self.start.count() <= ONE_FORMATION_MAX_N {
            f.is_one_formation()
        } else {
            f.shape != Shape::Line && f.seated_share() >= SEATED_TARGET
        }
    }

    /// The scenario of one seed on the base file (its parameters and controller); the join
    /// variant needs the flock's state at the join, `joiner` (world x, y, m).
    fn scenario_file(
        &self,
        base: &ScenarioFile,
        seed: u64,
        joiner: Option<(f64, f64)>,
    ) -> ScenarioFile {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x726f_6275_7374);
        let theta_g = base.controller.theta_g;
        let (s, c) = theta_g.sin_cos();
        let agents: Vec<AgentConfig> = self
            .start
            .place(&mut rng)
            .into_iter()
            .enumerate()
            .map(|(k, (x, y, h))| AgentConfig {
                id: format!("a{k}"),
                x: x * c - y * s,
                y: x * s + y * c,
                heading: Some(theta_g + h),
                speed: None,
                join_s: 0.0,
                leave_s: None,
                params: Default::default(),
            })
            .collect();
        let duration_s = self.duration_s();
        let mut file = ScenarioFile {
            name: self.name.clone(),
            duration_s,
            seed,
            line_abreast: None,
            agents,
            leave: Vec::new(),
            perception: None,
            ..base.clone()
        };
        match self.variant {
            Variant::Clean => {}
            Variant::Perception => {
                file.perception = Some(Perception {
                    position_noise_m: NOISE_M,
                    delay_s: DELAY_S,
                })
            }
            Variant::LeaveJoin => {
                let n = file.agents.len();
                let who = rng.gen_range(0..n);
                file.leave.push(LeaveEvent {
                    id: format!("a{who}"),
                    at_s: (duration_s / 3.0).round(),
                });
                if let Some((x, y)) = joiner {
                    file.agents.push(AgentConfig {
                        id: "joiner".into(),
                        x,
                        y,
                        heading: Some(theta_g),
                        speed: None,
                        join_s: self.join_s(),
                        leave_s: None,
                        params: Default::default(),
                    });
                }
            }
        }
        file
    }

    /// When the joiner of [`Variant::LeaveJoin`] appears, s.
    pub fn join_s(&self) -> f64 {
        (self.duration_s() / 2.0).round()
    }

    /// The scenario of one seed as YAML (to rerun a row alone with `anseroids sim`).
    pub fn scenario_yaml(&self, base: &ScenarioFile, seed: u64) -> Result<String, RunError> {
        let file = self.resolved(base, seed)?;
        serde_yaml_ng::to_string(&file).map_err(|e| RunError::Yaml(e.to_string()))
    }

    /// The scenario file of one seed, with the joiner placed from a run up to its join.
    fn resolved(&self, base: &ScenarioFile, seed: u64) -> Result<ScenarioFile, RunError> {
        let first = self.scenario_file(base, seed, None);
        if self.variant != Variant::LeaveJoin {
            return Ok(first);
        }
        // Fly the flock up to the join (everything before it is the same run), then place the
        // joiner 2μ behind and 2b outside the rearmost drone there.
        let t_join = self.join_s();
        let probe = ScenarioFile {
            duration_s: t_join,
            ..first.clone()
        };
        let sc = Scenario::from_file(probe, Path::new(&self.name))?;
        let mut sim = crate::Simulator::new(&sc);
        let steps = sim.total_steps();
        for _ in 0..steps {
            sim.step_control_only()
                .map_err(|e| RunError::Sim(e.to_string()))?;
        }
        let (sn, cs) = base.controller.theta_g.sin_cos();
        let local = |p: &model::Vector2<f64>| (p.x * cs + p.y * sn, -p.x * sn + p.y * cs);
        let present: Vec<(f64, f64)> = sim
            .agents
            .iter()
            .filter(|a| a.active)
            .map(|a| local(&a.state.pos))
            .collect();
        let rear = present
            .iter()
            .copied()
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap_or((0.0, 0.0));
        let centre = present.iter().map(|p| p.1).sum::<f64>() / present.len().max(1) as f64;
        let (mu, b) = (base.params.mu, base.params.b);
        let side = if rear.1 >= centre { 1.0 } else { -1.0 };
        let (x, y) = (rear.0 - 2.0 * mu, rear.1 + side * 2.0 * b);
        Ok(self.scenario_file(base, seed, Some((x * cs - y * sn, x * sn + y * cs))))
    }
}

/// The families of issue 23, each clean and with noisy, delayed perception, and the
/// leave-and-join variant on a few of them.
pub fn standard_families() -> Vec<Family> {
    let mut starts = Vec::new();
    for n in [2, 3, 5, 7, 8, 9, 11, 15, 21, 31, 50] {
        starts.push(Start::Line { n, spacing_m: 0.5 });
    }
    for n in [5, 11] {
        for spacing_m in [0.35, 0.75, 1.0] {
            starts.push(Start::Line { n, spacing_m });
        }
    }
    for (rows, cols) in [(2, 3), (2, 4), (3, 3), (2, 5), (4, 4), (5, 5)] {
        starts.push(Start::Grid {
            rows,
            cols,
            spacing_m: 0.5,
        });
    }
    for n in [5, 8, 12] {
        starts.push(Start::Scattered { n, min_gap_m: 0.5 });
    }
    let mut out = Vec::new();
    for s in &starts {
        out.push(Family::new(*s, Variant::Clean));
        out.push(Family::new(*s, Variant::Perception));
    }
    for s in [
        Start::Line {
            n: 5,
            spacing_m: 0.5,
        },
        Start::Line {
            n: 11,
            spacing_m: 0.5,
        },
        Start::Line {
            n: 21,
            spacing_m: 0.5,
        },
        Start::Grid {
            rows: 3,
            cols: 3,
            spacing_m: 0.5,
        },
    ] {
        out.push(Family::new(s, Variant::LeaveJoin));
    }
    out
}

/// A run that could not be made or flown.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("simulation: {0}")]
    Sim(String),
    #[error("scenario as YAML: {0}")]
    Yaml(String),
    #[error("writing {0}: {1}")]
    Io(String, #[source] std::io::Error),
}

/// The figures of one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunFigures {
    pub family: String,
    pub seed: u64,
    pub agents: usize,
    /// The final instant's shape and counts.
    pub final_formation: Formation,
    /// Success at the end ([`Family::formed`]).
    pub formed: bool,
    /// Start of the final uninterrupted run of formed samples, s.
    pub formed_at_s: Option<f64>,
    /// Non-front agents seated and saving drag over the last 5 s, as a share.
    pub seated_saving_share: f64,
    /// Smallest saving of a seated follower over the last 5 s, %.
    pub seated_saving_min_pct: Option<f64>,
    /// Closest approach of any two drones over the run, m.
    pub min_separation_m: f64,
    /// Smallest share of the time after formation a follower keeps within ±25 % of the
    /// front agent's speed.
    pub steady_min: Option<f64>,
}

fn figures(family: &Family, seed: u64, r: &RunResult) -> RunFigures {
    let s = &r.summary;
    let formed_at_s = {
        let mut t = None;
        for (ts, f) in r.formations.iter().rev() {
            if family.formed(f) {
                t = Some(*ts);
            } else {
                break;
            }
        }
        t
    };
    let final_formation = r.formations.last().map(|f| f.1).unwrap_or(Formation {
        shape: Shape::Line,
        present: 0,
        fronts: 0,
        seated: 0,
    });
    let present: Vec<_> = s
        .agents_detail
        .iter()
        .filter(|a| a.left_s.is_none_or(|l| l > s.duration_s))
        .collect();
    let seated: Vec<f64> = present
        .iter()
        .filter(|a| {
            a.leader.is_some() && a.final_W > 0.0 && a.offset_x_over_mu.is_some_and(|x| x <= -0.5)
        })
        .map(|a| a.energy_saving_pct)
        .collect();
    let non_front = present.iter().filter(|a| a.leader.is_some()).count();
    let saving = seated.iter().filter(|x| **x > 0.0).count();
    let mut details = s.agents_detail.clone();
    let instants = paced_instants(&r.rows, s.params.theta_g);
    let (_, steady_min) = pace_figures(&instants, formed_at_s, &mut details);
    RunFigures {
        family: family.name.clone(),
        seed,
        agents: s.agents,
        final_formation,
        formed: r.formations.last().is_some_and(|f| family.formed(&f.1)),
        formed_at_s,
        seated_saving_share: if non_front == 0 {
            1.0
        } else {
            saving as f64 / non_front as f64
        },
        seated_saving_min_pct: seated.iter().copied().reduce(f64::min),
        min_separation_m: s.min_separation_m,
        steady_min,
    }
}

/// Flies every family over `seeds` on the base scenario, on `threads` threads; results in
/// (family, seed) order.
pub fn run_matrix(
    base: &ScenarioFile,
    families: &[Family],
    seeds: &[u64],
    threads: usize,
) -> Vec<Result<RunFigures, String>> {
    let jobs: Vec<(&Family, u64)> = families
        .iter()
        .flat_map(|f| seeds.iter().map(move |&s| (f, s)))
        .collect();
    // Largest first, so the long runs do not end the pool alone.
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    order.sort_by_key(|&k| std::cmp::Reverse(jobs[k].0.start.count()));
    let results = par_map(&order, threads, |&k| {
        let (family, seed) = jobs[k];
        let file = family
            .resolved(base, seed)
            .map_err(|e| format!("{}: {e}", family.name))?;
        let sc = Scenario::from_file(file, Path::new(&family.name))
            .map_err(|e| format!("{}: {e}", family.name))?;
        let r = crate::run(&sc, &mut |_, _| {}).map_err(|e| format!("{}: {e}", family.name))?;
        Ok(figures(family, seed, &r))
    });
    let mut out: Vec<Option<Result<RunFigures, String>>> = (0..jobs.len()).map(|_| None).collect();
    for (k, r) in order.into_iter().zip(results) {
        out[k] = Some(r);
    }
    out.into_iter().flatten().collect()
}

/// One family's figures over its seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FamilyRow {
    pub family: String,
    pub variant: Variant,
    pub agents: usize,
    pub runs: usize,
    /// Runs that ended formed ([`Family::formed`]).
    pub formed: usize,
    /// Smallest and median seated-and-saving share over the runs.
    pub seated_min: f64,
    pub seated_median: f64,
    /// Runs whose seated-and-saving share reaches [`SEATED_TARGET`].
    pub seated_runs: usize,
    /// Fewest and most fronts at the end.
    pub fronts: (usize, usize),
    /// Median and largest time to formation over the runs that formed, s.
    pub formed_at_median_s: Option<f64>,
    pub formed_at_max_s: Option<f64>,
    /// Closest approach over every run, m.
    pub min_separation_m: f64,
    /// Smallest and median steadiness over the runs that formed.
    pub steady_min: Option<f64>,
    pub steady_median: Option<f64>,
    /// Smallest saving of a seated follower over every run, %.
    pub saving_min_pct: Option<f64>,
}

fn median(mut xs: Vec<f64>) -> Option<f64> {
    if xs.is_empty() {
        return None;
    }
    xs.sort_by(f64::total_cmp);
    let n = xs.len();
    Some(if n % 2 == 1 {
        xs[n / 2]
    } else {
        0.5 * (xs[n / 2 - 1] + xs[n / 2])
    })
}

/// The runs grouped by family, in the order of `families`.
pub fn summarise_by_family(families: &[Family], runs: &[RunFigures]) -> Vec<FamilyRow> {
    families
        .iter()
        .filter_map(|f| {
            let rs: Vec<&RunFigures> = runs.iter().filter(|r| r.family == f.name).collect();
            if rs.is_empty() {
                return None;
            }
            let seated: Vec<f64> = rs.iter().map(|r| r.seated_saving_share).collect();
            let times: Vec<f64> = rs.iter().filter_map(|r| r.formed_at_s).collect();
            Some(FamilyRow {
                family: f.name.clone(),
                variant: f.variant,
                agents: f.start.count(),
                runs: rs.len(),
                formed: rs.iter().filter(|r| r.formed).count(),
                seated_min: seated.iter().copied().fold(f64::INFINITY, f64::min),
                seated_runs: seated.iter().filter(|x| **x >= SEATED_TARGET).count(),
                seated_median: median(seated).unwrap_or(0.0),
                fronts: (
                    rs.iter()
                        .map(|r| r.final_formation.fronts)
                        .min()
                        .unwrap_or(0),
                    rs.iter()
                        .map(|r| r.final_formation.fronts)
                        .max()
                        .unwrap_or(0),
                ),
                formed_at_median_s: median(times.clone()),
                formed_at_max_s: times.iter().copied().reduce(f64::max),
                min_separation_m: rs
                    .iter()
                    .map(|r| r.min_separation_m)
                    .fold(f64::INFINITY, f64::min),
                steady_min: rs
                    .iter()
                    .filter(|r| r.formed)
                    .filter_map(|r| r.steady_min)
                    .reduce(f64::min),
                steady_median: median(
                    rs.iter()
                        .filter(|r| r.formed)
                        .filter_map(|r| r.steady_min)
                        .collect(),
                ),
                saving_min_pct: rs
                    .iter()
                    .filter_map(|r| r.seated_saving_min_pct)
                    .reduce(f64::min),
            })
        })
        .collect()
}

/// The family rows as a Markdown table.
pub fn to_markdown(rows: &[FamilyRow]) -> String {
    let opt = |x: Option<f64>, d: usize| x.map_or("–".to_string(), |x| format!("{x:.d$}"));
    let mut out = String::from(
        "| family | N | formed | seated share (min / median) | fronts | time to formation (median / max), s | closest approach, m | steadiness (min) | follower saving (min), % |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let fronts = if r.fronts.0 == r.fronts.1 {
            r.fronts.0.to_string()
        } else {
            format!("{}–{}", r.fronts.0, r.fronts.1)
        };
        out += &format!(
            "| {} | {} | {} / {} | {:.0} % / {:.0} % | {} | {} / {} | {:.2} | {} | {} |\n",
            r.family,
            r.agents,
            r.formed,
            r.runs,
            100.0 * r.seated_min,
            100.0 * r.seated_median,
            fronts,
            opt(r.formed_at_median_s, 1),
            opt(r.formed_at_max_s, 1),
            r.min_separation_m,
            opt(r.steady_min.map(|x| 100.0 * x), 1),
            opt(r.saving_min_pct, 1),
        );
    }
    out
}

/// One target of issue 23 judged on the matrix: met, or the families that fall short and by
/// how much.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TargetCheck {
    pub measure: &'static str,
    pub target: &'static str,
    pub met: bool,
    /// `family: figure` for every family short of the target.
    pub short: Vec<String>,
}

/// The time to formation the issue allows at N drones, s: 5 s up to 5, 15 s up to 11, and
/// growing linearly beyond (15·N/11).
pub fn allowed_formation_s(n: usize) -> f64 {
    if n <= 5 {
        5.0
    } else if n <= 11 {
        15.0
    } else {
        15.0 * n as f64 / 11.0
    }
}

/// The targets over the family rows.
pub fn targets(rows: &[FamilyRow]) -> Vec<TargetCheck> {
    let check = |measure, target, short: Vec<String>| TargetCheck {
        measure,
        target,
        met: short.is_empty(),
        short,
    };
    let share = |k: usize, n: usize| k as f64 / n.max(1) as f64;
    vec![
        check(
            "one V or echelon, N ≤ 11",
            "≥ 95 % of runs in every family",
            rows.iter()
                .filter(|r| r.agents <= 11 && share(r.formed, r.runs) < 0.95)
                .map(|r| format!("{}: {} of {}", r.family, r.formed, r.runs))
                .collect(),
        ),
        check(
            "seated share, N ≥ 15",
            "≥ 90 % of non-front agents in ≥ 95 % of runs",
            rows.iter()
                .filter(|r| r.agents >= 15 && share(r.seated_runs, r.runs) < 0.95)
                .map(|r| format!("{}: {} of {} runs", r.family, r.seated_runs, r.runs))
                .collect(),
        ),
        check(
            "closest approach",
            "≥ 0.3 m in every run",
            rows.iter()
                .filter(|r| r.min_separation_m < 0.3)
                .map(|r| format!("{}: {:.2} m", r.family, r.min_separation_m))
                .collect(),
        ),
        check(
            "time to formation",
            "≤ 5 s at N ≤ 5, ≤ 15 s at N ≤ 11, 15·N/11 s beyond (every run from a start; \
             leave+join runs re-form after the join and are not timed)",
            rows.iter()
                .filter(|r| r.variant != Variant::LeaveJoin)
                .filter(|r| {
                    r.formed_at_max_s
                        .is_none_or(|t| t > allowed_formation_s(r.agents))
                })
                .map(|r| match r.formed_at_max_s {
                    Some(t) => format!(
                        "{}: {t:.1} s (allowed {:.1})",
                        r.family,
                        allowed_formation_s(r.agents)
                    ),
                    None => format!("{}: never", r.family),
                })
                .collect(),
        ),
        check(
            "steadiness after formation",
            "followers within ±25 % of the front's speed ≥ 95 % of the time, every run",
            rows.iter()
                .filter(|r| r.steady_min.is_none_or(|s| s < 0.95))
                .map(|r| {
                    format!(
                        "{}: {} (median {})",
                        r.family,
                        r.steady_min
                            .map_or("–".into(), |s| format!("{:.1} %", 100.0 * s)),
                        r.steady_median
                            .map_or("–".into(), |s| format!("{:.1} %", 100.0 * s))
                    )
                })
                .collect(),
        ),
        check(
            "follower saving",
            "≥ 8 % for every seated follower, every run",
            rows.iter()
                .filter(|r| r.saving_min_pct.is_none_or(|s| s < 8.0))
                .map(|r| {
                    format!(
                        "{}: {}",
                        r.family,
                        r.saving_min_pct.map_or("–".into(), |s| format!("{s:.1} %"))
                    )
                })
                .collect(),
        ),
    ]
}

/// The target checks as a Markdown table.
pub fn targets_markdown(checks: &[TargetCheck]) -> String {
    let mut out = String::from("| measure | target | met | short |\n|---|---|---|---|\n");
    for c in checks {
        out += &format!(
            "| {} | {} | {} | {} |\n",
            c.measure,
            c.target,
            if c.met { "yes" } else { "no" },
            if c.short.is_empty() {
                "–".to_string()
            } else {
                c.short.join("; ")
            }
        );
    }
    out
}

/// The runs as CSV (header first), one row a run.
pub fn runs_csv(runs: &[RunFigures]) -> String {
    let opt = |x: Option<f64>| x.map_or(String::new(), |x| format!("{x:.4}"));
    let mut out = String::from(
        "family,seed,agents,final_shape,fronts,seated,present,formed,formed_at_s,seated_saving_share,seated_saving_min_pct,min_separation_m,steady_min\n",
    );
    for r in runs {
        let f = &r.final_formation;
        out += &format!(
            "\"{}\",{},{},{:?},{},{},{},{},{},{:.4},{},{:.4},{}\n",
            r.family,
            r.seed,
            r.agents,
            f.shape,
            f.fronts,
            f.seated,
            f.present,
            r.formed,
            opt(r.formed_at_s),
            r.seated_saving_share,
            opt(r.seated_saving_min_pct),
            r.min_separation_m,
            opt(r.steady_min),
        );
    }
    out
}

/// Runs the matrix on `base` (from `origin`, with the `setting` applied) and writes
/// `dir/ROBUSTNESS.md` (the family table and the targets) and `dir/runs.csv`; returns the
/// family rows and the checks.
pub fn run_and_write(
    base: &ScenarioFile,
    command: &str,
    families: &[Family],
    seeds: &[u64],
    threads: usize,
    dir: &Path,
) -> Result<(Vec<FamilyRow>, Vec<TargetCheck>), RunError> {
    let t0 = std::time::Instant::now();
    let runs: Vec<RunFigures> = run_matrix(base, families, seeds, threads)
        .into_iter()
        .collect::<Result<_, _>>()
        .map_err(RunError::Sim)?;
    let wall = t0.elapsed().as_secs_f64();
    let rows = summarise_by_family(families, &runs);
    let checks = targets(&rows);
    std::fs::create_dir_all(dir).map_err(|e| RunError::Io(dir.display().to_string(), e))?;
    let md = format!(
        "# Robustness matrix\n\n`{command}`: {} runs ({} families × {} seeds) in {wall:.1} s on \
         {threads} threads.\n\n## Targets (issue 23)\n\n{}\n## Families\n\n{}",
        runs.len(),
        families.len(),
        seeds.len(),
        targets_markdown(&checks),
        to_markdown(&rows)
    );
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| RunError::Io(p.display().to_string(), e))
    };
    write("ROBUSTNESS.md", &md)?;
    write("runs.csv", &runs_csv(&runs))?;
    Ok((rows, checks))
}
