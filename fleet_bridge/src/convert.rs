//! Pure conversions between ROS messages and the bridge's SI types. Unit and sign conventions
//! come from [`crate::mapping`]; this module only moves fields.

use crate::command::{DronePose, UnicycleCommand};
use crate::mapping::{
    crazyswarm2_hover_yaw_rate, crazyswarm2_velocity_world_yaw_rate,
    crazyswarm2_velocity_world_yaw_rate_radps, Crazyswarm2Server, HoverSetpoint,
    VelocityWorldSetpoint,
};
use crate::safety::DroneHealth;
use crate::sequencer::FlightPhase;
use msg::anseroids_msgs::msg::DroneHealth as DroneHealthMsg;
use msg::builtin_interfaces::msg::{Duration as RosDuration, Time};
use msg::crazyflie_interfaces::msg::{Hover, Status, VelocityWorld};
use msg::crazyflie_interfaces::srv::{LandRequest, NotifySetpointsStopRequest, TakeoffRequest};
use msg::geometry_msgs::msg::{Point, Pose, PoseStamped, Quaternion, Twist, Vector3};
use msg::std_msgs::msg::Header;

/// Frame id of every pose the suite publishes (crazyswarm2's lab frame, ENU).
pub const WORLD_FRAME: &str = "world";

/// Type of the `/emergency_stop` topic (any message = stop): the generated `std_msgs/msg/Empty`.
pub use msg::std_msgs::msg::Empty as StdEmpty;

/// Lowest battery voltage taken as a real reading, V. A 1S LiPo (Crazyflie) browns out near
/// 3.0 V; anything far below is a wrong-type message on the topic or a sensor glitch (see
/// [`battery_from_status`]).
pub const BATTERY_PLAUSIBLE_MIN_V: f64 = 2.5;
/// Highest battery voltage taken as a real reading, V (a charging 1S cell reads ≤ 4.4 V).
pub const BATTERY_PLAUSIBLE_MAX_V: f64 = 5.0;

/// Why a `crazyflie_interfaces/Status` gave no battery reading.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum BatteryError {
    /// NaN/inf, or outside [`BATTERY_PLAUSIBLE_MIN_V`, `BATTERY_PLAUSIBLE_MAX_V`].
    #[error("implausible battery voltage {0} V")]
    Implausible(f64),
}

/// Battery voltage (V) of a plausible reading; `Err` for NaN/inf or a value outside
/// [`BATTERY_PLAUSIBLE_MIN_V`, `BATTERY_PLAUSIBLE_MAX_V`]. The range check matters: DDS
/// implementations that match topics by name only (RustDDS) hand a subscriber any message on
/// `/<id>/status`, and another type's bytes decode to a tiny or huge "voltage" that must not
/// land the drone.
pub fn battery_voltage_checked(volts: f64) -> Result<f64, BatteryError> {
    if volts.is_finite() && (BATTERY_PLAUSIBLE_MIN_V..=BATTERY_PLAUSIBLE_MAX_V).contains(&volts) {
        Ok(volts)
    } else {
        Err(BatteryError::Implausible(volts))
    }
}

/// Battery voltage (V) from crazyswarm2's `/<id>/status`; see [`battery_voltage_checked`].
pub fn battery_from_status(m: &Status) -> Result<f64, BatteryError> {
    battery_voltage_checked(f64::from(m.battery_voltage))
}

/// Below this the firmware's power manager reports LOW_POWER, V (`PM_BAT_LOW_VOLTAGE`).
pub const PM_LOW_POWER_V: f64 = 3.2;

/// A `crazyflie_interfaces/Status` as crazyswarm2 publishes it, for the mock fleet: battery
/// `volts` (V), `pm_state` BATTERY (LOW_POWER below [`PM_LOW_POWER_V`]), supervisor "can fly"
/// and, when `flying`, "is flying"; radio counters 0.
pub fn status_msg(volts: f64, flying: bool, stamp: Time) -> Status {
    let mut supervisor_info = Status::SUPERVISOR_INFO_CAN_FLY;
    if flying {
        supervisor_info |= Status::SUPERVISOR_INFO_IS_FLYING;
    }
    Status {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        supervisor_info,
        battery_voltage: volts as f32,
        pm_state: if volts < PM_LOW_POWER_V {
            Status::PM_STATE_LOW_POWER
        } else {
            Status::PM_STATE_BATTERY
        },
        ..Status::default()
    }
}

