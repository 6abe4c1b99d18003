//! The checks before take-off: a crowded domain, the pose rates.

use super::transport::BridgeIo;
use crate::backend::FleetBackend;
use crate::node::BridgeNode;
use crazyswarm2::DroneId;
use node_kit::stop::signal_count;
use node_kit::Clock;
use ros_io::RosNode;
use std::time::Duration;

/// How long discovery runs before the domain check (every participant's writers known).
pub(super) const DOMAIN_SETTLE: Duration = Duration::from_millis(1500);

/// Take-off is refused while another participant on the domain commands or impersonates
/// these drones ([`crate::domain_check`]). Call after [`DOMAIN_SETTLE`] of discovery.
pub(super) fn refuse_a_crowded_domain(node: &RosNode, ids: &[DroneId]) -> anyhow::Result<()> {
    let writers = node.discovered_writers();
    let found = crate::domain_check::conflicts(
        ids,
        writers
            .iter()
            .map(|w| (w.topic_name.as_str(), w.participant.as_str())),
    );
    for c in &found {
        tracing::error!("{c}");
    }
    match found.first() {
        None => Ok(()),
        Some(first) => anyhow::bail!(
            "refusing to take off: {} conflict(s) on ROS domain {}, first: {first}",
            found.len(),
            node.domain_id()
        ),
    }
}

/// Before take-off: listens to the poses for [`DOMAIN_SETTLE`] (discovery settles meanwhile),
/// then refuses a crowded domain ([`refuse_a_crowded_domain`]) and a pose rate below
/// `fleet.pose_rate_min_hz` ([`BridgeNode::check_pose_rates`]); warns about a rate below
/// `fleet.pose_rate_warn_hz`. An emergency stop or a signal meanwhile is kept for the loop.
pub(super) fn preflight<B: FleetBackend>(
    io: &mut BridgeIo,
    logic: &mut BridgeNode<B>,
    clock: &impl Clock,
) -> anyhow::Result<()> {
    let end = clock.mono().after(DOMAIN_SETTLE);
    logic.listen_for_poses(clock.mono());
    while clock.mono() < end && signal_count() == 0 {
        let now = clock.mono();
        for (id, m, from) in io.receive_poses() {
            logic.on_pose(&id, &m, from.as_deref(), now);
        }
        clock.sleep_until(now + 0.01);
    }
    refuse_a_crowded_domain(&io.node, &io.ids)?;
    if signal_count() > 0 {
        return Ok(()); // the loop exits before take-off
    }
    match logic.check_pose_rates(clock.mono()) {
        Ok(warnings) => {
            for w in warnings {
                tracing::warn!("{w}");
            }
            let rates: Vec<String> = io
                .ids
                .iter()
                .map(|id| {
                    let r = logic.pose_rate_hz(id, clock.mono()).unwrap_or(f64::NAN);
                    format!("{id} {r:.0} Hz")
                })
                .collect();
            tracing::info!(
                source = io.source.as_str(),
                "pose rates before take-off: {}",
                rates.join(", ")
            );
            Ok(())
        }
        Err(e) => anyhow::bail!("refusing to take off: {e}"),
    }
}
