//! # gate — baselines, comparison, reports
//!
//! A scenario is *gated* when its `[gate]` table names at least one score.
//! Each gated scenario has a [`Baseline`] in `logs/baselines/<name>.json`:
//! the scores of a blessed run, a compact trace of its scored signal, the
//! scenario file's sha256 and the tolerances used. [`check`] reruns the
//! scenario (recording to a new file, as `scenario run` does), reads the
//! recording back ([`Recorded`]) and [`compare`]s it with the baseline;
//! [`bless`] reruns it and rewrites the baseline; [`report`] writes the
//! verdicts as terminal tables, Markdown, JUnit XML and JSON.
//!
//! At scale, [`sweep`] runs one scenario over a parameter grid and Monte
//! Carlo draws, in parallel and in shards, and [`merge`] joins the shards
//! into the distribution of each score with the worst cases named.
//!
//! # The rules
//!
//! - **Scores** named in `[gate]`: pass when `|now − base| ≤ abs + rel·|base|`.
//!   Beyond that, a score whose smaller magnitude is better
//!   ([`crate::metrics::SCORES`]: settling times, overshoot, errors,
//!   vibration, effort, delay, jerk) has *improved* if `|now| < |base|` — a
//!   pass — and *regressed* otherwise; a score with no better direction
//!   (`rise_time_s`, `peak`, `peak_time_s`) regresses on any change beyond
//!   tolerance. Undefined (NaN) in one run and not the other is a
//!   regression; undefined in both passes ([`judge`]). Scores not named in
//!   `[gate]` are shown, not judged.
//! - **Trace**: the new run's scored signal, interpolated at the baseline's
//!   times, may stray from the baseline's by at most
//!   `settling_band × (max − min of the baseline trace)` — the scenario's
//!   settling band applied to the size of the motion (2 % of a 1 rad move:
//!   0.02 rad). Beyond it the trace regresses, unless a gated score
//!   improved (then the trace was bound to move: *changed*, a pass). A
//!   shorter run, or a NaN, regresses.
//! - **Scenario file**: a content hash other than the baseline's is
//!   reported (the baseline was made from another version of the file),
//!   not failed.
//!
//! Tolerances are those of the newer run's scenario; the baseline's `gate`
//! records those it was blessed with, for review.

mod baseline;
mod compare;
pub mod html;
mod json;
pub mod merge;
pub mod report;
mod snapshot;
pub mod sweep;
mod trace;

use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;

pub use baseline::{Baseline, BaselineScore, BaselineTrace, sha256_hex};
pub use compare::{Comparison, ScoreCheck, TraceCheck, Verdict, allowed, compare, judge};
pub use snapshot::{Recorded, Score, Snapshot};
pub use trace::{Deviation, MAX_POINTS, Trace};

use crate::cosim::{Outcome, Stop};
use crate::record::ReadError;
use crate::runner::{RunError, RunOptions, run_scenario};
use crate::scenario::{self, ScenarioError};

