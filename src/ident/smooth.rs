//! Smoothing and differentiation of measured signals.
//!
//! Two methods, both documented in Klein & Morelli, "Aircraft System Identification" (ch. 11):
//!
//! * **Global Fourier smoothing** (the default; Morelli 1995, "Estimating noise characteristics
//!   from flight test data using optimal Fourier smoothing"). The straight line through the end
//!   points is removed, so the odd periodic extension of the rest is continuous with a continuous
//!   first derivative; the remainder is expanded in a Fourier sine series (a DST-I, done with an
//!   FFT of the odd extension). White noise puts a flat floor under the sine coefficients: its
//!   level is estimated from the upper part of the spectrum (median of the squared coefficients),
//!   and each coefficient is scaled by a Wiener gain 1 - floor / P_k, where P_k is the mean power
//!   over a band around bin k that widens with frequency (+-max(4, k/8) bins); the gain is zero where the local power is below twice the floor and above the
//!   highest frequency whose power stands three times above it (the cutoff, chosen from the
//!   data and reported). The derivative is
//!   the term-by-term derivative of the filtered series plus the slope of the end-point line:
//!   there is no finite-difference lag and no attenuation below the cutoff.
//! * **Savitzky-Golay** local polynomial fits (order 2 or more over a window of 2h+1 samples,
//!   with the window shrunk at the ends): simple and local, but it attenuates content near and
//!   above its bandwidth, which is what biases roll-damping estimates with a naive smoother.

use realfft::{num_complex::Complex, RealFftPlanner, RealToComplex};
use std::cell::RefCell;
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

/// A smoothed signal with its time derivative.
#[derive(Debug, Clone)]
pub struct Smoothed {
    /// The smoothed samples (units of the signal).
    pub value: Vec<f64>,
    /// Time derivative (empty when it was not asked for: [`fourier_with`]).
    pub derivative: Vec<f64>,
    /// Cutoff frequency (Hz) the data chose (Fourier method); NaN for Savitzky-Golay.
    pub cutoff_hz: f64,
    /// Estimated white-noise standard deviation of the raw signal.
    pub noise_sigma: f64,
}

/// A thread's two transform inputs, spectrum and FFT scratch.
type Work = (Vec<f64>, Vec<f64>, Vec<Complex<f64>>, Vec<Complex<f64>>);

thread_local! {
    /// Work buffers of one thread, kept between calls (the transform input and spectrum).
    static WORK: RefCell<Work> =
        const { RefCell::new((Vec::new(), Vec::new(), Vec::new(), Vec::new())) };
    /// The sine series and its running power of [`fourier_with`], kept between calls.
    static SERIES: RefCell<(Vec<f64>, Vec<f64>)> = const { RefCell::new((Vec::new(), Vec::new())) };
}

/// A real FFT of even length n with the tables of the sine and cosine transforms built on it:
/// sin(pi j / n) and cos(pi j / n), j = 0..=n/2. Kept per length and shared between threads.
struct SinePlan {
    n: usize,
    fft: Arc<dyn RealToComplex<f64>>,
    sin: Vec<f64>,
    cos: Vec<f64>,
}

fn sine_plan(n: usize) -> Arc<SinePlan> {
    static PLANS: OnceLock<Mutex<HashMap<usize, Arc<SinePlan>>>> = OnceLock::new();
    let plans = PLANS.get_or_init(|| Mutex::new(HashMap::new()));
    if let Some(p) = plans.lock().unwrap_or_else(|e| e.into_inner()).get(&n) {
        return p.clone();
    }
    use rayon::prelude::*;
    let fft = RealFftPlanner::<f64>::new().plan_fft_forward(n);
    let (sin, cos): (Vec<f64>, Vec<f64>) = (0..=n / 2)
        .into_par_iter()
        .map(|j| (std::f64::consts::PI * j as f64 / n as f64).sin_cos())
        .unzip();
    let plan = Arc::new(SinePlan { n, fft, sin, cos });
    let mut plans = plans.lock().unwrap_or_else(|e| e.into_inner());
    // Only a few lengths are ever live (one per log length); forget the rest.
    if plans.len() >= 8 {
        plans.clear();
    }
    plans.entry(n).or_insert(plan).clone()
}

impl SinePlan {
    /// Real FFT of `y` (length n) into `spec` (n/2 + 1 bins); `y` is overwritten.
    fn rfft(&self, y: &mut [f64], spec: &mut [Complex<f64>], scratch: &mut Vec<Complex<f64>>) {
        scratch.resize(self.fft.get_scratch_len(), Complex::new(0.0, 0.0));
        self.fft
            .process_with_scratch(y, spec, scratch)
            .expect("buffers sized by the plan");
    }

    /// This thread's work buffers, sized for this length: transform inputs y and y2 (n
    /// each), spectrum (n/2 + 1 bins) and FFT scratch.
    fn with_work<R>(&self, f: impl FnOnce(&mut Work) -> R) -> R {
        let n = self.n;
        WORK.with(|w| {
            let work = &mut *w.borrow_mut();
            for y in [&mut work.0, &mut work.1] {
                y.resize(n, 0.0);
            }
            work.2.resize(n / 2 + 1, Complex::new(0.0, 0.0));
            f(work)
        })
    }

