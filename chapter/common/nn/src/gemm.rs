//! The one matrix product the network needs, written so that its bits do not depend on
//! the CPU.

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

/// `c = a · b` (c is overwritten, never read).
///
/// Each element of `c` is the sum of its `k` products taken in the order `p = 0, 1, …`,
/// starting from zero, each product rounded before it is added (no fused multiply-add).
/// Rust never reorders float additions or contracts them into an FMA, so how wide the
/// vectors are that compute many elements at once (SSE2, AVX, WebAssembly's) cannot
/// change a single bit: the same inputs give the same `c` on every machine. That is what
/// lets a measured record be re-executed anywhere, and the page's WebAssembly build agree
/// with the native one. (A BLAS kernel chosen at run time, as `matrixmultiply` does, sums
/// in a different order, with FMA, on different CPUs.)
pub(crate) fn matmul(a: &[f32], av: View, b: &[f32], bv: View, c: &mut [f32]) {
    assert_eq!(av.cols, bv.rows, "matmul: inner dimensions differ");
    let (m, k, n) = (av.rows, av.cols, bv.cols);
    assert!(av.extent() <= a.len(), "matmul: `a` is too short for its view");
    assert!(bv.extent() <= b.len(), "matmul: `b` is too short for its view");
    assert!(m * n <= c.len(), "matmul: `c` is too short for {m}×{n}");
    let c = &mut c[..m * n];
    if k == 0 {
        c.fill(0.0); // every sum is empty
        return;
    }
    if m == 0 || n == 0 {
        return;
    }
    let a_panels = pack_a(a, av);
    let b_panels = pack_b(b, bv);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX, the only feature `product_avx` is compiled for.
        unsafe { product_avx(&a_panels, &b_panels, c, m, k, n) };
        return;
    }
    product(&a_panels, &b_panels, c, m, k, n);
}

/// Rows of the block of `c` whose sums [`product`] keeps in registers.
const MR: usize = 6;
/// Columns of that block: two AVX registers of eight lanes.
const NR: usize = 16;

/// `a` as panels of `MR` rows, one after the other: panel `i` holds, for each `p`, the
/// values `a[MR·i + r][p]` side by side (`r = 0..MR`), zeros past the last row.
fn pack_a(a: &[f32], av: View) -> Vec<[f32; MR]> {
    let (m, k) = (av.rows, av.cols);
    let mut panels = vec![[0.0f32; MR]; m.div_ceil(MR) * k];
    for (i, panel) in panels.chunks_exact_mut(k).enumerate() {
        let rows = MR.min(m - i * MR);
        let first = i * MR * av.row_stride;
        // Read `a` in the order it is stored: along a stored row, or, for a transposed
        // matrix, `MR` adjacent values per `p`.
        if av.col_stride == 1 {
            for r in 0..rows {
                let row = first + r * av.row_stride;
                for (a_p, &v) in panel.iter_mut().zip(&a[row..row + k]) {
                    a_p[r] = v;
                }
            }
        } else {
            for (p, a_p) in panel.iter_mut().enumerate() {
                let at = first + p * av.col_stride;
                for (r, a_rp) in a_p.iter_mut().enumerate().take(rows) {
                    *a_rp = a[at + r * av.row_stride];
                }
            }
        }
    }
    panels
}

/// `b` as panels of `NR` columns: panel `j` holds, for each `p`, the values
/// `b[p][NR·j + c]` side by side (`c = 0..NR`), zeros past the last column. Every
/// panel is read whole for each panel of `a`, so it is small enough to stay in the
/// L1 cache (k·NR values), and read in the order it is stored.
fn pack_b(b: &[f32], bv: View) -> Vec<[f32; NR]> {
    let (k, n) = (bv.rows, bv.cols);
    let mut panels = vec![[0.0f32; NR]; n.div_ceil(NR) * k];
    for (j, panel) in panels.chunks_exact_mut(k).enumerate() {
        let cols = NR.min(n - j * NR);
        if bv.col_stride == 1 {
            for (p, b_p) in panel.iter_mut().enumerate() {
                let row = p * bv.row_stride + j * NR;
                b_p[..cols].copy_from_slice(&b[row..row + cols]);
            }
        } else {
            // A transposed matrix: each column of the view is a stored row, read in order.
            for col in 0..cols {
                let start = (j * NR + col) * bv.col_stride;
                for (p, b_p) in panel.iter_mut().enumerate() {
                    b_p[col] = b[start + p * bv.row_stride];
                }
            }
        }
    }
    panels
}

/// [`product`] compiled for AVX: the same operations in the same order, eight lanes wide.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn product_avx(
    a: &[[f32; MR]],
    b: &[[f32; NR]],
    c: &mut [f32],
    m: usize,
    k: usize,
    n: usize,
) {
    product(a, b, c, m, k, n);
}

