//! Guards that the generated types follow the `.msg`/`.srv` text (field names and order,
//! type names, rosbag2 schema text) and that CDR bytes match what rclpy/Fast DDS produce.

use msg::{
    anseroids_msgs::msg::{ControllerStatus, DroneHealth, WakeField},
    builtin_interfaces::msg::{Duration, Time},
    cdr,
    crazyflie_interfaces::msg::VelocityWorld,
    crazyflie_interfaces::srv::{Takeoff, TakeoffRequest, TakeoffResponse},
    geometry_msgs::msg::{PoseStamped, Quaternion, Vector3},
    std_msgs::msg::Header,
    RosMessage, RosService,
};
use std::path::PathBuf;

/// Field names of one .msg body, parsed independently of build.rs (names only).
fn field_names(text: &str) -> Vec<String> {
    let mut names = Vec::new();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        let Some((_ty, rest)) = line.split_once(char::is_whitespace) else {
            continue;
        };
        if rest.contains('=') {
            continue; // constant `TYPE NAME=VALUE`
        }
        if let Some(name) = rest.split_whitespace().next() {
            names.push(name.to_string());
        }
    }
    if names.is_empty() {
        names.push("structure_needs_at_least_one_member".into());
    }
    names
}

/// Finds the interface file for a ROS 2 type name and returns the relevant text.
fn source_text(type_name: &str) -> String {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut parts = type_name.split('/');
    let (pkg, kind, name) = (
        parts.next().unwrap(),
        parts.next().unwrap(),
        parts.next().unwrap(),
    );
    let (file, half) = match kind {
        "msg" => (format!("{name}.msg"), None),
        _ => {
            let (srv, half) = name.rsplit_once('_').unwrap();
            (format!("{srv}.srv"), Some(half == "Response"))
        }
    };
    let candidates = [
        root.join(pkg).join(kind).join(&file),
        root.join("ros_std").join(pkg).join(kind).join(&file),
    ];
    let path = candidates
        .iter()
        .find(|p| p.exists())
        .unwrap_or_else(|| panic!("no file for {type_name}"));
    let text = std::fs::read_to_string(path).unwrap();
    match half {
        None => text,
        Some(resp) => {
            let lines: Vec<&str> = text.lines().collect();
            let sep = lines.iter().position(|l| l.trim() == "---").unwrap();
            let part = if resp {
                &lines[sep + 1..]
            } else {
                &lines[..sep]
            };
            part.join("\n")
        }
    }
}

fn check<T: RosMessage>(expected_type_name: &str) {
    assert_eq!(T::TYPE_NAME, expected_type_name);
    assert_eq!(
        format!("{}/{}/{}", T::PACKAGE, T::INTERFACE, T::NAME),
        T::TYPE_NAME,
        "name parts of {expected_type_name}"
    );
    let text = source_text(T::TYPE_NAME);
    let json = serde_json::to_value(T::default()).unwrap();
    let got: Vec<String> = json.as_object().unwrap().keys().cloned().collect();
    assert_eq!(
        got,
        field_names(&text),
        "fields of {} drifted from its .msg text",
        T::TYPE_NAME
    );
    assert!(
        T::definition().starts_with(text.trim_end_matches('\n')),
        "definition of {}",
        T::TYPE_NAME
    );
    // Round trip of the default value through CDR.
    let bytes = cdr::to_vec(&T::default()).unwrap();
    let back: T = cdr::from_slice(&bytes).unwrap();
    assert_eq!(serde_json::to_value(back).unwrap(), json);
}

macro_rules! check_one {
    ($t:ty, $name:expr) => {
        check::<$t>($name);
    };
}

#[test]
fn every_generated_struct_matches_its_interface_file() {
    msg::for_each_message!(check_one);
}

