//! FMUs as plants: settle's exported plants through fmpy and natively
//! against the plants themselves, a third-party (pythonfmu) FMU, and every
//! way an FMU can be bad or fail.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

use harness::record::Recording;

use crate::{Workdir, assert_exit, python_check, signals, text};

/// The project root.
fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A bundled scenario file.
fn bundled(name: &str) -> String {
    root()
        .join("scenarios")
        .join(format!("{name}.toml"))
        .display()
        .to_string()
}

/// The project's Python (the pinned venv, with fmpy and pythonfmu).
fn python() -> PathBuf {
    crate::project_python()
}

/// The `/tick.plant` group of a run at every tick, each port's values by name.
fn states(file: &Path) -> Vec<BTreeMap<String, Vec<f64>>> {
    signals(file, "/tick.plant")
}

/// Asserts that every port of the FMU run `fmu` (the FMU maps a subset of
/// the plant's ports; each must be in `native`) equals the native run
/// `native`'s bit for bit, tick by tick.
fn assert_bit_for_bit(native: &Path, fmu: &Path) {
    let (a, b) = (states(native), states(fmu));
    assert_eq!(a.len(), b.len(), "different numbers of ticks");
    assert!(!b[0].is_empty(), "the FMU run records no port");
    for (tick, (y, x)) in b.iter().zip(&a).enumerate() {
        for (port, ys) in y {
            let xs = x.get(port).unwrap_or_else(|| panic!("no port {port}"));
            let bits = |v: &[f64]| v.iter().map(|u| u.to_bits()).collect::<Vec<u64>>();
            assert_eq!(
                bits(xs),
                bits(ys),
                "{}: {port} at tick {tick}: {xs:?} natively, {ys:?} from the FMU",
                fmu.display()
            );
        }
    }
}

/// Runs `scenario` into `out` in `w`, expecting exit code `code`; returns stdout.
fn run(w: &Workdir, scenario: &str, out: &str, code: i32) -> String {
    let output = w.scenario(&["run", scenario, "--out", out, "--json"]);
    assert_exit(&output, code);
    text(&output).0
}

/// Runs the bundled scenario `plant` (a plant settle builds) and `fmpy`
/// and `native` (its plant exported as an FMU, on either backend), and
/// checks that the FMU runs follow the plant's trajectory bit for bit;
/// returns the plant run's recording.
fn assert_fmus_follow(w: &Workdir, plant: &str, fmpy: &str, native: &str) -> PathBuf {
    run(w, &bundled(plant), "plant.mcap", 0);
    run(w, &bundled(fmpy), "fmpy.mcap", 0);
    run(w, &bundled(native), "native.mcap", 0);
    let plant = w.path().join("plant.mcap");
    for fmu in ["fmpy.mcap", "native.mcap"] {
        assert_bit_for_bit(&plant, &w.path().join(fmu));
    }
    plant
}

#[test]
fn the_flexible_joint_its_fmu_through_fmpy_and_natively_give_the_same_trajectory() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    let plant = assert_fmus_follow(
        &w,
        "pd_step_flexible_joint",
        "fmu_flexible_joint_fmpy",
        "fmu_flexible_joint_native",
    );
    // Not trivially equal: the joint moved.
    let last = states(&plant).pop().unwrap();
    assert!(last["q"][0] > 0.9, "{last:?}");
}

#[test]
fn a_binary_copied_out_of_the_checkout_runs_an_fmu_through_fmpy() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    // The binary and the FMU library beside it, as a container image or
    // `cargo install` has them; the environment where SETTLE_VENV says.
    let w = Workdir::new();
    let bin = w.path().join("opt/settle/bin");
    std::fs::create_dir_all(&bin).unwrap();
    let built = Path::new(env!("CARGO_BIN_EXE_scenario"));
    let library = built.parent().unwrap().join("deps/libsettle_fmu.so");
    std::fs::copy(built, bin.join("scenario")).unwrap();
    std::fs::copy(&library, bin.join("libsettle_fmu.so")).unwrap();
    for name in ["fmu_flexible_joint_fmpy", "pd_step_flexible_joint"] {
        std::fs::copy(bundled(name), w.path().join(format!("{name}.toml"))).unwrap();
    }
    let venv = python().parent().unwrap().parent().unwrap().to_path_buf();
    let run = |out: &str, hide_checkout: bool| {
        let scenario = bin.join("scenario");
        let args = ["run", "fmu_flexible_joint_fmpy.toml", "--out", out];
        let mut command = if hide_checkout {
            // A mount namespace in which the checkout is an empty folder and
            // the environment is bound elsewhere: nothing of the build's
            // tree is left to find.
            let seen = w.path().join("venv");
            std::fs::create_dir_all(&seen).unwrap();
            let mut command = Command::new("unshare");
            command
                .args([
                    "-m",
                    "sh",
                    "-c",
                    r#"mount --bind "$1" "$2" && mount -t tmpfs none "$3" && shift 3 && exec "$@""#,
                    "sh",
                ])
                .arg(&venv)
                .arg(&seen)
                .arg(root())
                .arg(&scenario)
                .args(args)
                .env("SETTLE_VENV", &seen);
            command
        } else {
            let mut command = Command::new(&scenario);
            command.args(args).env("SETTLE_VENV", &venv);
            command
        };
        let output = command
            .current_dir(w.path())
            .env_remove("SETTLE_PYTHON")
            .output()
            .unwrap();
        assert_exit(&output, 0);
        let last = states(&w.path().join(out)).pop().unwrap();
        assert!(last["q"][0] > 0.9, "{last:?}");
    };
    run("run.mcap", false);
    let namespaces = Command::new("unshare").args(["-m", "true"]).status();
    if namespaces.is_ok_and(|s| s.success()) {
        run("hidden.mcap", true);
    } else {
        eprintln!("no mount namespace here (unshare -m): the checkout was not hidden");
    }
}

#[test]
fn an_fmu_unpacked_into_a_folder_whose_name_holds_a_percent_sign_reads_its_resources() {
    // The native backend unpacks into TMPDIR and gives the FMU its
    // resources as a file: URI; settle's FMU reads its plant from there.
    let w = Workdir::new();
    let tmp = w.path().join("per%cent dir");
    std::fs::create_dir_all(&tmp).unwrap();
    let output = w
        .command(&[
            "run",
            &bundled("fmu_flexible_joint_native"),
            "--out",
            "run.mcap",
        ])
        .env("TMPDIR", &tmp)
        .output()
        .unwrap();
    assert_exit(&output, 0);
    let last = states(&w.path().join("run.mcap")).pop().unwrap();
    assert!(last["q"][0] > 0.9, "{last:?}");
}

#[test]
fn the_rapier_arm_its_fmu_through_fmpy_and_natively_give_the_same_trajectory() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    let plant = assert_fmus_follow(
        &w,
        "rapier_ur16e_zero_g_joint_move",
        "fmu_rapier_ur16e_fmpy",
        "fmu_rapier_ur16e_native",
    );
    let last = states(&plant).pop().unwrap();
    assert!((last["q"][0] - 0.8).abs() < 0.05, "{last:?}");
}

#[test]
fn a_neuroadaptive_law_and_a_plan_on_the_arm_model_against_fmus_follow_the_native_plant() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    // The controller inverts, and the plan is made on, the `[model]` the
    // FMU scenarios name, which is the native plant's own nominal model:
    // the same law and the same plan on the same physics, bit for bit.
    let cases = [
        ("ctrl_ur16e_nn_nominal", "fmu_ur16e_nn", 0, 0.8),
        ("plan_wafer_case1", "fmu_wafer_plan", 1, 2.5312),
    ];
    for (plant, fmu, joint, goal) in cases {
        let w = Workdir::new();
        let (fmpy, native) = (format!("{fmu}_fmpy"), format!("{fmu}_native"));
        let plant = assert_fmus_follow(&w, plant, &fmpy, &native);
        let last = states(&plant).pop().unwrap();
        assert!((last["q"][joint] - goal).abs() < 1e-3, "{fmu}: {last:?}");
    }
}

/// The bundled FMU scenario `name` without its `[model]` table, its
/// exported plant named by absolute path, written to `w` as `bad.toml`;
/// the line of `field_text` in it.
fn without_model(w: &Workdir, name: &str, field_text: &str) -> usize {
    let text = std::fs::read_to_string(bundled(name)).unwrap();
    let plants = root().join("scenarios/plants").display().to_string();
    let start = text.find("\n[model]").unwrap() + 1;
    let end = start + text[start..].find("\n\n").unwrap() + 2;
    let bad =
        format!("{}{}", &text[..start], &text[end..]).replace("\"plants", &format!("\"{plants}"));
    w.write("bad.toml", &bad);
    bad[..bad.find(field_text).unwrap()].matches('\n').count() + 1
}

