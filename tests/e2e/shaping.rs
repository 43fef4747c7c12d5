//! Input shaping from the command line: `shaper` and `identify`.

use crate::{Workdir, assert_exit, json, text};

#[test]
fn zvd_for_the_seeds_payload_gives_its_time_scales() {
    let w = Workdir::new();
    let out = w.scenario(&[
        "shaper",
        "zvd",
        "--freq",
        "2.55",
        "--damping",
        "0.04",
        "--duration",
        "0.734",
        "--json",
    ]);
    assert_exit(&out, 0);
    let v = json(&out);
    let impulses = v["impulses"].as_array().unwrap();
    assert_eq!(impulses.len(), 3);
    let sum: f64 = impulses
        .iter()
        .map(|i| i["amplitude"].as_f64().unwrap())
        .sum();
    assert!((sum - 1.0).abs() < 1e-12);
    // One damped period of the 2.55 Hz, ζ = 0.04 mode.
    let period = 1.0 / (2.55 * (1.0f64 - 0.04 * 0.04).sqrt());
    assert!((v["delay_s"].as_f64().unwrap() - period).abs() < 1e-12);
    assert!((v["alpha"].as_f64().unwrap() - 0.4653).abs() < 5e-5, "{v}");
    assert!(
        (v["alpha_prime"].as_f64().unwrap() - 0.6516).abs() < 5e-5,
        "{v}"
    );
}

#[test]
fn si_and_ei_take_their_options() {
    let w = Workdir::new();
    let si = w.scenario(&[
        "shaper",
        "si",
        "--freq",
        "2.55",
        "--damping",
        "0.04",
        "--band",
        "2.3:2.8",
        "--vmax",
        "0.05",
        "--json",
    ]);
    assert_exit(&si, 0);
    let zvd = json(&w.scenario(&[
        "shaper",
        "zvd",
        "--freq",
        "2.55",
        "--damping",
        "0.04",
        "--json",
    ]));
    assert!(json(&si)["delay_s"].as_f64().unwrap() < zvd["delay_s"].as_f64().unwrap());
    assert_exit(
        &w.scenario(&[
            "shaper",
            "ei",
            "--freq",
            "2.55",
            "--damping",
            "0.04",
            "--vtol",
            "0.05",
        ]),
        0,
    );
    let bad = w.scenario(&[
        "shaper",
        "ei",
        "--freq",
        "2.55",
        "--damping",
        "0.04",
        "--vtol",
        "2",
    ]);
    assert_exit(&bad, 2);
    assert!(text(&bad).1.contains("vibration limit"));
    assert_exit(
        &w.scenario(&[
            "shaper",
            "si",
            "--freq",
            "2.55",
            "--damping",
            "0.04",
            "--band",
            "3:2",
        ]),
        2,
    );
}

#[test]
fn identify_finds_the_link_mode_of_a_recorded_run() {
    // The motor held by a very stiff PD: the link swings on the spring at
    // ω ≈ √(K_s / I) with K_s = K·Kp/(K + Kp) the spring in series with the loop.
    let scenario = r#"
name = "link_mode"
duration_s = 3.0
[timing]
step_s = 0.0001
plant_substeps = 2
[plant]
kind = "flexible_joint"
motor_inertia_kgm2 = 0.5
link_inertia_kgm2 = 2.0
stiffness_nm_per_rad = 2000.0
damping_nms_per_rad = 2.0
[controller]
kind = "pd"
kp = 1.0e6
kd = 1.0e3
[reference]
kind = "quintic"
from = [0.0]
to = [0.2]
duration_s = 0.1
"#;
    let w = Workdir::new();
    w.write("s.toml", scenario);
    assert_exit(&w.scenario(&["run", "s.toml", "--out", "run.mcap"]), 0);
    let out = w.scenario(&[
        "identify",
        "run.mcap",
        "--signal",
        "/tick.plant.spring_torque[0]",
        "--json",
    ]);
    assert_exit(&out, 0);
    let v = json(&out);
    let series = 2000.0 * 1e6 / (2000.0 + 1e6);
    let expected_hz = (series / 2.0f64).sqrt() / (2.0 * std::f64::consts::PI);
    let found = v["freq_hz"].as_f64().unwrap();
    assert!(
        (found / expected_hz - 1.0).abs() < 0.01,
        "{found} Hz vs {expected_hz} Hz: {v}"
    );
    // Light damping: the spring's D = 2 on the link's I = 2 against the
    // series stiffness gives ζ = D/(2√(K I)) ≈ 0.016.
    let zeta = v["damping"].as_f64().unwrap();
    let expected_zeta = 2.0 / (2.0 * (series * 2.0f64).sqrt());
    assert!(
        (zeta / expected_zeta - 1.0).abs() < 0.2,
        "ζ = {zeta}, D/(2√(K I)) = {expected_zeta}: {v}"
    );
    let missing = w.scenario(&["identify", "run.mcap", "--signal", "/tick.plant.nothing[0]"]);
    assert_exit(&missing, 2);
}

