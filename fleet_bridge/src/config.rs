//! The bridge's configuration ([`BridgeConfig`]): drones, lab frame, timing and every safety
//! limit, validated once; [`bridge_config_from_fleet`] builds it from a fleet file.

use crate::mapping::AltitudeHold;
use crate::safety::{BatteryConfig, CommandLimits, Geofence, SeparationGuard, WatchdogConfig};
use crazyswarm2::DroneId;
use fleet::fleet_file::{needs_arming, FullStateConfig};
use fleet::{
    FirmwareController, FleetFile, FrameMode, LabFrame, MovingFrameConfig, PoseGateConfig,
    SetpointKind,
};

/// One drone in the bridge configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct DroneConfig {
    /// Name (crazyflies.yaml key).
    pub id: DroneId,
    /// Flight height, m above the lab floor.
    pub flight_height_m: f64,
    /// Per-drone critical battery voltage, V (overrides `battery.critical_v`).
    pub battery_critical_v: Option<f64>,
    /// Armed (`/<id>/arm`) before take-off: brushless and Bolt-based drones.
    pub needs_arming: bool,
    /// The lab file's `stabilizer.controller` for this drone and the field it came from: what
    /// the pre-flight check assumes when the drone itself does not say.
    pub lab_controller: Option<(FirmwareController, String)>,
}

/// Bridge configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct BridgeConfig {
    /// Drones to fly.
    pub drones: Vec<DroneConfig>,
    /// Model plane placement in the lab.
    pub frame: LabFrame,
    /// `moving`: the model plane slides through the lab along θ_g, and this bridge owns its
    /// state ([`fleet::Treadmill`]) and publishes it.
    pub frame_mode: FrameMode,
    /// Tuning of the moving frame.
    pub moving_frame: MovingFrameConfig,
    /// Flight direction θ_g, rad in the model plane (`controller.theta_g`): where the moving
    /// frame travels.
    pub theta_g_rad: f64,
    /// The speed the moving frame starts at, model m/s: the isolated optimum v*₀.
    pub cruise_mps: f64,
    /// The streamed setpoint type of formation flight and of the hold the watchdog falls
    /// back to.
    pub setpoint: SetpointKind,
    /// The `full_state` position reference's bounds.
    pub full_state: FullStateConfig,
    /// Altitude hold used while streaming velocity setpoints.
    pub altitude: AltitudeHold,
    /// High-level take-off duration, s.
    pub takeoff_duration_s: f64,
    /// High-level land duration, s.
    pub land_duration_s: f64,
    /// Height the land segment ends at, m.
    pub land_height_m: f64,
    /// Extra wait after a high-level segment, s.
    pub settle_s: f64,
    /// Command watchdog.
    pub watchdog: WatchdogConfig,
    /// Geofence box.
    pub geofence: Geofence,
    /// Keep-out radius around every other airborne drone.
    pub separation: SeparationGuard,
    /// The drones' own speed and turn-rate limits, enforced on every command.
    pub limits: CommandLimits,
    /// Plausibility of incoming poses (`fleet::pose_gate`), the geofence as its arena.
    pub pose_gate: PoseGateConfig,
    /// Battery rule.
    pub battery: BatteryConfig,
    /// A drone whose backend calls keep failing this long is dropped as lost, s.
    pub link_timeout_s: f64,
    /// `remain_valid_ms` passed with notify-setpoints-stop before landing, ms.
    pub notify_stop_remain_valid_ms: u32,
}

/// A crazyswarm2 service call without answer after this long fails its drone, s
/// (`--service-timeout`).
pub const SERVICE_TIMEOUT_S: f64 = 1.0;
/// Longest wait for every drone's crazyswarm2 services at start-up, s (`--wait-services`).
pub const WAIT_SERVICES_S: f64 = 30.0;
/// After landing starts, the bridge gives up on drones not down after this long, s
/// (`--land-deadline`).
pub const LAND_DEADLINE_S: f64 = 10.0;

/// The longest a bridge run at its default deadlines can take, s: the service wait, take-off,
/// `formation_s` of formation flight, then the landing deadline. What a launcher waits for.
pub fn run_bound_s(fleet: &FleetFile, formation_s: f64) -> f64 {
    WAIT_SERVICES_S + fleet.lab.takeoff_s + formation_s + LAND_DEADLINE_S
}

