//! The controllers of seed ch. 2 and their baselines on the committed
//! `scenarios/ctrl_*.toml`: PD, rigid computed torque, backstepping and
//! neuroadaptive backstepping, each on the exact and on a mismatched model.

use std::path::{Path, PathBuf};

use harness::record::Recording;

use crate::{Workdir, assert_exit, text};

/// The laws compared, as the scenarios name them.
const LAWS: [&str; 4] = ["pd", "ct", "bs", "nn"];

/// The committed scenario `ctrl_{arm}_{law}_{case}`.
fn committed(arm: &str, law: &str, case: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenarios/ctrl_{arm}_{law}_{case}.toml"))
}

/// Runs `scenario` in `w`, recording to `NAME.mcap`, and opens the recording.
fn run(w: &Workdir, scenario: &Path, name: &str) -> Recording {
    let out = format!("{name}.mcap");
    let output = w.scenario(&["run", &scenario.display().to_string(), "--out", &out]);
    assert_exit(&output, 0);
    Recording::open(&w.path().join(out)).unwrap()
}

/// The RMS over every joint of the link tracking error q_d − q (rad), over
/// the samples from `from_s` on.
fn rms_from(recording: &Recording, from_s: f64) -> f64 {
    let (t, desired) = recording.vectors("/tick.reference", "q").unwrap();
    let (_, actual) = recording.vectors("/tick.plant", "q").unwrap();
    let (mut sum, mut count) = (0.0, 0);
    for ((t, d), a) in t.iter().zip(&desired).zip(&actual) {
        if *t >= from_s {
            sum += d.iter().zip(a).map(|(d, a)| (d - a).powi(2)).sum::<f64>();
            count += d.len();
        }
    }
    (sum / count as f64).sqrt()
}

/// The largest value of one-element port `port` of `/tick.internal`.
fn max_internal(recording: &Recording, port: &str) -> f64 {
    let (_, values) = recording.vectors("/tick.internal", port).unwrap();
    values.iter().map(|v| v[0]).fold(0.0, f64::max)
}

#[test]
fn backstepping_on_the_exact_model_tracks_the_move_and_settles_to_a_tiny_final_rms() {
    // In continuous time the exact model's closed loop has
    // L̇ = −rᵀ(K_r + …)r − ζᵀKK_ζζ − sᵀK_s s − rᵀDK⁻¹u̇: during the move
    // the error is what sampling (1 ms, zero-order hold), the neglected
    // fourth derivative of q_d, the damper's DK⁻¹u̇ and the one sample old
    // θ̈ in the model's q⃛ leave, a few µrad; once the reference rests they
    // all vanish and e decays as e^{−Λt}, Λ = 20 /s, from its value at the
    // end of the move (≤ 1e-5 rad): by 1.7 s after the move ends that is
    // e^{−34} ≈ 2·10⁻¹⁵ of it, at the floor of f64 arithmetic on angles of
    // order 1.
    let w = Workdir::new();
    for arm in ["planar", "ur16e"] {
        let recording = run(&w, &committed(arm, "bs", "nominal"), arm);
        let during = rms_from(&recording, 0.0);
        let last_second = rms_from(&recording, 3.0);
        assert!(during < 1e-5, "{arm}: RMS over the run {during:e} rad");
        assert!(
            last_second < 1e-12,
            "{arm}: RMS over the last second {last_second:e} rad"
        );
    }
}

