//! The fleet file: one YAML that `anseroids launch` and every node read.
//!
//! ```yaml
//! fleet: {name: testbed5, backend: mock, rate_hz: 100, pose_timeout_s: 0.5}
//! params: {...}          # the model's parameters (same keys as a simulator scenario)
//! controller: {...}
//! lab: {flight_height_m: 0.5, separation_m: 0.3, arena: {min: [-3, -3, 0], max: [6, 3, 1.5]}}
//! mock: {tau_s: 0.2, noise_m: 0.0, latency_s: 0.0, drop_rate: 0.0, seed: 1,
//!        battery: {start_v: 4.1, drain_v_per_s: 0.0, fail: {cf3: 40.0}}}   # battery optional
//! crazyflies: crazyflies.yaml   # a crazyswarm2 file, relative to this one; or inline:
//! robots: {cf1: {enabled: true, uri: radio://0/80/2M/E7E7E7E701, initial_position: [0, 0, 0]}}
//! ```
//!
//! The suite's sections reject unknown keys. The crazyswarm2 sections (`robots`,
//! `robot_types`, `all`, `fileversion`) are handed to [`crate::registry`], which reads them as
//! crazyswarm2 does (fileversion 1, 2 or 3, each with its own keys; any other key refused) and
//! validates the ones the suite uses.
//!
//! Besides each value's own domain, a file is refused at load (a
//! [`ConfigError::Invalid`] naming the file, the field and the reason) when:
//! - a robot's name is not a ROS name token (`^[A-Za-z][A-Za-z0-9_]*$`, no `__`, no trailing
//!   `_`, at most [`crate::registry::MAX_ROBOT_NAME_LEN`] characters): it is a ROS namespace
//!   and a folder name, so `../../x` or `cf/1` must not get through
//!   ([`crate::registry::check_robot_name`]);
//! - two enabled drones start closer than `lab.separation_m` to each other, measured
//!   horizontally (x/y: they take off vertically), or at the same spot (< [`SAME_SPOT_M`])
//!   whatever the separation;
//! - an arena is given and `lab.flight_height_m` is not strictly inside its z range.

use crate::firmware::SetpointKind;
use crate::moving_frame::{FrameMode, MovingFrameConfig};
use crate::pose_source::{
    PoseSource, PoseSourceSettings, DEFAULT_POSE_FRAME_ID, DEFAULT_POSE_RATE_MIN_HZ,
    DEFAULT_POSE_RATE_WARN_HZ,
};
use crate::registry::{Registry, RobotEntry};
use model::config::{ConfigError, ControllerConfig, ParamsConfig};
use model::{AgentModel, ControllerParams};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// How the bridge reaches the drones.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BackendKind {
    /// The mock fleet node (simulated Crazyflies behind crazyswarm2's topics and services).
    Mock,
    /// A running crazyswarm2 server.
    Crazyswarm2,
    /// Direct radio links with crazyflie-lib (cargo feature `crazyflie`).
    Crazyflie,
}

/// The request/reply mapping of the RMW the lab's ROS 2 runs (crazyswarm2's services).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ServiceMapping {
    /// `rmw_fastrtps_cpp`, ROS 2's default.
    #[default]
    FastDds,
    /// `rmw_cyclonedds_cpp` (`RMW_IMPLEMENTATION=rmw_cyclonedds_cpp`).
    Cyclone,
    /// DDS-RPC basic (RTI Connext with `RMW_CONNEXT_REQUEST_REPLY_MAPPING=basic`).
    Basic,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FleetSection {
    pub name: String,
    pub backend: BackendKind,
    /// Controller, wake and bridge rate, Hz.
    #[serde(default = "default_rate")]
    pub rate_hz: f64,
    /// A drone whose pose is older than this is dropped from the others' fields, s.
    #[serde(default = "default_pose_timeout")]
    pub pose_timeout_s: f64,
    /// How service calls travel: must match the RMW the crazyswarm2 server runs on (`ros2
    /// doctor --report | grep middleware`, or `echo $RMW_IMPLEMENTATION`; unset = Fast DDS).
    #[serde(default)]
    pub service_mapping: ServiceMapping,
    /// Where the lab poses come from: `per_drone` (`/<id>/pose`) or `mocap` (`/poses`,
    /// entries matched by drone name) ([`crate::pose_source`]).
    #[serde(default)]
    pub pose_source: PoseSource,
    /// The `header.frame_id` every pose must carry; others are dropped with an error.
    #[serde(default = "default_pose_frame_id")]
    pub pose_frame_id: String,
    /// Below this measured pose rate per drone the bridge warns, Hz.
    #[serde(default = "default_pose_rate_warn")]
    pub pose_rate_warn_hz: f64,
    /// Below this measured pose rate per drone the bridge refuses the formation, Hz.
    #[serde(default = "default_pose_rate_min")]
    pub pose_rate_min_hz: f64,
    /// How `anseroids launch` groups this host's nodes into processes.
    #[serde(default)]
    pub processes: Processes,
    /// How `anseroids launch` restarts a controller, the wake node or the composed process
    /// that dies in flight.
    #[serde(default)]
    pub respawn: RespawnConfig,
    /// Every node takes its time from `/clock` (rosgraph_msgs/Clock, a simulator's time) instead
    /// of the system clock: stamps, rates, timeouts and watchdogs run in sim time. The ROS
    /// parameter `use_sim_time` (`--ros-args -p use_sim_time:=true`, `launch --use-sim-time`)
    /// overrides it per node.
    #[serde(default)]
    pub use_sim_time: bool,
}

