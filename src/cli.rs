//! The `scenario` command line.
//!
//! | exit code | meaning |
//! |---|---|
//! | 0 | success |
//! | 1 | a run failed (diverged, NaN, a component's error) |
//! | 2 | bad input: a scenario file, an argument, an unreadable recording |
//! | 130 | a run was interrupted by SIGINT or SIGTERM (its recording finished) |

mod bless;
mod check;
mod compare;
mod fmu;
mod gate;
mod identify;
mod interrupt;
mod list;
mod merge;
mod metrics;
mod plan;
mod progress;
mod recover;
mod report;
mod run;
mod shaper;
mod sweep;
mod train;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use harness::record::{Cut, ReadError, Recording};

/// Exit codes of `scenario`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Exit {
    /// Success.
    Ok = 0,
    /// A run failed.
    RunFailed = 1,
    /// Bad input.
    BadInput = 2,
    /// A run was interrupted (SIGINT or SIGTERM); its recording is complete.
    Interrupted = 130,
}

/// Why a command could not do what it was asked: the message [`main`]
/// prints, and the code the process exits with.
#[derive(Debug)]
pub struct Refusal {
    message: String,
    exit: Exit,
}

impl Refusal {
    /// Bad input, `error` printed as `error: …`.
    fn bad_input(error: impl std::fmt::Display) -> Self {
        Refusal {
            message: format!("error: {error}"),
            exit: Exit::BadInput,
        }
    }

    /// A command that SIGINT or SIGTERM stopped, `error` saying what was
    /// left undone.
    fn interrupted(error: impl std::fmt::Display) -> Self {
        Refusal {
            message: format!("error: {error}"),
            exit: Exit::Interrupted,
        }
    }

    /// Bad input whose message already names the file, line and column (a
    /// scenario's diagnostics).
    fn located(error: impl std::fmt::Display) -> Self {
        Refusal {
            message: error.to_string(),
            exit: Exit::BadInput,
        }
    }
}

/// What a command gives: the exit code of what it did, or why it could not.
type CommandOutcome = Result<Exit, Refusal>;

impl From<Exit> for ExitCode {
    fn from(exit: Exit) -> Self {
        ExitCode::from(exit as u8)
    }
}

/// settle: co-simulation test harness for controllers of flexible robots.
#[derive(Debug, Parser)]
#[command(name = "scenario", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run scenarios, record each to a new MCAP file and print their scores
    /// (with no scenario named, every scenario in `scenarios/`).
    Run(run::Args),
    /// Read, validate and build scenarios without running them (with no
    /// scenario named, every scenario in `scenarios/`).
    Check(check::Args),
    /// Rescore a recorded run from the MCAP file alone.
    Metrics(metrics::Args),
    /// Write what a recording cut short holds (its run killed) to a
    /// complete, indexed MCAP file.
    Recover(recover::Args),
    /// List the scenarios in `scenarios/` with their descriptions.
    List(list::Args),
    /// Design an input shaper (ZV, ZVD, EI, SI) and print its impulses.
    Shaper(shaper::Args),
    /// Solve a scenario's time-optimal planning problem alone and print t_f,
    /// iterations, solve time and constraint violations.
    Plan(plan::Args),
    /// Identify a mode's frequency and damping from a recorded free vibration.
    Identify(identify::Args),
    /// Rerun the gated scenarios and judge them against their baselines in
    /// `logs/baselines/` (with no scenario named, every gated one in `scenarios/`).
    Gate(gate::Args),
    /// Rerun gated scenarios and rewrite their baselines, printing what changed.
    Bless(bless::Args),
    /// Judge recorded run B against recorded run A as the gate does.
    Compare(compare::Args),
    /// Run a sweep (a scenario over a parameter grid and Monte Carlo draws), or one shard of it.
    Sweep(sweep::Args),
    /// Join the shards of a sweep into one report of each score's distribution.
    Merge(merge::Args),
    /// Write SVG plots and an HTML page of a recorded run or a sweep's results.
    Report(report::Args),
    /// Place a neuroadaptive controller's RBF units from a recorded run
    /// (PCA of the augmented state, seed §2.3) and write them to a file.
    Train(train::Args),
    /// Export a scenario's plant as an FMU, or time an FMU's steps on a backend.
    Fmu(fmu::Args),
}

