//! Latency and CPU benchmark of the ROS 2 graph (not a timed test).
//!
//! `cargo run --release --bin bench_latency -- [--drones 11] [--seconds 20] [--domain-id N]`
//!
//! Builds an N-drone fleet file from config/fleet_testbed5.yaml (drones 0.5 m apart in y, at
//! 100 Hz), starts mock_fleet, wake_sim, N anseroid controllers and fleet_bridge as
//! `anseroids node ...` children, and listens in-process to every `/<id>/pose`,
//! `/<id>/cmd_vel` and `/<id>/controller_status` for `--seconds` of formation flight. Reports:
//! - pose → command latency: for each `/<id>/cmd_vel` received here, its receive time minus
//!   the header stamp of the newest `/<id>/pose` received here before it (wall clock, same
//!   host). It includes DDS transport twice, the wake node's and the controller's 100 Hz tick
//!   phase (the graph is not event-driven) and this listener's 1 ms polling;
//! - the controller's own solve time (`ControllerStatus.solve_time_us`);
//! - CPU (user + system, /proc/<pid>/stat) of every child over the run.

#[allow(dead_code)]
#[path = "../launch/procs.rs"]
mod procs;

use std::collections::HashMap;
use std::path::PathBuf;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anseroids_msgs::anseroids_msgs::msg::ControllerStatus;
use anseroids_msgs::geometry_msgs::msg::{PoseStamped, Twist};
use anseroids_ros::{qos, RosNode};
use anyhow::Context as _;

fn arg<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> T {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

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

fn fleet_file(n: usize, out: &std::path::Path) -> anyhow::Result<PathBuf> {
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
    let mut s = head
        .replace("name: testbed5", &format!("name: bench{n}"))
        .replace(
            "min: [-2.0, -2.0, 0.0]",
            &format!("min: [-2.0, {:.2}, 0.0]", -half - 2.0),
        )
        .replace(
            "max: [40.0, 2.0, 1.5]",
            &format!("max: [60.0, {:.2}, 1.5]", half + 2.0),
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
    anseroids_fleet::FleetFile::load(&p).map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(p)
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = arg(&args, "--drones", 11);
    let seconds: f64 = arg(&args, "--seconds", 20.0);
    let domain: u16 = arg(&args, "--domain-id", 150 + (std::process::id() % 50) as u16);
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
    let fleet = fleet_file(n, &dir)?;
    let f = fleet.display().to_string();
    let ids: Vec<String> = (1..=n).map(|k| format!("cf{k}")).collect();
    std::env::set_var("ROS_DOMAIN_ID", domain.to_string());
    let mut node = RosNode::new("/", "bench_latency")?;
    let mut poses = Vec::new();
    let mut cmds = Vec::new();
    let mut stats = Vec::new();
    for id in &ids {
        poses
            .push(node.subscription::<PoseStamped>(&format!("/{id}/pose"), &qos::sensor_data(10))?);
        cmds.push(node.subscription::<Twist>(&format!("/{id}/cmd_vel"), &qos::reliable(10))?);
        stats.push(node.subscription::<ControllerStatus>(
            &format!("/{id}/controller_status"),
            &qos::reliable(10),
        )?);
    }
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
    let mut a = common("fleet_bridge");
    a.extend(["--duration".into(), (seconds + 60.0).to_string()]);
    children.push(procs::spawn(
        &exe,
        "fleet_bridge",
        "fleet-bridge",
        &a,
        domain,
        &logs,
    )?);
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
    let mut cpu0: Option<(Instant, f64)> = None;
    let warmup = Duration::from_secs(8);
    let end = warmup + Duration::from_secs_f64(seconds);
    while start.elapsed() < end {
        let measuring = start.elapsed() >= warmup;
        if measuring && cpu0.is_none() {
            let c: f64 = children
                .iter()
                .filter_map(|p| procs::cpu_seconds(p.pid()))
                .sum();
            cpu0 = Some((Instant::now(), c));
        }
        for (k, s) in poses.iter().enumerate() {
            let got = s.try_recv_all()?;
            let r = now_ns();
            for m in got {
                let t = m.message.header.stamp.to_nanos();
                if measuring {
                    pose_ms.push((r - t) as f64 * 1e-6);
                }
                let e = latest_pose.entry(k).or_insert(t);
                *e = (*e).max(t);
            }
        }
        for (k, s) in cmds.iter().enumerate() {
            let got = s.try_recv_all()?;
            let r = now_ns();
            for _ in got {
                if let (true, Some(&p)) = (measuring, latest_pose.get(&k)) {
                    lat_ms.push((r - p) as f64 * 1e-6);
                }
            }
        }
        for s in &stats {
            for m in s.try_recv_all()? {
                if measuring {
                    solve_us.push(m.message.solve_time_us);
                }
            }
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let (t_cpu, c0) = cpu0.unwrap_or((start, 0.0));
    let c1: f64 = children
        .iter()
        .filter_map(|p| procs::cpu_seconds(p.pid()))
        .sum();
    let wall = t_cpu.elapsed().as_secs_f64();
    let bridge = children.len() - 1;
    let (rest, last) = children.split_at_mut(bridge);
    procs::stop_group(&mut [&mut last[0]], Duration::from_secs(15));
    procs::stop_group(
        &mut rest.iter_mut().collect::<Vec<_>>(),
        Duration::from_secs(5),
    );
    lat_ms.sort_by(f64::total_cmp);
    solve_us.sort_by(f64::total_cmp);
    pose_ms.sort_by(f64::total_cmp);
    let cpu = c1 - c0;
    println!(
        "drones                        {n} at 100 Hz ({seconds} s measured after {} s warm-up)",
        warmup.as_secs()
    );
    println!(
        "pose -> cmd_vel latency, ms   p50 {:.2}  p99 {:.2}  max {:.2}  (n = {})",
        pct(&lat_ms, 0.5),
        pct(&lat_ms, 0.99),
        lat_ms.last().copied().unwrap_or(f64::NAN),
        lat_ms.len()
    );
    println!(
        "pose transport to listener, ms p50 {:.2}  p99 {:.2}  (n = {})",
        pct(&pose_ms, 0.5),
        pct(&pose_ms, 0.99),
        pose_ms.len()
    );
    println!(
        "controller solve time, us     p50 {:.0}  p99 {:.0}  (n = {})",
        pct(&solve_us, 0.5),
        pct(&solve_us, 0.99),
        solve_us.len()
    );
    println!(
        "graph CPU                     {cpu:.1} s over {wall:.1} s = {:.0}% of one core ({} processes)",
        100.0 * cpu / wall.max(1e-9),
        rest.len() + 1
    );
    Ok(())
}
