//! Matrix products on plain slices through the `gemm` crate: the kernels candle itself calls
//! (runtime-dispatched AVX2/FMA), single-threaded, so results are deterministic for a given shape.

/// A read-only matrix view: element `(r, c)` is `data[r * rs + c * cs]`.
#[derive(Clone, Copy)]
pub(crate) struct Mat<'a> {
    pub data: &'a [f32],
    pub rows: usize,
    pub cols: usize,
    pub rs: usize,
    pub cs: usize,
}

impl<'a> Mat<'a> {
    /// Row-major `rows × cols` over the start of `data`.
    pub fn new(data: &'a [f32], rows: usize, cols: usize) -> Self {
        Self { data, rows, cols, rs: cols, cs: 1 }
    }

    /// Row-major `rows × cols` whose rows are `rs` apart (a column block of a wider matrix).
    pub fn strided(data: &'a [f32], rows: usize, cols: usize, rs: usize) -> Self {
        Self { data, rows, cols, rs, cs: 1 }
    }

    /// The transpose (no copy).
    pub fn t(self) -> Self {
        Self { data: self.data, rows: self.cols, cols: self.rows, rs: self.cs, cs: self.rs }
    }

    fn fits(&self) -> bool {
        self.rows == 0 || self.cols == 0 || (self.rows - 1) * self.rs + (self.cols - 1) * self.cs < self.data.len()
    }
}

/// `dst = a·b` (or `dst += a·b` when `accumulate`), `dst` row-major with row stride `ldc`.
///
/// Panics on inconsistent shapes: every caller derives them from one validated encoder config, so a
/// mismatch is a bug here, never bad input.
pub(crate) fn matmul(dst: &mut [f32], ldc: usize, a: Mat, b: Mat, accumulate: bool) {
    let (m, k, n) = (a.rows, a.cols, b.cols);
    assert_eq!(k, b.rows, "matmul: inner dimensions differ");
    if m == 0 || n == 0 {
        return;
    }
    assert!(n <= ldc && (m - 1) * ldc + n <= dst.len(), "matmul: output too small");
    if k == 0 {
        if !accumulate {
            dst.chunks_mut(ldc).take(m).for_each(|r| r[..n].fill(0.0));
        }
        return;
    }
    assert!(a.fits() && b.fits(), "matmul: operand out of bounds");
    // SAFETY: all three matrices lie inside their slices (checked above); dst does not alias a or b
    // (a distinct mutable borrow). With read_dst = false the old contents of dst are never read.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            ldc as isize,
            accumulate,
            a.data.as_ptr(),
            a.cs as isize,
            a.rs as isize,
            b.data.as_ptr(),
            b.cs as isize,
            b.rs as isize,
            if accumulate { 1.0 } else { 0.0 },
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

/// `f32` storage whose slice starts on a 64-byte boundary: a cache line, one AVX-512 register. A
/// `Vec<f32>` is only 4-byte aligned, and a vector load that splits a cache line costs two; for a
/// weight matrix read 24 times per φ that made the same binary 1.7× slower from run to run.
#[derive(Default)]
pub(crate) struct AlignedVec {
    buf: Vec<f32>,
    off: usize,
    len: usize,
}

impl AlignedVec {
    /// An aligned copy of `x`.
    pub fn from_slice(x: &[f32]) -> Self {
        let mut buf = vec![0f32; x.len() + 16];
        // the heap block never moves (the Vec is never grown), so the offset stays valid
        let off = ((64 - buf.as_ptr() as usize % 64) % 64) / 4;
        buf[off..off + x.len()].copy_from_slice(x);
        Self { buf, off, len: x.len() }
    }

    pub fn as_slice(&self) -> &[f32] {
        &self.buf[self.off..self.off + self.len]
    }
}

impl Clone for AlignedVec {
    fn clone(&self) -> Self {
        Self::from_slice(self.as_slice())
    }
}

/// `z += h · wt` for a few rows: `z` is `n × m`, `h` is `n × k`, `wt` is `k × m` (all row-major, `m` a
/// multiple of [`SMALL_COLS`]). This is the LSTM's recurrent product with batches of 1–64 rows, where
/// `gemm` spends as long packing the constant weight matrix on every call as multiplying; here
/// register tiles of 4 rows × 16 columns stream `wt` once per 4 rows. `mul_add` is exactly rounded
/// with or without FMA hardware, so every dispatch gives the same bits.
pub(crate) fn small_rows_matmul_acc(z: &mut [f32], h: &[f32], wt: &[f32], n: usize, k: usize, m: usize) {
    assert!(m.is_multiple_of(SMALL_COLS) && z.len() >= n * m && h.len() >= n * k && wt.len() >= k * m, "small_rows_matmul_acc: shapes");
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
        unsafe fn avx512(z: &mut [f32], h: &[f32], wt: &[f32], n: usize, k: usize, m: usize) {
            small_rows_body::<true>(z, h, wt, n, k, m)
        }
        #[target_feature(enable = "avx2,fma")]
        unsafe fn avx2(z: &mut [f32], h: &[f32], wt: &[f32], n: usize, k: usize, m: usize) {
            small_rows_body::<false>(z, h, wt, n, k, m)
        }
        if std::is_x86_feature_detected!("avx512f") && std::is_x86_feature_detected!("avx512vl") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU has the features `avx512` is compiled for (checked just now).
            return unsafe { avx512(z, h, wt, n, k, m) };
        }
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: as above, for `avx2`.
            return unsafe { avx2(z, h, wt, n, k, m) };
        }
    }
    small_rows_body::<false>(z, h, wt, n, k, m)
}

