//! Reads crazyswarm2's `crazyflies.yaml` as crazyswarm2 1.0.5 reads it: `fileversion` 1, 2 or
//! 3 (absent: 1, as its `launch.py` assumes), each with its own keys.
//!
//! | key | fileversion |
//! |---|---|
//! | `robot_types.<type>.motion_capture.enabled` (true: librigidbodytracker) | 1 |
//! | `robot_types.<type>.motion_capture.tracking` (`librigidbodytracker` \| `vendor`) | 2, 3 |
//! | `reference_frame` (robot, type, `all`) | 3 |
//! | everything else below | 1, 2, 3 |
//!
//! - `robots.<name>`: `enabled`, `uri`, `initial_position`, `type`, `id` (virtual objects
//!   only), `battery`, `firmware_params`, `firmware_logging`, `reference_frame`;
//! - `robot_types.<type>`: `connection` (`crazyflie`, the default, or `none`: a virtual object,
//!   tracked but never connected), `motion_capture` (`marker`, `dynamics` and the version's
//!   key above), `big_quad`, `battery`, `firmware_params`, `firmware_logging`,
//!   `reference_frame`;
//! - `all`: `firmware_params`, `firmware_logging`, `reference_frame`, `broadcasts`
//!   (`num_repeats`, `delay_between_repeats_ms`), `battery`;
//! - `firmware_logging`: `enabled`, `default_topics` (`pose`, `scan`, `odom`, `status`, each
//!   `{frequency}` in whole Hz), `custom_topics.<topic>` (`frequency`, `vars`);
//! - `firmware_params.<group>.<name>`: a number.
//!
//! Any other key, or a key of another fileversion, is refused with the file, the field and the
//! reason ([`ConfigError::Invalid`]). Validated besides: `uri`
//! (`radio://<n>/<channel>/<250K|1M|2M>/<10 hex digits>` or `usb://<n>`) on every Crazyflie,
//! `id` (0–255) on every virtual object, `initial_position` (three finite numbers, m, lab
//! ENU), `type` (must name a `robot_types` entry) and battery thresholds (V). Precedence is
//! robot > type > all.
//!
//! Crazyflies (`connection: crazyflie`) are [`Registry::robots`]; the enabled ones are the
//! flown fleet ([`Registry::flyable`]). Virtual objects (`connection: none`) are
//! [`Registry::virtual_objects`], never flown; [`Registry::obstacles`] lists the enabled ones.
//!
//! What a file may leave out but crazyswarm2 needs to run it (its `launch.py` and cpp server
//! stop without it), and what the bridge needs from it, is listed in
//! [`Registry::crazyswarm2_gaps`] rather than refused: the mock and direct-radio backends never
//! hand the file to crazyswarm2.
//!
//! Every robot's name (enabled or not, virtual or not) must be a ROS name token, see
//! [`check_robot_name`]: it becomes the drone's ROS namespace (`/<name>/pose`) and the name of
//! its folder in a run's output, so a name such as `../../x` or `cf/1` is refused at load.

use crate::firmware::FirmwareController;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::num::NonZeroU32;
use std::path::Path;

pub use model::config::ConfigError;

/// Fileversions crazyswarm2 1.0.5 reads.
pub const FILEVERSIONS: [u32; 3] = [1, 2, 3];

#[derive(Debug, Deserialize, Default, Clone, Copy)]
#[serde(deny_unknown_fields)]
struct RawBattery {
    voltage_warning: Option<f64>,
    voltage_critical: Option<f64>,
}

/// `firmware_params.<group>.<name>: number`.
type RawParams = BTreeMap<String, BTreeMap<String, f64>>;

// Parsed so that its keys and types are checked; crazyswarm2 reads it, the suite does not.
#[allow(dead_code)]
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTopic {
    /// Hz; crazyswarm2's cpp server reads it as an integer.
    frequency: NonZeroU32,
}

// Parsed so that its keys and types are checked; crazyswarm2 reads it, the suite does not.
#[allow(dead_code)]
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCustomTopic {
    frequency: NonZeroU32,
    vars: Vec<String>,
}

