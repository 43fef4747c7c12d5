//! The planner: the transcription (seed §5.3) solved as one nonlinear
//! program by the interior-point method of [`crate::nlp`], then checked
//! between the knots and refined until its limits hold there too.
//!
//! ```text
//! z ← the guess (a straight line, or a previous solution with its
//!     multipliers: a warm start at a small barrier parameter)
//! margins ← none (a warm start: the previous solution's)
//! repeat:
//!     z ← the NLP's solution from z, every constraint moved in by its margin
//!         (a round before the last ends early where, once its optimality
//!         error is below 10⁻⁵, the check below already fails)
//!     sample the interpolated solution at evenly spaced times between the
//!         knots; stop when every constraint holds there within the
//!         refinement tolerance (10⁻³ of its scale), or after the last round
//!     margin of each constraint exceeded between the knots += 1.5 × its excess
//! ```
//!
//! The seed names two remedies for limits exceeded between the knots:
//! tighter limits and more knots. Tighter limits at the knots keep the
//! problem's size, and so its KKT pattern and factorization cost, and the
//! refined solve starts warm from the last one; more knots would grow the
//! dense collocation blocks with N². A margin changes t_f by about what
//! the interpolation overshoots: +0.2 % on wafer case 1, +2.9 % on the
//! UR16e (17 knots), −0.2 % on case 2, where the cost's regularization
//! trades the limited jerk for time. A solution refined at margin m overshoots
//! again by about two thirds of its excess at m = 0 (measured on wafer
//! case 1: five rounds with margin += excess); 1.5 × the excess ends in
//! two or three rounds on every bundled plan.

use std::time::Instant;

use super::chebyshev::Grid;
use super::problem::{Model, Problem};
use super::transcribed::{Margins, Transcribed};
use super::transcription::Transcription;
use crate::nlp::{self, Multipliers, Start};

/// How the planner iterates.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanOptions {
    max_iterations: usize,
    tolerance: f64,
    dense_samples: usize,
    refinement_rounds: usize,
    refinement_tolerance: f64,
}

impl Default for PlanOptions {
    fn default() -> Self {
        PlanOptions {
            max_iterations: 300,
            tolerance: 1e-8,
            dense_samples: 500,
            refinement_rounds: 6,
            refinement_tolerance: 1e-3,
        }
    }
}

impl PlanOptions {
    /// At most this many interior-point iterations per solve (default 300).
    pub fn max_iterations(mut self, n: usize) -> Self {
        self.max_iterations = n;
        self
    }

    /// The interior-point method's optimality and feasibility tolerance
    /// (default 10⁻⁸; feasibility as a fraction of each constraint's scale).
    pub fn tolerance(mut self, tolerance: f64) -> Self {
        self.tolerance = tolerance;
        self
    }

    /// How many evenly spaced times the solution is checked at between the
    /// knots (default 500).
    pub fn dense_samples(mut self, n: usize) -> Self {
        self.dense_samples = n;
        self
    }

    /// At most `rounds` solves in all (default 6; 1: no refinement), until
    /// every constraint holds between the knots within `tolerance` of its
    /// scale (default 10⁻³).
    pub fn refinement(mut self, rounds: usize, tolerance: f64) -> Self {
        self.refinement_rounds = rounds.max(1);
        self.refinement_tolerance = tolerance;
        self
    }
}

/// Where the iterations start.
#[derive(Debug, Clone, Copy)]
pub enum Guess<'a> {
    /// A straight line in joint space from the initial to the final
    /// positions, timed by the degree-7 rest-to-rest polynomial
    /// s(τ) = 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷ over `tf_s` (seed §5.4: t_f = 10 s);
    /// the model makes its state and control from that joint motion.
    StraightLine {
        /// The guessed final time (s).
        tf_s: f64,
    },
    /// A previous solution (warm start), interpolated onto this grid when
    /// its degree differs. On the same grid its multipliers and margins
    /// are taken too, and the barrier parameter starts small.
    Previous(&'a Solution),
}

/// How the solve ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Status {
    /// Optimal within the tolerances (at the knots; [`Report::max_violation`]
    /// says how well between them).
    Converged,
    /// No point meets the constraints: the restoration phase ended at a
    /// local minimum of the violation.
    Infeasible,
    /// The iteration limit came first.
    MaxIterations,
    /// The interior-point method failed numerically (the message says how).
    Failed(String),
}

impl Status {
    /// The status as a word: `converged`, `infeasible`, `max_iterations`
    /// or `failed`.
    pub fn as_str(&self) -> &'static str {
        match self {
            Status::Converged => "converged",
            Status::Infeasible => "infeasible",
            Status::MaxIterations => "max_iterations",
            Status::Failed(_) => "failed",
        }
    }
}

/// The largest constraint violations of a solution, each a fraction of the
/// constraint's own scale (0: satisfied).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Violations {
    /// Collocation defect |(D X_i)_k − G_i(x_k, u_k, t_f)| / s_i at the
    /// knots; between them, |dx_i/dζ − G_i| / s_i along the interpolating
    /// polynomials.
    pub dynamics: f64,
    /// Bounds on states and controls and boundary conditions (per scale).
    pub bounds: f64,
    /// Path constraints (their values are dimensionless already).
    pub path: f64,
}

