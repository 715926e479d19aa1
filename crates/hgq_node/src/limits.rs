//! Bounded input: the largest sample each subscriber takes, and a decoder that
//! refuses a larger one before it allocates for it.
//!
//! RustDDS hands a reader the whole serialized sample (reassembled from its
//! fragments) and ros2-client decodes it with serde into the message type, so a
//! 20 MB PointCloud2 used to become a 20 MB `Vec<u8>` plus, in the planners, one
//! heap allocation per point. [`Bounded`] is a `serde::de::DeserializeSeed` that
//! wraps the CDR deserializer: every primitive, string and byte array is counted
//! against [`Limits::max_bytes`] before it is read, every sequence against
//! [`Limits::max_seq`] element by element, every string against
//! [`Limits::max_str`]. A sample over a limit is an error before the big part is
//! copied, so what is refused is never allocated (the serialized sample itself,
//! which RustDDS already holds, is the one copy that exists).
//!
//! The limits per message follow from what the subscriber can use: a block route
//! visits each block at most once ([`route`]), obstacle estimates are at most one
//! per map cell ([`obstacles`]), an occupancy grid has the chart's cells
//! ([`grid`]), a sonar scan has at most [`MAX_SCAN_POINTS`] returns, and the
//! fixed-size messages (PoseStamped, Odometry, Twist, ...) only their frame ids
//! as variable parts ([`FRAME_ID_MAX`]). docs/limits.md lists them.

use std::cell::Cell;
use std::fmt;
use std::marker::PhantomData;

use serde::de::{
    self, DeserializeOwned, DeserializeSeed, Deserializer, EnumAccess, Error as _, MapAccess,
    SeqAccess, Visitor,
};

/// How large one sample may be.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Serialized bytes (primitives, length prefixes, strings, byte arrays;
    /// CDR alignment padding is not counted).
    pub max_bytes: usize,
    /// Elements of any one sequence (`T[]` other than `uint8[]`).
    pub max_seq: usize,
    /// Bytes of any one string.
    pub max_str: usize,
}

/// Longest `header.frame_id` (or other name string) taken, bytes. tf2 frame
/// names are short (`map`, `base_link`, `/auv1/base_link`); 256 leaves room for
/// deep namespaces.
pub const FRAME_ID_MAX: usize = 256;

/// Largest `point_step` of a PointCloud2 taken, bytes: the suite's clouds use
/// 16 (x y z sigma) and 20 (x y z sigma hits), PCL's padded XYZ/XYZI 32,
/// XYZRGBNormal 48.
pub const MAX_POINT_STEP: usize = 64;

/// Most fields (channels) per PointCloud2 point.
pub const MAX_CLOUD_FIELDS: usize = 32;

/// Most returns in one sonar scan (`/sonar/detections`): hgq_sim's sonar gives at
/// most one per cell in range (about 70 in 2D and 600 in 3D at 8 m and 1 m
/// cells); a multibeam sonar of 512 beams with 128 returns each gives 65 536.
pub const MAX_SCAN_POINTS: usize = 65_536;

/// Most poses in a followed path (`/hgq/path`) for a reader that does not know
/// the map (hgq_monitor): 10 samples per cell of a 100 x 100 chart.
pub const MAX_PATH_POSES: usize = 100_000;

/// Room for a `std_msgs/Header`: stamp (8) + frame id (4 + [`FRAME_ID_MAX`]).
const HEADER: usize = 8 + 4 + FRAME_ID_MAX;

impl Limits {
    /// A message with `strings` name strings (frame ids) and `fixed` bytes of
    /// numbers, and no sequence.
    pub const fn fixed(strings: usize, fixed: usize) -> Limits {
        Limits {
            max_bytes: fixed + strings * (4 + FRAME_ID_MAX),
            max_seq: 0,
            max_str: FRAME_ID_MAX,
        }
    }
}

