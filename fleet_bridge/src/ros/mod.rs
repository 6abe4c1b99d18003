//! The only module of `fleet_bridge` that touches `ros_io`, one concept a file: the bridge's
//! transport and its in-process restart ([`transport`]), the crazyswarm2 endpoints and their
//! discovery ([`cs2`]), the server's parameter reads ([`params`]) and the checks before
//! take-off ([`preflight`]); this file starts the node and runs its loop. Everything decided
//! here is decided by [`crate::node`], [`crate::main_loop`] and [`crate::backend::crazyswarm2`];
//! these modules move messages.

mod cs2;
mod params;
mod preflight;
mod transport;

use crate::backend::crazyswarm2::{Crazyswarm2Backend, Cs2Options};
use crate::backend::FleetBackend;
use crate::config::{bridge_config_from_fleet, BridgeConfig};
use crate::main_loop::{run_loop, DiscoveryPolicy};
use crate::node::{BridgeNode, Exit, RunOptions};
use crate::supervisor::Bridge;
use anyhow::Context as _;
use crazyswarm2::DroneId;
use cs2::{Cs2Needs, RosCs2Transport};
use fleet::fleet_file::BackendKind;
use fleet::FleetFile;
use node_kit::startup::StartupWatchdog;
use params::read_controllers;
use preflight::preflight;
use ros_io::{build_node, ServiceStyle, EXIT_STARTUP_STALLED};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use transport::{endpoints, BridgeIo};

/// Installs the process's SIGINT/SIGTERM handler (shared with every node of the process); the
/// loop counts signals with [`signal_count`] (first: land, second: give up at once).
fn install_signal_handler() {
    if let Err(e) = node_kit::stop_flag() {
        tracing::warn!("{e}");
    }
}

fn drone_ids(f: &FleetFile) -> Vec<DroneId> {
    f.drones()
        .into_iter()
        .map(|r| DroneId::new(r.name.clone()))
        .collect()
}

/// Settings of the bridge node that are not in the fleet file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BridgeRosOptions {
    /// crazyswarm2 backend options.
    pub cs2: Cs2Options,
    /// Bound on waiting for the crazyswarm2 services at startup, s.
    pub wait_services_s: f64,
    /// Run control.
    pub run: RunOptions,
    /// Run on `/clock` (sim time) instead of the system clock.
    pub use_sim_time: bool,
}

