//! Seat seeking (ours; issue 23): which wake each agent climbs, and where it heads when no
//! wake can guide it.
//!
//! The paper's E sums every wake, so two drones side by side each gain upwash by falling
//! behind the other and both slow down together ("race to the back"); in a long line many such
//! races run at once and leave several leaders, and from a grid or a scattered start agents
//! queue behind whichever agent is nearest, left and right in turn. A V is the shape in which
//! every agent sits in the outer seat of the agent next to it toward the front. So every agent,
//! from the poses it sees (no ids, no fleet size), orders the flock the same way:
//! - the *apex*: the agent farthest ahead along θ_g less `centre_bias` × its lateral distance
//!   from the flock's median (a level line is led from its centre; an agent clearly ahead
//!   leads whatever its place);
//! - two *arms*, left and right of the apex; an agent within `tie_m` of the apex's line joins
//!   the arm with fewer agents so far;
//! - along each arm, agents in order of their lateral distance from the apex plus
//!   `behind_weight` × their distance behind it (lateral order first, so no agent has to
//!   cross another; the one ahead first among agents abreast, as in a take-off grid);
//! - each agent's *predecessor*: the one before it on its arm (the apex for the first).
//!
//! The flock-cost row then reads the predecessor's wake alone: the agent climbs it into the
//! outer seat, and no two agents compete for one seat. The drag law still sees every wake.
//! When no command keeps the predecessor's upwash from falling (Problem 2), an agent that
//! does not lead heads for that seat, μ behind its predecessor and the seat's lateral offset
//! outside it, instead of flying v*: it closes the along-track gap at `catch_up_gain` per second
//! on top of the predecessor's speed, and turns within the heading band toward the seat's line.

use crate::ModelError;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

mod arms;

/// The seat-seeking settings (`controller.seat_seeking`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeatSeeking {
    /// Metres of lead an agent gives up per metre of lateral distance from the flock's median
    /// when the apex is chosen, in [0, 1).
    #[serde(default = "SeatSeeking::default_centre_bias")]
    pub centre_bias: f64,
    /// How many times a lateral gap to a free seat counts against an along-track one (≥ 1).
    #[serde(default = "SeatSeeking::default_lateral_cost")]
    pub lateral_cost: f64,
    /// Heading offset from θ_g beyond which an agent is manoeuvring and out of the order, rad,
    /// in (ε, π): the peel-off's step out turns 0.8 rad away.
    #[serde(default = "SeatSeeking::default_manoeuvre_rad")]
    pub manoeuvre_rad: f64,
    /// Advantage of the seat an agent held in the last order, and of the last apex, m (≥ 0).
    #[serde(default = "SeatSeeking::default_keep_m")]
    pub keep_m: f64,
    /// Share of a seat's upwash W_seat from which the predecessor's wake guides the agent
    /// (Problem 1), in (0, 1): below it, or inside the predecessor's downwash, it heads for the
    /// seat directly.
    #[serde(default = "SeatSeeking::default_basin")]
    pub basin: f64,
    /// Rate at which an agent closes the along-track gap to its seat in Problem 2, 1/s (> 0).
    #[serde(default = "SeatSeeking::default_catch_up_gain")]
    pub catch_up_gain: f64,
    /// Largest speed difference to the predecessor while closing that gap, m/s (> 0).
    #[serde(default = "SeatSeeking::default_approach_mps")]
    pub approach_mps: f64,
}

impl Default for SeatSeeking {
    fn default() -> Self {
        Self {
            centre_bias: Self::default_centre_bias(),
            lateral_cost: Self::default_lateral_cost(),
            keep_m: Self::default_keep_m(),
            manoeuvre_rad: Self::default_manoeuvre_rad(),
            basin: Self::default_basin(),
            catch_up_gain: Self::default_catch_up_gain(),
            approach_mps: Self::default_approach_mps(),
        }
    }
}

/// The flock ordered into a V: indices into the poses given to [`SeatSeeking::order`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VOrder {
    /// The apex, None for no poses.
    pub apex: Option<usize>,
    /// Each agent's predecessor (None for the apex).
    pub pred: Vec<Option<usize>>,
    /// Each agent's arm: +1 left of the apex, −1 right, 0 for the apex.
    pub side: Vec<i8>,
}

