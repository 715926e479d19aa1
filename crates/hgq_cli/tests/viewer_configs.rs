//! launch_scripts/hgq.rviz and launch_scripts/hgq.foxglove.json name only topics
//! of the suite (hgq_record::TOPICS), with the QoS the suite offers: a renamed
//! topic or a latched topic asked for as volatile fails here.

use hgq_record::TOPICS;
use serde_json::Value as Json;
use serde_yaml::Value as Yaml;
use std::collections::BTreeSet;

fn file(name: &str) -> String {
    let p = format!("{}/../../launch_scripts/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{p}: {e}"))
}

fn spec(topic: &str) -> &'static hgq_record::TopicSpec {
    TOPICS
        .iter()
        .find(|t| t.name == topic)
        .unwrap_or_else(|| panic!("{topic} is not a topic of the suite (hgq_record::TOPICS)"))
}

/// Every `Topic:` mapping of the RViz tree: (topic, durability, reliability, depth).
fn rviz_topics(v: &Yaml, out: &mut Vec<(String, String, String, u64)>) {
    match v {
        Yaml::Mapping(m) => {
            for (k, v) in m {
                if k.as_str() == Some("Topic") {
                    let s = |key: &str| {
                        v.get(key)
                            .and_then(|x| x.as_str())
                            .unwrap_or("")
                            .to_string()
                    };
                    let depth = v.get("Depth").and_then(|x| x.as_u64()).unwrap_or(0);
                    out.push((
                        s("Value"),
                        s("Durability Policy"),
                        s("Reliability Policy"),
                        depth,
                    ));
                } else {
                    rviz_topics(v, out);
                }
            }
        }
        Yaml::Sequence(s) => s.iter().for_each(|x| rviz_topics(x, out)),
        _ => {}
    }
}

#[test]
fn rviz_config_names_suite_topics_with_their_qos() {
    let doc: Yaml = serde_yaml::from_str(&file("hgq.rviz")).expect("hgq.rviz is YAML");
    let vm = &doc["Visualization Manager"];
    assert_eq!(vm["Global Options"]["Fixed Frame"].as_str(), Some("map"));
    let mut topics = vec![];
    rviz_topics(vm, &mut topics);
    let names: BTreeSet<&str> = topics.iter().map(|t| t.0.as_str()).collect();
    for want in [
        "/hgq/q_field",
        "/hgq/blocks",
        "/hgq/candidates",
        "/hgq/path",
        "/hgq/block_route",
        "/hgq/estimate",
        "/auv/ground_truth",
        "/sonar/detections",
        "/hgq/obstacles",
    ] {
        assert!(names.contains(want), "hgq.rviz shows no {want}");
    }
    for (name, durability, reliability, depth) in &topics {
        let s = spec(name);
        let want_d = if s.qos.transient_local {
            "Transient Local"
        } else {
            "Volatile"
        };
        assert_eq!(durability, want_d, "{name}: durability");
        // A reliable reader does not match a best-effort writer.
        if !s.qos.reliable {
            assert_eq!(reliability, "Best Effort", "{name}: reliability");
        }
        assert!(*depth >= 1, "{name}: depth {depth}");
    }
    let classes: BTreeSet<&str> = vm["Displays"]
        .as_sequence()
        .unwrap()
        .iter()
        .filter_map(|d| d["Class"].as_str())
        .collect();
    for c in [
        "rviz_default_plugins/Map",
        "rviz_default_plugins/MarkerArray",
        "rviz_default_plugins/Path",
        "rviz_default_plugins/Odometry",
        "rviz_default_plugins/PointCloud2",
        "rviz_default_plugins/TF",
    ] {
        assert!(classes.contains(c), "hgq.rviz has no {c} display");
    }
}

/// Every topic the layout names: 3D `topics` keys, `topicToRender`, `poseTopic`,
/// and the topic part of each plot path (`/a/b.field.sub` -> `/a/b`).
fn foxglove_topics(v: &Json, out: &mut BTreeSet<String>) {
    match v {
        Json::Object(m) => {
            for (k, v) in m {
                match (k.as_str(), v) {
                    ("topics", Json::Object(t)) => out.extend(t.keys().cloned()),
                    ("topicToRender" | "poseTopic", Json::String(s)) => {
                        out.insert(s.clone());
                    }
                    ("paths", Json::Array(ps)) => {
                        for p in ps {
                            let s = p["value"].as_str().expect("a plot path has a value");
                            out.insert(s.split('.').next().unwrap().to_string());
                        }
                    }
                    _ => foxglove_topics(v, out),
                }
            }
        }
        Json::Array(a) => a.iter().for_each(|x| foxglove_topics(x, out)),
        _ => {}
    }
}

#[test]
fn foxglove_layout_names_suite_topics() {
    let doc: Json =
        serde_json::from_str(&file("hgq.foxglove.json")).expect("hgq.foxglove.json is JSON");
    let panels = doc["configById"].as_object().expect("configById");
    for kind in ["3D!", "Plot!", "DiagnosticSummary!"] {
        assert!(
            panels.keys().any(|k| k.starts_with(kind)),
            "the layout has no {kind} panel"
        );
    }
    // Every panel in the layout tree is configured, and the other way round.
    fn leaves(v: &Json, out: &mut BTreeSet<String>) {
        match v {
            Json::String(s) => {
                out.insert(s.clone());
            }
            Json::Object(m) => {
                for k in ["first", "second"] {
                    if let Some(x) = m.get(k) {
                        leaves(x, out);
                    }
                }
            }
            _ => {}
        }
    }
    let mut shown = BTreeSet::new();
    leaves(&doc["layout"], &mut shown);
    let configured: BTreeSet<String> = panels.keys().cloned().collect();
    assert_eq!(shown, configured);
    let mut topics = BTreeSet::new();
    foxglove_topics(&doc["configById"], &mut topics);
    for want in ["/hgq/path", "/hgq/q_field", "/hgq/estimate", "/diagnostics"] {
        assert!(topics.contains(want), "the layout shows no {want}");
    }
    for t in &topics {
        spec(t);
    }
}
