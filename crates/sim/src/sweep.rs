//! Seed and setting sweeps over one scenario, run on every core: the figures behind the
//! The seed rates of docs/emergence.md come from here (`anseroids sweep`).
//!
//! A setting is a list of overrides of the scenario file, each a dotted key path and a YAML
//! value (`controller.rho=-2`); `--set key=a,b,c` gives one setting per value, several `--set`
//! their product. Every run is an ordinary [`crate::run()`] of the overridden file, validated the
//! same way (an override that makes the file invalid is an error naming the key).

use crate::analysis::Shape;
use crate::scenario::Scenario;
use model::config::ConfigError;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// A sweep that cannot be set up.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A `--set` argument that is not `key=value[,value...]`.
    #[error("--set {arg:?}: {reason}")]
    BadSet {
        /// The argument as given.
        arg: String,
        /// Why.
        reason: String,
    },
    /// A seed range that is not `N`, `A..B` (inclusive) or a comma list.
    #[error("--seeds {0:?}: give N, A..B (inclusive) or a comma list, at most 10,000 seeds")]
    BadSeeds(String),
    /// The scenario file, or the file an override made of it, is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
}

/// One `--set`: a dotted key path and the values it takes.
#[derive(Debug, Clone, PartialEq)]
pub struct SetArg {
    /// e.g. `controller.rho`.
    pub key: String,
    /// YAML values, e.g. `["-2", "-4"]`.
    pub values: Vec<String>,
}

/// Parses `key=value[,value...]`.
pub fn parse_set(arg: &str) -> Result<SetArg, SweepError> {
    let bad = |reason: &str| SweepError::BadSet {
        arg: arg.into(),
        reason: reason.into(),
    };
    let (key, values) = arg
        .split_once('=')
        .ok_or_else(|| bad("expected key=value"))?;
    let key = key.trim();
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(bad("empty key or key segment"));
    }
    let values: Vec<String> = values.split(',').map(|v| v.trim().to_string()).collect();
    if values.iter().any(String::is_empty) {
        return Err(bad("empty value"));
    }
    Ok(SetArg {
        key: key.into(),
        values,
    })
}

/// Parses `N`, `A..B` (inclusive) or `a,b,c`.
pub fn parse_seeds(arg: &str) -> Result<Vec<u64>, SweepError> {
    let bad = || SweepError::BadSeeds(arg.into());
    let seeds: Vec<u64> = match arg.split_once("..") {
        Some((a, b)) => {
            let (a, b): (u64, u64) = (
                a.trim().parse().map_err(|_| bad())?,
                b.trim().parse().map_err(|_| bad())?,
            );
            if b < a || b - a >= 10_000 {
                return Err(bad());
            }
            (a..=b).collect()
        }
        None => arg
            .split(',')
            .map(|s| s.trim().parse().map_err(|_| bad()))
            .collect::<Result<_, _>>()?,
    };
    if seeds.is_empty() || seeds.len() > 10_000 {
        return Err(bad());
    }
    Ok(seeds)
}

/// Every combination of the `--set` values (one empty setting when there are none).
pub fn settings(sets: &[SetArg]) -> Vec<Vec<(String, String)>> {
    let mut out = vec![Vec::new()];
    for s in sets {
        out = out
            .into_iter()
            .flat_map(|prefix| {
                s.values.iter().map(move |v| {
                    let mut p = prefix.clone();
                    p.push((s.key.clone(), v.clone()));
                    p
                })
            })
            .collect();
    }
    out
}

