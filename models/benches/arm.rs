//! The ODE flexible-joint arm (Spong's model, `models::ode::Rk84`) of the
//! UR16e preset: one substep, and one 1 ms step in the substeps its
//! stiffness needs (ω_max·h ≤ 3.6, see `FlexibleJointArm::substeps`; one for
//! this arm). Steps per second of the latter divided by 1000 is the
//! real-time factor at 1 kHz. Each substep evaluates the rigid forward
//! dynamics eight times; `ur16e_dynamics` times
//! one such evaluation on a reused `dynamics::Workspace` (what the plant
//! does) and by the allocating free function.
//!
//! `cargo bench -p models --bench arm`

use std::hint::black_box;

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use models::Plant;
use models::dynamics::{Workspace, forward_dynamics, gravity_torque};
use models::plant::FlexibleJointArm;
use models::robot::presets;

/// The UR16e at a loaded pose, swinging about it: held by τ = g(q₀) (the
/// arm starts at the spring deflection that holds it) from an initial rate
/// of 0.3 rad/s on every link and motor.
fn swinging_arm() -> (FlexibleJointArm, Vec<f64>) {
    let robot = presets::ur16e();
    let q0 = [0.3, -1.0, 1.2, -0.5, 1.0, 0.3];
    let mut arm = FlexibleJointArm::new(&robot, &q0).expect("the preset is valid");
    let mut out = arm.outputs().zeros();
    arm.output(&mut out);
    let theta = out[arm.outputs().range("theta").expect("a theta port")].to_vec();
    arm.set_state(&q0, &[0.3; 6], &theta, &[0.3; 6]);
    (arm, gravity_torque(&robot, &q0))
}

fn arm(c: &mut Criterion) {
    let (arm, hold) = swinging_arm();
    let dt = 1e-3;
    let substeps = arm.substeps(dt);
    let omega_max = arm
        .natural_frequencies_rad_s()
        .last()
        .copied()
        .unwrap_or(0.0);
    eprintln!(
        "UR16e ODE arm: ω_max = {omega_max:.0} rad/s, {substeps} Rk84 substeps per 1 ms step \
         (ω_max h = {:.2})",
        omega_max * dt / substeps as f64
    );
    let mut group = c.benchmark_group("ur16e_ode_arm");
    group.throughput(Throughput::Elements(1));
    group.bench_function("substep", |b| {
        b.iter_batched_ref(
            || arm.clone(),
            |a| a.step(black_box(&hold), dt / substeps as f64).unwrap(),
            BatchSize::SmallInput,
        )
    });
    group.bench_function("step_1ms", |b| {
        b.iter_batched_ref(
            || arm.clone(),
            |a| a.step(black_box(&hold), dt).unwrap(),
            BatchSize::SmallInput,
        )
    });
    group.finish();
}

fn dynamics(c: &mut Criterion) {
    let robot = presets::ur16e();
    let q = [0.3, -1.0, 1.2, -0.5, 1.0, 0.3];
    let qd = [0.3; 6];
    let tau = gravity_torque(&robot, &q);
    let mut group = c.benchmark_group("ur16e_dynamics");
    group.throughput(Throughput::Elements(1));
    let mut workspace = Workspace::new(&robot);
    let mut qdd = [0.0; 6];
    group.bench_function("forward_dynamics_workspace", |b| {
        b.iter(|| {
            assert!(workspace.forward_dynamics(
                black_box(&q),
                black_box(&qd),
                black_box(&tau),
                &mut qdd
            ));
            qdd
        })
    });
    group.bench_function("forward_dynamics_free", |b| {
        b.iter(|| forward_dynamics(&robot, black_box(&q), black_box(&qd), black_box(&tau)))
    });
    group.finish();
}

criterion_group!(benches, arm, dynamics);
criterion_main!(benches);
