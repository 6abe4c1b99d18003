//! The `anseroids` command as a user meets it: outputs on success, one clear line and a
//! non-zero exit on bad input.

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_anseroids"))
}

/// Runs `anseroids ARGS` and requires success, showing its stderr otherwise.
fn run_ok(args: &[&str]) -> std::process::Output {
    let st = bin().args(args).output().expect("runs");
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    st
}

/// Runs `anseroids ARGS`, requires exit code 2 (bad input) and returns its stderr.
fn run_err(args: &[&str]) -> String {
    let st = bin().args(args).output().expect("runs");
    assert_eq!(st.status.code(), Some(2), "{args:?}");
    String::from_utf8_lossy(&st.stderr).into_owned()
}

use repo_files::path as repo;

#[test]
fn sim_writes_summary_trajectory_and_plots() {
    let out = tempdir("sim");
    let st = run_ok(&[
        "sim",
        repo("config/pair.yaml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    for f in [
        "summary.json",
        "trajectory.csv",
        "tracks.png",
        "formation.png",
        "costs.png",
        "speeds.png",
        "span_profile.png",
    ] {
        let p = out.join(f);
        assert!(
            p.metadata().map(|m| m.len() > 0).unwrap_or(false),
            "{f} missing"
        );
    }
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    assert_eq!(
        csv.lines().next(),
        Some("t,agent,x,y,theta,v,omega,W,M,E,mode")
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for k in [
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
        "agents_detail",
    ] {
        assert!(summary.get(k).is_some(), "summary lacks {k}");
    }
    for k in [
        "b",
        "gamma",
        "omega_core",
        "mu",
        "sigma",
        "kappa",
        "c1",
        "c2",
        "lift",
        "v_min",
        "v_max",
        "omega_max",
        "epsilon",
        "theta_g",
        "rho",
    ] {
        assert!(summary["params"].get(k).is_some(), "params lacks {k}");
    }
    // Not a terminal: no progress bar in the output.
    assert!(!String::from_utf8_lossy(&st.stderr).contains('\r'));
}

#[test]
fn field_writes_the_grid_and_its_map() {
    let out = tempdir("field").join("field.csv");
    run_ok(&[
        "field",
        repo("config/testbed5.yaml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resolution",
        "41",
    ]);
    let csv = std::fs::read_to_string(&out).unwrap();
    assert_eq!(
        csv.lines().next(),
        Some("x,y,w,m,dw_dx,dw_dy,dm_dx,dm_dy,E")
    );
    assert_eq!(csv.lines().count(), 1 + 41 * 41);
    assert!(out.with_extension("png").exists());
}

#[test]
fn bad_config_ends_with_one_clear_message_and_nonzero_exit() {
    for (file, field) in [
        ("unknown_key.yaml", "wingspan"),
        ("wrong_type.yaml", "dt"),
        ("vmin_above_vmax.yaml", "params.v_max"),
        ("negative_b.yaml", "params.b"),
        ("missing.yaml", "cannot read"),
    ] {
        let path = repo("crates/sim/tests/data").join(file);
        let st = bin()
            .args([
                "sim",
                path.to_str().unwrap(),
                "--out",
                tempdir("bad").to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(!st.status.success(), "{file} accepted");
        let err = String::from_utf8_lossy(&st.stderr);
        let line = err
            .lines()
            .find(|l| l.starts_with("error:"))
            .unwrap_or_default();
        assert!(line.contains(file) && line.contains(field), "{file}: {err}");
    }
}

fn tempdir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!(
        "anseroids-cli-{tag}-{}-{:?}",
        std::process::id(),
        std::thread::current().id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn sweep_runs_every_seed_and_setting_and_writes_one_csv_row_each() {
    let out = tempdir("sweep").join("sweep.csv");
    let st = run_ok(&[
        "sweep",
        repo("config/pair.yaml").to_str().unwrap(),
        "--seeds",
        "1..3",
        "--set",
        "duration_s=3",
        "--set",
        "controller.rho=0,-1",
        "--out",
        out.to_str().unwrap(),
    ]);
    let csv = std::fs::read_to_string(&out).unwrap();
    assert_eq!(csv.lines().count(), 1 + 6, "{csv}");
    assert!(csv
        .lines()
        .nth(1)
        .is_some_and(|l| l.starts_with("\"duration_s=3 controller.rho=0\",1,")));
    let table = String::from_utf8_lossy(&st.stdout);
    assert!(
        table.contains("duration_s=3 controller.rho=-1: formed"),
        "{table}"
    );
}

#[test]
fn sweep_with_an_invalid_override_names_the_key_and_fails() {
    let err = run_err(&[
        "sweep",
        repo("config/pair.yaml").to_str().unwrap(),
        "--set",
        "dt=0",
    ]);
    assert!(err.contains("pair.yaml") && err.contains("dt"), "{err}");
}

#[test]
fn reproduce_without_the_scenario_files_names_the_missing_file_and_fails() {
    let out = tempdir("reproduce_bad");
    let missing = out.join("no_config");
    let err = run_err(&[
        "reproduce",
        "--config",
        missing.to_str().unwrap(),
        "--out",
        out.join("report").to_str().unwrap(),
        "--jobs",
        "1",
    ]);
    assert!(
        err.contains("no_config") && err.contains(".yaml") && err.contains("cannot read"),
        "{err}"
    );
    assert!(!out.join("report/REPORT.md").exists());
}

/// `--duration nan` used to run the controller, wake and recorder nodes forever (the event
/// loop dropped it): every node and the launcher now refuse a NaN or negative time on parse,
/// naming the argument and the reason, before any ROS set-up.
#[test]
fn every_node_refuses_a_nan_or_negative_duration_naming_it() {
    let fleet = repo("config/fleet_testbed5.yaml");
    let fleet = fleet.to_str().unwrap();
    let out = tempdir("bad-duration");
    let out = out.to_str().unwrap();
    let nodes: [&[&str]; 7] = [
        &["node", "anseroid", "--fleet", fleet, "--id", "cf1"],
        &["node", "wake-sim", "--fleet", fleet],
        &["node", "mock-fleet", "--fleet", fleet],
        &["node", "fleet-bridge", "--fleet", fleet],
        &["node", "recorder", "--fleet", fleet, "--out", out],
        &["node", "composed", "--fleet", fleet, "--wake"],
        &["launch", fleet, "--out", out],
    ];
    for node in nodes {
        for (bad, why) in [
            (&["--duration", "nan"][..], "NaN"),
            (&["--duration", "-5"], "negative"),
            (&["--duration=-5"], "negative"),
        ] {
            let args: Vec<&str> = node.iter().chain(bad).copied().collect();
            let err = run_err(&args);
            assert!(
                err.contains("--duration") && err.contains(why),
                "{args:?}: {err}"
            );
        }
    }
}
