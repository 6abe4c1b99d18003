//! End-to-end: `anseroids launch config/fleet_testbed5.yaml` flies the whole ROS 2 graph
//! (recorder, mock fleet, wake, 5 controllers, bridge) on its own ROS_DOMAIN_ID, and the
//! bag, summary.json and the `rosbags` check agree. Needs `scripts/ros-env.sh` (rosbags venv);
//! set ANSEROIDS_SKIP_ROSBAGS=1 to skip only that part. About 45 s wall on 2 cores.

use std::io::Read;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const EXE: &str = env!("CARGO_BIN_EXE_anseroids");
/// The suite's per-drone topics a flight fills (testbed5 streams full-state setpoints; the
/// recorder also subscribes `cmd_velocity_world`, empty here).
const SUITE: [&str; 6] = [
    "pose",
    "wake",
    "cmd_vel",
    "controller_status",
    "cmd_full_state",
    "health",
];
const DRONES: [&str; 5] = ["cf1", "cf2", "cf3", "cf4", "cf5"];
/// What every flight's summary.json holds (the simulator's fields).
const SUMMARY_FIELDS: [&str; 12] = [
    "scenario",
    "agents",
    "duration_s",
    "dt",
    "params",
    "final_shape",
    "emergence_time_s",
    "relaxed_fraction",
    "min_separation_m",
    "flock_speed_final",
    "followers_in_upwash",
    "agents_detail",
];
/// Formation flight time, s (the V forms in ~5 s and must hold to the end).
const FORMATION_S: f64 = 30.0;

/// One flight at a time: two 9-process graphs on a 2-core machine starve each other's
/// 100 Hz loops and discovery.
static ONE_FLIGHT: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn one_flight() -> std::sync::MutexGuard<'static, ()> {
    ONE_FLIGHT.lock().unwrap_or_else(|e| e.into_inner())
}

/// The last lines of the bridge's and the mock fleet's logs, for failure messages.
fn log_tails(out: &Path) -> String {
    let mut s = String::new();
    for name in ["fleet_bridge.log", "mock_fleet.log", "recorder.log"] {
        if let Ok(text) = std::fs::read_to_string(out.join("logs").join(name)) {
            let lines: Vec<&str> = text.lines().collect();
            s.push_str(&format!(
                "--- {name} (last 15 lines)\n{}\n",
                lines[lines.len().saturating_sub(15)..].join("\n")
            ));
        }
    }
    s
}

use repo_files::root as repo;

/// Own domain per run so parallel runs and other tests do not cross-talk.
fn domain_id() -> u16 {
    std::env::var("ANSEROIDS_TEST_DOMAIN_ID")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(120 + (std::process::id() % 80) as u16)
}

/// Starts `anseroids launch FLEET ARGS --out OUT` from the repository root, with its output
/// piped and `envs` set (RUST_LOG cleared so the logs are the default ones).
fn launch_child(fleet: &Path, args: &[&str], out: &Path, envs: &[(&str, &Path)]) -> Child {
    Command::new(EXE)
        .arg("launch")
        .arg(fleet)
        .args(args)
        .arg("--out")
        .arg(out)
        .current_dir(repo())
        .env_remove("RUST_LOG")
        .envs(envs.iter().copied())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn anseroids launch")
}

/// The launcher's own lines of its stderr (the nodes' lines carry their own prefixes).
fn launcher_lines(stderr: &str) -> Vec<&str> {
    stderr
        .lines()
        .filter(|l| l.starts_with("[launch]"))
        .collect()
}

/// Waits for `child` at most `timeout`, killing it (and failing) past that.
fn wait_bounded(mut child: Child, timeout: Duration) -> (std::process::ExitStatus, String, String) {
    let mut out = child.stdout.take().unwrap();
    let mut err = child.stderr.take().unwrap();
    let to = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = out.read_to_string(&mut s);
        s
    });
    let te = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = err.read_to_string(&mut s);
        s
    });
    let end = Instant::now() + timeout;
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > end {
            // SIGINT first so the launcher stops its children, then kill.
            unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
            std::thread::sleep(Duration::from_secs(20));
            let _ = child.kill();
            let _ = child.wait();
            panic!("launch did not finish within {timeout:?}");
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    (status, to.join().unwrap(), te.join().unwrap())
}

