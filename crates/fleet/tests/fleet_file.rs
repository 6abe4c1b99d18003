#[path = "support/refused.rs"]
mod refused;

use fleet::{FleetFile, FrameMode};
use refused::refused;
use std::path::Path;

use repo_files::path as repo;

#[test]
fn the_testbed_fleet_file_loads_with_five_drones() {
    let f = FleetFile::load(&repo("config/fleet_testbed5.yaml")).expect("valid");
    let names: Vec<&str> = f.drones().iter().map(|d| d.name.as_str()).collect();
    assert_eq!(names, ["cf1", "cf2", "cf3", "cf4", "cf5"]);
    assert_eq!(f.dt(), 0.01);
}

#[test]
fn every_fleet_file_in_config_loads() {
    for (name, drones) in [
        ("fleet_testbed5.yaml", 5),
        ("fleet_v5_approx.yaml", 5),
        ("fleet_flock11.yaml", 11),
        ("fleet_mocap.yaml", 5),
    ] {
        let f = FleetFile::load(&repo(&format!("config/{name}")))
            .unwrap_or_else(|e| panic!("{name}: {e:#}"));
        assert_eq!(f.drones().len(), drones, "{name}");
        // every shipped file flies a moving frame in a 4 m x 4 m x 2 m net, and starts in it
        assert_eq!(f.lab.frame, FrameMode::Moving, "{name}");
        let a = f.lab.arena.expect("arena");
        assert_eq!(
            (a.min, a.max),
            ([-2.0, -2.0, 0.0], [2.0, 2.0, 2.0]),
            "{name}"
        );
        for r in f.drones() {
            let [x, y, _] = r.initial_position;
            assert!(
                x.abs() < 2.0 && y.abs() < 2.0,
                "{name}: {} starts outside",
                r.name
            );
        }
    }
    // The testbed file carries the V settings down to the model and the controller.
    let v = FleetFile::load(&repo("config/fleet_testbed5.yaml")).expect("valid");
    assert_eq!(v.model.params.limits.accel_max, Some(3.0));
    assert_eq!(v.controller.seat_target, Some(0.9));
    assert_eq!(v.controller.rho, -10.0);
}

#[test]
fn the_older_geofence_key_still_reads_as_the_arena_and_a_moving_frame_needs_one() {
    let text = std::fs::read_to_string(repo("config/fleet_testbed5.yaml")).expect("read");
    let old = text.replace("  arena:\n", "  geofence:\n");
    assert_ne!(old, text);
    let f = FleetFile::from_yaml(&old, Path::new("old.yaml")).expect("geofence is an alias");
    assert!(f.lab.arena.is_some());
    let none = text.replace(
        "  arena:\n    min: [-2.0, -2.0, 0.0]\n    max: [2.0, 2.0, 2.0]\n",
        "",
    );
    assert_ne!(none, text);
    let err = FleetFile::from_yaml(&none, Path::new("no_arena.yaml"))
        .expect_err("moving without an arena");
    let msg = err.to_string();
    assert!(
        msg.contains("no_arena.yaml") && msg.contains("lab.frame"),
        "{msg}"
    );
}

#[test]
fn shipped_fleet_files_hand_crazyswarm2_a_complete_fileversion_3_file() {
    for name in ["fleet_testbed5.yaml", "fleet_v5_approx.yaml"] {
        let f = FleetFile::load(&repo(&format!("config/{name}"))).expect(name);
        assert_eq!(f.registry.fileversion, Some(3), "{name}");
        assert_eq!(f.registry.crazyswarm2_gaps, [], "{name}");
    }
}

