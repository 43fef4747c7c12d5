//! The recording, read back by independent readers.

use foxglove::messages::{FrameTransforms, SceneUpdate};
use foxglove::{Decode, Encode};

use crate::{BASE, Workdir, assert_exit, json, payloads, python_check, python_report, text};

#[test]
fn every_message_decodes_and_validates_against_its_schema_in_python() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    let file = w.write("s.toml", BASE);
    assert_exit(&w.scenario(&["run", "s.toml", "--out", "run.mcap"]), 0);
    let report = python_check(&w.path().join("run.mcap"), false);

    // 1 s at 1 ms: 1001 ticks, every group in each, the scores once.
    let topics = &report["topics"];
    assert_eq!(topics["/tick"], 1001, "{report:#}");
    let last = report["last"]["/tick"].as_object().unwrap();
    let groups: Vec<&String> = last.keys().collect();
    assert_eq!(
        groups,
        [
            "actuators",
            "command",
            "internal",
            "plant",
            "reference",
            "sensors"
        ],
        "{report:#}"
    );
    for group in harness::record::topics::FRAME {
        // Python's protobuf and settle's reader read the same values, bit
        // for bit, port for port (the last tick; every tick parsed above).
        let ours = crate::signals(&w.path().join("run.mcap"), group)
            .pop()
            .unwrap();
        let field = harness::record::topics::field(group).unwrap();
        let empty = serde_json::Map::new();
        let theirs = last[field].as_object().unwrap_or(&empty);
        let ports: Vec<&String> = theirs.keys().collect();
        let nonempty: Vec<&String> = ours
            .iter()
            .filter(|(_, v)| !v.is_empty())
            .map(|(k, _)| k)
            .collect();
        assert_eq!(ports, nonempty, "{group}");
        for (port, values) in theirs {
            let python: Vec<f64> = values
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            assert_eq!(&python, &ours[port], "{group}.{port}");
        }
    }
    assert_eq!(topics["/metrics"], 1);
    assert!(
        topics["/events"].as_u64().unwrap() >= 3,
        "start, motion start, motion end: {report:#}"
    );
    let scenario = &report["metadata"]["scenario"];
    assert_eq!(scenario["name"], "e2e");
    assert_eq!(scenario["seed"], "3");
    assert!(scenario["git_revision"].is_string() && scenario["resolved"].is_string());
    assert_eq!(report["metadata"]["outcome"]["status"], "completed");
    let attachments = report["attachments"].as_array().unwrap();
    assert_eq!(attachments.len(), 1);
    assert_eq!(attachments[0]["media_type"], "application/toml");
    assert_eq!(
        attachments[0]["size"],
        std::fs::metadata(file).unwrap().len()
    );
    assert_eq!(report["truncated"], false);
}

#[test]
fn log_time_is_simulation_time() {
    let w = Workdir::new();
    w.write("s.toml", BASE);
    assert_exit(&w.scenario(&["run", "s.toml", "--out", "run.mcap"]), 0);
    let all = payloads(&w.path().join("run.mcap"));
    let times: Vec<u64> = all["/tick"].iter().map(|(t, _)| *t).collect();
    let expected: Vec<u64> = (0..=1000).map(|k| k * 1_000_000).collect();
    assert_eq!(times, expected);
}

#[test]
fn the_same_scenario_and_seed_give_identical_payloads() {
    let w = Workdir::new();
    w.write("s.toml", BASE);
    for out in ["a.mcap", "b.mcap"] {
        assert_exit(&w.scenario(&["run", "s.toml", "--out", out]), 0);
    }
    assert_exit(
        &w.scenario(&["run", "s.toml", "--out", "c.mcap", "--seed", "4"]),
        0,
    );
    let (a, b) = (
        payloads(&w.path().join("a.mcap")),
        payloads(&w.path().join("b.mcap")),
    );
    assert_eq!(a.keys().count(), 3, "/tick, /events, /metrics");
    assert!(a == b, "two runs of one scenario and seed differ");
    // The noise is drawn from the seed: another seed senses differently.
    let group = |file: &str, g: &str| crate::signals(&w.path().join(file), g);
    assert_ne!(
        group("a.mcap", "/tick.sensors"),
        group("c.mcap", "/tick.sensors")
    );
    assert_eq!(
        group("a.mcap", "/tick.reference"),
        group("c.mcap", "/tick.reference")
    );
}

