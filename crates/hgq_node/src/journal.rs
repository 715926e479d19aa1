//! The planners' input journals, path_selector's on `hgq/selector_journal`
//! and block_planner's on `hgq/planner_journal` ([`SELECTOR`], [`PLANNER`]):
//! the order in which each node's core took its inputs, and the node clock's
//! time at each, so that `hgq replay` feeds a recording through
//! `PathSelectorCore` and `BlockPlannerCore` exactly as the nodes did and their
//! commands, paths, routes and obstacles come out bit for bit.
//!
//! Why it is needed: a node's callbacks interleave with its control timer in an
//! order nothing else records (tokio's `select!` picks among ready branches at
//! random; each DDS reader, the node's and the recorder's, gets samples on its
//! own schedule), and every command depends on which odometry a tick saw and on
//! the time stamped on each Kalman update.
//!
//! One `std_msgs/Float64MultiArray` per tick (path_selector's control tick,
//! published after its `/auv/cmd_vel`; block_planner's route update), holds
//! every input taken since the previous tick, in order, then the tick itself. `data` is
//! `[tick, (kind, t, stamp_sec, stamp_nanosec, n, value_1 .. value_n)*]`:
//! `tick` counts the node's ticks from 0 (a gap shows a lost message);
//! `kind` is an [`Input`]; `t` the node clock's seconds passed to the core;
//! the stamp names the message taken (its header stamp; a `/tf_static` sample's
//! first transform's) and its [`fingerprint`], the last value, tells apart
//! messages of one stamp; `n` values follow, for the inputs that carry their
//! content ([`Input::PeerDrift`], [`Input::Params`]) and for path_selector's
//! tick (the command it published: a recorder that joined late still aligns
//! its `/auv/cmd_vel` messages with the ticks). `layout.dim[0]` is labelled
//! with the journal's format ([`Spec::format`]) and has the number of inputs
//! as its size.
//!
//! No I/O here: the node records and publishes, `hgq replay` parses.

use hgq_core::drift::PeerDrift;
use hgq_core::mission::UpperConfig;
use hgq_core::params::HgqParams;
use hgq_core::world::Point;
use hgq_msgs::builtin_interfaces::Time;
use hgq_msgs::std_msgs::{Float64MultiArray, MultiArrayDimension, MultiArrayLayout};
use nalgebra::Vector3;
use serde::Serialize;

/// One node's journal: its topic and format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Spec {
    /// The topic, in the node's namespace.
    pub topic: &'static str,
    /// `layout.dim[0].label`: the format and its version.
    pub format: &'static str,
}

/// path_selector's: one message per control tick.
pub const SELECTOR: Spec = Spec {
    topic: "hgq/selector_journal",
    format: "hgq_selector_journal/1",
};

/// block_planner's: one message per route update (`BlockPlannerCore::update`).
pub const PLANNER: Spec = Spec {
    topic: "hgq/planner_journal",
    format: "hgq_planner_journal/1",
};

/// The ticks the publisher keeps for a late joiner (transient local): 100 s
/// at 10 Hz.
pub const HISTORY: usize = 1000;

/// At most this many inputs wait for a tick; more (a control loop that stopped
/// ticking while inputs came) are dropped and the journal says
/// [`Input::Overflow`]: the replay cannot follow it past there.
pub const MAX_PENDING: usize = 4096;

