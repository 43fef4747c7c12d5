//! End-to-end tests of the `scenario` binary and the whole chain: one
//! integration binary, each test in its own temporary folder, input files
//! written in memory.

mod bad_scenarios;
mod cli;
mod control;
mod failures;
mod fmu;
mod gate;
mod mutations;
mod planning;
mod recording;
mod report;
mod shaping;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A scenario every test starts from: one flexible joint under PD, with
/// noise, quantization, delay and saturation so that every part of the
/// master shows in the recording.
pub const BASE: &str = r#"
name = "e2e"
description = "end-to-end test scenario"
duration_s = 1.0
seed = 3

[timing]
step_s = 0.001
plant_substeps = 2
controller_period_s = 0.002
computation_delay = true

[plant]
kind = "flexible_joint"
motor_inertia_kgm2 = 0.5
link_inertia_kgm2 = 2.0
stiffness_nm_per_rad = 2000.0
damping_nms_per_rad = 1.0
gravity_load_nm = 10.0

[controller]
kind = "pd"
kp = 300.0
kd = 50.0
gravity_compensation = true

[reference]
kind = "s_curve"
from = [0.0]
to = [1.0]
start_s = 0.1
duration_s = 0.5

[sensors.encoder]
counts_per_rev = 4096
noise_std_rad = 1e-4
delay_steps = 1

[sensors.velocity]
noise_std_rad_per_s = 0.01

[actuators]
torque_limit_nm = 40.0
torque_rate_limit_nm_per_s = 4000.0

[score]
signal = "/tick.plant.q[0]"
settling_band = 0.02

[gate]
settling_time_after_end_s = { abs = 0.005, rel = 0.02 }
"#;

/// A temporary folder to run in, removed at the end of the test.
pub struct Workdir {
    dir: tempfile::TempDir,
}

impl Default for Workdir {
    fn default() -> Self {
        Workdir {
            dir: tempfile::tempdir().expect("temporary folder"),
        }
    }
}

impl Workdir {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn path(&self) -> &Path {
        self.dir.path()
    }

    /// Writes `text` to `name` in the folder and returns its path.
    pub fn write(&self, name: &str, text: &str) -> PathBuf {
        let path = self.dir.path().join(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).unwrap();
        }
        std::fs::write(&path, text).unwrap();
        path
    }

    /// `scenario ARGS…` run in the folder.
    pub fn scenario(&self, args: &[&str]) -> Output {
        self.command(args).output().expect("running scenario")
    }

    /// The command `scenario ARGS…` in the folder, not yet run.
    pub fn command(&self, args: &[&str]) -> Command {
        let mut command = Command::new(env!("CARGO_BIN_EXE_scenario"));
        command.args(args).current_dir(self.dir.path());
        command
    }
}

/// The text a command wrote to stdout and stderr.
pub fn text(output: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&output.stdout).into_owned(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

/// Exit code, with the output shown when it is not `expected`.
pub fn assert_exit(output: &Output, expected: i32) {
    let (out, err) = text(output);
    assert_eq!(
        output.status.code(),
        Some(expected),
        "stdout:\n{out}\nstderr:\n{err}"
    );
}

/// The checker's report on `file` by the independent Python `mcap` reader,
/// which must find nothing wrong.
pub fn python_check(file: &Path, truncated: bool) -> serde_json::Value {
    let (report, status) = python_report(file, truncated);
    assert!(
        report["errors"].as_array().is_some_and(|e| e.is_empty()),
        "{report:#}"
    );
    assert_eq!(status, Some(0), "{report:#}");
    report
}

/// The independent checker's report on `file` and its exit status.
pub fn python_report(file: &Path, truncated: bool) -> (serde_json::Value, Option<i32>) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut command = Command::new(project_python());
    command
        .arg(root.join("tests/python/check_mcap.py"))
        .arg(file);
    if truncated {
        command.arg("--truncated");
    }
    let output = command.output().expect("running check_mcap.py");
    let (out, err) = text(&output);
    let report: serde_json::Value = serde_json::from_str(&out)
        .unwrap_or_else(|e| panic!("check_mcap.py printed no JSON ({e}):\n{out}\n{err}"));
    (report, output.status.code())
}

/// The reports of the Node checker (`tests/node/check_mcap.mjs`: @mcap/core's
/// indexed reader and protobufjs) on `files`, one per file, and its exit
/// status. Its packages are installed from the lockfile first, unless they
/// are already.
pub fn node_check(files: &[PathBuf]) -> (Vec<serde_json::Value>, Option<i32>) {
    assert!(
        !offline(),
        "this test needs Node.js: begin it with `if skip(Needs::Node) {{ return; }}`"
    );
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/node");
    install_node_packages(&dir);
    let output = Command::new("node")
        .arg(dir.join("check_mcap.mjs"))
        .args(files)
        .output()
        .expect("running node (the Node check needs Node.js: apt-get install nodejs npm)");
    let (out, err) = text(&output);
    let reports = out
        .lines()
        .map(|line| {
            serde_json::from_str(line)
                .unwrap_or_else(|e| panic!("check_mcap.mjs printed no JSON ({e}):\n{out}\n{err}"))
        })
        .collect();
    (reports, output.status.code())
}

