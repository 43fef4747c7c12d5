//! The scores a run is given: the one table of every score's name, unit,
//! better direction and meaning, from which [`Scores`], [`SCORES`],
//! [`SCORE_NAMES`] and [`better`] are made. A new score is a line of the
//! table and its computation in `score`.

use serde::{Deserialize, Serialize};

/// Which way a score is better, for the gate to tell an improvement from a
/// regression.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Better {
    /// Smaller magnitude is better: a move beyond tolerance towards zero is
    /// an improvement, away from zero a regression.
    Smaller,
    /// Neither way: any move beyond tolerance is a regression.
    Neither,
}

/// What one score is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Score {
    /// Its name: the field of [`Scores`], its JSON key, its `[gate.NAME]`.
    pub name: &'static str,
    /// Its unit: `s`, `%`, or `signal` and `effort` for the scored signal's
    /// and the efforts' own units.
    pub unit: &'static str,
    /// Which way it is better.
    pub better: Better,
    /// Whether `scenario run` shows it in its table.
    pub shown: bool,
    /// What it measures, in one line.
    pub meaning: &'static str,
}

/// The unit of every effort: the scored efforts are the `N·m` commands.
pub const EFFORT_UNIT: &str = "N·m";

impl Score {
    /// Its unit for a scored signal in `signal_unit`: `signal` and
    /// `effort` of [`Score::unit`] made concrete (a signal without a unit
    /// is `1`); `signal` stays where the signal's unit is not known (`None`).
    pub fn unit_for(&self, signal_unit: Option<&str>) -> String {
        let unit = self.unit.replace("effort", EFFORT_UNIT);
        match signal_unit {
            Some("") => unit.replace("signal", "1"),
            Some(signal) => unit.replace("signal", signal),
            None => unit,
        }
    }
}

/// Declares the scores from one table: each line is a score's meaning,
/// name, unit, better direction and whether the run table shows it, and
/// becomes a field of [`Scores`], an entry of [`SCORES`] and of
/// [`SCORE_NAMES`].
macro_rules! scores {
    ($($meaning:literal $name:ident: $unit:literal, $better:ident, $shown:literal;)+) => {
        /// The scores of one run, one field per score of [`SCORES`], in its
        /// order; each is defined by the function of [`super`] its meaning
        /// names.
        ///
        /// A NaN field means "not defined by these traces". Note that NaN
        /// compares unequal to itself, so two `Scores` holding a NaN are
        /// never `==`.
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        pub struct Scores {
            $(
                #[doc = $meaning]
                #[serde(with = "nan_as_none", default = "nan")]
                pub $name: f64,
            )+
        }

        /// Every score, in the order of the fields of [`Scores`].
        pub const SCORES: [Score; SCORE_NAMES.len()] = [
            $(Score {
                name: stringify!($name),
                unit: $unit,
                better: Better::$better,
                shown: $shown,
                meaning: $meaning,
            },)+
        ];

        /// The name of every score, in the order of [`SCORES`] (a
        /// scenario's gates refer to scores by these names).
        pub const SCORE_NAMES: [&str; [$(stringify!($name)),+].len()] = [$(stringify!($name)),+];

        impl Scores {
            /// Scores that are all undefined (NaN): what empty traces score.
            pub fn undefined() -> Self {
                Scores { $($name: f64::NAN,)+ }
            }

            /// The values, in the order of [`SCORES`].
            pub fn values(&self) -> [f64; SCORE_NAMES.len()] {
                [$(self.$name),+]
            }
        }
    };
}