/// What the core took.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Input {
    /// The tick, the last of each message: path_selector's control tick
    /// (`PathSelectorCore::tick`, values `[linear x, y, z, angular x, y, z]`:
    /// the `/auv/cmd_vel` it published) or block_planner's update
    /// (`BlockPlannerCore::update`, no values).
    Tick = 0,
    /// `/auv/odom`.
    Odometry = 1,
    /// `/sonar/detections`.
    Detections = 2,
    /// `hgq/block_route`.
    Route = 3,
    /// `hgq/obstacles`.
    Obstacles = 4,
    /// `goal_pose`.
    Goal = 5,
    /// `hgq/goal` (the goal kept by block_planner).
    TakenGoal = 6,
    /// block_planner's `hgq/odom_drift` as the core took it: values `[bias x,
    /// y, z, variance, stamp, jumped_at]` (`jumped_at` NaN for none).
    PeerDrift = 7,
    /// `/tf_static`.
    TfStatic = 8,
    /// The heading loop's parameters changed: values `[heading_gain,
    /// max_yaw_rate]`.
    Params = 9,
    /// A later chart on the map topic (`on_new_chart`), recorded as `/map`.
    Map = 10,
    /// A `navigate_to_pose` goal: values `[x, y, z, frame]`, the goal in the
    /// chart's frame (NaN when its pose was unusable) and its frame (0 the global
    /// frame, 1 none, 2 another: [`navigate_values`]).
    NavigateGoal = 11,
    /// A `navigate_to_pose` cancel that stopped the vehicle.
    NavigateCancel = 12,
    /// `/clock` went back: the time-based state was reset.
    TimeJump = 13,
    /// Inputs were dropped here ([`MAX_PENDING`]).
    Overflow = 14,
    /// `hgq/held_obstacles` (block_planner): values `[jumped_at, fingerprint]`
    /// (`jumped_at` NaN for none).
    Held = 15,
    /// block_planner's parameters changed (`BlockPlannerCore::with_params`):
    /// values [`reconfigured_values`].
    Reconfigured = 16,
    /// `navigate_to_pose` feedback: the distance left was asked (it settles
    /// the followed line).
    NavigateFeedback = 17,
    /// The chart the node started on, from the map topic (with an empty
    /// `scenario`): the first entry of tick 0.
    FirstMap = 18,
}

impl Input {
    const ALL: [Input; 19] = [
        Input::Tick,
        Input::Odometry,
        Input::Detections,
        Input::Route,
        Input::Obstacles,
        Input::Goal,
        Input::TakenGoal,
        Input::PeerDrift,
        Input::TfStatic,
        Input::Params,
        Input::Map,
        Input::NavigateGoal,
        Input::NavigateCancel,
        Input::TimeJump,
        Input::Overflow,
        Input::Held,
        Input::Reconfigured,
        Input::NavigateFeedback,
        Input::FirstMap,
    ];

    fn from_code(c: f64) -> Option<Input> {
        Input::ALL.iter().copied().find(|i| *i as u8 as f64 == c)
    }

    /// The topic a message-taking input names, for messages.
    pub fn name(self) -> &'static str {
        match self {
            Input::Tick => "control tick",
            Input::Odometry => "/auv/odom",
            Input::Detections => "/sonar/detections",
            Input::Route => "/hgq/block_route",
            Input::Obstacles => "/hgq/obstacles",
            Input::Goal => "/goal_pose",
            Input::TakenGoal => "/hgq/goal",
            Input::PeerDrift => "/hgq/odom_drift",
            Input::TfStatic => "/tf_static",
            Input::Params => "parameters",
            Input::Map | Input::FirstMap => "/map",
            Input::NavigateGoal => "navigate_to_pose goal",
            Input::NavigateCancel => "navigate_to_pose cancel",
            Input::TimeJump => "/clock jump",
            Input::Overflow => "journal overflow",
            Input::Held => "/hgq/held_obstacles",
            Input::Reconfigured => "parameter change",
            Input::NavigateFeedback => "navigate_to_pose feedback",
        }
    }
}

/// One input taken.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// What the core took.
    pub input: Input,
    /// The node clock's seconds given to the core.
    pub t: f64,
    /// The message's stamp (zero when there is none).
    pub stamp: Time,
    /// The content, for the inputs that carry it ([`Input::Tick`],
    /// [`Input::PeerDrift`], [`Input::Params`]).
    pub values: Vec<f64>,
}

/// One journal message: a tick and the inputs before it.
#[derive(Debug, Clone, PartialEq)]
pub struct TickRecord {
    /// The node's control ticks before this one.
    pub tick: u64,
    /// The inputs in the order taken; the last is the [`Input::Tick`].
    pub entries: Vec<Entry>,
}

/// The node's side: collects inputs, one message per tick.
#[derive(Debug)]
pub struct Journal {
    spec: Spec,
    pending: Vec<Entry>,
    overflowed: bool,
    ticks: u64,
}

impl Journal {
    /// An empty journal of `spec` at tick 0.
    pub fn new(spec: Spec) -> Self {
        Self {
            spec,
            pending: Vec::new(),
            overflowed: false,
            ticks: 0,
        }
    }

