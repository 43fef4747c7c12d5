//! The feasibility restoration phase (Wächter & Biegler 2006, §3.3): when
//! the line search finds no acceptable step, the interior-point method
//! itself solves
//!
//! ```text
//! minimize ρ Σ_r (p_r + n_r) + ζ/2 ‖D_R (x − x_R)‖²
//! subject to c_L ≤ c(x) − p + n ≤ c_U,   x_L ≤ x ≤ x_U,   p, n ≥ 0
//! ```
//!
//! from the current point x_R (ρ = 1000, ζ = √μ, D_R = diag(min(1, 1/|x_R|))),
//! and returns as soon as its iterate's violation is below 0.9 times the
//! one it started from and the main filter accepts it. When it converges
//! instead, the point minimizes the violation locally: the problem is
//! reported infeasible unless that point is feasible after all.

use super::ipm::Ipm;
use super::{Bound, Nlp, Options, Start, Status};

/// ρ, the weight of the violation.
const RHO: f64 = 1000.0;
/// The violation the restoration phase must reach, as a fraction of the
/// one it started from.
const KAPPA_RESTORATION: f64 = 0.9;

/// The restoration problem over an NLP: variables (x, p, n). The NLP is a
/// trait object, so that the restoration problem is one type whatever the
/// problem it restores.
struct Feasibility<'a> {
    nlp: &'a dyn Nlp,
    n: usize,
    m: usize,
    reference: Vec<f64>,
    /// ζ D_R², per variable.
    weights: Vec<f64>,
}

impl Nlp for Feasibility<'_> {
    fn variable_bounds(&self) -> Vec<Bound> {
        let mut bounds = self.nlp.variable_bounds();
        bounds.extend(std::iter::repeat_n(
            Bound::between(0.0, f64::INFINITY),
            2 * self.m,
        ));
        bounds
    }

    fn constraint_bounds(&self) -> Vec<Bound> {
        self.nlp.constraint_bounds()
    }

    fn objective(&self, v: &[f64]) -> f64 {
        let proximal: f64 = (0..self.n)
            .map(|i| self.weights[i] * (v[i] - self.reference[i]).powi(2))
            .sum();
        RHO * v[self.n..].iter().sum::<f64>() + 0.5 * proximal
    }

    fn gradient(&self, v: &[f64], gradient: &mut [f64]) {
        for i in 0..self.n {
            gradient[i] = self.weights[i] * (v[i] - self.reference[i]);
        }
        gradient[self.n..].fill(RHO);
    }

    fn constraints(&self, v: &[f64], values: &mut [f64]) {
        self.nlp.constraints(&v[..self.n], values);
        let (p, n) = v[self.n..].split_at(self.m);
        for ((c, p), n) in values.iter_mut().zip(p).zip(n) {
            *c += n - p;
        }
    }

    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        let mut structure = self.nlp.jacobian_structure();
        structure.extend((0..self.m).map(|r| (r, self.n + r)));
        structure.extend((0..self.m).map(|r| (r, self.n + self.m + r)));
        structure
    }

    fn jacobian(&self, v: &[f64], values: &mut [f64]) {
        let own = values.len() - 2 * self.m;
        self.nlp.jacobian(&v[..self.n], &mut values[..own]);
        let (p, n) = values[own..].split_at_mut(self.m);
        p.fill(-1.0);
        n.fill(1.0);
    }

    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        let mut structure = self.nlp.hessian_structure();
        structure.extend((0..self.n).map(|i| (i, i)));
        structure
    }

    fn hessian(&self, v: &[f64], sigma: f64, y: &[f64], values: &mut [f64]) {
        let own = values.len() - self.n;
        self.nlp.hessian(&v[..self.n], 0.0, y, &mut values[..own]);
        for (h, w) in values[own..].iter_mut().zip(&self.weights) {
            *h = sigma * w;
        }
    }
}

/// p and n of a row with residual c at barrier μ: the minimizer of the
/// restoration's barrier problem in (p, n) for fixed x (eq. 33).
fn split(c: f64, mu: f64) -> (f64, f64) {
    let a = (mu - RHO * c) / (2.0 * RHO);
    let n = a + (a * a + mu * c / (2.0 * RHO)).sqrt();
    (c + n, n)
}

/// Restores feasibility from the outer iterate's primal p (x, s) with row
/// residuals e: the new primal (x, s) and the iterations it took, or the
/// status the solve ends with and those iterations. It returns as soon as
/// θ has fallen by [`KAPPA_RESTORATION`] and the outer filter accepts the
/// point; `thorough`: only once the rows hold to the feasibility tolerance,
/// so that it ends either feasible or at a minimum of the infeasibility.
pub(super) fn restore<N: Nlp>(
    outer: &mut Ipm<'_, N>,
    p: &[f64],
    e: &[f64],
    budget: usize,
    thorough: bool,
) -> Result<(Vec<f64>, usize), (Status, usize)> {
    let (n, m) = (outer.layout.n, e.len());
    let mu = outer.mu.max(e.iter().fold(0.0f64, |a, v| a.max(v.abs())));
    let reference = p[..n].to_vec();
    let zeta = outer.mu.sqrt();
    let weights = reference
        .iter()
        .map(|x| zeta * (1.0 / x.abs()).min(1.0).powi(2))
        .collect();
    let problem = Feasibility {
        nlp: outer.nlp(),
        n,
        m,
        reference: reference.clone(),
        weights,
    };
    let mut x = reference;
    let (ps, ns): (Vec<f64>, Vec<f64>) = e.iter().map(|&c| split(c, mu)).unzip();
    x.extend(ps);
    x.extend(ns);
    let options = Options {
        initial_barrier: mu,
        ..outer.options().clone()
    };
    let mut inner = match Ipm::new(&problem, &options, None) {
        Ok(inner) => inner,
        Err(message) => return Err((Status::Failed(message), 0)),
    };
    let theta_start: f64 = e.iter().map(|v| v.abs()).sum();
    let feasible = outer.options().feasibility_tolerance;
    let mut returned = None;
    let slacks = n + 2 * m;
    let mut stop = |v: &[f64], _error: f64| {
        let mut primal = v[..n].to_vec();
        primal.extend_from_slice(&v[slacks..]);
        let Some(values) = outer.values(&primal) else {
            return false;
        };
        let phi = outer.layout.barrier(values.f, &primal, outer.mu);
        let target = if thorough {
            feasible
        } else {
            KAPPA_RESTORATION * theta_start
        };
        let ok = values.theta <= target && outer.accepts(values.theta, phi);
        if ok {
            returned = Some(primal);
        }
        ok
    };
    let remaining = budget.saturating_sub(outer.iterations());
    let solution = inner.run(
        Start {
            x,
            multipliers: None,
        },
        &mut stop,
        true,
        remaining,
    );
    let used = solution.iterations;
    if let Some(primal) = returned {
        return Ok((primal, used));
    }
    match solution.status {
        Status::Optimal => {
            let primal = outer.with_slacks(&solution.x[..n], options.bound_push);
            match outer.values(&primal) {
                Some(v) if v.e.iter().all(|e| e.abs() <= options.feasibility_tolerance) => {
                    Ok((primal, used))
                }
                _ => Err((Status::Infeasible, used)),
            }
        }
        status => Err((status, used)),
    }
}
