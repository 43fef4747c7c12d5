//! Shaper design: ZV, ZVD, EI and SI for a second-order mode.
//!
//! ZV and ZVD: Singer & Seering, "Preshaping command inputs to reduce
//! system vibration", ASME JDSMC 1990. EI: Singhose, Seering & Singer,
//! "Residual vibration reduction using vector diagrams to generate shaped
//! inputs", ASME J. Mech. Des. 1994. SI: frequency sampling (seed eq. 3.9),
//! Singhose et al.'s specified-insensitivity shapers.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SecondOrderConeT, SolverStatus,
    SupportedConeT, ZeroConeT,
};

use super::{Impulse, Mode, Shaper};

/// Why a shaper could not be designed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DesignError {
    /// A design parameter is outside what the design allows.
    #[error("{0}")]
    Invalid(String),
    /// The design's equations or programs found no solution.
    #[error("{0}")]
    NoSolution(String),
}

fn check_mode(mode: Mode) -> Result<(), DesignError> {
    if !(mode.omega_rad_s.is_finite() && mode.omega_rad_s > 0.0) {
        return Err(DesignError::Invalid(format!(
            "frequency must be > 0, got {} rad/s",
            mode.omega_rad_s
        )));
    }
    if !(0.0..1.0).contains(&mode.damping) {
        return Err(DesignError::Invalid(format!(
            "damping ratio must be in [0, 1), got {}",
            mode.damping
        )));
    }
    Ok(())
}

/// K = exp(−ζπ / √(1 − ζ²)), the decay of the mode over half a damped period.
fn half_period_decay(mode: Mode) -> f64 {
    let z = mode.damping;
    (-z * std::f64::consts::PI / (1.0 - z * z).sqrt()).exp()
}

/// The zero-vibration shaper (seed eq. 3.8): A = [1, K]/(1 + K) at
/// t = [0, T_d/2].
pub fn zv(mode: Mode) -> Result<Shaper, DesignError> {
    check_mode(mode)?;
    let k = half_period_decay(mode);
    let half = mode.damped_period_s() / 2.0;
    Ok(Shaper::new(vec![
        Impulse {
            t_s: 0.0,
            amplitude: 1.0 / (1.0 + k),
        },
        Impulse {
            t_s: half,
            amplitude: k / (1.0 + k),
        },
    ]))
}

/// The zero-vibration-and-derivative shaper: A = [1, 2K, K²]/(1 + K)² at
/// t = [0, T_d/2, T_d] (V = 0 and ∂V/∂ω = 0 at ω₀).
pub fn zvd(mode: Mode) -> Result<Shaper, DesignError> {
    check_mode(mode)?;
    let k = half_period_decay(mode);
    let norm = (1.0 + k) * (1.0 + k);
    let half = mode.damped_period_s() / 2.0;
    Ok(Shaper::new(vec![
        Impulse {
            t_s: 0.0,
            amplitude: 1.0 / norm,
        },
        Impulse {
            t_s: half,
            amplitude: 2.0 * k / norm,
        },
        Impulse {
            t_s: 2.0 * half,
            amplitude: k * k / norm,
        },
    ]))
}

/// The extra-insensitive shaper for vibration limit `v_tol`: three
/// impulses at [0, t₂, T_d] whose vibration at ω₀ is exactly `v_tol` and
/// has a local maximum there (∂V/∂ω = 0), so that V stays below `v_tol`
/// over a band about twice as wide as ZVD's.
///
/// Undamped, the conditions give the closed form A = [(1+V), 2(1−V),
/// (1+V)]/4 at [0, T/2, T]; with damping they are solved by Newton's method
/// from it (Singhose's published curve fits approximate the same solution).
pub fn ei(mode: Mode, v_tol: f64) -> Result<Shaper, DesignError> {
    check_mode(mode)?;
    if !(v_tol > 0.0 && v_tol < 1.0) {
        return Err(DesignError::Invalid(format!(
            "vibration limit must be in (0, 1), got {v_tol}"
        )));
    }
    let period = mode.damped_period_s();
    let shaper = |x: &[f64; 3]| {
        Shaper::new(vec![
            Impulse {
                t_s: 0.0,
                amplitude: x[0],
            },
            Impulse {
                t_s: x[2],
                amplitude: x[1],
            },
            Impulse {
                t_s: period,
                amplitude: 1.0 - x[0] - x[1],
            },
        ])
    };
    let residual = |x: &[f64; 3]| -> [f64; 3] {
        let s = shaper(x);
        let (c, sn) = s.vibration_components(mode);
        let h = 1e-6 * mode.omega_rad_s;
        let v2 = |w: f64| {
            s.residual_vibration(Mode {
                omega_rad_s: w,
                ..mode
            })
            .powi(2)
        };
        let slope =
            (v2(mode.omega_rad_s + h) - v2(mode.omega_rad_s - h)) / (2.0 * h) * mode.omega_rad_s;
        [c - v_tol, sn, slope]
    };
    let guess = [(1.0 + v_tol) / 4.0, (1.0 - v_tol) / 2.0, period / 2.0];
    let x = newton(residual, guess, [1e-7, 1e-7, 1e-7 * period]).ok_or_else(|| {
        DesignError::NoSolution(format!("EI conditions unsolved for {mode:?}, V = {v_tol}"))
    })?;
    if x[0] <= 0.0 || x[1] <= 0.0 || x[0] + x[1] >= 1.0 || !(0.0 < x[2] && x[2] < period) {
        return Err(DesignError::NoSolution(format!(
            "EI solution {x:?} has a negative impulse"
        )));
    }
    Ok(shaper(&x))
}

