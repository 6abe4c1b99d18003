//! Latency and CPU benchmark of the ROS 2 graph (not a timed test).
//!
//! `cargo run --release --bin bench_latency -- [--drones 11 | --fleet FILE] [--seconds 20]
//! [--processes per_node|per_host|per_host_with_bridge] [--domain-id N]`
//!
//! Builds an N-drone fleet file from config/fleet_testbed5.yaml (drones 0.5 m apart in y, at
//! 100 Hz), or takes `--fleet`, starts mock_fleet, wake_sim, N anseroid controllers and
//! fleet_bridge as `anseroids node ...` children (composed as `--processes` says: the wake node
//! and the controllers in one `anseroids node composed` process, with or without the bridge),
//! and listens in-process (event-driven, RustDDS receive
//! stamps) to every `/<id>/pose`, `/<id>/cmd_vel` and `/<id>/controller_status` for
//! `--seconds` of formation flight. Reports (wall clock, one host):
//! - pose stamped → cmd_vel received here: for each `/<id>/cmd_vel`, its receive time minus
//!   the header stamp of the newest `/<id>/pose` received here before it (end to end: pose
//!   hop, wake node, wake hop, controller, command hop);
//! - pose stamped → command sent, from `ControllerStatus` (header stamp = when cmd_vel was
//!   published, `pose_stamp` = the own pose the step used): exact, no listener in the path;
//! - pose arrival at the controller node → command leaving it (`pose_to_cmd_us`): the
//!   in-node measure (it includes waiting for the wake node's field computed from that pose),
//!   split into that wait (wake stage) and the controller's own part (`trigger_to_cmd_us`);
//! - the controller's solve time (`solve_time_us`) and what triggered its steps;
//! - the command rate each drone got (cmd_vel received here per second: the slowest drone and
//!   the median);
//! - CPU (user + system, `/proc/<pid>/stat`) of every child and of this listener over the run;
//! - the DDS samples each process took per control period (from its `ros_io::stats` log lines),
//!   by message type, and their sum over the graph: the deliveries per cycle;
//! - the load average (/proc/loadavg) before and after.
//!
//! `--pose-source mocap` flies the generated fleet on `/poses` (one NamedPoseArray per mock
//! frame) instead of `/<id>/pose`.

use std::collections::HashMap;
use std::path::PathBuf;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anseroids::launch::procs;
use anyhow::Context as _;
use clap::Parser;
use fleet::fleet_file::Processes;
use fleet::PoseSource;
use msg::anseroids_msgs::msg::ControllerStatus;
use msg::geometry_msgs::msg::{PoseStamped, Twist};
use msg::motion_capture_tracking_interfaces::msg::NamedPoseArray;
use ros_io::{qos, Waiter};

/// Command line of `bench_latency`.
#[derive(Debug, Parser)]
#[command(
    name = "bench_latency",
    about = "Latency and CPU of the ROS 2 node graph: pose → command, per stage, per process"
)]
struct Args {
    /// Drones in the generated fleet file (0.5 m apart in y).
    #[arg(long, default_value_t = 11, value_parser = clap::value_parser!(u16).range(1..=200))]
    drones: u16,
    /// Formation flight measured, s.
    #[arg(long, default_value_t = 20.0)]
    seconds: f64,
    /// A fleet file to fly instead of the generated one (e.g. config/fleet_31.yaml).
    #[arg(long, conflicts_with = "drones")]
    fleet: Option<PathBuf>,
    /// How the nodes are grouped into processes.
    #[arg(long, default_value = "per_node", value_parser = |s: &str| s.parse::<Processes>())]
    processes: Processes,
    /// ROS domain of the run (default: 150 + pid mod 50, so parallel runs do not cross-talk).
    #[arg(long, value_parser = clap::value_parser!(u16).range(0..=232))]
    domain_id: Option<u16>,
    /// Pose topics of the generated fleet: `per_drone` (`/<id>/pose`) or `mocap` (`/poses`).
    #[arg(long, default_value = "per_drone", conflicts_with = "fleet", value_parser = parse_pose_source)]
    pose_source: PoseSource,
    /// Only write the generated fleet file here (to fly it with `anseroids launch`, or give it
    /// to `--fleet`) and exit.
    #[arg(long, conflicts_with = "fleet")]
    write_fleet: Option<PathBuf>,
}

