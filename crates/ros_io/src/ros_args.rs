//! ROS 2 command-line arguments (`--ros-args ... [--]`), as rcl reads them, with no
//! middleware: every node of the suite takes them after its own options, so a lab's launch
//! file, `ros2 run` habits and `ros2 launch`'s generated arguments work unchanged.
//!
//! Understood: `-r/--remap [node:]from:=to` (topic and service names, and the special
//! `__ns:=` / `__node:=` / `__name:=`), `-p/--param [node:]name:=value`, `--params-file FILE`
//! (rcl's YAML: `/**:`, `node:`, `/ns/node:` or `/**/node:` → `ros__parameters:`),
//! `--log-level [logger:=]LEVEL`, `--enable-rosout-logs`/`--disable-rosout-logs`,
//! `--enable-stdout-logs`/`--disable-stdout-logs`; `-e/--enclave` and
//! `--disable-external-lib-logs` are accepted and have no effect here. Anything else inside
//! `--ros-args` is an error naming it. Several `--ros-args` sections may be given; each ends
//! at `--` or at the end of the command line.
//!
//! [`init`] parses the process's arguments once (rcl's global arguments: they apply to every
//! node of the process, as in an rclcpp component container) and hands the rest to clap; the
//! node layer ([`crate::RosNode`]) then applies names, remaps and parameters.

use std::collections::BTreeMap;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use fleet::{ParamValue, Parameter};
use serde_yaml_ng::Value;

/// An error in the ROS arguments, naming the argument (or file) and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RosArgsError {
    /// A malformed or unknown argument inside `--ros-args`.
    #[error("--ros-args: {arg:?}: {reason}")]
    Bad {
        /// The argument as given.
        arg: String,
        /// Why it was refused.
        reason: String,
    },
    /// A `--params-file` that cannot be read or is not rcl's parameter YAML.
    #[error("--params-file {file}: {reason}")]
    ParamsFile {
        /// The file.
        file: PathBuf,
        /// Why it was refused.
        reason: String,
    },
}

/// One `-r from:=to` rule, optionally for one node (`node:from:=to`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Remap {
    /// Node name the rule is limited to (`None`: every node).
    pub node: Option<String>,
    /// Name to replace (absolute, or relative to the node's namespace).
    pub from: String,
    /// Replacement (absolute, or relative to the node's namespace).
    pub to: String,
}

/// A parameter given on the command line or in a parameter file, with the node it targets.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeParameter {
    /// `None`: every node (`-p name:=v`, or `/**` in a file); else a node pattern as written
    /// (`node`, `/ns/node`, `/**/node`).
    pub node: Option<String>,
    pub parameter: Parameter,
}

/// Everything the process's `--ros-args` sections said.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    /// `-r` name rules, in order (the first matching rule wins, as in rcl).
    pub remaps: Vec<Remap>,
    /// `__ns:=` (node-targeted ones: key = node name).
    pub namespace: BTreeMap<Option<String>, String>,
    /// `__node:=` / `__name:=` (node-targeted ones: key = the node's original name).
    pub node_name: BTreeMap<Option<String>, String>,
    /// Parameters: files first (in order), then `-p` (later wins), as rcl applies them.
    pub parameters: Vec<NodeParameter>,
    /// `--log-level`: a level for every logger (`None`), or per logger name.
    pub log_levels: Vec<(Option<String>, String)>,
    /// `--disable-rosout-logs` (false) / `--enable-rosout-logs` (true).
    pub rosout: Option<bool>,
    /// `--disable-stdout-logs` (false) / `--enable-stdout-logs` (true).
    pub stdout: Option<bool>,
}

static PROCESS_ARGS: OnceLock<RosArgs> = OnceLock::new();

/// Parses the process's command line: returns it without its `--ros-args` sections (for
/// clap) and keeps those for every node of this process ([`process_args`]). Call it once, first
/// thing in `main`; a later call parses again but the first result stays in force.
pub fn init() -> Result<Vec<OsString>, RosArgsError> {
    init_from(std::env::args_os().collect())
}

