//! Design time of a specified-insensitivity shaper (seed eq. 3.9): 5
//! impulses over a ±20 % band with 50 frequency samples, against the closed
//! forms of ZV and ZVD in the same process.
//!
//! `cargo bench -p models --bench shaping`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use models::shaping::Mode;
use models::shaping::design::{SiSpec, si, zvd};

fn design(c: &mut Criterion) {
    let mode = Mode::from_hz(2.55, 0.04);
    let spec = SiSpec {
        band_rad_s: (0.8 * mode.omega_rad_s, 1.2 * mode.omega_rad_s),
        damping: 0.04,
        v_max: 0.05,
        impulses: 5,
        samples: 50,
    };
    let mut group = c.benchmark_group("shaper_design");
    group.bench_function("si_5_impulses_50_samples_pm20pct", |b| {
        b.iter(|| si(black_box(&spec)).unwrap())
    });
    group.bench_function("zvd_closed_form", |b| {
        b.iter(|| zvd(black_box(mode)).unwrap())
    });
    group.finish();
}

criterion_group!(benches, design);
criterion_main!(benches);