    /// The DST-I pre-processing of Numerical Recipes' sinft applied to the detrended record
    /// r_i = x_i - (x0 + rise i) (x continued past `n_rec` by point reflection about its last
    /// sample): y_j = sin(pi j/n) (r_j + r_{n-j}) + (r_j - r_{n-j}) / 2, j = 1..n-1,
    /// y_0 = 0, y_{n/2} = 2 r_{n/2}. Pairs j and n - j side by side; the few j whose partner
    /// lies in the continuation are done first, one by one.
    fn analysis_fold(&self, x: &[f64], n_rec: usize, x0: f64, rise: f64, y: &mut [f64]) {
        let (n, h) = (self.n, self.n / 2);
        let r = |i: usize| continued(x, n_rec, i) - (x0 + rise * i as f64);
        let (lo, hi) = y[..n].split_at_mut(h);
        lo[0] = 0.0;
        hi[0] = 2.0 * r(h);
        // Partners n - j > n_rec for j < n - n_rec.
        let j0 = (n - n_rec).clamp(1, h);
        for j in 1..j0 {
            let (u, v) = (r(j), r(n - j));
            let (sym, anti) = (self.sin[j] * (u + v), 0.5 * (u - v));
            lo[j] = sym + anti;
            hi[h - j] = sym - anti;
        }
        // j = j0..h-1 against n - j = n-j0 down to h+1, all inside the record; the trend of
        // j is x0 + rise j.
        let nf = n as f64;
        for (j, ((((l, rr), u), v), s)) in lo[j0..]
            .iter_mut()
            .zip(hi[1..=h - j0].iter_mut().rev())
            .zip(&x[j0..h])
            .zip(x[n - h + 1..=n - j0].iter().rev())
            .zip(&self.sin[j0..h])
            .enumerate()
        {
            let jf = (j + j0) as f64;
            let (u, v) = (u - (x0 + rise * jf), v - (x0 + rise * (nf - jf)));
            let (sym, anti) = (s * (u + v), 0.5 * (u - v));
            *l = sym + anti;
            *rr = sym - anti;
        }
    }

    /// The pre-processing of both syntheses from the sine series b (length >= n) in one pass,
    /// with the Wiener gain applied to b on the way (`gain`, a block of bins at a time, just
    /// before they are folded, so that the folding reads them from cache): into `yv` the sinft
    /// folding of b (value), into `yd`, when given, the cosft1 folding (zero end values) of
    /// f_j = w j b_j (derivative): yd_j = (f_j + f_{n-j}) / 2 - sin(pi j/n) (f_j - f_{n-j}),
    /// yd_{n/2} = f_{n/2}. Returns C_1 = sum_j f_j cos(pi j/n), which the derivative's odd
    /// outputs start from (0 without `yd`). Four j at a time against their four partners
    /// n - j (read backwards), four partial sums of C_1.
    fn synthesis_folds(
        &self,
        b: &mut [f64],
        gain: &Gain,
        w: f64,
        yv: &mut [f64],
        mut yd: Option<&mut [f64]>,
    ) -> f64 {
        let (n, h) = (self.n, self.n / 2);
        let nf = n as f64;
        gain.apply(b, h..h + 1);
        yv[0] = 0.0;
        yv[h] = 2.0 * b[h];
        if let Some(yd) = yd.as_deref_mut() {
            yd[0] = 0.0;
            yd[h] = w * h as f64 * b[h];
        }
        let mut acc = [0.0; 4];
        let mut jv = [1.0, 2.0, 3.0, 4.0];
        let one = |j: f64, u: f64, v: f64, s: f64, c: f64| {
            let (sym, anti) = (s * (u + v), 0.5 * (u - v));
            let (fu, fv) = (w * j * u, w * (nf - j) * v);
            let (dsym, danti) = (0.5 * (fu + fv), s * (fu - fv));
            (
                sym + anti,
                sym - anti,
                dsym - danti,
                dsym + danti,
                (fu - fv) * c,
            )
        };
        // Bins j0..j1 (a whole number of quads but for the last block) and their partners
        // n - j, gained just before they are folded.
        let quads = (h - 1) / 4;
        let mut j0 = 1;
        while j0 < h {
            let j1 = if j0 < 1 + 4 * quads {
                (j0 + 4 * GAIN_BLOCK_QUADS).min(1 + 4 * quads)
            } else {
                h
            };
            gain.apply(b, j0..j1);
            gain.apply(b, n + 1 - j1..n + 1 - j0);
            let (blo, bhi) = b[..n].split_at(h);
            let (vlo, vhi) = yv[..n].split_at_mut(h);
            match yd.as_deref_mut() {
                None => {
                    for j in j0..j1 {
                        let (u, v, s) = (blo[j], bhi[h - j], self.sin[j]);
                        let (sym, anti) = (s * (u + v), 0.5 * (u - v));
                        vlo[j] = sym + anti;
                        vhi[h - j] = sym - anti;
                    }
                }
                Some(yd) => {
                    let (dlo, dhi) = yd[..n].split_at_mut(h);
                    // Whole quads below 1 + 4 quads, single bins in the tail block.
                    if j1 <= 1 + 4 * quads {
                        for j in (j0..j1).step_by(4) {
                            // Partners of j..j+4 sit at hi indices h-j down to h-j-3.
                            let (bl, vl, dl) =
                                (&blo[j..j + 4], &mut vlo[j..j + 4], &mut dlo[j..j + 4]);
                            let m0 = h - j - 3;
                            let (bh, vh, dh) =
                                (&bhi[m0..m0 + 4], &mut vhi[m0..m0 + 4], &mut dhi[m0..m0 + 4]);
                            let (sn, cs) = (&self.sin[j..j + 4], &self.cos[j..j + 4]);
                            for l in 0..4 {
                                let (a, bb, c, d, e) = one(jv[l], bl[l], bh[3 - l], sn[l], cs[l]);
                                vl[l] = a;
                                vh[3 - l] = bb;
                                dl[l] = c;
                                dh[3 - l] = d;
                                acc[l] += e;
                                jv[l] += 4.0;
                            }
                        }
                    } else {
                        for j in j0..j1 {
                            let (a, bb, c, d, e) =
                                one(j as f64, blo[j], bhi[h - j], self.sin[j], self.cos[j]);
                            vlo[j] = a;
                            vhi[h - j] = bb;
                            dlo[j] = c;
                            dhi[h - j] = d;
                            acc[0] += e;
                        }
                    }
                }
            }
            j0 = j1;
        }
        if yd.is_none() {
            return 0.0;
        }
        (acc[0] + acc[1]) + (acc[2] + acc[3])
    }

    /// [`SinePlan::unfold`] of the sinft folding (a DST-I): even outputs -Im Y_k, odd ones the
    /// running sum of Re Y_k from Re Y_0 / 2, both ends 0 before the affine map.
    fn unfold_sine(&self, spec: &[Complex<f64>], affine: (f64, f64, f64), out: &mut Vec<f64>) {
        let odd0 = 0.5 * spec[0].re;
        self.unfold(spec, 0.0, odd0, 0.0, |c| -c.im, |c| c.re, affine, out);
    }

