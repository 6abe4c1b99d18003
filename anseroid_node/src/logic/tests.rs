use super::*;
use fleet::Pose;
use model::{step, Source, Vector2};
use node_kit::WallTime as W;

use repo_files::testbed5;

/// The testbed's fleet with the paper's controller (ρ = 0, neighbours at v*₀, no speed-change
/// bound, seat target, seat seeking, heading hold or separation rows): these tests compare the
/// node's path with the model's, which needs the neighbours' speeds fixed.
/// fleet_testbed5.yaml's own settings (the one controller) fly in tests/launch_e2e.rs.
fn fleet() -> FleetFile {
    let mut f = testbed5();
    f.controller_config.seat_seeking = None;
    f.controller_config.heading_hold_s = None;
    f.controller_config.separation = None;
    f.controller_config.neighbour_speed = NeighbourSpeed::IsolatedOptimum;
    f.controller_config.rho = 0.0;
    f.controller_config.seat_target = None;
    f.controller_config.horizon_s = None;
    f.controller = f.controller_config.into();
    f.model.params.limits.accel_max = None;
    f
}

fn lab(x: f64, y: f64, yaw: f64) -> Pose {
    Pose { x, y, z: 0.5, yaw }
}

/// Drones (id, x0, y0, yaw) flying along their yaw at `v` for `n` poses at 100 Hz into the
/// logic; returns the last time.
fn fly(a: &mut AnseroidLogic, drones: &[(&str, f64, f64, f64)], v: f64, n: usize) -> W {
    let mut t = W(0.0);
    for k in 0..n {
        t = W(100.0 + k as f64 * 0.01);
        let d = v * (k as f64 * 0.01);
        for (id, x, y, yaw) in drones {
            let p = lab(x + d * yaw.cos(), y + d * yaw.sin(), *yaw);
            a.on_pose(id, t, p, t);
        }
    }
    t
}

fn command(o: &TickOutput) -> &ControlOutput {
    match o {
        TickOutput::Command(c) => c,
        TickOutput::Silent(r) => panic!("expected a command, got silence: {r:?}"),
    }
}

/// The model's own answer for the same poses, built without the node's code.
fn reference(f: &FleetFile, own: &AgentState, others: &[(f64, f64, f64)]) -> StepOutput {
    let sources: Vec<Source> = others
        .iter()
        .map(|&(x, y, th)| Source::new(Vector2::new(x, y), th, f.model.v_iso, f.model.wake))
        .collect();
    step(&f.model, &f.controller, own, &sources, f.dt()).expect("model step")
}

const LINE: [(&str, f64, f64, f64); 3] = [
    ("cf1", 0.0, -0.5, 0.1),
    ("cf2", 0.3, 0.0, 0.0),
    ("cf3", 0.62, 0.45, -0.05),
];

/// The neighbours' model-plane states as the view holds them (the lab → model conversion is
/// tested in node_kit::fleet_view; here only the controller path is compared).
fn neighbours(a: &AnseroidLogic, now: W) -> Vec<(f64, f64, f64)> {
    LINE[1..]
        .iter()
        .map(|(id, ..)| {
            let s = a.view().state(id, now).expect("fresh neighbour");
            (s.pos.x, s.pos.y, s.theta)
        })
        .collect()
}

#[test]
fn local_fallback_output_equals_model_step_bit_for_bit() {
    let f = fleet();
    assert_eq!(
        f.controller_config.neighbour_speed,
        NeighbourSpeed::IsolatedOptimum
    );
    let mut a = AnseroidLogic::from_fleet(&f, "cf1");
    let now = fly(&mut a, &LINE, 0.3, 30);
    let own = a.own_state(now).expect("own state");
    let out = a.tick(now);
    let c = command(&out);
    assert_eq!(c.field_source, FieldSource::Local);
    assert_eq!(c.step, reference(&f, &own, &neighbours(&a, now)));
    assert_eq!(c.neighbours, 2);
}

#[test]
fn own_speed_comes_from_the_pose_stream() {
    let f = fleet();
    let mut a = AnseroidLogic::from_fleet(&f, "cf1");
    let now = fly(&mut a, &LINE, 0.37, 30);
    let s = a.own_state(now).expect("own state");
    assert!((s.v - 0.37).abs() < 1e-9, "{}", s.v);
    assert_eq!(s.theta, 0.1);
}