/// Newton's method on three equations with a finite-difference Jacobian;
/// `steps` are the difference steps per unknown.
fn newton(f: impl Fn(&[f64; 3]) -> [f64; 3], mut x: [f64; 3], steps: [f64; 3]) -> Option<[f64; 3]> {
    for _ in 0..50 {
        let r = f(&x);
        if r.iter().all(|v| v.abs() < 1e-12) {
            return Some(x);
        }
        let mut jacobian = nalgebra::Matrix3::zeros();
        for j in 0..3 {
            let (mut hi, mut lo) = (x, x);
            hi[j] += steps[j];
            lo[j] -= steps[j];
            let (rh, rl) = (f(&hi), f(&lo));
            for i in 0..3 {
                jacobian[(i, j)] = (rh[i] - rl[i]) / (2.0 * steps[j]);
            }
        }
        let dx = jacobian.lu().solve(&nalgebra::Vector3::from(r))?;
        for j in 0..3 {
            x[j] -= dx[j];
        }
    }
    let r = f(&x);
    r.iter().all(|v| v.abs() < 1e-9).then_some(x)
}

/// What a specified-insensitivity shaper must meet (seed eq. 3.9).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SiSpec {
    /// The band of natural frequencies ω₀ ∈ [lo, hi] (rad/s).
    pub band_rad_s: (f64, f64),
    /// The damping ratio ζ of the mode.
    pub damping: f64,
    /// The vibration limit V₀ on every sampled frequency of the band.
    pub v_max: f64,
    /// Number of impulses n, equally spaced over [0, tₙ].
    pub impulses: usize,
    /// Number of frequency samples m, equally spaced over the band.
    pub samples: usize,
}

/// The specified-insensitivity shaper by frequency sampling (seed eq.
/// 3.9). With n impulses at t_k = k·tₙ/(n−1), each constraint
/// V(ω_j, ζ) ≤ V₀ is a second-order cone in the amplitudes,
/// ‖(Σ_k A_k e^{−ζω_j(tₙ−t_k)} cos ω_dj t_k, Σ_k … sin ω_dj t_k)‖ ≤ V₀,
/// so whether a duration tₙ admits amplitudes A ≥ 0, ΣA = 1 is one SOCP
/// (solved by clarabel); the shortest feasible tₙ is found by bisection to
/// 1e-5 of the damped period at the band's centre. Impulses whose
/// amplitude vanishes are dropped (and the rest shifted to start at 0,
/// which leaves V unchanged).
pub fn si(spec: &SiSpec) -> Result<Shaper, DesignError> {
    let (lo, hi) = spec.band_rad_s;
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return Err(DesignError::Invalid(format!(
            "band must be 0 < lo < hi, got {lo}..{hi} rad/s"
        )));
    }
    check_mode(Mode {
        omega_rad_s: lo,
        damping: spec.damping,
    })?;
    if !(spec.v_max > 0.0 && spec.v_max < 1.0) {
        return Err(DesignError::Invalid(format!(
            "vibration limit must be in (0, 1), got {}",
            spec.v_max
        )));
    }
    if spec.impulses < 2 || spec.samples < 2 {
        return Err(DesignError::Invalid(
            "at least 2 impulses and 2 frequency samples".into(),
        ));
    }
    let omegas: Vec<f64> = (0..spec.samples)
        .map(|j| lo + (hi - lo) * j as f64 / (spec.samples - 1) as f64)
        .collect();
    let period = Mode {
        omega_rad_s: (lo + hi) / 2.0,
        damping: spec.damping,
    }
    .damped_period_s();
    let feasible = |tn: f64| si_amplitudes(spec, &omegas, tn);
    let mut upper = period;
    let mut best = None;
    for _ in 0..8 {
        best = feasible(upper);
        if best.is_some() {
            break;
        }
        upper *= 2.0;
    }
    let mut best = best.ok_or_else(|| {
        DesignError::NoSolution(format!(
            "no {}-impulse SI shaper up to {upper} s: widen V₀ or add impulses",
            spec.impulses
        ))
    })?;
    let mut lower = 0.0;
    while upper - lower > 1e-5 * period {
        let mid = 0.5 * (lower + upper);
        match feasible(mid) {
            Some(a) => {
                best = a;
                upper = mid;
            }
            None => lower = mid,
        }
    }
    Ok(from_grid(&best, upper))
}

