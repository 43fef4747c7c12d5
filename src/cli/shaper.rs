//! `scenario shaper KIND --freq HZ --damping ZETA …`: design an input shaper.

use models::shaping::Mode;
use models::shaping::apply::time_scales;

use super::{CommandOutcome, Exit, Refusal};
use harness::scenario::{ShaperKind, ShaperSpec, ShapingMethod, ShapingSpace};
use harness::table::{Table, number};

/// A shaper kind by the name a scenario file gives it.
fn parse_kind(name: &str) -> Result<ShaperKind, String> {
    serde_json::from_value(serde_json::Value::String(name.to_string())).map_err(|e| e.to_string())
}

/// Arguments of `scenario shaper`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The design, as a scenario's `[reference.shaper] kind` names it:
    /// zv, zvd, ei or si.
    #[arg(value_parser = parse_kind)]
    kind: ShaperKind,
    /// Natural frequency of the mode (Hz).
    #[arg(long)]
    freq: f64,
    /// Damping ratio of the mode.
    #[arg(long)]
    damping: f64,
    /// Duration T of the motion to shape (s): prints the time scales α and α′
    /// of zero-time-delay and modified zero-time-delay shaping.
    #[arg(long)]
    duration: Option<f64>,
    /// EI: vibration limit at the design frequency (fraction).
    #[arg(long, default_value_t = 0.05)]
    vtol: f64,
    /// SI: the band of frequencies LO:HI (Hz); ±20 % of --freq if absent.
    #[arg(long, value_parser = parse_band)]
    band: Option<(f64, f64)>,
    /// SI: vibration limit over the band (fraction).
    #[arg(long, default_value_t = 0.05)]
    vmax: f64,
    /// SI: number of impulses.
    #[arg(long, default_value_t = 5)]
    impulses: usize,
    /// SI: number of frequency samples over the band.
    #[arg(long, default_value_t = 50)]
    samples: usize,
    /// Print one JSON object: `{"kind", "freq_hz", "damping", "impulses": [{"t_s", "amplitude"}],
    /// "delay_s", "alpha", "alpha_prime"}` (the last two with --duration).
    #[arg(long)]
    json: bool,
}

/// `LO:HI` in Hz.
fn parse_band(text: &str) -> Result<(f64, f64), String> {
    let (lo, hi) = text
        .split_once(':')
        .ok_or("expected LO:HI in Hz, e.g. 2.0:3.0")?;
    let parse = |v: &str| v.trim().parse::<f64>().map_err(|e| format!("`{v}`: {e}"));
    Ok((parse(lo)?, parse(hi)?))
}

/// The scenario-file form of `args`, which designs it.
fn spec(args: &Args) -> ShaperSpec {
    ShaperSpec {
        kind: args.kind,
        freq_hz: args.freq,
        damping: args.damping,
        method: ShapingMethod::Plain,
        space: ShapingSpace::ArcLength,
        vtol: Some(args.vtol),
        band_hz: args.band.map(|(lo, hi)| [lo, hi]),
        vmax: Some(args.vmax),
        impulses: Some(args.impulses),
        samples: Some(args.samples),
    }
}

/// Designs the shaper and prints it.
pub fn run(args: Args) -> CommandOutcome {
    let shaper = spec(&args).design().map_err(Refusal::bad_input)?;
    let delay = shaper.delay_s();
    let scales = args.duration.map(|t| time_scales(t, delay));
    if let Some((alpha, _)) = scales.filter(|(a, _)| *a <= 0.0) {
        eprintln!(
            "warning: the shaper's delay {delay} s is not shorter than the motion: α = {alpha}, zero-time-delay shaping is impossible"
        );
    }
    if args.json {
        let impulses: Vec<serde_json::Value> = shaper
            .impulses()
            .iter()
            .map(|i| serde_json::json!({"t_s": i.t_s, "amplitude": i.amplitude}))
            .collect();
        let mut out = serde_json::json!({
            "kind": args.kind,
            "freq_hz": args.freq,
            "damping": args.damping,
            "impulses": impulses,
            "delay_s": delay,
        });
        if let Some((alpha, alpha_prime)) = scales {
            out["alpha"] = alpha.into();
            out["alpha_prime"] = alpha_prime.into();
        }
        println!("{out}");
        return Ok(Exit::Ok);
    }
    let mut table = Table::new(&["impulse", "t_s", "amplitude"]);
    for (k, i) in shaper.impulses().iter().enumerate() {
        table.row(vec![
            (k + 1).to_string(),
            format!("{:.6}", i.t_s),
            format!("{:.6}", i.amplitude),
        ]);
    }
    print!("{}", table.render());
    println!("delay Δn = {delay:.6} s");
    if let Some((alpha, alpha_prime)) = scales {
        println!("zero-time-delay α = {alpha:.4}, modified α′ = {alpha_prime:.4}");
    }
    let mut sensitivity = Table::new(&["frequency", "residual vibration V"]);
    for ratio in [0.8, 0.9, 0.95, 1.0, 1.05, 1.1, 1.2] {
        let mode = Mode::from_hz(ratio * args.freq, args.damping);
        sensitivity.row(vec![
            format!("{:.0} % ({:.3} Hz)", ratio * 100.0, ratio * args.freq),
            number(shaper.residual_vibration(mode)),
        ]);
    }
    print!("{}", sensitivity.render());
    Ok(Exit::Ok)
}