fn parse_pose_source(s: &str) -> Result<PoseSource, String> {
    match s {
        "per_drone" => Ok(PoseSource::PerDrone),
        "mocap" => Ok(PoseSource::Mocap),
        _ => Err(format!("{s:?}: expected per_drone or mocap")),
    }
}

/// The 1-, 5- and 15-minute load averages as /proc/loadavg gives them.
fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|l| l.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

/// DDS samples one process took over the measured window, from its `ros_io::stats` lines.
struct Deliveries {
    /// Samples per second, all types.
    per_s: f64,
    /// Samples per second by message type.
    by_type: Vec<(String, f64)>,
    /// The span the rate was taken over, s.
    span_s: f64,
}

/// The sample rate of the process whose log is `log`, between its first and last stats lines
/// stamped within `[from_s, to_s]` (wall clock, s); `None` without two such lines.
fn deliveries(log: &std::path::Path, from_s: f64, to_s: f64) -> Option<Deliveries> {
    let text = std::fs::read_to_string(log).ok()?;
    let lines: Vec<_> = text
        .lines()
        .filter_map(ros_io::stats::parse_line)
        .filter(|(t, _, _)| (from_s..=to_s).contains(t))
        .collect();
    let (first, last) = (lines.first()?, lines.last()?);
    let span_s = last.0 - first.0;
    if span_s <= 0.0 {
        return None;
    }
    let by_type = last
        .2
        .iter()
        .map(|(k, n)| {
            let n0 = first.2.get(k).copied().unwrap_or(0);
            (k.clone(), n.saturating_sub(n0) as f64 / span_s)
        })
        .filter(|(_, r)| *r > 0.0)
        .collect();
    Some(Deliveries {
        per_s: last.1.saturating_sub(first.1) as f64 / span_s,
        by_type,
        span_s,
    })
}

fn wall_s() -> f64 {
    now_ns() as f64 * 1e-9
}

/// Waiter keys: pose subscription k is k (or `/poses`: MOCAP_KEY), cmd_vel k is CMD_KEY + k, status k STATUS_KEY + k.
const CMD_KEY: usize = 1000;
const STATUS_KEY: usize = 2000;
/// Waiter key of `/poses` (`--pose-source mocap`).
const MOCAP_KEY: usize = 3000;

fn now_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as i64)
        .unwrap_or(0)
}