/// `c` computed in blocks of `MR` rows × `NR` columns whose sums stay in registers while
/// `p` runs over `k`, from the packed panels: each step of `p` reads `MR` adjacent values
/// of `a` and `NR` adjacent values of `b`. A panel of `b` is used for every panel of `a`
/// before the next, so it is read from the L1 cache. Lanes past the last row or column
/// sum the zeros of the padding and are never stored.
#[inline(always)]
fn product(a: &[[f32; MR]], b: &[[f32; NR]], c: &mut [f32], m: usize, k: usize, n: usize) {
    for (j, b_panel) in b.chunks_exact(k).enumerate() {
        let (j0, cols) = (j * NR, NR.min(n - j * NR));
        for (i, a_panel) in a.chunks_exact(k).enumerate() {
            let (i0, rows) = (i * MR, MR.min(m - i * MR));
            let mut acc = [[0.0f32; NR]; MR];
            for (a_p, b_p) in a_panel.iter().zip(b_panel) {
                for (acc_r, &a_rp) in acc.iter_mut().zip(a_p) {
                    for (sum, &b_pj) in acc_r.iter_mut().zip(b_p) {
                        *sum += a_rp * b_pj;
                    }
                }
            }
            for (r, acc_r) in acc.iter().enumerate().take(rows) {
                let row = &mut c[(i0 + r) * n + j0..];
                if cols == NR {
                    // A whole block's width: a fixed-size copy, stored in registers' width.
                    row[..NR].copy_from_slice(acc_r);
                } else {
                    row[..cols].copy_from_slice(&acc_r[..cols]);
                }
            }
        }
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

    /// The ordered sum every element must equal, bit for bit.
    fn reference(a: &[f32], av: View, b: &[f32], bv: View) -> Vec<f32> {
        let at = |x: &[f32], v: View, r: usize, c: usize| x[r * v.row_stride + c * v.col_stride];
        let mut c = vec![0.0f32; av.rows * bv.cols];
        for i in 0..av.rows {
            for j in 0..bv.cols {
                let mut sum = 0.0f32;
                for p in 0..av.cols {
                    sum += at(a, av, i, p) * at(b, bv, p, j);
                }
                c[i * bv.cols + j] = sum;
            }
        }
        c
    }

    fn values(len: usize, seed: u32) -> Vec<f32> {
        // Values of mixed sign and magnitude, so that a reordered sum would round differently.
        (0..len as u32)
            .map(|i| {
                let x = (i.wrapping_mul(2654435761) ^ seed.wrapping_mul(40503)) % 20011;
                (x as f32 / 20011.0 - 0.5) * if x % 7 == 0 { 1e3 } else { 1.0 }
            })
            .collect()
    }

    #[test]
    fn every_element_is_the_ordered_sum_bit_for_bit() {
        // Full blocks, edge rows and edge columns, and every layout the network uses.
        for (m, k, n) in [(8, 32, 32), (7, 33, 37), (1, 10, 256), (256, 17, 2), (5, 0, 3)] {
            let a = values(m * k, 1);
            let b = values(k * n, 2);
            let cases = [
                (View::rows(m, k), View::rows(k, n)),
                (View::transposed(k, m), View::rows(k, n)),
                (View::rows(m, k), View::transposed(n, k)),
            ];
            for (av, bv) in cases {
                let mut c = vec![f32::NAN; m * n];
                matmul(&a, av, &b, bv, &mut c);
                let want = reference(&a, av, &b, bv);
                let same = c.iter().zip(&want).all(|(x, y)| x.to_bits() == y.to_bits());
                assert!(same, "{m}×{k}×{n} {av:?} {bv:?}");
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx_and_the_portable_code_give_the_same_bits() {
        if !std::arch::is_x86_feature_detected!("avx") {
            return; // nothing to compare on this CPU; the test above covers the portable code
        }
        let (m, k, n) = (12, 64, 48);
        let (a, b) = (values(m * k, 3), values(k * n, 4));
        let (mut plain, mut avx) = (vec![0.0; m * n], vec![0.0; m * n]);
        let (ap, bp) = (pack_a(&a, View::rows(m, k)), pack_b(&b, View::rows(k, n)));
        product(&ap, &bp, &mut plain, m, k, n);
        // SAFETY: the CPU has AVX (checked above).
        unsafe { product_avx(&ap, &bp, &mut avx, m, k, n) };
        assert!(plain.iter().zip(&avx).all(|(x, y)| x.to_bits() == y.to_bits()));
    }

    #[test]
    #[should_panic(expected = "`b` is too short")]
    fn matmul_rejects_short_slices() {
        let mut c = [0.0; 4];
        matmul(&[0.0; 6], View::rows(2, 3), &[0.0; 5], View::rows(3, 2), &mut c);
    }
}
