//! Bridge behaviours through FakeBackend (and a closed loop through MockFleet).

use crazyswarm2::sim::MockConfig;
use crazyswarm2::DroneOp;
use fleet::Pose;
use fleet_bridge::backend::{FakeBackend, FakeFaults, MockFleet};
use fleet_bridge::safety::{SafetyReason, SentKind};
use fleet_bridge::{
    Bridge, BridgeConfig, DroneConfig, DroneId, FlightPhase, TickReport, UnicycleCommand,
};
use node_kit::MonoTime as M;

const DT: f64 = 0.02; // 50 Hz bridge cycle

fn ids() -> Vec<DroneId> {
    ["a", "b", "c"].map(DroneId::from).to_vec()
}

/// Velocity-world setpoints: what these behaviours assert on (full state has its own tests).
fn config() -> BridgeConfig {
    let mut c = BridgeConfig::with_drones(
        ids()
            .into_iter()
            .map(|id| DroneConfig {
                id,
                flight_height_m: 1.0,
                battery_critical_v: None,
                needs_arming: false,
                lab_controller: None,
            })
            .collect(),
    );
    c.setpoint = fleet::SetpointKind::VelocityWorld;
    // the timings these behaviours are written for (the fleet file's default take-off is 2 s)
    c.takeoff_duration_s = 2.5;
    c
}

fn pose_at(x: f64) -> Pose {
    Pose {
        x,
        y: 0.0,
        z: 1.0,
        yaw: 0.0,
    }
}

fn poses() -> Vec<(DroneId, Pose)> {
    ids()
        .into_iter()
        .enumerate()
        .map(|(i, id)| (id, pose_at(i as f64 * 0.5 - 0.5)))
        .collect()
}

fn cmds(now: f64) -> Vec<(DroneId, UnicycleCommand, M)> {
    ids()
        .into_iter()
        .map(|id| {
            (
                id,
                UnicycleCommand {
                    v_mps: 0.2,
                    omega_radps: 0.1,
                },
                M(now),
            )
        })
        .collect()
}

fn health<'a>(r: &'a TickReport, id: &str) -> &'a fleet_bridge::safety::DroneHealth {
    r.drones
        .iter()
        .find(|h| h.id.as_str() == id)
        .expect("drone in report")
}

/// Connect, start, and tick until every drone flies formation. Returns the time.
fn to_formation(b: &mut Bridge<FakeBackend>) -> f64 {
    for (_, r) in b.connect_all(M(0.0)) {
        r.expect("fake connects");
    }
    b.start(M(0.0));
    let mut t = 0.0;
    while t < 10.0 {
        let r = b.tick(M(t), &cmds(t), &poses());
        if r.drones
            .iter()
            .all(|h| !h.active || matches!(h.phase, FlightPhase::Formation { .. }))
            && r.all_up
        {
            return t;
        }
        t += DT;
    }
    panic!("no formation within 10 s");
}

fn ops_for(b: &Bridge<FakeBackend>, id: &str, after: f64) -> Vec<DroneOp> {
    let id = DroneId::from(id);
    b.backend()
        .calls_for(&id)
        .filter(|c| c.t >= M(after))
        .map(|c| c.op)
        .collect()
}