    /// Numerical Recipes' post-processing of the sinft/cosft1 folding, affine on the way out:
    /// out[2k] = c0 + c1 2k + g (even(Y_k)), out[2k+1] = c0 + c1 (2k+1) + g (odd_k),
    /// odd_k = odd_0 + sum_{1..=k} inc(Y_k), k = 0..n/2-1, and out[n] = c0 + c1 n + g (last)
    /// (`even` of Y_0 is given as `first_even`). The running sum advances four bins per step
    /// (one dependent addition per four bins; the partial sums within a step are formed apart).
    /// `out` is rebuilt in that order (n + 1 values), so it is never zero-filled first.
    #[allow(clippy::too_many_arguments)]
    fn unfold(
        &self,
        spec: &[Complex<f64>],
        first_even: f64,
        odd0: f64,
        last: f64,
        even: impl Fn(&Complex<f64>) -> f64,
        inc: impl Fn(&Complex<f64>) -> f64,
        (g, c0, c1): (f64, f64, f64),
        out: &mut Vec<f64>,
    ) {
        let (n, h) = (self.n, self.n / 2);
        out.clear();
        out.reserve_exact(n + 1);
        let at = |i: usize, v: f64| c0 + c1 * i as f64 + g * v;
        out.push(at(0, first_even));
        out.push(at(1, odd0));
        let mut odd = odd0;
        let bins = &spec[1..h];
        let mut k = 1;
        let mut o = [0.0; 8];
        for c in bins.chunks_exact(4) {
            let (i0, i1, i2, i3) = (inc(&c[0]), inc(&c[1]), inc(&c[2]), inc(&c[3]));
            let (s01, s23) = (i0 + i1, i2 + i3);
            let (o0, o1, o2, o3) = (odd + i0, odd + s01, odd + (s01 + i2), odd + (s01 + s23));
            let base = c0 + c1 * (2 * k) as f64;
            let e = [even(&c[0]), even(&c[1]), even(&c[2]), even(&c[3])];
            let od = [o0, o1, o2, o3];
            for l in 0..4 {
                o[2 * l] = base + c1 * (2 * l) as f64 + g * e[l];
                o[2 * l + 1] = base + c1 * (2 * l + 1) as f64 + g * od[l];
            }
            out.extend_from_slice(&o);
            odd = o3;
            k += 4;
        }
        for c in &bins[bins.len() / 4 * 4..] {
            out.push(at(2 * k, even(c)));
            odd += inc(c);
            out.push(at(2 * k + 1, odd));
            k += 1;
        }
        out.push(at(n, last));
        debug_assert_eq!(out.len(), n + 1);
    }
}

/// Sample i of the record x[0..=n_rec] continued past its end by point reflection about its
/// last sample: x[n_rec + j] = 2 x[n_rec] - x[n_rec - j] (value and slope continuous).
fn continued(x: &[f64], n_rec: usize, i: usize) -> f64 {
    if i <= n_rec {
        x[i]
    } else {
        2.0 * x[n_rec] - x[2 * n_rec - i]
    }
}

/// The `mid`-th smallest of the squares of `v` (what `select_nth_unstable` would put there),
/// in about one pass: the squares of an evenly spaced sample bracket the wanted rank, one
/// pass counts the values below the bracket and gathers those inside, and the selection runs
/// on those few (a full selection if the bracket missed).
fn select_square(v: &[f64], mid: usize) -> f64 {
    let m = v.len();
    let full = || {
        let mut sq: Vec<f64> = v.iter().map(|x| x * x).collect();
        *sq.select_nth_unstable_by(mid, f64::total_cmp).1
    };
    const S: usize = 4096;
    if m < 8 * S {
        return full();
    }
    let mut sample: Vec<f64> = (0..S).map(|i| v[i * m / S].powi(2)).collect();
    sample.sort_by(f64::total_cmp);
    // The sample rank of the wanted value has a spread of sqrt(S p (1 - p)) <= 32: six of
    // those either side.
    let at = mid * S / m;
    let (lo, hi) = (
        sample[at.saturating_sub(192)],
        sample[(at + 192).min(S - 1)],
    );
    let mut below = 0;
    let mut inside = Vec::with_capacity(m / 8);
    for x in v {
        let s = x * x;
        below += usize::from(s < lo);
        if s >= lo && s <= hi {
            inside.push(s);
        }
    }
    if mid < below || mid >= below + inside.len() {
        return full();
    }
    *inside.select_nth_unstable_by(mid - below, f64::total_cmp).1
}

/// Global Fourier smoothing and differentiation of `x` sampled every `dt` seconds.
pub fn fourier(x: &[f64], dt: f64) -> Smoothed {
    fourier_with(x, dt, true)
}

