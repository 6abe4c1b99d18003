//! crazyflies.yaml parsing, as crazyswarm2 1.0.5 reads it: fileversion 1, 2 and 3 each with
//! its own keys, virtual objects, and everything else refused with the file, the field path
//! and the reason in the error.

#[path = "support/refused.rs"]
mod refused;

use fleet::registry::{CrazyflieUri, Datarate, Registry, Tracking};
use refused::refused;
use std::path::{Path, PathBuf};

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

#[test]
fn lab_file_applies_precedence_robot_then_type_then_all() {
    let r = Registry::load(&data("crazyflies.yaml")).expect("lab file parses");
    assert_eq!(r.fileversion, Some(3));
    assert_eq!(
        r.robots.len(),
        3,
        "cf231, cf5, cf6; obstacle is a virtual object"
    );
    let cf5 = r.robots.iter().find(|x| x.name == "cf5").expect("cf5");
    assert_eq!(cf5.battery_critical_v, Some(3.5), "robot overrides type");
    assert_eq!(
        cf5.battery_warning_v,
        Some(3.8),
        "type fills what the robot leaves out"
    );
    assert_eq!(cf5.initial_position, [0.5, -0.5, 0.0]);
    match &cf5.uri {
        CrazyflieUri::Radio {
            radio,
            channel,
            datarate,
            address,
            ..
        } => {
            assert_eq!((*radio, *channel, *datarate), (0, 80, Datarate::Dr2M));
            assert_eq!(*address, [0xE7, 0xE7, 0xE7, 0xE7, 0x05]);
        }
        other => panic!("{other:?}"),
    }
    let flyable: Vec<&str> = r.flyable().map(|x| x.name.as_str()).collect();
    assert_eq!(
        flyable,
        ["cf231", "cf5"],
        "disabled and connection:none are not flown"
    );
}

fn err_text(name: &str) -> String {
    match Registry::load(&data(name)) {
        Ok(r) => panic!("{name} should be rejected, got {r:?}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_datarate_names_file_field_and_reason() {
    let e = err_text("bad_uri.yaml");
    assert!(
        e.contains("bad_uri.yaml") && e.contains("robots.cf1.uri") && e.contains("3M"),
        "{e}"
    );
}

#[test]
fn non_finite_position_is_rejected_with_index() {
    let e = err_text("bad_position.yaml");
    assert!(
        e.contains("robots.cf1.initial_position[1]") && e.contains("not finite"),
        "{e}"
    );
}

#[test]
fn wrong_type_in_position_reports_yaml_path() {
    let e = err_text("bad_position_type.yaml");
    assert!(
        e.contains("bad_position_type.yaml") && e.contains("robots.cf1.initial_position"),
        "{e}"
    );
}

#[test]
fn undefined_robot_type_is_rejected() {
    let e = err_text("unknown_type.yaml");
    assert!(e.contains("robots.cf1.type") && e.contains("cf99"), "{e}");
}

#[test]
fn uri_forms() {
    assert!(CrazyflieUri::parse("radio://0/80/2M/E7E7E7E7E7").is_ok());
    assert!(CrazyflieUri::parse("radio://0/125/250K/0123456789?safelink=1").is_ok());
    assert!(CrazyflieUri::parse("usb://0").is_ok());
    for bad in [
        "radio://0/126/2M/E7E7E7E7E7",
        "radio://0/80/2M/E7E7E7E7",
        "radio://0/80/2M/E7E7E7E7EG",
        "tcp://x",
        "radio://a/80/2M/E7E7E7E7E7",
    ] {
        assert!(CrazyflieUri::parse(bad).is_err(), "{bad}");
    }
    let missing = Registry::from_yaml_str(
        "robots: {cf1: {type: t, initial_position: [0,0,0]}}\nrobot_types: {t: {}}\n",
        std::path::Path::new("x.yaml"),
    );
    assert!(missing.is_err_and(|e| e
        .to_string()
        .contains("x.yaml: field `robots.cf1.uri`: missing")));
}

fn names<'a>(it: impl Iterator<Item = &'a str>) -> Vec<&'a str> {
    it.collect()
}

#[test]
fn fileversion_1_reads_motion_capture_enabled() {
    let r = Registry::load(&data("lab_v1.yaml")).expect("v1 lab file parses");
    assert_eq!((r.fileversion, r.version()), (Some(1), 1));
    assert_eq!(names(r.flyable().map(|d| d.name.as_str())), ["cf231"]);
    let [obstacle] = r.virtual_objects.as_slice() else {
        panic!("{:?}", r.virtual_objects)
    };
    assert_eq!(
        (obstacle.name.as_str(), obstacle.id, obstacle.tracking),
        ("obstacle", 255, Some(Tracking::Librigidbodytracker)),
        "enabled: true is librigidbodytracker"
    );
    assert_eq!(r.crazyswarm2_gaps, [], "crazyswarm2 runs it as it is");
}

