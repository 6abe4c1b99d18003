//! Guards the workspace's layout rules (README, "Where things are"):
//! - no time point crosses a crate boundary of the node graph as a bare `f64` (the
//!   `timebase` types say which clock);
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

/// The crates of the node graph (and the `anseroids` command): their time points are
/// `timebase::WallTime` / `MonoTime`. The offline crates (model, sim, paper, plots, bag) run
/// on simulation time, seconds of one run, and are not checked.
const NODE_WORLD_SOURCES: [&str; 11] = [
    "src",
    "anseroid_node/src",
    "wake_sim_node/src",
    "fleet_bridge/src",
    "mock_fleet/src",
    "crates/fleet/src",
    "crates/node_kit/src",
    "crates/ros_io/src",
    "crates/crazyswarm2/src",
    "crates/recorder/src",
    "crates/timebase/src",
];

/// Whether a parameter named `name` holds a point in time (not a duration such as
/// `timeout_s`, `duration_s` or `dt`).
fn names_a_time_point(name: &str) -> bool {
    let base = name.strip_suffix("_s").unwrap_or(name);
    matches!(
        base,
        "now" | "t" | "at" | "since" | "stamp" | "when" | "arrival" | "recv" | "sent" | "deadline"
    ) || base.ends_with("_at")
        || base.starts_with("stamp_")
}

/// The parameters of every `fn` in `text` (free functions, methods, trait methods): (function,
/// parameter name, type).
fn fn_params(text: &str) -> Vec<(String, String, String)> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find("fn ") {
        let word_start = i == 0 || !rest[..i].ends_with(|c: char| c.is_alphanumeric() || c == '_');
        rest = &rest[i + "fn ".len()..];
        if !word_start {
            continue;
        }
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        let Some(open) = rest.find('(') else { break };
        let (mut depth, mut end, mut prev) = (0usize, open, ' ');
        for (k, c) in rest[open..].char_indices() {
            let arrow = c == '>' && prev == '-';
            prev = c;
            match c {
                '(' | '<' | '[' => depth += 1,
                ')' | '>' | ']' if !arrow => {
                    depth = depth.saturating_sub(1);
                    if depth == 0 && c == ')' {
                        end = open + k;
                        break;
                    }
                }
                _ => {}
            }
        }
        let (mut depth, mut cur, mut prev) = (0usize, String::new(), ' ');
        let mut params = Vec::new();
        for c in rest[open + 1..end].chars() {
            let arrow = c == '>' && prev == '-';
            prev = c;
            match c {
                '(' | '<' | '[' => depth += 1,
                ')' | '>' | ']' if !arrow => depth = depth.saturating_sub(1),
                ',' if depth == 0 => {
                    params.push(std::mem::take(&mut cur));
                    continue;
                }
                _ => {}
            }
            cur.push(c);
        }
        params.push(cur);
        for p in params {
            if let Some((n, ty)) = p.split_once(':') {
                let n = n.trim().trim_start_matches("mut ").to_string();
                out.push((name.clone(), n, ty.trim().to_string()));
            }
        }
        rest = &rest[end..];
    }
    out
}

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn no_time_point_is_a_bare_f64_in_the_node_graphs_crates() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for d in NODE_WORLD_SOURCES {
        rust_files(&root.join(d), &mut files);
    }
    assert!(files.len() > 50, "sources found: {}", files.len());
    let mut offences = Vec::new();
    for f in files.iter().filter(|f| !f.ends_with("tests.rs")) {
        let text = std::fs::read_to_string(f).expect("source readable");
        // test code may keep its own f64 helpers; everything a caller reaches is checked
        let code = text.split("#[cfg(test)]").next().unwrap_or_default();
        for (func, name, ty) in fn_params(code) {
            if ty == "f64" && names_a_time_point(&name) {
                offences.push(format!(
                    "{}: fn {func}({name}: f64)",
                    f.strip_prefix(root).unwrap_or(f).display()
                ));
            }
        }
    }
    assert!(
        offences.is_empty(),
        "time points as bare f64 (use timebase::WallTime or MonoTime): {offences:#?}"
    );
    // the guard itself sees what it guards against
    let sample = "fn on_pose(&mut self, id: &str, stamp_s: f64, now: f64, timeout_s: f64) {}\n\
                  trait Backend { fn send(&mut self, op: &Op, at: f64) -> R; }";
    let hits: Vec<String> = fn_params(sample)
        .into_iter()
        .filter(|(_, n, t)| t == "f64" && names_a_time_point(n))
        .map(|(_, n, _)| n)
        .collect();
    assert_eq!(hits, ["stamp_s", "now", "at"]);
}
