//! What recording costs the master, as the ratio of a recorded run's time
//! to an unrecorded one's run just before it: on a shared VM whose speed
//! drifts by a third within a minute, a pair of runs 30 ms apart sees the
//! same machine, where criterion's separate groups of samples, tens of
//! seconds apart, may not. The UR16e on the Spong ODE plant, 3 s
//! at 1 kHz, recorded into memory as `scenario run` records (on a thread
//! of its own) and on the master's thread.
//!
//! `cargo bench -p harness --bench recording_cost [-- ROUNDS]`

mod common;

use std::time::Instant;

use common::{bundled, recorded, recorded_inline, unrecorded};

/// The `p`-quantile of `values` (nearest rank).
fn quantile(values: &mut [f64], p: f64) -> f64 {
    values.sort_by(f64::total_cmp);
    values[((values.len() - 1) as f64 * p).round() as usize]
}

/// Milliseconds `f` takes.
fn timed(f: impl FnOnce()) -> f64 {
    let start = Instant::now();
    f();
    start.elapsed().as_secs_f64() * 1e3
}

fn main() {
    // `cargo bench` passes `--bench`; a number is the rounds.
    let rounds = std::env::args()
        .skip(1)
        .find_map(|a| a.parse::<usize>().ok())
        .unwrap_or(100);
    let scenario = bundled("pd_ur16e_joint_move");
    let simulated_ms = harness::build::clock(&scenario).duration_ns as f64 / 1e6;
    let mut unrecorded_ms = Vec::with_capacity(rounds);
    let mut background = Vec::with_capacity(rounds);
    let mut inline = Vec::with_capacity(rounds);
    for _ in 0..rounds {
        let base = timed(|| unrecorded(&scenario));
        unrecorded_ms.push(base);
        background.push(timed(|| drop(recorded(&scenario))) / base);
        inline.push(timed(|| drop(recorded_inline(&scenario))) / base);
    }
    let base = quantile(&mut unrecorded_ms, 0.5);
    println!(
        "{rounds} rounds of pd_ur16e_joint_move ({simulated_ms} ms simulated): unrecorded median {base:.2} ms, {:.0}x real time",
        simulated_ms / base
    );
    for (name, ratios) in [
        ("recorded as `scenario run` does", &mut background),
        ("recorded on the master's thread", &mut inline),
    ] {
        let median = quantile(ratios, 0.5);
        println!(
            "{name}: {median:.3} x the unrecorded run before it (quartiles {:.3}-{:.3}), {:.0}x real time at the median unrecorded speed",
            quantile(ratios, 0.25),
            quantile(ratios, 0.75),
            simulated_ms / (base * median)
        );
    }
}
