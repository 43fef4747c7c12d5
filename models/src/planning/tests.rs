//! Tests of the planner as a whole: the analytic minimum time of a triple
//! integrator, the seed's §5.4 examples checked on dense samples of the
//! planned references, warm starts.

use super::*;
use crate::dynamics::inverse_dynamics;
use crate::reference::{Reference, ReferenceSample};

/// The minimum time of a rest-to-rest move of `distance` under |v| ≤ v,
/// |a| ≤ a, |j| ≤ j: the 7-segment jerk-limited profile. Accelerating from
/// rest to a peak velocity w takes T_a(w) = w/a + a/j when w·j ≥ a² (an
/// acceleration plateau), else 2√(w/j), and covers w·T_a/2 (the phase is
/// symmetric about its middle); with the cruise at v the move takes
/// 2T_a(v) + (distance − v T_a(v))/v, else 2T_a(w) with w·T_a(w) = distance
/// (found by bisection).
fn jerk_limited_minimum_time(distance: f64, v: f64, a: f64, j: f64) -> f64 {
    let accel_time = |w: f64| {
        if w * j >= a * a {
            w / a + a / j
        } else {
            2.0 * (w / j).sqrt()
        }
    };
    if v * accel_time(v) <= distance {
        return 2.0 * accel_time(v) + (distance - v * accel_time(v)) / v;
    }
    let (mut lo, mut hi) = (0.0, v);
    for _ in 0..200 {
        let w = 0.5 * (lo + hi);
        if w * accel_time(w) < distance {
            lo = w;
        } else {
            hi = w;
        }
    }
    2.0 * accel_time(0.5 * (lo + hi))
}

fn triple_integrator(degree: usize, distance: f64, v: f64, a: f64, j: f64) -> Problem<JerkArm> {
    let limits = JointLimits {
        velocity: Some(vec![v]),
        acceleration: Some(vec![a]),
        jerk: Some(vec![j]),
        ..Default::default()
    };
    let mut p = Problem::new(JerkArm::free(1, limits), degree);
    p.initial_state = vec![Some(0.0), Some(0.0), Some(0.0)];
    p.final_state = vec![Some(distance), Some(0.0), Some(0.0)];
    p.state_scales = vec![distance; 3];
    p.control_scales = vec![distance];
    p
}

#[test]
fn the_analytic_minimum_time_has_its_closed_forms() {
    // Cruise at v: 2(v/a + a/j) + (L − v(v/a + a/j))/v.
    assert!((jerk_limited_minimum_time(1.0, 1.0, 2.0, 10.0) - 1.7).abs() < 1e-12);
    // Neither v nor a reached: L = 2 j T³ with T = T_a/2, t_f = 4T.
    let t = (0.01f64 / 20.0).cbrt();
    assert!((jerk_limited_minimum_time(0.01, 1.0, 2.0, 10.0) - 4.0 * t).abs() < 1e-9);
}

#[test]
fn triple_integrator_reaches_the_jerk_limited_minimum_time() {
    // v, a and j all limit the move: 7 segments, t_f = 1.7 s.
    let (distance, v, a, j) = (1.0, 1.0, 2.0, 10.0);
    let exact = jerk_limited_minimum_time(distance, v, a, j);
    for degree in [30, 40] {
        let problem = triple_integrator(degree, distance, v, a, j);
        let solution = solve(
            &problem,
            Guess::StraightLine { tf_s: 10.0 },
            &PlanOptions::default(),
        )
        .unwrap();
        let r = &solution.report;
        eprintln!(
            "N = {degree}: t_f = {:.5} s (analytic {exact:.5} s), {} iterations, {:.1} ms, violation {:.1e} at / {:.1e} between knots",
            solution.tf_s,
            r.iterations,
            1e3 * r.solve_time_s,
            r.at_knots.max(),
            r.between_knots.max()
        );
        assert_eq!(r.status, Status::Converged, "{r:?}");
        // The transcription's optimum, before any refinement, is the
        // analytic minimum to within 1 %.
        let first = r.rounds[0].tf_s;
        assert!(
            (first - exact).abs() < 0.01 * exact,
            "N = {degree}: {first} vs {exact}"
        );
        // Refined, the limits hold between the knots too, and no plan within
        // its limits everywhere is shorter than the minimum.
        assert!(r.between_knots.max() <= 1e-3, "{r:?}");
        assert!(
            solution.tf_s >= exact * (1.0 - 1e-3),
            "N = {degree}: {} vs {exact}",
            solution.tf_s
        );
    }
}