/// [`init`], or on a bad ROS argument: the error on stderr and exit code 2 (a usage error,
/// as clap exits), before any node exists.
pub fn init_or_exit() -> Vec<OsString> {
    init().unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(2)
    })
}

/// [`init`] for a given argv (program name first).
pub fn init_from(argv: Vec<OsString>) -> Result<Vec<OsString>, RosArgsError> {
    let (rest, args) = split(argv)?;
    let _ = PROCESS_ARGS.set(args);
    Ok(rest)
}

/// The `--ros-args` of this process ([`init`]); empty when none were given or `init` was not called.
pub fn process_args() -> &'static RosArgs {
    PROCESS_ARGS.get_or_init(RosArgs::default)
}

/// Splits `argv` into the program's own arguments and the ROS arguments.
pub fn split(argv: Vec<OsString>) -> Result<(Vec<OsString>, RosArgs), RosArgsError> {
    let mut rest = Vec::with_capacity(argv.len());
    let mut args = RosArgs::default();
    let mut files: Vec<NodeParameter> = Vec::new();
    let mut cli: Vec<NodeParameter> = Vec::new();
    let mut it = argv.into_iter();
    while let Some(a) = it.next() {
        if a != "--ros-args" {
            rest.push(a);
            continue;
        }
        while let Some(a) = it.next() {
            let arg = a.to_string_lossy().into_owned();
            if arg == "--" {
                break;
            }
            if arg == "--ros-args" {
                continue;
            }
            let mut value = |what: &str| -> Result<String, RosArgsError> {
                it.next()
                    .map(|v| v.to_string_lossy().into_owned())
                    .ok_or_else(|| bad(&arg, &format!("needs {what}")))
            };
            match arg.as_str() {
                "-r" | "--remap" => {
                    let rule = value("a rule `[node:]from:=to`")?;
                    add_remap(&mut args, &rule)?;
                }
                "-p" | "--param" => {
                    let p = value("`[node:]name:=value`")?;
                    cli.push(parse_param(&p)?);
                }
                "--params-file" => {
                    let f = value("a file")?;
                    files.extend(read_params_file(Path::new(&f))?);
                }
                "--log-level" => {
                    let l = value("a level (debug, info, warn, error, fatal)")?;
                    let (logger, level) = match l.split_once(":=") {
                        Some((n, v)) => (Some(n.to_owned()), v.to_owned()),
                        None => (None, l.clone()),
                    };
                    if !LOG_LEVELS.contains(&level.to_ascii_lowercase().as_str()) {
                        return Err(bad(&l, "log level must be debug, info, warn, error or fatal"));
                    }
                    args.log_levels.push((logger, level.to_ascii_lowercase()));
                }
                "-e" | "--enclave" => {
                    value("an enclave")?; // security enclaves: not supported by RustDDS here
                }
                "--log-config-file" => {
                    value("a file")?;
                }
                "--enable-rosout-logs" => args.rosout = Some(true),
                "--disable-rosout-logs" => args.rosout = Some(false),
                "--enable-stdout-logs" => args.stdout = Some(true),
                "--disable-stdout-logs" => args.stdout = Some(false),
                "--enable-external-lib-logs" | "--disable-external-lib-logs" => {}
                _ => {
                    return Err(bad(
                        &arg,
                        "not a ROS argument this node understands (-r, -p, --params-file, \
                         --log-level, --enable/--disable-rosout-logs, --enable/--disable-stdout-logs)",
                    ))
                }
            }
        }
    }
    args.parameters = files;
    args.parameters.extend(cli);
    Ok((rest, args))
}

const LOG_LEVELS: &[&str] = &["debug", "info", "warn", "error", "fatal"];

fn bad(arg: &str, reason: &str) -> RosArgsError {
    RosArgsError::Bad {
        arg: arg.to_owned(),
        reason: reason.to_owned(),
    }
}