#[test]
fn a_model_based_controller_or_a_plan_against_an_fmu_without_a_model_is_refused_at_its_field() {
    for (name, field, field_text) in [
        (
            "fmu_ur16e_nn_native",
            "controller.kind",
            "kind = \"neuroadaptive",
        ),
        (
            "fmu_wafer_plan_native",
            "reference.kind",
            "kind = \"planned",
        ),
    ] {
        let w = Workdir::new();
        let line = without_model(&w, name, field_text);
        let output = w.scenario(&["run", "bad.toml", "--out", "run.mcap"]);
        assert_exit(&output, 2);
        let err = text(&output).1;
        assert!(err.starts_with(&format!("bad.toml:{line}:")), "{err}");
        assert!(err.contains(field), "{err}");
        assert!(err.contains("no model of its own"), "{err}");
        assert!(err.contains("[model]") && err.contains("robot = "), "{err}");
        assert!(!w.path().join("run.mcap").exists());
    }
}

/// Exports `scenario`'s plant to `out` in `w` with `scenario fmu export`.
fn export(w: &Workdir, scenario: &str, out: &str) -> PathBuf {
    assert_exit(&w.scenario(&["fmu", "export", scenario, "--out", out]), 0);
    w.path().join(out)
}

/// `tests/python/check_fmu.py`'s JSON: fmpy's validation, then
/// `simulate_fmu` with the constant inputs and parameters of `options`
/// (`--input NAME=VALUE`, `--start NAME=VALUE`).
fn fmpy_simulates(
    fmu: &Path,
    steps: u32,
    step_s: f64,
    options: &[&str],
    outputs: &str,
) -> serde_json::Value {
    let output = Command::new(python())
        .arg(root().join("tests/python/check_fmu.py"))
        .arg(fmu)
        .args(["--steps", &steps.to_string(), "--step", &step_s.to_string()])
        .args(options)
        .args(["--outputs", outputs])
        .output()
        .unwrap();
    let (out, err) = text(&output);
    assert_eq!(output.status.code(), Some(0), "{out}\n{err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"))
}

/// A JSON array of numbers.
fn numbers(array: &serde_json::Value) -> Vec<f64> {
    let array = array
        .as_array()
        .unwrap_or_else(|| panic!("not an array: {array}"));
    array.iter().map(|v| v.as_f64().unwrap()).collect()
}

/// The functions a co-simulation FMU exports, as the FMI 2.0 header that
/// fmpy ships declares them (`FMI2_Export fmi2…TYPE fmi2…;`): the common
/// ones and those for co-simulation, not those for model exchange.
fn co_simulation_functions() -> Vec<String> {
    let output = Command::new(python())
        .args([
            "-c",
            "import fmpy, os; print(os.path.dirname(fmpy.__file__))",
        ])
        .output()
        .unwrap();
    let fmpy = PathBuf::from(text(&output).0.trim());
    let header = std::fs::read_to_string(fmpy.join("c-code/fmi2Functions.h")).unwrap();
    // The declarations follow the macros; model exchange's lie between its
    // heading and co-simulation's.
    let declarations = &header[header.rfind("Common Functions").unwrap()..];
    let (common, rest) = declarations
        .split_once("Functions for FMI2 for Model Exchange")
        .unwrap();
    let (_, co_simulation) = rest
        .split_once("Functions for FMI2 for Co-Simulation")
        .unwrap();
    [common, co_simulation]
        .iter()
        .flat_map(|part| part.split("FMI2_Export").skip(1))
        .filter_map(|d| {
            let name = d.split_whitespace().nth(1)?.trim_end_matches(';');
            name.starts_with("fmi2").then(|| name.to_string())
        })
        .collect()
}

#[test]
fn an_exported_fmu_has_all_34_fmi2_functions_and_refuses_a_null_instance() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    let fmu = export(&w, &bundled("pd_step_flexible_joint"), "joint.fmu");
    let unpacked = harness::fmu::archive::unpack(&fmu).unwrap();
    let binary = unpacked.binary(&fmu).unwrap();
    // SAFETY: settle's own FMU binary; loading runs no code of its own.
    let library = unsafe { libloading::Library::new(&binary) }.unwrap();
    let names = co_simulation_functions();
    assert_eq!(names.len(), 34, "{names:?}");
    for name in &names {
        // SAFETY: only the symbol's presence is checked.
        let symbol = unsafe { library.get::<*const ()>(name.as_bytes()) };
        assert!(symbol.is_ok(), "{name} is missing");
    }
    let mut ours: Vec<&str> = harness::fmu::fmi2::FUNCTIONS.to_vec();
    ours.sort_unstable();
    let mut theirs: Vec<&str> = names.iter().map(String::as_str).collect();
    theirs.sort_unstable();
    assert_eq!(ours, theirs, "settle's list of the FMI 2.0 functions");
    // A call on no instance is an error, not a crash.
    type CancelStep = unsafe extern "C" fn(*mut std::ffi::c_void) -> std::ffi::c_int;
    // SAFETY: fmi2CancelStep's signature; a null instance is refused.
    let cancel = unsafe { library.get::<CancelStep>(b"fmi2CancelStep") }.unwrap();
    assert_eq!(
        unsafe { cancel(std::ptr::null_mut()) },
        harness::fmu::fmi2::FMI2_ERROR
    );
}

#[test]
fn fmpy_validates_and_simulates_the_exported_flexible_joint_as_the_physics_says() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    let fmu = export(&w, &bundled("pd_step_flexible_joint"), "joint.fmu");
    // τ = 1 N·m on the free joint (J = 0.5, I = 2 kg·m², K = 2000 N·m/rad):
    // the two inertias accelerate together, q(t) ≈ τ t² / (2 (J + I)), with
    // a transmission wobble of order τ I /(K (J + I)) ≈ 4e-4 rad.
    let result = fmpy_simulates(&fmu, 1000, 1e-3, &["--input", "tau[0]=1"], "q[0],theta[0]");
    let time = result["time"].as_array().unwrap();
    let q = result["q[0]"].as_array().unwrap();
    let (t, q) = (
        time.last().unwrap().as_f64().unwrap(),
        q.last().unwrap().as_f64().unwrap(),
    );
    assert!((t - 1.0).abs() < 1e-9, "t = {t}");
    let rigid = t * t / (2.0 * 2.5);
    assert!((q - rigid).abs() < 1e-3, "q(1 s) = {q}, rigid {rigid}");
}

/// The functions FMI 3.0 defines, as the header that fmpy ships declares
/// them (`FMI3_Export fmi3…TYPE fmi3…;`).
fn fmi3_functions() -> Vec<String> {
    let output = Command::new(python())
        .args([
            "-c",
            "import fmpy, os; print(os.path.dirname(fmpy.__file__))",
        ])
        .output()
        .unwrap();
    let fmpy = PathBuf::from(text(&output).0.trim());
    let header = std::fs::read_to_string(fmpy.join("c-code/fmi3Functions.h")).unwrap();
    header
        .split("FMI3_Export")
        .skip(1)
        .filter_map(|d| {
            let name = d.split_whitespace().nth(1)?.trim_end_matches(';');
            name.starts_with("fmi3").then(|| name.to_string())
        })
        .collect()
}

#[test]
fn a_plant_exported_as_fmi3_validates_simulates_and_runs_on_both_backends_as_the_native_plant() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    let scenario = bundled("pd_step_flexible_joint");
    let out = w.scenario(&[
        "fmu",
        "export",
        &scenario,
        "--out",
        "joint3.fmu",
        "--fmi-version",
        "3",
    ]);
    assert_exit(&out, 0);
    let fmi3 = w.path().join("joint3.fmu");
    let fmi2 = export(&w, &scenario, "joint2.fmu");
    // Every function of the standard is there (fmpy binds them all).
    let unpacked = harness::fmu::archive::unpack(&fmi3).unwrap();
    let binary = unpacked.binary(&fmi3).unwrap();
    assert!(binary.ends_with("binaries/x86_64-linux/settle_fmu.so"));
    // SAFETY: settle's own FMU binary; loading runs no code of its own.
    let library = unsafe { libloading::Library::new(&binary) }.unwrap();
    let names = fmi3_functions();
    assert!(names.len() > 70, "{names:?}");
    for name in &names {
        // SAFETY: only the symbol's presence is checked.
        let symbol = unsafe { library.get::<*const ()>(name.as_bytes()) };
        assert!(symbol.is_ok(), "{name} is missing");
    }
    // fmpy validates both exports and simulates them alike, to the bit:
    // one plant, one binary, two standards.
    let simulate = |fmu: &Path| {
        fmpy_simulates(
            fmu,
            1000,
            1e-3,
            &["--input", "tau[0]=1", "--start", "internal_steps=2"],
            "q[0],theta[0]",
        )
    };
    let (three, two) = (simulate(&fmi3), simulate(&fmi2));
    assert_eq!(three, two);
    let q = numbers(&three["q[0]"]);
    let rigid = 1.0 / (2.0 * 2.5);
    assert!((q[1000] - rigid).abs() < 1e-3, "q(1 s) = {}", q[1000]);
    // As the plant of the bundled PD scenario, on either backend: the
    // native plant's trajectory, bit for bit.
    run(&w, &scenario, "plant.mcap", 0);
    for backend in ["native", "fmpy"] {
        let text = std::fs::read_to_string(bundled("fmu_flexible_joint_native"))
            .unwrap()
            .replace(
                r#"export = "pd_step_flexible_joint.toml""#,
                &format!("file = {:?}", fmi3.display().to_string()),
            )
            .replace(r#"backend = "native""#, &format!("backend = {backend:?}"));
        w.write(&format!("{backend}.toml"), &text);
        run(
            &w,
            &format!("{backend}.toml"),
            &format!("{backend}.mcap"),
            0,
        );
        assert_bit_for_bit(
            &w.path().join("plant.mcap"),
            &w.path().join(format!("{backend}.mcap")),
        );
    }
}