/// Twist from a controller (`linear.x` forward speed m/s, `angular.z` turn rate rad/s CCW+,
/// model plane) → unicycle command. `None` if either field is NaN/inf.
pub fn twist_to_command(t: &Twist) -> Option<UnicycleCommand> {
    let c = UnicycleCommand {
        v_mps: t.linear.x,
        omega_radps: t.angular.z,
    };
    c.is_finite().then_some(c)
}

/// Why a pose message was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum PoseError {
    /// A position or orientation component is NaN/inf.
    #[error("non-finite pose")]
    NonFinite,
    /// The quaternion has (near) zero norm: no orientation.
    #[error("zero quaternion")]
    ZeroQuaternion,
}

/// Yaw (rad, CCW about +z, wrapped to (-π, π]) of a quaternion; any norm > 0 works.
pub fn yaw_from_quaternion(q: &Quaternion) -> f64 {
    (2.0 * (q.w * q.z + q.x * q.y)).atan2(1.0 - 2.0 * (q.y * q.y + q.z * q.z))
}

/// Level attitude with heading `yaw` (rad, CCW about +z): `(0, 0, sin ψ/2, cos ψ/2)`.
pub fn quaternion_from_yaw(yaw: f64) -> Quaternion {
    let (s, c) = (0.5 * yaw).sin_cos();
    Quaternion {
        x: 0.0,
        y: 0.0,
        z: s,
        w: c,
    }
}

/// PoseStamped (lab frame, m) → bridge pose; rejects NaN/inf and zero quaternions.
pub fn pose_from_msg(m: &PoseStamped) -> Result<DronePose, PoseError> {
    let p = &m.pose.position;
    let q = &m.pose.orientation;
    let all = [p.x, p.y, p.z, q.x, q.y, q.z, q.w];
    if !all.iter().all(|v| v.is_finite()) {
        return Err(PoseError::NonFinite);
    }
    let n2 = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w;
    if n2 < 1e-12 {
        return Err(PoseError::ZeroQuaternion);
    }
    // Normalise first so the yaw formula is exact for unnormalised input.
    let n = n2.sqrt();
    let qn = Quaternion {
        x: q.x / n,
        y: q.y / n,
        z: q.z / n,
        w: q.w / n,
    };
    Ok(DronePose {
        x: p.x,
        y: p.y,
        z: p.z,
        yaw: yaw_from_quaternion(&qn),
    })
}

/// Bridge pose (lab ENU, m, yaw rad) → PoseStamped in frame `world` stamped `stamp`.
pub fn pose_to_msg(p: &DronePose, stamp: Time) -> PoseStamped {
    PoseStamped {
        header: Header {
            stamp,
            frame_id: WORLD_FRAME.to_owned(),
        },
        pose: Pose {
            position: Point {
                x: p.x,
                y: p.y,
                z: p.z,
            },
            orientation: quaternion_from_yaw(p.yaw),
        },
    }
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
fn reason_name(r: crate::safety::SafetyReason) -> &'static str {
    use crate::safety::SafetyReason as R;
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
    }
}

/// SI setpoint → `crazyflie_interfaces/VelocityWorld` (vel m/s lab ENU; yaw_rate deg/s with the
/// sign `server` needs, see [`crate::mapping`]). Header left for the sender to stamp.
pub fn velocity_world_to_msg(
    sp: &VelocityWorldSetpoint,
    server: Crazyswarm2Server,
) -> VelocityWorld {
    VelocityWorld {
        header: Header::default(),
        vel: Vector3 {
            x: sp.vx_mps,
            y: sp.vy_mps,
            z: sp.vz_mps,
        },
        yaw_rate: crazyswarm2_velocity_world_yaw_rate(sp.yaw_rate_radps, server),
    }
}

/// `VelocityWorld` as a `server` would execute it → SI setpoint; `None` if non-finite.
pub fn velocity_world_from_msg(
    m: &VelocityWorld,
    server: Crazyswarm2Server,
) -> Option<VelocityWorldSetpoint> {
    let sp = VelocityWorldSetpoint {
        vx_mps: m.vel.x,
        vy_mps: m.vel.y,
        vz_mps: m.vel.z,
        yaw_rate_radps: crazyswarm2_velocity_world_yaw_rate_radps(m.yaw_rate, server),
    };
    [sp.vx_mps, sp.vy_mps, sp.vz_mps, sp.yaw_rate_radps]
        .iter()
        .all(|v| v.is_finite())
        .then_some(sp)
}