/// The planned reference of `example`, checked on 2001 evenly spaced
/// samples (knots and between): the true clearance (no margin), the joint
/// limits and, where given, the tool acceleration and the torques by
/// Newton–Euler from the sampled q, q̇, q̈ — independently of the
/// transcription. Returns the solution and, per quantity, the largest
/// |value|/limit seen.
fn plan_and_check(example: &examples::Example) -> (Solution, Checked) {
    plan_and_check_with(example, &example.task.options())
}

/// [`plan_and_check`] with the planner's `options`.
fn plan_and_check_with(example: &examples::Example, options: &PlanOptions) -> (Solution, Checked) {
    let problem = example
        .task
        .problem(&example.robot, example.tool_m, &example.from, &example.to)
        .unwrap();
    let solution = solve(
        &problem,
        Guess::StraightLine {
            tf_s: example.task.initial_tf_s,
        },
        options,
    )
    .unwrap();
    let r = &solution.report;
    eprintln!(
        "t_f = {:.4} s, {:?}, {} iterations, {:.0} ms; violation at knots {:.1e}, between knots {:?}",
        solution.tf_s,
        r.status,
        r.iterations,
        1e3 * r.solve_time_s,
        r.at_knots.max(),
        r.between_knots
    );
    assert_eq!(r.status, Status::Converged, "{r:?}");
    assert!(r.at_knots.max() < 1e-5, "{:?}", r.at_knots);
    let trajectory = Trajectory::new(&problem, &solution);
    let cell = problem.model.workcell().unwrap();
    let dof = example.robot.dof();
    let task = &example.task;
    let mut sample = ReferenceSample::zeros(dof);
    let mut worst = vec![
        ("velocity", 0.0f64),
        ("acceleration", 0.0),
        ("jerk", 0.0),
        ("tcp_acceleration", 0.0),
        ("torque", 0.0),
    ];
    let mut clearance = f64::INFINITY;
    for i in 0..=2000 {
        trajectory
            .sample(solution.tf_s * i as f64 / 2000.0, &mut sample)
            .unwrap();
        clearance = clearance.min(cell.clearance_m(&sample.q));
        for (slot, (values, limits)) in [
            (&sample.qd, &task.velocity_limit_rad_per_s),
            (&sample.qdd, &task.acceleration_limit_rad_per_s2),
            (&sample.qddd, &task.jerk_limit_rad_per_s3),
        ]
        .into_iter()
        .enumerate()
        {
            if let Some(limits) = limits {
                for (v, l) in values.iter().zip(limits) {
                    worst[slot].1 = worst[slot].1.max(v.abs() / l);
                }
            }
        }
        if let Some(limit) = task.tcp_acceleration_limit_mps2 {
            let a = problem
                .model
                .tcp_acceleration(&sample.q, &sample.qd, &sample.qdd);
            worst[3].1 = worst[3].1.max(a.norm() / limit);
        }
        if let Some(limits) = &task.torque_limit_nm {
            let robot = &example.robot;
            let tau = inverse_dynamics(
                robot,
                &sample.q,
                &sample.qd,
                &sample.qdd,
                &robot.gravity_mps2,
            );
            for (t, l) in tau.iter().zip(limits) {
                worst[4].1 = worst[4].1.max(t.abs() / l);
            }
        }
    }
    eprintln!("clearance ≥ {clearance:.5} m; |value|/limit ≤ {worst:?}");
    assert!(
        clearance >= 0.0,
        "collision on the dense samples: {clearance} m"
    );
    (solution, Checked { worst, clearance })
}

/// What the dense samples of a plan showed.
struct Checked {
    /// Per quantity, the largest |value|/limit.
    worst: Vec<(&'static str, f64)>,
    /// The smallest true clearance (m).
    clearance: f64,
}

impl Checked {
    /// The largest |value|/limit of `quantity`.
    fn ratio(&self, quantity: &str) -> f64 {
        self.worst.iter().find(|(n, _)| *n == quantity).unwrap().1
    }
}

/// The figures the README's planning table gives for a plan.
struct Figures {
    tf_s: f64,
    iterations: Option<usize>,
    /// Largest |value|/limit allowed between the knots, per quantity.
    ratios: &'static [(&'static str, f64)],
    clearance_m: f64,
}