/// `fleet.respawn`: `anseroids launch` restarts a controller, the wake node or the composed
/// process of `per_host` that dies in flight, as `ros2 launch`'s `respawn` does, with a bound
/// on the tries and a growing delay. The drone of a dead controller hovers meanwhile (for up
/// to `lab.command_hold_s`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RespawnConfig {
    /// Restarts per node over the flight (0, the default: none, a dead node stays dead).
    #[serde(default = "default_respawn_tries")]
    pub tries: u32,
    /// Delay before the first restart of a node, s; doubled before each further one.
    #[serde(default = "default_respawn_backoff")]
    pub backoff_s: f64,
}

impl Default for RespawnConfig {
    fn default() -> Self {
        Self {
            tries: default_respawn_tries(),
            backoff_s: default_respawn_backoff(),
        }
    }
}

/// Most restarts a node may be given: a node that keeps dying needs a person, not a loop.
pub const MAX_RESPAWN_TRIES: u32 = 10;
/// Longest first delay before a restart, s (its drone lands after `lab.command_hold_s`).
pub const MAX_RESPAWN_BACKOFF_S: f64 = 10.0;

/// Off, as `ros2 launch`'s `respawn` is: a death stays visible (its drone lands) unless the
/// file asks for restarts.
fn default_respawn_tries() -> u32 {
    0
}
/// Short: the drone of a dead controller hovers on the bridge's hold meanwhile.
fn default_respawn_backoff() -> f64 {
    0.2
}

/// `fleet.processes`: how `anseroids launch` groups this host's nodes into processes. Node
/// names, topics, bags and summaries are the same in every mode; the recorder and the mock
/// fleet always run on their own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Processes {
    /// One process per node: a crashed controller grounds only its own drone.
    #[default]
    PerNode,
    /// The wake node and every controller of the host in one process on one DDS participant
    /// (ROS 2 composition); the bridge keeps its own, so its watchdog still hovers and lands
    /// the drones if that process dies.
    PerHost,
    /// The bridge too: the fewest hops, but a dead process leaves the drones to the
    /// crazyswarm2 server's and the firmware's own setpoint timeouts.
    PerHostWithBridge,
}

impl Processes {
    /// As the fleet file spells it.
    pub fn as_str(self) -> &'static str {
        match self {
            Processes::PerNode => "per_node",
            Processes::PerHost => "per_host",
            Processes::PerHostWithBridge => "per_host_with_bridge",
        }
    }

    pub const ALL: [Processes; 3] = [
        Processes::PerNode,
        Processes::PerHost,
        Processes::PerHostWithBridge,
    ];
}

impl std::str::FromStr for Processes {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|p| p.as_str() == s)
            .ok_or_else(|| {
                let all: Vec<&str> = Self::ALL.iter().map(|p| p.as_str()).collect();
                format!(
                    "unknown process grouping {s:?}: expected one of {}",
                    all.join(", ")
                )
            })
    }
}

fn default_pose_frame_id() -> String {
    DEFAULT_POSE_FRAME_ID.to_string()
}
fn default_pose_rate_warn() -> f64 {
    DEFAULT_POSE_RATE_WARN_HZ
}
fn default_pose_rate_min() -> f64 {
    DEFAULT_POSE_RATE_MIN_HZ
}

impl FleetSection {
    /// The pose source's checks as the nodes apply them.
    pub fn pose_settings(&self) -> PoseSourceSettings {
        PoseSourceSettings {
            source: self.pose_source,
            frame_id: self.pose_frame_id.clone(),
            warn_hz: self.pose_rate_warn_hz,
            min_hz: self.pose_rate_min_hz,
        }
    }
}

