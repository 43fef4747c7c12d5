//! The interior-point method on small problems with known answers, its KKT
//! step against a dense solve of the unreduced system, inertia correction,
//! infeasibility.

use nalgebra::{DMatrix, DVector, SVector};
use num_dual::{Dual2Vec, hessian, jacobian};

use super::kkt::{Kkt, Rhs};
use super::sparse::Sparse;
use super::*;
use crate::dynamics::Scalar;

/// A small problem written once, generic over the scalar.
trait Small {
    fn bounds(&self) -> Vec<Bound>;
    fn rows(&self) -> Vec<Bound>;
    fn f<D: Scalar>(&self, x: &[D]) -> D;
    fn c<D: Scalar>(&self, x: &[D], out: &mut [D]);
}

/// A [`Small`] problem of N variables as an NLP with dense derivatives by
/// dual numbers.
struct Dense<P: Small, const N: usize>(P);

impl<P: Small, const N: usize> Dense<P, N> {
    fn n(&self) -> usize {
        self.0.bounds().len()
    }

    fn m(&self) -> usize {
        self.0.rows().len()
    }
}

impl<P: Small, const N: usize> Nlp for Dense<P, N> {
    fn variable_bounds(&self) -> Vec<Bound> {
        self.0.bounds()
    }

    fn constraint_bounds(&self) -> Vec<Bound> {
        self.0.rows()
    }

    fn objective(&self, x: &[f64]) -> f64 {
        self.0.f(x)
    }

    fn gradient(&self, x: &[f64], gradient: &mut [f64]) {
        let (_, g, _) = hessian(
            |v: SVector<Dual2Vec<f64, _>, N>| self.0.f(v.as_slice()),
            &SVector::<f64, N>::from_column_slice(x),
        );
        gradient.copy_from_slice(g.as_slice());
    }

    fn constraints(&self, x: &[f64], values: &mut [f64]) {
        self.0.c(x, values);
    }

    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        (0..self.m())
            .flat_map(|r| (0..self.n()).map(move |c| (r, c)))
            .collect()
    }

    fn jacobian(&self, x: &[f64], values: &mut [f64]) {
        let m = self.m();
        if m == 0 {
            return;
        }
        let (_, j) = jacobian(
            |v: SVector<_, N>| {
                let mut out = vec![v[0] * 0.0; m];
                self.0.c(v.as_slice(), &mut out);
                DVector::from_vec(out)
            },
            &SVector::<f64, N>::from_column_slice(x),
        );
        for (k, (r, c)) in self.jacobian_structure().into_iter().enumerate() {
            values[k] = j[(r, c)];
        }
    }

    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        (0..self.n())
            .flat_map(|r| (0..=r).map(move |c| (r, c)))
            .collect()
    }

    fn hessian(&self, x: &[f64], sigma: f64, y: &[f64], values: &mut [f64]) {
        let m = self.m();
        let (_, _, h) = hessian(
            |v: SVector<Dual2Vec<f64, _>, N>| {
                let mut out = vec![v[0] * 0.0; m];
                self.0.c(v.as_slice(), &mut out);
                let f = self.0.f(v.as_slice()) * sigma;
                out.iter().zip(y).fold(f, |l, (c, y)| l + *c * *y)
            },
            &SVector::<f64, N>::from_column_slice(x),
        );
        for (k, (r, c)) in self.hessian_structure().into_iter().enumerate() {
            values[k] = h[(r, c)];
        }
    }
}

/// Hock–Schittkowski problem 71 (IPOPT's own example):
/// min x₁x₄(x₁ + x₂ + x₃) + x₃ s.t. x₁x₂x₃x₄ ≥ 25, Σ x_i² = 40, 1 ≤ x ≤ 5.
struct Hs071;

impl Small for Hs071 {
    fn bounds(&self) -> Vec<Bound> {
        vec![Bound::between(1.0, 5.0); 4]
    }
    fn rows(&self) -> Vec<Bound> {
        vec![Bound::between(25.0, f64::INFINITY), Bound::equal(40.0)]
    }
    fn f<D: Scalar>(&self, x: &[D]) -> D {
        x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]
    }
    fn c<D: Scalar>(&self, x: &[D], out: &mut [D]) {
        out[0] = x[0] * x[1] * x[2] * x[3];
        out[1] = x.iter().fold(x[0] * 0.0, |s, v| s + *v * *v);
    }
}

