//! The gate: baselines, `gate`, `bless`, `compare`.

use std::path::Path;
use std::process::Command;

use crate::{BASE, Workdir, assert_exit, text};

/// `BASE` named `name`, with its proportional gain set to `kp` (BASE has
/// 300; a lower gain settles later after the reference ends, a higher one
/// sooner: [`settling_after_end`]).
fn scenario(name: &str, kp: f64) -> String {
    BASE.replace("name = \"e2e\"", &format!("name = \"{name}\""))
        .replace("kp = 300.0", &format!("kp = {kp:.1}"))
}

/// A workdir with `scenarios/NAME.toml` for each `(name, kp)`.
fn workdir(scenarios: &[(&str, f64)]) -> Workdir {
    let w = Workdir::new();
    for (name, kp) in scenarios {
        w.write(&format!("scenarios/{name}.toml"), &scenario(name, *kp));
    }
    w
}

/// `settling_time_after_end_s` of a run of [`scenario`] with gain `kp`, as
/// `scenario run --json` reports it, formatted as the gate's tables show it.
fn settling_after_end(kp: f64) -> String {
    let w = Workdir::new();
    w.write("s.toml", &scenario("s", kp));
    let output = w.scenario(&["run", "s.toml", "--out", "s.mcap", "--json"]);
    assert_exit(&output, 0);
    let value = crate::json(&output)["metrics"]["settling_time_after_end_s"]
        .as_f64()
        .unwrap();
    harness::table::number(value)
}

/// The row of `score` in a printed table.
fn row<'a>(out: &'a str, score: &str) -> &'a str {
    out.lines()
        .find(|l| l.starts_with(&format!("{score} ")))
        .unwrap_or_else(|| panic!("no row for {score}:\n{out}"))
}

/// The gate's JSON report.
fn gate_json(w: &Workdir, args: &[&str]) -> (Option<i32>, serde_json::Value) {
    let output = w.scenario(&[&["gate", "--json"], args].concat());
    let (out, err) = text(&output);
    let value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}:\n{out}\n{err}"));
    (output.status.code(), value)
}

#[test]
fn a_lower_gain_fails_the_gate_with_a_table_naming_the_score_until_blessed() {
    let w = workdir(&[("g", 300.0)]);
    assert_exit(&w.scenario(&["bless"]), 0);
    assert!(w.path().join("logs/baselines/g.json").is_file());
    w.write("scenarios/g.toml", &scenario("g", 250.0));

    let gate = w.scenario(&["gate"]);
    assert_exit(&gate, 1);
    let (out, _) = text(&gate);
    let settling = row(&out, "settling_time_after_end_s");
    let (before, after) = (settling_after_end(300.0), settling_after_end(250.0));
    assert!(
        settling.contains(&before) && settling.contains(&after) && settling.ends_with("REGRESSED"),
        "{out}"
    );
    assert!(out.contains("g: REGRESSED"), "{out}");
    assert!(out.contains("1 regressed"), "{out}");
    assert!(
        out.contains("has changed since the baseline was blessed"),
        "{out}"
    );

    let bless = w.scenario(&["bless", "g"]);
    assert_exit(&bless, 0);
    let (out, _) = text(&bless);
    assert!(
        out.contains(&format!("settling_time_after_end_s: {before} → {after}")),
        "{out}"
    );
    assert_exit(&w.scenario(&["gate"]), 0);
}

#[test]
fn a_higher_gain_settles_sooner_and_passes_as_an_improvement() {
    let w = workdir(&[("g", 300.0)]);
    assert_exit(&w.scenario(&["bless"]), 0);
    w.write("scenarios/g.toml", &scenario("g", 400.0));
    let gate = w.scenario(&["gate", "g"]);
    assert_exit(&gate, 0);
    let (out, _) = text(&gate);
    assert!(
        row(&out, "settling_time_after_end_s").ends_with("improved"),
        "{out}"
    );
    // The trace moved with the improvement: reported, not failed.
    assert!(row(&out, "trace").ends_with("changed"), "{out}");
    assert!(out.contains("g: pass (improved)"), "{out}");
}

#[test]
fn a_missing_baseline_exits_2_and_says_how_to_bless() {
    let w = workdir(&[("g", 300.0)]);
    let gate = w.scenario(&["gate"]);
    assert_exit(&gate, 2);
    let (_, err) = text(&gate);
    assert!(
        err.contains("no baseline") && err.contains("`scenario bless g`"),
        "{err}"
    );
}

