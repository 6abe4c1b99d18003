//! Scenario files: YAML, strict (unknown keys are errors), every error naming the file, the
//! field and the reason.
//!
//! A run's size is bounded at load, so that no file can ask for an endless or memory-exhausting
//! run: [`MAX_DURATION_S`], [`MIN_DT_S`], [`MAX_STEPS`], [`MAX_AGENTS`] and
//! [`MAX_AGENT_STEPS`].

use model::config::ConfigError;
pub use model::config::{ControllerConfig, NeighbourSpeed, ParamsConfig, ParamsOverride};
use model::{AgentModel, ControllerParams, ModelError};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Longest scenario, s (`duration_s`): an hour of flight is far beyond any experiment here.
pub const MAX_DURATION_S: f64 = 3600.0;
/// Smallest step, s (`dt`): 10 kHz, well above any controller or integration rate used.
pub const MIN_DT_S: f64 = 1e-4;
/// Most steps in a run (`duration_s / dt`, rounded as the simulator counts them).
pub const MAX_STEPS: u64 = 10_000_000;
/// Most agents in a scenario (`line_abreast.count` plus the `agents` list).
pub const MAX_AGENTS: usize = 10_000;
/// Most agent-steps in a run (agents × steps): bounds its time and its recorded rows.
pub const MAX_AGENT_STEPS: u64 = 2_000_000_000;

/// A line of agents side by side across θ_g.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LineAbreast {
    pub count: usize,
    /// Centre-to-centre spacing, m.
    pub spacing_m: f64,
    /// Uniform random streamwise offsets in ±jitter, m (seeded).
    #[serde(default)]
    pub jitter_x_m: f64,
    /// Uniform random lateral offsets in ±jitter, m (seeded).
    #[serde(default)]
    pub jitter_y_m: f64,
    /// Initial speed, m/s; default each agent's isolated v*.
    #[serde(default)]
    pub speed_mps: Option<f64>,
}

/// One explicitly placed agent; it may join late and leave early (open system).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentConfig {
    pub id: String,
    /// World position, m.
    pub x: f64,
    pub y: f64,
    /// Heading, rad; default θ_g.
    #[serde(default)]
    pub heading: Option<f64>,
    /// Initial speed, m/s; default the isolated v*.
    #[serde(default)]
    pub speed: Option<f64>,
    /// Time it appears, s.
    #[serde(default)]
    pub join_s: f64,
    /// Time it leaves, s (never if absent).
    #[serde(default)]
    pub leave_s: Option<f64>,
    #[serde(default)]
    pub params: ParamsOverride,
}

/// Agents of the line that leave or are replaced: `id` names a generated agent (`a0`, `a1`, …).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LeaveEvent {
    pub id: String,
    pub at_s: f64,
}

/// What an agent knows of the others (issue 16, disturbances): their broadcast poses, with
/// seeded Gaussian position noise and a latency. Absent, the others are seen exactly and at
/// once (every scenario before it). An agent's own state is always exact (onboard estimate).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Perception {
    /// Standard deviation of the noise on each coordinate of a broadcast position, m; drawn
    /// once per agent and step (every receiver sees the same noisy pose).
    #[serde(default)]
    pub position_noise_m: f64,
    /// Age of the poses (and measured speeds) the others are seen at, s; rounded to whole
    /// steps. An agent that joined less than this ago is seen at its first pose.
    #[serde(default)]
    pub delay_s: f64,
}

/// Largest position noise, m: beyond it the wake (span 2b ~ 0.4 m) is noise itself.
pub const MAX_POSITION_NOISE_M: f64 = 10.0;
/// Longest perception delay, s.
pub const MAX_DELAY_S: f64 = 60.0;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    pub name: String,
    pub duration_s: f64,
    /// Control and integration step, s.
    pub dt: f64,
    #[serde(default)]
    pub seed: u64,
    pub params: ParamsConfig,
    #[serde(default)]
    pub controller: ControllerConfig,
    #[serde(default)]
    pub line_abreast: Option<LineAbreast>,
    #[serde(default)]
    pub agents: Vec<AgentConfig>,
    #[serde(default)]
    pub leave: Vec<LeaveEvent>,
    /// Interval between trajectory rows, s; default 0.05.
    #[serde(default)]
    pub record_every_s: Option<f64>,
    /// Noisy, delayed perception of the others; default exact.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub perception: Option<Perception>,
}

/// One agent as the simulator starts it.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentSpec {
    pub id: String,
    pub params: ParamsConfig,
    pub model: AgentModel,
    pub x: f64,
    pub y: f64,
    pub heading: f64,
    pub speed: f64,
    pub join_s: f64,
    pub leave_s: Option<f64>,
}

