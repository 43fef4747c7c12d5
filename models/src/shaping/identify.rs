//! Identification of a mode's ω₀ and ζ from a recorded free vibration.
//!
//! The free vibration of the second-order mode (seed eq. 3.1–3.2), about
//! an offset c and with any initial condition, is
//!
//! ```text
//! y(t) = c + e^{−ζω₀(t − t₀)} (a cos ω_d(t − t₀) + b sin ω_d(t − t₀)),  ω_d = ω₀√(1 − ζ²)
//! ```
//!
//! Two estimates: the logarithmic decrement of successive peak-to-peak
//! swings (δ = ln(x_k / x_{k+1}), ζ = δ/√(4π² + δ²), ω_d from the peak
//! spacing), and a least-squares fit of the model above started from it.
//! The fit separates the parameters: for given (ω₀, ζ) the model is linear
//! in (c, a, b), solved exactly, and Gauss–Newton with a Levenberg–Marquardt
//! damping works on (ω₀, ζ) alone.
//!
//! A signal may hold several modes close together (a payload whose motions
//! couple through the arm): then one mode's fit averages them, and
//! [`free_vibration_modes`] separates them by the matrix pencil method.

use nalgebra::{Complex, DMatrix, DVector};

use super::Mode;

/// Why no mode could be identified.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentifyError {
    /// Too few samples or oscillations to measure.
    #[error("{0}")]
    TooShort(String),
    /// The samples are not evenly spaced in time (the matrix pencil needs
    /// them so).
    #[error("{0}")]
    Uneven(String),
}

/// What identification found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Identified {
    /// The least-squares fit.
    pub fit: Mode,
    /// The logarithmic-decrement estimate the fit started from.
    pub log_decrement: Mode,
    /// The offset c the signal vibrates about.
    pub offset: f64,
    /// RMS of the fit's residual, in the signal's unit.
    pub residual_rms: f64,
}

/// Identifies the mode of the free vibration `y` sampled at times `t`.
pub fn free_vibration(t: &[f64], y: &[f64]) -> Result<Identified, IdentifyError> {
    assert_eq!(t.len(), y.len(), "one time per sample");
    let log_decrement = log_decrement(t, y)?;
    let (fit, coefficients, residual) = least_squares(t, y, &[log_decrement], 1.0);
    Ok(Identified {
        fit: fit[0],
        log_decrement,
        offset: coefficients[0],
        residual_rms: rms(&residual),
    })
}

/// The extreme sample of each half-cycle of `y` about `center`: the
/// half-cycles are split where `y − center` changes sign by more than
/// `hysteresis`, so noise on a crossing does not split one.
fn half_cycle_extrema(y: &[f64], center: f64, hysteresis: f64) -> Vec<usize> {
    let mut extrema = Vec::new();
    let mut sign = 0.0;
    let mut best: Option<usize> = None;
    for (i, &v) in y.iter().enumerate() {
        let d = v - center;
        if d.abs() > hysteresis && d.signum() != sign {
            extrema.extend(best.filter(|_| sign != 0.0));
            sign = d.signum();
            best = Some(i);
        } else if sign != 0.0 && (v - center) * sign > (y[best.unwrap_or(i)] - center) * sign {
            best = Some(i);
        }
    }
    extrema
}

/// The logarithmic-decrement estimate from the peak-to-peak swings of
/// whole half-cycles (each complete one, stopping when the swing falls
/// below a fifth of the first, where noise would dominate).
pub fn log_decrement(t: &[f64], y: &[f64]) -> Result<Mode, IdentifyError> {
    let center = y.iter().sum::<f64>() / y.len().max(1) as f64;
    let range = y.iter().map(|v| (v - center).abs()).fold(0.0, f64::max);
    let extrema = half_cycle_extrema(y, center, 0.05 * range);
    let swings: Vec<(f64, f64)> = extrema
        .windows(2)
        .map(|w| (t[w[0]], (y[w[0]] - y[w[1]]).abs()))
        .collect();
    let first = swings.first().map_or(0.0, |s| s.1);
    let swings: Vec<(f64, f64)> = swings
        .into_iter()
        .take_while(|s| s.1 > 0.2 * first)
        .collect();
    // Swings k and k+2 are one damped period apart.
    if swings.len() < 5 {
        return Err(IdentifyError::TooShort(format!(
            "{} half-cycle(s) found; at least 5 are needed",
            swings.len()
        )));
    }
    let last = swings.len() - 1 - (swings.len() - 1) % 2;
    let cycles = (last / 2) as f64;
    let delta = (swings[0].1 / swings[last].1).ln() / cycles;
    let damping = delta / (4.0 * std::f64::consts::PI.powi(2) + delta * delta).sqrt();
    let damped_omega = 2.0 * std::f64::consts::PI * cycles / (swings[last].0 - swings[0].0);
    Ok(Mode {
        omega_rad_s: damped_omega / (1.0 - damping * damping).sqrt(),
        damping,
    })
}

