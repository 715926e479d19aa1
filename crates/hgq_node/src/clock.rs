//! The node's time source ([`Clock`]: system time, or `/clock` under
//! `use_sim_time`) and a periodic timer on it ([`Rate`]), like rclcpp's timers
//! on the node clock: under sim time a 10 Hz [`Rate`] fires every 0.1 s of sim
//! time whatever the simulator's real-time factor, and not at all while
//! `/clock` stands still.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use ros2_client::builtin_interfaces::Time;
use ros2_client::ROSTime;
use tokio::sync::watch;
use tokio::time::{Interval, MissedTickBehavior};

/// How often a [`Rate`] waiting on sim time looks again whether `use_sim_time`
/// was switched off (a `/clock` message wakes it at once).
const SIM_RECHECK: Duration = Duration::from_millis(100);

/// The node's time source: system time, or `/clock` when `use_sim_time` is
/// true (zero until the first `/clock` message, as in ROS).
#[derive(Clone, Debug)]
pub struct Clock {
    use_sim: Arc<AtomicBool>,
    sim_now: Arc<Mutex<ROSTime>>,
    /// Bumped on every `/clock` message, for [`Rate`]s waiting on sim time.
    sim_changed: Arc<watch::Sender<i64>>,
    /// `/clock` jumps back by more than [`JUMP_BACK_NS`] so far.
    jumps: Arc<AtomicU64>,
}

/// A `/clock` that goes back by more than this is a time jump (a restarted
/// simulator), as rclcpp's jump handlers see it: 1 s.
pub const JUMP_BACK_NS: i64 = 1_000_000_000;

impl Clock {
    /// A clock on system time.
    pub fn system() -> Clock {
        Clock {
            use_sim: Arc::new(AtomicBool::new(false)),
            sim_now: Arc::new(Mutex::new(ROSTime::ZERO)),
            sim_changed: Arc::new(watch::channel(0).0),
            jumps: Arc::new(AtomicU64::new(0)),
        }
    }

    /// How many times `/clock` went back by more than [`JUMP_BACK_NS`]; a node
    /// that sees it change resets its time-based state.
    pub fn jumps(&self) -> u64 {
        self.jumps.load(Ordering::Relaxed)
    }

    /// Is simulated time in use?
    pub fn is_sim(&self) -> bool {
        self.use_sim.load(Ordering::Relaxed)
    }

    /// Current time.
    pub fn now(&self) -> ROSTime {
        if self.is_sim() {
            self.sim_now.lock().map(|t| *t).unwrap_or(ROSTime::ZERO)
        } else {
            ROSTime::from(Time::now())
        }
    }

    /// Current time as a message stamp (`builtin_interfaces/Time`).
    pub fn stamp(&self) -> hgq_msgs::builtin_interfaces::Time {
        hgq_msgs::builtin_interfaces::Time::from_nanos(self.now().to_nanos())
    }

    /// Current time in seconds.
    pub fn now_secs(&self) -> f64 {
        self.now().to_nanos() as f64 * 1e-9
    }

    /// A timer that fires every `period` of this clock; see [`Rate`].
    pub fn rate(&self, period: Duration) -> Rate {
        Rate::new(self.clone(), period)
    }

    /// Switch between system time and `/clock`.
    pub fn set_sim(&self, on: bool) {
        self.use_sim.store(on, Ordering::Relaxed);
    }

    /// The latest `/clock` time (what [`HgqNode`](crate::HgqNode) does on each
    /// `/clock` message); wakes every [`Rate`] waiting on sim time.
    pub fn set_sim_now(&self, t: ROSTime) {
        if let Ok(mut g) = self.sim_now.lock() {
            if t.to_nanos() < g.to_nanos() - JUMP_BACK_NS {
                self.jumps.fetch_add(1, Ordering::Relaxed);
            }
            *g = t;
        }
        self.sim_changed.send_modify(|n| *n = n.wrapping_add(1));
    }
}

