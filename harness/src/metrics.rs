//! # metrics — scoring a run
//!
//! A run is judged on a few sampled traces ([`Traces`]): one scalar signal
//! `y(t)` (for example the link angle `q[0]`), the reference `r(t)` it should
//! follow, and the actuator efforts `u(t)`. [`score`] turns them into
//! [`Scores`]: step-response scores in the manner of MATLAB's `stepinfo`,
//! scores of what is left after the reference stops moving, tracking errors
//! and effort peaks. Each score is computed by a small public function of its
//! own, documented with its formula; [`score`] only puts them together.
//!
//! # Conventions
//!
//! Let `t_k`, `y_k`, `r_k` (k = 0 … n−1) be the samples, `t0` the time the
//! reference starts moving ([`ScoreSpec::motion_start_s`]) and `t_end` the
//! time it reaches its final value ([`ScoreSpec::motion_end_s`], equal to
//! `t0` for a step).
//!
//! - **Initial value** `y_init` = `y_k` at the last sample with `t_k ≤ t0`
//!   (the first sample if there is none) — see [`initial_value`].
//! - **Final value** `y_final` = the last sample of the *target* `r_{n−1}`,
//!   not of the response: a response that stops short of the target is
//!   scored against where it should have gone.
//! - **Step** `Δ = y_final − y_init`, taken as 0 when it is lost in the
//!   response (|Δ| ≤ 10⁻⁶ of the peak deviation, [`step_end`]);
//!   **normalized response**
//!   `ρ(t) = (y(t) − y_init) / Δ`, which rises from 0 to 1 whatever the sign
//!   of the step ([`normalized`]).
//! - **Window**: only samples with `t_k ≥ t0` count for the step-response
//!   scores, and the times they report (rise, settling, peak time) are
//!   measured from `t0`. The after-motion scores use the samples with
//!   `t_k ≥ t_end` and measure from `t_end`. Tracking errors and efforts use
//!   every sample.
//! - **Resolution**: times are sample times; nothing is interpolated, so a
//!   time is exact to one sample interval.
//! - **Undefined is NaN.** A score that the traces do not define is NaN,
//!   never a plausible-looking number: normalized scores when `Δ = 0` (there
//!   is no scale), settling times when the last sample is still outside the
//!   band (the run never settled as far as it shows), any score of an empty
//!   window or of empty traces. A NaN sample (a diverged simulation) never
//!   counts as reaching a level, always counts as outside a band, and makes
//!   every maximum, minimum and mean it enters NaN.
//! - **Preconditions** (programming errors, checked with `assert!`): all
//!   traces have the length of `t_s`, sample times are strictly increasing,
//!   and the [`ScoreSpec`] is finite with `motion_end_s ≥ motion_start_s`
//!   and `settling_band ≥ 0`.
//!
//! # Relation to MATLAB and python-control
//!
//! The step-response scores follow MATLAB `stepinfo` (R2021b and later)
//! called with explicit `yinit` and `yfinal` (`'SettlingTimeThreshold'` =
//! [`ScoreSpec::settling_band`], `'RiseTimeLimits'` = `[0.1 0.9]`):
//! thresholds are fractions of `|Δ|` measured from `yinit`, the settling
//! time is the time of the sample after the last one outside the band, and
//! undefined scores are NaN. `peak` is, as in R2021b, the peak deviation
//! from `yinit`.
//!
//! python-control 0.10 `step_info` differs: it has no `yinit` (its
//! thresholds are relative to `yfinal` alone, as if every step started at
//! 0), it ignores `final_output=0` (and falls back to the last sample), and
//! it raises `IndexError` instead of returning NaN when 90 % is never
//! reached. Compare with it only on steps from 0 to a non-zero value.
//!
//! # Serialization
//!
//! [`Scores`] writes a NaN score as "none" (`null` in JSON) and reads `null`
//! or a missing field back as NaN, so that scores survive a round trip
//! through JSON (which has no NaN) and TOML (which has no null).

mod scores;

pub use scores::{Better, SCORE_NAMES, SCORES, Score, Scores, better};

/// The sampled traces a run is scored on: one scalar signal, its target and
/// the actuator efforts, all sampled at the same times.
///
/// Every vector has the length of `t_s` (checked by [`score`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Traces {
    /// Sample times `t_k` in seconds of simulation time, strictly increasing.
    pub t_s: Vec<f64>,
    /// The scored signal `y(t_k)`, for example the link angle `q[0]`.
    pub response: Vec<f64>,
    /// The reference `r(t_k)` the signal should follow; its last sample is
    /// the final value `y_final` of the step-response scores.
    pub target: Vec<f64>,
    /// Actuator efforts `u_c(t_k)`, indexed `[channel][sample]`; may have no
    /// channel at all.
    pub effort: Vec<Vec<f64>>,
    /// The jerk of the reference `r⃛(t_k)` (empty if not recorded): how
    /// smooth the commanded motion is, shaped or not.
    pub target_jerk: Vec<f64>,
}

/// What a run is scored against besides its traces: when the reference moves
/// and how tight the settling band is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScoreSpec {
    /// `t0`: the time the reference starts moving (the step time), seconds.
    pub motion_start_s: f64,
    /// `t_end`: the time the reference reaches its final value, seconds
    /// (`== motion_start_s` for a step).
    pub motion_end_s: f64,
    /// Half-width of the settling band as a fraction of `|Δ|`, e.g. `0.02`
    /// for the customary 2 % band.
    pub settling_band: f64,
    /// When the reference would have ended without input shaping, seconds
    /// (`== motion_end_s` for an unshaped reference).
    pub unshaped_end_s: f64,
}

/// The step-response scores of MATLAB's `stepinfo`, as returned by
/// [`step_info`]; each field is defined by the function named in its doc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    /// 10 %→90 % rise time, s ([`rise_time`]).
    pub rise_time_s: f64,
    /// Settling time from `t0`, s ([`settling_time`]).
    pub settling_time_s: f64,
    /// Overshoot, % of `|Δ|` ([`overshoot_pct`]).
    pub overshoot_pct: f64,
    /// Undershoot, % of `|Δ|` ([`undershoot_pct`]).
    pub undershoot_pct: f64,
    /// Peak deviation from `y_init`, signal units ([`peak`]).
    pub peak: f64,
    /// Time of the peak from `t0`, s ([`peak`]).
    pub peak_time_s: f64,
}

