//! Named QoS profiles for the ARCHITECTURE topic table.
//!
//! | constructor | reliability | durability | history |
//! |---|---|---|---|
//! | [`reliable(depth)`](reliable) | reliable | volatile | keep last `depth` |
//! | [`best_effort(depth)`](best_effort) | best effort | volatile | keep last `depth` |
//! | [`latched()`] | reliable | transient local | keep last 1 |
//! | [`latched_depth(depth)`](latched_depth) | reliable | transient local | keep last `depth` |
//! | [`sensor_data()`] | best effort | volatile | keep last 5 (rclcpp's SensorDataQoS) |
//! | [`clock()`] | best effort | volatile | keep last 1 (/clock) |
//! | [`diagnostics()`] | reliable | volatile | keep last 10 (/diagnostics) |

use ros2_client::qos::{Durability, History, WhenFull};
pub use ros2_client::QosProfile;

/// Reliable, volatile, keep last `depth` (rclcpp's default is depth 10).
pub fn reliable(depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast {
            depth: depth.max(1),
        })
}

/// Best effort, volatile, keep last `depth`.
pub fn best_effort(depth: usize) -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast {
            depth: depth.max(1),
        })
}

/// Reliable + transient local + keep last 1: late joiners get the last sample.
pub fn latched() -> QosProfile {
    latched_depth(1)
}

/// Reliable + transient local + keep last `depth`.
pub fn latched_depth(depth: usize) -> QosProfile {
    reliable(depth).durability(Durability::TransientLocal)
}

/// Sensor streams (odometry, sonar): best effort, keep last 5.
pub fn sensor_data() -> QosProfile {
    best_effort(5)
}

/// `/clock`: best effort, keep last 1.
pub fn clock() -> QosProfile {
    best_effort(1)
}

/// `/diagnostics`: reliable, keep last 10.
pub fn diagnostics() -> QosProfile {
    reliable(10)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ros2_client::qos::Reliability;

    #[test]
    fn profiles() {
        let l = latched();
        assert!(matches!(l.reliability, Reliability::Reliable { .. }));
        assert_eq!(l.durability, Durability::TransientLocal);
        assert_eq!(l.history, History::KeepLast { depth: 1 });
        let b = best_effort(5);
        assert_eq!(b.reliability, Reliability::BestEffort);
        assert_eq!(b.durability, Durability::Volatile);
        assert_eq!(b.history, History::KeepLast { depth: 5 });
        assert_eq!(reliable(0).history, History::KeepLast { depth: 1 });
        assert_eq!(clock().history, History::KeepLast { depth: 1 });
        assert!(matches!(
            diagnostics().reliability,
            Reliability::Reliable { .. }
        ));
    }
}
