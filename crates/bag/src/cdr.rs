//! CDR payloads as ROS 2 (rmw) puts them on the wire and rosbag2 stores them: a 4-byte
//! encapsulation header (`00 01 00 00` = CDR little-endian) followed by the body, with
//! alignment counted from the end of the header. Uses `cdr-encoding` (as rustdds does).

use byteorder::{BigEndian, LittleEndian};
use serde::{de::DeserializeOwned, Serialize};

/// Encapsulation header for plain CDR, little-endian (what every Jazzy rmw emits here).
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];
/// Encapsulation header for plain CDR, big-endian.
pub const CDR_BE_HEADER: [u8; 4] = [0x00, 0x00, 0x00, 0x00];

/// Why a CDR payload could not be encoded or decoded.
#[derive(Debug, thiserror::Error)]
pub enum CdrError {
    /// Fewer than 4 bytes: no encapsulation header.
    #[error("CDR payload of {0} bytes has no 4-byte encapsulation header")]
    TooShort(usize),
    /// Encapsulation other than plain CDR LE/BE (e.g. XCDR2 or parameter lists).
    #[error("unsupported CDR encapsulation {0:#04x}{1:02x}")]
    UnsupportedEncapsulation(u8, u8),
    /// The body does not match the requested type.
    #[error("CDR body: {0}")]
    Body(#[from] cdr_encoding::Error),
}

/// Decodes a serialized ROS 2 message (header + CDR body) into `T`.
///
/// `T`'s fields must be declared in `.msg` order with matching widths. Trailing bytes
/// (alignment padding) are ignored.
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, CdrError> {
    if bytes.len() < 4 {
        return Err(CdrError::TooShort(bytes.len()));
    }
    let body = &bytes[4..];
    match (bytes[0], bytes[1]) {
        (0x00, 0x01) => Ok(cdr_encoding::from_bytes::<T, LittleEndian>(body)?.0),
        (0x00, 0x00) => Ok(cdr_encoding::from_bytes::<T, BigEndian>(body)?.0),
        (a, b) => Err(CdrError::UnsupportedEncapsulation(a, b)),
    }
}

/// Encodes `value` as a little-endian CDR payload with its encapsulation header.
pub fn encode<T: Serialize>(value: &T) -> Result<Vec<u8>, CdrError> {
    let mut out = Vec::with_capacity(64);
    out.extend_from_slice(&CDR_LE_HEADER);
    cdr_encoding::to_writer::<T, LittleEndian, _>(&mut out, value)?;
    Ok(out)
}
