//! `anseroids launch FLEET.yaml --duration S --out DIR`: runs the whole ROS 2 node graph of a
//! fleet as child processes of this executable (`anseroids node ...`), records it, lands it,
//! and judges the recorded flight like the offline simulator.
//!
//! Start order: recorder (waits for its `READY`), mock_fleet (backend `mock` only, waits for
//! its `READY`), wake_sim, one anseroid per drone, fleet_bridge (given `--duration`: it flies
//! the formation that long once every drone is up, then lands and exits). Each child's
//! output lines are echoed as `[name] line` and written to `DIR/logs/<name>.log`. A child
//! that dies unexpectedly is reported and the rest keep flying. Stop (bridge done, Ctrl-C,
//! or the hard deadline): SIGINT the bridge (it lands) and wait, then the controllers, wake,
//! mock fleet, and last the recorder (so the landing is in the bag); SIGKILL after timeouts.
//! Then `DIR/bag` is read back into `DIR/summary.json`, `DIR/trajectory.csv` and the plots.

#[path = "launch/procs.rs"]
pub mod procs;
#[path = "launch/replay.rs"]
pub mod replay;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anseroids_fleet::fleet_file::BackendKind;
use anseroids_fleet::FleetFile;
use anyhow::Context as _;

use procs::{describe, spawn, stop_group, NodeProc};

/// Options of [`launch`].
#[derive(Debug, Clone)]
pub struct LaunchOptions {
    /// Fleet file.
    pub fleet: PathBuf,
    /// Formation flight time, s (after every drone is up; take-off and landing come on top).
    pub duration_s: f64,
    /// Output folder: `bag/`, `logs/`, `summary.json`, `trajectory.csv`, plots.
    pub out: PathBuf,
    /// ROS domain (flag, else `ROS_DOMAIN_ID`, else 0).
    pub domain_id: Option<u16>,
    /// Skip the PNG plots.
    pub plots: bool,
    /// Executable to run `node ...` with (default: this one).
    pub exe: Option<PathBuf>,
}

/// How the launch went.
#[derive(Debug)]
pub struct LaunchReport {
    /// Nodes that died before shutdown: (name, status in words).
    pub unexpected_exits: Vec<(String, String)>,
    /// Whether the bridge exited 0 (landed).
    pub bridge_ok: bool,
    /// Summary written (false if the bag could not be summarised).
    pub summary_written: bool,
}

impl LaunchReport {
    /// 0 when the bridge landed, nothing died unexpectedly and the summary was written; else 1.
    pub fn exit_code(&self) -> u8 {
        u8::from(!(self.bridge_ok && self.unexpected_exits.is_empty() && self.summary_written))
    }
}

fn domain(flag: Option<u16>) -> anyhow::Result<u16> {
    match flag {
        Some(d) if d <= 232 => Ok(d),
        Some(d) => anyhow::bail!("--domain-id {d} out of range 0..=232"),
        None => Ok(anseroids_ros::domain_id_from_env()?),
    }
}

static STOP: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();

fn stop_flag() -> anyhow::Result<Arc<AtomicBool>> {
    if let Some(f) = STOP.get() {
        return Ok(f.clone());
    }
    let flag = Arc::new(AtomicBool::new(false));
    let f2 = flag.clone();
    ctrlc::set_handler(move || f2.store(true, Ordering::SeqCst))
        .map_err(|e| anyhow::anyhow!("cannot install the SIGINT/SIGTERM handler: {e}"))?;
    Ok(STOP.get_or_init(|| flag).clone())
}

/// The launcher's emergency-stop key: on a terminal, a line `e` (e + Enter) publishes
/// `/emergency_stop` (std_msgs/Empty), which the bridge turns into motor cut-offs for every
/// drone within one cycle. The publisher exists from the start so discovery is done by the
/// time the key is pressed.
struct EstopKey {
    node: anseroids_ros::RosNode,
    publisher: anseroids_ros::Publisher<anseroids_msgs::std_msgs::msg::Empty>,
    pressed: Arc<AtomicBool>,
}

