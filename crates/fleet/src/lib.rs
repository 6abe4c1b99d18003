//! What a testbed run is made of, read from files: the drones (crazyswarm2's
//! `crazyflies.yaml` layout, so a lab's existing file works as it is) and the suite's own
//! parameters (model, controller, lab frame, safety, mock hardware, recording).

pub mod firmware;
pub mod fleet_file;
pub mod parameters;
pub mod registry;

pub use fleet_file::FleetFile;
pub use model::config::ConfigError;
pub use parameters::{ParamValue, Parameter};
pub mod geometry;
pub mod moving_frame;
pub mod pose_gate;
pub mod pose_source;

pub use firmware::{FirmwareController, SetpointKind};
pub use geometry::{LabFrame, Pose, PoseError};
pub use moving_frame::{FrameMode, FrameMotion, MovingFrameConfig, Treadmill, MODEL_FRAME_TOPIC};
pub use pose_gate::{PoseGate, PoseGateConfig, PoseRejection};
pub use pose_source::{PoseSource, PoseSourceSettings, MOCAP_POSES_TOPIC};