// Take-off and the lab speed cap default to the fleet file's (`lab.takeoff_s`,
// `lab.max_speed_mps`): one default, in the file's schema.
fn default_takeoff_s() -> f64 {
    fleet::fleet_file::LabConfig::default().takeoff_s
}
fn default_land_s() -> f64 {
    3.0
}
fn default_settle_s() -> f64 {
    0.5
}
fn default_link_timeout_s() -> f64 {
    1.0
}

/// Invalid bridge configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A field is out of range.
    #[error("bridge config: {field}: {reason}")]
    Invalid {
        /// Field path.
        field: String,
        /// Why.
        reason: String,
    },
}

impl BridgeConfig {
    /// Config with defaults for the given drones.
    pub fn with_drones(drones: Vec<DroneConfig>) -> Self {
        Self {
            drones,
            frame: LabFrame::default(),
            frame_mode: FrameMode::Fixed,
            moving_frame: MovingFrameConfig::default(),
            theta_g_rad: 0.0,
            cruise_mps: 0.0,
            setpoint: SetpointKind::default(),
            full_state: FullStateConfig::default(),
            altitude: AltitudeHold::default(),
            takeoff_duration_s: default_takeoff_s(),
            land_duration_s: default_land_s(),
            land_height_m: 0.0,
            settle_s: default_settle_s(),
            watchdog: WatchdogConfig::default(),
            geofence: Geofence::default(),
            separation: SeparationGuard::default(),
            limits: CommandLimits::default(),
            pose_gate: PoseGateConfig {
                arena_m: Some((Geofence::default().min_m, Geofence::default().max_m)),
                ..PoseGateConfig::default()
            },
            battery: BatteryConfig::default(),
            link_timeout_s: default_link_timeout_s(),
            notify_stop_remain_valid_ms: 0,
        }
    }
    /// Check ranges (finite, positive durations, non-empty box, unique drones).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |field: &str, reason: &str| {
            Err(ConfigError::Invalid {
                field: field.into(),
                reason: reason.into(),
            })
        };
        let pos = |x: f64| x.is_finite() && x > 0.0;
        if self.drones.is_empty() {
            return bad("drones", "no drones");
        }
        if let Err((field, reason)) = self.moving_frame.validate() {
            return bad(field, &reason);
        }
        if !self.theta_g_rad.is_finite() {
            return bad("theta_g_rad", "must be finite");
        }
        let mut seen = std::collections::BTreeSet::new();
        for (i, d) in self.drones.iter().enumerate() {
            if !seen.insert(&d.id) {
                return bad(&format!("drones[{i}].id"), "duplicate drone");
            }
            if !pos(d.flight_height_m) {
                return bad(
                    &format!("drones[{i}].flight_height_m"),
                    "must be finite and > 0",
                );
            }
            if d.battery_critical_v.is_some_and(|v| !pos(v)) {
                return bad(
                    &format!("drones[{i}].battery_critical_v"),
                    "must be finite and > 0",
                );
            }
        }
        let f = &self.frame;
        if !(pos(f.scale)
            && f.origin_x_m.is_finite()
            && f.origin_y_m.is_finite()
            && f.heading_rad.is_finite())
        {
            return bad("frame", "origin/heading must be finite and scale > 0");
        }
        if !(pos(self.altitude.kp_per_s) && pos(self.altitude.vz_max_mps)) {
            return bad("altitude", "kp_per_s and vz_max_mps must be > 0");
        }
        for (name, v) in [
            ("takeoff_duration_s", self.takeoff_duration_s),
            ("land_duration_s", self.land_duration_s),
            ("link_timeout_s", self.link_timeout_s),
            ("watchdog.hover_after_s", self.watchdog.hover_after_s),
            ("watchdog.land_after_s", self.watchdog.land_after_s),
            ("geofence.lookahead_s", self.geofence.lookahead_s),
            ("battery.critical_v", self.battery.critical_v),
        ] {
            if !pos(v) {
                return bad(name, "must be finite and > 0");
            }
        }
        let non_negative = |x: f64| x.is_finite() && x >= 0.0;
        if !non_negative(self.settle_s) || !non_negative(self.battery.debounce_s) {
            return bad("settle_s/battery.debounce_s", "must be finite and >= 0");
        }
        if !(self.land_height_m.is_finite() && self.land_height_m >= 0.0) {
            return bad("land_height_m", "must be finite and >= 0");
        }
        if self.watchdog.land_after_s <= self.watchdog.hover_after_s {
            return bad("watchdog", "land_after_s must exceed hover_after_s");
        }
        let g = &self.geofence;
        for i in 0..3 {
            if !(g.min_m[i].is_finite() && g.max_m[i].is_finite() && g.min_m[i] < g.max_m[i]) {
                return bad("geofence", "min_m < max_m on every axis, finite");
            }
        }
        if !(g.margin_m.is_finite() && g.margin_m >= 0.0) {
            return bad("geofence.margin_m", "must be finite and >= 0");
        }
        let l = &self.limits;
        if !(pos(l.v_max_mps) && pos(l.omega_max_radps) && pos(l.lab_speed_max_mps)) {
            return bad(
                "limits",
                "v_max_mps, omega_max_radps and lab_speed_max_mps must be finite and > 0",
            );
        }
        if l.accel_max_mps2.is_some_and(|a| !pos(a)) {
            return bad("limits.accel_max_mps2", "must be finite and > 0");
        }
        let pg = &self.pose_gate;
        if !(pos(pg.max_speed_mps)
            && pos(pg.repin_after_s)
            && non_negative(pg.arena_margin_m)
            && non_negative(pg.jump_slack_m))
        {
            return bad(
                "pose_gate",
                "max_speed_mps and repin_after_s must be > 0, the margins finite and >= 0",
            );
        }
        if !non_negative(self.separation.radius_m) {
            return bad("separation.radius_m", "must be finite and >= 0");
        }
        for d in &self.drones {
            if d.flight_height_m > g.max_m[2] || d.flight_height_m < g.min_m[2] {
                return bad(
                    &format!("drones.{}.flight_height_m", d.id),
                    "outside the geofence height range",
                );
            }
        }
        Ok(())
    }
}

