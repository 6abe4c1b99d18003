use anseroids_fleet::FleetFile;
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