#[test]
fn a_bad_scenario_or_an_ungated_one_named_exits_2() {
    let w = workdir(&[("g", 300.0)]);
    assert_exit(&w.scenario(&["bless"]), 0);
    w.write("scenarios/bad.toml", "name = \"bad\"\nduration_s = -1.0\n");
    assert_exit(&w.scenario(&["gate"]), 2);
    let ungated = BASE.split("[gate]").next().unwrap();
    w.write("free.toml", ungated);
    let gate = w.scenario(&["gate", "free.toml"]);
    assert_exit(&gate, 2);
    assert!(text(&gate).1.contains("not gated"), "{}", text(&gate).1);
}

#[test]
fn rerunning_reproduces_the_baseline_to_the_bit() {
    let w = workdir(&[("g", 300.0)]);
    assert_exit(&w.scenario(&["bless"]), 0);
    let before = std::fs::read(w.path().join("logs/baselines/g.json")).unwrap();
    let (code, report) = gate_json(&w, &[]);
    assert_eq!(code, Some(0), "{report:#}");
    let g = &report["scenarios"][0];
    assert_eq!(g["trace"]["max_deviation"], 0.0, "{g:#}");
    for score in g["scores"].as_array().unwrap() {
        assert_eq!(score["baseline"], score["now"], "{score}");
    }
    let bless = w.scenario(&["bless"]);
    assert!(
        text(&bless).0.contains("g: unchanged"),
        "{}",
        text(&bless).0
    );
    let after = std::fs::read(w.path().join("logs/baselines/g.json")).unwrap();
    assert_eq!(before, after);
}

#[test]
fn a_baseline_is_small_and_holds_scores_units_trace_hash_and_tolerances() {
    let w = workdir(&[("g", 300.0)]);
    assert_exit(&w.scenario(&["bless"]), 0);
    let text = std::fs::read_to_string(w.path().join("logs/baselines/g.json")).unwrap();
    let baseline: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(baseline["scenario"], "g");
    assert_eq!(baseline["scores"]["settling_time_after_end_s"]["unit"], "s");
    assert!(baseline["scores"]["settling_time_after_end_s"]["value"].is_number());
    assert_eq!(baseline["gate"]["settling_time_after_end_s"]["abs"], 0.005);
    let points = baseline["trace"]["points"].as_array().unwrap();
    // 1 s at 1 ms is 1001 samples: every 3rd keeps 334.
    assert_eq!(
        (points.len(), baseline["trace"]["stride"].as_u64()),
        (334, Some(3))
    );
    assert_eq!(points[1][0], 0.003);
    let file = std::fs::read(w.path().join("scenarios/g.toml")).unwrap();
    assert_eq!(baseline["sha256"].as_str().unwrap().len(), 64);
    assert_eq!(baseline["sha256"], harness::gate::sha256_hex(&file));
    assert!(text.lines().count() < 400, "one point per line");
}

#[test]
fn the_junit_xml_has_one_testcase_per_gated_scenario_for_a_standard_reader() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = workdir(&[("fast", 300.0), ("slow", 300.0)]);
    let ungated = BASE.split("[gate]").next().unwrap();
    w.write(
        "scenarios/free.toml",
        &ungated.replace("\"e2e\"", "\"free\""),
    );
    assert_exit(&w.scenario(&["bless"]), 0);
    w.write("scenarios/slow.toml", &scenario("slow", 250.0));
    let gate = w.scenario(&[
        "gate",
        "--junit",
        "out/gate.xml",
        "--markdown",
        "out/gate.md",
    ]);
    assert_exit(&gate, 1);

    let cases = junit_cases(&w.path().join("out/gate.xml"));
    assert_eq!(
        cases,
        serde_json::json!({
            "suites": 1, "tests": "2", "failures": "1", "errors": "0",
            "cases": [["fast", "pass"], ["slow", "failure"]],
        })
    );
    let markdown = std::fs::read_to_string(w.path().join("out/gate.md")).unwrap();
    assert!(
        markdown.starts_with("## gate: regression: 2 scenarios"),
        "{markdown}"
    );
    assert!(markdown.contains("### slow: REGRESSED"), "{markdown}");
    let (before, after) = (settling_after_end(300.0), settling_after_end(250.0));
    assert!(
        markdown.contains(&format!(
            "| settling_time_after_end_s | s | {before} | {after} |"
        )),
        "{markdown}"
    );
    assert!(
        markdown.contains("max \\|Δ\\|"),
        "pipes in cells are escaped: {markdown}"
    );
}

