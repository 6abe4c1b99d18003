//! crazyflies.yaml parsing: a lab file parses as it is; what we use is validated with the file,
//! the field path and the reason in the error.

use fleet::registry::{CrazyflieUri, Datarate, Registry};
use std::path::PathBuf;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

#[test]
fn lab_file_with_unknown_keys_parses_and_applies_precedence() {
    let r = Registry::load(&data("crazyflies.yaml")).expect("lab file parses");
    assert_eq!(r.fileversion, Some(3));
    assert_eq!(r.robots.len(), 4);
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