/// Scores a run: every score of [`Scores`] from the traces and the spec,
/// following the conventions of the [module documentation](self).
///
/// With `y_init` = [`initial_value`]`(t, y, t0)`, `y_final` = the last
/// target sample, `y_step` = [`step_end`]`(t, y, t0, y_init, y_final)` and
/// `band` = [`settling_band_width`]`(y_init, y_step, settling_band)`:
///
/// - the step-response scores are [`step_info`]`(t, y, t0, y_init, y_step,
///   settling_band)`;
/// - `steady_state_error` = [`steady_state_error`]`(y, y_final)`;
/// - `settling_time_after_end_s` = [`settling_time_from`]`(t, y, t_end,
///   y_final, band)`;
/// - `residual_vibration` = [`residual_vibration`]`(t, y, t_end, y_final)`;
/// - `tracking_error_rms`, `tracking_error_max` = [`rms`], [`max_abs`] of
///   [`tracking_error`]`(y, r)`;
/// - `peak_effort` = [`peak_effort`]`(u)`, `peak_effort_rate` =
///   [`peak_effort_rate`]`(t, u)`;
/// - `added_delay_s` = [`added_delay`]`(spec)`, `peak_reference_jerk` =
///   [`max_abs`] of the reference's jerk.
///
/// Empty traces score [`Scores::undefined`].
///
/// # Panics
///
/// If a trace's length differs from `t_s`'s, if the sample times are not
/// strictly increasing, or if the spec is not finite, ends before it starts
/// or has a negative band — all programming errors.
pub fn score(traces: &Traces, spec: &ScoreSpec) -> Scores {
    let Traces {
        t_s: t,
        response: y,
        target,
        effort,
        target_jerk,
    } = traces;
    assert_same_len(t, y, "response");
    assert_same_len(t, target, "target");
    for channel in effort {
        assert_same_len(t, channel, "effort channel");
    }
    assert!(
        t.windows(2).all(|pair| pair[0] < pair[1]),
        "metrics: sample times must be strictly increasing"
    );
    assert!(
        spec.motion_start_s.is_finite()
            && spec.motion_end_s.is_finite()
            && spec.motion_end_s >= spec.motion_start_s,
        "metrics: need finite motion times with motion_end_s ≥ motion_start_s, got {spec:?}"
    );
    assert!(
        spec.settling_band.is_finite() && spec.settling_band >= 0.0,
        "metrics: need a finite, non-negative settling band, got {spec:?}"
    );

    let t0 = spec.motion_start_s;
    let t_end = spec.motion_end_s;
    let y_init = initial_value(t, y, t0);
    let y_final = target.last().copied().unwrap_or(f64::NAN);
    let y_step = step_end(t, y, t0, y_init, y_final);
    let band = settling_band_width(y_init, y_step, spec.settling_band);
    let step = step_info(t, y, t0, y_init, y_step, spec.settling_band);
    let error = tracking_error(y, target);

    Scores {
        rise_time_s: step.rise_time_s,
        settling_time_s: step.settling_time_s,
        overshoot_pct: step.overshoot_pct,
        undershoot_pct: step.undershoot_pct,
        peak: step.peak,
        peak_time_s: step.peak_time_s,
        steady_state_error: steady_state_error(y, y_final),
        settling_time_after_end_s: settling_time_from(t, y, t_end, y_final, band),
        residual_vibration: residual_vibration(t, y, t_end, y_final),
        tracking_error_rms: rms(&error),
        tracking_error_max: max_abs(&error),
        peak_effort: peak_effort(effort),
        peak_effort_rate: peak_effort_rate(t, effort),
        added_delay_s: if t.is_empty() {
            f64::NAN
        } else {
            added_delay(spec)
        },
        peak_reference_jerk: if target_jerk.is_empty() {
            f64::NAN
        } else {
            max_abs(target_jerk)
        },
    }
}

/// A step no larger than this fraction of the response's peak deviation
/// from `y_init` is no step ([`step_end`]).
pub const NEGLIGIBLE_STEP: f64 = 1e-6;

/// Where the step of the step-response scores ends: `y_final`, or `y_init`
/// (Δ = 0, no step) when |Δ| ≤ [`NEGLIGIBLE_STEP`] · max_k |y_k − y_init|
/// over the samples with `t_k ≥ t0` — a vibration scored against the value
/// it started from, whose rounding-sized Δ would otherwise scale its
/// overshoot to 10¹⁵ %.
pub fn step_end(t: &[f64], y: &[f64], t0: f64, y_init: f64, y_final: f64) -> f64 {
    let (deviation, _) = peak(t, y, t0, y_init);
    if (y_final - y_init).abs() <= NEGLIGIBLE_STEP * deviation {
        y_init
    } else {
        y_final
    }
}

/// The delay that input shaping adds to the motion:
/// `t_end − t_end,unshaped` (0 for zero-time-delay shaping, Δₙ for plain
/// shaping, seed §3.3).
pub fn added_delay(spec: &ScoreSpec) -> f64 {
    spec.motion_end_s - spec.unshaped_end_s
}

/// The step-response scores of a step from `y_init` (at time `t0`) to
/// `y_final`, with a settling band of `settling_band · |Δ|`: [`rise_time`],
/// [`settling_time`], [`overshoot_pct`], [`undershoot_pct`] and [`peak`],
/// each on the samples with `t ≥ t0`.
///
/// This is MATLAB's `stepinfo(y, t, y_final, y_init,
/// 'SettlingTimeThreshold', settling_band)` for a step at `t0`.
pub fn step_info(
    t: &[f64],
    y: &[f64],
    t0: f64,
    y_init: f64,
    y_final: f64,
    settling_band: f64,
) -> StepInfo {
    let (peak, peak_time_s) = peak(t, y, t0, y_init);
    StepInfo {
        rise_time_s: rise_time(t, y, t0, y_init, y_final),
        settling_time_s: settling_time(t, y, t0, y_init, y_final, settling_band),
        overshoot_pct: overshoot_pct(t, y, t0, y_init, y_final),
        undershoot_pct: undershoot_pct(t, y, t0, y_init, y_final),
        peak,
        peak_time_s,
    }
}

/// The index of the first sample at or after `t_start`,
/// `min { k : t_k ≥ t_start }`, or `t.len()` if every sample is earlier.
///
/// The samples `k ≥` this index form the window a score starting at
/// `t_start` is computed on. `t` must be increasing.
pub fn first_sample_at_or_after(t: &[f64], t_start: f64) -> usize {
    t.partition_point(|&t_k| t_k < t_start)
}

/// The initial value of a step at `t0`: `y_k` at the last sample with
/// `t_k ≤ t0`, or the first sample `y_0` if every sample is later; NaN for
/// an empty trace.
///
/// # Panics
///
/// If `t` and `y` differ in length.
pub fn initial_value(t: &[f64], y: &[f64], t0: f64) -> f64 {
    assert_same_len(t, y, "response");
    // The number of samples with t_k ≤ t0; the last of them is the one we want.
    let up_to_t0 = t.partition_point(|&t_k| t_k <= t0);
    match up_to_t0 {
        0 => y.first().copied().unwrap_or(f64::NAN),
        n => y[n - 1],
    }
}

