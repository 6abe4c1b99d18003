//! Growing the two arms of [`SeatSeeking::order`]: one at a time, the unplaced agent nearest
//! to one of the two free seats takes it. Two implementations with the same answer, bit for
//! bit: the definition (every unplaced agent against both seats, O(N²) per order) for small
//! flocks, and a k-d tree of the unplaced agents with deletion for large ones (O(N log N) for
//! a flock abreast or in a V), where each arm's nearest agent is kept until its seat moves or
//! the other arm takes that agent.
//!
//! Both pick the smallest (cost, arm, index): the cost as [`seat_cost`] computes it (the
//! agent that held the seat in the last order `keep_m` less), ties to the left arm, then to
//! the lower index.

use super::SeatSeeking;

/// Fleets with at most this many agents in line grow their arms by the definition.
pub(super) const TREE_MIN: usize = 48;

/// Points per leaf of the tree.
const LEAF: usize = 8;

/// The cost of reaching the seat at (sx, sy) from (x, y), both in the frame of θ_g (m): lateral
/// gaps count `lateral_cost` times, and so does a gap ahead of the seat (the agent must fall back
/// past the arm's end, which a neighbour abreast can block).
#[inline(always)]
pub(super) fn seat_cost(lateral_cost: f64, x: f64, y: f64, sx: f64, sy: f64) -> f64 {
    let (dx, dy) = (x - sx, y - sy);
    let cost_x = if dx > 0.0 { lateral_cost } else { 1.0 };
    ((cost_x * dx).powi(2) + (lateral_cost * dy).powi(2)).sqrt()
}

/// What both ways of growing the arms read.
pub(super) struct Arms<'a> {
    pub(super) ss: &'a SeatSeeking,
    /// Every pose in the frame of θ_g (along, left), m.
    pub(super) local: &'a [(f64, f64)],
    pub(super) mu: f64,
    pub(super) seat_y: f64,
    /// The last order's predecessor and arm of every agent (same agents), if any.
    pub(super) prev: Option<(&'a [Option<usize>], &'a [i8])>,
}

impl Arms<'_> {
    /// The free seat behind arm end `end` on arm `arm` (0 left, 1 right), m.
    #[inline(always)]
    fn seat(&self, end: usize, arm: usize) -> (f64, f64) {
        let sign = if arm == 0 { 1.0 } else { -1.0 };
        (
            self.local[end].0 - self.mu,
            self.local[end].1 + sign * self.seat_y,
        )
    }

    /// Did agent `i` hold the seat behind `end` on `arm` in the last order?
    #[inline(always)]
    fn held(&self, i: usize, end: usize, arm: usize) -> bool {
        self.prev.is_some_and(|(pred, side)| {
            pred.get(i).copied().flatten() == Some(end)
                && side.get(i).copied() == Some(if arm == 0 { 1 } else { -1 })
        })
    }

    #[inline(always)]
    fn cost(&self, i: usize, end: usize, arm: usize, seat: (f64, f64)) -> f64 {
        let (x, y) = self.local[i];
        let d = seat_cost(self.ss.lateral_cost, x, y, seat.0, seat.1);
        if self.held(i, end, arm) {
            d - self.ss.keep_m
        } else {
            d
        }
    }

    /// The definition: `count` times, every unplaced agent against both seats. Calls
    /// `take(agent, arm, end)` for each placement, in order.
    pub(super) fn grow_by_definition(
        &self,
        apex: usize,
        count: usize,
        placed: &mut [bool],
        mut take: impl FnMut(usize, usize, usize),
    ) {
        let mut ends = [apex, apex];
        for _ in 0..count {
            let mut best: Option<(f64, usize, usize)> = None;
            for (arm, &end) in ends.iter().enumerate() {
                let seat = self.seat(end, arm);
                for i in (0..placed.len()).filter(|&i| !placed[i]) {
                    let d = self.cost(i, end, arm, seat);
                    if best.is_none_or(|(bd, _, _)| d < bd) {
                        best = Some((d, arm, i));
                    }
                }
            }
            let Some((_, arm, i)) = best else { break };
            take(i, arm, ends[arm]);
            placed[i] = true;
            ends[arm] = i;
        }
    }

    /// The same placements through a k-d tree of the unplaced agents (`placed` false), which
    /// must all have finite coordinates; `tree` holds reused buffers.
    pub(super) fn grow_by_tree(
        &self,
        apex: usize,
        placed: &mut [bool],
        tree: &mut SeatTree,
        mut take: impl FnMut(usize, usize, usize),
    ) {
        tree.build(self.local, placed);
        // Agents that held a seat in the last order, by (the end they sat behind, arm): the
        // keep bonus needs them whether or not the tree would find them nearest.
        tree.held_head.clear();
        tree.held_head.resize(2 * placed.len(), u32::MAX);
        tree.held_next.clear();
        tree.held_next.resize(placed.len(), u32::MAX);
        if let Some((pred, side)) = self.prev {
            for i in (0..placed.len()).rev().filter(|&i| !placed[i]) {
                let (Some(Some(e)), Some(&s)) = (pred.get(i), side.get(i)) else {
                    continue;
                };
                let arm = match s {
                    1 => 0,
                    -1 => 1,
                    _ => continue,
                };
                if *e < placed.len() {
                    let h = 2 * e + arm;
                    tree.held_next[i] = tree.held_head[h];
                    tree.held_head[h] = i as u32;
                }
            }
        }
        let mut ends = [apex, apex];
        let mut best = [None, None];
        while tree.alive() > 0 {
            for arm in 0..2 {
                if best[arm].is_none() {
                    best[arm] = Some(self.nearest(tree, ends[arm], arm));
                }
            }
            let (Some((d0, i0)), Some((d1, i1))) = (best[0], best[1]) else {
                break;
            };
            // Ties go to the left arm, as in the definition.
            let (arm, i) = if d1 < d0 { (1, i1) } else { (0, i0) };
            take(i, arm, ends[arm]);
            placed[i] = true;
            tree.remove(i);
            ends[arm] = i;
            best[arm] = None;
            // The other arm keeps its nearest agent unless this one was it.
            if best[1 - arm].is_some_and(|(_, j)| j == i) {
                best[1 - arm] = None;
            }
        }
    }

    /// The unplaced agent nearest the seat behind `end` on `arm`: (cost, agent).
    fn nearest(&self, tree: &SeatTree, end: usize, arm: usize) -> (f64, usize) {
        let seat = self.seat(end, arm);
        let mut best = (f64::INFINITY, u32::MAX);
        tree.nearest(0, self.ss.lateral_cost, seat, &mut best);
        // Found with the plain cost: an agent that held this seat may still beat it.
        let mut j = tree.held_head[2 * end + arm];
        while j != u32::MAX {
            if !tree.is_removed(j as usize) {
                let d = self.cost(j as usize, end, arm, seat);
                if d < best.0 || (d == best.0 && j < best.1) {
                    best = (d, j);
                }
            }
            j = tree.held_next[j as usize];
        }
        (best.0, best.1 as usize)
    }
}

