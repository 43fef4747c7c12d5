//! The Newton step of the primal-dual equations (Wächter & Biegler 2006,
//! eq. 13) from one sparse LDLᵀ factorization.
//!
//! The variables are x and the slacks s of the inequality rows; the
//! unknowns of a step (Δx, Δs, Δy_c, Δy_d) solve
//!
//! ```text
//! ⎡ W + Σ_x + δ_w I     0          J_cᵀ     J_dᵀ  ⎤ ⎡Δx  ⎤   ⎡r_x⎤
//! ⎢ 0                   Σ_s + δ_w I  0       −I    ⎥ ⎢Δs  ⎥ = ⎢r_s⎥
//! ⎢ J_c                 0          −δ_c I    0     ⎥ ⎢Δy_c⎥   ⎢r_c⎥
//! ⎣ J_d                 −I          0       −δ_c I ⎦ ⎣Δy_d⎦   ⎣r_d⎦
//! ```
//!
//! The slack rows and columns are eliminated exactly: with a = Σ_s + δ_w
//! (per inequality row), Δs = (r_s + Δy_d)/a, which leaves
//!
//! ```text
//! ⎡ W + Σ_x + δ_w I   J_cᵀ     J_dᵀ          ⎤ ⎡Δx  ⎤   ⎡r_x        ⎤
//! ⎢ J_c               −δ_c I   0             ⎥ ⎢Δy_c⎥ = ⎢r_c        ⎥
//! ⎣ J_d               0        −(1/a + δ_c) I⎦ ⎣Δy_d⎦   ⎣r_d + r_s/a⎦
//! ```
//!
//! The inequality rows stay in the matrix rather than being condensed into
//! the Hessian block as J_dᵀ D J_d: near a solution a is of order 1/μ on
//! the active rows, and the condensed block's entries of that size swamp
//! W in floating point (a KKT residual larger than the right-hand side was
//! measured on the UR16e plan at μ ~ 10⁻⁹). Kept as rows, an active
//! inequality has a diagonal near −δ_c, like an equality, and an inactive
//! one a large negative diagonal that decouples it.
//!
//! Each eliminated slack block a > 0 is one positive eigenvalue, so the
//! full matrix has the inertia IPOPT asks for (n + m_d positive,
//! m_c + m_d negative, none zero) exactly when this one has n positive and
//! m_c + m_d negative eigenvalues. It is factored by faer's supernodal
//! LDLᵀ: its AMD ordering and symbolic analysis once per problem
//! structure (a [`Solver`](super::Solver) keeps them for the next
//! problem of the same structure), a numeric factorization per trial
//! δ_w, the inertia read from the signs of D (the diagonal of each
//! supernode's block). The matrix is assembled in the AMD order, as the
//! lower triangle the factorization reads, so that no factorization
//! permutes or transposes it first (faer's own path does both, 4 % of a
//! plan's time in `perf`). On the planner's KKT matrices it factors in less
//! than half the time of clarabel's (simplicial) QDLDL, with a smaller
//! residual. Neither pivots, and without pivoting the factorization is
//! stable only while the Hessian block W + Σ + δ_w I is itself positive
//! definite, not merely on the constraints' null space. Near the end of a
//! planner's solve it is not: x columns whose W + Σ diagonal is near zero
//! (inactive bounds at small μ) are eliminated before the collocation rows
//! they meet, and on wafer case 1 at μ = 2.5·10⁻⁹ the pivots ran from
//! −4·10⁻¹⁰ to 10¹⁴, with one or two positive pivots more than n (which
//! no matrix with D = δ_c I + diag(1/a) ≻ 0 has in exact arithmetic,
//! In(K) = In(−D) + In(W + Σ + Jᵀ D⁻¹ J)). The inertia correction then
//! took δ_w > 0 and the last iterations converged linearly. The matrix
//! factored therefore carries a small ρ on the x block's diagonal
//! ([`PRIMAL_REGULARIZATION`]), which bounds those pivots, and iterative
//! refinement solves against the matrix without it.