/// The metrics of the bundled `{prefix}_{unshaped, zvd_plain,
/// zvd_zero_time_delay, zvd_modified_zero_time_delay}` scenarios, each with
/// `peak_joint_acceleration`, the largest |q̈| of its recorded `/tick.reference`.
fn payload_runs(prefix: &str) -> [serde_json::Value; 4] {
    let w = Workdir::new();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    [
        "unshaped",
        "zvd_plain",
        "zvd_zero_time_delay",
        "zvd_modified_zero_time_delay",
    ]
    .map(|name| {
        let file = root.join(format!("{prefix}_{name}.toml"));
        let recording = format!("{name}.mcap");
        let out = w.scenario(&["run", file.to_str().unwrap(), "--json", "--out", &recording]);
        assert_exit(&out, 0);
        let references = crate::signals(&w.path().join(&recording), "/tick.reference");
        let peak = references
            .iter()
            .flat_map(|r| r["qdd"].iter().map(|x| x.abs()))
            .fold(0.0, f64::max);
        let mut metrics = json(&out)["metrics"].clone();
        metrics["peak_joint_acceleration"] = peak.into();
        metrics
    })
}

fn get(m: &serde_json::Value, k: &str) -> f64 {
    m[k].as_f64().unwrap_or_else(|| panic!("{k}: {m}"))
}

/// What every set of payload runs shows: each shaped move cuts the residual
/// vibration tenfold, and the zero-time-delay ones end on time.
fn assert_tenfold_and_on_time([unshaped, plain, ztd, mztd]: &[serde_json::Value; 4]) {
    let residual = get(unshaped, "residual_vibration");
    for (name, m) in [("ZVD", plain), ("ZTD", ztd), ("MZTD", mztd)] {
        assert!(
            get(m, "residual_vibration") < residual / 10.0,
            "{name}: {m}"
        );
    }
    assert!(get(ztd, "added_delay_s") <= 1e-9 && get(mztd, "added_delay_s") <= 1e-9);
}

#[test]
fn the_bundled_payload_scenarios_show_the_seeds_claims() {
    let runs = payload_runs("shaping_payload_mode");
    assert_tenfold_and_on_time(&runs);
    let [_, plain, ztd, mztd] = runs;
    // Plain shaping adds one damped period.
    assert!(
        (get(&plain, "added_delay_s") - 0.39247).abs() < 1e-4,
        "{plain}"
    );
    // The smoothness claim of ch. 4.
    assert!(get(&mztd, "peak_reference_jerk") < get(&ztd, "peak_reference_jerk"));
}

#[test]
fn on_the_rapier_arm_every_shaping_cuts_the_payloads_vibration_tenfold() {
    // The arm's own dynamics stand between the shaped path and the payload:
    // a flexible-joint UR16e under backstepping, the payload on a leaf
    // spring (one mode, identified on the arm as the seed did). All three
    // shaped moves still cut the residual vibration tenfold, the
    // zero-time-delay ones end on time, and the modified one accelerates
    // the joints less (α′ > α, seed eq. 4.11).
    let runs = payload_runs("rapier_ur16e_payload");
    assert_tenfold_and_on_time(&runs);
    let [_, _, ztd, mztd] = runs;
    assert!(
        get(&mztd, "peak_joint_acceleration") < get(&ztd, "peak_joint_acceleration"),
        "MZTD {mztd}\nZTD {ztd}"
    );
}

#[test]
fn the_payload_arm_is_at_rest_until_its_move_starts() {
    // The line starts where the tool is and the controller's model carries
    // the payload's mass, so the arm, its springs and the payload start in
    // equilibrium: nothing moves before the reference does (0.2 s). A
    // rounded start point, or a payload left out of the gravity model,
    // shakes the payload by 0.6 m/s² in that time.
    let w = Workdir::new();
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios/rapier_ur16e_payload_unshaped.toml");
    let out = w.scenario(&["run", file.to_str().unwrap(), "--out", "run.mcap"]);
    assert_exit(&out, 0);
    let recording = harness::record::Recording::open(&w.path().join("run.mcap")).unwrap();
    let (t_s, acceleration) = recording
        .vectors("/tick.plant", "payload_acceleration")
        .unwrap();
    let before: Vec<&Vec<f64>> = t_s
        .iter()
        .zip(&acceleration)
        .filter_map(|(&t, a)| (t < 0.2).then_some(a))
        .collect();
    assert!(before.len() >= 199);
    let worst = before
        .iter()
        .flat_map(|a| a.iter().map(|x| x.abs()))
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-6,
        "the payload shook by {worst} m/s² before the move"
    );
}