impl SeatSeeking {
    fn default_centre_bias() -> f64 {
        0.2
    }
    fn default_lateral_cost() -> f64 {
        2.0
    }
    fn default_manoeuvre_rad() -> f64 {
        0.6
    }
    fn default_keep_m() -> f64 {
        0.1
    }
    fn default_basin() -> f64 {
        0.3
    }
    fn default_catch_up_gain() -> f64 {
        1.0
    }
    fn default_approach_mps() -> f64 {
        0.4
    }

    pub fn validate(&self) -> Result<(), ModelError> {
        let unit = |name: &'static str, v: f64| {
            if v.is_finite() && (0.0..1.0).contains(&v) {
                Ok(())
            } else {
                Err(ModelError::invalid(name, v, "must be in [0, 1)"))
            }
        };
        unit("seat_seeking.centre_bias", self.centre_bias)?;
        if !(self.lateral_cost.is_finite() && self.lateral_cost >= 1.0) {
            return Err(ModelError::invalid(
                "seat_seeking.lateral_cost",
                self.lateral_cost,
                "must be finite and >= 1",
            ));
        }
        if !(self.manoeuvre_rad.is_finite()
            && self.manoeuvre_rad > 0.0
            && self.manoeuvre_rad < std::f64::consts::PI)
        {
            return Err(ModelError::invalid(
                "seat_seeking.manoeuvre_rad",
                self.manoeuvre_rad,
                "must be in (0, pi)",
            ));
        }
        if !(self.keep_m.is_finite() && self.keep_m >= 0.0) {
            return Err(ModelError::invalid(
                "seat_seeking.keep_m",
                self.keep_m,
                "must be finite and >= 0",
            ));
        }
        if !(self.basin.is_finite() && self.basin > 0.0 && self.basin < 1.0) {
            return Err(ModelError::invalid(
                "seat_seeking.basin",
                self.basin,
                "must be in (0, 1)",
            ));
        }
        if !(self.approach_mps.is_finite() && self.approach_mps > 0.0) {
            return Err(ModelError::invalid(
                "seat_seeking.approach_mps",
                self.approach_mps,
                "must be finite and > 0",
            ));
        }
        if !(self.catch_up_gain.is_finite() && self.catch_up_gain > 0.0) {
            return Err(ModelError::invalid(
                "seat_seeking.catch_up_gain",
                self.catch_up_gain,
                "must be finite and > 0",
            ));
        }
        Ok(())
    }

    /// Orders `poses` (world, m; every agent seen, the own one included) into a V along the
    /// unit vector `goal` of θ_g: the apex, then, one at a time, the agent nearest to one of
    /// the two free seats (the outer seats at the arm ends, μ behind and `seat_y` outside
    /// them) takes it. Lateral gaps count `lateral_cost` times the along-track ones (a drone
    /// falls back by slowing, moves sideways only within the heading band); an agent keeps the
    /// seat it held in `previous` (the last order, same agents) unless another is nearer by
    /// more than `keep_m`. `scratch` is reused between calls.
    pub fn order(
        &self,
        goal: &Vector2<f64>,
        poses: &[SeenAgent],
        mu: f64,
        seat_y: f64,
        previous: Option<&VOrder>,
        scratch: &mut Scratch,
    ) -> VOrder {
        let mut out = VOrder::default();
        self.order_into(goal, poses, mu, seat_y, previous, scratch, &mut out);
        out
    }

    /// [`SeatSeeking::order`] into `out`, whose buffers are reused (a warm caller allocates
    /// nothing): O(N log N) for flocks in line, abreast or in a V.
    #[allow(clippy::too_many_arguments)]
    pub fn order_into(
        &self,
        goal: &Vector2<f64>,
        poses: &[SeenAgent],
        mu: f64,
        seat_y: f64,
        previous: Option<&VOrder>,
        scratch: &mut Scratch,
        out: &mut VOrder,
    ) {
        let n = poses.len();
        out.apex = None;
        out.pred.clear();
        out.pred.resize(n, None);
        out.side.clear();
        out.side.resize(n, 0);
        // Agents heading far off θ_g are manoeuvring (leaving the front, turning in): they
        // lead no one and take no seat until they are back in line.
        let cos_max = self.manoeuvre_rad.cos();
        scratch.placed.clear();
        scratch
            .placed
            .extend(poses.iter().map(|p| p.dir.dot(goal) < cos_max));
        scratch.in_line.clear();
        scratch
            .in_line
            .extend((0..n).filter(|&i| !scratch.placed[i]));
        let in_line = &scratch.in_line;
        if in_line.is_empty() {
            return;
        }
        let frame = |p: &Vector2<f64>| (p.dot(goal), goal.x * p.y - goal.y * p.x);
        scratch.local.clear();
        scratch.local.extend(poses.iter().map(|p| frame(&p.pos)));
        let local = &scratch.local;
        scratch.lats.clear();
        scratch.lats.extend(in_line.iter().map(|&i| local[i].1));
        let mid = scratch.lats.len() / 2;
        let (_, median, _) = scratch.lats.select_nth_unstable_by(mid, f64::total_cmp);
        let median = *median;
        // The previous apex keeps the lead unless another is ahead of it by `keep_m`.
        let score = |i: usize| local[i].0 - self.centre_bias * (local[i].1 - median).abs();
        let mut apex = in_line
            .iter()
            .copied()
            .max_by(|&a, &b| score(a).total_cmp(&score(b)))
            .unwrap_or(in_line[0]);
        if let Some(prev) = previous
            .filter(|p| p.pred.len() == n)
            .and_then(|p| p.apex)
            .filter(|&p| !scratch.placed[p])
        {
            if score(prev) + self.keep_m >= score(apex) {
                apex = prev;
            }
        }
        out.apex = Some(apex);
        scratch.placed[apex] = true;
        let prev = previous
            .filter(|p| p.pred.len() == n)
            .map(|p| (&p.pred[..], &p.side[..]));
        let arms = arms::Arms {
            ss: self,
            local,
            mu,
            seat_y,
            prev,
        };
        let take = |i: usize, arm: usize, end: usize| {
            out.pred[i] = Some(end);
            out.side[i] = if arm == 0 { 1 } else { -1 };
        };
        // The tree needs finite coordinates; the definition copes with any.
        let finite = mu.is_finite()
            && seat_y.is_finite()
            && in_line
                .iter()
                .all(|&i| local[i].0.is_finite() && local[i].1.is_finite());
        if in_line.len() > arms::TREE_MIN && finite {
            arms.grow_by_tree(apex, &mut scratch.placed, &mut scratch.tree, take);
        } else {
            arms.grow_by_definition(apex, in_line.len() - 1, &mut scratch.placed, take);
        }
    }
}