#[test]
fn takeoff_to_each_height_then_formation_streams_velocity_world() {
    let mut b = Bridge::new(config(), FakeBackend::new()).expect("config ok");
    let t = to_formation(&mut b);
    assert!(
        (t - 3.0).abs() < 2.0 * DT,
        "formation after takeoff 2.5 s + settle 0.5 s, at {t}"
    );
    let connects = b.backend().connects();
    assert!(
        connects
            .iter()
            .any(|(t, id, ok)| id.as_str() == "a" && *ok && *t == M(0.0)),
        "a connected first: {connects:?}"
    );
    let first = ops_for(&b, "a", 0.0);
    assert_eq!(
        first[0],
        DroneOp::Takeoff {
            height_m: 1.0,
            duration_s: 2.5
        }
    );
    let r = b.tick(M(t + DT), &cmds(t + DT), &poses());
    for h in &r.drones {
        assert_eq!(h.sent, SentKind::VelocityWorld, "{h:?}");
    }
    match ops_for(&b, "a", t + DT).last() {
        Some(DroneOp::VelocityWorld(sp)) => {
            assert!(
                (sp.vx_mps - 0.2).abs() < 1e-9
                    && sp.vy_mps.abs() < 1e-9
                    && (sp.yaw_rate_radps - 0.1).abs() < 1e-12,
                "{sp:?}"
            );
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn watchdog_hovers_at_250ms_and_lands_at_2s() {
    let mut b = Bridge::new(config(), FakeBackend::new()).expect("config ok");
    let t0 = to_formation(&mut b);
    let stamp = t0;
    let only_bc = |t: f64| {
        cmds(t)
            .into_iter()
            .filter(|(id, _, _)| id.as_str() != "a")
            .collect::<Vec<_>>()
    };
    let mut r = b.tick(M(t0 + 0.24), &only_bc(t0 + 0.24), &poses());
    assert_eq!(
        health(&r, "a").sent,
        SentKind::VelocityWorld,
        "fresh at 240 ms"
    );
    r = b.tick(M(t0 + 0.26), &only_bc(t0 + 0.26), &poses());
    assert_eq!(
        health(&r, "a").sent,
        SentKind::Hover,
        "stale at 260 ms → hover"
    );
    assert_eq!(health(&r, "a").reason, Some(SafetyReason::WatchdogHover));
    assert_eq!(
        health(&r, "b").sent,
        SentKind::VelocityWorld,
        "others unaffected"
    );
    r = b.tick(M(stamp + 1.99), &only_bc(stamp + 1.99), &poses());
    assert_eq!(health(&r, "a").sent, SentKind::Hover);
    r = b.tick(M(stamp + 2.01), &only_bc(stamp + 2.01), &poses());
    assert_eq!(health(&r, "a").sent, SentKind::Land, "dead at 2 s → land");
    assert_eq!(health(&r, "a").reason, Some(SafetyReason::WatchdogLand));
    assert!(matches!(health(&r, "a").phase, FlightPhase::Landing { .. }));
    assert_eq!(health(&r, "b").sent, SentKind::VelocityWorld);
}

#[test]
fn landing_sends_notify_setpoints_stop_before_land_for_every_drone() {
    let mut b = Bridge::new(config(), FakeBackend::new()).expect("config ok");
    let t = to_formation(&mut b);
    b.abort(M(t));
    let r = b.tick(M(t + DT), &[], &poses());
    for id in ["a", "b", "c"] {
        let ops = ops_for(&b, id, t + DT);
        assert_eq!(
            ops,
            vec![
                DroneOp::NotifySetpointsStop { remain_valid_ms: 0 },
                DroneOp::Land {
                    height_m: 0.0,
                    duration_s: 3.0
                }
            ],
            "{id}"
        );
        assert_eq!(health(&r, id).reason, Some(SafetyReason::Abort));
    }
    let mut t2 = t + DT;
    while !b.is_finished() {
        t2 += DT;
        assert!(t2 < t + 10.0, "run must end with every drone landed");
        b.tick(M(t2), &[], &poses());
    }
    assert!(b.phase(&DroneId::from("a")) == Some(FlightPhase::Landed));
}

#[test]
fn geofence_clips_at_boundary_and_lands_a_drone_far_outside() {
    let mut b = Bridge::new(config(), FakeBackend::new()).expect("config ok");
    let t = to_formation(&mut b);
    // default box x ∈ [-2, 2], margin 0.3, lookahead 0.3 s
    let mut p = poses();
    p[0].1 = pose_at(1.99); // a: near the +x wall, flying +x at 0.2 m/s
    p[1].1 = pose_at(2.5); // b: 0.5 m outside → land
    let r = b.tick(M(t + DT), &cmds(t + DT), &p);
    assert_eq!(health(&r, "a").reason, Some(SafetyReason::GeofenceClip));
    match ops_for(&b, "a", t + DT).last() {
        Some(DroneOp::VelocityWorld(sp)) => {
            assert!((sp.vx_mps - 0.01 / 0.3).abs() < 1e-9, "{sp:?}")
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(health(&r, "b").sent, SentKind::Land);
    assert_eq!(health(&r, "b").reason, Some(SafetyReason::GeofenceLand));
    assert!(!health(&r, "b").active);
    assert_eq!(health(&r, "c").sent, SentKind::VelocityWorld);
}

#[test]
fn two_drones_inside_the_separation_radius_are_pushed_apart_sharing_the_correction() {
    // a and b 0.15 m apart on x (radius 0.3 m, lookahead 0.5 s), c far ahead; a is sent +x at
    // 0.2 m/s into b, which is sent nothing (0 m/s), c +x at 0.2 m/s
    let mut p = poses();
    p[0].1 = pose_at(0.0);
    p[1].1 = pose_at(0.15);
    p[2].1 = pose_at(1.5);
    let into_b = |t: f64| {
        let mut c = cmds(t);
        c[1].1.v_mps = 0.0;
        c
    };
    let mut b = Bridge::new(config(), FakeBackend::new()).expect("config ok");
    let t = to_formation(&mut b);
    let r = b.tick(M(t + DT), &into_b(t + DT), &p);
    let last_vx = |b: &Bridge<FakeBackend>, id: &str| match ops_for(b, id, t + DT).last() {
        Some(DroneOp::VelocityWorld(sp)) => sp.vx_mps,
        other => panic!("{id}: {other:?}"),
    };
    // the pair must separate at (0.15 − 0.3) / 0.5 = 0.3 m/s; closing at 0.2, so each takes
    // half of the 0.5 m/s correction
    assert_eq!(health(&r, "a").reason, Some(SafetyReason::SeparationClip));
    assert_eq!(health(&r, "b").reason, Some(SafetyReason::SeparationClip));
    assert!(
        (last_vx(&b, "a") + 0.05).abs() < 1e-9,
        "{}",
        last_vx(&b, "a")
    );
    assert!(
        (last_vx(&b, "b") - 0.25).abs() < 1e-9,
        "{}",
        last_vx(&b, "b")
    );
    assert_eq!(health(&r, "c").reason, None);
    assert!((last_vx(&b, "c") - 0.2).abs() < 1e-9);
    // with the guard off, a flies on into b
    let mut cfg = config();
    cfg.separation.radius_m = 0.0;
    let mut b = Bridge::new(cfg, FakeBackend::new()).expect("config ok");
    let t = to_formation(&mut b);
    let r = b.tick(M(t + DT), &into_b(t + DT), &p);
    assert_eq!(health(&r, "a").reason, None);
    match ops_for(&b, "a", t + DT).last() {
        Some(DroneOp::VelocityWorld(sp)) => assert!((sp.vx_mps - 0.2).abs() < 1e-9),
        other => panic!("{other:?}"),
    }
}

#[test]
fn emergency_stop_cuts_every_drone_within_one_tick_and_repeats() {
    let mut b = Bridge::new(config(), FakeBackend::new()).expect("config ok");
    let t = to_formation(&mut b);
    b.backend_mut().set_faults(
        &DroneId::from("b"),
        FakeFaults {
            refuse: true,
            ..Default::default()
        },
    );
    let before = b.backend().calls().len();
    let res = b.emergency_stop(M(t));
    assert_eq!(res.len(), 3);
    for id in ["a", "b", "c"] {
        assert_eq!(
            ops_for(&b, id, t).last(),
            Some(&DroneOp::EmergencyStop),
            "{id} stopped at once"
        );
    }
    let r = b.tick(M(t + DT), &cmds(t + DT), &poses());
    for h in &r.drones {
        assert_eq!(h.sent, SentKind::EmergencyStop, "repeated next tick: {h:?}");
        assert_eq!(h.phase, FlightPhase::EmergencyStopped);
    }
    assert!(r.finished);
    // nothing but e-stops after the stop
    assert!(b.backend().calls()[before..]
        .iter()
        .all(|c| c.op == DroneOp::EmergencyStop));
}

#[test]
fn low_battery_lands_that_drone_and_the_others_carry_on() {
    let mut b = Bridge::new(config(), FakeBackend::new()).expect("config ok");
    let t = to_formation(&mut b);
    b.backend_mut().set_battery(&DroneId::from("c"), 3.0);
    let mut now = t;
    let mut landed_at = None;
    while now < t + 2.0 {
        now += DT;
        let r = b.tick(M(now), &cmds(now), &poses());
        if health(&r, "c").sent == SentKind::Land {
            landed_at = Some(now);
            assert_eq!(health(&r, "c").reason, Some(SafetyReason::LowBattery));
            assert!(!health(&r, "c").active);
        }
        assert_eq!(health(&r, "a").sent, SentKind::VelocityWorld);
    }
    let landed_at = landed_at.expect("c landed");
    assert!(
        (landed_at - t - 1.0).abs() < 2.0 * DT,
        "after the 1 s debounce: {}",
        landed_at - t
    );
}

#[test]
fn refusing_drone_does_not_block_takeoff_or_formation_of_others() {
    let mut fake = FakeBackend::new();
    fake.set_faults(
        &DroneId::from("b"),
        FakeFaults {
            refuse: true,
            ..Default::default()
        },
    );
    let mut b = Bridge::new(config(), fake).expect("config ok");
    let _ = b.connect_all(M(0.0));
    assert_eq!(
        b.phase(&DroneId::from("b")),
        Some(FlightPhase::Lost),
        "refused connect → dropped"
    );
    b.start(M(0.0));
    let mut t = 0.0;
    let mut formation_at = None;
    while t < 5.0 {
        let r = b.tick(M(t), &cmds(t), &poses());
        if formation_at.is_none() && matches!(health(&r, "a").phase, FlightPhase::Formation { .. })
        {
            formation_at = Some(t);
            assert!(matches!(
                health(&r, "c").phase,
                FlightPhase::Formation { .. }
            ));
        }
        t += DT;
    }
    assert!(formation_at.is_some_and(|f| f < 3.1), "{formation_at:?}");
}

#[test]
fn link_lost_in_flight_drops_drone_after_timeout_others_continue() {
    let mut b = Bridge::new(config(), FakeBackend::new()).expect("config ok");
    let t = to_formation(&mut b);
    b.backend_mut().set_faults(
        &DroneId::from("a"),
        FakeFaults {
            link_down: true,
            ..Default::default()
        },
    );
    let mut now = t;
    let mut r = b.tick(M(now), &cmds(now), &poses());
    while now < t + 1.5 {
        now += DT;
        r = b.tick(M(now), &cmds(now), &poses());
        assert_eq!(
            health(&r, "b").sent,
            SentKind::VelocityWorld,
            "b keeps flying at {now}"
        );
    }
    assert_eq!(health(&r, "a").phase, FlightPhase::Lost);
    assert_eq!(health(&r, "a").reason, Some(SafetyReason::LinkLost));
    assert!(!health(&r, "a").link_ok);
}

#[test]
fn lost_commands_are_invisible_but_delayed_ones_are_recorded_with_delivery_time() {
    let mut fake = FakeBackend::new();
    let a = DroneId::from("a");
    fake.set_faults(
        &a,
        FakeFaults {
            delay_s: 0.1,
            ..Default::default()
        },
    );
    let mut b = Bridge::new(config(), fake).expect("config ok");
    let t = to_formation(&mut b);
    b.tick(M(t + DT), &cmds(t + DT), &poses());
    let last = b.backend().calls_for(&a).last().cloned().expect("call");
    assert_eq!(last.delivered_at, Some(M(t + DT + 0.1)));
    b.backend_mut().set_faults(
        &a,
        FakeFaults {
            lose_commands: true,
            ..Default::default()
        },
    );
    b.tick(M(t + 2.0 * DT), &cmds(t + 2.0 * DT), &poses());
    let last = b.backend().calls_for(&a).last().cloned().expect("call");
    assert!(last.ok && last.delivered_at.is_none());
}

#[test]
fn closed_loop_with_mock_fleet_takes_off_flies_and_lands_everyone() {
    let start: Vec<(DroneId, Pose)> = ids()
        .into_iter()
        .enumerate()
        .map(|(i, id)| {
            (
                id,
                Pose {
                    x: i as f64 * 0.5 - 0.5,
                    ..Default::default()
                },
            )
        })
        .collect();
    let fleet = MockFleet::new(MockConfig::default(), start).with_noise(0.005, 0.05, 7);
    let mut b = Bridge::new(config(), fleet).expect("config ok");
    for (_, r) in b.connect_all(M(0.0)) {
        r.expect("mock connects");
    }
    b.start(M(0.0));
    let mut t = 0.0;
    let mut flew = false;
    while t < 20.0 {
        b.backend_mut().step_to(M(t));
        let p = b.backend_mut().poses();
        let r = b.tick(M(t), &cmds(t), &p);
        if r.drones
            .iter()
            .all(|h| matches!(h.phase, FlightPhase::Formation { .. }))
        {
            flew = true;
            for (_, pose) in &p {
                assert!(
                    (pose.z - 1.0).abs() < 0.05,
                    "altitude hold at 1 m: {pose:?}"
                );
            }
        }
        if t > 6.0
            && !b.is_finished()
            && !b
                .phase(&DroneId::from("a"))
                .is_some_and(|p| matches!(p, FlightPhase::Landing { .. } | FlightPhase::Landed))
        {
            b.finish(M(t));
        }
        if r.finished {
            break;
        }
        t += DT;
    }
    assert!(flew, "formation reached");
    assert!(b.is_finished(), "run ended by {t}");
    for id in ids() {
        let d = b.backend().drone(&id).expect("mock drone");
        assert!(!d.is_locked(), "{id} landed, not timed out");
        assert!(
            !d.motors_on() && d.pose().z == 0.0,
            "{id} on the ground: {:?}",
            d.mode()
        );
    }
}

/// Closest approach of a and b, commanded head-on at 0.4 m/s from 1 m apart (c far away),
/// through the mock fleet's velocity response, over 6 s of formation flight.
fn head_on_closest_approach_m(separation_radius_m: f64) -> f64 {
    let start = [
        (DroneId::from("a"), 0.0, 0.0),
        (DroneId::from("b"), 1.0, std::f64::consts::PI),
        (DroneId::from("c"), 0.0, 0.0),
    ];
    let fleet = MockFleet::new(
        MockConfig::default(),
        start.iter().map(|(id, x, yaw)| {
            let y = if id.as_str() == "c" { 1.5 } else { 0.0 };
            (
                id.clone(),
                Pose {
                    x: *x,
                    y,
                    z: 0.0,
                    yaw: *yaw,
                },
            )
        }),
    );
    let mut cfg = config();
    cfg.separation.radius_m = separation_radius_m;
    let mut b = Bridge::new(cfg, fleet).expect("config ok");
    for (_, r) in b.connect_all(M(0.0)) {
        r.expect("mock connects");
    }
    b.start(M(0.0));
    let head_on = |t: f64| {
        ids()
            .into_iter()
            .map(|id| {
                (
                    id,
                    UnicycleCommand {
                        v_mps: 0.4,
                        omega_radps: 0.0,
                    },
                    M(t),
                )
            })
            .collect::<Vec<_>>()
    };
    let (mut t, mut since) = (0.0, None);
    let mut closest = f64::INFINITY;
    while t < 20.0 {
        b.backend_mut().step_to(M(t));
        let p = b.backend_mut().poses();
        let r = b.tick(M(t), &head_on(t), &p);
        if r.all_up && since.is_none() {
            since = Some(t);
        }
        if since.is_some() {
            let (pa, pb) = (&p[0].1, &p[1].1);
            closest = closest.min(((pa.x - pb.x).powi(2) + (pa.y - pb.y).powi(2)).sqrt());
        }
        if since.is_some_and(|s| t > s + 6.0) {
            break;
        }
        t += DT;
    }
    assert!(since.is_some(), "formation reached");
    closest
}

#[test]
fn drones_commanded_head_on_are_held_apart_by_the_separation_guard() {
    let guarded = head_on_closest_approach_m(0.3);
    assert!(
        guarded > 0.25,
        "radius 0.3 m, overshoot of the velocity response only: {guarded:.3} m"
    );
    let unguarded = head_on_closest_approach_m(0.0);
    assert!(
        unguarded < 0.05,
        "without the guard they meet: {unguarded:.3} m"
    );
}

fn firmware_mock(controller: fleet::FirmwareController, needs_arming: bool) -> MockFleet {
    let start = ids().into_iter().enumerate().map(|(i, id)| {
        let x = i as f64 * 0.5 - 0.5;
        (
            id,
            Pose {
                x,
                ..Pose::default()
            },
        )
    });
    let cfg = MockConfig {
        controller,
        needs_arming,
        response: crazyswarm2::sim::Response::SecondOrder {
            natural_radps: 8.0,
            damping: 0.6,
        },
        ..MockConfig::default()
    };
    MockFleet::new(cfg, start)
}

/// Fly `b` for `until` s on the constant commands of `cmds`, then land; returns the last report.
fn fly_closed_loop(b: &mut Bridge<MockFleet>, until: f64) -> TickReport {
    for (_, r) in b.connect_all(M(0.0)) {
        r.expect("mock connects");
    }
    b.start(M(0.0));
    let mut t = 0.0;
    let mut last = b.tick(M(0.0), &[], &[]);
    while t < until {
        t += DT;
        b.backend_mut().step_to(M(t));
        let p = b.backend_mut().poses();
        last = b.tick(M(t), &cmds(t), &p);
    }
    last
}

#[test]
fn mellinger_flies_full_state_setpoints_like_velocity_setpoints_on_pid() {
    let mut cfg = config();
    cfg.setpoint = fleet::SetpointKind::FullState;
    let mut b = Bridge::new(
        cfg,
        firmware_mock(fleet::FirmwareController::Mellinger, false),
    )
    .expect("config ok");
    let r = fly_closed_loop(&mut b, 8.0);
    for h in &r.drones {
        assert!(matches!(h.phase, FlightPhase::Formation { .. }), "{h:?}");
        assert_eq!(h.sent, SentKind::FullState, "{h:?}");
    }
    for id in ids() {
        let d = b.backend().drone(&id).expect("mock drone");
        assert!(
            (d.pose().z - 1.0).abs() < 0.05,
            "{id} holds its height: {:?}",
            d.pose()
        );
        assert!(
            d.velocity()[0] > 0.1,
            "{id} flies its command: {:?}",
            d.velocity()
        );
    }
}

#[test]
fn mellinger_with_velocity_setpoints_is_refused_before_take_off() {
    let mut cfg = config(); // velocity_world
    cfg.drones[1].lab_controller = Some((
        fleet::FirmwareController::Pid,
        "all.firmware_params.stabilizer.controller".into(),
    ));
    let mut b = Bridge::new(
        cfg,
        firmware_mock(fleet::FirmwareController::Mellinger, false),
    )
    .expect("config ok");
    let r = fly_closed_loop(&mut b, 4.0);
    for h in &r.drones {
        assert_eq!(h.reason, Some(SafetyReason::PreflightRefused), "{h:?}");
        assert_eq!(h.phase, FlightPhase::Landed, "never took off: {h:?}");
        let e = h.last_error.as_deref().unwrap_or_default();
        assert!(
            e.contains("Mellinger (2)")
                && e.contains("read from the drone")
                && e.contains("full_state"),
            "the drone's own answer beats the lab file, and the fix is named: {e}"
        );
    }
    for id in ids() {
        let d = b.backend().drone(&id).expect("mock drone");
        assert!(!d.motors_on(), "{id} stayed on the ground");
    }
}

#[test]
fn a_drone_that_needs_arming_is_armed_before_its_take_off() {
    let mut cfg = config();
    cfg.drones[0].needs_arming = true;
    let mut b =
        Bridge::new(cfg, firmware_mock(fleet::FirmwareController::Pid, true)).expect("config ok");
    let r = fly_closed_loop(&mut b, 6.0);
    let a = r.drones.iter().find(|h| h.id.as_str() == "a").expect("a");
    assert!(
        matches!(a.phase, FlightPhase::Formation { .. }),
        "armed and up: {a:?}"
    );
    let d = b.backend().drone(&DroneId::from("a")).expect("a");
    assert!(
        d.is_armed() && (d.pose().z - 1.0).abs() < 0.05,
        "{:?}",
        d.pose()
    );
    for id in ["b", "c"] {
        let d = b.backend().drone(&DroneId::from(id)).expect("drone");
        assert!(
            !d.motors_on(),
            "{id} needs arming too (mock) but the fleet file says not: it stays down"
        );
    }
}

#[test]
fn arm_goes_on_the_wire_before_take_off() {
    let mut cfg = config();
    cfg.drones[0].needs_arming = true;
    let mut b = Bridge::new(cfg, FakeBackend::new()).expect("config ok");
    for (_, r) in b.connect_all(M(0.0)) {
        r.expect("fake connects");
    }
    b.start(M(0.0));
    b.tick(M(0.0), &[], &poses());
    let ops = |id: &str| -> Vec<DroneOp> {
        b.backend()
            .calls_for(&DroneId::from(id))
            .map(|c| c.op)
            .collect()
    };
    assert!(
        matches!(
            ops("a").as_slice(),
            [DroneOp::Arm(true), DroneOp::Takeoff { .. }]
        ),
        "{:?}",
        ops("a")
    );
    assert!(
        matches!(ops("b").as_slice(), [DroneOp::Takeoff { .. }]),
        "{:?}",
        ops("b")
    );
}

#[test]
fn a_full_state_hold_keeps_the_place_where_the_command_stopped() {
    let mut cfg = config();
    cfg.setpoint = fleet::SetpointKind::FullState;
    let mut b =
        Bridge::new(cfg, firmware_mock(fleet::FirmwareController::Lee, false)).expect("config ok");
    fly_closed_loop(&mut b, 6.0);
    // commands stop: the watchdog holds every drone where it was, in full state (Lee tracks
    // nothing else)
    let mut t = 6.0;
    let mut held = None;
    while t < 7.5 {
        t += DT;
        b.backend_mut().step_to(M(t));
        let p = b.backend_mut().poses();
        let r = b.tick(M(t), &[], &p);
        let h = r.drones.iter().find(|h| h.id.as_str() == "a").expect("a");
        if h.reason == Some(SafetyReason::WatchdogHover) {
            assert_eq!(h.sent, SentKind::FullState, "{h:?}");
            held.get_or_insert(p.iter().find(|(id, _)| id.as_str() == "a").map(|(_, p)| *p));
        }
    }
    let start = held.flatten().expect("the watchdog held a");
    let d = b.backend().drone(&DroneId::from("a")).expect("a");
    let drift = (d.pose().x - start.x).hypot(d.pose().y - start.y);
    assert!(
        drift < 0.15,
        "held near where the hold began: drift {drift} m"
    );
    assert!((d.pose().z - 1.0).abs() < 0.05);
}

#[test]
fn hover_setpoints_carry_the_command_in_the_body_frame_at_the_flight_height() {
    let mut cfg = config();
    cfg.setpoint = fleet::SetpointKind::Hover;
    let mut b = Bridge::new(cfg, FakeBackend::new()).expect("config ok");
    for (_, r) in b.connect_all(M(0.0)) {
        r.expect("fake connects");
    }
    b.start(M(0.0));
    let mut t = 0.0;
    while t < 5.0 {
        b.tick(M(t), &cmds(t), &poses());
        t += DT;
    }
    let last = b
        .backend()
        .calls_for(&DroneId::from("a"))
        .filter_map(|c| match c.op {
            DroneOp::Hover(h) => Some(h),
            _ => None,
        })
        .last()
        .expect("hover setpoints streamed");
    // pose yaw 0: body x = lab x; v = 0.2 m/s forward, 0.1 rad/s, height 1 m
    assert!(
        (last.vx_body_mps - 0.2).abs() < 1e-9 && last.vy_body_mps.abs() < 1e-9,
        "{last:?}"
    );
    assert_eq!((last.yaw_rate_radps, last.z_m), (0.1, 1.0));
}
