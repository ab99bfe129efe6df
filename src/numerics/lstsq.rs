//! Kernels of linear least squares on column-stored data (columns x_j of n samples): dot
//! products, residual sweeps, lagged products, block scores, Gram-matrix conditioning. With
//! AVX2 and FMA where the processor has them (detected at run time); parallel sums are reduced
//! in chunk order, so that results do not depend on the number of threads.

use nalgebra::DMatrix;

/// Samples per parallel work item.
pub(crate) const CHUNK: usize = 1 << 14;

/// Dot product with eight independent partial sums (so that the compiler can keep them in
/// vector registers instead of one serial chain); with AVX2 and FMA where the processor has
/// them (detected at run time).
#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the features the function is compiled for are present.
        return unsafe { dot_avx2(a, b) };
    }
    dot_plain(a, b)
}

fn dot_plain(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn dot_avx2(a: &[f64], b: &[f64]) -> f64 {
    use std::arch::x86_64::*;
    let n = a.len().min(b.len());
    let (pa, pb) = (a.as_ptr(), b.as_ptr());
    let mut acc = [_mm256_setzero_pd(); 4];
    let mut i = 0;
    while i + 16 <= n {
        for (k, c) in acc.iter_mut().enumerate() {
            // SAFETY: i + 4 k + 3 < n <= both lengths.
            let (x, y) = unsafe {
                (
                    _mm256_loadu_pd(pa.add(i + 4 * k)),
                    _mm256_loadu_pd(pb.add(i + 4 * k)),
                )
            };
            *c = _mm256_fmadd_pd(x, y, *c);
        }
        i += 16;
    }
    let v = _mm256_add_pd(_mm256_add_pd(acc[0], acc[1]), _mm256_add_pd(acc[2], acc[3]));
    let mut lanes = [0.0f64; 4];
    // SAFETY: four doubles into a four-double array.
    unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), v) };
    let mut s = (lanes[0] + lanes[2]) + (lanes[1] + lanes[3]);
    for j in i..n {
        s += a[j] * b[j];
    }
    s
}

