//! The command line: run, metrics, list.

use crate::{BASE, Workdir, assert_exit, text};

#[test]
fn metrics_json_rescores_a_recording_to_the_scores_the_run_printed() {
    let w = Workdir::new();
    w.write("s.toml", BASE);
    let run = w.scenario(&["run", "s.toml", "--out", "run.mcap", "--json"]);
    assert_exit(&run, 0);
    let printed: serde_json::Value = serde_json::from_str(text(&run).0.trim()).unwrap();
    let rescored = w.scenario(&["metrics", "run.mcap", "--json"]);
    assert_exit(&rescored, 0);
    let rescored: serde_json::Value = serde_json::from_str(&text(&rescored).0).unwrap();
    assert_eq!(printed["metrics"], rescored["metrics"]);
    assert_eq!(rescored["signal"], "/tick.plant.q[0]");
    assert_eq!(rescored["target"], "/tick.reference.q[0]");
    let metrics = rescored["metrics"].as_object().unwrap();
    for name in [
        "settling_time_s",
        "overshoot_pct",
        "rise_time_s",
        "tracking_error_rms",
        "residual_vibration",
        "peak_effort",
    ] {
        assert!(metrics[name].is_number(), "{name}: {rescored:#}");
    }
    // The torque limit of 40 N·m is reached and held: the peak effort is the limit.
    assert_eq!(metrics["peak_effort"], 40.0);
}

#[test]
fn the_run_table_shows_the_scores_and_the_recording() {
    let w = Workdir::new();
    w.write("s.toml", BASE);
    let run = w.scenario(&["run", "s.toml", "--out", "run.mcap"]);
    assert_exit(&run, 0);
    let (out, _) = text(&run);
    let rescored: serde_json::Value =
        serde_json::from_str(&text(&w.scenario(&["metrics", "run.mcap", "--json"])).0).unwrap();
    let overshoot = rescored["metrics"]["overshoot_pct"].as_f64().unwrap();
    let row = out
        .lines()
        .find(|l| l.starts_with("e2e "))
        .expect("a row for the scenario");
    assert!(
        row.contains("completed") && row.contains(&format!("{overshoot:.4}")),
        "{out}"
    );
    assert!(out.contains("recorded run.mcap"), "{out}");
}

#[test]
fn run_without_arguments_runs_every_bundled_scenario_into_numbered_files() {
    let w = Workdir::new();
    w.write(
        "scenarios/one.toml",
        &BASE.replace("name = \"e2e\"", "name = \"one\""),
    );
    w.write(
        "scenarios/two.toml",
        &BASE.replace("name = \"e2e\"", "name = \"two\""),
    );
    assert_exit(&w.scenario(&["run"]), 0);
    assert_exit(&w.scenario(&["run", "one"]), 0);
    for file in ["one-0001.mcap", "one-0002.mcap", "two-0001.mcap"] {
        assert!(
            w.path().join("logs/runs").join(file).is_file(),
            "{file} missing"
        );
    }
}

#[test]
fn an_existing_output_file_is_never_overwritten() {
    let w = Workdir::new();
    w.write("s.toml", BASE);
    let kept = w.write("run.mcap", "precious");
    let run = w.scenario(&["run", "s.toml", "--out", "run.mcap"]);
    assert_exit(&run, 2);
    assert!(text(&run).1.contains("never overwritten"));
    assert_eq!(std::fs::read_to_string(kept).unwrap(), "precious");
}

#[test]
fn list_names_each_scenario_with_its_description() {
    let w = Workdir::new();
    w.write("scenarios/a.toml", BASE);
    let list = w.scenario(&["list"]);
    assert_exit(&list, 0);
    assert!(
        text(&list)
            .0
            .lines()
            .any(|l| l.starts_with("e2e ") && l.ends_with("end-to-end test scenario"))
    );
}

#[test]
fn metrics_of_a_file_that_is_not_a_recording_is_bad_input() {
    let w = Workdir::new();
    w.write("x.mcap", "not an mcap");
    let out = w.scenario(&["metrics", "x.mcap"]);
    assert_exit(&out, 2);
    assert!(text(&out).1.contains("x.mcap"));
}

#[test]
fn a_misspelt_scenario_name_is_refused_with_the_close_ones_and_nothing_else() {
    let w = Workdir::new();
    for name in [
        "pd_step_flexible_joint",
        "pd_scurve_flexible_joint",
        "plan_wafer_case1",
    ] {
        w.write(&format!("scenarios/{name}.toml"), BASE);
    }
    let out = w.scenario(&["run", "pd_step_flexibel_joint"]);
    assert_exit(&out, 2);
    let (stdout, stderr) = text(&out);
    assert_eq!(stdout, "");
    assert_eq!(
        stderr.trim_end(),
        "error: no scenario `pd_step_flexibel_joint`: there is no file \
         scenarios/pd_step_flexibel_joint.toml; close matches: \"pd_step_flexible_joint\", \
         \"pd_scurve_flexible_joint\""
    );
    assert!(!w.path().join("logs").exists(), "nothing was run");

    // A file that exists but does not load: its located error, and no table.
    w.write("bad.toml", &BASE.replace("kp = 300.0", "kp = \"high\""));
    let bad = w.scenario(&["run", "bad.toml"]);
    assert_exit(&bad, 2);
    assert_eq!(text(&bad).0, "");
    assert!(text(&bad).1.contains("bad.toml:"), "{}", text(&bad).1);
}
