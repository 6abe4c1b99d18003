//! The wake node's logic feeding the controller's, without middleware: the field the wake node
//! would publish for a drone, taken in by that drone's controller, gives exactly the model's
//! own step (the two node crates meet only here and on the wire).

use node_kit::WallTime;

use anseroid_node::logic::{AnseroidLogic, FieldSource, TickOutput, WakeInput};
use fleet::{FleetFile, Pose};
use model::config::NeighbourSpeed;
use model::{step, Source, Vector2};
use wake_sim_node::logic::WakeLogic;

/// The testbed's fleet with the paper's controller (ρ = 0, neighbours at v*₀, no speed-change
/// bound, seat target, seat seeking, heading hold or separation rows), so the model's answer
/// needs no speed estimate.
fn paper_fleet() -> FleetFile {
    let mut f = repo_files::testbed5();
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

#[test]
fn the_wake_nodes_field_gives_the_controller_the_models_step_bit_for_bit() {
    let f = paper_fleet();
    let mut a = AnseroidLogic::from_fleet(&f, "cf1");
    let mut w = WakeLogic::from_fleet(&f);
    let line = [
        ("cf1", 0.0, -0.5, 0.1),
        ("cf2", 0.3, 0.0, 0.0),
        ("cf3", 0.62, 0.45, -0.05),
    ];
    let mut now = WallTime(0.0);
    for k in 0..30 {
        now = WallTime(100.0 + k as f64 * 0.01);
        let d = 0.3 * (k as f64 * 0.01);
        for (id, x, y, yaw) in line {
            let p = Pose {
                x: x + d * f64::cos(yaw),
                y: y + d * f64::sin(yaw),
                z: 0.5,
                yaw,
            };
            a.on_pose(id, now, p, now);
            w.on_pose(id, now, p, now);
        }
    }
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
    let TickOutput::Command(c) = &out else {
        panic!("expected a command, got {out:?}");
    };
    assert_eq!(c.field_source, FieldSource::WakeTopic);
    let sources: Vec<Source> = ["cf2", "cf3"]
        .iter()
        .map(|id| {
            let s = a.view().state(id, now).expect("fresh neighbour");
            Source::new(
                Vector2::new(s.pos.x, s.pos.y),
                s.theta,
                f.model.v_iso,
                f.model.wake,
            )
        })
        .collect();
    let r = step(&f.model, &f.controller, &own, &sources, f.dt()).expect("model step");
    assert_eq!(c.step.command, r.command);
    assert_eq!((c.step.e, c.step.w, c.step.m), (r.e, r.w, r.m));
    assert_eq!(
        (c.step.v_star, c.step.mode, c.step.active),
        (r.v_star, r.mode, r.active)
    );
}