fn default_rate() -> f64 {
    100.0
}
fn default_pose_timeout() -> f64 {
    0.5
}

/// Axis-aligned box in the lab frame, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeofenceConfig {
    pub min: [f64; 3],
    pub max: [f64; 3],
    /// A drone farther outside than this lands, m.
    #[serde(default = "default_margin")]
    pub margin_m: f64,
}

fn default_margin() -> f64 {
    0.2
}

/// Where the model's plane sits in the lab.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LabConfig {
    /// Lab position of the model's origin, m.
    #[serde(default)]
    pub origin: [f64; 2],
    /// Lab heading of the model's +x axis, rad (CCW from lab +x).
    #[serde(default)]
    pub heading_rad: f64,
    /// Lab metres per model metre.
    #[serde(default = "one")]
    pub scale: f64,
    /// Formation flight height, m.
    #[serde(default = "default_height")]
    pub flight_height_m: f64,
    /// The lab's flight volume (its net), lab m: the bridge's geofence. `geofence` is the
    /// older name of the same key.
    #[serde(default, alias = "geofence")]
    pub arena: Option<GeofenceConfig>,
    /// `fixed`: the model plane is fixed in the lab. `moving`: it slides along θ_g at the
    /// flock's own speed so the flock stays near the arena's centre ([`crate::moving_frame`]).
    #[serde(default)]
    pub frame: FrameMode,
    /// Tuning of the moving frame's reference speed (used with `frame: moving`).
    #[serde(default)]
    pub moving_frame: MovingFrameConfig,
    /// Take-off duration, s.
    #[serde(default = "default_takeoff")]
    pub takeoff_s: f64,
    /// The bridge's keep-out radius around every other airborne drone, m (centre to centre;
    /// 0 turns it off): inside it a setpoint may not close on that drone.
    #[serde(default = "default_separation")]
    pub separation_m: f64,
    /// The bridge never streams a setpoint faster than this, lab m/s (3-D): a cap on top of
    /// the model's `v_max`, whatever a command asks for.
    #[serde(default = "default_max_speed")]
    pub max_speed_mps: f64,
    /// The streamed setpoint of formation flight (`full_state`, `velocity_world`, `hover`).
    #[serde(default)]
    pub setpoint: SetpointKind,
    /// Tuning of the `full_state` position reference.
    #[serde(default)]
    pub full_state: FullStateConfig,
    /// Robot types armed (`/<name>/arm`) before take-off, besides every type whose name says
    /// brushless (see [`needs_arming`]).
    #[serde(default)]
    pub arm_types: Vec<String>,
    /// A drone whose commands stop (its controller died, or is being respawned) hovers in
    /// place under the bridge's watchdog this long after its last command, then lands, s.
    #[serde(default = "default_command_hold")]
    pub command_hold_s: f64,
}

/// The `full_state` setpoint's position reference: advanced by the commanded velocity every
/// tick and pulled back toward the measured pose when it leads by more than these bounds
/// (a drone held back by a wall, a neighbour or its own limits must not wind up a reference
/// it would then race to).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FullStateConfig {
    /// Largest horizontal lead of the reference over the measured position, m.
    #[serde(default = "default_max_lead")]
    pub max_lead_m: f64,
    /// Largest lead of the yaw reference over the measured yaw, rad.
    #[serde(default = "default_max_yaw_lead")]
    pub max_yaw_lead_rad: f64,
}

/// Small on purpose: the controllers are decentralised *velocity* controllers that measure
/// each other's speeds, so the position term may only take out the firmware's velocity-loop
/// drift. With 0.1 m a drone catches up distance no controller asked for (after every speed
/// change it lags by v·τ), and testbed5's fixed-frame V came at 25.5 s instead of 8 s
/// (in-process graph, simple mock); with 0.02 m at 8.0 s, as with velocity setpoints.
fn default_max_lead() -> f64 {
    0.02
}
/// Same reasoning for yaw: ≤ 0.15 rad/s of correction under the firmware's yaw gain of 3.
fn default_max_yaw_lead() -> f64 {
    0.05
}

impl Default for FullStateConfig {
    fn default() -> Self {
        Self {
            max_lead_m: default_max_lead(),
            max_yaw_lead_rad: default_max_yaw_lead(),
        }
    }
}