#[test]
fn launch_testbed5_records_every_topic_writes_the_summary_and_flies_a_v() {
    let _flight = one_flight();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let t0 = Instant::now();
    let (duration, domain) = (FORMATION_S.to_string(), domain_id().to_string());
    let child = launch_child(
        &repo().join("config/fleet_testbed5.yaml"),
        &["--duration", &duration, "--domain-id", &domain],
        &out,
        &[],
    );
    let (status, stdout, stderr) = wait_bounded(child, Duration::from_secs(150));
    let launch_lines = launcher_lines(&stderr);
    eprintln!(
        "launch took {:.1} s\n{}",
        t0.elapsed().as_secs_f64(),
        launch_lines.join("\n")
    );
    assert!(
        status.success(),
        "launch exited {status}\n{}\n{}",
        launch_lines.join("\n"),
        log_tails(&out)
    );
    assert!(
        !stderr.contains("exited unexpectedly"),
        "a node died during the run:\n{}",
        launch_lines.join("\n")
    );
    // Child output is prefixed and also logged per node.
    assert!(
        stderr.contains("[cf3/anseroid] "),
        "no prefixed controller output"
    );
    for log in [
        "recorder.log",
        "fleet_bridge.log",
        "wake_sim.log",
        "mock_fleet.log",
        "cf1/anseroid.log",
    ] {
        assert!(out.join("logs").join(log).is_file(), "missing logs/{log}");
    }

    // The bag: metadata.yaml and every topic of every drone with messages.
    let bag_dir = out.join("bag");
    assert!(bag_dir.join("metadata.yaml").is_file(), "no metadata.yaml");
    let bag = bag::BagReader::open(&bag_dir).unwrap();
    let mut topics = Vec::new();
    for d in DRONES {
        for s in SUITE {
            let t = format!("/{d}/{s}");
            let n = bag.topic_message_count(&t).unwrap_or(0);
            assert!(n > 0, "{t}: {n} messages");
            topics.push(t);
        }
    }
    // The moving frame's state is in the bag (a bag turns back into model poses by itself).
    let frames = bag
        .topic_message_count(fleet::MODEL_FRAME_TOPIC)
        .unwrap_or(0);
    assert!(
        frames as f64 > 0.8 * 100.0 * FORMATION_S,
        "only {frames} model frame messages"
    );
    // Poses at ~100 Hz over at least the formation time.
    let poses = bag.topic_message_count("/cf1/pose").unwrap();
    assert!(
        poses as f64 > 0.8 * 100.0 * FORMATION_S,
        "only {poses} poses of cf1"
    );

    // summary.json with the simulator's fields.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for field in SUMMARY_FIELDS {
        assert!(
            summary.get(field).is_some(),
            "summary.json lacks {field}: {summary}"
        );
    }
    assert_eq!(summary["agents"], 5);
    let dur = summary["duration_s"].as_f64().unwrap();
    assert!(
        dur > 0.8 * FORMATION_S && dur < FORMATION_S + 5.0,
        "formation window {dur} s"
    );
    // Whatever shape the flight takes, the bridge's separation guard (lab.separation_m 0.3 m)
    // keeps the drones apart: without it a fragmented flight came within 6.6 cm.
    assert!(
        summary["min_separation_m"].as_f64().unwrap() > 0.2,
        "{summary}"
    );
    // The whole formation inside the lab's 4 m net, from every drone's recorded lab pose,
    // while the model frame carried the flock on (30 s at ~0.42 m/s).
    let lab = &summary["lab"];
    assert_eq!(lab["frame"], "moving", "{lab}");
    assert_eq!(lab["inside_arena"], true, "a drone left the arena: {lab}");
    for k in 0..2 {
        let (lo, hi) = (
            lab["used_m"]["min"][k].as_f64().unwrap(),
            lab["used_m"]["max"][k].as_f64().unwrap(),
        );
        assert!(-2.0 <= lo && hi <= 2.0, "axis {k}: {lo}..{hi} m: {lab}");
    }
    let travelled = lab["frame_travelled_m"].as_f64().unwrap();
    assert!(travelled > 0.6 * 0.42 * FORMATION_S, "{lab}");
    assert!(out.join("lab_tracks.png").is_file(), "no lab_tracks.png");
    assert!(out.join("trajectory.csv").is_file());
    assert!(
        std::fs::read_dir(&out)
            .unwrap()
            .flatten()
            .any(|e| e.path().extension().is_some_and(|x| x == "png")),
        "no plots"
    );
    assert!(
        stdout.contains("\"final_shape\""),
        "no headline printed:\n{stdout}"
    );

    // The paper's result through the graph, in one flight: a V (or echelon) from the line
    // within 5 s, the controllers' separation rows keeping every pair 0.3 m apart so that the
    // bridge's guard never acts (docs/robustness.md, "Through the graph").
    let shape = summary["final_shape"].as_str().unwrap_or("?");
    assert!(
        shape == "V" || shape == "echelon",
        "no V or echelon: {summary}"
    );
    let formed_s = summary["emergence_time_s"]
        .as_f64()
        .unwrap_or(f64::INFINITY);
    assert!(formed_s <= 5.0, "the V formed at {formed_s} s: {summary}");
    assert_guard_idle(&summary);

    // Independent reader: every topic present, counts = metadata, every message decodes.
    if std::env::var_os("ANSEROIDS_SKIP_ROSBAGS").is_some() {
        eprintln!("ANSEROIDS_SKIP_ROSBAGS set: rosbags check skipped");
        return;
    }
    // check_bag.py needs only rosbags (+ ruamel) from the venv: use it as is when it has them,
    // else let scripts/ros-env.sh create it.
    let mut script = String::from(
        "py=.venv-ros/bin/python; \"$py\" -c 'import rosbags, ruamel.yaml' 2>/dev/null \
         || scripts/ros-env.sh >&2 || exit 3; \
         exec \"$py\" crates/bag/tests/interop/check_bag.py \"$0\"",
    );
    for t in &topics {
        script.push_str(&format!(" --expect-topic {t}"));
    }
    let o = Command::new("bash")
        .args(["-c", &script])
        .arg(&bag_dir)
        .current_dir(repo())
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "rosbags check failed:\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("OK "));
}

