//! The paper's claims as checks on a run: the scenario tests (`tests/scenarios.rs`) assert
//! them and `anseroids reproduce` (crate `paper`) turns the same checks into its verdicts, so
//! the report and the tests cannot disagree about what "reproduced" means.
//!
//! Each check returns `Err(reason)` naming the agent and the figure that failed.

use crate::analysis::Shape;
use crate::run::{AgentDetail, RunResult, Summary};
use std::ops::RangeInclusive;

/// Theorem 2's seat in the pair run: the follower's x/μ relative to its leader.
pub const PAIR_X_OVER_MU: RangeInclusive<f64> = -1.3..=-0.7;
/// … and its |y|/b (just outside √2 b).
pub const PAIR_Y_OVER_B: RangeInclusive<f64> = 1.42..=2.5;
/// Table I: the rear agent's total cost is at least this many times the front's.
pub const PAIR_REAR_OVER_FRONT_MIN: f64 = 3.0;
/// Plausible follower savings in the pair, % of drag (docs/model.md, "Energy saving").
pub const PAIR_REAR_SAVING_PCT: RangeInclusive<f64> = 5.0..=15.0;

/// Seeds 1–12: at least this many testbed5 runs end in a V with one leader.
pub const TESTBED5_V_OF_12: usize = 11;
/// … and at least this many of them by [`V_SOON_S`].
pub const TESTBED5_SOON_OF_12: usize = 10;
/// Seeds 1–12: at least this many flock11 runs end in a V with one leader.
pub const FLOCK11_V_OF_12: usize = 10;
/// Smallest share of the post-V time every follower keeps within ±25 % of the front agent's
/// speed, testbed5 and flock11 (measured 94.7–99.4 % and 91.6–95.1 %).
pub const TESTBED5_STEADY_MIN: f64 = 0.93;
pub const FLOCK11_STEADY_MIN: f64 = 0.90;
/// The testbed's quick V (issue 12): by this time, s …
pub const V_SOON_S: f64 = 5.0;
/// … the front agent having flown at most this far, m (the paper: clear by 2 m).
pub const V_SOON_TRAVEL_M: RangeInclusive<f64> = 0.0..=2.5;

/// The pair's front (the leader) and rear (the follower) agents.
pub fn pair_front_rear(s: &Summary) -> Result<(&AgentDetail, &AgentDetail), String> {
    let [a, b] = s.agents_detail.as_slice() else {
        return Err(format!("{} agents, not a pair", s.agents_detail.len()));
    };
    Ok(
        if a.leader.is_some() && a.offset_x_over_mu.unwrap_or(0.0) < 0.0 {
            (b, a)
        } else {
            (a, b)
        },
    )
}

/// The pair run of Section V-B: an echelon, the follower at Theorem 2's seat, both agents
/// benefiting and the rear at least [`PAIR_REAR_OVER_FRONT_MIN`] times as much (Table I),
/// the follower saving 5–15 % of its drag, the leader < 1 %, near its isolated v*.
pub fn pair_equilibrium(s: &Summary) -> Result<(), String> {
    if s.final_shape != Shape::Echelon {
        return Err(format!("final shape {:?}, not an echelon", s.final_shape));
    }
    let (front, rear) = pair_front_rear(s)?;
    let ox = rear.offset_x_over_mu.ok_or("the follower has no leader")?;
    let oy = rear
        .offset_y_over_b
        .ok_or("the follower has no leader")?
        .abs();
    if !PAIR_X_OVER_MU.contains(&ox) {
        return Err(format!("offset_x_over_mu = {ox}"));
    }
    if !PAIR_Y_OVER_B.contains(&oy) {
        return Err(format!("offset_y_over_b = {oy}"));
    }
    if !(front.total_cost < 0.0 && rear.total_cost < 0.0) {
        return Err(format!(
            "total costs front {} rear {}: both must benefit",
            front.total_cost, rear.total_cost
        ));
    }
    if rear.total_cost > PAIR_REAR_OVER_FRONT_MIN * front.total_cost {
        return Err(format!(
            "rear {} front {}: the rear gains less than {PAIR_REAR_OVER_FRONT_MIN}x",
            rear.total_cost, front.total_cost
        ));
    }
    if !PAIR_REAR_SAVING_PCT.contains(&rear.energy_saving_pct) {
        return Err(format!("the follower saves {} %", rear.energy_saving_pct));
    }
    if front.energy_saving_pct.abs() >= 1.0 {
        return Err(format!("the leader saves {} %", front.energy_saving_pct));
    }
    let v_iso = s.params.v_star_isolated;
    if (front.final_speed - v_iso).abs() >= 0.02 * v_iso {
        return Err(format!(
            "the leader flies {} m/s, not its isolated v* {v_iso}",
            front.final_speed
        ));
    }
    Ok(())
}