/// out[q] += a . bs[q] for up to eight columns bs of a's length: one load of a serves them all
/// (AVX2 and FMA where the processor has them, detected at run time; else [`dot`]).
pub(crate) fn dots_add(a: &[f64], bs: &[&[f64]], out: &mut [f64]) {
    assert!(bs.len() <= 8 && out.len() >= bs.len());
    assert!(bs.iter().all(|b| b.len() == a.len()));
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the features are present; every column has a's length (asserted).
        unsafe { dots_add_avx2(a, bs, out) };
        return;
    }
    for (o, b) in out.iter_mut().zip(bs) {
        *o += dot(a, b);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn dots_add_avx2(a: &[f64], bs: &[&[f64]], out: &mut [f64]) {
    // SAFETY (all): the caller's guarantees, passed on; a fixed count per instance keeps the
    // accumulators in registers.
    unsafe {
        // U independent accumulator sets: few columns leave the FMA latency (4 cycles) as
        // the bound unless several rows' sums run side by side (U Q + U + 1 <= 16 registers).
        match bs.len() {
            0 => {}
            1 => dots_fixed::<1, 4>(a, bs, out),
            2 => dots_fixed::<2, 4>(a, bs, out),
            3 => dots_fixed::<3, 2>(a, bs, out),
            4 => dots_fixed::<4, 2>(a, bs, out),
            5 => dots_fixed::<5, 2>(a, bs, out),
            6 => dots_fixed::<6, 2>(a, bs, out),
            7 => dots_fixed::<7, 1>(a, bs, out),
            _ => dots_fixed::<8, 1>(a, bs, out),
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn dots_fixed<const Q: usize, const U: usize>(a: &[f64], bs: &[&[f64]], out: &mut [f64]) {
    use std::arch::x86_64::*;
    let n = a.len();
    let ptrs: [*const f64; Q] = std::array::from_fn(|l| bs[l].as_ptr());
    let pa = a.as_ptr();
    let mut acc = [[_mm256_setzero_pd(); Q]; U];
    let mut i = 0;
    while i + 4 * U <= n {
        // SAFETY: i + 4 U - 1 < n = the length of a and of every column.
        unsafe {
            for (u, set) in acc.iter_mut().enumerate() {
                let x = _mm256_loadu_pd(pa.add(i + 4 * u));
                for (a, p) in set.iter_mut().zip(&ptrs) {
                    *a = _mm256_fmadd_pd(x, _mm256_loadu_pd(p.add(i + 4 * u)), *a);
                }
            }
        }
        i += 4 * U;
    }
    while i + 4 <= n {
        // SAFETY: as above, one set of four rows.
        unsafe {
            let x = _mm256_loadu_pd(pa.add(i));
            for l in 0..Q {
                acc[0][l] = _mm256_fmadd_pd(x, _mm256_loadu_pd(ptrs[l].add(i)), acc[0][l]);
            }
        }
        i += 4;
    }
    for l in 0..Q {
        let mut v = acc[0][l];
        for set in &acc[1..] {
            v = _mm256_add_pd(v, set[l]);
        }
        let mut lanes = [0.0f64; 4];
        // SAFETY: four doubles into a four-double array.
        unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), v) };
        let mut s = (lanes[0] + lanes[2]) + (lanes[1] + lanes[3]);
        for j in i..n {
            s += a[j] * bs[l][j];
        }
        out[l] += s;
    }
}

/// r = y - sum_j theta_j x_j in one sweep (AVX2 and FMA where the processor has them).
pub(crate) fn residual_into(y: &[f64], cols: &[&[f64]], theta: &[f64], r: &mut [f64]) {
    let n = r.len();
    assert!(y.len() == n && cols.iter().all(|c| c.len() == n) && theta.len() >= cols.len());
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the features are present; all slices have r's length (asserted).
        unsafe { residual_avx2(y, cols, theta, r) };
        return;
    }
    r.copy_from_slice(y);
    for (x, t) in cols.iter().zip(theta) {
        for (ri, xi) in r.iter_mut().zip(x.iter()) {
            *ri -= t * xi;
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn residual_avx2(y: &[f64], cols: &[&[f64]], theta: &[f64], r: &mut [f64]) {
    // Eight columns at a time (a fixed count per instance keeps the column pointers and
    // coefficients in registers): the first group from y, the next ones from r so far. The
    // same operations in the same order as one sweep over all the columns.
    let pr = r.as_mut_ptr();
    let mut src = y.as_ptr();
    if cols.is_empty() {
        r.copy_from_slice(y);
    }
    for (cs, ts) in cols.chunks(8).zip(theta.chunks(8)) {
        // SAFETY (all): the caller's guarantees (every slice of r's length), passed on; src
        // is y or r itself, read at each index before that index is written.
        unsafe {
            match cs.len() {
                1 => residual_fixed::<1>(src, cs, ts, pr, r.len()),
                2 => residual_fixed::<2>(src, cs, ts, pr, r.len()),
                3 => residual_fixed::<3>(src, cs, ts, pr, r.len()),
                4 => residual_fixed::<4>(src, cs, ts, pr, r.len()),
                5 => residual_fixed::<5>(src, cs, ts, pr, r.len()),
                6 => residual_fixed::<6>(src, cs, ts, pr, r.len()),
                7 => residual_fixed::<7>(src, cs, ts, pr, r.len()),
                _ => residual_fixed::<8>(src, cs, ts, pr, r.len()),
            }
        }
        src = pr;
    }
}

/// r = src - sum_l theta_l x_l over n values for exactly P columns (src may be r itself).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn residual_fixed<const P: usize>(
    src: *const f64,
    cols: &[&[f64]],
    theta: &[f64],
    pr: *mut f64,
    n: usize,
) {
    use std::arch::x86_64::*;
    let ptrs: [*const f64; P] = std::array::from_fn(|l| cols[l].as_ptr());
    let th: [__m256d; P] = std::array::from_fn(|l| _mm256_set1_pd(theta[l]));
    let mut i = 0;
    while i + 4 <= n {
        // SAFETY: i + 3 < n = the length behind every pointer (the caller's bound).
        unsafe {
            let mut v = _mm256_loadu_pd(src.add(i));
            for l in 0..P {
                v = _mm256_fnmadd_pd(th[l], _mm256_loadu_pd(ptrs[l].add(i)), v);
            }
            _mm256_storeu_pd(pr.add(i), v);
        }
        i += 4;
    }
    for j in i..n {
        // SAFETY: j < n, as above.
        unsafe {
            let mut v = *src.add(j);
            for l in 0..P {
                v = (-theta[l]).mul_add(*ptrs[l].add(j), v);
            }
            *pr.add(j) = v;
        }
    }
}

/// out[l] = sum_{i < ms[l]} a[i] a[i + lags[l]] (a residual series against itself shifted),
/// four lags per sweep over `a` with AVX2 and FMA where the processor has them (detected at
/// run time): one load of a[i] serves the four products. An empty sum (ms[l] = 0) is 0.
pub(crate) fn lag_dots(a: &[f64], lags: &[usize], ms: &[usize], out: &mut [f64]) {
    for ((ls, mg), o) in lags.chunks(4).zip(ms.chunks(4)).zip(out.chunks_mut(4)) {
        #[cfg(target_arch = "x86_64")]
        if ls.len() == 4
            && mg.iter().all(|&m| m > 0)
            && std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
        {
            let m = *mg.iter().min().expect("four lags");
            let k = [ls[0], ls[1], ls[2], ls[3]];
            assert!(mg.iter().zip(ls).all(|(m, k)| m + k <= a.len()));
            // SAFETY: the features are present; m + k_l <= ms_l + k_l <= a.len() for every lag.
            let head = unsafe { lag4_avx2(a, k, m) };
            for l in 0..4 {
                o[l] = head[l] + dot(&a[m..mg[l]], &a[m + k[l]..mg[l] + k[l]]);
            }
            continue;
        }
        for l in 0..ls.len() {
            o[l] = if mg[l] == 0 {
                0.0
            } else {
                dot(&a[..mg[l]], &a[ls[l]..mg[l] + ls[l]])
            };
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn lag4_avx2(a: &[f64], k: [usize; 4], m: usize) -> [f64; 4] {
    use std::arch::x86_64::*;
    let p = a.as_ptr();
    let mut acc = [[_mm256_setzero_pd(); 4]; 2];
    let mut i = 0;
    while i + 8 <= m {
        // SAFETY: i + 7 + k_l < m + k_l <= a.len() (the caller's bound).
        unsafe {
            let x0 = _mm256_loadu_pd(p.add(i));
            let x1 = _mm256_loadu_pd(p.add(i + 4));
            for l in 0..4 {
                acc[0][l] = _mm256_fmadd_pd(x0, _mm256_loadu_pd(p.add(i + k[l])), acc[0][l]);
                acc[1][l] = _mm256_fmadd_pd(x1, _mm256_loadu_pd(p.add(i + 4 + k[l])), acc[1][l]);
            }
        }
        i += 8;
    }
    let mut out = [0.0; 4];
    for l in 0..4 {
        let v = _mm256_add_pd(acc[0][l], acc[1][l]);
        let mut lanes = [0.0f64; 4];
        // SAFETY: four doubles into a four-double array.
        unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), v) };
        out[l] = (lanes[0] + lanes[2]) + (lanes[1] + lanes[3]);
        for j in i..m {
            out[l] += a[j] * a[j + k[l]];
        }
    }
    out
}

/// a + b elementwise (an ordered reduction of per-chunk partial sums: the same result
/// whatever the number of threads).
pub(crate) fn add_vec(mut a: Vec<f64>, b: Vec<f64>) -> Vec<f64> {
    for (x, y) in a.iter_mut().zip(&b) {
        *x += y;
    }
    a
}

/// Dot product in parallel chunks.
pub(crate) fn par_dot(a: &[f64], b: &[f64]) -> f64 {
    use rayon::prelude::*;
    let parts: Vec<f64> = a
        .par_chunks(CHUNK)
        .zip(b.par_chunks(CHUNK))
        .map(|(x, y)| dot(x, y))
        .collect();
    parts.iter().sum()
}

/// Sum of f(i) over 0..n in parallel chunks (each chunk summed in order).
pub(crate) fn par_sum(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    use rayon::prelude::*;
    let parts: Vec<f64> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| (c * CHUNK..((c + 1) * CHUNK).min(n)).map(&f).sum::<f64>())
        .collect();
    parts.iter().sum()
}

/// Scores of the unit blocks of `r`: out[k p + j] = sum over block k of x_j r, and their sums
/// added to `xtr` (the last block may be short). With AVX2 and FMA for 16-sample units where
/// the processor has them (detected at run time).
pub(crate) fn unit_scores(
    cols: &[&[f64]],
    r: &[f64],
    unit: usize,
    out: &mut [f64],
    xtr: &mut [f64],
) {
    let p = cols.len();
    let full = if unit == 16 { r.len() / 16 } else { 0 };
    #[cfg(target_arch = "x86_64")]
    if full > 0
        && std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("fma")
    {
        // SAFETY: the features the function is compiled for are present; every column and
        // `out` cover the blocks it reads and writes.
        unsafe { unit_scores_16_avx2(cols, r, full, out) };
    } else {
        unit_scores_plain(cols, &r[..16 * full], 16, &mut out[..full * p]);
    }
    #[cfg(not(target_arch = "x86_64"))]
    unit_scores_plain(cols, &r[..16 * full], 16, &mut out[..full * p]);
    // The rest (other units, or the short last block).
    let done = 16 * full;
    if done < r.len() {
        let tail: Vec<&[f64]> = cols.iter().map(|x| &x[done..r.len()]).collect();
        unit_scores_plain(&tail, &r[done..], unit, &mut out[full * p..]);
    }
    for u in out.chunks_exact(p.max(1)) {
        for (x, v) in xtr.iter_mut().zip(u) {
            *x += v;
        }
    }
}

fn unit_scores_plain(cols: &[&[f64]], r: &[f64], unit: usize, out: &mut [f64]) {
    let p = cols.len();
    for (k, rb) in r.chunks(unit).enumerate() {
        let o = k * unit;
        for (j, x) in cols.iter().enumerate() {
            out[k * p + j] = x[o..o + rb.len()].iter().zip(rb).map(|(u, v)| u * v).sum();
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn unit_scores_16_avx2(cols: &[&[f64]], r: &[f64], blocks: usize, out: &mut [f64]) {
    use std::arch::x86_64::*;
    let p = cols.len();
    assert!(r.len() >= 16 * blocks && out.len() >= p * blocks);
    assert!(cols.iter().all(|x| x.len() >= 16 * blocks));
    let rp = r.as_ptr();
    for k in 0..blocks {
        let o = 16 * k;
        // SAFETY (all loads and stores): o + 15 < 16 blocks <= the lengths asserted above.
        let rv = unsafe {
            [
                _mm256_loadu_pd(rp.add(o)),
                _mm256_loadu_pd(rp.add(o + 4)),
                _mm256_loadu_pd(rp.add(o + 8)),
                _mm256_loadu_pd(rp.add(o + 12)),
            ]
        };
        for (j, x) in cols.iter().enumerate() {
            let xp = x.as_ptr();
            let v = unsafe {
                let a = _mm256_mul_pd(_mm256_loadu_pd(xp.add(o)), rv[0]);
                let b = _mm256_mul_pd(_mm256_loadu_pd(xp.add(o + 4)), rv[1]);
                let a = _mm256_fmadd_pd(_mm256_loadu_pd(xp.add(o + 8)), rv[2], a);
                let b = _mm256_fmadd_pd(_mm256_loadu_pd(xp.add(o + 12)), rv[3], b);
                _mm256_add_pd(a, b)
            };
            let h = _mm_add_pd(_mm256_castpd256_pd128(v), _mm256_extractf128_pd(v, 1));
            let sum = _mm_cvtsd_f64(_mm_add_sd(h, _mm_unpackhi_pd(h, h)));
            out[k * p + j] = sum;
        }
    }
}

/// Batch-means middle matrix sum_b g_b g_b^T from the unit-block scores (`block` a multiple
/// of the unit): g_b sums the scores of the unit blocks in block b.
pub(crate) fn middle_from_scores(scores: &[f64], p: usize, per: usize) -> DMatrix<f64> {
    let mut m = DMatrix::<f64>::zeros(p, p);
    let mut g = vec![0.0; p];
    for blk in scores.chunks(per * p) {
        g.fill(0.0);
        for u in blk.chunks_exact(p) {
            for (gj, uj) in g.iter_mut().zip(u) {
                *gj += uj;
            }
        }
        for a in 0..p {
            for c in a..p {
                m[(a, c)] += g[a] * g[c];
            }
        }
    }
    for a in 0..p {
        for c in 0..a {
            m[(a, c)] = m[(c, a)];
        }
    }
    m
}

/// 2-norm condition number from a column-scaled Gram matrix.
pub(crate) fn scaled_condition(gs: &DMatrix<f64>) -> f64 {
    let ev = nalgebra::SymmetricEigen::new(gs.clone()).eigenvalues;
    let (lo, hi) = (ev.min().max(0.0), ev.max());
    if lo > 0.0 {
        (hi / lo).sqrt()
    } else {
        f64::INFINITY
    }
}

/// sum_i res[i] res[i + k] for each lag k, all lags in one pass over the residuals (parallel
/// chunks; each lag's shifted window streams beside the chunk).
pub(crate) fn lag_products(res: &[f64], lags: &[usize]) -> Vec<f64> {
    use rayon::prelude::*;
    let n = res.len();
    if lags.is_empty() {
        return Vec::new();
    }
    (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let start = c * CHUNK;
            let ms: Vec<usize> = lags
                .iter()
                .map(|&k| {
                    ((c + 1) * CHUNK)
                        .min(n.saturating_sub(k))
                        .saturating_sub(start)
                })
                .collect();
            let mut out = vec![0.0; lags.len()];
            lag_dots(&res[start..], lags, &ms, &mut out);
            out
        })
        .collect::<Vec<Vec<f64>>>()
        .into_iter()
        .fold(vec![0.0; lags.len()], add_vec)
}

/// 2-norm condition number of X after scaling its columns to unit length.
pub fn condition_number<C: AsRef<[f64]>>(cols: &[C]) -> f64 {
    let cols: Vec<&[f64]> = cols.iter().map(|c| c.as_ref()).collect();
    let p = cols.len();
    let norms: Vec<f64> = cols
        .iter()
        .map(|c| {
            c.iter()
                .map(|v| v * v)
                .sum::<f64>()
                .sqrt()
                .max(f64::MIN_POSITIVE)
        })
        .collect();
    let mut g = DMatrix::<f64>::zeros(p, p);
    for a in 0..p {
        for b in a..p {
            let s: f64 = cols[a].iter().zip(cols[b]).map(|(u, v)| u * v).sum::<f64>()
                / (norms[a] * norms[b]);
            g[(a, b)] = s;
            g[(b, a)] = s;
        }
    }
    let ev = nalgebra::SymmetricEigen::new(g).eigenvalues;
    let (lo, hi) = (ev.min().max(0.0), ev.max());
    if lo > 0.0 {
        (hi / lo).sqrt()
    } else {
        f64::INFINITY
    }
}

/// The middle matrix of Klein & Morelli's coloured-residual covariance (eq. 5.87),
/// M = sum_i sum_j x_i w(i - j) R(i - j) x_j^T with the residual autocorrelation
/// R(k) = sum_i r_i r_(i+k) / n, over the lags |k| <= `max_lag` with Bartlett weights
/// w(k) = 1 - |k| / (max_lag + 1) (max_lag >= n - 1 and no taper: every lag, as SIDPAC's
/// `r_colores`; the taper keeps M positive semi-definite and the far lags' noise out). Each
/// column is convolved with w R by FFT (zero-padded to a power of two of at least 2n: no
/// wrap-around), then M_ab = sum_i x_ia z_ib: O(p n log n + p^2 n).
pub fn autocorrelation_middle<C: AsRef<[f64]>>(
    cols: &[C],
    res: &[f64],
    max_lag: usize,
    taper: bool,
) -> DMatrix<f64> {
    use realfft::RealFftPlanner;
    let n = res.len();
    let p = cols.len();
    if n == 0 || p == 0 {
        return DMatrix::zeros(p, p);
    }
    let len = (2 * n).next_power_of_two();
    let mut planner = RealFftPlanner::<f64>::new();
    let fwd = planner.plan_fft_forward(len);
    let inv = planner.plan_fft_inverse(len);
    let spectrum = |x: &[f64]| {
        let mut buf = vec![0.0; len];
        buf[..x.len()].copy_from_slice(x);
        let mut out = fwd.make_output_vec();
        fwd.process(&mut buf, &mut out)
            .expect("buffer lengths of the plan");
        out
    };
    let back = |mut spec: Vec<realfft::num_complex::Complex<f64>>| {
        let mut out = inv.make_output_vec();
        // The imaginary parts of the first and last bins of a real signal's spectrum are zero
        // up to rounding; realfft insists on exact zeros.
        spec[0].im = 0.0;
        if let Some(last) = spec.last_mut() {
            last.im = 0.0;
        }
        inv.process(&mut spec, &mut out)
            .expect("buffer lengths of the plan");
        out.iter_mut().for_each(|v| *v /= len as f64);
        out
    };
    // R(k) for k = 0..n-1 from |FFT(r)|^2.
    let power: Vec<_> = spectrum(res)
        .iter()
        .map(|c| realfft::num_complex::Complex::new(c.norm_sqr(), 0.0))
        .collect();
    let acf = back(power);
    let mut kernel = vec![0.0; len];
    kernel[0] = acf[0] / n as f64;
    let top = max_lag.min(n - 1);
    for k in 1..=top {
        let w = if taper {
            1.0 - k as f64 / (top + 1) as f64
        } else {
            1.0
        };
        let r = w * acf[k] / n as f64;
        kernel[k] = r;
        kernel[len - k] = r;
    }
    let h = spectrum(&kernel);
    let z: Vec<Vec<f64>> = cols
        .iter()
        .map(|x| {
            let s: Vec<_> = spectrum(x.as_ref())
                .iter()
                .zip(&h)
                .map(|(a, b)| a * b)
                .collect();
            back(s)[..n].to_vec()
        })
        .collect();
    let mut m = DMatrix::zeros(p, p);
    for a in 0..p {
        for b in a..p {
            let v = 0.5 * (dot(cols[a].as_ref(), &z[b]) + dot(cols[b].as_ref(), &z[a]));
            m[(a, b)] = v;
            m[(b, a)] = v;
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn residuals_match_a_plain_sweep_for_any_column_count() {
        // Counts below, at and above one group of eight, lengths with and without a tail.
        let mut seed = 11u64;
        let mut u = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for p in [0, 1, 5, 8, 9, 17] {
            for n in [3, 64, 1027] {
                let cols: Vec<Vec<f64>> = (0..p).map(|_| (0..n).map(|_| u()).collect()).collect();
                let y: Vec<f64> = (0..n).map(|_| u()).collect();
                let theta: Vec<f64> = (0..p).map(|_| 4.0 * u()).collect();
                let refs: Vec<&[f64]> = cols.iter().map(|c| c.as_slice()).collect();
                let mut r = vec![f64::NAN; n];
                residual_into(&y, &refs, &theta, &mut r);
                for i in 0..n {
                    let want = (0..p).fold(y[i], |v, l| v - theta[l] * cols[l][i]);
                    assert!((r[i] - want).abs() <= 1e-14, "p {p} n {n} i {i}");
                }
            }
        }
    }
}