/// `[node:]lhs:=rhs` → (node, lhs, rhs).
fn split_rule<'a>(
    rule: &'a str,
    what: &str,
) -> Result<(Option<&'a str>, &'a str, &'a str), RosArgsError> {
    let (lhs, rhs) = rule
        .split_once(":=")
        .ok_or_else(|| bad(rule, &format!("expected `[node:]{what}:=value`")))?;
    let (node, lhs) = match lhs.split_once(':') {
        Some((n, l)) => (Some(n), l),
        None => (None, lhs),
    };
    if lhs.is_empty() || node.is_some_and(str::is_empty) {
        return Err(bad(rule, &format!("empty {what}")));
    }
    Ok((node, lhs, rhs))
}

fn add_remap(args: &mut RosArgs, rule: &str) -> Result<(), RosArgsError> {
    let (node, from, to) = split_rule(rule, "from")?;
    let node = node.map(str::to_owned);
    if to.is_empty() {
        return Err(bad(rule, "empty replacement"));
    }
    match from {
        "__ns" => {
            if !to.starts_with('/') {
                return Err(bad(rule, "a namespace must be absolute (start with /)"));
            }
            args.namespace
                .insert(node, to.trim_end_matches('/').to_owned());
        }
        "__node" | "__name" => {
            if to.contains('/') || to.starts_with(|c: char| c.is_ascii_digit()) {
                return Err(bad(rule, "a node name is one name segment (no /)"));
            }
            args.node_name.insert(node, to.to_owned());
        }
        _ if from.starts_with("__") => {
            return Err(bad(rule, "unknown special name (use __ns or __node)"));
        }
        _ => args.remaps.push(Remap {
            node,
            from: from.to_owned(),
            to: to.to_owned(),
        }),
    }
    Ok(())
}

fn parse_param(p: &str) -> Result<NodeParameter, RosArgsError> {
    let (node, name, value) = split_rule(p, "name")?;
    Ok(NodeParameter {
        node: node.map(str::to_owned),
        parameter: Parameter {
            name: name.to_owned(),
            value: ParamValue::parse(value),
        },
    })
}

/// rcl's parameter file: `{<node pattern>: {ros__parameters: {...nested...}}}`.
fn read_params_file(file: &Path) -> Result<Vec<NodeParameter>, RosArgsError> {
    let err = |reason: String| RosArgsError::ParamsFile {
        file: file.to_path_buf(),
        reason,
    };
    let text = std::fs::read_to_string(file).map_err(|e| err(format!("cannot read: {e}")))?;
    let root: Value = serde_yaml_ng::from_str(&text).map_err(|e| err(e.to_string()))?;
    let Value::Mapping(nodes) = root else {
        return Err(err(
            "expected a mapping of node names to `ros__parameters`".into()
        ));
    };
    let mut out = Vec::new();
    for (k, v) in &nodes {
        let Some(pattern) = k.as_str() else {
            return Err(err(format!("node key {k:?} is not a string")));
        };
        let Some(params) = v.get("ros__parameters") else {
            return Err(err(format!("`{pattern}` has no `ros__parameters`")));
        };
        let node = (pattern != "/**").then(|| pattern.to_owned());
        for parameter in fleet::parameters::flatten(params) {
            out.push(NodeParameter {
                node: node.clone(),
                parameter,
            });
        }
    }
    Ok(out)
}

/// A node's identity after `__ns`/`__node` and how names resolve for it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeIdentity {
    /// Namespace, `/` or `/a/b` (no trailing slash).
    pub namespace: String,
    /// Base name.
    pub name: String,
}

impl NodeIdentity {
    /// Fully qualified name, e.g. `/cf1/anseroid`.
    pub fn fully_qualified(&self) -> String {
        if self.namespace == "/" {
            format!("/{}", self.name)
        } else {
            format!("{}/{}", self.namespace, self.name)
        }
    }

    /// `name` resolved against this node: absolute stays, relative goes under the namespace.
    pub fn resolve(&self, name: &str) -> String {
        if name.starts_with('/') {
            name.to_owned()
        } else if self.namespace == "/" {
            format!("/{name}")
        } else {
            format!("{}/{name}", self.namespace)
        }
    }
}