/// `key=value` pairs as one label (`-` for none).
pub fn label(setting: &[(String, String)]) -> String {
    if setting.is_empty() {
        return "-".into();
    }
    setting
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The scenario in `text` (from `origin`) with `setting` applied and `seed` as its seed.
pub fn scenario_with(
    text: &str,
    origin: &Path,
    setting: &[(String, String)],
    seed: u64,
) -> Result<Scenario, SweepError> {
    let invalid = |field: &str, reason: String| ConfigError::Invalid {
        file: origin.to_path_buf(),
        field: field.into(),
        reason,
    };
    let mut doc: serde_yaml_ng::Value =
        serde_yaml_ng::from_str(text).map_err(|e| invalid("(top level)", e.to_string()))?;
    for (key, value) in setting {
        let v: serde_yaml_ng::Value = serde_yaml_ng::from_str(value)
            .map_err(|e| invalid(key, format!("--set value {value:?}: {e}")))?;
        let mut node = &mut doc;
        for part in key.split('.') {
            // An absent optional section (`perception`, `controller.leader_switch`) is made
            // on the way down, so `--set perception.delay_s=0.05` works on any file.
            if node.is_null() {
                *node = serde_yaml_ng::Value::Mapping(serde_yaml_ng::Mapping::new());
            }
            let map = node
                .as_mapping_mut()
                .ok_or_else(|| invalid(key, format!("`{part}` is not under a mapping")))?;
            node = map
                .entry(serde_yaml_ng::Value::from(part))
                .or_insert(serde_yaml_ng::Value::Null);
        }
        *node = v;
    }
    let text = serde_yaml_ng::to_string(&doc).map_err(|e| invalid("(top level)", e.to_string()))?;
    Ok(Scenario::from_yaml_with_seed(&text, origin, Some(seed))?)
}

/// Every job of a sweep: each setting of `sets` (see [`settings`]) × each seed, on the
/// scenario in `text` (from `origin`), settings outermost.
pub fn jobs(
    text: &str,
    origin: &Path,
    sets: &[SetArg],
    seeds: &[u64],
) -> Result<Vec<Job>, SweepError> {
    let mut work = Vec::new();
    for setting in settings(sets) {
        for &seed in seeds {
            work.push(Job {
                setting: label(&setting),
                seed,
                scenario: scenario_with(text, origin, &setting, seed)?,
            });
        }
    }
    Ok(work)
}

/// The figures of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRow {
    /// [`label`] of its setting.
    pub setting: String,
    pub seed: u64,
    pub shape: Shape,
    /// Start of the final uninterrupted V/echelon, s.
    pub emergence_s: Option<f64>,
    /// Smallest and largest energy saving of the agents with a leader, %.
    pub follower_saving_pct: Option<(f64, f64)>,
    /// Agents with a leader whose saving is above 0.
    pub followers_saving: usize,
    /// Agents with a leader.
    pub followers: usize,
    /// Closest approach of any two agents, m.
    pub min_separation_m: f64,
    /// The front agent's travel along θ_g at `emergence_s`, m.
    pub leader_travel_m: Option<f64>,
    /// Smallest share of the post-emergence time a follower keeps within ±25 % of the front
    /// agent's speed (`speed_steady_share_min`).
    pub steady_min: Option<f64>,
}

impl SweepRow {
    fn of(setting: String, seed: u64, s: &crate::Summary) -> Self {
        let savings: Vec<f64> = s
            .agents_detail
            .iter()
            .filter(|a| a.leader.is_some())
            .map(|a| a.energy_saving_pct)
            .collect();
        let range = savings.iter().fold(None, |r: Option<(f64, f64)>, &x| {
            Some(r.map_or((x, x), |(lo, hi)| (lo.min(x), hi.max(x))))
        });
        Self {
            setting,
            seed,
            shape: s.final_shape,
            emergence_s: s.emergence_time_s,
            follower_saving_pct: range,
            followers_saving: savings.iter().filter(|x| **x > 0.0).count(),
            followers: savings.len(),
            min_separation_m: s.min_separation_m,
            leader_travel_m: s.leader_travel_at_emergence_m,
            steady_min: s.speed_steady_share_min,
        }
    }

    /// A V or echelon in which every follower saves energy.
    pub fn formed(&self) -> bool {
        matches!(self.shape, Shape::V | Shape::Echelon)
            && self.followers > 0
            && self.followers_saving == self.followers
    }
}

/// The time to the V the per-setting line counts against, s (issue 12: within 5 s).
pub const SOON_S: f64 = 5.0;

/// One run to do.
pub struct Job {
    pub setting: String,
    pub seed: u64,
    pub scenario: Scenario,
}

/// Runs every job on `threads` threads (each job once, results in job order); a failed run
/// is its error text.
pub fn run_all(jobs: Vec<Job>, threads: usize) -> Vec<Result<SweepRow, String>> {
    run_each(&jobs, threads, &|job, res| {
        SweepRow::of(job.setting.clone(), job.seed, &res.summary)
    })
}

/// Runs every job on `threads` threads, largest first as given, and keeps `keep(job, result)`
/// of each (results in job order; a failed run is its error text): the whole run for a caller
/// that draws it, its summary for one that counts.
pub fn run_each<T: Send>(
    jobs: &[Job],
    threads: usize,
    keep: &(dyn Fn(&Job, crate::RunResult) -> T + Sync),
) -> Vec<Result<T, String>> {
    par_map(jobs, threads, |job| {
        crate::run(&job.scenario, &mut |_, _| {})
            .map(|res| keep(job, res))
            .map_err(|e| e.to_string())
    })
}