// Parsed so that its keys and types are checked; crazyswarm2 reads it, the suite does not.
#[allow(dead_code)]
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawDefaultTopics {
    pose: Option<RawTopic>,
    scan: Option<RawTopic>,
    odom: Option<RawTopic>,
    status: Option<RawTopic>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawLogging {
    enabled: Option<bool>,
    #[serde(default)]
    default_topics: Option<RawDefaultTopics>,
    #[serde(default)]
    #[allow(dead_code)] // checked, read by crazyswarm2 only
    custom_topics: BTreeMap<String, RawCustomTopic>,
}

/// The settings robots, types and `all` share (precedence robot > type > all). Each raw
/// struct spells them out (serde's `flatten` would defeat `deny_unknown_fields` and the field
/// paths in errors) and lends them through this.
#[derive(Clone, Copy, Default)]
struct Level<'a> {
    battery: Option<&'a RawBattery>,
    firmware_params: Option<&'a RawParams>,
    firmware_logging: Option<&'a RawLogging>,
    reference_frame: Option<&'a str>,
}

macro_rules! level_of {
    ($t:ty) => {
        impl $t {
            fn level(&self) -> Level<'_> {
                Level {
                    battery: self.battery.as_ref(),
                    firmware_params: self.firmware_params.as_ref(),
                    firmware_logging: self.firmware_logging.as_ref(),
                    reference_frame: self.reference_frame.as_deref(),
                }
            }
        }
    };
}
level_of!(RawRobot);
level_of!(RawType);
level_of!(RawAll);

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRobot {
    enabled: Option<bool>,
    uri: Option<String>,
    id: Option<u8>,
    initial_position: Option<Vec<f64>>,
    #[serde(rename = "type")]
    robot_type: Option<String>,
    battery: Option<RawBattery>,
    firmware_params: Option<RawParams>,
    firmware_logging: Option<RawLogging>,
    reference_frame: Option<String>,
}

/// How a rigid body is tracked by `motion_capture_tracking`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Tracking {
    /// Frame-by-frame from the marker point cloud (`marker`, `dynamics`, `initial_position`).
    Librigidbodytracker,
    /// By the motion-capture vendor's software, by rigid-body name.
    Vendor,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMotionCapture {
    /// Fileversion 1.
    enabled: Option<bool>,
    /// Fileversion 2 and 3.
    tracking: Option<Tracking>,
    marker: Option<String>,
    dynamics: Option<String>,
}

/// `robot_types.<type>.connection`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
enum Connection {
    #[default]
    Crazyflie,
    None,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawType {
    connection: Option<Connection>,
    motion_capture: Option<RawMotionCapture>,
    #[allow(dead_code)] // checked, read by crazyswarm2 only
    big_quad: Option<bool>,
    battery: Option<RawBattery>,
    firmware_params: Option<RawParams>,
    firmware_logging: Option<RawLogging>,
    reference_frame: Option<String>,
}

// Parsed so that its keys and types are checked; crazyswarm2 reads it, the suite does not.
#[allow(dead_code)]
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBroadcasts {
    num_repeats: Option<u32>,
    delay_between_repeats_ms: Option<u32>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawAll {
    #[allow(dead_code)] // checked, read by crazyswarm2 only
    broadcasts: Option<RawBroadcasts>,
    battery: Option<RawBattery>,
    firmware_params: Option<RawParams>,
    firmware_logging: Option<RawLogging>,
    reference_frame: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    fileversion: Option<u32>,
    #[serde(default)]
    robots: BTreeMap<String, RawRobot>,
    #[serde(default)]
    robot_types: BTreeMap<String, RawType>,
    #[serde(default)]
    all: Option<RawAll>,
}

/// Longest robot name accepted, characters (a ROS name token; also a file-name component).
pub const MAX_ROBOT_NAME_LEN: usize = 63;

/// Checks that `name` is usable as a drone id: a ROS name token (`^[A-Za-z][A-Za-z0-9_]*$`, no
/// `__`, not ending in `_`) of at most [`MAX_ROBOT_NAME_LEN`] characters. `Err` carries the reason.
///
/// The id is a ROS namespace and a folder name under a run's output, so anything else (`/`,
/// `.`, `-`, a leading digit, an empty name) would either fail in ROS or escape that folder.
pub fn check_robot_name(name: &str) -> Result<(), String> {
    let rule = "a drone id must match ^[A-Za-z][A-Za-z0-9_]*$ (a ROS name token)";
    let Some(first) = name.chars().next() else {
        return Err(format!("empty name: {rule}"));
    };
    if name.chars().count() > MAX_ROBOT_NAME_LEN {
        return Err(format!(
            "{} characters, more than {MAX_ROBOT_NAME_LEN}",
            name.chars().count()
        ));
    }
    if !first.is_ascii_alphabetic() {
        return Err(format!("{name:?} does not start with a letter: {rule}"));
    }
    if let Some(c) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '_'))
    {
        return Err(format!("{name:?} contains {c:?}: {rule}"));
    }
    if name.contains("__") {
        return Err(format!("{name:?} contains `__` (reserved in ROS names)"));
    }
    if name.ends_with('_') {
        return Err(format!("{name:?} ends with `_` (not a ROS name token)"));
    }
    Ok(())
}