impl Violations {
    /// The largest of the three.
    pub fn max(&self) -> f64 {
        self.dynamics.max(self.bounds).max(self.path)
    }
}

/// One solve of the refinement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Round {
    /// t_f of its solution (s).
    pub tf_s: f64,
    /// Its interior-point iterations.
    pub iterations: usize,
    /// The largest violation between the knots after it.
    pub between_knots: f64,
}

/// What the solver reports.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// How it ended.
    pub status: Status,
    /// Interior-point iterations over all rounds.
    pub iterations: usize,
    /// Wall-clock time of the whole solve, refinement included (s).
    pub solve_time_s: f64,
    /// Violations at the knots.
    pub at_knots: Violations,
    /// Violations on the interpolated solution at evenly spaced times
    /// between the knots.
    pub between_knots: Violations,
    /// Every solve: the first, then each refinement round.
    pub rounds: Vec<Round>,
}

impl Report {
    /// The largest violation at or between the knots.
    pub fn max_violation(&self) -> f64 {
        self.at_knots.max().max(self.between_knots.max())
    }
}

/// What a warm start takes from a solution.
#[derive(Debug, Clone, PartialEq)]
struct Warm {
    multipliers: Multipliers,
    margins: Margins,
}

/// The solution of the transcribed problem: the states and controls at the
/// knots and t_f, which the barycentric interpolation (seed eq. 5.16)
/// extends to every time.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    grid: Grid,
    /// The final time t_f (s).
    pub tf_s: f64,
    /// x(T_k), knot-major: `states[k * n + i]`.
    pub states: Vec<f64>,
    /// u(T_k), knot-major: `controls[k * m + j]`.
    pub controls: Vec<f64>,
    /// How it was found.
    pub report: Report,
    warm: Warm,
}

impl Solution {
    /// The grid the solution lives on.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }
}

/// Why the solver could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// The problem or the guess does not fit.
    #[error("invalid problem: {0}")]
    Invalid(String),
}

/// The barrier parameter of a warm start at the tolerance ε: the μ a
/// converged solve ends at (ε/10, the barrier's floor), so that no
/// barrier update is left to make. Measured with the adaptive barrier
/// rule, [`WARM_BOUND_PUSH`] and every round converged to the tolerance,
/// on the bundled plans' refinement rounds and the warm re-plan of wafer
/// case 1 (goal moved by 1 % of the travel): μ₀
/// = 10⁻⁹ and 3·10⁻⁹ take 22, 23, 31 and 8 iterations; 10⁻⁸ 22, 23, 31
/// and 9; 10⁻⁷ 23, 23, 30 and 11; 10⁻⁶ 22, 24, 31 and 12.
fn warm_barrier(tolerance: f64) -> f64 {
    tolerance / 10.0
}

/// How far a warm start is pushed inside its bounds, which also floors its
/// bound multipliers ([`nlp::Options::bound_push`]). Far more than its
/// μ₀: a refinement round's start breaks the constraints its
/// margins moved, and with the slacks and multipliers of those rows
/// within 10⁻⁶ of zero its first Newton steps were short (on wafer case
/// 1's second round the fraction-to-the-boundary rule allowed α = 0.216
/// and the line search took 0.054; with this push the round takes full
/// steps; the UR16e's second round still starts with steps of α 0.05–0.8,
/// limited by the slacks of collision and speed rows at knots 9 to 11).
/// Measured on the bundled plans' refinements and on the warm re-plan of
/// wafer case 1, with the monotone barrier rule and μ₀ = 10⁻⁸: every
/// push from 3·10⁻⁵ to 10⁻³ took 27–28, 29–30, 37–39 and 9–11
/// iterations, against 31, 33, 40 and 16 with push = μ₀ = 10⁻⁶. With the
/// adaptive rule, μ₀ = 10⁻⁹ and every round converged: 10⁻⁴ takes 22, 23,
/// 31 and 9; 3·10⁻⁴ 22, 23, 31 and 8; 10⁻³ 21, 24, 31 and 10.
const WARM_BOUND_PUSH: f64 = 3e-4;

/// A round that is not the last is checked between the knots once, when
/// its optimality error first falls below this, and ends there if a
/// constraint is exceeded: its margins will move and the next round solve
/// again, so the iterations that would converge it to the tolerance are
/// wasted. Measured on wafer case 1, case 2, the UR16e and the warm
/// re-plan of case 1 (goal moved by 1 % of the travel): converging every
/// round takes 22, 23, 31 and 8 iterations; checking at 10⁻⁶ 20, 22, 30;
/// at 10⁻⁵ 18, 21, 29 and 5, the refined t_f within 10⁻⁴ relative of the
/// fully converged rounds'; at 10⁻⁴ 18, 20, 28 and 5, case 1 in three
/// rounds, its t_f 1.2·10⁻⁴ longer; at 10⁻³ 16, 20, 28, the UR16e in
/// four rounds and 1.1·10⁻³ off, its margins taken from a point still
/// far from the round's solution.
const EARLY_CHECK: f64 = 1e-5;