#[test]
fn launch_rejects_a_malformed_fleet_file_naming_file_and_field() {
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo().join("config/fleet_testbed5.yaml"))
        .unwrap()
        .replace("rate_hz: 100", "rate_hz: -5");
    let bad = tmp.path().join("bad_fleet.yaml");
    std::fs::write(&bad, text).unwrap();
    let o = Command::new(EXE)
        .arg("launch")
        .arg(&bad)
        .args(["--duration", "1", "--out"])
        .arg(tmp.path().join("out"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "accepted a negative rate");
    assert!(
        err.contains("bad_fleet.yaml") && err.contains("rate_hz"),
        "unclear error: {err}"
    );
    assert!(
        !tmp.path().join("out").join("bag").exists(),
        "started nodes anyway"
    );
}

/// Issue 4's "one change": the same fleet file with `backend: crazyswarm2` flies through a
/// crazyswarm2 server. The mock fleet node *is* a crazyswarm2 server stand-in (same topics and
/// services), started here by hand as a lab would start crazyswarm2; the launcher then starts
/// no mock of its own.
#[test]
fn the_crazyswarm2_backend_flies_the_same_graph_against_a_crazyswarm2_server() {
    let _flight = one_flight();
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo().join("config/fleet_testbed5.yaml"))
        .unwrap()
        .replace("backend: mock", "backend: crazyswarm2");
    let fleet = tmp.path().join("fleet_cs2.yaml");
    std::fs::write(&fleet, text).unwrap();
    let domain = (domain_id() + 1).to_string();
    let mut server = Command::new(EXE)
        .args(["node", "mock-fleet", "--fleet"])
        .arg(&fleet)
        .env("ROS_DOMAIN_ID", &domain)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let out = tmp.path().join("run");
    let child = launch_child(
        &fleet,
        &["--duration", "8", "--no-plots", "--domain-id", &domain],
        &out,
        &[],
    );
    let (status, _stdout, stderr) = wait_bounded(child, Duration::from_secs(120));
    unsafe { libc::kill(server.id() as i32, libc::SIGINT) };
    let _ = server.wait();
    let launch_lines = launcher_lines(&stderr);
    assert!(
        status.success(),
        "launch exited {status}\n{}\n{}",
        launch_lines.join("\n"),
        log_tails(&out)
    );
    assert!(
        !out.join("logs").join("mock_fleet.log").exists(),
        "the launcher started its own mock"
    );
    let bag = bag::BagReader::open(&out.join("bag")).unwrap();
    for d in DRONES {
        for s in ["pose", "cmd_vel", "cmd_full_state", "health"] {
            let t = format!("/{d}/{s}");
            assert!(
                bag.topic_message_count(&t).unwrap_or(0) > 0,
                "{t}: no messages"
            );
        }
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["agents"], 5, "{summary}");
}