#[test]
fn fmpy_validates_and_simulates_the_exported_rapier_arm() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    let fmu = export(
        &w,
        &root()
            .join("scenarios/plants/ur16e_zero_g.toml")
            .display()
            .to_string(),
        "arm.fmu",
    );
    // Gravity off, 20 N·m on the base joint for 0.1 s: fmpy's run of the
    // FMU is, step for step and bit for bit, settle's own rapier plant
    // stepped under that torque (the FMU takes one plant step per
    // fmi2DoStep; fmpy steps from k·h to (k + 1)·h, so by their rounded
    // difference).
    let (steps, h, torque) = (400, 2.5e-4, 20.0);
    let result = fmpy_simulates(
        &fmu,
        steps,
        h,
        &["--input", &format!("tau[0]={torque}")],
        "q[0],q[1]",
    );
    let path = root().join("scenarios/plants/ur16e_zero_g.toml");
    let spec =
        harness::scenario::parse_plant(&path, &std::fs::read_to_string(&path).unwrap()).unwrap();
    let mut plant = harness::build::model_plant(&spec, None).unwrap();
    let layout = plant.outputs().clone();
    let mut y = layout.zeros();
    let u = [torque, 0.0, 0.0, 0.0, 0.0, 0.0];
    let column = |name: &str| -> Vec<f64> {
        let values = result[name].as_array().unwrap();
        values.iter().map(|v| v.as_f64().unwrap()).collect()
    };
    let (q0, q1) = (column("q[0]"), column("q[1]"));
    assert_eq!(q0.len(), steps as usize + 1);
    for k in 0..=steps as usize {
        plant.output(&mut y);
        let q = models::port::Signals::new(&layout, &y).get("q").to_vec();
        assert_eq!(
            (q[0].to_bits(), q[1].to_bits()),
            (q0[k].to_bits(), q1[k].to_bits()),
            "step {k}: {q:?}"
        );
        let k = k as f64;
        plant.step(&u, (k + 1.0) * h - k * h).unwrap();
    }
    // Not trivially equal: the base turned.
    assert!(q0[steps as usize].abs() > 1e-3, "{}", q0[steps as usize]);
}

/// `SpringDamper.fmu`, built by pythonfmu from `tests/fmu/spring_damper.py`.
fn spring_damper(w: &Workdir) -> PathBuf {
    let output = Command::new(python())
        .arg(root().join("tests/python/build_test_fmus.py"))
        .arg(w.path().join("fmus"))
        .output()
        .unwrap();
    let (out, err) = text(&output);
    assert_eq!(output.status.code(), Some(0), "{out}\n{err}");
    PathBuf::from(out.lines().next().expect("the FMU's path"))
}

/// A PD law on the pythonfmu mass–spring–damper (m = 1 kg, k = 100 N/m,
/// c = 2 N·s/m), the mass's position standing in for both angles.
fn spring_scenario(fmu: &Path, backend: &str, duration_s: f64, extra: &str) -> String {
    format!(
        r#"
name = "spring"
duration_s = {duration_s}

[timing]
step_s = 0.001

[plant]
kind = "fmu"
file = "{}"
backend = "{backend}"
{extra}
inputs = {{ tau = ["force"] }}
outputs = {{ q = ["x"], theta = ["x"], thetad = ["v"] }}
start = {{ mass_kg = 1.0, stiffness_n_per_m = 100.0, damping_ns_per_m = 2.0 }}

[controller]
kind = "pd"
kp = 300.0
kd = 20.0

[reference]
kind = "step"
from = [0.0]
to = [0.1]
start_s = 0.0

[score]
signal = "/tick.plant.q[0]"
"#,
        fmu.display()
    )
}

#[test]
fn a_pythonfmu_fmu_runs_through_fmpy_and_settles_where_the_physics_says() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    let fmu = spring_damper(&w);
    w.write("spring.toml", &spring_scenario(&fmu, "fmpy", 3.0, ""));
    run(&w, "spring.toml", "run.mcap", 0);
    // PD force kp (r − x) − kd v against the spring k x: at rest,
    // x = kp r / (kp + k) = 0.075 m.
    let x = states(&w.path().join("run.mcap")).pop().unwrap()["q"][0];
    assert!((x - 0.075).abs() < 1e-4, "x = {x}");
}

#[test]
fn the_fmpy_worker_keeps_to_its_protocol_when_misused_and_when_the_fmu_fails() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    // The harness side of the protocol played by a Python driver, so that
    // each frame the harness never sends is tried too.
    let w = Workdir::new();
    let fmu = spring_damper(&w);
    let output = Command::new(python())
        .arg(root().join("tests/python/check_fmpy_worker.py"))
        .arg(&fmu)
        .output()
        .unwrap();
    let (out, err) = text(&output);
    let report: serde_json::Value =
        serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}\n{err}"));
    let checks = report["checks"].as_object().unwrap();
    assert!(checks.len() >= 6, "{report:#}");
    for (name, result) in checks {
        assert_eq!(result, "ok", "{name}: {report:#}");
    }
    assert_eq!(output.status.code(), Some(0), "{report:#}\n{err}");
}

/// `SpringDamperC.fmu`, a third-party-style FMU in C (`bench/c_fmu/`),
/// compiled with gcc against fmpy's FMI headers.
fn spring_damper_c(w: &Workdir) -> PathBuf {
    c_fmu(w, "SpringDamperC")
}

/// The C FMU `name` of `bench/build_c_fmu.py`, built into `w`.
fn c_fmu(w: &Workdir, name: &str) -> PathBuf {
    let output = Command::new(python())
        .arg(root().join("bench/build_c_fmu.py"))
        .arg(w.path().join("c"))
        .args(["--fmu", name])
        .output()
        .unwrap();
    let (out, err) = text(&output);
    assert_eq!(output.status.code(), Some(0), "{out}\n{err}");
    PathBuf::from(out.lines().next().expect("the FMU's path"))
}

#[test]
fn a_c_fmu_gives_the_same_run_on_both_backends_and_settles_where_the_physics_says() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    let fmu = spring_damper_c(&w);
    for backend in ["native", "fmpy"] {
        w.write(
            &format!("{backend}.toml"),
            &spring_scenario(&fmu, backend, 3.0, ""),
        );
        run(
            &w,
            &format!("{backend}.toml"),
            &format!("{backend}.mcap"),
            0,
        );
    }
    let (native, fmpy) = (w.path().join("native.mcap"), w.path().join("fmpy.mcap"));
    assert_bit_for_bit(&native, &fmpy);
    let x = states(&native).pop().unwrap()["q"][0];
    assert!((x - 0.075).abs() < 1e-4, "x = {x}");
}

/// The C FMU's PD scenario on `backend` with its parameters `start`
/// (`name = value, …`) added, written to `w` as `BACKEND.toml`.
fn c_spring_with(w: &Workdir, fmu: &Path, backend: &str, start: &str) -> String {
    let file = format!("{backend}.toml");
    let scenario = spring_scenario(fmu, backend, 1.0, "").replace(
        "damping_ns_per_m = 2.0 }",
        &format!("damping_ns_per_m = 2.0, {start} }}"),
    );
    w.write(&file, &scenario);
    file
}