/// A run of [`BASE`] lasting 10⁵ s, recording to `out` in `w` (with
/// `extra` arguments, its output piped), once it has written 400 kB.
fn long_run(w: &Workdir, out: &str, extra: &[&str]) -> std::process::Child {
    w.write(
        "long.toml",
        &BASE.replace("duration_s = 1.0", "duration_s = 100000.0"),
    );
    let mut child = w
        .command(&[&["run", "long.toml", "--out", out], extra].concat())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    crate::await_written(&mut child, &[w.path().join(out)]);
    child
}

#[test]
fn a_run_killed_midway_leaves_a_readable_file() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    let file = w.path().join("killed.mcap");
    // Kill without warning once several chunks have been flushed.
    let mut child = long_run(&w, "killed.mcap", &[]);
    child.kill().unwrap();
    child.wait().unwrap();
    let report = python_check(&file, true);
    assert_eq!(report["truncated"], true);
    let states = report["topics"]["/tick"].as_u64().unwrap();
    // At least one flush interval (0.25 s = 250 ticks) was recorded whole.
    assert!(states >= 250, "{report:#}");
    assert_eq!(report["metadata"]["scenario"]["name"], "e2e");

    // Recovered: a complete file of every message the stream reader found,
    // and an `outcome` that says where the recording ends.
    let recovered = w.scenario(&["recover", "killed.mcap", "--out", "recovered.mcap"]);
    assert_exit(&recovered, 0);
    let whole = python_check(&w.path().join("recovered.mcap"), false);
    assert_eq!(whole["truncated"], false);
    assert_eq!(whole["topics"], report["topics"], "{whole:#}");
    let outcome = &whole["metadata"]["outcome"];
    assert_eq!(outcome["status"], "interrupted", "{outcome:#}");
    let t_last: f64 = outcome["t_s"].as_str().unwrap().parse().unwrap();
    assert_eq!((t_last * 1e3).round() as u64 + 1, states);

    // What was recovered is, message for message, the start of the same
    // run left to finish at that time.
    w.write(
        "until.toml",
        &BASE.replace("duration_s = 1.0", &format!("duration_s = {t_last}")),
    );
    assert_exit(
        &w.scenario(&["run", "until.toml", "--out", "until.mcap"]),
        0,
    );
    let mut complete = payloads(&w.path().join("until.mcap"));
    complete.remove("/metrics");
    assert_eq!(payloads(&w.path().join("recovered.mcap")), complete);

    // Rescoring reads the cut file up to its last chunk, says so, and
    // scores it as the recovered one.
    let cut = w.scenario(&["metrics", "killed.mcap", "--json"]);
    assert_exit(&cut, 0);
    let (_, warning) = text(&cut);
    assert!(
        warning.contains("killed.mcap: cut short after byte"),
        "{warning}"
    );
    let rescored = w.scenario(&["metrics", "recovered.mcap", "--json"]);
    assert_eq!(json(&cut)["metrics"], json(&rescored)["metrics"]);
    assert!(text(&rescored).1.is_empty(), "{}", text(&rescored).1);

    // The input is never overwritten, and a complete file is left alone.
    let again = w.scenario(&["recover", "killed.mcap", "--out", "recovered.mcap"]);
    assert_exit(&again, 2);
    assert!(
        text(&again).1.contains("recovered.mcap exists"),
        "{}",
        text(&again).1
    );
    let complete_file = w.scenario(&["recover", "until.mcap"]);
    assert_exit(&complete_file, 0);
    assert!(text(&complete_file).1.contains("nothing to recover"));
    assert!(!w.path().join("until-recovered.mcap").exists());
}

#[test]
fn sigint_ends_the_run_at_its_next_tick_and_finishes_the_file() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    let file = w.path().join("stopped.mcap");
    let child = long_run(&w, "stopped.mcap", &["--json"]);
    let output = crate::interrupt(child);
    assert_exit(&output, 130);
    let (out, err) = text(&output);
    assert!(err.contains("e2e: run interrupted at t = "), "{err}");
    let run: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(run["outcome"], "interrupted");
    assert_eq!(run["failure"]["reason"], "SIGINT");

    // A complete file (the seeking reader checks its summary), the
    // interruption in its outcome and its scores.
    let report = python_check(&file, false);
    let outcome = &report["metadata"]["outcome"];
    assert_eq!(outcome["status"], "interrupted", "{report:#}");
    assert_eq!(outcome["reason"], "SIGINT");
    let t_s: f64 = outcome["t_s"].as_str().unwrap().parse().unwrap();
    assert_eq!(run["failure"]["t_s"].as_f64(), Some(t_s));
    let ticks = report["topics"]["/tick"].as_u64().unwrap();
    assert_eq!((t_s * 1e3).round() as u64 + 1, ticks);
    assert_eq!(report["last"]["/metrics"]["outcome"], "interrupted");
    let rescored = w.scenario(&["metrics", "stopped.mcap", "--json"]);
    assert_exit(&rescored, 0);
    assert_eq!(json(&rescored)["metrics"], run["metrics"]);
}