/// `npm ci` in `dir`, if its installed packages are missing or older than
/// its lockfile.
fn install_node_packages(dir: &Path) {
    static INSTALL: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _one_at_a_time = INSTALL.lock().unwrap_or_else(|e| e.into_inner());
    let modified = |p: PathBuf| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    let installed = modified(dir.join("node_modules/.package-lock.json"));
    if installed.is_some() && installed >= modified(dir.join("package-lock.json")) {
        return;
    }
    let output = Command::new("npm")
        .args(["ci", "--no-audit", "--no-fund"])
        .current_dir(dir)
        .output()
        .expect("running npm (the Node check needs Node.js and npm: apt-get install nodejs npm)");
    let (out, err) = text(&output);
    assert!(
        output.status.success(),
        "npm ci in {}:\n{out}\n{err}",
        dir.display()
    );
}

/// What a test may need besides cargo and the repository, which a machine
/// without network may lack: the Python environment (built from PyPI, with
/// fmpy, pythonfmu and the independent readers; gcc comes with it for the C
/// test FMU) or Node.js with the npm packages of `tests/node`.
#[derive(Debug, Clone, Copy)]
pub enum Needs {
    /// The project's Python environment.
    Python,
    /// Node.js and the packages of `tests/node`.
    Node,
}

/// How many tests [`skip`] has skipped.
static SKIPPED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// Whether `SETTLE_OFFLINE=1` asks to skip the tests that need [`Needs`].
fn offline() -> bool {
    std::env::var("SETTLE_OFFLINE").is_ok_and(|v| v == "1")
}

/// Whether to skip the calling test, which needs `needs`: only when
/// `SETTLE_OFFLINE=1`, and then it says so, and the tests end with one line
/// counting the skipped. Otherwise never: a tool that is missing fails the
/// test with what to install.
pub fn skip(needs: Needs) -> bool {
    if !offline() {
        return false;
    }
    if SKIPPED.fetch_add(1, std::sync::atomic::Ordering::Relaxed) == 0 {
        // SAFETY: registers a function that only writes to standard error.
        unsafe { libc::atexit(report_skipped) };
    }
    eprintln!("skipped (SETTLE_OFFLINE=1): this test needs {needs:?}");
    true
}

/// The line the tests end with when [`skip`] skipped some.
extern "C" fn report_skipped() {
    use std::io::Write;
    let n = SKIPPED.load(std::sync::atomic::Ordering::Relaxed);
    let _ = writeln!(
        std::io::stderr(),
        "SETTLE_OFFLINE=1: {n} tests that need the Python environment or Node.js were skipped"
    );
}

/// The project's Python environment (built on first use); refused under
/// `SETTLE_OFFLINE=1`, where the test should have been skipped.
pub fn project_python() -> PathBuf {
    assert!(
        !offline(),
        "this test needs the Python environment: begin it with `if skip(Needs::Python) {{ return; }}`"
    );
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    harness::pyenv::python(&root.join(".venv")).expect("the project's Python environment")
}

/// Waits until one of `files` holds 400 kB (several flushed chunks), the
/// process `child` that writes them still running.
pub fn await_written(child: &mut std::process::Child, files: &[PathBuf]) {
    let written = || {
        files
            .iter()
            .any(|f| std::fs::metadata(f).map_or(0, |m| m.len()) >= 400_000)
    };
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while !written() {
        assert!(
            std::time::Instant::now() < deadline,
            "the run wrote too little"
        );
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it was stopped"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// Sends `child` SIGINT and returns what it printed and how it exited.
pub fn interrupt(child: std::process::Child) -> Output {
    let signal = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(signal.success());
    child.wait_with_output().unwrap()
}

/// The one JSON object a command printed on stdout.
pub fn json(output: &Output) -> serde_json::Value {
    serde_json::from_str(text(output).0.trim())
        .unwrap_or_else(|e| panic!("{e}: {:?}", text(output)))
}

/// Every message of signal topic `topic` of a recording, in order, each
/// port's values by name (through settle's reader; the independent one is
/// [`python_check`]).
pub fn signals(file: &Path, topic: &str) -> Vec<BTreeMap<String, Vec<f64>>> {
    let recording = harness::record::Recording::open(file).unwrap();
    let mut out = Vec::new();
    for port in recording.ports(topic).unwrap() {
        let (_, vectors) = recording.vectors(topic, &port).unwrap();
        out.resize_with(vectors.len(), BTreeMap::new);
        for (message, vector) in out.iter_mut().zip(vectors) {
            message.insert(port.clone(), vector);
        }
    }
    out
}

/// Every message payload of a recording, by topic, in order.
pub fn payloads(file: &Path) -> BTreeMap<String, Vec<(u64, Vec<u8>)>> {
    let bytes = std::fs::read(file).unwrap();
    let mut out: BTreeMap<String, Vec<(u64, Vec<u8>)>> = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        out.entry(message.channel.topic.clone())
            .or_default()
            .push((message.log_time, message.data.into_owned()));
    }
    out
}