/// Global Fourier smoothing of `x`, with its derivative when `derivative` is set (else
/// `Smoothed::derivative` is empty).
///
/// Three real FFTs of length n (n intervals): the sine series of the detrended record (a
/// DST-I), the filtered series back to the samples (another DST-I) and its term-by-term
/// derivative (a DCT-I), each folded onto a real FFT of length n by the pre- and
/// post-processing of Numerical Recipes' `sinft`/`cosft1` (sec. 12.4), with cached tables of
/// sin and cos(pi j / n) in place of their trigonometric recurrences. The passes over memory
/// around the transforms are fused where they can be: the detrending with the analysis folding,
/// and the pre-processing of value and derivative in one pass over the filtered series.
pub fn fourier_with(x: &[f64], dt: f64, derivative: bool) -> Smoothed {
    let n1 = x.len();
    if n1 < 8 {
        return savitzky_golay(x, dt, 2, (n1.saturating_sub(1) / 2).max(1));
    }
    // Transform length: the record's n intervals, or the next even 7-smooth number of
    // intervals (the FFTs are several times faster for lengths of small primes). The extra
    // samples continue the record by point reflection about its last sample,
    // x[n + j] = 2 x[n] - x[n - j], which keeps value and slope continuous, so the sine series
    // converges as fast as before; the results are cut back to the record.
    let n_rec = n1 - 1;
    let n = smooth_length(n_rec);
    let plan = sine_plan(n);
    let t_end = n as f64 * dt; // intervals; DST-I of the n-1 interior points
    let (x0, xn) = (x[0], continued(x, n_rec, n));
    let slope = (xn - x0) / t_end;
    let rise = (xn - x0) / n as f64;
    // Sine series of the detrended interior r_i (zero at both ends):
    // r_i = sum_k b_k sin(pi k i / n), b_k = (2 / n) sum_i r_i sin(pi k i / n).
    let (mut b, mut prefix) = SERIES.with(|s| std::mem::take(&mut *s.borrow_mut()));
    // Every element of prefix is written below before it is read (b is rebuilt).
    prefix.resize(n + 1, 0.0);
    let scale = 2.0 / n as f64;
    let h = n / 2;
    plan.with_work(|(y, _, spec, scratch)| {
        plan.analysis_fold(x, n_rec, x0, rise, y);
        plan.rfft(y, spec, scratch);
        // b_k = (2/n) S_k (b_0 = b_n = 0: no constant in a sine series).
        plan.unfold_sine(spec, (scale, 0.0, 0.0), &mut b);
    });
    running_power(&b[..n], &mut prefix);
    // Noise floor: median power over the upper 40% of the band (robust to remaining signal).
    // Each noise coefficient is N(0, s^2): its power is s^2 chi-square(1), whose median is
    // 0.4549 s^2.
    let upper = &b[(n * 6 / 10).max(1)..n];
    let floor = if upper.is_empty() {
        0.0
    } else {
        select_square(upper, upper.len() / 2) / 0.4549
    };
    // Local mean power over a band that widens with frequency (+-max(4, k/8) bins): narrow where
    // the signal lives, wide enough at high frequency that noise alone never stands out.
    // Cutoff: just above the highest frequency whose local power stands clear of the floor.
    let cutoff_k = highest_above(n, &prefix, 3.0 * floor)
        .map_or(1, |k| k + 1)
        .min(n);
    // Wiener gain 1 - floor / P_k, P_k = (prefix[hi] - prefix[lo]) / (hi - lo) the local mean
    // power (one division per bin); bins at the noise level carry no signal worth keeping.
    // (applied to b a block at a time by the synthesis folding, which reads them next).
    let gain = Gain {
        prefix: &prefix,
        floor,
        n,
        cutoff: cutoff_k,
    };
    // Synthesis: value S_i = sum b_k sin(pi k i / n), derivative C_i = sum b_k (pi k / T)
    // cos(pi k i / n), plus the end-point line and its slope.
    let w = std::f64::consts::PI / t_end;
    // The outputs are built in order by the post-processing (no zero fill first).
    let (mut value, mut d) = (Vec::new(), Vec::new());
    plan.with_work(|(y, y2, spec, scratch)| {
        let first = plan.synthesis_folds(&mut b, &gain, w, y, derivative.then_some(&mut y2[..]));
        plan.rfft(y, spec, scratch);
        plan.unfold_sine(spec, (1.0, x0, rise), &mut value);
        if derivative {
            plan.rfft(y2, spec, scratch);
            let (first_even, last) = (spec[0].re, spec[h].re);
            let g = (1.0, slope, 0.0);
            plan.unfold(
                spec,
                first_even,
                first,
                last,
                |c| c.re,
                |c| -c.im,
                g,
                &mut d,
            );
        }
    });
    value[0] = x0;
    value[n] = xn;
    value.truncate(n1);
    d.truncate(n1);
    let derivative = d;
    SERIES.with(|s| *s.borrow_mut() = (b, prefix));
    // Noise sigma of the raw samples from the floor: var(b_k) = 2 sigma^2 / n.
    let noise_sigma = (floor * n as f64 / 2.0).sqrt();
    Smoothed {
        value,
        derivative,
        cutoff_hz: cutoff_k as f64 / (2.0 * t_end),
        noise_sigma,
    }
}

/// Running power: prefix[k + 1] = sum_{j <= k} b_j^2, prefix[0] = 0 (prefix holds b.len() + 1).
/// Four bins per step: their partial sums are formed apart and one dependent addition carries
/// the total on (a plain running sum waits an addition's latency per bin).
fn running_power(b: &[f64], prefix: &mut [f64]) {
    prefix[0] = 0.0;
    let mut power = 0.0;
    let quads = b.chunks_exact(4);
    let rest = quads.remainder();
    let (head, tail) = prefix[1..].split_at_mut(b.len() - rest.len());
    for (c, p) in quads.zip(head.chunks_exact_mut(4)) {
        let (s0, s1) = (c[0] * c[0], c[1] * c[1]);
        let (s2, s3) = (c[2] * c[2], c[3] * c[3]);
        let s01 = s0 + s1;
        p[0] = power + s0;
        p[1] = power + s01;
        p[2] = power + (s01 + s2);
        power += s01 + (s2 + s3);
        p[3] = power;
    }
    for (bk, p) in rest.iter().zip(tail) {
        power += bk * bk;
        *p = power;
    }
}

/// Quads of bins per block of [`SinePlan::synthesis_folds`]: 1024 bins and their 1024
/// partners, 16 KB of the series, gained and then folded while they are in L1.
const GAIN_BLOCK_QUADS: usize = 256;

/// The Wiener gain of [`fourier_with`]: the running power of the series, its floor and the
/// cutoff bin (the gain is zero from there on).
struct Gain<'a> {
    prefix: &'a [f64],
    floor: f64,
    n: usize,
    cutoff: usize,
}

impl Gain<'_> {
    /// The gain applied to b[k] for k in `ks` ([`apply_gain`] below the cutoff, 0 above).
    fn apply(&self, b: &mut [f64], ks: std::ops::Range<usize>) {
        let c = self.cutoff.clamp(ks.start, ks.end);
        apply_gain(b, ks.start..c, self.prefix, self.floor, self.n);
        b[c..ks.end].fill(0.0);
    }
}

