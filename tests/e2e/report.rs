//! `scenario report`: SVG plots and an HTML page of a run and of a sweep.

use std::path::Path;
use std::process::Command;

use super::{BASE, Workdir, assert_exit, text};
use harness::record::{Recording, SignalPath};
use harness::runner::rescore;

/// Per SVG file: whether it parses as XML, and the number of points of
/// each `<polyline>` and the number of `<circle>`s, by the venv's
/// `xml.etree` (an independent reader).
const SVG_CHECK: &str = r#"
import json, sys
import xml.etree.ElementTree as ET
NS = "{http://www.w3.org/2000/svg}"
out = {}
for path in sys.argv[1:]:
    root = ET.parse(path).getroot()
    lines = [len(p.get("points").split()) for p in root.iter(NS + "polyline")]
    circles = len(list(root.iter(NS + "circle")))
    out[path.rsplit("/", 1)[-1]] = {"root": root.tag, "polylines": lines, "circles": circles}
print(json.dumps(out))
"#;

fn svg_check(dir: &Path) -> serde_json::Value {
    let python = crate::project_python();
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "svg"))
        .collect();
    files.sort();
    let output = Command::new(python)
        .arg("-c")
        .arg(SVG_CHECK)
        .args(&files)
        .output()
        .expect("running python");
    let (out, err) = text(&output);
    assert_eq!(output.status.code(), Some(0), "{out}\n{err}");
    serde_json::from_str(&out).unwrap()
}

fn assert_index_embeds(dir: &Path, svgs: &[&str]) {
    let index = std::fs::read_to_string(dir.join("index.html")).unwrap();
    for svg in svgs {
        assert!(
            index.contains(&format!("<img src=\"{svg}\"")),
            "{svg} not in index.html"
        );
    }
}

#[test]
fn a_run_report_plots_response_error_effort_and_spectrum_with_every_sample() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    w.write("s.toml", BASE);
    assert_exit(&w.scenario(&["run", "s.toml", "--out", "run.mcap"]), 0);
    let output = w.scenario(&["report", "run.mcap"]);
    assert_exit(&output, 0);
    let dir = w.path().join("logs/reports/run");
    assert!(
        text(&output).0.contains("index.html"),
        "{}",
        text(&output).0
    );

    let recording = Recording::open(&w.path().join("run.mcap")).unwrap();
    let (plan, _) = rescore(&recording).unwrap();
    let (t, _) = recording
        .series(&SignalPath::parse(&plan.signal).unwrap())
        .unwrap();
    let n = t.len();
    let after = t
        .iter()
        .filter(|&&t| t >= plan.motion_end_s)
        .count()
        .min(4096);
    assert!(n > 900 && after > 300, "{n} samples, {after} after the end");

    let svgs = svg_check(&dir);
    let files = [
        "effort.svg",
        "response.svg",
        "spectrum.svg",
        "tracking_error.svg",
    ];
    let names: Vec<&str> = svgs
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    assert_eq!(names, files, "{svgs:#}");
    for file in files {
        assert_eq!(svgs[file]["root"], "{http://www.w3.org/2000/svg}svg");
    }
    // Reference and response, every sample each.
    assert_eq!(svgs["response.svg"]["polylines"], serde_json::json!([n, n]));
    assert_eq!(
        svgs["tracking_error.svg"]["polylines"],
        serde_json::json!([n])
    );
    // One effort channel (one joint, `tau`).
    assert_eq!(svgs["effort.svg"]["polylines"], serde_json::json!([n]));
    // Bins 0..=m/2 of the m samples after the reference's end.
    assert_eq!(
        svgs["spectrum.svg"]["polylines"],
        serde_json::json!([after / 2 + 1])
    );
    assert_index_embeds(&dir, &files);
    let index = std::fs::read_to_string(dir.join("index.html")).unwrap();
    assert!(index.contains("settling_time_s"), "{index}");

    // --out is honoured.
    assert_exit(
        &w.scenario(&["report", "run.mcap", "--out", "elsewhere"]),
        0,
    );
    assert!(w.path().join("elsewhere/spectrum.svg").is_file());
}

const SWEEP: &str = r#"
name = "gains"
scenario = "s.toml"

[grid]
"controller.kp" = [250.0, 400.0]

[monte_carlo]
draws = 2
seed = 11
[monte_carlo.parameters]
"plant.stiffness_nm_per_rad" = { uniform = [1800.0, 2200.0] }
"#;

