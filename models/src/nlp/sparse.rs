//! A sparse matrix with unique entries stored row by row, filled from the
//! triplets an [`Nlp`](super::Nlp) gives (repeated positions summed).

/// Rows of (column, value) entries, each position once.
#[derive(Debug, Clone)]
pub(super) struct Sparse {
    row_start: Vec<usize>,
    columns: Vec<usize>,
    values: Vec<f64>,
    /// The entry each triplet adds into.
    slot: Vec<usize>,
}

impl Sparse {
    /// The matrix with `rows` rows and the positions of `structure`.
    pub(super) fn new(rows: usize, structure: &[(usize, usize)]) -> Self {
        let mut order: Vec<usize> = (0..structure.len()).collect();
        order.sort_by_key(|&t| structure[t]);
        let mut row_start = vec![0; rows + 1];
        let mut columns = Vec::new();
        let mut slot = vec![0; structure.len()];
        let mut last = None;
        for t in order {
            let (r, c) = structure[t];
            if last != Some((r, c)) {
                columns.push(c);
                row_start[r + 1] += 1;
                last = Some((r, c));
            }
            slot[t] = columns.len() - 1;
        }
        for r in 0..rows {
            row_start[r + 1] += row_start[r];
        }
        Sparse {
            row_start,
            values: vec![0.0; columns.len()],
            columns,
            slot,
        }
    }

    /// The number of rows.
    pub(super) fn rows(&self) -> usize {
        self.row_start.len() - 1
    }

    /// Sets the entries from triplet values in the structure's order.
    pub(super) fn fill(&mut self, triplets: &[f64]) {
        self.values.fill(0.0);
        for (&s, &v) in self.slot.iter().zip(triplets) {
            self.values[s] += v;
        }
    }

    /// The columns and values of row r.
    pub(super) fn row(&self, r: usize) -> (&[usize], &[f64]) {
        let range = self.row_start[r]..self.row_start[r + 1];
        (&self.columns[range.clone()], &self.values[range])
    }

    /// out += Aᵀ y.
    pub(super) fn add_transpose_times(&self, y: &[f64], out: &mut [f64]) {
        for (r, &yr) in y.iter().enumerate() {
            if yr != 0.0 {
                let (columns, values) = self.row(r);
                for (&c, a) in columns.iter().zip(values) {
                    out[c] += a * yr;
                }
            }
        }
    }
}
