use super::*;
use foxglove::Decode;

/// A map of three vertices: the base 0 at the origin, 1 at 10 m east with a
/// doubt, 2 unplaced; one path 0-1 (both directions), an unexplored exit of
/// 0 to the north and one of 1 to the south-east, and an edge 1 -> 2.
fn map() -> TopoMap {
    TopoMap::from_json_str(
        r#"{"format":"vtm-map/1","complete":false,"base":0,"confidence":0.25,
        "vertices":[
          {"id":0,"base":true,"position_m":[0.0,0.0]},
          {"id":1,"base":false,"position_m":[10.0,0.0],"doubt":"seen once"},
          {"id":2,"base":false,"position_m":null}],
        "edges":[
          {"from":0,"to":1,"azimuth_deg":90.0,"length_m":10.0},
          {"from":1,"to":0,"azimuth_deg":270.0,"length_m":10.0},
          {"from":0,"to":null,"azimuth_deg":0.0,"length_m":null},
          {"from":1,"to":null,"azimuth_deg":135.0,"length_m":null},
          {"from":1,"to":2,"azimuth_deg":180.0,"length_m":null}]}"#,
    )
    .unwrap()
}

/// The unit x axis turned by `pose`'s orientation.
fn heading(p: &Pose) -> (f64, f64) {
    let q = p.orientation.unwrap();
    // Rotation of (1, 0, 0) by a unit quaternion about z only.
    (1.0 - 2.0 * q.z * q.z, 2.0 * q.z * q.w)
}

fn scene() -> SceneUpdate {
    let bytes = {
        let mut b = Vec::new();
        foxglove::Encode::encode(&map_scene(&map(), 5_000_000_000), &mut b).unwrap();
        b
    };
    SceneUpdate::decode(bytes.as_slice()).unwrap()
}

fn by_id<'a>(s: &'a SceneUpdate, id: &str) -> &'a SceneEntity {
    s.entities.iter().find(|e| e.id == id).unwrap()
}

#[test]
fn an_update_replaces_every_entity_of_the_topic() {
    let s = scene();
    assert_eq!(s.deletions.len(), 1);
    assert_eq!(
        s.deletions[0].r#type,
        scene_entity_deletion::Type::All as i32
    );
    for e in &s.entities {
        assert_eq!(e.frame_id, MAP_FRAME);
        assert_eq!(e.timestamp.unwrap().sec(), 5);
    }
}

#[test]
fn placed_vertices_are_spheres_where_the_map_puts_them_coloured_by_kind() {
    let s = scene();
    let v = by_id(&s, "vertices");
    assert_eq!(v.spheres.len(), 2, "the unplaced vertex is left out");
    let at = |i: usize| v.spheres[i].pose.unwrap().position.unwrap();
    assert_eq!((at(0).x, at(0).y), (0.0, 0.0));
    assert_eq!((at(1).x, at(1).y), (10.0, 0.0));
    let c = |i: usize| {
        let c = v.spheres[i].color.unwrap();
        [c.r, c.g, c.b, c.a]
    };
    assert_eq!((c(0), c(1)), (BASE, DOUBT));
    let labels: Vec<&str> = v.texts.iter().map(|t| t.text.as_str()).collect();
    assert_eq!(labels, ["v0 base", "v1: seen once"]);
    let m = |k: &str| {
        v.metadata
            .iter()
            .find(|p| p.key == k)
            .unwrap()
            .value
            .clone()
    };
    assert_eq!(m("complete"), "false");
    assert_eq!(m("confidence"), "0.250");
    assert_eq!(
        (m("vertices"), m("placed"), m("doubts")),
        ("3".into(), "2".into(), "1".into())
    );
}

#[test]
fn each_explored_path_is_one_line_between_placed_vertices() {
    let s = scene();
    let lines = &by_id(&s, "edges").lines;
    // 0-1 once (two directed edges); 1 -> 2 has no far position.
    assert_eq!(lines.len(), 1);
    let p: Vec<(f64, f64)> = lines[0].points.iter().map(|p| (p.x, p.y)).collect();
    assert_eq!(p, [(0.0, 0.0), (10.0, 0.0)]);
}

#[test]
fn exit_arrows_point_along_their_azimuth_and_say_whether_they_were_driven() {
    let s = scene();
    let e = by_id(&s, "exits");
    // Every exit of a placed vertex: 0 -> 90, 1 -> 270, 0 -> 0, 1 -> 135, 1 -> 180.
    assert_eq!(e.arrows.len(), 5);
    let expect = [
        (90.0, EXPLORED),
        (270.0, EXPLORED),
        (0.0, UNEXPLORED),
        (135.0, UNEXPLORED),
        (180.0, EXPLORED),
    ];
    for (a, (az, col)) in e.arrows.iter().zip(expect) {
        let (dx, dy) = heading(&a.pose.unwrap());
        let az_rad = f64::to_radians(az);
        // East is sin(azimuth), north cos(azimuth).
        assert!((dx - az_rad.sin()).abs() < 1e-9, "{az}: {dx}");
        assert!((dy - az_rad.cos()).abs() < 1e-9, "{az}: {dy}");
        let c = a.color.unwrap();
        assert_eq!([c.r, c.g, c.b, c.a], col, "{az}");
    }
    let labels: Vec<&str> = e.texts.iter().map(|t| t.text.as_str()).collect();
    assert_eq!(labels, ["90°", "270°", "0°", "135°", "180°"]);
}

#[test]
fn the_map_channel_is_drawn_from_valid_maps_only() {
    let text = serde_json::to_vec(&map()).unwrap();
    let r = crate::channels::map_scene_record(&text, 3, 7).unwrap();
    assert_eq!(
        (r.chan, r.sequence, r.log_time_ns),
        (crate::channels::Chan::MapScene, 3, 7)
    );
    assert!(SceneUpdate::decode(r.data.as_slice()).is_ok());
    for bad in [
        &b"{}"[..],
        b"[1]",
        b"\xff\xfe",
        b"{\"format\":\"vtm-map/2\"}",
    ] {
        assert!(crate::channels::map_scene_record(bad, 1, 1).is_err());
    }
}
