//! The bridge's own topics ↔ its types: `/<id>/cmd_vel` (Twist) → [`UnicycleCommand`],
//! [`DroneHealth`] → `/<id>/health` (`anseroids_msgs/DroneHealth`). Pure; `crate::ros` publishes.

use crate::command::UnicycleCommand;
use crate::safety::{DroneHealth, SafetyReason};
use crate::sequencer::FlightPhase;
use msg::anseroids_msgs::msg::DroneHealth as DroneHealthMsg;
use msg::builtin_interfaces::msg::Time;
use msg::geometry_msgs::msg::Twist;
use msg::std_msgs::msg::Header;

/// Type of the `/emergency_stop` topic (any message = stop): the generated `std_msgs/msg/Empty`.
pub use msg::std_msgs::msg::Empty as StdEmpty;
/// Twist from a controller (`linear.x` forward speed m/s, `angular.z` turn rate rad/s CCW+,
/// model plane) → unicycle command. `None` if either field is NaN/inf.
pub fn twist_to_command(t: &Twist) -> Option<UnicycleCommand> {
    let c = UnicycleCommand {
        v_mps: t.linear.x,
        omega_radps: t.angular.z,
    };
    c.is_finite().then_some(c)
}

/// `DroneHealth.state` for a flight phase.
pub fn phase_to_state(p: FlightPhase) -> u8 {
    match p {
        FlightPhase::Idle => DroneHealthMsg::STATE_IDLE,
        FlightPhase::TakingOff { .. } => DroneHealthMsg::STATE_TAKING_OFF,
        FlightPhase::Hovering => DroneHealthMsg::STATE_HOVERING,
        FlightPhase::Formation { .. } => DroneHealthMsg::STATE_FLYING,
        FlightPhase::Landing { .. } => DroneHealthMsg::STATE_LANDING,
        FlightPhase::Landed => DroneHealthMsg::STATE_LANDED,
        FlightPhase::EmergencyStopped => DroneHealthMsg::STATE_EMERGENCY,
        FlightPhase::Lost => DroneHealthMsg::STATE_FAILED,
    }
}

/// Short name of a safety reason (the `DroneHealth.reason` prefix).
fn reason_name(r: SafetyReason) -> &'static str {
    use SafetyReason as R;
    match r {
        R::WatchdogHover => "watchdog_hover",
        R::WatchdogLand => "watchdog_land",
        R::GeofenceClip => "geofence_clip",
        R::SeparationClip => "separation_clip",
        R::GeofenceLand => "geofence_land",
        R::LowBattery => "low_battery",
        R::LinkLost => "link_lost",
        R::EmergencyStop => "emergency_stop",
        R::Abort => "abort",
        R::Finished => "finished",
        R::NoPose => "no_pose",
        R::CommandLimited => "command_limited",
        R::PreflightRefused => "preflight_refused",
    }
}

/// Bridge health → `anseroids_msgs/DroneHealth`. Unknown battery voltage and "no command yet"
/// are NaN. `reason` is the safety reason's snake_case name, then `": "` and the last backend
/// error if there is one; `""` when nominal.
pub fn health_to_msg(h: &DroneHealth, stamp: Time) -> DroneHealthMsg {
    let reason = match (h.reason, &h.last_error) {
        (None, None) => String::new(),
        (Some(r), None) => reason_name(r).to_owned(),
        (None, Some(e)) => format!("backend_error: {e}"),
        (Some(r), Some(e)) => format!("{}: {e}", reason_name(r)),
    };
    DroneHealthMsg {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        drone_id: h.id.to_string(),
        state: phase_to_state(h.phase),
        battery_voltage: h.battery_v.map_or(f32::NAN, |v| v as f32),
        link_ok: h.link_ok,
        last_command_age_s: h.last_command_age_s.unwrap_or(f64::NAN),
        reason,
        limited_commands: clamp_u32(h.faults.limited_commands),
        intruder_commands: clamp_u32(h.faults.intruder_commands),
        outlier_poses: clamp_u32(h.faults.outlier_poses),
        impostor_poses: clamp_u32(h.faults.impostor_poses),
        pose_rate_hz: h.pose_rate_hz.unwrap_or(f64::NAN),
    }
}

fn clamp_u32(n: u64) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::safety::SentKind;
    use crazyswarm2::DroneId;

    #[test]
    fn twist_maps_forward_speed_and_ccw_turn_rate_and_rejects_nan() {
        let mut t = Twist::default();
        t.linear.x = 0.4;
        t.angular.z = 0.5;
        t.linear.y = 9.0; // ignored: a unicycle has no sideways speed
        assert_eq!(
            twist_to_command(&t),
            Some(UnicycleCommand {
                v_mps: 0.4,
                omega_radps: 0.5
            })
        );
        t.angular.z = f64::NAN;
        assert_eq!(twist_to_command(&t), None);
    }

    #[test]
    fn health_maps_phase_reason_and_unknowns() {
        let h = DroneHealth {
            id: DroneId::from("cf3"),
            phase: FlightPhase::Formation {
                since: node_kit::MonoTime(1.0),
            },
            battery_v: Some(3.9),
            link_ok: true,
            last_command_age_s: Some(0.02),
            reason: Some(SafetyReason::GeofenceClip),
            last_error: None,
            sent: SentKind::VelocityWorld,
            active: true,
            faults: crate::safety::FaultCounts {
                limited_commands: 2,
                intruder_commands: 3,
                outlier_poses: 4,
                impostor_poses: 5,
            },
            pose_rate_hz: Some(118.0),
        };
        let m = health_to_msg(&h, Time::from_nanos(7));
        assert_eq!(m.pose_rate_hz, 118.0);
        assert_eq!(m.drone_id, "cf3");
        assert_eq!(m.state, DroneHealthMsg::STATE_FLYING);
        assert!((m.battery_voltage - 3.9).abs() < 1e-6);
        assert!(m.link_ok);
        assert_eq!(m.last_command_age_s, 0.02);
        assert_eq!(m.reason, "geofence_clip");
        assert_eq!(m.header.stamp.nanosec, 7);
        assert_eq!(
            (
                m.limited_commands,
                m.intruder_commands,
                m.outlier_poses,
                m.impostor_poses
            ),
            (2, 3, 4, 5)
        );

        let lost = DroneHealth {
            phase: FlightPhase::Lost,
            battery_v: None,
            link_ok: false,
            last_command_age_s: None,
            reason: Some(SafetyReason::LinkLost),
            last_error: Some("drone cf3: timed out after 1 s".into()),
            pose_rate_hz: None,
            ..h
        };
        let m = health_to_msg(&lost, Time::default());
        assert_eq!(m.state, DroneHealthMsg::STATE_FAILED);
        assert!(m.pose_rate_hz.is_nan(), "no rate yet");
        assert!(m.battery_voltage.is_nan() && m.last_command_age_s.is_nan());
        assert_eq!(m.reason, "link_lost: drone cf3: timed out after 1 s");
        assert_eq!(phase_to_state(FlightPhase::EmergencyStopped), 6);
        assert_eq!(
            phase_to_state(FlightPhase::TakingOff { accepted_at: None }),
            1
        );
    }
}
