//! The only module of this crate that touches ROS: `/<id>/wake` and the fleet's poses in,
//! `/<id>/cmd_vel` and `/<id>/controller_status` out.

use fleet::geometry::MODEL_FRAME_ID;
use model::{Fields, Mode, Vector2};
use msg::anseroids_msgs::msg::{ControllerStatus, WakeField};
use msg::geometry_msgs::msg::{Twist, Vector3};
use msg::std_msgs::msg::Header;
use node_kit::event_loop::{self, LoopConfig, LoopEnd, NodeLoop, Woken};
use node_kit::fleet_view::PoseVerdict;
use node_kit::latency::LatencyWindow;
use node_kit::{Clock, MonoTime, NodeClock, WallTime};
use ros_io::convert::{stamp, wall_time};
use ros_io::{build_node, qos, Waiter};
use ros_io::{PoseInputs, Publisher, RosNode, Subscription};

use crate::logic::{
    neighbours_after_command, AnseroidLogic, ControlOutput, StepSchedule, TickOutput, Trigger,
    WakeInput,
};

/// [`Waiter`] key of the `/<id>/wake` subscription (poses use keys from
/// [`ros_io::POSE_WAIT_KEY`] on).
const WAKE_WAIT_KEY: usize = 0;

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

/// Timing of one command, for `/<id>/controller_status` (wall clock).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CmdTiming {
    /// What triggered the step.
    pub trigger: Trigger,
    /// Arrival of the trigger at this node (for a deadline, the deadline).
    pub triggered: WallTime,
    /// Header stamp of the own pose the step used (publisher clock).
    pub pose_stamp: WallTime,
    /// Arrival of that pose at this node.
    pub pose_recv: WallTime,
    /// When `/<id>/cmd_vel` was published.
    pub sent: WallTime,
}