/// `geometry_msgs/PoseStamped` (a goal): header + 7 doubles.
pub const POSE_STAMPED: Limits = Limits::fixed(1, 8 + 7 * 8);
/// `geometry_msgs/PointStamped` (a spawn request): header + 3 doubles.
pub const POINT_STAMPED: Limits = Limits::fixed(1, 8 + 3 * 8);
/// `geometry_msgs/PoseWithCovarianceStamped` (`hgq/odom_drift`): header, 7
/// doubles of pose and 36 of covariance.
pub const POSE_WITH_COVARIANCE_STAMPED: Limits = Limits::fixed(1, 8 + (7 + 36) * 8);
/// `geometry_msgs/Twist` (a command): 6 doubles.
pub const TWIST: Limits = Limits::fixed(0, 6 * 8);
/// `nav_msgs/Odometry`: header, child frame, pose and twist with their 6 x 6
/// covariances.
pub const ODOMETRY: Limits = Limits::fixed(2, 8 + 2 * (7 * 8 + 36 * 8));
/// `rosgraph_msgs/Clock`.
pub const CLOCK: Limits = Limits::fixed(0, 8);
/// `diagnostic_msgs/DiagnosticArray` (hgq_monitor): up to 64 statuses of up to
/// 64 key/values, strings up to 4 KiB, 1 MiB in all.
pub const DIAGNOSTICS: Limits = Limits {
    max_bytes: 1 << 20,
    max_seq: 64,
    max_str: 4096,
};

/// Message types whose limits need no count from the node
/// ([`crate::HgqNode::subscription`]): the fixed-size ones (but for their name
/// strings), and `tf2_msgs/TFMessage` at [`MAX_TRANSFORMS`].
pub trait FixedLimits {
    /// The limits of one sample.
    const LIMITS: Limits;
}

macro_rules! fixed_limits {
    ($($t:ty => $l:expr),* $(,)?) => {$(
        impl FixedLimits for $t {
            const LIMITS: Limits = $l;
        }
    )*};
}

fixed_limits!(
    hgq_msgs::geometry_msgs::PoseStamped => POSE_STAMPED,
    hgq_msgs::geometry_msgs::PointStamped => POINT_STAMPED,
    hgq_msgs::geometry_msgs::PoseWithCovarianceStamped => POSE_WITH_COVARIANCE_STAMPED,
    hgq_msgs::geometry_msgs::Twist => TWIST,
    hgq_msgs::nav_msgs::Odometry => ODOMETRY,
    hgq_msgs::rosgraph_msgs::Clock => CLOCK,
    hgq_msgs::diagnostic_msgs::DiagnosticArray => DIAGNOSTICS,
    hgq_msgs::tf2_msgs::TFMessage => tf(MAX_TRANSFORMS),
);

/// Most transforms in one `tf2_msgs/TFMessage` (`/tf_static` holds a vehicle's
/// static frames: a few, or a few hundred for a large robot).
pub const MAX_TRANSFORMS: usize = 1024;

/// `geometry_msgs/TransformStamped`: header, child frame, 7 doubles.
pub const TRANSFORM_STAMPED: Limits = Limits::fixed(2, 8 + 7 * 8);

/// `tf2_msgs/TFMessage` of at most `transforms` transforms.
pub const fn tf(transforms: usize) -> Limits {
    Limits {
        max_bytes: 4 + transforms * TRANSFORM_STAMPED.max_bytes,
        max_seq: transforms,
        max_str: FRAME_ID_MAX,
    }
}

/// `nav_msgs/Path` of at most `poses` poses.
pub const fn path(poses: usize) -> Limits {
    Limits {
        max_bytes: HEADER + 4 + poses * POSE_STAMPED.max_bytes,
        max_seq: poses,
        max_str: FRAME_ID_MAX,
    }
}

/// `sensor_msgs/PointCloud2` of at most `points` points of at most
/// [`MAX_POINT_STEP`] bytes and [`MAX_CLOUD_FIELDS`] fields.
pub const fn cloud(points: usize) -> Limits {
    let field = 4 + FRAME_ID_MAX + 4 + 1 + 4;
    Limits {
        max_bytes: HEADER
            + 2 * 4
            + 4
            + MAX_CLOUD_FIELDS * field
            + 1
            + 2 * 4
            + 4
            + points * MAX_POINT_STEP
            + 1,
        max_seq: MAX_CLOUD_FIELDS,
        max_str: FRAME_ID_MAX,
    }
}

