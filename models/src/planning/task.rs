//! An arm's planning task as a scenario file writes it (its `[plan]`
//! table), the problem it makes for a robot between two configurations,
//! and that problem solved once, on first use.

use std::sync::OnceLock;

use serde::{Deserialize, Serialize};

use super::arm::{JerkArm, JointLimits};
use super::problem::{Bound, Problem};
use super::solver::{Guess, PlanOptions, Solution, solve};
use super::trajectory::Trajectory;
use super::workcell::{Aabb, LinkSphere, Sphere, Workcell};
use crate::robot::Robot;

/// A time-optimal, rest-to-rest planning task for an arm, planned with
/// [`JerkArm`]: the transcription's degree, limits, the workcell's spheres
/// and the solver's start. Per-joint limits have one entry per joint; a limit
/// left out is no limit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmTask {
    /// The degree N of the transcription: N + 1 Chebyshev–Lobatto knots.
    pub degree: usize,
    /// The guessed t_f of the straight-line start (s; seed: 10 s).
    #[serde(default = "ten")]
    pub initial_tf_s: f64,
    /// The largest t_f allowed (s).
    #[serde(default = "hundred")]
    pub max_tf_s: f64,
    /// The regularization weight μ of ∫ Σ (u_j/s_j)² dt, s_j the control
    /// limits.
    #[serde(default)]
    pub regularization: f64,
    /// Lower joint limits (rad).
    pub position_min_rad: Option<Vec<f64>>,
    /// Upper joint limits (rad).
    pub position_max_rad: Option<Vec<f64>>,
    /// |q̇| (rad/s).
    pub velocity_limit_rad_per_s: Option<Vec<f64>>,
    /// |q̈| (rad/s²).
    pub acceleration_limit_rad_per_s2: Option<Vec<f64>>,
    /// |q⃛| (rad/s³).
    pub jerk_limit_rad_per_s3: Option<Vec<f64>>,
    /// |τ| (N·m), τ of the rigid-body dynamics (Newton–Euler).
    pub torque_limit_nm: Option<Vec<f64>>,
    /// |τ̇| (N·m/s).
    pub torque_rate_limit_nm_per_s: Option<Vec<f64>>,
    /// ‖a_tcp‖ (m/s²), the tool-centre point's acceleration.
    pub tcp_acceleration_limit_mps2: Option<f64>,
    /// Clearance demanded beyond contact at the knots (m).
    #[serde(default)]
    pub collision_margin_m: f64,
    /// The box every robot sphere stays in.
    pub workspace: Option<Aabb>,
    /// Obstacle spheres (and spheres of the workspace boundary).
    #[serde(default)]
    pub obstacles: Vec<Sphere>,
    /// The spheres that cover the robot's links.
    #[serde(default)]
    pub robot_spheres: Vec<LinkSphere>,
    /// At most this many interior-point iterations per solve.
    #[serde(default = "hundred_iterations")]
    pub max_iterations: usize,
}

fn ten() -> f64 {
    10.0
}

fn hundred() -> f64 {
    100.0
}

fn hundred_iterations() -> usize {
    100
}

/// A task setting that is not allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("`{field}`: {message}; allowed: {allowed}")]
pub struct TaskError {
    /// The setting, as the task's field name (`robot_spheres`, …).
    pub field: &'static str,
    /// What is wrong.
    pub message: String,
    /// What is allowed.
    pub allowed: String,
}

fn fail<T>(
    field: &'static str,
    message: impl Into<String>,
    allowed: impl Into<String>,
) -> Result<T, TaskError> {
    Err(TaskError {
        field,
        message: message.into(),
        allowed: allowed.into(),
    })
}

/// Per-joint limits: `dof` finite numbers > 0.
fn limits(
    field: &'static str,
    values: &Option<Vec<f64>>,
    dof: usize,
) -> Result<Option<Vec<f64>>, TaskError> {
    let Some(values) = values else {
        return Ok(None);
    };
    if values.len() != dof {
        return fail(
            field,
            format!("{} values for {dof} joints", values.len()),
            format!("an array of {dof} numbers"),
        );
    }
    if values.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        return fail(field, format!("{values:?}"), "finite numbers > 0");
    }
    Ok(Some(values.clone()))
}

impl ArmTask {
    /// The planner's options of the task (its iteration limit; the rest
    /// default).
    pub fn options(&self) -> PlanOptions {
        PlanOptions::default().max_iterations(self.max_iterations)
    }