scores! {
    "10 %→90 % rise time from `t0` (`rise_time`); neither way better: the reference sets the pace, speed is judged by the settling times"
    rise_time_s: "s", Neither, true;
    "Settling time from `t0` (`settling_time`)"
    settling_time_s: "s", Smaller, true;
    "Overshoot beyond `y_final`, % of `|Δ|` (`overshoot_pct`)"
    overshoot_pct: "%", Smaller, true;
    "Undershoot below `y_init`, % of `|Δ|` (`undershoot_pct`)"
    undershoot_pct: "%", Smaller, false;
    "Peak deviation from `y_init` (`peak`); neither way better: the size of the motion, not its quality"
    peak: "signal", Neither, false;
    "Time of the peak from `t0` (`peak`); neither way better"
    peak_time_s: "s", Neither, false;
    "`y_final − y_{n−1}` (`steady_state_error`); signed, closer to zero is better"
    steady_state_error: "signal", Smaller, false;
    "Settling time from `t_end` (`settling_time_from`)"
    settling_time_after_end_s: "s", Smaller, false;
    "Largest deviation from `y_final` after `t_end` (`residual_vibration`)"
    residual_vibration: "signal", Smaller, true;
    "RMS of `y − r` over the whole run (`rms` of `tracking_error`)"
    tracking_error_rms: "signal", Smaller, true;
    "Largest `|y − r|` over the whole run (`max_abs` of `tracking_error`)"
    tracking_error_max: "signal", Smaller, false;
    "Largest `|u|` over all channels and samples (`peak_effort`): less torque for the same motion"
    peak_effort: "effort", Smaller, true;
    "Largest `|Δu/Δt|` over all channels (`peak_effort_rate`)"
    peak_effort_rate: "effort/s", Smaller, false;
    "Time the shaping of the reference added to the motion, `t_end − t_end,unshaped` (`added_delay`)"
    added_delay_s: "s", Smaller, false;
    "Largest `|r⃛|`, the reference's peak jerk (`max_abs` of `target_jerk`): a smoother commanded motion"
    peak_reference_jerk: "rad/s³", Smaller, false;
}

impl Scores {
    /// Every score as `(name, value, unit)`, in the order of [`SCORES`].
    pub fn named(&self) -> Vec<(&'static str, f64, &'static str)> {
        SCORES
            .iter()
            .zip(self.values())
            .map(|(s, v)| (s.name, v, s.unit))
            .collect()
    }

    /// [`Scores::named`] with each unit for a scored signal in
    /// `signal_unit` ([`Score::unit_for`]).
    pub fn named_in(&self, signal_unit: Option<&str>) -> Vec<(&'static str, f64, String)> {
        SCORES
            .iter()
            .zip(self.values())
            .map(|(s, v)| (s.name, v, s.unit_for(signal_unit)))
            .collect()
    }
}

/// The better direction of score `name`; a name not in [`SCORES`] is
/// [`Better::Neither`], which never passes a change off as an improvement.
pub fn better(name: &str) -> Better {
    SCORES
        .iter()
        .find(|s| s.name == name)
        .map_or(Better::Neither, |s| s.better)
}

/// NaN, the value of a score missing from serialized [`Scores`].
fn nan() -> f64 {
    f64::NAN
}

/// Serializes a score as an optional number: NaN as "none" (JSON `null`,
/// an absent TOML key), any other value as "some". Reads none, unit or a
/// missing value back as NaN.
///
/// An infinite score is written as a number; JSON cannot hold it either,
/// and `serde_json` writes it as `null`, which reads back as NaN.
mod nan_as_none {
    use serde::de::{self, Deserializer, Visitor};
    use serde::{Deserialize, Serializer};
    use std::fmt;

    /// Writes NaN as none, anything else as some number.
    pub fn serialize<S: Serializer>(value: &f64, serializer: S) -> Result<S::Ok, S::Error> {
        if value.is_nan() {
            serializer.serialize_none()
        } else {
            serializer.serialize_some(value)
        }
    }

    /// Reads none (or unit) as NaN, a number as itself.
    pub fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<f64, D::Error> {
        deserializer.deserialize_option(NumberOrNone)
    }

    /// Accepts an optional number. Self-describing formats call `visit_some`
    /// or `visit_none`; deserializers that do not know options hand the
    /// number straight to `visit_f64`/`visit_i64`/`visit_u64`.
    struct NumberOrNone;

    impl<'de> Visitor<'de> for NumberOrNone {
        type Value = f64;

        fn expecting(&self, formatter: &mut fmt::Formatter) -> fmt::Result {
            formatter.write_str("a number, or null for an undefined score")
        }

        fn visit_none<E: de::Error>(self) -> Result<f64, E> {
            Ok(f64::NAN)
        }

        fn visit_unit<E: de::Error>(self) -> Result<f64, E> {
            Ok(f64::NAN)
        }

        fn visit_some<D: Deserializer<'de>>(self, deserializer: D) -> Result<f64, D::Error> {
            f64::deserialize(deserializer)
        }

