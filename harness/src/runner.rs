//! Running one scenario end to end: load, build, simulate, record, score.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::build::{Built, build, plan_summary};
use crate::cosim::{Observer, Outcome, Stop, simulate_until};
use crate::metrics::{Scores, score};
use crate::record::{
    BackgroundRecorder, ReadError, RecordError, Recording, RunInfo, SignalPath, create_file,
    next_run_path,
};
use crate::scenario::{self, Scenario, ScenarioError};
use crate::scoring::{ScoringPlan, TraceCollector};
use models::planning::ArmPlan;
use serde_json::Value;

/// Name of the `scenario` metadata key holding the [`ScoringPlan`].
pub const SCORING_KEY: &str = "scoring";

/// How to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Where to record; a new numbered file under `runs_dir` if absent.
    pub out: Option<PathBuf>,
    /// Folder of numbered recordings.
    pub runs_dir: PathBuf,
    /// Ends the run early, its recording finished, when requested.
    pub stop: Stop,
}

/// What a run gave.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// The scenario's name.
    pub name: String,
    /// The recording.
    pub path: PathBuf,
    /// How the run ended.
    pub outcome: Outcome,
    /// Its scores.
    pub scores: Scores,
}

/// Why a scenario could not be run at all (a run that fails is a report).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scenario file is bad.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The recording could not be written.
    #[error(transparent)]
    Record(#[from] RecordError),
}

/// Loads the scenario at `path` and builds its run without running it:
/// every problem a run of it would be refused for.
pub fn check_file(path: &Path) -> Result<Scenario, ScenarioError> {
    let (scenario, source) = scenario::read(path)?;
    build(&scenario).map_err(|problems| scenario::locate(path, &source, problems))?;
    Ok(scenario)
}

/// Runs a checked `scenario` read from `path` (text `source`), recording
/// it, `watcher` seeing each tick too; the scores are computed from the
/// same traces that are recorded.
pub fn run_scenario(
    scenario: &Scenario,
    path: &Path,
    source: &str,
    options: &RunOptions,
    watcher: &mut dyn Observer,
) -> Result<RunReport, RunError> {
    let Built {
        mut run,
        scoring,
        plan,
    } = build(scenario).map_err(|problems| scenario::locate(path, source, problems))?;
    let layouts = crate::build::recorded_layouts(&run);
    let info = RunInfo {
        metadata: metadata(scenario, plan.as_deref(), path, &scoring),
        source_path: path.to_path_buf(),
        source_text: source.to_string(),
    };
    let out = options
        .out
        .clone()
        .unwrap_or_else(|| next_run_path(&options.runs_dir, &scenario.name));
    let recorder = BackgroundRecorder::start(
        create_file(&out)?,
        layouts,
        run.plant.bodies().to_vec(),
        info,
    );
    let mut observers = ((recorder, TraceCollector::new(&scoring)), watcher);
    let outcome = simulate_until(&mut run, &mut observers, &options.stop);
    let ((recorder, collector), _) = observers;
    let traces = collector.into_traces();
    let scores = score(&traces, &scoring.spec());
    let end_ns = traces.t_s.last().map_or(0, |t| (t * 1e9).round() as u64);
    recorder.finish(end_ns, &scoring.message(&scores, &outcome), &outcome)?;
    Ok(RunReport {
        name: scenario.name.clone(),
        path: out,
        outcome,
        scores,
    })
}

/// Scores a recorded run from the file alone.
pub fn rescore(recording: &Recording) -> Result<(ScoringPlan, Scores), ReadError> {
    let meta = recording.metadata("scenario")?;
    let mut plan: ScoringPlan = meta
        .get(SCORING_KEY)
        .and_then(|text| serde_json::from_str(text).ok())
        .ok_or_else(|| ReadError::Content {
            path: recording.path().to_path_buf(),
            message: format!("the `scenario` metadata has no readable `{SCORING_KEY}`"),
        })?;
    plan.check().map_err(|e| ReadError::Content {
        path: recording.path().to_path_buf(),
        message: format!("the `scenario` metadata's `{SCORING_KEY}`: {e}"),
    })?;
    let signal = SignalPath::parse(&plan.signal).map_err(|message| ReadError::Content {
        path: recording.path().to_path_buf(),
        message,
    })?;
    plan.signal_unit = recording.unit(&signal)?;
    let traces = plan.traces_from(recording)?;
    let scores = score(&traces, &plan.spec());
    Ok((plan, scores))
}

/// The `scenario` metadata record: `resolved` is the scenario as read,
/// with the summary of its plan at `reference.planned`.
fn metadata(
    scenario: &Scenario,
    plan: Option<&ArmPlan>,
    path: &Path,
    scoring: &ScoringPlan,
) -> BTreeMap<String, String> {
    let mut resolved = serde_json::to_value(scenario).expect("scenarios serialize");
    resolved["reference"]["planned"] = plan.map_or(Value::Null, |p| plan_summary(p.planned()));
    let entries = [
        ("name", scenario.name.clone()),
        ("description", scenario.description.clone()),
        ("seed", scenario.seed.to_string()),
        ("file", path.display().to_string()),
        ("resolved", resolved.to_string()),
        (
            SCORING_KEY,
            serde_json::to_string(scoring).expect("plans serialize"),
        ),
        ("settle_version", env!("CARGO_PKG_VERSION").to_string()),
        ("git_revision", git_revision()),
    ];
    entries
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect()
}

/// The git revision of the working directory, `unknown` outside a
/// repository, with `-dirty` when there are uncommitted changes.
fn git_revision() -> String {
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    match git(&["rev-parse", "HEAD"]) {
        Some(rev)
            if git(&["status", "--porcelain", "--untracked-files=no"])
                .is_some_and(|s| !s.is_empty()) =>
        {
            format!("{rev}-dirty")
        }
        Some(rev) => rev,
        None => "unknown".to_string(),
    }
}