/// Radio data rate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Datarate {
    /// 250 kbit/s.
    Dr250K,
    /// 1 Mbit/s.
    Dr1M,
    /// 2 Mbit/s.
    Dr2M,
}

/// A validated Crazyflie link URI.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CrazyflieUri {
    /// `radio://<radio>/<channel>/<rate>/<address>`.
    Radio {
        /// Crazyradio index on this machine.
        radio: u32,
        /// Channel 0–125.
        channel: u8,
        /// Data rate.
        datarate: Datarate,
        /// 5-byte address.
        address: [u8; 5],
        /// Original text (passed to crazyflie-lib as is).
        text: String,
    },
    /// `usb://<n>`.
    Usb {
        /// Index.
        index: u32,
        /// Original text.
        text: String,
    },
}

impl CrazyflieUri {
    /// Parse and validate; `Err` carries the reason.
    pub fn parse(s: &str) -> Result<Self, String> {
        if let Some(rest) = s.strip_prefix("usb://") {
            let index = rest
                .parse::<u32>()
                .map_err(|_| format!("usb index {rest:?} is not a number"))?;
            return Ok(CrazyflieUri::Usb {
                index,
                text: s.to_owned(),
            });
        }
        let rest = s.strip_prefix("radio://").ok_or_else(|| {
            format!("{s:?} is not radio://<n>/<channel>/<250K|1M|2M>/<address> or usb://<n>")
        })?;
        let rest = rest.split('?').next().unwrap_or(rest);
        let parts: Vec<&str> = rest.split('/').collect();
        let [radio, channel, rate, addr] = parts.as_slice() else {
            return Err(format!(
                "{s:?}: expected 4 parts after radio:// (radio/channel/rate/address)"
            ));
        };
        let radio = radio
            .parse::<u32>()
            .map_err(|_| format!("{s:?}: radio index {radio:?} is not a number"))?;
        let channel = channel
            .parse::<u8>()
            .ok()
            .filter(|c| *c <= 125)
            .ok_or_else(|| format!("{s:?}: channel {channel:?} is not 0..=125"))?;
        let datarate = match *rate {
            "250K" => Datarate::Dr250K,
            "1M" => Datarate::Dr1M,
            "2M" => Datarate::Dr2M,
            other => return Err(format!("{s:?}: data rate {other:?} is not 250K, 1M or 2M")),
        };
        if addr.len() != 10 || !addr.chars().all(|c| c.is_ascii_hexdigit()) {
            return Err(format!("{s:?}: address {addr:?} is not 10 hex digits"));
        }
        let mut address = [0u8; 5];
        for (i, b) in address.iter_mut().enumerate() {
            *b = u8::from_str_radix(&addr[2 * i..2 * i + 2], 16)
                .map_err(|e| format!("{s:?}: address: {e}"))?;
        }
        Ok(CrazyflieUri::Radio {
            radio,
            channel,
            datarate,
            address,
            text: s.to_owned(),
        })
    }
    /// The URI text.
    pub fn as_str(&self) -> &str {
        match self {
            CrazyflieUri::Radio { text, .. } | CrazyflieUri::Usb { text, .. } => text,
        }
    }
}