use clarabel::algebra::CscMatrix;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::sparse::SparseColMatRef;
use faer::sparse::SymbolicSparseColMatRef;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::supernodal::SupernodalLdltRef;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LdltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::{Conj, Par, Side};

use super::sparse::Sparse;

/// The constraint block's regularization δ_c = 10⁻⁸ μ^{1/4} (IPOPT's value
/// for a singular Jacobian, here on every factorization).
fn delta_c(mu: f64) -> f64 {
    1e-8 * mu.powf(0.25)
}

/// The primal regularization ρ added to the x block's diagonal of the
/// matrix that is factored, and taken out again by the iterative
/// refinement, which solves against the matrix without it. It bounds the
/// pivots of x columns whose W + Σ diagonal is near zero (inactive bounds
/// at small μ) when the ordering eliminates them before the rows they
/// meet; the growth of such a pivot is then at most (J_rj)²/ρ instead of
/// (J_rj)²/10⁻¹⁰. Measured on the bundled plans with a fixed one, two or
/// five refinement steps (and the refinement rounds' warm start then, at
/// μ₀ = 10⁻⁶ with a bound push of 10⁻⁶): every ρ from 10⁻⁷ to 10⁻⁶ gives
/// wafer case 1, wafer case 2 and the UR16e 31, 33 and 39–40 iterations,
/// against 34, 41 and 41 without it, and the iterations with δ_w > 0 fall
/// from 7, 13 and 7 to 0, 3 and 6 (those left come early in a solve, where
/// W is indefinite). 10⁻⁸ is too small to help (35, 43, 40); from 10⁻⁵ the
/// refinement no longer takes ρ out (UR16e 52 to 71).
const PRIMAL_REGULARIZATION: f64 = 3e-7;

/// A solve is refined until its backward error is at most this … (on the
/// bundled plans 10⁻¹⁴ costs the wafer cases 5–6 % more instructions for
/// the same iterations; 10⁻¹⁰, IPOPT's bound on the residual ratio, saves
/// 2–6 % with the adaptive barrier rule at the same iterations, but leaves
/// steps of the small test systems 10⁻¹⁰ from the unregularized matrix's)
const REFINED: f64 = 1e-12;
/// … in at most this many steps.
const MAX_REFINEMENT: usize = 5;

/// IPOPT's inertia-correction constants.
const DELTA_W_FIRST: f64 = 1e-4;
const DELTA_W_MIN: f64 = 1e-20;
const DELTA_W_MAX: f64 = 1e40;
const DELTA_W_DECREASE: f64 = 1.0 / 3.0;
const DELTA_W_INCREASE: f64 = 8.0;
const DELTA_W_FIRST_INCREASE: f64 = 100.0;

/// The right-hand side of a step: per variable, per slack and per
/// constraint row (equality or inequality, in the problem's order).
#[derive(Debug, Clone)]
pub(super) struct Rhs {
    pub(super) x: Vec<f64>,
    pub(super) s: Vec<f64>,
    pub(super) rows: Vec<f64>,
}

/// A step: Δx, Δs and Δy per constraint row (0 for an ignored row).
#[derive(Debug, Clone)]
pub(super) struct Step {
    pub(super) x: Vec<f64>,
    pub(super) s: Vec<f64>,
    pub(super) y: Vec<f64>,
}

/// Where each contribution lands among the reduced matrix's entries.
#[derive(Debug)]
struct Slots {
    /// Per Hessian entry (in `Sparse` order).
    hessian: Vec<usize>,
    /// Per constraint row of the matrix (equalities, then inequalities),
    /// per entry of its Jacobian row.
    rows: Vec<Vec<usize>>,
    /// The diagonal entries of the x block and of the constraint block.
    x_diagonal: Vec<usize>,
    c_diagonal: Vec<usize>,
}

