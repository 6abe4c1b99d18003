use super::*;
use anseroids_model::{step, Source, Vector2};
use std::path::Path;
use wake_sim_node::logic::WakeLogic;

fn fleet() -> FleetFile {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/fleet_testbed5.yaml");
    FleetFile::load(&p).expect("testbed fleet file loads")
}

fn lab(x: f64, y: f64, yaw: f64) -> LabPose {
    LabPose { x, y, z: 0.5, yaw }
}

/// Drones (id, x0, y0, yaw) flying along their yaw at `v` for `n` poses at 100 Hz into both
/// logics; returns the last time.
fn fly(
    a: &mut AnseroidLogic,
    mut w: Option<&mut WakeLogic>,
    drones: &[(&str, f64, f64, f64)],
    v: f64,
    n: usize,
) -> f64 {
    let mut t = 0.0;
    for k in 0..n {
        t = 100.0 + k as f64 * 0.01;
        let d = v * (k as f64 * 0.01);
        for (id, x, y, yaw) in drones {
            let p = lab(x + d * yaw.cos(), y + d * yaw.sin(), *yaw);
            a.on_pose(id, t, p, t);
            if let Some(w) = w.as_deref_mut() {
                w.on_pose(id, t, p, t);
            }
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
/// tested in wake_sim_node::fleet_view; here only the controller path is compared).
fn neighbours(a: &AnseroidLogic, now: f64) -> Vec<(f64, f64, f64)> {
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
    let now = fly(&mut a, None, &LINE, 0.3, 30);
    let own = a.own_state(now).expect("own state");
    let out = a.tick(now);
    let c = command(&out);
    assert_eq!(c.field_source, FieldSource::Local);
    assert_eq!(c.step, reference(&f, &own, &neighbours(&a, now)));
    assert_eq!(c.neighbours, 2);
}

#[test]
fn wake_topic_output_equals_model_step_bit_for_bit() {
    let f = fleet();
    let mut a = AnseroidLogic::from_fleet(&f, "cf1");
    let mut w = WakeLogic::from_fleet(&f);
    let now = fly(&mut a, Some(&mut w), &LINE, 0.3, 30);
    let wake = w
        .tick(now)
        .into_iter()
        .find(|o| o.id == "cf1")
        .expect("cf1 wake");
    a.on_wake(
        WakeInput {
            fields: wake.fields,
        },
        now,
    )
    .expect("finite wake");
    let own = a.own_state(now).expect("own state");
    let out = a.tick(now);
    let c = command(&out);
    assert_eq!(c.field_source, FieldSource::WakeTopic);
    let r = reference(&f, &own, &neighbours(&a, now));
    assert_eq!(c.step.command, r.command);
    assert_eq!((c.step.e, c.step.w, c.step.m), (r.e, r.w, r.m));
    assert_eq!(
        (c.step.v_star, c.step.mode, c.step.active),
        (r.v_star, r.mode, r.active)
    );
}

#[test]
fn own_speed_comes_from_the_pose_stream() {
    let f = fleet();
    let mut a = AnseroidLogic::from_fleet(&f, "cf1");
    let now = fly(&mut a, None, &LINE, 0.37, 30);
    let s = a.own_state(now).expect("own state");
    assert!((s.v - 0.37).abs() < 1e-9, "{}", s.v);
    assert_eq!(s.theta, 0.1);
}

#[test]
fn leader_is_the_neighbour_whose_upwash_helps_most() {
    let f = fleet();
    let b = f.model.b();
    let mu = f.model.wake.params.mu;
    let mut a = AnseroidLogic::from_fleet(&f, "follow");
    let now = fly(
        &mut a,
        None,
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
        None,
        &[("lead", 0.0, 0.0, 0.0), ("follow", -mu, 0.0, 0.0)],
        0.3,
        20,
    );
    let out = a.tick(now);
    let c = command(&out);
    assert!(c.step.w < 0.0);
    assert_eq!(c.leader, None);
}

#[test]
fn stale_or_missing_own_pose_publishes_nothing() {
    let f = fleet();
    let mut a = AnseroidLogic::from_fleet(&f, "cf1");
    assert_eq!(a.tick(0.0), TickOutput::Silent(SilentReason::NoOwnPose));
    let now = fly(&mut a, None, &LINE, 0.3, 10);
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
    let now = fly(&mut a, None, &LINE, 0.3, 10);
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
    let now = fly(&mut a, None, &LINE, 0.3, 20);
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
    let now = fly(&mut a, None, &[("cf1", -mu, 2.0 * b, 0.0)], 0.3, 10);
    assert_eq!(command(&a.tick(now)).neighbours, 0);
    a.on_pose("cf6", now, lab(0.0, 0.0, 0.0), now);
    let out = a.tick(now);
    let c = command(&out);
    assert_eq!((c.neighbours, c.leader.as_deref()), (1, Some("cf6")));
}