impl RosArgs {
    /// The identity of the node a program creates as `namespace`/`name`: a `__node` or `__ns`
    /// rule for that node name wins over a global one.
    pub fn identity(&self, namespace: &str, name: &str) -> NodeIdentity {
        let pick = |m: &BTreeMap<Option<String>, String>| {
            m.get(&Some(name.to_owned()))
                .or_else(|| m.get(&None))
                .cloned()
        };
        let namespace = pick(&self.namespace).unwrap_or_else(|| {
            let ns = namespace.trim_end_matches('/');
            if ns.is_empty() {
                "/".to_owned()
            } else {
                ns.to_owned()
            }
        });
        let name = pick(&self.node_name).unwrap_or_else(|| name.to_owned());
        NodeIdentity {
            namespace: if namespace.is_empty() {
                "/".into()
            } else {
                namespace
            },
            name,
        }
    }

    /// The name a topic or service `name` of node `node` ends up on: the first `-r` rule
    /// (global, or for this node's name) whose resolved `from` equals the resolved name gives
    /// its resolved `to`; else the resolved name itself.
    pub fn remap(&self, node: &NodeIdentity, name: &str) -> String {
        let resolved = node.resolve(name);
        self.remaps
            .iter()
            .filter(|r| r.node.as_deref().is_none_or(|n| n == node.name))
            .find(|r| node.resolve(&r.from) == resolved)
            .map_or(resolved, |r| node.resolve(&r.to))
    }

    /// The parameters given for `node` (global ones and those whose pattern names it: `name`,
    /// `/ns/name` or `/**/name`), in the order rcl applies them (later wins).
    pub fn parameters_for(&self, node: &NodeIdentity) -> Vec<Parameter> {
        let fq = node.fully_qualified();
        let matches = |pattern: &Option<String>| match pattern.as_deref() {
            None => true,
            Some(p) => {
                p == node.name
                    || p == fq
                    || p.strip_prefix("/**/") == Some(node.name.as_str())
                    || p.strip_prefix('/') == Some(node.name.as_str()) && node.namespace == "/"
            }
        };
        self.parameters
            .iter()
            .filter(|p| matches(&p.node))
            .map(|p| p.parameter.clone())
            .collect()
    }

