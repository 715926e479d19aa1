//! Where the planners' chart comes from: the `scenario` file, or, with an empty
//! `scenario`, the occupancy grid on `/map` (parameter `map_topic`; transient
//! local, as Nav2's map_server publishes it). The parameters, the message's
//! conversion ([`hgq_site::Site::from_occupancy`] decides what it means) and the
//! wait for the first good grid.

use std::path::PathBuf;
use std::pin::{pin, Pin};

use futures::{Stream, StreamExt};
use hgq_core::params::HgqParams;
use hgq_msgs::builtin_interfaces::Time;
use hgq_msgs::nav_msgs::OccupancyGrid;
use hgq_site::{ChartRules, Site, SiteError};
use ros2_client::{MessageInfo, ReadResult};

use crate::frames::Frames;
use crate::node::{BoundedSubscription, HgqNode, HgqNodeBuilder, NodeError};
use crate::paths::resolve_data_path;
use crate::{limits, qos};

/// The chart parameters every planner declares.
pub fn declare(b: HgqNodeBuilder) -> HgqNodeBuilder {
    b.declare(
        "map_topic",
        "/map",
        "With an empty scenario: the nav_msgs/OccupancyGrid topic the chart comes from (transient local)",
    )
    .declare_range(
        "occupied_threshold",
        65i64,
        0.0,
        100.0,
        "With a chart from map_topic: a cell at or above this (0..100) is an obstacle",
    )
    .declare(
        "unknown_is_obstacle",
        false,
        "With a chart from map_topic: unknown cells (-1) are obstacles",
    )
    .declare_range(
        "blocks",
        Vec::<i64>::new(),
        1.0,
        4096.0,
        "With a chart from map_topic: upper-level blocks per axis; empty = chosen from the map's size",
    )
}

/// The rules the node's parameters give.
pub fn rules(node: &HgqNode) -> Result<ChartRules, String> {
    let t = node
        .param_i64("occupied_threshold")
        .map_err(|e| e.to_string())?;
    if !(0..=100).contains(&t) {
        return Err(format!(
            "parameter occupied_threshold must be 0..=100, got {t}"
        ));
    }
    let blocks = match node.param("blocks").map_err(|e| e.to_string())? {
        ros2_client::ParameterValue::IntegerArray(v) if v.is_empty() => None,
        ros2_client::ParameterValue::IntegerArray(v) => {
            if v.iter().any(|b| *b < 1) {
                return Err(format!("parameter blocks must be positive, got {v:?}"));
            }
            Some(v.iter().map(|b| *b as usize).collect())
        }
        other => {
            return Err(format!(
                "parameter blocks must be an integer array, got {other:?}"
            ))
        }
    };
    Ok(ChartRules {
        occupied_threshold: t as i8,
        unknown_is_obstacle: node
            .param_bool("unknown_is_obstacle")
            .map_err(|e| e.to_string())?,
        blocks,
    })
}

/// The site of a `/map` message.
pub fn site(m: &OccupancyGrid, rules: &ChartRules, hgq: &HgqParams) -> Result<Site, SiteError> {
    let o = &m.info.origin;
    let g = hgq_site::OccupancyGrid {
        width: m.info.width,
        height: m.info.height,
        resolution: m.info.resolution as f64,
        origin: [o.position.x, o.position.y, o.position.z],
        orientation: [
            o.orientation.x,
            o.orientation.y,
            o.orientation.z,
            o.orientation.w,
        ],
        data: &m.data,
    };
    Site::from_occupancy("map", &g, rules, hgq.clone())
}

/// Where a `/map`'s cell (0, 0) corner lies in the global frame (the grid's
/// origin position): what [`crate::frames::Frames::origin`] holds for it.
pub fn origin(m: &OccupancyGrid) -> nalgebra::Vector3<f64> {
    let p = &m.info.origin.position;
    nalgebra::Vector3::new(p.x, p.y, 0.0)
}

