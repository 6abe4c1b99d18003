//! `anseroids launch FLEET.yaml --duration S --out DIR`: runs the whole ROS 2 node graph of a
//! fleet as child processes of this executable (`anseroids node ...`), records it, lands it,
//! and judges the recorded flight like the offline simulator.
//!
//! Start order: recorder (waits for its `READY`), mock_fleet (backend `mock` only, waits for
//! its `READY`), wake_sim, one anseroid per drone, fleet_bridge (given `--duration`: it flies
//! the formation that long once every drone is up, then lands and exits). With
//! `fleet.processes: per_host` the wake node and the controllers are one composed process,
//! `host` (`anseroids node composed`), started where the wake node would be; with
//! `per_host_with_bridge` the bridge is in it too, and `host` stands where the bridge would
//! (its exit code is the bridge's). Each child's
//! output lines are echoed as `[name] line` and written to `DIR/logs/<name>.log`. A child
//! that exits before READY with the start-up-stalled code (6: its DDS endpoint creation hung
//! in the middleware) is started again, at most twice, its log kept as
//! `<name>.stalled-<n>.log`. A child that dies otherwise is reported and the rest keep
//! flying. Stop (bridge done, Ctrl-C, or the hard deadline): SIGINT the bridge (it lands) and wait, then the controllers, wake,
//! mock fleet, and last the recorder (so the landing is in the bag); SIGKILL after timeouts.
//! Then `DIR/bag` is read back into `DIR/summary.json`, `DIR/trajectory.csv` and the plots.

pub mod procs;
pub mod replay;
pub mod respawn;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use fleet::fleet_file::{BackendKind, Processes};
use fleet::FleetFile;
use node_kit::args::CommonArgs;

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
    /// ROS domain (flag, else `ROS_DOMAIN_ID`, else 0; with a mock fleet, flag else a free one).
    pub domain_id: Option<u16>,
    /// Skip the PNG plots.
    pub plots: bool,
    /// Executable to run `node ...` with (default: this one).
    pub exe: Option<PathBuf>,
    /// Start one controller per drone here; `false`: they run on other hosts
    /// (`anseroids node anseroid`), found over DDS like every other node.
    pub local_controllers: bool,
    /// How the nodes are grouped into processes (default: the fleet file's `fleet.processes`).
    pub processes: Option<Processes>,
    /// Every node on `/clock` (`--ros-args -p use_sim_time:=true`), as `fleet.use_sim_time`.
    pub use_sim_time: bool,
    /// With the mock fleet on sim time: the sim s per real s it runs and publishes `/clock` at
    /// (default 1; implies `use_sim_time`).
    pub clock_rate: Option<f64>,
}

