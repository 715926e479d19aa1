//! What hgq_monitor knows about the mission and the verdict it draws (pure; unit
//! tested). The contract is in the doc comment of `hgq_monitor.rs`.

use hgq_msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus};
use hgq_msgs::nav_msgs::{Odometry, Path};

/// Status name of the planner's diagnostics.
pub const PATH_SELECTOR: &str = "path_selector";
/// Status name of the simulator's diagnostics.
pub const AUV_SIM: &str = "auv_sim";

/// Whether a status `name` is the one of `wanted`: equal, or `.../wanted` (a
/// namespaced node), or `wanted: task` (diagnostic_updater's style).
pub fn status_is(name: &str, wanted: &str) -> bool {
    name == wanted
        || name
            .strip_suffix(wanted)
            .is_some_and(|pre| pre.ends_with('/'))
        || name.split_once(':').is_some_and(|(head, _)| {
            head.trim() == wanted || head.trim().ends_with(&format!("/{wanted}"))
        })
}

/// Whether a status comes from a node in namespace `ns`: its hardware id, when it
/// is a fully qualified node name (`/auv1/path_selector`, as hgq's nodes send),
/// must lie in `ns`. Other hardware ids (foreign tools) are taken as they are.
pub fn same_vehicle(hardware_id: &str, ns: &str) -> bool {
    let Some(rest) = hardware_id.strip_prefix('/') else {
        return true;
    };
    let node_ns = match rest.rfind('/') {
        Some(i) => &hardware_id[..i + 1],
        None => "/",
    };
    node_ns == ns || node_ns.trim_end_matches('/') == ns.trim_end_matches('/')
}

fn value<'a>(s: &'a DiagnosticStatus, key: &str) -> Option<&'a str> {
    s.values
        .iter()
        .find(|kv| kv.key == key)
        .map(|kv| kv.value.trim())
}

/// How the mission ended (or would, if the monitor exits now).
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// path_selector reports `phase = reached`.
    Reached,
    /// path_selector reports `phase = unreachable`, with its `reason`.
    Unreachable(String),
    /// auv_sim reports `collisions > 0`.
    Collision(u64),
    /// The mission time passed `--timeout-s`.
    Timeout(f64),
    /// Nothing was heard for `--stall-s` wall seconds.
    Stalled(f64),
}

impl Verdict {
    /// The exit status: 0 reached, 2 unreachable, 3 collision, 4 timeout, 5 stalled.
    pub fn code(&self) -> i32 {
        match self {
            Verdict::Reached => 0,
            Verdict::Unreachable(_) => 2,
            Verdict::Collision(_) => 3,
            Verdict::Timeout(_) => 4,
            Verdict::Stalled(_) => 5,
        }
    }

    /// One line for humans.
    pub fn describe(&self) -> String {
        match self {
            Verdict::Reached => "goal reached".into(),
            Verdict::Unreachable(r) => format!("goal unreachable: {r}"),
            Verdict::Collision(n) => format!("collision: auv_sim reports {n} collision(s)"),
            Verdict::Timeout(t) => {
                format!("timeout: goal not reached within {t} s of mission time")
            }
            Verdict::Stalled(s) => {
                format!("stalled: no /diagnostics or /auv/ground_truth for {s} s (is the suite running?)")
            }
        }
    }
}

/// The monitor's picture of the mission.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mission {
    /// The vehicle's namespace ([`Mission::in_namespace`]).
    pub namespace: String,
    pub phase: Option<String>,
    pub reason: Option<String>,
    pub switches: Option<u64>,
    /// path_selector's own estimate (`distance_to_goal_m`).
    pub reported_distance: Option<f64>,
    pub collisions: u64,
    pub min_clearance: Option<f64>,
    /// True position (from /auv/ground_truth).
    pub position: Option<[f64; 3]>,
    /// Stamp of the latest ground truth, s.
    pub truth_time: Option<f64>,
    /// The goal: `--goal`, else the last pose of /hgq/path.
    pub goal: Option<[f64; 3]>,
    goal_fixed: bool,
    pub path_poses: usize,
}

impl Mission {
    /// A mission with a fixed goal (from the command line) or none yet.
    pub fn new(goal: Option<[f64; 3]>) -> Mission {
        Mission {
            goal,
            goal_fixed: goal.is_some(),
            namespace: "/".into(),
            ..Mission::default()
        }
    }

    /// Only statuses from nodes in namespace `ns` count ([`same_vehicle`]).
    pub fn in_namespace(mut self, ns: &str) -> Mission {
        self.namespace = ns.to_string();
        self
    }