    /// The workcell of `robot` with tool `tool_m` and the task's spheres,
    /// every sphere checked.
    fn workcell(&self, robot: &Robot, tool_m: [f64; 3]) -> Result<Workcell, TaskError> {
        let dof = robot.dof();
        for s in &self.robot_spheres {
            if !(1..=dof).contains(&s.link) {
                return fail(
                    "robot_spheres",
                    format!("link {}", s.link),
                    format!("a link 1 … {dof}"),
                );
            }
            if !(s.along.is_finite() && s.radius_m.is_finite() && s.radius_m > 0.0) {
                return fail(
                    "robot_spheres",
                    format!("{s:?}"),
                    "a finite `along` and a radius > 0",
                );
            }
        }
        for o in &self.obstacles {
            if !(o.center_m.iter().all(|c| c.is_finite())
                && o.radius_m.is_finite()
                && o.radius_m > 0.0)
            {
                return fail(
                    "obstacles",
                    format!("{o:?}"),
                    "a finite centre and a radius > 0",
                );
            }
        }
        if let Some(b) = &self.workspace
            && (0..3)
                .any(|a| b.min_m[a].is_nan() || b.max_m[a].is_nan() || b.min_m[a] >= b.max_m[a])
        {
            return fail(
                "workspace",
                format!("{b:?}"),
                "min_m < max_m on every axis (±inf for open sides)",
            );
        }
        if !(self.collision_margin_m.is_finite() && self.collision_margin_m >= 0.0) {
            return fail(
                "collision_margin_m",
                format!("{}", self.collision_margin_m),
                "a finite number ≥ 0 (m)",
            );
        }
        Ok(Workcell {
            robot: robot.clone(),
            tool_m,
            robot_spheres: self.robot_spheres.clone(),
            obstacles: self.obstacles.clone(),
            workspace: self.workspace,
            margin_m: self.collision_margin_m,
        })
    }

    /// The problem of moving `robot` (tool-centre point `tool_m`) from rest
    /// at `from` to rest at `to` in least time under the task.
    pub fn problem(
        &self,
        robot: &Robot,
        tool_m: [f64; 3],
        from: &[f64],
        to: &[f64],
    ) -> Result<Problem<JerkArm>, TaskError> {
        let dof = robot.dof();
        if !(4..=200).contains(&self.degree) {
            return fail("degree", format!("{}", self.degree), "an integer 4 … 200");
        }
        if !(self.initial_tf_s.is_finite() && self.initial_tf_s > 0.0) {
            return fail(
                "initial_tf_s",
                format!("{}", self.initial_tf_s),
                "a number > 0 (s)",
            );
        }
        if !(self.max_tf_s.is_finite() && self.max_tf_s >= self.initial_tf_s) {
            return fail(
                "max_tf_s",
                format!("{}", self.max_tf_s),
                "a finite number ≥ initial_tf_s (s)",
            );
        }
        if !(self.regularization.is_finite() && self.regularization >= 0.0) {
            return fail(
                "regularization",
                format!("{}", self.regularization),
                "a number ≥ 0",
            );
        }
        if self.max_iterations == 0 {
            return fail("max_iterations", "0", "an integer ≥ 1");
        }
        for (name, q) in [("from", from), ("to", to)] {
            if q.len() != dof || q.iter().any(|v| !v.is_finite()) {
                return fail(
                    name,
                    format!("{} angles for {dof} joints", q.len()),
                    format!("{dof} finite angles (rad)"),
                );
            }
        }
        let limits = JointLimits {
            velocity: limits(
                "velocity_limit_rad_per_s",
                &self.velocity_limit_rad_per_s,
                dof,
            )?,
            acceleration: limits(
                "acceleration_limit_rad_per_s2",
                &self.acceleration_limit_rad_per_s2,
                dof,
            )?,
            jerk: limits("jerk_limit_rad_per_s3", &self.jerk_limit_rad_per_s3, dof)?,
            torque: limits("torque_limit_nm", &self.torque_limit_nm, dof)?,
            torque_rate: limits(
                "torque_rate_limit_nm_per_s",
                &self.torque_rate_limit_nm_per_s,
                dof,
            )?,
        };
        if let Some(a) = self.tcp_acceleration_limit_mps2
            && !(a.is_finite() && a > 0.0)
        {
            return fail(
                "tcp_acceleration_limit_mps2",
                format!("{a}"),
                "a number > 0 (m/s²)",
            );
        }
        let positions = self.position_bounds(dof, from, to)?;
        let workcell = self.workcell(robot, tool_m)?;
        for (name, q) in [("from", from), ("to", to)] {
            let clearance = workcell.clearance_m(q);
            if clearance < self.collision_margin_m {
                return fail(
                    "obstacles",
                    format!("the arm at `{name}` has a clearance of {clearance:.4} m"),
                    format!(
                        "end configurations clear of every sphere and face by collision_margin_m = {} m",
                        self.collision_margin_m
                    ),
                );
            }
        }
        // Positions and their ζ-derivatives (which the time scaling keeps
        // of the size of the move whatever t_f) on the scale of the largest
        // move.
        let travel = from
            .iter()
            .zip(to)
            .fold(0.1f64, |m, (a, b)| m.max((b - a).abs()));
        let rest = |q: &[f64]| -> Vec<Option<f64>> {
            let mut x: Vec<Option<f64>> = q.iter().map(|&v| Some(v)).collect();
            x.extend(std::iter::repeat_n(Some(0.0), 2 * dof));
            x
        };
        let mut p = Problem::new(
            JerkArm::new(workcell, limits, self.tcp_acceleration_limit_mps2),
            self.degree,
        );
        p.state_bounds = [positions, vec![Bound::FREE; 2 * dof]].concat();
        p.state_scales = vec![travel; 3 * dof];
        p.control_scales = vec![travel; dof];
        p.initial_state = rest(from);
        p.final_state = rest(to);
        p.final_time = Bound::between(1e-3, self.max_tf_s);
        p.regularization = self.regularization;
        Ok(p)
    }

