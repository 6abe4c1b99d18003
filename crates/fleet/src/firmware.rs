//! What the Crazyflie firmware can track: the setpoint type the bridge streams
//! ([`SetpointKind`], fleet file `lab.setpoint`), the firmware's `stabilizer.controller`
//! ([`FirmwareController`]) and the rule joining them ([`check_setpoint`]), which the bridge
//! applies to every drone before take-off.
//!
//! Read in crazyflie-firmware: `crtp_commander_generic.c` decodes a velocity-world packet into
//! `mode.x/y/z = modeVelocity` and a full-state packet into `modeAbs` position with velocity
//! and acceleration feed-forward and an absolute attitude quaternion. The PID position
//! controller (`position_controller_pid.c`) handles both modes. Mellinger
//! (`controller_mellinger.c`) and Lee (`controller_lee.c`) compute their error from the
//! setpoint's *position*: with a velocity-only setpoint they report an unknown mode
//! combination, hold its z (0) and leave x/y unregulated. Every controller tracks full state.

use serde::{Deserialize, Serialize};

/// The streamed setpoint the bridge flies formation with (`lab.setpoint`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SetpointKind {
    /// `cmd_full_state`: a position reference advanced by the commanded velocity, with velocity
    /// feed-forward and yaw. Tracked by every firmware controller, by crazyswarm2 before
    /// 1.0.4 and by its `sim` backend: the default, because it works in the most labs.
    #[default]
    FullState,
    /// `cmd_velocity_world`: world-frame velocity and yaw rate. PID only, crazyswarm2 ≥ 1.0.4,
    /// not its `sim` backend.
    VelocityWorld,
    /// `cmd_hover`: body-frame velocity, yaw rate and an absolute height. PID only.
    Hover,
}

impl SetpointKind {
    /// The fleet-file spelling.
    pub fn as_str(&self) -> &'static str {
        match self {
            SetpointKind::FullState => "full_state",
            SetpointKind::VelocityWorld => "velocity_world",
            SetpointKind::Hover => "hover",
        }
    }
    /// The crazyswarm2 topic below the drone's namespace.
    pub fn topic(&self) -> &'static str {
        match self {
            SetpointKind::FullState => "cmd_full_state",
            SetpointKind::VelocityWorld => "cmd_velocity_world",
            SetpointKind::Hover => "cmd_hover",
        }
    }
}

/// `stabilizer.controller` of the Crazyflie firmware.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FirmwareController {
    /// 0: auto-select; PID unless the firmware was built with another default.
    AutoSelect,
    /// 1: cascaded PID.
    Pid,
    /// 2: Mellinger.
    Mellinger,
    /// 3: INDI.
    Indi,
    /// 4: Brescianini.
    Brescianini,
    /// 5: Lee.
    Lee,
}

impl FirmwareController {
    /// From the parameter's value; `Err` names the value when it is no known controller.
    pub fn from_param(v: f64) -> Result<Self, String> {
        const ALL: [FirmwareController; 6] = [
            FirmwareController::AutoSelect,
            FirmwareController::Pid,
            FirmwareController::Mellinger,
            FirmwareController::Indi,
            FirmwareController::Brescianini,
            FirmwareController::Lee,
        ];
        let c = ALL
            .into_iter()
            .find(|c| f64::from(c.param()) == v)
            .ok_or_else(|| format!("stabilizer.controller {v} is no known controller"))?;
        Ok(c)
    }
    /// The parameter's value.
    pub fn param(&self) -> u8 {
        match self {
            Self::AutoSelect => 0,
            Self::Pid => 1,
            Self::Mellinger => 2,
            Self::Indi => 3,
            Self::Brescianini => 4,
            Self::Lee => 5,
        }
    }
    /// Name as the firmware prints it.
    pub fn name(&self) -> &'static str {
        match self {
            Self::AutoSelect => "auto-select (PID)",
            Self::Pid => "PID",
            Self::Mellinger => "Mellinger",
            Self::Indi => "INDI",
            Self::Brescianini => "Brescianini",
            Self::Lee => "Lee",
        }
    }
    /// Whether this controller tracks `kind`. Velocity modes are trusted to PID only (the
    /// stock auto-select resolves to PID); everything tracks full state.
    pub fn tracks(&self, kind: SetpointKind) -> bool {
        match kind {
            SetpointKind::FullState => true,
            SetpointKind::VelocityWorld | SetpointKind::Hover => {
                matches!(self, Self::Pid | Self::AutoSelect)
            }
        }
    }
}

