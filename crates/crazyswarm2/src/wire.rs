//! crazyswarm2's messages ↔ the SI types of this crate: setpoint topics, high-level service
//! requests and `/<id>/status` battery readings (stamps: `ros_io::convert`). Unit and sign conventions come from
//! [`crate::firmware_units`]; this module only moves fields.

use crate::firmware_units::{
    crazyswarm2_hover_yaw_rate, crazyswarm2_velocity_world_yaw_rate,
    crazyswarm2_velocity_world_yaw_rate_radps, Crazyswarm2Server, FullStateSetpoint, HoverSetpoint,
    VelocityWorldSetpoint,
};
use fleet::geometry::{quaternion_from_yaw, yaw_from_quaternion};
use msg::builtin_interfaces::msg::{Duration as RosDuration, Time};
use msg::crazyflie_interfaces::msg::{FullState, Hover, Status, VelocityWorld};
use msg::crazyflie_interfaces::srv::{
    ArmRequest, LandRequest, NotifySetpointsStopRequest, TakeoffRequest,
};
use msg::geometry_msgs::msg::{Point, Pose, Quaternion, Twist, Vector3};
use msg::std_msgs::msg::Header;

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

/// SI setpoint → `crazyflie_interfaces/VelocityWorld` (vel m/s lab ENU; yaw_rate deg/s with the
/// sign `server` needs, see [`crate::firmware_units`]). Header left for the sender to stamp.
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

/// SI setpoint → `crazyflie_interfaces/FullState` (m, m/s, m/s², yaw as a quaternion about +z,
/// `twist.angular.z` the yaw rate in rad/s; see [`FullStateSetpoint`]). Header left for the
/// sender to stamp.
pub fn full_state_to_msg(sp: &FullStateSetpoint) -> FullState {
    let v3 = |a: [f64; 3]| Vector3 {
        x: a[0],
        y: a[1],
        z: a[2],
    };
    let [qx, qy, qz, qw] = quaternion_from_yaw(sp.yaw_rad);
    FullState {
        header: Header::default(),
        pose: Pose {
            position: Point {
                x: sp.pos_m[0],
                y: sp.pos_m[1],
                z: sp.pos_m[2],
            },
            orientation: Quaternion {
                x: qx,
                y: qy,
                z: qz,
                w: qw,
            },
        },
        twist: Twist {
            linear: v3(sp.vel_mps),
            angular: v3([0.0, 0.0, sp.yaw_rate_radps]),
        },
        acc: v3(sp.acc_mps2),
    }
}

/// `FullState` → SI setpoint (yaw of the orientation about +z); `None` if non-finite or the
/// quaternion is degenerate.
pub fn full_state_from_msg(m: &FullState) -> Option<FullStateSetpoint> {
    let q = &m.pose.orientation;
    // NaN for a degenerate quaternion: refused by the finiteness check below
    let yaw = yaw_from_quaternion(q.x, q.y, q.z, q.w);
    let p = &m.pose.position;
    let (v, a) = (&m.twist.linear, &m.acc);
    let sp = FullStateSetpoint {
        pos_m: [p.x, p.y, p.z],
        vel_mps: [v.x, v.y, v.z],
        acc_mps2: [a.x, a.y, a.z],
        yaw_rad: yaw,
        yaw_rate_radps: m.twist.angular.z,
    };
    sp.is_finite().then_some(sp)
}

/// `crazyflie_interfaces/srv/Arm` request.
pub fn arm_request(arm: bool) -> ArmRequest {
    ArmRequest { arm }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_state_carries_yaw_as_a_quaternion_and_the_rate_in_rad_per_s() {
        let sp = FullStateSetpoint {
            pos_m: [1.0, -0.5, 0.5],
            vel_mps: [0.3, 0.1, 0.0],
            acc_mps2: [0.0; 3],
            yaw_rad: 2.5,
            yaw_rate_radps: -0.4,
        };
        let m = full_state_to_msg(&sp);
        assert!((m.pose.orientation.z - 1.25_f64.sin()).abs() < 1e-12);
        assert_eq!(m.twist.angular.z, -0.4, "rad/s, unconverted, CCW positive");
        let back = full_state_from_msg(&m).expect("finite");
        assert!(
            (back.yaw_rad - 2.5).abs() < 1e-12 && back.pos_m == sp.pos_m,
            "{back:?}"
        );
        let mut scaled = m.clone();
        scaled.pose.orientation.z *= 3.0;
        scaled.pose.orientation.w *= 3.0;
        assert!(full_state_from_msg(&scaled).is_some_and(|b| (b.yaw_rad - 2.5).abs() < 1e-12));
        let mut bad = m;
        bad.pose.orientation = Default::default();
        bad.pose.orientation.w = 0.0;
        assert!(full_state_from_msg(&bad).is_none(), "zero quaternion");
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
    }
}