impl LaunchOptions {
    /// Whether the nodes run on sim time (the flag, the clock rate or the fleet file).
    pub fn sim_time(&self, fleet: &FleetFile) -> bool {
        self.use_sim_time || self.clock_rate.is_some() || fleet.fleet.use_sim_time
    }
    /// The mock fleet's sim s per real s (1 on the system clock).
    pub fn mock_rate(&self, fleet: &FleetFile) -> f64 {
        match self.sim_time(fleet) && fleet.fleet.backend == BackendKind::Mock {
            true => self.clock_rate.unwrap_or(1.0),
            false => 1.0,
        }
    }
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

/// The domain to fly on, and the probe nodes that picked it (see [`free_domain`]).
fn domain(flag: Option<u16>, backend: BackendKind) -> anyhow::Result<(u16, Vec<ros_io::RosNode>)> {
    match flag {
        Some(d) if d <= 232 => Ok((d, Vec::new())),
        Some(d) => anyhow::bail!("--domain-id {d} out of range 0..=232"),
        // A mock flight publishes crazyswarm2's own topics and calls its take-off services: on
        // a lab computer's domain it would command the real drones. It gets a domain of its own.
        None if backend == BackendKind::Mock => {
            let env = ros_io::domain_id_from_env().ok();
            let (d, probes) = free_domain()?;
            say(&format!(
                "mock flight on its own ROS_DOMAIN_ID={d} (no participant heard there){}; \
                 --domain-id N flies it on N",
                match std::env::var_os("ROS_DOMAIN_ID").and(env) {
                    Some(e) => format!(", not the environment's {e}"),
                    None => String::new(),
                }
            ));
            Ok((d, probes))
        }
        None => Ok((ros_io::domain_id_from_env()?, Vec::new())),
    }
}

/// How long a candidate domain is listened to before it counts as free: discovery answers a
/// new participant within a few hundred ms.
const DOMAIN_PROBE: Duration = Duration::from_millis(1500);

/// A domain in 100..=199 on which no other participant announced a writer within
/// [`DOMAIN_PROBE`], starting from one derived from the process id so that two launches
/// started together try different ones first. The probe nodes are handed back to be kept
/// until the process ends: dropping a ros2-client context makes RustDDS log an error for every
/// endpoint it removes.
fn free_domain() -> anyhow::Result<(u16, Vec<ros_io::RosNode>)> {
    let first = (std::process::id() % 100) as u16;
    let mut probes = Vec::new();
    for k in 0..8u16 {
        let d = 100 + (first + 37 * k) % 100;
        let node = ros_io::RosNode::with_domain(d, "/", "anseroids_domain_probe")
            .with_context(|| format!("probing ROS domain {d}"))?;
        std::thread::sleep(DOMAIN_PROBE);
        let heard = node.discovered_writers();
        probes.push(node);
        if heard.is_empty() {
            return Ok((d, probes));
        }
        say(&format!(
            "ROS domain {d} is in use ({} writers, e.g. {}): trying another",
            heard.len(),
            heard[0].topic_name
        ));
    }
    anyhow::bail!("no free ROS domain found in 8 tries in 100..=199: pass --domain-id")
}

/// The launcher's emergency-stop key: on a terminal, a line `e` (e + Enter) publishes
/// `/emergency_stop` (std_msgs/Empty), which the bridge turns into motor cut-offs for every
/// drone within one cycle. The publisher exists from the start so discovery is done by the
/// time the key is pressed.
struct EstopKey {
    node: ros_io::RosNode,
    publisher: ros_io::Publisher<msg::std_msgs::msg::Empty>,
    pressed: Arc<AtomicBool>,
}

impl EstopKey {
    fn start(domain_id: u16) -> Option<Self> {
        use std::io::{BufRead, IsTerminal};
        if !std::io::stdin().is_terminal() {
            return None;
        }
        let mut node = match ros_io::RosNode::with_domain(domain_id, "/", "launcher") {
            Ok(n) => n,
            Err(e) => {
                say(&format!("no emergency-stop key: {e}"));
                return None;
            }
        };
        let publisher = match node.publisher("/emergency_stop", &ros_io::qos::reliable(10)) {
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
                if let Err(e) = self.publisher.publish(msg::std_msgs::msg::Empty::default()) {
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

/// Display name (and log file) of the composed process of `fleet.processes: per_host*`.
pub const COMPOSED_NAME: &str = "host";

/// How to start a node again after a start-up stall, and how often it was.
struct Restart {
    kind: &'static str,
    args: Vec<String>,
    done: u32,
}

/// Nodes (by display name) that [`launch`] starts again, at most [`STARTUP_RESTARTS`] times
/// each, when they exit with [`ros_io::EXIT_STARTUP_STALLED`] before READY: the bridge
/// and every other node of the graph (recorder, mock fleet, wake, controllers), all of which
/// create their endpoints through `RosNode::build`.
struct Restarts {
    exe: PathBuf,
    domain_id: u16,
    logs: PathBuf,
    nodes: std::collections::HashMap<String, Restart>,
}

impl Restarts {
    /// Spawns node `name` and remembers how, for a restart.
    fn spawn(
        &mut self,
        name: &str,
        kind: &'static str,
        args: Vec<String>,
    ) -> anyhow::Result<NodeProc> {
        let p = spawn(&self.exe, name, kind, &args, self.domain_id, &self.logs)?;
        self.nodes.insert(
            name.to_string(),
            Restart {
                kind,
                args,
                done: 0,
            },
        );
        Ok(p)
    }

    /// If `p` (already exited) stalled at start-up and has restarts left: keeps its log as
    /// `<name>.stalled-<n>.log`, starts it again into `p` and returns true.
    fn restart_if_stalled(&mut self, p: &mut NodeProc) -> anyhow::Result<bool> {
        let Some(r) = self.nodes.get_mut(&p.name) else {
            return Ok(false);
        };
        if r.done >= STARTUP_RESTARTS || !stalled_at_startup(p, &self.logs, r.done + 1) {
            return Ok(false);
        }
        r.done += 1;
        say(&format!(
            "{} stalled while creating its endpoints (middleware), before publishing or \
             commanding anything: starting it again ({} of {STARTUP_RESTARTS})",
            p.name, r.done
        ));
        *p = spawn(
            &self.exe,
            &p.name,
            r.kind,
            &r.args,
            self.domain_id,
            &self.logs,
        )?;
        Ok(true)
    }

    /// Starts `p` (dead in flight) again with the arguments it was first started with,
    /// keeping its log as `<name>.died-<attempt>.log`.
    fn respawn(&mut self, p: &mut NodeProc, attempt: u32) -> anyhow::Result<()> {
        let Some(r) = self.nodes.get(&p.name) else {
            anyhow::bail!("{} was not started through the launcher's restarts", p.name);
        };
        p.join_output();
        let from = procs::log_path(&self.logs, &p.name);
        let _ = std::fs::rename(&from, from.with_extension(format!("died-{attempt}.log")));
        *p = spawn(
            &self.exe,
            &p.name,
            r.kind,
            &r.args,
            self.domain_id,
            &self.logs,
        )?;
        Ok(())
    }

    /// Spawns `name` and waits up to `timeout` for its READY, starting it again after a
    /// start-up stall; says so if it is not READY in the end.
    fn spawn_ready(
        &mut self,
        name: &str,
        kind: &'static str,
        args: Vec<String>,
        timeout: Duration,
        stop: &AtomicBool,
    ) -> anyhow::Result<NodeProc> {
        let mut p = self.spawn(name, kind, args)?;
        loop {
            if wait_ready(&mut p, timeout, stop) {
                return Ok(p);
            }
            if p.poll().is_some() && self.restart_if_stalled(&mut p)? {
                continue;
            }
            say(&format!(
                "{name} not READY within {:.0} s; starting the others anyway",
                timeout.as_secs_f64()
            ));
            return Ok(p);
        }
    }
}

/// `p` ended before READY with the "start-up stalled in the middleware" code (every
/// `RosNode::build` attempt, or the bridge's watchdog, found no progress while creating DDS
/// endpoints; nothing was published or commanded).
/// Its log is kept as `<name>.stalled-<n>.log` for the restart's log to start fresh.
fn stalled_at_startup(p: &mut NodeProc, logs: &Path, attempt: u32) -> bool {
    let stalled = !p.ready.load(Ordering::SeqCst)
        && p.poll()
            .and_then(|s| s.code())
            .is_some_and(|c| c == ros_io::EXIT_STARTUP_STALLED);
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
    // One clear message naming file, field and reason (ConfigError's Display).
    let fleet = FleetFile::load(&o.fleet).map_err(|e| anyhow::anyhow!("{e}"))?;
    anyhow::ensure!(
        o.duration_s.is_finite() && o.duration_s >= 0.0,
        "--duration must be finite and >= 0 (got {})",
        o.duration_s
    );
    // before any thread exists (the domain probe's DDS threads must inherit the signal block)
    let stop = node_kit::stop_flag()?;
    let (domain_id, probes) = domain(o.domain_id, fleet.fleet.backend)?;
    // kept until the process exits (see free_domain)
    std::mem::forget(probes);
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
    say(&format!(
        "fleet {} ({} drones, backend {:?}) on ROS_DOMAIN_ID={domain_id}, formation {} s, out {}",
        fleet.fleet.name,
        fleet.drones().len(),
        fleet.fleet.backend,
        o.duration_s,
        o.out.display()
    ));
    let t_start = Instant::now();
    let mut graph = Graph::start(o, &fleet, &exe, domain_id, &logs, &bag_dir, &stop)?;
    let estop = EstopKey::start(domain_id);
    // Watch until the bridge is done, Ctrl-C, or the hard deadline: the longest the bridge's
    // run can take (its service wait, take-off, formation, landing deadline), plus slack; in
    // sim s, so at the mock fleet's clock rate that many real s / rate.
    let deadline = Duration::from_secs_f64(
        (fleet_bridge::config::run_bound_s(&fleet, o.duration_s) + 15.0) / o.mock_rate(&fleet),
    );
    let watched = graph.supervise(deadline, &stop, estop.as_ref())?;
    let bridge_ok = graph.stop(&watched, t_start);
    let seen = RunFaults {
        died: watched.unexpected.clone(),
        transport_restarts: graph.transport_restarts(),
        respawns: graph.respawns.clone(),
    };
    let summary_written = match summarise_bag(&fleet, &o.out, &bag_dir, o.plots, &seen) {
        Ok(()) => true,
        Err(e) => {
            say(&format!("no summary: {e:#}"));
            false
        }
    };
    Ok(LaunchReport {
        unexpected_exits: watched.unexpected,
        bridge_ok,
        summary_written,
    })
}

/// How the bridge (or the composed process standing where it would) is started, again after a
/// start-up stall.
struct BridgeSpawn {
    exe: PathBuf,
    kind: &'static str,
    name: &'static str,
    args: Vec<String>,
}

/// The running node graph: every child process of a launch.
struct Graph {
    recorder: NodeProc,
    mock: Option<NodeProc>,
    /// The wake node, or the composed process of `per_host` standing where it would.
    wake: Option<NodeProc>,
    controllers: Vec<NodeProc>,
    bridge: NodeProc,
    bridge_spawn: BridgeSpawn,
    bridge_restarts: u32,
    restarts: Restarts,
    respawner: respawn::Respawner,
    /// Dead nodes waiting for their restart: name → when it is due.
    pending: BTreeMap<String, Instant>,
    /// Every respawn so far.
    respawns: Vec<respawn::Respawned>,
}

/// What the supervision loop saw.
struct Watched {
    /// The bridge's exit, if it exited by itself (done, or failed).
    bridge_status: Option<std::process::ExitStatus>,
    /// Nodes that died before shutdown: (name, status in words).
    unexpected: Vec<(String, String)>,
    /// Ctrl-C ended the flight.
    interrupted: bool,
    /// The bridge's CPU seconds as last read while it ran.
    bridge_cpu: Option<f64>,
}

impl Graph {
    /// The start sequence (see the module doc): recorder and mock fleet each up to READY, then
    /// the wake node, the controllers (or the composed process) and the bridge.
    fn start(
        o: &LaunchOptions,
        fleet: &FleetFile,
        exe: &Path,
        domain_id: u16,
        logs: &Path,
        bag_dir: &Path,
        stop: &AtomicBool,
    ) -> anyhow::Result<Self> {
        let t_start = Instant::now();
        let fleet_arg = o.fleet.display().to_string();
        let ids: Vec<String> = fleet.drones().iter().map(|d| d.name.clone()).collect();
        // ROS's own way of putting a node on sim time; the section ends at `--`
        let sim: Vec<String> = match o.sim_time(fleet) {
            true => ["--ros-args", "-p", "use_sim_time:=true", "--"]
                .map(String::from)
                .to_vec(),
            false => Vec::new(),
        };
        let base = |name: &str| -> Vec<String> {
            let mut a = CommonArgs::new(&o.fleet).with_log_prefix(name).to_argv();
            a.extend(sim.iter().cloned());
            a
        };
        let mut restarts = Restarts {
            exe: exe.to_path_buf(),
            domain_id,
            logs: logs.to_path_buf(),
            nodes: std::collections::HashMap::new(),
        };
        let recorder = {
            let mut a = base("recorder");
            a.extend(["--out".into(), bag_dir.display().to_string()]);
            restarts.spawn_ready("recorder", "recorder", a, Duration::from_secs(15), stop)?
        };
        let mut mock = None;
        if fleet.fleet.backend == BackendKind::Mock {
            mock = Some(restarts.spawn_ready(
                "mock_fleet",
                "mock-fleet",
                {
                    let mut a = base("mock_fleet");
                    if o.sim_time(fleet) {
                        // the mock is the simulator: it publishes /clock
                        a.extend(["--clock-rate".into(), o.mock_rate(fleet).to_string()]);
                    }
                    a
                },
                Duration::from_secs(20),
                stop,
            )?);
        }
        let mut processes = o.processes.unwrap_or(fleet.fleet.processes);
        if processes == Processes::PerHostWithBridge
            && fleet.fleet.backend == BackendKind::Crazyflie
        {
            say(
                "fleet.processes per_host_with_bridge: the radio bridge is its own binary, so it \
                 keeps its own process (per_host)",
            );
            processes = Processes::PerHost;
        }
        let local: &[String] = if o.local_controllers { &ids } else { &[] };
        // The composed process stands where the wake node would (with the bridge: the bridge).
        let mut wake = None;
        let mut controllers = Vec::new();
        match processes {
            Processes::PerNode => {
                wake = Some(restarts.spawn("wake_sim", "wake-sim", base("wake_sim"))?);
                for id in local {
                    let name = format!("{id}/anseroid");
                    let mut a = base(&name);
                    a.extend(["--id".into(), id.clone()]);
                    controllers.push(restarts.spawn(&name, "anseroid", a)?);
                }
            }
            Processes::PerHost => {
                let mut a = crate::compose::composed_argv(&fleet_arg, local, None);
                a.extend(sim.iter().cloned());
                wake = Some(restarts.spawn(COMPOSED_NAME, "composed", a)?);
            }
            Processes::PerHostWithBridge => {}
        }
        // Direct radio links need crazyflie-lib (and tokio), which only the bridge's own binary
        // links (`cargo build --release -p fleet_bridge --features crazyflie`): every other
        // node, the controllers above all, stays free of them.
        let bridge_spawn = if processes == Processes::PerHostWithBridge {
            let mut a = crate::compose::composed_argv(&fleet_arg, local, Some(o.duration_s));
            a.extend(sim.iter().cloned());
            BridgeSpawn {
                exe: exe.to_path_buf(),
                kind: "composed",
                name: COMPOSED_NAME,
                args: a,
            }
        } else {
            let a = CommonArgs::new(&o.fleet)
                .with_log_prefix("fleet_bridge")
                .with_duration(Some(Duration::from_secs_f64(o.duration_s)))
                .to_argv();
            if fleet.fleet.backend == BackendKind::Crazyflie {
                let b = exe.with_file_name("fleet_bridge");
                anyhow::ensure!(
                    b.is_file(),
                    "backend crazyflie needs the bridge built with its radio backend beside {}: \
                 cargo build --release -p fleet_bridge --features crazyflie",
                    exe.display()
                );
                BridgeSpawn {
                    exe: b,
                    kind: "",
                    name: "fleet_bridge",
                    args: a,
                }
            } else {
                BridgeSpawn {
                    exe: exe.to_path_buf(),
                    kind: "fleet-bridge",
                    name: "fleet_bridge",
                    args: a,
                }
            }
        };
        let bridge = bridge_spawn.spawn(domain_id, logs)?;
        let processes_started =
            2 + usize::from(wake.is_some()) + controllers.len() + usize::from(mock.is_some());
        say(&format!(
            "{processes_started} processes started in {:.1} s (fleet.processes {})",
            t_start.elapsed().as_secs_f64(),
            processes.as_str()
        ));
        Ok(Self {
            recorder,
            mock,
            wake,
            controllers,
            bridge,
            bridge_spawn,
            bridge_restarts: 0,
            restarts,
            respawner: respawn::Respawner::new(fleet.fleet.respawn),
            pending: BTreeMap::new(),
            respawns: Vec::new(),
        })
    }

    /// Every node but the bridge.
    fn others_mut(&mut self) -> impl Iterator<Item = &mut NodeProc> {
        std::iter::once(&mut self.recorder)
            .chain(self.mock.iter_mut())
            .chain(self.wake.iter_mut())
            .chain(self.controllers.iter_mut())
    }

    /// Every node, the bridge among them, in start order.
    fn all(&self) -> impl Iterator<Item = &NodeProc> {
        std::iter::once(&self.recorder)
            .chain(self.mock.iter())
            .chain(self.wake.iter())
            .chain([&self.bridge])
            .chain(self.controllers.iter())
    }

    /// The supervision loop: until the bridge exits (done, or failed after its start-up
    /// restarts), Ctrl-C, or `deadline`; restarts stalled nodes and reports the others' deaths.
    fn supervise(
        &mut self,
        deadline: Duration,
        stop: &AtomicBool,
        estop: Option<&EstopKey>,
    ) -> anyhow::Result<Watched> {
        let mut watch_start = Instant::now();
        let mut w = Watched {
            bridge_status: None,
            unexpected: Vec::new(),
            interrupted: false,
            bridge_cpu: None,
        };
        let logs = self.restarts.logs.clone();
        loop {
            if let Some(s) = self.bridge.poll() {
                if self.bridge_restarts < STARTUP_RESTARTS
                    && stalled_at_startup(&mut self.bridge, &logs, self.bridge_restarts + 1)
                {
                    self.bridge_restarts += 1;
                    say(&format!(
                        "fleet_bridge stalled while creating its endpoints (middleware), before \
                         commanding anything: starting it again ({} of {STARTUP_RESTARTS})",
                        self.bridge_restarts
                    ));
                    self.bridge = self.bridge_spawn.spawn(self.restarts.domain_id, &logs)?;
                    watch_start = Instant::now();
                    continue;
                }
                w.bridge_status = Some(s);
                break;
            }
            if let Some(k) = estop {
                k.poll();
            }
            if stop.load(Ordering::SeqCst) {
                say("Ctrl-C: landing the fleet");
                w.interrupted = true;
                break;
            }
            if watch_start.elapsed() > deadline {
                say(&format!(
                    "fleet_bridge still running after {:.0} s: stopping it",
                    deadline.as_secs_f64()
                ));
                break;
            }
            let Self {
                recorder,
                mock,
                wake,
                controllers,
                restarts,
                respawner,
                pending,
                respawns,
                ..
            } = self;
            let others = std::iter::once(recorder)
                .chain(mock.iter_mut())
                .chain(wake.iter_mut())
                .chain(controllers.iter_mut());
            for p in others {
                if p.reported {
                    continue;
                }
                if let Some(due) = pending.get(&p.name) {
                    if Instant::now() >= *due {
                        pending.remove(&p.name);
                        let attempt = respawns.iter().filter(|r| r.node == p.name).count();
                        restarts.respawn(p, u32::try_from(attempt).unwrap_or(u32::MAX))?;
                        say(&format!("{} started again (respawn {attempt})", p.name));
                    }
                    continue;
                }
                if p.ready.load(Ordering::SeqCst) {
                    if let Some(r) = respawns
                        .iter_mut()
                        .rev()
                        .find(|r| r.node == p.name && r.back_ns.is_none())
                    {
                        r.back_ns = Some(respawn::wall_ns());
                        say(&format!(
                            "{} is back (READY {:.2} s after its death)",
                            p.name,
                            r.back_ns.unwrap_or(r.died_ns).saturating_sub(r.died_ns) as f64 * 1e-9
                        ));
                    }
                }
                let Some(s) = p.poll() else { continue };
                if restarts.restart_if_stalled(p)? {
                    continue;
                }
                let d = describe(&s);
                match respawner.on_death(&p.name) {
                    respawn::Decision::Restart { after_s, attempt } => {
                        say(&format!(
                            "{} died in flight ({d}): starting it again in {after_s:.1} s \
                             (respawn {attempt} of {})",
                            p.name,
                            respawner.tries()
                        ));
                        respawns.push(respawn::Respawned {
                            node: p.name.clone(),
                            died_ns: respawn::wall_ns(),
                            back_ns: None,
                        });
                        pending.insert(
                            p.name.clone(),
                            Instant::now() + Duration::from_secs_f64(after_s),
                        );
                        continue;
                    }
                    respawn::Decision::GiveUp { tries } => say(&format!(
                        "{} died in flight ({d}) after {tries} respawn(s): no more tries \
                         (fleet.respawn.tries)",
                        p.name
                    )),
                    respawn::Decision::NotRespawned => {}
                }
                p.reported = true;
                say(&format!(
                    "{} exited unexpectedly ({d}); the others keep running",
                    p.name
                ));
                w.unexpected.push((p.name.clone(), d));
            }
            w.bridge_cpu = procs::cpu_seconds(self.bridge.pid()).or(w.bridge_cpu);
            std::thread::sleep(Duration::from_millis(100));
        }
        // died, and the flight ended before its restart was due
        for name in std::mem::take(&mut self.pending).into_keys() {
            w.unexpected
                .push((name, "died in flight; its respawn was still due".into()));
        }
        Ok(w)
    }

    /// The stop sequence: the CPU used so far, then SIGINT the bridge (it lands) and wait, then
    /// the controllers, the wake node, the mock fleet and last the recorder (so the landing is
    /// in the bag); SIGKILL after timeouts. True when the bridge exited 0 (landed).
    fn stop(&mut self, w: &Watched, t_start: Instant) -> bool {
        self.say_cpu(w.bridge_cpu, t_start);
        let mut killed = Vec::new();
        // The bridge lands the drones on SIGINT, within its own land deadline.
        let land_bound = Duration::from_secs_f64(fleet_bridge::config::LAND_DEADLINE_S + 5.0);
        let bridge_status = match w.bridge_status {
            Some(s) => s,
            None => {
                self.bridge.signal(libc::SIGINT);
                match self.bridge.wait_for(land_bound) {
                    Some(s) => s,
                    None => {
                        say(&format!(
                            "fleet_bridge did not exit within {:.0} s of SIGINT: SIGKILL",
                            land_bound.as_secs_f64()
                        ));
                        killed.push(self.bridge.name.clone());
                        self.bridge.kill().unwrap_or_else(|| {
                            std::os::unix::process::ExitStatusExt::from_raw(libc::SIGKILL)
                        })
                    }
                }
            }
        };
        self.bridge.reported = true;
        say(&format!(
            "fleet_bridge finished ({})",
            describe(&bridge_status)
        ));
        let t = Duration::from_secs(3);
        killed.extend(stop_group(
            &mut self.controllers.iter_mut().collect::<Vec<_>>(),
            t,
        ));
        killed.extend(stop_group(&mut self.wake.iter_mut().collect::<Vec<_>>(), t));
        if let Some(m) = self.mock.as_mut() {
            killed.extend(stop_group(&mut [m], t));
        }
        // The recorder finishes the bag (summary, metadata.yaml) on SIGINT: give it time.
        killed.extend(stop_group(
            &mut [&mut self.recorder],
            Duration::from_secs(10),
        ));
        self.others_mut().for_each(NodeProc::join_output);
        self.bridge.join_output();
        if let Some(s) = self.recorder.status.filter(|s| !s.success()) {
            say(&format!("recorder ended with {}", describe(&s)));
        }
        say(&format!(
            "all nodes stopped after {:.1} s{}",
            t_start.elapsed().as_secs_f64(),
            if w.interrupted { " (interrupted)" } else { "" }
        ));
        if !killed.is_empty() {
            say(&format!("SIGKILLed: {}", killed.join(", ")));
        }
        bridge_status.success()
    }

    /// The launcher's CPU line: every node's CPU seconds so far (the bridge's as last read
    /// while it ran, if it has exited).
    fn say_cpu(&self, bridge_cpu: Option<f64>, t_start: Instant) {
        let mut cpu_total = 0.0;
        let mut cpu_parts = Vec::new();
        for p in self.all() {
            let last = if std::ptr::eq(p, &self.bridge) {
                bridge_cpu
            } else {
                None
            };
            if let Some(c) = procs::cpu_seconds(p.pid()).or(last) {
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
    }

    /// Nodes that restarted their DDS transport in-process, and how often (each said so).
    fn transport_restarts(&self) -> BTreeMap<String, usize> {
        let restarted: BTreeMap<String, usize> = self
            .all()
            .map(|p| (p.name.clone(), p.transport_restarts.load(Ordering::SeqCst)))
            .filter(|(_, n)| *n > 0)
            .collect();
        for (name, n) in &restarted {
            say(&format!(
                "{name} restarted its DDS transport {n} time(s) in flight"
            ));
        }
        restarted
    }
}

impl BridgeSpawn {
    fn spawn(&self, domain_id: u16, logs: &Path) -> anyhow::Result<NodeProc> {
        spawn(&self.exe, self.name, self.kind, &self.args, domain_id, logs)
    }
}

/// What the launcher itself saw go wrong with the nodes.
#[derive(Debug, Clone, Default)]
pub struct RunFaults {
    /// Nodes that exited before shutdown: (name, status in words).
    pub died: Vec<(String, String)>,
    /// Nodes that restarted their DDS transport in-process, and how often.
    pub transport_restarts: BTreeMap<String, usize>,
    /// Nodes that died in flight and were started again (`fleet.respawn`).
    pub respawns: Vec<respawn::Respawned>,
}

/// Reads `bag_dir` back and writes summary.json, trajectory.csv and (optionally) the plots to
/// `out`, as `anseroids sim` does; prints the headline. A drone whose controller is among
/// `seen.died` and that then left is reported as `controller_died`.
///
/// The verdict: `emergency_stop` (then also the `final_shape`: an e-stopped flight is never a
/// V), `faults` when a drone left early, a node died or the bridge refused or cut anything, else
/// `ok`.
pub fn summarise_bag(
    fleet: &FleetFile,
    out: &Path,
    bag_dir: &Path,
    plots: bool,
    seen: &RunFaults,
) -> anyhow::Result<()> {
    // a respawned controller whose drone landed before it was back died all the same
    let died: Vec<String> = seen
        .died
        .iter()
        .map(|(n, _)| n.clone())
        .chain(seen.respawns.iter().map(|r| r.node.clone()))
        .collect();
    let mut flight = replay::read_flight(bag_dir, fleet)?;
    for (id, (_, why)) in flight.left.iter_mut() {
        if why.starts_with("watchdog") && died.iter().any(|n| *n == format!("{id}/anseroid")) {
            *why = "controller_died".into();
        }
    }
    for a in flight.agents.iter_mut() {
        if let Some((_, why)) = flight.left.get(&a.id) {
            a.left_reason = Some(why.clone());
        }
    }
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
    // with motion capture every pose is on /poses, with tf on /tf: the per-drone pose topics
    // stay empty
    let mocap = fleet.fleet.pose_source != fleet::PoseSource::PerDrone;
    let silent_by_design = |t: &str| mocap && t.ends_with("/pose");
    for (topic, n) in flight
        .topic_counts
        .iter()
        .filter(|(t, n)| **n == 0 && !silent_by_design(t))
    {
        say(&format!("topic {topic} recorded no messages ({n})"));
    }
    if !flight.t0_from_health {
        say("no FLYING health in the bag: t = 0 at the first controller status");
    }
    for (id, (held, of)) in &flight.separation_guard {
        say(&format!(
            "separation guard held {id} back in {held} of its {of} health reports in flight"
        ));
    }
    let separation_guard: BTreeMap<&String, u64> = flight
        .separation_guard
        .iter()
        .map(|(id, (held, _))| (id, *held))
        .collect();
    let duration_s = flight
        .agents
        .iter()
        .filter_map(|a| a.samples.last().map(|s| s.t))
        .fold(0.0, f64::max);
    let rec = sim::recorded::Recording {
        name: &fleet.fleet.name,
        params: &fleet.params,
        controller: &fleet.controller,
        duration_s,
        dt: fleet.dt(),
        agents: std::mem::take(&mut flight.agents),
    };
    let result = sim::recorded::summarise_recording(&rec).context("summarising the flight")?;
    for (id, (t, why)) in &flight.left {
        say(&format!(
            "{id} left the formation at {t:.1} s ({why}); judged without it from then on"
        ));
    }
    if !flight.never_flew.is_empty() {
        say(&format!(
            "never reached formation flight: {}",
            flight.never_flew.join(", ")
        ));
    }
    let verdict = if flight.emergency_stop_s.is_some() {
        "emergency_stop"
    } else if !(flight.left.is_empty()
        && flight.never_flew.is_empty()
        && died.is_empty()
        && seen.transport_restarts.is_empty()
        && seen.respawns.is_empty()
        && flight.faults.is_empty())
    {
        "faults"
    } else {
        "ok"
    };
    let final_shape = match flight.emergency_stop_s {
        Some(_) => serde_json::json!("emergency_stop"),
        None => serde_json::to_value(result.summary.final_shape)?,
    };
    let faults = serde_json::json!({
        "node_deaths": seen.died.iter().map(|(n, why)| (n.clone(), why.clone())).collect::<BTreeMap<_, _>>(),
        "transport_restarts": seen.transport_restarts,
        "left": flight.left.iter().map(|(id, (t, why))| (id.clone(), serde_json::json!({"left_s": t, "reason": why}))).collect::<BTreeMap<_, _>>(),
        "never_flew": flight.never_flew,
        "emergency_stop_s": flight.emergency_stop_s,
        "bridge": flight.faults,
    });
    let drones: Vec<String> = fleet.drones().iter().map(|d| d.name.clone()).collect();
    let shapes: Vec<(f64, bool)> = result
        .shapes
        .iter()
        .map(|(t, s)| (*t, *s == sim::analysis::Shape::V))
        .collect();
    let respawns: Vec<respawn::RespawnFigures> = seen
        .respawns
        .iter()
        .map(|r| respawn::figures(r, flight.t0_ns, &flight.cmd_ns, &drones, &shapes))
        .collect();
    let fmt = |v: Option<f64>| v.map_or("never".to_string(), |t| format!("{t:.2} s"));
    for r in &respawns {
        say(&format!(
            "respawn of {}: died {:.2} s, READY {}, commands again {}, V again {}",
            r.node,
            r.died_s,
            fmt(r.back_s),
            fmt(r.commands_s),
            fmt(r.v_again_s)
        ));
    }
    let lab_report = LabReport::of(fleet, &flight);
    if let Some(line) = lab_report.line() {
        say(&line);
    }
    let lab = serde_json::to_value(&lab_report)?;
    // the bridge's measured pose rate per drone while it flew (health), against the bounds
    let ps = fleet.fleet.pose_settings();
    for (id, r) in &flight.pose_rates {
        if r.min_hz < ps.warn_hz {
            say(&format!(
                "{id}: pose rate fell to {:.1} Hz in flight (median {:.1} Hz; \
                 fleet.pose_rate_warn_hz {} Hz)",
                r.min_hz, r.median_hz, ps.warn_hz
            ));
        }
    }
    let poses = serde_json::json!({
        "source": ps.source.as_str(),
        "frame_id": ps.frame_id,
        "rate_hz": flight.pose_rates,
    });
    let mut summary = serde_json::to_value(&result.summary)?;
    if let Some(m) = summary.as_object_mut() {
        m.insert("poses".into(), poses.clone());
        m.insert("lab".into(), lab.clone());
        m.insert("verdict".into(), verdict.into());
        m.insert("final_shape".into(), final_shape.clone());
        m.insert("faults".into(), faults.clone());
        // Nodes started again in flight (fleet.respawn): died, back (READY), commands again,
        // and the next V, flight s.
        m.insert("respawns".into(), serde_json::to_value(&respawns)?);
        // How often the bridge's last line of defence held a drone, per drone (none: empty).
        m.insert(
            "separation_guard_reports".into(),
            serde_json::to_value(&separation_guard)?,
        );
    }
    let file = out.join("summary.json");
    std::fs::write(&file, serde_json::to_string_pretty(&summary)? + "\n")
        .with_context(|| format!("writing {}", file.display()))?;
    sim::run::write_trajectory(&out.join("trajectory.csv"), &result)
        .context("writing trajectory.csv")?;
    if plots {
        sim::figures::write_all(
            out,
            &fleet.fleet.name,
            &fleet.params,
            fleet.controller.theta_g,
            &result,
            true,
        )
        .context("drawing plots")?;
        plot_lab_tracks(&out.join("lab_tracks.png"), fleet, &flight)
            .context("drawing lab_tracks.png")?;
    }
    let s = &result.summary;
    println!(
        "{}",
        serde_json::to_string_pretty(&serde_json::json!({
            "fleet": s.scenario, "agents": s.agents, "formation_s": s.duration_s,
            "verdict": verdict, "final_shape": final_shape, "emergence_time_s": s.emergence_time_s,
            "followers_in_upwash": s.followers_in_upwash, "relaxed_fraction": s.relaxed_fraction,
            "min_separation_m": s.min_separation_m, "flock_speed_final": s.flock_speed_final,
            "separation_guard_reports": separation_guard,
            "lab": lab,
            "poses": poses,
            "faults": faults,
            "respawns": respawns,
            "out": out.display().to_string(),
        }))?
    );
    Ok(())
}

/// mm: what a lab tape measures.
fn mm(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

/// An axis-aligned box in the lab, m (ENU).
#[derive(Debug, Clone, Copy, serde::Serialize)]
struct LabBox {
    min: [f64; 3],
    max: [f64; 3],
}

impl LabBox {
    fn new((lo, hi): ([f64; 3], [f64; 3])) -> Self {
        Self {
            min: lo.map(mm),
            max: hi.map(mm),
        }
    }

    fn contains(&self, other: &LabBox) -> bool {
        (0..3).all(|i| other.min[i] >= self.min[i] && other.max[i] <= self.max[i])
    }
}

/// summary.json's `lab`: the frame, the arena, the box the drones' lab poses actually used over
/// the formation, whether it stayed inside, and how far (model m) and how fast (model m/s) a
/// moving frame went.
#[derive(Debug, Clone, serde::Serialize)]
struct LabReport {
    frame: fleet::FrameMode,
    arena_m: Option<LabBox>,
    used_m: Option<LabBox>,
    inside_arena: Option<bool>,
    frame_travelled_m: Option<f64>,
    v_ref_mean_mps: Option<f64>,
}

impl LabReport {
    fn of(fleet: &FleetFile, flight: &replay::Flight) -> Self {
        let arena_m = fleet.lab.arena.map(|g| LabBox::new((g.min, g.max)));
        let used_m = flight.lab_extent.map(LabBox::new);
        Self {
            frame: fleet.lab.frame,
            arena_m,
            used_m,
            inside_arena: arena_m.zip(used_m).map(|(a, u)| a.contains(&u)),
            frame_travelled_m: flight.frame_last.map(|f| mm(f.travelled_m)),
            v_ref_mean_mps: flight.frame_last.map(|f| mm(f.v_ref_mps)),
        }
    }

    /// The headline's line on where in the lab the flight went.
    fn line(&self) -> Option<String> {
        let u = self.used_m?;
        let span = |k: usize| format!("{:.2}..{:.2}", u.min[k], u.max[k]);
        let arena = match (self.arena_m, self.inside_arena) {
            (Some(a), inside) => format!(
                "arena x {:.1}..{:.1}, y {:.1}..{:.1}, z {:.1}..{:.1} m, {}",
                a.min[0],
                a.max[0],
                a.min[1],
                a.max[1],
                a.min[2],
                a.max[2],
                if inside == Some(true) {
                    "every pose inside"
                } else {
                    "LEFT THE ARENA"
                }
            ),
            (None, _) => "no arena set".to_string(),
        };
        let travelled = self.frame_travelled_m.map_or(String::new(), |d| {
            format!("; the model frame travelled {d:.1} m")
        });
        Some(format!(
            "lab ({} frame): drones used x {}, y {}, z {} m; {arena}{travelled}",
            self.frame.as_str(),
            span(0),
            span(1),
            span(2),
        ))
    }
}

/// lab_tracks.png: every drone's lab track over the formation, inside the arena's outline.
fn plot_lab_tracks(path: &Path, fleet: &FleetFile, flight: &replay::Flight) -> anyhow::Result<()> {
    let agents: Vec<plots::AgentTrack> = flight
        .lab_tracks
        .iter()
        .filter(|(_, v)| !v.is_empty())
        .map(|(id, v)| plots::AgentTrack {
            id: id.clone(),
            t: v.iter().map(|p| p.0).collect(),
            x: v.iter().map(|p| p.1).collect(),
            y: v.iter().map(|p| p.2).collect(),
        })
        .collect();
    if agents.is_empty() {
        return Ok(());
    }
    let end = agents
        .iter()
        .filter_map(|a| a.t.last().copied())
        .fold(0.0, f64::max);
    let tracks = plots::Tracks {
        agents,
        snapshot_times: vec![0.0, 0.5 * end, end],
        outline: fleet
            .lab
            .arena
            .map(|g| ((g.min[0], g.min[1]), (g.max[0], g.max[1]))),
    };
    let title = format!(
        "{}: lab tracks ({} frame) in the arena",
        fleet.fleet.name,
        fleet.lab.frame.as_str()
    );
    plots::plot_tracks(
        path,
        &tracks,
        &plots::PlotStyle::default().with_title(title),
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stand-in `anseroids` executable: `node <kind> <dir> <mode>`, counting its starts in
    /// `<dir>/starts`. Modes: `stall-once` (first start exits 6 before READY, later ones are
    /// READY), `stall-always` (always exits 6 before READY), `ready-then-6` (READY, then 6).
    fn fake_exe(dir: &Path) -> PathBuf {
        let exe = dir.join("fake-anseroids");
        let script = r#"#!/bin/sh
d="$3"; n=$(cat "$d/starts" 2>/dev/null || echo 0); n=$((n + 1)); echo "$n" > "$d/starts"
case "$4" in
  stall-once) [ "$n" -eq 1 ] && { echo "start-up stalled (fake)"; exit 6; } ;;
  stall-always) echo "start-up stalled (fake)"; exit 6 ;;
  ready-then-6) echo READY; exit 6 ;;
esac
echo READY
exec sleep 30
"#;
        std::fs::write(&exe, script).expect("write the fake executable");
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&exe, std::fs::Permissions::from_mode(0o755))
            .expect("make it executable");
        exe
    }

    fn restarts(dir: &Path) -> Restarts {
        Restarts {
            exe: fake_exe(dir),
            domain_id: 0,
            logs: dir.join("logs"),
            nodes: std::collections::HashMap::new(),
        }
    }

    fn args(dir: &Path, mode: &str) -> Vec<String> {
        vec![dir.display().to_string(), mode.into()]
    }

    fn starts(dir: &Path) -> String {
        std::fs::read_to_string(dir.join("starts"))
            .unwrap_or_default()
            .trim()
            .to_string()
    }

    #[test]
    fn a_controller_that_stalls_at_startup_is_started_again_keeping_the_stalled_log() {
        let tmp = tempfile::tempdir().expect("temp dir");
        let mut r = restarts(tmp.path());
        let stop = AtomicBool::new(false);
        let name = "cf1/anseroid";
        let mut p = r
            .spawn_ready(
                name,
                "anseroid",
                args(tmp.path(), "stall-once"),
                Duration::from_secs(10),
                &stop,
            )
            .expect("spawn");
        assert!(p.ready.load(Ordering::SeqCst), "the second start is READY");
        assert_eq!(starts(tmp.path()), "2");
        assert_eq!(r.nodes[name].done, 1);
        let kept = tmp.path().join("logs/cf1/anseroid.stalled-1.log");
        let text = std::fs::read_to_string(&kept).unwrap_or_default();
        assert!(
            text.contains("stalled (fake)"),
            "{}: {text:?}",
            kept.display()
        );
        p.kill();
    }

    #[test]
    fn a_node_that_keeps_stalling_is_started_again_at_most_twice() {
        let tmp = tempfile::tempdir().expect("temp dir");
        let mut r = restarts(tmp.path());
        let stop = AtomicBool::new(false);
        let mut p = r
            .spawn_ready(
                "recorder",
                "recorder",
                args(tmp.path(), "stall-always"),
                Duration::from_secs(10),
                &stop,
            )
            .expect("spawn");
        assert!(!p.ready.load(Ordering::SeqCst));
        assert_eq!(p.poll().and_then(|s| s.code()), Some(6));
        assert_eq!(starts(tmp.path()), "3", "one start and two restarts");
        assert!(!r.restart_if_stalled(&mut p).expect("no spawn"));
        for n in 1..=2 {
            assert!(tmp
                .path()
                .join(format!("logs/recorder.stalled-{n}.log"))
                .is_file());
        }
    }

    #[test]
    fn exit_code_6_after_ready_is_not_taken_for_a_startup_stall() {
        let tmp = tempfile::tempdir().expect("temp dir");
        let mut r = restarts(tmp.path());
        let mut p = r
            .spawn("wake_sim", "wake-sim", args(tmp.path(), "ready-then-6"))
            .expect("spawn");
        assert!(p.wait_for(Duration::from_secs(10)).is_some());
        // The READY line is read by the pumps; let them finish before judging.
        p.join_output();
        assert!(!r.restart_if_stalled(&mut p).expect("no spawn"));
        assert_eq!(starts(tmp.path()), "1");
    }

    #[test]
    fn nodes_not_started_through_restarts_are_never_restarted() {
        let tmp = tempfile::tempdir().expect("temp dir");
        let mut r = restarts(tmp.path());
        let logs = tmp.path().join("logs");
        let mut p = spawn(
            &r.exe,
            "other",
            "x",
            &args(tmp.path(), "stall-always"),
            0,
            &logs,
        )
        .expect("spawn");
        assert!(p.wait_for(Duration::from_secs(10)).is_some());
        assert!(!r.restart_if_stalled(&mut p).expect("no spawn"));
        assert_eq!(starts(tmp.path()), "1");
    }
}
