//! Interop test peer (tests/interop/test_ros_io.py).
//!
//! Node `/cf1/ros_echo` on `ROS_DOMAIN_ID`: subscribes `/cf1/pose` (geometry_msgs/PoseStamped),
//! and for every pose received publishes
//! - `/cf1/cmd_vel` (geometry_msgs/Twist): linear = pose position (m, echoed as m/s so the
//!   test can check values), angular.z = 0.5 rad/s,
//! - `/cf1/wake` (anseroids_msgs/WakeField): agent_id "cf1", w = position.x, m = position.y,
//!   e = position.z, contributors = number of poses seen, header stamp = pose stamp.
//!
//! Services: once a pose arrived it calls `/cf1/takeoff` (crazyflie_interfaces/srv/Takeoff,
//! height = position.z, duration 2.5 s; re-sent every 200 ms until answered, then prints
//! `TAKEOFF_RESPONSE`), and it serves `/cf1/land` (crazyflie_interfaces/srv/Land, empty
//! response; prints `LAND_REQUEST height=..`).
//!
//! `ros_echo --definition` prints `anseroids_msgs/msg/WakeField`'s rosbag2 `ros2msg` schema
//! text and exits (checked against rosbags in the interop test).
//!
//! Also publishes a WakeField heartbeat every 200 ms (contributors = 0) so topics are
//! active before the first pose. Runs until killed or for `--seconds N` (default 60).
//! All topics use `qos::reliable(10)`.

use std::time::{Duration, Instant};

use msg::anseroids_msgs::msg::WakeField;
use msg::builtin_interfaces::msg::Duration as RosDuration;
use msg::crazyflie_interfaces::srv::{Land, LandResponse, Takeoff, TakeoffRequest};
use msg::geometry_msgs::msg::{PoseStamped, Twist, Vector3};
use msg::std_msgs::msg::Header;
use msg::RosMessage;
use ros_io::{qos, RosError, RosNode};

fn main() {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    if let Err(e) = run() {
        eprintln!("ros_echo: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), RosError> {
    let mut seconds = 60.0_f64;
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--seconds") {
        seconds = args
            .get(i + 1)
            .and_then(|s| s.parse().ok())
            .unwrap_or(seconds);
    }
    if args.iter().any(|a| a == "--definition") {
        print!("{}", <WakeField as RosMessage>::definition());
        return Ok(());
    }
    let mut node = RosNode::new("/cf1", "ros_echo")?;
    let q = qos::reliable(10);
    let poses = node.subscription::<PoseStamped>("pose", &q)?; // relative: /cf1/pose
    let cmd = node.publisher::<Twist>("/cf1/cmd_vel", &q)?;
    let wake = node.publisher::<WakeField>("/cf1/wake", &q)?;
    let takeoff = node.client::<Takeoff>("/cf1/takeoff")?;
    let land = node.server::<Land>("/cf1/land")?;
    // The test waits for this line before checking the graph.
    println!(
        "READY domain={} node={}",
        node.domain_id(),
        node.fully_qualified_name()
    );

    let start = Instant::now();
    let mut last_beat = Instant::now() - Duration::from_secs(1);
    let mut seen: u32 = 0;
    let mut takeoff_height: Option<f32> = None;
    let mut takeoff_answered = false;
    let mut last_takeoff = Instant::now() - Duration::from_secs(1);
    while start.elapsed().as_secs_f64() < seconds {
        for rx in poses.try_recv_all()? {
            seen += 1;
            let p = rx.message.pose.position;
            takeoff_height.get_or_insert(p.z as f32);
            tracing::info!(x = p.x, y = p.y, z = p.z, source_time = ?rx.source_time, "pose");
            cmd.publish(Twist {
                linear: Vector3 {
                    x: p.x,
                    y: p.y,
                    z: p.z,
                },
                angular: Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: 0.5,
                },
            })?;
            wake.publish(WakeField {
                header: Header {
                    stamp: rx.message.header.stamp,
                    frame_id: "world".into(),
                },
                agent_id: "cf1".into(),
                w: p.x,
                m: p.y,
                e: p.z,
                contributors: seen,
                ..Default::default()
            })?;
        }
        if let (Some(height), false) = (takeoff_height, takeoff_answered) {
            if last_takeoff.elapsed() >= Duration::from_millis(200) {
                last_takeoff = Instant::now();
                takeoff.send(TakeoffRequest {
                    group_mask: 0,
                    height,
                    duration: RosDuration::from_secs_f64(2.5),
                })?;
            }
            if takeoff.try_response()?.is_some() {
                takeoff_answered = true;
                println!("TAKEOFF_RESPONSE");
            }
        }
        while let Some((id, req)) = land.try_request()? {
            println!("LAND_REQUEST height={}", req.height);
            land.respond(id, LandResponse::default())?;
        }
        if last_beat.elapsed() >= Duration::from_millis(200) {
            last_beat = Instant::now();
            wake.publish(WakeField {
                header: Header {
                    stamp: node.now(),
                    frame_id: "world".into(),
                },
                agent_id: "cf1".into(),
                ..Default::default()
            })?;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}
