//! `anseroids node composed`: several nodes of the suite in one process, as a ROS 2 component
//! container holds them: one DDS participant (`ros_io::share_one_participant`), and each node
//! still its own ROS node (name, topics, parameters, spinner) on its own thread, so a slow node
//! does not stall the others.
//!
//! A node that ends with an error is reported with its name and the others fly on, as when one
//! of the per-node processes dies. A node that panics is reported with its name and stops the
//! whole process: the others see the stop flag (a composed bridge lands its drones) and the
//! process exits with [`EXIT_NODE_PANICKED`]. With the bridge inside, its exit code is the
//! process's, and its end stops the rest.

use node_kit::args::CommonArgs;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use anyhow::Context as _;

/// Exit code of a composed process one of whose nodes panicked (Rust's own panic code).
pub const EXIT_NODE_PANICKED: u8 = 101;

/// How long the other nodes get to stop after a panic or the bridge's end (the bridge's own
/// landing deadline is 10 s).
const STOP_GRACE: Duration = Duration::from_secs(15);

/// Command line of `anseroids node composed`.
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct ComposedArgs {
    /// `--fleet`, `--duration` (with the bridge: its formation flight time; without it: stop
    /// after this long), `--log-prefix`.
    #[command(flatten)]
    pub common: CommonArgs,
    /// Drones whose controllers this process runs (comma separated), e.g. cf1,cf2.
    #[arg(long, value_delimiter = ',')]
    pub controllers: Vec<String>,
    /// Also run the wake simulation node.
    #[arg(long)]
    pub wake: bool,
    /// Also run the bridge (its exit code becomes the process's).
    #[arg(long)]
    pub bridge: bool,
}

impl ComposedArgs {
    /// These arguments as a child process gets them (after `node composed`).
    pub fn to_argv(&self) -> Vec<String> {
        let mut a = self.common.to_argv();
        if self.wake {
            a.push("--wake".into());
        }
        if !self.controllers.is_empty() {
            a.extend(["--controllers".into(), self.controllers.join(",")]);
        }
        if self.bridge {
            a.push("--bridge".into());
        }
        a
    }
}

/// The arguments of `anseroids node composed` (after `node composed`): the wake node, the
/// given controllers, and with `bridge_duration_s` the bridge flying that long (s).
pub fn composed_argv(
    fleet: &str,
    controllers: &[String],
    bridge_duration_s: Option<f64>,
) -> Vec<String> {
    ComposedArgs {
        common: CommonArgs::new(fleet)
            .with_duration(bridge_duration_s.map(std::time::Duration::from_secs_f64)),
        controllers: controllers.to_vec(),
        wake: true,
        bridge: bridge_duration_s.is_some(),
    }
    .to_argv()
}

/// How one member node ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MemberEnd {
    /// Its run returned this exit code (0: a normal end).
    Exited(u8),
    /// It panicked, with this message.
    Panicked(String),
}

/// One node of a composed process: its display name (e.g. `cf1/anseroid`) and its run, which
/// returns the exit code its own process would have.
pub struct Member {
    pub name: String,
    /// Its end decides the process's (the bridge).
    pub primary: bool,
    pub run: Box<dyn FnOnce() -> u8 + Send>,
}

/// What [`run_members`] saw.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Outcome {
    /// Every member that ended, in the order they ended.
    pub ends: Vec<(String, MemberEnd)>,
    /// The process's exit code.
    pub code: u8,
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(a non-string panic payload)".into())
}