/// Asserts `figures` of the plan of `example`: t_f within 0.5 %, the
/// iterations exactly, each limit ratio and the clearance as stated.
fn assert_figures(name: &str, example: &examples::Example, figures: &Figures) {
    eprint!("{name}: ");
    let (solution, checked) = plan_and_check(example);
    assert!(
        (solution.tf_s / figures.tf_s - 1.0).abs() < 0.005,
        "{name}: t_f = {} s, the README says {} s",
        solution.tf_s,
        figures.tf_s
    );
    if let Some(iterations) = figures.iterations {
        assert_eq!(solution.report.iterations, iterations, "{name}: iterations");
    }
    for &(quantity, bound) in figures.ratios {
        let ratio = checked.ratio(quantity);
        assert!(
            ratio <= bound,
            "{name}: {quantity} reaches {ratio} of its limit, the README says ≤ {bound}"
        );
    }
    assert!(
        checked.clearance >= figures.clearance_m,
        "{name}: clearance {} m, the README says ≥ {} m",
        checked.clearance,
        figures.clearance_m
    );
}

#[test]
fn wafer_cases_plan_to_the_readmes_figures() {
    // The seed reports 10 s → ≈ 2.8 s (case 1) and ≈ 2.1 s (case 2) for its
    // own geometry; ours (examples.rs) gives the README's figures.
    let figures = [
        Figures {
            tf_s: 1.707,
            iterations: Some(18),
            ratios: &[("jerk", 1.001), ("tcp_acceleration", 1.001)],
            clearance_m: 0.0099,
        },
        Figures {
            tf_s: 2.551,
            iterations: Some(21),
            ratios: &[("jerk", 1.001), ("tcp_acceleration", 1.001)],
            clearance_m: 0.0134,
        },
    ];
    for (case, figures) in [1, 2].into_iter().zip(&figures) {
        assert_figures(
            &format!("wafer case {case}"),
            &examples::wafer_case(case),
            figures,
        );
    }
}

/// Wafer case `case` with μ = 0, the knots' solution alone (no
/// refinement): it converges to `tf_s`, the jerk at `jerk` of its limit
/// between the knots.
fn assert_unregularized(case: u8, tf_s: f64, jerk: f64) {
    let mut example = examples::wafer_case(case);
    example.task.regularization = 0.0;
    eprint!("wafer case {case}, μ = 0: ");
    let options = example.task.options().refinement(1, 1e-3);
    let (solution, checked) = plan_and_check_with(&example, &options);
    assert_eq!(solution.report.status, Status::Converged, "case {case}");
    assert!(
        (solution.tf_s / tf_s - 1.0).abs() < 0.005,
        "case {case}: t_f = {} s",
        solution.tf_s
    );
    let ratio = checked.ratio("jerk");
    assert!(
        (ratio / jerk - 1.0).abs() < 0.005,
        "case {case}: jerk at {ratio} of its limit"
    );
}

#[test]
fn without_regularization_a_wafer_plan_is_shorter_and_rings_between_the_knots() {
    // t_f 2.384 s against the regularized 2.557 s, the jerk up to 48 % over
    // its limit between the knots (README).
    assert_unregularized(2, 2.384, 1.48);
}

#[test]
fn without_regularization_wafer_case_1_converges_shorter_and_rings_between_the_knots() {
    // t_f 1.635 s against the regularized 1.704 s, the jerk up to 38 % over
    // its limit between the knots (README).
    assert_unregularized(1, 1.635, 1.38);
}

#[test]
fn ur16e_plans_around_the_obstacle_to_the_readmes_figures() {
    let figures = Figures {
        tf_s: 0.9373,
        iterations: Some(29),
        ratios: &[("velocity", 1.001), ("torque", 0.28)],
        clearance_m: 0.0053,
    };
    assert_figures("UR16e", &examples::ur16e_obstacle(), &figures);
}

