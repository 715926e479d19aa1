//! `builtin_interfaces`: time stamps and durations.

use serde::{Deserialize, Serialize};

const NANOS_PER_SEC: i64 = 1_000_000_000;

/// `builtin_interfaces/Time`: seconds and nanoseconds since the epoch of its clock.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
pub struct Time {
    /// `int32 sec`.
    pub sec: i32,
    /// `uint32 nanosec`, in `0..1_000_000_000`.
    pub nanosec: u32,
}

/// `builtin_interfaces/Duration`: `sec + nanosec * 1e-9` seconds; negative durations
/// have a negative `sec` and a non-negative `nanosec` (as ROS normalises them).
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
pub struct Duration {
    /// `int32 sec`.
    pub sec: i32,
    /// `uint32 nanosec`, in `0..1_000_000_000`.
    pub nanosec: u32,
}

/// Splits nanoseconds into (sec, nanosec) with nanosec in [0, 1e9), saturating `sec`.
fn split_nanos(nanos: i64) -> (i32, u32) {
    let sec = nanos.div_euclid(NANOS_PER_SEC);
    let nsec = nanos.rem_euclid(NANOS_PER_SEC) as u32;
    if sec > i32::MAX as i64 {
        (i32::MAX, 999_999_999)
    } else if sec < i32::MIN as i64 {
        (i32::MIN, 0)
    } else {
        (sec as i32, nsec)
    }
}

/// Rounds seconds to whole nanoseconds (NaN becomes 0, infinities saturate).
fn secs_to_nanos(secs: f64) -> i64 {
    if secs.is_nan() {
        0
    } else {
        // `as` saturates on overflow.
        (secs * 1e9).round() as i64
    }
}

macro_rules! time_like {
    ($ty:ident) => {
        impl $ty {
            /// Builds from whole seconds and nanoseconds (`nanosec` must be below 1e9).
            pub const fn new(sec: i32, nanosec: u32) -> Self {
                Self { sec, nanosec }
            }

            /// From seconds as `f64`, rounded to the nearest nanosecond. Negative values
            /// give a negative `sec` and `nanosec` in `0..1e9` (-0.25 s is `{-1, 750000000}`);
            /// values beyond the `i32` range saturate; NaN gives zero.
            pub fn from_secs_f64(secs: f64) -> Self {
                let (sec, nanosec) = split_nanos(secs_to_nanos(secs));
                Self { sec, nanosec }
            }

            /// From a signed count of nanoseconds (saturating at the `i32` seconds range).
            pub fn from_nanos(nanos: i64) -> Self {
                let (sec, nanosec) = split_nanos(nanos);
                Self { sec, nanosec }
            }

            /// The value in seconds.
            pub fn as_secs_f64(&self) -> f64 {
                self.sec as f64 + self.nanosec as f64 * 1e-9
            }

            /// The value in nanoseconds.
            pub fn as_nanos(&self) -> i64 {
                self.sec as i64 * NANOS_PER_SEC + self.nanosec as i64
            }
        }
    };
}
time_like!(Time);
time_like!(Duration);

crate::ros_type!("builtin_interfaces": Time => "Time", Duration => "Duration");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn from_secs_f64_splits_and_rounds() {
        assert_eq!(Time::from_secs_f64(12.5), Time::new(12, 500_000_000));
        assert_eq!(Time::from_secs_f64(0.0), Time::new(0, 0));
        assert_eq!(Time::from_secs_f64(1.000_000_000_4), Time::new(1, 0));
        assert_eq!(Time::from_secs_f64(1.999_999_999_6), Time::new(2, 0));
        assert_eq!(Time::from_secs_f64(-0.25), Time::new(-1, 750_000_000));
        assert_eq!(
            Duration::from_secs_f64(-2.5),
            Duration::new(-3, 500_000_000)
        );
        assert_eq!(Time::from_secs_f64(f64::NAN), Time::new(0, 0));
        assert_eq!(Time::from_secs_f64(1e12), Time::new(i32::MAX, 999_999_999));
        assert_eq!(Time::from_secs_f64(-1e12), Time::new(i32::MIN, 0));
    }

    #[test]
    fn nanos_round_trip() {
        let t = Time::new(1_700_000_123, 456_789_012);
        assert_eq!(t.as_nanos(), 1_700_000_123_456_789_012);
        assert_eq!(Time::from_nanos(t.as_nanos()), t);
        assert_eq!(Duration::from_nanos(-1), Duration::new(-1, 999_999_999));
        assert_eq!(Duration::new(-3, 500_000_000).as_secs_f64(), -2.5);
    }
}
