//! The only module of this crate that touches ROS: `/<id>/wake` and the fleet's poses in,
//! `/<id>/cmd_vel` and `/<id>/controller_status` out.

use std::time::{Duration, Instant};

use anseroids_model::{Fields, Mode, Vector2};
use anseroids_msgs::anseroids_msgs::msg::{ControllerStatus, WakeField};
use anseroids_msgs::geometry_msgs::msg::{Twist, Vector3};
use anseroids_msgs::std_msgs::msg::Header;
use anseroids_ros::{qos, RosNode};
use wake_sim_node::ros::{stamp, PoseInputs, WAKE_FRAME_ID};
use wake_sim_node::runtime::{now_s, Ticker};

use crate::logic::{AnseroidLogic, ControlOutput, TickOutput, WakeInput};

/// The logic's view of a WakeField (model plane; z components ignored).
pub fn wake_from_msg(m: &WakeField) -> WakeInput {
    WakeInput {
        fields: Fields {
            w: m.w,
            m: m.m,
            grad_w: Vector2::new(m.grad_w.x, m.grad_w.y),
            grad_m: Vector2::new(m.grad_m.x, m.grad_m.y),
            dw_dt: m.dw_dt,
            dm_dt: m.dm_dt,
            contributors: m.contributors,
            strongest: None,
        },
    }
}

/// `/<id>/cmd_vel`: linear.x = v (model m/s), angular.z = ω (rad/s, CCW+); the rest zero.
pub fn twist(o: &ControlOutput) -> Twist {
    Twist {
        linear: Vector3 {
            x: o.step.command.v,
            y: 0.0,
            z: 0.0,
        },
        angular: Vector3 {
            x: 0.0,
            y: 0.0,
            z: o.step.command.omega,
        },
    }
}

/// `/<id>/controller_status` for one step, stamped `now` (s since the Unix epoch).
pub fn status(id: &str, o: &ControlOutput, now: f64) -> ControllerStatus {
    let s = &o.step;
    ControllerStatus {
        header: Header {
            stamp: stamp(now),
            frame_id: WAKE_FRAME_ID.into(),
        },
        agent_id: id.to_string(),
        mode: match s.mode {
            Mode::Nominal => ControllerStatus::MODE_NOMINAL,
            Mode::Relaxed => ControllerStatus::MODE_RELAXED,
        },
        v_star: s.v_star,
        e_dot_predicted: s.e_dot_predicted,
        e: s.e,
        w: s.w,
        m: s.m,
        v_cmd: s.command.v,
        omega_cmd: s.command.omega,
        active_constraints: s.active.names().iter().map(|n| n.to_string()).collect(),
        leader: o.leader.clone().unwrap_or_default(),
        neighbours: o.neighbours,
        solve_time_us: o.solve_time_us,
    }
}

/// Runs drone `logic.id()`'s controller until `stop` or `duration_s`.
pub(crate) fn run_loop(
    mut logic: AnseroidLogic,
    fleet_ids: Vec<String>,
    rate_hz: f64,
    discover: bool,
    duration_s: Option<f64>,
    stop: &std::sync::atomic::AtomicBool,
) -> anyhow::Result<()> {
    let id = logic.id().to_string();
    let mut node = RosNode::new(&format!("/{id}"), "anseroid")?;
    let mut poses = PoseInputs::new(&mut node, fleet_ids.iter().map(String::as_str), discover)?;
    let wake = node.subscription::<WakeField>(&format!("/{id}/wake"), &qos::reliable(10))?;
    let cmd = node.publisher::<Twist>(&format!("/{id}/cmd_vel"), &qos::reliable(10))?;
    let stat = node
        .publisher::<ControllerStatus>(&format!("/{id}/controller_status"), &qos::reliable(10))?;
    tracing::info!(
        node = %node.fully_qualified_name(),
        domain_id = node.domain_id(),
        drone = %id,
        rate_hz,
        subscribed = ?poses.ids().collect::<Vec<_>>(),
        "anseroid_node running"
    );
    let start = Instant::now();
    let mut ticker = Ticker::new(rate_hz);
    let mut last_report = Instant::now();
    let mut published: u64 = 0;
    while ticker.wait(stop) {
        if duration_s.is_some_and(|d| start.elapsed().as_secs_f64() >= d) {
            break;
        }
        poses.discover(&mut node)?;
        let now = now_s();
        for (pid, st, p) in poses.drain(now) {
            logic.on_pose(&pid, st, p, now);
        }
        match wake.try_recv_all() {
            Ok(msgs) => {
                for rx in msgs {
                    if !rx.message.agent_id.is_empty() && rx.message.agent_id != id {
                        continue;
                    }
                    // rejections are counted and logged (rate-limited) by the logic
                    let _ = logic.on_wake(wake_from_msg(&rx.message), now);
                }
            }
            Err(e) => tracing::warn!(error = %e, "wake read failed"),
        }
        if let TickOutput::Command(o) = logic.tick(now) {
            if let Err(e) = cmd.publish(twist(&o)) {
                tracing::warn!(error = %e, "cmd_vel publish failed");
            }
            if let Err(e) = stat.publish(status(&id, &o, now)) {
                tracing::warn!(error = %e, "status publish failed");
            }
            published += 1;
        }
        if last_report.elapsed() >= Duration::from_secs(10) {
            last_report = Instant::now();
            let s = logic.view().stats();
            tracing::info!(
                drone = %id,
                published,
                fresh = ?logic.view().fresh_ids(now),
                poses_accepted = s.accepted,
                poses_non_finite = s.non_finite,
                wake_rejected = logic.wake_rejected(),
                overruns = ticker.overruns,
                "anseroid_node stats"
            );
        }
    }
    tracing::info!(drone = %id, "anseroid_node stopping");
    Ok(())
}