#[test]
fn bundled_recordings_open_in_the_typescript_reader_with_protobufjs() {
    if crate::skip(crate::Needs::Node) {
        return;
    }
    let w = Workdir::new();
    let scenarios = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    // A joint, an arm in 3D, a rapier arm with a payload, a plan, and a
    // controller with internal signals: every channel settle records.
    let names = [
        "pd_step_flexible_joint",
        "pd_ur16e_joint_move",
        "rapier_ur16e_payload_zvd_zero_time_delay",
        "plan_wafer_case1",
        "ctrl_ur16e_nn_nominal",
    ];
    let mut files = Vec::new();
    for name in names {
        let scenario = scenarios.join(format!("{name}.toml"));
        let out = format!("{name}.mcap");
        assert_exit(
            &w.scenario(&["run", scenario.to_str().unwrap(), "--out", &out]),
            0,
        );
        files.push(w.path().join(out));
    }
    let (reports, status) = crate::node_check(&files);
    assert_eq!(status, Some(0), "{reports:#?}");
    for (report, file) in reports.iter().zip(&files) {
        assert_eq!(report["errors"], serde_json::json!([]), "{report:#}");
        let python = python_check(file, false);
        assert_eq!(report["topics"], python["topics"], "{}", file.display());
        assert_eq!(report["messages"], python["messages"]);
        assert_eq!(report["topic_read"]["count"], python["topics"]["/tick"]);
        assert!(
            report["window"]["count"].as_u64().unwrap() > 0,
            "{report:#}"
        );
    }
}

/// A short UR16e move: a plant with a 3D picture.
const ARM: &str = r#"
name = "arm"
duration_s = 0.5
[plant]
kind = "flexible_joint_arm"
robot = "ur16e"
initial_q_rad = [0.0, -1.2, 1.2, -1.57, -1.57, 0.0]
[controller]
kind = "pd"
kp = [4000.0, 4000.0, 2000.0, 800.0, 800.0, 800.0]
kd = [180.0, 180.0, 90.0, 35.0, 35.0, 35.0]
gravity_compensation = true
[reference]
kind = "quintic"
from = [0.0, -1.2, 1.2, -1.57, -1.57, 0.0]
to = [0.3, -1.0, 1.0, -1.4, -1.4, 0.2]
duration_s = 0.3
"#;

#[test]
fn an_arm_is_recorded_in_3d_with_foxglove_schemas() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    w.write("arm.toml", ARM);
    assert_exit(&w.scenario(&["run", "arm.toml", "--out", "arm.mcap"]), 0);
    let report = python_check(&w.path().join("arm.mcap"), false);
    assert_eq!(report["topics"]["/scene"], 1, "{report:#}");
    // 0.5 s of /tf at 100 Hz: t = 0, 0.01, …, 0.5.
    assert_eq!(report["topics"]["/tf"], 51, "{report:#}");
    let all = payloads(&w.path().join("arm.mcap"));
    let scene = SceneUpdate::decode(&all["/scene"][0].1[..]).unwrap();
    assert!(
        scene.entities.len() >= 6,
        "one entity per link at least: {scene:#?}"
    );
    assert!(
        scene
            .entities
            .iter()
            .all(|e| e.frame_locked && e.frame_id == e.id)
    );
    let tf = FrameTransforms::decode(&all["/tf"][10].1[..]).unwrap();
    assert_eq!(tf.transforms.len(), scene.entities.len());
    for (t, entity) in tf.transforms.iter().zip(&scene.entities) {
        let q = t.rotation.unwrap();
        let norm = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w;
        assert!((norm - 1.0).abs() < 1e-9, "a unit quaternion: {t:?}");
        assert_eq!(t.parent_frame_id, "world");
        assert_eq!(t.child_frame_id, entity.frame_id);
        // /tf number 10 is at t = 0.1 s.
        let stamp = t.timestamp.unwrap();
        assert_eq!((stamp.sec(), stamp.nsec()), (0, 100_000_000));
    }
    // The signal readers say what /tf is instead of failing to parse it.
    let out = w.scenario(&["identify", "arm.mcap", "--signal", "/tf.transforms[0]"]);
    assert_exit(&out, 2);
    let (_, err) = crate::text(&out);
    assert!(
        err.contains("/tf holds protobuf messages (foxglove.FrameTransforms)"),
        "{err}"
    );
}

