//! Fleet settings as this node's ROS 2 parameters: [`load_fleet`] reads the fleet file with the
//! overrides `--ros-args -p` / `--params-file` give this node, and offers every resulting
//! setting (defaults filled in) as a read-only parameter of the node, served by the
//! `rcl_interfaces` parameter services (`ros2 param list /cf1/anseroid`, `ros2 param get
//! /fleet_bridge lab.flight_height_m`, rclpy's `AsyncParameterClient`).
//!
//! Read-only because every node reads its settings once at start-up: `ros2 param set` is
//! refused with a reason that says how to change one (restart with `-p NAME:=VALUE`), except
//! the built-in `use_sim_time`.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Mutex;

use fleet::{FleetFile, ParamValue, Parameter};

use crate::ros_args::{process_args, NodeIdentity};

/// Parameters offered per node (fully qualified name), set by [`load_fleet`], declared when
/// that node is created.
static OFFERED: Mutex<BTreeMap<String, Vec<Parameter>>> = Mutex::new(BTreeMap::new());

fn offered() -> std::sync::MutexGuard<'static, BTreeMap<String, Vec<Parameter>>> {
    OFFERED
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Loads `path` for the node a program creates as `namespace`/`name` (before `__ns`/`__node`):
/// fleet-setting parameters given for it override the file's values (checked as the file's
/// own; a bad one is a [`fleet::ConfigError`] naming the file and the field), and the result is
/// what the node offers as its parameters. Other parameters (`use_sim_time`) go to the node
/// itself; a name that is neither is logged and ignored, as rcl ignores overrides of parameters
/// a node does not declare.
pub fn load_fleet(
    path: &Path,
    namespace: &str,
    name: &str,
) -> Result<FleetFile, fleet::ConfigError> {
    let args = process_args();
    let id = args.identity(namespace, name);
    let given = args.parameters_for(&id);
    let (settings, others): (Vec<Parameter>, Vec<Parameter>) = given
        .into_iter()
        .partition(|p| fleet::parameters::is_fleet_setting(&p.name));
    let fleet = FleetFile::load_with(path, &settings)?;
    for p in &others {
        if p.name != USE_SIM_TIME {
            tracing::warn!(
                node = %id.fully_qualified(),
                parameter = %p.name,
                "not a parameter of this node (fleet settings start with one of {}); ignored",
                fleet::parameters::FLEET_SECTIONS.join(", ")
            );
        }
    }
    if !settings.is_empty() {
        let names: Vec<&str> = settings.iter().map(|p| p.name.as_str()).collect();
        tracing::info!(node = %id.fully_qualified(), overrides = ?names, "fleet settings from ROS parameters");
    }
    offered().insert(id.fully_qualified(), fleet.parameters());
    Ok(fleet)
}

/// The built-in parameter every ROS node has.
pub const USE_SIM_TIME: &str = "use_sim_time";

/// `use_sim_time` as the process's `--ros-args` (`-p`, `--params-file`) set it for the node a
/// program creates as `namespace`/`name`; `None` when they do not (the fleet file's
/// `fleet.use_sim_time` decides). A value that is not a boolean is taken as unset, with a
/// warning.
pub fn use_sim_time(namespace: &str, name: &str) -> Option<bool> {
    let args = process_args();
    let id = args.identity(namespace, name);
    let p = args
        .parameters_for(&id)
        .into_iter()
        .rfind(|p| p.name == USE_SIM_TIME)?;
    match p.value {
        ParamValue::Bool(b) => Some(b),
        other => {
            tracing::warn!(node = %id.fully_qualified(), value = ?other, "use_sim_time is not a boolean: ignored");
            None
        }
    }
}

/// Node options for `id`: its offered fleet settings and `use_sim_time` declared, changes to
/// the settings refused with the reason.
pub(crate) fn node_options(id: &NodeIdentity) -> ros2_client::NodeOptions {
    let args = process_args();
    let mut declared: BTreeMap<String, ros2_client::parameters::ParameterValue> = offered()
        .get(&id.fully_qualified())
        .map(|ps| {
            ps.iter()
                .map(|p| (p.name.clone(), to_ros(&p.value)))
                .collect()
        })
        .unwrap_or_default();
    if let Some(p) = args
        .parameters_for(id)
        .into_iter()
        .rfind(|p| p.name == USE_SIM_TIME)
    {
        declared.insert(USE_SIM_TIME.into(), to_ros(&p.value));
    }
    let initial = declared.clone();
    let mut options = ros2_client::NodeOptions::new()
        .enable_rosout(args.rosout != Some(false))
        .parameter_validator(Box::new(move |name, value| match initial.get(name) {
            Some(v) if v == value => Ok(()),
            _ => Err(format!(
                "{name}: fleet settings are read once at start-up; restart the node with \
                     `--ros-args -p {name}:=VALUE` (or change the fleet file)"
            )),
        }));
    for (name, value) in declared {
        options = options.declare_parameter(&name, value);
    }
    options
}

fn to_ros(v: &ParamValue) -> ros2_client::parameters::ParameterValue {
    use ros2_client::parameters::ParameterValue as R;
    match v.clone() {
        ParamValue::Bool(b) => R::Boolean(b),
        ParamValue::Integer(i) => R::Integer(i),
        ParamValue::Double(d) => R::Double(d),
        ParamValue::String(s) => R::String(s),
        ParamValue::BoolArray(a) => R::BooleanArray(a),
        ParamValue::IntegerArray(a) => R::IntegerArray(a),
        ParamValue::DoubleArray(a) => R::DoubleArray(a),
        ParamValue::StringArray(a) => R::StringArray(a),
    }
}