/// Amplitudes A ≥ 0, ΣA = 1 of n impulses evenly spread over [0, tₙ] with
/// V(ω_j) ≤ V₀ on every sample, if there are any.
fn si_amplitudes(spec: &SiSpec, omegas: &[f64], tn: f64) -> Option<Vec<f64>> {
    let n = spec.impulses;
    let times: Vec<f64> = (0..n).map(|k| tn * k as f64 / (n - 1) as f64).collect();
    // Rows: Σ A = 1 (zero cone); A ≥ 0 (nonnegative); per sample [V₀; c; s] (SOC).
    let mut rows = vec![vec![1.0; n]];
    let mut b = vec![1.0];
    for k in 0..n {
        let mut row = vec![0.0; n];
        row[k] = -1.0;
        rows.push(row);
        b.push(0.0);
    }
    let mut cones: Vec<SupportedConeT<f64>> = vec![ZeroConeT(1), NonnegativeConeT(n)];
    for &w in omegas {
        let mode = Mode {
            omega_rad_s: w,
            damping: spec.damping,
        };
        let (zw, wd) = (spec.damping * w, mode.damped_omega());
        let weight = |t: f64| (-zw * (tn - t)).exp();
        rows.push(vec![0.0; n]);
        rows.push(times.iter().map(|&t| -weight(t) * (wd * t).cos()).collect());
        rows.push(times.iter().map(|&t| -weight(t) * (wd * t).sin()).collect());
        b.extend([spec.v_max, 0.0, 0.0]);
        cones.push(SecondOrderConeT(3));
    }
    let a = CscMatrix::from(&rows);
    let p = CscMatrix::zeros((n, n));
    let settings = DefaultSettings {
        verbose: false,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p, &vec![0.0; n], &a, &b, &cones, settings).ok()?;
    solver.solve();
    (solver.solution.status == SolverStatus::Solved).then(|| solver.solution.x.clone())
}

