//! One controller sample of the UR16e (6 joints) in the middle of a move,
//! per law: motor-side PD, rigid computed torque, backstepping (seed eq.
//! 2.6) and neuroadaptive backstepping (eq. 2.7–2.10) with U = 16 … 256
//! RBF units placed by the initial training stage (§2.3) along the move.
//! The target is ≤ 20 µs per sample for the neuroadaptive law at U = 64.
//!
//! `cargo bench -p models --no-default-features --bench control`

use std::hint::black_box;
use std::sync::Arc;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use models::control::{
    AdaptationGains, Backstepping, BacksteppingGains, ComputedTorque, ComputedTorqueGains,
    GravityCompensation, Neuroadaptive, Pd, PdGains, Stateful, TrainingOptions,
    planned_augmented_state, train,
};
use models::plant::{ArmGravity, FlexibleJointArm};
use models::reference::{Quintic, Reference, ReferenceSample, RestToRest};
use models::robot::{Robot, presets};
use models::{ControlInput, Controller, Plant, Signals};

/// The move of `scenarios/ctrl_ur16e_*.toml`.
fn reference() -> RestToRest<Quintic> {
    RestToRest::new(
        vec![0.0, -1.2, 1.2, -1.57, -1.57, 0.0],
        vec![0.8, -0.7, 0.6, -1.2, -1.2, 0.5],
        0.0,
        Quintic::new(1.5),
    )
}

/// The arm's outputs and the reference half-way through the move.
fn mid_move(robot: &Robot) -> (FlexibleJointArm, Vec<f64>, ReferenceSample) {
    let mut sample = ReferenceSample::zeros(6);
    reference().sample(0.75, &mut sample).unwrap();
    let mut arm = FlexibleJointArm::new(robot, &sample.q).expect("a valid preset");
    let mut x = vec![0.0; 42];
    planned_augmented_state(robot, &sample, &mut x);
    arm.set_state(&x[18..24], &x[30..36], &x[24..30], &x[36..42]);
    let mut out = arm.outputs().zeros();
    arm.output(&mut out);
    (arm, out, sample)
}

fn backstepping(robot: &Robot) -> Backstepping {
    let gains = BacksteppingGains {
        lambda: vec![20.0; 6],
        kr: vec![62.0, 102.0, 24.0, 0.94, 0.17, 0.017],
        kz: vec![100.0; 6],
        ks: vec![200.0, 200.0, 100.0, 40.0, 40.0, 40.0],
    };
    Backstepping::new(robot.clone(), gains)
}

fn neuroadaptive(robot: &Robot, neurons: usize) -> Neuroadaptive {
    let reference = reference();
    let mut sample = ReferenceSample::zeros(6);
    let samples: Vec<Vec<f64>> = (0..=1500)
        .map(|k| {
            reference.sample(k as f64 * 1e-3, &mut sample).unwrap();
            let mut x = vec![0.0; 42];
            planned_augmented_state(robot, &sample, &mut x);
            x
        })
        .collect();
    let options = TrainingOptions {
        neurons,
        ..TrainingOptions::default()
    };
    let network = train(&samples, 6, &options)
        .expect("a move to train on")
        .network;
    let gains = AdaptationGains {
        kappa1: vec![10.0; 6],
        kappa2: vec![10.0; 6],
        f1: 5.0,
        f2: 5.0,
        gamma1: 0.1,
        gamma2: 0.1,
        filter_rad_s: 50.0,
    };
    Neuroadaptive::new(backstepping(robot), network, gains)
}

/// One `update` of `controller` at the mid-move state, the time advancing
/// by 1 ms per sample.
fn sample(c: &mut Criterion, group: &str, id: BenchmarkId, mut controller: Box<dyn Controller>) {
    let robot = presets::ur16e();
    let (arm, out, reference) = mid_move(&robot);
    let mut tau = controller.command_layout().zeros();
    let mut internal = controller.internal_layout().zeros();
    let mut t_s = 0.0;
    c.benchmark_group(group).bench_function(id, |b| {
        b.iter(|| {
            t_s += 1e-3;
            let input = ControlInput {
                t_s,
                reference: &reference,
                measurement: Signals::new(arm.outputs(), black_box(&out)),
            };
            controller
                .update(&input, &mut tau, &mut internal)
                .expect("a finite command");
            black_box(&tau);
        })
    });
}

fn laws(c: &mut Criterion) {
    let robot = presets::ur16e();
    let stiffness = robot
        .joints
        .iter()
        .map(|j| j.drive.stiffness_nm_per_rad)
        .collect();
    let pd = Pd::new(
        PdGains {
            kp: vec![4000.0, 4000.0, 2000.0, 800.0, 800.0, 800.0],
            kd: vec![180.0, 180.0, 90.0, 35.0, 35.0, 35.0],
        },
        Some(GravityCompensation {
            gravity: Arc::new(ArmGravity::new(robot.clone())),
            stiffness_nm_per_rad: stiffness,
        }),
    );
    let ct = ComputedTorque::new(
        robot.clone(),
        ComputedTorqueGains {
            kp: vec![400.0; 6],
            kd: vec![40.0; 6],
        },
    );
    let id = |name: &str| BenchmarkId::new(name, "ur16e");
    sample(c, "control_sample", id("pd"), Box::new(Stateful::new(pd)));
    sample(
        c,
        "control_sample",
        id("computed_torque"),
        Box::new(Stateful::new(ct)),
    );
    let bs = backstepping(&robot);
    sample(
        c,
        "control_sample",
        id("backstepping"),
        Box::new(Stateful::new(bs)),
    );
    for neurons in [16, 32, 64, 128, 256] {
        let law = neuroadaptive(&robot, neurons);
        let id = BenchmarkId::new("neuroadaptive_ur16e", neurons);
        sample(c, "control_sample", id, Box::new(Stateful::new(law)));
    }
}

criterion_group!(benches, laws);
criterion_main!(benches);