#[test]
fn fileversion_2_reads_motion_capture_tracking() {
    let r = Registry::load(&data("lab_v2.yaml")).expect("v2 lab file parses");
    assert_eq!(r.version(), 2);
    assert_eq!(
        names(r.flyable().map(|d| d.name.as_str())),
        ["cf231", "cf5"]
    );
    let cf5 = r.robots.iter().find(|d| d.name == "cf5").expect("cf5");
    assert_eq!(cf5.battery_critical_v, Some(3.6), "from its type");
    assert_eq!(
        r.crazyswarm2_gaps,
        [],
        "vendor tracking needs no marker or dynamics"
    );
}

#[test]
fn fileversion_3_reads_reference_frame_and_virtual_objects() {
    let r = Registry::load(&data("lab_v3.yaml")).expect("v3 lab file parses");
    assert_eq!(r.version(), 3);
    assert_eq!(names(r.flyable().map(|d| d.name.as_str())), ["cf231"]);
    assert_eq!(r.robots.len(), 2, "cf231 and the disabled cf5");
    assert_eq!(r.crazyswarm2_gaps, []);
}

#[test]
fn virtual_objects_load_without_uri_and_are_never_flown() {
    let r = Registry::load(&data("lab_v3.yaml")).expect("parses");
    let all: Vec<(&str, bool, u8, Option<Tracking>)> = r
        .virtual_objects
        .iter()
        .map(|o| (o.name.as_str(), o.enabled, o.id, o.tracking))
        .collect();
    assert_eq!(
        all,
        [
            ("box", false, 201, Some(Tracking::Vendor)),
            ("wall", true, 200, Some(Tracking::Librigidbodytracker)),
        ]
    );
    let obstacles: Vec<(&str, [f64; 3])> = r
        .obstacles()
        .map(|o| (o.name.as_str(), o.initial_position))
        .collect();
    assert_eq!(obstacles, [("wall", [1.5, 0.25, 0.5])], "enabled ones only");
    assert!(
        r.flyable().all(|d| d.name != "wall" && d.name != "box"),
        "virtual objects stay out of the flown fleet"
    );
}

#[test]
fn a_file_without_fileversion_is_read_as_fileversion_1() {
    let text = std::fs::read_to_string(data("lab_v1.yaml"))
        .unwrap()
        .replace("fileversion: 1\n", "");
    let r = Registry::from_yaml_str(&text, Path::new("x.yaml")).expect("v1 keys, no version");
    assert_eq!((r.fileversion, r.version()), (None, 1));
}

#[test]
fn a_lab_file_crazyswarm2_cannot_run_loads_and_lists_what_it_lacks() {
    let r = Registry::load(&data("lab_gaps.yaml")).expect("every key is valid");
    let gaps: Vec<String> = r.crazyswarm2_gaps.iter().map(|g| g.to_string()).collect();
    let has = |field: &str, reason: &str| {
        assert!(
            r.crazyswarm2_gaps
                .iter()
                .any(|g| g.field == field && g.reason.contains(reason)),
            "no gap `{field}` ({reason}) in {gaps:#?}"
        )
    };
    has("robots.cf1.enabled", "launch.py reads `enabled`");
    has("robots.cf1.firmware_logging.enabled", "cpp server stops");
    has("robot_types.bare.motion_capture", "launch.py reads");
    has(
        "robot_types.no_marker.motion_capture.marker",
        "librigidbodytracker",
    );
    assert_eq!(
        r.robots
            .iter()
            .find(|x| x.name == "cf2")
            .and_then(|x| x.controller.clone()),
        Some((
            fleet::FirmwareController::Mellinger,
            "all.firmware_params.stabilizer.controller".to_owned()
        )),
        "the controller after precedence (cf2 and its type set none), with the field it came from"
    );
    assert!(
        !gaps
            .iter()
            .any(|g| g.contains("no_marker.motion_capture.dynamics")),
        "dynamics is given: {gaps:#?}"
    );
    assert_eq!(r.flyable().count(), 3, "loading does not refuse these");
}

#[test]
fn pose_logging_off_and_a_missing_controller_are_gaps() {
    let text = std::fs::read_to_string(data("lab_v3.yaml")).unwrap();
    let off = text.replace(
        "    firmware_logging:\n      enabled: true\n      default_topics:\n        pose:\n          frequency: 100",
        "    firmware_logging:\n      enabled: false",
    );
    assert_ne!(off, text);
    let r = Registry::from_yaml_str(&off, Path::new("x.yaml")).expect("parses");
    assert!(
        r.crazyswarm2_gaps
            .iter()
            .any(|g| g.field == "robots.cf231.firmware_logging.enabled"
                && g.reason.contains("no /<name>/pose")),
        "{:?}",
        r.crazyswarm2_gaps
    );
    let no_pid = text.replace("      controller: 1 # 1: PID, 2: mellinger\n", "");
    assert_ne!(no_pid, text);
    let r = Registry::from_yaml_str(&no_pid, Path::new("x.yaml")).expect("parses");
    assert!(
        r.crazyswarm2_gaps.iter().any(|g| g.field
            == "robots.cf231.firmware_params.stabilizer.controller"
            && g.reason.contains("auto-select")),
        "{:?}",
        r.crazyswarm2_gaps
    );
}