/// A validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub file: ScenarioFile,
    pub controller: ControllerParams,
    pub agents: Vec<AgentSpec>,
    pub record_every_s: f64,
}

impl Scenario {
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        Self::load_with_seed(path, None)
    }

    /// Loads a file, replacing its seed (which places the jittered line) when one is given.
    pub fn load_with_seed(path: &Path, seed: Option<u64>) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Self::from_yaml_with_seed(&text, path, seed)
    }

    /// Parses and validates; `origin` names the file in errors.
    pub fn from_yaml(text: &str, origin: &Path) -> Result<Self, ConfigError> {
        Self::from_yaml_with_seed(text, origin, None)
    }

    /// [`Scenario::from_yaml`] with the seed replaced when one is given.
    pub fn from_yaml_with_seed(
        text: &str,
        origin: &Path,
        seed: Option<u64>,
    ) -> Result<Self, ConfigError> {
        let invalid = |field: String, reason: String| ConfigError::Invalid {
            file: origin.to_path_buf(),
            field,
            reason,
        };
        let de = serde_yaml_ng::Deserializer::from_str(text);
        let mut file: ScenarioFile = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            invalid(
                if path == "." {
                    "(top level)".into()
                } else {
                    path
                },
                e.into_inner().to_string(),
            )
        })?;
        if let Some(s) = seed {
            file.seed = s;
        }
        Self::validate(file, &invalid)
    }

    /// Validates a scenario built in code (the robustness matrix places its agents itself);
    /// `origin` names it in errors.
    pub fn from_file(file: ScenarioFile, origin: &Path) -> Result<Self, ConfigError> {
        let invalid = |field: String, reason: String| ConfigError::Invalid {
            file: origin.to_path_buf(),
            field,
            reason,
        };
        Self::validate(file, &invalid)
    }

    fn validate(
        file: ScenarioFile,
        invalid: &dyn Fn(String, String) -> ConfigError,
    ) -> Result<Self, ConfigError> {
        let model_err = |prefix: &str, e: ModelError| {
            invalid(
                format!("{prefix}{}", e.field),
                format!("{} (got {})", e.reason, e.value),
            )
        };
        let (duration, dt) = (file.duration_s, file.dt);
        if !(duration.is_finite() && duration > 0.0 && duration <= MAX_DURATION_S) {
            return Err(invalid(
                "duration_s".into(),
                format!("must be finite, > 0 and <= {MAX_DURATION_S} s (got {duration} s)"),
            ));
        }
        if !(dt.is_finite() && dt >= MIN_DT_S && dt <= duration) {
            return Err(invalid(
                "dt".into(),
                format!("must be finite, >= {MIN_DT_S} s and <= duration_s (got {dt} s)"),
            ));
        }
        // Both are bounded above, so the quotient is finite and the cast exact enough.
        let steps = (duration / dt).round() as u64;
        if steps > MAX_STEPS {
            return Err(invalid(
                "dt".into(),
                format!(
                    "duration_s / dt = {steps} steps, more than {MAX_STEPS} \
                     (got duration_s = {duration} s, dt = {dt} s)"
                ),
            ));
        }
        if let Some(p) = &file.perception {
            let (noise, delay) = (p.position_noise_m, p.delay_s);
            if !(noise.is_finite() && (0.0..=MAX_POSITION_NOISE_M).contains(&noise)) {
                return Err(invalid(
                    "perception.position_noise_m".into(),
                    format!("must be finite, in 0..={MAX_POSITION_NOISE_M} m (got {noise} m)"),
                ));
            }
            if !(delay.is_finite() && (0.0..=MAX_DELAY_S.min(duration)).contains(&delay)) {
                return Err(invalid(
                    "perception.delay_s".into(),
                    format!(
                        "must be finite, in 0..={MAX_DELAY_S} s and <= duration_s (got {delay} s)"
                    ),
                ));
            }
        }
        let record_every_s = file.record_every_s.unwrap_or(0.05).max(file.dt);
        if !record_every_s.is_finite() {
            return Err(invalid("record_every_s".into(), "must be finite".into()));
        }
        let base = file
            .params
            .to_model()
            .map_err(|e| model_err("params.", e))?;
        let controller: ControllerParams = file.controller.into();
        controller
            .validate()
            .map_err(|e| model_err("controller.", e))?;

        // Counted before any agent is built, so a huge count allocates nothing.
        if let Some(line) = &file.line_abreast {
            if line.count == 0 || line.count > MAX_AGENTS {
                return Err(invalid(
                    "line_abreast.count".into(),
                    format!("must be in 1..={MAX_AGENTS} (got {})", line.count),
                ));
            }
        }
        let n_agents = file
            .line_abreast
            .map_or(0, |l| l.count)
            .saturating_add(file.agents.len());
        if n_agents > MAX_AGENTS {
            return Err(invalid(
                "agents".into(),
                format!("{n_agents} agents (line_abreast.count + agents), more than {MAX_AGENTS}"),
            ));
        }
        let agent_steps = n_agents as u64 * steps;
        if agent_steps > MAX_AGENT_STEPS {
            return Err(invalid(
                "agents".into(),
                format!(
                    "{n_agents} agents × {steps} steps = {agent_steps} agent-steps, more than \
                     {MAX_AGENT_STEPS}: shorten duration_s, raise dt or use fewer agents"
                ),
            ));
        }
        let mut agents = Vec::new();
        if let Some(line) = &file.line_abreast {
            for (name, v) in [
                ("spacing_m", line.spacing_m),
                ("jitter_x_m", line.jitter_x_m),
                ("jitter_y_m", line.jitter_y_m),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(invalid(
                        format!("line_abreast.{name}"),
                        "must be finite and >= 0".into(),
                    ));
                }
            }
            if line.spacing_m == 0.0 {
                return Err(invalid(
                    "line_abreast.spacing_m".into(),
                    "must be > 0".into(),
                ));
            }
            use rand::{Rng, SeedableRng};
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(file.seed);
            let (s, c) = controller.theta_g.sin_cos();
            let half = (line.count as f64 - 1.0) / 2.0;
            for k in 0..line.count {
                let lateral = (k as f64 - half) * line.spacing_m
                    + line.jitter_y_m * rng.gen_range(-1.0..=1.0);
                let along = line.jitter_x_m * rng.gen_range(-1.0..=1.0);
                let speed = line.speed_mps.unwrap_or(base.v_iso);
                agents.push(AgentSpec {
                    id: format!("a{k}"),
                    params: file.params,
                    model: base,
                    x: along * c - lateral * s,
                    y: along * s + lateral * c,
                    heading: controller.theta_g,
                    speed,
                    join_s: 0.0,
                    leave_s: None,
                });
            }
        }
        for (i, a) in file.agents.iter().enumerate() {
            let at = |f: &str| format!("agents[{i}].{f}");
            let params = file.params.with_overrides(&a.params);
            let model = params
                .to_model()
                .map_err(|e| model_err(&at("params."), e))?;
            for (f, v) in [("x", a.x), ("y", a.y), ("join_s", a.join_s)] {
                if !v.is_finite() {
                    return Err(invalid(at(f), "must be finite".into()));
                }
            }
            if a.heading.is_some_and(|h| !h.is_finite()) {
                return Err(invalid(at("heading"), "must be finite".into()));
            }
            if a.speed.is_some_and(|v| !(v.is_finite() && v > 0.0)) {
                return Err(invalid(at("speed"), "must be finite and > 0".into()));
            }
            if a.leave_s.is_some_and(|l| !(l.is_finite() && l > a.join_s)) {
                return Err(invalid(at("leave_s"), "must be finite and > join_s".into()));
            }
            agents.push(AgentSpec {
                id: a.id.clone(),
                params,
                model,
                x: a.x,
                y: a.y,
                heading: a.heading.unwrap_or(controller.theta_g),
                speed: a.speed.unwrap_or(model.v_iso),
                join_s: a.join_s,
                leave_s: a.leave_s,
            });
        }
        for (i, ev) in file.leave.iter().enumerate() {
            let Some(a) = agents.iter_mut().find(|a| a.id == ev.id) else {
                return Err(invalid(
                    format!("leave[{i}].id"),
                    format!("no agent `{}`", ev.id),
                ));
            };
            if !(ev.at_s.is_finite() && ev.at_s > a.join_s) {
                return Err(invalid(
                    format!("leave[{i}].at_s"),
                    "must be finite and after the agent joins".into(),
                ));
            }
            a.leave_s = Some(ev.at_s);
        }
        if agents.is_empty() {
            return Err(invalid(
                "agents".into(),
                "the scenario has no agents (give line_abreast or agents)".into(),
            ));
        }
        let mut ids: Vec<&str> = agents.iter().map(|a| a.id.as_str()).collect();
        ids.sort_unstable();
        if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
            return Err(invalid(
                "agents".into(),
                format!("duplicate agent id `{}`", w[0]),
            ));
        }
        Ok(Self {
            file,
            controller,
            agents,
            record_every_s,
        })
    }
}