#[test]
fn identify_finds_two_modes_in_an_isotropic_payload_and_one_on_a_leaf_spring() {
    // The same UR16e move with the payload free along all three axes: its x
    // and z motions couple through the arm into two close modes, which
    // `--modes 2` separates; on the bundled leaf spring there is one.
    let bundled = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios/rapier_ur16e_payload_unshaped.toml");
    let leaf = std::fs::read_to_string(&bundled).unwrap();
    assert!(leaf.contains("flexible_axes = [\"y\"]"));
    let isotropic = leaf.replace(
        "flexible_axes = [\"y\"]",
        "flexible_axes = [\"x\", \"y\", \"z\"]",
    );
    let w = Workdir::new();
    let mut found = Vec::new();
    for (name, text) in [("leaf", leaf), ("isotropic", isotropic)] {
        w.write(&format!("{name}.toml"), &text);
        let out = w.scenario(&[
            "run",
            &format!("{name}.toml"),
            "--out",
            &format!("{name}.mcap"),
        ]);
        assert_exit(&out, 0);
        let out = w.scenario(&[
            "identify",
            &format!("{name}.mcap"),
            "--signal",
            "/tick.plant.payload_acceleration[0]",
            "--modes",
            "2",
            "--json",
        ]);
        assert_exit(&out, 0);
        found.push(json(&out));
    }
    let modes = |v: &serde_json::Value| -> Vec<(f64, f64)> {
        v["modes"]["found"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| {
                (
                    m["freq_hz"].as_f64().unwrap(),
                    m["amplitude"].as_f64().unwrap(),
                )
            })
            .collect()
    };
    let (leaf, isotropic) = (modes(&found[0]), modes(&found[1]));
    let payload_band = |m: &&(f64, f64)| (2.3..2.8).contains(&m.0);
    // The leaf spring: one payload mode, the largest, the one-mode fit's
    // (what else the fit finds is outside the band: a heavily damped
    // component near 5 Hz).
    let fit = found[0]["freq_hz"].as_f64().unwrap();
    assert!((leaf[0].0 / fit - 1.0).abs() < 0.005, "{leaf:?} vs {fit}");
    assert_eq!(leaf.iter().filter(payload_band).count(), 1, "{leaf:?}");
    // Isotropic: two payload modes of comparable size, a few percent apart.
    let two: Vec<&(f64, f64)> = isotropic.iter().filter(payload_band).collect();
    assert_eq!(two.len(), 2, "{isotropic:?}");
    assert!((two[0].0 / two[1].0 - 1.0).abs() > 0.02, "{isotropic:?}");
    assert!(two[1].1 > 0.2 * two[0].1, "{isotropic:?}");
}

#[test]
fn the_bundled_payload_shapers_are_designed_on_the_mode_identify_finds_in_the_unshaped_run() {
    let w = Workdir::new();
    let scenarios = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let unshaped = scenarios.join("rapier_ur16e_payload_unshaped.toml");
    let run = w.scenario(&["run", unshaped.to_str().unwrap(), "--out", "unshaped.mcap"]);
    assert_exit(&run, 0);
    let out = w.scenario(&[
        "identify",
        "unshaped.mcap",
        "--signal",
        "/tick.plant.payload_acceleration[0]",
        "--json",
    ]);
    assert_exit(&out, 0);
    let found = json(&out);
    let (hz, zeta) = (
        found["freq_hz"].as_f64().unwrap(),
        found["damping"].as_f64().unwrap(),
    );
    let shaped = ["plain", "zero_time_delay", "modified_zero_time_delay"];
    for method in shaped {
        let file = scenarios.join(format!("rapier_ur16e_payload_zvd_{method}.toml"));
        let (scenario, _) = harness::scenario::read(&file).unwrap();
        let shaper = scenario.reference.unwrap().shaper.unwrap();
        assert!(
            (shaper.freq_hz / hz - 1.0).abs() < 0.005,
            "{method}: designed for {} Hz, identified {hz} Hz",
            shaper.freq_hz
        );
        assert!(
            (shaper.damping / zeta - 1.0).abs() < 0.1,
            "{method}: designed for ζ = {}, identified {zeta}",
            shaper.damping
        );
    }
}