    /// The log level `--log-level` gives `logger` (its own, else the global one).
    pub fn log_level(&self, logger: &str) -> Option<&str> {
        let own = self
            .log_levels
            .iter()
            .rev()
            .find(|(l, _)| l.as_deref() == Some(logger));
        own.or_else(|| self.log_levels.iter().rev().find(|(l, _)| l.is_none()))
            .map(|(_, v)| v.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn os(v: &[&str]) -> Vec<OsString> {
        v.iter().map(OsString::from).collect()
    }

    #[test]
    fn ros_sections_are_taken_out_and_the_rest_left_for_clap() {
        let (rest, a) = split(os(&[
            "node",
            "--fleet",
            "f.yaml",
            "--ros-args",
            "-r",
            "__ns:=/lab",
            "-p",
            "lab.flight_height_m:=0.8",
            "--",
            "--id",
            "cf1",
            "--ros-args",
            "--remap",
            "/cf1/pose:=/mocap/cf1",
            "-r",
            "wake_sim:__node:=wake2",
        ]))
        .expect("valid");
        assert_eq!(rest, os(&["node", "--fleet", "f.yaml", "--id", "cf1"]));
        assert_eq!(a.namespace.get(&None).map(String::as_str), Some("/lab"));
        assert_eq!(
            a.node_name
                .get(&Some("wake_sim".into()))
                .map(String::as_str),
            Some("wake2")
        );
        assert_eq!(
            a.parameters,
            vec![NodeParameter {
                node: None,
                parameter: Parameter {
                    name: "lab.flight_height_m".into(),
                    value: ParamValue::Double(0.8)
                }
            }]
        );
        assert_eq!(a.remaps.len(), 1);
    }

    #[test]
    fn unknown_or_malformed_ros_arguments_are_named() {
        for (argv, needle) in [
            (vec!["--ros-args", "--frobnicate"], "--frobnicate"),
            (vec!["--ros-args", "-r"], "needs"),
            (vec!["--ros-args", "-r", "pose=/x"], "from:=value"),
            (vec!["--ros-args", "-r", "__ns:=lab"], "absolute"),
            (vec!["--ros-args", "-r", "__node:=a/b"], "one name segment"),
            (vec!["--ros-args", "-r", "__foo:=x"], "special"),
            (vec!["--ros-args", "--log-level", "loud"], "log level"),
            (
                vec!["--ros-args", "--params-file", "/nonexistent.yaml"],
                "cannot read",
            ),
        ] {
            let mut v = vec!["prog"];
            v.extend(argv);
            let e = split(os(&v)).expect_err("must be refused").to_string();
            assert!(e.contains(needle), "{v:?}: {e}");
        }
    }

    #[test]
    fn names_resolve_and_remap_as_rcl_does() {
        let (_, a) = split(os(&[
            "p",
            "--ros-args",
            "-r",
            "/cf1/pose:=/mocap/cf1/pose",
            "-r",
            "wake:=field",
            "-r",
            "other:/cf2/pose:=/nowhere",
            "-r",
            "__ns:=/lab",
            "-r",
            "anseroid:__ns:=/cf1",
        ]))
        .expect("valid");
        let ctrl = a.identity("/cf1", "anseroid");
        assert_eq!(ctrl.fully_qualified(), "/cf1/anseroid");
        let wake = a.identity("/", "wake_sim");
        assert_eq!(wake.fully_qualified(), "/lab/wake_sim");
        assert_eq!(a.remap(&ctrl, "/cf1/pose"), "/mocap/cf1/pose");
        assert_eq!(
            a.remap(&ctrl, "pose"),
            "/mocap/cf1/pose",
            "relative resolves first"
        );
        assert_eq!(a.remap(&wake, "wake"), "/lab/field");
        assert_eq!(
            a.remap(&wake, "/cf2/pose"),
            "/cf2/pose",
            "rule for another node"
        );
        assert_eq!(a.remap(&wake, "/cf3/pose"), "/cf3/pose");
    }

    #[test]
    fn parameter_files_and_p_apply_per_node_in_rcl_order() {
        let dir = std::env::temp_dir().join(format!("ros_args_{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("tmp");
        let f = dir.join("p.yaml");
        std::fs::write(
            &f,
            "/**:\n  ros__parameters:\n    use_sim_time: true\n    lab: {flight_height_m: 0.6}\n\
             /cf1/anseroid:\n  ros__parameters:\n    controller.rho: -5.0\n\
             recorder:\n  ros__parameters: {fleet: {rate_hz: 50}}\n",
        )
        .expect("write");
        let (_, a) = split(os(&[
            "p",
            "--ros-args",
            "--params-file",
            f.to_str().expect("utf8"),
            "-p",
            "lab.flight_height_m:=0.7",
        ]))
        .expect("valid");
        let ctrl = a.identity("/cf1", "anseroid");
        let names: Vec<(String, ParamValue)> = a
            .parameters_for(&ctrl)
            .into_iter()
            .map(|p| (p.name, p.value))
            .collect();
        assert_eq!(
            names,
            vec![
                ("lab.flight_height_m".into(), ParamValue::Double(0.6)),
                ("use_sim_time".into(), ParamValue::Bool(true)),
                ("controller.rho".into(), ParamValue::Double(-5.0)),
                ("lab.flight_height_m".into(), ParamValue::Double(0.7)),
            ]
        );
        let rec = a.identity("/", "recorder");
        assert!(a
            .parameters_for(&rec)
            .iter()
            .any(|p| p.name == "fleet.rate_hz"));
        let bad = dir.join("bad.yaml");
        std::fs::write(&bad, "/**: {use_sim_time: true}\n").expect("write");
        let e = split(os(&[
            "p",
            "--ros-args",
            "--params-file",
            bad.to_str().expect("utf8"),
        ]))
        .expect_err("no ros__parameters");
        assert!(e.to_string().contains("ros__parameters"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