/// The exponentially decaying cosine and sine of `mode` at `t − t₀`.
fn basis(mode: Mode, t: f64, t0: f64) -> (f64, f64) {
    let decay = (-mode.damping * mode.omega_rad_s * (t - t0)).exp();
    let phase = mode.damped_omega() * (t - t0);
    (decay * phase.cos(), decay * phase.sin())
}

/// For fixed `modes`, the best offset and (a, b) of each mode,
/// (c, a₁, b₁, a₂, b₂, …), and the residual vector. A design the SVD
/// cannot take apart in [`SVD_ITERATIONS`] (modes degenerate, a damping
/// near 1 whose sine column vanishes into subnormals) has an infinite
/// residual, so that the least-squares fit never steps there.
fn linear_fit(t: &[f64], y: &[f64], modes: &[Mode]) -> (DVector<f64>, DVector<f64>) {
    let n = t.len();
    let mut design = DMatrix::zeros(n, 1 + 2 * modes.len());
    for i in 0..n {
        design[(i, 0)] = 1.0;
        for (k, &mode) in modes.iter().enumerate() {
            let (c, s) = basis(mode, t[i], t[0]);
            design[(i, 1 + 2 * k)] = c;
            design[(i, 2 + 2 * k)] = s;
        }
    }
    let target = DVector::from_column_slice(y);
    let Some(svd) = design
        .clone()
        .try_svd(true, true, f64::EPSILON, SVD_ITERATIONS)
    else {
        return (
            DVector::from_element(design.ncols(), f64::NAN),
            DVector::from_element(n, f64::INFINITY),
        );
    };
    let coefficients = svd
        .solve(&target, 1e-12)
        .expect("SVD with both factors computed");
    let residual = &design * &coefficients - target;
    (coefficients, residual)
}

/// The most iterations an SVD of [`linear_fit`] may take.
const SVD_ITERATIONS: usize = 1000;

/// Levenberg–Marquardt on the (ω₀, ζ) of the modes from `start`, each ζ
/// kept in [0, `max_damping`), the offset and the amplitudes solved exactly
/// at each step; returns the modes and the fit's (c, a₁, b₁, …) and
/// residual.
fn least_squares(
    t: &[f64],
    y: &[f64],
    start: &[Mode],
    max_damping: f64,
) -> (Vec<Mode>, DVector<f64>, DVector<f64>) {
    let cost = |m: &[Mode]| linear_fit(t, y, m).1.norm_squared();
    let mut modes = start.to_vec();
    let parameters = 2 * modes.len();
    let mut lambda = 1e-3;
    for _ in 0..100 {
        let (_, r) = linear_fit(t, y, &modes);
        // Parameter 2k is mode k's ω₀, 2k + 1 its ζ.
        let moved = |p: usize, h: f64| {
            let mut m = modes.clone();
            if p.is_multiple_of(2) {
                m[p / 2].omega_rad_s += h
            } else {
                m[p / 2].damping += h
            }
            m
        };
        let step_of = |p: usize| {
            let mode = modes[p / 2];
            if p.is_multiple_of(2) {
                1e-6 * mode.omega_rad_s
            } else {
                1e-6 * mode.damping.max(1e-4)
            }
        };
        let mut jacobian = DMatrix::zeros(t.len(), parameters);
        for p in 0..parameters {
            let h = step_of(p);
            let column =
                (linear_fit(t, y, &moved(p, h)).1 - linear_fit(t, y, &moved(p, -h)).1) / (2.0 * h);
            jacobian.set_column(p, &column);
        }
        let jtj = jacobian.tr_mul(&jacobian);
        let jtr = jacobian.tr_mul(&r);
        let before = r.norm_squared();
        // The cost of the step taken, if one is.
        let mut after = None;
        while lambda < 1e12 {
            let damped = &jtj + DMatrix::from_diagonal(&jtj.diagonal()) * lambda;
            let Some(step) = damped.lu().solve(&(-&jtr)) else {
                break;
            };
            let trial: Vec<Mode> = modes
                .iter()
                .enumerate()
                .map(|(k, m)| Mode {
                    omega_rad_s: m.omega_rad_s + step[2 * k],
                    damping: m.damping + step[2 * k + 1],
                })
                .collect();
            let valid = trial
                .iter()
                .all(|m| m.omega_rad_s > 0.0 && (0.0..max_damping).contains(&m.damping));
            let trial_cost = if valid { cost(&trial) } else { f64::INFINITY };
            if trial_cost < before {
                modes = trial;
                lambda = (lambda / 10.0).max(1e-12);
                after = Some(trial_cost);
                break;
            }
            lambda *= 10.0;
        }
        if after.is_none_or(|a| before - a < 1e-15 * before) {
            break;
        }
    }
    let (coefficients, residual) = linear_fit(t, y, &modes);
    (modes, coefficients, residual)
}

