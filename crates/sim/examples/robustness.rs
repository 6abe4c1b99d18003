//! The robustness matrix without the ROS stack (issue 23): every family of
//! `sim::robustness::standard_families` (or those whose name contains FILTER) flown over SEEDS
//! on the base scenario's parameters and controller.
//!
//! ```text
//! robustness BASE.yaml SEEDS [FILTER...] [--set key=value ...]
//! ```

use sim::robustness::{run_matrix, standard_families, summarise_by_family, to_markdown};
use sim::scenario::ScenarioFile;
use sim::sweep;
use std::error::Error;
use std::path::Path;

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [base, seeds, rest @ ..] = args.as_slice() else {
        return Err("usage: robustness BASE.yaml SEEDS [FILTER...] [--set key=value ...]".into());
    };
    let mut filters = Vec::new();
    let mut sets = Vec::new();
    let mut it = rest.iter();
    while let Some(a) = it.next() {
        match (a.as_str(), it.clone().next()) {
            ("--set", Some(v)) => {
                sets.push(sweep::parse_set(v)?);
                it.next();
            }
            _ => filters.push(a.clone()),
        }
    }
    let seeds = sweep::parse_seeds(seeds)?;
    let text = std::fs::read_to_string(base)?;
    let setting: Vec<(String, String)> = sets
        .iter()
        .map(|s| (s.key.clone(), s.values[0].clone()))
        .collect();
    let sc = sweep::scenario_with(&text, Path::new(base), &setting, 1)?;
    let file: ScenarioFile = sc.file;
    let families: Vec<_> = standard_families()
        .into_iter()
        .filter(|f| filters.is_empty() || filters.iter().any(|x| f.name.contains(x.as_str())))
        .collect();
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    // ROBUST_SHOW=DIR: fly each family's seeds once more, writing the scenario, summary and
    // figures under DIR/<family>-<seed>/.
    if let Some(dir) = std::env::var_os("ROBUST_SHOW") {
        for f in &families {
            for &seed in &seeds {
                let slug: String = f
                    .name
                    .chars()
                    .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
                    .collect();
                let out = Path::new(&dir).join(format!("{slug}-{seed}"));
                std::fs::create_dir_all(&out)?;
                let yaml = f.scenario_yaml(&file, seed)?;
                std::fs::write(out.join("scenario.yaml"), &yaml)?;
                let sc = sim::Scenario::from_yaml(&yaml, &out.join("scenario.yaml"))?;
                let r = sim::run_on(&sc, &mut |_, _| {}, threads)?;
                sim::run::write_summary(&out.join("summary.json"), &r.summary)?;
                sim::run::write_trajectory(&out.join("trajectory.csv"), &r)?;
                sim::figures::write_all(
                    &out,
                    &f.name,
                    &sc.file.params,
                    sc.controller.theta_g,
                    &r,
                    false,
                )?;
                eprintln!("{}: {:?}", out.display(), r.formations.last().map(|x| x.1));
            }
        }
        return Ok(());
    }
    let t0 = std::time::Instant::now();
    let runs: Vec<_> = run_matrix(&file, &families, &seeds, threads)
        .into_iter()
        .collect::<Result<_, _>>()?;
    if std::env::var_os("ROBUST_RUNS").is_some() {
        for r in &runs {
            println!(
                "{:32} seed {:2} {:?} fronts {} seated {}/{} formed {} at {:?} sep {:.3} steady {:?} save {:?}",
                r.family, r.seed, r.final_formation.shape, r.final_formation.fronts,
                r.final_formation.seated, r.final_formation.present, r.formed, r.formed_at_s,
                r.min_separation_m, r.steady_min, r.seated_saving_min_pct
            );
        }
    }
    let rows = summarise_by_family(&families, &runs);
    print!("{}", to_markdown(&rows));
    println!();
    print!(
        "{}",
        sim::robustness::targets_markdown(&sim::robustness::targets(&rows))
    );
    eprintln!("{} runs in {:.1} s", runs.len(), t0.elapsed().as_secs_f64());
    Ok(())
}
