//! Runs that fail (a recorded failure, a readable file, exit code 1), and
//! recordings made wrong, which every reader refuses (exit code 2).

use crate::{BASE, Workdir, assert_exit, python_check, text};

#[test]
fn a_diverging_run_fails_with_its_time_and_reason_and_stays_readable() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    // A stiff PD loop sampled at 20 ms with a computation delay is unstable.
    let unstable = BASE
        .replace("controller_period_s = 0.002", "controller_period_s = 0.02")
        .replace("kp = 300.0", "kp = 5000.0")
        .replace("torque_limit_nm = 40.0", "torque_limit_nm = 1e9")
        .replace(
            "torque_rate_limit_nm_per_s = 4000.0",
            "torque_rate_limit_nm_per_s = 1e12",
        )
        .replace("duration_s = 1.0", "duration_s = 30.0")
        .replace("[timing]", "[limits]\nmax_abs_output = 1000.0\n\n[timing]");
    w.write("unstable.toml", &unstable);
    let run = w.scenario(&["run", "unstable.toml", "--out", "run.mcap", "--json"]);
    assert_exit(&run, 1);
    let (out, err) = text(&run);
    let report: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(report["outcome"], "failed");
    let t = report["failure"]["t_s"].as_f64().unwrap();
    assert!(t > 0.0 && t < 30.0, "{report:#}");
    assert!(
        report["failure"]["reason"]
            .as_str()
            .unwrap()
            .contains("diverged"),
        "{report:#}"
    );
    assert!(err.contains("run failed at t ="), "{err}");
    let check = python_check(&w.path().join("run.mcap"), false);
    assert_eq!(check["metadata"]["outcome"]["status"], "failed");
    assert_eq!(check["topics"]["/metrics"], 1);
    // The recording holds every tick up to the failure.
    let ticks = check["topics"]["/tick"].as_u64().unwrap();
    assert_eq!(ticks, (t * 1000.0).round() as u64, "{check:#}");
}

#[test]
fn a_recording_made_wrong_is_refused_by_every_reader_with_exit_2_and_a_message() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    w.write("good.toml", BASE);
    assert_exit(&w.scenario(&["run", "good.toml", "--out", "good.mcap"]), 0);
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let python = crate::project_python();
    // Each way of being wrong, the commands that read what it breaks, and
    // what their message says.
    let scoring = ["metrics", "report", "compare"];
    let cases: [(&str, &[&str], &str); 6] = [
        (
            "plan_path",
            &scoring,
            "`plant.q` is not of the form GROUP.PORT[INDEX]",
        ),
        ("plan_times", &scoring, "the end not before the start"),
        (
            "plan_band",
            &scoring,
            "settling band must be a finite fraction ≥ 0",
        ),
        (
            "times_backwards",
            &["metrics", "compare", "identify"],
            "do not increase",
        ),
        (
            "ragged_actuators",
            &["metrics", "compare"],
            "/tick.actuators.tau has 0 elements",
        ),
        (
            "ragged_sensors",
            &["train"],
            "/tick.sensors.q has 0 elements in message",
        ),
    ];
    for (mutation, commands, says) in cases {
        let bad = format!("{mutation}.mcap");
        let written = std::process::Command::new(&python)
            .arg(root.join("tests/python/write_bad_recording.py"))
            .args(["good.mcap", mutation, &bad])
            .current_dir(w.path())
            .output()
            .unwrap();
        assert_exit(&written, 0);
        for &command in commands {
            let args: Vec<&str> = match command {
                "compare" => vec!["compare", "good.mcap", &bad],
                "identify" => vec!["identify", &bad, "--signal", "/tick.plant.q[0]"],
                "train" => vec!["train", &bad, "--out", "net.json"],
                "report" => vec!["report", &bad, "--out", "report"],
                _ => vec![command, &bad],
            };
            let output = w.scenario(&args);
            assert_exit(&output, 2);
            let (_, err) = text(&output);
            assert!(err.contains(says), "{mutation}, {command}: {err}");
        }
    }
}

#[test]
fn a_line_through_the_arms_unreachable_core_between_the_checked_points_fails_the_run_there() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    // The planar arm (links 0.5 m and 0.4 m) cannot reach within 0.1 m of
    // its base. This line passes 0.09999 m from the base: it is out of
    // reach over a 2.8 mm chord around x = 0, which falls between two of
    // the points checked at load (4 mm apart, at x = ±2 mm).
    let w = Workdir::new();
    let bundled = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios/planar_2link_line_unshaped.toml");
    let scenario = std::fs::read_to_string(bundled)
        .unwrap()
        .replace(
            "from_m = [0.35, 0.6, 0.0]",
            "from_m = [-0.402, 0.09999, 0.0]",
        )
        .replace("to_m = [0.75, 0.05, 0.0]", "to_m = [0.398, 0.09999, 0.0]");
    w.write("core.toml", &scenario);
    assert_exit(&w.scenario(&["check", "core.toml"]), 0);
    let output = w.scenario(&["run", "core.toml", "--out", "core.mcap"]);
    assert_exit(&output, 1);
    let (_, err) = text(&output);
    assert!(
        err.contains("reference: the path leaves the arm's reach at normalized arc length"),
        "{err}"
    );
    let report = python_check(&w.path().join("core.mcap"), false);
    let outcome = &report["metadata"]["outcome"];
    assert_eq!(outcome["status"], "failed", "{report:#}");
    // The failure is inside the chord: x = −0.402 m + 0.8 m · s within
    // √(0.1² − 0.09999²) = 1.414 mm of 0.
    let reason = outcome["reason"].as_str().unwrap();
    let s: f64 = reason
        .split("arc length ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap();
    assert!((0.8 * s - 0.402).abs() <= 0.001415, "{reason}");
}
