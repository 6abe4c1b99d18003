//! Errors of the ROS layer and the exit code of a stalled start-up.

use std::time::Duration;

use crate::domain::MAX_DOMAIN_ID;

/// Errors from the ROS layer.
#[derive(Debug, thiserror::Error)]
pub enum RosError {
    /// `ROS_DOMAIN_ID` is set but is not an integer in 0..=232.
    #[error("ROS_DOMAIN_ID={value:?} is invalid: expected an integer in 0..={MAX_DOMAIN_ID}")]
    BadDomainId {
        /// The offending environment value.
        value: String,
    },
    /// A node, topic or service name was rejected.
    #[error("invalid ROS name {name:?}: {reason}")]
    BadName {
        /// The name as given.
        name: String,
        /// Why it was rejected.
        reason: String,
    },
    /// Creating the DDS participant, node, topic, publisher, subscription or service failed.
    #[error("could not create {what}: {reason}")]
    Create {
        /// What was being created.
        what: String,
        /// Middleware error text.
        reason: String,
    },
    /// Publishing or sending a request/response failed.
    #[error("write on {topic} failed: {reason}")]
    Write {
        /// Topic or service name.
        topic: String,
        /// Middleware error text.
        reason: String,
    },
    /// Reading from a subscription or service failed (other than a bad sample).
    #[error("read on {topic} failed: {reason}")]
    Read {
        /// Topic or service name.
        topic: String,
        /// Middleware error text.
        reason: String,
    },
    /// A bounded wait ended without the awaited event.
    #[error("timed out after {0:?} waiting for {1}")]
    Timeout(Duration, String),
    /// The spinner thread could not be started.
    #[error("could not start the spinner thread: {0}")]
    Spinner(String),
    /// Every attempt of [`RosNode::build`](crate::RosNode::build) stalled inside RustDDS while creating endpoints.
    #[error(
        "creating the DDS endpoints of {node} stalled {attempts} times (RustDDS discovery \
         deadlock, see RosNode::build)"
    )]
    Stalled {
        /// Fully qualified node name.
        node: String,
        /// Attempts made, each on a fresh DDS participant.
        attempts: usize,
    },
}

/// Exit code of a node whose start-up stalled inside the middleware (every
/// [`RosNode::build`](crate::RosNode::build) attempt stalled, or a start-up watchdog fired) before it published or
/// commanded anything; `anseroids launch` answers it by starting the node again.
pub const EXIT_STARTUP_STALLED: i32 = 6;

/// Exit code of a node whose DDS participant stopped moving messages mid-run
/// ([`RosNode::transport_alive`](crate::RosNode::transport_alive) false): `anseroids launch`
/// reports it as a dead transport. Its drone's bridge hovers, then lands it (command watchdog).
pub const EXIT_TRANSPORT_DEAD: i32 = 7;

/// Logs that `node`'s messaging is dead and exits with [`EXIT_TRANSPORT_DEAD`].
pub fn exit_transport_dead(node: &str) -> ! {
    tracing::error!(
        node,
        "DDS transport dead (RustDDS threads ended, e.g. after SIGSTOP/SIGCONT): exiting with \
         code {EXIT_TRANSPORT_DEAD}"
    );
    std::process::exit(EXIT_TRANSPORT_DEAD)
}

/// Maps a middleware error text to [`RosError::Create`] of `what`.
pub(crate) fn create_err(what: impl Into<String>) -> impl FnOnce(String) -> RosError {
    let what = what.into();
    move |reason| RosError::Create { what, reason }
}
