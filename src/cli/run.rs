//! `scenario run [SCENARIO...] [--out FILE] [--seed N]`.

use std::path::{Path, PathBuf};

use super::interrupt::on_signals;
use super::progress::Progress;
use super::{CommandOutcome, Exit, Refusal, scenario_files};
use harness::cosim::Outcome;
use harness::metrics::SCORES;
use harness::runner::{RunError, RunOptions, RunReport, run_scenario};
use harness::scoring::scores_json;
use harness::table::{Table, number};

/// Arguments of `scenario run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario files or names in `scenarios/`; every scenario there if none.
    scenarios: Vec<String>,
    /// Record to this file (it must not exist; one scenario only).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Override every scenario's seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Print one JSON object per scenario instead of the table:
    /// `{"scenario", "file", "outcome", "failure", "metrics": {name: value|null}}`.
    #[arg(long)]
    json: bool,
    /// Folder of the numbered recordings.
    #[arg(long, default_value = "logs/runs")]
    runs_dir: PathBuf,
}

/// Runs the scenarios one after the other; a bad file or a failed run does
/// not stop the others. Exit code: the worst of them.
pub fn run(args: Args) -> CommandOutcome {
    let files = scenario_files(&args.scenarios)?;
    if args.out.is_some() && files.len() > 1 {
        return Err(Refusal::bad_input(format!(
            "--out names one file, but {} scenarios are to run",
            files.len()
        )));
    }
    if let Some(out) = args.out.as_ref().filter(|o| o.exists()) {
        return Err(Refusal::bad_input(format!(
            "{} exists; runs are never overwritten",
            out.display()
        )));
    }
    let options = RunOptions {
        out: args.out,
        runs_dir: args.runs_dir,
        stop: on_signals(),
    };
    let shown: Vec<&str> = SCORES.iter().filter(|s| s.shown).map(|s| s.name).collect();
    let mut header = vec!["scenario", "outcome"];
    header.extend(&shown);
    let mut table = Table::new(&header);
    let mut recordings = Vec::new();
    let mut exit = Exit::Ok;
    for file in &files {
        if options.stop.requested().is_some() {
            break;
        }
        match run_file(file, args.seed, &options) {
            Ok(report) => {
                let outcome = match &report.outcome {
                    Outcome::Completed => "completed".to_string(),
                    Outcome::Failed { t_s, reason } => {
                        eprintln!("{}: run failed at t = {t_s} s: {reason}", report.name);
                        exit = exit.max(Exit::RunFailed);
                        "FAILED".to_string()
                    }
                    Outcome::Interrupted { t_s, reason } => {
                        eprintln!(
                            "{}: run interrupted at t = {t_s} s by {reason}",
                            report.name
                        );
                        exit = exit.max(Exit::Interrupted);
                        "INTERRUPTED".to_string()
                    }
                    Outcome::Ended { t_s, reason } => {
                        eprintln!("{}: run ended at t = {t_s} s: {reason}", report.name);
                        "ended".to_string()
                    }
                };
                let named = report.scores.named();
                if args.json {
                    println!("{}", report_json(&report));
                }
                let mut row = vec![report.name.clone(), outcome];
                row.extend(shown.iter().map(|s| {
                    named
                        .iter()
                        .find(|(n, _, _)| n == s)
                        .map_or("?".into(), |(_, v, _)| number(*v))
                }));
                table.row(row);
                recordings.push(report.path);
            }
            Err(e) => {
                eprintln!("{e}");
                let code = match e {
                    RunError::Scenario(_) => Exit::BadInput,
                    RunError::Record(_) => Exit::RunFailed,
                };
                exit = exit.max(code);
            }
        }
    }
    // A table of no run is nothing to show: after errors alone, only they.
    if !args.json && !recordings.is_empty() {
        print!("{}", table.render());
        for path in recordings {
            println!("recorded {}", path.display());
        }
    }
    Ok(exit)
}

/// Loads the scenario at `path` and runs it (with `seed` in place of its
/// own, if given), a progress bar showing on a terminal.
fn run_file(path: &Path, seed: Option<u64>, options: &RunOptions) -> Result<RunReport, RunError> {
    let (mut scenario, source) = harness::scenario::read(path)?;
    if let Some(seed) = seed {
        scenario.seed = seed;
    }
    let mut progress = Progress::new(&scenario.name, scenario.duration_s);
    run_scenario(&scenario, path, &source, options, &mut progress)
}

/// One run as a JSON object.
fn report_json(report: &RunReport) -> serde_json::Value {
    let (metrics, _) = scores_json(&report.scores, None);
    let when = |(t_s, reason): (f64, &str)| serde_json::json!({"t_s": t_s, "reason": reason});
    let failure = report
        .outcome
        .failure()
        .map_or(serde_json::Value::Null, when);
    let ended = match &report.outcome {
        Outcome::Ended { t_s, reason } => when((*t_s, reason)),
        _ => serde_json::Value::Null,
    };
    serde_json::json!({
        "scenario": report.name,
        "file": report.path.display().to_string(),
        "outcome": report.outcome.status(),
        "failure": failure,
        "ended_by_plant": ended,
        "metrics": metrics,
    })
}