/// The Wiener gain of [`fourier_with`] applied to b[k], k in `ks` (b[0] is left): per bin k the local
/// mean power over lo..hi = k -+ max(4, k/8) (lo >= 1, hi <= n), gain 1 - fw/sum where the sum
/// of the power exceeds 2 fw, fw = floor (hi - lo), else 0. From k = 32 on, the eight bins of
/// each k/8 share one band half-width, so their band edges are two runs of consecutive prefix
/// sums and the gains of the eight are computed side by side (the compiler vectorizes them):
/// the same operations bin by bin.
fn apply_gain(b: &mut [f64], ks: std::ops::Range<usize>, prefix: &[f64], floor: f64, n: usize) {
    let one = |k: usize, bk: &mut f64| {
        let half = (k / 8).max(4);
        let lo = k.saturating_sub(half).max(1);
        let hi = (k + half + 1).min(n);
        let (sum, fw) = (prefix[hi] - prefix[lo], floor * (hi - lo) as f64);
        *bk *= if sum > 2.0 * fw { 1.0 - fw / sum } else { 0.0 };
    };
    let m = ks.end;
    let mut k = ks.start.max(1);
    while k < m {
        let half = k / 8;
        if k.is_multiple_of(8) && half >= 4 && k + 8 <= m && k + 8 + half <= n {
            let fw = floor * (2 * half + 1) as f64;
            let lo = &prefix[k - half..k - half + 8];
            let hi = &prefix[k + half + 1..k + half + 9];
            for ((bk, h), l) in b[k..k + 8].iter_mut().zip(hi).zip(lo) {
                let sum = h - l;
                // Computed for every bin and selected (no branch around the division).
                let g = 1.0 - fw / sum;
                *bk *= if sum > 2.0 * fw { g } else { 0.0 };
            }
            k += 8;
        } else {
            one(k, &mut b[k]);
            k += 1;
        }
    }
}

/// The highest k in 1..n whose local mean power (prefix sums of the power, the band
/// +-max(4, k/8) bins of [`fourier_with`]) exceeds `level`. Scanned from the top in blocks of
/// 256 bins, skipping a block when a bound on its local powers is already below the level:
/// the band edges grow with k, so the block's widest sum runs from the first bin's lower edge
/// to the last bin's upper edge, and the band width is smallest at one of its ends. The same
/// answer as testing every bin.
fn highest_above(n: usize, prefix: &[f64], level: f64) -> Option<usize> {
    let edges = |k: usize| {
        let half = (k / 8).max(4);
        (k.saturating_sub(half).max(1), (k + half + 1).min(n))
    };
    let above = |k: usize| {
        let (lo, hi) = edges(k);
        prefix[hi] - prefix[lo] > level * (hi - lo) as f64
    };
    const B: usize = 256;
    let mut top = n.checked_sub(1)?;
    while top >= 1 {
        let bottom = top.saturating_sub(B - 1).max(1);
        let ((lo1, hi1), (lo2, hi2)) = (edges(bottom), edges(top));
        let width = (hi1 - lo1).min(hi2 - lo2);
        if prefix[hi2] - prefix[lo1] > level * width as f64 {
            if let Some(k) = (bottom..=top).rev().find(|&k| above(k)) {
                return Some(k);
            }
        }
        if bottom == 1 {
            break;
        }
        top = bottom - 1;
    }
    None
}

/// Builds (once per length, for all threads) the transform tables of a record of `n1`
/// samples, so that channels smoothed in parallel do not each build them.
pub fn prepare_length(n1: usize) {
    if n1 >= 8 {
        sine_plan(smooth_length(n1 - 1));
    }
}

/// The smallest even number of intervals >= n whose factors are all 2, 3, 5 or 7 (n itself
/// when it is; never more than a few percent above n).
pub fn smooth_length(n: usize) -> usize {
    let smooth = |mut m: usize| {
        for f in [2, 3, 5, 7] {
            while m.is_multiple_of(f) {
                m /= f;
            }
        }
        m == 1
    };
    (n.max(2)..)
        .find(|&m| m.is_multiple_of(2) && smooth(m))
        .unwrap_or(n)
}

/// Savitzky-Golay smoothing and first derivative: least-squares polynomial of `order` over
/// 2 `half` + 1 samples centred on each point (shifted windows at the ends).
pub fn savitzky_golay(x: &[f64], dt: f64, order: usize, half: usize) -> Smoothed {
    let n = x.len();
    let w = 2 * half + 1;
    let mut value = vec![0.0; n];
    let mut derivative = vec![0.0; n];
    if n == 0 {
        return Smoothed {
            value,
            derivative,
            cutoff_hz: f64::NAN,
            noise_sigma: f64::NAN,
        };
    }
    if n < w || n <= order {
        // Too short for the window: a straight line through the data.
        let tm = (n - 1) as f64 / 2.0;
        let xm = x.iter().sum::<f64>() / n as f64;
        let (mut sxy, mut sxx) = (0.0, 0.0);
        for (i, v) in x.iter().enumerate() {
            sxy += (i as f64 - tm) * (v - xm);
            sxx += (i as f64 - tm).powi(2);
        }
        let s = if sxx > 0.0 { sxy / sxx } else { 0.0 };
        for i in 0..n {
            value[i] = xm + s * (i as f64 - tm);
            derivative[i] = s / dt;
        }
        return Smoothed {
            value,
            derivative,
            cutoff_hz: f64::NAN,
            noise_sigma: f64::NAN,
        };
    }
    let order = order.min(w - 1);
    // Weights for evaluating the fitted polynomial and its slope at offset `at` in a window
    // whose samples sit at offsets -half..=half: rows of (J^T J)^-1 J^T.
    let weights = |at: f64| -> (Vec<f64>, Vec<f64>) {
        let p = order + 1;
        let offs: Vec<f64> = (0..w).map(|j| j as f64 - half as f64).collect();
        let mut ata = nalgebra::DMatrix::<f64>::zeros(p, p);
        for &o in &offs {
            for a in 0..p {
                for c in 0..p {
                    ata[(a, c)] += o.powi((a + c) as i32);
                }
            }
        }
        let inv = ata
            .try_inverse()
            .expect("Savitzky-Golay normal matrix is regular");
        let mut wv = vec![0.0; w];
        let mut wd = vec![0.0; w];
        for (j, &o) in offs.iter().enumerate() {
            for a in 0..p {
                for c in 0..p {
                    let coef = inv[(a, c)] * o.powi(c as i32);
                    wv[j] += at.powi(a as i32) * coef;
                    if a >= 1 {
                        wd[j] += a as f64 * at.powi(a as i32 - 1) * coef;
                    }
                }
            }
        }
        (wv, wd)
    };
    let (cv, cd) = weights(0.0);
    for i in half..n - half {
        let win = &x[i - half..=i + half];
        value[i] = win.iter().zip(&cv).map(|(a, b)| a * b).sum();
        derivative[i] = win.iter().zip(&cd).map(|(a, b)| a * b).sum::<f64>() / dt;
    }
    for e in 0..half {
        let (wv, wd) = weights(e as f64 - half as f64);
        let win = &x[0..w];
        value[e] = win.iter().zip(&wv).map(|(a, b)| a * b).sum();
        derivative[e] = win.iter().zip(&wd).map(|(a, b)| a * b).sum::<f64>() / dt;
        let (wv, wd) = weights(half as f64 - e as f64);
        let win = &x[n - w..n];
        let i = n - 1 - e;
        value[i] = win.iter().zip(&wv).map(|(a, b)| a * b).sum();
        derivative[i] = win.iter().zip(&wd).map(|(a, b)| a * b).sum::<f64>() / dt;
    }
    Smoothed {
        value,
        derivative,
        cutoff_hz: f64::NAN,
        noise_sigma: f64::NAN,
    }
}