/// SI hover setpoint → `crazyflie_interfaces/Hover` (body m/s, yaw_rate rad/s CCW+, z m).
pub fn hover_to_msg(sp: &HoverSetpoint) -> Hover {
    Hover {
        header: Header::default(),
        vx: sp.vx_body_mps as f32,
        vy: sp.vy_body_mps as f32,
        yaw_rate: crazyswarm2_hover_yaw_rate(sp.yaw_rate_radps),
        z_distance: sp.z_m as f32,
    }
}

/// `Hover` → SI hover setpoint; `None` if non-finite.
pub fn hover_from_msg(m: &Hover) -> Option<HoverSetpoint> {
    let sp = HoverSetpoint {
        vx_body_mps: f64::from(m.vx),
        vy_body_mps: f64::from(m.vy),
        yaw_rate_radps: f64::from(m.yaw_rate),
        z_m: f64::from(m.z_distance),
    };
    [sp.vx_body_mps, sp.vy_body_mps, sp.yaw_rate_radps, sp.z_m]
        .iter()
        .all(|v| v.is_finite())
        .then_some(sp)
}

/// Takeoff request: group 0 (this drone), absolute height m, duration s.
pub fn takeoff_request(height_m: f64, duration_s: f64) -> TakeoffRequest {
    TakeoffRequest {
        group_mask: 0,
        height: height_m as f32,
        duration: RosDuration::from_secs_f64(duration_s),
    }
}

/// Land request: group 0, target height m, duration s.
pub fn land_request(height_m: f64, duration_s: f64) -> LandRequest {
    LandRequest {
        group_mask: 0,
        height: height_m as f32,
        duration: RosDuration::from_secs_f64(duration_s),
    }
}

/// Notify-setpoints-stop request: group 0, remain valid ms.
pub fn notify_request(remain_valid_ms: u32) -> NotifySetpointsStopRequest {
    NotifySetpointsStopRequest {
        group_mask: 0,
        remain_valid_millisecs: remain_valid_ms,
    }
}

/// A ROS duration in seconds (NaN-free: `sec`/`nanosec` are integers).
pub fn duration_secs(d: &RosDuration) -> f64 {
    f64::from(d.sec) + f64::from(d.nanosec) * 1e-9
}

/// Wall-clock stamp (ns since the Unix epoch), as ROS' system clock gives it.
pub fn wall_stamp() -> Time {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i64);
    Time::from_nanos(nanos)
}

