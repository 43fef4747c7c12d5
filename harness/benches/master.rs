//! The master loop with the analytic flexible joint: ticks per second with
//! recording on (to memory and to a file), against the same run observed by
//! nothing, in the same process.
//!
//! `cargo bench -p harness --bench master`

mod common;

use std::io::Cursor;

use common::{built, bundled, info, recorded, recorded_inline, unrecorded};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use harness::build;
use harness::cosim::simulate;
use harness::record::Recorder;

fn master(c: &mut Criterion) {
    let scenario = bundled("pd_step_flexible_joint");
    let ticks = build::clock(&scenario).duration_ns / build::clock(&scenario).step_ns + 1;
    let mut group = c.benchmark_group("master_3s_flexible_joint_pd");
    group.throughput(Throughput::Elements(ticks));
    group.sample_size(20);
    group.bench_function("no_recording", |b| b.iter(|| unrecorded(&scenario)));
    group.bench_function("recording_to_memory", |b| {
        b.iter(|| {
            let mut run = built(&scenario);
            let layouts = build::recorded_layouts(&run);
            let mut recorder =
                Recorder::new(Cursor::new(Vec::new()), &layouts, &[], &info()).unwrap();
            let outcome = simulate(&mut run, &mut recorder);
            recorder
                .finish(0, &serde_json::json!({}), &outcome)
                .unwrap()
        })
    });
    let dir = tempfile::tempdir().unwrap();
    let mut n = 0;
    group.bench_function("recording_to_file", |b| {
        b.iter(|| {
            n += 1;
            let mut run = built(&scenario);
            let layouts = build::recorded_layouts(&run);
            let path = dir.path().join(format!("{n}.mcap"));
            let mut recorder = Recorder::create(&path, &layouts, &[], &info()).unwrap();
            let outcome = simulate(&mut run, &mut recorder);
            recorder
                .finish(0, &serde_json::json!({}), &outcome)
                .unwrap();
            std::fs::remove_file(path).unwrap();
        })
    });
    group.finish();
}

/// The 6-axis UR16e under PD for 3 s at 1 kHz with recording on (to
/// memory), on the Spong ODE and on rapier: ticks per second, and with it
/// the real-time factor (ticks/s ÷ 1000). `<scenario>` records as `scenario
/// run` does, on a thread of its own ([`BackgroundRecorder`]);
/// `<scenario>/recording_inline` on the master's thread, and
/// `<scenario>/no_recording` not at all.
fn six_axis(c: &mut Criterion) {
    let mut group = c.benchmark_group("six_axis_ur16e_3s_recording");
    group.sample_size(20);
    for name in ["pd_ur16e_joint_move", "rapier_ur16e_joint_move"] {
        let scenario = bundled(name);
        let clock = build::clock(&scenario);
        group.throughput(Throughput::Elements(clock.duration_ns / clock.step_ns + 1));
        group.bench_function(name, |b| b.iter(|| recorded(&scenario)));
        group.bench_function(format!("{name}/recording_inline"), |b| {
            b.iter(|| recorded_inline(&scenario))
        });
        group.bench_function(format!("{name}/no_recording"), |b| {
            b.iter(|| unrecorded(&scenario))
        });
    }
    group.finish();
}

criterion_group!(benches, master, six_axis);
criterion_main!(benches);