/// A bridge whose start-up hangs in the middleware (injected here; seen in CI inside RustDDS
/// endpoint creation) is ended by its watchdog before it commands anything, and the launcher
/// starts it again: the flight still happens and the stalled attempt's log is kept.
#[test]
fn a_bridge_stalled_at_startup_is_restarted_and_the_fleet_flies() {
    let _flight = one_flight();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let flag = tmp.path().join("stalled-once");
    let domain = (domain_id() + 2).to_string();
    let child = launch_child(
        &repo().join("config/fleet_testbed5.yaml"),
        &["--duration", "4", "--no-plots", "--domain-id", &domain],
        &out,
        &[("ANSEROIDS_FAULT_STALL_STARTUP_ONCE", &flag)],
    );
    let (status, _stdout, stderr) = wait_bounded(child, Duration::from_secs(150));
    assert!(flag.exists(), "the fault was not injected");
    assert!(
        stderr.contains("fleet_bridge stalled while creating its endpoints"),
        "no restart reported:\n{stderr}"
    );
    assert!(
        status.success(),
        "launch exited {status}\n{stderr}\n{}",
        log_tails(&out)
    );
    let kept = out.join("logs/fleet_bridge.stalled-1.log");
    let text = std::fs::read_to_string(&kept).unwrap_or_default();
    assert!(
        text.contains("start-up made no progress"),
        "the stalled attempt's log ({}) lacks the watchdog's line: {text}",
        kept.display()
    );
}

/// `anseroids launch FLEET --duration S --no-plots` (FLEET relative to the repo) on `domain`
/// into `out`, which must succeed within 150 s (S + 100 s for longer flights).
fn fly_ok(fleet: &str, duration_s: u32, domain: u16, out: &Path) {
    fly_ok_with(fleet, duration_s, domain, out, &[]);
}

/// [`fly_ok`] with further launch arguments.
fn fly_ok_with(fleet: &str, duration_s: u32, domain: u16, out: &Path, extra: &[&str]) {
    let (duration, domain) = (duration_s.to_string(), domain.to_string());
    let mut args = vec![
        "--duration",
        &duration,
        "--no-plots",
        "--domain-id",
        &domain,
    ];
    args.extend_from_slice(extra);
    let child = launch_child(&repo().join(fleet), &args, out, &[]);
    let bound = Duration::from_secs(150.max(u64::from(duration_s) + 100));
    let (status, _stdout, stderr) = wait_bounded(child, bound);
    assert!(
        status.success(),
        "launch exited {status}\n{}\n{}",
        launcher_lines(&stderr).join("\n"),
        log_tails(out)
    );
}

/// Flies `fleet` once (20 s, `extra` launch arguments) on `domain`, runs `check` on the
/// flight's output folder and requires a V, every pair 0.3 m apart and the guard idle.
fn v_in_one_flight(fleet: &str, domain: u16, extra: &[&str], check: impl Fn(&Path)) {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    fly_ok_with(fleet, 20, domain, &out, extra);
    check(&out);
    let summary = read_summary(&out);
    assert_eq!(
        summary["final_shape"], "V",
        "{fleet} {extra:?}: {summary:#}"
    );
    assert_guard_idle(&summary);
}

/// The flight's summary.json.
fn read_summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// The controllers keep every pair at least 0.3 m apart by themselves (their separation rows,
/// 0.35 m): the bridge's separation guard, the last line of defence, never had to act.
fn assert_guard_idle(summary: &serde_json::Value) {
    let closest = summary["min_separation_m"].as_f64().unwrap();
    assert!(
        closest >= 0.3,
        "two drones came {closest} m close: {summary}"
    );
    let guard = &summary["separation_guard_reports"];
    assert!(
        guard.as_object().is_some_and(|g| g.is_empty()),
        "the bridge's separation guard acted: {guard}"
    );
}