    /// The core took `input` (the message stamped `stamp`) at `t`.
    pub fn record(&mut self, input: Input, t: f64, stamp: Time) {
        self.record_values(input, t, stamp, &[]);
    }

    /// The core took message `m` of `input` (stamped `stamp`) at `t`: recorded
    /// with its [`fingerprint`] as the one value, so the replay tells apart
    /// messages that share a stamp (a driver that stamps nothing, a cloud sent
    /// twice).
    pub fn record_message<T: Serialize>(&mut self, input: Input, t: f64, stamp: Time, m: &T) {
        self.record_values(input, t, stamp, &[fingerprint(m)]);
    }

    /// As [`Journal::record`], with the content the core took.
    pub fn record_values(&mut self, input: Input, t: f64, stamp: Time, values: &[f64]) {
        if self.pending.len() >= MAX_PENDING {
            if !self.overflowed {
                self.overflowed = true;
                self.pending.push(Entry {
                    input: Input::Overflow,
                    t,
                    stamp: Time::default(),
                    values: Vec::new(),
                });
            }
            return;
        }
        self.pending.push(Entry {
            input,
            t,
            stamp,
            values: values.to_vec(),
        });
    }

    /// The tick at `t` with its `values` (path_selector: the command it
    /// published, `[linear x, y, z, angular x, y, z]`): the message with every
    /// input since the last.
    pub fn tick(&mut self, t: f64, values: &[f64]) -> Float64MultiArray {
        let mut data = vec![self.ticks as f64];
        let entries = self.pending.len() + 1;
        let tick = Entry {
            input: Input::Tick,
            t,
            stamp: Time::default(),
            values: values.to_vec(),
        };
        for e in self.pending.drain(..).chain(std::iter::once(tick)) {
            data.extend([
                e.input as u8 as f64,
                e.t,
                e.stamp.sec as f64,
                e.stamp.nanosec as f64,
                e.values.len() as f64,
            ]);
            data.extend(e.values);
        }
        self.ticks += 1;
        self.overflowed = false;
        Float64MultiArray {
            layout: MultiArrayLayout {
                dim: vec![MultiArrayDimension {
                    label: self.spec.format.into(),
                    size: entries as u32,
                    stride: data.len() as u32,
                }],
                data_offset: 0,
            },
            data,
        }
    }
}

/// A message's fingerprint: the CRC-32 of its little-endian CDR encoding as
/// `cdr-encoding` writes it (no encapsulation header), as an `f64`; -1 when it
/// cannot be encoded. The replay decodes the recorded bytes and encodes them
/// again, so whatever padding the original writer put on the wire, both sides
/// hash the same bytes.
pub fn fingerprint<T: Serialize>(m: &T) -> f64 {
    match cdr_encoding::to_vec::<T, byteorder::LittleEndian>(m) {
        Ok(bytes) => crc32fast::hash(&bytes) as f64,
        Err(_) => -1.0,
    }
}

/// An [`Input::PeerDrift`] entry's values: the estimate the core was given
/// and the last clock jump.
pub fn peer_values(p: &PeerDrift, jumped_at: Option<f64>) -> [f64; 6] {
    let b = p.bias;
    [
        b.x,
        b.y,
        b.z,
        p.variance,
        p.stamp,
        jumped_at.unwrap_or(f64::NAN),
    ]
}

/// The estimate and jump of an [`Input::PeerDrift`] entry's values.
pub fn peer_from_values(v: &[f64]) -> Option<(PeerDrift, Option<f64>)> {
    let [x, y, z, variance, stamp, jumped] = v[..] else {
        return None;
    };
    let p = PeerDrift {
        bias: Vector3::new(x, y, z),
        variance,
        stamp,
    };
    Some((p, (!jumped.is_nan()).then_some(jumped)))
}

/// An [`Input::NavigateGoal`] entry's values: `goal` (the chart's frame; NaN
/// when the pose was unusable) and what `core_frame` (the goal's frame as the
/// core sees it, `Frames::core_frame`) is.
pub fn navigate_values(goal: Option<Point>, core_frame: &str) -> [f64; 4] {
    let g = goal.unwrap_or(Point::new(f64::NAN, f64::NAN, f64::NAN));
    let frame = match core_frame {
        "map" => 0.0,
        "" => 1.0,
        _ => 2.0,
    };
    [g.x, g.y, g.z, frame]
}