impl EstopKey {
    fn start(domain_id: u16) -> Option<Self> {
        use std::io::{BufRead, IsTerminal};
        if !std::io::stdin().is_terminal() {
            return None;
        }
        let mut node = match anseroids_ros::RosNode::with_domain(domain_id, "/", "launcher") {
            Ok(n) => n,
            Err(e) => {
                say(&format!("no emergency-stop key: {e}"));
                return None;
            }
        };
        let publisher = match node.publisher("/emergency_stop", &anseroids_ros::qos::reliable(10)) {
            Ok(p) => p,
            Err(e) => {
                say(&format!("no emergency-stop key: {e}"));
                return None;
            }
        };
        let pressed = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&pressed);
        std::thread::spawn(move || {
            for line in std::io::stdin().lock().lines().map_while(Result::ok) {
                if line.trim().eq_ignore_ascii_case("e") {
                    flag.store(true, Ordering::SeqCst);
                }
            }
        });
        say("press e + Enter for an EMERGENCY STOP (cuts every motor); Ctrl-C lands the fleet");
        Some(Self {
            node,
            publisher,
            pressed,
        })
    }

    fn poll(&self) {
        if self.pressed.swap(false, Ordering::SeqCst) {
            // Reliable, and repeated: one lost sample must not leave a drone flying.
            for _ in 0..5 {
                if let Err(e) = self
                    .publisher
                    .publish(anseroids_msgs::std_msgs::msg::Empty::default())
                {
                    say(&format!("emergency stop: publish failed: {e}"));
                }
            }
            say(&format!(
                "EMERGENCY STOP sent on /emergency_stop (node {})",
                self.node.fully_qualified_name()
            ));
        }
    }
}

fn say(msg: &str) {
    eprintln!("[launch] {msg}");
}

/// How often a node that stalled at start-up is started again.
const STARTUP_RESTARTS: u32 = 2;

/// `p` ended before READY with the bridge's "start-up stalled in the middleware" code (its
/// watchdog found no progress while creating DDS endpoints; nothing was commanded).
/// Its log is kept as `<name>.stalled-<n>.log` for the restart's log to start fresh.
fn stalled_at_startup(p: &mut NodeProc, logs: &Path, attempt: u32) -> bool {
    let stalled = !p.ready.load(Ordering::SeqCst)
        && p.poll()
            .and_then(|s| s.code())
            .is_some_and(|c| c == fleet_bridge::EXIT_STARTUP_STALLED);
    if stalled {
        let from = procs::log_path(logs, &p.name);
        let _ = std::fs::rename(&from, from.with_extension(format!("stalled-{attempt}.log")));
    }
    stalled
}

