//! QoS profiles that interoperate with rclpy/rclcpp defaults.
//!
//! DDS matches a writer and a reader only if the writer offers at least what the reader
//! requests (reliable >= best effort, transient local >= volatile). rclpy's
//! `create_subscription(T, topic, 10)` / `create_publisher(T, topic, 10)` use
//! RELIABLE / VOLATILE / KEEP_LAST 10. ros2-client's `QosProfile::default()` is BEST_EFFORT
//! (KEEP_LAST 1): an rclpy subscriber then logs "offering incompatible QoS ... RELIABILITY"
//! and receives nothing. So every anseroids topic uses one of these profiles:
//!
//! | profile            | reliability | durability      | history      | use / matches rclpy            |
//! |--------------------|-------------|-----------------|--------------|--------------------------------|
//! | [`reliable`]`(n)`  | RELIABLE    | VOLATILE        | KEEP_LAST n  | default for all topics; rclpy `create_*(T, topic, n)` both ways |
//! | [`sensor_data`]`(n)`| BEST_EFFORT | VOLATILE       | KEEP_LAST n  | high-rate streams; pairs with rclpy `qos_profile_sensor_data` (n=5); a best-effort *publisher* does NOT reach a default rclpy subscriber |
//! | [`latched`]`(n)`   | RELIABLE    | TRANSIENT_LOCAL | KEEP_LAST n  | config/static topics; late joiners get the last n; also serves default (volatile) readers |
//! | [`services`]`()`   | RELIABLE    | VOLATILE        | KEEP_LAST 10 | service request/reply (rmw `qos_profile_services_default`) |
//!
//! Topic QoS used by anseroids (keep this in sync with the node docs):
//! `/<cf>/pose` PoseStamped, `/<cf>/cmd_vel` Twist, `/<cf>/cmd_velocity_world` VelocityWorld,
//! `/<cf>/wake` WakeField, `/<cf>/controller_status` ControllerStatus, `/<cf>/health`
//! DroneHealth: all `reliable(10)`, except that `/<cf>/pose` and `/<cf>/wake` are subscribed
//! `sensor_data(10)` (newest-value streams; a best-effort reader sends no ACKNACK per sample).
//! `/clock`: rclpy/rosbag2 publish it best effort (KEEP_LAST 1), so subscribe with
//! `sensor_data(1)`.

use ros2_client::qos::{Durability, History, WhenFull};
pub use ros2_client::QosProfile;

/// RELIABLE / VOLATILE / KEEP_LAST `depth`: rclpy's default for `create_publisher` and
/// `create_subscription` with an integer depth.
pub fn reliable(depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast {
            depth: depth.max(1),
        })
}

/// BEST_EFFORT / VOLATILE / KEEP_LAST `depth` (rclpy `qos_profile_sensor_data` uses 5).
pub fn sensor_data(depth: usize) -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast {
            depth: depth.max(1),
        })
}

/// RELIABLE / TRANSIENT_LOCAL / KEEP_LAST `depth` ("latched").
pub fn latched(depth: usize) -> QosProfile {
    reliable(depth).durability(Durability::TransientLocal)
}

/// RELIABLE / VOLATILE / KEEP_LAST 10, the rmw default for services.
pub fn services() -> QosProfile {
    reliable(10)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ros2_client::qos::Reliability;

    #[test]
    fn reliable_profile_matches_rclpy_default_depth_10() {
        let q = reliable(10);
        assert!(matches!(q.reliability, Reliability::Reliable { .. }));
        assert!(matches!(q.durability, Durability::Volatile));
        assert!(matches!(q.history, History::KeepLast { depth: 10 }));
    }

    #[test]
    fn ros2_client_default_is_best_effort_so_we_never_use_it() {
        assert!(matches!(
            QosProfile::default().reliability,
            Reliability::BestEffort
        ));
        assert!(matches!(
            sensor_data(5).reliability,
            Reliability::BestEffort
        ));
        assert!(matches!(latched(1).durability, Durability::TransientLocal));
        assert!(matches!(
            reliable(0).history,
            History::KeepLast { depth: 1 }
        ));
    }
}
