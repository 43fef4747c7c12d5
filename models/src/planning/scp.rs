//! Sequential convex programming on the pseudospectral transcription.
//!
//! The transcribed problem (seed §5.3) has the decision vector
//! z = (x(T_k), u(T_k), k = 0…N; t_f), the collocation constraints
//! D X = G (seed eq. 5.32, G = (t_f/2) F for a model in physical time; see
//! [`Model`]), path constraints at the knots, bounds and boundary
//! conditions. It is solved by successive convexification with virtual
//! controls, a trust region and an ℓ1 merit function (SCvx: Y. Mao,
//! M. Szmuk, B. Açıkmeşe, "Successive convexification of non-convex optimal
//! control problems", CDC 2016), each subproblem a QP/SOCP for clarabel:
//!
//! ```text
//! z ← initial guess (moved onto the linear constraints if it breaks them)
//! repeat:
//!     linearize at z̄, knot by knot, in w_k = (x_k, u_k, t_f): the model's
//!         ζ-rate G_k and path values g_k with their Jacobians, by
//!         forward-mode dual numbers through the model (seed §5.3,
//!         "Automatic Differentiation")
//!     z* ← the convex subproblem:
//!         min  J̃(t_f, u) + λ(Σ|ν| + Σ_k σ_k) + ε‖(z − z̄)/s‖²
//!         s.t. (D X_i)_k − Ḡ_ki − ∇G_ki·(w_k − w̄_k) = s_i ν_ki
//!                                          (ν ≡ 0 when G is affine)
//!              ḡ + ∇g·δw ≤ σ_k,   ‖h̄ + ∇h·δw‖ ≤ r̄ + ∇r·δw + σ_k,   σ ≥ 0
//!              bounds, boundary conditions, |z − z̄| ≤ Δ·s  (trust region)
//!     ρ = (φ(z̄) − φ(z*)) / (φ(z̄) − L(z*))    (actual / predicted decrease
//!         of the merit φ = J + λ·(Σ|defect| + Σ_k max excess at knot k))
//!     if ρ < ρ₂: the second-order correction — the subproblem again with
//!         every F(w̄) replaced by F(w*) − ∇F(w̄)·(w* − w̄) — and keep the
//!         better of the two (R. Fletcher, *Practical Methods of
//!         Optimization*, 1987, §14.4: the curvature of the active path
//!         constraints otherwise throttles the steps)
//!     accept z* if ρ ≥ ρ₀; shrink Δ if ρ < ρ₁, grow it if ρ > ρ₂
//!     stop when the predicted decrease is below the tolerance with the
//!         step inside the trust region: converged if the constraints hold,
//!         else raise λ (up to its maximum)
//! ```
//!
//! The cost J = t_f + μ (t_f/2) Q(u) with Q(u) = Σ_k w_k Σ_j (u_kj/s_j)²,
//! the Clenshaw–Curtis weights w_k making (t_f/2) Q the quadrature of
//! ∫ Σ_j (u_j/s_j)² dt (seed eq. 5.22–5.27); the subproblem takes it
//! convexified about (t̄_f, ū), J̃ = t_f + μ/2·[t̄_f Q(u) + (t_f − t̄_f) Q(ū)],
//! and ε (10⁻⁴) weighs a proximal term that picks the shortest of equally
//! good steps.
//! The trust region's unit s is, per state or control component, the larger
//! of its scale and its largest magnitude over the knots, and t̄_f for t_f.
//! Path constraints that cannot bind anywhere in the trust region are left
//! out of the subproblem.

use std::time::Instant;

use nalgebra::{Const, U1};
use num_dual::DualSVec64;

use super::chebyshev::Grid;
use super::problem::{Bound, Model, PathConstraint, Problem};
use super::program::Program;
use crate::dynamics::Scalar;

/// How the SCP iterates.
#[derive(Debug, Clone, PartialEq)]
pub struct ScpOptions {
    max_iterations: usize,
    penalty: f64,
    max_penalty: f64,
    trust_region: f64,
    min_trust_region: f64,
    max_trust_region: f64,
    tolerance: f64,
    feasibility_tolerance: f64,
    dense_samples: usize,
}

impl Default for ScpOptions {
    fn default() -> Self {
        ScpOptions {
            max_iterations: 100,
            penalty: 10.0,
            max_penalty: 1e7,
            trust_region: 0.5,
            min_trust_region: 1e-7,
            max_trust_region: 1.0,
            tolerance: 1e-5,
            feasibility_tolerance: 1e-5,
            dense_samples: 500,
        }
    }
}

impl ScpOptions {
    /// At most this many subproblems (default 100).
    pub fn max_iterations(mut self, n: usize) -> Self {
        self.max_iterations = n;
        self
    }

    /// The initial penalty weight λ of the virtual controls and constraint
    /// excesses (default 10), and its maximum (default 10⁷).
    pub fn penalty(mut self, initial: f64, max: f64) -> Self {
        self.penalty = initial;
        self.max_penalty = max;
        self
    }