/// Whether a robot of `robot_type` is armed before take-off: listed in `lab.arm_types`, or its
/// type name says brushless (`brushless`, `cf21bl`, `bolt`, any case): brushless Crazyflies and
/// Bolt-based drones do not arm themselves, brushed Crazyflie 2.x do.
pub fn needs_arming(robot_type: &str, arm_types: &[String]) -> bool {
    let t = robot_type.to_ascii_lowercase();
    arm_types.iter().any(|a| a == robot_type)
        || ["brushless", "cf21bl", "bolt"]
            .iter()
            .any(|k| t.contains(k))
}

fn one() -> f64 {
    1.0
}
fn default_height() -> f64 {
    0.5
}
fn default_takeoff() -> f64 {
    2.0
}
fn default_separation() -> f64 {
    0.3
}
/// Fast enough for a follower closing on its seat (the flock flies ~0.4 m/s), slow enough for
/// a net.
fn default_max_speed() -> f64 {
    1.5
}
/// No Crazyflie lab flies faster (the Crazyflie 2.1 tops out near 3 m/s in a net).
pub const MAX_LAB_SPEED_MPS: f64 = 5.0;

impl Default for LabConfig {
    fn default() -> Self {
        Self {
            origin: [0.0, 0.0],
            heading_rad: 0.0,
            scale: 1.0,
            flight_height_m: default_height(),
            arena: None,
            frame: FrameMode::Fixed,
            moving_frame: MovingFrameConfig::default(),
            takeoff_s: default_takeoff(),
            separation_m: default_separation(),
            max_speed_mps: default_max_speed(),
            setpoint: SetpointKind::default(),
            full_state: FullStateConfig::default(),
            arm_types: Vec::new(),
            command_hold_s: default_command_hold(),
        }
    }
}

/// Long enough for `anseroids launch` to respawn a dead controller (measured: commands again
/// 0.43 s after a SIGKILL, docs/faults.md; ten times that with room for the backoff), short enough that a drone nobody commands
/// does not hover long in a net.
fn default_command_hold() -> f64 {
    5.0
}
/// The watchdog hovers a drone after 0.25 s without a command: the hold must be longer.
pub const MIN_COMMAND_HOLD_S: f64 = 0.5;
/// Longest hold: a drone nobody commands should not hover for minutes.
pub const MAX_COMMAND_HOLD_S: f64 = 60.0;

/// Two enabled drones whose initial positions are horizontally closer than this, m, start at
/// the same spot: refused even when `lab.separation_m` is 0 (the guard off).
pub const SAME_SPOT_M: f64 = 1e-6;

/// The simulated hardware of the mock fleet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MockConfig {
    /// First-order velocity response time constant, s.
    #[serde(default = "default_tau")]
    pub tau_s: f64,
    /// Pose publication rate, Hz (motion capture).
    #[serde(default = "default_rate")]
    pub pose_rate_hz: f64,
    /// Uniform pose noise amplitude, m.
    #[serde(default)]
    pub noise_m: f64,
    /// Pose latency, s.
    #[serde(default)]
    pub latency_s: f64,
    /// Fraction of pose messages dropped, [0, 1).
    #[serde(default)]
    pub drop_rate: f64,
    #[serde(default)]
    pub seed: u64,
    /// `header.frame_id` of the mock's poses (default: `fleet.pose_frame_id`); another value
    /// plays a mocap or server in the wrong frame.
    #[serde(default)]
    pub pose_frame_id: Option<String>,
    /// Simulated batteries. When given, the mock publishes crazyswarm2's `/<id>/status`
    /// (`crazyflie_interfaces/Status`, `battery_voltage` V) at 2 Hz; when absent it publishes
    /// no status and the bridge sees no battery reading.
    #[serde(default)]
    pub battery: Option<MockBatteryConfig>,
    /// Behave like the firmware behind a crazyswarm2 server; absent: the simple first-order
    /// drone that tracks every setpoint type.
    #[serde(default)]
    pub firmware: Option<MockFirmwareConfig>,
}

/// `mock.firmware`: the mock as a real lab's drones and server behave. Each drone runs the
/// controller its lab-file entry sets (`firmware_params.stabilizer.controller` after
/// precedence; auto-select, i.e. PID, when none), tracks only what that controller tracks,
/// answers `/crazyflie_server/get_parameters` for `<name>.params.stabilizer.controller`, and a
/// drone that needs arming ([`needs_arming`]) ignores take-off until `/<name>/arm`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MockFirmwareConfig {
    /// Natural frequency of the second-order velocity response, Hz.
    #[serde(default = "default_natural_hz")]
    pub natural_hz: f64,
    /// Damping ratio of that response (< 1 overshoots).
    #[serde(default = "default_damping")]
    pub damping: f64,
    /// How the server comes up: `per_drone` (each drone's services as soon as it connects, the
    /// cpp server) or `all_or_nothing` (crazyswarm2's Python server: no service before every
    /// drone connected, none at all if one fails).
    #[serde(default)]
    pub server_start: ServerStart,
    /// Time each drone's link takes to come up, s (the Python server connects them in turn).
    #[serde(default = "default_connect_s")]
    pub connect_s: f64,
    /// Drones whose link never comes up.
    #[serde(default)]
    pub connect_fail: Vec<String>,
}