/// Bridge configuration from a fleet file: every enabled drone at `lab.flight_height_m`,
/// take-off over `lab.takeoff_s`, the lab frame, the separation guard (`lab.separation_m`), the
/// geofence (library default box if the file has none) and each drone's `voltage_critical`.
pub fn bridge_config_from_fleet(f: &FleetFile) -> Result<BridgeConfig, ConfigError> {
    let drones = f
        .drones()
        .into_iter()
        .map(|r| DroneConfig {
            id: DroneId::new(r.name.clone()),
            flight_height_m: f.lab.flight_height_m,
            battery_critical_v: r.battery_critical_v,
            needs_arming: needs_arming(&r.robot_type, &f.lab.arm_types),
            lab_controller: r.controller.clone(),
        })
        .collect();
    let mut cfg = BridgeConfig::with_drones(drones);
    cfg.frame = LabFrame::of_fleet(f);
    cfg.frame_mode = f.lab.frame;
    cfg.moving_frame = f.lab.moving_frame;
    cfg.theta_g_rad = f.controller.theta_g;
    cfg.cruise_mps = f.model.v_iso;
    cfg.takeoff_duration_s = f.lab.takeoff_s;
    cfg.setpoint = f.lab.setpoint;
    cfg.full_state = f.lab.full_state;
    cfg.separation.radius_m = f.lab.separation_m;
    // hover while a dead controller is respawned, then land
    cfg.watchdog.land_after_s = f.lab.command_hold_s;
    let lim = &f.model.params.limits;
    cfg.limits = CommandLimits {
        v_max_mps: lim.v_max,
        omega_max_radps: lim.omega_max,
        accel_max_mps2: lim.accel_max,
        lab_speed_max_mps: f.lab.max_speed_mps,
    };
    match f.lab.arena {
        Some(g) => {
            cfg.geofence = Geofence {
                min_m: g.min,
                max_m: g.max,
                margin_m: g.margin_m,
                ..Geofence::default()
            }
        }
        None => tracing::warn!(
            "fleet file has no lab.arena: using the default box {:?}..{:?} m",
            cfg.geofence.min_m,
            cfg.geofence.max_m
        ),
    }
    // the controllers' thresholds, and the fence this bridge actually applies as the arena
    cfg.pose_gate = PoseGateConfig {
        arena_m: Some((cfg.geofence.min_m, cfg.geofence.max_m)),
        ..PoseGateConfig::for_fleet(f)
    };
    cfg.validate()?;
    Ok(cfg)
}