/// `/<id>/controller_status` for one step, stamped `now`, latency fields zero (see
/// [`status_timed`]).
pub fn status(id: &str, o: &ControlOutput, now: WallTime) -> ControllerStatus {
    let s = &o.step;
    ControllerStatus {
        header: Header {
            stamp: stamp(now),
            frame_id: MODEL_FRAME_ID.into(),
        },
        agent_id: id.to_string(),
        mode: match s.mode {
            Mode::Nominal => ControllerStatus::MODE_NOMINAL,
            Mode::Relaxed => ControllerStatus::MODE_RELAXED,
            Mode::Seeking => ControllerStatus::MODE_SEEKING,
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
        ..Default::default()
    }
}

/// `/<id>/controller_status` with the command's timing: stamped when the command was sent.
pub fn status_timed(id: &str, o: &ControlOutput, t: &CmdTiming) -> ControllerStatus {
    ControllerStatus {
        pose_stamp: stamp(t.pose_stamp),
        pose_to_cmd_us: (t.sent - t.pose_recv) * 1e6,
        trigger_to_cmd_us: (t.sent - t.triggered) * 1e6,
        trigger: match t.trigger {
            Trigger::Wake => ControllerStatus::TRIGGER_WAKE,
            Trigger::OwnPose => ControllerStatus::TRIGGER_OWN_POSE,
            Trigger::Deadline => ControllerStatus::TRIGGER_DEADLINE,
        },
        ..status(id, o, t.sent)
    }
}

/// Where the time of wake-triggered steps goes (p50/p99 per 10 s window, in the stats log).
#[derive(Default)]
struct Stages {
    /// own pose arrives here → the wake node stamps the field computed from it
    pose_to_field: LatencyWindow,
    /// field stamped → RustDDS receives it here (one DDS hop)
    field_hop: LatencyWindow,
    /// RustDDS receives the field → this thread runs (reader notification + scheduling)
    recv_to_woke: LatencyWindow,
    /// thread runs → step starts (draining the poses and the field)
    woke_to_tick: LatencyWindow,
    /// the step (fields, solve, leader)
    tick: LatencyWindow,
    /// `cmd_vel` publish call
    publish: LatencyWindow,
}

impl Stages {
    fn log(&mut self, id: &str) {
        let f = |w: &mut LatencyWindow| {
            w.take_summary()
                .map(|l| format!("{:.0}/{:.0}", l.p50_us, l.p99_us))
                .unwrap_or_default()
        };
        tracing::info!(
            drone = %id,
            pose_to_field_us = %f(&mut self.pose_to_field),
            field_hop_us = %f(&mut self.field_hop),
            recv_to_woke_us = %f(&mut self.recv_to_woke),
            woke_to_tick_us = %f(&mut self.woke_to_tick),
            tick_us = %f(&mut self.tick),
            publish_us = %f(&mut self.publish),
            "anseroid_node stages (p50/p99)"
        );
    }
}

/// The controller node in the event loop: its endpoints, logic and counters.
struct Controller {
    id: String,
    poses: PoseInputs,
    wake: Subscription<WakeField>,
    cmd: Publisher<Twist>,
    stat: Publisher<ControllerStatus>,
    logic: AnseroidLogic,
    schedule: StepSchedule,
    clock: NodeClock,
    /// (stamp, arrival) of the newest accepted own pose
    own_pose: Option<(WallTime, WallTime)>,
    /// header stamp (wake node clock = this host's) of the newest accepted own field
    wake_stamp: WallTime,
    pose_to_cmd: LatencyWindow,
    trigger_to_cmd: LatencyWindow,
    stages: Stages,
    triggers: [u64; 3],
    published: u64,
    /// Last, so the endpoints above are dropped before it: an endpoint dropped after its
    /// participant logs a RustDDS ERROR as it is removed (a clean stop looked like a failure).
    node: RosNode,
}

impl Controller {
    fn read_neighbours(&mut self, now: WallTime) {
        let id = &self.id;
        for a in self.poses.drain_where(|d| d != id, now) {
            self.logic
                .on_pose_msg(&a.id, a.stamp, a.pose, Some(&a.publisher), now);
        }
    }
}

impl NodeLoop for Controller {
    type Error = anyhow::Error;

    fn discover(&mut self, _now: WallTime) -> anyhow::Result<bool> {
        self.poses.discover(&mut self.node)?;
        Ok(false)
    }

    fn cycle(&mut self, _woken: &Woken, now: WallTime) -> anyhow::Result<()> {
        // the loop reads the clock right after waking: the thread runs again
        let woke = now;
        if let Some(m) = self.poses.drain_frame() {
            self.logic.on_frame_motion(m);
        }
        for a in self.poses.drain_where(|d| d == self.id, now) {
            if self
                .logic
                .on_pose_msg(&a.id, a.stamp, a.pose, Some(&a.publisher), now)
                == PoseVerdict::Accepted
            {
                self.own_pose = Some((a.stamp, a.recv));
                self.schedule.on_own_pose(a.recv);
            }
        }
        match self.wake.try_recv_all() {
            Ok(msgs) => {
                for rx in msgs {
                    // other drones' fields are ignored; bad ones counted and logged by the logic
                    let m = &rx.message;
                    if self
                        .logic
                        .on_wake_msg(&m.agent_id, wake_from_msg(m), now)
                        .is_ok()
                    {
                        let recv = rx.received_time.map_or(now, |t| wall_time(&t));
                        self.wake_stamp = wall_time(&m.header.stamp);
                        self.schedule.on_wake(recv);
                    }
                }
            }
            Err(e) => tracing::warn!(error = %e, "wake read failed"),
        }
        let step = self.schedule.poll(now);
        let mut neighbours_due = neighbours_after_command(step);
        if !neighbours_due {
            self.read_neighbours(now);
        }
        if let Some((trigger, triggered)) = step {
            self.triggers[trigger as usize] += 1;
            let tick_start = self.clock.wall();
            if let TickOutput::Command(o) = self.logic.tick(now) {
                let tick_end = self.clock.wall();
                if let Err(e) = self.cmd.publish(twist(&o)) {
                    tracing::warn!(error = %e, "cmd_vel publish failed");
                }
                let sent = self.clock.wall();
                if trigger == Trigger::Wake {
                    let st = &mut self.stages;
                    st.pose_to_field.push_s(
                        self.own_pose
                            .map_or(f64::NAN, |(_, recv)| self.wake_stamp - recv),
                    );
                    st.field_hop.push_s(triggered - self.wake_stamp);
                    st.recv_to_woke.push_s(woke - triggered);
                    st.woke_to_tick.push_s(tick_start - woke);
                    st.tick.push_s(tick_end - tick_start);
                    st.publish.push_s(sent - tick_end);
                }
                if neighbours_due {
                    self.read_neighbours(now);
                    neighbours_due = false;
                }
                let unknown = WallTime(f64::NAN);
                let (pose_stamp, pose_recv) = self.own_pose.unwrap_or((unknown, unknown));
                let timing = CmdTiming {
                    trigger,
                    triggered,
                    pose_stamp,
                    pose_recv,
                    sent,
                };
                self.pose_to_cmd.push_s(sent - pose_recv);
                self.trigger_to_cmd.push_s(sent - triggered);
                if let Err(e) = self.stat.publish(status_timed(&self.id, &o, &timing)) {
                    tracing::warn!(error = %e, "status publish failed");
                }
                self.published += 1;
            }
        }
        if neighbours_due {
            self.read_neighbours(now);
        }
        // The own pose wakes the thread only while no field streams in (it then triggers steps).
        self.poses.set_wake_on_own(!self.schedule.wake_live(now))?;
        Ok(())
    }

    fn next_due(&self, _now: MonoTime) -> Option<MonoTime> {
        Some(self.clock.mono_at(self.schedule.next_event()))
    }

    fn transport_alive(&self) -> bool {
        self.node.transport_alive()
    }

    fn report(&mut self, now: WallTime) {
        let s = self.logic.view().stats();
        let p = self.pose_to_cmd.take_summary();
        let t = self.trigger_to_cmd.take_summary();
        tracing::info!(
            drone = %self.id,
            published = self.published,
            fresh = ?self.logic.view().fresh_ids(now),
            poses_accepted = s.accepted,
            poses_non_finite = s.non_finite,
            poses_outlier = s.outlier,
            poses_impostor = s.impostor,
            wake_rejected = self.logic.wake_rejected(),
            steps_on_wake = self.triggers[Trigger::Wake as usize],
            steps_on_own_pose = self.triggers[Trigger::OwnPose as usize],
            steps_on_deadline = self.triggers[Trigger::Deadline as usize],
            pose_to_cmd_p50_us = p.map(|l| l.p50_us.round()),
            pose_to_cmd_p99_us = p.map(|l| l.p99_us.round()),
            trigger_to_cmd_p50_us = t.map(|l| l.p50_us.round()),
            trigger_to_cmd_p99_us = t.map(|l| l.p99_us.round()),
            "anseroid_node stats"
        );
        self.stages.log(&self.id);
    }
}

/// Runs drone `logic.id()`'s controller until `stop` or `duration`.
///
/// Event-driven: the thread sleeps until its wake field arrives, or its own pose while no field
/// streams in (the neighbours' poses are read on each wake-up, without waking it; on a field,
/// after the command is out), and steps as [`StepSchedule`] decides:
/// at once on a new own wake field, on a new own pose while no field arrives, and on the
/// fallback deadline (one period) when inputs stop.
pub(crate) fn run_loop(
    logic: AnseroidLogic,
    fleet_ids: Vec<String>,
    discover: bool,
    fleet: &fleet::FleetFile,
    duration: Option<std::time::Duration>,
    stop: &std::sync::atomic::AtomicBool,
) -> anyhow::Result<()> {
    use anyhow::Context as _;

    let id = logic.id().to_string();
    let setup_id = id.clone();
    let rate_hz = fleet.fleet.rate_hz;
    let pose = fleet.fleet.pose_settings();
    let use_sim_time = ros_io::clock::use_sim_time(fleet, &format!("/{id}"), "anseroid");
    let (node, (mut poses, mut wake, cmd, stat)) =
        build_node(&format!("/{id}"), "anseroid", move |node| {
            let id = &setup_id;
            let q = qos::reliable(10);
            let poses =
                PoseInputs::new(node, fleet_ids.iter().map(String::as_str), discover, &pose)?;
            // Best effort, like the poses: only the newest field matters, and a reliable reader
            // answers every sample's heartbeat with an ACKNACK (sent to each of the writer's
            // locators), which the wake node's event loop must take in the middle of its
            // burst. A reliable (rclpy default) publisher still matches.
            let wake =
                node.subscription::<WakeField>(&format!("/{id}/wake"), &qos::sensor_data(10))?;
            let cmd = node.publisher::<Twist>(&format!("/{id}/cmd_vel"), &q)?;
            let stat =
                node.publisher::<ControllerStatus>(&format!("/{id}/controller_status"), &q)?;
            Ok((poses, wake, cmd, stat))
        })
        .context("starting the ROS node")?;
    let mut node = node;
    let clock = ros_io::clock::node_clock(&mut node, use_sim_time)?;
    let mut waiter = Waiter::new()?;
    poses.attach(&waiter, Some(&id))?;
    waiter.add(&mut wake, WAKE_WAIT_KEY)?;
    tracing::info!(
        node = %node.fully_qualified_name(),
        domain_id = node.domain_id(),
        drone = %id,
        rate_hz,
        subscribed = ?poses.ids().collect::<Vec<_>>(),
        "anseroid_node running (event-driven: steps on each new wake field)"
    );
    let mut c = Controller {
        id: id.clone(),
        node,
        poses,
        wake,
        cmd,
        stat,
        logic,
        schedule: StepSchedule::new(rate_hz),
        clock: clock.clone(),
        own_pose: None,
        wake_stamp: WallTime(f64::NAN),
        pose_to_cmd: LatencyWindow::default(),
        trigger_to_cmd: LatencyWindow::default(),
        stages: Stages::default(),
        triggers: [0; 3],
        published: 0,
    };
    // Endpoints exist: a later exit is not a start-up stall (see `anseroids launch`).
    let cfg = LoopConfig::new(format!("READY anseroid drone={id}"), duration, discover);
    let end = event_loop::run(
        &mut c,
        &clock,
        |deadline| {
            waiter
                .wait_until(deadline)
                .context("waiting for poses and the wake field")
        },
        &cfg,
        stop,
    )?;
    if end == LoopEnd::TransportDead {
        ros_io::exit_transport_dead("anseroid_node");
    }
    tracing::info!(drone = %id, "anseroid_node stopping");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use fleet::Pose;

    #[test]
    fn status_carries_the_commands_latency_and_is_stamped_when_it_was_sent() {
        let f = repo_files::testbed5();
        let mut l = AnseroidLogic::from_fleet(&f, "cf1");
        for k in 0..10 {
            let t = WallTime(100.0 + k as f64 * 0.01);
            let pose = Pose {
                x: 0.003 * k as f64,
                y: 0.0,
                z: 0.5,
                yaw: 0.0,
            };
            l.on_pose("cf1", t, pose, t);
        }
        let TickOutput::Command(o) = l.tick(WallTime(100.09)) else {
            panic!("expected a command")
        };
        let t = CmdTiming {
            trigger: Trigger::Wake,
            triggered: WallTime(100.0915),
            pose_stamp: WallTime(100.09),
            pose_recv: WallTime(100.0905),
            sent: WallTime(100.092),
        };
        let s = status_timed("cf1", &o, &t);
        assert_eq!(s.trigger, ControllerStatus::TRIGGER_WAKE);
        assert!(
            (s.pose_to_cmd_us - 1500.0).abs() < 0.1,
            "{}",
            s.pose_to_cmd_us
        );
        assert!(
            (s.trigger_to_cmd_us - 500.0).abs() < 0.1,
            "{}",
            s.trigger_to_cmd_us
        );
        assert_eq!(s.pose_stamp, stamp(WallTime(100.09)));
        assert_eq!(s.header.stamp, stamp(WallTime(100.092)));
        // the rest is the plain status
        assert_eq!((s.v_cmd, s.agent_id.as_str()), (o.step.command.v, "cf1"));
    }

    #[test]
    fn status_with_latency_fields_decodes_rclpy_bytes() {
        // rclpy (Jazzy) serialize_message of a ControllerStatus: agent cf1, relaxed, leader cf2,
        // 3 neighbours, solve 12.5 us, pose_stamp 7 s 500 ns, 1500 / 250 us, trigger deadline
        let hex = "000100000100000000000000010000000000000004000000636631000100ab02000000000000000000\
                   000000000000000000000000000000000000000000000000000000000000000000000000000000000000\
                   0000000000000000000200000006000000765f6d61780000000b000000666c6f636b5f636f73740000\
                   04000000636632000300000074040000000000000000294007000000f4010000000000000070974000\
                   00000000406f4002";
        let bytes: Vec<u8> = (0..hex.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&hex[i..i + 2], 16).expect("hex"))
            .collect();
        let s: ControllerStatus = msg::cdr::from_slice(&bytes).expect("decodes");
        assert_eq!(
            (s.agent_id.as_str(), s.leader.as_str(), s.neighbours),
            ("cf1", "cf2", 3)
        );
        assert_eq!(s.solve_time_us, 12.5);
        assert_eq!((s.pose_stamp.sec, s.pose_stamp.nanosec), (7, 500));
        assert_eq!((s.pose_to_cmd_us, s.trigger_to_cmd_us), (1500.0, 250.0));
        assert_eq!(s.trigger, ControllerStatus::TRIGGER_DEADLINE);
    }
}