/// The subscription to the node's `map_topic`: a grid of at most
/// [`hgq_site::occupancy::MAX_GRID_CELLS`] cells, the largest chart [`site`] takes
/// ([`limits::grid`]); a larger one is refused before it is decoded.
pub fn subscribe(node: &HgqNode) -> Result<BoundedSubscription<OccupancyGrid>, NodeError> {
    let topic = node.param_str("map_topic")?;
    node.subscription_limited::<OccupancyGrid>(
        &topic,
        qos::latched(),
        limits::grid(hgq_site::occupancy::MAX_GRID_CELLS),
    )
}

/// Waits for the first usable grid on `sub` (one clear error per refused grid),
/// or `Err` when the node is shut down first: its site and [`origin`].
pub async fn first(
    node: &HgqNode,
    sub: &BoundedSubscription<OccupancyGrid>,
    rules: &ChartRules,
    hgq: &HgqParams,
) -> Result<(Site, nalgebra::Vector3<f64>, (Time, f64)), String> {
    let log = node.logger();
    log.info(format!(
        "no scenario: waiting for the chart on {}",
        node.param_str("map_topic").unwrap_or_default()
    ));
    let mut maps = pin!(sub.async_stream());
    loop {
        tokio::select! {
            why = node.shutdown().wait() => return Err(format!("{why} before a chart arrived")),
            Some(m) = maps.next() => match m {
                Ok((m, _)) => match site(&m, rules, hgq) {
                    Ok(s) => {
                        let id = (m.header.stamp, crate::journal::fingerprint(&m));
                        return Ok((s, origin(&m), id));
                    }
                    Err(e) => log.error(format!("map refused: {e}")),
                },
                Err(e) => log.error(format!("map unreadable: {e:?}")),
            },
        }
    }
}

/// A planner's chart at start ([`load`]).
pub struct Loaded {
    /// The site: the scenario file's, or the first good grid's.
    pub site: Site,
    /// The `scenario` parameter as resolved ([`resolve_data_path`]), for
    /// messages.
    pub path: PathBuf,
    /// The chart rules of the node's parameters, for later grids.
    pub rules: ChartRules,
    /// With an empty `scenario`: the `map_topic` subscription, whose later grids
    /// replace the chart.
    pub maps: Option<BoundedSubscription<OccupancyGrid>>,
    /// With an empty `scenario`: the stamp and fingerprint of the grid the
    /// site came from (for the input journal, `crate::journal::Input::FirstMap`).
    pub first_map: Option<(Time, f64)>,
}

/// The later grids on `map_topic` ([`Loaded::maps`]); with none (a scenario
/// file) a stream that never yields.
#[allow(clippy::type_complexity)]
pub fn updates(
    maps: Option<&BoundedSubscription<OccupancyGrid>>,
) -> Pin<Box<dyn Stream<Item = ReadResult<(OccupancyGrid, MessageInfo)>> + Send + '_>> {
    match maps {
        Some(sub) => Box::pin(sub.async_stream()),
        None => Box::pin(futures::stream::pending()),
    }
}

/// The start-up chart choice both planners make: the `scenario` file, or with
/// an empty `scenario` the first good grid on `map_topic` (waited for; its
/// origin goes into `frames`).
pub async fn load(node: &HgqNode, frames: &mut Frames) -> Result<Loaded, String> {
    let scenario_param = node.param_str("scenario").map_err(|e| e.to_string())?;
    let path = resolve_data_path(&scenario_param);
    let rules = rules(node)?;
    if !scenario_param.is_empty() {
        let site = Site::load(&path).map_err(|e| format!("scenario {}: {e}", path.display()))?;
        return Ok(Loaded {
            site,
            path,
            rules,
            maps: None,
            first_map: None,
        });
    }
    let sub = subscribe(node).map_err(|e| e.to_string())?;
    let (site, origin, stamp) = first(node, &sub, &rules, &HgqParams::default()).await?;
    frames.origin = origin;
    Ok(Loaded {
        site,
        path,
        rules,
        maps: Some(sub),
        first_map: Some(stamp),
    })
}