/// The paper's convergence claim through the whole graph: five mock drones started in a rough
/// V (config/fleet_v5_approx.yaml, the offline config/v5_approx.yaml's start) still fly a V at
/// the end, every follower seated in its leader's upwash near (−μ, ±2b), saving energy.
#[test]
fn the_graph_flies_an_approximate_v_into_wake_seats() {
    let _flight = one_flight();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    fly_ok("config/fleet_v5_approx.yaml", 20, domain_id() + 3, &out);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["final_shape"], "V", "{summary:#}");
    let agents = summary["agents_detail"].as_array().unwrap();
    let followers: Vec<_> = agents.iter().filter(|a| !a["leader"].is_null()).collect();
    assert_eq!(
        followers.len(),
        4,
        "every drone but the front one follows: {summary:#}"
    );
    for a in followers {
        let (x, y) = (
            a["offset_x_over_mu"].as_f64().unwrap(),
            a["offset_y_over_b"].as_f64().unwrap().abs(),
        );
        let saving = a["energy_saving_pct"].as_f64().unwrap();
        assert!((-1.6..=-0.6).contains(&x), "{}: x/μ = {x}", a["id"]);
        assert!((1.3..=2.6).contains(&y), "{}: |y/b| = {y}", a["id"]);
        assert!(
            a["final_W"].as_f64().unwrap() > 0.0 && (1.0..=20.0).contains(&saving),
            "{}: W {} saving {saving} %",
            a["id"],
            a["final_W"]
        );
    }
}

/// The firmware-like mock (config/fleet_firmware.yaml: each drone tracks what its lab-file
/// controller tracks, second-order response with overshoot, services only once its link is
/// up, the server's parameters read before take-off) flown with full-state setpoints forms the
/// same V.
#[test]
fn the_graph_flies_a_v_against_the_firmware_like_mock_with_full_state_setpoints() {
    let _flight = one_flight();
    v_in_one_flight("config/fleet_firmware.yaml", domain_id() + 4, &[], |out| {
        let bridge = std::fs::read_to_string(out.join("logs/fleet_bridge.log")).unwrap();
        assert!(
            bridge.contains("stabilizer.controller PID (1) (crazyswarm2 parameter)"),
            "the bridge read every drone's controller from the server"
        );
        let bag = bag::BagReader::open(&out.join("bag")).unwrap();
        assert!(bag.topic_message_count("/cf3/cmd_full_state").unwrap_or(0) > 1000);
        assert_eq!(
            bag.topic_message_count("/cf3/cmd_velocity_world")
                .unwrap_or(0),
            0
        );
    });
}

/// `--processes per_host_with_bridge`: the wake node, the five controllers and the bridge in
/// one process on one DDS participant (the recorder and the mock fleet on their own), the
/// poses read once for the process (its pose view), with the same node names, the same topics
/// in the bag and the same V.
#[test]
fn the_composed_graph_keeps_node_names_and_topics_and_flies_the_v() {
    let _flight = one_flight();
    let extra = ["--processes", "per_host_with_bridge"];
    v_in_one_flight(
        "config/fleet_testbed5.yaml",
        domain_id() + 6,
        &extra,
        |out| {
            let logs = out.join("logs");
            for per_node in ["wake_sim.log", "fleet_bridge.log", "cf1/anseroid.log"] {
                assert!(!logs.join(per_node).exists(), "{per_node}: no such process");
            }
            let host = std::fs::read_to_string(logs.join("host.log")).unwrap();
            assert!(host.contains("READY composed nodes=7"), "{host}");
            for node in [
                "/wake_sim",
                "/fleet_bridge",
                "/cf1/anseroid",
                "/cf5/anseroid",
            ] {
                assert!(
                    host.contains(&format!("ROS node started node={node} ")),
                    "{node} is its own ROS node in the composed process"
                );
            }
            assert!(
                host.contains("ROS node started node=/_pose_view "),
                "the process's pose view is a hidden node of its own"
            );
            assert_eq!(
                host.matches("ROS node started").count(),
                8,
                "seven nodes and the hidden pose view, no more (one participant, not one per node)"
            );
            assert_eq!(
                host.matches("pose view: this process subscribes to the poses once")
                    .count(),
                1,
                "one pose view for the process"
            );
            // the same bag as per node: every topic of every drone, the model frame
            let bag = bag::BagReader::open(&out.join("bag")).unwrap();
            for d in DRONES {
                for t in SUITE {
                    assert!(
                        bag.topic_message_count(&format!("/{d}/{t}")).unwrap_or(0) > 0,
                        "/{d}/{t} recorded"
                    );
                }
                for t in [
                    "pose",
                    "wake",
                    "cmd_vel",
                    "controller_status",
                    "cmd_full_state",
                ] {
                    assert!(
                        bag.topic_message_count(&format!("/{d}/{t}")).unwrap_or(0) > 500,
                        "/{d}/{t} recorded at the fleet rate"
                    );
                }
            }
            assert!(
                bag.topic_message_count(fleet::MODEL_FRAME_TOPIC)
                    .unwrap_or(0)
                    > 500
            );
            // and the same summary
            let summary: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                    .unwrap();
            for field in SUMMARY_FIELDS {
                assert!(summary.get(field).is_some(), "summary.json lacks {field}");
            }
            assert_eq!(summary["agents"], 5);
            assert!(
                summary["min_separation_m"].as_f64().unwrap() > 0.2,
                "{summary}"
            );
            assert_eq!(summary["lab"]["inside_arena"], true, "{summary}");
        },
    );
}

