//! Time-optimal planning from the command line (seed ch. 5): `scenario
//! plan`, planned references tracked and recorded, and the bundled
//! scenarios holding the numbers of `models::planning::examples`.

use std::path::Path;

use crate::{Workdir, assert_exit, json, text};

/// The bundled scenario `name`, copied into `w`'s `scenarios/`.
fn bundled(w: &Workdir, name: &str) -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let source =
        std::fs::read_to_string(root.join("scenarios").join(format!("{name}.toml"))).unwrap();
    w.write(&format!("scenarios/{name}.toml"), &source);
    source
}

#[test]
fn plan_json_reports_the_wafer_case_1_solution() {
    let w = Workdir::new();
    bundled(&w, "plan_wafer_case1");
    let out = w.scenario(&["plan", "plan_wafer_case1", "--json"]);
    assert_exit(&out, 0);
    let v = json(&out);
    for key in [
        "tf_s",
        "iterations",
        "solve_time_s",
        "max_violation",
        "status",
        "rounds",
    ] {
        assert!(v.get(key).is_some(), "{key} missing from {v}");
    }
    assert_eq!(v["status"], "converged");
    // The README's figures: 1.707 s in 18 iterations over two solves, the
    // first to IPOPT's 1.70391 s.
    let tf = v["tf_s"].as_f64().unwrap();
    assert!((tf / 1.707 - 1.0).abs() < 0.005, "{v}");
    assert_eq!(v["iterations"].as_u64(), Some(18), "{v}");
    let rounds = v["rounds"].as_array().unwrap();
    assert_eq!(rounds.len(), 2, "{v}");
    let first = rounds[0]["tf_s"].as_f64().unwrap();
    assert!((first / 1.70391 - 1.0).abs() < 1e-4, "{v}");
    let per_round: u64 = rounds
        .iter()
        .map(|r| r["iterations"].as_u64().unwrap())
        .sum();
    assert_eq!(Some(per_round), v["iterations"].as_u64(), "{v}");
    // At the knots to solver precision; between them within 10⁻³ of a
    // limit or of the collision margin.
    assert!(v["violation_at_knots"].as_f64().unwrap() < 1e-5, "{v}");
    assert!(v["max_violation"].as_f64().unwrap() <= 1e-3, "{v}");
    let table = w.scenario(&["plan", "plan_wafer_case1"]);
    assert_exit(&table, 0);
    assert!(
        text(&table).0.contains("converged after"),
        "{}",
        text(&table).0
    );
}

#[test]
fn a_planned_wafer_motion_is_tracked_recorded_and_scored() {
    let w = Workdir::new();
    bundled(&w, "plan_wafer_case2");
    let out = w.scenario(&["run", "plan_wafer_case2", "--out", "run.mcap", "--json"]);
    assert_exit(&out, 0);
    let v = json(&out);
    assert_eq!(v["outcome"], "completed");
    let rms = v["metrics"]["tracking_error_rms"].as_f64().unwrap();
    assert!(rms > 0.0 && rms < 0.01, "{v}");
    // A planned motion is not shaped: it adds no delay.
    assert_eq!(v["metrics"]["added_delay_s"].as_f64(), Some(0.0), "{v}");
    // The metadata carries the plan's summary; the motion ends at start + t_f.
    let recording = harness::record::Recording::open(&w.path().join("run.mcap")).unwrap();
    let meta = recording.metadata("scenario").unwrap();
    let resolved: serde_json::Value = serde_json::from_str(&meta["resolved"]).unwrap();
    let plan = &resolved["reference"]["planned"];
    assert_eq!(plan["status"], "converged", "{plan}");
    let tf = plan["tf_s"].as_f64().unwrap();
    assert!((tf / 2.551 - 1.0).abs() < 0.005, "{plan}");
    let scoring: serde_json::Value = serde_json::from_str(&meta["scoring"]).unwrap();
    assert!(
        (scoring["motion_end_s"].as_f64().unwrap() - 0.2 - tf).abs() < 1e-12,
        "{scoring}"
    );
    // Rescoring from the file alone gives the same numbers.
    let metrics = w.scenario(&["metrics", "run.mcap", "--json"]);
    assert_exit(&metrics, 0);
    assert_eq!(
        json(&metrics)["metrics"]["tracking_error_rms"],
        v["metrics"]["tracking_error_rms"]
    );
}

