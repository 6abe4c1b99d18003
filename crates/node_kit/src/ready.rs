//! The `READY` line a node prints once its endpoints exist (`anseroids launch` waits for it,
//! and takes a later exit for a failure in flight rather than a start-up stall).
//!
//! In a composed process ([`compose`]) the nodes' lines are only counted and logged: the
//! process prints one `READY` of its own once every node has announced, so a launcher does not
//! take the first node's line for the whole process's.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

static COMPOSED: AtomicBool = AtomicBool::new(false);
static ANNOUNCED: AtomicUsize = AtomicUsize::new(0);

/// From now on [`announce`] counts instead of printing.
pub fn compose() {
    COMPOSED.store(true, Ordering::SeqCst);
}

/// A node is ready: prints `line` (which starts with `READY`), or, composed, counts and logs it.
pub fn announce(line: &str) {
    if COMPOSED.load(Ordering::SeqCst) {
        ANNOUNCED.fetch_add(1, Ordering::SeqCst);
        tracing::info!(ready = %line, "node ready");
    } else {
        println!("{line}");
    }
}

/// Nodes that announced since [`compose`].
pub fn announced() -> usize {
    ANNOUNCED.load(Ordering::SeqCst)
}