#[test]
fn with_a_speed_change_bound_the_own_speed_is_the_last_command() {
    // accel_max bounds how fast the command may change; the pose estimate lags the command by
    // the velocity loop's time constant, so the bound slews from the last command.
    let mut f = fleet();
    f.model.params.limits.accel_max = Some(1.5);
    let mut a = AnseroidLogic::from_fleet(&f, "cf1");
    let now = fly(&mut a, &LINE, 0.37, 30);
    assert!(
        (a.own_state(now).expect("own").v - 0.37).abs() < 1e-9,
        "no command yet"
    );
    let v_cmd = command(&a.tick(now)).step.command.v;
    assert!((v_cmd - 0.37).abs() <= 1.5 * f.dt() + 1e-12, "{v_cmd}");
    assert_ne!(v_cmd, 0.37);
    assert_eq!(a.own_state(now).expect("own").v, v_cmd);
    // Without the bound the pose estimate stays the speed.
    let mut b = AnseroidLogic::from_fleet(&fleet(), "cf1");
    let now = fly(&mut b, &LINE, 0.37, 30);
    let _ = b.tick(now);
    assert!((b.own_state(now).expect("own").v - 0.37).abs() < 1e-9);
}

#[test]
fn leader_is_the_neighbour_whose_upwash_helps_most() {
    let f = fleet();
    let b = f.model.b();
    let mu = f.model.wake.params.mu;
    let mut a = AnseroidLogic::from_fleet(&f, "follow");
    let now = fly(
        &mut a,
        &[
            ("lead", 0.0, 0.0, 0.0),
            ("follow", -mu, 2.0 * b, 0.0),
            ("far", -mu, -8.0 * b, 0.0),
        ],
        0.3,
        20,
    );
    let out = a.tick(now);
    let c = command(&out);
    assert!(c.step.w > 0.0, "W = {}", c.step.w);
    assert_eq!(c.leader.as_deref(), Some("lead"));
    // directly behind: downwash only, nobody helps, no leader
    let mut a = AnseroidLogic::from_fleet(&f, "follow");
    let now = fly(
        &mut a,
        &[("lead", 0.0, 0.0, 0.0), ("follow", -mu, 0.0, 0.0)],
        0.3,
        20,
    );
    let out = a.tick(now);
    let c = command(&out);
    assert!(c.step.w < 0.0);
    assert_eq!(c.leader, None);
}

/// The one controller (the shipped file's defaults) steps from what the drone sees: the node's
/// command is the model's `step_perceived` on `perceive` over `order_seen` of the same poses,
/// bit for bit, and its leader is the predecessor whose seat it takes, not the strongest wake.
#[test]
fn the_one_controller_steps_on_the_v_order_it_sees_and_names_its_predecessor() {
    let f = testbed5();
    let ss = f
        .controller
        .seat_seeking
        .expect("the shipped file flies seat seeking");
    assert!(f.controller.separation.is_some());
    let (b, mu) = (f.model.b(), f.model.wake.params.mu);
    // cf2 leads; cf1 sits in its upwash; cf3 flies abreast of cf2 at 4 b.
    let drones = [
        ("cf1", -mu, -2.0 * b, 0.0),
        ("cf2", 0.0, 0.0, 0.0),
        ("cf3", 0.0, 4.0 * b, 0.0),
    ];
    let mut a = AnseroidLogic::from_fleet(&f, "cf1");
    let now = fly(&mut a, &drones, 0.4, 30);
    let own = a.own_state(now).expect("own state");
    let (ids, sources) = a.view().sources_except("cf1", now, &f.model, a.rule);
    let order = order_seen(
        &ss,
        &f.controller,
        &f.model,
        &own,
        &sources,
        None,
        &mut Scratch::default(),
    );
    let seen = perceive(&f.model, &f.controller, &own, &sources, Some(&order));
    let pred = order.pred[0].and_then(|p| ids.get(p - 1)).cloned();
    assert_eq!(pred.as_deref(), Some("cf2"), "{order:?}");
    let out = a.tick(now);
    let c = command(&out);
    // no wake topic in this test: the drag reads the local fields, as perceive computed them
    assert_eq!(c.field_source, FieldSource::Local);
    let want = step_perceived(&f.model, &f.controller, &own, &seen.sensed(), f.dt()).expect("step");
    assert_eq!(c.step, want);
    assert_eq!(c.leader.as_deref(), Some("cf2"));
}

#[test]
fn stale_or_missing_own_pose_publishes_nothing() {
    let f = fleet();
    let mut a = AnseroidLogic::from_fleet(&f, "cf1");
    assert_eq!(a.tick(W(0.0)), TickOutput::Silent(SilentReason::NoOwnPose));
    let now = fly(&mut a, &LINE, 0.3, 10);
    assert!(matches!(a.tick(now), TickOutput::Command(_)));
    let late = now + f.fleet.pose_timeout_s + 0.01;
    assert!(matches!(
        a.tick(late),
        TickOutput::Silent(SilentReason::OwnPoseStale { .. })
    ));
}