        fn visit_f64<E: de::Error>(self, value: f64) -> Result<f64, E> {
            Ok(value)
        }

        fn visit_i64<E: de::Error>(self, value: i64) -> Result<f64, E> {
            Ok(value as f64)
        }

        fn visit_u64<E: de::Error>(self, value: u64) -> Result<f64, E> {
            Ok(value as f64)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn named_lists_every_field_in_order_with_the_unit_its_name_says() {
        let scores = Scores {
            rise_time_s: 1.0,
            settling_time_s: 2.0,
            overshoot_pct: 3.0,
            undershoot_pct: 4.0,
            peak: 5.0,
            peak_time_s: 6.0,
            steady_state_error: 7.0,
            settling_time_after_end_s: 8.0,
            residual_vibration: 9.0,
            tracking_error_rms: 10.0,
            tracking_error_max: 11.0,
            peak_effort: 12.0,
            peak_effort_rate: 13.0,
            added_delay_s: 14.0,
            peak_reference_jerk: 15.0,
        };
        let named = scores.named();
        let values: Vec<f64> = named.iter().map(|s| s.1).collect();
        assert_eq!(values, (1..=15).map(f64::from).collect::<Vec<_>>());
        for (name, _, unit) in &named {
            let expected = if name.ends_with("_s") {
                "s"
            } else if name.ends_with("_pct") {
                "%"
            } else if *name == "peak_reference_jerk" {
                "rad/s³"
            } else if name.starts_with("peak_effort") {
                if name.ends_with("rate") {
                    "effort/s"
                } else {
                    "effort"
                }
            } else {
                "signal"
            };
            assert_eq!(unit, &expected, "unit of {name}");
        }
    }

    #[test]
    fn units_are_the_scored_signals_and_the_efforts_own() {
        let scores = Scores::undefined();
        let unit = |signal: Option<&str>, name: &str| {
            let named = scores.named_in(signal);
            named.into_iter().find(|(n, _, _)| *n == name).unwrap().2
        };
        let acceleration = Some("m/s²");
        assert_eq!(unit(acceleration, "residual_vibration"), "m/s²");
        assert_eq!(unit(acceleration, "tracking_error_rms"), "m/s²");
        assert_eq!(unit(acceleration, "peak_effort"), "N·m");
        assert_eq!(unit(acceleration, "peak_effort_rate"), "N·m/s");
        assert_eq!(unit(acceleration, "peak_reference_jerk"), "rad/s³");
        assert_eq!(unit(acceleration, "settling_time_s"), "s");
        assert_eq!(unit(Some(""), "peak"), "1", "a count has no unit");
        assert_eq!(
            unit(None, "peak"),
            "signal",
            "a unit not known stays generic"
        );
    }

    #[test]
    fn undefined_scores_read_back_from_null_or_a_missing_field() {
        use serde::de::value::{
            Error, F64Deserializer, I64Deserializer, MapDeserializer, UnitDeserializer,
        };

        // `null` (JSON's spelling of NaN) and a plain number.
        let null = nan_as_none::deserialize(UnitDeserializer::<Error>::new()).unwrap();
        assert!(null.is_nan());
        let number = nan_as_none::deserialize(F64Deserializer::<Error>::new(2.5)).unwrap();
        assert_eq!(number, 2.5);
        let integer = nan_as_none::deserialize(I64Deserializer::<Error>::new(3)).unwrap();
        assert_eq!(integer, 3.0);

        // A whole record with one field present (as TOML writes NaN scores:
        // by leaving them out): the rest read as NaN.
        let fields = MapDeserializer::<_, Error>::new([("peak", 2.0_f64)].into_iter());
        let scores = Scores::deserialize(fields).unwrap();
        assert_eq!(scores.peak, 2.0);
        for (name, value, _) in scores.named() {
            assert_eq!(value.is_nan(), name != "peak", "{name} = {value}");
        }
    }

    #[test]
    fn faster_settling_is_better_and_a_moved_peak_is_neither() {
        assert_eq!(better("settling_time_s"), Better::Smaller);
        assert_eq!(better("peak"), Better::Neither);
        assert_eq!(better("no_such_score"), Better::Neither);
    }
}