/// The test cases of a JUnit file, read by Python's `xml.etree.ElementTree`.
fn junit_cases(file: &Path) -> serde_json::Value {
    const READ: &str = r#"
import json, sys, xml.etree.ElementTree as ET
root = ET.parse(sys.argv[1]).getroot()
suites = root.findall("testsuite")
cases = [
    [c.get("name"), "failure" if c.find("failure") is not None
     else "error" if c.find("error") is not None else "pass"]
    for c in root.iter("testcase")
]
print(json.dumps({"suites": len(suites), "tests": root.get("tests"),
                  "failures": root.get("failures"), "errors": root.get("errors"),
                  "cases": cases}))
"#;
    let python = crate::project_python();
    let output = Command::new(python)
        .args(["-c", READ])
        .arg(file)
        .output()
        .expect("running python");
    let (out, err) = text(&output);
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}:\n{out}\n{err}"))
}

#[test]
fn compare_judges_a_recording_against_another_with_the_later_ones_tolerances() {
    let w = Workdir::new();
    w.write("a.toml", &scenario("g", 300.0));
    w.write("b.toml", &scenario("g", 250.0));
    for (file, out) in [
        ("a.toml", "a.mcap"),
        ("a.toml", "a2.mcap"),
        ("b.toml", "b.mcap"),
    ] {
        assert_exit(&w.scenario(&["run", file, "--out", out]), 0);
    }
    let same = w.scenario(&["compare", "a.mcap", "a2.mcap"]);
    assert_exit(&same, 0);
    assert!(row(&text(&same).0, "settling_time_after_end_s").ends_with("pass"));

    let worse = w.scenario(&["compare", "a.mcap", "b.mcap", "--json"]);
    assert_exit(&worse, 1);
    let report: serde_json::Value = serde_json::from_str(&text(&worse).0).unwrap();
    assert_eq!(report["verdict"], "regressed");
    assert_eq!(
        report["regressions"][0], "settling_time_after_end_s",
        "{report:#}"
    );
    assert_exit(&w.scenario(&["compare", "b.mcap", "a.mcap"]), 0);
    assert_exit(&w.scenario(&["compare", "a.mcap", "a.toml"]), 2);
}

/// A sweep of `s.toml` (BASE): three gains, two random stiffnesses each.
const SWEEP: &str = r#"
name = "gains"
scenario = "s.toml"

[grid]
"controller.kp" = [250.0, 300.0, 400.0]

[monte_carlo]
draws = 2
seed = 11
[monte_carlo.parameters]
"plant.stiffness_nm_per_rad" = { uniform = [1800.0, 2200.0] }
"#;

#[test]
fn shards_one_two_and_three_of_three_merged_give_the_report_of_the_whole_sweep() {
    let w = Workdir::new();
    w.write("s.toml", BASE);
    w.write("sweep.toml", SWEEP);
    let whole = w.scenario(&["sweep", "sweep.toml", "--out", "whole"]);
    assert_exit(&whole, 0);
    assert!(
        text(&whole).0.contains("sweep gains: 6 cases, 6 completed"),
        "{}",
        text(&whole).0
    );
    for (shard, out) in [("1/3", "a"), ("2/3", "a"), ("3/3", "b")] {
        assert_exit(
            &w.scenario(&["sweep", "sweep.toml", "--shard", shard, "--out", out]),
            0,
        );
    }
    assert!(w.path().join("a/shard-2-of-3.json").is_file());

    let merged = |dirs: &[&str]| {
        let output = w.scenario(&[&["merge", "--json"], dirs].concat());
        assert_exit(&output, 0);
        serde_json::from_str::<serde_json::Value>(&text(&output).0).unwrap()
    };
    let whole = merged(&["whole"]);
    assert_eq!(merged(&["a", "b"]), whole);
    assert_eq!(whole["cases"], 6);
    let settling = whole["scores"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["name"] == "settling_time_after_end_s")
        .unwrap();
    assert_eq!(settling["defined"], 6, "{settling:#}");
    // The lowest gain settles slowest.
    assert_eq!(
        settling["worst"]["parameters"]["controller.kp"], 250.0,
        "{settling:#}"
    );

    let incomplete = w.scenario(&["merge", "a"]);
    assert_exit(&incomplete, 2);
    assert!(
        text(&incomplete).1.contains("2 of 6 cases missing"),
        "{}",
        text(&incomplete).1
    );
    let twice = w.scenario(&["merge", "a", "b", "whole"]);
    assert_exit(&twice, 2);
}

