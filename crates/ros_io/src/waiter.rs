//! [`Waiter`]: block a node's thread until a subscription has data or a deadline passes.

use std::time::Instant;

use msg::RosMessage;
use ros2_client::dds::rustdds::mio1;

use crate::error::create_err;
use crate::{RosError, Subscription};

/// Blocks a node's thread until one of its registered subscriptions has a new sample, or a
/// deadline passes: the event-driven replacement for polling on a fixed tick.
///
/// Built on the mio 1 readiness that RustDDS gives every reader (a socket pair it writes to on
/// each cache change; `take` drains it). Readiness is edge-triggered, so after a wake-up drain
/// every subscription until it is empty ([`Subscription::try_recv_all`]), or the next sample
/// may not wake the waiter again; data that arrived before a subscription was added signals
/// nothing, so drain once after adding. A wake-up for a sample already taken can happen and is
/// harmless.
pub struct Waiter {
    poll: mio1::Poll,
    events: mio1::Events,
    registrar: Registrar,
}

/// A handle that adds subscriptions to a [`Waiter`] (cheap to clone; can be kept by whatever
/// creates subscriptions later, e.g. when a new topic is discovered).
#[derive(Clone)]
pub struct Registrar {
    registry: std::sync::Arc<mio1::Registry>,
}

impl Registrar {
    /// Wakes the waiter whenever `sub` receives a sample; [`Waiter::wait_until`] then reports
    /// `key` (any number: keys need not be unique). A subscription belongs to one waiter.
    pub fn add<T: RosMessage>(
        &self,
        sub: &mut Subscription<T>,
        key: usize,
    ) -> Result<(), RosError> {
        mio1::event::Source::register(
            &mut sub.inner,
            &self.registry,
            mio1::Token(key),
            mio1::Interest::READABLE,
        )
        .map_err(|e| create_err(format!("waiter registration of {}", sub.topic))(e.to_string()))
    }

    /// Stops `sub` waking the waiter (`take` still reads it); [`Registrar::add`] resumes. A
    /// sample already waiting when it is added again wakes the waiter at once (epoll reports a
    /// readable source on registration).
    pub fn remove<T: RosMessage>(&self, sub: &mut Subscription<T>) -> Result<(), RosError> {
        mio1::event::Source::deregister(&mut sub.inner, &self.registry).map_err(|e| {
            RosError::Read {
                topic: sub.topic.clone(),
                reason: format!("waiter deregistration: {e}"),
            }
        })
    }
}

impl Registrar {
    /// A handle that wakes the waiter from any thread, reported as `key` (in-memory inputs:
    /// the pose view of a composed process). One per waiter (mio allows a single waker per
    /// poll).
    pub fn waker(&self, key: usize) -> Result<mio1::Waker, RosError> {
        mio1::Waker::new(&self.registry, mio1::Token(key))
            .map_err(|e| create_err("waiter wake-up")(e.to_string()))
    }
}

impl Waiter {
    /// A waiter with no subscriptions (one epoll instance).
    pub fn new() -> Result<Self, RosError> {
        let poll = mio1::Poll::new().map_err(|e| create_err("waiter")(e.to_string()))?;
        let registry = poll
            .registry()
            .try_clone()
            .map_err(|e| create_err("waiter")(e.to_string()))?;
        Ok(Self {
            poll,
            events: mio1::Events::with_capacity(64),
            registrar: Registrar {
                registry: std::sync::Arc::new(registry),
            },
        })
    }

    /// See [`Registrar::add`].
    pub fn add<T: RosMessage>(
        &self,
        sub: &mut Subscription<T>,
        key: usize,
    ) -> Result<(), RosError> {
        self.registrar.add(sub, key)
    }

    /// A handle to add subscriptions later.
    pub fn registrar(&self) -> Registrar {
        self.registrar.clone()
    }

    /// Sleeps until a registered subscription is signalled or `deadline` passes, and returns
    /// the keys signalled (sorted, no repeats; empty at the deadline or when a signal
    /// interrupted the wait). The timeout has the kernel's millisecond resolution and is never
    /// early, so a deadline may be overshot by up to ~1 ms; a sample wakes it at once.
    pub fn wait_until(&mut self, deadline: Instant) -> Result<Vec<usize>, RosError> {
        let timeout = deadline.saturating_duration_since(Instant::now());
        match self.poll.poll(&mut self.events, Some(timeout)) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => return Ok(Vec::new()),
            Err(e) => {
                return Err(RosError::Read {
                    topic: "(waiter)".into(),
                    reason: e.to_string(),
                })
            }
        }
        let mut keys: Vec<usize> = self.events.iter().map(|e| e.token().0).collect();
        keys.sort_unstable();
        keys.dedup();
        Ok(keys)
    }
}