/// One node of [`SeatTree`]: a range of the points in tree order and their bounding box (of
/// all the points it was built with; removed points keep it, which only loosens the bound).
#[derive(Debug, Clone, Copy, Default)]
struct Node {
    lo: u32,
    hi: u32,
    /// Children (0: a leaf).
    left: u32,
    right: u32,
    alive: u32,
    x_lo: f64,
    x_hi: f64,
    y_lo: f64,
    y_hi: f64,
}

/// A k-d tree of the unplaced agents with deletion, in the frame of θ_g.
#[derive(Debug, Clone, Default)]
pub struct SeatTree {
    /// The points in tree order: (along, left, agent).
    pts: Vec<(f64, f64, u32)>,
    removed: Vec<bool>,
    /// Each agent's place in `pts` (u32::MAX: not in the tree).
    slot: Vec<u32>,
    nodes: Vec<Node>,
    held_head: Vec<u32>,
    held_next: Vec<u32>,
}

impl SeatTree {
    fn build(&mut self, local: &[(f64, f64)], placed: &[bool]) {
        self.pts.clear();
        self.pts.extend(
            (0..placed.len())
                .filter(|&i| !placed[i])
                .map(|i| (local[i].0, local[i].1, i as u32)),
        );
        self.removed.clear();
        self.removed.resize(self.pts.len(), false);
        self.nodes.clear();
        if !self.pts.is_empty() {
            self.split(0, self.pts.len());
        }
        self.slot.clear();
        self.slot.resize(placed.len(), u32::MAX);
        for (s, p) in self.pts.iter().enumerate() {
            self.slot[p.2 as usize] = s as u32;
        }
    }

    /// Builds the node of `pts[lo..hi]` (sorting its points into halves) and returns its index.
    fn split(&mut self, lo: usize, hi: usize) -> u32 {
        let at = self.nodes.len();
        let pts = &mut self.pts[lo..hi];
        let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for p in pts.iter() {
            x_lo = x_lo.min(p.0);
            x_hi = x_hi.max(p.0);
            y_lo = y_lo.min(p.1);
            y_hi = y_hi.max(p.1);
        }
        self.nodes.push(Node {
            lo: lo as u32,
            hi: hi as u32,
            left: 0,
            right: 0,
            alive: (hi - lo) as u32,
            x_lo,
            x_hi,
            y_lo,
            y_hi,
        });
        if hi - lo > LEAF {
            let mid = (hi - lo) / 2;
            if x_hi - x_lo >= y_hi - y_lo {
                pts.select_nth_unstable_by(mid, |a, b| a.0.total_cmp(&b.0));
            } else {
                pts.select_nth_unstable_by(mid, |a, b| a.1.total_cmp(&b.1));
            }
            let left = self.split(lo, lo + mid);
            let right = self.split(lo + mid, hi);
            self.nodes[at].left = left;
            self.nodes[at].right = right;
        }
        at as u32
    }