/// When a [`Rate`] on sim time ticks, as a pure schedule of sim-time nanoseconds
/// (so `hgq replay` ticks exactly as the nodes do): the first call ticks; then a
/// tick is due once `now` reaches the next one, keeping the phase when on time and
/// re-phasing when late by a period or more; a clock that went back by more than two
/// periods (a restarted simulator) starts again from it.
#[derive(Debug, Clone)]
pub struct SimSchedule {
    period: i64,
    next: Option<i64>,
}

impl SimSchedule {
    /// A schedule of `period` (at least 100 µs).
    pub fn new(period: Duration) -> SimSchedule {
        SimSchedule {
            period: period.max(Duration::from_micros(100)).as_nanos() as i64,
            next: None,
        }
    }

    /// Forget the phase: the next call ticks.
    pub fn reset(&mut self) {
        self.next = None;
    }

    /// Whether a tick is due at sim time `now` (ns); a due tick is taken.
    pub fn due(&mut self, now: i64) -> bool {
        let period = self.period;
        match self.next {
            None => {
                self.next = Some(now + period);
                true
            }
            Some(next) if now >= next => {
                let after = next + period;
                self.next = Some(if after > now { after } else { now + period });
                true
            }
            Some(next) if next - now > 2 * period => {
                self.next = Some(now + period);
                true
            }
            Some(_) => false,
        }
    }
}

/// A periodic timer on a node's [`Clock`].
///
/// On system time it is a tokio interval (missed ticks skipped). On sim time it
/// fires when `/clock` has advanced by `period` since the last tick, so a
/// control loop keeps its rate in mission time at any real-time factor; if the
/// clock jumps forward by several periods it fires once and re-phases (no
/// burst), and if it jumps back (a restarted simulator) it re-phases from the
/// new time. The first tick is immediate. [`Rate::tick`] is cancel-safe, so it
/// can sit in a `tokio::select!` beside subscriptions.
#[derive(Debug)]
pub struct Rate {
    clock: Clock,
    period: Duration,
    wall: Interval,
    /// The ticks on sim time.
    next_sim: SimSchedule,
    changed: watch::Receiver<i64>,
}

impl Rate {
    fn new(clock: Clock, period: Duration) -> Rate {
        let period = period.max(Duration::from_micros(100));
        let mut wall = tokio::time::interval(period);
        wall.set_missed_tick_behavior(MissedTickBehavior::Skip);
        let changed = clock.sim_changed.subscribe();
        Rate {
            clock,
            period,
            wall,
            next_sim: SimSchedule::new(period),
            changed,
        }
    }

    /// The period, in this clock's time.
    pub fn period(&self) -> Duration {
        self.period
    }