fn cold(x: Vec<f64>) -> Start {
    Start {
        x,
        multipliers: None,
    }
}

#[test]
fn hock_schittkowski_71_reaches_its_known_optimum() {
    let s = solve(
        &Dense::<_, 4>(Hs071),
        cold(vec![1.0, 5.0, 5.0, 1.0]),
        &Options::default(),
    );
    assert_eq!(s.status, Status::Optimal, "{s:?}");
    // The optimum as Hock and Schittkowski (1981) give it.
    let expected = [1.0, 4.742_999_6, 3.821_149_9, 1.379_408_3];
    for (x, e) in s.x.iter().zip(expected) {
        assert!((x - e).abs() < 1e-6, "{:?}", s.x);
    }
    assert!((s.objective - 17.014_017_3).abs() < 1e-6, "{}", s.objective);
    assert!(s.violation < 1e-8);
    assert!(s.iterations < 20, "{} iterations", s.iterations);
}

/// min (x − 2)² with x ≤ 1: the optimum sits on the bound, z_U = 2.
/// A solve ended by its caller's test stops at the first iterate that
/// passes it, with that iterate's error, and is reported as stopped.
#[test]
fn a_solve_until_a_test_holds_stops_at_the_first_iterate_that_passes_it() {
    let nlp = Dense::<_, 4>(Hs071);
    let full = solve(&nlp, cold(vec![1.0, 5.0, 5.0, 1.0]), &Options::default());
    let mut errors = Vec::new();
    let stopped = Solver::default().solve_until(
        &nlp,
        cold(vec![1.0, 5.0, 5.0, 1.0]),
        &Options::default(),
        &mut |x, error| {
            assert_eq!(x.len(), 4, "the test sees x without the slacks");
            errors.push(error);
            error <= 1e-3
        },
    );
    assert_eq!(stopped.status, Status::Stopped, "{stopped:?}");
    let last = *errors.last().unwrap();
    assert!(last <= 1e-3 && errors[..errors.len() - 1].iter().all(|e| *e > 1e-3));
    // Called once per iteration after the start, the same iterations as
    // the full solve's first ones.
    assert_eq!(errors.len(), stopped.iterations);
    assert!(stopped.iterations < full.iterations);
}

struct AtBound;

impl Small for AtBound {
    fn bounds(&self) -> Vec<Bound> {
        vec![Bound::between(-5.0, 1.0)]
    }
    fn rows(&self) -> Vec<Bound> {
        Vec::new()
    }
    fn f<D: Scalar>(&self, x: &[D]) -> D {
        (x[0] - 2.0) * (x[0] - 2.0)
    }
    fn c<D: Scalar>(&self, _: &[D], _: &mut [D]) {}
}

#[test]
fn an_optimum_at_a_bound_has_the_bound_multiplier_of_the_gradient() {
    let s = solve(
        &Dense::<_, 1>(AtBound),
        cold(vec![0.0]),
        &Options::default(),
    );
    assert_eq!(s.status, Status::Optimal, "{s:?}");
    assert!((s.x[0] - 1.0).abs() < 1e-8, "{:?}", s.x);
    // Stationarity 2(x − 2) + z_U = 0 at x = 1.
    assert!(
        (s.multipliers.upper[0] - 2.0).abs() < 1e-6,
        "{:?}",
        s.multipliers
    );
    assert!(s.multipliers.lower[0].abs() < 1e-6);
}

/// min −x²/2 + x⁴/4 from x = 0.1, where the Hessian −1 + 3x² is negative.
struct DoubleWell;

impl Small for DoubleWell {
    fn bounds(&self) -> Vec<Bound> {
        vec![Bound::FREE]
    }
    fn rows(&self) -> Vec<Bound> {
        Vec::new()
    }
    fn f<D: Scalar>(&self, x: &[D]) -> D {
        -(x[0] * x[0]) * 0.5 + x[0].powi(4) * 0.25
    }
    fn c<D: Scalar>(&self, _: &[D], _: &mut [D]) {}
}