#[test]
fn stale_wake_falls_back_to_local_fields_and_stale_neighbours_drop() {
    let f = fleet();
    let mut a = AnseroidLogic::from_fleet(&f, "cf1");
    let now = fly(&mut a, &LINE, 0.3, 10);
    a.on_wake(
        WakeInput {
            fields: Fields::default(),
        },
        now,
    )
    .expect("finite");
    assert_eq!(command(&a.tick(now)).field_source, FieldSource::WakeTopic);
    // only cf1 keeps publishing for 0.6 s: the wake and both neighbours go stale
    let mut t = now;
    for k in 1..=60 {
        t = now + k as f64 * 0.01;
        a.on_pose("cf1", t, lab(0.0, -0.5, 0.1), t);
    }
    let out = a.tick(t);
    let c = command(&out);
    assert_eq!(c.field_source, FieldSource::Local);
    assert_eq!(c.neighbours, 0);
    assert_eq!((c.step.w, c.leader.as_deref()), (0.0, None));
}

#[test]
fn nan_pose_and_nan_wake_never_reach_the_controller() {
    let f = fleet();
    let mut a = AnseroidLogic::from_fleet(&f, "cf1");
    let now = fly(&mut a, &LINE, 0.3, 20);
    let before = command(&a.tick(now)).step;
    assert_eq!(
        a.on_pose("cf1", now + 0.001, lab(f64::NAN, 0.0, 0.0), now),
        PoseVerdict::NonFinite
    );
    assert_eq!(
        a.on_pose("cf2", now + 0.001, lab(0.0, 0.0, f64::INFINITY), now),
        PoseVerdict::NonFinite
    );
    let bad = Fields {
        w: f64::NAN,
        ..Fields::default()
    };
    assert_eq!(
        a.on_wake(WakeInput { fields: bad }, now),
        Err(WakeRejected::NonFinite)
    );
    let after = command(&a.tick(now)).step;
    assert_eq!(before, after);
    assert!(after.command.v.is_finite() && after.command.omega.is_finite());
    assert_eq!((a.view().stats().non_finite, a.wake_rejected()), (2, 1));
}

#[test]
fn drone_missing_from_the_fleet_file_is_taken_in() {
    let f = fleet();
    let b = f.model.b();
    let mu = f.model.wake.params.mu;
    let mut a = AnseroidLogic::from_fleet(&f, "cf1");
    let now = fly(&mut a, &[("cf1", -mu, 2.0 * b, 0.0)], 0.3, 10);
    assert_eq!(command(&a.tick(now)).neighbours, 0);
    a.on_pose("cf6", now, lab(0.0, 0.0, 0.0), now);
    let out = a.tick(now);
    let c = command(&out);
    assert_eq!((c.neighbours, c.leader.as_deref()), (1, Some("cf6")));
}

/// Polls `s` every 0.5 ms over [t0, t1) and returns the steps it gave.
fn steps(s: &mut StepSchedule, t0: f64, t1: f64) -> Vec<(f64, Trigger, W)> {
    let mut out = Vec::new();
    let mut k = 0;
    loop {
        let t = t0 + k as f64 * 0.0005;
        if t >= t1 {
            return out;
        }
        if let Some((tr, at)) = s.poll(W(t)) {
            out.push((t, tr, at));
        }
        k += 1;
    }
}

#[test]
fn each_wake_field_triggers_a_step_at_once_and_own_poses_do_not_while_it_flows() {
    let mut s = StepSchedule::new(100.0);
    assert_eq!(
        s.poll(W(0.0)).map(|x| x.0),
        Some(Trigger::Deadline),
        "first poll steps"
    );
    for k in 1..=50 {
        let pose = W(k as f64 * 0.01);
        let wake = pose + 0.002; // the field computed from that pose, 2 ms later
        s.on_own_pose(pose);
        if k > 1 {
            assert_eq!(
                s.poll(pose),
                None,
                "own pose {k} stepped with a wake on its way"
            );
        }
        s.on_wake(wake);
        assert_eq!(s.poll(wake), Some((Trigger::Wake, wake)), "wake {k}");
        // nothing more until the next field
        assert!(s.next_event() > wake + 0.01, "{k}: {}", s.next_event());
    }
}

#[test]
fn without_wake_fields_own_poses_trigger_and_the_deadline_keeps_the_rate() {
    let mut s = StepSchedule::new(100.0);
    s.poll(W(0.0));
    // own poses every 10 ms, 3 ms off the deadline grid: each steps when it arrives
    for k in 0..20 {
        let t = W(0.003 + k as f64 * 0.01);
        s.on_own_pose(t);
        assert_eq!(s.poll(t), Some((Trigger::OwnPose, t)), "pose {k}");
    }
    // every input stops: the deadline steps once per period (silence/timeouts keep running)
    let last = 0.003 + 19.0 * 0.01;
    let got = steps(&mut s, last + 0.0001, last + 0.5);
    assert!(got.iter().all(|x| x.1 == Trigger::Deadline));
    assert!(
        (49..=50).contains(&got.len()),
        "{} deadline steps in 0.5 s",
        got.len()
    );
    for w in got.windows(2) {
        let gap = w[1].0 - w[0].0;
        assert!((0.0095..0.0115).contains(&gap), "gap {gap}");
    }
}