    /// The initial trust-region radius Δ in units of each variable's scale
    /// (t_f: of t̄_f), its minimum and maximum (default 0.5, 10⁻⁷, 1).
    pub fn trust_region(mut self, initial: f64, min: f64, max: f64) -> Self {
        self.trust_region = initial;
        self.min_trust_region = min;
        self.max_trust_region = max;
        self
    }

    /// Converged when the predicted decrease of the merit is below
    /// `tolerance`·(1 + |φ|) (default 10⁻⁵) with the step inside the trust
    /// region, and every violation below `feasibility` (default 10⁻⁵, a
    /// fraction of each constraint's scale).
    pub fn tolerance(mut self, tolerance: f64, feasibility: f64) -> Self {
        self.tolerance = tolerance;
        self.feasibility_tolerance = feasibility;
        self
    }

    /// How many evenly spaced times the solution is checked at between the
    /// knots (default 500).
    pub fn dense_samples(mut self, n: usize) -> Self {
        self.dense_samples = n;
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
    /// its degree differs.
    Previous(&'a Solution),
}

/// How the iterations ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Status {
    /// Stationary and within the feasibility tolerance.
    Converged,
    /// Stationary at the largest penalty, but some constraint is violated.
    Infeasible,
    /// The iteration limit came first.
    MaxIterations,
    /// The trust region shrank below its minimum.
    TrustRegionCollapsed,
    /// clarabel found no solution of a subproblem.
    SubproblemFailed(String),
}

impl Status {
    /// The status as a word: `converged`, `infeasible`, `max_iterations`,
    /// `trust_region_collapsed` or `subproblem_failed`.
    pub fn as_str(&self) -> &'static str {
        match self {
            Status::Converged => "converged",
            Status::Infeasible => "infeasible",
            Status::MaxIterations => "max_iterations",
            Status::TrustRegionCollapsed => "trust_region_collapsed",
            Status::SubproblemFailed(_) => "subproblem_failed",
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

/// One SCP iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Iterate {
    /// t_f of the current point after the iteration (s).
    pub tf_s: f64,
    /// The merit φ there.
    pub merit: f64,
    /// The largest violation at the knots there.
    pub violation: f64,
    /// The trust-region radius the subproblem had.
    pub trust_region: f64,
    /// Whether the subproblem's solution was taken.
    pub accepted: bool,
}

/// What the solver reports.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// How it ended.
    pub status: Status,
    /// Subproblems solved.
    pub iterations: usize,
    /// Wall-clock time of the whole solve (s).
    pub solve_time_s: f64,
    /// Violations at the knots.
    pub at_knots: Violations,
    /// Violations on the interpolated solution at evenly spaced times
    /// between the knots.
    pub between_knots: Violations,
    /// Every iteration.
    pub history: Vec<Iterate>,
}

impl Report {
    /// The largest violation at or between the knots.
    pub fn max_violation(&self) -> f64 {
        self.at_knots.max().max(self.between_knots.max())
    }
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
}

impl Solution {
    /// The grid the solution lives on.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }
}

/// Σ_k l_k v[k·w … k·w + w]: one interpolated vector of width w from
/// knot-major `values`.
fn combine(l: &[f64], values: &[f64]) -> Vec<f64> {
    let width = values.len() / l.len();
    let mut out = vec![0.0; width];
    for (lk, row) in l.iter().zip(values.chunks(width)) {
        for (o, v) in out.iter_mut().zip(row) {
            *o += lk * v;
        }
    }
    out
}

/// Why the solver could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// The problem or the guess does not fit.
    #[error("invalid problem: {0}")]
    Invalid(String),
}

