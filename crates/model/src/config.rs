//! The model's parameters as configuration files write them: flat, strict (unknown keys are
//! errors), under the names the run summaries report.

use crate::{
    AgentModel, AgentParams, ConstraintForm, ControllerParams, DragParams, Limits, ModelError,
    QpSolver, WakeParams,
};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// A configuration file (scenario, fleet file, crazyswarm2 registry) that cannot be used:
/// every message names the file, the field path and the reason.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A YAML syntax or type error, or a value out of its domain.
    #[error("{file}: field `{field}`: {reason}")]
    Invalid {
        file: PathBuf,
        /// Field path, e.g. `robots.cf1.initial_position[1]` or `params.b`.
        field: String,
        reason: String,
    },
}

/// Every per-agent parameter, flat, under the names the summary reports.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamsConfig {
    /// Half wing span, m.
    pub b: f64,
    /// Tip-vortex circulation Γ, m²/s.
    pub gamma: f64,
    /// Vortex-core rotation rate Ω, 1/s.
    pub omega_core: f64,
    /// Distance behind the source of the wake's peak, m.
    pub mu: f64,
    /// Streamwise length scale of the wake, m.
    pub sigma: f64,
    /// Weight of the rolling tendency in E, 1/m.
    pub kappa: f64,
    /// Profile-drag constant, N·s²/m².
    pub c1: f64,
    /// Induced-drag constant, N·m²/s².
    pub c2: f64,
    /// Lift (weight), N.
    pub lift: f64,
    /// Calibration from span-averaged W to the drag law's upwash speed (dimensionless).
    #[serde(default = "one")]
    pub upwash_gain: f64,
    /// Airspeed bounds, m/s.
    pub v_min: f64,
    pub v_max: f64,
    /// Turn-rate bound, rad/s.
    pub omega_max: f64,
    /// Speed-change bound, m/s²: each step's speed stays within accel_max·dt of the current
    /// speed. Absent: the paper's unicycle, whose speed may jump.
    #[serde(default)]
    pub accel_max: Option<f64>,
    /// Range cut-offs (σ streamwise, b spanwise, and the spanwise fade width in b).
    #[serde(default = "six")]
    pub sigma_cutoff: f64,
    #[serde(default = "twenty")]
    pub span_cutoff_b: f64,
    #[serde(default = "five")]
    pub taper_b: f64,
}

fn one() -> f64 {
    1.0
}
fn six() -> f64 {
    6.0
}
fn twenty() -> f64 {
    20.0
}
fn five() -> f64 {
    5.0
}

/// Per-agent overrides for heterogeneous fleets; absent fields keep the defaults.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamsOverride {
    pub b: Option<f64>,
    pub gamma: Option<f64>,
    pub omega_core: Option<f64>,
    pub mu: Option<f64>,
    pub sigma: Option<f64>,
    pub kappa: Option<f64>,
    pub c1: Option<f64>,
    pub c2: Option<f64>,
    pub lift: Option<f64>,
    pub upwash_gain: Option<f64>,
    pub v_min: Option<f64>,
    pub v_max: Option<f64>,
    pub omega_max: Option<f64>,
    pub accel_max: Option<f64>,
}

impl ParamsConfig {
    /// The paper's Crazyswarm scale (Table II), with this suite's μ = 0.4 m, σ = 0.4 m and
    /// κ = 0.25 1/m, and the default cut-offs: the scene benchmarks and node tests start from.
    pub fn crazyswarm() -> Self {
        ParamsConfig {
            b: 0.2,
            gamma: 124.0,
            omega_core: 6768.0,
            mu: 0.4,
            sigma: 0.4,
            kappa: 0.25,
            c1: 160000.0,
            c2: 5000.0,
            lift: 1870.0,
            upwash_gain: 0.01,
            v_min: 0.01,
            v_max: 2.0,
            omega_max: 1.0,
            accel_max: None,
            sigma_cutoff: six(),
            span_cutoff_b: twenty(),
            taper_b: five(),
        }
    }