/// A planner that kept the structure of a first plan gives a second
/// problem of the same structure the plan a fresh planner gives, to the
/// bit.
#[test]
fn a_planner_that_kept_its_structure_plans_as_a_fresh_one() {
    let (v, a, j) = (1.0, 2.0, 10.0);
    let guess = Guess::StraightLine { tf_s: 10.0 };
    let options = PlanOptions::default();
    let mut planner = Planner::default();
    planner
        .plan(&triple_integrator(20, 1.0, v, a, j), guess, &options)
        .unwrap();
    let moved = triple_integrator(20, 1.5, v, a, j);
    let kept = planner.plan(&moved, guess, &options).unwrap();
    let fresh = solve(&moved, guess, &options).unwrap();
    assert_eq!(kept.report.status, Status::Converged);
    assert_eq!(kept.tf_s.to_bits(), fresh.tf_s.to_bits());
    assert_eq!(kept.states, fresh.states);
    assert_eq!(kept.controls, fresh.controls);
    assert_eq!(kept.report.iterations, fresh.report.iterations);
}

#[test]
fn a_previous_solution_warm_starts_another_degree() {
    let (distance, v, a, j) = (1.0, 1.0, 2.0, 10.0);
    let coarse = solve(
        &triple_integrator(20, distance, v, a, j),
        Guess::StraightLine { tf_s: 10.0 },
        &PlanOptions::default(),
    )
    .unwrap();
    let fine_problem = triple_integrator(30, distance, v, a, j);
    let warm = solve(
        &fine_problem,
        Guess::Previous(&coarse),
        &PlanOptions::default(),
    )
    .unwrap();
    let cold = solve(
        &fine_problem,
        Guess::StraightLine { tf_s: 10.0 },
        &PlanOptions::default(),
    )
    .unwrap();
    assert_eq!(warm.report.status, Status::Converged);
    assert!(
        (warm.tf_s - cold.tf_s).abs() < 1e-3 * cold.tf_s,
        "{} vs {}",
        warm.tf_s,
        cold.tf_s
    );
    assert!(
        warm.report.iterations < cold.report.iterations,
        "{} vs {}",
        warm.report.iterations,
        cold.report.iterations
    );
}

#[test]
fn the_planned_reference_is_consistent_and_rests_outside_the_motion() {
    let problem = triple_integrator(30, 1.0, 1.0, 2.0, 10.0);
    let solution = solve(
        &problem,
        Guess::StraightLine { tf_s: 10.0 },
        &PlanOptions::default(),
    )
    .unwrap();
    let trajectory = Trajectory::new(&problem, &solution).starting_at(0.5);
    assert_eq!(
        (trajectory.start_s(), trajectory.end_s()),
        (0.5, 0.5 + solution.tf_s)
    );
    let mut s = ReferenceSample::zeros(1);
    trajectory.sample(0.2, &mut s).unwrap();
    assert!(s.q[0].abs() < 1e-12 && (s.qd[0], s.qddd[0]) == (0.0, 0.0));
    trajectory.sample(10.0, &mut s).unwrap();
    assert!((s.q[0] - 1.0).abs() < 1e-9 && s.qd[0] == 0.0);
    // Each derivative is the time derivative of the order below.
    let h = 1e-5;
    for t in [0.6, 0.9, 1.3, 1.9] {
        let at = |t: f64| {
            let mut s = ReferenceSample::zeros(1);
            trajectory.sample(t, &mut s).unwrap();
            [s.q[0], s.qd[0], s.qdd[0], s.qddd[0]]
        };
        let (lo, mid, hi) = (at(t - h), at(t), at(t + h));
        for k in 0..3 {
            let numeric = (hi[k] - lo[k]) / (2.0 * h);
            assert!(
                (numeric - mid[k + 1]).abs() < 1e-4 * (1.0 + mid[k + 1].abs()),
                "t = {t}, order {k}"
            );
        }
    }
}

#[test]
fn bad_tasks_name_their_setting() {
    let e = examples::wafer_case(1);
    let problem = |task: &ArmTask| task.problem(&e.robot, e.tool_m, &e.from, &e.to).map(|_| ());
    let mut task = e.task.clone();
    task.robot_spheres[0].link = 4;
    assert_eq!(problem(&task).unwrap_err().field, "robot_spheres");
    let mut task = e.task.clone();
    task.jerk_limit_rad_per_s3 = Some(vec![20.0; 2]);
    assert_eq!(problem(&task).unwrap_err().field, "jerk_limit_rad_per_s3");
    let mut task = e.task.clone();
    task.obstacles.push(Sphere {
        center_m: [0.70, 0.10, 0.0],
        radius_m: 0.05,
    });
    let err = problem(&task).unwrap_err();
    assert_eq!(err.field, "obstacles", "{err}");
    let mut task = e.task.clone();
    task.degree = 2;
    assert_eq!(problem(&task).unwrap_err().field, "degree");
}