#[test]
fn an_indefinite_hessian_is_regularized_into_a_descent_step() {
    let nlp = Dense::<_, 1>(DoubleWell);
    let x = [0.1];
    let hessian = sparse_hessian(&nlp, &x, &[]);
    let jacobian = Sparse::new(0, &[]);
    let mut kkt = Kkt::new(1, &hessian, &jacobian, vec![], vec![]).unwrap();
    let delta_w = kkt.factor(&hessian, &jacobian, &[0.0], &[], 0.1).unwrap();
    // W = −1 + 3·0.01 = −0.97: the first trial δ_w = 10⁻⁴ grows by 100 until
    // W + δ_w > 0, which first holds at δ_w = 1.
    assert_eq!(delta_w, 1.0);
    let mut g = [0.0];
    nlp.gradient(&x, &mut g);
    let step = kkt.solve(&Rhs {
        x: vec![-g[0]],
        s: vec![],
        rows: vec![],
    });
    assert!(
        (step.x[0] - (-g[0] / (-0.97 + 1.0))).abs() < 1e-12,
        "{:?}",
        step.x
    );
    assert!(step.x[0] * g[0] < 0.0, "a descent direction");
    let s = solve(&nlp, cold(vec![0.1]), &Options::default());
    assert_eq!(s.status, Status::Optimal, "{s:?}");
    assert!(
        (s.x[0] - 1.0).abs() < 1e-8,
        "the minimum at x = 1: {:?}",
        s.x
    );
}

fn sparse_hessian<N: Nlp>(nlp: &N, x: &[f64], y: &[f64]) -> Sparse {
    let structure = nlp.hessian_structure();
    let mut values = vec![0.0; structure.len()];
    nlp.hessian(x, 1.0, y, &mut values);
    let mut h = Sparse::new(x.len(), &structure);
    h.fill(&values);
    h
}

#[test]
fn the_reduced_kkt_step_solves_the_full_system_with_slacks() {
    // HS071 at an interior point, one inequality (with a slack) and one
    // equality: the step from the reduced matrix against a dense solve of
    // the whole 4 + 1 + 2-row system.
    let nlp = Dense::<_, 4>(Hs071);
    let x = [1.5, 4.0, 3.5, 1.6];
    let y = [-0.3, 0.2];
    let hessian = sparse_hessian(&nlp, &x, &y);
    let structure = nlp.jacobian_structure();
    let mut values = vec![0.0; structure.len()];
    nlp.jacobian(&x, &mut values);
    let mut jacobian = Sparse::new(2, &structure);
    jacobian.fill(&values);
    let mut kkt = Kkt::new(4, &hessian, &jacobian, vec![1], vec![0]).unwrap();
    let (sigma_x, sigma_s) = ([0.7, 0.2, 0.4, 1.1], [0.9]);
    let mu = 0.01;
    let delta_w = kkt
        .factor(&hessian, &jacobian, &sigma_x, &sigma_s, mu)
        .unwrap();
    let rhs = Rhs {
        x: vec![0.3, -1.0, 0.5, 2.0],
        s: vec![-0.4],
        rows: vec![0.25, -0.5],
    };
    let step = kkt.solve(&rhs);
    // The unreduced matrix over (x, s, y_eq, y_ineq).
    let delta_c = 1e-8 * mu.powf(0.25);
    let mut k = DMatrix::<f64>::zeros(8, 8);
    let mut h = [0.0; 10];
    nlp.hessian(&x, 1.0, &y, &mut h);
    for (t, (r, c)) in nlp.hessian_structure().into_iter().enumerate() {
        k[(r, c)] = h[t];
        k[(c, r)] = h[t];
    }
    for i in 0..4 {
        k[(i, i)] += sigma_x[i] + delta_w;
        for (row, at) in [(1, 5), (0, 6)] {
            k[(at, i)] = values[row * 4 + i];
            k[(i, at)] = values[row * 4 + i];
        }
    }
    k[(4, 4)] = sigma_s[0] + delta_w;
    k[(4, 6)] = -1.0;
    k[(6, 4)] = -1.0;
    k[(5, 5)] = -delta_c;
    k[(6, 6)] = -delta_c;
    let k = k.view((0, 0), (7, 7)).into_owned();
    let b = DVector::from_vec(vec![0.3, -1.0, 0.5, 2.0, -0.4, -0.5, 0.25]);
    let dense = k.lu().solve(&b).unwrap();
    for i in 0..4 {
        assert!((step.x[i] - dense[i]).abs() < 1e-10, "{:?} {dense}", step.x);
    }
    assert!((step.s[0] - dense[4]).abs() < 1e-10);
    assert!((step.y[1] - dense[5]).abs() < 1e-10);
    assert!((step.y[0] - dense[6]).abs() < 1e-10);
}