/// The peel-off leader switch through the node graph (config/fleet_leader_switch.yaml: the
/// controllers apply `controller.leader_switch`, 50 s at the front): in one 100 s flight the
/// front drone of the V leaves it, another takes the front, and the flock ends as a V with
/// the drones apart.
#[test]
fn the_graph_hands_over_the_front_with_the_peel_off_rule_and_ends_in_a_v() {
    let _flight = one_flight();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    fly_ok_with(
        "config/fleet_leader_switch.yaml",
        100,
        domain_id() + 7,
        &out,
        &[],
    );
    let logs: String = DRONES
        .iter()
        .map(|d| std::fs::read_to_string(out.join(format!("logs/{d}/anseroid.log"))).unwrap())
        .collect();
    let left = logs.matches("leader switch: leaving the front").count();
    // The front drone (largest x of the model plane) at each whole second.
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let mut front: std::collections::BTreeMap<i64, (f64, String)> = Default::default();
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let (t, x): (f64, f64) = (f[0].parse().unwrap(), f[2].parse().unwrap());
        if (t - t.round()).abs() < 0.006 {
            let e = front
                .entry(t.round() as i64)
                .or_insert((f64::MIN, String::new()));
            if x > e.0 {
                *e = (x, f[1].to_string());
            }
        }
    }
    let at = |s: i64| front.get(&s).map(|(_, id)| id.clone()).unwrap_or_default();
    let summary = read_summary(&out);
    assert!(left >= 1, "nobody left the front: {summary}");
    assert_ne!(at(30), at(98), "the front never changed: {summary}");
    assert_eq!(summary["final_shape"], "V", "{summary:#}");
    assert_eq!(summary["verdict"], "ok", "{summary:#}");
    // this file flies the former controller (no separation rows): the drones apart, guard or not
    let closest = summary["min_separation_m"].as_f64().unwrap();
    assert!(
        closest > 0.3,
        "two drones came {closest} m close: {summary}"
    );
}

/// Eight drones from a 2 x 4 take-off grid on the floor (config/fleet_grid8.yaml), a size and
/// a start no setting was tuned for, fly the one controller through the graph: one flight
/// ends in a V or echelon with every drone but the front one seated in a leader's upwash and
/// saving energy, and the drones apart without the bridge's guard.
#[test]
fn eight_drones_from_a_floor_grid_fly_one_v_with_every_follower_seated() {
    let _flight = one_flight();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    fly_ok("config/fleet_grid8.yaml", 40, domain_id() + 9, &out);
    let summary = read_summary(&out);
    let shape = summary["final_shape"].as_str().unwrap_or("?");
    assert!(shape == "V" || shape == "echelon", "{summary:#}");
    assert_eq!(summary["followers_in_upwash"], 7, "{summary:#}");
    let agents = summary["agents_detail"].as_array().unwrap();
    let followers: Vec<_> = agents.iter().filter(|a| !a["leader"].is_null()).collect();
    assert_eq!(followers.len(), 7, "one front drone: {summary:#}");
    for a in followers {
        let saving = a["energy_saving_pct"].as_f64().unwrap();
        assert!(
            (5.0..=25.0).contains(&saving),
            "{}: saving {saving} %",
            a["id"]
        );
    }
    assert_guard_idle(&summary);
}