/// The normalized response `ρ = (y − y_init) / Δ` with `Δ = y_final − y_init`:
/// 0 at the initial value, 1 at the final value, whatever the sign of the
/// step. NaN when `Δ = 0` (or is not finite): a step of nothing has no scale.
pub fn normalized(y: f64, y_init: f64, y_final: f64) -> f64 {
    match step_size(y_init, y_final) {
        Some(delta) => (y - y_init) / delta,
        None => f64::NAN,
    }
}

/// The first sample time at which the normalized response reaches `level`:
/// `min { t_k : t_k ≥ t0, ρ(t_k) ≥ level }` (an absolute time, not measured
/// from `t0`). NaN if it never does, or if `Δ = 0`.
///
/// # Panics
///
/// If `t` and `y` differ in length.
pub fn first_time_reaching(
    t: &[f64],
    y: &[f64],
    t0: f64,
    y_init: f64,
    y_final: f64,
    level: f64,
) -> f64 {
    assert_same_len(t, y, "response");
    let start = first_sample_at_or_after(t, t0);
    (start..t.len())
        .find(|&k| normalized(y[k], y_init, y_final) >= level)
        .map_or(f64::NAN, |k| t[k])
}

/// The 10 %→90 % rise time:
/// `T_r = min { t_k : ρ_k ≥ 0.9 } − min { t_k : ρ_k ≥ 0.1 }` over the samples
/// with `t_k ≥ t0` ([`first_time_reaching`]). NaN if 90 % is never reached
/// or `Δ = 0`.
///
/// Both times come from the samples, so `T_r` is exact to one sample
/// interval. (python-control raises `IndexError` where this is NaN.)
///
/// # Panics
///
/// If `t` and `y` differ in length.
pub fn rise_time(t: &[f64], y: &[f64], t0: f64, y_init: f64, y_final: f64) -> f64 {
    let t_10 = first_time_reaching(t, y, t0, y_init, y_final, 0.1);
    let t_90 = first_time_reaching(t, y, t0, y_init, y_final, 0.9);
    // Reaching 0.9 implies having reached 0.1, so t_90 is NaN whenever t_10 is.
    t_90 - t_10
}

/// The half-width of the settling band of a step, `band = fraction · |Δ|`;
/// NaN when `Δ = 0` (or is not finite), for then there is no scale to take
/// a fraction of.
pub fn settling_band_width(y_init: f64, y_final: f64, fraction: f64) -> f64 {
    match step_size(y_init, y_final) {
        Some(delta) => fraction * delta.abs(),
        None => f64::NAN,
    }
}

/// The time the response takes, from `t_start`, to enter the band
/// `|y − y_final| ≤ band` for good — the one definition behind both
/// settling times of [`Scores`].
///
/// Over the samples with `t_k ≥ t_start`, let `k*` be the last one outside
/// the band (`|y_k − y_final| > band`, or `y_k` NaN). Then
///
/// - `T_s = t_{k*+1} − t_start`, the time of the sample after it;
/// - `T_s = 0` if no sample of the window is outside;
/// - `T_s = NaN` if `k*` is the last sample (it never settled as far as the
///   trace shows), if the window is empty, or if `band` is NaN.
///
/// The trace only proves what it shows: a sustained oscillation whose very
/// last sample happens to fall inside the band gets `T_s` = the last sample
/// time. Judge settling times against the length of the run.
///
/// # Panics
///
/// If `t` and `y` differ in length.
pub fn settling_time_from(t: &[f64], y: &[f64], t_start: f64, y_final: f64, band: f64) -> f64 {
    assert_same_len(t, y, "response");
    let start = first_sample_at_or_after(t, t_start);
    if band.is_nan() || start == t.len() {
        return f64::NAN;
    }
    // A NaN sample is never inside, so it counts as outside.
    let is_inside = |k: usize| (y[k] - y_final).abs() <= band;
    match (start..t.len()).rev().find(|&k| !is_inside(k)) {
        None => 0.0,
        Some(k) if k + 1 == t.len() => f64::NAN,
        Some(k) => t[k + 1] - t_start,
    }
}

/// The settling time of a step at `t0`: [`settling_time_from`]`(t, y, t0,
/// y_final, band)` with `band` = [`settling_band_width`]`(y_init, y_final,
/// fraction)` = `fraction · |Δ|`, i.e. the time of the sample after the last
/// one outside the band, measured from `t0`. NaN if the last sample is
/// outside or `Δ = 0`.
///
/// # Panics
///
/// If `t` and `y` differ in length.
pub fn settling_time(
    t: &[f64],
    y: &[f64],
    t0: f64,
    y_init: f64,
    y_final: f64,
    fraction: f64,
) -> f64 {
    let band = settling_band_width(y_init, y_final, fraction);
    settling_time_from(t, y, t0, y_final, band)
}

/// The overshoot beyond the final value in percent of the step:
/// `OS = 100 · max(0, max_k ρ_k − 1)` over the samples with `t_k ≥ t0`.
/// NaN if `Δ = 0` or the window is empty.
///
/// # Panics
///
/// If `t` and `y` differ in length.
pub fn overshoot_pct(t: &[f64], y: &[f64], t0: f64, y_init: f64, y_final: f64) -> f64 {
    let highest = max_of(normalized_window(t, y, t0, y_init, y_final));
    100.0 * positive_part(highest - 1.0)
}

/// The undershoot — how far the response first goes the wrong way — in
/// percent of the step: `US = 100 · max(0, −min_k ρ_k)` over the samples with
/// `t_k ≥ t0`. NaN if `Δ = 0` or the window is empty.
///
/// # Panics
///
/// If `t` and `y` differ in length.
pub fn undershoot_pct(t: &[f64], y: &[f64], t0: f64, y_init: f64, y_final: f64) -> f64 {
    let lowest = min_of(normalized_window(t, y, t0, y_init, y_final));
    100.0 * positive_part(-lowest)
}