/// The reduced KKT matrix of one problem, its pattern fixed, and its
/// factorization.
pub(super) struct Kkt {
    n: usize,
    equalities: Vec<usize>,
    inequalities: Vec<usize>,
    /// The lower triangle of the matrix, its unknowns in the fill-reducing
    /// order, which the factorization keeps.
    matrix: CscMatrix<f64>,
    /// The position of each unknown in that order.
    order: Vec<usize>,
    /// Every stored entry as (row, column, slot) of the unknowns, row ≤
    /// column, in column order: the order in which [`Kkt::residual`] sums.
    entries: Vec<(usize, usize, usize)>,
    slots: Slots,
    /// The ordering and the supernodal structure of L.
    symbolic: SymbolicCholesky<usize>,
    /// The values factored: the matrix's, with ρ on the x block's diagonal
    /// ([`PRIMAL_REGULARIZATION`]).
    factored: Vec<f64>,
    /// L's values (D on the diagonal of each supernode's block).
    l_values: Vec<f64>,
    /// Scratch for the numeric factorization and the solves.
    memory: MemBuffer,
    /// a = Σ_s + δ_w of each inequality row.
    a: Vec<f64>,
    delta_c: f64,
    /// δ_w of the last factorization that had the right inertia.
    last_delta_w: f64,
}

/// The upper triangle of the reduced matrix in compressed columns, the
/// unknowns in their own order: column j < n holds the Hessian's row j (its
/// columns c ≤ j, sorted), column n + i the Jacobian row of the matrix's
/// constraint row i (its columns, all < n, sorted), and each column ends
/// with its diagonal. Returns the column pointers and the rows.
fn upper_columns(
    n: usize,
    hessian: &Sparse,
    jacobian: &Sparse,
    matrix_rows: &[usize],
) -> (Vec<usize>, Vec<usize>) {
    let mut colptr = vec![0];
    let mut rows = Vec::new();
    let columns = (0..n)
        .map(|j| hessian.row(j).0)
        .chain(matrix_rows.iter().map(|&r| jacobian.row(r).0));
    for (j, entries) in columns.enumerate() {
        rows.extend_from_slice(entries);
        if entries.last() != Some(&j) {
            rows.push(j);
        }
        colptr.push(rows.len());
    }
    (colptr, rows)
}

/// The lower triangle of the same matrix with unknown i at position
/// `order[i]`, in compressed columns (column pointers, rows), and the index
/// there of each entry of the upper triangle `(colptr, rows)`.
fn reordered(
    order: &[usize],
    colptr: &[usize],
    rows: &[usize],
) -> (Vec<usize>, Vec<usize>, Vec<usize>) {
    let mut keyed: Vec<((usize, usize), usize)> = Vec::with_capacity(rows.len());
    for (j, column) in colptr.windows(2).enumerate() {
        for k in column[0]..column[1] {
            let (a, b) = (order[rows[k]], order[j]);
            keyed.push(((a.min(b), a.max(b)), k));
        }
    }
    keyed.sort_unstable();
    let mut slot = vec![0; rows.len()];
    for (at, &(_, k)) in keyed.iter().enumerate() {
        slot[k] = at;
    }
    let lower: Vec<(usize, usize)> = keyed.iter().map(|&(key, _)| key).collect();
    let (lower_colptr, lower_rows) = compressed_columns(colptr.len() - 1, &lower);
    (lower_colptr, lower_rows, slot)
}

/// The column pointers and row indices of sorted (column, row) entries.
fn compressed_columns(dim: usize, entries: &[(usize, usize)]) -> (Vec<usize>, Vec<usize>) {
    let mut colptr = vec![0; dim + 1];
    for &(column, _) in entries {
        colptr[column + 1] += 1;
    }
    for j in 0..dim {
        colptr[j + 1] += colptr[j];
    }
    (colptr, entries.iter().map(|&(_, row)| row).collect())
}