/// Run the bridge node on `fleet` until it ends; returns how.
pub(crate) fn run_bridge(fleet: &FleetFile, opts: BridgeRosOptions) -> anyhow::Result<Exit> {
    install_signal_handler();
    let watchdog = StartupWatchdog::start(EXIT_STARTUP_STALLED);
    // Fault injection for the launcher's restart test: the first start (the one that creates
    // the flag file) hangs like the middleware stall the watchdog exists for.
    if let Some(flag) = std::env::var_os("ANSEROIDS_FAULT_STALL_STARTUP_ONCE") {
        let first = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&flag)
            .is_ok();
        if first {
            tracing::warn!("fault injection: start-up stalls (ANSEROIDS_FAULT_STALL_STARTUP_ONCE)");
            loop {
                std::thread::sleep(Duration::from_secs(60));
            }
        }
    }
    let cfg = bridge_config_from_fleet(fleet).context("bridge configuration")?;
    let ids = drone_ids(fleet);
    let backend = fleet.fleet.backend;
    let cs2 = matches!(backend, BackendKind::Mock | BackendKind::Crazyswarm2);
    let (setup_ids, wd) = (ids.clone(), watchdog.clone());
    let style = ServiceStyle::from(fleet.fleet.service_mapping);
    if cs2 {
        tracing::info!(?style, "crazyswarm2 services in this request/reply mapping");
    }
    if backend == BackendKind::Crazyswarm2 {
        // not refused: a lab may run its server from another file; said before take-off
        for gap in &fleet.registry.crazyswarm2_gaps {
            tracing::warn!(file = %fleet.path.display(), "crazyswarm2 would need: {gap}");
        }
    }
    let source = fleet.fleet.pose_source;
    let (node, (topics, eps)) = build_node("/", "fleet_bridge", move |node| {
        endpoints(node, &setup_ids, cs2, style, source, &|| wd.progress())
    })
    .context("starting the ROS node")?;
    let mut node = node;
    let clock = ros_io::clock::node_clock_with_progress(&mut node, opts.use_sim_time, &|| {
        watchdog.progress()
    })?;
    let shared = eps.map(|e| Arc::new(Mutex::new(e)));
    let mut io = BridgeIo {
        node,
        ids: ids.clone(),
        style,
        source,
        topics,
        cs2: shared.clone(),
        restarts: 0,
        clock,
    };
    let rate = fleet.fleet.rate_hz;
    match (backend, shared) {
        (BackendKind::Mock | BackendKind::Crazyswarm2, Some(shared)) => {
            let mut transport = RosCs2Transport::new(shared, io.clock.clone());
            let policy = DiscoveryPolicy {
                deadline_s: opts.wait_services_s,
                ..DiscoveryPolicy::default()
            };
            let need = Cs2Needs {
                setpoint: cfg.setpoint,
                arming: cfg
                    .drones
                    .iter()
                    .filter(|d| d.needs_arming)
                    .map(|d| d.id.clone())
                    .collect(),
            };
            let found = transport.discover(&io.node, &policy, &need, &|| watchdog.progress());
            watchdog.finish();
            if found == 0 {
                // Nothing at all: the all-or-nothing start of the Python server, or no server.
                anyhow::bail!(
                    "no drone's crazyswarm2 services appeared within {} s (each drone is \
                     reported above). crazyswarm2's Python server (crazyflie_server_py) creates \
                     them only after every drone in its crazyflies.yaml connected and closes \
                     every link if one fails: find the first failed URI in its log, fix or \
                     disable that robot (`enabled: false`) and restart it; the cpp server \
                     serves each drone as it connects",
                    opts.wait_services_s
                );
            }
            if found < ids.len() {
                tracing::warn!(
                    found,
                    drones = ids.len(),
                    "flying the drones whose crazyswarm2 services were found; the others stay \
                     on the ground"
                );
            }
            // the simple mock has no server parameters: it tracks every setpoint type
            let controllers =
                match backend == BackendKind::Crazyswarm2 || fleet.mock.firmware.is_some() {
                    true => read_controllers(&mut io.node, &ids, opts.cs2.service_timeout_s),
                    false => BTreeMap::new(),
                };
            let mut backend = Crazyswarm2Backend::new(transport, ids.iter().cloned(), opts.cs2);
            backend.set_controllers(controllers);
            let bridge = Bridge::new(cfg, backend).context("bridge configuration")?;
            let node =
                BridgeNode::new(bridge, opts.run).with_pose_source(fleet.fleet.pose_settings());
            run_node_loop(&mut io, node, rate)
        }
        (BackendKind::Crazyflie, _) => {
            watchdog.finish();
            run_crazyflie(fleet, cfg, &mut io, opts, rate)
        }
        (BackendKind::Mock | BackendKind::Crazyswarm2, None) => {
            anyhow::bail!("the crazyswarm2 transport was not created")
        }
    }
}

#[cfg(feature = "crazyflie")]
fn run_crazyflie(
    fleet: &FleetFile,
    cfg: BridgeConfig,
    io: &mut BridgeIo,
    opts: BridgeRosOptions,
    rate: f64,
) -> anyhow::Result<Exit> {
    use crate::backend::crazyflie::{CrazyflieBackend, CrazyflieOptions};
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("tokio runtime for crazyflie-lib")?;
    let drones = fleet
        .drones()
        .into_iter()
        .map(|r| (DroneId::new(r.name.clone()), r.uri.as_str().to_owned()));
    let backend = CrazyflieBackend::new(rt.handle().clone(), drones, CrazyflieOptions::default());
    let bridge = Bridge::new(cfg, backend).context("bridge configuration")?;
    let node = BridgeNode::new(bridge, opts.run).with_pose_source(fleet.fleet.pose_settings());
    run_node_loop(io, node, rate)
}

#[cfg(not(feature = "crazyflie"))]
fn run_crazyflie(
    _fleet: &FleetFile,
    _cfg: BridgeConfig,
    _io: &mut BridgeIo,
    _opts: BridgeRosOptions,
    _rate: f64,
) -> anyhow::Result<Exit> {
    anyhow::bail!(
        "fleet.backend `crazyflie` needs fleet_bridge built with the cargo feature `crazyflie` \
         (cargo build -p fleet_bridge --features crazyflie); or use backend `crazyswarm2`/`mock`"
    )
}

fn run_node_loop<B: FleetBackend>(
    io: &mut BridgeIo,
    mut logic: BridgeNode<B>,
    rate_hz: f64,
) -> anyhow::Result<Exit> {
    let clock = io.clock.clone();
    preflight(io, &mut logic, &clock)?;
    let (exit, _stats) = run_loop(io, &mut logic, rate_hz, &clock);
    // RustDDS sends from its own thread: give the final health (every drone's last state) time
    // to leave before the process exits
    std::thread::sleep(Duration::from_millis(200));
    Ok(exit)
}
