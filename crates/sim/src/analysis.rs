//! What a run means: the flock's shape, who follows whom, and each agent's costs and savings.
//!
//! Shape rule (docs/summary.md), applied to the agents present at one instant,
//! in the frame of θ_g (x along it, y to its left):
//! - `line`: the streamwise spread of the flock is under μ/4 — nobody has fallen back;
//! - otherwise take the frontmost agent F and split the others by side of F; on each side,
//!   ordered outward from F, every agent must sit no farther forward than the one inside it
//!   (tolerance μ/10), and at least 70 % of all followers must be *seated*: receiving upwash
//!   from a leader at least μ/2 ahead of them (a follower merely level with its neighbour is
//!   not in a formation); then both sides occupied → `V`, one side → `echelon`;
//! - anything else → `fragmented`.

use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Shape {
    #[serde(rename = "V")]
    V,
    #[serde(rename = "echelon")]
    Echelon,
    #[serde(rename = "line")]
    Line,
    #[serde(rename = "fragmented")]
    Fragmented,
}

impl Shape {
    pub fn is_formation(self) -> bool {
        matches!(self, Shape::V | Shape::Echelon)
    }
}

/// One agent at one instant, as the shape rule sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placed {
    /// World position, m.
    pub x: f64,
    pub y: f64,
    /// Has a leader whose upwash it receives (W > 0).
    pub in_upwash: bool,
    /// Its leader's position, m (world), if it has one.
    pub leader_at: Option<(f64, f64)>,
}

impl Placed {
    /// In a leader's upwash, at least μ/2 behind it along θ_g.
    fn seated(&self, theta_g: f64, mu: f64) -> bool {
        let (s, c) = theta_g.sin_cos();
        self.in_upwash
            && self
                .leader_at
                .is_some_and(|(lx, ly)| (lx - self.x) * c + (ly - self.y) * s >= 0.5 * mu)
    }
}

pub fn classify(agents: &[Placed], theta_g: f64, mu: f64) -> Shape {
    if agents.len() < 2 {
        return Shape::Line;
    }
    let (s, c) = theta_g.sin_cos();
    let local: Vec<(f64, f64)> = agents
        .iter()
        .map(|a| (a.x * c + a.y * s, -a.x * s + a.y * c))
        .collect();
    let (xmin, xmax) = local
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.0), hi.max(p.0))
        });
    if xmax - xmin < 0.25 * mu {
        return Shape::Line;
    }
    let front = local
        .iter()
        .enumerate()
        .max_by(|a, b| a.1 .0.total_cmp(&b.1 .0))
        .map(|(i, _)| i)
        .unwrap_or(0);
    let (fx, fy) = local[front];
    let mut left: Vec<(f64, f64)> = Vec::new();
    let mut right: Vec<(f64, f64)> = Vec::new();
    for (i, &(x, y)) in local.iter().enumerate() {
        if i == front {
            continue;
        }
        if y >= fy {
            left.push((y - fy, x - fx));
        } else {
            right.push((fy - y, x - fx));
        }
    }
    let tol = 0.1 * mu;
    let monotone = |side: &mut Vec<(f64, f64)>| {
        side.sort_by(|a, b| a.0.total_cmp(&b.0));
        side.windows(2).all(|w| w[1].1 <= w[0].1 + tol)
    };
    let followers = agents.len() - 1;
    let helped = agents
        .iter()
        .enumerate()
        .filter(|(i, a)| *i != front && a.seated(theta_g, mu))
        .count();
    if !(monotone(&mut left) && monotone(&mut right)) || (helped as f64) < 0.7 * followers as f64 {
        return Shape::Fragmented;
    }
    if !left.is_empty() && !right.is_empty() {
        Shape::V
    } else {
        Shape::Echelon
    }
}

/// The flock at one instant beyond its shape: how many agents lead (have no leader ahead
/// whose upwash they receive) and how many of the others sit in a leader's seat.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Formation {
    pub shape: Shape,
    /// Agents present.
    pub present: usize,
    /// Agents without a leader: the front of each V, echelon or lone agent.
    pub fronts: usize,
    /// Agents with a leader at least μ/2 ahead whose upwash they receive ([`Placed`]'s seat).
    pub seated: usize,
}