/// Column width of one register tile of [`small_rows_matmul_acc`].
pub(crate) const SMALL_COLS: usize = 16;

/// `WIDE`: 32 vector registers (AVX-512), so 4-row tiles can be 64 columns wide.
#[inline(always)]
fn small_rows_body<const WIDE: bool>(z: &mut [f32], h: &[f32], wt: &[f32], n: usize, k: usize, m: usize) {
    let mut r0 = 0;
    while r0 < n {
        let rows = (n - r0).min(4);
        let (zr, hr) = (&mut z[r0 * m..(r0 + rows) * m], &h[r0 * k..(r0 + rows) * k]);
        // Fewer rows get wider tiles, so that enough independent accumulators hide the FMA latency.
        // Every output is the same sequential sum over k whatever the tile, so the bits do not change.
        let wide = m.is_multiple_of(4 * SMALL_COLS);
        match rows {
            4 if WIDE && wide => tile::<4, { 4 * SMALL_COLS }>(zr, hr, wt, k, m),
            4 => tile::<4, SMALL_COLS>(zr, hr, wt, k, m),
            3 => tile::<3, SMALL_COLS>(zr, hr, wt, k, m),
            2 if m.is_multiple_of(2 * SMALL_COLS) => tile::<2, { 2 * SMALL_COLS }>(zr, hr, wt, k, m),
            2 => tile::<2, SMALL_COLS>(zr, hr, wt, k, m),
            _ if wide => tile::<1, { 4 * SMALL_COLS }>(zr, hr, wt, k, m),
            _ => tile::<1, SMALL_COLS>(zr, hr, wt, k, m),
        }
        r0 += rows;
    }
}

/// `R` rows of [`small_rows_body`], one `R × C` accumulator tile at a time (`C` divides `m`).
#[inline(always)]
fn tile<const R: usize, const C: usize>(z: &mut [f32], h: &[f32], wt: &[f32], k: usize, m: usize) {
    // h transposed to [k][R]: one contiguous load of R values per k, no per-row index checks
    let mut ht = vec![0f32; k * R];
    for r in 0..R {
        for kk in 0..k {
            ht[kk * R + r] = h[r * k + kk];
        }
    }
    for c0 in (0..m).step_by(C) {
        let mut acc = [[0f32; C]; R];
        for (r, a) in acc.iter_mut().enumerate() {
            a.copy_from_slice(&z[r * m + c0..r * m + c0 + C]);
        }
        for (hv, wrow) in ht.chunks_exact(R).zip(wt.chunks_exact(m)) {
            let hv: &[f32; R] = hv.try_into().expect("R values");
            let w: &[f32; C] = wrow[c0..c0 + C].try_into().expect("C columns");
            for (a, &hv) in acc.iter_mut().zip(hv) {
                for c in 0..C {
                    a[c] = hv.mul_add(w[c], a[c]);
                }
            }
        }
        for (r, a) in acc.iter().enumerate() {
            z[r * m + c0..r * m + c0 + C].copy_from_slice(a);
        }
    }
}

/// Adds the column sums of row-major `x` (`rows × cols`) to `out` (a bias gradient).
pub(crate) fn add_column_sums(out: &mut [f32], x: &[f32], cols: usize) {
    for row in x.chunks_exact(cols) {
        for (o, &v) in out.iter_mut().zip(row) {
            *o += v;
        }
    }
}

/// Adds `bias` to every row of `x` (`rows` rows of stride `ld`, first `bias.len()` columns), then
/// applies ReLU when `relu`.
pub(crate) fn add_bias(x: &mut [f32], ld: usize, rows: usize, bias: &[f32], relu: bool) {
    for row in x.chunks_mut(ld).take(rows) {
        for (v, &b) in row.iter_mut().zip(bias) {
            *v += b;
            if relu {
                *v = v.max(0.0);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(a: Mat, b: Mat) -> Vec<f32> {
        let mut out = vec![0f32; a.rows * b.cols];
        for r in 0..a.rows {
            for c in 0..b.cols {
                out[r * b.cols + c] = (0..a.cols).map(|k| a.data[r * a.rs + k * a.cs] * b.data[k * b.rs + c * b.cs]).sum();
            }
        }
        out
    }

    #[test]
    fn strided_and_transposed_products_match_a_naive_loop() {
        let a: Vec<f32> = (0..35).map(|i| (i as f32 * 0.37).sin()).collect();
        let b: Vec<f32> = (0..28).map(|i| (i as f32 * 0.11).cos()).collect();
        // a: 5×7 row-major; b viewed as the transpose of a 4×7 matrix.
        let (am, bm) = (Mat::new(&a, 5, 7), Mat::new(&b, 4, 7).t());
        let want = naive(am, bm);
        let mut got = vec![0f32; 5 * 6];
        matmul(&mut got, 6, am, bm, false);
        for r in 0..5 {
            for c in 0..4 {
                assert!((got[r * 6 + c] - want[r * 4 + c]).abs() < 1e-5);
            }
        }
        matmul(&mut got, 6, am, bm, true);
        assert!((got[6 + 2] - 2.0 * want[4 + 2]).abs() < 1e-5, "accumulate adds");
        // a column block: columns 2..5 of a
        let blk = Mat::strided(&a[2..], 5, 3, 7);
        let want = naive(blk, Mat::new(&b[..12], 3, 4));
        let mut got = vec![0f32; 20];
        matmul(&mut got, 4, blk, Mat::new(&b[..12], 3, 4), false);
        assert!(got.iter().zip(&want).all(|(x, y)| (x - y).abs() < 1e-5));
    }
}