/// Why the gate could not judge a scenario.
#[derive(Debug, thiserror::Error)]
pub enum GateError {
    /// The scenario file is bad.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The run could not be recorded.
    #[error(transparent)]
    Run(#[from] RunError),
    /// The recording could not be read back.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The scenario has no `[gate]` table.
    #[error(
        "{}: not gated: the scenario has no [gate] table (add one, e.g. `[gate] settling_time_s = {{ abs = 0.005, rel = 0.02 }}`)",
        file.display()
    )]
    NotGated {
        /// The scenario file.
        file: PathBuf,
    },
    /// The run failed (diverged, NaN, a component's error).
    #[error("{name}: the run failed at t = {t_s} s: {reason} (recorded {})", recording.display())]
    RunFailed {
        /// The scenario.
        name: String,
        /// When (s).
        t_s: f64,
        /// Why.
        reason: String,
        /// The recording of the failed run.
        recording: PathBuf,
    },
    /// The run was not started, or ended early, because a stop was
    /// requested.
    #[error(
        "{}: stopped by {reason}: its runs ended with their recordings finished, and nothing \
         was judged or written from them",
        file.display()
    )]
    Stopped {
        /// The scenario file.
        file: PathBuf,
        /// Who asked (the signal).
        reason: String,
    },
    /// The scenario has no baseline yet.
    #[error("{name}: no baseline {}; make one with `scenario bless {name}`", path.display())]
    MissingBaseline {
        /// The scenario.
        name: String,
        /// Where the baseline should be.
        path: PathBuf,
    },
    /// The baseline file is not a baseline.
    #[error("{}: not a readable baseline: {message}; remake it with `scenario bless {name}`", path.display())]
    BadBaseline {
        /// The scenario.
        name: String,
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// A sweep file, or a sweep's case, is bad.
    #[error("{}: {message}", file.display())]
    Sweep {
        /// The sweep file (or results file).
        file: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Shard results do not join into one sweep.
    #[error("merge: {0}")]
    Merge(String),
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
}

/// Where the gate records runs and keeps baselines.
#[derive(Debug, Clone)]
pub struct GateOptions {
    /// Folder of the numbered recordings (`logs/runs`).
    pub runs_dir: PathBuf,
    /// Folder of the baselines (`logs/baselines`).
    pub baselines_dir: PathBuf,
    /// Ends the runs early, their recordings finished, and starts no more,
    /// when requested.
    pub stop: Stop,
}

impl Default for GateOptions {
    fn default() -> Self {
        GateOptions {
            runs_dir: "logs/runs".into(),
            baselines_dir: "logs/baselines".into(),
            stop: Stop::default(),
        }
    }
}

/// A gated scenario run again.
#[derive(Debug, Clone)]
pub struct Rerun {
    /// The scenario file.
    pub file: PathBuf,
    /// sha256 of the file's bytes, in hex.
    pub sha256: String,
    /// The new run, read back from its recording.
    pub recorded: Recorded,
}

/// Runs the gated scenario in `file` again, recording to a new numbered
/// file in `options.runs_dir`, and reads the recording back.
///
/// A scenario without `[gate]` is [`GateError::NotGated`] (and is not run);
/// a run that fails is [`GateError::RunFailed`]; once `options.stop` is
/// requested, a run is not started, or ends at its next tick, and is
/// [`GateError::Stopped`].
pub fn rerun(file: &Path, options: &GateOptions) -> Result<Rerun, GateError> {
    let stopped = |reason: &str| GateError::Stopped {
        file: file.to_path_buf(),
        reason: reason.to_string(),
    };
    if let Some(reason) = options.stop.requested() {
        return Err(stopped(reason));
    }
    let (scenario, source) = scenario::read(file)?;
    if scenario.gate.is_empty() {
        return Err(GateError::NotGated {
            file: file.to_path_buf(),
        });
    }
    let run_options = RunOptions {
        out: None,
        runs_dir: options.runs_dir.clone(),
        stop: options.stop.clone(),
    };
    let report = run_scenario(&scenario, file, &source, &run_options, &mut ())?;
    if let Outcome::Interrupted { reason, .. } = &report.outcome {
        return Err(stopped(reason));
    }
    if let Some((t_s, reason)) = report.outcome.failure() {
        return Err(GateError::RunFailed {
            reason: reason.to_string(),
            name: report.name,
            t_s,
            recording: report.path,
        });
    }
    Ok(Rerun {
        file: file.to_path_buf(),
        sha256: sha256_hex(source.as_bytes()),
        recorded: Recorded::open(&report.path)?,
    })
}

/// What the gate found for one scenario file.
#[derive(Debug)]
pub struct Checked {
    /// The scenario file.
    pub file: PathBuf,
    /// The scenario's name (the file's stem if it did not load).
    pub name: String,
    /// Wall time of the rerun and comparison (s).
    pub elapsed_s: f64,
    /// The comparison, or why there is none.
    pub result: Result<Comparison, GateError>,
}

/// Reruns the scenario in `file` and compares it with its baseline.
pub fn check(file: &Path, options: &GateOptions) -> Checked {
    let start = Instant::now();
    let (name, result) = match rerun(file, options) {
        Ok(rerun) => {
            let name = rerun.recorded.snapshot.scenario.clone();
            let path = Baseline::path(&options.baselines_dir, &name);
            let result = match Baseline::read(&path) {
                Ok(Some(baseline)) => Ok(against(&baseline, &path, &rerun)),
                Ok(None) => Err(GateError::MissingBaseline {
                    name: name.clone(),
                    path,
                }),
                Err(e) => Err(e),
            };
            (name, result)
        }
        Err(e) => (stem(file), Err(e)),
    };
    Checked {
        file: file.to_path_buf(),
        name,
        elapsed_s: start.elapsed().as_secs_f64(),
        result,
    }
}

/// [`check`] of every file, in parallel; in the order of `files`.
pub fn check_all(files: &[PathBuf], options: &GateOptions) -> Vec<Checked> {
    files.par_iter().map(|f| check(f, options)).collect()
}

/// A baseline rewritten by [`bless`].
#[derive(Debug)]
pub struct Blessed {
    /// The scenario's name.
    pub name: String,
    /// The baseline file.
    pub path: PathBuf,
    /// The new run against the baseline it replaced, if there was a
    /// readable one.
    pub previous: Option<Comparison>,
}

/// Reruns the gated scenario in `file` and writes its baseline.
pub fn bless(file: &Path, options: &GateOptions) -> Result<Blessed, GateError> {
    let rerun = rerun(file, options)?;
    let new = Baseline::of(&rerun.recorded, &rerun.sha256);
    let path = Baseline::path(&options.baselines_dir, &new.scenario);
    let previous = Baseline::read(&path).ok().flatten().map(|old| {
        let mut comparison = against(&old, &path, &rerun);
        if old.gate != new.gate {
            comparison
                .notes
                .push("the gate's tolerances changed".into());
        }
        comparison
    });
    new.write(&options.baselines_dir)?;
    Ok(Blessed {
        name: new.scenario,
        path,
        previous,
    })
}

/// [`bless`] of every file, in parallel; in the order of `files`.
pub fn bless_all(files: &[PathBuf], options: &GateOptions) -> Vec<Result<Blessed, GateError>> {
    files.par_iter().map(|f| bless(f, options)).collect()
}

/// `rerun` compared with `baseline` (read from `path`), with a note when
/// the scenario file is not the one the baseline was blessed from.
fn against(baseline: &Baseline, path: &Path, rerun: &Rerun) -> Comparison {
    let mut comparison = compare(&baseline.snapshot(path), &rerun.recorded);
    if baseline.sha256 != rerun.sha256 {
        comparison.notes.push(format!(
            "{} has changed since the baseline was blessed (sha256 {} → {}): the baseline was made from another version of the file",
            rerun.file.display(),
            short(&baseline.sha256),
            short(&rerun.sha256),
        ));
        comparison.changed_file = Some(rerun.file.clone());
    }
    comparison
}

/// The first 12 hex digits of a hash.
fn short(hash: &str) -> &str {
    hash.get(..12).unwrap_or(hash)
}

/// A file's name without its extension.
fn stem(file: &Path) -> String {
    file.file_stem().map_or_else(
        || file.display().to_string(),
        |s| s.to_string_lossy().into_owned(),
    )
}
