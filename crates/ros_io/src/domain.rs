//! `ROS_DOMAIN_ID` handling (ros2-client itself always uses domain 0).

use crate::RosError;

/// Highest `ROS_DOMAIN_ID` that maps to valid UDP ports under the default RTPS port mapping
/// (same limit rcl enforces on Linux).
pub const MAX_DOMAIN_ID: u16 = 232;

/// Reads `ROS_DOMAIN_ID` like rcl does: unset or empty means 0, otherwise an integer in
/// 0..=[`MAX_DOMAIN_ID`].
pub fn domain_id_from_env() -> Result<u16, RosError> {
    parse_domain_id(std::env::var("ROS_DOMAIN_ID").ok().as_deref())
}

/// Parses a `ROS_DOMAIN_ID` value (`None` = unset).
pub fn parse_domain_id(value: Option<&str>) -> Result<u16, RosError> {
    let Some(raw) = value else { return Ok(0) };
    let v = raw.trim();
    if v.is_empty() {
        return Ok(0);
    }
    match v.parse::<u16>() {
        Ok(id) if id <= MAX_DOMAIN_ID => Ok(id),
        _ => Err(RosError::BadDomainId {
            value: raw.to_string(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn domain_id_unset_or_empty_is_zero() {
        assert_eq!(parse_domain_id(None).ok(), Some(0));
        assert_eq!(parse_domain_id(Some("")).ok(), Some(0));
        assert_eq!(parse_domain_id(Some(" 42 ")).ok(), Some(42));
        assert_eq!(parse_domain_id(Some("232")).ok(), Some(232));
    }

    #[test]
    fn domain_id_out_of_range_or_garbage_is_rejected() {
        for bad in ["233", "-1", "abc", "1.5", "70000"] {
            assert!(
                matches!(
                    parse_domain_id(Some(bad)),
                    Err(RosError::BadDomainId { .. })
                ),
                "{bad} accepted"
            );
        }
    }
}
