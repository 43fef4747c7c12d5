//! The filter of the line search (Wächter & Biegler 2006, §2.3): pairs
//! (θ, φ) of constraint violation and barrier objective that a trial point
//! must not be dominated by.

/// A point is acceptable to the filter unless some entry (θ_f, φ_f) has
/// θ ≥ θ_f and φ ≥ φ_f; a point with θ > θ_max never is.
#[derive(Debug, Clone)]
pub(super) struct Filter {
    theta_max: f64,
    entries: Vec<(f64, f64)>,
}

impl Filter {
    /// The empty filter with the violation ceiling θ_max.
    pub(super) fn new(theta_max: f64) -> Self {
        Filter {
            theta_max,
            entries: Vec::new(),
        }
    }

    /// Empties the filter (on every decrease of μ).
    pub(super) fn clear(&mut self) {
        self.entries.clear();
    }

    /// Whether (θ, φ) is acceptable.
    pub(super) fn accepts(&self, theta: f64, phi: f64) -> bool {
        theta <= self.theta_max && self.entries.iter().all(|&(t, p)| theta < t || phi < p)
    }

    /// Adds (θ, φ), dropping the entries it dominates.
    pub(super) fn add(&mut self, theta: f64, phi: f64) {
        self.entries.retain(|&(t, p)| t < theta || p < phi);
        self.entries.push((theta, phi));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_worse_in_both_measures_than_an_entry_is_rejected() {
        let mut filter = Filter::new(10.0);
        filter.add(1.0, 5.0);
        assert!(!filter.accepts(1.5, 6.0), "worse in θ and φ");
        assert!(!filter.accepts(1.0, 5.0), "equal to the entry");
        assert!(filter.accepts(0.5, 6.0), "less violation");
        assert!(filter.accepts(1.5, 4.0), "lower objective");
        assert!(!filter.accepts(11.0, -1e9), "above θ_max");
        filter.add(0.5, 4.0);
        assert_eq!(filter.entries, vec![(0.5, 4.0)], "the dominated entry left");
    }
}
