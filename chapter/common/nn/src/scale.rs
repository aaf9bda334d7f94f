//! Per-dimension min/max scaling of a network's inputs to [-1, 1].

/// Scales each of `D` input dimensions from the range it was fitted on to [-1, 1]: the
/// same arithmetic, in the same order, wherever a trained network is run (training, the
/// chapter's evaluation, a page's demo), so the inputs have the same bits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MinMax<const D: usize> {
    /// Each dimension's minimum over the fitted rows.
    pub lo: [f32; D],
    /// Each dimension's range (max - min), or 1 where it does not vary.
    pub range: [f32; D],
}

impl<const D: usize> MinMax<D> {
    /// Fit on `rows`. A dimension that does not vary gets range 1 instead of a division
    /// by zero.
    pub fn fit<'a>(rows: impl IntoIterator<Item = &'a [f32; D]>) -> MinMax<D> {
        let (mut lo, mut hi) = ([f32::INFINITY; D], [f32::NEG_INFINITY; D]);
        for row in rows {
            for d in 0..D {
                (lo[d], hi[d]) = (lo[d].min(row[d]), hi[d].max(row[d]));
            }
        }
        let range = std::array::from_fn(|d| match hi[d] - lo[d] {
            span if span > 1e-6 => span,
            _ => 1.0,
        });
        MinMax { lo, range }
    }

    /// `row` scaled: 2 (x - lo) / range - 1 in each dimension.
    pub fn apply(&self, row: &[f32; D]) -> [f32; D] {
        std::array::from_fn(|d| 2.0 * (row[d] - self.lo[d]) / self.range[d] - 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fitted_rows_span_minus_one_to_one_and_constant_dimensions_pass_through() {
        let rows = [[0.0, 5.0], [2.0, 5.0], [1.0, 5.0]];
        let scale = MinMax::fit(&rows);
        assert_eq!(scale.range, [2.0, 1.0]);
        assert_eq!(scale.apply(&[0.0, 5.0]), [-1.0, -1.0]);
        assert_eq!(scale.apply(&[2.0, 5.0]), [1.0, -1.0]);
        assert_eq!(scale.apply(&[1.0, 6.0]), [0.0, 1.0]);
    }
}
