//! The interior-point iteration (Wächter & Biegler 2006, Algorithm A).

use super::barrier::{self, Adaptive, KAPPA_EPSILON};
use super::filter::Filter;
use super::kkt::{Kkt, Rhs, Step};
use super::restoration;
use super::sparse::Sparse;
use super::{Bound, Multipliers, Nlp, Options, Solution, Start, Status};

/// The paper's constants (its §3 and Table 1 values, IPOPT's defaults).
const TAU_MIN: f64 = 0.99;
const KAPPA_SIGMA: f64 = 1e10;
const S_MAX: f64 = 100.0;
const GAMMA_THETA: f64 = 1e-5;
const GAMMA_PHI: f64 = 1e-8;
const DELTA: f64 = 1.0;
const GAMMA_ALPHA: f64 = 0.05;
const S_THETA: f64 = 1.1;
const S_PHI: f64 = 2.3;
const ETA_PHI: f64 = 1e-8;
const KAPPA_SOC: f64 = 0.99;
const MAX_SOC: usize = 4;
/// A step below this relative size is taken whole, without the filter
/// (Wächter & Biegler 2006, §3.9: it is round-off, not progress).
const TINY_STEP: f64 = 10.0 * f64::EPSILON;
/// Where the line search cannot go on, a point whose optimality error is
/// at most this and whose rows hold to the feasibility tolerance is a
/// solution at the precision the arithmetic allows (IPOPT's "acceptable
/// level"), not a case for the restoration phase.
const ACCEPTABLE_TOLERANCE: f64 = 1e-6;
/// [`STALLED`] accepted steps in a row shorter than this are treated as a
/// failed line search: the iterate crawls, each step reducing θ by the
/// filter's least margin, and only the restoration phase can say whether
/// the rows can be met at all. (Not in Wächter & Biegler 2006; measured: a
/// plan whose t_f bound makes it infeasible took 100 steps of α ≈ 10⁻⁵ to
/// 10⁻³, while no bundled plan takes two steps below 10⁻² in a row.)
const SHORT_STEP: f64 = 1e-2;
const STALLED: usize = 5;
/// A restoration called again within this many iterations of the last one
/// runs until the rows hold or the infeasibility is at a minimum: the
/// iterate cycles between the phases otherwise (measured on the same
/// infeasible plan: 30 restorations of one or two iterations in 100).
const RESTORED_AGAIN: usize = 10;

/// Solves `nlp` from `start`.
pub fn solve<N: Nlp>(nlp: &N, start: Start, options: &Options) -> Solution {
    Solver::default().solve(nlp, start, options)
}

/// An interior-point solver that keeps, from one solve to the next, what
/// depends on the problem's structure alone: a sequence of
/// problems that differ only in their bounds and functions' values, such
/// as the planner's refinement rounds, orders and analyses its KKT matrix
/// once. Each solve gives the result a fresh solver would, to the bit.
#[derive(Default)]
pub struct Solver {
    structure: Option<Structure>,
}

impl Solver {
    /// Solves `nlp` from `start`, reusing the last solve's structure when
    /// `nlp` has the same.
    pub fn solve<N: Nlp>(&mut self, nlp: &N, start: Start, options: &Options) -> Solution {
        self.solve_until(nlp, start, options, &mut |_, _| false)
    }

    /// [`Solver::solve`], ended early, with [`Status::Stopped`], at the
    /// first iterate after the start for which `stop(x, error)` holds
    /// (`error` its optimality error, the quantity the tolerance bounds).
    pub fn solve_until<N: Nlp>(
        &mut self,
        nlp: &N,
        start: Start,
        options: &Options,
        stop: &mut dyn FnMut(&[f64], f64) -> bool,
    ) -> Solution {
        let reused = self.structure.take();
        let mut ipm = match Ipm::new(nlp, options, reused) {
            Ok(ipm) => ipm,
            Err(message) => return Ipm::<N>::failure(start, message),
        };
        let n = ipm.layout.n;
        let mut stop_at_x = |p: &[f64], error: f64| stop(&p[..n], error);
        let solution = ipm.run(start, &mut stop_at_x, false, options.max_iterations);
        self.structure = Some(ipm.structure);
        solution
    }
}

/// What a solve builds from the problem's structure alone: its Jacobian's
/// and Hessian's patterns, and the KKT matrix (which knows the rows that
/// are equalities and inequalities) with its ordering and symbolic
/// factorization.
pub(super) struct Structure {
    jacobian_structure: Vec<(usize, usize)>,
    hessian_structure: Vec<(usize, usize)>,
    jacobian: Sparse,
    hessian: Sparse,
    kkt: Kkt,
}

