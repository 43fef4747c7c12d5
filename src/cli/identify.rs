//! `scenario identify RUN.mcap --signal GROUP.PORT[INDEX] [--modes K]`: a
//! mode's ω₀ and ζ from a recorded free vibration, and with `--modes` the
//! K largest of several.

use std::path::PathBuf;

use models::shaping::identify::{free_vibration, free_vibration_modes};

use super::{CommandOutcome, Exit, Refusal, open_recording};
use harness::record::SignalPath;

/// Arguments of `scenario identify`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The recorded run.
    run: PathBuf,
    /// The vibrating signal, as a plot path (`/tick.plant.payload_deflection[0]`).
    #[arg(long)]
    signal: String,
    /// Use the samples from this time on (s); by default from the reference's end.
    #[arg(long)]
    from: Option<f64>,
    /// Use the samples up to this time (s).
    #[arg(long)]
    to: Option<f64>,
    /// Also separate the K largest modes of the signal (matrix pencil and a
    /// least-squares fit of their sum), for modes too close for one mode's
    /// fit, which blurs them into one.
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u16).range(1..=8))]
    modes: Option<u16>,
    /// Print one JSON object: `{"freq_hz", "damping", "log_decrement": {"freq_hz", "damping"},
    /// "offset", "residual_rms", "samples", "from_s", "to_s"}`, with `--modes` also
    /// `"modes": {"found": [{"freq_hz", "damping", "amplitude"}, …], "offset", "residual_rms"}`.
    #[arg(long)]
    json: bool,
}

/// Identifies and prints the mode.
pub fn run(args: Args) -> CommandOutcome {
    match identify(&args).map_err(Refusal::bad_input)? {
        out if args.json => println!("{out}"),
        out => {
            let hz = |v: &serde_json::Value| v["freq_hz"].as_f64().unwrap_or(f64::NAN);
            let zeta = |v: &serde_json::Value| v["damping"].as_f64().unwrap_or(f64::NAN);
            println!(
                "{} from {} s to {} s ({} samples)",
                args.signal, out["from_s"], out["to_s"], out["samples"]
            );
            println!(
                "least-squares fit: f = {:.5} Hz, ζ = {:.5}",
                hz(&out),
                zeta(&out)
            );
            println!(
                "log decrement:     f = {:.5} Hz, ζ = {:.5}",
                hz(&out["log_decrement"]),
                zeta(&out["log_decrement"])
            );
            let found = out["modes"]["found"].as_array().into_iter().flatten();
            for (k, mode) in found.enumerate() {
                println!(
                    "mode {}:            f = {:.5} Hz, ζ = {:.5}, amplitude {:.4e}",
                    k + 1,
                    hz(mode),
                    zeta(mode),
                    mode["amplitude"].as_f64().unwrap_or(f64::NAN)
                );
            }
        }
    }
    Ok(Exit::Ok)
}

fn identify(args: &Args) -> Result<serde_json::Value, String> {
    let path = SignalPath::parse(&args.signal)?;
    let recording = open_recording(&args.run).map_err(|e| e.to_string())?;
    let (t, y) = recording.series(&path).map_err(|e| e.to_string())?;
    let default_from = harness::runner::rescore(&recording)
        .map(|(plan, _)| plan.motion_end_s)
        .unwrap_or(0.0);
    let (from, to) = (
        args.from.unwrap_or(default_from),
        args.to.unwrap_or(f64::INFINITY),
    );
    let (t, y): (Vec<f64>, Vec<f64>) = t
        .into_iter()
        .zip(y)
        .filter(|(ti, _)| *ti >= from && *ti <= to)
        .unzip();
    let found = free_vibration(&t, &y).map_err(|e| format!("{}: {e}", args.signal))?;
    let hz = |w: f64| w / (2.0 * std::f64::consts::PI);
    let modes = args
        .modes
        .map(|count| free_vibration_modes(&t, &y, usize::from(count)))
        .transpose()
        .map_err(|e| format!("{}: {e}", args.signal))?
        .map(|m| {
            let found: Vec<serde_json::Value> = m
                .modes
                .iter()
                .map(|f| serde_json::json!({"freq_hz": hz(f.mode.omega_rad_s), "damping": f.mode.damping, "amplitude": f.amplitude}))
                .collect();
            serde_json::json!({"found": found, "offset": m.offset, "residual_rms": m.residual_rms})
        });
    let mut out = serde_json::json!({
        "signal": args.signal,
        "freq_hz": hz(found.fit.omega_rad_s),
        "damping": found.fit.damping,
        "log_decrement": {"freq_hz": hz(found.log_decrement.omega_rad_s), "damping": found.log_decrement.damping},
        "offset": found.offset,
        "residual_rms": found.residual_rms,
        "samples": t.len(),
        "from_s": t.first(),
        "to_s": t.last(),
    });
    if let Some(modes) = modes {
        out["modes"] = modes;
    }
    Ok(out)
}
