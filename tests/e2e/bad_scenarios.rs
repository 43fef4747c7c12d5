//! Bad scenario files: each error names the file, line, column, field and
//! what is allowed, and exits with 2 before anything runs.

use crate::{BASE, Workdir, assert_exit, text};

/// Runs `BASE` with `from` replaced by `to` and checks the error: its
/// `file:line:column:` prefix (the line of the replaced text's first line,
/// or of `at` if given, at `column`), and that it mentions each of `mentions`.
fn rejects(from: &str, to: &str, column: usize, mentions: &[&str]) {
    rejects_at(from, to, to, column, mentions);
}

/// [`rejects`], with the error expected on the line of text `at`.
fn rejects_at(from: &str, to: &str, at: &str, column: usize, mentions: &[&str]) {
    assert!(BASE.contains(from), "`{from}` is not in the base scenario");
    let bad = BASE.replacen(from, to, 1);
    let line = bad[..bad.find(at).unwrap()].matches('\n').count() + 1;
    let w = Workdir::new();
    w.write("bad.toml", &bad);
    let run = w.scenario(&["run", "bad.toml"]);
    assert_exit(&run, 2);
    let (_, err) = text(&run);
    let prefix = format!("bad.toml:{line}:{column}: ");
    assert!(
        err.starts_with(&prefix),
        "expected `{prefix}…`, got:\n{err}"
    );
    for m in mentions {
        assert!(err.contains(m), "expected `{m}` in:\n{err}");
    }
    assert!(
        !w.path().join("logs").exists(),
        "nothing is recorded for a bad file"
    );
}

#[test]
fn unknown_field() {
    rejects_at(
        "damping_nms_per_rad = 1.0",
        "damping_nms_per_rad = 1.0\nstifness = 3.0",
        "stifness",
        1,
        &["unknown field `stifness`", "stiffness_nm_per_rad"],
    );
}

#[test]
fn unknown_field_at_the_top_level() {
    rejects_at(
        "seed = 3",
        "seed = 3\nseeds = 4",
        "seeds",
        1,
        &["unknown field `seeds`", "duration_s"],
    );
}

#[test]
fn wrong_type() {
    rejects(
        "kp = 300.0",
        "kp = \"high\"",
        6,
        &[
            "`controller.kp`",
            "invalid type: string \"high\"",
            "a number or an array",
        ],
    );
}

#[test]
fn wrong_type_in_a_nested_table() {
    rejects(
        "delay_steps = 1",
        "delay_steps = 1.5",
        15,
        &["`sensors.encoder.delay_steps`", "invalid type"],
    );
}

#[test]
fn missing_field() {
    // serde reports a missing field at the table that lacks it.
    rejects_at(
        "kd = 50.0\n",
        "",
        "[controller]",
        1,
        &["`controller.kd`", "missing field `kd`"],
    );
}

#[test]
fn unknown_kind() {
    rejects(
        "kind = \"pd\"",
        "kind = \"lqr\"",
        8,
        &["unknown controller kind `lqr`", "\"pd\""],
    );
}

#[test]
fn zero_step() {
    rejects(
        "step_s = 0.001",
        "step_s = 0.0",
        10,
        &["`timing.step_s`", "a finite number > 0"],
    );
}

#[test]
fn negative_step() {
    rejects(
        "step_s = 0.001",
        "step_s = -0.001",
        10,
        &["`timing.step_s`", "-0.001", "a finite number > 0"],
    );
}

#[test]
fn step_not_a_whole_number_of_nanoseconds() {
    rejects(
        "step_s = 0.001",
        "step_s = 0.0010000005",
        10,
        &["`timing.step_s`", "whole number of nanoseconds"],
    );
}

#[test]
fn controller_period_not_a_multiple_of_the_step() {
    rejects(
        "controller_period_s = 0.002",
        "controller_period_s = 0.0025",
        23,
        &[
            "`timing.controller_period_s`",
            "not a whole multiple",
            "k × timing.step_s",
        ],
    );
}

#[test]
fn zero_stiffness() {
    rejects(
        "stiffness_nm_per_rad = 2000.0",
        "stiffness_nm_per_rad = 0.0",
        24,
        &["`plant.stiffness_nm_per_rad`", "> 0"],
    );
}

#[test]
fn negative_stiffness() {
    rejects(
        "stiffness_nm_per_rad = 2000.0",
        "stiffness_nm_per_rad = -2000.0",
        24,
        &["`plant.stiffness_nm_per_rad`", "-2000"],
    );
}

#[test]
fn reference_of_the_wrong_dimension() {
    rejects(
        "to = [1.0]",
        "to = [1.0, 2.0]",
        6,
        &["`reference.to`", "2 values for 1 joint(s)"],
    );
}

#[test]
fn scored_signal_that_is_not_recorded() {
    rejects(
        "signal = \"/tick.plant.q[0]\"",
        "signal = \"/tick.plant.q[1]\"",
        10,
        &[
            "`score.signal`",
            "has 1 element(s), index 1 is out of range",
        ],
    );
}

#[test]
fn gate_tolerance_for_a_score_that_does_not_exist() {
    rejects(
        "settling_time_after_end_s = {",
        "settling_time_after_ending_s = {",
        1,
        &[
            "`gate.settling_time_after_ending_s`",
            "no score is called",
            "settling_time_s",
        ],
    );
}

#[test]
fn a_bad_file_among_good_ones_does_not_stop_them() {
    let w = Workdir::new();
    w.write("scenarios/good.toml", BASE);
    w.write(
        "scenarios/bad.toml",
        &BASE.replace("step_s = 0.001", "step_s = 0.0"),
    );
    let run = w.scenario(&["run"]);
    assert_exit(&run, 2);
    assert!(w.path().join("logs/runs/e2e-0001.mcap").is_file());
}

#[test]
fn a_cartesian_line_out_of_reach() {
    let w = Workdir::new();
    let scenario = r#"
name = "far"
duration_s = 1.0
[plant]
kind = "flexible_joint_arm"
robot = "planar_2link"
initial_q_rad = [0.3, 1.2]
[controller]
kind = "pd"
kp = 1000.0
kd = 50.0
[reference]
kind = "quintic"
duration_s = 0.5
[reference.path]
from_m = [0.35, 0.6, 0.0]
to_m = [3.0, 0.6, 0.0]
"#;
    w.write("far.toml", scenario);
    let run = w.scenario(&["run", "far.toml"]);
    assert_exit(&run, 2);
    let (_, err) = text(&run);
    assert!(
        err.starts_with("far.toml:15:12: `reference.path`: the line leaves the arm's reach"),
        "{err}"
    );
}