impl Formation {
    /// Seated agents as a share of the agents that are not fronts (1 when all lead).
    pub fn seated_share(&self) -> f64 {
        let others = self.present - self.fronts;
        if others == 0 {
            1.0
        } else {
            self.seated as f64 / others as f64
        }
    }

    /// One V or echelon: the shape rule's formation with a single front.
    pub fn is_one_formation(&self) -> bool {
        self.shape.is_formation() && self.fronts == 1
    }
}

/// [`classify`] and the counts of [`Formation`].
pub fn formation(agents: &[Placed], theta_g: f64, mu: f64) -> Formation {
    Formation {
        shape: classify(agents, theta_g, mu),
        present: agents.len(),
        fronts: agents.iter().filter(|a| a.leader_at.is_none()).count(),
        seated: agents.iter().filter(|a| a.seated(theta_g, mu)).count(),
    }
}

/// Earliest time from which every later sample is a formation (V or echelon).
pub fn emergence_time(samples: &[(f64, Shape)]) -> Option<f64> {
    let mut t = None;
    for &(ts, s) in samples.iter().rev() {
        if s.is_formation() {
            t = Some(ts);
        } else {
            break;
        }
    }
    t
}

/// Half width of the speed band of [`speed_steady_shares`], as a fraction of the front
/// agent's speed: ±25 %.
pub const STEADY_BAND: f64 = 0.25;

/// One agent at one instant, as the steadiness figure sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Paced {
    /// Index of the agent in the run.
    pub agent: usize,
    /// Position along θ_g, m.
    pub along: f64,
    /// Speed, m/s.
    pub v: f64,
}

/// How steadily the followers keep pace with the front agent once the formation has emerged:
/// for each of `n` agents, the share of the instants at or after `from_t` at which it flies
/// behind the front agent (the frontmost along θ_g at that instant) with a speed within
/// ±`band` of the front agent's. None for an agent that is never a follower from `from_t`
/// (the leader). `instants` are (t, the agents present at t), evenly spaced in time.
pub fn speed_steady_shares(
    instants: &[(f64, Vec<Paced>)],
    from_t: f64,
    n: usize,
    band: f64,
) -> Vec<Option<f64>> {
    let mut within = vec![0usize; n];
    let mut seen = vec![0usize; n];
    for (_, present) in instants.iter().filter(|(t, _)| *t >= from_t) {
        let Some(front) = present.iter().max_by(|a, b| a.along.total_cmp(&b.along)) else {
            continue;
        };
        for a in present
            .iter()
            .filter(|a| a.agent != front.agent && a.agent < n)
        {
            seen[a.agent] += 1;
            if (a.v - front.v).abs() <= band * front.v {
                within[a.agent] += 1;
            }
        }
    }
    seen.iter()
        .zip(&within)
        .map(|(&s, &w)| (s > 0).then(|| w as f64 / s as f64))
        .collect()
}

/// The smallest of the shares that exist.
pub fn min_share(shares: &[Option<f64>]) -> Option<f64> {
    shares.iter().flatten().copied().reduce(f64::min)
}