fn rms(r: &DVector<f64>) -> f64 {
    (r.norm_squared() / r.len().max(1) as f64).sqrt()
}

/// One of several modes in a free vibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FoundMode {
    /// Its ω₀ and ζ.
    pub mode: Mode,
    /// Its amplitude √(a² + b²) at the first sample, in the signal's unit.
    pub amplitude: f64,
}

/// What [`free_vibration_modes`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct Modes {
    /// The modes, largest amplitude first: at most as many as asked for,
    /// fewer when the signal holds fewer.
    pub modes: Vec<FoundMode>,
    /// The offset the signal vibrates about.
    pub offset: f64,
    /// RMS of the residual of the signal less all of them.
    pub residual_rms: f64,
}

/// Pole pairs the pencil keeps beyond those asked for: room for what else
/// the signal holds (a servo's decay, harmonics), which would otherwise
/// bend the modes asked for.
const SPARE_MODES: usize = 2;

/// The largest damping ratio of what counts as a mode: above it a pole pair
/// is a decay, not an oscillation.
const MAX_DAMPING: f64 = 0.5;

/// The pencil works on at most this many samples (every k-th of the
/// signal): a Hankel matrix of a third of them by two thirds has an SVD of
/// milliseconds.
const PENCIL_SAMPLES: usize = 600;

/// The `count` largest modes of the free vibration `y` at the evenly spaced
/// times `t`, about an offset: y(t) = c + Σ_k e^{−ζ_kω_k(t − t₀)}
/// (a_k cos ω_dk(t − t₀) + b_k sin ω_dk(t − t₀)), each term of the form of
/// seed eq. 3.2.
///
/// The matrix pencil method (Y. Hua, T. K. Sarkar, "Matrix pencil method for
/// estimating parameters of exponentially damped/undamped sinusoids in
/// noise", IEEE Trans. ASSP 38(5), 1990): the Hankel matrix of the samples
/// y_{i+j}, rank 2K + 1 for K modes and an offset, is cut to that rank
/// (with [`SPARE_MODES`] more pairs) by its SVD; with V₁, V₂ its right singular vectors without the last and without
/// the first row, the eigenvalues of V₁⁺V₂ are the poles z = e^{s Δt}, s =
/// −ζω ± iω_d. The pencil takes every k-th sample ([`PENCIL_SAMPLES`] at
/// most). The oscillating poles (ζ < [`MAX_DAMPING`]) start the
/// least-squares fit of all the samples, as the logarithmic decrement starts
/// that of one mode ([`free_vibration`]), and the `count` largest of the
/// fitted modes are returned (fewer if the fit leaves fewer oscillating).
pub fn free_vibration_modes(t: &[f64], y: &[f64], count: usize) -> Result<Modes, IdentifyError> {
    assert_eq!(t.len(), y.len(), "one time per sample");
    assert!(count > 0, "at least one mode");
    let stride = t.len().div_ceil(PENCIL_SAMPLES).max(1);
    let samples: Vec<f64> = y.iter().step_by(stride).copied().collect();
    let rank = 2 * (count + SPARE_MODES) + 1;
    let rows = samples.len() * 2 / 3;
    let columns = samples.len() - rows + 1;
    if columns < rank + 2 || rows < rank + 2 {
        return Err(IdentifyError::TooShort(format!(
            "{} samples are too few for {count} mode(s)",
            t.len()
        )));
    }
    let dt = evenly_spaced(t)? * stride as f64;
    let hankel = DMatrix::from_fn(rows, columns, |i, j| samples[i + j]);
    let v_t = hankel.svd(false, true).v_t.expect("V computed");
    let v = v_t.rows(0, rank).transpose();
    let (v1, v2) = (v.rows(0, columns - 1), v.rows(1, columns - 1));
    let pencil = v1
        .into_owned()
        .pseudo_inverse(1e-12)
        .expect("an SVD-based pseudo-inverse")
        * v2;
    let Some(schur) = pencil.try_schur(f64::EPSILON, 10_000) else {
        return Err(IdentifyError::TooShort(
            "the pencil's eigenvalues did not converge".into(),
        ));
    };
    let poles: Vec<Mode> = schur
        .complex_eigenvalues()
        .iter()
        .filter(|z| z.im > 0.0)
        .map(|z| pole_mode(*z, dt))
        .filter(|m| (0.0..MAX_DAMPING).contains(&m.damping))
        .collect();
    if poles.is_empty() {
        return Err(IdentifyError::TooShort(
            "no decaying oscillation found".into(),
        ));
    }
    let (modes, coefficients, residual) = least_squares(t, y, &poles, MAX_DAMPING);
    let mut found: Vec<FoundMode> = modes
        .into_iter()
        .enumerate()
        .map(|(k, mode)| FoundMode {
            mode,
            amplitude: coefficients[1 + 2 * k].hypot(coefficients[2 + 2 * k]),
        })
        .collect();
    // A pole pair the fit pushed to the damping bound is a decay.
    found.retain(|f| f.mode.damping < 0.99 * MAX_DAMPING);
    found.sort_by(|a, b| b.amplitude.total_cmp(&a.amplitude));
    found.truncate(count);
    Ok(Modes {
        modes: found,
        offset: coefficients[0],
        residual_rms: rms(&residual),
    })
}