/// The peak deviation from the initial value and when it happens:
/// `(max_k |y_k − y_init|, t_p − t0)` over the samples with `t_k ≥ t0`,
/// where `t_p` is the first sample time attaining the maximum. (MATLAB
/// R2021b reports `Peak` relative to `yinit` in the same way.)
///
/// Defined even when `Δ = 0` (it needs no normalization); `(NaN, NaN)` if
/// the window is empty or holds a NaN.
///
/// # Panics
///
/// If `t` and `y` differ in length.
pub fn peak(t: &[f64], y: &[f64], t0: f64, y_init: f64) -> (f64, f64) {
    assert_same_len(t, y, "response");
    let start = first_sample_at_or_after(t, t0);
    let mut best: Option<(f64, usize)> = None;
    for (k, y_k) in y.iter().enumerate().skip(start) {
        let deviation = (y_k - y_init).abs();
        if deviation.is_nan() {
            return (f64::NAN, f64::NAN);
        }
        // Strictly greater: on a tie the earlier sample stays the peak.
        if best.is_none_or(|(highest, _)| deviation > highest) {
            best = Some((deviation, k));
        }
    }
    best.map_or((f64::NAN, f64::NAN), |(highest, k)| (highest, t[k] - t0))
}

/// The signed error left at the end of the run, `e_ss = y_final − y_{n−1}`
/// (positive when the response stops short of a rising target). NaN for an
/// empty trace.
pub fn steady_state_error(y: &[f64], y_final: f64) -> f64 {
    y.last().map_or(f64::NAN, |&y_last| y_final - y_last)
}

/// The residual vibration after the reference has stopped:
/// `max_k |y_k − y_final|` over the samples with `t_k ≥ t_end`. NaN if no
/// sample is that late.
///
/// # Panics
///
/// If `t` and `y` differ in length.
pub fn residual_vibration(t: &[f64], y: &[f64], t_end: f64, y_final: f64) -> f64 {
    assert_same_len(t, y, "response");
    let start = first_sample_at_or_after(t, t_end);
    max_of(y[start..].iter().map(|&y_k| (y_k - y_final).abs()))
}

/// The tracking error, sample by sample: `e_k = y_k − r_k`.
///
/// # Panics
///
/// If `response` and `target` differ in length.
pub fn tracking_error(response: &[f64], target: &[f64]) -> Vec<f64> {
    assert_same_len(response, target, "target");
    response.iter().zip(target).map(|(y, r)| y - r).collect()
}

/// The root mean square `sqrt( (1/n) Σ_k x_k² )`; NaN for an empty slice.
pub fn rms(x: &[f64]) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    let sum_of_squares: f64 = x.iter().map(|x_k| x_k * x_k).sum();
    (sum_of_squares / x.len() as f64).sqrt()
}

/// The largest magnitude `max_k |x_k|`; NaN for an empty slice or one
/// holding a NaN.
pub fn max_abs(x: &[f64]) -> f64 {
    max_of(x.iter().map(|x_k| x_k.abs()))
}

/// The peak effort `max_{c,k} |u_{c,k}|` over every channel and sample; NaN
/// if there is no channel (or no sample).
pub fn peak_effort(effort: &[Vec<f64>]) -> f64 {
    max_of(effort.iter().flatten().map(|u| u.abs()))
}

/// The largest rate of change of one signal between consecutive samples,
/// `max_k |u_{k+1} − u_k| / (t_{k+1} − t_k)`; NaN with fewer than two
/// samples.
///
/// # Panics
///
/// If `t` and `u` differ in length.
pub fn peak_rate(t: &[f64], u: &[f64]) -> f64 {
    assert_same_len(t, u, "effort channel");
    let rates = t
        .windows(2)
        .zip(u.windows(2))
        .map(|(t, u)| ((u[1] - u[0]) / (t[1] - t[0])).abs());
    max_of(rates)
}

/// The peak effort rate `max_{c,k} |Δu_c / Δt|` over every channel and pair
/// of consecutive samples ([`peak_rate`] of each channel); NaN if there is
/// no channel or fewer than two samples.
///
/// # Panics
///
/// If a channel's length differs from `t`'s.
pub fn peak_effort_rate(t: &[f64], effort: &[Vec<f64>]) -> f64 {
    max_of(effort.iter().map(|u| peak_rate(t, u)))
}

/// `Δ = y_final − y_init`, or `None` when there is no step to scale by
/// (`Δ = 0`, or not finite).
fn step_size(y_init: f64, y_final: f64) -> Option<f64> {
    let delta = y_final - y_init;
    (delta != 0.0 && delta.is_finite()).then_some(delta)
}

/// The normalized response `ρ_k` of the samples with `t_k ≥ t0`.
fn normalized_window(
    t: &[f64],
    y: &[f64],
    t0: f64,
    y_init: f64,
    y_final: f64,
) -> impl Iterator<Item = f64> {
    assert_same_len(t, y, "response");
    let start = first_sample_at_or_after(t, t0);
    y[start..]
        .iter()
        .map(move |&y_k| normalized(y_k, y_init, y_final))
}

/// The largest value; NaN if there is none or one of them is NaN (unlike
/// `f64::max`, which ignores NaN).
fn max_of(values: impl IntoIterator<Item = f64>) -> f64 {
    let mut highest: Option<f64> = None;
    for value in values {
        if value.is_nan() {
            return f64::NAN;
        }
        highest = Some(highest.map_or(value, |h| h.max(value)));
    }
    highest.unwrap_or(f64::NAN)
}

/// The smallest value; NaN if there is none or one of them is NaN.
fn min_of(values: impl IntoIterator<Item = f64>) -> f64 {
    -max_of(values.into_iter().map(|value| -value))
}

/// `max(0, x)`, but NaN for NaN (`f64::max` would return 0) and `+0.0`
/// rather than `−0.0`.
fn positive_part(x: f64) -> f64 {
    if x.is_nan() {
        f64::NAN
    } else if x > 0.0 {
        x
    } else {
        0.0
    }
}