/// See [`MockFirmwareConfig::server_start`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ServerStart {
    /// Services per drone as soon as its link is up.
    #[default]
    PerDrone,
    /// crazyswarm2's Python server: services only after every drone connected.
    AllOrNothing,
}

/// ζ = 0.6 overshoots by ~9 %, like a Crazyflie's velocity step under the stock PID.
fn default_damping() -> f64 {
    0.6
}
/// 1.3 Hz: a rise time near the simple mock's τ = 0.2 s.
fn default_natural_hz() -> f64 {
    1.3
}
fn default_connect_s() -> f64 {
    0.3
}

/// Lowest/highest voltage a 1S LiPo (Crazyflie) reading can have, V; the bridge ignores
/// readings outside this range, so the mock's voltages must stay inside it.
pub const BATTERY_RANGE_V: (f64, f64) = (2.5, 5.0);

/// The mock fleet's batteries (section `mock.battery`). Times count from the mock node's
/// start, s. Voltage of drone `d` at time `t`:
/// `max(start_v − drain_v_per_s·t, empty_v)`, or `fail_v` once `t ≥ fail[d]`.
///
/// ```yaml
/// battery: {start_v: 4.1, drain_v_per_s: 0.0, fail: {cf3: 40.0}}  # cf3 reads 3.0 V from 40 s
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MockBatteryConfig {
    /// Voltage of every drone at the start, V.
    #[serde(default = "default_start_v")]
    pub start_v: f64,
    /// Linear drain of every drone, V/s (0 = constant).
    #[serde(default)]
    pub drain_v_per_s: f64,
    /// The drain stops at this voltage, V.
    #[serde(default = "default_empty_v")]
    pub empty_v: f64,
    /// Drone name → time (s after the start) from which its battery reads `fail_v`.
    #[serde(default)]
    pub fail: std::collections::BTreeMap<String, f64>,
    /// Voltage of a failed battery, V (default 3.0, below the bridge's critical 3.2 V).
    #[serde(default = "default_fail_v")]
    pub fail_v: f64,
}

fn default_start_v() -> f64 {
    4.1
}
fn default_empty_v() -> f64 {
    3.0
}
fn default_fail_v() -> f64 {
    3.0
}

impl Default for MockBatteryConfig {
    fn default() -> Self {
        Self {
            start_v: default_start_v(),
            drain_v_per_s: 0.0,
            empty_v: default_empty_v(),
            fail: Default::default(),
            fail_v: default_fail_v(),
        }
    }
}

impl MockBatteryConfig {
    /// Battery voltage of `drone` `elapsed_s` s after the start, V (see the type docs).
    pub fn voltage(&self, drone: &str, elapsed_s: f64) -> f64 {
        if self.fail.get(drone).is_some_and(|&t| elapsed_s >= t) {
            return self.fail_v;
        }
        (self.start_v - self.drain_v_per_s * elapsed_s.max(0.0)).max(self.empty_v)
    }
}

fn default_tau() -> f64 {
    0.2
}

