//! Offline simulation of an anseroid flock: scenario files, a deterministic fixed-step
//! simulator, and the analysis that turns a run into the paper's figures of merit.

pub mod analysis;
pub mod checks;
pub mod engine;
pub mod figures;
pub mod recorded;
pub mod robustness;
pub mod run;
pub mod scenario;
pub mod sweep;

pub use analysis::Shape;
pub use engine::{SimError, Simulator};
pub use model::config::ConfigError;
pub use run::{run, run_on, RunResult, Summary};
pub use scenario::Scenario;
