//! `scenario fmu export SCENARIO --out FILE.fmu` and
//! `scenario fmu bench FMU --backend B …`: settle's plants as FMUs, and
//! what a communication step of an FMU costs on each backend.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use super::{CommandOutcome, Exit, Refusal, resolve_scenario};
use harness::fmu::description::{FmiVersion, VariableType};
use harness::fmu::{self, Group, Outputs, Setup, archive, export};
use harness::scenario::FmuBackend;

/// Arguments of `scenario fmu`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// Export a scenario's plant as an FMI 2.0 (or 3.0) co-simulation FMU (inputs
    /// `tau[i]`, outputs `q[i]`, `qd[i]`, `theta[i]`, …, parameter
    /// `internal_steps`).
    Export(ExportArgs),
    /// Time N communication steps (set inputs, doStep, get outputs) of an
    /// FMU on a backend.
    Bench(BenchArgs),
}

/// Arguments of `scenario fmu export`.
#[derive(Debug, clap::Args)]
struct ExportArgs {
    /// The scenario (a file, or a name in `scenarios/`) whose `[plant]` to export.
    scenario: String,
    /// The FMU to write.
    #[arg(long)]
    out: PathBuf,
    /// The FMI standard the FMU follows: 2 (FMI 2.0) or 3 (FMI 3.0).
    #[arg(long, default_value = "2", value_parser = ["2", "3"])]
    fmi_version: String,
}

/// Arguments of `scenario fmu bench`.
#[derive(Debug, clap::Args)]
struct BenchArgs {
    /// The FMU.
    fmu: PathBuf,
    /// Who runs it.
    #[arg(long, value_enum)]
    backend: Backend,
    /// A Real (FMI 3.0: Float64) input, held at VALUE (0 if not given): NAME or NAME=VALUE;
    /// repeatable, none for an FMU without inputs.
    #[arg(long)]
    input: Vec<String>,
    /// The Real (FMI 3.0: Float64) outputs got after every step, comma-separated.
    #[arg(long, value_delimiter = ',', required = true)]
    output: Vec<String>,
    /// Steps to time.
    #[arg(long, default_value_t = 100_000)]
    steps: u32,
    /// Communication step (s).
    #[arg(long, default_value_t = 1e-3)]
    step: f64,
    /// fmpy backend: the Python interpreter (default `$SETTLE_PYTHON` or the project's `.venv`).
    #[arg(long)]
    python: Option<PathBuf>,
    /// Print one JSON object: `{"backend", "steps", "us_per_step"}`.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum Backend {
    Fmpy,
    Native,
}

/// Runs `scenario fmu`.
pub fn run(args: Args) -> CommandOutcome {
    match args.command {
        Command::Export(a) => export(&a),
        Command::Bench(a) => bench(&a),
    }
    .map_err(Refusal::bad_input)?;
    Ok(Exit::Ok)
}

fn export(args: &ExportArgs) -> Result<(), String> {
    let scenario = resolve_scenario(&args.scenario);
    let version = match args.fmi_version.as_str() {
        "3" => FmiVersion::Fmi3,
        _ => FmiVersion::Fmi2,
    };
    export::export_scenario(&scenario, &args.out, version, export::Compression::Deflated)?;
    println!(
        "wrote {} (the plant of {})",
        args.out.display(),
        scenario.display()
    );
    Ok(())
}

fn bench(args: &BenchArgs) -> Result<(), String> {
    let description = archive::read_description(&args.fmu).map_err(|e| e.to_string())?;
    let reference = |name: &str| {
        description
            .variable(name)
            .map(|v| v.value_reference)
            .ok_or_else(|| format!("{}: no variable \"{name}\"", args.fmu.display()))
    };
    let mut inputs = Vec::new();
    let mut values = Vec::new();
    for input in &args.input {
        let (name, value) = input.split_once('=').unwrap_or((input, "0"));
        inputs.push(reference(name)?);
        values.push(
            value
                .parse::<f64>()
                .map_err(|_| format!("--input {input}: not a number"))?,
        );
    }
    let outputs = args
        .output
        .iter()
        .map(|n| reference(n))
        .collect::<Result<Vec<_>, _>>()?;
    let float = match description.version {
        FmiVersion::Fmi2 => VariableType::Real,
        FmiVersion::Fmi3 => VariableType::Float64,
    };
    let setup = Setup {
        fmu: args.fmu.clone(),
        instance: "settle-bench".into(),
        start_time_s: 0.0,
        values: Vec::new(),
        input_values: inputs.len(),
        inputs,
        outputs: Outputs {
            numbers: vec![Group {
                kind: float,
                values: outputs.len(),
                value_references: outputs,
            }],
            string: Vec::new(),
        },
    };
    let backend = match args.backend {
        Backend::Fmpy => FmuBackend::Fmpy,
        Backend::Native => FmuBackend::Native,
    };
    let per_step = time_steps(backend, &setup, &values, args)?;
    // Nanosecond resolution is all a mean of wall times can give.
    let us = (per_step.as_secs_f64() * 1e9).round() / 1e3;
    let name = format!("{backend:?}").to_lowercase();
    if args.json {
        println!(
            "{}",
            serde_json::json!({"backend": name, "steps": args.steps, "us_per_step": us})
        );
    } else {
        println!(
            "{name}: {us:.3} µs per step over {} steps of {}",
            args.steps,
            args.fmu.display()
        );
    }
    Ok(())
}

/// The mean wall time of one step over `args.steps` steps (after as many
/// untimed ones, which warm caches and the worker up).
fn time_steps(
    backend: FmuBackend,
    setup: &Setup,
    inputs: &[f64],
    args: &BenchArgs,
) -> Result<Duration, String> {
    let timeout = Duration::from_secs(60);
    let (mut fmu, mut outputs) = fmu::start(backend, setup, args.python.as_deref(), timeout)?;
    let mut t = 0.0;
    let mut steps = |n: u32, t: &mut f64| -> Result<(), String> {
        for _ in 0..n {
            fmu.step(*t, args.step, inputs, &mut outputs)?;
            *t += args.step;
        }
        Ok(())
    };
    steps(args.steps.min(10_000), &mut t)?;
    let start = Instant::now();
    steps(args.steps, &mut t)?;
    Ok(start.elapsed() / args.steps.max(1))
}