#[test]
fn the_bundled_plan_scenarios_hold_the_models_examples() {
    use models::planning::examples;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for (name, example) in [
        ("plan_wafer_case1", examples::wafer_case(1)),
        ("plan_wafer_case2", examples::wafer_case(2)),
        ("plan_ur16e_obstacle", examples::ur16e_obstacle()),
    ] {
        let s = harness::scenario::load(&root.join(format!("scenarios/{name}.toml"))).unwrap();
        let arm = s.plant.arm().unwrap();
        assert_eq!(s.plan.as_ref(), Some(&example.task), "{name}: [plan]");
        assert_eq!(arm.robot(), example.robot, "{name}: robot");
        assert_eq!(arm.tool_m, example.tool_m, "{name}: tool");
        let reference = s.reference.unwrap();
        assert_eq!(reference.from.as_ref(), Some(&example.from), "{name}: from");
        assert_eq!(reference.to.as_ref(), Some(&example.to), "{name}: to");
    }
}

#[test]
fn a_plan_that_stops_early_exits_1_with_its_status() {
    let w = Workdir::new();
    let source = bundled(&w, "plan_wafer_case1");
    w.write(
        "short.toml",
        &source.replace(
            "initial_tf_s = 10.0",
            "initial_tf_s = 10.0\nmax_iterations = 1",
        ),
    );
    let out = w.scenario(&["plan", "short.toml", "--json"]);
    assert_exit(&out, 1);
    assert_eq!(json(&out)["status"], "max_iterations");
}

#[test]
fn a_plan_that_cannot_meet_its_limits_exits_1_as_infeasible() {
    let w = Workdir::new();
    let source = bundled(&w, "plan_wafer_case1");
    // Case 1 takes 1.70 s at the least; allow at most 0.5 s.
    w.write(
        "short.toml",
        &source.replace("initial_tf_s = 10.0", "initial_tf_s = 0.4\nmax_tf_s = 0.5"),
    );
    let out = w.scenario(&["plan", "short.toml", "--json"]);
    assert_exit(&out, 1);
    let v = json(&out);
    assert_eq!(v["status"], "infeasible", "{v}");
    assert!(v["violation_at_knots"].as_f64().unwrap() > 1e-3, "{v}");
}

#[test]
fn bad_plans_name_their_field() {
    let w = Workdir::new();
    let source = bundled(&w, "plan_wafer_case1");
    // A robot sphere on a link the robot does not have.
    w.write(
        "link.toml",
        &source.replacen("link = 3\nalong = 0.2", "link = 7\nalong = 0.2", 1),
    );
    let out = w.scenario(&["plan", "link.toml"]);
    assert_exit(&out, 2);
    let err = text(&out).1;
    assert!(
        err.contains("plan.robot_spheres") && err.contains("link 7"),
        "{err}"
    );
    // A [plan] without a planned reference.
    w.write(
        "kind.toml",
        &source.replace("kind = \"planned\"", "kind = \"quintic\"\nduration_s = 2.0"),
    );
    let out = w.scenario(&["run", "kind.toml"]);
    assert_exit(&out, 2);
    assert!(
        text(&out)
            .1
            .contains("a [plan] without a planned reference"),
        "{}",
        text(&out).1
    );
    // A planned reference without a [plan].
    let without = &source[..source.find("[plan]").unwrap()];
    w.write("none.toml", without);
    let out = w.scenario(&["plan", "none.toml"]);
    assert_exit(&out, 2);
    assert!(
        text(&out).1.contains("without a [plan] table"),
        "{}",
        text(&out).1
    );
    // `plan` on a scenario whose reference is not planned.
    w.write("plain.toml", crate::BASE);
    let out = w.scenario(&["plan", "plain.toml"]);
    assert_exit(&out, 2);
    assert!(text(&out).1.contains("not planned"), "{}", text(&out).1);
}