#[test]
fn a_late_wake_field_is_waited_for_two_periods_then_still_steps_on_arrival() {
    let mut s = StepSchedule::new(100.0);
    s.poll(W(0.0));
    s.on_wake(W(0.01));
    assert_eq!(s.poll(W(0.01)).map(|x| x.0), Some(Trigger::Wake));
    // the next field is 25 ms late: no step before the wait (2 periods) ends, one at its end
    let got = steps(&mut s, 0.0105, 0.035);
    assert_eq!(got.len(), 1, "{got:?}");
    assert_eq!(got[0].1, Trigger::Deadline);
    assert!((got[0].0 - 0.03).abs() < 1e-3, "{got:?}");
    s.on_wake(W(0.035));
    assert_eq!(
        s.poll(W(0.035)),
        Some((Trigger::Wake, W(0.035))),
        "late field still acted on"
    );
}

#[test]
fn a_burst_of_wake_fields_is_capped_at_the_control_rate_and_the_last_is_held() {
    let mut s = StepSchedule::new(100.0);
    s.poll(W(0.0));
    let mut stepped = 0;
    for k in 0..10 {
        let t = W(1.0 + k as f64 * 0.0001);
        s.on_wake(t);
        stepped += usize::from(s.poll(t).is_some());
    }
    assert_eq!(stepped, STEP_BURST as usize, "burst beyond the cap");
    // the newest field is held, and stepped on as soon as the cap allows
    let due = s.next_event();
    assert!(due > W(1.001) && due <= W(1.0 + 0.02), "held until {due}");
    assert_eq!(s.poll(due), Some((Trigger::Wake, W(1.0009))));
}

#[test]
fn a_wake_field_for_another_drone_is_ignored_and_an_unnamed_one_taken() {
    let f = fleet();
    let mut a = AnseroidLogic::from_fleet(&f, "cf1");
    let w = WakeInput {
        fields: model::Fields::default(),
    };
    assert_eq!(
        a.on_wake_msg("cf2", w, W(1.0)),
        Err(WakeRejected::OtherDrone)
    );
    assert_eq!(a.wake_rejected(), 0, "not counted as a bad field");
    assert_eq!(a.on_wake_msg("cf1", w, W(1.0)), Ok(()));
    assert_eq!(a.on_wake_msg("", w, W(1.0)), Ok(()));
}

#[test]
fn neighbours_are_read_after_the_command_only_on_a_wake_step() {
    assert!(neighbours_after_command(Some((Trigger::Wake, W(1.0)))));
    assert!(!neighbours_after_command(Some((Trigger::OwnPose, W(1.0)))));
    assert!(!neighbours_after_command(Some((Trigger::Deadline, W(1.0)))));
    assert!(!neighbours_after_command(None));
}

#[test]
fn with_a_peel_off_rule_the_front_drone_leaves_after_its_time_and_the_others_fly_on() {
    let mut f = fleet();
    f.controller.leader_switch = Some(model::LeaderSwitch {
        after_s: 0.5,
        yield_speed: 0.8,
        lead_below: 0.1,
        seated_above: 0.5,
        max_yield_s: 20.0,
        yield_heading: 0.0,
        hold_floor: 0.0,
        peel_off: Some(model::PeelOff::default()),
    });
    let (mut front, mut back) = (
        AnseroidLogic::from_fleet(&f, "cf3"),
        AnseroidLogic::from_fleet(&f, "cf1"),
    );
    let v = f.model.v_iso;
    let mut outs = Vec::new();
    for k in 0..100 {
        let t = W(100.0 + k as f64 * 0.01);
        for (id, x, y, yaw) in LINE {
            let d = v * k as f64 * 0.01;
            let p = lab(x + d * yaw.cos(), y + d * yaw.sin(), yaw);
            front.on_pose(id, t, p, t);
            back.on_pose(id, t, p, t);
        }
        outs.push((front.tick(t), back.tick(t)));
    }
    // cf3 is ahead of both others: after 0.5 s it steps out, to the left where nobody is,
    // faster than v*₀; cf1 has somebody ahead and never counts as leading.
    assert_eq!(front.switch_state().yields, 1);
    assert_eq!(back.switch_state().yields, 0);
    let (last_front, last_back) = outs.last().expect("ticks");
    let c = command(last_front).step.command;
    assert!(c.v > v && c.omega > 0.0, "{c:?}");
    assert!(command(last_back).step.command.v <= f.model.params.limits.v_max);
    // Before its time the front drone flew the controller's plan.
    let early = command(&outs[10].0);
    assert!(early.step.command.v <= v + 1e-9, "{:?}", early.step.command);
}