/// In its leader's upwash, at x/μ and |y|/b within the given ranges of that leader.
pub fn seated(
    a: &AgentDetail,
    x_over_mu: RangeInclusive<f64>,
    y_over_b: RangeInclusive<f64>,
) -> Result<(), String> {
    if !(a.leader.is_some() && a.final_W > 0.0) {
        return Err(format!("{} is out of the wake", a.id));
    }
    let ox = a.offset_x_over_mu.unwrap_or(f64::NAN);
    let oy = a.offset_y_over_b.unwrap_or(f64::NAN).abs();
    if !x_over_mu.contains(&ox) {
        return Err(format!("{}: x/μ = {ox}", a.id));
    }
    if !y_over_b.contains(&oy) {
        return Err(format!("{}: |y|/b = {oy}", a.id));
    }
    Ok(())
}

/// The paper's convergence claim (v5_approx): a V from the first shape sample on, every
/// follower in a wake seat (x/μ in −2…−0.5, |y|/b in 1.42…2.5) saving 0–20 %, the leader < 1 %.
pub fn approximate_v_kept(s: &Summary, leader: &str) -> Result<(), String> {
    if s.final_shape != Shape::V {
        return Err(format!("final shape {:?}", s.final_shape));
    }
    if s.emergence_time_s != Some(crate::run::SHAPE_SAMPLE_S) {
        return Err(format!(
            "the V holds only from {:?} s, not the first sample",
            s.emergence_time_s
        ));
    }
    for a in s.agents_detail.iter().filter(|a| a.id != leader) {
        seated(a, -2.0..=-0.5, 1.42..=2.5)?;
        if !(a.energy_saving_pct > 0.0 && a.energy_saving_pct < 20.0) {
            return Err(format!("{} saves {} %", a.id, a.energy_saving_pct));
        }
    }
    let lead = s
        .agents_detail
        .iter()
        .find(|a| a.id == leader)
        .ok_or_else(|| format!("no agent {leader}"))?;
    if lead.energy_saving_pct.abs() >= 1.0 {
        return Err(format!("the leader saves {} %", lead.energy_saving_pct));
    }
    Ok(())
}

/// Both edge agents (the outermost at the start) are at least 3 cm behind every other agent at
/// `t` s: the paper's "the agents at the edge of the formation quickly fall back".
pub fn edges_fall_back_first(r: &RunResult, t: f64) -> Result<(), String> {
    let at = |agent: usize, t: f64| {
        r.rows
            .iter()
            .find(|row| row.agent == agent && (row.s.t - t).abs() < 1e-6)
            .map(|row| (row.s.x, row.s.y))
            .ok_or_else(|| format!("no sample of {} at {t} s", r.ids[agent]))
    };
    let n = r.ids.len();
    if n < 3 {
        return Err(format!("{n} agents: no inner agents"));
    }
    let mut start = Vec::with_capacity(n);
    for i in 0..n {
        start.push((i, at(i, 0.0)?.1));
    }
    start.sort_by(|a, b| a.1.total_cmp(&b.1));
    let by_y: Vec<usize> = start.iter().map(|s| s.0).collect();
    let (edges, inner) = ([by_y[0], by_y[n - 1]], &by_y[1..n - 1]);
    let mut rearmost_inner = f64::INFINITY;
    for &i in inner {
        rearmost_inner = rearmost_inner.min(at(i, t)?.0);
    }
    for e in edges {
        let x = at(e, t)?.0;
        if x >= rearmost_inner - 0.03 {
            return Err(format!(
                "at {t} s edge {} (x = {x}) is not behind the inner agents (rearmost {rearmost_inner})",
                r.ids[e]
            ));
        }
    }
    Ok(())
}

