//! The first pass over the samples of one or several fits: each fit's Gram matrix
//! [X y]^T [X y], its columns being products of powers of shared base columns, evaluated a
//! sub-block at a time where they are used instead of stored.

use super::solve::Prior;
use crate::model::term::ipow;
use crate::numerics::lstsq::{add_vec, dots_add, CHUNK};
use nalgebra::DMatrix;
use rayon::prelude::*;
use std::cell::RefCell;

/// A regressor column: the product of powers of base columns (empty: the constant 1).
pub type Factors = Vec<(usize, u32)>;

/// One fit: `ys[y]` regressed on `cols`, with priors (`prior_scale`: the residual variance
/// that weights them, else that of the fit without priors).
#[derive(Debug, Clone)]
pub struct FitSpec {
    /// Index of the fitted series in `ys`.
    pub y: usize,
    /// The regressor columns.
    pub cols: Vec<Factors>,
    /// Priors on the parameters (indices into `cols`).
    pub priors: Vec<Prior>,
    /// The residual variance that weights the priors, if given.
    pub prior_scale: Option<f64>,
}

/// Rows per sub-block: the columns of one fit over a sub-block stay in L1.
pub(super) const SUB: usize = 512;

thread_local! {
    /// A thread's column and residual buffers, kept between chunks.
    pub(super) static BUF: RefCell<(Vec<f64>, Vec<f64>)> = const { RefCell::new((Vec::new(), Vec::new())) };
}

/// Writes the column `f` over rows a..a + out.len() into `out`.
pub(super) fn eval_col(f: &[(usize, u32)], bases: &[&[f64]], a: usize, out: &mut [f64]) {
    let m = out.len();
    match f {
        [] => out.fill(1.0),
        [(b, 1)] => out.copy_from_slice(&bases[*b][a..a + m]),
        _ => {
            out.fill(1.0);
            for &(b, p) in f {
                for (o, x) in out.iter_mut().zip(&bases[b][a..a + m]) {
                    *o *= ipow(*x, p);
                }
            }
        }
    }
}

/// The columns of `spec` over rows a..a + m: a base column itself where the column is one,
/// else built in `buf` (SUB rows per column).
pub(super) fn columns<'a>(
    spec: &FitSpec,
    bases: &[&'a [f64]],
    a: usize,
    m: usize,
    buf: &'a mut [f64],
) -> Vec<&'a [f64]> {
    let mut out = Vec::with_capacity(spec.cols.len());
    let mut rest = buf;
    for f in &spec.cols {
        if let [(b, 1)] = f.as_slice() {
            out.push(&bases[*b][a..a + m]);
        } else {
            let (mine, tail) = std::mem::take(&mut rest).split_at_mut(SUB);
            eval_col(f, bases, a, &mut mine[..m]);
            out.push(&mine[..m]);
            rest = tail;
        }
    }
    out
}

/// What the first pass gives one fit: the upper triangle of [X y]^T [X y] ((p + 1)^2, row
/// major) and the sums of y - y_0 and its square (for the total sum of squares).
pub(crate) struct Moments {
    pub(super) g: Vec<f64>,
    pub(super) dy: f64,
    pub(super) dy2: f64,
}

impl Moments {
    /// X^T X, X^T y and y^T y of a fit with p columns.
    pub(super) fn split(&self, p: usize) -> (DMatrix<f64>, Vec<f64>, f64) {
        let w = p + 1;
        let xtx = DMatrix::from_fn(p, p, |r, q| self.g[r.min(q) * w + r.max(q)]);
        let xty = (0..p).map(|r| self.g[r * w + p]).collect();
        (xtx, xty, self.g[p * w + p])
    }

    /// sum (y_i - mean y)^2 of n samples, from the sums of y - y_0 (well conditioned).
    pub(super) fn tss(&self, n: usize) -> f64 {
        (self.dy2 - self.dy * self.dy / n.max(1) as f64).max(0.0)
    }
}

/// The first pass on stored columns: X^T X, X^T y, y^T y and the total sum of squares of y
/// (what [`super::gram`] and the materialized fits use).
pub(crate) fn gram_of(cols: &[&[f64]], y: &[f64]) -> (DMatrix<f64>, Vec<f64>, f64, f64) {
    let spec = FitSpec {
        y: 0,
        cols: (0..cols.len()).map(|j| vec![(j, 1)]).collect(),
        priors: Vec::new(),
        prior_scale: None,
    };
    let n = y.len();
    let mo = first_pass(cols, &[y], &[&spec], n).pop().expect("one fit");
    let (xtx, xty, yty) = mo.split(cols.len());
    (xtx, xty, yty, mo.tss(n))
}

/// First pass: the moments of every fit, chunks in parallel, summed in chunk order (the same
/// result whatever the number of threads). Within a chunk the fits take turns on each
/// sub-block, so that the base columns are read from memory once for all of them.
pub(super) fn first_pass(
    bases: &[&[f64]],
    ys: &[&[f64]],
    specs: &[&FitSpec],
    n: usize,
) -> Vec<Moments> {
    let width = |spec: &FitSpec| spec.cols.len() + 1;
    let per_chunk = |c: usize| -> Vec<Vec<f64>> {
        let (s, e) = (c * CHUNK, ((c + 1) * CHUNK).min(n));
        // Per fit: the Gram triangle, then sum (y - y0), sum (y - y0)^2.
        let mut acc: Vec<Vec<f64>> = specs
            .iter()
            .map(|sp| vec![0.0; width(sp) * width(sp) + 2])
            .collect();
        BUF.with(|b| {
            let (buf, _) = &mut *b.borrow_mut();
            let most = specs.iter().map(|sp| sp.cols.len()).max().unwrap_or(0);
            buf.resize(most.max(1) * SUB, 0.0);
            let mut a = s;
            while a < e {
                let m = SUB.min(e - a);
                for (spec, acc) in specs.iter().zip(acc.iter_mut()) {
                    let w = width(spec);
                    let (y, y0) = (&ys[spec.y][a..a + m], ys[spec.y][0]);
                    let mut cols = columns(spec, bases, a, m, buf);
                    cols.push(y);
                    for r in 0..w {
                        for q0 in (r..w).step_by(8) {
                            let q1 = (q0 + 8).min(w);
                            dots_add(cols[r], &cols[q0..q1], &mut acc[r * w + q0..r * w + q1]);
                        }
                    }
                    let (mut d1, mut d2) = ([0.0; 4], [0.0; 4]);
                    let four = y.chunks_exact(4);
                    let tail = four.remainder();
                    for v in four {
                        for k in 0..4 {
                            let d = v[k] - y0;
                            d1[k] += d;
                            d2[k] += d * d;
                        }
                    }
                    for v in tail {
                        let d = v - y0;
                        d1[0] += d;
                        d2[0] += d * d;
                    }
                    acc[w * w] += (d1[0] + d1[1]) + (d1[2] + d1[3]);
                    acc[w * w + 1] += (d2[0] + d2[1]) + (d2[2] + d2[3]);
                }
                a += m;
            }
        });
        acc
    };
    let parts: Vec<Vec<Vec<f64>>> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(per_chunk)
        .collect();
    (0..specs.len())
        .map(|f| {
            let w = width(specs[f]);
            let acc = parts
                .iter()
                .map(|c| c[f].clone())
                .fold(vec![0.0; w * w + 2], add_vec);
            Moments {
                dy: acc[w * w],
                dy2: acc[w * w + 1],
                g: acc[..w * w].to_vec(),
            }
        })
        .collect()
}