impl Structure {
    /// The structure of a problem of `layout` with these patterns, checked.
    fn new(
        layout: &Layout,
        jacobian_structure: Vec<(usize, usize)>,
        hessian_structure: Vec<(usize, usize)>,
    ) -> Result<Self, String> {
        let m = layout.rows.len();
        if let Some(&(r, c)) = jacobian_structure
            .iter()
            .find(|&&(r, c)| r >= m || c >= layout.n)
        {
            return Err(format!(
                "Jacobian entry ({r}, {c}) outside {m} × {}",
                layout.n
            ));
        }
        if let Some(&(r, c)) = hessian_structure
            .iter()
            .find(|&&(r, c)| r >= layout.n || c > r)
        {
            return Err(format!(
                "Hessian entry ({r}, {c}) is not in the lower triangle"
            ));
        }
        let jacobian = Sparse::new(m, &jacobian_structure);
        let hessian = Sparse::new(layout.n, &hessian_structure);
        let kkt = Kkt::new(
            layout.n,
            &hessian,
            &jacobian,
            layout.equalities.clone(),
            layout.inequalities.clone(),
        )?;
        Ok(Structure {
            jacobian_structure,
            hessian_structure,
            jacobian,
            hessian,
            kkt,
        })
    }

    /// Factors the KKT matrix at the Hessian's and the Jacobian's
    /// current values ([`Kkt::factor`]).
    fn factor(&mut self, sigma_x: &[f64], sigma_s: &[f64], mu: f64) -> Result<f64, String> {
        self.kkt
            .factor(&self.hessian, &self.jacobian, sigma_x, sigma_s, mu)
    }

    /// Whether a problem of `layout` with these patterns has this
    /// structure.
    fn fits(
        &self,
        layout: &Layout,
        jacobian_structure: &[(usize, usize)],
        hessian_structure: &[(usize, usize)],
    ) -> bool {
        self.hessian.rows() == layout.n
            && self.jacobian.rows() == layout.rows.len()
            && self.kkt.has_rows(&layout.equalities, &layout.inequalities)
            && self.jacobian_structure == jacobian_structure
            && self.hessian_structure == hessian_structure
    }
}

/// The problem's layout: every bounded quantity, x then the slacks.
pub(super) struct Layout {
    /// Variables.
    pub(super) n: usize,
    /// Constraint rows.
    pub(super) rows: Vec<Bound>,
    /// Bounds of x then of the slacks.
    pub(super) bounds: Vec<Bound>,
    pub(super) equalities: Vec<usize>,
    pub(super) inequalities: Vec<usize>,
}

impl Layout {
    fn new<N: Nlp>(nlp: &N) -> Self {
        let rows = nlp.constraint_bounds();
        let mut bounds: Vec<Bound> = nlp
            .variable_bounds()
            .into_iter()
            .map(|b| {
                if b.is_equality() {
                    // A fixed variable, relaxed (IPOPT's `relax_bounds`).
                    let r = 1e-8 * b.lo.abs().max(1.0);
                    Bound::between(b.lo - r, b.hi + r)
                } else {
                    b
                }
            })
            .collect();
        let n = bounds.len();
        let equalities: Vec<usize> = (0..rows.len()).filter(|&r| rows[r].is_equality()).collect();
        let inequalities: Vec<usize> = (0..rows.len())
            .filter(|&r| !rows[r].is_equality() && !rows[r].is_free())
            .collect();
        bounds.extend(inequalities.iter().map(|&r| rows[r]));
        Layout {
            n,
            rows,
            bounds,
            equalities,
            inequalities,
        }
    }

    /// The residual of every row at primal p = (x, s) with c = c(x):
    /// c − c_L for an equality, c − s for an inequality, 0 for a free row.
    pub(super) fn residual(&self, p: &[f64], c: &[f64]) -> Vec<f64> {
        let mut e = vec![0.0; c.len()];
        for &r in &self.equalities {
            e[r] = c[r] - self.rows[r].lo;
        }
        for (j, &r) in self.inequalities.iter().enumerate() {
            e[r] = c[r] - p[self.n + j];
        }
        e
    }

    /// The barrier objective φ_μ = f − μ Σ ln(p − p_L) − μ Σ ln(p_U − p).
    pub(super) fn barrier(&self, f: f64, p: &[f64], mu: f64) -> f64 {
        let logs: f64 = p
            .iter()
            .zip(&self.bounds)
            .map(|(v, b)| {
                let lo = if b.lo.is_finite() {
                    (v - b.lo).ln()
                } else {
                    0.0
                };
                let hi = if b.hi.is_finite() {
                    (b.hi - v).ln()
                } else {
                    0.0
                };
                lo + hi
            })
            .sum();
        f - mu * logs
    }

    /// The mean of (p − p_L) z_L and (p_U − p) z_U over the finite bounds;
    /// none where there is no bound.
    fn mean_complementarity(&self, p: &[f64], zl: &[f64], zu: &[f64]) -> Option<f64> {
        let (mut sum, mut count) = (0.0, 0usize);
        for (i, b) in self.bounds.iter().enumerate() {
            if b.lo.is_finite() {
                sum += (p[i] - b.lo) * zl[i];
                count += 1;
            }
            if b.hi.is_finite() {
                sum += (b.hi - p[i]) * zu[i];
                count += 1;
            }
        }
        (count > 0).then(|| sum / count as f64)
    }