/// The goal and the core's frame of an [`Input::NavigateGoal`] entry ("other"
/// stands for any frame that is not the global one).
pub fn navigate_from_values(v: &[f64]) -> Option<(Point, &'static str)> {
    let [x, y, z, frame] = v[..] else {
        return None;
    };
    let frame = match frame {
        0.0 => "map",
        1.0 => "",
        2.0 => "other",
        _ => return None,
    };
    Some((Point::new(x, y, z), frame))
}

/// An [`Input::Reconfigured`] entry's values: what block_planner reads from its
/// parameters for `BlockPlannerCore::with_params` (`a`, `b`, `gamma`, `alpha`,
/// `chart_drift` as 0 or 1, `exploration_s`, `replan_threshold`, `extent_share`).
pub fn reconfigured_values(p: &HgqParams, cfg: &UpperConfig) -> [f64; 8] {
    [
        p.a,
        p.b,
        p.gamma,
        p.alpha,
        f64::from(u8::from(cfg.drift.enabled)),
        cfg.exploration_s,
        cfg.replan_threshold,
        cfg.extent_share,
    ]
}

/// The parameters of an [`Input::Reconfigured`] entry over `base` (the site's
/// hgq defaults), as block_planner builds them.
pub fn reconfigured_from_values(v: &[f64], base: &HgqParams) -> Option<(HgqParams, UpperConfig)> {
    let [a, b, gamma, alpha, drift, exploration_s, replan_threshold, extent_share] = v[..] else {
        return None;
    };
    let mut p = base.clone();
    (p.a, p.b, p.gamma, p.alpha) = (a, b, gamma, alpha);
    let cfg = UpperConfig {
        exploration_s,
        replan_threshold,
        drift: hgq_core::drift::DriftParams {
            enabled: drift != 0.0,
            ..Default::default()
        },
        extent_share,
    };
    Some((p, cfg))
}

/// Why a journal message could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JournalError {
    /// The layout label is not the journal's format.
    #[error("layout label {0:?}, not {1:?}")]
    Format(String, &'static str),
    /// The data ends inside an input.
    #[error("truncated at data[{0}]")]
    Truncated(usize),
    /// An unknown input kind.
    #[error("data[{0}] = {1}: not an input kind")]
    Kind(usize, f64),
    /// A count, stamp or tick that is not a whole number in range.
    #[error("data[{0}] = {1}: not a count, stamp or tick number")]
    Number(usize, f64),
    /// The message does not end with its tick.
    #[error("the last input is not the tick")]
    NoTick,
}

fn whole(data: &[f64], i: usize, max: f64) -> Result<f64, JournalError> {
    whole_in(data, i, 0.0, max)
}

fn whole_in(data: &[f64], i: usize, min: f64, max: f64) -> Result<f64, JournalError> {
    let v = *data.get(i).ok_or(JournalError::Truncated(i))?;
    if v.is_finite() && v >= min && v <= max && v.fract() == 0.0 {
        Ok(v)
    } else {
        Err(JournalError::Number(i, v))
    }
}