/// `nav_msgs/OccupancyGrid` of at most `cells` cells.
pub const fn grid(cells: usize) -> Limits {
    Limits {
        max_bytes: HEADER + 8 + 4 + 2 * 4 + 7 * 8 + 4 + cells,
        max_seq: cells,
        max_str: FRAME_ID_MAX,
    }
}

/// `/hgq/block_route`: a route visits each of the map's `blocks` at most once.
pub const fn route(blocks: usize) -> Limits {
    path(blocks)
}

/// Most obstacle estimates per map cell in `/hgq/obstacles`: block_planner's
/// tracks start at least `merge_gate_m` (0.5 m) from every other track, so a
/// 1 m cell holds a few at most; 8 leaves room for drift and finer gates.
pub const OBSTACLES_PER_CELL: usize = 8;

/// Most points of `/hgq/obstacles` on a map of `cells` cells.
pub const fn obstacle_points(cells: usize) -> usize {
    cells.saturating_mul(OBSTACLES_PER_CELL)
}

/// `/hgq/obstacles` on a map of `cells` cells ([`obstacle_points`]).
pub const fn obstacles(cells: usize) -> Limits {
    cloud(obstacle_points(cells))
}

/// `/sonar/detections`: [`MAX_SCAN_POINTS`].
pub const SCAN: Limits = cloud(MAX_SCAN_POINTS);

/// A sample over its limit, as the decoder reports it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Refusal {
    /// More serialized bytes than `max_bytes`.
    Bytes(usize),
    /// A sequence with more than `max_seq` elements.
    Seq(usize),
    /// A string longer than `max_str`.
    Str(usize),
    /// An enum (no ROS message is one).
    Enum,
    /// More than this many bytes after the message.
    Trailing(usize),
}

impl fmt::Display for Refusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Refusal::Bytes(n) => write!(f, "sample refused: larger than {n} bytes"),
            Refusal::Seq(n) => write!(f, "sample refused: a sequence of more than {n} elements"),
            Refusal::Str(n) => write!(f, "sample refused: a string longer than {n} bytes"),
            Refusal::Enum => write!(f, "sample refused: enums are not decoded"),
            Refusal::Trailing(n) => write!(
                f,
                "sample refused: more than {n} bytes after the message (not its layout, or oversized)"
            ),
        }
    }
}

/// The prefix every [`Refusal`] message starts with (to tell a refusal from a
/// malformed sample in a reader's error text).
pub const REFUSED: &str = "sample refused";

/// Decodes a `T` within `limits` (a `DeserializeSeed` for ros2-client's
/// `Subscription::async_stream_seed`).
pub struct Bounded<T> {
    limits: Limits,
    _t: PhantomData<fn() -> T>,
}

impl<T> Bounded<T> {
    /// A decoder of `T` within `limits`.
    pub fn new(limits: Limits) -> Self {
        Bounded {
            limits,
            _t: PhantomData,
        }
    }

    /// The limits.
    pub fn limits(&self) -> Limits {
        self.limits
    }
}

impl<T> Clone for Bounded<T> {
    fn clone(&self) -> Self {
        Bounded::new(self.limits)
    }
}

/// Bytes a sample may carry after its message: a writer may pad the payload to
/// a multiple of 4 bytes.
pub const MAX_TRAILING: usize = 3;

impl<'de, T: DeserializeOwned> DeserializeSeed<'de> for Bounded<T> {
    type Value = T;
    /// The message, then at most [`MAX_TRAILING`] more bytes: read as a CDR
    /// tuple (which has no length prefix), so a sample longer than its message
    /// (a zero-filled blob, say) is refused, not decoded from its first bytes.
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<T, D::Error> {
        let budget = Budget {
            limits: self.limits,
            used: Cell::new(0),
        };
        d.deserialize_tuple(
            2 + MAX_TRAILING,
            Whole {
                b: &budget,
                _t: PhantomData::<fn() -> T>,
            },
        )
    }
}

struct Whole<'b, T> {
    b: &'b Budget,
    _t: PhantomData<fn() -> T>,
}