/// Runs every member on its own thread until they end: a panic, or the primary's end, raises
/// `stop` for the others, which get `STOP_GRACE` to finish. Without a primary the code is 0
/// when every member exited 0, else 1; a panic makes it [`EXIT_NODE_PANICKED`].
pub fn run_members(members: Vec<Member>, stop: &AtomicBool) -> anyhow::Result<Outcome> {
    let (tx, rx) = mpsc::channel::<(String, bool, MemberEnd)>();
    let total = members.len();
    for m in members {
        let tx = tx.clone();
        let (name, primary) = (m.name.clone(), m.primary);
        let run = m.run;
        std::thread::Builder::new()
            .name(name.clone())
            .spawn(move || {
                let end = match std::panic::catch_unwind(std::panic::AssertUnwindSafe(run)) {
                    Ok(code) => MemberEnd::Exited(code),
                    Err(p) => MemberEnd::Panicked(panic_message(p.as_ref())),
                };
                let _ = tx.send((name, primary, end));
            })
            .with_context(|| format!("starting the thread of {}", m.name))?;
    }
    drop(tx);
    let mut ends = Vec::new();
    let (mut code, mut primary_code, mut panicked) = (0u8, None, false);
    let mut stop_since: Option<Instant> = None;
    while ends.len() < total {
        let wait = match stop_since {
            Some(t) => match STOP_GRACE.checked_sub(t.elapsed()) {
                Some(left) => left,
                None => break,
            },
            None => Duration::from_millis(200),
        };
        let (name, primary, end) = match rx.recv_timeout(wait) {
            Ok(e) => e,
            Err(mpsc::RecvTimeoutError::Timeout) => {
                if stop_since.is_none() && stop.load(Ordering::SeqCst) {
                    stop_since = Some(Instant::now());
                }
                continue;
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        };
        match &end {
            MemberEnd::Panicked(msg) => {
                tracing::error!(node = %name, panic = %msg, "node panicked: stopping this process");
                panicked = true;
            }
            MemberEnd::Exited(0) => tracing::info!(node = %name, "node ended"),
            MemberEnd::Exited(c) => {
                tracing::error!(node = %name, exit_code = c, "node ended with an error");
                code = 1;
            }
        }
        if primary {
            if let MemberEnd::Exited(c) = end {
                primary_code = Some(c);
            }
        }
        let stops_all = primary || matches!(end, MemberEnd::Panicked(_));
        ends.push((name, end));
        if stops_all && stop_since.is_none() {
            stop.store(true, Ordering::SeqCst);
            stop_since = Some(Instant::now());
        }
    }
    if ends.len() < total {
        let ended: Vec<&str> = ends.iter().map(|(n, _)| n.as_str()).collect();
        tracing::error!(
            ended = ?ended,
            "{} node(s) still running {:.0} s after the stop; exiting without them",
            total - ends.len(),
            STOP_GRACE.as_secs_f64()
        );
    }
    let code = if panicked {
        EXIT_NODE_PANICKED
    } else {
        primary_code.unwrap_or(code)
    };
    Ok(Outcome { ends, code })
}

fn exit_u8(code: i32) -> u8 {
    u8::try_from(code).unwrap_or(1)
}

/// A member whose run ends like a node binary's `main`: 0, or 1 with the error logged under
/// its name.
fn node_member(name: String, run: impl FnOnce() -> anyhow::Result<()> + Send + 'static) -> Member {
    let tag = name.clone();
    Member {
        name,
        primary: false,
        run: Box::new(move || match run() {
            Ok(()) => 0,
            Err(e) => {
                tracing::error!("{tag}: {e:#}");
                1
            }
        }),
    }
}

/// The members `args` asks for, each with the arguments its own process gets.
fn members(args: &ComposedArgs) -> anyhow::Result<Vec<Member>> {
    // with the bridge, only the bridge takes the duration (its formation time; its end stops
    // the rest)
    let common = |prefix: &str, timed: bool| {
        CommonArgs::new(args.common.fleet.clone())
            .with_duration(args.common.duration.filter(|_| timed))
            .with_log_prefix(prefix)
    };
    let mut out = Vec::new();
    if args.wake {
        let a = wake_sim_node::NodeArgs::new(common("wake_sim", !args.bridge));
        out.push(node_member("wake_sim".into(), move || {
            wake_sim_node::run(a)
        }));
    }
    for id in &args.controllers {
        let name = format!("{id}/anseroid");
        let a = anseroid_node::NodeArgs::new(common(&name, !args.bridge), id.clone());
        out.push(node_member(name, move || anseroid_node::run(a)));
    }
    if args.bridge {
        let a = fleet_bridge::NodeArgs::new(common("fleet_bridge", true));
        out.push(Member {
            name: "fleet_bridge".into(),
            primary: true,
            run: Box::new(move || {
                let r = fleet_bridge::run(a);
                if let Err(e) = &r {
                    tracing::error!("fleet_bridge: {e:#}");
                }
                exit_u8(fleet_bridge::exit_code(&r))
            }),
        });
    }
    anyhow::ensure!(
        !out.is_empty(),
        "nothing to compose: give --controllers, --wake and/or --bridge"
    );
    Ok(out)
}

/// `anseroids node composed ...`: the process's exit code.
pub fn run(args: &ComposedArgs) -> anyhow::Result<u8> {
    // before any node or thread: the signal block, one participant, counted READY lines
    let stop = node_kit::stop_flag()?;
    ros_io::share_one_participant();
    node_kit::ready::compose();
    let members = members(args)?;
    let names: Vec<String> = members.iter().map(|m| m.name.clone()).collect();
    tracing::info!(nodes = ?names, "composed process starting (one DDS participant)");
    let n = members.len();
    // READY for the launcher once every node announced its own.
    let announcer = std::thread::Builder::new()
        .name("ready".into())
        .spawn(move || {
            while node_kit::ready::announced() < n {
                std::thread::sleep(Duration::from_millis(20));
            }
            println!("READY composed nodes={n}");
        })
        .context("starting the READY thread")?;
    drop(announcer);
    let outcome = run_members(members, &stop)?;
    Ok(outcome.code)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser as _;

    fn member(name: &str, primary: bool, run: impl FnOnce() -> u8 + Send + 'static) -> Member {
        Member {
            name: name.into(),
            primary,
            run: Box::new(run),
        }
    }

    /// A member that runs until `stop` is raised, then exits 0.
    fn until_stopped(name: &str, stop: &'static AtomicBool) -> Member {
        member(name, false, move || {
            while !stop.load(Ordering::SeqCst) {
                std::thread::sleep(Duration::from_millis(5));
            }
            0
        })
    }

    #[test]
    fn a_panicking_node_is_named_and_stops_the_others_and_the_process() {
        static STOP: AtomicBool = AtomicBool::new(false);
        let out = run_members(
            vec![
                until_stopped("cf1/anseroid", &STOP),
                member("cf2/anseroid", false, || panic!("solver exploded")),
                until_stopped("wake_sim", &STOP),
            ],
            &STOP,
        )
        .expect("threads start");
        assert_eq!(out.code, EXIT_NODE_PANICKED);
        assert_eq!(
            out.ends[0],
            (
                "cf2/anseroid".to_string(),
                MemberEnd::Panicked("solver exploded".into())
            )
        );
        let mut rest: Vec<&str> = out.ends[1..].iter().map(|(n, _)| n.as_str()).collect();
        rest.sort();
        assert_eq!(rest, ["cf1/anseroid", "wake_sim"], "both stopped cleanly");
    }

    #[test]
    fn a_node_that_fails_leaves_the_others_running_and_the_primary_sets_the_code() {
        static STOP: AtomicBool = AtomicBool::new(false);
        let out = run_members(
            vec![
                member("cf1/anseroid", false, || 1),
                until_stopped("cf2/anseroid", &STOP),
                member("fleet_bridge", true, || {
                    // flies on after the controller's failure, then ends with its own code
                    std::thread::sleep(Duration::from_millis(100));
                    5
                }),
            ],
            &STOP,
        )
        .expect("threads start");
        let order: Vec<&str> = out.ends.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(order, ["cf1/anseroid", "fleet_bridge", "cf2/anseroid"]);
        assert_eq!(out.code, 5, "the bridge's exit code is the process's");
    }

    #[test]
    fn without_a_primary_any_failure_makes_the_code_one() {
        static STOP: AtomicBool = AtomicBool::new(false);
        let ok = run_members(vec![member("a", false, || 0)], &STOP).expect("runs");
        assert_eq!(ok.code, 0);
        let bad = run_members(
            vec![member("a", false, || 0), member("b", false, || 7)],
            &STOP,
        )
        .expect("runs");
        assert_eq!(bad.code, 1);
    }

    #[test]
    fn the_launchers_argv_parses_as_the_composed_command() {
        #[derive(clap::Parser)]
        struct Cmd {
            #[command(flatten)]
            args: ComposedArgs,
        }
        let ids = ["cf1".to_string(), "cf2".to_string()];
        let argv = composed_argv("f.yaml", &ids, Some(30.0));
        let c = Cmd::try_parse_from(std::iter::once("composed".to_string()).chain(argv))
            .expect("parses");
        assert_eq!(c.args.controllers, ids);
        assert!(c.args.wake && c.args.bridge);
        assert_eq!(c.args.common.duration, Some(Duration::from_secs(30)));
        let bare = composed_argv("f.yaml", &[], None);
        let c = Cmd::try_parse_from(std::iter::once("composed".to_string()).chain(bare))
            .expect("parses");
        assert!(c.args.controllers.is_empty() && c.args.wake && !c.args.bridge);
    }

    #[test]
    fn members_get_the_arguments_their_own_processes_get() {
        let args = ComposedArgs {
            common: CommonArgs::new("config/fleet_testbed5.yaml")
                .with_duration(Some(Duration::from_secs(30))),
            controllers: vec!["cf1".into(), "cf2".into()],
            wake: true,
            bridge: true,
        };
        let m = members(&args).expect("parses");
        let names: Vec<(&str, bool)> = m.iter().map(|m| (m.name.as_str(), m.primary)).collect();
        assert_eq!(
            names,
            [
                ("wake_sim", false),
                ("cf1/anseroid", false),
                ("cf2/anseroid", false),
                ("fleet_bridge", true)
            ]
        );
        let none = ComposedArgs {
            controllers: vec![],
            wake: false,
            bridge: false,
            ..args
        };
        assert!(members(&none).is_err());
    }
}