/// Waits until `p` printed READY (true), died, or `timeout` passed.
fn wait_ready(p: &mut NodeProc, timeout: Duration, stop: &AtomicBool) -> bool {
    let end = Instant::now() + timeout;
    while Instant::now() < end && !stop.load(Ordering::SeqCst) {
        if p.ready.load(Ordering::SeqCst) {
            return true;
        }
        if p.poll().is_some() {
            return false;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    false
}

/// Runs the fleet's node graph; see the module doc. Errors: a malformed fleet file, an output
/// folder whose `bag/` is not empty, a node that cannot be started.
pub fn launch(o: &LaunchOptions) -> anyhow::Result<LaunchReport> {
    // One clear message naming file, field and reason (FleetError's Display).
    let fleet = FleetFile::load(&o.fleet).map_err(|e| anyhow::anyhow!("{e}"))?;
    anyhow::ensure!(
        o.duration_s.is_finite() && o.duration_s >= 0.0,
        "--duration must be finite and >= 0 (got {})",
        o.duration_s
    );
    let domain_id = domain(o.domain_id)?;
    let exe = match &o.exe {
        Some(e) => e.clone(),
        None => std::env::current_exe().context("locating the anseroids executable")?,
    };
    let bag_dir = o.out.join("bag");
    if bag_dir.exists()
        && std::fs::read_dir(&bag_dir)
            .map(|mut d| d.next().is_some())
            .unwrap_or(true)
    {
        anyhow::bail!(
            "{} already holds a bag; choose another --out or remove it",
            bag_dir.display()
        );
    }
    let logs = o.out.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    let stop = stop_flag()?;
    let fleet_arg = o.fleet.display().to_string();
    let ids: Vec<String> = fleet.drones().iter().map(|d| d.name.clone()).collect();
    say(&format!(
        "fleet {} ({} drones, backend {:?}) on ROS_DOMAIN_ID={domain_id}, formation {} s, out {}",
        fleet.fleet.name,
        ids.len(),
        fleet.fleet.backend,
        o.duration_s,
        o.out.display()
    ));
    let base = |name: &str| -> Vec<String> {
        vec![
            "--fleet".into(),
            fleet_arg.clone(),
            "--log-prefix".into(),
            name.into(),
        ]
    };
    let t_start = Instant::now();
    let mut recorder = {
        let mut a = base("recorder");
        a.extend(["--out".into(), bag_dir.display().to_string()]);
        spawn(&exe, "recorder", "recorder", &a, domain_id, &logs)?
    };
    if !wait_ready(&mut recorder, Duration::from_secs(15), &stop) {
        say("recorder not READY within 15 s; starting the others anyway");
    }
    let mut mock = None;
    if fleet.fleet.backend == BackendKind::Mock {
        let mut attempt = 0;
        let m = loop {
            let mut m = spawn(
                &exe,
                "mock_fleet",
                "mock-fleet",
                &base("mock_fleet"),
                domain_id,
                &logs,
            )?;
            if wait_ready(&mut m, Duration::from_secs(20), &stop) {
                break m;
            }
            if attempt < STARTUP_RESTARTS && stalled_at_startup(&mut m, &logs, attempt + 1) {
                attempt += 1;
                say(&format!(
                    "mock_fleet stalled while creating its endpoints (middleware): starting it \
                     again ({attempt} of {STARTUP_RESTARTS})"
                ));
                continue;
            }
            say("mock_fleet not READY within 20 s; starting the others anyway");
            break m;
        };
        mock = Some(m);
    }
    let mut wake = spawn(
        &exe,
        "wake_sim",
        "wake-sim",
        &base("wake_sim"),
        domain_id,
        &logs,
    )?;
    let mut controllers = Vec::new();
    for id in &ids {
        let name = format!("{id}/anseroid");
        let mut a = base(&name);
        a.extend(["--id".into(), id.clone()]);
        controllers.push(spawn(&exe, &name, "anseroid", &a, domain_id, &logs)?);
    }
    let bridge_args = {
        let mut a = base("fleet_bridge");
        a.extend(["--duration".into(), o.duration_s.to_string()]);
        a
    };
    let spawn_bridge = || {
        spawn(
            &exe,
            "fleet_bridge",
            "fleet-bridge",
            &bridge_args,
            domain_id,
            &logs,
        )
    };
    let mut bridge = spawn_bridge()?;
    let mut bridge_restarts = 0;
    say(&format!(
        "{} nodes started in {:.1} s",
        3 + ids.len() + usize::from(mock.is_some()),
        t_start.elapsed().as_secs_f64()
    ));
    let estop = EstopKey::start(domain_id);

    // Watch until the bridge is done, Ctrl-C, or the hard deadline (the bridge's own
    // service wait of 30 s, take-off, formation, landing deadline of 10 s, plus slack).
    let deadline = Duration::from_secs_f64(o.duration_s + fleet.lab.takeoff_s + 30.0 + 10.0 + 15.0);
    let mut watch_start = Instant::now();
    let mut unexpected = Vec::new();
    let mut bridge_status = None;
    let mut interrupted = false;
    loop {
        if let Some(s) = bridge.poll() {
            if bridge_restarts < STARTUP_RESTARTS
                && stalled_at_startup(&mut bridge, &logs, bridge_restarts + 1)
            {
                bridge_restarts += 1;
                say(&format!(
                    "fleet_bridge stalled while creating its endpoints (middleware), before \
                     commanding anything: starting it again ({bridge_restarts} of \
                     {STARTUP_RESTARTS})"
                ));
                bridge = spawn_bridge()?;
                watch_start = Instant::now();
                continue;
            }
            bridge_status = Some(s);
            break;
        }
        if let Some(k) = &estop {
            k.poll();
        }
        if stop.load(Ordering::SeqCst) {
            say("Ctrl-C: landing the fleet");
            interrupted = true;
            break;
        }
        if watch_start.elapsed() > deadline {
            say(&format!(
                "fleet_bridge still running after {:.0} s: stopping it",
                deadline.as_secs_f64()
            ));
            break;
        }
        let others = std::iter::once(&mut recorder)
            .chain(mock.iter_mut())
            .chain(std::iter::once(&mut wake))
            .chain(controllers.iter_mut());
        for p in others {
            if !p.reported {
                if let Some(s) = p.poll() {
                    p.reported = true;
                    let d = describe(&s);
                    say(&format!(
                        "{} exited unexpectedly ({d}); the others keep running",
                        p.name
                    ));
                    unexpected.push((p.name.clone(), d));
                }
            }
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let mut killed = Vec::new();
    let mut cpu_total = 0.0;
    let mut cpu_parts = Vec::new();
    for p in std::iter::once(&recorder)
        .chain(mock.iter())
        .chain([&wake, &bridge])
        .chain(controllers.iter())
    {
        if let Some(c) = procs::cpu_seconds(p.pid()) {
            cpu_total += c;
            cpu_parts.push(format!("{} {c:.1}", p.name));
        }
    }
    let wall = t_start.elapsed().as_secs_f64();
    say(&format!(
        "CPU so far: {cpu_total:.1} s over {wall:.1} s wall ({:.0}% of one core): {}",
        100.0 * cpu_total / wall.max(1e-9),
        cpu_parts.join(", ")
    ));
    // The bridge lands the drones on SIGINT; its own land deadline is 10 s.
    let bridge_status = match bridge_status {
        Some(s) => s,
        None => {
            bridge.signal(libc::SIGINT);
            match bridge.wait_for(Duration::from_secs(15)) {
                Some(s) => s,
                None => {
                    say("fleet_bridge did not exit within 15 s of SIGINT: SIGKILL");
                    killed.push(bridge.name.clone());
                    bridge.kill().unwrap_or_else(|| {
                        std::os::unix::process::ExitStatusExt::from_raw(libc::SIGKILL)
                    })
                }
            }
        }
    };
    bridge.reported = true;
    let bridge_ok = bridge_status.success();
    say(&format!(
        "fleet_bridge finished ({})",
        describe(&bridge_status)
    ));
    let t = Duration::from_secs(3);
    killed.extend(stop_group(
        &mut controllers.iter_mut().collect::<Vec<_>>(),
        t,
    ));
    killed.extend(stop_group(&mut [&mut wake], t));
    if let Some(m) = mock.as_mut() {
        killed.extend(stop_group(&mut [m], t));
    }
    // The recorder finishes the bag (summary, metadata.yaml) on SIGINT: give it time.
    killed.extend(stop_group(&mut [&mut recorder], Duration::from_secs(10)));
    for p in std::iter::once(&mut recorder)
        .chain(mock.iter_mut())
        .chain([&mut wake, &mut bridge])
        .chain(controllers.iter_mut())
    {
        p.join_output();
    }
    if let Some(s) = recorder.status.filter(|s| !s.success()) {
        say(&format!("recorder ended with {}", describe(&s)));
    }
    say(&format!(
        "all nodes stopped after {:.1} s{}",
        t_start.elapsed().as_secs_f64(),
        if interrupted { " (interrupted)" } else { "" }
    ));
    if !killed.is_empty() {
        say(&format!("SIGKILLed: {}", killed.join(", ")));
    }
    let summary_written = match summarise(&fleet, &o.out, &bag_dir, o.plots) {
        Ok(()) => true,
        Err(e) => {
            say(&format!("no summary: {e:#}"));
            false
        }
    };
    Ok(LaunchReport {
        unexpected_exits: unexpected,
        bridge_ok,
        summary_written,
    })
}

/// Reads `bag_dir` back and writes summary.json, trajectory.csv and (optionally) the plots to
/// `out`, as `anseroids sim` does; prints the headline.
pub fn summarise(fleet: &FleetFile, out: &Path, bag_dir: &Path, plots: bool) -> anyhow::Result<()> {
    let flight = replay::read_flight(bag_dir, fleet)?;
    let total: u64 = flight.topic_counts.values().sum();
    say(&format!(
        "bag {}: {} messages on {} topics{}",
        bag_dir.display(),
        total,
        flight.topic_counts.len(),
        if flight.undecodable > 0 {
            format!(", {} undecodable", flight.undecodable)
        } else {
            String::new()
        }
    ));
    for (topic, n) in flight.topic_counts.iter().filter(|(_, n)| **n == 0) {
        say(&format!("topic {topic} recorded no messages ({n})"));
    }
    if !flight.t0_from_health {
        say("no FLYING health in the bag: t = 0 at the first controller status");
    }
    let duration_s = flight
        .agents
        .iter()
        .filter_map(|a| a.samples.last().map(|s| s.t))
        .fold(0.0, f64::max);
    let rec = anseroids_sim::recorded::Recording {
        name: &fleet.fleet.name,
        params: &fleet.params,
        controller: &fleet.controller,
        duration_s,
        dt: fleet.dt(),
        agents: flight.agents,
    };
    let result = anseroids_sim::recorded::summarise(&rec).context("summarising the flight")?;
    anseroids_sim::run::write_summary(&out.join("summary.json"), &result.summary)
        .context("writing summary.json")?;
    anseroids_sim::run::write_trajectory(&out.join("trajectory.csv"), &result)
        .context("writing trajectory.csv")?;
    if plots {
        anseroids_sim::figures::write_all(
            out,
            &fleet.fleet.name,
            &fleet.params,
            fleet.controller.theta_g,
            &result,
        )
        .context("drawing plots")?;
    }
    let s = &result.summary;
    println!(
        "{}",
        serde_json::to_string_pretty(&serde_json::json!({
            "fleet": s.scenario, "agents": s.agents, "formation_s": s.duration_s,
            "final_shape": s.final_shape, "emergence_time_s": s.emergence_time_s,
            "followers_in_upwash": s.followers_in_upwash, "relaxed_fraction": s.relaxed_fraction,
            "min_separation_m": s.min_separation_m, "flock_speed_final": s.flock_speed_final,
            "out": out.display().to_string(),
        }))?
    );
    Ok(())
}