impl<'de, T: DeserializeOwned> Visitor<'de> for Whole<'_, T> {
    type Value = T;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("one message")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<T, A::Error> {
        let v = seq
            .next_element_seed(Seed {
                s: PhantomData::<T>,
                b: self.b,
            })?
            .ok_or_else(|| A::Error::invalid_length(0, &self))?;
        // The end of the payload is an error of the next read: that is the
        // normal case, so it is not an error here.
        for _ in 0..MAX_TRAILING {
            if !matches!(seq.next_element::<u8>(), Ok(Some(_))) {
                return Ok(v);
            }
        }
        match seq.next_element::<u8>() {
            Ok(Some(_)) => Err(A::Error::custom(Refusal::Trailing(MAX_TRAILING))),
            _ => Ok(v),
        }
    }
}

struct Budget {
    limits: Limits,
    used: Cell<usize>,
}

impl Budget {
    fn take<E: de::Error>(&self, n: usize) -> Result<(), E> {
        let used = self.used.get().saturating_add(n);
        if used > self.limits.max_bytes {
            return Err(E::custom(Refusal::Bytes(self.limits.max_bytes)));
        }
        self.used.set(used);
        Ok(())
    }

    fn string<E: de::Error>(&self, n: usize) -> Result<(), E> {
        if n > self.limits.max_str {
            return Err(E::custom(Refusal::Str(self.limits.max_str)));
        }
        self.take(n)
    }
}

/// The deserializer, counted.
struct Guard<'b, D> {
    d: D,
    b: &'b Budget,
}

/// A visitor that counts what it is shown; `seq` counts the elements of a
/// sequence (not the fields of a struct). An element is counted once decoded,
/// so a refused sequence holds at most `max_seq` + 1 of them.
struct Visit<'b, V> {
    v: V,
    b: &'b Budget,
    seq: bool,
}

struct Seq<'b, A> {
    a: A,
    b: &'b Budget,
    count: Option<usize>,
}

struct Seed<'b, S> {
    s: S,
    b: &'b Budget,
}

macro_rules! primitive {
    ($($m:ident $size:expr),* $(,)?) => {$(
        fn $m<V: Visitor<'de>>(self, v: V) -> Result<V::Value, D::Error> {
            self.b.take::<D::Error>($size)?;
            self.d.$m(v)
        }
    )*};
}

impl<'de, D: Deserializer<'de>> Deserializer<'de> for Guard<'_, D> {
    type Error = D::Error;

    primitive!(
        deserialize_bool 1, deserialize_i8 1, deserialize_u8 1, deserialize_i16 2,
        deserialize_u16 2, deserialize_i32 4, deserialize_u32 4, deserialize_f32 4,
        deserialize_i64 8, deserialize_u64 8, deserialize_f64 8, deserialize_char 1,
        deserialize_unit 0,
    );

