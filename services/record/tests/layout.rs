//! The Foxglove layout shipped in `launch/foxglove/vtm-layout.json` loads
//! the panels it names with topics a recording (and the live view) has:
//! every panel of the layout tree is configured and every configured panel
//! placed; each panel is of a kind Foxglove has; each topic it names is a
//! channel of `vtm_record::channels`, of a schema that panel shows; and
//! every plotted field is a property of its channel's JSON schema.

use std::collections::BTreeSet;

use serde_json::Value;
use vtm_record::channels::{channel_table, ChannelDef, ImageMode};

fn layout() -> Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../launch/foxglove/vtm-layout.json"
    );
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The panel ids at the leaves of a layout tree.
fn leaves(node: &Value, out: &mut BTreeSet<String>) {
    match node {
        Value::String(id) => {
            out.insert(id.clone());
        }
        Value::Object(split) => {
            let dir = split["direction"].as_str().unwrap_or("");
            assert!(
                dir == "row" || dir == "column",
                "a split's direction: {split:?}"
            );
            leaves(&split["first"], out);
            leaves(&split["second"], out);
        }
        other => panic!("not a layout node: {other}"),
    }
}

/// The channel of `topic` in either image mode.
fn channel(topic: &str) -> Vec<ChannelDef> {
    [ImageMode::Raw, ImageMode::Jpeg { quality: 80 }]
        .into_iter()
        .flat_map(channel_table)
        .filter(|d| d.topic == topic)
        .collect()
}

fn assert_schema(panel: &str, topic: &str, allowed: &[&str]) {
    let defs = channel(topic);
    assert!(!defs.is_empty(), "{panel}: no channel {topic}");
    for d in defs {
        assert!(
            allowed.contains(&d.schema_name.as_str()),
            "{panel}: {topic} is {}, not one of {allowed:?}",
            d.schema_name
        );
    }
}

/// A plot path `topic.field`: the topic a JSON channel, the field one of
/// its schema's properties.
fn assert_plottable(panel: &str, path: &str) {
    let (topic, field) = path.rsplit_once('.').expect("topic.field");
    let defs = channel(topic);
    assert!(!defs.is_empty(), "{panel}: no channel {topic}");
    let schema: Value = serde_json::from_slice(&defs[0].schema_data).unwrap();
    assert!(
        schema["properties"].get(field).is_some(),
        "{panel}: {topic} has no field {field}"
    );
}

fn check_panel(id: &str, cfg: &Value) {
    let kind = id.split('!').next().unwrap();
    match kind {
        "3D" => {
            let topics = cfg["topics"].as_object().expect("3D topics");
            assert!(!topics.is_empty());
            for t in topics.keys() {
                let shown = [
                    "foxglove.SceneUpdate",
                    "foxglove.PoseInFrame",
                    "foxglove.FrameTransform",
                ];
                assert_schema(id, t, &shown);
            }
            let frame = cfg["followTf"].as_str().unwrap();
            assert_eq!(frame, vtm_record::scene::MAP_FRAME, "{id}: the map's frame");
        }
        "Image" => {
            let t = cfg["imageMode"]["imageTopic"].as_str().expect("imageTopic");
            assert_schema(id, t, &["foxglove.RawImage", "foxglove.CompressedImage"]);
            if let Some(a) = cfg["imageMode"]["annotations"].as_object() {
                for t in a.keys() {
                    assert_schema(id, t, &["foxglove.ImageAnnotations"]);
                }
            }
        }
        "RawMessages" => {
            let t = cfg["topicPath"].as_str().expect("topicPath");
            assert!(!channel(t).is_empty(), "{id}: no channel {t}");
        }
        "Plot" => {
            let paths = cfg["paths"].as_array().expect("plot paths");
            assert!(!paths.is_empty());
            for p in paths {
                assert_plottable(id, p["value"].as_str().expect("a path's value"));
            }
        }
        other => panic!("{id}: panel kind {other} is not one this layout knows"),
    }
}

#[test]
fn the_shipped_layout_loads_its_panels_with_topics_a_recording_has() {
    let l = layout();
    for key in [
        "configById",
        "layout",
        "globalVariables",
        "userNodes",
        "playbackConfig",
    ] {
        assert!(l.get(key).is_some(), "the layout lacks {key}");
    }
    let mut placed = BTreeSet::new();
    leaves(&l["layout"], &mut placed);
    let configured: BTreeSet<String> = l["configById"]
        .as_object()
        .unwrap()
        .keys()
        .cloned()
        .collect();
    assert_eq!(placed, configured, "panels placed vs configured");
    for (id, cfg) in l["configById"].as_object().unwrap() {
        check_panel(id, cfg);
    }
    // The map's scene is shown in 3D.
    assert!(l["configById"]["3D!map"]["topics"]["explorer/map/scene"]["visible"] == true);
}