#[test]
fn an_fmu_that_ends_the_simulation_ends_its_run_there_completed_on_both_backends() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    // The FMU ends the simulation at 0.5 s of the 1 s run (fmi2Discard,
    // fmi2Terminated true, fmi2LastSuccessfulTime 0.5): the run is
    // completed there, every tick up to it recorded and scored.
    let w = Workdir::new();
    let fmu = spring_damper_c(&w);
    for backend in ["native", "fmpy"] {
        let file = c_spring_with(&w, &fmu, backend, "end_time_s = 0.5");
        let out = run(&w, &file, &format!("{backend}.mcap"), 0);
        let report: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
        assert_eq!(report["outcome"], "completed", "{report:#}");
        assert!(report["failure"].is_null(), "{report:#}");
        let ended = &report["ended_by_plant"];
        assert_eq!(ended["t_s"], 0.5, "{report:#}");
        let reason = ended["reason"].as_str().unwrap();
        assert!(
            reason.contains("fmi2Terminated") && reason.contains("t = 0.5 s"),
            "{reason}"
        );
        let rms = &report["metrics"]["tracking_error_rms"];
        assert!(rms.as_f64().is_some_and(|v| v > 0.0), "{report:#}");
        let recording = w.path().join(format!("{backend}.mcap"));
        let check = python_check(&recording, false);
        let outcome = &check["metadata"]["outcome"];
        assert_eq!(outcome["status"], "completed", "{check:#}");
        assert_eq!(outcome["t_s"], "0.5", "{check:#}");
        let (times, _) = Recording::open(&recording)
            .unwrap()
            .vectors("/tick.plant", "q")
            .unwrap();
        assert_eq!(times.len(), 501, "ticks 0 to 0.5 s");
        assert_eq!(times.last(), Some(&0.5));
    }
    assert_bit_for_bit(&w.path().join("native.mcap"), &w.path().join("fmpy.mcap"));
    // fmpy's own simulate_fmu ends the same FMU at the same time.
    let result = fmpy_simulates(&fmu, 1000, 1e-3, &["--start", "end_time_s=0.5"], "x");
    let times = result["time"].as_array().unwrap();
    assert_eq!(times.len(), 501);
    assert_eq!(times.last().unwrap().as_f64(), Some(0.5));
}

#[test]
fn a_discarded_step_without_termination_fails_the_run_saying_so_on_both_backends() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    let fmu = spring_damper_c(&w);
    for backend in ["native", "fmpy"] {
        let start = "end_time_s = 0.5, ends_simulation = false";
        let file = c_spring_with(&w, &fmu, backend, start);
        let report = fails_readably(
            &w,
            &file,
            &[
                "fmi2DoStep at t = 0.499",
                "returned fmi2Discard without terminating",
            ],
        );
        assert_eq!(report["failure"]["t_s"], 0.5, "{report:#}");
        std::fs::remove_file(w.path().join("run.mcap")).unwrap();
    }
}

/// The C FMU run open loop on `backend` for 3 s: no controller, no
/// inputs, no reference, released from x0 = 0.1 m.
fn free_response(fmu: &Path, backend: &str) -> String {
    format!(
        r#"
name = "free"
duration_s = 3.0

[plant]
kind = "fmu"
file = "{}"
backend = "{backend}"
outputs = {{ x = ["x"], v = ["v"] }}
start = {{ x0_m = 0.1 }}

[controller]
kind = "none"

[score]
signal = "/tick.plant.x[0]"
"#,
        fmu.display()
    )
}

#[test]
fn an_fmu_without_inputs_runs_open_loop_and_swings_as_the_physics_says() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    // m ẍ + c ẋ + k x = 0, m = 1 kg, c = 2 N·s/m, k = 100 N/m, x(0) = 0.1 m:
    // x(t) = 0.1 e^{−t} (cos ω_d t + sin(ω_d t)/ω_d), ω_d = √99 rad/s; its
    // first trough, at π/ω_d, is −0.1 e^{−π/ω_d}. Scored against its own
    // final value (there is no reference), the peak deviation from the
    // start is 0.1 (1 + e^{−π/ω_d}).
    let w = Workdir::new();
    let fmu = spring_damper_c(&w);
    let omega_d = 99f64.sqrt();
    let trough_s = std::f64::consts::PI / omega_d;
    for backend in ["native", "fmpy"] {
        w.write(&format!("{backend}.toml"), &free_response(&fmu, backend));
        let out = run(
            &w,
            &format!("{backend}.toml"),
            &format!("{backend}.mcap"),
            0,
        );
        let report: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
        let metrics = &report["metrics"];
        let peak = metrics["peak"].as_f64().unwrap();
        let expected = 0.1 * (1.0 + (-trough_s).exp());
        assert!(
            (peak - expected).abs() < 1e-4,
            "peak {peak}, analytic {expected}"
        );
        let peak_time = metrics["peak_time_s"].as_f64().unwrap();
        assert!(
            (peak_time - trough_s).abs() <= 1e-3,
            "{peak_time} s, analytic {trough_s} s"
        );
        assert!(
            metrics["peak_effort"].is_null(),
            "no command, no effort: {metrics}"
        );
    }
    assert_bit_for_bit(&w.path().join("native.mcap"), &w.path().join("fmpy.mcap"));
    // fmpy's simulate_fmu of the same FMU, released from the same point.
    let result = fmpy_simulates(&fmu, 3000, 1e-3, &["--start", "x0_m=0.1"], "x");
    let theirs = numbers(&result["x"]);
    let ours: Vec<f64> = states(&w.path().join("native.mcap"))
        .iter()
        .map(|s| s["x"][0])
        .collect();
    assert_eq!(ours.len(), theirs.len());
    let worst = ours
        .iter()
        .zip(&theirs)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-12,
        "largest difference from simulate_fmu {worst:e} m"
    );
}

#[test]
fn integer_and_boolean_outputs_are_ports_like_real_ones_on_both_backends() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    // The free response x ∝ e^{−t} cos(ω_d t − φ), tan φ = 1/ω_d, crosses
    // zero at t_k = (π/2 + kπ + φ)/ω_d: 9 times in 3 s (t_8 = 2.87 s, t_9 =
    // 3.19 s). The FMU's Integer `crossings` counts the sign changes of x,
    // its Boolean `moving_right` is v > 0: each, recorded, must say so of
    // the recorded x and v at every tick.
    let w = Workdir::new();
    let fmu = spring_damper_c(&w);
    let omega_d = 99f64.sqrt();
    let zero = |k: f64| {
        (std::f64::consts::FRAC_PI_2 + k * std::f64::consts::PI + (1.0 / omega_d).atan()) / omega_d
    };
    assert!(zero(8.0) < 3.0 && zero(9.0) > 3.0);
    let typed = r#"outputs = { x = ["x"], v = ["v"], crossings = ["crossings"], moving_right = ["moving_right"] }"#;
    for backend in ["native", "fmpy"] {
        let scenario = free_response(&fmu, backend)
            .replace(r#"outputs = { x = ["x"], v = ["v"] }"#, typed)
            .replace("/tick.plant.x[0]", "/tick.plant.crossings[0]");
        w.write(&format!("{backend}.toml"), &scenario);
        let out = run(
            &w,
            &format!("{backend}.toml"),
            &format!("{backend}.mcap"),
            0,
        );
        let report: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
        // Scored as any signal: it ends at 9 crossings, its peak from 0.
        assert_eq!(report["metrics"]["peak"], 9.0, "{report:#}");
        let ticks = states(&w.path().join(format!("{backend}.mcap")));
        assert_eq!(ticks.len(), 3001);
        let mut changes = 0.0;
        for (j, tick) in ticks.iter().enumerate() {
            if j > 0 && (ticks[j - 1]["x"][0] > 0.0) != (tick["x"][0] > 0.0) {
                changes += 1.0;
            }
            assert_eq!(tick["crossings"][0], changes, "tick {j}: {tick:?}");
            let moving_right = f64::from(u8::from(tick["v"][0] > 0.0));
            assert_eq!(tick["moving_right"][0], moving_right, "tick {j}: {tick:?}");
        }
        assert_eq!(changes, 9.0);
    }
    assert_bit_for_bit(&w.path().join("native.mcap"), &w.path().join("fmpy.mcap"));
}