/// The output of `child` sent SIGINT once one of `files` holds 400 kB.
fn interrupted_once_written(
    mut child: std::process::Child,
    files: &[std::path::PathBuf],
) -> std::process::Output {
    crate::await_written(&mut child, files);
    crate::interrupt(child)
}

#[test]
fn sigint_stops_the_gate_with_every_recording_finished_and_no_verdict_on_the_stopped_run() {
    let w = workdir(&[]);
    w.write(
        "scenarios/long.toml",
        &scenario("long", 300.0).replace("duration_s = 1.0", "duration_s = 100000.0"),
    );
    let child = w
        .command(&["gate"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let file = w.path().join("logs/runs/long-0001.mcap");
    let output = interrupted_once_written(child, std::slice::from_ref(&file));
    assert_exit(&output, 130);
    let (_, err) = text(&output);
    assert!(
        err.contains("long.toml: stopped by SIGINT: its runs ended with their recordings finished"),
        "{err}"
    );
    // The recording is complete: its summary reads, its outcome says why.
    let recording = harness::record::Recording::open(&file).unwrap();
    assert!(recording.cut().is_none());
    let outcome = recording.metadata("outcome").unwrap();
    assert_eq!(outcome["status"], "interrupted");
    assert_eq!(outcome["reason"], "SIGINT");
    assert!(
        !w.path().join("logs/baselines").exists(),
        "nothing was blessed"
    );
}

#[test]
fn sigint_stops_a_sweep_with_its_recordings_finished_and_no_results() {
    let w = Workdir::new();
    w.write(
        "s.toml",
        &BASE.replace("duration_s = 1.0", "duration_s = 100000.0"),
    );
    w.write("sweep.toml", SWEEP);
    let child = w
        .command(&["sweep", "sweep.toml", "--out", "out"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Watch the first recordings to appear in out/runs/.
    let runs = w.path().join("out/runs");
    let listed = || -> Vec<std::path::PathBuf> {
        std::fs::read_dir(&runs)
            .into_iter()
            .flatten()
            .map(|e| e.unwrap().path())
            .collect()
    };
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while listed().is_empty() {
        assert!(std::time::Instant::now() < deadline, "no run started");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let output = interrupted_once_written(child, &listed());
    assert_exit(&output, 130);
    let (_, err) = text(&output);
    assert!(err.contains("sweep.toml: stopped by SIGINT"), "{err}");
    assert!(
        !w.path().join("out/shard-1-of-1.json").exists(),
        "no results"
    );
    let recorded = listed();
    assert!(!recorded.is_empty() && recorded.len() < 6, "{recorded:?}");
    for file in recorded {
        let recording = harness::record::Recording::open(&file).unwrap();
        assert!(recording.cut().is_none(), "{}", file.display());
        assert_eq!(
            recording.metadata("outcome").unwrap()["status"],
            "interrupted"
        );
    }
}

/// The `points` of every `<polyline>` of the `<svg>` elements in `html`,
/// per element: each polyline's (x, y) pairs.
fn inline_polylines(html: &str) -> Vec<Vec<Vec<(f64, f64)>>> {
    html.split("<svg ")
        .skip(1)
        .map(|svg| {
            let svg = &svg[..svg.find("</svg>").unwrap()];
            svg.split("<polyline ")
                .skip(1)
                .map(|line| {
                    let start = line.find("points=\"").unwrap() + "points=\"".len();
                    let points = &line[start..start + line[start..].find('"').unwrap()];
                    points
                        .split_whitespace()
                        .map(|p| {
                            let (x, y) = p.split_once(',').unwrap();
                            (x.parse().unwrap(), y.parse().unwrap())
                        })
                        .collect()
                })
                .collect()
        })
        .collect()
}

#[test]
fn the_gate_report_shows_a_regression_first_with_both_traces_and_the_failing_score() {
    let w = workdir(&[("a", 300.0), ("g", 300.0)]);
    assert_exit(&w.scenario(&["bless"]), 0);
    w.write("scenarios/g.toml", &scenario("g", 250.0));
    let gate = w.scenario(&["gate", "--report", "report"]);
    assert_exit(&gate, 1);
    let html = std::fs::read_to_string(w.path().join("report/index.html")).unwrap();
    // Self-contained: no script, nothing loaded.
    assert!(!html.contains("<script") && !html.contains("src=\"http"));
    // The regression first, then the pass.
    let (g, a) = (
        html.find("<h2>g: REGRESSED</h2>").unwrap(),
        html.find("<h2>a: pass</h2>").unwrap(),
    );
    assert!(g < a);
    let section = &html[g..a];
    // Its overlay holds the baseline's kept samples and every sample of
    // the run, in time order; its difference one line over the baseline's times.
    let baseline: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(w.path().join("logs/baselines/g.json")).unwrap(),
    )
    .unwrap();
    let kept = baseline["trace"]["points"].as_array().unwrap().len();
    let run = std::fs::read_dir(w.path().join("logs/runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with("g-"))
        .max()
        .unwrap();
    let samples = harness::record::Recording::open(&run)
        .unwrap()
        .vectors("/tick.plant", "q")
        .unwrap()
        .0
        .len();
    let svgs = inline_polylines(section);
    assert_eq!(svgs.len(), 2, "an overlay and a difference");
    let overlay: Vec<usize> = svgs[0].iter().map(Vec::len).collect();
    assert_eq!(overlay, [kept, samples]);
    assert_eq!(svgs[1].iter().map(Vec::len).collect::<Vec<_>>(), [kept]);
    for line in &svgs[0] {
        assert!(
            line.windows(2).all(|p| p[0].0 < p[1].0),
            "points in time order"
        );
    }
    // The failing score's row, the changed file, the links.
    let regressed = section
        .split("<tr class=\"regressed\">")
        .skip(1)
        .map(|r| &r[..r.find("</tr>").unwrap()])
        .find(|r| r.contains("settling_time_after_end_s"))
        .expect("the regressed score's row");
    assert!(regressed.contains("REGRESSED"), "{regressed}");
    assert!(
        section.contains("kp = 250.0"),
        "the scenario file as it is now"
    );
    // The run and the baseline it regressed against are kept beside the
    // page and linked there; the passing scenario's run is not.
    let name = run.file_name().unwrap().to_string_lossy().to_string();
    assert!(
        section.contains(&format!("href=\"runs/{name}\"")),
        "a link to the run"
    );
    assert!(
        section.contains("href=\"baselines/g.json\""),
        "a link to the baseline"
    );
    assert_eq!(
        std::fs::read(w.path().join("report/runs").join(&name)).unwrap(),
        std::fs::read(&run).unwrap()
    );
    assert!(w.path().join("report/baselines/g.json").is_file());
    let kept: Vec<_> = std::fs::read_dir(w.path().join("report/runs"))
        .unwrap()
        .collect();
    assert_eq!(kept.len(), 1, "only the regressed run is kept");
}

#[test]
fn compare_writes_the_same_page_for_two_recordings() {
    let w = Workdir::new();
    w.write("a.toml", &scenario("a", 300.0));
    w.write("b.toml", &scenario("a", 250.0));
    assert_exit(&w.scenario(&["run", "a.toml", "--out", "a.mcap"]), 0);
    assert_exit(&w.scenario(&["run", "b.toml", "--out", "b.mcap"]), 0);
    let compare = w.scenario(&["compare", "a.mcap", "b.mcap", "--report", "cmp"]);
    assert_exit(&compare, 1);
    let html = std::fs::read_to_string(w.path().join("cmp/index.html")).unwrap();
    assert!(html.contains("<h2>a: REGRESSED</h2>"), "{html}");
    let svgs = inline_polylines(&html);
    let samples = harness::record::Recording::open(&w.path().join("a.mcap"))
        .unwrap()
        .vectors("/tick.plant", "q")
        .unwrap()
        .0
        .len();
    // A recording is its own full trace: both lines have every sample.
    assert_eq!(
        svgs[0].iter().map(Vec::len).collect::<Vec<_>>(),
        [samples, samples]
    );
    assert!(html.contains("href=\"runs/b.mcap\"") && html.contains("href=\"baselines/a.mcap\""));
    assert!(
        w.path().join("cmp/runs/b.mcap").is_file()
            && w.path().join("cmp/baselines/a.mcap").is_file()
    );
}