/// The fill-reducing (AMD) order of the unknowns of an upper triangle in
/// compressed columns: the position each unknown takes.
fn amd_order(colptr: &[usize], rows: &[usize]) -> Result<Vec<usize>, String> {
    let dim = colptr.len() - 1;
    let pattern = SymbolicSparseColMatRef::new_checked(dim, dim, colptr, None, rows);
    let symbolic = factorize_symbolic_cholesky(
        pattern,
        Side::Upper,
        SymmetricOrdering::Amd,
        CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
            ..Default::default()
        },
    )
    .map_err(|e| format!("the KKT matrix's ordering: {e:?}"))?;
    Ok(match symbolic.perm() {
        Some(perm) => perm.arrays().1.to_vec(),
        None => (0..dim).collect(),
    })
}

impl Kkt {
    /// The matrix of a problem with `n` variables, the Hessian's and the
    /// Jacobian's patterns, and its rows split into equalities and
    /// inequalities (each a list of Jacobian rows).
    pub(super) fn new(
        n: usize,
        hessian: &Sparse,
        jacobian: &Sparse,
        equalities: Vec<usize>,
        inequalities: Vec<usize>,
    ) -> Result<Self, String> {
        let (m_c, m_d) = (equalities.len(), inequalities.len());
        let dim = n + m_c + m_d;
        let matrix_rows: Vec<usize> = equalities.iter().chain(&inequalities).copied().collect();
        let (colptr, rows) = upper_columns(n, hessian, jacobian, &matrix_rows);
        let order = amd_order(&colptr, &rows)?;
        let (lower_colptr, lower_rows, slot) = reordered(&order, &colptr, &rows);
        // Entry j of a column of the upper triangle is the j-th of its
        // Hessian or Jacobian row, and its last the diagonal
        // (`upper_columns`).
        let slots = Slots {
            hessian: (0..n)
                .flat_map(|r| {
                    let start = colptr[r];
                    (0..hessian.row(r).0.len()).map(move |j| start + j)
                })
                .map(|k| slot[k])
                .collect(),
            rows: (0..matrix_rows.len())
                .map(|i| {
                    let start = colptr[n + i];
                    (start..colptr[n + i + 1] - 1).map(|k| slot[k]).collect()
                })
                .collect(),
            x_diagonal: (0..n).map(|i| slot[colptr[i + 1] - 1]).collect(),
            c_diagonal: (n..dim).map(|i| slot[colptr[i + 1] - 1]).collect(),
        };
        let entries = (0..dim)
            .flat_map(|j| (colptr[j]..colptr[j + 1]).map(move |k| (j, k)))
            .map(|(j, k)| (rows[k], j, slot[k]))
            .collect();
        let nnz = rows.len();
        // faer's symbolic analysis in the given order reads an upper
        // triangle, its numeric factorization a lower one without a copy.
        let mut upper: Vec<(usize, usize)> = (0..dim)
            .flat_map(|j| {
                lower_rows[lower_colptr[j]..lower_colptr[j + 1]]
                    .iter()
                    .map(move |&i| (i, j))
            })
            .collect();
        upper.sort_unstable();
        let (upper_colptr, upper_rowval) = compressed_columns(dim, &upper);
        let matrix = CscMatrix::new(dim, dim, lower_colptr, lower_rows, vec![1.0; nnz]);
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
            ..Default::default()
        };
        let symbolic = factorize_symbolic_cholesky(
            SymbolicSparseColMatRef::new_checked(dim, dim, &upper_colptr, None, &upper_rowval),
            Side::Upper,
            SymmetricOrdering::Identity,
            params,
        )
        .map_err(|e| format!("the KKT matrix's symbolic factorization: {e:?}"))?;
        let memory = MemBuffer::new(StackReq::any_of(&[
            symbolic.factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]));
        Ok(Kkt {
            n,
            equalities,
            inequalities,
            matrix,
            entries,
            order,
            slots,
            factored: vec![0.0; nnz],
            l_values: vec![0.0; symbolic.len_val()],
            symbolic,
            memory,
            a: vec![0.0; m_d],
            delta_c: 0.0,
            last_delta_w: 0.0,
        })
    }

    /// Whether the matrix's constraint rows are these equalities and
    /// inequalities, in this order.
    pub(super) fn has_rows(&self, equalities: &[usize], inequalities: &[usize]) -> bool {
        self.equalities == equalities && self.inequalities == inequalities
    }

    /// Forgets the last inertia correction, so that a new solve starts as
    /// on a new matrix.
    pub(super) fn forget_corrections(&mut self) {
        self.last_delta_w = 0.0;
    }

    /// Writes the reduced matrix for the given δ_w into `self.matrix`.
    fn assemble(
        &mut self,
        hessian: &Sparse,
        jacobian: &Sparse,
        sigma_x: &[f64],
        sigma_s: &[f64],
        delta_w: f64,
    ) {
        let values = &mut self.matrix.nzval;
        values.fill(0.0);
        let mut at = 0;
        for r in 0..hessian.rows() {
            for &v in hessian.row(r).1 {
                values[self.slots.hessian[at]] += v;
                at += 1;
            }
        }
        for (slot, sigma) in self.slots.x_diagonal.iter().zip(sigma_x) {
            values[*slot] += sigma + delta_w;
        }
        for &slot in &self.slots.c_diagonal {
            values[slot] -= self.delta_c;
        }
        let m_c = self.equalities.len();
        for (j, a) in self.a.iter_mut().enumerate() {
            *a = sigma_s[j] + delta_w;
            values[self.slots.c_diagonal[m_c + j]] -= 1.0 / *a;
        }
        let rows = self.equalities.iter().chain(&self.inequalities);
        for (slots, &r) in self.slots.rows.iter().zip(rows) {
            for (&slot, &v) in slots.iter().zip(jacobian.row(r).1) {
                values[slot] += v;
            }
        }
    }

    /// Factors the matrix at δ_w (ρ added): whether it has the inertia
    /// (n, m_c, 0).
    fn factor_has_inertia(&mut self) -> bool {
        let m = &self.matrix;
        self.factored.copy_from_slice(&m.nzval);
        for &slot in &self.slots.x_diagonal {
            self.factored[slot] += PRIMAL_REGULARIZATION;
        }
        let pattern = SymbolicSparseColMatRef::new_checked(m.n, m.n, &m.colptr, None, &m.rowval);
        let factored = self
            .symbolic
            .factorize_numeric_ldlt(
                &mut self.l_values,
                SparseColMatRef::new(pattern, &self.factored),
                Side::Lower,
                LdltRegularization::default(),
                Par::Seq,
                MemStack::new(&mut self.memory),
                Default::default(),
            )
            .is_ok();
        factored && self.positive_pivots() == Some(self.n)
    }

    /// The number of positive entries of D, or none where one is zero or
    /// not finite. D is the diagonal of each supernode's block, or of L's
    /// columns when faer has kept a small matrix simplicial (each column's
    /// first entry, its diagonal: the rows are sorted).
    fn positive_pivots(&self) -> Option<usize> {
        let pivots: Vec<f64> = match self.symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(symbolic) => {
                let factor = SupernodalLdltRef::new(symbolic, &self.l_values);
                (0..symbolic.n_supernodes())
                    .flat_map(|s| {
                        let block = factor.supernode(s).val();
                        (0..block.ncols()).map(move |j| block[(j, j)])
                    })
                    .collect()
            }
            SymbolicCholeskyRaw::Simplicial(symbolic) => symbolic.col_ptr()[..symbolic.ncols()]
                .iter()
                .map(|&start| self.l_values[start])
                .collect(),
        };
        pivots
            .iter()
            .all(|d| d.is_finite() && *d != 0.0)
            .then(|| pivots.iter().filter(|d| **d > 0.0).count())
    }

    /// v ← K⁻¹ v with the last factorization (v in the unknowns' own order).
    fn solve_factored(&mut self, v: &mut [f64]) {
        let n = v.len();
        let mut ordered = vec![0.0; n];
        for (&at, vi) in self.order.iter().zip(v.iter()) {
            ordered[at] = *vi;
        }
        LdltRef::new(&self.symbolic, &self.l_values).solve_in_place_with_conj(
            Conj::No,
            faer::MatMut::from_column_major_slice_mut(&mut ordered, n, 1),
            Par::Seq,
            MemStack::new(&mut self.memory),
        );
        for (&at, vi) in self.order.iter().zip(v.iter_mut()) {
            *vi = ordered[at];
        }
    }

    /// Factors the KKT matrix at the barrier parameter μ, correcting its
    /// inertia (IPOPT's Algorithm IC): δ_w = 0 first; else from the last
    /// correction's δ_w/3 (or 10⁻⁴ when there was none), multiplied by 8
    /// (by 100 the first time) until the inertia is right. Returns the δ_w
    /// taken.
    pub(super) fn factor(
        &mut self,
        hessian: &Sparse,
        jacobian: &Sparse,
        sigma_x: &[f64],
        sigma_s: &[f64],
        mu: f64,
    ) -> Result<f64, String> {
        self.delta_c = delta_c(mu);
        self.assemble(hessian, jacobian, sigma_x, sigma_s, 0.0);
        if self.factor_has_inertia() {
            return Ok(0.0);
        }
        let (mut delta_w, increase) = if self.last_delta_w == 0.0 {
            (DELTA_W_FIRST, DELTA_W_FIRST_INCREASE)
        } else {
            (
                (DELTA_W_DECREASE * self.last_delta_w).max(DELTA_W_MIN),
                DELTA_W_INCREASE,
            )
        };
        while delta_w <= DELTA_W_MAX {
            self.assemble(hessian, jacobian, sigma_x, sigma_s, delta_w);
            if self.factor_has_inertia() {
                self.last_delta_w = delta_w;
                return Ok(delta_w);
            }
            delta_w *= increase;
        }
        Err(format!(
            "no δ_w up to {DELTA_W_MAX:e} gives the KKT matrix the right inertia"
        ))
    }

    /// Solves the reduced system K v = b, refining the factorization's
    /// solution against K itself (which takes out its ρ) until the backward
    /// error is at most [`REFINED`], falls by less than half in a step, or
    /// [`MAX_REFINEMENT`] steps have run.
    fn solve_reduced(&mut self, b: &[f64], max_refinement: usize) -> Vec<f64> {
        let mut v = b.to_vec();
        self.solve_factored(&mut v);
        let mut last = f64::INFINITY;
        for _ in 0..max_refinement {
            let (mut correction, error) = self.residual(&v, b);
            if error <= REFINED || error > 0.5 * last {
                break;
            }
            last = error;
            self.solve_factored(&mut correction);
            for (vi, c) in v.iter_mut().zip(&correction) {
                *vi += c;
            }
        }
        v
    }

    /// b − K v and its backward error ‖b − K v‖∞ / (‖|K| |v|‖∞ + ‖b‖∞),
    /// the products summed entry by entry in [`Kkt::entries`]' order.
    fn residual(&self, v: &[f64], b: &[f64]) -> (Vec<f64>, f64) {
        let mut product = vec![0.0; v.len()];
        let mut size = vec![0.0; v.len()];
        let values = &self.matrix.nzval;
        for &(i, j, slot) in &self.entries {
            let a = values[slot];
            product[i] += a * v[j];
            size[i] += (a * v[j]).abs();
            if i != j {
                product[j] += a * v[i];
                size[j] += (a * v[i]).abs();
            }
        }
        let residual: Vec<f64> = product.iter().zip(b).map(|(p, b)| b - p).collect();
        let norm = |x: &[f64]| x.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let scale = norm(&size) + norm(b);
        let error = if scale > 0.0 {
            norm(&residual) / scale
        } else {
            0.0
        };
        (residual, error)
    }

    /// The step for `rhs` with the last factorization.
    pub(super) fn solve(&mut self, rhs: &Rhs) -> Step {
        self.step(rhs, MAX_REFINEMENT)
    }

    /// The step for `rhs` of the factored matrix itself, ρ included and
    /// unrefined: an estimate, for the barrier parameter's probing.
    pub(super) fn estimate(&mut self, rhs: &Rhs) -> Step {
        self.step(rhs, 0)
    }

    /// The step for `rhs`, refined in at most `max_refinement` steps.
    fn step(&mut self, rhs: &Rhs, max_refinement: usize) -> Step {
        let n = self.n;
        let mut b = rhs.x.clone();
        b.extend(self.equalities.iter().map(|&r| rhs.rows[r]));
        b.extend(
            self.inequalities
                .iter()
                .zip(&rhs.s)
                .zip(&self.a)
                .map(|((&r, rs), a)| rhs.rows[r] + rs / a),
        );
        let v = self.solve_reduced(&b, max_refinement);
        let mut y = vec![0.0; rhs.rows.len()];
        for (i, &r) in self.equalities.iter().chain(&self.inequalities).enumerate() {
            y[r] = v[n + i];
        }
        let s = self
            .inequalities
            .iter()
            .zip(&rhs.s)
            .zip(&self.a)
            .map(|((&r, rs), a)| (rs + y[r]) / a)
            .collect();
        Step {
            x: v[..n].to_vec(),
            s,
            y,
        }
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{DMatrix, DVector};

    use super::*;

    /// The end game's failing case, built: an x column whose W + Σ diagonal
    /// is exactly zero (a variable that enters only linearly, its bounds
    /// inactive), eliminated before the equality row it meets. Unregularized,
    /// its pivot would be zero and the inertia test would ask for δ_w > 0
    /// although the matrix has the right inertia (W is positive definite on
    /// the row's null space). With ρ the first factorization is taken, and
    /// the refinement gives the step of the matrix without ρ.
    #[test]
    fn a_zero_pivot_eliminated_before_its_row_needs_no_inertia_correction() {
        let mut hessian = Sparse::new(3, &[(0, 0), (1, 1)]);
        hessian.fill(&[2.0, 0.5]);
        let row = [1.0, -2.0, 0.7];
        let mut jacobian = Sparse::new(1, &[(0, 0), (0, 1), (0, 2)]);
        jacobian.fill(&row);
        let mut kkt = Kkt::new(3, &hessian, &jacobian, vec![0], vec![]).unwrap();
        let (x2, the_row) = (2, 3);
        assert!(
            kkt.order[x2] < kkt.order[the_row],
            "the ordering eliminates x₂ after its row: {:?}",
            kkt.order
        );
        let mu = 1e-8;
        let delta_w = kkt.factor(&hessian, &jacobian, &[0.0; 3], &[], mu).unwrap();
        assert_eq!(delta_w, 0.0, "an inertia correction was taken");
        let x2_diagonal = kkt.matrix.nzval[kkt.slots.x_diagonal[x2]];
        assert_eq!(x2_diagonal, 0.0, "x₂'s diagonal in the matrix");
        let rhs = Rhs {
            x: vec![0.3, -1.0, 0.5],
            s: vec![],
            rows: vec![0.25],
        };
        let step = kkt.solve(&rhs);
        let mut k = DMatrix::<f64>::zeros(4, 4);
        k[(0, 0)] = 2.0;
        k[(1, 1)] = 0.5;
        for (i, a) in row.iter().enumerate() {
            k[(i, 3)] = *a;
            k[(3, i)] = *a;
        }
        k[(3, 3)] = -delta_c(mu);
        let exact = k
            .lu()
            .solve(&DVector::from_vec(vec![0.3, -1.0, 0.5, 0.25]))
            .unwrap();
        let got = [step.x[0], step.x[1], step.x[2], step.y[0]];
        for (g, e) in got.iter().zip(exact.iter()) {
            assert!(
                (g - e).abs() <= 1e-12 * e.abs().max(1.0),
                "{got:?} against {exact}"
            );
        }
    }
}
