//! Planning a step on worker threads, bit-identical to one thread.

use super::batch::Batch;
use super::snapshot::Snapshot;
use super::{SimError, Simulator};
use model::StepOutput;
use std::sync::Arc;

impl<'s> Simulator<'s> {
    /// Plans the following steps on `n` more threads of `scope` (the calling thread plans too):
    /// each thread takes a contiguous share of the agents, all from the same snapshot, and
    /// the shares are joined in agent order, so the flock is the same, bit for bit, whatever
    /// the thread count (each thread has its own solver; a step's answer depends on its data
    /// only). The workers stop when the simulator is dropped.
    pub fn spawn_workers<'scope>(&mut self, scope: &'scope std::thread::Scope<'scope, '_>, n: usize)
    where
        's: 'scope,
    {
        let (reply_tx, reply_rx) = std::sync::mpsc::channel::<Reply>();
        let mut tasks = Vec::with_capacity(n);
        for _ in 0..n {
            let (tx, rx) = std::sync::mpsc::channel::<Task>();
            let (reply, plan) = (reply_tx.clone(), self.plan.clone());
            scope.spawn(move || {
                let mut batch = Batch::default();
                while let Ok(Task {
                    snap,
                    ks,
                    mut outs,
                    slot,
                }) = rx.recv()
                {
                    outs.clear();
                    // A panic still answers (as an error), so the caller never waits on a
                    // share that will not come.
                    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                        plan.range(&snap, ks, &mut batch, &mut outs)
                    }))
                    .unwrap_or(Err(SimError::Worker));
                    // The snapshot goes before the reply, so the caller may reuse it.
                    drop(snap);
                    if reply.send((slot, r.map(|m| (m, outs)))).is_err() {
                        break;
                    }
                }
            });
            tasks.push(tx);
        }
        self.workers = Some(Workers {
            tasks,
            replies: reply_rx,
            spare: Vec::new(),
        });
    }

    /// Every active agent's step from the snapshot, into `outs` in agent order (nothing moves
    /// yet), shared with the workers if there are any; the smallest squared separation, m².
    pub(super) fn plan_all(
        &mut self,
        outs: &mut Vec<(usize, StepOutput)>,
    ) -> Result<f64, SimError> {
        let n = self.snap.active.len();
        let Some(w) = self.workers.as_mut().filter(|w| n > w.tasks.len()) else {
            return self.plan.range(&self.snap, 0..n, &mut self.batch, outs);
        };
        let parts = w.tasks.len() + 1;
        let share = |p: usize| p * n / parts..(p + 1) * n / parts;
        let mut sent = 0;
        for (p, tx) in w.tasks.iter().enumerate() {
            let task = Task {
                snap: Arc::clone(&self.snap),
                ks: share(p + 1),
                outs: w.spare.pop().unwrap_or_default(),
                slot: p,
            };
            if tx.send(task).is_ok() {
                sent += 1;
            }
        }
        let mine = self.plan.range(&self.snap, share(0), &mut self.batch, outs);
        let mut got: Vec<Option<Result<(f64, Vec<_>), SimError>>> =
            (0..parts - 1).map(|_| None).collect();
        for _ in 0..sent {
            match w.replies.recv() {
                Ok((slot, r)) => got[slot] = Some(r),
                Err(_) => break,
            }
        }
        let mut min_sep2 = mine?;
        for r in got {
            let (m, mut theirs) = r.ok_or(SimError::Worker)??;
            min_sep2 = min_sep2.min(m);
            outs.append(&mut theirs);
            w.spare.push(theirs);
        }
        Ok(min_sep2)
    }
}

/// One share of a step for a worker: the snapshot, the agents (indices into its `active`),
/// a buffer for the answers and which share it is.
pub(super) struct Task {
    pub(super) snap: Arc<Snapshot>,
    pub(super) ks: std::ops::Range<usize>,
    pub(super) outs: Vec<(usize, StepOutput)>,
    pub(super) slot: usize,
}

/// A worker's answer: its share and the steps (or the first error) with the smallest squared
/// separation, m².
pub(super) type Reply = (usize, Result<(f64, Vec<(usize, StepOutput)>), SimError>);

/// The planning threads of [`Simulator::spawn_workers`].
pub(super) struct Workers {
    pub(super) tasks: Vec<std::sync::mpsc::Sender<Task>>,
    pub(super) replies: std::sync::mpsc::Receiver<Reply>,
    /// Answer buffers back from the workers, sent out again next step.
    pub(super) spare: Vec<Vec<(usize, StepOutput)>>,
}
