//! The uniform grid that finds the sources near a receiver.

use super::snapshot::Packed;
use model::Vector2;

/// Uniform grid with cells the size of the largest wake reach: every source that can affect
/// a point lies in the 3×3 cells around it. The packed sources are sorted by (cell, index),
/// so a step allocates nothing once warm and visits candidates in a fixed order (cell by cell,
/// ascending index inside): runs are deterministic.
#[derive(Default, Clone)]
pub(super) struct Grid {
    pub(super) cell: f64,
    /// The cell of each packed source, in the sorted order.
    pub(super) keys: Vec<(i64, i64)>,
    /// Position in the sorted order of active agent k.
    pub(super) slot: Vec<usize>,
    pub(super) order: Vec<((i64, i64), u32)>,
    pub(super) scratch: Vec<Packed>,
}

/// A cell and the three runs of [`Grid::keys`] around it.
pub(super) type CellRuns = ((i64, i64), [(usize, usize); 3]);

impl Grid {
    /// Sorts `packed` (in active order) into cell order and indexes it.
    pub(super) fn rebuild(&mut self, packed: &mut Vec<Packed>, reach: f64) {
        self.cell = reach.max(1e-9);
        let cell = self.cell;
        self.order.clear();
        self.order
            .extend(packed.iter().map(|p| (Self::key(cell, &p.pos), p.k)));
        self.order.sort_unstable();
        self.keys.clear();
        self.keys.extend(self.order.iter().map(|e| e.0));
        self.slot.clear();
        self.slot.resize(packed.len(), 0);
        self.scratch.clear();
        for (s, &(_, k)) in self.order.iter().enumerate() {
            self.slot[k as usize] = s;
            self.scratch.push(packed[k as usize]);
        }
        std::mem::swap(packed, &mut self.scratch);
    }

    pub(super) fn key(cell: f64, p: &Vector2<f64>) -> (i64, i64) {
        ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64)
    }

    /// The three runs of the sorted sources holding the 3×3 cells around `p`'s cell: cells
    /// (cx+dx, cy−1..=cy+1) are contiguous in the sorted order. `memo` keeps the last cell's
    /// runs: consecutive agents usually share a cell, and the binary searches were a tenth of
    /// a step at N = 1000.
    pub(super) fn runs_near(
        &self,
        p: &Vector2<f64>,
        memo: &mut Option<CellRuns>,
    ) -> [(usize, usize); 3] {
        let (cx, cy) = Self::key(self.cell, p);
        if let Some((k, runs)) = memo {
            if *k == (cx, cy) {
                return *runs;
            }
        }
        let mut runs = [(0, 0); 3];
        for (r, dx) in runs.iter_mut().zip(-1..=1) {
            let lo = self.keys.partition_point(|e| *e < (cx + dx, cy - 1));
            let hi = self.keys.partition_point(|e| *e <= (cx + dx, cy + 1));
            *r = (lo, hi);
        }
        *memo = Some(((cx, cy), runs));
        runs
    }
}