/// Solves `problem` from `guess`, then refines it until its constraints
/// hold between the knots (see the module).
pub fn solve<M: Model>(
    problem: &Problem<M>,
    guess: Guess<'_>,
    options: &PlanOptions,
) -> Result<Solution, SolveError> {
    Planner::default().plan(problem, guess, options)
}

/// A planner that keeps, from one plan to the next, what depends on the
/// transcribed problem's structure alone (its KKT matrix's pattern, AMD
/// ordering and symbolic factorization: [`nlp::Solver`]). Re-planning a
/// problem of the same size and constraints (a moved goal, new limits)
/// skips that analysis; each plan is the one [`solve`] gives, to the bit.
#[derive(Default)]
pub struct Planner {
    solver: nlp::Solver,
}

impl Planner {
    /// [`solve`] on this planner's kept structure.
    pub fn plan<M: Model>(
        &mut self,
        problem: &Problem<M>,
        guess: Guess<'_>,
        options: &PlanOptions,
    ) -> Result<Solution, SolveError> {
        plan(&mut self.solver, problem, guess, options)
    }
}

/// The planner's loop (see the module) on `solver`.
fn plan<M: Model>(
    solver: &mut nlp::Solver,
    problem: &Problem<M>,
    guess: Guess<'_>,
    options: &PlanOptions,
) -> Result<Solution, SolveError> {
    let start = Instant::now();
    problem.check().map_err(SolveError::Invalid)?;
    let t = Transcription::new(problem);
    let z = t.initial(guess)?;
    let mut nlp = Transcribed::new(&t, Margins::none(t.groups.len(), t.n, t.m));
    let mut multipliers = None;
    if let Guess::Previous(previous) = guess
        && previous.grid.len() == t.knots
        && previous.warm.margins.path.len() == t.groups.len()
    {
        *nlp.margins_mut() = previous.warm.margins.clone();
        multipliers = Some(previous.warm.multipliers.clone());
    }
    let mut ipm = nlp::Options {
        tolerance: options.tolerance,
        feasibility_tolerance: options.tolerance,
        max_iterations: options.max_iterations,
        ..nlp::Options::default()
    };
    let mut rounds = Vec::new();
    let mut iterations = 0;
    let mut z = z;
    let (status, sampled) = loop {
        if multipliers.is_some() {
            ipm.initial_barrier = warm_barrier(options.tolerance);
            ipm.bound_push = WARM_BOUND_PUSH;
        }
        let target = options.refinement_tolerance;
        let last = rounds.len() + 1 >= options.refinement_rounds;
        let mut checked = false;
        // The samples of the point the round ended at, where it ended early.
        let mut early = None;
        let mut exceeded = |x: &[f64], error: f64| {
            if last || checked || error > EARLY_CHECK {
                return false;
            }
            checked = true;
            let sampled = t.between_knots(x, options.dense_samples);
            let over = sampled.worst.max() > target;
            if over {
                early = Some(sampled);
            }
            over
        };
        let solution = solver.solve_until(&nlp, Start { x: z, multipliers }, &ipm, &mut exceeded);
        iterations += solution.iterations;
        z = solution.x;
        multipliers = Some(solution.multipliers);
        let sampled = early.unwrap_or_else(|| t.between_knots(&z, options.dense_samples));
        rounds.push(Round {
            tf_s: z[t.tf()],
            iterations: solution.iterations,
            between_knots: sampled.worst.max(),
        });
        let status = match solution.status {
            // Stopped: a limit is exceeded between the knots at z, which
            // the test below finds again and refines.
            nlp::Status::Optimal | nlp::Status::Stopped => Status::Converged,
            nlp::Status::Infeasible => Status::Infeasible,
            nlp::Status::MaxIterations => Status::MaxIterations,
            nlp::Status::Failed(message) => Status::Failed(message),
        };
        if status != Status::Converged
            || sampled.worst.max() <= target
            || rounds.len() >= options.refinement_rounds
        {
            break (status, sampled);
        }
        let margins = nlp.margins_mut();
        for (margins, excess) in [
            (&mut margins.path, &sampled.groups),
            (&mut margins.states, &sampled.states),
            (&mut margins.controls, &sampled.controls),
        ] {
            for (m, e) in margins.iter_mut().zip(excess) {
                if *e > 0.5 * target {
                    *m += 1.5 * e;
                }
            }
        }
    };
    let report = Report {
        status,
        iterations,
        solve_time_s: start.elapsed().as_secs_f64(),
        at_knots: t.violations(&z, &t.evaluate(&z)),
        between_knots: sampled.worst,
        rounds,
    };
    Ok(Solution {
        grid: t.grid.clone(),
        tf_s: z[t.tf()],
        states: z[..t.knots * t.n].to_vec(),
        controls: z[t.knots * t.n..t.tf()].to_vec(),
        report,
        warm: Warm {
            multipliers: multipliers.unwrap_or_default(),
            margins: nlp.margins().clone(),
        },
    })
}