/// Reads one journal message of `spec` ([`Journal::tick`]'s layout).
pub fn parse(spec: Spec, m: &Float64MultiArray) -> Result<TickRecord, JournalError> {
    let label = m.layout.dim.first().map(|d| d.label.as_str()).unwrap_or("");
    if label != spec.format {
        return Err(JournalError::Format(label.to_string(), spec.format));
    }
    let d = &m.data;
    let tick = whole(d, 0, 2f64.powi(53))? as u64;
    let mut i = 1;
    let mut entries = Vec::new();
    while i < d.len() {
        let code = *d.get(i).ok_or(JournalError::Truncated(i))?;
        let input = Input::from_code(code).ok_or(JournalError::Kind(i, code))?;
        let t = *d.get(i + 1).ok_or(JournalError::Truncated(i + 1))?;
        let sec = whole_in(d, i + 2, i32::MIN as f64, i32::MAX as f64)? as i32;
        let nanosec = whole(d, i + 3, 999_999_999.0)? as u32;
        let n = whole(d, i + 4, d.len() as f64)? as usize;
        let start = i + 5;
        let values = d
            .get(start..start + n)
            .ok_or(JournalError::Truncated(start + n))?
            .to_vec();
        entries.push(Entry {
            input,
            t,
            stamp: Time::new(sec, nanosec),
            values,
        });
        i = start + n;
    }
    if entries.last().map(|e| e.input) != Some(Input::Tick) {
        return Err(JournalError::NoTick);
    }
    Ok(TickRecord { tick, entries })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tick_carries_the_inputs_before_it_in_order() {
        let mut j = Journal::new(SELECTOR);
        j.record(Input::Odometry, 1.25, Time::new(1, 200_000_000));
        j.record_values(
            Input::PeerDrift,
            1.3,
            Time::new(1, 0),
            &[0.1, -0.2, 0.0, 0.01],
        );
        let m = j.tick(1.5, &[0.5, 0.0, 0.0, 0.0, 0.0, -0.1]);
        let r = parse(SELECTOR, &m).unwrap();
        assert_eq!(r.tick, 0);
        assert_eq!(r.entries.len(), 3);
        assert_eq!(r.entries[0].input, Input::Odometry);
        assert_eq!(r.entries[0].t.to_bits(), 1.25f64.to_bits());
        assert_eq!(r.entries[0].stamp, Time::new(1, 200_000_000));
        assert_eq!(r.entries[1].values, vec![0.1, -0.2, 0.0, 0.01]);
        assert_eq!(r.entries[2].input, Input::Tick);
        assert_eq!(r.entries[2].t, 1.5);
        assert_eq!(r.entries[2].values, vec![0.5, 0.0, 0.0, 0.0, 0.0, -0.1]);
        assert_eq!(m.layout.dim[0].size, 3);
        // The next message starts empty, tick 1.
        let r = parse(SELECTOR, &j.tick(1.6, &[0.0; 6])).unwrap();
        assert_eq!((r.tick, r.entries.len()), (1, 1));
    }

    #[test]
    fn reconfigured_values_give_back_the_parameters() {
        let base = HgqParams::default();
        let mut p = base.clone();
        (p.a, p.b, p.gamma, p.alpha) = (1.5, 0.25, 0.95, 0.3);
        let mut cfg = UpperConfig::default();
        cfg.drift.enabled = !cfg.drift.enabled;
        cfg.exploration_s = 7.0;
        let (q, c) = reconfigured_from_values(&reconfigured_values(&p, &cfg), &base).unwrap();
        assert_eq!(q, p);
        assert_eq!(c, cfg);
        assert!(reconfigured_from_values(&[1.0; 7], &base).is_none());
    }

    #[test]
    fn a_stopped_control_loop_bounds_the_pending_inputs() {
        let mut j = Journal::new(SELECTOR);
        for k in 0..(MAX_PENDING + 100) {
            j.record(Input::Odometry, k as f64, Time::default());
        }
        let r = parse(SELECTOR, &j.tick(0.0, &[0.0; 6])).unwrap();
        assert_eq!(r.entries.len(), MAX_PENDING + 2);
        assert_eq!(r.entries[MAX_PENDING].input, Input::Overflow);
    }

    #[test]
    fn malformed_messages_are_errors() {
        let mut j = Journal::new(SELECTOR);
        j.record(Input::Goal, 0.0, Time::new(3, 4));
        let good = j.tick(1.0, &[0.0; 6]);
        let mut m = good.clone();
        m.layout.dim.clear();
        assert!(matches!(parse(SELECTOR, &m), Err(JournalError::Format(..))));
        // Another node's journal is not this one.
        assert!(matches!(
            parse(PLANNER, &good),
            Err(JournalError::Format(..))
        ));
        let mut m = good.clone();
        m.data.truncate(m.data.len() - 2);
        assert!(parse(SELECTOR, &m).is_err());
        let mut m = good.clone();
        m.data[1] = 99.0;
        assert_eq!(parse(SELECTOR, &m), Err(JournalError::Kind(1, 99.0)));
        let mut m = good.clone();
        m.data[3] = f64::NAN;
        assert!(matches!(
            parse(SELECTOR, &m),
            Err(JournalError::Number(3, _))
        ));
        let mut m = good.clone();
        m.data[5] = 1e12; // n values beyond the data
        assert!(parse(SELECTOR, &m).is_err());
        let mut m = good;
        m.data.truncate(6); // the goal only: no tick
        assert_eq!(parse(SELECTOR, &m), Err(JournalError::NoTick));
    }
}