/// One Crazyflie (`connection: crazyflie`) after precedence (robot > type > all) is applied.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotEntry {
    /// Name (`cf231`), also the ROS namespace.
    pub name: String,
    /// `enabled` (true when not written).
    pub enabled: bool,
    /// Link URI.
    pub uri: CrazyflieUri,
    /// Start position, m, lab ENU.
    pub initial_position: [f64; 3],
    /// `type` key.
    pub robot_type: String,
    /// Battery warning voltage, V.
    pub battery_warning_v: Option<f64>,
    /// Battery critical voltage, V.
    pub battery_critical_v: Option<f64>,
    /// `firmware_params.stabilizer.controller` after precedence and the field it came from
    /// (crazyswarm2 writes it to the drone on connect); None when no level sets it.
    pub controller: Option<(FirmwareController, String)>,
}

/// A virtual object: a robot whose type has `connection: none`. crazyswarm2 tracks it (its
/// pose reaches TF and the drones' firmware under `id`) but never connects to it.
#[derive(Debug, Clone, PartialEq)]
pub struct VirtualObject {
    /// Name, also its rigid body's name in motion capture.
    pub name: String,
    /// `enabled` (true when not written).
    pub enabled: bool,
    /// `id`, the number the drones' firmware knows it by.
    pub id: u8,
    /// Start position, m, lab ENU (librigidbodytracker's first guess).
    pub initial_position: [f64; 3],
    /// `type` key.
    pub robot_type: String,
    /// How motion capture tracks it (None: its type has no `motion_capture`).
    pub tracking: Option<Tracking>,
}

/// Something crazyswarm2 1.0.5 (or the bridge flying through it) needs that a file left out.
/// Loading does not refuse these; see [`Registry::crazyswarm2_gaps`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Crazyswarm2Gap {
    /// Field path, as in [`ConfigError::Invalid`].
    pub field: String,
    /// What is missing and what breaks without it.
    pub reason: String,
}

impl std::fmt::Display for Crazyswarm2Gap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "field `{}`: {}", self.field, self.reason)
    }
}

/// The parsed registry.
#[derive(Debug, Clone, PartialEq)]
pub struct Registry {
    /// `fileversion` as written (None: absent, read as 1; see [`Registry::version`]).
    pub fileversion: Option<u32>,
    /// Crazyflies, enabled or not, in name order.
    pub robots: Vec<RobotEntry>,
    /// Virtual objects (`connection: none`), enabled or not, in name order.
    pub virtual_objects: Vec<VirtualObject>,
    /// What crazyswarm2 would need before it can run this file as its `crazyflies.yaml`, with
    /// the bridge flying through it (`/<name>/pose` logged, the PID controller); empty when
    /// the file can be handed to it as it is.
    pub crazyswarm2_gaps: Vec<Crazyswarm2Gap>,
}

/// `(field, reason)` of a refusal, before the file name is attached.
type Refusal = (String, String);

