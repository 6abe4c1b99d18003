//! One controller step of every agent of a scenario, from states given as JSON: the Rust side
//! of `scripts/paper/test_scipy_problem1.py`, which checks the SciPy implementation of the
//! paper's Problem 1 against ours step by step.
//!
//! ```text
//! paper_step SCENARIO [--set key=value ...] --initial   # the scenario's start, one JSON line
//! paper_step SCENARIO [--set key=value ...] < states    # per input line, the commands
//! paper_step SCENARIO [--set key=value ...] --fly DIR    # simulate: DIR/trajectory.csv, summary.json
//! ```
//! A state line is `{"agents": [{"x": m, "y": m, "theta": rad, "v": m/s}, ...]}` (the
//! scenario's agents, in order); the answer `{"commands": [{"v": m/s, "omega": rad/s,
//! "mode": "nominal"|"relaxed", "binding": bool, "e": m²/s}, ...]}`. Neighbours are taken at the speed the
//! scenario's `neighbour_speed` says, as the simulator does.

use model::config::NeighbourSpeed;
use model::{step, AgentState, Mode, Source, Vector2};
use serde::{Deserialize, Serialize};
use sim::scenario::Scenario;
use sim::sweep;
use std::error::Error;
use std::io::BufRead;
use std::path::Path;

#[derive(Deserialize, Serialize)]
struct State {
    x: f64,
    y: f64,
    theta: f64,
    v: f64,
}

#[derive(Deserialize, Serialize)]
struct States {
    agents: Vec<State>,
}

#[derive(Serialize)]
struct Out {
    v: f64,
    omega: f64,
    mode: &'static str,
    /// The flock-cost constraint binds at the command.
    binding: bool,
    e: f64,
    /// SQP iterations (next_state) or Clarabel's (linearised).
    iterations: u32,
    /// Predicted (E⁺ − E)/τ at the command, m²/s².
    e_dot: f64,
}

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args
        .first()
        .ok_or("usage: paper_step SCENARIO [--set k=v ...] [--initial]")?;
    let mut setting = Vec::new();
    let mut initial = false;
    let mut fly: Option<String> = None;
    let mut rest = args[1..].iter();
    while let Some(a) = rest.next() {
        match a.as_str() {
            "--initial" => initial = true,
            "--fly" => fly = Some(rest.next().ok_or("--fly needs a folder")?.clone()),
            "--set" => {
                let s = sweep::parse_set(rest.next().ok_or("--set needs key=value")?)?;
                for v in s.values {
                    setting.push((s.key.clone(), v));
                }
            }
            other => return Err(format!("unknown argument {other:?}").into()),
        }
    }
    let text = std::fs::read_to_string(path)?;
    let probe = Scenario::from_yaml(&text, Path::new(path))?;
    let sc = sweep::scenario_with(&text, Path::new(path), &setting, probe.file.seed)?;
    if let Some(dir) = fly {
        let res = sim::run::run(&sc, &mut |_, _| {})?;
        let dir = Path::new(&dir);
        std::fs::create_dir_all(dir)?;
        sim::run::write_trajectory(&dir.join("trajectory.csv"), &res)?;
        sim::run::write_summary(&dir.join("summary.json"), &res.summary)?;
        return Ok(());
    }
    if initial {
        let agents = sc
            .agents
            .iter()
            .map(|a| State {
                x: a.x,
                y: a.y,
                theta: a.heading,
                v: a.speed,
            })
            .collect();
        println!("{}", serde_json::to_string(&States { agents })?);
        return Ok(());
    }
    let dt = sc.file.dt;
    for line in std::io::stdin().lock().lines() {
        let line = line?;
        if line.trim().is_empty() {
            continue;
        }
        let st: States = serde_json::from_str(&line)?;
        if st.agents.len() != sc.agents.len() {
            return Err(
                format!("{} states for {} agents", st.agents.len(), sc.agents.len()).into(),
            );
        }
        let sources: Vec<Source> = st
            .agents
            .iter()
            .zip(&sc.agents)
            .map(|(s, spec)| {
                let speed = match sc.file.controller.neighbour_speed {
                    NeighbourSpeed::Measured => s.v,
                    NeighbourSpeed::IsolatedOptimum => spec.model.v_iso,
                };
                Source::new(Vector2::new(s.x, s.y), s.theta, speed, spec.model.wake)
            })
            .collect();
        let mut commands = Vec::new();
        for (i, (s, spec)) in st.agents.iter().zip(&sc.agents).enumerate() {
            let others: Vec<Source> = sources
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, s)| *s)
                .collect();
            let own = AgentState {
                pos: Vector2::new(s.x, s.y),
                theta: s.theta,
                v: s.v,
            };
            let out = step(&spec.model, &sc.controller, &own, &others, dt)?;
            commands.push(Out {
                v: out.command.v,
                omega: out.command.omega,
                mode: match out.mode {
                    Mode::Nominal => "nominal",
                    Mode::Relaxed => "relaxed",
                    Mode::Seeking => "seeking",
                },
                binding: out.active.flock_cost,
                e: out.e,
                iterations: out.qp_iterations,
                e_dot: out.e_dot_predicted,
            });
        }
        println!("{}", serde_json::json!({ "commands": commands }));
    }
    Ok(())
}
