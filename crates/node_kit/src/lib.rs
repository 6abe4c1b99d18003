//! What every node of the suite needs, free of middleware: the fleet as seen through its pose
//! topics, pacing and rate caps, latency windows, the stop flag, the logging set-up and the
//! typed node clock. Node crates depend on this and on `ros_io`, never on each other.
//!
//! - [`fleet_view`]: pose tracking (speed estimate, freshness, NaN rejection, lab → model);
//! - [`pacing`]: per-key rate caps and the publish schedule of event-driven nodes;
//! - [`latency`]: latency percentiles for the periodic stats lines;
//! - [`args`]: the command-line arguments every node shares ([`args::CommonArgs`]);
//! - [`event_loop`]: the one loop every node runs ([`event_loop::NodeLoop`] callbacks);
//! - [`clock`]: [`clock::WallTime`], [`clock::MonoTime`], [`clock::Clock`] with a mock;
//! - [`sim_time`]: `use_sim_time` (`/clock`) and the [`NodeClock`] a node picks at start-up;
//! - [`stop`], [`logging`]: process-wide signal handling and `tracing` set-up;
//! - [`ready`]: the `READY` line (counted, not printed, in a composed process);
//! - [`startup`]: the start-up watchdog (a stalled middleware start-up ends the process).

pub mod args;
pub mod clock;
pub mod event_loop;
pub mod fleet_view;
pub mod latency;
pub mod logging;
pub mod pacing;
pub mod ready;
pub mod sim_time;
pub mod startup;
pub mod stop;

pub use clock::{
    wait_deadline, Clock, MockClock, MonoTime, Stamp, SystemClock, WallTime, MAX_SLEEP,
};
pub use logging::init_logging;
pub use sim_time::{NoClock, NodeClock, ScaledClock, SimClock, SimStartError, FIRST_CLOCK_WAIT};
pub use stop::stop_flag;