    /// These parameters with the given fields replaced (heterogeneous fleets).
    pub fn with_overrides(mut self, o: &ParamsOverride) -> Self {
        macro_rules! take {
            ($($f:ident),*) => { $( if let Some(v) = o.$f { self.$f = v; } )* };
        }
        take!(
            b,
            gamma,
            omega_core,
            mu,
            sigma,
            kappa,
            c1,
            c2,
            lift,
            upwash_gain,
            v_min,
            v_max,
            omega_max
        );
        if o.accel_max.is_some() {
            self.accel_max = o.accel_max;
        }
        self
    }

    pub fn to_model(&self) -> Result<AgentModel, ModelError> {
        AgentModel::new(AgentParams {
            wake: WakeParams {
                b: self.b,
                gamma: self.gamma,
                omega_core: self.omega_core,
                mu: self.mu,
                sigma: self.sigma,
                sigma_cutoff: self.sigma_cutoff,
                span_cutoff_b: self.span_cutoff_b,
                taper_b: self.taper_b,
            },
            drag: DragParams {
                c1: self.c1,
                c2: self.c2,
                lift: self.lift,
                upwash_gain: self.upwash_gain,
            },
            kappa: self.kappa,
            limits: Limits {
                v_min: self.v_min,
                v_max: self.v_max,
                omega_max: self.omega_max,
                accel_max: self.accel_max,
            },
        })
    }
}

/// Controller parameters as written in a file. Every key is optional: what a file leaves
/// out is the one controller's ([`ControllerParams::default`]); `null` turns off an optional
/// part of it (`seat_seeking: null`, …) for a file that studies a variant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    /// Heading band half width, rad.
    pub epsilon: f64,
    /// Global heading, rad (CCW from world +x).
    pub theta_g: f64,
    /// Allowed rise rate of E, ρ ≤ 0 (m²/s², E being in m²/s).
    pub rho: f64,
    /// Upwash target as a fraction of a seat's, in (0, 1): ρ's demand fades to 0 there and
    /// E may rise beyond it (null: ρ throughout).
    pub seat_target: Option<f64>,
    pub solver: QpSolver,
    /// Look-ahead of the turn-rate term, s (null: one step).
    pub horizon_s: Option<f64>,
    /// What an agent assumes of the others' speeds over a step.
    pub neighbour_speed: NeighbourSpeed,
    /// `linearised` (default) or `next_state`, the paper's exact next-state constraint.
    #[serde(skip_serializing_if = "ConstraintForm::is_linearised")]
    pub constraint: ConstraintForm,
    /// Leader switching (default off): `{after_s, yield_speed, lead_below, seated_above,
    /// max_yield_s}`, see [`crate::LeaderSwitch`].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub leader_switch: Option<crate::LeaderSwitch>,
    /// Seat seeking ([`crate::SeatSeeking`]; null: every wake, the paper's E).
    pub seat_seeking: Option<crate::SeatSeeking>,
    /// Heading hold time constant, s ([`crate::ControllerParams::heading_hold_s`]; null: none).
    pub heading_hold_s: Option<f64>,
    /// Separation rows: `{min_m, rate, range_m}` ([`crate::Separation`]; null: none).
    pub separation: Option<crate::Separation>,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        let c = ControllerParams::default();
        Self {
            epsilon: c.epsilon,
            theta_g: c.theta_g,
            rho: c.rho,
            seat_target: c.seat_target,
            solver: c.solver,
            horizon_s: c.horizon_s,
            neighbour_speed: NeighbourSpeed::default(),
            constraint: c.constraint,
            leader_switch: c.leader_switch,
            seat_seeking: c.seat_seeking,
            heading_hold_s: c.heading_hold_s,
            separation: c.separation,
        }
    }
}

/// The paper's constant-speed assumption, read two ways.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NeighbourSpeed {
    /// Each neighbour keeps the speed it was last seen flying.
    #[default]
    Measured,
    /// Each neighbour flies at its isolated optimal speed (C2/C1)^(1/4).
    IsolatedOptimum,
}

impl From<ControllerConfig> for ControllerParams {
    fn from(c: ControllerConfig) -> Self {
        ControllerParams {
            epsilon: c.epsilon,
            theta_g: c.theta_g,
            rho: c.rho,
            seat_target: c.seat_target,
            solver: c.solver,
            horizon_s: c.horizon_s,
            constraint: c.constraint,
            leader_switch: c.leader_switch,
            seat_seeking: c.seat_seeking,
            heading_hold_s: c.heading_hold_s,
            separation: c.separation,
        }
    }
}
