//! What RViz and Foxglove are given, checked from rclpy (tests/rclpy/marker_view.py) over
//! real DDS against the whole graph on the simulator: cell_markers' MarkerArray against
//! /scene (every object as its boxes, where it is, in its colour) and against the plan on
//! /subgoals (its waypoints in order), and the tool path of the executed task through
//! those waypoints; the markers follow the block into the bin.

mod support;

use std::time::Duration;

use serde_json::Value;
use support::graph::{f, node, Monitor, SUCCEEDED};
use support::{domain, Proc};

const VIEWER: &str = "tests/rclpy/marker_view.py";
const TASK: Duration = Duration::from_secs(120);

fn graph(d: u16) -> Vec<Proc> {
    vec![
        node("sim_node", d, &[]),
        node("rl_planner", d, &[]),
        node("task_planner", d, &["-p", "planner:=offline"]),
        node("robot_state_publisher", d, &[]),
        node("cell_markers", d, &[]),
    ]
}

fn xyz(v: &Value) -> [f64; 3] {
    std::array::from_fn(|i| f(&v[i]))
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

fn latest<'a>(view: &'a Monitor, kind: &'a str) -> &'a Value {
    view.of_kind(kind)
        .last()
        .unwrap_or_else(|| panic!("no {kind}"))
}

fn in_ns<'a>(markers: &'a Value, ns: &'a str) -> Vec<&'a Value> {
    markers["markers"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|m| m["ns"] == ns)
        .collect()
}

/// The axis-aligned box the markers named after `id` fill (the scene's objects are
/// unrotated or the check is skipped by the caller).
fn extent(markers: &[&Value], id: &str) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for m in markers.iter().filter(|m| m["text"] == id) {
        let (p, s) = (xyz(&m["pos"]), xyz(&m["scale"]));
        for i in 0..3 {
            lo[i] = lo[i].min(p[i] - s[i] / 2.0);
            hi[i] = hi[i].max(p[i] + s[i] / 2.0);
        }
    }
    (lo, hi)
}

/// Every object of the scene is drawn: a box filling its extent (yawed ones: at its
/// centre), in its colour, in base_link — to 1 mm, as a block at rest still settles by
/// less between a /scene and the markers drawn from the one before.
fn check_scene(markers: &Value, scene: &Value) {
    const TOL: f64 = 1e-3;
    let boxes = in_ns(markers, "scene");
    for o in scene["objects"].as_array().unwrap() {
        let id = o["id"].as_str().unwrap();
        let mine: Vec<&&Value> = boxes.iter().filter(|m| m["text"] == id).collect();
        assert!(!mine.is_empty(), "{id} is not drawn");
        let expected = if o["kind"] == "bin" { 5 } else { 1 };
        assert_eq!(mine.len(), expected, "{id}: {mine:?}");
        assert!(mine
            .iter()
            .all(|m| m["frame"] == "base_link" && m["type"] == 1));
        let (p, s) = (xyz(&o["pos"]), xyz(&o["size"]));
        let yawed = f(&o["quat"][0]).abs() > 1e-6;
        if yawed {
            assert!(dist(xyz(&mine[0]["pos"]), p) < TOL, "{id}");
        } else {
            let (lo, hi) = extent(&boxes, id);
            for i in 0..3 {
                assert!(
                    (lo[i] - (p[i] - s[i] / 2.0)).abs() < TOL
                        && (hi[i] - (p[i] + s[i] / 2.0)).abs() < TOL,
                    "{id}: markers fill {lo:?}..{hi:?}, the object is {p:?} ± {s:?}/2"
                );
            }
        }
        let rgba = xyz(&mine[0]["rgba"]);
        let strongest = (0..3).max_by(|a, b| rgba[*a].total_cmp(&rgba[*b])).unwrap();
        match o["color"].as_str().unwrap() {
            "red" => assert_eq!(strongest, 0, "{id}: {rgba:?}"),
            "green" => assert_eq!(strongest, 1, "{id}: {rgba:?}"),
            "blue" => assert_eq!(strongest, 2, "{id}: {rgba:?}"),
            _ => {}
        }
    }
    let labels = in_ns(markers, "scene_labels");
    let named = scene["objects"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|o| o["kind"] != "table")
        .count();
    assert_eq!(labels.len(), named);
}