/// Runs the command line, returning the process's exit code.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() {
                Exit::BadInput
            } else {
                Exit::Ok
            }
            .into();
        }
    };
    let outcome = match cli.command {
        Command::Run(args) => run::run(args),
        Command::Check(args) => check::run(args),
        Command::Metrics(args) => metrics::run(args),
        Command::Recover(args) => recover::run(args),
        Command::List(args) => list::run(args),
        Command::Shaper(args) => shaper::run(args),
        Command::Plan(args) => plan::run(args),
        Command::Identify(args) => identify::run(args),
        Command::Gate(args) => gate::run(args),
        Command::Bless(args) => bless::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Sweep(args) => sweep::run(args),
        Command::Merge(args) => merge::run(args),
        Command::Report(args) => report::run(args),
        Command::Train(args) => train::run(args),
        Command::Fmu(args) => fmu::run(args),
    };
    match outcome {
        Ok(exit) => exit.into(),
        Err(refusal) => {
            eprintln!("{}", refusal.message);
            refusal.exit.into()
        }
    }
}

/// Opens the recording at `path`, saying on standard error if it was cut
/// short ([`warn_if_cut`]).
fn open_recording(path: &Path) -> Result<Recording, ReadError> {
    let recording = Recording::open(path)?;
    warn_if_cut(path, recording.cut());
    Ok(recording)
}

/// Says on standard error that the recording at `path` was cut short and is
/// read up to its last complete chunk, if it was.
fn warn_if_cut(path: &Path, cut: Option<&Cut>) {
    if let Some(cut) = cut {
        eprintln!(
            "warning: {}: {cut}; read up to its last complete chunk \
             (`scenario recover` writes that to a complete file)",
            path.display()
        );
    }
}

/// The folder of bundled scenarios, relative to the working directory.
const SCENARIOS_DIR: &str = "scenarios";

/// The scenario files of arguments `names`: each resolved
/// ([`resolve_scenario`]) and there, or with none named every file in
/// `scenarios/`. A name that is neither a file nor a bundled scenario is
/// refused with the bundled names closest to it.
fn scenario_files(names: &[String]) -> Result<Vec<PathBuf>, Refusal> {
    if !names.is_empty() {
        let files: Vec<PathBuf> = names.iter().map(|s| resolve_scenario(s)).collect();
        let missing: Vec<String> = names
            .iter()
            .zip(&files)
            .filter(|(_, file)| !file.exists())
            .map(|(name, file)| no_such_scenario(name, file))
            .collect();
        return if missing.is_empty() {
            Ok(files)
        } else {
            Err(Refusal::bad_input(missing.join("\nerror: ")))
        };
    }
    let found = match harness::scenario::discover(Path::new(SCENARIOS_DIR)) {
        Ok(files) if !files.is_empty() => Ok(files),
        Ok(_) => Err(format!("no scenario files (*.toml) in {SCENARIOS_DIR}/")),
        Err(e) => Err(format!("cannot read {SCENARIOS_DIR}/: {e}")),
    };
    found.map_err(Refusal::bad_input)
}

/// Why the scenario argument `name` (looked for at `file`) names nothing,
/// with the bundled scenarios whose names are close to it.
fn no_such_scenario(name: &str, file: &Path) -> String {
    let bundled = harness::scenario::discover(Path::new(SCENARIOS_DIR)).unwrap_or_default();
    let stems: Vec<String> = bundled
        .iter()
        .filter_map(|p| Some(p.file_stem()?.to_string_lossy().into_owned()))
        .collect();
    let stem = Path::new(name)
        .file_stem()
        .map_or(name.into(), |s| s.to_string_lossy());
    format!(
        "no scenario `{name}`: there is no file {}{}",
        file.display(),
        harness::similar::hint(&stem, stems.iter().map(String::as_str))
    )
}

/// A scenario argument: a file if one exists at that path, else a name in
/// `scenarios/` (with or without `.toml`).
fn resolve_scenario(arg: &str) -> PathBuf {
    let path = Path::new(arg);
    if path.exists() {
        return path.to_path_buf();
    }
    let file = if arg.ends_with(".toml") {
        arg.to_string()
    } else {
        format!("{arg}.toml")
    };
    Path::new(SCENARIOS_DIR).join(file)
}