    fn deserialize_any<V: Visitor<'de>>(self, v: V) -> Result<V::Value, D::Error> {
        self.d.deserialize_any(visit(self.b, v, false))
    }
    fn deserialize_str<V: Visitor<'de>>(self, v: V) -> Result<V::Value, D::Error> {
        self.b.take::<D::Error>(4)?;
        self.d.deserialize_str(visit(self.b, v, false))
    }
    fn deserialize_string<V: Visitor<'de>>(self, v: V) -> Result<V::Value, D::Error> {
        self.deserialize_str(v)
    }
    fn deserialize_bytes<V: Visitor<'de>>(self, v: V) -> Result<V::Value, D::Error> {
        self.b.take::<D::Error>(4)?;
        self.d.deserialize_bytes(visit(self.b, v, false))
    }
    /// Read as borrowed bytes, so the length is checked before any copy.
    fn deserialize_byte_buf<V: Visitor<'de>>(self, v: V) -> Result<V::Value, D::Error> {
        self.deserialize_bytes(v)
    }
    fn deserialize_option<V: Visitor<'de>>(self, v: V) -> Result<V::Value, D::Error> {
        self.d.deserialize_option(visit(self.b, v, false))
    }
    fn deserialize_unit_struct<V: Visitor<'de>>(
        self,
        name: &'static str,
        v: V,
    ) -> Result<V::Value, D::Error> {
        self.d.deserialize_unit_struct(name, v)
    }
    fn deserialize_newtype_struct<V: Visitor<'de>>(
        self,
        name: &'static str,
        v: V,
    ) -> Result<V::Value, D::Error> {
        self.d
            .deserialize_newtype_struct(name, visit(self.b, v, false))
    }
    fn deserialize_seq<V: Visitor<'de>>(self, v: V) -> Result<V::Value, D::Error> {
        self.b.take::<D::Error>(4)?;
        self.d.deserialize_seq(visit(self.b, v, true))
    }
    fn deserialize_tuple<V: Visitor<'de>>(self, len: usize, v: V) -> Result<V::Value, D::Error> {
        self.d.deserialize_tuple(len, visit(self.b, v, false))
    }
    fn deserialize_tuple_struct<V: Visitor<'de>>(
        self,
        name: &'static str,
        len: usize,
        v: V,
    ) -> Result<V::Value, D::Error> {
        self.d
            .deserialize_tuple_struct(name, len, visit(self.b, v, false))
    }
    fn deserialize_map<V: Visitor<'de>>(self, v: V) -> Result<V::Value, D::Error> {
        self.b.take::<D::Error>(4)?;
        self.d.deserialize_map(visit(self.b, v, true))
    }
    fn deserialize_struct<V: Visitor<'de>>(
        self,
        name: &'static str,
        fields: &'static [&'static str],
        v: V,
    ) -> Result<V::Value, D::Error> {
        self.d
            .deserialize_struct(name, fields, visit(self.b, v, false))
    }
    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _variants: &'static [&'static str],
        _v: V,
    ) -> Result<V::Value, D::Error> {
        Err(D::Error::custom(Refusal::Enum))
    }
    fn deserialize_identifier<V: Visitor<'de>>(self, v: V) -> Result<V::Value, D::Error> {
        self.d.deserialize_identifier(visit(self.b, v, false))
    }
    fn deserialize_ignored_any<V: Visitor<'de>>(self, v: V) -> Result<V::Value, D::Error> {
        self.d.deserialize_ignored_any(visit(self.b, v, false))
    }
    fn is_human_readable(&self) -> bool {
        self.d.is_human_readable()
    }
}

fn visit<V>(b: &Budget, v: V, seq: bool) -> Visit<'_, V> {
    Visit { v, b, seq }
}

macro_rules! forward_visit {
    ($($m:ident $t:ty),* $(,)?) => {$(
        fn $m<E: de::Error>(self, x: $t) -> Result<V::Value, E> {
            self.v.$m(x)
        }
    )*};
}