#[cfg(test)]
/// The straightforward implementation (three complex FFTs of length 2n), kept to check the
/// fast one against.
pub(crate) fn fourier_reference(x: &[f64], dt: f64) -> Smoothed {
    let n1 = x.len();
    if n1 < 8 {
        return savitzky_golay(x, dt, 2, (n1.saturating_sub(1) / 2).max(1));
    }
    let n = n1 - 1; // intervals; DST-I of the n-1 interior points
    let t_end = n as f64 * dt;
    let (x0, xn) = (x[0], x[n]);
    let slope = (xn - x0) / t_end;
    // Odd extension of the detrended interior: y[0] = 0, y[i] = r[i], y[n] = 0, y[2n - i] = -r[i].
    let m = 2 * n;
    let mut buf: Vec<Complex<f64>> = vec![Complex::new(0.0, 0.0); m];
    for i in 1..n {
        let r = x[i] - (x0 + (xn - x0) * i as f64 / n as f64);
        buf[i] = Complex::new(r, 0.0);
        buf[m - i] = Complex::new(-r, 0.0);
    }
    use rustfft::{num_complex::Complex, FftPlanner};
    let mut planner = FftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(m);
    fft.process(&mut buf);
    // For an odd sequence the transform is -2i * sum r_i sin(pi k i / n): b_k = -Im(X_k) / n
    // gives r_i = sum_k b_k sin(pi k i / n), k = 1..n-1.
    let mut b: Vec<f64> = (0..n).map(|k| -buf[k].im / n as f64).collect();
    b[0] = 0.0;
    let power: Vec<f64> = b.iter().map(|v| v * v).collect();
    // Noise floor: median power over the upper 40% of the band (robust to remaining signal).
    let mut upper: Vec<f64> = power[(n * 6 / 10).max(1)..n].to_vec();
    upper.sort_by(f64::total_cmp);
    // Each noise coefficient is N(0, s^2): its power is s^2 chi-square(1), whose median is
    // 0.4549 s^2.
    let floor = if upper.is_empty() {
        0.0
    } else {
        upper[upper.len() / 2] / 0.4549
    };
    // Local mean power over a band that widens with frequency (+-max(4, k/8) bins): narrow where
    // the signal lives, wide enough at high frequency that noise alone never stands out.
    let mut prefix = vec![0.0; n + 1];
    for k in 0..n {
        prefix[k + 1] = prefix[k] + power[k];
    }
    let local = |k: usize| {
        let half = (k / 8).max(4);
        let lo = k.saturating_sub(half).max(1);
        let hi = (k + half + 1).min(n);
        (prefix[hi] - prefix[lo]) / (hi - lo) as f64
    };
    // Cutoff: just above the highest frequency whose local power stands clear of the floor.
    let cutoff_k = (1..n)
        .rev()
        .find(|&k| local(k) > 3.0 * floor)
        .map_or(1, |k| k + 1)
        .min(n);
    let mut gain = vec![0.0; n];
    for (k, g) in gain.iter_mut().enumerate().take(cutoff_k).skip(1) {
        let p = local(k);
        // Bins at the noise level carry no signal worth keeping.
        *g = if p > 2.0 * floor {
            1.0 - floor / p
        } else {
            0.0
        };
    }
    for k in 0..n {
        b[k] *= gain[k];
    }
    // Synthesis: value r_i = sum b_k sin(pi k i / n); derivative sum b_k (pi k / T) cos(pi k i / n).
    // Both through one complex FFT of length 2n: sum_k b_k e^{i pi k i / n}.
    let mut spec: Vec<Complex<f64>> = vec![Complex::new(0.0, 0.0); m];
    let mut dspec: Vec<Complex<f64>> = vec![Complex::new(0.0, 0.0); m];
    for k in 1..n {
        spec[k] = Complex::new(b[k], 0.0);
        dspec[k] = Complex::new(b[k] * std::f64::consts::PI * k as f64 / t_end, 0.0);
    }
    let ifft = planner.plan_fft_inverse(m);
    ifft.process(&mut spec);
    ifft.process(&mut dspec);
    let mut value = Vec::with_capacity(n1);
    let mut derivative = Vec::with_capacity(n1);
    for i in 0..n1 {
        let trend = x0 + (xn - x0) * i as f64 / n as f64;
        let (s, c) = if i < m {
            (spec[i].im, dspec[i].re)
        } else {
            (0.0, dspec[0].re)
        };
        value.push(trend + s);
        derivative.push(slope + c);
    }
    // Noise sigma of the raw samples from the floor: var(b_k) = 2 sigma^2 / n.
    let noise_sigma = (floor * n as f64 / 2.0).sqrt();
    Smoothed {
        value,
        derivative,
        cutoff_hz: cutoff_k as f64 / (2.0 * t_end),
        noise_sigma,
    }
}