    /// Reads the path_selector and auv_sim statuses of a /diagnostics message.
    pub fn on_diagnostics(&mut self, a: &DiagnosticArray) {
        for s in &a.status {
            if !same_vehicle(&s.hardware_id, &self.namespace) {
                continue;
            }
            if status_is(&s.name, PATH_SELECTOR) {
                if let Some(p) = value(s, "phase") {
                    self.phase = Some(p.to_string());
                }
                if let Some(r) = value(s, "reason").filter(|r| !r.is_empty()) {
                    self.reason = Some(r.to_string());
                }
                if let Some(n) = value(s, "switches").and_then(|v| v.parse().ok()) {
                    self.switches = Some(n);
                }
                if let Some(d) = value(s, "distance_to_goal_m").and_then(|v| v.parse().ok()) {
                    self.reported_distance = Some(d);
                }
            } else if status_is(&s.name, AUV_SIM) {
                if let Some(n) = value(s, "collisions").and_then(|v| v.parse().ok()) {
                    self.collisions = n;
                }
                if let Some(c) = value(s, "min_clearance_m").and_then(|v| v.parse().ok()) {
                    self.min_clearance = Some(c);
                }
            }
        }
    }

    /// Reads the true position and time.
    pub fn on_truth(&mut self, o: &Odometry) {
        let p = &o.pose.pose.position;
        if [p.x, p.y, p.z].iter().all(|v| v.is_finite()) {
            self.position = Some([p.x, p.y, p.z]);
            self.truth_time = Some(o.header.stamp.as_secs_f64());
        }
    }

    /// Takes the goal from the path being followed (its last pose) unless fixed.
    pub fn on_path(&mut self, p: &Path) {
        self.path_poses = p.poses.len();
        if self.goal_fixed {
            return;
        }
        if let Some(last) = p.poses.last() {
            let q = &last.pose.position;
            if [q.x, q.y, q.z].iter().all(|v| v.is_finite()) {
                self.goal = Some([q.x, q.y, q.z]);
            }
        }
    }

    /// Distance to the goal: true position to goal when both are known, else
    /// path_selector's estimate.
    pub fn distance(&self) -> Option<f64> {
        match (self.position, self.goal) {
            (Some(p), Some(g)) => Some(
                p.iter()
                    .zip(g.iter())
                    .map(|(a, b)| (a - b).powi(2))
                    .sum::<f64>()
                    .sqrt(),
            ),
            _ => self.reported_distance,
        }
    }

    /// The verdict at mission time `t` s with `timeout_s`, if the mission is over.
    /// Collision beats reached (a goal reached by crashing is no success).
    pub fn verdict(&self, t: f64, timeout_s: f64) -> Option<Verdict> {
        if self.collisions > 0 {
            return Some(Verdict::Collision(self.collisions));
        }
        match self.phase.as_deref() {
            Some("reached") => return Some(Verdict::Reached),
            Some("unreachable") => {
                return Some(Verdict::Unreachable(
                    self.reason
                        .clone()
                        .unwrap_or_else(|| "no reason given".into()),
                ))
            }
            _ => {}
        }
        (timeout_s > 0.0 && t >= timeout_s).then_some(Verdict::Timeout(timeout_s))
    }

    /// The progress line.
    pub fn line(&self, t: f64) -> String {
        let opt =
            |v: Option<f64>, unit: &str| v.map_or("-".to_string(), |v| format!("{v:.2}{unit}"));
        format!(
            "t={t:7.1}s phase={} dist={} switches={} collisions={} clearance={}",
            self.phase.as_deref().unwrap_or("-"),
            opt(self.distance(), "m"),
            self.switches.map_or("-".to_string(), |n| n.to_string()),
            self.collisions,
            opt(self.min_clearance, "m"),
        )
    }
}