impl<'de, V: Visitor<'de>> Visitor<'de> for Visit<'_, V> {
    type Value = V::Value;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        self.v.expecting(f)
    }

    forward_visit!(
        visit_bool bool, visit_i8 i8, visit_i16 i16, visit_i32 i32, visit_i64 i64,
        visit_u8 u8, visit_u16 u16, visit_u32 u32, visit_u64 u64, visit_f32 f32,
        visit_f64 f64, visit_char char,
    );

    fn visit_str<E: de::Error>(self, s: &str) -> Result<V::Value, E> {
        self.b.string::<E>(s.len())?;
        self.v.visit_str(s)
    }
    fn visit_borrowed_str<E: de::Error>(self, s: &'de str) -> Result<V::Value, E> {
        self.b.string::<E>(s.len())?;
        self.v.visit_borrowed_str(s)
    }
    fn visit_string<E: de::Error>(self, s: String) -> Result<V::Value, E> {
        self.b.string::<E>(s.len())?;
        self.v.visit_string(s)
    }
    fn visit_bytes<E: de::Error>(self, s: &[u8]) -> Result<V::Value, E> {
        self.b.take::<E>(s.len())?;
        self.v.visit_bytes(s)
    }
    fn visit_borrowed_bytes<E: de::Error>(self, s: &'de [u8]) -> Result<V::Value, E> {
        self.b.take::<E>(s.len())?;
        self.v.visit_borrowed_bytes(s)
    }
    fn visit_byte_buf<E: de::Error>(self, s: Vec<u8>) -> Result<V::Value, E> {
        self.b.take::<E>(s.len())?;
        self.v.visit_byte_buf(s)
    }
    fn visit_none<E: de::Error>(self) -> Result<V::Value, E> {
        self.v.visit_none()
    }
    fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<V::Value, D::Error> {
        self.v.visit_some(Guard { d, b: self.b })
    }
    fn visit_unit<E: de::Error>(self) -> Result<V::Value, E> {
        self.v.visit_unit()
    }
    fn visit_newtype_struct<D: Deserializer<'de>>(self, d: D) -> Result<V::Value, D::Error> {
        self.v.visit_newtype_struct(Guard { d, b: self.b })
    }
    fn visit_seq<A: SeqAccess<'de>>(self, a: A) -> Result<V::Value, A::Error> {
        self.v.visit_seq(Seq {
            a,
            b: self.b,
            count: self.seq.then_some(0),
        })
    }
    fn visit_map<A: MapAccess<'de>>(self, a: A) -> Result<V::Value, A::Error> {
        self.v.visit_map(Seq {
            a,
            b: self.b,
            count: Some(0),
        })
    }
    fn visit_enum<A: EnumAccess<'de>>(self, _a: A) -> Result<V::Value, A::Error> {
        Err(A::Error::custom(Refusal::Enum))
    }
}

impl<A> Seq<'_, A> {
    fn count<E: de::Error>(&mut self) -> Result<(), E> {
        if let Some(n) = self.count.as_mut() {
            *n += 1;
            if *n > self.b.limits.max_seq {
                return Err(E::custom(Refusal::Seq(self.b.limits.max_seq)));
            }
        }
        Ok(())
    }
}

impl<'de, A: SeqAccess<'de>> SeqAccess<'de> for Seq<'_, A> {
    type Error = A::Error;
    fn next_element_seed<T: DeserializeSeed<'de>>(
        &mut self,
        s: T,
    ) -> Result<Option<T::Value>, A::Error> {
        let next = self.a.next_element_seed(Seed { s, b: self.b })?;
        if next.is_some() {
            self.count::<A::Error>()?;
        }
        Ok(next)
    }
    fn size_hint(&self) -> Option<usize> {
        self.a.size_hint().map(|n| n.min(self.b.limits.max_seq))
    }
}

impl<'de, A: MapAccess<'de>> MapAccess<'de> for Seq<'_, A> {
    type Error = A::Error;
    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        s: K,
    ) -> Result<Option<K::Value>, A::Error> {
        let next = self.a.next_key_seed(Seed { s, b: self.b })?;
        if next.is_some() {
            self.count::<A::Error>()?;
        }
        Ok(next)
    }
    fn next_value_seed<T: DeserializeSeed<'de>>(&mut self, s: T) -> Result<T::Value, A::Error> {
        self.a.next_value_seed(Seed { s, b: self.b })
    }
}

impl<'de, S: DeserializeSeed<'de>> DeserializeSeed<'de> for Seed<'_, S> {
    type Value = S::Value;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<S::Value, D::Error> {
        self.s.deserialize(Guard { d, b: self.b })
    }
}

/// The [`crate::ErrorLatch`] key of a subscription's read error on the topic
/// `key` names: `<key>_refused` for a sample over its limits, `<key>_read` for one
/// that could not be decoded (truncated, not the type's layout) or another
/// failure. One logged line per cause.
pub fn read_key(key: &str, e: &ros2_client::ReadError) -> String {
    match e {
        ros2_client::ReadError::Deserialization { reason } if reason.contains(REFUSED) => {
            format!("{key}_refused")
        }
        _ => format!("{key}_read"),
    }
}

/// A read error for a log line: the decoder's reason alone, without RustDDS's
/// wrapping (topic and DDS type name), else the error.
pub fn read_reason(e: &ros2_client::ReadError) -> String {
    match e {
        ros2_client::ReadError::Deserialization { reason } => {
            let r = reason
                .strip_prefix("Failed to deserialize sample bytes: ")
                .unwrap_or(reason);
            r.split(", , Topic = ").next().unwrap_or(r).to_string()
        }
        other => other.to_string(),
    }
}

