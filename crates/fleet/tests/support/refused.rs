//! The check every table of checked-in invalid files runs (`#[path]`-included by the test files
//! that need it, so the fuzz helpers stay out of them).

use fleet::ConfigError;
use std::path::Path;

/// Asserts that loading `path` (named `name` in messages) was refused with
/// [`ConfigError::Invalid`] naming that file and a reason containing `reason`; returns the
/// field and the reason for the caller's own checks of the field.
pub fn refused<T: std::fmt::Debug>(
    name: &str,
    path: &Path,
    loaded: Result<T, ConfigError>,
    reason: &str,
) -> (String, String) {
    match loaded {
        Ok(x) => panic!("{name}: loaded, must be refused: {x:?}"),
        Err(ConfigError::Invalid {
            file,
            field,
            reason: r,
        }) => {
            assert_eq!(file, path, "{name}");
            assert!(r.contains(reason), "{name}: reason {r:?} lacks {reason:?}");
            (field, r)
        }
        Err(e) => panic!("{name}: {e}, expected ConfigError::Invalid"),
    }
}