/// A shaper from grid amplitudes over [0, tₙ]: negligible impulses dropped,
/// the rest renormalized and shifted to start at 0.
fn from_grid(amplitudes: &[f64], tn: f64) -> Shaper {
    let n = amplitudes.len();
    let kept: Vec<(f64, f64)> = amplitudes
        .iter()
        .enumerate()
        .filter(|(_, a)| **a > 1e-6)
        .map(|(k, a)| (tn * k as f64 / (n - 1) as f64, *a))
        .collect();
    let (t0, total) = (kept[0].0, kept.iter().map(|(_, a)| a).sum::<f64>());
    Shaper::new(
        kept.iter()
            .map(|&(t, a)| Impulse {
                t_s: t - t0,
                amplitude: a / total,
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const MODE: Mode = Mode {
        omega_rad_s: 16.022122533307946,
        damping: 0.04,
    }; // 2.55 Hz

    #[test]
    fn zv_and_zvd_have_their_closed_forms_and_cancel_the_mode() {
        let k = (-0.04 * std::f64::consts::PI / (1.0f64 - 0.0016).sqrt()).exp();
        let td = 2.0 * std::f64::consts::PI / (MODE.omega_rad_s * (1.0f64 - 0.0016).sqrt());
        let zv = zv(MODE).unwrap();
        let expected = [(0.0, 1.0 / (1.0 + k)), (td / 2.0, k / (1.0 + k))];
        for (i, (t, a)) in zv.impulses().iter().zip(expected) {
            assert!((i.t_s - t).abs() < 1e-15 && (i.amplitude - a).abs() < 1e-15);
        }
        assert!(zv.residual_vibration(MODE) < 1e-14);
        let zvd = zvd(MODE).unwrap();
        let norm = (1.0 + k) * (1.0 + k);
        let expected = [
            (0.0, 1.0 / norm),
            (td / 2.0, 2.0 * k / norm),
            (td, k * k / norm),
        ];
        for (i, (t, a)) in zvd.impulses().iter().zip(expected) {
            assert!((i.t_s - t).abs() < 1e-15 && (i.amplitude - a).abs() < 1e-15);
        }
        assert!(zvd.residual_vibration(MODE) < 1e-14);
        // ZVD is flat at ω₀: ∂V/∂ω = 0, so a 1 % error leaves V of order 1e-4.
        let off = Mode {
            omega_rad_s: 1.01 * MODE.omega_rad_s,
            ..MODE
        };
        assert!(zvd.residual_vibration(off) < 3e-4 && zv.residual_vibration(off) > 1e-2);
    }

    #[test]
    fn undamped_ei_is_the_closed_form() {
        let mode = Mode {
            omega_rad_s: 10.0,
            damping: 0.0,
        };
        let v = 0.05;
        let ei = ei(mode, v).unwrap();
        let t = 2.0 * std::f64::consts::PI / 10.0;
        let expected = [
            (0.0, (1.0 + v) / 4.0),
            (t / 2.0, (1.0 - v) / 2.0),
            (t, (1.0 + v) / 4.0),
        ];
        for (i, (t, a)) in ei.impulses().iter().zip(expected) {
            assert!(
                (i.t_s - t).abs() < 1e-9 && (i.amplitude - a).abs() < 1e-9,
                "{ei:?}"
            );
        }
    }

    #[test]
    fn damped_ei_meets_its_defining_conditions() {
        let v = 0.05;
        let ei = ei(MODE, v).unwrap();
        assert!((ei.residual_vibration(MODE) - v).abs() < 1e-9);
        // A local maximum at ω₀, and below V on both sides out to ±10 %.
        for r in [0.9, 0.95, 0.99, 1.01, 1.05, 1.1] {
            let off = Mode {
                omega_rad_s: r * MODE.omega_rad_s,
                ..MODE
            };
            assert!(
                ei.residual_vibration(off) < v,
                "V({r}ω₀) = {}",
                ei.residual_vibration(off)
            );
        }
        assert!((ei.delay_s() - MODE.damped_period_s()).abs() < 1e-12);
    }

    #[test]
    fn si_meets_its_limit_across_the_band_and_is_shorter_than_zvd_where_the_limit_allows() {
        let spec = SiSpec {
            band_rad_s: (0.9 * MODE.omega_rad_s, 1.1 * MODE.omega_rad_s),
            damping: 0.04,
            v_max: 0.05,
            impulses: 5,
            samples: 50,
        };
        let si = si(&spec).unwrap();
        // Ten times finer than the 50 frequencies it was designed on.
        let omegas: Vec<f64> = (0..500)
            .map(|j| spec.band_rad_s.0 + 0.2 * MODE.omega_rad_s * j as f64 / 499.0)
            .collect();
        for (w, v) in omegas.iter().zip(si.sensitivity(&omegas, 0.04)) {
            assert!(v <= 0.05 + 1e-6, "V({w}) = {v}");
        }
        // ZVD also holds V ≤ 5 % over ±10 %, in one damped period; SI needs less.
        let zvd = zvd(MODE).unwrap();
        assert!(zvd.sensitivity(&omegas, 0.04).iter().all(|&v| v <= 0.05));
        assert!(
            si.delay_s() < 0.9 * zvd.delay_s(),
            "SI {} s vs ZVD {} s",
            si.delay_s(),
            zvd.delay_s()
        );
    }

    #[test]
    fn impossible_designs_are_errors() {
        assert!(
            zv(Mode {
                omega_rad_s: 0.0,
                damping: 0.1
            })
            .is_err()
        );
        assert!(
            zvd(Mode {
                omega_rad_s: 1.0,
                damping: 1.0
            })
            .is_err()
        );
        assert!(ei(MODE, 1.5).is_err());
    }
}
