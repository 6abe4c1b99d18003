use fleet::FleetFile;
use std::path::PathBuf;

fn repo(p: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(p)
}

#[test]
fn the_testbed_fleet_file_loads_with_five_drones() {
    let f = FleetFile::load(&repo("config/fleet_testbed5.yaml")).expect("valid");
    let names: Vec<&str> = f.drones().iter().map(|d| d.name.as_str()).collect();
    assert_eq!(names, ["cf1", "cf2", "cf3", "cf4", "cf5"]);
    assert_eq!(f.dt(), 0.01);
}

#[test]
fn every_fleet_file_in_config_loads() {
    for name in ["fleet_testbed5.yaml", "fleet_v5_approx.yaml"] {
        let f = FleetFile::load(&repo(&format!("config/{name}")))
            .unwrap_or_else(|e| panic!("{name}: {e:#}"));
        assert_eq!(f.drones().len(), 5, "{name}");
    }
    // The testbed file carries the V settings down to the model and the controller.
    let v = FleetFile::load(&repo("config/fleet_testbed5.yaml")).expect("valid");
    assert_eq!(v.model.params.limits.accel_max, Some(1.5));
    assert_eq!(v.controller.seat_target, Some(0.85));
    assert_eq!(v.controller.rho, -4.0);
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