/// Deterministic Gaussian noise for tests (Box-Muller on a 64-bit LCG).
#[cfg(test)]
pub(crate) fn tests_noise(n: usize, sigma: f64, seed: u64) -> Vec<f64> {
    tests::noise(n, sigma, seed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extension_to_a_smooth_length_changes_little() {
        // n = 999 (27 x 37) and 12345 (3 x 5 x 823): extended to 1000 and 12348 intervals.
        assert_eq!(smooth_length(999), 1000);
        assert_eq!(smooth_length(12345), 12348);
        assert_eq!(smooth_length(999_999), 1_000_000);
        for &n1 in &[1000, 12346] {
            let dt = 0.01;
            let sigma = 0.003;
            let e = noise(n1, sigma, 5);
            let f = |t: f64| 0.3 * (4.4 * t).sin() + 0.1 * (14.5 * t + 1.0).sin() + 0.01 * t;
            let df = |t: f64| 1.32 * (4.4 * t).cos() + 1.45 * (14.5 * t + 1.0).cos() + 0.01;
            let x: Vec<f64> = (0..n1).map(|i| f(i as f64 * dt) + e[i]).collect();
            let a = fourier(&x, dt);
            let b = fourier_reference(&x, dt);
            assert_eq!(a.value.len(), n1);
            let rms = |u: &[f64], v: &[f64]| {
                (u.iter().zip(v).map(|(p, q)| (p - q).powi(2)).sum::<f64>() / u.len() as f64).sqrt()
            };
            let truth: Vec<f64> = (0..n1).map(|i| f(i as f64 * dt)).collect();
            let dtruth: Vec<f64> = (0..n1).map(|i| df(i as f64 * dt)).collect();
            let (ea, eb) = (rms(&a.value, &truth), rms(&b.value, &truth));
            let (da, db) = (rms(&a.derivative, &dtruth), rms(&b.derivative, &dtruth));
            println!(
                "n1 {n1}: value error {ea:.2e} (reference {eb:.2e}), derivative error {da:.2e} (reference {db:.2e}), difference {:.2e}",
                rms(&a.value, &b.value)
            );
            // As good as the record's own transform: errors within 20% of each other and the
            // two smoothings far closer to each other than to the noise.
            assert!(ea < 1.2 * eb && da < 1.2 * db);
            assert!(rms(&a.value, &b.value) < 0.2 * sigma);
            assert!((a.noise_sigma - b.noise_sigma).abs() < 0.05 * sigma);
        }
    }

    #[test]
    fn fast_transform_matches_the_reference() {
        // Even and odd lengths, smooth and awkward transform sizes, with and without noise.
        // Lengths whose n = len - 1 is already 7-smooth: the same transform, to rounding.
        for &n1 in &[9, 11, 101, 1001, 4097, 9001, 12001] {
            assert_eq!(smooth_length(n1 - 1), n1 - 1);
            let dt = 0.01;
            let e = noise(n1, 0.01, n1 as u64);
            let x: Vec<f64> = (0..n1)
                .map(|i| {
                    let t = i as f64 * dt;
                    0.2 * (3.1 * t).sin() + 0.05 * (17.0 * t).cos() + 0.3 * t + e[i]
                })
                .collect();
            let a = fourier(&x, dt);
            let b = fourier_reference(&x, dt);
            let scale = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let (sv, sd) = (scale(&b.value), scale(&b.derivative));
            for i in 0..n1 {
                assert!(
                    (a.value[i] - b.value[i]).abs() < 1e-12 * sv,
                    "{n1} value {i}"
                );
                assert!(
                    (a.derivative[i] - b.derivative[i]).abs() < 1e-11 * sd,
                    "{n1} derivative {i}: {} vs {}",
                    a.derivative[i],
                    b.derivative[i]
                );
            }
            assert_eq!(a.cutoff_hz, b.cutoff_hz);
            assert!((a.noise_sigma - b.noise_sigma).abs() <= 1e-12 * b.noise_sigma);
            // The value-only path folds the same series the same way.
            assert_eq!(fourier_with(&x, dt, false).value, a.value, "{n1}");
        }
    }

    pub(crate) fn noise(n: usize, sigma: f64, seed: u64) -> Vec<f64> {
        let mut s = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let mut u = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| sigma * (-2.0 * u().ln()).sqrt() * (std::f64::consts::TAU * u()).cos())
            .collect()
    }

    fn rms(a: &[f64], b: &[f64]) -> f64 {
        (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
    }

    #[test]
    fn fourier_recovers_a_known_derivative_under_noise() {
        // A roll-rate-like signal: 0.3 sin(2 pi 0.7 t) + 0.1 sin(2 pi 2.3 t + 1) + a ramp.
        let dt = 0.01;
        let t: Vec<f64> = (0..9001).map(|i| i as f64 * dt).collect();
        let f = |t: f64| {
            0.3 * (std::f64::consts::TAU * 0.7 * t).sin()
                + 0.1 * (std::f64::consts::TAU * 2.3 * t + 1.0).sin()
                + 0.01 * t
        };
        let df = |t: f64| {
            0.3 * std::f64::consts::TAU * 0.7 * (std::f64::consts::TAU * 0.7 * t).cos()
                + 0.1 * std::f64::consts::TAU * 2.3 * (std::f64::consts::TAU * 2.3 * t + 1.0).cos()
                + 0.01
        };
        let truth: Vec<f64> = t.iter().map(|&t| f(t)).collect();
        let dtruth: Vec<f64> = t.iter().map(|&t| df(t)).collect();
        let e = noise(t.len(), 0.003, 7);
        let x: Vec<f64> = truth.iter().zip(&e).map(|(a, b)| a + b).collect();
        let s = fourier(&x, dt);
        let amp = 0.3 * std::f64::consts::TAU * 0.7;
        let err_v = rms(&s.value, &truth);
        let err_d = rms(&s.derivative, &dtruth);
        // Interior (the end points carry the series' Gibbs error).
        let k = 300;
        let err_di = rms(&s.derivative[k..9001 - k], &dtruth[k..9001 - k]);
        let sg = savitzky_golay(&x, dt, 2, 10);
        let err_sg = rms(&sg.derivative[k..9001 - k], &dtruth[k..9001 - k]);
        println!(
            "interior derivative rms: fourier {err_di:.2e}, savitzky-golay(2, 21) {err_sg:.2e}"
        );
        assert!(err_di < 0.01 * amp, "interior derivative rms {err_di}");
        println!("fourier: cutoff {:.2} Hz, noise {:.4}, value rms {err_v:.2e}, derivative rms {err_d:.2e}", s.cutoff_hz, s.noise_sigma);
        assert!(
            err_v < 0.3 * 0.003,
            "smoothing should remove most of the noise: {err_v}"
        );
        assert!(
            err_d < 0.02 * amp,
            "derivative rms error {err_d} vs amplitude {amp}"
        );
        assert!(
            (s.noise_sigma - 0.003).abs() < 0.0006,
            "noise estimate {}",
            s.noise_sigma
        );
        assert!(
            s.cutoff_hz > 2.3 && s.cutoff_hz < 20.0,
            "cutoff {}",
            s.cutoff_hz
        );
        // Noise-free input comes back unchanged.
        let s0 = fourier(&truth, dt);
        assert!(rms(&s0.derivative, &dtruth) < 1e-3 * amp);
    }

    #[test]
    fn running_power_is_the_running_sum_of_squares() {
        for m in [0, 1, 3, 4, 5, 1001] {
            let b = noise(m, 1.0, 3);
            let mut prefix = vec![f64::NAN; m + 1];
            running_power(&b, &mut prefix);
            let mut plain = 0.0;
            assert_eq!(prefix[0], 0.0);
            for k in 0..m {
                plain += b[k] * b[k];
                assert!((prefix[k + 1] - plain).abs() <= 1e-13 * plain, "{m} {k}");
            }
        }
    }

    #[test]
    fn blocked_gain_matches_the_bin_by_bin_one() {
        // Power prefix sums of a decaying spectrum with noise; every cutoff near the block
        // edges and the top of the band.
        let n = 5000;
        let e = noise(n, 1.0, 9);
        let mut prefix = vec![0.0; n + 1];
        for k in 1..n {
            let bk = e[k] * 1e-3 + (-(k as f64) / 400.0).exp();
            prefix[k + 1] = prefix[k] + bk * bk;
        }
        let floor = 1e-4;
        for cut in [1, 2, 31, 32, 33, 40, 41, 47, 48, 1000, 4990, 4999, 5000] {
            let b0: Vec<f64> = (0..cut).map(|k| 1.0 + k as f64).collect();
            let mut fast = b0.clone();
            apply_gain(&mut fast, 0..cut, &prefix, floor, n);
            let mut plain = b0.clone();
            for (k, bk) in plain.iter_mut().enumerate().skip(1) {
                let half = (k / 8).max(4);
                let lo = k.saturating_sub(half).max(1);
                let hi = (k + half + 1).min(n);
                let (sum, fw) = (prefix[hi] - prefix[lo], floor * (hi - lo) as f64);
                *bk *= if sum > 2.0 * fw { 1.0 - fw / sum } else { 0.0 };
            }
            assert_eq!(fast, plain, "cutoff {cut}");
            // In pieces, across the cutoff, as the synthesis folding applies it.
            let gain = Gain {
                prefix: &prefix,
                floor,
                n,
                cutoff: cut,
            };
            let mut pieces: Vec<f64> = (0..n).map(|k| 1.0 + k as f64).collect();
            let mut k = 0;
            for step in [1, 7, 8, 33, 1000].into_iter().cycle() {
                let e = (k + step).min(n);
                gain.apply(&mut pieces, k..e);
                k = e;
                if k == n {
                    break;
                }
            }
            assert_eq!(&pieces[..cut], &plain[..], "cutoff {cut}");
            assert!(pieces[cut..].iter().all(|&g| g == 0.0), "cutoff {cut}");
            // Both branches of the gain are taken in the long cutoffs.
            if cut >= 4990 {
                assert!(fast.contains(&0.0) && fast[1000] != 0.0);
            }
        }
    }

    #[test]
    fn sampled_selection_and_block_scan_match_the_plain_ones() {
        // Spectra of several shapes: noise, a decaying signal over noise, a few spikes.
        for (seed, m) in [(1u64, 50_000usize), (2, 200_001), (3, 40_000)] {
            let e = noise(m, 1.0, seed);
            let v: Vec<f64> = match seed {
                1 => e,
                2 => e
                    .iter()
                    .enumerate()
                    .map(|(k, x)| x * 1e-3 + 5.0 * (-(k as f64) / 3000.0).exp())
                    .collect(),
                _ => e
                    .iter()
                    .enumerate()
                    .map(|(k, x)| if k % 997 == 0 { 1e6 } else { *x })
                    .collect(),
            };
            for mid in [0, m / 3, m / 2, m - 1] {
                let mut sq: Vec<f64> = v.iter().map(|x| x * x).collect();
                let want = *sq.select_nth_unstable_by(mid, f64::total_cmp).1;
                assert_eq!(select_square(&v, mid), want, "seed {seed} rank {mid}");
            }
            let mut prefix = vec![0.0; m + 1];
            for k in 1..m {
                prefix[k + 1] = prefix[k] + v[k] * v[k];
            }
            let brute = |level: f64| {
                (1..m).rev().find(|&k| {
                    let half = (k / 8).max(4);
                    let lo = k.saturating_sub(half).max(1);
                    let hi = (k + half + 1).min(m);
                    prefix[hi] - prefix[lo] > level * (hi - lo) as f64
                })
            };
            for level in [0.0, 0.5, 1.0, 2.0, 3.0, 10.0, 1e3, 1e12] {
                assert_eq!(
                    highest_above(m, &prefix, level),
                    brute(level),
                    "{seed} {level}"
                );
            }
        }
    }

    #[test]
    fn savitzky_golay_is_exact_for_polynomials() {
        let dt = 0.02;
        let x: Vec<f64> = (0..50)
            .map(|i| {
                let t = i as f64 * dt;
                1.0 + 2.0 * t - 3.0 * t * t
            })
            .collect();
        let s = savitzky_golay(&x, dt, 2, 4);
        for (i, xi) in x.iter().enumerate() {
            let t = i as f64 * dt;
            assert!((s.value[i] - xi).abs() < 1e-10);
            assert!(
                (s.derivative[i] - (2.0 - 6.0 * t)).abs() < 1e-8,
                "{i}: {}",
                s.derivative[i]
            );
        }
    }
}
