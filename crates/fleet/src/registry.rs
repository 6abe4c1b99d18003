//! Reads crazyswarm2's `crazyflies.yaml` (fileversion 3) as a lab has it.
//!
//! Unknown keys are **accepted** in the crazyswarm2 sections (firmware_params, firmware_logging,
//! motion_capture details, …): a lab's file must parse as it is. What the bridge uses is
//! validated: `robots.<name>.uri` (`radio://<n>/<channel>/<250K|1M|2M>/<10 hex digits>` or
//! `usb://<n>`), `initial_position` (three finite numbers, m, lab ENU), `type` (must name a
//! `robot_types` entry), and battery thresholds (V). Precedence is robot > type > all.
//!
//! Every robot's name (enabled or not) must be a ROS name token, see [`check_robot_name`]: it
//! becomes the drone's ROS namespace (`/<name>/pose`) and the name of its folder in a run's
//! output, so a name such as `../../x` or `cf/1` is refused at load.

use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

pub use model::config::ConfigError;

#[derive(Debug, Deserialize, Default)]
struct RawBattery {
    voltage_warning: Option<f64>,
    voltage_critical: Option<f64>,
}

#[derive(Debug, Deserialize)]
struct RawRobot {
    #[serde(default = "yes")]
    enabled: bool,
    uri: Option<String>,
    initial_position: Option<Vec<f64>>,
    #[serde(rename = "type")]
    robot_type: Option<String>,
    connection: Option<String>,
    battery: Option<RawBattery>,
}

fn yes() -> bool {
    true
}

#[derive(Debug, Deserialize, Default)]
struct RawSection {
    connection: Option<String>,
    battery: Option<RawBattery>,
}

#[derive(Debug, Deserialize)]
struct RawFile {
    fileversion: Option<u32>,
    #[serde(default)]
    robots: BTreeMap<String, RawRobot>,
    #[serde(default)]
    robot_types: BTreeMap<String, RawSection>,
    #[serde(default)]
    all: Option<RawSection>,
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

/// One robot after precedence (robot > type > all) is applied.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotEntry {
    /// Name (`cf231`), also the ROS namespace.
    pub name: String,
    /// `enabled`.
    pub enabled: bool,
    /// Link URI.
    pub uri: CrazyflieUri,
    /// Start position, m, lab ENU.
    pub initial_position: [f64; 3],
    /// `type` key.
    pub robot_type: String,
    /// `connection` (`crazyflie` default; `none` = virtual object).
    pub connection: String,
    /// Battery warning voltage, V.
    pub battery_warning_v: Option<f64>,
    /// Battery critical voltage, V.
    pub battery_critical_v: Option<f64>,
}

/// The parsed registry.
#[derive(Debug, Clone, PartialEq)]
pub struct Registry {
    /// `fileversion` if present.
    pub fileversion: Option<u32>,
    /// Robots in name order.
    pub robots: Vec<RobotEntry>,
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
        let raw: RawFile =
            serde_path_to_error::deserialize(de).map_err(|e| ConfigError::Invalid {
                file: file.to_path_buf(),
                field: e.path().to_string(),
                reason: e.inner().to_string(),
            })?;
        let invalid = |field: String, reason: String| ConfigError::Invalid {
            file: file.to_path_buf(),
            field,
            reason,
        };
        match raw.fileversion {
            Some(3) => {}
            None => {
                tracing::warn!(file = %file.display(), "no fileversion; reading as fileversion 3")
            }
            Some(v) => {
                return Err(invalid(
                    "fileversion".into(),
                    format!("{v} is not supported (expected 3)"),
                ))
            }
        }
        let all = raw.all.unwrap_or_default();
        let mut robots = Vec::with_capacity(raw.robots.len());
        for (name, r) in raw.robots {
            // Before anything else: the name goes into field paths, topics and folder names.
            check_robot_name(&name).map_err(|e| invalid(format!("robots.{name}"), e))?;
            let at = |f: &str| format!("robots.{name}.{f}");
            let uri_text = r
                .uri
                .as_deref()
                .ok_or_else(|| invalid(at("uri"), "missing".into()))?;
            let uri = CrazyflieUri::parse(uri_text).map_err(|e| invalid(at("uri"), e))?;
            let pos = r
                .initial_position
                .as_deref()
                .ok_or_else(|| invalid(at("initial_position"), "missing".into()))?;
            let [x, y, z] = pos else {
                return Err(invalid(
                    at("initial_position"),
                    format!("expected 3 numbers [x, y, z] in m, got {}", pos.len()),
                ));
            };
            for (i, v) in [x, y, z].iter().enumerate() {
                if !v.is_finite() {
                    return Err(invalid(
                        format!("robots.{name}.initial_position[{i}]"),
                        format!("{v} is not finite"),
                    ));
                }
            }
            let robot_type = r
                .robot_type
                .clone()
                .ok_or_else(|| invalid(at("type"), "missing".into()))?;
            let ty = raw.robot_types.get(&robot_type).ok_or_else(|| {
                invalid(
                    at("type"),
                    format!("{robot_type:?} is not defined under robot_types"),
                )
            })?;
            let pick = |f: fn(&RawBattery) -> Option<f64>| {
                r.battery
                    .as_ref()
                    .and_then(f)
                    .or(ty.battery.as_ref().and_then(f))
                    .or(all.battery.as_ref().and_then(f))
            };
            let warning = pick(|b| b.voltage_warning);
            let critical = pick(|b| b.voltage_critical);
            for (f, v) in [("voltage_warning", warning), ("voltage_critical", critical)] {
                if let Some(v) = v {
                    if !(v.is_finite() && v > 0.0 && v < 10.0) {
                        return Err(invalid(
                            format!("robots.{name}.battery.{f} (after precedence)"),
                            format!("{v} V is not in (0, 10)"),
                        ));
                    }
                }
            }
            let connection = r
                .connection
                .clone()
                .or(ty.connection.clone())
                .or(all.connection.clone())
                .unwrap_or_else(|| "crazyflie".to_owned());
            robots.push(RobotEntry {
                name,
                enabled: r.enabled,
                uri,
                initial_position: [*x, *y, *z],
                robot_type,
                connection,
                battery_warning_v: warning,
                battery_critical_v: critical,
            });
        }
        Ok(Registry {
            fileversion: raw.fileversion,
            robots,
        })
    }
    /// Enabled robots that are real Crazyflies (`connection: crazyflie`).
    pub fn flyable(&self) -> impl Iterator<Item = &RobotEntry> {
        self.robots
            .iter()
            .filter(|r| r.enabled && r.connection == "crazyflie")
    }
}