/// The pid of the child of `parent` whose command line holds every one of `needles`.
fn child_pid(parent: u32, needles: &[&str]) -> Option<i32> {
    for e in std::fs::read_dir("/proc").ok()?.flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<i32>() else {
            continue;
        };
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
        let ppid = stat
            .rfind(')')
            .and_then(|i| stat[i + 2..].split_whitespace().nth(1))
            .and_then(|p| p.parse::<u32>().ok());
        if ppid != Some(parent) {
            continue;
        }
        let cmd = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
        let cmd = String::from_utf8_lossy(&cmd).replace('\0', " ");
        if needles.iter().all(|n| cmd.contains(n)) {
            return Some(pid);
        }
    }
    None
}

#[test]
fn a_controller_killed_in_flight_is_respawned_takes_its_drone_back_and_the_v_reforms() {
    let _one = one_flight();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let domain = (domain_id() + 10).to_string();
    // testbed5 with respawn on (fleet.respawn, off by default)
    let text = std::fs::read_to_string(repo().join("config/fleet_testbed5.yaml")).unwrap();
    let text = text.replacen("\nfleet:\n", "\nfleet:\n  respawn: {tries: 3}\n", 1);
    assert!(text.contains("respawn: {tries: 3}"));
    let fleet = tmp.path().join("fleet_testbed5_respawn.yaml");
    std::fs::write(&fleet, text).unwrap();
    let args = ["--duration", "30", "--no-plots", "--domain-id", &domain];
    let child = launch_child(&fleet, &args, &out, &[]);
    let launcher = child.id();
    let bridge_log = out.join("logs/fleet_bridge.log");
    let end = Instant::now() + Duration::from_secs(90);
    while !std::fs::read_to_string(&bridge_log)
        .unwrap_or_default()
        .contains("every drone up: formation flight")
    {
        assert!(
            Instant::now() < end,
            "no formation flight\n{}",
            log_tails(&out)
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    // into the V, then the follower cf5's controller dies without a word
    std::thread::sleep(Duration::from_secs(8));
    let pid = child_pid(launcher, &["anseroid", "--id cf5"]).expect("cf5's controller");
    unsafe { libc::kill(pid, libc::SIGKILL) };
    let (status, _stdout, stderr) = wait_bounded(child, Duration::from_secs(150));
    let lines = launcher_lines(&stderr).join("\n");
    assert!(
        status.success(),
        "launch exited {status}\n{lines}\n{}",
        log_tails(&out)
    );
    assert!(lines.contains("cf5/anseroid died in flight"), "{lines}");
    let s = read_summary(&out);
    let r = s["respawns"].as_array().expect("respawns");
    assert_eq!(r.len(), 1, "{s:#}");
    assert_eq!(r[0]["node"], "cf5/anseroid");
    let died = r[0]["died_s"].as_f64().unwrap();
    let back = r[0]["back_s"].as_f64().expect("READY again");
    let commands = r[0]["commands_s"].as_f64().expect("commands again");
    let v_again = r[0]["v_again_s"].as_f64().expect("a V again");
    let hold = 5.0; // lab.command_hold_s, the default
    assert!(died < back && back <= commands, "{r:?}");
    assert!(
        commands - died < hold,
        "commands again within the hold: {r:?}"
    );
    assert!(v_again >= commands, "{r:?}");
    eprintln!(
        "respawn figures: commands again {:.2} s after the death, READY {:.2} s, V again {:.2} s",
        commands - died,
        back - died,
        v_again - died
    );
    assert!(
        s["faults"]["left"].get("cf5").is_none(),
        "cf5 never landed: {s:#}"
    );
    assert_eq!(
        s["faults"]["bridge"]["cf5"]["intruder_commands"]
            .as_u64()
            .unwrap_or(0),
        0
    );
    assert_eq!(s["final_shape"], "V", "{s:#}");
    assert_eq!(s["verdict"], "faults", "a respawn is a fault handled");
}