impl Default for MockConfig {
    fn default() -> Self {
        Self {
            tau_s: default_tau(),
            pose_rate_hz: default_rate(),
            noise_m: 0.0,
            latency_s: 0.0,
            drop_rate: 0.0,
            seed: 0,
            pose_frame_id: None,
            battery: None,
            firmware: None,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    fleet: FleetSection,
    params: ParamsConfig,
    #[serde(default)]
    controller: ControllerConfig,
    #[serde(default)]
    lab: LabConfig,
    #[serde(default)]
    mock: MockConfig,
    /// A crazyswarm2 crazyflies.yaml, relative to this file.
    #[serde(default)]
    crazyflies: Option<PathBuf>,
    #[serde(default)]
    fileversion: Option<serde_yaml_ng::Value>,
    #[serde(default)]
    robots: Option<serde_yaml_ng::Value>,
    #[serde(default)]
    robot_types: Option<serde_yaml_ng::Value>,
    #[serde(default)]
    all: Option<serde_yaml_ng::Value>,
}

/// A validated fleet file.
#[derive(Debug, Clone)]
pub struct FleetFile {
    pub path: PathBuf,
    pub fleet: FleetSection,
    pub params: ParamsConfig,
    pub model: AgentModel,
    pub controller_config: ControllerConfig,
    pub controller: ControllerParams,
    pub lab: LabConfig,
    pub mock: MockConfig,
    pub registry: Registry,
    /// Every setting of the file, defaults filled in, overrides applied: what the nodes offer
    /// as ROS parameters ([`FleetFile::parameters`]).
    pub settings: serde_yaml_ng::Value,
}

/// Refuses two enabled drones that start closer than `separation_m` (when > 0) or at the same
/// spot. Horizontal (x/y) distance: the drones take off vertically, so that is how close they
/// fly. `Err` is (field, reason) for the later drone of the pair, in the registry's (name)
/// order.
fn check_start_separation(registry: &Registry, separation_m: f64) -> Result<(), (String, String)> {
    let drones: Vec<&RobotEntry> = registry.flyable().collect();
    for (j, b) in drones.iter().enumerate() {
        for a in &drones[..j] {
            let [ax, ay, _] = a.initial_position;
            let [bx, by, _] = b.initial_position;
            let d = (bx - ax).hypot(by - ay);
            let same_spot = d < SAME_SPOT_M;
            if !(same_spot || d < separation_m) {
                continue;
            }
            let apart = format!("{d:.3} m from {} (horizontal x/y distance)", a.name);
            let reason = if same_spot {
                format!("{apart}: two drones cannot start at the same spot")
            } else {
                format!("{apart}, closer than lab.separation_m = {separation_m} m")
            };
            return Err((format!("robots.{}.initial_position", b.name), reason));
        }
    }
    Ok(())
}

impl FleetFile {
    /// Every setting as a ROS parameter (dotted names, sorted; see [`crate::parameters`]).
    pub fn parameters(&self) -> Vec<crate::Parameter> {
        crate::parameters::flatten(&self.settings)
    }

    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Self::from_yaml(&text, path)
    }

    pub fn from_yaml(text: &str, path: &Path) -> Result<Self, ConfigError> {
        Self::from_yaml_with(text, path, &[])
    }

    /// Loads `path` with parameter overrides (`--ros-args -p lab.flight_height_m:=0.8`)
    /// applied before validation: an override is checked as the file's own setting would be.
    pub fn load_with(path: &Path, overrides: &[crate::Parameter]) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Self::from_yaml_with(&text, path, overrides)
    }

