//! Time points of the node graph, typed by their timebase so that passing one where the other
//! is meant does not compile.
//!
//! - [`WallTime`]: the ROS clock, s since the Unix epoch. Message header stamps, pose freshness
//!   and everything a message carries use it, so a stamp means the same on every host.
//! - [`MonoTime`]: s on a monotonic clock since the node's clock started. Loops, deadlines,
//!   watchdogs and rates use it: it never jumps when NTP steps the wall clock.
//!
//! Both are `f64` seconds inside. A difference of two points of one timebase is an `f64`
//! duration in s (`now - since`); a point plus or minus `f64` seconds is a point of the same
//! timebase. Code that works in either timebase (rate caps, plausibility gates, the moving
//! frame) is generic over [`Stamp`]. Where the clocks come from is `node_kit::clock`; the one
//! conversion between a message stamp (`builtin_interfaces/Time`) and a [`WallTime`] is
//! `ros_io::convert`.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::ops::{Add, AddAssign, Sub};
use std::time::Duration;

/// A point in time of one timebase, s inside.
pub trait Stamp:
    Copy
    + PartialEq
    + PartialOrd
    + fmt::Debug
    + Default
    + Send
    + Sync
    + 'static
    + Sub<Output = f64>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
{
    /// The point `s` seconds after this timebase's zero.
    fn from_secs(s: f64) -> Self;
    /// Seconds since this timebase's zero.
    fn secs(self) -> f64;
    /// True unless the seconds are NaN or infinite.
    fn is_finite(self) -> bool {
        self.secs().is_finite()
    }
    /// This point plus `d`.
    fn after(self, d: Duration) -> Self {
        Self::from_secs(self.secs() + d.as_secs_f64())
    }
    /// Time from `earlier` to `self` (zero if `earlier` is later or either is not finite).
    fn since(self, earlier: Self) -> Duration {
        let s = self.secs() - earlier.secs();
        Duration::try_from_secs_f64(s.max(0.0)).unwrap_or(Duration::ZERO)
    }
}

macro_rules! stamp_type {
    ($(#[$doc:meta])* $name:ident, $what:literal) => {
        $(#[$doc])*
        #[derive(Clone, Copy, PartialEq, PartialOrd, Default, Serialize, Deserialize)]
        #[serde(transparent)]
        pub struct $name(pub f64);

        impl Stamp for $name {
            fn from_secs(s: f64) -> Self {
                Self(s)
            }
            fn secs(self) -> f64 {
                self.0
            }
        }

        impl $name {
            /// Seconds since this timebase's zero.
            pub fn secs(self) -> f64 {
                self.0
            }
            /// This point plus `d`.
            pub fn after(self, d: Duration) -> Self {
                Stamp::after(self, d)
            }
            /// Time from `earlier` to `self` (zero if `earlier` is later).
            pub fn since(self, earlier: Self) -> Duration {
                Stamp::since(self, earlier)
            }
            /// True unless the seconds are NaN or infinite.
            pub fn is_finite(self) -> bool {
                self.0.is_finite()
            }
            /// The later of two points (a NaN loses).
            pub fn max(self, other: Self) -> Self {
                Self(self.0.max(other.0))
            }
            /// The earlier of two points (a NaN loses).
            pub fn min(self, other: Self) -> Self {
                Self(self.0.min(other.0))
            }
        }

        /// Duration from `rhs` to `self`, s (negative if `rhs` is later).
        impl Sub for $name {
            type Output = f64;
            fn sub(self, rhs: Self) -> f64 {
                self.0 - rhs.0
            }
        }

        /// The point `rhs` s later.
        impl Add<f64> for $name {
            type Output = Self;
            fn add(self, rhs: f64) -> Self {
                Self(self.0 + rhs)
            }
        }

        impl AddAssign<f64> for $name {
            fn add_assign(&mut self, rhs: f64) {
                self.0 += rhs;
            }
        }

        /// The point `rhs` s earlier.
        impl Sub<f64> for $name {
            type Output = Self;
            fn sub(self, rhs: f64) -> Self {
                Self(self.0 - rhs)
            }
        }

        impl fmt::Debug for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, concat!($what, "({:?} s)"), self.0)
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "{:.3} s", self.0)
            }
        }
    };
}

stamp_type!(
    /// Seconds since the Unix epoch on the wall (ROS) clock.
    WallTime,
    "WallTime"
);

stamp_type!(
    /// Seconds since the clock's start on a monotonic clock.
    MonoTime,
    "MonoTime"
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_of_one_timebase_subtract_to_seconds_and_move_by_seconds() {
        let a = MonoTime(2.0);
        let b = a + 0.5;
        assert_eq!(b, MonoTime(2.5));
        assert!((b - a - 0.5).abs() < 1e-12);
        assert!(a - b < 0.0, "a difference is signed");
        assert_eq!(b - 0.5, a);
        assert_eq!(b.since(a), Duration::from_millis(500));
        assert_eq!(a.since(b), Duration::ZERO);
        assert_eq!(a.after(Duration::from_secs(1)), MonoTime(3.0));
    }

    #[test]
    fn a_non_finite_point_is_said_so_and_never_panics_a_duration() {
        let nan = WallTime(f64::NAN);
        assert!(!nan.is_finite());
        assert_eq!(nan.since(WallTime(0.0)), Duration::ZERO);
        assert_eq!(WallTime(f64::INFINITY).since(WallTime(0.0)), Duration::ZERO);
    }

    #[test]
    fn generic_code_sees_either_timebase_through_stamp() {
        fn half_way<T: Stamp>(a: T, b: T) -> T {
            a + 0.5 * (b - a)
        }
        assert_eq!(half_way(WallTime(10.0), WallTime(12.0)), WallTime(11.0));
        assert_eq!(half_way(MonoTime(0.0), MonoTime(1.0)), MonoTime(0.5));
    }

    #[test]
    fn a_stamp_prints_its_timebase_and_its_seconds() {
        let s = format!("{:?} {}", MonoTime(1.5), WallTime(2.0));
        assert_eq!(s, "MonoTime(1.5 s) 2.000 s");
    }
}