/// `f` of every item on up to `threads` threads, results in item order (each item's result
/// depends on it alone, so the order of work changes no figure). A panic in `f` propagates.
pub fn par_map<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    f: impl Fn(&T) -> R + Sync,
) -> Vec<R> {
    let next = AtomicUsize::new(0);
    let out: Mutex<Vec<Option<R>>> = Mutex::new((0..items.len()).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..threads.clamp(1, items.len().max(1)) {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::SeqCst);
                let Some(item) = items.get(k) else {
                    break;
                };
                let r = f(item);
                if let Ok(mut all) = out.lock() {
                    all[k] = Some(r);
                }
            });
        }
    });
    // every slot is filled: a thread that panicked has ended the scope with its panic
    out.into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .into_iter()
        .flatten()
        .collect()
}

fn shape_name(s: Shape) -> String {
    serde_json::to_value(s)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_else(|| format!("{s:?}"))
}

fn opt(x: Option<f64>, digits: usize) -> String {
    x.map_or(String::new(), |x| format!("{x:.digits$}"))
}

/// Median of a non-empty slice (sorted in place).
fn median(xs: &mut [f64]) -> f64 {
    xs.sort_by(f64::total_cmp);
    let n = xs.len();
    if n % 2 == 1 {
        xs[n / 2]
    } else {
        0.5 * (xs[n / 2 - 1] + xs[n / 2])
    }
}

/// The rows as CSV (header first).
pub fn to_csv(rows: &[SweepRow]) -> String {
    let mut out = String::from(
        "setting,seed,final_shape,emergence_time_s,follower_saving_min_pct,follower_saving_max_pct,followers_saving,followers,min_separation_m,formed,leader_travel_at_emergence_m,speed_steady_share_min\n",
    );
    for r in rows {
        let (lo, hi) = r
            .follower_saving_pct
            .map_or((String::new(), String::new()), |(a, b)| {
                (format!("{a:.2}"), format!("{b:.2}"))
            });
        out += &format!(
            "\"{}\",{},{},{},{lo},{hi},{},{},{:.3},{},{},{}\n",
            r.setting.replace('"', "'"),
            r.seed,
            shape_name(r.shape),
            r.emergence_s.map_or(String::new(), |t| format!("{t:.1}")),
            r.followers_saving,
            r.followers,
            r.min_separation_m,
            r.formed(),
            opt(r.leader_travel_m, 2),
            opt(r.steady_min, 3),
        );
    }
    out
}