/// The FMI 3.0 C FMU SpringDamper3 released at rest from x0 = 0.1 m on
/// `backend`, open loop, with a variable of each of its types mapped and
/// the parameters of `start` (`name = value, …`).
fn spring_damper3_free(fmu: &Path, backend: &str, start: &str) -> String {
    let typed = r#"outputs = { x = ["x"], v = ["v"], state = ["state"], crossings = ["crossings"], steps = ["steps"], moving_right = ["moving_right"], sign = ["sign"] }
events = ["direction"]"#;
    free_response(fmu, backend)
        .replace(r#"outputs = { x = ["x"], v = ["v"] }"#, typed)
        .replace(
            "start = { x0_m = 0.1 }",
            &format!("start = {{ x0_m = 0.1, {start} }}"),
        )
}

#[test]
fn an_fmi3_fmu_runs_on_both_backends_with_every_type_mapped_and_ends_itself_as_fmpy_says() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    // SpringDamper3 takes `substeps` Euler steps per communication step
    // and ends the simulation itself at `end_time_s` (terminateSimulation).
    // Every typed output must say at each tick what the recorded x and v
    // say: the Float32 array `state` is (x, v) rounded to f32, the UInt16
    // `crossings` counts the sign changes of x, the Int64 `steps` the
    // steps, the Boolean `moving_right` is v > 0, the Enumeration `sign` the
    // sign of v; the String `direction` starts with the String parameter
    // `label`. The Int8 `substeps` and the String `label` are set from
    // `start`.
    use foxglove::Decode;
    let w = Workdir::new();
    let fmu = c_fmu(&w, "SpringDamper3");
    let start = r#"damping_ns_per_m = 2.0, substeps = 2, label = "m1", end_time_s = 2.5005"#;
    for backend in ["native", "fmpy"] {
        w.write(
            &format!("{backend}.toml"),
            &spring_damper3_free(&fmu, backend, start),
        );
        let file = w.path().join(format!("{backend}.mcap"));
        let out = run(
            &w,
            &format!("{backend}.toml"),
            &format!("{backend}.mcap"),
            0,
        );
        let report: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
        assert_eq!(report["outcome"], "completed", "{report:#}");
        let ended = &report["ended_by_plant"];
        // It ends inside the step after the tick at 2.5 s, the run's last.
        assert_eq!(ended["t_s"], 2.5, "{report:#}");
        let reason = ended["reason"].as_str().unwrap();
        assert!(
            reason.contains("terminateSimulation") && reason.contains("t = 2.5005 s"),
            "{reason}"
        );
        let ticks = states(&file);
        assert_eq!(ticks.len(), 2501, "ticks 0 to 2.5 s");
        let mut changes = 0.0;
        for (j, tick) in ticks.iter().enumerate() {
            let (x, v) = (tick["x"][0], tick["v"][0]);
            if j > 0 && (ticks[j - 1]["x"][0] < 0.0) != (x < 0.0) {
                changes += 1.0;
            }
            let rounded = [f64::from(x as f32), f64::from(v as f32)];
            assert_eq!(tick["state"], rounded, "tick {j}: {tick:?}");
            assert_eq!(tick["crossings"][0], changes, "tick {j}: {tick:?}");
            assert_eq!(tick["steps"][0], j as f64, "tick {j}: {tick:?}");
            assert_eq!(tick["moving_right"][0], f64::from(u8::from(v > 0.0)));
            assert_eq!(tick["sign"][0], v.signum() * f64::from(u8::from(v != 0.0)));
        }
        // The free response x ∝ e^{−t} cos(ω_d t − φ), tan φ = 1/ω_d,
        // crosses zero at t_k = (π/2 + kπ + φ)/ω_d: 8 times by 2.5 s.
        let omega_d = 99f64.sqrt();
        let zero = |k: f64| {
            (std::f64::consts::FRAC_PI_2 + k * std::f64::consts::PI + (1.0 / omega_d).atan())
                / omega_d
        };
        assert!(zero(7.0) < 2.5 && zero(8.0) > 2.5);
        assert_eq!(changes, 8.0);
        let said: Vec<String> = crate::payloads(&file)["/events"]
            .iter()
            .map(|(_, data)| foxglove::messages::Log::decode(&data[..]).unwrap().message)
            .filter(|message| message.starts_with("plant: "))
            .collect();
        assert_eq!(said[0], r#"plant: direction = "m1 at rest""#, "{said:?}");
        assert_eq!(said[1], r#"plant: direction = "m1 left""#, "{said:?}");
    }
    assert_bit_for_bit(&w.path().join("native.mcap"), &w.path().join("fmpy.mcap"));
    // fmpy's simulate_fmu of the same FMU gives the same x at every step,
    // and one sample more, at the end of the step that ended it.
    let result = fmpy_simulates(
        &fmu,
        3000,
        1e-3,
        &[
            "--start",
            "x0_m=0.1",
            "--start",
            "damping_ns_per_m=2",
            "--start",
            "substeps=2",
            "--start",
            "end_time_s=2.5005",
        ],
        "x",
    );
    let theirs = numbers(&result["x"]);
    let ours: Vec<f64> = states(&w.path().join("native.mcap"))
        .iter()
        .map(|s| s["x"][0])
        .collect();
    assert_eq!(theirs.len(), 2502);
    // simulate_fmu steps by the differences of the times k·h it computes,
    // which are h only to within rounding, and the FMU's Euler steps take
    // them as given: its x agrees to rounding, not to the bit.
    let worst = ours
        .iter()
        .zip(&theirs)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-12,
        "largest difference from simulate_fmu {worst:e} m"
    );
    assert_eq!(result["time"].as_array().unwrap().last().unwrap(), 2.501);
}

#[test]
fn an_fmi3_array_input_and_output_go_whole_through_both_backends() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    // SpringDamper3 adds its Float64 array input `force_parts` (2 values)
    // to `force`: the parts 0.25 and 0.75 N must drive it as a force of
    // 1 N does, to the bit, and read back as the array they were set to.
    use harness::fmu::description::VariableType;
    use harness::fmu::{Group, Outputs, Setup};
    use harness::scenario::FmuBackend;
    let w = Workdir::new();
    let fmu = c_fmu(&w, "SpringDamper3");
    let md = harness::fmu::archive::read_description(&fmu).unwrap();
    let vr = |name: &str| md.variable(name).unwrap().value_reference;
    let setup = |input: &str, values: usize| Setup {
        fmu: fmu.clone(),
        instance: "settle".into(),
        start_time_s: 0.0,
        values: Vec::new(),
        inputs: vec![vr(input)],
        input_values: values,
        outputs: Outputs {
            numbers: vec![Group {
                kind: VariableType::Float64,
                value_references: vec![vr("x"), vr("v"), vr("force_parts")],
                values: 4,
            }],
            string: Vec::new(),
        },
    };
    let python = python();
    let timeout = std::time::Duration::from_secs(30);
    for backend in [FmuBackend::Native, FmuBackend::Fmpy] {
        let start = |input: &str, values: usize| {
            harness::fmu::start(backend, &setup(input, values), Some(&python), timeout)
                .unwrap()
                .0
        };
        let (mut parts, mut whole) = (start("force_parts", 2), start("force", 1));
        let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
        for k in 0..2000 {
            let t = f64::from(k) * 1e-3;
            parts.step(t, 1e-3, &[0.25, 0.75], &mut a).unwrap();
            whole.step(t, 1e-3, &[1.0], &mut b).unwrap();
            assert_eq!(a[..2], b[..2], "{backend:?}, step {k}");
            assert_eq!(a[2..], [0.25, 0.75], "{backend:?}, step {k}");
        }
        // About the static deflection F/k = 0.01 m, the oscillation decayed
        // to 0.01 e^{−c t/2m} = 0.0037 m by t = 2 s (c = 1 N·s/m, m = 1 kg).
        assert!((a[0] - 0.01).abs() < 0.0037, "{backend:?}: x = {}", a[0]);
    }
}

/// The analytic bouncing ball dropped from `h0` at rest (g, restitution
/// e), as the C FMU models it: a bounce slower than [`REST_SPEED`] leaves
/// it resting on the floor. The bounce times in `[0, until]`, the speed
/// after each, and the height at `t`.
struct Bounces {
    g: f64,
    times: Vec<f64>,
    speeds: Vec<f64>,
    h0: f64,
}

/// The C FMU's resting speed (m/s).
const REST_SPEED: f64 = 1e-6;

impl Bounces {
    fn new(h0: f64, g: f64, e: f64, until: f64) -> Self {
        let first = (2.0 * h0 / g).sqrt();
        let (mut times, mut speeds) = (vec![first], vec![e * g * first]);
        loop {
            let speed = *speeds.last().unwrap();
            let next = times.last().unwrap() + 2.0 * speed / g;
            if speed < REST_SPEED || next > until {
                break Bounces {
                    g,
                    times,
                    speeds,
                    h0,
                };
            }
            times.push(next);
            speeds.push(e * speed);
        }
    }

    fn height(&self, t: f64) -> f64 {
        match self.times.iter().rposition(|&tb| tb <= t) {
            None => self.h0 - 0.5 * self.g * t * t,
            Some(k) if self.speeds[k] < REST_SPEED => 0.0,
            Some(k) => {
                let s = t - self.times[k];
                self.speeds[k] * s - 0.5 * self.g * s * s
            }
        }
    }
}