/// Parses `X,Y[,Z]`.
pub fn parse_goal(s: &str) -> Result<[f64; 3], String> {
    let v: Result<Vec<f64>, _> = s.split(',').map(|p| p.trim().parse::<f64>()).collect();
    match v {
        Ok(v) if (v.len() == 2 || v.len() == 3) && v.iter().all(|x| x.is_finite()) => {
            Ok([v[0], v[1], v.get(2).copied().unwrap_or(0.0)])
        }
        _ => Err(format!(
            "--goal wants X,Y or X,Y,Z (finite numbers), got {s:?}"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hgq_msgs::diagnostic_msgs::KeyValue;
    use hgq_msgs::geometry_msgs::PoseStamped;

    fn status(name: &str, kv: &[(&str, &str)]) -> DiagnosticArray {
        DiagnosticArray {
            status: vec![DiagnosticStatus {
                name: name.into(),
                values: kv.iter().map(|(k, v)| KeyValue::new(*k, *v)).collect(),
                ..Default::default()
            }],
            ..Default::default()
        }
    }

    #[test]
    fn statuses_of_another_vehicle_are_not_read() {
        assert!(same_vehicle("/path_selector", "/"));
        assert!(same_vehicle("/auv1/path_selector", "/auv1"));
        assert!(!same_vehicle("/auv2/path_selector", "/auv1"));
        assert!(!same_vehicle("/auv1/path_selector", "/"));
        assert!(same_vehicle("hgq_sim", "/auv1"));
        assert!(same_vehicle("", "/auv1"));
    }

    #[test]
    fn status_names() {
        assert!(status_is("path_selector", "path_selector"));
        assert!(status_is("/ns/path_selector", "path_selector"));
        assert!(status_is("path_selector: mission", "path_selector"));
        assert!(status_is("/a/path_selector: mission", "path_selector"));
        assert!(!status_is("my_path_selector", "path_selector"));
        assert!(!status_is("auv_sim", "path_selector"));
    }

    #[test]
    fn reads_the_contract_keys() {
        let mut m = Mission::new(None);
        m.on_diagnostics(&status(
            "path_selector",
            &[
                ("phase", "following"),
                ("switches", "2"),
                ("distance_to_goal_m", "7.5"),
            ],
        ));
        m.on_diagnostics(&status(
            "auv_sim",
            &[("collisions", "0"), ("min_clearance_m", "0.850")],
        ));
        assert_eq!(m.phase.as_deref(), Some("following"));
        assert_eq!(m.switches, Some(2));
        assert_eq!(m.distance(), Some(7.5));
        assert_eq!(m.min_clearance, Some(0.85));
        assert_eq!(m.verdict(10.0, 100.0), None);
        let line = m.line(10.0);
        assert!(
            line.contains("phase=following") && line.contains("dist=7.50m"),
            "{line}"
        );
        assert!(
            line.contains("switches=2") && line.contains("collisions=0"),
            "{line}"
        );
    }

    #[test]
    fn verdicts_and_exit_codes() {
        let mut m = Mission::new(None);
        assert_eq!(m.verdict(99.0, 100.0), None);
        assert_eq!(m.verdict(100.0, 100.0).map(|v| v.code()), Some(4));
        assert_eq!(m.verdict(1e9, 0.0), None, "timeout 0 = none");
        m.on_diagnostics(&status(
            "path_selector",
            &[("phase", "unreachable"), ("reason", "goal walled in")],
        ));
        let v = m.verdict(1.0, 100.0).unwrap();
        assert_eq!(v.code(), 2);
        assert!(v.describe().contains("goal walled in"));
        m.on_diagnostics(&status("path_selector", &[("phase", "reached")]));
        assert_eq!(m.verdict(1.0, 100.0), Some(Verdict::Reached));
        assert_eq!(Verdict::Reached.code(), 0);
        m.on_diagnostics(&status("auv_sim", &[("collisions", "1")]));
        assert_eq!(m.verdict(1.0, 100.0).map(|v| v.code()), Some(3));
        assert_eq!(Verdict::Stalled(30.0).code(), 5);
    }

    #[test]
    fn garbage_values_are_ignored() {
        let mut m = Mission::new(None);
        m.on_diagnostics(&status(
            "auv_sim",
            &[("collisions", "many"), ("min_clearance_m", "x")],
        ));
        m.on_diagnostics(&status("path_selector", &[("switches", "-1")]));
        assert_eq!(m.collisions, 0);
        assert_eq!(m.min_clearance, None);
        assert_eq!(m.switches, None);
    }

    #[test]
    fn distance_from_truth_and_path_goal() {
        let mut m = Mission::new(None);
        let mut o = Odometry::default();
        o.pose.pose.position.x = 3.0;
        o.pose.pose.position.y = 4.0;
        m.on_truth(&o);
        assert_eq!(m.distance(), None);
        let mut p = Path::default();
        p.poses.push(PoseStamped::default());
        m.on_path(&p);
        assert_eq!(m.distance(), Some(5.0));
        let mut fixed = Mission::new(Some([3.0, 0.0, 0.0]));
        fixed.on_truth(&o);
        fixed.on_path(&p);
        assert_eq!(fixed.distance(), Some(4.0));
    }

    #[test]
    fn goal_flag() {
        assert_eq!(parse_goal("15.5,15.5").unwrap(), [15.5, 15.5, 0.0]);
        assert_eq!(parse_goal("1, 2, 3").unwrap(), [1.0, 2.0, 3.0]);
        assert!(
            parse_goal("1").is_err() && parse_goal("a,b").is_err() && parse_goal("1,nan").is_err()
        );
    }
}