#[test]
fn under_model_mismatch_neuroadaptive_backstepping_beats_every_baseline() {
    // The motion starts at 0.2 s and ends at 1.7 s; the auxiliary models
    // learn from t = 0 (the mismatched arm starts off its reference). The
    // RMS is taken after the first half of the move, from 0.95 s, over
    // every joint (and, printed only, over the whole run).
    let w = Workdir::new();
    let mut table = String::from(
        "| arm | case | window | PD | computed torque | backstepping | neuroadaptive |\n\
         |---|---|---|---|---|---|---|\n",
    );
    for arm in ["planar", "ur16e"] {
        for case in ["nominal", "mismatch"] {
            let runs: Vec<Recording> = LAWS
                .iter()
                .map(|law| {
                    run(
                        &w,
                        &committed(arm, law, case),
                        &format!("{arm}_{law}_{case}"),
                    )
                })
                .collect();
            for (window, from_s) in [("from 0.95 s", 0.95), ("whole run", 0.0)] {
                let rms: Vec<String> = runs
                    .iter()
                    .map(|r| format!("{:.3e}", rms_from(r, from_s)))
                    .collect();
                table += &format!("| {arm} | {case} | {window} | {} |\n", rms.join(" | "));
            }
            if case == "mismatch" {
                let [pd, ct, bs, nn] = [0, 1, 2, 3].map(|i| rms_from(&runs[i], 0.95));
                assert!(
                    nn * 2.0 <= bs,
                    "{arm}: neuroadaptive {nn:e} vs backstepping {bs:e}\n{table}"
                );
                assert!(
                    nn < pd && nn < ct,
                    "{arm}: neuroadaptive {nn:e} vs PD {pd:e}, CT {ct:e}\n{table}"
                );
            }
        }
    }
    println!("RMS of q_d − q over every joint (rad):\n{table}");
}

#[test]
fn with_noisy_quantized_sensors_neuroadaptive_backstepping_still_beats_every_baseline() {
    // A 20-bit encoder with 1e-4 rad of noise on both angles and 0.01 rad/s
    // on both velocities: backstepping's gains and the adaptive law see
    // the noise through q̇, θ̇ and r. The ranking and the 2× margin must hold,
    // and the weights must not drift on the noise.
    let sensors = "[sensors.encoder]\ncounts_per_rev = 1048576\nnoise_std_rad = 1e-4\n\n\
                   [sensors.velocity]\nnoise_std_rad_per_s = 1e-2\n\n[reference]";
    let w = Workdir::new();
    let runs: Vec<Recording> = LAWS
        .iter()
        .map(|law| {
            let text = std::fs::read_to_string(committed("ur16e", law, "mismatch"))
                .unwrap()
                .replace("[reference]", sensors);
            let file = w.write(&format!("noisy_{law}.toml"), &text);
            run(&w, &file, &format!("noisy_{law}"))
        })
        .collect();
    let [pd, ct, bs, nn] = [0, 1, 2, 3].map(|i| rms_from(&runs[i], 0.95));
    assert!(
        nn * 2.0 <= bs,
        "neuroadaptive {nn:e} vs backstepping {bs:e}"
    );
    assert!(
        nn < pd && nn < ct,
        "neuroadaptive {nn:e} vs PD {pd:e}, CT {ct:e}"
    );
    let clean = run(&w, &committed("ur16e", "nn", "mismatch"), "clean_nn");
    for port in ["w1_norm", "w2_norm"] {
        let (noisy, quiet) = (max_internal(&runs[3], port), max_internal(&clean, port));
        assert!(
            noisy.is_finite() && noisy <= 1.5 * quiet,
            "{port}: {noisy} with noise, {quiet} without"
        );
    }
}

#[test]
fn the_internal_signals_show_the_virtual_control_the_estimates_and_the_weight_norms() {
    let w = Workdir::new();
    let recording = run(&w, &committed("planar", "nn", "mismatch"), "nn");
    let ports = recording.ports("/tick.internal").unwrap();
    for port in [
        "r", "u", "theta_a", "y_d", "zeta", "s", "f_nn", "h_nn", "w1_norm", "w2_norm", "phi_max",
    ] {
        assert!(
            ports.iter().any(|p| p == port),
            "no port {port} in {ports:?}"
        );
    }
    assert!(max_internal(&recording, "w1_norm") > 0.0);
    assert!(
        max_internal(&recording, "phi_max") > 0.5,
        "the motion leaves the units"
    );
}

