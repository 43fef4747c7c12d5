//! Solve time of the time-optimal planner (seed ch. 5): the wafer robot's
//! test cases 1 and 2 and the UR16e around its obstacle (the numbers of
//! `models::planning::examples`, the bundled `scenarios/plan_*.toml`), each
//! from the straight-line guess with t_f = 10 s, and a warm re-plan of
//! wafer case 1: its goal moved by 1 % of the travel, started from the
//! original solution and its multipliers, on the [`Planner`] that solved
//! the original (which keeps the KKT matrix's analysis). The seed reports 0.6 s (case 1) and
//! 0.9 s (case 2) with CasADi + IPOPT for its own geometry, after a 2.6 s
//! one-time initialization of the automatic differentiation (which this
//! planner does not need).
//!
//! `cargo bench -p models --no-default-features --bench planning`

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use models::planning::examples::{self, Example};
use models::planning::{Guess, Planner, solve};

fn straight_line(example: &Example) -> impl Fn() -> f64 + '_ {
    let problem = example
        .task
        .problem(&example.robot, example.tool_m, &example.from, &example.to)
        .unwrap();
    let options = example.task.options();
    move || {
        let guess = Guess::StraightLine {
            tf_s: example.task.initial_tf_s,
        };
        solve(black_box(&problem), guess, &options).unwrap().tf_s
    }
}

fn planning(c: &mut Criterion) {
    let mut group = c.benchmark_group("plan");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(30));
    let cases = [
        ("wafer_case1_n30", examples::wafer_case(1)),
        ("wafer_case2_n30", examples::wafer_case(2)),
        ("ur16e_obstacle_n16", examples::ur16e_obstacle()),
    ];
    for (name, example) in &cases {
        let run = straight_line(example);
        group.bench_function(*name, |b| b.iter(&run));
    }
    let example = examples::wafer_case(1);
    let problem = example
        .task
        .problem(&example.robot, example.tool_m, &example.from, &example.to)
        .unwrap();
    let options = example.task.options();
    let mut planner = Planner::default();
    let previous = planner
        .plan(&problem, Guess::StraightLine { tf_s: 10.0 }, &options)
        .unwrap();
    let moved: Vec<f64> = example
        .from
        .iter()
        .zip(&example.to)
        .map(|(from, to)| to + 0.01 * (to - from))
        .collect();
    let replan = example
        .task
        .problem(&example.robot, example.tool_m, &example.from, &moved)
        .unwrap();
    group.bench_function("wafer_case1_n30_warm_goal_moved_1pct", |b| {
        b.iter(|| {
            planner
                .plan(black_box(&replan), Guess::Previous(&previous), &options)
                .unwrap()
                .tf_s
        })
    });
    group.finish();
}

criterion_group!(benches, planning);
criterion_main!(benches);
