//! Scenario files as a user's typos leave them: every bundled scenario,
//! one line changed, run end to end. Whatever the change, `scenario run`
//! exits 0, 1 or 2, never panics, and an exit 2 names the file, line and
//! column of what is wrong.
//!
//! The property test draws `PROPTEST_CASES` mutations (256 unless set),
//! from a fixed seed unless `SETTLE_MUTATION_SEED` gives another.

use std::path::{Path, PathBuf};
use std::process::{Child, Output};
use std::time::{Duration, Instant};

use proptest::sample::Index;
use proptest::test_runner::{Config, RngSeed, TestCaseError, TestRunner};

use super::{Workdir, assert_exit, text};

/// What a mutated value becomes.
const VALUES: [&str; 12] = [
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "1e308",
    "-1e308",
    "\"text\"",
    "[]",
    "[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]",
    "true",
    "{}",
];

/// How long one mutated run may take before it counts as a hang.
const RUN_LIMIT: Duration = Duration::from_secs(120);

/// One change to one line of a scenario.
#[derive(Debug, Clone, Copy)]
enum Mutation {
    /// The value replaced by [`VALUES`]`[i]`.
    Value(usize),
    /// The line removed.
    Remove,
    /// The line written twice (a duplicate key).
    Duplicate,
}

impl Mutation {
    fn from_index(i: usize) -> Self {
        match i {
            i if i < VALUES.len() => Mutation::Value(i),
            i if i == VALUES.len() => Mutation::Remove,
            _ => Mutation::Duplicate,
        }
    }

    /// `source` with its line `line` (a `key = value` line) changed.
    fn apply(self, source: &str, line: usize) -> String {
        let mut lines: Vec<String> = source.lines().map(str::to_string).collect();
        match self {
            Mutation::Value(i) => return set(source, line, VALUES[i]),
            Mutation::Remove => {
                lines.remove(line);
            }
            Mutation::Duplicate => {
                let copy = lines[line].clone();
                lines.insert(line, copy);
            }
        }
        lines.join("\n") + "\n"
    }
}

/// `source` with the value on its line `line` (a `key = value` line)
/// replaced by `value`.
fn set(source: &str, line: usize, value: &str) -> String {
    let mut lines: Vec<&str> = source.lines().collect();
    let key = lines[line].split('=').next().unwrap_or_default().trim_end();
    let changed = format!("{key} = {value}");
    lines[line] = &changed;
    lines.join("\n") + "\n"
}

/// A bundled scenario and the lines of it that set a key.
struct Bundled {
    name: String,
    source: String,
    key_lines: Vec<usize>,
}

/// The bundled scenarios that run without Python (the fmpy backend's
/// worker is exercised by the FMU tests).
fn bundled() -> Vec<Bundled> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .filter(|p| !p.to_string_lossy().contains("fmpy"))
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|path| {
            let source = std::fs::read_to_string(&path).unwrap();
            let key_lines = source
                .lines()
                .enumerate()
                .filter(|(_, l)| {
                    let l = l.trim_start();
                    !l.starts_with('#') && !l.starts_with('[') && l.contains('=')
                })
                .map(|(i, _)| i)
                .collect();
            let name = path.file_stem().unwrap().to_string_lossy().into_owned();
            Bundled {
                name,
                source,
                key_lines,
            }
        })
        .collect()
}

/// A folder holding a copy of `scenarios/`, so that the files a scenario
/// names relative to itself are found beside a mutated copy.
fn workdir() -> Workdir {
    let w = Workdir::new();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    copy_dir(&root.join("scenarios"), &w.path().join("scenarios"));
    w
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let path = entry.unwrap().path();
        let target = to.join(path.file_name().unwrap());
        if path.is_dir() {
            copy_dir(&path, &target);
        } else {
            std::fs::copy(&path, &target).unwrap();
        }
    }
}

/// `child`'s output, or `None` when it ran past `limit` (it is killed).
fn wait_limited(mut child: Child, limit: Duration) -> Option<Output> {
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Some(child.wait_with_output().unwrap())
}

/// Runs the scenario file `file` (relative to `w`) into a new recording.
fn run(w: &Workdir, file: &str, out: &str) -> Option<Output> {
    let child = w
        .command(&["run", file, "--out", out])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    wait_limited(child, RUN_LIMIT)
}

/// Whether `stderr` has a line `…FILE:LINE:COLUMN: …` for `file`.
fn located(stderr: &str, file: &str) -> bool {
    stderr.lines().any(|line| {
        line.split_once(&format!("{file}:"))
            .is_some_and(|(_, rest)| {
                let mut parts = rest.splitn(3, ':');
                let mut number = || {
                    parts
                        .next()
                        .is_some_and(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()))
                };
                number() && number()
            })
    })
}