#[test]
fn scenario_train_places_units_from_a_run_that_a_scenario_then_loads() {
    let w = Workdir::new();
    run(&w, &committed("planar", "bs", "nominal"), "recorded");
    let trained = w.scenario(&[
        "train",
        "recorded.mcap",
        "--out",
        "nets/planar.json",
        "--neurons",
        "16",
        "--width-scale",
        "1.5",
    ]);
    assert_exit(&trained, 0);
    let (out, _) = text(&trained);
    assert!(out.contains("k = 3 of 14") && out.contains("2^14"), "{out}");
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(w.path().join("nets/planar.json")).unwrap())
            .unwrap();
    assert_eq!(file["network"]["centres"].as_array().unwrap().len(), 16);
    assert_eq!(file["training"]["rank"], 3);
    // Never overwritten.
    assert_exit(
        &w.scenario(&["train", "recorded.mcap", "--out", "nets/planar.json"]),
        2,
    );

    // The mismatched scenario with the trained file instead of units placed
    // along the reference: the file is named relative to the scenario.
    let source = std::fs::read_to_string(committed("planar", "nn", "mismatch")).unwrap();
    let from_file = source.replace(
        "neurons = 16\nwidth_scale = 1.5",
        "file = \"../nets/planar.json\"",
    );
    assert_ne!(from_file, source);
    let scenario = w.write("scenarios/from_file.toml", &from_file);
    let trained_rms = rms_from(&run(&w, &scenario, "from_file"), 0.95);
    let bs = rms_from(&run(&w, &committed("planar", "bs", "mismatch"), "bs"), 0.95);
    assert!(
        trained_rms * 2.0 <= bs,
        "from the file {trained_rms:e} vs backstepping {bs:e}"
    );
}

#[test]
fn a_network_that_does_not_fit_the_arm_is_refused_where_it_is_named() {
    let w = Workdir::new();
    run(&w, &committed("planar", "bs", "nominal"), "planar");
    assert_exit(
        &w.scenario(&["train", "planar.mcap", "--out", "planar.json"]),
        0,
    );
    let source = std::fs::read_to_string(committed("ur16e", "nn", "mismatch")).unwrap();
    let ur = w.write(
        "ur.toml",
        &source.replace("neurons = 16\nwidth_scale = 1.5", "file = \"planar.json\""),
    );
    let output = w.scenario(&["run", &ur.display().to_string()]);
    assert_exit(&output, 2);
    let (_, err) = text(&output);
    assert!(
        err.contains("controller.network")
            && err.contains("takes 14 numbers")
            && err.contains("has 42"),
        "{err}"
    );
    let both = w.write(
        "both.toml",
        &source.replace("neurons = 16", "file = \"planar.json\"\nneurons = 16"),
    );
    let output = w.scenario(&["run", &both.display().to_string()]);
    assert_exit(&output, 2);
    let (_, err) = text(&output);
    assert!(err.contains("controller.network.neurons"), "{err}");
    // Units are placed along the reference only once it is valid.
    let short = w.write("short.toml", &source.replace("to = [0.8, -0.7,", "to = ["));
    let output = w.scenario(&["run", &short.display().to_string()]);
    assert_exit(&output, 2);
    let (_, err) = text(&output);
    assert!(
        err.contains("reference.to") && !err.contains("panicked"),
        "{err}"
    );
}

#[test]
fn a_model_error_that_makes_no_robot_is_refused_where_it_is_written() {
    let w = Workdir::new();
    let source = std::fs::read_to_string(committed("planar", "bs", "mismatch")).unwrap();
    let bad = w.write(
        "bad.toml",
        &source.replace("stiffness_scale = 0.8", "stiffness_scale = [0.8, 0.0]"),
    );
    let output = w.scenario(&["run", &bad.display().to_string()]);
    assert_exit(&output, 2);
    let (_, err) = text(&output);
    assert!(
        err.contains("model_error.stiffness_scale") && err.contains("> 0"),
        "{err}"
    );
    let adaptive = w.write(
        "adaptive.toml",
        &source.replace("[model_error]", "[controller.adaptation]\nkappa1 = 1.0\nkappa2 = 1.0\nf1 = 1.0\nf2 = 1.0\ngamma1 = 0.1\ngamma2 = 0.1\n\n[model_error]"),
    );
    let output = w.scenario(&["run", &adaptive.display().to_string()]);
    assert_exit(&output, 2);
    let (_, err) = text(&output);
    assert!(
        err.contains("controller.adaptation") && err.contains("neuroadaptive_backstepping only"),
        "{err}"
    );
}