/// One agent as the V order sees it: where it is and where it heads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeenAgent {
    /// World position, m.
    pub pos: Vector2<f64>,
    /// Unit vector of its heading, world.
    pub dir: Vector2<f64>,
}

/// Buffers of [`SeatSeeking::order`].
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    local: Vec<(f64, f64)>,
    lats: Vec<f64>,
    placed: Vec<bool>,
    in_line: Vec<usize>,
    tree: arms::SeatTree,
}

/// Where an agent that does not lead heads (Problem 2 under seat seeking).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeatAim {
    /// The seat, world, m: μ behind the predecessor along θ_g, the seat's lateral offset outside.
    pub seat: Vector2<f64>,
    /// The predecessor as seen: position (world, m) and speed (m/s).
    pub pred_pos: Vector2<f64>,
    pub pred_speed: f64,
    /// The arm: +1 left of the apex, −1 right.
    pub side: i8,
}

impl SeatAim {
    /// The seat of an agent on arm `side` (+1 left, −1 right of the apex) behind a predecessor at
    /// `pred` flying `pred_speed`, for an agent whose seat lies `mu` behind and `seat_y` beside.
    pub fn new(
        goal: &Vector2<f64>,
        pred: &Vector2<f64>,
        pred_speed: f64,
        side: i8,
        mu: f64,
        seat_y: f64,
    ) -> Self {
        let left = Vector2::new(-goal.y, goal.x);
        Self {
            seat: pred - goal * mu + left * (f64::from(side) * seat_y),
            pred_pos: *pred,
            pred_speed,
            side,
        }
    }
}