#[test]
fn a_model_exchange_fmu_is_integrated_on_both_backends_with_its_bounces_where_the_physics_puts_them()
 {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    // Dropped from 1 m (g = 9.81 m/s², e = 0.8), the ball bounces at
    // t₁ = √(2/g) = 0.4515 s and then every 2 e^k v₁/g: 6 times in 3 s.
    // Between bounces RK4 is exact for its parabolas, and each crossing is
    // located within 10⁻¹² s: every recorded height equals the analytic one
    // within 10⁻⁹ m, every bounce is counted at the tick that ends its step.
    let w = Workdir::new();
    let fmu = c_fmu(&w, "BouncingBallME");
    let scenario = |backend: &str| {
        format!(
            r#"
name = "ball"
duration_s = 3.0

[plant]
kind = "fmu"
file = "{}"
backend = "{backend}"
outputs = {{ h = ["h"], v = ["v"], bounces = ["bounces"] }}

[controller]
kind = "none"

[score]
signal = "/tick.plant.h[0]"
"#,
            fmu.display()
        )
    };
    let analytic = Bounces::new(1.0, 9.81, 0.8, 3.0);
    assert_eq!(analytic.times.len(), 6);
    for backend in ["native", "fmpy"] {
        w.write(&format!("{backend}.toml"), &scenario(backend));
        let out = run(
            &w,
            &format!("{backend}.toml"),
            &format!("{backend}.mcap"),
            0,
        );
        let report: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
        assert_eq!(report["outcome"], "completed", "{report:#}");
        let ticks = states(&w.path().join(format!("{backend}.mcap")));
        assert_eq!(ticks.len(), 3001);
        let mut worst = 0.0f64;
        for (j, tick) in ticks.iter().enumerate() {
            let t = j as f64 * 1e-3;
            worst = worst.max((tick["h"][0] - analytic.height(t)).abs());
            let bounced = analytic.times.iter().filter(|&&tb| tb <= t).count() as f64;
            assert_eq!(
                tick["bounces"][0], bounced,
                "{backend}, t = {t} s: {tick:?}"
            );
        }
        assert!(worst < 1e-9, "{backend}: largest height error {worst:e} m");
        // A time event at 1.2 s where the model asks to terminate: the run
        // ends there, completed, after its 2 bounces.
        w.write(
            "stop.toml",
            &scenario(backend).replace("outputs = {", "start = { stop_time_s = 1.2 }\noutputs = {"),
        );
        let stop = format!("{backend}-stop.mcap");
        let out = run(&w, "stop.toml", &stop, 0);
        let report: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
        assert_eq!(report["outcome"], "completed", "{report:#}");
        let ended = &report["ended_by_plant"];
        assert_eq!(ended["t_s"], 1.2, "{report:#}");
        let reason = ended["reason"].as_str().unwrap();
        assert!(reason.contains("terminateSimulation"), "{report:#}");
        let stopped = states(&w.path().join(&stop));
        assert_eq!(stopped.len(), 1201);
        assert_eq!(stopped.last().unwrap()["bounces"][0], 2.0);
        // With `ends_at_rest`, the step after the bounce that leaves the
        // ball slower than 10⁻⁶ m/s (the 69th, at 4.0637 s, the bounces
        // piling up towards t₁(1 + 2e/(1 − e))) ends the simulation from
        // fmi2CompletedIntegratorStep: at the tick that ends that step.
        let rest = Bounces::new(1.0, 9.81, 0.8, 5.0);
        let k = rest.speeds.iter().position(|&u| u < REST_SPEED).unwrap();
        assert_eq!(k + 1, 69);
        let rest_tick_s = (rest.times[k] * 1e3).ceil() / 1e3;
        w.write(
            "rest.toml",
            &scenario(backend)
                .replace("duration_s = 3.0", "duration_s = 5.0")
                .replace(
                    "outputs = {",
                    "start = { ends_at_rest = true }\noutputs = {",
                ),
        );
        let rested = format!("{backend}-rest.mcap");
        let out = run(&w, "rest.toml", &rested, 0);
        let report: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
        let ended = &report["ended_by_plant"];
        assert_eq!(ended["t_s"], rest_tick_s, "{report:#}");
        assert!(
            ended["reason"]
                .as_str()
                .unwrap()
                .contains("terminateSimulation"),
            "{report:#}"
        );
        let ticks = states(&w.path().join(&rested));
        assert_eq!(ticks.last().unwrap()["bounces"][0], 69.0);
        assert_eq!(ticks.last().unwrap()["v"][0], 0.0);
    }
    assert_bit_for_bit(
        &w.path().join("native-rest.mcap"),
        &w.path().join("fmpy-rest.mcap"),
    );
    // The fmpy worker integrates as the native backend does, operation
    // for operation.
    assert_bit_for_bit(&w.path().join("native.mcap"), &w.path().join("fmpy.mcap"));
    // fmpy's simulate_fmu (CVode to a relative tolerance of 10⁻¹⁰, its own
    // event location) finds the same bounces, each within 10⁻⁸ s.
    let options = ["--relative-tolerance", "1e-10"];
    let theirs = fmpy_simulates(&fmu, 3000, 1e-3, &options, "bounces");
    let (times, counts) = (numbers(&theirs["time"]), numbers(&theirs["bounces"]));
    let fmpy_bounces: Vec<f64> = (1..counts.len())
        .filter(|&k| counts[k] > counts[k - 1])
        .map(|k| times[k])
        .collect();
    assert_eq!(fmpy_bounces.len(), analytic.times.len(), "{fmpy_bounces:?}");
    for (exact, fmpy) in analytic.times.iter().zip(&fmpy_bounces) {
        assert!((exact - fmpy).abs() < 1e-8, "{exact} s, fmpy {fmpy} s");
    }
}

#[test]
fn a_step_event_that_a_completed_integrator_step_asks_for_is_handled_on_both_backends() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    // With `step_event_period_s` = 0.25, the ball's completed steps ask for
    // a step event at 0.25, 0.5, 0.75 and 1 s, none of them a bounce's tick
    // (t₁ = 0.4515 s, t₂ = 1.174 s): each event iteration counts one in
    // `step_events`, which at every tick must be the multiples of 0.25 s
    // reached, and it changes nothing else: the heights are the run's
    // without step events, bit for bit.
    let w = Workdir::new();
    let fmu = c_fmu(&w, "BouncingBallME");
    let scenario = |backend: &str, start: &str| {
        format!(
            r#"
name = "ball"
duration_s = 1.1

[plant]
kind = "fmu"
file = "{}"
backend = "{backend}"
outputs = {{ h = ["h"], v = ["v"], step_events = ["step_events"] }}
start = {{ {start} }}

[controller]
kind = "none"

[score]
signal = "/tick.plant.h[0]"
"#,
            fmu.display()
        )
    };
    let mut runs = Vec::new();
    for backend in ["native", "fmpy"] {
        for (name, start) in [
            ("plain", "h0_m = 1.0"),
            ("stepped", "step_event_period_s = 0.25"),
        ] {
            let file = format!("{backend}-{name}");
            w.write(&format!("{file}.toml"), &scenario(backend, start));
            run(&w, &format!("{file}.toml"), &format!("{file}.mcap"), 0);
        }
        let plain = states(&w.path().join(format!("{backend}-plain.mcap")));
        let stepped = states(&w.path().join(format!("{backend}-stepped.mcap")));
        assert_eq!(stepped.len(), 1101);
        for (j, (a, b)) in plain.iter().zip(&stepped).enumerate() {
            let t = j as f64 * 1e-3;
            let reached = ((t + 1e-9) / 0.25).floor();
            assert_eq!(b["step_events"][0], reached, "{backend}, t = {t} s");
            assert_eq!(a["step_events"][0], 0.0);
            assert_eq!((a["h"][0], a["v"][0]), (b["h"][0], b["v"][0]), "t = {t} s");
        }
        runs.push(w.path().join(format!("{backend}-stepped.mcap")));
    }
    assert_bit_for_bit(&runs[0], &runs[1]);
}