/// Panics unless a trace has as many samples as the time (or response)
/// vector it goes with.
fn assert_same_len(reference: &[f64], other: &[f64], what: &str) {
    assert_eq!(
        reference.len(),
        other.len(),
        "metrics: {what} has {} samples, the sample times {}",
        other.len(),
        reference.len()
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hand-made step from 0 to 1 at t0 = 0, sampled every 0.25 s
    /// (13 samples, 0 … 3 s). All values are dyadic, so every score below is
    /// exact in floating point.
    ///
    /// ```text
    ///  k   t     y          |y − 1|
    ///  0  0.00  0          1
    ///  1  0.25  0.0625     0.9375
    ///  2  0.50  0.375      0.625      ← first ρ ≥ 0.1
    ///  3  0.75  0.75       0.25
    ///  4  1.00  0.9375     0.0625     ← first ρ ≥ 0.9
    ///  5  1.25  1.125      0.125
    ///  6  1.50  1.25       0.25       ← peak: overshoot 25 %
    ///  7  1.75  1.125      0.125      ← last outside the 5 % band
    ///  8  2.00  0.96875    0.03125
    ///  9  2.25  1.03125    0.03125    ← last outside the 2 % band
    /// 10  2.50  1.0078125  0.0078125
    /// 11  2.75  0.9921875  0.0078125
    /// 12  3.00  1          0
    /// ```
    ///
    /// Rise time 1.0 − 0.5 = 0.5 s; 2 % settling time t_10 = 2.5 s; 5 %
    /// settling time t_8 = 2.0 s; peak 1.25 at 1.5 s; no undershoot.
    fn hand_made_step() -> (Vec<f64>, Vec<f64>) {
        let y = vec![
            0.0, 0.0625, 0.375, 0.75, 0.9375, 1.125, 1.25, 1.125, 0.96875, 1.03125, 1.0078125,
            0.9921875, 1.0,
        ];
        let t = (0..y.len()).map(|k| 0.25 * k as f64).collect();
        (t, y)
    }

    /// A grid `t_k = k · dt`, k = 0 … n−1 (multiplied, not accumulated).
    fn grid(dt: f64, n: usize) -> Vec<f64> {
        (0..n).map(|k| k as f64 * dt).collect()
    }

    /// A root of `f` in `[lo, hi]` where `f(lo)` and `f(hi)` differ in sign.
    fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
        let positive_at_lo = f(lo) > 0.0;
        assert_ne!(
            positive_at_lo,
            f(hi) > 0.0,
            "no sign change in [{lo}, {hi}]"
        );
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if (f(mid) > 0.0) == positive_at_lo {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    fn step_spec(t0: f64, settling_band: f64) -> ScoreSpec {
        ScoreSpec {
            motion_start_s: t0,
            motion_end_s: t0,
            settling_band,
            unshaped_end_s: t0,
        }
    }

    #[test]
    fn hand_made_step_has_the_hand_computed_step_info() {
        let (t, y) = hand_made_step();
        let info = step_info(&t, &y, 0.0, 0.0, 1.0, 0.02);
        assert_eq!(
            info,
            StepInfo {
                rise_time_s: 0.5,
                settling_time_s: 2.5,
                overshoot_pct: 25.0,
                undershoot_pct: 0.0,
                peak: 1.25,
                peak_time_s: 1.5,
            }
        );
        // A wider band is entered for good earlier: after the last sample
        // with |y − 1| > 0.05, k = 7.
        assert_eq!(settling_time(&t, &y, 0.0, 0.0, 1.0, 0.05), 2.0);
    }

    #[test]
    fn score_of_the_hand_made_step() {
        let (t, y) = hand_made_step();
        let traces = Traces {
            target: vec![1.0; t.len()],
            t_s: t,
            response: y,
            effort: vec![],
            target_jerk: vec![],
        };
        let scores = score(&traces, &step_spec(0.0, 0.02));
        assert_eq!(scores.rise_time_s, 0.5);
        assert_eq!(scores.settling_time_s, 2.5);
        assert_eq!(scores.overshoot_pct, 25.0);
        assert_eq!(scores.undershoot_pct, 0.0);
        assert_eq!(scores.peak, 1.25);
        assert_eq!(scores.peak_time_s, 1.5);
        assert_eq!(scores.steady_state_error, 0.0);
        // For a step t_end = t0: the same band, searched from the same start.
        assert_eq!(scores.settling_time_after_end_s, 2.5);
        // max |y − 1| over all samples: the initial value itself.
        assert_eq!(scores.residual_vibration, 1.0);
        assert_eq!(scores.tracking_error_max, 1.0);
        assert!(scores.peak_effort.is_nan());
        assert!(scores.peak_effort_rate.is_nan());
    }

    #[test]
    fn a_vibration_scored_against_where_it_started_has_no_step() {
        // A decaying 2 Hz vibration of 1 m/s² around its start, y_init = 1e-15
        // (rounding), scored against the target 0: Δ = −1e-15 is no step, so
        // the normalized scores are undefined, not 10¹⁷ %; the residual
        // vibration is measured from the target as ever.
        let t = grid(1e-3, 3001);
        let y: Vec<f64> = t
            .iter()
            .map(|&t| 1e-15 + (-t).exp() * (std::f64::consts::TAU * 2.0 * t).sin())
            .collect();
        let traces = Traces {
            target: vec![0.0; t.len()],
            t_s: t,
            response: y,
            effort: vec![],
            target_jerk: vec![],
        };
        let spec = ScoreSpec {
            motion_start_s: 0.0,
            motion_end_s: 1.0,
            settling_band: 0.02,
            unshaped_end_s: 1.0,
        };
        let scores = score(&traces, &spec);
        for (name, value) in [
            ("overshoot", scores.overshoot_pct),
            ("undershoot", scores.undershoot_pct),
            ("rise time", scores.rise_time_s),
            ("settling time", scores.settling_time_s),
        ] {
            assert!(value.is_nan(), "{name}: {value}");
        }
        assert!(scores.peak > 0.8 && scores.peak < 1.0, "{}", scores.peak);
        // After t_end = 1 s the first crest, near t = 1.12 s, is the largest:
        // inside the envelope e^{−t} between 1 s and 1.125 s.
        let r = scores.residual_vibration;
        assert!(r > 0.99 * (-1.125f64).exp() && r < (-1.0f64).exp(), "{r}");
        // A step just above the threshold is a step.
        assert_eq!(step_end(&[0.0, 1.0], &[0.0, 1.0], 0.0, 0.0, 2e-6), 2e-6);
        assert_eq!(step_end(&[0.0, 1.0], &[0.0, 1.0], 0.0, 0.0, 5e-7), 0.0);
    }

    #[test]
    fn sustained_oscillation_never_settles() {
        // y = 1 + 0.1 sin(2π·2 t) after a step at 0, sampled every 1/64 s and
        // ending on a crest (t = 2.625 s, sin(10.5π) = 1).
        let t = grid(1.0 / 64.0, 169);
        let y: Vec<f64> = t
            .iter()
            .map(|&t| {
                if t == 0.0 {
                    0.0
                } else {
                    1.0 + 0.1 * (2.0 * std::f64::consts::TAU * t).sin()
                }
            })
            .collect();
        assert!((y[168] - 1.1).abs() < 1e-12);
        let info = step_info(&t, &y, 0.0, 0.0, 1.0, 0.02);
        assert!(info.settling_time_s.is_nan());
        // Only the settling time is undefined: it did rise, and overshoot.
        assert!(info.rise_time_s.is_finite());
        assert!((info.overshoot_pct - 10.0).abs() < 1e-9);

        // The trace only proves what it shows: end it at t = 2.5 s instead,
        // where |y − 1| = 0.1·|sin 4πt| is 0.038 at 2.46875 s (outside),
        // 0.0195 at 2.484375 s and 0 at 2.5 s (inside), and the oscillation
        // "settles" at 2.484375 s.
        let (t, y) = (&t[..=160], &y[..=160]);
        assert_eq!(settling_time(t, y, 0.0, 0.0, 1.0, 0.02), 2.484375);
    }

    #[test]
    fn last_sample_outside_the_band_means_never_settled() {
        // Creeps up to 0.977 of the target: outside a 2 % band at the end.
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        let y = [0.0, 0.5, 0.875, 0.96875, 0.9765625];
        assert!(settling_time(&t, &y, 0.0, 0.0, 1.0, 0.02).is_nan());
        assert_eq!(rise_time(&t, &y, 0.0, 0.0, 1.0), 2.0); // 3.0 − 1.0
        // ... but inside a 5 % band from t = 3 s on, the sample after t = 2 s.
        assert_eq!(settling_time(&t, &y, 0.0, 0.0, 1.0, 0.05), 3.0);
    }

    #[test]
    fn rise_time_is_nan_when_ninety_percent_is_never_reached() {
        let t = [0.0, 1.0, 2.0, 3.0];
        let y = [0.0, 0.5, 0.85, 0.89];
        assert!(rise_time(&t, &y, 0.0, 0.0, 1.0).is_nan());
        assert_eq!(first_time_reaching(&t, &y, 0.0, 0.0, 1.0, 0.1), 1.0);
        assert!(first_time_reaching(&t, &y, 0.0, 0.0, 1.0, 0.9).is_nan());
    }

    #[test]
    fn first_order_response_has_no_overshoot_and_textbook_times() {
        // y = 1 − e^{−t/τ}: ρ = 0.1 at τ ln(10/9), 0.9 at τ ln 10, so
        // T_r = τ ln 9; |y − 1| = 0.02 at τ ln 50.
        let (tau, dt) = (0.2, 1e-3);
        let t = grid(dt, 2001);
        let y: Vec<f64> = t.iter().map(|&t| 1.0 - (-t / tau).exp()).collect();
        let info = step_info(&t, &y, 0.0, 0.0, 1.0, 0.02);
        assert_eq!(info.overshoot_pct, 0.0);
        assert_eq!(info.undershoot_pct, 0.0);
        assert!(info.overshoot_pct.is_sign_positive() && info.undershoot_pct.is_sign_positive());
        assert!((info.rise_time_s - tau * 9f64.ln()).abs() <= dt + 1e-12);
        // The first sample inside the band, at most one interval late.
        let analytic = tau * 50f64.ln();
        assert!(info.settling_time_s >= analytic && info.settling_time_s <= analytic + dt + 1e-12);
    }

    #[test]
    fn negative_step_scores_like_the_mirrored_positive_step() {
        // From 1 to −1: y' = 1 − 2y has ρ' = (y' − 1)/(−2) = ρ exactly.
        let (t, y) = hand_made_step();
        let mirrored: Vec<f64> = y.iter().map(|y| 1.0 - 2.0 * y).collect();
        let positive = step_info(&t, &y, 0.0, 0.0, 1.0, 0.02);
        let negative = step_info(&t, &mirrored, 0.0, 1.0, -1.0, 0.02);
        assert_eq!(negative.rise_time_s, positive.rise_time_s);
        assert_eq!(negative.settling_time_s, positive.settling_time_s);
        assert_eq!(negative.overshoot_pct, positive.overshoot_pct);
        assert_eq!(negative.undershoot_pct, positive.undershoot_pct);
        assert_eq!(negative.peak_time_s, positive.peak_time_s);
        // The peak is a deviation in signal units: twice as large.
        assert_eq!(negative.peak, 2.5);
    }

    #[test]
    fn step_to_zero_uses_zero_as_the_final_value() {
        // From 2 to 0 (python-control would ignore final_output = 0).
        let (t, y) = hand_made_step();
        let down: Vec<f64> = y.iter().map(|y| 2.0 - 2.0 * y).collect();
        let info = step_info(&t, &down, 0.0, 2.0, 0.0, 0.02);
        assert_eq!(info.rise_time_s, 0.5);
        assert_eq!(info.settling_time_s, 2.5);
        assert_eq!(info.overshoot_pct, 25.0);
        assert_eq!(info.undershoot_pct, 0.0);
        assert_eq!(info.peak, 2.5);
        assert_eq!(steady_state_error(&down, 0.0), 0.0);
    }

    #[test]
    fn times_of_a_late_step_are_measured_from_its_start() {
        // The hand-made step delayed to t0 = 0.5 s, held at 0 before.
        let (t, y) = hand_made_step();
        let t: Vec<f64> = [0.0, 0.25]
            .into_iter()
            .chain(t.iter().map(|t| t + 0.5))
            .collect();
        let y: Vec<f64> = [0.0, 0.0].into_iter().chain(y).collect();
        let traces = Traces {
            target: t.iter().map(|&t| if t < 0.5 { 0.0 } else { 1.0 }).collect(),
            t_s: t,
            response: y,
            effort: vec![],
            target_jerk: vec![],
        };
        let scores = score(&traces, &step_spec(0.5, 0.02));
        assert_eq!(scores.rise_time_s, 0.5);
        assert_eq!(scores.settling_time_s, 2.5);
        assert_eq!(scores.peak_time_s, 1.5);
        assert_eq!(scores.overshoot_pct, 25.0);
        assert_eq!(scores.settling_time_after_end_s, 2.5);
    }

    #[test]
    fn initial_value_is_the_last_sample_at_or_before_the_step() {
        let t = [0.0, 0.25, 0.5, 0.75];
        let y = [3.0, 4.0, 5.0, 6.0];
        assert_eq!(initial_value(&t, &y, 0.5), 5.0); // a sample exactly at t0
        assert_eq!(initial_value(&t, &y, 0.6), 5.0); // between samples
        assert_eq!(initial_value(&t, &y, 9.0), 6.0); // after the end
        assert_eq!(initial_value(&t, &y, -1.0), 3.0); // before the start
        assert!(initial_value(&[], &[], 0.0).is_nan());
        // Samples before t0 never enter the window, even when they are wild.
        let y = [-100.0, 0.0, 0.5, 1.0];
        assert_eq!(undershoot_pct(&t, &y, 0.25, 0.0, 1.0), 0.0);
        assert_eq!(peak(&t, &y, 0.25, 0.0), (1.0, 0.5));
    }

    #[test]
    fn undershoot_of_a_response_that_first_goes_the_wrong_way() {
        // Non-minimum phase: dips to −0.25 before rising to 1.
        let t = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let y = [0.0, -0.25, 0.25, 0.75, 1.0, 1.0];
        assert_eq!(undershoot_pct(&t, &y, 0.0, 0.0, 1.0), 25.0);
        assert_eq!(overshoot_pct(&t, &y, 0.0, 0.0, 1.0), 0.0);
        // Mirrored (from 0 to −2), it is the same 25 %.
        let down: Vec<f64> = y.iter().map(|y| -2.0 * y).collect();
        assert_eq!(undershoot_pct(&t, &down, 0.0, 0.0, -2.0), 25.0);
    }

    #[test]
    fn zero_step_leaves_the_normalized_scores_undefined() {
        let (t, y) = hand_made_step();
        let traces = Traces {
            target: vec![0.0; t.len()], // y_init = y(0) = 0 = y_final
            t_s: t,
            response: y,
            effort: vec![],
            target_jerk: vec![],
        };
        let scores = score(&traces, &step_spec(0.0, 0.02));
        assert!(scores.rise_time_s.is_nan());
        assert!(scores.settling_time_s.is_nan());
        assert!(scores.overshoot_pct.is_nan());
        assert!(scores.undershoot_pct.is_nan());
        assert!(scores.settling_time_after_end_s.is_nan());
        // Scores in signal units need no scale and stay defined.
        assert_eq!(scores.peak, 1.25);
        assert_eq!(scores.peak_time_s, 1.5);
        assert_eq!(scores.residual_vibration, 1.25);
        assert_eq!(scores.steady_state_error, -1.0);
        assert!(normalized(0.5, 1.0, 1.0).is_nan());
        assert!(settling_band_width(1.0, 1.0, 0.02).is_nan());
    }

    #[test]
    fn underdamped_second_order_step_matches_the_analytic_response() {
        // y = 1 − e^{−ζω t}(cos ω_d t + β sin ω_d t), β = ζ/√(1−ζ²).
        let (zeta, omega, dt) = (0.25_f64, 10.0_f64, 1e-4);
        let root = (1.0 - zeta * zeta).sqrt();
        let (omega_d, beta) = (omega * root, zeta / root);
        let response = |t: f64| {
            1.0 - (-zeta * omega * t).exp() * ((omega_d * t).cos() + beta * (omega_d * t).sin())
        };
        let t = grid(dt, 30_001); // 0 … 3 s
        let y: Vec<f64> = t.iter().map(|&t| response(t)).collect();
        let info = step_info(&t, &y, 0.0, 0.0, 1.0, 0.02);

        // Overshoot and peak at the first extremum t_1 = π/ω_d. Sampling can
        // only miss the crest: from below, by at most ½|y''|(dt/2)² ≈ 6e-8.
        let overshoot = 100.0 * (-std::f64::consts::PI * beta).exp();
        assert!(info.overshoot_pct <= overshoot + 1e-9);
        assert!((info.overshoot_pct - overshoot).abs() < 1e-3);
        assert!((info.peak_time_s - std::f64::consts::PI / omega_d).abs() <= dt);

        // Rise: y increases monotonically on (0, π/ω_d), where y' ∝ sin ω_d t.
        let t_first_extremum = std::f64::consts::PI / omega_d;
        let t_10 = bisect(|t| response(t) - 0.1, 0.0, t_first_extremum);
        let t_90 = bisect(|t| response(t) - 0.9, 0.0, t_first_extremum);
        assert!((info.rise_time_s - (t_90 - t_10)).abs() <= dt + 1e-12);

        // Settling: y has its extrema at t_k = kπ/ω_d with |y − 1| = e^{−kπβ},
        // and is monotone between them. With k* the last extremum outside
        // the band (e^{−k*πβ} > 0.02 ≥ e^{−(k*+1)πβ}), |y − 1| falls through
        // 0.02 once in (t_k*, t_k*+1) and never leaves the band again: that
        // crossing is the settling time, and the sampled one is the first
        // sample after it.
        let last_outside = (50f64.ln() / (std::f64::consts::PI * beta)).floor();
        assert_eq!(last_outside, 4.0); // e^{−4πβ} ≈ 0.039, e^{−5πβ} ≈ 0.017
        let t_k = |k: f64| k * std::f64::consts::PI / omega_d;
        let crossing = bisect(
            |t| (response(t) - 1.0).abs() - 0.02,
            t_k(last_outside),
            t_k(last_outside + 1.0),
        );
        assert!((info.settling_time_s - crossing).abs() <= dt + 1e-12);
        // A cross-check with the envelope |y − 1| ≤ e^{−ζωt}/√(1−ζ²).
        let envelope_bound = (1.0 / (0.02 * root)).ln() / (zeta * omega);
        assert!(crossing <= envelope_bound);
    }

    #[test]
    fn tracking_error_of_a_constant_offset() {
        let target: Vec<f64> = (0..40).map(|k| 0.25 * k as f64).collect();
        for offset in [0.5, -0.5] {
            let response: Vec<f64> = target.iter().map(|r| r + offset).collect();
            let error = tracking_error(&response, &target);
            assert_eq!(rms(&error), 0.5);
            assert_eq!(max_abs(&error), 0.5);
        }
    }

    #[test]
    fn tracking_error_of_a_sine() {
        // e = A sin(2π k/N) over 4 whole periods of N = 64 samples: the mean
        // of sin² over whole periods of uniform samples is exactly 1/2.
        let (amplitude, n) = (0.3, 64);
        let target = vec![1.0; 4 * n];
        let response: Vec<f64> = (0..4 * n)
            .map(|k| 1.0 + amplitude * (std::f64::consts::TAU * k as f64 / n as f64).sin())
            .collect();
        let error = tracking_error(&response, &target);
        assert!((rms(&error) - amplitude / 2f64.sqrt()).abs() < 1e-12);
        assert!((max_abs(&error) - amplitude).abs() < 1e-12); // k = N/4 is a crest
        assert!(rms(&[]).is_nan());
        assert!(max_abs(&[]).is_nan());
    }

    #[test]
    fn residual_vibration_and_settling_after_the_end_of_a_ramp() {
        // The reference ramps 0 → 1 over [0, 1] s and holds; the response
        // follows the ramp, then rings: y − 1 = 0.125·(−1/2)^j after t_end.
        //
        //  t     1.0    1.25     1.5      1.75       2.0        2.25  2.5
        //  y−1   0.125 −0.0625  0.03125 −0.015625  0.0078125  …     …
        let t = grid(0.25, 11);
        let target: Vec<f64> = t.iter().map(|&t| t.min(1.0)).collect();
        let response: Vec<f64> = t
            .iter()
            .enumerate()
            .map(|(k, &t)| {
                if k < 4 {
                    t
                } else {
                    1.0 + 0.125 * (-0.5f64).powi(k as i32 - 4)
                }
            })
            .collect();
        let traces = Traces {
            t_s: t.clone(),
            response: response.clone(),
            target,
            effort: vec![],
            target_jerk: vec![],
        };
        let spec = |band| ScoreSpec {
            motion_start_s: 0.0,
            motion_end_s: 1.0,
            settling_band: band,
            unshaped_end_s: 0.8,
        };

        let scores = score(&traces, &spec(0.02));
        assert_eq!(scores.residual_vibration, 0.125);
        assert_eq!(scores.overshoot_pct, 12.5);
        // Last outside 0.02: t = 1.5 s (0.03125). From t_end: 1.75 − 1.0.
        assert_eq!(scores.settling_time_after_end_s, 0.75);
        assert_eq!(scores.settling_time_s, 1.75);
        // Last outside 0.05: t = 1.25 s.
        assert_eq!(score(&traces, &spec(0.05)).settling_time_after_end_s, 0.5);
        // A band of 0.2 holds everything from t_end on, but not the ramp.
        let wide = score(&traces, &spec(0.2));
        assert_eq!(wide.settling_time_after_end_s, 0.0);
        assert_eq!(wide.settling_time_s, 1.0); // after t = 0.75 s (|y − 1| = 0.25)
        // A band of 0.001 is still broken by the last sample (0.001953125).
        let tight = score(&traces, &spec(0.001));
        assert!(tight.settling_time_after_end_s.is_nan());
        assert!(tight.settling_time_s.is_nan());

        // The shared helper, directly: nothing to judge after the run.
        assert!(settling_time_from(&t, &response, 9.0, 1.0, 0.02).is_nan());
        assert!(residual_vibration(&t, &response, 9.0, 1.0).is_nan());
    }

    #[test]
    fn peak_effort_and_effort_rate_of_a_hand_made_trace() {
        // Rates of u0: +1/0.5 = 2, −2/0.5 = −4, +1.5/1 = 1.5 → 4.
        // Rates of u1:  0,      −5/0.5 = −10,  0         → 10.
        let t = [0.0, 0.5, 1.0, 2.0];
        let effort = vec![vec![0.0, 1.0, -1.0, 0.5], vec![2.0, 2.0, -3.0, -3.0]];
        assert_eq!(peak_rate(&t, &effort[0]), 4.0);
        assert_eq!(peak_rate(&t, &effort[1]), 10.0);
        assert_eq!(peak_effort(&effort), 3.0);
        assert_eq!(peak_effort_rate(&t, &effort), 10.0);
        // No channel, or a single sample, defines no effort (rate).
        assert!(peak_effort(&[]).is_nan());
        assert!(peak_effort_rate(&t, &[]).is_nan());
        assert_eq!(peak_effort(&[vec![-7.0]]), 7.0);
        assert!(peak_effort_rate(&[0.0], &[vec![-7.0]]).is_nan());
    }

    #[test]
    fn empty_traces_score_all_nan() {
        let scores = score(&Traces::default(), &step_spec(0.0, 0.02));
        for (name, value, _) in scores.named() {
            assert!(value.is_nan(), "{name} = {value} on empty traces");
        }
        // Channels without samples are still empty.
        let traces = Traces {
            effort: vec![vec![], vec![]],
            ..Traces::default()
        };
        let scores = score(&traces, &step_spec(0.0, 0.02));
        assert!(scores.peak_effort.is_nan() && scores.peak_effort_rate.is_nan());
    }

    #[test]
    fn a_diverged_response_scores_nan_not_a_number_that_looks_fine() {
        let (t, mut y) = hand_made_step();
        let last = y.len() - 1;
        y[last] = f64::NAN;
        let traces = Traces {
            target: vec![1.0; t.len()],
            t_s: t,
            response: y,
            effort: vec![vec![0.0; 12].into_iter().chain([f64::NAN]).collect()],
            target_jerk: vec![],
        };
        let scores = score(&traces, &step_spec(0.0, 0.02));
        for name in [
            "settling_time_s",
            "overshoot_pct",
            "undershoot_pct",
            "peak",
            "peak_time_s",
            "steady_state_error",
            "settling_time_after_end_s",
            "residual_vibration",
            "tracking_error_rms",
            "tracking_error_max",
            "peak_effort",
            "peak_effort_rate",
        ] {
            let (_, value, _) = scores.named().into_iter().find(|s| s.0 == name).unwrap();
            assert!(value.is_nan(), "{name} = {value} with a NaN sample");
        }
        // The rise happened before it diverged.
        assert_eq!(scores.rise_time_s, 0.5);
    }

    #[test]
    fn the_first_of_equal_peaks_is_the_peak() {
        let t = [0.0, 1.0, 2.0, 3.0];
        let y = [0.0, 1.5, 1.5, 1.0];
        assert_eq!(peak(&t, &y, 0.0, 0.0), (1.5, 1.0));
        assert!(peak(&[], &[], 0.0, 0.0).0.is_nan());
    }

    #[test]
    #[should_panic(expected = "target has 2 samples")]
    fn mismatched_lengths_are_a_programming_error() {
        let traces = Traces {
            t_s: vec![0.0, 1.0, 2.0],
            response: vec![0.0, 1.0, 1.0],
            target: vec![1.0, 1.0],
            effort: vec![],
            target_jerk: vec![],
        };
        score(&traces, &step_spec(0.0, 0.02));
    }

    #[test]
    #[should_panic(expected = "effort channel has 1 samples")]
    fn a_short_effort_channel_is_a_programming_error() {
        let traces = Traces {
            t_s: vec![0.0, 1.0],
            response: vec![0.0, 1.0],
            target: vec![1.0, 1.0],
            effort: vec![vec![0.0, 1.0], vec![0.0]],
            target_jerk: vec![],
        };
        score(&traces, &step_spec(0.0, 0.02));
    }

    #[test]
    #[should_panic(expected = "strictly increasing")]
    fn repeated_sample_times_are_a_programming_error() {
        let traces = Traces {
            t_s: vec![0.0, 1.0, 1.0],
            response: vec![0.0; 3],
            target: vec![1.0; 3],
            effort: vec![],
            target_jerk: vec![],
        };
        score(&traces, &step_spec(0.0, 0.02));
    }

    #[test]
    #[should_panic(expected = "motion_end_s ≥ motion_start_s")]
    fn a_motion_that_ends_before_it_starts_is_a_programming_error() {
        let spec = ScoreSpec {
            motion_start_s: 1.0,
            motion_end_s: 0.5,
            settling_band: 0.02,
            unshaped_end_s: 0.5,
        };
        score(&Traces::default(), &spec);
    }
}