#[test]
fn generated_set_covers_the_required_types() {
    let mut names = Vec::new();
    macro_rules! collect {
        ($t:ty, $name:expr) => {
            names.push($name);
        };
    }
    msg::for_each_message!(collect);
    for want in [
        "builtin_interfaces/msg/Time",
        "builtin_interfaces/msg/Duration",
        "std_msgs/msg/Header",
        "geometry_msgs/msg/Point",
        "geometry_msgs/msg/Quaternion",
        "geometry_msgs/msg/Pose",
        "geometry_msgs/msg/PoseStamped",
        "geometry_msgs/msg/Vector3",
        "geometry_msgs/msg/Twist",
        "rosgraph_msgs/msg/Clock",
        "std_srvs/srv/Empty_Request",
        "std_srvs/srv/Empty_Response",
        "anseroids_msgs/msg/WakeField",
        "anseroids_msgs/msg/ControllerStatus",
        "anseroids_msgs/msg/DroneHealth",
        "crazyflie_interfaces/msg/VelocityWorld",
        "crazyflie_interfaces/msg/Hover",
        "crazyflie_interfaces/srv/Takeoff_Request",
        "crazyflie_interfaces/srv/Land_Response",
        "crazyflie_interfaces/srv/NotifySetpointsStop_Request",
        "motion_capture_tracking_interfaces/msg/NamedPose",
        "motion_capture_tracking_interfaces/msg/NamedPoseArray",
    ] {
        assert!(names.contains(&want), "missing {want}");
    }
}

#[test]
fn constants_and_defaults_come_from_the_msg_text() {
    assert_eq!(ControllerStatus::MODE_NOMINAL, 0);
    assert_eq!(ControllerStatus::MODE_RELAXED, 1);
    assert_eq!(DroneHealth::STATE_IDLE, 0);
    assert_eq!(DroneHealth::STATE_FAILED, 7);
    // geometry_msgs/Quaternion declares `float64 w 1`.
    assert_eq!(Quaternion::default().w, 1.0);
    assert_eq!(Takeoff::TYPE_NAME, "crazyflie_interfaces/srv/Takeoff");
    assert_eq!(
        <Takeoff as RosService>::Request::TYPE_NAME,
        "crazyflie_interfaces/srv/Takeoff_Request"
    );
}

#[test]
fn pose_stamped_definition_is_rosbag2_ros2msg_layout() {
    let d = PoseStamped::definition();
    let delim = format!("\n{}\nMSG: ", "=".repeat(80));
    let parts: Vec<&str> = d.split(&delim).collect();
    let heads: Vec<&str> = parts[1..]
        .iter()
        .map(|p| p.lines().next().unwrap())
        .collect();
    // Depth first, dependencies sorted, each once (rosbag2 LocalMessageDefinitionSource).
    assert_eq!(
        heads,
        [
            "geometry_msgs/Pose",
            "geometry_msgs/Point",
            "geometry_msgs/Quaternion",
            "std_msgs/Header",
            "builtin_interfaces/Time"
        ]
    );
    assert!(parts[0].contains("std_msgs/Header header"));
}

#[test]
fn velocity_world_bytes_match_rclpy() {
    // rclpy.serialization.serialize_message of this value (Fast DDS, Jazzy); its padding
    // bytes after "world\0" are uninitialised memory ("msg::d"), ours are zero.
    let from_rclpy = "00010000010000000200000006000000776f726c64006d73673a3a64000000000000f03f00000000000000c0000000000000e03f0000b442";
    let msg = VelocityWorld {
        header: Header {
            stamp: Time { sec: 1, nanosec: 2 },
            frame_id: "world".into(),
        },
        vel: Vector3 {
            x: 1.0,
            y: -2.0,
            z: 0.5,
        },
        yaw_rate: 90.0,
    };
    let ours = hex(&cdr::to_vec(&msg).unwrap());
    let zeroed = from_rclpy.replace("6d73673a3a64", "000000000000");
    assert_eq!(ours, zeroed);
    let decoded: VelocityWorld = cdr::from_slice(&unhex(from_rclpy)).unwrap();
    assert_eq!(decoded, msg);
}