/// HS071 with its product row at least `0.0` instead of 25: the same
/// structure, other bounds.
struct Hs071Product(f64);

impl Small for Hs071Product {
    fn bounds(&self) -> Vec<Bound> {
        Hs071.bounds()
    }
    fn rows(&self) -> Vec<Bound> {
        vec![Bound::between(self.0, f64::INFINITY), Bound::equal(40.0)]
    }
    fn f<D: Scalar>(&self, x: &[D]) -> D {
        Hs071.f(x)
    }
    fn c<D: Scalar>(&self, x: &[D], out: &mut [D]) {
        Hs071.c(x, out)
    }
}

#[test]
fn a_reused_solver_gives_each_problem_the_solution_a_fresh_one_gives() {
    let options = Options::default();
    let mut solver = Solver::default();
    let hs071 = |product| Dense::<_, 4>(Hs071Product(product));
    let start = || cold(vec![1.0, 5.0, 5.0, 1.0]);
    let first = solver.solve(&hs071(25.0), start(), &options);
    assert_eq!(first.status, Status::Optimal, "{first:?}");
    // The same structure with a tighter row: its KKT analysis is reused.
    let reused = solver.solve(&hs071(26.0), start(), &options);
    assert_eq!(reused, solve(&hs071(26.0), start(), &options));
    assert!(
        reused.objective > first.objective,
        "the tighter row costs: {} vs {}",
        reused.objective,
        first.objective
    );
    // Another structure, whose solve corrects the inertia, twice: the
    // second solve must not start from the first one's correction.
    let well = Dense::<_, 1>(DoubleWell);
    for x in [0.1, 0.2] {
        let reused = solver.solve(&well, cold(vec![x]), &options);
        assert_eq!(reused, solve(&well, cold(vec![x]), &options));
    }
}

/// x² ≤ −1: no point is feasible.
struct NoFeasiblePoint;

impl Small for NoFeasiblePoint {
    fn bounds(&self) -> Vec<Bound> {
        vec![Bound::FREE, Bound::between(-10.0, 10.0)]
    }
    fn rows(&self) -> Vec<Bound> {
        vec![Bound::at_most(-1.0), Bound::equal(1.0)]
    }
    fn f<D: Scalar>(&self, x: &[D]) -> D {
        x[0] + x[1]
    }
    fn c<D: Scalar>(&self, x: &[D], out: &mut [D]) {
        out[0] = x[0] * x[0];
        out[1] = x[1];
    }
}

#[test]
fn an_infeasible_problem_is_reported_so_after_restoration() {
    let s = solve(
        &Dense::<_, 2>(NoFeasiblePoint),
        cold(vec![2.0, 0.0]),
        &Options::default(),
    );
    assert_eq!(s.status, Status::Infeasible, "{s:?}");
    assert!(s.restoration_iterations > 0);
    // The least violation: x₀ = 0, where x₀² + 1 = 1 (the violation is
    // flat there, 1 + x₀²).
    assert!(s.x[0].abs() < 1e-2, "{:?}", s.x);
    assert!((s.violation - 1.0).abs() < 1e-4, "{}", s.violation);
    assert!(
        (s.x[1] - 1.0).abs() < 1e-6,
        "the satisfiable row holds: {:?}",
        s.x
    );
}
