//! The `anseroids` command line: raw arguments parsed by clap, then dispatched.

use crate::launch;
use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use sim::run::{write_summary, write_trajectory};
use sim::Scenario;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "anseroids",
    version,
    about = "Emergent V-formation flight (Beaver et al.) for drone fleets"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Simulate a scenario offline (no ROS) and write summary.json, trajectory.csv and plots.
    Sim {
        /// Scenario file (YAML), e.g. config/flock11.yaml.
        config: PathBuf,
        /// Output folder (created).
        #[arg(long, default_value = "runs/sim")]
        out: PathBuf,
        /// Override the scenario's random seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Skip the PNG plots.
        #[arg(long)]
        no_plots: bool,
    },
    /// Simulate a scenario over seeds and settings on every core; print a table (shape, time
    /// to V, follower savings, closest approach) and write it as CSV.
    Sweep {
        /// Scenario file (YAML), e.g. config/testbed5.yaml.
        config: PathBuf,
        /// Seeds: N, A..B (inclusive) or a comma list.
        #[arg(long, default_value = "1..12")]
        seeds: String,
        /// Override a key of the file, e.g. `controller.rho=-2,-4` (one setting per value;
        /// several `--set` give every combination).
        #[arg(long = "set", value_name = "KEY=VALUE[,VALUE...]")]
        set: Vec<String>,
        /// CSV output (its folder is created).
        #[arg(long, default_value = "runs/sweep.csv")]
        out: PathBuf,
        /// Worker threads (default: every core).
        #[arg(long)]
        jobs: Option<usize>,
    },
    /// Fly the robustness matrix (issue 23) offline on every core: lines abreast of 2 to 50,
    /// other spacings, grids, scattered drones, with noise and delay, with a drone leaving and
    /// one joining; print each family's figures and the targets; write ROBUSTNESS.md and
    /// runs.csv.
    Robustness {
        /// Scenario whose parameters and controller every run flies (its agents are replaced).
        #[arg(default_value = "config/testbed5.yaml")]
        base: PathBuf,
        /// Seeds: N, A..B (inclusive) or a comma list.
        #[arg(long, default_value = "1..12")]
        seeds: String,
        /// Only the families whose name contains one of these (e.g. `grid`, `line 50`).
        #[arg(long = "family")]
        family: Vec<String>,
        /// Override a key of the base file, e.g. `controller.rho=-4` (one value).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Output folder (created).
        #[arg(long, default_value = "runs/robustness")]
        out: PathBuf,
        /// Worker threads (default: every core).
        #[arg(long)]
        jobs: Option<usize>,
    },
    /// Regenerate every result of the paper offline (no ROS) and write REPORT.md, report.json
    /// and the PNGs: for each claim the paper's value, ours, the command and a verdict.
    Reproduce {
        /// Output folder (created).
        #[arg(long, default_value = "runs/reproduce")]
        out: PathBuf,
        /// Worker threads (default: every core).
        #[arg(long)]
        jobs: Option<usize>,
        /// The scenario files' folder (pair.yaml, flock11.yaml, …).
        #[arg(long, default_value = "config")]
        config: PathBuf,
    },
    /// Tabulate the wake of one leader at the origin heading +x (scenario's parameters).
    Field {
        config: PathBuf,
        /// Output CSV; a PNG map is written beside it.
        #[arg(long, default_value = "field.csv")]
        out: PathBuf,
        /// Grid points per axis (x from −(μ + 4σ) to +2σ, y from −6b to +6b).
        #[arg(long, default_value_t = 201)]
        resolution: usize,
    },
    /// Fly a fleet file's ROS 2 node graph (recorder, mock fleet, wake, controllers, bridge)
    /// as child processes, then write summary.json, trajectory.csv and plots from the bag.
    Launch {
        /// Fleet file (YAML), e.g. config/fleet_testbed5.yaml.
        fleet: PathBuf,
        /// Formation flight time, s, once every drone is up (take-off and landing come on top).
        #[arg(
            long,
            default_value_t = 60.0,
            value_parser = node_kit::args::seconds,
            allow_negative_numbers = true
        )]
        duration: f64,
        /// Output folder: bag/, logs/, summary.json, trajectory.csv, plots.
        #[arg(long, default_value = "runs/launch")]
        out: PathBuf,
        /// ROS domain for every node (default: $ROS_DOMAIN_ID, else 0; a mock fleet gets a free
        /// domain of its own, so a demo never reaches a lab's real drones).
        #[arg(long)]
        domain_id: Option<u16>,
        /// Skip the PNG plots.
        #[arg(long)]
        no_plots: bool,
        /// The controllers run on other hosts (`anseroids node anseroid --fleet F --id ID`
        /// there, same ROS domain): start the recorder, mock fleet, wake node and bridge only.
        #[arg(long)]
        controllers_elsewhere: bool,
        /// Group the nodes into processes: per_node, per_host (wake + controllers composed on
        /// one DDS participant) or per_host_with_bridge (default: the fleet file's
        /// `fleet.processes`, else per_node).
        #[arg(long, value_parser = parse_processes)]
        processes: Option<fleet::fleet_file::Processes>,
        /// Every node takes its time from /clock (`--ros-args -p use_sim_time:=true`; as the
        /// fleet file's `fleet.use_sim_time`); with the mock fleet, the mock publishes it.
        #[arg(long)]
        use_sim_time: bool,
        /// With the mock fleet: run the simulation at this many sim s per real s (0.5: half
        /// speed), on sim time (implies --use-sim-time).
        #[arg(long)]
        clock_rate: Option<f64>,
    },
    /// Run one node of the suite in this process (see `anseroids node <name> --help`).
    Node {
        #[command(subcommand)]
        node: NodeCmd,
    },
}

