//! CDR encoding as ROS 2 puts it on the wire and into rosbag2: a 4-byte encapsulation
//! header (`00 01 00 00` = CDR little endian) followed by the little-endian CDR body
//! (alignment counted from the start of the body). Uses the `cdr-encoding` crate that
//! RustDDS/ros2-client use, so bytes match what our nodes publish.

use byteorder::{BigEndian, LittleEndian};
use serde::{de::DeserializeOwned, Serialize};

/// Encapsulation header for plain CDR, little endian (what ROS 2 writes).
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];
/// Encapsulation header for plain CDR, big endian (accepted when reading).
pub const CDR_BE_HEADER: [u8; 4] = [0x00, 0x00, 0x00, 0x00];

/// CDR encode/decode failures.
#[derive(Debug, thiserror::Error)]
pub enum CdrError {
    /// Fewer than the 4 header bytes were given.
    #[error("CDR buffer too short: {0} bytes, need at least 4")]
    TooShort(usize),
    /// The encapsulation kind is not plain CDR (e.g. XCDR2 or parameter lists).
    #[error("unsupported CDR encapsulation {0:02x} {1:02x}")]
    UnsupportedEncapsulation(u8, u8),
    /// The body did not match the type.
    #[error("CDR decode/encode failed: {0}")]
    Codec(#[from] cdr_encoding::Error),
}

/// Serialises `value` to header + little-endian CDR body.
pub fn to_vec<T: Serialize>(value: &T) -> Result<Vec<u8>, CdrError> {
    let body = cdr_encoding::to_vec::<T, LittleEndian>(value)?;
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&CDR_LE_HEADER);
    out.extend_from_slice(&body);
    Ok(out)
}

/// Deserialises header + CDR body (either byte order). Trailing padding is ignored.
pub fn from_slice<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, CdrError> {
    if bytes.len() < 4 {
        return Err(CdrError::TooShort(bytes.len()));
    }
    let body = &bytes[4..];
    let (value, _consumed) = match (bytes[0], bytes[1]) {
        (0x00, 0x01) => cdr_encoding::from_bytes::<T, LittleEndian>(body)?,
        (0x00, 0x00) => cdr_encoding::from_bytes::<T, BigEndian>(body)?,
        (a, b) => return Err(CdrError::UnsupportedEncapsulation(a, b)),
    };
    Ok(value)
}
