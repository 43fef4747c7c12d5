//! Names close to one that does not exist, for the "close matches" of an
//! error message.

/// How many close matches a name is reported with.
const CLOSE_MATCHES: usize = 3;
/// How similar a name must be to count as a close match (normalized
/// Damerau–Levenshtein similarity).
const SIMILARITY: f64 = 0.5;

/// The names among `candidates` closest to `name`, most similar first: at
/// most [`CLOSE_MATCHES`], each at least [`SIMILARITY`] alike.
pub fn close_matches<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Vec<&'a str> {
    let mut scored: Vec<(f64, &str)> = candidates
        .into_iter()
        .map(|c| (strsim::normalized_damerau_levenshtein(name, c), c))
        .filter(|(s, _)| *s >= SIMILARITY)
        .collect();
    scored.sort_by(|a, b| b.0.total_cmp(&a.0));
    scored
        .into_iter()
        .take(CLOSE_MATCHES)
        .map(|(_, c)| c)
        .collect()
}

/// `; close matches: "a", "b"` for the [`close_matches`] of `name`, or
/// nothing when there are none.
pub fn hint<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> String {
    let close: Vec<String> = close_matches(name, candidates)
        .iter()
        .map(|c| format!("\"{c}\""))
        .collect();
    if close.is_empty() {
        String::new()
    } else {
        format!("; close matches: {}", close.join(", "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_transposition_finds_its_name_first_and_a_stranger_finds_none() {
        let names = [
            "pd_step_flexible_joint",
            "pd_scurve_flexible_joint",
            "plan_wafer_case1",
        ];
        assert_eq!(
            close_matches("pd_step_flexibel_joint", names),
            ["pd_step_flexible_joint", "pd_scurve_flexible_joint"]
        );
        assert_eq!(hint("xyz", names), "");
        assert_eq!(
            hint("plan_wafer_case", names),
            "; close matches: \"plan_wafer_case1\""
        );
    }
}