impl std::fmt::Display for FirmwareController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({})", self.name(), self.param())
    }
}

/// Where the bridge learnt a drone's controller.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ControllerSource {
    /// Read from the drone (crazyswarm2's parameter, crazyflie-lib's param API).
    Firmware,
    /// The lab file's `firmware_params.stabilizer.controller` (after precedence), which
    /// crazyswarm2 writes to the drone when it connects.
    LabFile(String),
}

impl std::fmt::Display for ControllerSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ControllerSource::Firmware => f.write_str("read from the drone"),
            ControllerSource::LabFile(field) => write!(f, "from the lab file's `{field}`"),
        }
    }
}

/// A drone whose controller cannot track the fleet's setpoint type.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "drone {drone}: stabilizer.controller is {controller} ({source_}), which does not track \
     `lab.setpoint: {setpoint}` ({topic}); fix: set `lab.setpoint: full_state` (tracked by every \
     controller) or `firmware_params: {{stabilizer: {{controller: 1}}}}` (PID) in the lab file",
    setpoint = .setpoint.as_str(),
    topic = .setpoint.topic()
)]
pub struct SetpointRefused {
    /// Drone name.
    pub drone: String,
    /// Its controller.
    pub controller: FirmwareController,
    /// Where that came from.
    pub source_: ControllerSource,
    /// The fleet's setpoint type.
    pub setpoint: SetpointKind,
}

/// The controller the bridge should assume for one drone: the firmware's answer when it gave
/// one, else the lab file's. `None`: neither knows (the firmware default, auto-select, is then
/// in effect).
pub fn effective_controller(
    firmware: Option<FirmwareController>,
    lab_file: Option<(FirmwareController, String)>,
) -> Option<(FirmwareController, ControllerSource)> {
    match (firmware, lab_file) {
        (Some(c), _) => Some((c, ControllerSource::Firmware)),
        (None, Some((c, field))) => Some((c, ControllerSource::LabFile(field))),
        (None, None) => None,
    }
}

/// The pre-flight rule: `Err` when the drone's known controller cannot track `setpoint`.
/// An unknown controller passes (the firmware's auto-select is PID): the caller warns.
pub fn check_setpoint(
    drone: &str,
    controller: Option<(FirmwareController, ControllerSource)>,
    setpoint: SetpointKind,
) -> Result<(), SetpointRefused> {
    match controller {
        Some((c, source_)) if !c.tracks(setpoint) => Err(SetpointRefused {
            drone: drone.to_owned(),
            controller: c,
            source_,
            setpoint,
        }),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_state_is_tracked_by_every_controller_velocity_by_pid_only() {
        for p in 0..=5 {
            let c = FirmwareController::from_param(f64::from(p)).expect("known");
            assert_eq!(c.param(), p);
            assert!(c.tracks(SetpointKind::FullState), "{c}");
            let pid_like = p <= 1;
            assert_eq!(c.tracks(SetpointKind::VelocityWorld), pid_like, "{c}");
            assert_eq!(c.tracks(SetpointKind::Hover), pid_like, "{c}");
        }
        assert!(FirmwareController::from_param(6.0).is_err());
        assert!(FirmwareController::from_param(1.5).is_err());
    }

    #[test]
    fn mellinger_with_velocity_is_refused_naming_drone_controller_and_fix() {
        let lab = Some((
            FirmwareController::Mellinger,
            "all.firmware_params.stabilizer.controller".to_owned(),
        ));
        let c = effective_controller(None, lab.clone());
        let e = check_setpoint("cf3", c.clone(), SetpointKind::VelocityWorld)
            .expect_err("Mellinger cannot track velocity");
        let text = e.to_string();
        for part in [
            "cf3",
            "Mellinger (2)",
            "all.firmware_params.stabilizer.controller",
            "cmd_velocity_world",
            "lab.setpoint: full_state",
        ] {
            assert!(text.contains(part), "{part} missing from: {text}");
        }
        assert!(check_setpoint("cf3", c, SetpointKind::FullState).is_ok());
        let fw = effective_controller(Some(FirmwareController::Pid), lab);
        assert_eq!(
            fw.as_ref().map(|(c, s)| (*c, s.clone())),
            Some((FirmwareController::Pid, ControllerSource::Firmware)),
            "the drone's own answer wins over the file"
        );
        assert!(check_setpoint("cf3", fw, SetpointKind::VelocityWorld).is_ok());
        assert!(check_setpoint("cf3", None, SetpointKind::VelocityWorld).is_ok());
    }
}