    /// [`FleetFile::from_yaml`] with parameter overrides (see [`FleetFile::load_with`]).
    pub fn from_yaml_with(
        text: &str,
        path: &Path,
        overrides: &[crate::Parameter],
    ) -> Result<Self, ConfigError> {
        let invalid = |field: &str, reason: String| ConfigError::Invalid {
            file: path.to_path_buf(),
            field: field.to_string(),
            reason,
        };
        let located = |e: serde_path_to_error::Error<serde_yaml_ng::Error>| {
            let p = e.path().to_string();
            let mut reason = e.into_inner().to_string();
            if !overrides.is_empty() {
                let names: Vec<&str> = overrides.iter().map(|p| p.name.as_str()).collect();
                reason = format!("{reason} (with parameter overrides {})", names.join(", "));
            }
            invalid(if p == "." { "(top level)" } else { &p }, reason)
        };
        let raw: Raw = if overrides.is_empty() {
            serde_path_to_error::deserialize(serde_yaml_ng::Deserializer::from_str(text))
                .map_err(located)?
        } else {
            let mut root: serde_yaml_ng::Value =
                serde_yaml_ng::from_str(text).map_err(|e| invalid("(top level)", e.to_string()))?;
            crate::parameters::apply_overrides(&mut root, overrides, path)?;
            serde_path_to_error::deserialize(root).map_err(located)?
        };
        let settings =
            serde_yaml_ng::to_value(&raw).map_err(|e| invalid("(top level)", e.to_string()))?;
        let model = raw.params.to_model().map_err(|e| {
            invalid(
                &format!("params.{}", e.field),
                format!("{} (got {})", e.reason, e.value),
            )
        })?;
        let controller: ControllerParams = raw.controller.into();
        controller.validate().map_err(|e| {
            invalid(
                &format!("controller.{}", e.field),
                format!("{} (got {})", e.reason, e.value),
            )
        })?;
        let f = &raw.fleet;
        if !(f.rate_hz.is_finite() && f.rate_hz > 0.0 && f.rate_hz <= 1000.0) {
            return Err(invalid("fleet.rate_hz", "must be in (0, 1000]".into()));
        }
        if !(f.pose_timeout_s.is_finite() && f.pose_timeout_s > 0.0) {
            return Err(invalid(
                "fleet.pose_timeout_s",
                "must be finite and > 0".into(),
            ));
        }
        f.pose_settings()
            .validate(f.pose_timeout_s)
            .map_err(|(field, r)| invalid(field, r))?;
        if f.respawn.tries > MAX_RESPAWN_TRIES {
            return Err(invalid(
                "fleet.respawn.tries",
                format!(
                    "must be at most {MAX_RESPAWN_TRIES} (got {}): a node that keeps dying \
                     needs a person",
                    f.respawn.tries
                ),
            ));
        }
        let b = f.respawn.backoff_s;
        if !(b.is_finite() && (0.0..=MAX_RESPAWN_BACKOFF_S).contains(&b)) {
            return Err(invalid(
                "fleet.respawn.backoff_s",
                format!("must be in [0, {MAX_RESPAWN_BACKOFF_S}] s (got {b})"),
            ));
        }
        let lab = raw.lab;
        if !(lab.scale.is_finite() && lab.scale > 0.0) {
            return Err(invalid("lab.scale", "must be finite and > 0".into()));
        }
        if !(lab.flight_height_m.is_finite() && lab.flight_height_m > 0.0) {
            return Err(invalid(
                "lab.flight_height_m",
                "must be finite and > 0".into(),
            ));
        }
        if !(lab.origin.iter().all(|v| v.is_finite()) && lab.heading_rad.is_finite()) {
            return Err(invalid("lab.origin", "must be finite".into()));
        }
        if !(lab.separation_m.is_finite() && lab.separation_m >= 0.0) {
            return Err(invalid(
                "lab.separation_m",
                "must be finite and >= 0 (0 turns the guard off)".into(),
            ));
        }
        if !(lab.max_speed_mps.is_finite()
            && lab.max_speed_mps > 0.0
            && lab.max_speed_mps <= MAX_LAB_SPEED_MPS)
        {
            return Err(invalid(
                "lab.max_speed_mps",
                format!(
                    "must be in (0, {MAX_LAB_SPEED_MPS}] m/s (got {})",
                    lab.max_speed_mps
                ),
            ));
        }
        if let Some(g) = lab.arena {
            if !(0..3).all(|k| g.min[k].is_finite() && g.max[k].is_finite() && g.min[k] < g.max[k])
            {
                return Err(invalid(
                    "lab.arena",
                    "min must be below max on every axis".into(),
                ));
            }
        }
        lab.moving_frame
            .validate()
            .map_err(|(f, r)| invalid(f, r))?;
        let h = lab.command_hold_s;
        if !(h.is_finite() && (MIN_COMMAND_HOLD_S..=MAX_COMMAND_HOLD_S).contains(&h)) {
            return Err(invalid(
                "lab.command_hold_s",
                format!(
                    "must be in [{MIN_COMMAND_HOLD_S}, {MAX_COMMAND_HOLD_S}] s (got {h}): the \
                     watchdog hovers a drone after 0.25 s without commands and lands it then"
                ),
            ));
        }
        if lab.frame == FrameMode::Moving && lab.arena.is_none() {
            return Err(invalid(
                "lab.frame",
                "`moving` keeps the flock at the arena's centre: give `lab.arena`".into(),
            ));
        }
        if let Some(g) = lab.arena {
            // The formation flies at this height: outside the fence every drone would land.
            let h = lab.flight_height_m;
            if !(g.min[2] < h && h < g.max[2]) {
                return Err(invalid(
                    "lab.flight_height_m",
                    format!(
                        "{h} m is not inside the arena's z range ({}, {}) m",
                        g.min[2], g.max[2]
                    ),
                ));
            }
        }
        let fs = lab.full_state;
        if !(fs.max_lead_m.is_finite() && fs.max_lead_m > 0.0) {
            return Err(invalid(
                "lab.full_state.max_lead_m",
                "must be finite and > 0".into(),
            ));
        }
        if !(fs.max_yaw_lead_rad.is_finite()
            && fs.max_yaw_lead_rad > 0.0
            && fs.max_yaw_lead_rad < std::f64::consts::PI)
        {
            return Err(invalid(
                "lab.full_state.max_yaw_lead_rad",
                "must be in (0, π) rad".into(),
            ));
        }
        let m = &raw.mock;
        if let Some(fw) = &m.firmware {
            if !(fw.natural_hz.is_finite() && fw.natural_hz > 0.0) {
                return Err(invalid(
                    "mock.firmware.natural_hz",
                    "must be finite and > 0".into(),
                ));
            }
            if !(fw.damping.is_finite() && fw.damping > 0.0) {
                return Err(invalid(
                    "mock.firmware.damping",
                    "must be finite and > 0".into(),
                ));
            }
            if !(fw.connect_s.is_finite() && fw.connect_s >= 0.0) {
                return Err(invalid(
                    "mock.firmware.connect_s",
                    "must be finite and >= 0".into(),
                ));
            }
        }
        if !(m.tau_s.is_finite() && m.tau_s > 0.0) {
            return Err(invalid("mock.tau_s", "must be finite and > 0".into()));
        }
        if !(m.drop_rate.is_finite() && (0.0..1.0).contains(&m.drop_rate)) {
            return Err(invalid("mock.drop_rate", "must be in [0, 1)".into()));
        }
        if !(m.noise_m.is_finite()
            && m.noise_m >= 0.0
            && m.latency_s.is_finite()
            && m.latency_s >= 0.0)
        {
            return Err(invalid(
                "mock",
                "noise_m and latency_s must be finite and >= 0".into(),
            ));
        }
        let registry = match (&raw.crazyflies, &raw.robots) {
            (Some(_), Some(_)) => {
                return Err(invalid(
                    "crazyflies",
                    "give either `crazyflies` (a file) or inline `robots`, not both".into(),
                ))
            }
            (Some(rel), None) => {
                let full = path.parent().map_or_else(|| rel.clone(), |d| d.join(rel));
                Registry::load(&full)?
            }
            (None, Some(_)) => {
                // Re-serialise just the crazyswarm2 sections so the registry sees its own layout.
                let mut map = serde_yaml_ng::Mapping::new();
                for (k, v) in [
                    ("fileversion", &raw.fileversion),
                    ("robots", &raw.robots),
                    ("robot_types", &raw.robot_types),
                    ("all", &raw.all),
                ] {
                    if let Some(v) = v {
                        map.insert(k.into(), v.clone());
                    }
                }
                let text =
                    serde_yaml_ng::to_string(&map).map_err(|e| invalid("robots", e.to_string()))?;
                Registry::from_yaml_str(&text, path)?
            }
            (None, None) => {
                return Err(invalid(
                    "robots",
                    "no drones: give `crazyflies` or `robots`".into(),
                ))
            }
        };
        if registry.flyable().next().is_none() {
            return Err(invalid("robots", "no enabled drone".into()));
        }
        check_start_separation(&registry, lab.separation_m).map_err(|(f, r)| invalid(&f, r))?;
        if let Some(b) = &raw.mock.battery {
            let (lo, hi) = BATTERY_RANGE_V;
            let in_range = |v: f64| v.is_finite() && (lo..=hi).contains(&v);
            for (field, v) in [
                ("mock.battery.start_v", b.start_v),
                ("mock.battery.empty_v", b.empty_v),
                ("mock.battery.fail_v", b.fail_v),
            ] {
                if !in_range(v) {
                    return Err(invalid(
                        field,
                        format!("must be in [{lo}, {hi}] V (got {v})"),
                    ));
                }
            }
            if !(b.drain_v_per_s.is_finite() && b.drain_v_per_s >= 0.0) {
                return Err(invalid(
                    "mock.battery.drain_v_per_s",
                    "must be finite and >= 0".into(),
                ));
            }
            for (name, t) in &b.fail {
                if !(t.is_finite() && *t >= 0.0) {
                    return Err(invalid(
                        &format!("mock.battery.fail.{name}"),
                        "must be finite and >= 0 s".into(),
                    ));
                }
                if !registry.flyable().any(|r| r.name == *name) {
                    return Err(invalid(
                        &format!("mock.battery.fail.{name}"),
                        "no enabled drone of that name".into(),
                    ));
                }
            }
        }
        Ok(Self {
            path: path.to_path_buf(),
            fleet: raw.fleet,
            params: raw.params,
            model,
            controller_config: raw.controller,
            controller,
            lab,
            mock: raw.mock,
            registry,
            settings,
        })
    }

    /// The enabled drones, in file order.
    pub fn drones(&self) -> Vec<&RobotEntry> {
        self.registry.flyable().collect()
    }

    /// Control period, s.
    pub fn dt(&self) -> f64 {
        1.0 / self.fleet.rate_hz
    }
}