/// The mode of the pole z = e^{s Δt}: s = ln z / Δt = −ζω₀ + iω_d.
fn pole_mode(z: Complex<f64>, dt: f64) -> Mode {
    let s = z.ln() / dt;
    let omega = s.norm();
    Mode {
        omega_rad_s: omega,
        damping: -s.re / omega,
    }
}

/// The sampling interval of `t`, if every interval is that one (to 10⁻⁶
/// of it).
fn evenly_spaced(t: &[f64]) -> Result<f64, IdentifyError> {
    let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    match t
        .windows(2)
        .find(|w| ((w[1] - w[0]) - dt).abs() > 1e-6 * dt)
    {
        Some(w) => Err(IdentifyError::Uneven(format!(
            "the samples are not evenly spaced: {} s to {} s where the mean step is {dt} s",
            w[0], w[1]
        ))),
        None => Ok(dt),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A free decay of `mode` about 0.3 with phase, sampled at 1 kHz for
    /// `seconds`, with deterministic pseudo-random noise of RMS `noise`.
    fn decay(mode: Mode, seconds: f64, noise: f64) -> (Vec<f64>, Vec<f64>) {
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut uniform = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let t: Vec<f64> = (0..(seconds * 1000.0) as usize)
            .map(|k| k as f64 * 1e-3)
            .collect();
        let y = t
            .iter()
            .map(|&ti| {
                let (c, s) = basis(mode, ti, 0.0);
                0.3 + 0.02 * c - 0.05 * s + noise * 12f64.sqrt() * uniform()
            })
            .collect();
        (t, y)
    }

    #[test]
    fn a_clean_decay_is_recovered_exactly() {
        let mode = Mode::from_hz(2.55, 0.04);
        let (t, y) = decay(mode, 6.0, 0.0);
        let found = free_vibration(&t, &y).unwrap();
        assert!(
            (found.fit.omega_rad_s / mode.omega_rad_s - 1.0).abs() < 1e-6,
            "{found:?}"
        );
        assert!(
            (found.fit.damping / mode.damping - 1.0).abs() < 1e-5,
            "{found:?}"
        );
        assert!((found.offset - 0.3).abs() < 1e-9);
    }

    #[test]
    fn a_noisy_decay_is_recovered_within_one_and_ten_percent() {
        let mode = Mode::from_hz(2.55, 0.04);
        // Noise of 2 % of the initial amplitude.
        let (t, y) = decay(mode, 6.0, 1e-3);
        let found = free_vibration(&t, &y).unwrap();
        assert!(within_one_and_ten_percent(found.fit, mode), "{found:?}");
        // The peaks' times jitter with the noise on their flat tops: the
        // decrement's estimate is coarse, and the fit refines it.
        assert!(
            (found.log_decrement.omega_rad_s / mode.omega_rad_s - 1.0).abs() < 0.05,
            "{found:?}"
        );
    }

    /// ω₀ within 1 % and ζ within 10 % of `want`'s.
    fn within_one_and_ten_percent(got: Mode, want: Mode) -> bool {
        (got.omega_rad_s / want.omega_rad_s - 1.0).abs() < 0.01
            && (got.damping / want.damping - 1.0).abs() < 0.10
    }

    /// Two modes close together, as a payload coupled through the arm
    /// rings: 2.489 Hz (ζ 0.069) and 2.605 Hz (ζ 0.013), amplitudes 2.4 and
    /// 0.6, about 0.3, sampled at 1 kHz for 2 s, with noise of RMS `noise`.
    fn two_modes(noise: f64) -> (Vec<f64>, Vec<f64>, [Mode; 2]) {
        let modes = [Mode::from_hz(2.489, 0.069), Mode::from_hz(2.605, 0.013)];
        let (t, noisy) = decay(modes[0], 2.0, noise);
        let (_, clean) = decay(modes[0], 2.0, 0.0);
        let y = t
            .iter()
            .zip(noisy.iter().zip(clean))
            .map(|(&ti, (n, c))| {
                let (c0, s0) = basis(modes[0], ti, 0.0);
                let (c1, s1) = basis(modes[1], ti, 0.0);
                0.3 + 2.4 * (0.6 * c0 - 0.8 * s0) + 0.6 * (0.8 * c1 + 0.6 * s1) + (n - c)
            })
            .collect();
        (t, y, modes)
    }

    #[test]
    fn two_close_modes_are_separated_where_one_modes_fit_blurs_them() {
        let (t, y, modes) = two_modes(2e-3);
        let found = free_vibration_modes(&t, &y, 2).unwrap();
        assert_eq!(found.modes.len(), 2, "{found:?}");
        for (got, (mode, amplitude)) in found.modes.iter().zip(modes.iter().zip([2.4, 0.6])) {
            assert!(within_one_and_ten_percent(got.mode, *mode), "{found:?}");
            assert!((got.amplitude / amplitude - 1.0).abs() < 0.05, "{found:?}");
        }
        assert!((found.offset - 0.3).abs() < 1e-2, "{found:?}");
        // One mode's fit takes the beat of the two for a slower decay: it
        // misses the larger mode's damping by more than the 10 % above.
        let one = free_vibration(&t, &y).unwrap().fit;
        assert!(
            (one.damping / modes[0].damping - 1.0).abs() > 0.2,
            "{one:?}"
        );
    }

    #[test]
    fn one_mode_by_the_pencil_agrees_with_the_fit() {
        let mode = Mode::from_hz(2.55, 0.04);
        let (t, y) = decay(mode, 6.0, 0.0);
        let found = free_vibration_modes(&t, &y, 1).unwrap();
        assert!(
            (found.modes[0].mode.omega_rad_s / mode.omega_rad_s - 1.0).abs() < 1e-6,
            "{found:?}"
        );
        assert!(
            (found.modes[0].mode.damping / mode.damping - 1.0).abs() < 1e-5,
            "{found:?}"
        );
        assert!(
            (found.modes[0].amplitude - 0.02f64.hypot(0.05)).abs() < 1e-9,
            "{found:?}"
        );
    }

    #[test]
    fn unevenly_spaced_samples_are_refused() {
        let (mut t, y) = decay(Mode::from_hz(2.55, 0.04), 2.0, 0.0);
        t[700] += 5e-4;
        assert!(matches!(
            free_vibration_modes(&t, &y, 1),
            Err(IdentifyError::Uneven(_))
        ));
    }

    #[test]
    fn a_signal_without_oscillations_is_too_short() {
        let t: Vec<f64> = (0..100).map(|k| k as f64 * 1e-2).collect();
        let y: Vec<f64> = t.iter().map(|x| (-x).exp()).collect();
        assert!(matches!(
            free_vibration(&t, &y),
            Err(IdentifyError::TooShort(_))
        ));
    }
}
