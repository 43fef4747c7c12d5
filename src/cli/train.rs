//! `scenario train RUN.mcap --out NET.json`: the initial training stage of
//! seed §2.3 on a recorded run — where the neuroadaptive controller's
//! Gaussian units go.

use std::io::Write;
use std::path::PathBuf;

use models::control::{Placement, Trained, TrainingOptions, augmented_state, train};
use models::reference::ReferenceSample;

use super::{CommandOutcome, Exit, Refusal, open_recording};
use harness::record::topics;

/// Arguments of `scenario train`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The recorded run of an arm: its `/tick.reference` and what the controller
    /// sensed, `/tick.sensors`.
    run: PathBuf,
    /// Where to write the network (JSON, for `[controller.network] file`);
    /// it must not exist.
    #[arg(long)]
    out: PathBuf,
    /// U, the number of Gaussian units.
    #[arg(long, default_value_t = TrainingOptions::default().neurons)]
    neurons: usize,
    /// The plane keeps the fewest principal directions holding this
    /// fraction of Σρ² (seed eq. 2.12).
    #[arg(long, default_value_t = TrainingOptions::default().energy)]
    energy: f64,
    /// The plane's dimension k, instead of by --energy.
    #[arg(long)]
    rank: Option<usize>,
    /// uniform (along the projected motion) or kmeans.
    #[arg(long, default_value = "uniform")]
    placement: Placement,
    /// σ as a multiple of the largest distance between neighbouring centres.
    #[arg(long, default_value_t = TrainingOptions::default().width_scale)]
    width_scale: f64,
    /// Print the training report as one JSON object instead of the summary.
    #[arg(long)]
    json: bool,
}

/// Places the units and writes the network.
pub fn run(args: Args) -> CommandOutcome {
    let trained = place(&args).map_err(Refusal::bad_input)?;
    let text = serde_json::to_string_pretty(&trained).expect("a network serializes");
    let parent = args.out.parent().filter(|p| !p.as_os_str().is_empty());
    let written = parent
        .map_or(Ok(()), std::fs::create_dir_all)
        .and_then(|()| std::fs::File::create_new(&args.out))
        .and_then(|mut f| f.write_all(text.as_bytes()));
    written.map_err(|e| {
        Refusal::bad_input(format!(
            "{}: {e} (a network file is never overwritten)",
            args.out.display()
        ))
    })?;
    let r = &trained.training;
    if args.json {
        println!("{}", serde_json::to_string(r).expect("a report serializes"));
        return Ok(Exit::Ok);
    }
    println!(
        "{} samples of the augmented state X (n = {}) from {}",
        r.samples,
        r.input_dim,
        args.run.display()
    );
    println!(
        "plane: k = {} of {} principal directions, {:.6} % of Σρ²",
        r.rank,
        r.input_dim,
        100.0 * r.energy_kept
    );
    println!(
        "units: U = {} along the projected motion, σ = {:.4}, coverage min max φ = {:.3}",
        r.neurons, r.width, r.coverage
    );
    println!(
        "a grid would need 2^{} = {:.3e} units in X at 2 levels per dimension, {:.0} on the plane at this spacing",
        r.input_dim,
        2f64.powi(r.input_dim as i32),
        r.plane_grid
    );
    println!("wrote {}", args.out.display());
    Ok(Exit::Ok)
}

/// The augmented states of the recording, in time order, and the network
/// placed on them.
fn place(args: &Args) -> Result<Trained, String> {
    let recording = open_recording(&args.run).map_err(|e| e.to_string())?;
    let series = |topic: &str, port: &str| {
        recording
            .vectors(topic, port)
            .map(|(_, v)| v)
            .map_err(|e| e.to_string())
    };
    let desired = [
        series(topics::REFERENCE, "q")?,
        series(topics::REFERENCE, "qd")?,
        series(topics::REFERENCE, "qdd")?,
    ];
    let sensed = [
        series(topics::SENSORS, "q")?,
        series(topics::SENSORS, "qd")?,
        series(topics::SENSORS, "theta")?,
        series(topics::SENSORS, "thetad")?,
    ];
    let h = desired[0].len();
    let n = desired[0].first().map_or(0, Vec::len);
    if desired.iter().chain(&sensed).any(|s| s.len() != h) {
        return Err(format!(
            "{}: /tick.reference and /tick.sensors do not have one message per tick each",
            args.run.display()
        ));
    }
    let ports = [
        "/tick.reference.q",
        "/tick.reference.qd",
        "/tick.reference.qdd",
    ]
    .into_iter()
    .chain([
        "/tick.sensors.q",
        "/tick.sensors.qd",
        "/tick.sensors.theta",
        "/tick.sensors.thetad",
    ]);
    for (port, series) in ports.zip(desired.iter().chain(&sensed)) {
        if let Some(k) = series.iter().position(|v| v.len() != n) {
            return Err(format!(
                "{}: {port} has {} elements in message {k} where /tick.reference.q has {n}",
                args.run.display(),
                series[k].len()
            ));
        }
    }
    let mut sample = ReferenceSample::zeros(n);
    let mut x = vec![0.0; 7 * n];
    let samples: Vec<Vec<f64>> = (0..h)
        .map(|t| {
            sample.q.clone_from(&desired[0][t]);
            sample.qd.clone_from(&desired[1][t]);
            sample.qdd.clone_from(&desired[2][t]);
            let [q, qd, theta, thetad] = sensed.each_ref().map(|s| s[t].as_slice());
            augmented_state(&sample, [q, qd, theta, thetad], &mut x);
            x.clone()
        })
        .collect();
    let options = TrainingOptions {
        neurons: args.neurons,
        energy: args.energy,
        rank: args.rank,
        placement: args.placement,
        width_scale: args.width_scale,
    };
    train(&samples, n, &options).map_err(|e| e.to_string())
}
