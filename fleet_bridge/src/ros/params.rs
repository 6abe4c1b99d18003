//! The crazyswarm2 server's parameters the bridge reads before take-off.

use crazyswarm2::DroneId;
use msg::rcl_interfaces::msg::ParameterType;
use msg::rcl_interfaces::srv::{GetParameters, GetParametersRequest};
use ros_io::RosNode;
use std::collections::BTreeMap;
use std::time::Duration;

/// crazyswarm2's server node: its parameters `<name>.params.<group>.<param>` mirror each
/// drone's firmware parameters (both servers; declared with a value when the lab file sets
/// the parameter or `firmware_params.query_all_values_on_connect` is on).
pub(super) const SERVER_GET_PARAMETERS: &str = "/crazyflie_server/get_parameters";

/// Every drone's `stabilizer.controller` as the crazyswarm2 server's parameters tell it; a
/// drone left out when the service is absent, too slow, or the value not set (the pre-flight
/// check then falls back on the lab file).
pub(super) fn read_controllers(
    node: &mut RosNode,
    ids: &[DroneId],
    timeout_s: f64,
) -> BTreeMap<DroneId, fleet::FirmwareController> {
    let mut out = BTreeMap::new();
    let limit = Duration::from_secs_f64(timeout_s.max(0.05));
    let client = match node.client::<GetParameters>(SERVER_GET_PARAMETERS) {
        Ok(c) => c,
        Err(e) => {
            tracing::warn!("{SERVER_GET_PARAMETERS}: {e}; controllers from the lab file only");
            return out;
        }
    };
    if node.wait_for_service(&client, limit).is_err() {
        tracing::info!(
            "{SERVER_GET_PARAMETERS} not found within {limit:?}: controllers from the lab file only"
        );
        return out;
    }
    let names: Vec<String> = ids
        .iter()
        .map(|id| format!("{id}.params.stabilizer.controller"))
        .collect();
    let request = GetParametersRequest {
        names: names.clone(),
    };
    let sent = match client.send(request) {
        Ok(r) => r,
        Err(e) => {
            tracing::warn!("{SERVER_GET_PARAMETERS}: {e}");
            return out;
        }
    };
    let start = std::time::Instant::now();
    while start.elapsed() < limit {
        match client.try_response() {
            Ok(Some((rid, resp))) if rid == sent => {
                for (id, v) in ids.iter().zip(&resp.values) {
                    let value = match v.r#type {
                        ParameterType::PARAMETER_INTEGER => v.integer_value as f64,
                        ParameterType::PARAMETER_DOUBLE => v.double_value,
                        _ => continue,
                    };
                    match fleet::FirmwareController::from_param(value) {
                        Ok(c) => {
                            tracing::info!(drone = %id, "stabilizer.controller {c} (crazyswarm2 parameter)");
                            out.insert(id.clone(), c);
                        }
                        Err(e) => tracing::warn!(drone = %id, "{e}"),
                    }
                }
                return out;
            }
            Ok(_) => std::thread::sleep(Duration::from_millis(5)),
            Err(e) => {
                tracing::warn!("{SERVER_GET_PARAMETERS}: {e}");
                return out;
            }
        }
    }
    tracing::warn!("{SERVER_GET_PARAMETERS}: no answer within {limit:?}");
    out
}