#[test]
fn a_string_output_is_logged_on_events_whenever_it_changes_on_both_backends() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    // The C FMU's String `direction` names the sign of v. Released at rest
    // from x = 0.1 m, the mass is "at rest" at t = 0, moves left, and turns
    // where v = 0, at t = kπ/ω_d (π/ω_d = 0.316 s): 9 turns in 3 s. The log
    // must hold one entry at each tick where the recorded v changes sign,
    // and no other from the plant.
    use foxglove::Decode;
    let w = Workdir::new();
    let fmu = spring_damper_c(&w);
    let mut logs = Vec::new();
    for backend in ["native", "fmpy"] {
        let scenario = free_response(&fmu, backend).replace(
            r#"outputs = { x = ["x"], v = ["v"] }"#,
            "outputs = { x = [\"x\"], v = [\"v\"] }\nevents = [\"direction\"]",
        );
        w.write(&format!("{backend}.toml"), &scenario);
        let file = w.path().join(format!("{backend}.mcap"));
        run(
            &w,
            &format!("{backend}.toml"),
            &format!("{backend}.mcap"),
            0,
        );
        let said: Vec<(u64, String)> = crate::payloads(&file)["/events"]
            .iter()
            .map(|(t_ns, data)| {
                let log = foxglove::messages::Log::decode(&data[..]).unwrap();
                (*t_ns, log.message)
            })
            .filter(|(_, message)| message.starts_with("plant: "))
            .collect();
        let word = |v: f64| match v {
            v if v > 0.0 => "right",
            v if v < 0.0 => "left",
            _ => "at rest",
        };
        let ticks = states(&file);
        let expected: Vec<(u64, String)> = (0..ticks.len())
            .filter(|&j| j == 0 || word(ticks[j - 1]["v"][0]) != word(ticks[j]["v"][0]))
            .map(|j| {
                let now = word(ticks[j]["v"][0]);
                (j as u64 * 1_000_000, format!("plant: direction = {now:?}"))
            })
            .collect();
        assert_eq!(said, expected, "{backend}");
        assert_eq!(said.len(), 2 + 9, "at rest, left, then 9 turns: {said:?}");
        logs.push(said);
    }
    assert_eq!(logs[0], logs[1], "the backends log alike");
}

#[test]
fn a_string_output_is_no_port_and_a_real_one_no_event() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    let fmu = spring_damper_c(&w);
    let free = free_response(&fmu, "native");
    let cases = [
        (
            free.replace(r#"v = ["v"] }"#, r#"v = ["v"], d = ["direction"] }"#),
            "plant.outputs.d",
            "\"direction\" is a String output",
        ),
        (
            free.replace(r#"v = ["v"] }"#, "v = [\"v\"] }\nevents = [\"x\"]"),
            "plant.events[0]",
            "\"x\" is a Real output",
        ),
    ];
    for (scenario, at, says) in cases {
        w.write("bad.toml", &scenario);
        let out = w.scenario(&["run", "bad.toml", "--out", "bad.mcap"]);
        assert_exit(&out, 2);
        let (_, err) = text(&out);
        assert!(err.contains(at) && err.contains(says), "{err}");
    }
}

#[test]
fn inputs_that_do_not_match_what_the_controller_commands_are_refused_at_plant_inputs() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    let fmu = spring_damper_c(&w);
    let open_loop = free_response(&fmu, "native");
    let cases = [
        // An open loop with an input mapped: nothing would drive it.
        (
            open_loop.replace("outputs = {", "inputs = { tau = [\"force\"] }\noutputs = {"),
            "the controller commands none",
        ),
        // PD on an FMU whose inputs are not mapped: nothing would take its torque.
        (
            spring_scenario(&fmu, "native", 1.0, "")
                .replace("inputs = { tau = [\"force\"] }\n", ""),
            "no inputs, and the controller commands one torque per joint",
        ),
    ];
    for (scenario, message) in cases {
        w.write("bad.toml", &scenario);
        let output = w.scenario(&["run", "bad.toml", "--out", "bad.mcap"]);
        assert_exit(&output, 2);
        let err = text(&output).1;
        assert!(
            err.contains("plant.inputs") && err.contains(message),
            "{err}"
        );
        assert!(!w.path().join("bad.mcap").exists());
    }
}

#[test]
fn only_an_open_loop_runs_without_a_reference() {
    let w = Workdir::new();
    let text_of = std::fs::read_to_string(bundled("pd_step_flexible_joint")).unwrap();
    let start = text_of.find("[reference]").unwrap();
    let end = start + text_of[start..].find("\n\n").unwrap() + 2;
    w.write(
        "bad.toml",
        &format!("{}{}", &text_of[..start], &text_of[end..]),
    );
    let output = w.scenario(&["run", "bad.toml", "--out", "bad.mcap"]);
    assert_exit(&output, 2);
    let err = text(&output).1;
    assert!(
        err.contains("missing table `[reference]`") && err.contains("kind = \"none\""),
        "{err}"
    );
}

#[test]
fn a_run_instantiates_its_fmu_once_on_either_backend() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    let fmu = spring_damper_c(&w);
    for backend in ["native", "fmpy"] {
        let count = w.path().join(format!("{backend}.instantiations"));
        w.write(
            &format!("{backend}.toml"),
            &spring_scenario(&fmu, backend, 0.1, ""),
        );
        let toml = format!("{backend}.toml");
        let out = format!("{backend}.mcap");
        let output = w
            .command(&["run", &toml, "--out", &out])
            .env("SPRING_DAMPER_INSTANTIATIONS", &count)
            .output()
            .unwrap();
        assert_exit(&output, 0);
        let lines = std::fs::read_to_string(&count).unwrap();
        assert_eq!(lines.lines().count(), 1, "{backend}: {lines:?}");
    }
}

#[test]
fn the_native_backend_shows_an_fmus_formatted_log_when_it_refuses_to_start() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    let fmu = spring_damper_c(&w);
    let scenario =
        spring_scenario(&fmu, "native", 1.0, "").replace("mass_kg = 1.0", "mass_kg = 0.0");
    w.write("c.toml", &scenario);
    // The printf arguments are formatted (`%g` of 0), not left as `%g`.
    fails_readably(
        &w,
        "c.toml",
        &[
            "fmi2ExitInitializationMode",
            "mass_kg = 0: must be positive",
        ],
    );
}

#[test]
fn the_native_backend_refuses_a_pythonfmu_fmu_and_says_to_use_fmpy() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    let fmu = spring_damper(&w);
    w.write("spring.toml", &spring_scenario(&fmu, "native", 1.0, ""));
    let output = w.scenario(&["run", "spring.toml", "--out", "run.mcap"]);
    assert_exit(&output, 2);
    let err = text(&output).1;
    assert!(
        err.contains("plant.backend") && err.contains("PythonFMU") && err.contains("fmpy"),
        "{err}"
    );
}

#[test]
fn a_mapping_that_names_an_absent_variable_is_refused_with_close_matches() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    let fmu = spring_damper(&w);
    let scenario =
        spring_scenario(&fmu, "fmpy", 1.0, "").replace(r#"thetad = ["v"]"#, r#"thetad = ["vv"]"#);
    w.write("spring.toml", &scenario);
    let output = w.scenario(&["run", "spring.toml", "--out", "run.mcap"]);
    assert_exit(&output, 2);
    let err = text(&output).1;
    assert!(err.contains("spring.toml:"), "{err}");
    assert!(err.contains("plant.outputs.thetad"), "{err}");
    assert!(
        err.contains(r#"no variable "vv""#) && err.contains(r#""v""#),
        "{err}"
    );
    assert!(!w.path().join("run.mcap").exists());
}

/// Runs `scenario` expecting a failed run whose reason contains every one
/// of `reason`, and checks the recording with the independent reader.
fn fails_readably(w: &Workdir, scenario: &str, reason: &[&str]) -> serde_json::Value {
    let out = run(w, scenario, "run.mcap", 1);
    let report: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
    assert_eq!(report["outcome"], "failed", "{report:#}");
    let why = report["failure"]["reason"].as_str().unwrap();
    for part in reason {
        assert!(why.contains(part), "reason {why:?} lacks {part:?}");
    }
    let check = python_check(&w.path().join("run.mcap"), false);
    assert_eq!(
        check["metadata"]["outcome"]["status"], "failed",
        "{check:#}"
    );
    report
}

/// Asserts that the run of `report` (a `scenario run --json` object,
/// recorded to `file`) failed before its first sample: at t = 0, no
/// sample recorded, and every score undefined (`null`, never a 0 that
/// looks perfect).
fn assert_failed_before_any_sample(report: &serde_json::Value, file: &Path) {
    assert_eq!(report["failure"]["t_s"], 0.0, "{report:#}");
    let metrics = report["metrics"].as_object().unwrap();
    assert!(
        !metrics.is_empty() && metrics.values().all(|v| v.is_null()),
        "{report:#}"
    );
    let check = python_check(file, false);
    assert!(check["topics"].get("/tick").is_none(), "{check:#}");
}

#[test]
fn an_fmu_error_status_fails_the_run_at_its_time_on_both_backends() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    // RK4 on a joint this stiff (ω·h ≈ 400) blows up within a few steps:
    // settle's own FMU then returns fmi2Error from fmi2DoStep.
    let w = Workdir::new();
    let stiff = std::fs::read_to_string(bundled("pd_step_flexible_joint"))
        .unwrap()
        .replace(
            "stiffness_nm_per_rad = 2000.0",
            "stiffness_nm_per_rad = 1e12",
        );
    // The master's divergence check would stop the run first.
    let limits = "[limits]\nmax_abs_output = 1.7e308\n\n[timing]";
    w.write("stiff.toml", &stiff);
    for backend in ["native", "fmpy"] {
        let fmu_scenario = std::fs::read_to_string(bundled("fmu_flexible_joint_native"))
            .unwrap()
            .replace("pd_step_flexible_joint.toml", "stiff.toml")
            .replace(
                r#"backend = "native""#,
                &format!(r#"backend = "{backend}""#),
            )
            .replace("[timing]", limits);
        w.write("fmu.toml", &fmu_scenario);
        let report = fails_readably(&w, "fmu.toml", &["fmi2DoStep", "fmi2Error", "not finite"]);
        // The step reference, and with it the torque, starts at 0.1 s.
        let t = report["failure"]["t_s"].as_f64().unwrap();
        assert!(t > 0.1 && t < 0.2, "{report:#}");
        std::fs::remove_file(w.path().join("run.mcap")).unwrap();
    }
}

#[test]
fn a_fatal_python_exception_in_the_fmu_fails_the_run() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    let fmu = spring_damper(&w);
    let scenario = spring_scenario(&fmu, "fmpy", 1.0, "").replace(
        "damping_ns_per_m = 2.0",
        "damping_ns_per_m = 2.0, fail_at_s = 0.5",
    );
    w.write("spring.toml", &scenario);
    let report = fails_readably(&w, "spring.toml", &["fmi2DoStep", "fmi2Fatal"]);
    let t = report["failure"]["t_s"].as_f64().unwrap();
    assert!((t - 0.5).abs() < 2e-3, "failed at {t}");
}

