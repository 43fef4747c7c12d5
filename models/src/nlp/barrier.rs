//! How the barrier parameter μ falls.
//!
//! Two rules, from two papers:
//!
//! - the monotone (Fiacco–McCormick) rule of Wächter & Biegler (2006,
//!   eq. 7): μ is held until the barrier problem is solved to κ_ε μ, then
//!   μ ← max(ε/10, min(κ_μ μ, μ^θ_μ));
//! - the adaptive rule of J. Nocedal, A. Wächter, R. A. Waltz, "Adaptive
//!   barrier update strategies for nonlinear interior methods", SIAM J.
//!   Optim. 19 (2009), which the solver runs: in its *free* mode μ is
//!   chosen afresh at every iteration by Mehrotra's probing heuristic
//!   ([`probed`]), and the iterates must keep reducing the optimality error
//!   ([`Adaptive::progressing`]); where they do not, its *fixed* mode runs
//!   the monotone rule until the error has fallen below the value it
//!   failed to beat, and the free mode takes over again.
//!
//! One departure from the paper, measured: the free mode never raises μ
//! above the last iteration's. A warm start begins at a small μ₀ with its
//! point pushed 3·10⁻⁴ inside its bounds, so its mean complementarity is
//! far above μ₀, and probing from it raised μ to 4·10⁻⁴: the planner's
//! refinement round of wafer case 1 then took 11 iterations instead of 5,
//! and wafer case 2's first solve 41 instead of 17.

/// The monotone rule's constants (Wächter & Biegler 2006, Table 1).
pub(super) const KAPPA_EPSILON: f64 = 10.0;
const KAPPA_MU: f64 = 0.2;
const THETA_MU: f64 = 1.5;

/// The free mode's test of progress: the optimality error of a new
/// iterate must be below this fraction of the largest of the last
/// [`RECENT`] (IPOPT's defaults for the paper's KKT-error test).
const PROGRESS: f64 = 0.9999;
const RECENT: usize = 4;

/// Entering the fixed mode, μ becomes this fraction of the mean
/// complementarity (no more than it was).
const FIXED_START: f64 = 0.8;

/// The monotone rule's next μ, never below ε/10.
pub(super) fn decreased(mu: f64, tolerance: f64) -> f64 {
    (tolerance / 10.0).max((KAPPA_MU * mu).min(mu.powf(THETA_MU)))
}

/// The free mode's μ is at least this multiple of the optimality error.
/// Far from a solution the affine-scaling step is long and poor, and
/// probing alone takes μ down at once: on the triple integrator of the
/// planning tests, from its straight line over 10 s, μ fell from 0.1 to
/// 6·10⁻³ in the first step, the violation rose from 10⁻¹¹ to 3·10³ and
/// two restorations followed. Measured, with the coarse solve (N = 20),
/// the warm-started and the cold N = 30 solves of that test and the
/// bundled wafer case 1, case 2 and UR16e plans (every refinement round
/// converged to the tolerance): 42, 54, 46 and 22, 23,
/// 32 iterations without the safeguard; 62, 22, 27 and 22, 23, 31 at
/// 10⁻³; 59, 22, 28 and 24, 26, 31 at 10⁻²; the monotone rule alone 59,
/// 26, 32 and 27, 30, 37.
const SAFEGUARD: f64 = 1e-3;

/// Mehrotra's probing heuristic: from the mean complementarity now and
/// after the affine-scaling step (the step at μ = 0, cut to the
/// boundary), μ = σ · now with the centring parameter
/// σ = (after / now)³ ≤ 1; at least [`SAFEGUARD`] times the optimality
/// `error`.
pub(super) fn probed(now: f64, after: f64, error: f64) -> f64 {
    let sigma = (after / now).powi(3).min(1.0);
    (sigma * now).max(SAFEGUARD * error)
}

/// The adaptive rule's state.
#[derive(Debug, Clone)]
pub(super) enum Adaptive {
    /// μ by probing at each iteration; the optimality errors of the last
    /// iterates, the newest last.
    Free { recent: Vec<f64> },
    /// The monotone rule, until the error falls below `reference`.
    Fixed { reference: f64 },
}

impl Adaptive {
    /// The free mode, with no history (a new solve, or the point the
    /// restoration phase returned).
    pub(super) fn free() -> Self {
        Adaptive::Free { recent: Vec::new() }
    }

    /// In the free mode, records the optimality error of the new iterate
    /// and says whether it is below [`PROGRESS`] times the largest of the
    /// last [`RECENT`]; if not, the rule enters the fixed mode with that
    /// largest error as its reference. Always true in the fixed mode.
    pub(super) fn progressing(&mut self, error: f64) -> bool {
        let Adaptive::Free { recent } = self else {
            return true;
        };
        let largest = recent.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if recent.len() == RECENT && error > PROGRESS * largest {
            *self = Adaptive::Fixed { reference: largest };
            return false;
        }
        if recent.len() == RECENT {
            recent.remove(0);
        }
        recent.push(error);
        true
    }

    /// In the fixed mode, once the barrier problem is solved: whether the
    /// error has fallen below the reference, in which case the rule is free
    /// again.
    pub(super) fn frees(&mut self, error: f64) -> bool {
        match self {
            Adaptive::Fixed { reference } if error <= PROGRESS * *reference => {
                *self = Adaptive::free();
                true
            }
            _ => false,
        }
    }

    /// Whether μ is chosen by probing.
    pub(super) fn is_free(&self) -> bool {
        matches!(self, Adaptive::Free { .. })
    }
}

/// μ on entering the fixed mode, from the current one and the mean
/// complementarity.
pub(super) fn fixed_start(mu: f64, mean_complementarity: f64, tolerance: f64) -> f64 {
    (FIXED_START * mean_complementarity)
        .min(mu)
        .max(tolerance / 10.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probing_centres_by_the_cube_of_the_affine_steps_reduction() {
        // The affine step halves the mean complementarity: σ = 1/8.
        assert_eq!(probed(0.4, 0.2, 0.0), 0.05);
        // It makes no progress: σ is capped at 1, μ the mean itself.
        assert_eq!(probed(0.4, 0.6, 0.0), 0.4);
        // Far from a solution the error's safeguard holds μ up.
        assert_eq!(probed(0.4, 0.2, 100.0), 0.1);
    }

    #[test]
    fn the_free_mode_ends_when_the_error_stops_falling() {
        let mut rule = Adaptive::free();
        for error in [8.0, 4.0, 2.0, 1.0, 0.5] {
            assert!(rule.progressing(error));
        }
        // The last four are 4, 2, 1 and 0.5: 3.9 is below 4 · 0.9999.
        assert!(rule.progressing(3.9));
        // Now 2, 1, 0.5, 3.9: 3.9 itself is not below 3.9 · 0.9999.
        assert!(!rule.progressing(3.9));
        assert!(!rule.is_free());
        // Fixed until the error beats 3.9.
        assert!(!rule.frees(3.9));
        assert!(rule.frees(3.8));
        assert!(rule.is_free());
    }

    #[test]
    fn the_fixed_mode_starts_below_the_mean_complementarity_and_never_above_mu() {
        assert_eq!(fixed_start(1.0, 0.5, 1e-8), 0.4);
        assert_eq!(fixed_start(0.1, 0.5, 1e-8), 0.1);
        assert_eq!(fixed_start(0.1, 0.0, 1e-8), 1e-9);
    }
}