/// The final V: one leader (`leader`, if given) near its isolated v* saving < 1 %, every
/// other agent in a wake seat (x/μ in −1.6…−0.6, |y|/b in 1.42…2.6) saving 5–20 %, and no
/// two agents closer than 0.3 m.
pub fn v_with_every_follower_seated(s: &Summary, leader: Option<&str>) -> Result<(), String> {
    if s.final_shape != Shape::V {
        return Err(format!("final shape {:?}", s.final_shape));
    }
    let v_iso = s.params.v_star_isolated;
    let leaders: Vec<_> = s
        .agents_detail
        .iter()
        .filter(|a| a.leader.is_none())
        .collect();
    let [lead] = leaders.as_slice() else {
        return Err(format!("{} leaders", leaders.len()));
    };
    if let Some(id) = leader.filter(|id| *id != lead.id) {
        return Err(format!("led by {}, not {id}", lead.id));
    }
    if (lead.final_speed - v_iso).abs() >= 0.02 * v_iso {
        return Err(format!("leader at {} m/s", lead.final_speed));
    }
    if lead.energy_saving_pct.abs() >= 1.0 {
        return Err(format!("the leader saves {} %", lead.energy_saving_pct));
    }
    for a in s.agents_detail.iter().filter(|a| a.leader.is_some()) {
        seated(a, -1.6..=-0.6, 1.42..=2.6)?;
        if !(5.0..=20.0).contains(&a.energy_saving_pct) {
            return Err(format!("{} saves {} %", a.id, a.energy_saving_pct));
        }
    }
    if s.min_separation_m <= 0.3 {
        return Err(format!("closest approach {} m", s.min_separation_m));
    }
    Ok(())
}

/// A V with a single leader and every follower saving energy: what the seed rates count.
pub fn is_v_with_one_leader(s: &Summary) -> bool {
    s.final_shape == Shape::V
        && s.agents_detail
            .iter()
            .filter(|a| a.leader.is_none())
            .count()
            == 1
        && s.agents_detail
            .iter()
            .all(|a| a.leader.is_none() || a.energy_saving_pct > 0.0)
}

/// A V with one leader by [`V_SOON_S`]: (time, s; the front agent's travel then, m), or None.
pub fn v_soon(s: &Summary) -> Option<(f64, f64)> {
    if !is_v_with_one_leader(s) {
        return None;
    }
    let t = s.emergence_time_s?;
    (t <= V_SOON_S).then(|| (t, s.leader_travel_at_emergence_m.unwrap_or(f64::NAN)))
}

/// Every follower of a V-with-one-leader run keeps within ±25 % of the front agent's speed
/// for at least `bound` of the time after the V: Err names the first that does not.
pub fn followers_keep_pace(s: &Summary, bound: f64) -> Result<(), String> {
    if !is_v_with_one_leader(s) {
        return Ok(());
    }
    match s.speed_steady_share_min {
        Some(share) if share >= bound => Ok(()),
        Some(share) => Err(format!("seed {}: steady share {share}", s.seed)),
        None => Err(format!("seed {}: a V but no steady share", s.seed)),
    }
}