#[test]
fn a_worker_killed_mid_run_fails_that_run_and_the_next_scenario_still_runs() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    let fmu = spring_damper(&w);
    let crash = spring_scenario(&fmu, "fmpy", 1.0, "")
        .replace(
            "damping_ns_per_m = 2.0",
            "damping_ns_per_m = 2.0, crash_at_s = 0.3",
        )
        .replace(r#"name = "spring""#, r#"name = "crash""#);
    w.write("crash.toml", &crash);
    w.write("fine.toml", &spring_scenario(&fmu, "fmpy", 0.5, ""));
    let output = w.scenario(&["run", "crash.toml", "fine.toml", "--runs-dir", "runs"]);
    assert_exit(&output, 1);
    let (out, err) = text(&output);
    assert!(
        err.contains("worker died") && err.contains("signal: 9"),
        "{out}\n{err}"
    );
    assert!(out.contains("crash") && out.contains("FAILED"), "{out}");
    assert!(out.contains("spring") && out.contains("completed"), "{out}");
    let mut recordings: Vec<_> = std::fs::read_dir(w.path().join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    recordings.sort();
    assert_eq!(recordings.len(), 2, "{recordings:?}");
    for file in recordings {
        python_check(&file, false);
    }
}

#[test]
fn a_step_that_hangs_past_the_timeout_fails_the_run() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    let fmu = spring_damper(&w);
    let scenario = spring_scenario(&fmu, "fmpy", 1.0, "step_timeout_s = 1.0").replace(
        "damping_ns_per_m = 2.0",
        "damping_ns_per_m = 2.0, hang_at_s = 0.2",
    );
    w.write("spring.toml", &scenario);
    let started = std::time::Instant::now();
    fails_readably(&w, "spring.toml", &["did not answer within 1 s"]);
    assert!(started.elapsed().as_secs() < 30);
}

/// Writes a zip of `entries` at `path`.
fn zip(path: &Path, entries: &[(&str, &[u8])]) {
    let mut zip = zip::ZipWriter::new(std::fs::File::create(path).unwrap());
    for (name, bytes) in entries {
        zip.start_file(*name, zip::write::SimpleFileOptions::default())
            .unwrap();
        zip.write_all(bytes).unwrap();
    }
    zip.finish().unwrap();
}

/// settle's exported joint FMU, its entries rewritten by `edit`.
fn doctored(w: &Workdir, edit: impl Fn(&str, Vec<u8>) -> Vec<(String, Vec<u8>)>) -> PathBuf {
    let good = export(w, &bundled("pd_step_flexible_joint"), "good.fmu");
    let mut archive = zip::ZipArchive::new(std::fs::File::open(&good).unwrap()).unwrap();
    let mut entries = Vec::new();
    for i in 0..archive.len() {
        let mut file = archive.by_index(i).unwrap();
        let name = file.name().unwrap().to_string();
        let mut bytes = Vec::new();
        std::io::Read::read_to_end(&mut file, &mut bytes).unwrap();
        entries.extend(edit(&name, bytes));
    }
    let path = w.path().join("bad.fmu");
    let borrowed: Vec<(&str, &[u8])> = entries
        .iter()
        .map(|(n, b)| (n.as_str(), b.as_slice()))
        .collect();
    zip(&path, &borrowed);
    path
}

/// The FMU joint scenario on the FMU file `fmu`, by `backend`.
fn joint_on(fmu: &Path, backend: &str) -> String {
    std::fs::read_to_string(bundled("fmu_flexible_joint_native"))
        .unwrap()
        .replace(
            r#"export = "pd_step_flexible_joint.toml""#,
            &format!(r#"file = "{}""#, fmu.display()),
        )
        .replace(
            r#"backend = "native""#,
            &format!(r#"backend = "{backend}""#),
        )
}

#[test]
fn an_archive_with_paths_that_leave_its_folder_fails_the_run_before_anything_is_written() {
    if crate::skip(crate::Needs::Python) {
        return;
    }
    let w = Workdir::new();
    let bad = doctored(&w, |name, bytes| {
        let mut out = vec![(name.to_string(), bytes)];
        if name == "resources/plant.toml" {
            out.push(("../../escaped.txt".to_string(), b"zip-slip".to_vec()));
        }
        out
    });
    // Each backend's unpacking folder is made in TMPDIR: the native one
    // unpacks into TMPDIR/settle-fmu-*/, so the entry would land in the
    // work folder; fmpy's worker in TMPDIR/settle-fmpy-worker-*/tmp*/, so
    // in TMPDIR itself.
    let tmp = w.path().join("tmp");
    std::fs::create_dir_all(&tmp).unwrap();
    for backend in ["native", "fmpy"] {
        w.write("bad.toml", &joint_on(&bad, backend));
        let output = w
            .command(&["run", "bad.toml", "--out", "run.mcap", "--json"])
            .env("TMPDIR", &tmp)
            .output()
            .unwrap();
        assert_exit(&output, 1);
        let report = crate::json(&output);
        let why = report["failure"]["reason"].as_str().unwrap();
        assert!(
            why.contains("\"../../escaped.txt\"") && why.contains("outside"),
            "{backend}: {why}"
        );
        assert_failed_before_any_sample(&report, &w.path().join("run.mcap"));
        std::fs::remove_file(w.path().join("run.mcap")).unwrap();
        for landing in [w.path().join("escaped.txt"), tmp.join("escaped.txt")] {
            assert!(
                !landing.exists(),
                "{backend}: {} was written",
                landing.display()
            );
        }
    }
}

#[test]
fn an_fmu_without_a_binary_for_this_platform_is_refused_at_load_naming_what_it_has() {
    let w = Workdir::new();
    let bad = doctored(&w, |name, bytes| {
        let name = name.replace(
            "binaries/linux64/settle_fmu.so",
            "binaries/win64/settle_fmu.dll",
        );
        vec![(name, bytes)]
    });
    for backend in ["native", "fmpy"] {
        w.write("bad.toml", &joint_on(&bad, backend));
        for command in ["check", "run"] {
            let output = w.scenario(&[command, "bad.toml"]);
            assert_exit(&output, 2);
            let (_, err) = text(&output);
            assert!(
                err.contains("bad.toml:")
                    && err.contains("plant.file")
                    && err.contains("binaries/linux64/settle_fmu.so is missing")
                    && err.contains("the FMU has binaries for: win64"),
                "{backend}, {command}: {err}"
            );
        }
        assert!(!w.path().join("logs").exists(), "nothing was recorded");
    }
}

#[test]
fn exporting_a_plant_that_is_itself_an_fmu_is_refused() {
    let w = Workdir::new();
    let output = w.scenario(&[
        "fmu",
        "export",
        &bundled("fmu_flexible_joint_native"),
        "--out",
        "x.fmu",
    ]);
    assert_exit(&output, 2);
    assert!(text(&output).1.contains("an FMU already"));
    assert!(!w.path().join("x.fmu").exists());
}