    /// p moved inside its bounds by `push` (Wächter & Biegler 2006, §3.6).
    pub(super) fn pushed(&self, p: &mut [f64], push: f64) {
        for (v, b) in p.iter_mut().zip(&self.bounds) {
            let gap = b.hi - b.lo;
            if b.lo.is_finite() {
                let d = (push * b.lo.abs().max(1.0)).min(push * gap);
                *v = v.max(b.lo + d);
            }
            if b.hi.is_finite() {
                let d = (push * b.hi.abs().max(1.0)).min(push * gap);
                *v = v.min(b.hi - d);
            }
        }
    }
}

/// The primal-dual iterate: p = (x, s), y per row, z_L and z_U per entry
/// of p (0 where the side has no bound).
#[derive(Debug, Clone)]
struct Iterate {
    p: Vec<f64>,
    y: Vec<f64>,
    zl: Vec<f64>,
    zu: Vec<f64>,
}

/// The functions at an iterate's primal point.
#[derive(Debug, Clone)]
pub(super) struct Values {
    pub(super) f: f64,
    /// The row residuals ([`Layout::residual`]).
    pub(super) e: Vec<f64>,
    /// θ = ‖e‖₁.
    pub(super) theta: f64,
}

/// What the line search found.
struct Accepted {
    p: Vec<f64>,
    values: Values,
    alpha: f64,
    step: Step,
    dzl: Vec<f64>,
    dzu: Vec<f64>,
}

/// The solver of one problem.
pub(super) struct Ipm<'a, N: Nlp> {
    nlp: &'a N,
    options: &'a Options,
    pub(super) layout: Layout,
    structure: Structure,
    jacobian_values: Vec<f64>,
    hessian_values: Vec<f64>,
    gradient: Vec<f64>,
    filter: Filter,
    pub(super) mu: f64,
    /// The adaptive rule of μ; none for the monotone rule alone, which the
    /// restoration phase's own iteration keeps.
    rule: Option<Adaptive>,
    iterations: usize,
    restoration_iterations: usize,
}

impl<'a, N: Nlp> Ipm<'a, N> {
    /// The solver of `nlp`, on `reused` where it has the problem's
    /// structure (else on a structure built here).
    pub(super) fn new(
        nlp: &'a N,
        options: &'a Options,
        reused: Option<Structure>,
    ) -> Result<Self, String> {
        let layout = Layout::new(nlp);
        let jacobian_structure = nlp.jacobian_structure();
        let hessian_structure = nlp.hessian_structure();
        let mut structure = match reused {
            Some(s) if s.fits(&layout, &jacobian_structure, &hessian_structure) => s,
            _ => Structure::new(&layout, jacobian_structure, hessian_structure)?,
        };
        structure.kkt.forget_corrections();
        Ok(Ipm {
            nlp,
            options,
            jacobian_values: vec![0.0; structure.jacobian_structure.len()],
            hessian_values: vec![0.0; structure.hessian_structure.len()],
            gradient: vec![0.0; layout.n],
            structure,
            layout,
            filter: Filter::new(f64::INFINITY),
            mu: options.initial_barrier,
            rule: None,
            iterations: 0,
            restoration_iterations: 0,
        })
    }