#[test]
fn the_markers_show_the_scene_the_plan_and_the_tool_path_of_the_executed_task() {
    let d = domain(120);
    let _graph = graph(d);
    let mut view = Monitor::start_script(VIEWER, d);
    view.wait(Duration::from_secs(60), |e| e["k"] == "scene")
        .expect("a /scene");
    view.wait(Duration::from_secs(60), |e| {
        e["k"] == "markers" && e["markers"].as_array().is_some_and(|m| m.len() > 10)
    })
    .expect("the scene's markers");
    let markers = latest(&view, "markers").clone();
    assert_eq!(
        markers["markers"][0]["action"], 3,
        "an array opens with DELETEALL"
    );
    check_scene(&markers, latest(&view, "scene"));

    let since = view.instruct("put the red block in the blue bin");
    let plan = view
        .wait(Duration::from_secs(60), |e| e["k"] == "plan")
        .expect("a plan on /subgoals");
    let task = plan["id"].as_str().unwrap().to_string();
    view.wait(TASK, |e| {
        e["k"] == "s" && e["id"] == task && e["state"] == SUCCEEDED
    })
    .expect("the task succeeds");
    // The last picture, a moment after the end (the block settles, /scene at 1 Hz).
    view.record_for(Duration::from_secs(3));
    let markers = latest(&view, "markers").clone();
    assert!(f(&markers["t"]) > since);

    let move_carts: Vec<&Value> = plan["subgoals"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s[0] == "move_cart")
        .collect();
    let waypoints: Vec<[f64; 3]> = move_carts
        .iter()
        .map(|s| std::array::from_fn(|i| f(&s[i + 1])))
        .collect();
    let tolerances: Vec<f64> = move_carts.iter().map(|s| f(&s[4])).collect();
    let line = in_ns(&markers, "plan")
        .into_iter()
        .find(|m| m["type"] == 4)
        .expect("the plan's line");
    assert_eq!(line["text"], task.as_str());
    let drawn: Vec<[f64; 3]> = line["points"].as_array().unwrap().iter().map(xyz).collect();
    assert_eq!(drawn.len(), waypoints.len());
    assert!(
        drawn
            .iter()
            .zip(&waypoints)
            .all(|(a, b)| dist(*a, *b) < 1e-9),
        "the plan's waypoints in order: {drawn:?} vs {waypoints:?}"
    );
    assert_eq!(in_ns(&markers, "plan_steps").len(), waypoints.len());

    let path: Vec<[f64; 3]> = in_ns(&markers, "tool_path").first().expect("the tool path")
        ["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(xyz)
        .collect();
    assert!(path.len() >= 20, "{} points", path.len());
    // A waypoint is reached within its tolerance (passed through, at travel height); the
    // drawn path is sampled, so a point may lie up to a centimetre beyond.
    for (w, tolerance) in waypoints.iter().zip(&tolerances) {
        let nearest = path
            .iter()
            .map(|p| dist(*p, *w))
            .fold(f64::INFINITY, f64::min);
        assert!(
            nearest < tolerance + 0.01,
            "the tool path passes {nearest:.3} m from the waypoint {w:?} (tolerance {tolerance})"
        );
    }

    // The block is drawn where it now is: in the blue bin.
    let scene = latest(&view, "scene").clone();
    check_scene(&markers, &scene);
    let boxes = in_ns(&markers, "scene");
    let (lo, hi) = extent(&boxes, "blue_bin");
    let red = xyz(&boxes.iter().find(|m| m["text"] == "red_block").unwrap()["pos"]);
    assert!(
        (0..2).all(|i| red[i] > lo[i] && red[i] < hi[i]),
        "the red block's marker {red:?} is not inside the blue bin's {lo:?}..{hi:?}"
    );
}

#[test]
fn the_rviz_config_and_the_foxglove_layout_show_the_topics_the_graph_publishes() {
    let repo = support::repo();
    let rviz: serde_yaml::Value = serde_yaml::from_str(
        &std::fs::read_to_string(repo.join("assets/rviz/arm_planner.rviz")).unwrap(),
    )
    .unwrap();
    let manager = &rviz["Visualization Manager"];
    assert_eq!(
        manager["Global Options"]["Fixed Frame"].as_str(),
        Some("base_link")
    );
    let displays = manager["Displays"].as_sequence().unwrap();
    let topic_of = |class: &str, key: &str| -> (String, String) {
        let d = displays
            .iter()
            .find(|d| d["Class"].as_str() == Some(class))
            .unwrap_or_else(|| panic!("no {class} display"));
        (
            d[key]["Value"].as_str().unwrap().to_string(),
            d[key]["Durability Policy"].as_str().unwrap().to_string(),
        )
    };
    // Both are latched: a volatile subscription would miss the one message sent before.
    assert_eq!(
        topic_of("rviz_default_plugins/RobotModel", "Description Topic"),
        ("/robot_description".into(), "Transient Local".into())
    );
    assert_eq!(
        topic_of("rviz_default_plugins/MarkerArray", "Topic"),
        ("/cell_markers".into(), "Transient Local".into())
    );

    let layout: Value = serde_json::from_str(
        &std::fs::read_to_string(repo.join("assets/foxglove/arm_planner.json")).unwrap(),
    )
    .unwrap();
    let panels = layout["configById"].as_object().unwrap();
    let three_d = panels
        .iter()
        .find(|(id, _)| id.starts_with("3D!"))
        .map(|(_, c)| c)
        .expect("a 3D panel");
    assert_eq!(three_d["followTf"], "base_link");
    // The URDF from the topic itself, which every Foxglove version draws (1.48's custom
    // URDF layer reads only a URL: the arm was missing).
    for topic in ["/robot_description", "/cell_markers"] {
        assert_eq!(three_d["topics"][topic]["visible"], true, "{topic}");
    }
    let text = layout.to_string();
    assert!(text.contains("/joint_states.position[5]") && text.contains("\"/task_status\""));
    // Every panel the layout places is configured.
    let placed = layout["layout"].to_string();
    for id in panels.keys() {
        assert!(
            placed.contains(id.as_str()),
            "{id} is configured but not placed"
        );
    }
}
