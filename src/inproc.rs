//! The node graph in one thread, without middleware: every node's logic (one controller per
//! drone, the wake node, the bridge over simulated Crazyflies) wired as the topics wire them,
//! on one simulated clock. Deterministic, so it answers "does the graph's logic fly the same
//! way under this change" (a moving frame against a fixed one, a seed sweep through the
//! graph's own code) in seconds, where a launch answers it through DDS in minutes.
//!
//! What it leaves out is what the launch tests cover: DDS delivery, latency, process
//! scheduling. Every message is delivered once, in order, within the cycle it was sent; each
//! cycle is: the drones move, their poses reach every node, the wake node publishes, each
//! controller steps, the bridge turns the commands into setpoints and publishes the model
//! frame.

use std::collections::BTreeMap;

use anseroid_node::logic::{AnseroidLogic, TickOutput, WakeInput};
use anseroid_node::ros::twist;
use crazyswarm2::sim::MockConfig;
use crazyswarm2::DroneId;
use fleet::{FleetFile, Pose};
use fleet_bridge::backend::MockFleet;
use fleet_bridge::config::bridge_config_from_fleet;
use fleet_bridge::node::{BridgeNode, RunOptions};
use fleet_bridge::supervisor::Bridge;
use node_kit::{MonoTime, WallTime};
use sim::recorded::{RecordedAgent, Sample};
use wake_sim_node::logic::WakeLogic;

/// Why an in-process flight could not run.
#[derive(Debug, thiserror::Error)]
pub enum InprocError {
    /// The fleet file's bridge settings are invalid.
    #[error("bridge config: {0}")]
    Bridge(#[from] fleet_bridge::config::ConfigError),
}

/// One in-process flight: the model-plane samples a launch's summary is made of, and the lab
/// poses (m) the mock drones actually flew.
#[derive(Debug)]
pub struct InprocFlight {
    /// Per drone, one sample per controller step of formation flight; t = 0 at its start.
    pub agents: Vec<RecordedAgent>,
    /// Per drone: (t s, lab pose) over formation flight.
    pub lab: BTreeMap<String, Vec<(f64, Pose)>>,
    /// The model frame's distance travelled at the end, model m.
    pub frame_travelled_m: f64,
}

/// Flies `fleet` for `formation_s` of formation flight (after take-off) and returns what the
/// graph's nodes saw. `fleet.mock.seed` seeds nothing here: the mock drones are noise-free and
/// every run of the same file is the same.
pub fn fly(fleet: &FleetFile, formation_s: f64) -> Result<InprocFlight, InprocError> {
    let ids: Vec<String> = fleet.drones().iter().map(|r| r.name.clone()).collect();
    let cfg = bridge_config_from_fleet(fleet)?;
    let mock = MockFleet::new(
        MockConfig {
            tau_s: fleet.mock.tau_s,
            ..MockConfig::default()
        },
        fleet.drones().iter().map(|r| {
            let [x, y, z] = r.initial_position;
            (DroneId::new(r.name.clone()), Pose { x, y, z, yaw: 0.0 })
        }),
    );
    let mut bridge = BridgeNode::new(
        Bridge::new(cfg, mock)?,
        RunOptions {
            duration_s: Some(formation_s),
            ..RunOptions::default()
        },
    );
    let mut wake = WakeLogic::from_fleet(fleet);
    let mut ctrls: BTreeMap<String, AnseroidLogic> = ids
        .iter()
        .map(|id| (id.clone(), AnseroidLogic::from_fleet(fleet, id)))
        .collect();
    let mut samples: BTreeMap<String, Vec<Sample>> = BTreeMap::new();
    let mut lab: BTreeMap<String, Vec<(f64, Pose)>> = BTreeMap::new();
    let dt = fleet.dt();
    // One simulated clock for every node: the bridge reads it as its monotonic time, the
    // others as the wall clock, from a wall-clock-like origin (stamps must be positive, as on
    // the wire).
    let t0 = 1_000.0;
    let mut travelled = 0.0;
    bridge.start(MonoTime(t0));
    let max_steps = ((formation_s + 30.0) / dt).ceil() as u64;
    for k in 0..max_steps {
        let (mono, now) = (MonoTime(t0 + k as f64 * dt), WallTime(t0 + k as f64 * dt));
        let backend = bridge.bridge_mut().backend_mut();
        backend.step_to(mono);
        let poses = backend.poses();
        for (id, p) in &poses {
            let msg = ros_io::convert::pose_to_msg(p, ros_io::convert::stamp(now));
            bridge.on_pose(id, &msg, Some("mocap"), mono);
            wake.on_pose(id.as_str(), now, *p, now);
            for c in ctrls.values_mut() {
                c.on_pose(id.as_str(), now, *p, now);
            }
        }
        for w in wake.tick(now) {
            if let Some(c) = ctrls.get_mut(&w.id) {
                // a field the controller refuses is counted by it, as on the wire
                let _ = c.on_wake(WakeInput { fields: w.fields }, now);
            }
        }
        let flying = bridge.formation_since().map(|s| mono - s);
        for (id, c) in ctrls.iter_mut() {
            let TickOutput::Command(out) = c.tick(now) else {
                continue;
            };
            let cmd = out.step.command;
            bridge.on_twist(&DroneId::new(id.clone()), &twist(&out), Some(id), mono);
            if let (Some(t), Some(own)) = (flying, c.own_state(now)) {
                samples.entry(id.clone()).or_default().push(Sample {
                    t,
                    x: own.pos.x,
                    y: own.pos.y,
                    theta: own.theta,
                    v: cmd.v,
                    omega: cmd.omega,
                    w: out.step.w,
                    m: out.step.m,
                    e: out.step.e,
                    mode: out.step.mode,
                });
            }
        }
        if let Some(t) = flying {
            for (id, p) in &poses {
                lab.entry(id.to_string()).or_default().push((t, *p));
            }
        }
        let out = bridge.tick(mono);
        if let Some((frame, _)) = out.frame {
            travelled = frame.travelled_m;
            // as the bridge publishes it: stamped on the wall clock
            let frame = frame.restamp(now);
            wake.on_frame_motion(frame);
            for c in ctrls.values_mut() {
                c.on_frame_motion(frame);
            }
        }
        let landing = out.report.drones.iter().any(|d| {
            !matches!(
                d.phase,
                fleet_bridge::sequencer::FlightPhase::Formation { .. }
            )
        });
        if out.exit.is_some() || (bridge.formation_since().is_some() && landing) {
            break;
        }
    }
    let agents = samples
        .into_iter()
        .map(|(id, samples)| RecordedAgent {
            id,
            samples,
            left_reason: None,
        })
        .collect();
    Ok(InprocFlight {
        agents,
        lab,
        frame_travelled_m: travelled,
    })
}

/// The offline simulator's summary of an in-process flight (shape, emergence, savings).
pub fn summarise_inproc(
    fleet: &FleetFile,
    flight: InprocFlight,
) -> Result<sim::RunResult, model::ModelError> {
    let duration_s = flight
        .agents
        .iter()
        .filter_map(|a| a.samples.last().map(|s| s.t))
        .fold(0.0, f64::max);
    sim::recorded::summarise_recording(&sim::recorded::Recording {
        name: &fleet.fleet.name,
        params: &fleet.params,
        controller: &fleet.controller,
        duration_s,
        dt: fleet.dt(),
        agents: flight.agents,
    })
}