    /// The problem.
    pub(super) fn nlp(&self) -> &'a N {
        self.nlp
    }

    /// The options.
    pub(super) fn options(&self) -> &'a Options {
        self.options
    }

    /// Iterations so far.
    pub(super) fn iterations(&self) -> usize {
        self.iterations
    }

    /// Whether the filter accepts (θ, φ).
    pub(super) fn accepts(&self, theta: f64, phi: f64) -> bool {
        self.filter.accepts(theta, phi)
    }

    /// A solve that could not begin.
    fn failure(start: Start, message: String) -> Solution {
        Solution {
            status: Status::Failed(message),
            objective: f64::NAN,
            violation: f64::NAN,
            x: start.x,
            multipliers: Multipliers::default(),
            iterations: 0,
            restoration_iterations: 0,
        }
    }

    fn x<'p>(&self, p: &'p [f64]) -> &'p [f64] {
        &p[..self.layout.n]
    }

    /// f and the row residuals at p, or none where they are not finite.
    pub(super) fn values(&self, p: &[f64]) -> Option<Values> {
        let x = self.x(p);
        let f = self.nlp.objective(x);
        let mut c = vec![0.0; self.layout.rows.len()];
        self.nlp.constraints(x, &mut c);
        let e = self.layout.residual(p, &c);
        let theta = e.iter().map(|v| v.abs()).sum();
        (f.is_finite() && e.iter().all(|v| v.is_finite())).then_some(Values { f, e, theta })
    }

    /// The slacks of x: c(x) moved inside the rows' bounds.
    pub(super) fn with_slacks(&self, x: &[f64], push: f64) -> Vec<f64> {
        let mut c = vec![0.0; self.layout.rows.len()];
        self.nlp.constraints(x, &mut c);
        let mut p = x.to_vec();
        p.extend(self.layout.inequalities.iter().map(|&r| c[r]));
        self.layout.pushed(&mut p, push);
        p
    }

    /// The starting iterate of `start`.
    fn initial(&self, start: &Start) -> Result<Iterate, String> {
        let n = self.layout.n;
        if start.x.len() != n {
            return Err(format!(
                "the start has {} entries, expected {n}",
                start.x.len()
            ));
        }
        let mut x = start.x.clone();
        self.layout.pushed(&mut x, self.options.bound_push);
        let p = self.with_slacks(&x, self.options.bound_push);
        let size = p.len();
        let (lower, upper) = self.sides();
        let mut it = Iterate {
            p,
            y: vec![0.0; self.layout.rows.len()],
            zl: lower.iter().map(|&l| if l { 1.0 } else { 0.0 }).collect(),
            zu: upper.iter().map(|&u| if u { 1.0 } else { 0.0 }).collect(),
        };
        if let Some(warm) = &start.multipliers {
            if warm.constraints.len() != self.layout.rows.len()
                || warm.lower.len() != n
                || warm.upper.len() != n
            {
                return Err("the start's multipliers do not fit the problem".into());
            }
            it.y.clone_from(&warm.constraints);
            // Bound multipliers of x as given; those of the slacks from the
            // row multipliers, whose sign says which side was active.
            let floor = self.options.bound_push.max(self.mu);
            for i in 0..size {
                let (zl, zu) = if i < n {
                    (warm.lower[i], warm.upper[i])
                } else {
                    let y = warm.constraints[self.layout.inequalities[i - n]];
                    ((-y).max(0.0), y.max(0.0))
                };
                if lower[i] {
                    it.zl[i] = zl.max(floor);
                }
                if upper[i] {
                    it.zu[i] = zu.max(floor);
                }
            }
        }
        Ok(it)
    }

    /// Which entries of p have a finite lower and a finite upper bound.
    fn sides(&self) -> (Vec<bool>, Vec<bool>) {
        let b = &self.layout.bounds;
        (
            b.iter().map(|b| b.lo.is_finite()).collect(),
            b.iter().map(|b| b.hi.is_finite()).collect(),
        )
    }

    /// ∇f and the Jacobian at x.
    fn differentiate(&mut self, x: &[f64]) {
        self.nlp.gradient(x, &mut self.gradient);
        self.nlp.jacobian(x, &mut self.jacobian_values);
        self.structure.jacobian.fill(&self.jacobian_values);
    }

    /// The gradient of the Lagrangian in p: (∇f + J_xᵀ y, −y_d).
    fn lagrangian_gradient(&self, y: &[f64]) -> Vec<f64> {
        let n = self.layout.n;
        let mut g = vec![0.0; self.layout.bounds.len()];
        g[..n].copy_from_slice(&self.gradient);
        self.structure.jacobian.add_transpose_times(y, &mut g[..n]);
        for (j, &r) in self.layout.inequalities.iter().enumerate() {
            g[n + j] = -y[r];
        }
        g
    }

    /// The optimality error E_μ (Wächter & Biegler 2006, eq. 5) and the
    /// largest row residual.
    fn error(&self, it: &Iterate, values: &Values, mu: f64) -> f64 {
        let g = self.lagrangian_gradient(&it.y);
        let dual = g
            .iter()
            .zip(it.zl.iter().zip(&it.zu))
            .map(|(g, (l, u))| (g - l + u).abs())
            .fold(0.0, f64::max);
        let primal = values.e.iter().fold(0.0f64, |m, e| m.max(e.abs()));
        let mut complementarity = 0.0f64;
        for (i, b) in self.layout.bounds.iter().enumerate() {
            if b.lo.is_finite() {
                complementarity = complementarity.max(((it.p[i] - b.lo) * it.zl[i] - mu).abs());
            }
            if b.hi.is_finite() {
                complementarity = complementarity.max(((b.hi - it.p[i]) * it.zu[i] - mu).abs());
            }
        }
        let z_sum: f64 = it.zl.iter().chain(&it.zu).map(|z| z.abs()).sum();
        let y_sum: f64 = it.y.iter().map(|y| y.abs()).sum();
        let count = (it.y.len() + 2 * it.p.len()).max(1) as f64;
        let s_d = ((y_sum + z_sum) / count).max(S_MAX) / S_MAX;
        let s_c = (z_sum / (2 * it.p.len()).max(1) as f64).max(S_MAX) / S_MAX;
        (dual / s_d).max(primal).max(complementarity / s_c)
    }

    /// Σ = Z_L (P − P_L)⁻¹ + Z_U (P_U − P)⁻¹ of every entry of p.
    fn sigma(&self, it: &Iterate) -> Vec<f64> {
        self.layout
            .bounds
            .iter()
            .enumerate()
            .map(|(i, b)| {
                let lo = if b.lo.is_finite() {
                    it.zl[i] / (it.p[i] - b.lo)
                } else {
                    0.0
                };
                let hi = if b.hi.is_finite() {
                    it.zu[i] / (b.hi - it.p[i])
                } else {
                    0.0
                };
                lo + hi
            })
            .collect()
    }

    /// ∇φ_μ in p: the gradient of f with the barrier's.
    fn barrier_gradient(&self, p: &[f64], mu: f64) -> Vec<f64> {
        let mut g = vec![0.0; p.len()];
        g[..self.layout.n].copy_from_slice(&self.gradient);
        for (i, b) in self.layout.bounds.iter().enumerate() {
            if b.lo.is_finite() {
                g[i] -= mu / (p[i] - b.lo);
            }
            if b.hi.is_finite() {
                g[i] += mu / (b.hi - p[i]);
            }
        }
        g
    }

    /// The right-hand side of the Newton step at `it` for the row
    /// residuals `rows` and the barrier parameter `mu`: −(∇φ_μ + Jᵀy) and
    /// −rows.
    fn rhs(&self, it: &Iterate, rows: &[f64], mu: f64) -> Rhs {
        let n = self.layout.n;
        let mut g = self.barrier_gradient(&it.p, mu);
        self.structure
            .jacobian
            .add_transpose_times(&it.y, &mut g[..n]);
        for (j, &r) in self.layout.inequalities.iter().enumerate() {
            g[n + j] -= it.y[r];
        }
        let s = g[n..].iter().map(|v| -v).collect();
        g.truncate(n);
        Rhs {
            x: g.iter().map(|v| -v).collect(),
            s,
            rows: rows.iter().map(|v| -v).collect(),
        }
    }

    /// The bound-multiplier steps of a primal step Δp at the barrier
    /// parameter `mu`: Δz_L = μ/(p − p_L) − z_L − z_L Δp/(p − p_L) and its
    /// upper twin.
    fn multiplier_steps(&self, it: &Iterate, dp: &[f64], mu: f64) -> (Vec<f64>, Vec<f64>) {
        let mut dzl = vec![0.0; dp.len()];
        let mut dzu = vec![0.0; dp.len()];
        for (i, b) in self.layout.bounds.iter().enumerate() {
            if b.lo.is_finite() {
                let gap = it.p[i] - b.lo;
                dzl[i] = (mu - it.zl[i] * (gap + dp[i])) / gap;
            }
            if b.hi.is_finite() {
                let gap = b.hi - it.p[i];
                dzu[i] = (mu - it.zu[i] * (gap - dp[i])) / gap;
            }
        }
        (dzl, dzu)
    }

    /// The largest α ∈ (0, 1] with p + αΔp ≥ (1 − τ)(p − p_L) from its
    /// bounds (the fraction-to-the-boundary rule).
    fn primal_fraction(&self, p: &[f64], dp: &[f64], tau: f64) -> f64 {
        let mut alpha = 1.0f64;
        for (i, b) in self.layout.bounds.iter().enumerate() {
            if b.lo.is_finite() && dp[i] < 0.0 {
                alpha = alpha.min(-tau * (p[i] - b.lo) / dp[i]);
            }
            if b.hi.is_finite() && dp[i] > 0.0 {
                alpha = alpha.min(tau * (b.hi - p[i]) / dp[i]);
            }
        }
        alpha
    }

    /// The largest α ∈ (0, 1] with z + αΔz ≥ (1 − τ)z for both sides.
    fn dual_fraction(z: &[&[f64]; 2], dz: &[&[f64]; 2], tau: f64) -> f64 {
        let mut alpha = 1.0f64;
        for (z, dz) in z.iter().zip(dz) {
            for (zi, dzi) in z.iter().zip(*dz) {
                if *dzi < 0.0 {
                    alpha = alpha.min(-tau * zi / dzi);
                }
            }
        }
        alpha
    }

    /// Δp = (Δx, Δs) of a step.
    fn primal(step: &Step) -> Vec<f64> {
        let mut dp = step.x.clone();
        dp.extend_from_slice(&step.s);
        dp
    }

    /// p + αΔp.
    fn moved(p: &[f64], dp: &[f64], alpha: f64) -> Vec<f64> {
        p.iter().zip(dp).map(|(v, d)| v + alpha * d).collect()
    }

    /// Runs the iteration from `start`; `stop(p, error)` ends it early
    /// (the restoration phase's return test, a caller's own); `restoring`: this is the
    /// restoration problem, which has no restoration of its own.
    pub(super) fn run(
        &mut self,
        start: Start,
        stop: &mut dyn FnMut(&[f64], f64) -> bool,
        restoring: bool,
        budget: usize,
    ) -> Solution {
        let mut it = match self.initial(&start) {
            Ok(it) => it,
            Err(message) => return Self::failure(start, message),
        };
        let Some(mut values) = self.values(&it.p) else {
            return self.finish(
                it,
                None,
                Status::Failed("f or c is not finite at the start".into()),
            );
        };
        self.differentiate(&it.p[..self.layout.n]);
        let theta_scale = values.theta.max(1.0);
        let theta_min = 1e-4 * theta_scale;
        self.filter = Filter::new(1e4 * theta_scale);
        self.rule = (!restoring).then(Adaptive::free);
        let mut tau = TAU_MIN.max(1.0 - self.mu);
        let mut short_steps = 0;
        let mut last_restoration = None;
        let tolerance = self.options.tolerance;
        loop {
            let violation = values.e.iter().fold(0.0f64, |m, e| m.max(e.abs()));
            let error = self.error(&it, &values, 0.0);
            if error <= tolerance && violation <= self.options.feasibility_tolerance {
                return self.finish(it, Some(values), Status::Optimal);
            }
            if self.iterations > 0 && stop(&it.p, error) {
                return self.finish(it, Some(values), Status::Stopped);
            }
            if self.iterations >= budget {
                return self.finish(it, Some(values), Status::MaxIterations);
            }
            if self.update_barrier(&it, &values, error) {
                tau = TAU_MIN.max(1.0 - self.mu);
                self.filter.clear();
            }
            self.iterations += 1;
            let x = it.p[..self.layout.n].to_vec();
            self.nlp.hessian(&x, 1.0, &it.y, &mut self.hessian_values);
            self.structure.hessian.fill(&self.hessian_values);
            let sigma = self.sigma(&it);
            let (sigma_x, sigma_s) = sigma.split_at(self.layout.n);
            if let Err(message) = self.structure.factor(sigma_x, sigma_s, self.mu) {
                return self.finish(it, Some(values), Status::Failed(message));
            }
            if self.rule.as_ref().is_some_and(Adaptive::is_free) && self.probe(&it, &values, error)
            {
                tau = TAU_MIN.max(1.0 - self.mu);
                self.filter.clear();
            }
            let rhs = self.rhs(&it, &values.e, self.mu);
            let step = self.structure.kkt.solve(&rhs);
            let accepted = self.line_search(&it, &values, &rhs, step, tau, theta_min);
            short_steps = match &accepted {
                Some(a) if a.alpha < SHORT_STEP => short_steps + 1,
                _ => 0,
            };
            let accepted = accepted.filter(|_| restoring || short_steps < STALLED);
            match accepted {
                Some(accepted) => {
                    let alpha_z = Self::dual_fraction(
                        &[&it.zl, &it.zu],
                        &[&accepted.dzl, &accepted.dzu],
                        tau,
                    );
                    for (y, dy) in it.y.iter_mut().zip(&accepted.step.y) {
                        *y += accepted.alpha * dy;
                    }
                    for (z, dz) in it.zl.iter_mut().zip(&accepted.dzl) {
                        *z += alpha_z * dz;
                    }
                    for (z, dz) in it.zu.iter_mut().zip(&accepted.dzu) {
                        *z += alpha_z * dz;
                    }
                    it.p = accepted.p;
                    values = accepted.values;
                    self.safeguard(&mut it);
                }
                None if self.acceptable_point(&it, &values) => {
                    return self.finish(it, Some(values), Status::Optimal);
                }
                None if restoring => {
                    return self.finish(
                        it,
                        Some(values),
                        Status::Failed("the restoration phase's line search failed".into()),
                    );
                }
                None => {
                    let phi = self.layout.barrier(values.f, &it.p, self.mu);
                    self.filter.add(values.theta, phi);
                    let again =
                        last_restoration.is_some_and(|at| self.iterations <= at + RESTORED_AGAIN);
                    match restoration::restore(self, &it.p, &values.e, budget, again) {
                        Ok((p, used)) => {
                            self.iterations += used;
                            self.restoration_iterations += used;
                            last_restoration = Some(self.iterations);
                            if let Some(rule) = &mut self.rule {
                                *rule = Adaptive::free();
                            }
                            it = self.recentred(p);
                            let Some(v) = self.values(&it.p) else {
                                return self.finish(
                                    it,
                                    None,
                                    Status::Failed("f or c is not finite after restoration".into()),
                                );
                            };
                            values = v;
                        }
                        Err((status, used)) => {
                            self.iterations += used;
                            self.restoration_iterations += used;
                            return self.finish(it, Some(values), status);
                        }
                    }
                }
            }
            self.differentiate(&it.p[..self.layout.n]);
        }
    }

    /// The barrier parameter before an iteration's factorization, from the
    /// iterate and its optimality `error`; whether it changed. In the
    /// adaptive rule's free mode: the fixed mode's start
    /// where the optimality error has not fallen enough. In the fixed mode,
    /// and under the monotone rule: μ decreased while the barrier problem
    /// is solved to κ_ε μ, unless the error has fallen below the fixed
    /// mode's reference, which frees the rule again.
    fn update_barrier(&mut self, it: &Iterate, values: &Values, error: f64) -> bool {
        let tolerance = self.options.tolerance;
        if let Some(rule) = self.rule.as_mut().filter(|rule| rule.is_free()) {
            if rule.progressing(error) {
                return false;
            }
            let mean = self.layout.mean_complementarity(&it.p, &it.zl, &it.zu);
            self.mu = barrier::fixed_start(self.mu, mean.unwrap_or(0.0), tolerance);
            return true;
        }
        let mut changed = false;
        while self.mu > tolerance / 10.0
            && self.error(it, values, self.mu) <= KAPPA_EPSILON * self.mu
        {
            if self.rule.as_mut().is_some_and(|rule| rule.frees(error)) {
                break;
            }
            self.mu = barrier::decreased(self.mu, tolerance);
            changed = true;
        }
        changed
    }

    /// The free mode's μ for this iteration's step; whether it changed.
    /// Mehrotra's probing heuristic on the affine-scaling step (the step
    /// at μ = 0 from the factorization just made, without iterative
    /// refinement: it only sets μ), safeguarded by the optimality `error`,
    /// never above the last μ nor below ε/10.
    fn probe(&mut self, it: &Iterate, values: &Values, error: f64) -> bool {
        let rhs = self.rhs(it, &values.e, 0.0);
        let dp = Self::primal(&self.structure.kkt.estimate(&rhs));
        let (dzl, dzu) = self.multiplier_steps(it, &dp, 0.0);
        let alpha_p = self.primal_fraction(&it.p, &dp, 1.0);
        let alpha_z = Self::dual_fraction(&[&it.zl, &it.zu], &[&dzl, &dzu], 1.0);
        let now = self.layout.mean_complementarity(&it.p, &it.zl, &it.zu);
        let after = self.layout.mean_complementarity(
            &Self::moved(&it.p, &dp, alpha_p),
            &Self::moved(&it.zl, &dzl, alpha_z),
            &Self::moved(&it.zu, &dzu, alpha_z),
        );
        let (Some(now), Some(after)) = (now, after) else {
            return false;
        };
        let mu = barrier::probed(now, after, error)
            .max(self.options.tolerance / 10.0)
            .min(self.mu);
        let changed = mu != self.mu;
        self.mu = mu;
        changed
    }

    /// Whether `it` solves the problem to [`ACCEPTABLE_TOLERANCE`].
    fn acceptable_point(&self, it: &Iterate, values: &Values) -> bool {
        let violation = values.e.iter().fold(0.0f64, |m, e| m.max(e.abs()));
        violation <= self.options.feasibility_tolerance
            && self.error(it, values, 0.0) <= ACCEPTABLE_TOLERANCE
    }

    /// Whether every entry of Δp is below [`TINY_STEP`] relative to p.
    fn tiny(p: &[f64], dp: &[f64]) -> bool {
        p.iter()
            .zip(dp)
            .all(|(v, d)| d.abs() <= TINY_STEP * (1.0 + v.abs()))
    }

    /// The iterate at p after restoration: y = 0, bound multipliers
    /// μ/(distance to the bound).
    fn recentred(&self, p: Vec<f64>) -> Iterate {
        let mut zl = vec![0.0; p.len()];
        let mut zu = vec![0.0; p.len()];
        for (i, b) in self.layout.bounds.iter().enumerate() {
            if b.lo.is_finite() {
                zl[i] = (self.mu / (p[i] - b.lo)).min(1e3);
            }
            if b.hi.is_finite() {
                zu[i] = (self.mu / (b.hi - p[i])).min(1e3);
            }
        }
        Iterate {
            y: vec![0.0; self.layout.rows.len()],
            p,
            zl,
            zu,
        }
    }

    /// Keeps each bound multiplier within a factor κ_Σ of μ/(distance)
    /// (Wächter & Biegler 2006, eq. 16).
    fn safeguard(&self, it: &mut Iterate) {
        for (i, b) in self.layout.bounds.iter().enumerate() {
            if b.lo.is_finite() {
                let gap = it.p[i] - b.lo;
                it.zl[i] =
                    it.zl[i].clamp(self.mu / (KAPPA_SIGMA * gap), KAPPA_SIGMA * self.mu / gap);
            }
            if b.hi.is_finite() {
                let gap = b.hi - it.p[i];
                it.zu[i] =
                    it.zu[i].clamp(self.mu / (KAPPA_SIGMA * gap), KAPPA_SIGMA * self.mu / gap);
            }
        }
    }

    /// Whether the filter, the switching condition and the Armijo or
    /// sufficient-decrease conditions accept a trial point (θ_t, φ_t) at
    /// step α; Some(whether it was an f-type step) when accepted.
    #[allow(clippy::too_many_arguments)]
    fn acceptable(
        &self,
        theta: f64,
        phi: f64,
        trial_theta: f64,
        trial_phi: f64,
        alpha: f64,
        slope: f64,
        theta_min: f64,
    ) -> Option<bool> {
        if !self.filter.accepts(trial_theta, trial_phi) {
            return None;
        }
        let switching = slope < 0.0 && alpha * (-slope).powf(S_PHI) > DELTA * theta.powf(S_THETA);
        if switching && theta <= theta_min {
            return (trial_phi <= phi + ETA_PHI * alpha * slope).then_some(true);
        }
        let decrease =
            trial_theta <= (1.0 - GAMMA_THETA) * theta || trial_phi <= phi - GAMMA_PHI * theta;
        decrease.then_some(false)
    }

    /// The smallest step the line search tries before it gives up
    /// (Wächter & Biegler 2006, eq. 23).
    fn min_step(theta: f64, slope: f64, theta_min: f64) -> f64 {
        let bound = if slope < 0.0 {
            let by_phi = GAMMA_PHI * theta / -slope;
            if theta <= theta_min {
                GAMMA_THETA
                    .min(by_phi)
                    .min(DELTA * theta.powf(S_THETA) / (-slope).powf(S_PHI))
            } else {
                GAMMA_THETA.min(by_phi)
            }
        } else {
            GAMMA_THETA
        };
        GAMMA_ALPHA * bound
    }

    /// The backtracking filter line search with second-order corrections
    /// (Wächter & Biegler 2006, Algorithm A, steps A.5–A.10).
    fn line_search(
        &mut self,
        it: &Iterate,
        values: &Values,
        rhs: &Rhs,
        step: Step,
        tau: f64,
        theta_min: f64,
    ) -> Option<Accepted> {
        let dp = Self::primal(&step);
        let gradient = self.barrier_gradient(&it.p, self.mu);
        let slope: f64 = gradient.iter().zip(&dp).map(|(g, d)| g * d).sum();
        let (theta, phi) = (values.theta, self.layout.barrier(values.f, &it.p, self.mu));
        let alpha_max = self.primal_fraction(&it.p, &dp, tau);
        let alpha_min = Self::min_step(theta, slope, theta_min);
        if Self::tiny(&it.p, &dp) {
            let trial = Self::moved(&it.p, &dp, alpha_max);
            let trial_values = self.values(&trial)?;
            let (dzl, dzu) = self.multiplier_steps(it, &dp, self.mu);
            return Some(Accepted {
                p: trial,
                values: trial_values,
                alpha: alpha_max,
                step,
                dzl,
                dzu,
            });
        }
        let mut alpha = alpha_max;
        let mut first = true;
        while alpha >= alpha_min {
            let trial = Self::moved(&it.p, &dp, alpha);
            if let Some(trial_values) = self.values(&trial) {
                let trial_phi = self.layout.barrier(trial_values.f, &trial, self.mu);
                if let Some(f_type) = self.acceptable(
                    theta,
                    phi,
                    trial_values.theta,
                    trial_phi,
                    alpha,
                    slope,
                    theta_min,
                ) {
                    if !f_type {
                        self.filter
                            .add((1.0 - GAMMA_THETA) * theta, phi - GAMMA_PHI * theta);
                    }
                    let (dzl, dzu) = self.multiplier_steps(it, &dp, self.mu);
                    return Some(Accepted {
                        p: trial,
                        values: trial_values,
                        alpha,
                        step,
                        dzl,
                        dzu,
                    });
                }
                if first && trial_values.theta >= theta {
                    let corrected = self.second_order_correction(
                        it,
                        values,
                        rhs,
                        (alpha, &trial_values),
                        tau,
                        (theta, phi, slope, theta_min),
                    );
                    if corrected.is_some() {
                        return corrected;
                    }
                }
            }
            first = false;
            alpha /= 2.0;
        }
        None
    }

    /// Up to four second-order corrections of a rejected first trial
    /// (Wächter & Biegler 2006, §2.4, A.5.5–A.5.10): the step again with the
    /// row residuals c_soc = α c_k + c(x_trial), accumulated.
    fn second_order_correction(
        &mut self,
        it: &Iterate,
        values: &Values,
        rhs: &Rhs,
        (alpha, trial): (f64, &Values),
        tau: f64,
        (theta, phi, slope, theta_min): (f64, f64, f64, f64),
    ) -> Option<Accepted> {
        let mut soc: Vec<f64> = values
            .e
            .iter()
            .zip(&trial.e)
            .map(|(e, t)| alpha * e + t)
            .collect();
        let mut theta_old = trial.theta;
        for _ in 0..MAX_SOC {
            let corrected = Rhs {
                rows: soc.iter().map(|v| -v).collect(),
                ..rhs.clone()
            };
            let step = self.structure.kkt.solve(&corrected);
            let dp = Self::primal(&step);
            let alpha_soc = self.primal_fraction(&it.p, &dp, tau);
            let p = Self::moved(&it.p, &dp, alpha_soc);
            let soc_values = self.values(&p)?;
            let soc_phi = self.layout.barrier(soc_values.f, &p, self.mu);
            if let Some(f_type) = self.acceptable(
                theta,
                phi,
                soc_values.theta,
                soc_phi,
                alpha,
                slope,
                theta_min,
            ) {
                if !f_type {
                    self.filter
                        .add((1.0 - GAMMA_THETA) * theta, phi - GAMMA_PHI * theta);
                }
                let (dzl, dzu) = self.multiplier_steps(it, &dp, self.mu);
                return Some(Accepted {
                    p,
                    values: soc_values,
                    alpha: alpha_soc,
                    step,
                    dzl,
                    dzu,
                });
            }
            if soc_values.theta > KAPPA_SOC * theta_old {
                return None;
            }
            theta_old = soc_values.theta;
            for (s, e) in soc.iter_mut().zip(&soc_values.e) {
                *s = alpha_soc * *s + e;
            }
        }
        None
    }

    /// The solution at the iterate.
    fn finish(&self, it: Iterate, values: Option<Values>, status: Status) -> Solution {
        let n = self.layout.n;
        let x = it.p[..n].to_vec();
        let mut c = vec![0.0; self.layout.rows.len()];
        self.nlp.constraints(&x, &mut c);
        let violation = c
            .iter()
            .zip(&self.layout.rows)
            .map(|(c, b)| b.excess(*c, 1.0))
            .fold(0.0, f64::max);
        let objective = values.map_or(f64::NAN, |v| v.f);
        Solution {
            status,
            objective,
            violation,
            multipliers: Multipliers {
                constraints: it.y,
                lower: it.zl[..n].to_vec(),
                upper: it.zu[..n].to_vec(),
            },
            x,
            iterations: self.iterations,
            restoration_iterations: self.restoration_iterations,
        }
    }
}