/// Refuses the keys the file's fileversion does not have.
fn check_version_keys(version: u32, raw: &RawFile) -> Result<(), Refusal> {
    for (t, ty) in &raw.robot_types {
        let Some(mc) = &ty.motion_capture else {
            continue;
        };
        let at = format!("robot_types.{t}.motion_capture");
        if version == 1 && mc.tracking.is_some() {
            return Err((
                format!("{at}.tracking"),
                "fileversion 1 reads motion_capture.enabled (true: librigidbodytracker, \
                 false: vendor); `tracking` needs fileversion 2 or 3"
                    .into(),
            ));
        }
        if version >= 2 && mc.enabled.is_some() {
            return Err((
                format!("{at}.enabled"),
                format!(
                    "fileversion {version} reads motion_capture.tracking \
                     (librigidbodytracker | vendor); `enabled` is the fileversion 1 key \
                     (enabled: true is tracking: librigidbodytracker)"
                ),
            ));
        }
    }
    if version < 3 {
        let levels = raw
            .all
            .iter()
            .map(|a| ("all".to_owned(), a.level()))
            .chain(
                raw.robot_types
                    .iter()
                    .map(|(t, ty)| (format!("robot_types.{t}"), ty.level())),
            )
            .chain(
                raw.robots
                    .iter()
                    .map(|(n, r)| (format!("robots.{n}"), r.level())),
            );
        for (at, level) in levels {
            if level.reference_frame.is_some() {
                return Err((
                    format!("{at}.reference_frame"),
                    format!(
                        "needs fileversion 3 (this file is {version}): crazyswarm2's cflib and \
                         sim servers read reference_frame only from fileversion 3 on"
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// `[x, y, z]`, finite.
fn position(name: &str, pos: Option<&[f64]>) -> Result<[f64; 3], Refusal> {
    let field = format!("robots.{name}.initial_position");
    let pos = pos.ok_or_else(|| (field.clone(), "missing".to_owned()))?;
    let &[x, y, z] = pos else {
        return Err((
            field,
            format!("expected 3 numbers [x, y, z] in m, got {}", pos.len()),
        ));
    };
    for (i, v) in [x, y, z].iter().enumerate() {
        if !v.is_finite() {
            return Err((format!("{field}[{i}]"), format!("{v} is not finite")));
        }
    }
    Ok([x, y, z])
}

/// How `ty` is tracked in `version` (None: no motion_capture or no tracking key).
fn tracking_of(version: u32, ty: &RawType) -> Option<Tracking> {
    let mc = ty.motion_capture.as_ref()?;
    if version == 1 {
        mc.enabled.map(|on| {
            if on {
                Tracking::Librigidbodytracker
            } else {
                Tracking::Vendor
            }
        })
    } else {
        mc.tracking
    }
}

/// What crazyswarm2 1.0.5 needs of robot `name` that the file left out (see
/// [`Registry::crazyswarm2_gaps`]).
fn gaps_of(
    version: u32,
    name: &str,
    r: &RawRobot,
    t: &str,
    ty: &RawType,
    levels: &[Level<'_>; 3],
    gaps: &mut Vec<Crazyswarm2Gap>,
) {
    let mut gap = |field: String, reason: &str| {
        let g = Crazyswarm2Gap {
            field,
            reason: reason.to_owned(),
        };
        // A type's gap is found once per robot of that type; list it once.
        if !gaps.contains(&g) {
            gaps.push(g);
        }
    };
    if r.enabled.is_none() {
        gap(
            format!("robots.{name}.enabled"),
            "not written: crazyswarm2's launch.py reads `enabled` of every robot",
        );
    }
    if r.enabled == Some(false) {
        return;
    }
    let key = if version == 1 { "enabled" } else { "tracking" };
    let mc_at = format!("robot_types.{t}.motion_capture");
    match &ty.motion_capture {
        None => gap(
            mc_at,
            "missing: crazyswarm2's launch.py reads the motion_capture of every enabled \
             robot's type",
        ),
        Some(mc) => {
            if tracking_of(version, ty).is_none() {
                gap(
                    format!("{mc_at}.{key}"),
                    "missing: crazyswarm2's launch.py reads it for every enabled robot",
                );
            }
            if tracking_of(version, ty) == Some(Tracking::Librigidbodytracker) {
                for (f, v) in [("marker", &mc.marker), ("dynamics", &mc.dynamics)] {
                    if v.is_none() {
                        gap(
                            format!("{mc_at}.{f}"),
                            "missing: librigidbodytracker needs the marker and dynamics",
                        );
                    }
                }
            }
        }
    }
    if ty.connection == Some(Connection::None) {
        return;
    }
    let logging = |get: fn(&RawLogging) -> Option<bool>| {
        levels.iter().find_map(|l| l.firmware_logging.and_then(get))
    };
    match logging(|l| l.enabled) {
        None => gap(
            format!("robots.{name}.firmware_logging.enabled"),
            "not set on the robot, its type or all: crazyswarm2's cpp server stops without it",
        ),
        Some(false) => gap(
            format!("robots.{name}.firmware_logging.enabled"),
            "false (after precedence): crazyswarm2 then publishes no /<name>/pose, which the \
             bridge flies by",
        ),
        Some(true) => {
            let pose = logging(|l| {
                l.default_topics
                    .as_ref()
                    .and_then(|d| d.pose.as_ref())
                    .map(|_| true)
            });
            if pose.is_none() {
                gap(
                    format!("robots.{name}.firmware_logging.default_topics.pose"),
                    "not set on the robot, its type or all: crazyswarm2 then publishes no \
                     /<name>/pose, which the bridge flies by",
                );
            }
        }
    }
    let controller = levels.iter().find_map(|l| {
        l.firmware_params
            .and_then(|p| p.get("stabilizer"))
            .and_then(|s| s.get("controller"))
    });
    if controller.is_none() {
        gap(
            format!("robots.{name}.firmware_params.stabilizer.controller"),
            "not set on the robot, its type or all: the firmware's auto-select is then in \
             effect; set it (1 PID tracks every setpoint type; Mellinger 2 and Lee 5 only \
             full_state) so the bridge's pre-flight check knows it",
        );
    }
}

impl Registry {
    /// Read and parse a file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Self::from_yaml_str(&text, path)
    }
    /// Parse YAML text; `file` is only used in error messages.
    pub fn from_yaml_str(text: &str, file: &Path) -> Result<Self, ConfigError> {
        let de = serde_yaml_ng::Deserializer::from_str(text);
        let raw: RawFile = serde_path_to_error::deserialize(de).map_err(|e| {
            let field = e.path().to_string();
            let mut reason = e.inner().to_string();
            // `connection` where crazyswarm2 does not look for it: say where it belongs.
            let on_robot = field.starts_with("robots.") && field.matches('.').count() == 2;
            if field.ends_with(".connection") && (on_robot || field == "all.connection") {
                reason = format!(
                    "crazyswarm2 reads `connection` from robot_types.<type> only (`none` there \
                     makes a virtual object); here it would be ignored ({reason})"
                );
            }
            ConfigError::Invalid {
                file: file.to_path_buf(),
                field,
                reason,
            }
        })?;
        Self::from_raw(raw, file).map_err(|(field, reason)| ConfigError::Invalid {
            file: file.to_path_buf(),
            field,
            reason,
        })
    }

    fn from_raw(raw: RawFile, file: &Path) -> Result<Self, Refusal> {
        let version = match raw.fileversion {
            Some(v) if FILEVERSIONS.contains(&v) => v,
            Some(v) => {
                return Err((
                    "fileversion".into(),
                    format!("{v} is not supported (crazyswarm2 reads 1, 2 and 3)"),
                ))
            }
            None => {
                tracing::warn!(
                    file = %file.display(),
                    "no fileversion; reading as fileversion 1, as crazyswarm2's launch.py does"
                );
                1
            }
        };
        check_version_keys(version, &raw)?;
        let no_all = RawAll::default();
        let all = raw.all.as_ref().unwrap_or(&no_all);
        let mut robots = Vec::new();
        let mut virtual_objects = Vec::new();
        let mut crazyswarm2_gaps = Vec::new();
        for (name, r) in &raw.robots {
            // Before anything else: the name goes into field paths, topics and folder names.
            check_robot_name(name).map_err(|e| (format!("robots.{name}"), e))?;
            let at = |f: &str| format!("robots.{name}.{f}");
            let initial_position = position(name, r.initial_position.as_deref())?;
            let robot_type = r
                .robot_type
                .clone()
                .ok_or_else(|| (at("type"), "missing".to_owned()))?;
            let ty = raw.robot_types.get(&robot_type).ok_or_else(|| {
                (
                    at("type"),
                    format!("{robot_type:?} is not defined under robot_types"),
                )
            })?;
            let levels = [r.level(), ty.level(), all.level()];
            gaps_of(
                version,
                name,
                r,
                &robot_type,
                ty,
                &levels,
                &mut crazyswarm2_gaps,
            );
            let enabled = r.enabled.unwrap_or(true);
            if ty.connection.unwrap_or_default() == Connection::None {
                if r.uri.is_some() {
                    return Err((
                        at("uri"),
                        format!(
                            "{robot_type:?} has connection: none (a virtual object, never \
                             connected); remove the uri or give the robot a Crazyflie type"
                        ),
                    ));
                }
                let id = r.id.ok_or_else(|| {
                    (
                        at("id"),
                        "missing: a virtual object (connection: none) needs an id, 0-255"
                            .to_owned(),
                    )
                })?;
                virtual_objects.push(VirtualObject {
                    name: name.clone(),
                    enabled,
                    id,
                    initial_position,
                    robot_type,
                    tracking: tracking_of(version, ty),
                });
                continue;
            }
            if r.id.is_some() {
                return Err((
                    at("id"),
                    "only a virtual object (connection: none) has an id; a Crazyflie's comes \
                     from its uri"
                        .into(),
                ));
            }
            let uri_text = r
                .uri
                .as_deref()
                .ok_or_else(|| (at("uri"), "missing".to_owned()))?;
            let uri = CrazyflieUri::parse(uri_text).map_err(|e| (at("uri"), e))?;
            let pick = |f: fn(&RawBattery) -> Option<f64>| {
                levels.iter().find_map(|l| l.battery.and_then(f))
            };
            let warning = pick(|b| b.voltage_warning);
            let critical = pick(|b| b.voltage_critical);
            for (f, v) in [("voltage_warning", warning), ("voltage_critical", critical)] {
                if let Some(v) = v {
                    if !(v.is_finite() && v > 0.0 && v < 10.0) {
                        return Err((
                            format!("robots.{name}.battery.{f} (after precedence)"),
                            format!("{v} V is not in (0, 10)"),
                        ));
                    }
                }
            }
            let level_names = [
                format!("robots.{name}"),
                format!("robot_types.{robot_type}"),
                "all".to_owned(),
            ];
            let controller = levels
                .iter()
                .zip(&level_names)
                .find_map(|(l, at)| {
                    let v = l
                        .firmware_params
                        .and_then(|p| p.get("stabilizer"))
                        .and_then(|s| s.get("controller"))?;
                    Some((*v, format!("{at}.firmware_params.stabilizer.controller")))
                })
                .map(|(v, field)| match FirmwareController::from_param(v) {
                    Ok(c) => Ok((c, field)),
                    Err(e) => Err((field, e)),
                })
                .transpose()?;
            robots.push(RobotEntry {
                name: name.clone(),
                enabled,
                uri,
                initial_position,
                robot_type,
                battery_warning_v: warning,
                battery_critical_v: critical,
                controller,
            });
        }
        Ok(Registry {
            fileversion: raw.fileversion,
            robots,
            virtual_objects,
            crazyswarm2_gaps,
        })
    }

    /// The fileversion the file is read as (absent: 1, as crazyswarm2's launch.py assumes).
    pub fn version(&self) -> u32 {
        self.fileversion.unwrap_or(1)
    }

    /// Enabled Crazyflies: the fleet the bridge flies. Virtual objects are never in it.
    pub fn flyable(&self) -> impl Iterator<Item = &RobotEntry> {
        self.robots.iter().filter(|r| r.enabled)
    }

    /// Enabled virtual objects (`connection: none`): tracked things the drones must keep
    /// clear of, with their names (motion capture's rigid bodies) and initial positions.
    pub fn obstacles(&self) -> impl Iterator<Item = &VirtualObject> {
        self.virtual_objects.iter().filter(|o| o.enabled)
    }
}