#[test]
fn an_inline_crazyswarm2_key_of_another_fileversion_is_refused() {
    // The shipped files once said fileversion 3 and used version 1's motion_capture.enabled.
    let text = std::fs::read_to_string(repo("config/fleet_testbed5.yaml")).unwrap();
    let old = text.replace("{tracking: librigidbodytracker,", "{enabled: true,");
    assert_ne!(old, text);
    let err = FleetFile::from_yaml(&old, std::path::Path::new("f.yaml"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("f.yaml")
            && err.contains("robot_types.cf21.motion_capture.enabled")
            && err.contains("fileversion 3 reads motion_capture.tracking"),
        "{err}"
    );
}

#[test]
fn a_fleet_file_can_point_at_the_example_lab_file() {
    let text = std::fs::read_to_string(repo("config/fleet_testbed5.yaml")).unwrap();
    let (head, _) = text
        .split_once("\nfileversion: 3\n")
        .expect("inline drones");
    let with = format!("{head}\ncrazyflies: crazyflies_lab.yaml\n");
    let f = FleetFile::from_yaml(&with, &repo("config/fleet_lab.yaml")).expect("valid");
    let inline = FleetFile::load(&repo("config/fleet_testbed5.yaml")).expect("valid");
    let at = |f: &FleetFile| -> Vec<(String, [f64; 3])> {
        f.drones()
            .iter()
            .map(|d| (d.name.clone(), d.initial_position))
            .collect()
    };
    assert_eq!(at(&f), at(&inline), "the lab file has the testbed's drones");
}

#[test]
fn an_unknown_key_in_our_sections_is_rejected_with_its_path() {
    let text = std::fs::read_to_string(repo("config/fleet_testbed5.yaml")).unwrap();
    let bad = text.replace(
        "  pose_timeout_s: 0.5",
        "  pose_timeout_s: 0.5\n  colour: red",
    );
    let err = FleetFile::from_yaml(&bad, std::path::Path::new("f.yaml"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("f.yaml") && err.contains("fleet") && err.contains("colour"),
        "{err}"
    );
}

#[test]
fn v_min_above_v_max_names_the_field() {
    let text = std::fs::read_to_string(repo("config/fleet_testbed5.yaml")).unwrap();
    let bad = text.replace("v_min: 0.01", "v_min: 3.0");
    let err = FleetFile::from_yaml(&bad, std::path::Path::new("f.yaml"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("params.v_max"), "{err}");
}

#[test]
fn the_separation_guard_defaults_to_30_cm_and_a_negative_radius_names_the_field() {
    let text = std::fs::read_to_string(repo("config/fleet_testbed5.yaml")).unwrap();
    let without: String = text
        .lines()
        .filter(|l| !l.trim_start().starts_with("separation_m:"))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_ne!(without, text, "the testbed file states its radius");
    let f = FleetFile::from_yaml(&without, std::path::Path::new("f.yaml")).expect("valid");
    assert_eq!(f.lab.separation_m, 0.3);
    let bad = text.replace("separation_m: 0.3", "separation_m: -0.1");
    let err = FleetFile::from_yaml(&bad, std::path::Path::new("f.yaml"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("f.yaml") && err.contains("lab.separation_m"),
        "{err}"
    );
}

fn testbed_with_mock_battery(battery: &str) -> Result<FleetFile, String> {
    let text = std::fs::read_to_string(repo("config/fleet_testbed5.yaml")).unwrap();
    let (head, tail) = text
        .split_once("\nmock:\n")
        .expect("testbed has a mock section");
    let with = format!("{head}\nmock:\n  battery: {battery}\n{tail}");
    FleetFile::from_yaml(&with, std::path::Path::new("f.yaml")).map_err(|e| e.to_string())
}

#[test]
fn mock_battery_is_optional_and_fails_the_named_drone_at_its_time() {
    let f = FleetFile::load(&repo("config/fleet_testbed5.yaml")).expect("valid");
    assert!(
        f.mock.battery.is_none(),
        "absent section: no simulated battery"
    );
    let f = testbed_with_mock_battery("{start_v: 4.1, drain_v_per_s: 0.01, fail: {cf3: 40.0}}")
        .expect("valid battery section");
    let b = f.mock.battery.expect("parsed");
    assert!((b.voltage("cf3", 39.9) - (4.1 - 0.399)).abs() < 1e-9);
    assert_eq!(b.voltage("cf3", 40.0), 3.0, "failed: fail_v");
    assert!(
        (b.voltage("cf1", 40.0) - 3.7).abs() < 1e-9,
        "others just drain"
    );
    assert_eq!(b.voltage("cf1", 1e6), 3.0, "drain stops at empty_v");
}

#[test]
fn mock_battery_rejects_unknown_drones_keys_and_bad_voltages() {
    let err = testbed_with_mock_battery("{fail: {cf9: 1.0}}").unwrap_err();
    assert!(err.contains("mock.battery.fail.cf9"), "{err}");
    let err = testbed_with_mock_battery("{start_v: 4.1, colour: red}").unwrap_err();
    assert!(err.contains("colour"), "{err}");
    let err = testbed_with_mock_battery("{fail_v: 0.5}").unwrap_err();
    assert!(err.contains("mock.battery.fail_v"), "{err}");
    let err = testbed_with_mock_battery("{drain_v_per_s: -1}").unwrap_err();
    assert!(err.contains("drain_v_per_s"), "{err}");
    let err = testbed_with_mock_battery("{fail: {cf2: .nan}}").unwrap_err();
    assert!(err.contains("mock.battery.fail.cf2"), "{err}");
}

/// Each checked-in invalid fleet file under tests/data/invalid/, the field its error must name
/// and a fragment of the reason.
const INVALID: &[(&str, &str, &str)] = &[
    (
        "id_escapes_folder.yaml",
        "robots.../../esc_test",
        "a ROS name token",
    ),
    ("id_not_ros_name.yaml", "robots.cf-1", "contains '-'"),
    (
        "id_starts_with_digit.yaml",
        "robots.1cf",
        "does not start with a letter",
    ),
    ("id_has_slash.yaml", "robots.cf/1", "contains '/'"),
    ("id_empty.yaml", "robots.", "empty name"),
    ("id_double_underscore.yaml", "robots.cf__1", "`__`"),
    ("id_too_long.yaml", "robots.cccc", "more than 63"),
    (
        "same_initial_position.yaml",
        "robots.cf2.initial_position",
        "0.000 m from cf1 (horizontal x/y distance): two drones cannot start at the same spot",
    ),
    (
        "same_initial_position_guard_off.yaml",
        "robots.cf2.initial_position",
        "cannot start at the same spot",
    ),
    (
        "too_close.yaml",
        "robots.cf3.initial_position",
        "0.200 m from cf2 (horizontal x/y distance), closer than lab.separation_m = 0.3 m",
    ),
    (
        "processes_unknown.yaml",
        "fleet.processes",
        "per_host_with_bridge",
    ),
    (
        "respawn_tries_too_many.yaml",
        "fleet.respawn.tries",
        "must be at most 10 (got 50)",
    ),
    (
        "respawn_backoff_negative.yaml",
        "fleet.respawn.backoff_s",
        "must be in [0, 10] s (got -1)",
    ),
    (
        "command_hold_too_short.yaml",
        "lab.command_hold_s",
        "must be in [0.5, 60] s (got 0.1)",
    ),
    (
        "use_sim_time_not_bool.yaml",
        "fleet.use_sim_time",
        "sometimes",
    ),
    (
        "height_above_geofence.yaml",
        "lab.flight_height_m",
        "2 m is not inside the arena's z range (0, 1.5) m",
    ),
    (
        "height_on_geofence_floor.yaml",
        "lab.flight_height_m",
        "not inside the arena's z range (0.5, 1.5) m",
    ),
];

#[test]
fn bad_fleet_files_are_refused_at_load_naming_file_field_and_reason() {
    for (name, field, reason) in INVALID {
        let path = repo(&format!("crates/fleet/tests/data/invalid/{name}"));
        let (f, _) = refused(name, &path, FleetFile::load(&path), reason);
        assert!(
            f.starts_with(field),
            "{name}: field `{f}`, expected `{field}`"
        );
    }
}

#[test]
fn valid_ros_names_and_drones_just_outside_the_separation_load() {
    let text = std::fs::read_to_string(repo("crates/fleet/tests/data/invalid/too_close.yaml"))
        .unwrap()
        .replace("cf3:", "Cf_3a:")
        .replace("[0.0, 0.2, 0.0]", "[0.3, 0.0, 0.0]");
    let f = FleetFile::from_yaml(&text, std::path::Path::new("f.yaml")).expect("valid");
    assert_eq!(f.drones().len(), 3);
}

#[test]
fn only_enabled_drones_must_keep_apart() {
    // A disabled drone parked on another's spot is not flown, so it does not count.
    let text = std::fs::read_to_string(repo(
        "crates/fleet/tests/data/invalid/same_initial_position.yaml",
    ))
    .unwrap();
    let (head, tail) = text.split_once("  cf2: {enabled: true").expect("cf2");
    let ok = format!("{head}  cf2: {{enabled: false{tail}");
    let f = FleetFile::from_yaml(&ok, std::path::Path::new("f.yaml")).expect("valid");
    assert_eq!(f.drones().len(), 1);
}

#[test]
fn the_service_mapping_defaults_to_fast_dds_and_names_a_bad_value() {
    use fleet::fleet_file::ServiceMapping;
    let text = std::fs::read_to_string(repo("config/fleet_testbed5.yaml")).unwrap();
    let f = FleetFile::from_yaml(&text, std::path::Path::new("f.yaml")).expect("valid");
    assert_eq!(f.fleet.service_mapping, ServiceMapping::FastDds);
    let with = |v: &str| {
        text.replace(
            "  pose_timeout_s: 0.5",
            &format!("  pose_timeout_s: 0.5\n  service_mapping: {v}"),
        )
    };
    let f = FleetFile::from_yaml(&with("cyclone"), std::path::Path::new("f.yaml")).expect("valid");
    assert_eq!(f.fleet.service_mapping, ServiceMapping::Cyclone);
    let err = FleetFile::from_yaml(&with("zenoh"), std::path::Path::new("f.yaml"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("fleet.service_mapping") && err.contains("zenoh"),
        "{err}"
    );
}

#[test]
fn the_pose_source_defaults_to_per_drone_in_world_and_mocap_reads_with_its_bounds() {
    use fleet::PoseSource;
    let text = std::fs::read_to_string(repo("config/fleet_testbed5.yaml")).unwrap();
    let f = FleetFile::from_yaml(&text, Path::new("f.yaml")).expect("valid");
    let s = f.fleet.pose_settings();
    assert_eq!(
        (s.source, s.frame_id.as_str(), s.warn_hz, s.min_hz),
        (PoseSource::PerDrone, "world", 50.0, 20.0)
    );
    assert_eq!(f.mock.pose_frame_id, None);
    let m = FleetFile::load(&repo("config/fleet_mocap.yaml")).expect("valid");
    assert_eq!(m.fleet.pose_source, PoseSource::Mocap);
    assert_eq!((m.mock.pose_rate_hz, m.mock.latency_s), (120.0, 0.005));
    let with = |extra: &str| {
        FleetFile::from_yaml(
            &text.replace(
                "  pose_timeout_s: 0.5",
                &format!("  pose_timeout_s: 0.5\n{extra}"),
            ),
            Path::new("f.yaml"),
        )
    };
    let field = |extra: &str| match with(extra) {
        Err(fleet::ConfigError::Invalid { field, reason, .. }) => format!("{field}: {reason}"),
        other => panic!("{extra} loaded: {other:?}"),
    };
    assert!(field("  pose_source: vicon").starts_with("fleet.pose_source"));
    assert!(field("  pose_frame_id: \"\"").starts_with("fleet.pose_frame_id"));
    let e = field("  pose_rate_min_hz: 1");
    assert!(
        e.starts_with("fleet.pose_rate_min_hz") && e.contains("4 Hz"),
        "{e}"
    );
    assert!(field("  pose_rate_warn_hz: 10").starts_with("fleet.pose_rate_warn_hz"));
    let ok = with("  pose_source: per_drone\n  pose_frame_id: mocap\n  pose_rate_min_hz: 8\n  pose_rate_warn_hz: 9");
    assert!(ok.is_ok_and(|f| f.fleet.pose_frame_id == "mocap" && f.fleet.pose_rate_min_hz == 8.0));
}

/// The scale benchmark's largest fleet: 50 drones 0.5 m apart across its hall, flying the one
/// controller like fleet_31 (no `controller:` section).
#[test]
fn fleet_50_is_a_line_of_50_in_its_hall_on_the_one_controller() {
    let f = FleetFile::load(&repo("config/fleet_50.yaml")).expect("valid");
    let f31 = FleetFile::load(&repo("config/fleet_31.yaml")).expect("valid");
    assert_eq!(
        f.controller, f31.controller,
        "the one controller, as fleet_31"
    );
    assert_eq!(f.model, f31.model, "fleet_31's model");
    let mut ys: Vec<f64> = f.drones().iter().map(|d| d.initial_position[1]).collect();
    assert_eq!(ys.len(), 50);
    ys.sort_by(f64::total_cmp);
    assert!(
        ys.windows(2).all(|w| (w[1] - w[0] - 0.5).abs() < 1e-9),
        "0.5 m apart: {ys:?}"
    );
    let arena = f.lab.arena.expect("an arena");
    assert!(
        arena.min[1] < ys[0] - 1.0 && arena.max[1] > ys[49] + 1.0,
        "the line fits across"
    );
}

#[test]
fn nodes_run_on_the_system_clock_unless_the_file_asks_for_sim_time() {
    let f = FleetFile::load(&repo("config/fleet_testbed5.yaml")).expect("valid");
    assert!(!f.fleet.use_sim_time);
    let s =
        FleetFile::load(&repo("crates/fleet/tests/data/fleet_use_sim_time.yaml")).expect("valid");
    assert!(s.fleet.use_sim_time);
    let p = s.parameters();
    assert!(
        p.iter()
            .any(|p| p.name == "fleet.use_sim_time" && p.value == fleet::ParamValue::Bool(true)),
        "offered as a ROS parameter"
    );
}

#[test]
fn processes_default_to_one_per_node_and_fleet_31_is_a_line_of_31_in_its_hall() {
    use fleet::fleet_file::Processes;
    let f = FleetFile::load(&repo("config/fleet_31.yaml")).expect("valid");
    assert_eq!(f.fleet.processes, Processes::PerNode);
    let drones = f.drones();
    assert_eq!(drones.len(), 31);
    let mut ys: Vec<f64> = drones.iter().map(|d| d.initial_position[1]).collect();
    ys.sort_by(f64::total_cmp);
    assert!(
        ys.windows(2).all(|w| (w[1] - w[0] - 0.5).abs() < 1e-9),
        "0.5 m apart: {ys:?}"
    );
    let arena = f.lab.arena.expect("an arena");
    assert!(
        arena.min[1] < ys[0] - 1.0 && arena.max[1] > ys[30] + 1.0,
        "the line fits across"
    );
    let text = std::fs::read_to_string(repo("config/fleet_testbed5.yaml")).unwrap();
    for p in Processes::ALL {
        let with = text.replace(
            "  pose_timeout_s: 0.5",
            &format!("  pose_timeout_s: 0.5\n  processes: {}", p.as_str()),
        );
        let f = FleetFile::from_yaml(&with, Path::new("f.yaml")).expect("valid");
        assert_eq!(f.fleet.processes, p);
        assert_eq!(p.as_str().parse::<Processes>(), Ok(p));
    }
    assert!("per_drone"
        .parse::<Processes>()
        .is_err_and(|e| e.contains("per_host")));
}

#[test]
fn respawn_and_command_hold_read_from_the_file_with_defaults_that_fit_a_respawn() {
    let f = FleetFile::load(&repo("crates/fleet/tests/data/valid/respawn.yaml")).expect("valid");
    assert_eq!(f.fleet.respawn.tries, 2);
    assert_eq!(f.fleet.respawn.backoff_s, 0.5);
    assert_eq!(f.lab.command_hold_s, 8.0);
    let d = FleetFile::load(&repo("config/fleet_testbed5.yaml")).expect("valid");
    assert_eq!(d.fleet.respawn, fleet::fleet_file::RespawnConfig::default());
    assert_eq!(
        d.fleet.respawn.tries, 0,
        "off unless asked for, as in ros2 launch"
    );
    // three respawns' backoff (0.2 + 0.4 + 0.8 s) and a start (0.43 s measured) fit the hold
    assert!(d.lab.command_hold_s >= 1.4 + 3.0 * 0.43);
}