    /// Wait for the next tick.
    pub async fn tick(&mut self) {
        loop {
            if !self.clock.is_sim() {
                self.next_sim.reset();
                self.wall.tick().await;
                return;
            }
            // Mark the current /clock value seen before reading the time, so a
            // message that lands in between wakes the wait below.
            self.changed.borrow_and_update();
            let now = self.clock.now().to_nanos();
            if self.next_sim.due(now) {
                return;
            }
            tokio::select! {
                r = self.changed.changed() => {
                    if r.is_err() {
                        // The clock is gone with its node: nothing will ever tick.
                        std::future::pending::<()>().await;
                    }
                }
                _ = tokio::time::sleep(SIM_RECHECK) => {}
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clock_that_goes_back_counts_a_jump() {
        let c = Clock::system();
        c.set_sim(true);
        let at = |s: f64| ROSTime::from_nanos((s * 1e9) as i64);
        c.set_sim_now(at(30.0));
        c.set_sim_now(at(29.5));
        assert_eq!(c.jumps(), 0, "half a second back is jitter");
        c.set_sim_now(at(0.1));
        assert_eq!(c.jumps(), 1);
        c.set_sim_now(at(0.2));
        assert_eq!(c.jumps(), 1);
    }

    #[test]
    fn sim_schedule_keeps_phase_rephases_when_late_and_restarts_on_a_jump_back() {
        let ms = 1_000_000;
        let mut s = SimSchedule::new(Duration::from_millis(100));
        assert!(s.due(0), "the first call ticks");
        assert!(!s.due(50 * ms));
        assert!(s.due(100 * ms));
        assert!(s.due(205 * ms), "on time within a period: phase kept");
        assert!(!s.due(250 * ms));
        assert!(s.due(300 * ms));
        assert!(s.due(900 * ms), "late: re-phased from now");
        assert!(!s.due(950 * ms));
        assert!(s.due(1000 * ms));
        assert!(s.due(10 * ms), "the clock went back: start again");
        assert!(!s.due(20 * ms));
    }

    fn sim_clock(t: f64) -> Clock {
        let c = Clock::system();
        c.set_sim(true);
        c.set_sim_now(ROSTime::from_nanos((t * 1e9).round() as i64));
        c
    }

    fn set(c: &Clock, t: f64) {
        c.set_sim_now(ROSTime::from_nanos((t * 1e9).round() as i64));
    }

    /// Does `tick` complete within a few polls (with the clock as it is)?
    async fn ticks(r: &mut Rate) -> bool {
        tokio::time::timeout(Duration::from_millis(20), r.tick())
            .await
            .is_ok()
    }

    #[tokio::test]
    async fn sim_rate_fires_per_period_of_sim_time() {
        let c = sim_clock(10.0);
        let mut r = c.rate(Duration::from_millis(100));
        assert!(ticks(&mut r).await, "first tick is immediate");
        assert!(!ticks(&mut r).await, "no tick while /clock stands still");
        set(&c, 10.05);
        assert!(!ticks(&mut r).await, "half a period is not a tick");
        set(&c, 10.1);
        assert!(ticks(&mut r).await);
        // Count ticks over 1 s of sim time in 10 ms /clock steps: 10.
        let mut n = 0;
        for i in 1..=100 {
            set(&c, 10.1 + i as f64 * 0.01);
            while ticks(&mut r).await {
                n += 1;
            }
        }
        assert_eq!(n, 10);
    }

    #[tokio::test]
    async fn sim_rate_wakes_on_clock_without_polling_delay() {
        let c = sim_clock(0.0);
        let mut r = c.rate(Duration::from_millis(100));
        r.tick().await;
        let c2 = c.clone();
        let setter = tokio::spawn(async move {
            tokio::time::sleep(Duration::from_millis(5)).await;
            set(&c2, 0.1);
        });
        // Well under SIM_RECHECK: the /clock update itself wakes the tick.
        let t0 = std::time::Instant::now();
        tokio::time::timeout(Duration::from_secs(2), r.tick())
            .await
            .expect("tick after /clock advanced");
        setter.await.unwrap();
        assert!(t0.elapsed() < SIM_RECHECK, "{:?}", t0.elapsed());
    }

    #[tokio::test]
    async fn sim_rate_jump_forward_ticks_once_and_back_rephases() {
        let c = sim_clock(0.0);
        let mut r = c.rate(Duration::from_millis(100));
        r.tick().await;
        set(&c, 5.0); // 50 periods at once
        assert!(ticks(&mut r).await);
        assert!(!ticks(&mut r).await, "no burst of missed ticks");
        set(&c, 5.1);
        assert!(ticks(&mut r).await);
        set(&c, 1.0); // simulator restarted
        assert!(ticks(&mut r).await, "re-phases on a clock that went back");
        set(&c, 1.05);
        assert!(!ticks(&mut r).await);
        set(&c, 1.1);
        assert!(ticks(&mut r).await);
    }

    #[tokio::test]
    async fn system_rate_is_a_wall_interval_and_follows_use_sim_time() {
        let c = Clock::system();
        let mut r = c.rate(Duration::from_millis(5));
        let t0 = std::time::Instant::now();
        for _ in 0..4 {
            r.tick().await;
        }
        // First tick immediate, then three 5 ms periods.
        assert!(
            t0.elapsed() >= Duration::from_millis(14),
            "{:?}",
            t0.elapsed()
        );
        // Switched to sim time with a still clock: no more ticks after the first.
        c.set_sim(true);
        set(&c, 3.0);
        assert!(ticks(&mut r).await);
        assert!(!ticks(&mut r).await);
    }
}