/// The nodes `anseroids node` runs; each takes the same arguments as its own binary.
#[derive(Subcommand)]
enum NodeCmd {
    /// One drone's flocking controller (binary `anseroid_node`).
    #[command(name = "anseroid", alias = "anseroid_node")]
    Anseroid(anseroid_node::NodeArgs),
    /// The wake field of every drone (binary `wake_sim_node`).
    #[command(name = "wake-sim", aliases = ["wake_sim", "wake_sim_node"])]
    WakeSim(wake_sim_node::NodeArgs),
    /// Simulated Crazyflies behind crazyswarm2's interface (binary `mock_fleet`).
    #[command(name = "mock-fleet", alias = "mock_fleet")]
    MockFleet(mock_fleet::NodeArgs),
    /// Unicycle commands → Crazyflie setpoints, sequencing and lab safety (binary `fleet_bridge`).
    #[command(name = "fleet-bridge", alias = "fleet_bridge")]
    FleetBridge(fleet_bridge::NodeArgs),
    /// Records every suite topic into a rosbag2 folder (binary `recorder`).
    #[command(name = "recorder")]
    Recorder(recorder::RecorderArgs),
    /// Several nodes in this process on one DDS participant (ROS 2 composition): controllers,
    /// and optionally the wake node and the bridge, each its own ROS node on its own thread.
    #[command(name = "composed")]
    Composed(crate::compose::ComposedArgs),
}

fn parse_processes(s: &str) -> Result<fleet::fleet_file::Processes, String> {
    s.parse()
}

