//! Guards the workspace's layout rules (README, "Where things are"):
//! - no node crate depends on another node crate, in any kind of dependency;
//! - only `ros_io` depends on ros2-client;
//! - every crate's name is its folder's name;
//! - a controller's dependency tree has neither tokio nor crazyflie-lib, even with the
//!   bridge's `crazyflie` feature on.
//!
//! A node crate is a workspace package with a binary that depends on `ros_io`, other than the
//! `anseroids` command itself (whose `node` subcommand hosts every node).

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

use serde_json::Value;

fn cargo() -> String {
    std::env::var("CARGO").unwrap_or_else(|_| "cargo".into())
}

fn metadata() -> Value {
    let out = Command::new(cargo())
        .args(["metadata", "--format-version", "1", "--no-deps"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "cargo metadata failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("cargo metadata prints JSON")
}

struct Package {
    dir: String,
    deps: Vec<String>,
    has_bin: bool,
}

fn packages() -> BTreeMap<String, Package> {
    let m = metadata();
    let mut out = BTreeMap::new();
    for p in m["packages"].as_array().expect("packages") {
        let name = p["name"].as_str().expect("name").to_string();
        let manifest = p["manifest_path"].as_str().expect("manifest_path");
        let dir = Path::new(manifest)
            .parent()
            .and_then(|d| d.file_name())
            .map(|d| d.to_string_lossy().into_owned())
            .unwrap_or_default();
        let deps = p["dependencies"]
            .as_array()
            .expect("dependencies")
            .iter()
            .filter_map(|d| d["name"].as_str().map(str::to_string))
            .collect();
        let has_bin = p["targets"].as_array().expect("targets").iter().any(|t| {
            t["kind"]
                .as_array()
                .is_some_and(|k| k.iter().any(|k| k == "bin"))
        });
        out.insert(name, Package { dir, deps, has_bin });
    }
    out
}

fn node_crates(pkgs: &BTreeMap<String, Package>) -> Vec<String> {
    pkgs.iter()
        .filter(|(n, p)| *n != "anseroids" && p.has_bin && p.deps.iter().any(|d| d == "ros_io"))
        .map(|(n, _)| n.clone())
        .collect()
}

#[test]
fn no_node_crate_depends_on_another_node_crate() {
    let pkgs = packages();
    let nodes = node_crates(&pkgs);
    for expected in ["anseroid_node", "wake_sim_node", "fleet_bridge", "recorder"] {
        assert!(
            nodes.iter().any(|n| n == expected),
            "{expected} is a node crate: {nodes:?}"
        );
    }
    let mut offences = Vec::new();
    for n in &nodes {
        for d in &pkgs[n].deps {
            if d != n && nodes.contains(d) {
                offences.push(format!("{n} → {d}"));
            }
        }
    }
    assert!(
        offences.is_empty(),
        "node crates depend on node crates: {offences:?}"
    );
}

#[test]
fn only_ros_io_depends_on_ros2_client() {
    let pkgs = packages();
    let users: Vec<&String> = pkgs
        .iter()
        .filter(|(_, p)| p.deps.iter().any(|d| d == "ros2-client" || d == "rustdds"))
        .map(|(n, _)| n)
        .collect();
    assert_eq!(users, ["ros_io"], "crates depending on ros2-client/rustdds");
}

#[test]
fn every_crate_is_named_after_its_folder() {
    let pkgs = packages();
    let odd: Vec<String> = pkgs
        .iter()
        .filter(|(n, p)| *n != "anseroids" && **n != p.dir)
        .map(|(n, p)| format!("crate {n} in folder {}", p.dir))
        .collect();
    assert!(odd.is_empty(), "{odd:?}");
}

#[test]
fn a_controller_links_neither_tokio_nor_crazyflie_lib_even_with_the_crazyflie_feature() {
    let tree = |extra: &[&str]| {
        Command::new(cargo())
            .args([
                "tree",
                "-p",
                "anseroid_node",
                "-e",
                "normal,build",
                "--prefix",
                "none",
            ])
            .args(extra)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .expect("cargo tree runs")
    };
    // `--features fleet_bridge/crazyflie` is refused when fleet_bridge is not in anseroid_node's
    // tree at all; then the tree without it is the answer.
    let out = tree(&["--features", "fleet_bridge/crazyflie"]);
    let out = if out.status.success() { out } else { tree(&[]) };
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let tree = String::from_utf8_lossy(&out.stdout);
    let bad: Vec<&str> = tree
        .lines()
        .filter(|l| l.starts_with("tokio ") || l.starts_with("crazyflie"))
        .collect();
    assert!(bad.is_empty(), "anseroid_node pulls in {bad:?}");
    assert!(
        tree.lines().any(|l| l.starts_with("model ")),
        "the tree was read: {tree}"
    );
}