/// Runs `source` as scenario file `file` in `w` and checks the contract:
/// exit 0, 1 or 2 within [`RUN_LIMIT`], no panic, a located line for every
/// exit 2. The exit code.
fn holds_the_contract(w: &Workdir, file: &str, source: &str) -> Result<i32, String> {
    let path = w.write(file, source);
    let out = format!("{file}.mcap");
    let result = match run(w, file, &out) {
        None => Err(format!("ran past {RUN_LIMIT:?}")),
        Some(output) => {
            let (_, err) = text(&output);
            match output.status.code() {
                _ if err.contains("panicked") => Err(format!("panicked:\n{err}")),
                Some(2) if !located(&err, file) => {
                    Err(format!("exit 2 without FILE:LINE:COL:\n{err}"))
                }
                Some(code @ 0..=2) => Ok(code),
                code => Err(format!("exit {code:?}:\n{err}")),
            }
        }
    };
    let _ = std::fs::remove_file(path);
    let _ = std::fs::remove_file(w.path().join(out));
    result
}

#[test]
fn no_mutation_of_a_bundled_scenario_panics_and_every_refusal_is_located() {
    let scenarios = bundled();
    let w = workdir();
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|c| c.parse().ok())
        .unwrap_or(256);
    let seed = std::env::var("SETTLE_MUTATION_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x005e_771e);
    let config = Config {
        cases,
        failure_persistence: None,
        max_shrink_iters: 32,
        rng_seed: RngSeed::Fixed(seed),
        ..Config::default()
    };
    let strategy = (
        0..scenarios.len(),
        proptest::arbitrary::any::<Index>(),
        0..VALUES.len() + 2,
    );
    let n = std::sync::atomic::AtomicUsize::new(0);
    TestRunner::new(config)
        .run(&strategy, |(s, line, mutation)| {
            let scenario = &scenarios[s];
            let line = scenario.key_lines[line.index(scenario.key_lines.len())];
            let mutation = Mutation::from_index(mutation);
            let k = n.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let file = format!("scenarios/mutated-{k}.toml");
            let source = mutation.apply(&scenario.source, line);
            holds_the_contract(&w, &file, &source)
                .map(|_| ())
                .map_err(|e| {
                    TestCaseError::fail(format!(
                        "{} line {} {mutation:?}: {e}",
                        scenario.name,
                        line + 1
                    ))
                })
        })
        .unwrap();
}

/// Sets `key = value` on the line that sets `key` in bundled `name`.
fn with_value(name: &str, key: &str, value: &str) -> String {
    let source = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenarios/{name}.toml")),
    )
    .unwrap();
    let line = source
        .lines()
        .position(|l| l.split('=').next().is_some_and(|k| k.trim() == key))
        .unwrap_or_else(|| panic!("{name} sets no `{key}`"));
    set(&source, line, value)
}

#[test]
fn values_that_made_a_model_refuse_its_parameters_are_located_refusals() {
    let w = workdir();
    let cases = [
        (
            "ctrl_ur16e_pd_mismatch",
            "stiffness_scale",
            "1e308",
            "model_error",
        ),
        (
            "ctrl_ur16e_pd_mismatch",
            "link_inertia_scale",
            "1e308",
            "model_error",
        ),
        (
            "rapier_ur16e_payload_unshaped",
            "natural_frequency_hz",
            "0",
            "plant.payload",
        ),
        (
            "rapier_ur16e_payload_unshaped",
            "natural_frequency_hz",
            "-1",
            "plant.payload",
        ),
        (
            "rapier_ur16e_payload_unshaped",
            "natural_frequency_hz",
            "inf",
            "plant.payload",
        ),
        (
            "rapier_ur16e_payload_unshaped",
            "damping_ratio",
            "nan",
            "plant.payload",
        ),
        (
            "rapier_ur16e_payload_unshaped",
            "damping_ratio",
            "inf",
            "plant.payload",
        ),
        (
            "rapier_ur16e_payload_unshaped",
            "damping_ratio",
            "-1",
            "plant.payload",
        ),
        ("pd_ur16e_joint_move", "duration_s", "1e308", "duration_s"),
    ];
    for (i, (name, key, value, field)) in cases.into_iter().enumerate() {
        let file = format!("scenarios/case-{i}.toml");
        w.write(&file, &with_value(name, key, value));
        let output = w.scenario(&["run", &file, "--out", "x.mcap"]);
        assert_exit(&output, 2);
        let (_, err) = text(&output);
        assert!(located(&err, &file), "{name} {key} = {value}:\n{err}");
        assert!(
            err.contains(&format!("`{field}")),
            "{name} {key} = {value}: not at `{field}`:\n{err}"
        );
        assert!(
            !w.path().join("x.mcap").exists(),
            "{name} {key} = {value}: recorded"
        );
    }
}

#[test]
fn a_duration_past_the_clock_says_the_largest_allowed() {
    let w = workdir();
    w.write(
        "scenarios/long.toml",
        &with_value("pd_ur16e_joint_move", "duration_s", "1e308"),
    );
    let output = w.scenario(&["run", "scenarios/long.toml", "--out", "x.mcap"]);
    assert_exit(&output, 2);
    let (_, err) = text(&output);
    // At a 1 ms step the clock counts (2^64 − 1 − 10^6) ns.
    let largest_s = (u64::MAX - 1_000_000) as f64 / 1e9;
    assert!(err.contains(&format!("at most {largest_s:.4e} s")), "{err}");
}