pub fn main() -> ExitCode {
    // ROS arguments first (`anseroids node NAME ... --ros-args ...`): they shape the logging
    let argv = ros_io::ros_args::init_or_exit();
    node_kit::logging::init_logging_with(
        ros_io::rosout::layer(),
        ros_io::ros_args::process_args().log_level(""),
    );
    let cli = Cli::parse_from(argv);
    let res = match cli.cmd {
        Cmd::Sim {
            config,
            out,
            seed,
            no_plots,
        } => sim(&config, &out, seed, !no_plots),
        Cmd::Field {
            config,
            out,
            resolution,
        } => field(&config, &out, resolution),
        Cmd::Sweep {
            config,
            seeds,
            set,
            out,
            jobs,
        } => sweep(&config, &seeds, &set, &out, jobs),
        Cmd::Robustness {
            base,
            seeds,
            family,
            set,
            out,
            jobs,
        } => robustness(&base, &seeds, &family, &set, &out, jobs),
        Cmd::Reproduce { out, jobs, config } => reproduce(&out, jobs, &config),
        Cmd::Launch {
            fleet,
            duration,
            out,
            domain_id,
            no_plots,
            controllers_elsewhere,
            processes,
            use_sim_time,
            clock_rate,
        } => {
            if let Some(r) = clock_rate.filter(|r| !(r.is_finite() && (1e-3..=1e3).contains(r))) {
                eprintln!("error: --clock-rate must be in 0.001..=1000 sim s per real s (got {r})");
                return ExitCode::from(2);
            }
            let opts = launch::LaunchOptions {
                fleet,
                duration_s: duration,
                out,
                domain_id,
                plots: !no_plots,
                exe: None,
                local_controllers: !controllers_elsewhere,
                processes,
                use_sim_time,
                clock_rate,
            };
            return match launch::launch(&opts) {
                Ok(r) => {
                    for (name, status) in &r.unexpected_exits {
                        eprintln!("[launch] during the run {name} died ({status})");
                    }
                    ExitCode::from(r.exit_code())
                }
                Err(e) => {
                    eprintln!("error: {e:#}");
                    ExitCode::from(2)
                }
            };
        }
        Cmd::Node { node: n } => return node(n),
    };
    match res {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn robustness(
    base: &Path,
    seeds: &str,
    family: &[String],
    set: &[String],
    out: &Path,
    jobs: Option<usize>,
) -> Result<()> {
    use sim::{robustness as rb, sweep};
    let seeds = sweep::parse_seeds(seeds)?;
    let mut setting = Vec::new();
    for a in set {
        let s = sweep::parse_set(a)?;
        if s.values.len() != 1 {
            anyhow::bail!("--set {a:?}: the matrix takes one value per key");
        }
        setting.push((s.key, s.values[0].clone()));
    }
    let text =
        std::fs::read_to_string(base).with_context(|| format!("reading {}", base.display()))?;
    let file = sweep::scenario_with(&text, base, &setting, 1)?.file;
    let families: Vec<rb::Family> = rb::standard_families()
        .into_iter()
        .filter(|f| family.is_empty() || family.iter().any(|x| f.name.contains(x.as_str())))
        .collect();
    if families.is_empty() {
        anyhow::bail!("--family {family:?}: no family of the matrix matches");
    }
    let threads = jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    eprintln!(
        "{} families × {} seeds on {threads} threads (base {})",
        families.len(),
        seeds.len(),
        base.display()
    );
    let (rows, checks) = rb::run_and_write(&file, &command, &families, &seeds, threads, out)?;
    print!("{}", rb::to_markdown(&rows));
    println!();
    print!("{}", rb::targets_markdown(&checks));
    eprintln!("written to {}", out.join("ROBUSTNESS.md").display());
    Ok(())
}

fn sweep(
    config: &Path,
    seeds: &str,
    set: &[String],
    out: &Path,
    jobs: Option<usize>,
) -> Result<()> {
    use sim::sweep;
    let seeds = sweep::parse_seeds(seeds)?;
    let sets = set
        .iter()
        .map(|a| sweep::parse_set(a))
        .collect::<Result<Vec<_>, _>>()?;
    let text =
        std::fs::read_to_string(config).with_context(|| format!("reading {}", config.display()))?;
    let work = sweep::jobs(&text, config, &sets, &seeds)?;
    let threads = jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    let runs = work.len();
    eprintln!("{runs} runs of {} on {threads} threads", config.display());
    let t0 = std::time::Instant::now();
    let mut rows = Vec::new();
    for r in sweep::run_all(work, threads) {
        rows.push(r.map_err(|e| anyhow::anyhow!("a run failed: {e}"))?);
    }
    print!("{}", sweep::to_table(&rows));
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    std::fs::write(out, sweep::to_csv(&rows))
        .with_context(|| format!("writing {}", out.display()))?;
    eprintln!(
        "{runs} runs in {:.1} s; table written to {}",
        t0.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}

fn reproduce(out: &Path, jobs: Option<usize>, config: &Path) -> Result<()> {
    let jobs = jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    let ctx = paper::StudyContext {
        out: out.to_path_buf(),
        jobs,
        config_dir: config.to_path_buf(),
    };
    eprintln!(
        "reproducing the paper from {} on {jobs} threads into {}",
        config.display(),
        out.display()
    );
    let report = paper::reproduce(&ctx).context("reproducing the paper")?;
    paper::render::write(&report, out).context("writing the report")?;
    println!("{}", paper::render::summary_line(&report, out));
    Ok(())
}

fn load(config: &Path) -> Result<Scenario> {
    Ok(Scenario::load(config)?)
}

fn sim(config: &Path, out: &Path, seed: Option<u64>, plots: bool) -> Result<()> {
    let scenario = Scenario::load_with_seed(config, seed)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let tty = std::io::stderr().is_terminal();
    let mut last_pct = u64::MAX;
    let mut progress = |done: u64, total: u64| {
        if tty {
            let pct = done * 100 / total.max(1);
            if pct != last_pct {
                last_pct = pct;
                let bar = "#".repeat((pct / 2) as usize);
                eprint!("\r[{bar:<50}] {pct:3}%  {done}/{total} steps");
                if done == total {
                    eprintln!();
                }
            }
        }
    };
    let (name, params) = (&scenario.file.name, &scenario.file.params);
    // Work that does not wait for the run goes on threads: the span profile (the model
    // alone) while the flock flies, trajectory.csv while the run's figures are drawn.
    let span = plots.then(|| {
        let (out, name, params) = (out.to_path_buf(), name.clone(), *params);
        std::thread::spawn(move || sim::figures::write_span_profile(&out, &name, &params))
    });
    let t0 = std::time::Instant::now();
    // Each step's agents are planned on every core (the same flock, bit for bit).
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let result = sim::run_on(&scenario, &mut progress, threads)
        .with_context(|| format!("simulating {}", config.display()))?;
    let wall = t0.elapsed().as_secs_f64();
    std::thread::scope(|s| -> Result<()> {
        let csv = s.spawn(|| write_trajectory(&out.join("trajectory.csv"), &result));
        write_summary(&out.join("summary.json"), &result.summary)
            .context("writing summary.json")?;
        if plots {
            let theta_g = scenario.controller.theta_g;
            sim::figures::write_all(out, name, params, theta_g, &result, false)
                .context("drawing plots")?;
        }
        csv.join()
            .map_err(|_| anyhow::anyhow!("the trajectory.csv thread panicked"))?
            .context("writing trajectory.csv")
    })?;
    if let Some(span) = span {
        span.join()
            .map_err(|_| anyhow::anyhow!("the span_profile.png thread panicked"))?
            .context("drawing span_profile.png")?;
    }
    let s = &result.summary;
    tracing::info!(
        scenario = %s.scenario, agents = s.agents, shape = ?s.final_shape,
        emergence_s = ?s.emergence_time_s, relaxed = s.relaxed_fraction,
        wall_s = format!("{wall:.2}"), out = %out.display(), "simulation done"
    );
    println!(
        "{}",
        serde_json::to_string_pretty(&serde_json::json!({
            "scenario": s.scenario, "final_shape": s.final_shape, "emergence_time_s": s.emergence_time_s,
            "followers_in_upwash": s.followers_in_upwash, "relaxed_fraction": s.relaxed_fraction,
            "flock_speed_final": s.flock_speed_final, "out": out.display().to_string(),
        }))?
    );
    Ok(())
}

fn field(config: &Path, out: &Path, resolution: usize) -> Result<()> {
    let scenario = load(config)?;
    if !(3..=2001).contains(&resolution) {
        anyhow::bail!("--resolution must be in 3..=2001, got {resolution}");
    }
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    sim::figures::write_field(out, &scenario, resolution)
        .with_context(|| format!("writing {}", out.display()))?;
    println!("{}", out.display());
    Ok(())
}

/// `anseroids node <name> [args]`: runs one node in this process. Exit code: the node's
/// (the bridge's documented codes), 1 for any other node error.
fn node(n: NodeCmd) -> ExitCode {
    let (name, res) = match n {
        NodeCmd::Anseroid(a) => ("anseroid", anseroid_node::run(a)),
        NodeCmd::WakeSim(a) => ("wake_sim", wake_sim_node::run(a)),
        NodeCmd::MockFleet(a) => ("mock_fleet", mock_fleet::run(a)),
        NodeCmd::FleetBridge(a) => {
            let r = fleet_bridge::run(a);
            let code = fleet_bridge::exit_code(&r);
            if let Err(e) = &r {
                eprintln!("fleet_bridge: {e:#}");
            }
            return ExitCode::from(u8::try_from(code).unwrap_or(1));
        }
        NodeCmd::Recorder(a) => ("recorder", recorder::run(a)),
        NodeCmd::Composed(a) => {
            return match crate::compose::run(&a) {
                Ok(code) => ExitCode::from(code),
                Err(e) => {
                    eprintln!("composed: {e:#}");
                    ExitCode::FAILURE
                }
            }
        }
    };
    match res {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{name}: {e:#}");
            ExitCode::FAILURE
        }
    }
}