/// `ctrl_planar_bs_nominal` with the tables `tables` appended, written
/// to `w` as `NAME.toml`.
fn with_tables(w: &Workdir, name: &str, tables: &str) -> PathBuf {
    let text = std::fs::read_to_string(committed("planar", "bs", "nominal")).unwrap();
    w.write(&format!("{name}.toml"), &format!("{text}\n{tables}\n"))
}

/// Errors of a robot's parameters, as `[model_error]` and `[model]` both
/// write them (no Coulomb friction: its steep smoothed law, compensated
/// from sampled rotor speeds, leaves an error of its own).
const CHANGES: &str = "stiffness_scale = 0.8\nlink_inertia_scale = 1.2\n\
                       rotor_inertia_scale = 1.2\nviscous_friction_nms_per_rad = 1.0\n";

#[test]
fn a_model_table_is_what_backstepping_inverts_whatever_the_plant_is() {
    let w = Workdir::new();
    let plant = format!("[model_error]\n{CHANGES}");
    let mismatched = run(&w, &with_tables(&w, "mismatched", &plant), "mismatched");
    // The preset named as the model is the plant's nominal model, which the
    // law inverts without a `[model]`: the same run, bit for bit.
    let named = format!("{plant}\n[model]\nrobot = \"planar_2link\"\n");
    let nominal = run(&w, &with_tables(&w, "nominal", &named), "nominal");
    let commands = |r: &Recording| r.vectors("/tick.command", "tau").unwrap().1;
    assert_eq!(commands(&mismatched), commands(&nominal));
    // A model with the plant's own errors is the exact model of that
    // plant: the error decays to nothing once the reference rests, as on
    // the nominal arm, where the mismatch leaves it standing.
    let exact = format!("{named}{CHANGES}");
    let exact = run(&w, &with_tables(&w, "exact", &exact), "exact");
    let (off, on) = (rms_from(&mismatched, 3.0), rms_from(&exact, 3.0));
    assert!(on < 1e-12, "RMS over the last second {on:e} rad");
    assert!(
        off > 1e-6,
        "RMS over the last second without the model {off:e} rad"
    );
}

/// `ctrl_planar_bs_nominal` with a `[model]` of `robot` and the `extra`
/// lines, written to `w` as `NAME.toml`.
fn with_model(w: &Workdir, name: &str, robot: &str, extra: &str) -> PathBuf {
    with_tables(w, name, &format!("[model]\nrobot = \"{robot}\"\n{extra}"))
}

#[test]
fn a_model_of_another_arm_or_with_a_setting_that_does_not_fit_is_refused_at_its_field() {
    let w = Workdir::new();
    for (robot, extra, field, message) in [
        ("ur16e", "", "model.robot", "the plant 2"),
        (
            "planar_2link",
            "stiffness_scale = [1.0, 1.0, 1.0]",
            "model.stiffness_scale",
            "3 values for 2 joint(s)",
        ),
        (
            "planar_2link",
            "payload_kg = -1.0",
            "model.payload_kg",
            "-1",
        ),
    ] {
        with_model(&w, "bad", robot, extra);
        let output = w.scenario(&["run", "bad.toml", "--out", "bad.mcap"]);
        assert_exit(&output, 2);
        let err = text(&output).1;
        assert!(err.starts_with("bad.toml:"), "{err}");
        assert!(
            err.contains(field) && err.contains(message),
            "{extra}: {err}"
        );
        assert!(!w.path().join("bad.mcap").exists());
    }
}
