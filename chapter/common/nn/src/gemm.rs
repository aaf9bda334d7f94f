//! The one place that calls `matrixmultiply::sgemm`, behind a safe signature.

/// A row-major view of a matrix stored in a slice: `rows × cols`, element
/// `(r, c)` at `r * row_stride + c * col_stride`. A transposed view of a
/// row-major matrix just swaps the strides.
#[derive(Clone, Copy, Debug)]
pub(crate) struct View {
    pub rows: usize,
    pub cols: usize,
    pub row_stride: usize,
    pub col_stride: usize,
}

impl View {
    /// A plain row-major `rows × cols` matrix.
    pub fn rows(rows: usize, cols: usize) -> View {
        View { rows, cols, row_stride: cols, col_stride: 1 }
    }

    /// The transpose of a row-major `rows × cols` matrix, seen as `cols × rows`.
    pub fn transposed(rows: usize, cols: usize) -> View {
        View { rows: cols, cols: rows, row_stride: 1, col_stride: cols }
    }

    /// One past the largest index the view touches (0 for an empty view).
    fn extent(&self) -> usize {
        if self.rows == 0 || self.cols == 0 {
            0
        } else {
            (self.rows - 1) * self.row_stride + (self.cols - 1) * self.col_stride + 1
        }
    }
}

/// `c = a · b` (c is overwritten, never read), single-threaded `sgemm`.
pub(crate) fn matmul(a: &[f32], av: View, b: &[f32], bv: View, c: &mut [f32]) {
    assert_eq!(av.cols, bv.rows, "matmul: inner dimensions differ");
    let (m, k, n) = (av.rows, av.cols, bv.cols);
    // These checks make the raw-pointer call below sound: every index sgemm
    // reads or writes lies inside its slice.
    assert!(av.extent() <= a.len(), "matmul: `a` is too short for its view");
    assert!(bv.extent() <= b.len(), "matmul: `b` is too short for its view");
    assert!(m * n <= c.len(), "matmul: `c` is too short for {m}×{n}");
    if m == 0 || n == 0 {
        return;
    }
    // SAFETY: the asserts above bound every element access; `c` is a unique
    // borrow, so it cannot alias `a` or `b`. With beta = 0, sgemm does not
    // read `c`.
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.as_ptr(),
            av.row_stride as isize,
            av.col_stride as isize,
            b.as_ptr(),
            bv.row_stride as isize,
            bv.col_stride as isize,
            0.0,
            c.as_mut_ptr(),
            n as isize,
            1,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matmul_matches_hand_product_with_transposes() {
        // a = [[1, 2, 3], [4, 5, 6]] (2×3), b = [[1, 0], [0, 1], [1, 1]] (3×2)
        let a = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let b = [1.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        let mut c = [f32::NAN; 4];
        matmul(&a, View::rows(2, 3), &b, View::rows(3, 2), &mut c);
        assert_eq!(c, [4.0, 5.0, 10.0, 11.0]);
        // aᵀ · a is 3×3: [[17, 22, 27], [22, 29, 36], [27, 36, 45]]
        let mut c = [f32::NAN; 9];
        matmul(&a, View::transposed(2, 3), &a, View::rows(2, 3), &mut c);
        assert_eq!(c, [17.0, 22.0, 27.0, 22.0, 29.0, 36.0, 27.0, 36.0, 45.0]);
        // a · aᵀ is 2×2: [[14, 32], [32, 77]]
        let mut c = [f32::NAN; 4];
        matmul(&a, View::rows(2, 3), &a, View::transposed(2, 3), &mut c);
        assert_eq!(c, [14.0, 32.0, 32.0, 77.0]);
    }

    #[test]
    #[should_panic(expected = "`b` is too short")]
    fn matmul_rejects_short_slices() {
        let mut c = [0.0; 4];
        matmul(&[0.0; 6], View::rows(2, 3), &[0.0; 5], View::rows(3, 2), &mut c);
    }
}