fn pct(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

fn fleet_file(n: usize, source: PoseSource, out: &std::path::Path) -> anyhow::Result<PathBuf> {
    let base = std::fs::read_to_string("config/fleet_testbed5.yaml")
        .context("run from the repository root (needs config/fleet_testbed5.yaml)")?;
    let head = base
        .split("robots:")
        .next()
        .context("fleet file without robots:")?;
    let tail = base
        .split("robot_types:")
        .nth(1)
        .context("no robot_types:")?;
    let half = (n as f64 - 1.0) * 0.25;
    // The arena: a hall as wide as the line plus 2 m each side, 12 m deep (config/fleet_31.yaml's);
    // a drone outside it would keep the bridge from taking off.
    let mut in_arena = false;
    let mut bounds = 0;
    let mut s = String::new();
    for line in head.lines() {
        let t = line.trim_start();
        in_arena |= t.starts_with("arena:");
        let indent = &line[..line.len() - t.len()];
        let line = match (in_arena, t.split(':').next()) {
            (true, Some("min")) => format!("{indent}min: [-6.0, {:.2}, 0.0]", -half - 2.0),
            (true, Some("max")) => format!("{indent}max: [6.0, {:.2}, 2.0]", half + 2.0),
            _ => line.to_string(),
        };
        if in_arena && (t.starts_with("min:") || t.starts_with("max:")) {
            bounds += 1;
            in_arena = bounds < 2;
        }
        s.push_str(&line.replace(
            "name: testbed5",
            &format!("name: bench{n}\n  pose_source: {}", source.as_str()),
        ));
        s.push('\n');
    }
    anyhow::ensure!(
        bounds == 2 && s.contains("name: bench"),
        "config/fleet_testbed5.yaml: no fleet.name testbed5 or no lab.arena min/max to widen"
    );
    s.push_str("robots:\n");
    for k in 0..n {
        let y = -half + 0.5 * k as f64;
        s.push_str(&format!(
            "  cf{}: {{enabled: true, uri: \"radio://0/80/2M/E7E7E7E7{:02X}\", initial_position: [0.0, {y:.3}, 0.0], type: cf21}}\n",
            k + 1,
            k + 1
        ));
    }
    s.push_str("robot_types:");
    s.push_str(tail);
    let p = out.join(format!("fleet_bench{n}.yaml"));
    std::fs::write(&p, s)?;
    fleet::FleetFile::load(&p).map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(p)
}

/// How many times a child abandoned a stalled DDS participant (its log says so; see
/// `RosNode::build`), over every log file below `dir`.
fn stall_recoveries(dir: &std::path::Path) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    entries
        .flatten()
        .map(|e| {
            let p = e.path();
            if p.is_dir() {
                stall_recoveries(&p)
            } else {
                std::fs::read_to_string(&p)
                    .map(|t| t.matches("abandoning this participant").count())
                    .unwrap_or(0)
            }
        })
        .sum()
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let seconds = args.seconds;
    anyhow::ensure!(
        seconds.is_finite() && seconds > 0.0,
        "--seconds must be a positive number of seconds, got {seconds}"
    );
    let domain = args
        .domain_id
        .unwrap_or(150 + (std::process::id() % 50) as u16);
    let me = std::env::current_exe()?;
    let exe = me.with_file_name("anseroids");
    anyhow::ensure!(
        exe.is_file(),
        "{} not built (cargo build --release)",
        exe.display()
    );
    let dir = std::env::temp_dir().join(format!("anseroids_bench_{}", std::process::id()));
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs)?;
    if let Some(out) = &args.write_fleet {
        let tmp = fleet_file(usize::from(args.drones), args.pose_source, &dir)?;
        std::fs::copy(&tmp, out).with_context(|| format!("writing {}", out.display()))?;
        println!("{}", out.display());
        return Ok(());
    }
    let fleet = match &args.fleet {
        Some(p) => p.clone(),
        None => fleet_file(usize::from(args.drones), args.pose_source, &dir)?,
    };
    let f = fleet.display().to_string();
    let loaded = fleet::FleetFile::load(&fleet).map_err(|e| anyhow::anyhow!("{e}"))?;
    let ids: Vec<String> = loaded.drones().iter().map(|d| d.name.clone()).collect();
    let (rate_hz, source) = (loaded.fleet.rate_hz, loaded.fleet.pose_source);
    anyhow::ensure!(
        source != PoseSource::Tf,
        "{f}: fleet.pose_source: tf is not measured by bench_latency (per_drone or mocap)"
    );
    let n = ids.len();
    let load_before = load_average();
    std::env::set_var("ROS_DOMAIN_ID", domain.to_string());
    // The listener's endpoints go through RosNode::build (the RustDDS discovery-deadlock
    // guard); a stalled listener fails the run before any child is started.
    let setup_ids = ids.clone();
    // Best effort throughout: a reliable reader answers every sample with an ACKNACK (to each
    // of the writer's locators), load the graph would not carry without this observer.
    let (_node, (mut poses, mut mocap, mut cmds, mut stats)) =
        ros_io::build_node("/", "bench_latency", move |node| {
            let (mut poses, mut cmds, mut stats) = (Vec::new(), Vec::new(), Vec::new());
            let mocap = match source {
                PoseSource::Mocap => Some(node.subscription::<NamedPoseArray>(
                    fleet::MOCAP_POSES_TOPIC,
                    &qos::sensor_data(10),
                )?),
                PoseSource::PerDrone | PoseSource::Tf => None,
            };
            for id in &setup_ids {
                if mocap.is_none() {
                    poses.push(node.subscription::<PoseStamped>(
                        &format!("/{id}/pose"),
                        &qos::sensor_data(10),
                    )?);
                }
                cmds.push(
                    node.subscription::<Twist>(&format!("/{id}/cmd_vel"), &qos::sensor_data(10))?,
                );
                stats.push(node.subscription::<ControllerStatus>(
                    &format!("/{id}/controller_status"),
                    &qos::sensor_data(10),
                )?);
            }
            Ok((poses, mocap, cmds, stats))
        })
        .context("starting the ROS node")?;
    let mut waiter = Waiter::new()?;
    for (k, p) in poses.iter_mut().enumerate() {
        waiter.add(p, k)?;
    }
    if let Some(m) = &mut mocap {
        waiter.add(m, MOCAP_KEY)?;
    }
    for (k, (c, st)) in cmds.iter_mut().zip(stats.iter_mut()).enumerate() {
        waiter.add(c, CMD_KEY + k)?;
        waiter.add(st, STATUS_KEY + k)?;
    }
    let index: HashMap<&str, usize> = ids
        .iter()
        .enumerate()
        .map(|(k, id)| (id.as_str(), k))
        .collect();
    let common = |name: &str| {
        vec![
            "--fleet".to_string(),
            f.clone(),
            "--log-prefix".into(),
            name.into(),
        ]
    };
    let mut children = vec![procs::spawn(
        &exe,
        "mock_fleet",
        "mock-fleet",
        &common("mock_fleet"),
        domain,
        &logs,
    )?];
    let bridge_duration_s = seconds + 60.0;
    match args.processes {
        Processes::PerNode => {
            children.push(procs::spawn(
                &exe,
                "wake_sim",
                "wake-sim",
                &common("wake_sim"),
                domain,
                &logs,
            )?);
            for id in &ids {
                let mut a = common(id);
                a.extend(["--id".into(), id.clone()]);
                children.push(procs::spawn(
                    &exe,
                    &format!("{id}/anseroid"),
                    "anseroid",
                    &a,
                    domain,
                    &logs,
                )?);
            }
        }
        Processes::PerHost => {
            children.push(procs::spawn(
                &exe,
                "host",
                "composed",
                &anseroids::compose::composed_argv(&f, &ids, None),
                domain,
                &logs,
            )?);
        }
        Processes::PerHostWithBridge => {}
    }
    if args.processes == Processes::PerHostWithBridge {
        children.push(procs::spawn(
            &exe,
            "host",
            "composed",
            &anseroids::compose::composed_argv(&f, &ids, Some(bridge_duration_s)),
            domain,
            &logs,
        )?);
    } else {
        let mut a = common("fleet_bridge");
        a.extend(["--duration".into(), bridge_duration_s.to_string()]);
        children.push(procs::spawn(
            &exe,
            "fleet_bridge",
            "fleet-bridge",
            &a,
            domain,
            &logs,
        )?);
    }
    eprintln!(
        "bench: {n} drones, domain {domain}, {} children; logs {}",
        children.len(),
        logs.display()
    );

    // Warm-up: take-off (the fleet file's takeoff_s) and DDS discovery.
    let start = Instant::now();
    let mut latest_pose: HashMap<usize, i64> = HashMap::new();
    let mut lat_ms = Vec::new();
    let mut solve_us = Vec::new();
    let mut pose_ms = Vec::new();
    let mut sent_ms = Vec::new();
    let mut in_node_ms = Vec::new();
    let mut wake_stage_ms = Vec::new();
    let mut ctrl_ms = Vec::new();
    let mut triggers = [0usize; 3];
    let mut commands = vec![0usize; n];
    let mut cpu0: Option<(Instant, Vec<Option<f64>>, f64)> = None;
    let mut window_s = (f64::NAN, f64::NAN);
    let mut taken0 = 0;
    let warmup = Duration::from_secs(8);
    let end = warmup + Duration::from_secs_f64(seconds);
    let recv_ns =
        |t: Option<msg::builtin_interfaces::msg::Time>| t.map_or_else(now_ns, |t| t.to_nanos());
    // None: drain everything (first pass, after a timeout); else what the wake-up names.
    let mut woken: Option<Vec<usize>> = None;
    while start.elapsed() < end {
        let measuring = start.elapsed() >= warmup;
        let ready = woken.take();
        let due = |key: usize| ready.as_ref().is_none_or(|r| r.contains(&key));
        if measuring && cpu0.is_none() {
            let c = children
                .iter()
                .map(|p| procs::cpu_seconds(p.pid()))
                .collect();
            let me = procs::cpu_seconds(std::process::id()).unwrap_or(0.0);
            cpu0 = Some((Instant::now(), c, me));
            window_s.0 = wall_s();
            taken0 = ros_io::stats::samples_taken().0;
        }
        for (k, s) in poses.iter().enumerate().filter(|(k, _)| due(*k)) {
            for m in s.try_recv_all()? {
                let t = m.message.header.stamp.to_nanos();
                if measuring {
                    pose_ms.push((recv_ns(m.received_time) - t) as f64 * 1e-6);
                }
                let e = latest_pose.entry(k).or_insert(t);
                *e = (*e).max(t);
            }
        }
        if let (Some(s), true) = (&mocap, due(MOCAP_KEY)) {
            for m in s.try_recv_all()? {
                let t = m.message.header.stamp.to_nanos();
                if measuring {
                    pose_ms.push((recv_ns(m.received_time) - t) as f64 * 1e-6);
                }
                for e in &m.message.poses {
                    if let Some(&k) = index.get(e.name.as_str()) {
                        let e = latest_pose.entry(k).or_insert(t);
                        *e = (*e).max(t);
                    }
                }
            }
        }
        for (k, s) in cmds.iter().enumerate().filter(|(k, _)| due(CMD_KEY + k)) {
            for m in s.try_recv_all()? {
                if measuring {
                    commands[k] += 1;
                }
                if let (true, Some(&p)) = (measuring, latest_pose.get(&k)) {
                    lat_ms.push((recv_ns(m.received_time) - p) as f64 * 1e-6);
                }
            }
        }
        for (_, s) in stats
            .iter()
            .enumerate()
            .filter(|(k, _)| due(STATUS_KEY + k))
        {
            for m in s.try_recv_all()? {
                if !measuring {
                    continue;
                }
                let st = &m.message;
                solve_us.push(st.solve_time_us);
                sent_ms.push((st.header.stamp.to_nanos() - st.pose_stamp.to_nanos()) as f64 * 1e-6);
                in_node_ms.push(st.pose_to_cmd_us * 1e-3);
                if let Some(n) = triggers.get_mut(usize::from(st.trigger)) {
                    *n += 1;
                }
                if st.trigger == ControllerStatus::TRIGGER_WAKE {
                    ctrl_ms.push(st.trigger_to_cmd_us * 1e-3);
                    wake_stage_ms.push((st.pose_to_cmd_us - st.trigger_to_cmd_us) * 1e-3);
                }
            }
        }
        let keys = waiter.wait_until(Instant::now() + Duration::from_millis(50))?;
        woken = (!keys.is_empty()).then_some(keys);
    }
    let (t_cpu, c0, me0) = cpu0.unwrap_or((start, vec![None; children.len()], 0.0));
    let c1: Vec<Option<f64>> = children
        .iter()
        .map(|p| procs::cpu_seconds(p.pid()))
        .collect();
    let me1 = procs::cpu_seconds(std::process::id()).unwrap_or(0.0);
    let wall = t_cpu.elapsed().as_secs_f64().max(1e-9);
    window_s.1 = wall_s();
    let listener_taken = ros_io::stats::samples_taken().0.saturating_sub(taken0) as f64 / wall;
    // the stats lines come every ros_io::stats::PERIOD: wait for one more after the window
    std::thread::sleep(ros_io::stats::PERIOD + Duration::from_secs(1));
    let stats_end_s = wall_s();
    let names: Vec<String> = children.iter().map(|p| p.name.clone()).collect();
    let bridge = children.len() - 1;
    let (rest, last) = children.split_at_mut(bridge);
    procs::stop_group(&mut [&mut last[0]], Duration::from_secs(15));
    procs::stop_group(
        &mut rest.iter_mut().collect::<Vec<_>>(),
        Duration::from_secs(5),
    );
    let stalls = stall_recoveries(&logs);
    for v in [
        &mut lat_ms,
        &mut solve_us,
        &mut pose_ms,
        &mut sent_ms,
        &mut in_node_ms,
        &mut wake_stage_ms,
        &mut ctrl_ms,
    ] {
        v.sort_by(f64::total_cmp);
    }
    let row = |label: &str, v: &[f64], unit: &str| {
        println!(
            "{label:<48} p50 {:>7.3}  p99 {:>7.3}  max {:>8.3} {unit}  (n = {})",
            pct(v, 0.5),
            pct(v, 0.99),
            v.last().copied().unwrap_or(f64::NAN),
            v.len()
        );
    };
    println!(
        "drones {n} at {rate_hz} Hz, poses {}, processes {} ({seconds} s measured after {} s \
         warm-up); load average {load_before} before, {} after",
        source.as_str(),
        args.processes.as_str(),
        warmup.as_secs(),
        load_average()
    );
    if stalls > 0 {
        // The abandoned participant stays matched until its lease runs out: peers keep
        // sending to it (reliable writers retransmit), which loads the whole graph.
        println!(
            "WARNING: {stalls} start-up stall(s) recovered on a fresh participant (RosNode::build); \
             the stalled one lingers for its lease: this run's figures are not comparable"
        );
    }
    row("pose stamped -> cmd_vel received here", &lat_ms, "ms");
    row("pose stamped -> command sent (status)", &sent_ms, "ms");
    row(
        "pose arrives at controller -> command leaves it",
        &in_node_ms,
        "ms",
    );
    row(
        "  of which: waiting for the wake field",
        &wake_stage_ms,
        "ms",
    );
    row("  of which: wake field arrives -> command", &ctrl_ms, "ms");
    row("pose transport to this listener", &pose_ms, "ms");
    row("controller solve time", &solve_us, "us");
    println!(
        "controller steps triggered by wake / own pose / deadline: {} / {} / {}",
        triggers[0], triggers[1], triggers[2]
    );
    let mut hz: Vec<f64> = commands.iter().map(|c| *c as f64 / wall).collect();
    hz.sort_by(f64::total_cmp);
    println!(
        "commands received here per drone: slowest {:.1} Hz, median {:.1} Hz (fleet rate {rate_hz} Hz)",
        hz.first().copied().unwrap_or(f64::NAN),
        pct(&hz, 0.5)
    );
    // The window's stats lines: from its start to one period after its end (the graph keeps
    // flying until the children are stopped).
    let (from_s, to_s) = (window_s.0, window_s.1 + ros_io::stats::PERIOD.as_secs_f64());
    let mut graph_per_cycle = 0.0;
    let mut counted = 0;
    println!(
        "DDS samples taken per {:.0} ms period (from each process's ros_io stats lines):",
        1e3 / rate_hz
    );
    for name in &names {
        match deliveries(&procs::log_path(&logs, name), from_s, to_s.min(stats_end_s)) {
            Some(d) => {
                graph_per_cycle += d.per_s / rate_hz;
                counted += 1;
                let by: Vec<String> = d
                    .by_type
                    .iter()
                    .map(|(k, r)| {
                        format!("{}: {:.1}", k.rsplit('/').next().unwrap_or(k), r / rate_hz)
                    })
                    .collect();
                println!(
                    "  {name:<24} {:>8.1}  ({}; over {:.0} s)",
                    d.per_s / rate_hz,
                    by.join(", "),
                    d.span_s
                );
            }
            None => println!("  {name:<24}        -  (fewer than two stats lines in the window)"),
        }
    }
    println!(
        "  graph ({counted} of {} processes)  {graph_per_cycle:.1} = {:.2} N (N = {n}); this listener {:.1}",
        names.len(),
        graph_per_cycle / n as f64,
        listener_taken / rate_hz
    );
    let cpu = |pred: &dyn Fn(&str) -> bool| -> (f64, usize) {
        let mut s = 0.0;
        let mut k = 0;
        for (i, name) in names.iter().enumerate() {
            if let (true, Some(a), Some(b)) = (pred(name), c0[i], c1[i]) {
                s += b - a;
                k += 1;
            }
        }
        (100.0 * s / wall, k)
    };
    let (mock, _) = cpu(&|n| n == "mock_fleet");
    let (wake, _) = cpu(&|n| n == "wake_sim");
    let (ctrl, nc) = cpu(&|n| n.ends_with("/anseroid"));
    let (brg, _) = cpu(&|n| n == "fleet_bridge");
    let (host, nh) = cpu(&|n| n == "host");
    let (all, np) = cpu(&|_| true);
    let listener = 100.0 * (me1 - me0) / wall;
    if nh > 0 {
        println!(
            "CPU, % of one core over {wall:.1} s: mock_fleet {mock:.1}, composed host {host:.1} \
             (wake + {n} controllers{}), fleet_bridge {brg:.1}; graph total {all:.1} \
             ({np} processes); graph without the mock fleet {:.1}; this listener {listener:.1}",
            if args.processes == Processes::PerHostWithBridge {
                " + bridge"
            } else {
                ""
            },
            all - mock
        );
    } else {
        println!(
            "CPU, % of one core over {wall:.1} s: mock_fleet {mock:.1}, wake_sim {wake:.1}, \
             {nc} controllers {ctrl:.1} ({:.1} each), fleet_bridge {brg:.1}; \
             controllers + wake {:.1} (target < 100); graph total {all:.1} ({np} processes); \
             graph without the mock fleet {:.1}; this listener {listener:.1}",
            ctrl / nc.max(1) as f64,
            ctrl + wake,
            all - mock
        );
    }
    Ok(())
}