#[test]
fn a_sweep_report_plots_one_point_per_case_for_every_score() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    w.write("s.toml", BASE);
    w.write("sweep.toml", SWEEP);
    assert_exit(&w.scenario(&["sweep", "sweep.toml", "--out", "out"]), 0);
    let merged = w.scenario(&["merge", "out", "--json"]);
    assert_exit(&merged, 0);
    let merged: serde_json::Value = serde_json::from_str(&text(&merged).0).unwrap();

    for (input, dir) in [
        ("out", "logs/reports/gains"),
        ("out/shard-1-of-1.json", "one"),
    ] {
        let args: Vec<&str> = if dir == "one" {
            vec!["report", input, "--out", dir]
        } else {
            vec!["report", input]
        };
        assert_exit(&w.scenario(&args), 0);
        let dir = w.path().join(dir);
        let svgs = svg_check(&dir);
        let mut plotted = Vec::new();
        for score in merged["scores"].as_array().unwrap() {
            let defined = score["defined"].as_u64().unwrap();
            let file = format!("score-{}.svg", score["name"].as_str().unwrap());
            if defined == 0 {
                assert!(svgs.get(&file).is_none(), "{file}");
                continue;
            }
            assert_eq!(svgs[&file]["circles"], defined, "{file}: {svgs:#}");
            plotted.push(file);
        }
        assert!(plotted.len() >= 10, "{plotted:?}");
        let plotted: Vec<&str> = plotted.iter().map(String::as_str).collect();
        assert_index_embeds(&dir, &plotted);
    }
}

#[test]
fn a_file_that_is_neither_a_recording_nor_a_sweep_result_exits_2() {
    let w = Workdir::new();
    w.write("s.toml", BASE);
    w.write("x.json", "{\"not\": \"a shard\"}");
    for file in ["s.toml", "x.json", "missing.mcap"] {
        let output = w.scenario(&["report", file]);
        assert_exit(&output, 2);
        assert!(text(&output).1.contains("neither a recording nor a sweep"));
    }
    assert!(!w.path().join("logs/reports").exists());
}

#[test]
fn units_come_from_the_recording_in_the_report_and_the_metrics() {
    // The payload scenario scores an acceleration: every score of the
    // signal is in m/s² (its port's unit in the channel's metadata), every
    // effort in N·m; nowhere the generic `signal` or `effort`.
    let w = Workdir::new();
    let scenario = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios/rapier_ur16e_payload_zvd_zero_time_delay.toml");
    let scenario = scenario.display().to_string();
    assert_exit(&w.scenario(&["run", &scenario, "--out", "run.mcap"]), 0);
    assert_exit(&w.scenario(&["report", "run.mcap", "--out", "report"]), 0);
    let index = std::fs::read_to_string(w.path().join("report/index.html")).unwrap();
    let row = |score: &str| {
        let start = index.find(&format!("<tr><td>{score}</td>")).unwrap();
        index[start..start + index[start..].find("</tr>").unwrap()].to_string()
    };
    assert!(
        row("residual_vibration").contains("<td>m/s²</td>"),
        "{}",
        row("residual_vibration")
    );
    assert!(
        row("peak_effort").contains("<td>N·m</td>"),
        "{}",
        row("peak_effort")
    );
    assert!(!index.contains("<td>signal</td>") && !index.contains("<td>effort</td>"));
    let response = std::fs::read_to_string(w.path().join("report/response.svg")).unwrap();
    assert!(
        response.contains("/tick.plant.payload_acceleration[0] (m/s²)"),
        "the y axis"
    );
    let metrics = w.scenario(&["metrics", "run.mcap", "--json"]);
    let units = &crate::json(&metrics)["units"];
    assert_eq!(units["tracking_error_rms"], "m/s²", "{units}");
    assert_eq!(units["peak_effort_rate"], "N·m/s", "{units}");
}

/// The width and height of the PNG file at `path`, as the `png` crate
/// decodes it (every row read).
fn png_size(path: &Path) -> (u32, u32) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
    let frame = reader.next_frame(&mut pixels).unwrap();
    (frame.width, frame.height)
}

#[test]
fn png_pictures_of_the_plots_decode_at_the_plots_size() {
    let w = Workdir::new();
    w.write("s.toml", BASE);
    assert_exit(&w.scenario(&["run", "s.toml", "--out", "run.mcap"]), 0);
    assert_exit(
        &w.scenario(&["report", "run.mcap", "--out", "report", "--png"]),
        0,
    );
    for plot in ["response", "tracking_error", "effort", "spectrum"] {
        assert_eq!(
            png_size(&w.path().join(format!("report/{plot}.png"))),
            (800, 400),
            "{plot}"
        );
    }
    let other = BASE.replace("kp = 300.0", "kp = 250.0");
    w.write("t.toml", &other);
    assert_exit(&w.scenario(&["run", "t.toml", "--out", "other.mcap"]), 0);
    let compare = w.scenario(&[
        "compare",
        "run.mcap",
        "other.mcap",
        "--report",
        "cmp",
        "--png",
    ]);
    assert_exit(&compare, 1);
    for kind in ["traces", "difference"] {
        assert_eq!(
            png_size(&w.path().join(format!("cmp/e2e-{kind}.png"))),
            (800, 400),
            "{kind}"
        );
    }
}