/// Solves `problem` from `guess` by SCP. A guess that breaks the linear
/// constraints (bounds, boundary conditions) is first moved to
/// the nearest point that meets them; when there is none, the solution is
/// the guess itself with status [`Status::SubproblemFailed`].
pub fn solve<M: Model>(
    problem: &Problem<M>,
    guess: Guess<'_>,
    options: &ScpOptions,
) -> Result<Solution, SolveError> {
    let start = Instant::now();
    problem.check().map_err(SolveError::Invalid)?;
    let t = Transcription::new(problem);
    let mut z = t.initial(guess)?;
    let mut status = Status::MaxIterations;
    let mut iterations = 0;
    let exact_dynamics = problem
        .model
        .affine()
        .then(|| t.violations(&z, &t.evaluate(&z)).dynamics);
    if t.linear_violation(&z).max(exact_dynamics.unwrap_or(0.0)) > 1e-9 {
        match t.project(&z) {
            Ok(projected) => z = projected,
            Err(message) => {
                status = Status::SubproblemFailed(format!(
                    "no point meets the linear constraints: {message}"
                ));
            }
        }
    }
    let mut lambda = options.penalty;
    let mut eval = t.evaluate(&z);
    let mut merit = t.merit(&z, &eval, lambda);
    let mut lin = t.linearize(&z);
    let mut delta = options.trust_region;
    let mut history = Vec::new();
    while status == Status::MaxIterations && iterations < options.max_iterations {
        iterations += 1;
        let (candidate, predicted) = match t.subproblem(&z, &lin, delta, lambda) {
            Ok(step) => step,
            Err(message) => {
                status = Status::SubproblemFailed(message);
                break;
            }
        };
        let predicted_decrease = merit - predicted;
        // Stationary only where the trust region does not hold the step.
        let inside = t.step_length(&z, &candidate) < 0.99 * delta;
        if inside && predicted_decrease <= options.tolerance * (1.0 + merit.abs()) {
            history.push(t.iterate(&z, &eval, merit, delta, false));
            if t.violations(&z, &eval).max() <= options.feasibility_tolerance {
                status = Status::Converged;
                break;
            }
            if lambda >= options.max_penalty {
                status = Status::Infeasible;
                break;
            }
            lambda = (10.0 * lambda).min(options.max_penalty);
            merit = t.merit(&z, &eval, lambda);
            continue;
        }
        let mut candidate = candidate;
        let mut candidate_eval = t.evaluate(&candidate);
        let mut candidate_merit = t.merit(&candidate, &candidate_eval, lambda);
        let mut rho = (merit - candidate_merit) / predicted_decrease;
        if rho < RHO_GROW {
            // Second-order correction (Fletcher): the subproblem again with
            // every knot function's value taken at the candidate, so that
            // the step also removes the violation the curvature caused.
            let corrected = t.corrected(&lin, &z, &candidate, &candidate_eval);
            if let Ok((second, _)) = t.subproblem(&z, &corrected, delta, lambda) {
                let second_eval = t.evaluate(&second);
                let second_merit = t.merit(&second, &second_eval, lambda);
                if second_merit < candidate_merit {
                    candidate = second;
                    candidate_eval = second_eval;
                    candidate_merit = second_merit;
                    rho = (merit - candidate_merit) / predicted_decrease;
                }
            }
        }
        let accepted = rho >= RHO_ACCEPT;
        if accepted {
            z = candidate;
            eval = candidate_eval;
            merit = candidate_merit;
            lin = t.linearize(&z);
        }
        history.push(t.iterate(&z, &eval, merit, delta, accepted));
        if rho < RHO_SHRINK {
            delta /= 2.0;
        } else if rho > RHO_GROW {
            delta = (2.0 * delta).min(options.max_trust_region);
        }
        if delta < options.min_trust_region {
            status = Status::TrustRegionCollapsed;
            break;
        }
    }
    let report = Report {
        status,
        iterations,
        solve_time_s: 0.0,
        at_knots: t.violations(&z, &eval),
        between_knots: t.between_knots(&z, options.dense_samples),
        history,
    };
    let mut solution = t.solution(&z, report);
    solution.report.solve_time_s = start.elapsed().as_secs_f64();
    Ok(solution)
}

/// The weight of the subproblems' proximal term (per scaled variable).
const PROXIMAL: f64 = 1e-4;

/// ρ below which a step is rejected (SCvx's ρ₀).
const RHO_ACCEPT: f64 = 0.0;
/// ρ below which the trust region shrinks (ρ₁).
const RHO_SHRINK: f64 = 0.25;
/// ρ above which it grows (ρ₂).
const RHO_GROW: f64 = 0.7;

/// Input directions per dual-number evaluation: the Jacobian of a knot's
/// functions takes ⌈(n + m)/CHUNK⌉ evaluations (forward mode, vector
/// dual numbers of fixed width, which are `Copy` and allocate nothing).
const CHUNK: usize = 8;
type Chunk = DualSVec64<CHUNK>;

/// A knot's functions [G(x, u, t_f); path(x, u, t_f)] of w = [x; u; t_f].
fn knot_functions<M: Model, D: Scalar>(model: &M, w: &[D], out: &mut [D]) {
    let (n, m) = (model.states(), model.controls());
    let (x, rest) = w.split_at(n);
    let (u, tf) = rest.split_at(m);
    let (rate, path) = out.split_at_mut(n);
    model.rate(x, u, tf[0], rate);
    model.path(x, u, tf[0], path);
}

/// The values and the Jacobian (row-major, outputs × inputs) of
/// [`knot_functions`] at `w`, by forward-mode dual numbers.
fn knot_jacobian<M: Model>(model: &M, w: &[f64], value: &mut [f64], jacobian: &mut [f64]) {
    let d = w.len();
    let mut input: Vec<Chunk> = w.iter().map(|&v| Chunk::from_re(v)).collect();
    let mut out = vec![Chunk::from_re(0.0); value.len()];
    for first in (0..d).step_by(CHUNK) {
        let seeded = first..(first + CHUNK).min(d);
        for (c, j) in seeded.clone().enumerate() {
            input[j] = Chunk::from_re(w[j]).derivative(c);
        }
        knot_functions(model, &input, &mut out);
        for (row, o) in out.iter().enumerate() {
            value[row] = o.re;
            let eps = o.eps.unwrap_generic(Const::<CHUNK>, U1);
            for (c, j) in seeded.clone().enumerate() {
                jacobian[row * d + j] = eps[c];
            }
        }
        for j in seeded {
            input[j] = Chunk::from_re(w[j]);
        }
    }
}