#[test]
fn the_example_lab_file_loads_and_crazyswarm2_needs_nothing_more() {
    let path = repo_files::config("crazyflies_lab.yaml");
    let r = Registry::load(&path).expect("config/crazyflies_lab.yaml");
    assert_eq!(r.version(), 3);
    assert_eq!(
        names(r.flyable().map(|d| d.name.as_str())),
        ["cf1", "cf2", "cf3", "cf4", "cf5"]
    );
    assert_eq!(r.virtual_objects.len(), 1);
    assert_eq!(r.obstacles().count(), 0, "the obstacle ships disabled");
    assert_eq!(r.crazyswarm2_gaps, []);
}

/// Each checked-in invalid lab file (crazyflies.yaml) under tests/data/invalid/lab_*.yaml, the
/// field its error must name and a fragment of the reason.
const INVALID_LAB_FILES: &[(&str, &str, &str)] = &[
    (
        "lab_v3_motion_capture_enabled.yaml",
        "robot_types.cf21.motion_capture.enabled",
        "fileversion 3 reads motion_capture.tracking",
    ),
    (
        "lab_v2_motion_capture_enabled.yaml",
        "robot_types.cf21.motion_capture.enabled",
        "fileversion 2 reads motion_capture.tracking",
    ),
    (
        "lab_v1_motion_capture_tracking.yaml",
        "robot_types.cf21.motion_capture.tracking",
        "fileversion 1 reads motion_capture.enabled",
    ),
    (
        "lab_no_fileversion_tracking.yaml",
        "robot_types.cf21.motion_capture.tracking",
        "needs fileversion 2 or 3",
    ),
    (
        "lab_v2_reference_frame.yaml",
        "all.reference_frame",
        "needs fileversion 3 (this file is 2)",
    ),
    (
        "lab_v1_robot_reference_frame.yaml",
        "robots.cf1.reference_frame",
        "needs fileversion 3 (this file is 1)",
    ),
    (
        "lab_fileversion_4.yaml",
        "fileversion",
        "4 is not supported (crazyswarm2 reads 1, 2 and 3)",
    ),
    (
        "lab_misspelt_firmware_logging.yaml",
        "all.firmware_loging",
        "unknown field `firmware_loging`",
    ),
    (
        "lab_unknown_robot_key.yaml",
        "robots.cf1.colour",
        "unknown field `colour`",
    ),
    (
        "lab_unknown_tracking.yaml",
        "robot_types.cf21.motion_capture.tracking",
        "unknown variant `optitrack`",
    ),
    (
        "lab_unknown_connection.yaml",
        "robot_types.marker.connection",
        "unknown variant `udp`",
    ),
    (
        "lab_virtual_object_without_id.yaml",
        "robots.obstacle.id",
        "needs an id",
    ),
    (
        "lab_virtual_object_with_uri.yaml",
        "robots.obstacle.uri",
        "connection: none",
    ),
    (
        "lab_virtual_object_id_too_large.yaml",
        "robots.obstacle.id",
        "256",
    ),
    (
        "lab_connection_on_robot.yaml",
        "robots.obstacle.connection",
        "from robot_types.<type> only",
    ),
    (
        "lab_id_on_crazyflie.yaml",
        "robots.cf1.id",
        "only a virtual object",
    ),
    (
        "lab_fractional_log_frequency.yaml",
        "all.firmware_logging.default_topics.pose.frequency",
        "floating point",
    ),
    (
        "lab_firmware_param_not_a_number.yaml",
        "all.firmware_params.stabilizer.controller",
        "invalid type: string",
    ),
];

fn invalid(name: &str) -> PathBuf {
    data(&format!("invalid/{name}"))
}

#[test]
fn lab_files_crazyswarm2_would_misread_are_refused_naming_file_field_and_reason() {
    for (name, field, reason) in INVALID_LAB_FILES {
        let path = invalid(name);
        let (f, r) = refused(name, &path, Registry::load(&path), reason);
        assert_eq!(&f, field, "{name}: reason {r:?}");
    }
}

#[test]
fn every_invalid_lab_file_is_in_the_table() {
    let dir = data("invalid");
    for entry in std::fs::read_dir(&dir).expect("tests/data/invalid") {
        let name = entry.expect("entry").file_name();
        let name = name.to_string_lossy();
        if name.starts_with("lab_") {
            assert!(
                INVALID_LAB_FILES.iter().any(|(n, _, _)| *n == name),
                "{name} is not in INVALID_LAB_FILES"
            );
        }
    }
}