    fn alive(&self) -> u32 {
        self.nodes.first().map_or(0, |n| n.alive)
    }

    fn is_removed(&self, agent: usize) -> bool {
        let s = self.slot[agent];
        s == u32::MAX || self.removed[s as usize]
    }

    fn remove(&mut self, agent: usize) {
        let s = self.slot[agent];
        if s == u32::MAX || self.removed[s as usize] {
            return;
        }
        self.removed[s as usize] = true;
        let mut k = 0usize;
        loop {
            let n = &mut self.nodes[k];
            n.alive -= 1;
            if n.left == 0 {
                break;
            }
            let left = n.left as usize;
            k = if s < self.nodes[left].hi {
                left
            } else {
                self.nodes[k].right as usize
            };
        }
    }

    /// The smallest cost over a node's box: at the box point nearest the seat (the cost grows
    /// with |dx| and |dy| on either side, also as rounded), so no point inside costs less.
    #[inline(always)]
    fn bound(n: &Node, lateral_cost: f64, seat: (f64, f64)) -> f64 {
        let x = seat.0.clamp(n.x_lo, n.x_hi);
        let y = seat.1.clamp(n.y_lo, n.y_hi);
        seat_cost(lateral_cost, x, y, seat.0, seat.1)
    }

    /// Lowers `best` (cost, agent) to the smallest (cost, agent) under node `k`.
    fn nearest(&self, k: usize, lateral_cost: f64, seat: (f64, f64), best: &mut (f64, u32)) {
        let n = &self.nodes[k];
        if n.left == 0 {
            for (p, _) in self.pts[n.lo as usize..n.hi as usize]
                .iter()
                .zip(&self.removed[n.lo as usize..n.hi as usize])
                .filter(|(_, &r)| !r)
            {
                let d = seat_cost(lateral_cost, p.0, p.1, seat.0, seat.1);
                if d < best.0 || (d == best.0 && p.2 < best.1) {
                    *best = (d, p.2);
                }
            }
            return;
        }
        let (l, r) = (n.left as usize, n.right as usize);
        let bl = Self::bound(&self.nodes[l], lateral_cost, seat);
        let br = Self::bound(&self.nodes[r], lateral_cost, seat);
        let near = if bl <= br {
            [(l, bl), (r, br)]
        } else {
            [(r, br), (l, bl)]
        };
        for (c, b) in near {
            // A tie may still hold a lower index.
            if self.nodes[c].alive > 0 && b <= best.0 {
                self.nearest(c, lateral_cost, seat, best);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Every placement (agent, arm, end) in order.
    fn grow(arms: &Arms, apex: usize, placed: &[bool], tree: bool) -> Vec<(usize, usize, usize)> {
        let mut placed = placed.to_vec();
        placed[apex] = true;
        let count = placed.iter().filter(|p| !**p).count();
        let mut out = Vec::new();
        let take = |i, arm, end| out.push((i, arm, end));
        if tree {
            arms.grow_by_tree(apex, &mut placed, &mut SeatTree::default(), take);
        } else {
            arms.grow_by_definition(apex, count, &mut placed, take);
        }
        out
    }

    #[test]
    fn the_tree_places_every_agent_as_the_definition_does() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(25);
        let ss = SeatSeeking::default();
        let mut checked = 0;
        for case in 0..240 {
            let n = rng.gen_range(2..400);
            // Lines abreast, take-off grids (exact spacings: ties broken by index) and scatter.
            let local: Vec<(f64, f64)> = (0..n)
                .map(|i| match case % 3 {
                    0 => (
                        rng.gen_range(-0.01..0.01),
                        0.5 * (i as f64 - n as f64 / 2.0),
                    ),
                    1 => (-0.5 * (i / 10) as f64, 0.5 * (i % 10) as f64),
                    _ => (rng.gen_range(-30.0..0.0), rng.gen_range(-15.0..15.0)),
                })
                .collect();
            // Some agents manoeuvring (out of the order), a last order for the keep bonus.
            let placed: Vec<bool> = (0..n).map(|_| rng.gen_bool(0.05)).collect();
            let Some(apex) = (0..n).find(|&i| !placed[i]) else {
                continue;
            };
            let pred: Vec<Option<usize>> = (0..n)
                .map(|_| rng.gen_bool(0.7).then(|| rng.gen_range(0..n)))
                .collect();
            let side: Vec<i8> = (0..n).map(|_| [1, -1, 0][rng.gen_range(0..3)]).collect();
            let prev = (case % 2 == 0).then_some((&pred[..], &side[..]));
            let arms = Arms {
                ss: &ss,
                local: &local,
                mu: 0.4,
                seat_y: 0.3,
                prev,
            };
            let by_tree = grow(&arms, apex, &placed, true);
            assert_eq!(by_tree, grow(&arms, apex, &placed, false), "case {case}");
            assert_eq!(by_tree.len(), placed.iter().filter(|p| !**p).count() - 1);
            checked += by_tree.len();
        }
        assert!(checked > 10_000, "{checked} placements checked");
    }
}