/// The knot functions at every knot, in f64.
#[derive(Debug, Clone)]
struct Evaluation {
    /// [G; path] per knot, knot-major.
    values: Vec<f64>,
    /// The collocation defects (D X_i − G_i)_k / s_i, knot-major.
    defects: Vec<f64>,
}

/// The knot functions and their Jacobians at every knot.
#[derive(Debug, Clone)]
struct Linearization {
    /// [G; path] per knot, knot-major.
    values: Vec<f64>,
    /// Per knot, the (n + p) × (n + m + 1) Jacobian, row-major.
    jacobians: Vec<f64>,
}

/// The transcription of a problem: its sizes, the grid and the index of
/// every decision variable.
struct Transcription<'p, M: Model> {
    problem: &'p Problem<M>,
    grid: Grid,
    n: usize,
    m: usize,
    knots: usize,
    groups: Vec<PathConstraint>,
    /// Number of path values per knot.
    p: usize,
}

impl<'p, M: Model> Transcription<'p, M> {
    fn new(problem: &'p Problem<M>) -> Self {
        let groups = problem.model.path_constraints();
        Transcription {
            grid: Grid::new(problem.degree),
            n: problem.model.states(),
            m: problem.model.controls(),
            knots: problem.degree + 1,
            p: groups.iter().map(|g| g.len()).sum(),
            groups,
            problem,
        }
    }

    /// The index of x_i(T_k) in z.
    fn x(&self, k: usize, i: usize) -> usize {
        k * self.n + i
    }

    /// The index of u_j(T_k) in z.
    fn u(&self, k: usize, j: usize) -> usize {
        self.knots * self.n + k * self.m + j
    }

    /// The index of t_f in z (the last).
    fn tf(&self) -> usize {
        self.knots * (self.n + self.m)
    }

    /// w_k = [x(T_k); u(T_k); t_f] of z.
    fn knot(&self, z: &[f64], k: usize) -> Vec<f64> {
        let mut w = z[self.x(k, 0)..self.x(k, 0) + self.n].to_vec();
        w.extend_from_slice(&z[self.u(k, 0)..self.u(k, 0) + self.m]);
        w.push(z[self.tf()]);
        w
    }

    /// The index in z of entry c of w_k.
    fn column(&self, k: usize, c: usize) -> usize {
        if c < self.n {
            self.x(k, c)
        } else if c < self.n + self.m {
            self.u(k, c - self.n)
        } else {
            self.tf()
        }
    }