/// `stamp` moved back by `secs` s (for measurement times before publication).
pub fn stamp_minus(stamp: Time, secs: f64) -> Time {
    Time::from_nanos(stamp.to_nanos() - (secs * 1e9).round() as i64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::command::DroneId;
    use crate::safety::{SafetyReason, SentKind};
    use std::f64::consts::{FRAC_PI_2, PI};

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
    fn pose_round_trips_through_quaternion_from_yaw() {
        for yaw in [0.0, 0.3, FRAC_PI_2, -2.5, PI] {
            let p = DronePose {
                x: 1.0,
                y: -2.0,
                z: 0.5,
                yaw,
            };
            let m = pose_to_msg(&p, Time::from_nanos(1_500_000_000));
            assert_eq!(m.header.frame_id, "world");
            assert_eq!(
                (m.header.stamp.sec, m.header.stamp.nanosec),
                (1, 500_000_000)
            );
            let q = &m.pose.orientation;
            assert!(
                (q.z - (yaw / 2.0).sin()).abs() < 1e-12 && (q.w - (yaw / 2.0).cos()).abs() < 1e-12
            );
            let back = pose_from_msg(&m).ok().unwrap_or_default();
            let dy = crate::mapping::wrap_angle(back.yaw - yaw);
            assert!(dy.abs() < 1e-9, "yaw {yaw} came back as {}", back.yaw);
            assert_eq!((back.x, back.y, back.z), (1.0, -2.0, 0.5));
        }
    }

    #[test]
    fn recorded_mocap_pose_with_unnormalised_quaternion_gives_its_yaw() {
        // 90° CCW, quaternion scaled by 2 (as some mocap bridges send it)
        let mut m = PoseStamped::default();
        m.pose.orientation = Quaternion {
            x: 0.0,
            y: 0.0,
            z: 2.0 * (PI / 4.0).sin(),
            w: 2.0 * (PI / 4.0).cos(),
        };
        let p = pose_from_msg(&m).ok().unwrap_or_default();
        assert!((p.yaw - FRAC_PI_2).abs() < 1e-9, "{p:?}");
    }

    #[test]
    fn bad_poses_are_rejected() {
        let mut m = pose_to_msg(&DronePose::default(), Time::default());
        m.pose.position.y = f64::INFINITY;
        assert_eq!(pose_from_msg(&m), Err(PoseError::NonFinite));
        let mut m = pose_to_msg(&DronePose::default(), Time::default());
        m.pose.orientation = Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 0.0,
        };
        assert_eq!(pose_from_msg(&m), Err(PoseError::ZeroQuaternion));
    }

    #[test]
    fn health_maps_phase_reason_and_unknowns() {
        let h = DroneHealth {
            id: DroneId::from("cf3"),
            phase: FlightPhase::Formation { since: 1.0 },
            battery_v: Some(3.9),
            link_ok: true,
            last_command_age_s: Some(0.02),
            reason: Some(SafetyReason::GeofenceClip),
            last_error: None,
            sent: SentKind::VelocityWorld,
            active: true,
        };
        let m = health_to_msg(&h, Time::from_nanos(7));
        assert_eq!(m.drone_id, "cf3");
        assert_eq!(m.state, DroneHealthMsg::STATE_FLYING);
        assert!((m.battery_voltage - 3.9).abs() < 1e-6);
        assert!(m.link_ok);
        assert_eq!(m.last_command_age_s, 0.02);
        assert_eq!(m.reason, "geofence_clip");
        assert_eq!(m.header.stamp.nanosec, 7);

        let lost = DroneHealth {
            phase: FlightPhase::Lost,
            battery_v: None,
            link_ok: false,
            last_command_age_s: None,
            reason: Some(SafetyReason::LinkLost),
            last_error: Some("drone cf3: timed out after 1 s".into()),
            ..h
        };
        let m = health_to_msg(&lost, Time::default());
        assert_eq!(m.state, DroneHealthMsg::STATE_FAILED);
        assert!(m.battery_voltage.is_nan() && m.last_command_age_s.is_nan());
        assert_eq!(m.reason, "link_lost: drone cf3: timed out after 1 s");
        assert_eq!(phase_to_state(FlightPhase::EmergencyStopped), 6);
        assert_eq!(
            phase_to_state(FlightPhase::TakingOff { accepted_at: None }),
            1
        );
    }

    #[test]
    fn velocity_world_message_round_trips_per_server_convention() {
        let sp = VelocityWorldSetpoint {
            vx_mps: 0.4,
            vy_mps: 0.0,
            vz_mps: -0.1,
            yaw_rate_radps: 0.5,
        };
        let m = velocity_world_to_msg(&sp, Crazyswarm2Server::Cflib);
        assert!(
            (m.yaw_rate - 28.647_89).abs() < 1e-3,
            "cflib: +28.65 deg/s, got {}",
            m.yaw_rate
        );
        let back = velocity_world_from_msg(&m, Crazyswarm2Server::Cflib);
        assert!(back.is_some_and(|b| (b.yaw_rate_radps - 0.5).abs() < 1e-6 && b.vx_mps == 0.4));
        let cpp = velocity_world_to_msg(&sp, Crazyswarm2Server::Cpp);
        assert!(cpp.yaw_rate < 0.0, "cpp legacy packet: negated");
        let back = velocity_world_from_msg(&cpp, Crazyswarm2Server::Cpp);
        assert!(back.is_some_and(|b| (b.yaw_rate_radps - 0.5).abs() < 1e-6));
        let mut bad = m;
        bad.vel.y = f64::NAN;
        assert!(velocity_world_from_msg(&bad, Crazyswarm2Server::Cflib).is_none());
    }

    #[test]
    fn hover_and_requests_carry_si_values() {
        let h = hover_to_msg(&HoverSetpoint::hold(0.5));
        assert_eq!((h.vx, h.vy, h.yaw_rate, h.z_distance), (0.0, 0.0, 0.0, 0.5));
        assert_eq!(hover_from_msg(&h), Some(HoverSetpoint::hold(0.5)));
        let t = takeoff_request(0.5, 2.5);
        assert_eq!((t.group_mask, t.height), (0, 0.5));
        assert_eq!((t.duration.sec, t.duration.nanosec), (2, 500_000_000));
        assert!((duration_secs(&t.duration) - 2.5).abs() < 1e-12);
        assert_eq!(land_request(0.0, 3.0).duration.sec, 3);
        assert_eq!(notify_request(100).remain_valid_millisecs, 100);
        assert_eq!(
            stamp_minus(Time::from_nanos(2_000_000_000), 0.5).to_nanos(),
            1_500_000_000
        );
    }
}