/// Decodes one CDR payload (without its 4-byte encapsulation header) within
/// `limits`, as a bounded subscription does (for tests and tools).
pub fn decode_cdr<T: DeserializeOwned>(
    payload: &[u8],
    little_endian: bool,
    limits: Limits,
) -> Result<T, String> {
    use rustdds::serialization::{
        deserialize_from_cdr_with_decoder_and_rep_id, RepresentationIdentifier,
    };
    let rep = if little_endian {
        RepresentationIdentifier::CDR_LE
    } else {
        RepresentationIdentifier::CDR_BE
    };
    deserialize_from_cdr_with_decoder_and_rep_id(payload, rep, Bounded::<T>::new(limits))
        .map(|(v, _)| v)
        .map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use hgq_msgs::builtin_interfaces::Time;
    use hgq_msgs::geometry_msgs::{PoseStamped, Twist};
    use hgq_msgs::nav_msgs::{Odometry, Path};
    use hgq_msgs::sensor_msgs::PointCloud2;
    use hgq_msgs::std_msgs::Header;
    use serde::Serialize;

    fn cdr<T: Serialize>(m: &T) -> Vec<u8> {
        rustdds::serialization::to_vec::<T, byteorder::LittleEndian>(m).unwrap()
    }

    fn path_of(n: usize, frame: &str) -> Path {
        let h = Header::new(frame, Time::new(1, 2));
        Path {
            header: h.clone(),
            poses: (0..n)
                .map(|i| {
                    let mut p = PoseStamped {
                        header: h.clone(),
                        ..Default::default()
                    };
                    p.pose.position.x = i as f64;
                    p
                })
                .collect(),
        }
    }

    fn cloud_of(points: usize) -> PointCloud2 {
        let rows = vec![vec![1.0f32; 5]; points];
        PointCloud2::from_points(
            Header::new("map", Time::default()),
            &crate::convert::OBSTACLE_FIELDS,
            &rows,
        )
        .unwrap()
    }

    #[test]
    fn within_limits_decodes_as_unbounded() {
        let p = path_of(9, "map");
        let back: Path = decode_cdr(&cdr(&p), true, route(9)).unwrap();
        assert_eq!(back, p);
        let c = cloud_of(400);
        let back: PointCloud2 = decode_cdr(&cdr(&c), true, obstacles(50)).unwrap();
        assert_eq!(back, c);
        let o = Odometry::default();
        assert_eq!(decode_cdr::<Odometry>(&cdr(&o), true, ODOMETRY).unwrap(), o);
        let t = Twist::default();
        assert_eq!(decode_cdr::<Twist>(&cdr(&t), true, TWIST).unwrap(), t);
        let g = PoseStamped {
            header: Header::new("f".repeat(FRAME_ID_MAX), Time::default()),
            ..Default::default()
        };
        assert_eq!(
            decode_cdr::<PoseStamped>(&cdr(&g), true, POSE_STAMPED).unwrap(),
            g
        );
        let d = hgq_msgs::geometry_msgs::PoseWithCovarianceStamped {
            header: Header::new("f".repeat(FRAME_ID_MAX), Time::default()),
            ..Default::default()
        };
        assert_eq!(
            decode_cdr(&cdr(&d), true, POSE_WITH_COVARIANCE_STAMPED).ok(),
            Some(d.clone())
        );
        let mut long = d;
        long.header.frame_id.push('f');
        assert!(
            decode_cdr::<hgq_msgs::geometry_msgs::PoseWithCovarianceStamped>(
                &cdr(&long),
                true,
                POSE_WITH_COVARIANCE_STAMPED
            )
            .is_err()
        );
    }

    #[test]
    fn over_limits_is_refused_by_cause() {
        // One pose too many.
        let e = decode_cdr::<Path>(&cdr(&path_of(10, "map")), true, route(9)).unwrap_err();
        assert!(e.contains("more than 9 elements"), "{e}");
        // 10^5 poses against a 9-block route: refused at the 10th.
        let e = decode_cdr::<Path>(&cdr(&path_of(100_000, "map")), true, route(9)).unwrap_err();
        assert!(e.starts_with(REFUSED), "{e}");
        // A cloud of more points than cells: its data is refused before the copy.
        let e = decode_cdr::<PointCloud2>(&cdr(&cloud_of(1_000_000)), true, obstacles(400))
            .unwrap_err();
        assert!(e.contains("larger than"), "{e}");
        // A long frame id.
        let g = PoseStamped {
            header: Header::new("f".repeat(FRAME_ID_MAX + 1), Time::default()),
            ..Default::default()
        };
        let e = decode_cdr::<PoseStamped>(&cdr(&g), true, POSE_STAMPED).unwrap_err();
        assert!(e.contains("string longer than 256"), "{e}");
        // A zero-filled blob larger than the message: refused, not decoded from
        // its first bytes.
        let zeros = vec![0u8; 4 << 20];
        let e = decode_cdr::<PoseStamped>(&zeros, true, POSE_STAMPED).unwrap_err();
        assert!(e.contains("bytes after the message"), "{e}");
        // Zeros of exactly a PoseStamped with an empty frame (+ padding) decode:
        // the goal rule refuses the empty frame.
        let exact = cdr(&PoseStamped::default());
        for pad in 0..=MAX_TRAILING {
            let z = vec![0u8; exact.len() + pad];
            let g: PoseStamped = decode_cdr(&z, true, POSE_STAMPED).unwrap();
            assert_eq!((g.header.frame_id.as_str(), g.pose.position.x), ("", 0.0));
        }
        let z = vec![0u8; exact.len() + MAX_TRAILING + 1];
        assert!(decode_cdr::<PoseStamped>(&z, true, POSE_STAMPED).is_err());
    }

    #[test]
    fn truncated_and_big_endian() {
        let bytes = cdr(&path_of(3, "map"));
        assert!(decode_cdr::<Path>(&bytes[..bytes.len() - 3], true, route(9)).is_err());
        let be = rustdds::serialization::to_vec::<Path, byteorder::BigEndian>(&path_of(3, "map"))
            .unwrap();
        assert_eq!(
            decode_cdr::<Path>(&be, false, route(9)).unwrap(),
            path_of(3, "map")
        );
        // A length prefix far past the end is an error, not an allocation.
        let mut huge = cdr(&cloud_of(1));
        let n = huge.len();
        // data (20 bytes) and is_dense (1) end the sample; its length comes first.
        let at = n - 1 - 20 - 4;
        assert_eq!(huge[at..at + 4], 20u32.to_le_bytes());
        huge[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(decode_cdr::<PointCloud2>(&huge, true, cloud(1 << 20)).is_err());
    }

    #[test]
    fn read_errors_by_cause() {
        use ros2_client::ReadError;
        let wrap = |r: &str| ReadError::Deserialization {
            reason: format!(
                "Failed to deserialize sample bytes: {r}, , Topic = rt/goal_pose, Type = x"
            ),
        };
        let refused = wrap(&Refusal::Bytes(324).to_string());
        assert_eq!(read_key("goal", &refused), "goal_refused");
        assert_eq!(
            read_reason(&refused),
            "sample refused: larger than 324 bytes"
        );
        let eof = wrap("Unexpected end of input");
        assert_eq!(read_key("goal", &eof), "goal_read");
        assert_eq!(read_reason(&eof), "Unexpected end of input");
        assert_eq!(read_key("goal", &ReadError::Closed), "goal_read");
    }

    #[test]
    fn limits_follow_counts() {
        assert_eq!(route(9).max_seq, 9);
        assert!(obstacles(400).max_bytes >= 8 * 400 * 20);
        assert!(obstacles(400).max_bytes < 256 * 1024);
        const { assert!(SCAN.max_bytes < 5 << 20) };
        assert_eq!(grid(400).max_seq, 400);
        const { assert!(POSE_STAMPED.max_bytes < 1024 && ODOMETRY.max_bytes < 2048) };
    }
}