#[test]
fn service_parts_and_string_arrays_decode_rclpy_bytes() {
    let resp: TakeoffResponse = cdr::from_slice(&unhex("0001000000550000")).unwrap();
    assert_eq!(resp, TakeoffResponse::default());
    let req: TakeoffRequest =
        cdr::from_slice(&unhex("00010000005500000000003f0200000000000000")).unwrap();
    assert_eq!(
        req,
        TakeoffRequest {
            group_mask: 0,
            height: 0.5,
            duration: Duration { sec: 2, nanosec: 0 }
        }
    );
    let cs: ControllerStatus = cdr::from_slice(&unhex(
        "000100000100000000000000010000000000000004000000636631000100ab020000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000200000006000000765f6d61780000000b000000666c6f636b5f636f7374000004000000636632000300000074040000000000000000294007000000f401000000000000007097400000000000406f4002",
    ))
    .unwrap();
    assert_eq!(cs.agent_id, "cf1");
    assert_eq!(cs.mode, ControllerStatus::MODE_RELAXED);
    assert_eq!(cs.active_constraints, ["v_max", "flock_cost"]);
    assert_eq!(cs.leader, "cf2");
    assert_eq!(cs.neighbours, 3);
    assert_eq!(cs.solve_time_us, 12.5);
    assert_eq!((cs.pose_stamp.sec, cs.pose_stamp.nanosec), (7, 500));
    assert_eq!((cs.pose_to_cmd_us, cs.trigger_to_cmd_us), (1500.0, 250.0));
    assert_eq!(cs.trigger, ControllerStatus::TRIGGER_DEADLINE);
}

#[test]
fn wake_field_round_trips_through_cdr() {
    let w = WakeField {
        agent_id: "cf3".into(),
        w: 0.25,
        m: -0.125,
        e: 0.5,
        grad_w: Vector3 {
            x: 1.0,
            y: 2.0,
            z: 3.0,
        },
        dw_dt: -1.5,
        contributors: 2,
        upwash_speed: 0.75,
        ..Default::default()
    };
    let back: WakeField = cdr::from_slice(&cdr::to_vec(&w).unwrap()).unwrap();
    assert_eq!(back, w);
}

#[test]
fn cdr_rejects_short_and_unknown_encapsulations() {
    assert!(matches!(
        cdr::from_slice::<Vector3>(&[0, 1]),
        Err(cdr::CdrError::TooShort(2))
    ));
    assert!(matches!(
        cdr::from_slice::<Vector3>(&[0, 7, 0, 0]),
        Err(cdr::CdrError::UnsupportedEncapsulation(0, 7))
    ));
    assert!(cdr::from_slice::<Vector3>(&[0, 1, 0, 0, 1, 2]).is_err());
}

#[test]
fn time_and_duration_helpers_keep_nanosec_in_range() {
    let t = Time::from_nanos(-1_700_000_000);
    assert_eq!((t.sec, t.nanosec), (-2, 300_000_000));
    assert_eq!(t.to_nanos(), -1_700_000_000);
    let d = Duration::from_secs_f64(2.5);
    assert_eq!((d.sec, d.nanosec), (2, 500_000_000));
    assert!((d.as_secs_f64() - 2.5).abs() < 1e-12);
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

fn unhex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
        .collect()
}

#[test]
fn named_pose_array_is_upstreams_layout_with_its_dependencies() {
    use msg::motion_capture_tracking_interfaces::msg::NamedPoseArray;
    let d = NamedPoseArray::definition();
    assert!(
        d.starts_with("std_msgs/Header header\nNamedPose[] poses\n"),
        "{d}"
    );
    for dep in [
        "MSG: motion_capture_tracking_interfaces/NamedPose\nstring name\ngeometry_msgs/Pose pose",
        "MSG: geometry_msgs/Pose",
        "MSG: std_msgs/Header",
    ] {
        assert!(d.contains(dep), "missing {dep:?} in\n{d}");
    }
}

/// The RIHS01 hashes rosidl wrote for the Jazzy wheels (`share/<pkg>/msg/<Type>.json`):
/// nested types, referenced types sorted, the empty-structure member. The interop test
/// compares every type; these pin the algorithm without the wheels.
#[test]
fn type_hashes_equal_the_ones_rosidl_computes() {
    assert_eq!(
        PoseStamped::TYPE_HASH,
        "RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8"
    );
    assert_eq!(
        Time::TYPE_HASH,
        "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197"
    );
    assert_eq!(
        Header::TYPE_HASH,
        "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01"
    );
    assert_eq!(
        msg::std_msgs::msg::Empty::TYPE_HASH,
        "RIHS01_20b625256f32d5dbc0d04fee44f43c41e51c70d3502f84b4a08e7a9c26a96312"
    );
}