/// A plain-text table: one line per run, then per setting how many runs formed (a V or
/// echelon with every follower saving).
pub fn to_table(rows: &[SweepRow]) -> String {
    let mut out = format!(
        "{:<32} {:>5} {:>10} {:>7} {:>7} {:>16} {:>8} {:>7}\n",
        "setting", "seed", "shape", "V at s", "lead m", "follower saving", "min sep", "steady"
    );
    for r in rows {
        out += &format!(
            "{:<32} {:>5} {:>10} {:>7} {:>7} {:>16} {:>8.3} {:>7}\n",
            r.setting,
            r.seed,
            shape_name(r.shape),
            r.emergence_s.map_or("-".into(), |t| format!("{t:.1}")),
            r.leader_travel_m.map_or("-".into(), |d| format!("{d:.2}")),
            r.follower_saving_pct
                .map_or("-".into(), |(a, b)| format!("{a:.1}…{b:.1} %")),
            r.min_separation_m,
            r.steady_min
                .map_or("-".into(), |x| format!("{:.0} %", 100.0 * x)),
        );
    }
    let mut order: Vec<&str> = Vec::new();
    for r in rows {
        if !order.contains(&r.setting.as_str()) {
            order.push(&r.setting);
        }
    }
    for s in order {
        let of: Vec<&SweepRow> = rows.iter().filter(|r| r.setting == s).collect();
        let formed: Vec<&&SweepRow> = of.iter().filter(|r| r.formed()).collect();
        out += &format!(
            "{s}: formed (V/echelon, every follower saving) in {} of {} runs",
            formed.len(),
            of.len()
        );
        let mut at: Vec<f64> = formed.iter().filter_map(|r| r.emergence_s).collect();
        if !at.is_empty() {
            let soon = at.iter().filter(|t| **t <= SOON_S).count();
            let max = at.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let mut travel: Vec<f64> = formed.iter().filter_map(|r| r.leader_travel_m).collect();
            let steady = formed
                .iter()
                .filter_map(|r| r.steady_min)
                .fold(f64::INFINITY, f64::min);
            out += &format!(
                "; of those, V by {SOON_S} s in {soon}, V at median {:.1} s / max {max:.1} s, lead travel median {}, steady min {}",
                median(&mut at),
                if travel.is_empty() { "-".into() } else { format!("{:.2} m", median(&mut travel)) },
                if steady.is_finite() { format!("{:.0} %", 100.0 * steady) } else { "-".into() },
            );
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair() -> (std::path::PathBuf, String) {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/pair.yaml");
        let text = std::fs::read_to_string(&path).expect("pair.yaml");
        (path, text)
    }

    #[test]
    fn set_arguments_and_seed_ranges_parse_and_bad_ones_are_named() {
        let s = parse_set("controller.rho=-2, -4").expect("valid");
        assert_eq!(s.key, "controller.rho");
        assert_eq!(s.values, vec!["-2", "-4"]);
        assert!(parse_set("rho").is_err());
        assert!(parse_set("a..b=1").is_err());
        assert!(parse_set("a=1,").is_err());
        assert_eq!(parse_seeds("1..3").expect("range"), vec![1, 2, 3]);
        assert_eq!(parse_seeds("7").expect("one"), vec![7]);
        assert_eq!(parse_seeds("2,5").expect("list"), vec![2, 5]);
        assert!(parse_seeds("3..1").is_err());
        assert!(parse_seeds("1..100000").is_err());
        assert!(parse_seeds("x").is_err());
    }

    #[test]
    fn settings_are_the_product_of_the_set_values() {
        let sets = [
            parse_set("a=1,2").expect("a"),
            parse_set("b.c=x,y,z").expect("b"),
        ];
        let all = settings(&sets);
        assert_eq!(all.len(), 6);
        assert_eq!(label(&all[0]), "a=1 b.c=x");
        assert_eq!(label(&all[5]), "a=2 b.c=z");
        assert_eq!(settings(&[]), vec![Vec::<(String, String)>::new()]);
    }

    #[test]
    fn an_override_reaches_the_scenario_and_an_invalid_one_names_its_key() {
        let (path, text) = pair();
        let path = path.as_path();
        let s = scenario_with(&text, path, &[("controller.rho".into(), "-3.5".into())], 4)
            .expect("valid override");
        assert_eq!(s.controller.rho, -3.5);
        assert_eq!(s.file.seed, 4);
        let bad = scenario_with(&text, path, &[("duration_s".into(), "-1".into())], 1);
        let msg = bad.err().map(|e| e.to_string()).unwrap_or_default();
        assert!(msg.contains("duration_s"), "{msg}");
        let unknown = scenario_with(&text, path, &[("controller.nope".into(), "1".into())], 1);
        assert!(unknown.is_err(), "unknown keys are refused as in the file");
        // A key under a section the file does not have makes the section.
        let late = scenario_with(
            &text,
            path,
            &[("perception.delay_s".into(), "0.05".into())],
            1,
        )
        .expect("perception made");
        assert_eq!(late.file.perception.map(|p| p.delay_s), Some(0.05));
    }

    #[test]
    fn a_sweep_runs_every_job_once_in_order_on_several_threads() {
        let (path, text) = pair();
        let path = path.as_path();
        let setting = vec![("duration_s".to_string(), "2".to_string())];
        let jobs: Vec<Job> = (1..=3)
            .map(|seed| Job {
                setting: label(&setting),
                seed,
                scenario: scenario_with(&text, path, &setting, seed).expect("valid"),
            })
            .collect();
        let rows: Vec<SweepRow> = run_all(jobs, 2)
            .into_iter()
            .map(|r| r.expect("ran"))
            .collect();
        assert_eq!(
            rows.iter().map(|r| r.seed).collect::<Vec<_>>(),
            vec![1, 2, 3]
        );
        let csv = to_csv(&rows);
        assert_eq!(csv.lines().count(), 4, "{csv}");
        let header: Vec<&str> = csv.lines().next().unwrap_or_default().split(',').collect();
        let cells: Vec<&str> = csv.lines().nth(1).unwrap_or_default().split(',').collect();
        assert_eq!(header.len(), cells.len(), "{csv}");
        assert_eq!(
            header[header.len() - 2..],
            ["leader_travel_at_emergence_m", "speed_steady_share_min"]
        );
        assert!(to_table(&rows).contains("duration_s=2: formed"));
    }
}