    /// Bound and scale of every state and control entry of z, in z's order.
    fn entries(&self) -> impl Iterator<Item = (usize, Bound, f64)> + '_ {
        let pr = self.problem;
        let states = (0..self.knots).flat_map(move |k| {
            (0..self.n).map(move |i| (self.x(k, i), pr.state_bounds[i], pr.state_scales[i]))
        });
        let controls = (0..self.knots).flat_map(move |k| {
            (0..self.m).map(move |j| (self.u(k, j), pr.control_bounds[j], pr.control_scales[j]))
        });
        states.chain(controls)
    }

    /// The starting point of `guess`.
    fn initial(&self, guess: Guess<'_>) -> Result<Vec<f64>, SolveError> {
        let mut z = vec![0.0; self.tf() + 1];
        match guess {
            Guess::StraightLine { tf_s } => {
                if !(tf_s.is_finite() && tf_s > 0.0) {
                    return Err(SolveError::Invalid(format!("guessed t_f = {tf_s} s")));
                }
                let model = &self.problem.model;
                let ends = |conditions: &[Option<f64>]| -> Option<Vec<f64>> {
                    let x: Option<Vec<f64>> = conditions.iter().copied().collect();
                    x.map(|x| model.motion(&x, &vec![0.0; self.m], tf_s).swap_remove(0))
                };
                let (Some(q0), Some(qf)) = (
                    ends(&self.problem.initial_state),
                    ends(&self.problem.final_state),
                ) else {
                    return Err(SolveError::Invalid(
                        "a straight-line guess needs the whole initial and final states".into(),
                    ));
                };
                let times = self.grid.times(tf_s);
                for (k, &t) in times.iter().enumerate() {
                    let s = smoothstep7(t / tf_s);
                    let motion: Vec<Vec<f64>> = (0..4)
                        .map(|order| {
                            let scale = s[order] / tf_s.powi(order as i32);
                            let offset = if order == 0 { 1.0 } else { 0.0 };
                            q0.iter()
                                .zip(&qf)
                                .map(|(a, b)| offset * a + (b - a) * scale)
                                .collect()
                        })
                        .collect();
                    let motion = [&motion[0][..], &motion[1], &motion[2], &motion[3]];
                    let (mut x, mut u) = (vec![0.0; self.n], vec![0.0; self.m]);
                    model.state_control(&motion, tf_s, &mut x, &mut u);
                    z[self.x(k, 0)..][..self.n].copy_from_slice(&x);
                    z[self.u(k, 0)..][..self.m].copy_from_slice(&u);
                }
                z[self.tf()] = tf_s;
            }
            Guess::Previous(previous) => {
                if previous.states.len() != previous.grid.len() * self.n
                    || previous.controls.len() != previous.grid.len() * self.m
                {
                    return Err(SolveError::Invalid(
                        "the previous solution has other state or control dimensions".into(),
                    ));
                }
                let mut l = vec![0.0; previous.grid.len()];
                for (k, &zeta) in self.grid.nodes().iter().enumerate() {
                    previous.grid.lagrange(zeta, &mut l);
                    let x = combine(&l, &previous.states);
                    let u = combine(&l, &previous.controls);
                    z[self.x(k, 0)..self.x(k, 0) + self.n].copy_from_slice(&x);
                    z[self.u(k, 0)..self.u(k, 0) + self.m].copy_from_slice(&u);
                }
                z[self.tf()] = previous.tf_s;
            }
        }
        Ok(z)
    }

    /// The knot functions at every knot of z, and the collocation defects.
    fn evaluate(&self, z: &[f64]) -> Evaluation {
        let width = self.n + self.p;
        let mut values = vec![0.0; self.knots * width];
        for (k, out) in values.chunks_mut(width).enumerate() {
            knot_functions(&self.problem.model, &self.knot(z, k), out);
        }
        let d = self.grid.differentiation();
        let mut defects = vec![0.0; self.knots * self.n];
        for k in 0..self.knots {
            for i in 0..self.n {
                let dx: f64 = (0..self.knots).map(|l| d[(k, l)] * z[self.x(l, i)]).sum();
                let g = values[k * width + i];
                defects[k * self.n + i] = (dx - g) / self.problem.state_scales[i];
            }
        }
        Evaluation { values, defects }
    }

    /// Values and Jacobians of the knot functions at every knot of z.
    fn linearize(&self, z: &[f64]) -> Linearization {
        let (width, d) = (self.n + self.p, self.n + self.m + 1);
        let mut values = vec![0.0; self.knots * width];
        let mut jacobians = vec![0.0; self.knots * width * d];
        for k in 0..self.knots {
            knot_jacobian(
                &self.problem.model,
                &self.knot(z, k),
                &mut values[k * width..(k + 1) * width],
                &mut jacobians[k * width * d..(k + 1) * width * d],
            );
        }
        Linearization { values, jacobians }
    }

    /// Q(u) = Σ_k w_k Σ_j (u_kj/s_j)².
    fn control_energy(&self, z: &[f64]) -> f64 {
        let w = self.grid.quadrature_weights();
        (0..self.knots)
            .map(|k| {
                let scales = &self.problem.control_scales;
                w[k] * (0..self.m)
                    .map(|j| (z[self.u(k, j)] / scales[j]).powi(2))
                    .sum::<f64>()
            })
            .sum()
    }

    /// J = t_f + μ (t_f/2) Q(u).
    fn cost(&self, z: &[f64]) -> f64 {
        let tf = z[self.tf()];
        tf + 0.5 * self.problem.regularization * tf * self.control_energy(z)
    }

    /// The linearization `lin` at z̄ with each knot function's value
    /// replaced by F(w⁺) − ∇F(w̄)·(w⁺ − w̄), its value at the candidate z⁺
    /// carried back along the Jacobian at z̄: the subproblem's constraints
    /// then read F(w⁺) + ∇F(w̄)·(w − w⁺), the second-order correction.
    fn corrected(
        &self,
        lin: &Linearization,
        zbar: &[f64],
        candidate: &[f64],
        eval: &Evaluation,
    ) -> Linearization {
        let (width, d) = (self.n + self.p, self.n + self.m + 1);
        let mut values = eval.values.clone();
        for k in 0..self.knots {
            let (w, wbar) = (self.knot(candidate, k), self.knot(zbar, k));
            for r in 0..width {
                let row = &lin.jacobians[(k * width + r) * d..][..d];
                let moved: f64 = row
                    .iter()
                    .zip(w.iter().zip(&wbar))
                    .map(|(j, (a, b))| j * (a - b))
                    .sum();
                values[k * width + r] -= moved;
            }
        }
        Linearization {
            values,
            jacobians: lin.jacobians.clone(),
        }
    }

    /// The largest excess of a path constraint ([`PathConstraint::excess`])
    /// at each knot.
    fn path_excess<'a>(&'a self, values: &'a [f64]) -> impl Iterator<Item = f64> + 'a {
        let width = self.n + self.p;
        values.chunks(width).map(move |knot| {
            let mut at = self.n;
            self.groups.iter().fold(0.0f64, |worst, group| {
                let v = &knot[at..at + group.len()];
                at += group.len();
                worst.max(group.excess(v))
            })
        })
    }

    /// φ = J + λ (Σ|defect| + Σ_k max excess at knot k): the ℓ1 penalty
    /// over the virtual controls and, per knot, the ℓ∞ one over the path
    /// constraints, as the subproblem's slacks carry them.
    fn merit(&self, z: &[f64], eval: &Evaluation, lambda: f64) -> f64 {
        let defects: f64 = eval.defects.iter().map(|d| d.abs()).sum();
        let excess: f64 = self.path_excess(&eval.values).sum();
        self.cost(z) + lambda * (defects + excess)
    }

    /// The largest violation of the linear constraints (bounds, boundary
    /// conditions, the range of t_f), per scale.
    fn linear_violation(&self, z: &[f64]) -> f64 {
        let pr = self.problem;
        let tf = z[self.tf()];
        let bounds = self
            .entries()
            .map(|(j, bound, scale)| bound.excess(z[j], scale));
        let mut worst = bounds.fold(pr.final_time.excess(tf, pr.final_time.lo), f64::max);
        for (conditions, k) in [(&pr.initial_state, 0), (&pr.final_state, self.knots - 1)] {
            for (i, c) in conditions.iter().enumerate() {
                if let Some(v) = c {
                    worst = worst.max((z[self.x(k, i)] - v).abs() / pr.state_scales[i]);
                }
            }
        }
        worst
    }

    /// Violations at the knots.
    fn violations(&self, z: &[f64], eval: &Evaluation) -> Violations {
        Violations {
            dynamics: eval.defects.iter().fold(0.0, |m, d| m.max(d.abs())),
            bounds: self.linear_violation(z),
            path: self.path_excess(&eval.values).fold(0.0, f64::max),
        }
    }

    /// The iteration record at z.
    fn iterate(
        &self,
        z: &[f64],
        eval: &Evaluation,
        merit: f64,
        delta: f64,
        accepted: bool,
    ) -> Iterate {
        Iterate {
            tf_s: z[self.tf()],
            merit,
            violation: self.violations(z, eval).max(),
            trust_region: delta,
            accepted,
        }
    }

    /// The linear constraints of every subproblem but collocation: the
    /// boundary conditions and the bounds intersected with `trust` (per
    /// variable: the interval it may move in).
    fn linear_rows(&self, program: &mut Program, trust: impl Fn(usize, Bound) -> Bound) {
        let pr = self.problem;
        for (conditions, k) in [(&pr.initial_state, 0), (&pr.final_state, self.knots - 1)] {
            for (i, c) in conditions.iter().enumerate() {
                if let Some(v) = c {
                    program.equal([(self.x(k, i), 1.0)], *v);
                }
            }
        }
        for (j, bound, _) in self.entries() {
            let b = trust(j, bound);
            program.bound(j, b.lo, b.hi);
        }
        let tf = trust(self.tf(), pr.final_time);
        program.bound(self.tf(), tf.lo, tf.hi);
    }

    /// The point nearest to z (in scaled distance) that meets the linear
    /// constraints (and the collocation constraints of an affine model).
    fn project(&self, z: &[f64]) -> Result<Vec<f64>, String> {
        let mut program = Program::new(z.len());
        let mut scales: Vec<f64> = vec![1.0; z.len()];
        for (j, _, s) in self.entries() {
            scales[j] = s;
        }
        scales[self.tf()] = z[self.tf()];
        for (j, (v, s)) in z.iter().zip(&scales).enumerate() {
            program.quadratic_cost(j, 2.0 / (s * s));
            program.linear_cost(j, -2.0 * v / (s * s));
        }
        self.linear_rows(&mut program, |_, b| b);
        if self.problem.model.affine() {
            self.collocation(&mut program, z, &self.linearize(z), None);
        }
        program.solve()
    }

    /// Row r of knot k's functions linearized at z̄: its coefficients on z
    /// and its value at w = 0, F̄ − ∇F·w̄.
    fn linear_row(
        &self,
        lin: &Linearization,
        zbar: &[f64],
        k: usize,
        r: usize,
    ) -> (Vec<(usize, f64)>, f64) {
        let (width, d) = (self.n + self.p, self.n + self.m + 1);
        let row = &lin.jacobians[(k * width + r) * d..][..d];
        let coefficients = row
            .iter()
            .enumerate()
            .filter(|(_, v)| **v != 0.0)
            .map(|(c, v)| (self.column(k, c), *v))
            .collect();
        let gw: f64 = row
            .iter()
            .zip(&self.knot(zbar, k))
            .map(|(v, w)| v * w)
            .sum();
        (coefficients, lin.values[k * width + r] - gw)
    }

    /// The collocation constraints (seed eq. 5.32) linearized at z̄,
    /// ((D X_i)_k − Ḡ_ki − ∇G_ki·(w_k − w̄_k))/s_i = ν⁺ − ν⁻, with the
    /// virtual controls ν± at `virtual_controls` + row and + row + K·n when
    /// given, exact otherwise.
    fn collocation(
        &self,
        program: &mut Program,
        zbar: &[f64],
        lin: &Linearization,
        virtual_controls: Option<usize>,
    ) {
        let dm = self.grid.differentiation();
        let rows = self.knots * self.n;
        for k in 0..self.knots {
            for i in 0..self.n {
                let s = self.problem.state_scales[i];
                let (g, offset) = self.linear_row(lin, zbar, k, i);
                let mut a: Vec<(usize, f64)> = (0..self.knots)
                    .map(|l| (self.x(l, i), dm[(k, l)] / s))
                    .collect();
                a.extend(g.into_iter().map(|(j, v)| (j, -v / s)));
                if let Some(start) = virtual_controls {
                    let r = start + k * self.n + i;
                    a.extend([(r, -1.0), (r + rows, 1.0)]);
                }
                program.equal(a, offset / s);
            }
        }
    }

    /// Solves the convex subproblem at z̄ with trust region Δ and penalty λ:
    /// its solution and the model of the merit L there.
    fn subproblem(
        &self,
        zbar: &[f64],
        lin: &Linearization,
        delta: f64,
        lambda: f64,
    ) -> Result<(Vec<f64>, f64), String> {
        let pr = self.problem;
        let (n, m, p) = (self.n, self.m, self.p);
        let (width, d) = (n + p, n + m + 1);
        let nz = self.tf() + 1;
        // Virtual controls ν = ν⁺ − ν⁻ on the collocation rows, unless G is
        // affine: then the rows are exact and z̄ meets them already.
        let virtual_controls = !pr.model.affine();
        let defects = if virtual_controls { self.knots * n } else { 0 };
        let slack_start = nz + 2 * defects;
        let slacks = if self.groups.is_empty() {
            0
        } else {
            self.knots
        };
        let mut program = Program::new(slack_start + slacks);
        self.collocation(&mut program, zbar, lin, virtual_controls.then_some(nz));
        let tfbar = zbar[self.tf()];
        // How far each entry of z may move in the trust region.
        let trust = self.trust_scales(zbar);
        let reach = |j: usize| delta * trust[j];
        for k in 0..self.knots {
            let values = &lin.values[k * width..];
            let jac = &lin.jacobians[k * width * d..];
            let linear_row = |r: usize| self.linear_row(lin, zbar, k, r);
            // How far row r can move inside the trust region: Σ |∇g_c|·reach_c.
            let spread = |r: usize| -> f64 {
                let row = &jac[r * d..(r + 1) * d];
                row.iter()
                    .enumerate()
                    .map(|(c, v)| v.abs() * reach(self.column(k, c)))
                    .sum()
            };
            // Path constraints: ḡ + ∇g·δw ≤ σ and ‖h̄ + ∇h·δw‖ ≤ r̄ + ∇r·δw + σ,
            // one slack σ per knot; a constraint that cannot bind anywhere
            // in the trust region is left out of the subproblem.
            let sigma = slack_start + k;
            let mut at = n;
            for group in &self.groups {
                let (first, rows) = (at, at..at + group.len());
                at += group.len();
                let reachable = match group {
                    PathConstraint::NonPositive => values[first] + spread(first) >= 0.0,
                    PathConstraint::Ball(_) => {
                        let h = rows.clone().skip(1);
                        let norm = h.clone().map(|r| values[r] * values[r]).sum::<f64>().sqrt();
                        norm + h.map(spread).sum::<f64>() >= values[first] - spread(first)
                    }
                };
                if !reachable {
                    continue;
                }
                match group {
                    PathConstraint::NonPositive => {
                        let (mut a, offset) = linear_row(first);
                        a.push((sigma, -1.0));
                        program.at_most(a, -offset);
                    }
                    PathConstraint::Ball(dim) => {
                        // ‖h̄ + ∇h·δw‖ ≤ r̄ + ∇r·δw + σ.
                        let (radius, offset) = linear_row(first);
                        let mut radius: Vec<(usize, f64)> =
                            radius.into_iter().map(|(j, v)| (j, -v)).collect();
                        radius.push((sigma, -1.0));
                        let mut cone = vec![(radius, offset)];
                        for r in first + 1..=first + dim {
                            let (a, offset) = linear_row(r);
                            cone.push((a.into_iter().map(|(j, v)| (j, -v)).collect(), offset));
                        }
                        program.second_order_cone(cone);
                    }
                }
            }
        }
        self.linear_rows(&mut program, |j, bound| {
            Bound::between(
                bound.lo.max(zbar[j] - reach(j)),
                bound.hi.min(zbar[j] + reach(j)),
            )
        });
        for j in nz..slack_start + slacks {
            program.bound(j, 0.0, f64::INFINITY);
            program.linear_cost(j, lambda);
        }
        // A proximal term w‖(z − z̄)/s‖², which picks the shortest step
        // among equally good ones (the subproblems without μ are LPs, whose
        // degenerate directions would otherwise run to the trust region's
        // edge); it is no part of the merit's model.
        for (j, s) in trust.iter().enumerate() {
            program.quadratic_cost(j, 2.0 * PROXIMAL / (s * s));
            program.linear_cost(j, -2.0 * PROXIMAL * zbar[j] / (s * s));
        }
        // The cost, convexified in (t_f, u) about (t̄_f, ū).
        let mu = pr.regularization;
        let q_bar = self.control_energy(zbar);
        program.linear_cost(self.tf(), 1.0 + 0.5 * mu * q_bar);
        if mu > 0.0 {
            for (k, w) in self.grid.quadrature_weights().iter().enumerate() {
                for (j, s) in pr.control_scales.iter().enumerate() {
                    program.quadratic_cost(self.u(k, j), mu * tfbar * w / (s * s));
                }
            }
        }
        let solution = program.solve()?;
        let z = solution[..nz].to_vec();
        let tf = z[self.tf()];
        let penalty: f64 = solution[nz..].iter().map(|v| v.max(0.0)).sum();
        let model_cost = tf + 0.5 * mu * (tfbar * self.control_energy(&z) + (tf - tfbar) * q_bar);
        Ok((z, model_cost + lambda * penalty))
    }

    /// The unit of the trust region for every entry of z̄: for a state or
    /// control component, the larger of its scale and its largest
    /// magnitude over the knots (a ζ-scaled jerk is several times the size
    /// of the move); for t_f, t̄_f.
    fn trust_scales(&self, zbar: &[f64]) -> Vec<f64> {
        let pr = self.problem;
        let range = |index: &dyn Fn(usize) -> usize, scale: f64| {
            (0..self.knots).fold(scale, |s, k| s.max(zbar[index(k)].abs()))
        };
        let states: Vec<f64> = (0..self.n)
            .map(|i| range(&|k| self.x(k, i), pr.state_scales[i]))
            .collect();
        let controls: Vec<f64> = (0..self.m)
            .map(|j| range(&|k| self.u(k, j), pr.control_scales[j]))
            .collect();
        let mut scales = vec![zbar[self.tf()]; self.tf() + 1];
        for k in 0..self.knots {
            for i in 0..self.n {
                scales[self.x(k, i)] = states[i];
            }
            for j in 0..self.m {
                scales[self.u(k, j)] = controls[j];
            }
        }
        scales
    }

    /// max_j |z_j − z̄_j| / s_j with the trust scales of z̄: the step in
    /// the trust region's norm.
    fn step_length(&self, zbar: &[f64], z: &[f64]) -> f64 {
        let scales = self.trust_scales(zbar);
        z.iter()
            .zip(zbar)
            .zip(&scales)
            .map(|((a, b), s)| (a - b).abs() / s)
            .fold(0.0, f64::max)
    }

    /// Violations on the interpolated solution at `samples` evenly spaced
    /// times strictly inside (0, t_f), between the knots.
    fn between_knots(&self, z: &[f64], samples: usize) -> Violations {
        let pr = self.problem;
        let n = self.n;
        let tf = z[self.tf()];
        let states = &z[..self.knots * n];
        let controls = &z[self.knots * n..self.tf()];
        // dx/dζ at the knots, D·X, knot-major.
        let mut state_rates = vec![0.0; self.knots * n];
        for i in 0..n {
            let values: Vec<f64> = (0..self.knots).map(|k| z[self.x(k, i)]).collect();
            for (k, v) in self.grid.derivative(&values).into_iter().enumerate() {
                state_rates[k * n + i] = v;
            }
        }
        let mut worst = Violations::default();
        let mut l = vec![0.0; self.knots];
        let mut values = vec![0.0; n + self.p];
        for s in 0..samples {
            let t = tf * (s as f64 + 0.5) / samples as f64;
            self.grid.lagrange(Grid::zeta(t, tf), &mut l);
            let (x, u) = (combine(&l, states), combine(&l, controls));
            let xdot = combine(&l, &state_rates);
            let mut w = x.clone();
            w.extend_from_slice(&u);
            w.push(tf);
            knot_functions(&pr.model, &w, &mut values);
            for i in 0..n {
                let residual = (xdot[i] - values[i]).abs() / pr.state_scales[i];
                worst.dynamics = worst.dynamics.max(residual);
            }
            let bounds = x
                .iter()
                .zip(&pr.state_bounds)
                .zip(&pr.state_scales)
                .chain(u.iter().zip(&pr.control_bounds).zip(&pr.control_scales))
                .map(|((v, b), s)| b.excess(*v, *s));
            worst.bounds = bounds.fold(worst.bounds, f64::max);
            let path = self.path_excess(&values).fold(0.0, f64::max);
            worst.path = worst.path.max(path);
        }
        worst
    }

    /// The solution at z.
    fn solution(&self, z: &[f64], report: Report) -> Solution {
        Solution {
            grid: self.grid.clone(),
            tf_s: z[self.tf()],
            states: z[..self.knots * self.n].to_vec(),
            controls: z[self.knots * self.n..self.tf()].to_vec(),
            report,
        }
    }
}

/// [s, s′, s″, s‴] of s(τ) = 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷ (derivatives in τ):
/// 0 → 1 with zero velocity, acceleration and jerk at both ends.
fn smoothstep7(tau: f64) -> [f64; 4] {
    let t = tau.clamp(0.0, 1.0);
    let (t2, t3) = (t * t, t * t * t);
    [
        t2 * t2 * (35.0 - 84.0 * t + 70.0 * t2 - 20.0 * t3),
        t3 * (140.0 - 420.0 * t + 420.0 * t2 - 140.0 * t3),
        t2 * (420.0 - 1680.0 * t + 2100.0 * t2 - 840.0 * t3),
        t * (840.0 - 5040.0 * t + 8400.0 * t2 - 4200.0 * t3),
    ]
}