    /// The joint-position bounds, with `from` and `to` inside them.
    fn position_bounds(
        &self,
        dof: usize,
        from: &[f64],
        to: &[f64],
    ) -> Result<Vec<Bound>, TaskError> {
        let side = |field: &'static str,
                    values: &Option<Vec<f64>>,
                    default: f64|
         -> Result<Vec<f64>, TaskError> {
            match values {
                None => Ok(vec![default; dof]),
                Some(v) if v.len() == dof && v.iter().all(|x| !x.is_nan()) => Ok(v.clone()),
                Some(v) => fail(
                    field,
                    format!("{v:?}"),
                    format!("an array of {dof} angles (rad)"),
                ),
            }
        };
        let lo = side(
            "position_min_rad",
            &self.position_min_rad,
            f64::NEG_INFINITY,
        )?;
        let hi = side("position_max_rad", &self.position_max_rad, f64::INFINITY)?;
        let bounds: Vec<Bound> = lo
            .iter()
            .zip(&hi)
            .map(|(&l, &h)| Bound::between(l, h))
            .collect();
        for (j, b) in bounds.iter().enumerate() {
            if !(b.lo <= from[j] && from[j] <= b.hi && b.lo <= to[j] && to[j] <= b.hi) {
                return fail(
                    "position_min_rad",
                    format!(
                        "joint {} moves from {} to {} outside [{}, {}]",
                        j + 1,
                        from[j],
                        to[j],
                        b.lo,
                        b.hi
                    ),
                    "joint limits that hold `from` and `to`",
                );
            }
        }
        Ok(bounds)
    }
}

/// A solved plan: the transcription's solution and the joint motion.
#[derive(Debug, Clone, PartialEq)]
pub struct Planned {
    /// The solution with its report.
    pub solution: Solution,
    /// The interpolated joint motion, starting at t = 0.
    pub trajectory: Trajectory,
}

/// An arm's planning problem, solved once on first use from the straight
/// line with the task's guessed t_f: building one is cheap, so a scenario
/// can be read and checked without planning it.
#[derive(Debug)]
pub struct ArmPlan {
    problem: Problem<JerkArm>,
    initial_tf_s: f64,
    options: PlanOptions,
    planned: OnceLock<Planned>,
}

impl ArmPlan {
    /// The plan of `task` for `robot` from `from` to `to` (see
    /// [`ArmTask::problem`]).
    pub fn new(
        task: &ArmTask,
        robot: &Robot,
        tool_m: [f64; 3],
        from: &[f64],
        to: &[f64],
    ) -> Result<Self, TaskError> {
        Ok(ArmPlan {
            problem: task.problem(robot, tool_m, from, to)?,
            initial_tf_s: task.initial_tf_s,
            options: task.options(),
            planned: OnceLock::new(),
        })
    }

    /// The problem.
    pub fn problem(&self) -> &Problem<JerkArm> {
        &self.problem
    }

    /// The solved plan, solving it on the first call.
    pub fn planned(&self) -> &Planned {
        self.planned.get_or_init(|| {
            let guess = Guess::StraightLine {
                tf_s: self.initial_tf_s,
            };
            let solution = solve(&self.problem, guess, &self.options)
                .expect("an arm task's problem and straight-line guess are valid by construction");
            Planned {
                trajectory: Trajectory::new(&self.problem, &solution),
                solution,
            }
        })
    }
}