#[test]
fn the_independent_checker_rejects_a_protobuf_message_its_schema_does_not_describe() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    // A /tf channel with Foxglove's FrameTransforms schema, carrying a good
    // message, bytes that are no protobuf, and a message with a field the
    // schema lacks (tag 15, varint): the checker must parse the first and
    // report the other two.
    let w = Workdir::new();
    let path = w.path().join("bad.mcap");
    let mut mcap = mcap::Writer::new(std::io::BufWriter::new(
        std::fs::File::create(&path).unwrap(),
    ))
    .unwrap();
    let schema = FrameTransforms::get_schema().unwrap();
    let schema_id = mcap
        .add_schema(&schema.name, &schema.encoding, &schema.data)
        .unwrap();
    let channel = mcap
        .add_channel(schema_id, "/tf", "protobuf", &Default::default())
        .unwrap();
    let mut good = Vec::new();
    FrameTransforms::default().encode(&mut good).unwrap();
    let mut extra = good.clone();
    extra.extend_from_slice(&[15 << 3, 1]);
    for (sequence, data) in [good, vec![0xff, 0xff, 0xff], extra].iter().enumerate() {
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: sequence as u32,
            log_time: sequence as u64,
            publish_time: sequence as u64,
        };
        mcap.write_to_known_channel(&header, data).unwrap();
    }
    mcap.finish().unwrap();
    drop(mcap);
    let (report, status) = python_report(&path, false);
    assert_eq!(status, Some(1), "{report:#}");
    assert_eq!(report["error_count"], 2, "{report:#}");
    let errors = report["errors"].to_string();
    assert!(
        errors.contains("not a valid foxglove.FrameTransforms"),
        "{errors}"
    );
    assert!(errors.contains("does not define"), "{errors}");
}

/// Whether every property of the JSON schema `schema` (at `path`) has
/// exactly one `type`, a string, and every object its `properties`: what
/// the JSON-schema parsers of Foxglove and Lichtblick need. The offences.
fn viewer_readable(schema: &serde_json::Value, path: &str) -> Vec<String> {
    let mut offences = Vec::new();
    match schema.get("type") {
        Some(serde_json::Value::String(kind)) => {
            if kind == "object" {
                match schema.get("properties").and_then(|p| p.as_object()) {
                    Some(properties) => {
                        for (name, property) in properties {
                            offences.extend(viewer_readable(property, &format!("{path}.{name}")));
                        }
                    }
                    None => offences.push(format!("{path}: an object without properties")),
                }
            }
        }
        other => offences.push(format!("{path}: type {other:?}, not one type")),
    }
    offences
}

#[test]
fn every_json_schema_gives_each_property_one_type_and_each_object_its_properties() {
    let w = Workdir::new();
    w.write("s.toml", BASE);
    assert_exit(&w.scenario(&["run", "s.toml", "--out", "run.mcap"]), 0);
    let bytes = std::fs::read(w.path().join("run.mcap")).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let json_schemas: Vec<_> = summary
        .schemas
        .values()
        .filter(|s| s.encoding == "jsonschema")
        .collect();
    assert!(!json_schemas.is_empty());
    for schema in json_schemas {
        let document: serde_json::Value = serde_json::from_slice(&schema.data).unwrap();
        let offences = viewer_readable(&document, &schema.name);
        assert!(offences.is_empty(), "{offences:#?}");
    }
    // The scores message holds no null: an undefined score is left out.
    let metrics = &payloads(&w.path().join("run.mcap"))["/metrics"][0].1;
    let message: serde_json::Value = serde_json::from_slice(metrics).unwrap();
    assert!(
        message["metrics"]
            .as_object()
            .unwrap()
            .values()
            .all(|v| v.is_number()),
        "{message}"
    );
    assert!(message["target"].is_string(), "{message}");
}