/// How far the front agent at `t` (frontmost along θ_g) has flown along θ_g since its first
/// instant, m: the paper's "the front agent has moved only 0.5 m" when `t` is the emergence
/// time. None when no instant is at or after `t`.
pub fn front_travel_at(instants: &[(f64, Vec<Paced>)], t: f64) -> Option<f64> {
    let (_, present) = instants.iter().find(|(ti, _)| *ti >= t)?;
    let front = present.iter().max_by(|a, b| a.along.total_cmp(&b.along))?;
    let start = instants
        .iter()
        .find_map(|(_, p)| p.iter().find(|a| a.agent == front.agent))?;
    Some(front.along - start.along)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, y: f64) -> Placed {
        Placed {
            x,
            y,
            in_upwash: true,
            leader_at: None,
        }
    }

    /// Gives every agent the nearest agent ahead of it (along +x) as its leader.
    fn led<const N: usize>(mut a: [Placed; N]) -> [Placed; N] {
        let pos: Vec<(f64, f64)> = a.iter().map(|q| (q.x, q.y)).collect();
        for q in a.iter_mut() {
            q.leader_at = pos
                .iter()
                .filter(|(x, _)| *x > q.x)
                .min_by(|u, v| {
                    let du = (u.0 - q.x).hypot(u.1 - q.y);
                    let dv = (v.0 - q.x).hypot(v.1 - q.y);
                    du.total_cmp(&dv)
                })
                .copied();
        }
        a
    }

    #[test]
    fn a_v_is_a_v() {
        let a = led([
            p(0.0, 0.0),
            p(-0.4, 0.5),
            p(-0.4, -0.5),
            p(-0.8, 1.0),
            p(-0.8, -1.0),
        ]);
        assert_eq!(classify(&a, 0.0, 0.4), Shape::V);
    }

    #[test]
    fn one_sided_stagger_is_an_echelon() {
        let a = led([p(0.0, 0.0), p(-0.4, 0.5), p(-0.8, 1.0)]);
        assert_eq!(classify(&a, 0.0, 0.4), Shape::Echelon);
    }

    #[test]
    fn a_shallow_stagger_is_not_a_formation() {
        // A line abreast whose centre is 0.1 m ahead (μ/4): ordered like a V, but nobody sits
        // in a wake seat (μ/2 or more behind a leader).
        let a = led([
            p(-0.1, -1.0),
            p(-0.05, -0.5),
            p(0.0, 0.0),
            p(-0.05, 0.5),
            p(-0.1, 1.0),
        ]);
        assert!(!classify(&a, 0.0, 0.4).is_formation());
        // The same V stretched to wake seats is one.
        let b = led([
            p(-0.8, -1.0),
            p(-0.4, -0.5),
            p(0.0, 0.0),
            p(-0.4, 0.5),
            p(-0.8, 1.0),
        ]);
        assert_eq!(classify(&b, 0.0, 0.4), Shape::V);
    }

    #[test]
    fn unstaggered_is_a_line_and_a_zigzag_is_fragmented() {
        let a = [p(0.0, 0.0), p(0.01, 0.5), p(-0.01, 1.0)];
        assert_eq!(classify(&a, 0.0, 0.4), Shape::Line);
        let z = [p(0.0, 0.0), p(-0.8, 0.5), p(-0.1, 1.0)];
        assert_eq!(classify(&z, 0.0, 0.4), Shape::Fragmented);
    }

    #[test]
    fn edge_led_inverted_v_and_alternating_pairs_are_fragmented() {
        // What Lemma 2 produces from a line abreast (edges lead, centre last), seen in the
        // 5-agent runs: two echelons meeting at the back is two groups, not a V.
        let inverted = [
            p(0.0, -1.0),
            p(-0.2, -0.5),
            p(-0.45, 0.0),
            p(-0.2, 0.5),
            p(-0.01, 1.0),
        ];
        assert_eq!(classify(&inverted, 0.0, 0.4), Shape::Fragmented);
        // Leaders and followers alternating across the line (small σ): a zigzag.
        let alternating = [
            p(-0.2, -1.0),
            p(-0.5, -0.5),
            p(0.0, 0.0),
            p(-0.43, 0.5),
            p(0.0, 1.0),
        ];
        assert_eq!(classify(&alternating, 0.0, 0.4), Shape::Fragmented);
    }

    #[test]
    fn the_rule_works_in_the_frame_of_theta_g() {
        // The V of a_v_is_a_v flying north (θ_g = π/2).
        let mut a = [p(0.0, 0.0), p(-0.5, -0.4), p(0.5, -0.4)];
        a[1].leader_at = Some((0.0, 0.0));
        a[2].leader_at = Some((0.0, 0.0));
        assert_eq!(classify(&a, std::f64::consts::FRAC_PI_2, 0.4), Shape::V);
        // Read in the wrong frame (θ_g = 0) the followers are level with the front: no V.
        assert!(!classify(&a, 0.0, 0.4).is_formation());
    }

    #[test]
    fn followers_outside_upwash_make_it_fragmented() {
        let mut a = led([p(0.0, 0.0), p(-0.4, 0.5), p(-0.8, 1.0)]);
        a[1].in_upwash = false;
        a[2].in_upwash = false;
        assert_eq!(classify(&a, 0.0, 0.4), Shape::Fragmented);
    }

    #[test]
    fn emergence_is_the_start_of_the_final_formation_run() {
        let s = [
            (0.0, Shape::Line),
            (1.0, Shape::V),
            (2.0, Shape::Fragmented),
            (3.0, Shape::V),
            (4.0, Shape::Echelon),
        ];
        assert_eq!(emergence_time(&s), Some(3.0));
        assert_eq!(emergence_time(&[(0.0, Shape::Line)]), None);
    }

    fn paced(agent: usize, along: f64, v: f64) -> Paced {
        Paced { agent, along, v }
    }

    #[test]
    fn steadiness_counts_followers_within_the_band_of_the_front_speed() {
        // Agent 0 leads at 0.4 m/s; 1 keeps pace (0.35, 0.45: within ±25 %), 2 swings to 0.1
        // at one of the three instants from t = 1, and the instant at t = 0 is before the
        // formation and does not count (2 is far too slow there).
        let inst = vec![
            (
                0.0,
                vec![paced(0, 0.0, 0.4), paced(1, 0.0, 0.4), paced(2, -0.1, 0.01)],
            ),
            (
                1.0,
                vec![paced(0, 1.0, 0.4), paced(1, 0.6, 0.35), paced(2, 0.2, 0.4)],
            ),
            (
                2.0,
                vec![paced(0, 1.4, 0.4), paced(1, 1.0, 0.45), paced(2, 0.6, 0.1)],
            ),
            (
                3.0,
                vec![paced(0, 1.8, 0.4), paced(1, 1.4, 0.4), paced(2, 1.0, 0.39)],
            ),
        ];
        let s = speed_steady_shares(&inst, 1.0, 3, STEADY_BAND);
        assert_eq!(s[0], None, "the front agent is never a follower");
        assert_eq!(s[1], Some(1.0));
        assert!((s[2].unwrap() - 2.0 / 3.0).abs() < 1e-12, "{:?}", s[2]);
        assert!((min_share(&s).unwrap() - 2.0 / 3.0).abs() < 1e-12);
        // The band's edge is 0.3 (0.4 − 25 %): 0.301 is inside, 0.299 outside.
        let edge = vec![(
            0.0,
            vec![
                paced(0, 1.0, 0.4),
                paced(1, 0.0, 0.301),
                paced(2, 0.0, 0.299),
            ],
        )];
        let e = speed_steady_shares(&edge, 0.0, 3, STEADY_BAND);
        assert_eq!((e[1], e[2]), (Some(1.0), Some(0.0)));
        assert_eq!(min_share(&[None, None]), None);
        assert_eq!(
            speed_steady_shares(&inst, 9.0, 3, STEADY_BAND),
            vec![None; 3]
        );
    }

    #[test]
    fn the_front_is_whoever_is_frontmost_at_each_instant() {
        // 1 overtakes 0 between the instants: at t = 1 it is the front, 0 the follower.
        let inst = vec![
            (0.0, vec![paced(0, 0.5, 0.4), paced(1, 0.0, 0.8)]),
            (1.0, vec![paced(0, 0.9, 0.4), paced(1, 1.0, 0.8)]),
        ];
        let s = speed_steady_shares(&inst, 0.0, 2, STEADY_BAND);
        assert_eq!(s, vec![Some(0.0), Some(0.0)]);
        assert_eq!(
            front_travel_at(&inst, 1.0),
            Some(1.0),
            "1 flew from 0.0 to 1.0"
        );
        assert_eq!(front_travel_at(&inst, 0.0), Some(0.0));
        assert_eq!(
            front_travel_at(&inst, 0.5),
            Some(1.0),
            "the first instant from t"
        );
        assert_eq!(front_travel_at(&inst, 2.0), None);
    }
}
