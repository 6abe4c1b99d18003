//! Writes a demo bag: `/cf1/cmd_vel` (geometry_msgs/msg/Twist) and `/flock/state` (a
//! custom `anseroids_demo/msg/AgentState` that nests std_msgs/Header and uses fixed and
//! variable arrays), then reads it back.
//!
//! ```sh
//! cargo run -p bag --example write_demo -- /tmp/demo_bag
//! python3 crates/bag/tests/interop/check_bag.py /tmp/demo_bag \
//!     --expect-topic /cf1/cmd_vel --expect-topic /flock/state
//! ```

use std::path::PathBuf;

use bag::{encode, ros2msg_full_text, BagReader, BagWriter, TopicQos, WriterOptions};
use serde::Serialize;

const VECTOR3_MSG: &str =
    "# This represents a vector in free space.\n\nfloat64 x\nfloat64 y\nfloat64 z\n";
const TWIST_MSG: &str = "# This expresses velocity in free space broken into its linear and angular parts.\n\nVector3  linear\nVector3  angular\n";
const TIME_MSG: &str = "int32 sec\nuint32 nanosec\n";
const HEADER_MSG: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
/// Custom type: one agent's state in the flock (world frame ENU).
const AGENT_STATE_MSG: &str = "\
# One agent's state, world frame ENU.
std_msgs/Header header
uint32 agent_id
# position, m
float64[3] position
# velocity, m/s
geometry_msgs/Vector3 velocity
# distances to the neighbours this agent currently sees, m
float32[] neighbour_distances
string mode
bool is_leader
";

#[derive(Serialize)]
struct Vector3 {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Serialize)]
struct Twist {
    linear: Vector3,
    angular: Vector3,
}

#[derive(Serialize)]
struct Time {
    sec: i32,
    nanosec: u32,
}

#[derive(Serialize)]
struct Header {
    stamp: Time,
    frame_id: String,
}

#[derive(Serialize)]
struct AgentState {
    header: Header,
    agent_id: u32,
    position: [f64; 3],
    velocity: Vector3,
    neighbour_distances: Vec<f32>,
    mode: String,
    is_leader: bool,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("demo_bag"));
    let mut bag = BagWriter::create(&dir, WriterOptions::default())?;
    let twist_def = ros2msg_full_text(TWIST_MSG, &[("geometry_msgs/Vector3", VECTOR3_MSG)]);
    let state_def = ros2msg_full_text(
        AGENT_STATE_MSG,
        &[
            ("std_msgs/Header", HEADER_MSG),
            ("builtin_interfaces/Time", TIME_MSG),
            ("geometry_msgs/Vector3", VECTOR3_MSG),
        ],
    );
    let cmd = bag.add_topic(
        "/cf1/cmd_vel",
        "geometry_msgs/msg/Twist",
        &twist_def,
        TopicQos::default(),
    )?;
    let state = bag.add_topic(
        "/flock/state",
        "anseroids_demo/msg/AgentState",
        &state_def,
        TopicQos::sensor_data(),
    )?;

    let t0: u64 = 1_700_000_000_000_000_000;
    for i in 0..1000u32 {
        let t = t0 + u64::from(i) * 10_000_000; // 100 Hz
        let s = f64::from(i) * 0.01;
        let twist = Twist {
            linear: Vector3 {
                x: 1.0,
                y: 0.1 * s.sin(),
                z: 0.0,
            },
            angular: Vector3 {
                x: 0.0,
                y: 0.0,
                z: 0.05,
            },
        };
        bag.write(cmd, t, t, &encode(&twist)?)?;
        if i % 10 == 0 {
            let msg = AgentState {
                header: Header {
                    stamp: Time {
                        sec: (t / 1_000_000_000) as i32,
                        nanosec: (t % 1_000_000_000) as u32,
                    },
                    frame_id: "world".into(),
                },
                agent_id: i / 10 % 3,
                position: [s, 0.5 * s, 1.0],
                velocity: Vector3 {
                    x: 1.0,
                    y: 0.5,
                    z: 0.0,
                },
                neighbour_distances: (0..(i / 10 % 4)).map(|k| 0.5 + k as f32).collect(),
                mode: if i < 500 {
                    "forming".into()
                } else {
                    "cruise".into()
                },
                is_leader: i / 10 % 3 == 0,
            };
            bag.write(state, t + 1, t, &encode(&msg)?)?;
        }
    }
    let summary = bag.finish()?;
    println!(
        "wrote {} ({} messages)",
        summary.mcap_path.display(),
        summary.metadata.message_count
    );

    let reader = BagReader::open(&dir)?;
    for topic in reader.topics() {
        println!(
            "  {:<14} {:<32} {:>5}",
            topic.name, topic.type_name, topic.message_count
        );
    }
    Ok(())
}
