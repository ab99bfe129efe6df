//! Where the disagreement concentrates: in which time windows, and under which flight
//! conditions.
//!
//! Both work on the normalised squared error of each sample, e_k^2 / s_k^2 summed over the
//! channels, with s_k the RMS of channel k about its log's mean: every channel weighs the same
//! whatever its units, and a sample's error is measured against how much the channel moves.

use super::sim::CondSignals;
use super::stats::theil_u;
use super::{ConditionFinding, Window, NCH};
use crate::ident::output_error::OUTPUTS;

/// The data the locators look at, all logs concatenated.
pub(super) struct Errors<'a> {
    /// Start index of each log, and the end.
    pub bounds: &'a [usize],
    pub t: &'a [f64],
    pub dt: &'a [f64],
    /// Measured and simulated about the log's measured mean, per channel.
    pub ym: &'a [Vec<f64>],
    pub ys: &'a [Vec<f64>],
    /// Normalised squared error per channel and sample.
    pub en: &'a [Vec<f64>],
    pub cond: &'a CondSignals,
}

impl Errors<'_> {
    fn total(&self, i: usize) -> f64 {
        (0..NCH).map(|k| self.en[k][i]).sum()
    }

    /// The channels that carry most of the normalised error over `idx`: the largest, in
    /// order, until 60 % of it is covered (at most three).
    fn dominant(&self, idx: impl Iterator<Item = usize> + Clone) -> Vec<String> {
        let mut c: Vec<(usize, f64)> = (0..NCH)
            .map(|k| (k, idx.clone().map(|i| self.en[k][i]).sum::<f64>()))
            .collect();
        let total: f64 = c.iter().map(|x| x.1).sum();
        c.sort_by(|a, b| b.1.total_cmp(&a.1));
        let mut out = Vec::new();
        let mut acc = 0.0;
        for (k, v) in c {
            if out.len() == 3 || (acc >= 0.6 * total && !out.is_empty()) || v <= 0.0 {
                break;
            }
            out.push(OUTPUTS[k].to_string());
            acc += v;
        }
        out
    }
}

/// A flight condition: a name, its definition in words, and where it holds.
pub(super) struct Condition {
    pub name: String,
    pub label: String,
    pub mask: Vec<bool>,
}

/// Nearest-rank quantile of the finite values.
fn quantile(x: &[f64], q: f64) -> f64 {
    let mut v: Vec<f64> = x.iter().copied().filter(|v| v.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let i = ((v.len() - 1) as f64 * q).round() as usize;
    v[i.min(v.len() - 1)]
}

fn angle(v: f64) -> String {
    format!("{v:.3} rad ({:.1} deg)", v.to_degrees())
}

/// Conditions over the concatenated logs. Thresholds come from the data: "high x" is
/// x > median + (p99 - median) / 2, "low x" is x < median - (median - p1) / 2, "large |x|" is
/// |x| > p99(|x|) / 2; an input is "active" where the surface is further than a quarter of
/// its p99 excursion from its 4 s centred running mean, and for 1 s after (the response).
pub(super) fn conditions(c: &CondSignals, bounds: &[usize], dt: &[f64]) -> Vec<Condition> {
    let mut out = Vec::new();
    let mut high_low = |name: &str, x: &[f64], min_span: f64, fmt: &dyn Fn(f64) -> String| {
        let med = quantile(x, 0.5);
        let hi = quantile(x, 0.99);
        let lo = quantile(x, 0.01);
        if hi - med > min_span {
            let th = med + 0.5 * (hi - med);
            out.push(Condition {
                name: format!("high {name}"),
                label: format!("{} > {}", short(name), fmt(th)),
                mask: x.iter().map(|v| *v > th).collect(),
            });
        }
        if med - lo > min_span {
            let th = med - 0.5 * (med - lo);
            out.push(Condition {
                name: format!("low {name}"),
                label: format!("{} < {}", short(name), fmt(th)),
                mask: x.iter().map(|v| *v < th).collect(),
            });
        }
    };
    high_low("throttle", &c.thr, 0.02, &|v| format!("{v:.2}"));
    high_low("alpha", &c.alpha, 0.2f64.to_radians(), &|v| angle(v));
    let mut large = |name: &str, sym: &str, x: &[f64], min: f64, unit: &str| {
        let a: Vec<f64> = x.iter().map(|v| v.abs()).collect();
        let th = 0.5 * quantile(&a, 0.99);
        if th > min {
            out.push(Condition {
                name: name.to_string(),
                label: if unit == "rad" {
                    format!("|{sym}| > {}", angle(th))
                } else {
                    format!("|{sym}| > {th:.3} {unit}")
                },
                mask: a.iter().map(|v| *v > th).collect(),
            });
        }
    };
    large("large |beta|", "beta", &c.beta, 0.2f64.to_radians(), "rad");
    large("high |p|", "p", &c.p, 0.02, "rad/s");
    for (name, sym, x) in [
        ("elevator inputs", "de_sym", &c.de_sym),
        ("aileron (de_asy) inputs", "de_asy", &c.de_asy),
        ("rudder inputs", "dr", &c.dr),
    ] {
        let mut dev = vec![0.0; x.len()];
        for (li, w) in bounds.windows(2).enumerate() {
            let (a, b) = (w[0], w[1]);
            let half = ((2.0 / dt[li]).round() as usize).max(1);
            let mut prefix = vec![0.0; b - a + 1];
            for i in a..b {
                prefix[i - a + 1] = prefix[i - a] + x[i];
            }
            for i in a..b {
                let lo = i.saturating_sub(half).max(a);
                let hi = (i + half + 1).min(b);
                let mean = (prefix[hi - a] - prefix[lo - a]) / (hi - lo) as f64;
                dev[i] = (x[i] - mean).abs();
            }
        }
        let th = 0.25 * quantile(&dev, 0.99);
        if th <= 2e-4 {
            continue;
        }
        let mut mask = vec![false; x.len()];
        for (li, w) in bounds.windows(2).enumerate() {
            let after = ((1.0 / dt[li]).round() as usize).max(1);
            let mut until = None;
            for i in w[0]..w[1] {
                if dev[i] > th {
                    until = Some(i + after);
                }
                mask[i] = until.is_some_and(|u| i <= u);
            }
        }
        out.push(Condition {
            name: name.to_string(),
            label: format!("|{sym} - its 4 s mean| > {}, and 1 s after", angle(th)),
            mask,
        });
    }
    out
}

fn short(name: &str) -> &str {
    match name {
        "throttle" => "thr",
        other => other,
    }
}

/// Ratio of the mean normalised squared error inside each condition to that outside, with
/// the findings in words, largest ratio first. Conditions holding for less than 1 s, or
/// leaving less than 1 s outside, are skipped.
pub(super) fn findings(e: &Errors, conds: &[Condition]) -> Vec<ConditionFinding> {
    let n = e.t.len();
    let dt_mean = e.dt.iter().sum::<f64>() / e.dt.len().max(1) as f64;
    let total_s = n as f64 * dt_mean;
    let mut out = Vec::new();
    for c in conds {
        let inside: Vec<usize> = (0..n).filter(|&i| c.mask[i]).collect();
        let n_in = inside.len();
        let n_out = n - n_in;
        if (n_in as f64) * dt_mean < 1.0 || (n_out as f64) * dt_mean < 1.0 {
            continue;
        }
        let s_in: f64 = inside.iter().map(|&i| e.total(i)).sum();
        let s_all: f64 = (0..n).map(|i| e.total(i)).sum();
        let m_in = s_in / n_in as f64;
        let m_out = (s_all - s_in) / n_out as f64;
        let ratio = if m_out > 0.0 {
            m_in / m_out
        } else if m_in > 0.0 {
            f64::INFINITY
        } else {
            1.0
        };
        let secs = n_in as f64 * dt_mean;
        let chans = e.dominant(inside.iter().copied());
        let what = format!("{} ({}; {secs:.1} s of {total_s:.1} s)", c.name, c.label);
        let text = if ratio >= 1.25 {
            format!(
                "error {} larger at {what}{}",
                times(ratio),
                if chans.is_empty() {
                    String::new()
                } else {
                    format!(", mostly in {}", chans.join(", "))
                }
            )
        } else if ratio <= 0.8 {
            format!("error {} smaller at {what}", times(1.0 / ratio))
        } else {
            format!("error about the same ({ratio:.2}x) at {what}")
        };
        out.push(ConditionFinding {
            condition: c.name.clone(),
            ratio,
            text,
            definition: c.label.clone(),
            seconds: secs,
            channels: chans,
        });
    }
    out.sort_by(|a, b| b.ratio.total_cmp(&a.ratio));
    out
}

fn times(r: f64) -> String {
    if r.is_finite() {
        format!("{r:.1}x")
    } else {
        "infinitely".into()
    }
}

/// Consecutive windows of `len` seconds in each log (the last one up to half a window longer
/// or shorter), worst
/// (largest share of the total normalised squared error) first.
pub(super) fn windows(e: &Errors, conds: &[Condition], len: f64) -> Vec<Window> {
    let total: f64 = (0..e.t.len()).map(|i| e.total(i)).sum();
    let mut out = Vec::new();
    for (li, w) in e.bounds.windows(2).enumerate() {
        let (a, b) = (w[0], w[1]);
        let per = ((len / e.dt[li]).round() as usize).max(1);
        let mut i0 = a;
        while i0 < b {
            // A last piece shorter than half a window joins the one before it.
            let i1 = if b - i0 < per + per / 2 { b } else { i0 + per };
            let share_sum: f64 = (i0..i1).map(|i| e.total(i)).sum();
            let theil = (0..NCH)
                .map(|k| theil_u(&e.ym[k][i0..i1], &e.ys[k][i0..i1]))
                .sum::<f64>()
                / NCH as f64;
            let conditions = conds
                .iter()
                .filter(|c| {
                    let k = (i0..i1).filter(|&i| c.mask[i]).count();
                    k as f64 >= 0.25 * (i1 - i0) as f64
                })
                .map(|c| c.name.clone())
                .collect();
            out.push(Window {
                log: li,
                start: e.t[i0],
                end: e.t[i1 - 1] + e.dt[li],
                theil,
                share: if total > 0.0 { share_sum / total } else { 0.0 },
                channels: e.dominant(i0..i1),
                conditions,
            });
            i0 = i1;
        }
    }
    out.sort_by(|a, b| b.share.total_cmp(&a.share));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 20 s at 10 Hz, one log; the error sits in q (channel 4) during 10-12 s, where the
    /// throttle is high.
    type Case = (Vec<f64>, Vec<Vec<f64>>, Vec<Vec<f64>>, CondSignals);

    fn case() -> Case {
        let n = 200;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.1).collect();
        let ym: Vec<Vec<f64>> = (0..NCH)
            .map(|k| t.iter().map(|x| (x + k as f64).sin()).collect())
            .collect();
        let mut ys = ym.clone();
        for v in &mut ys[4][100..120] {
            *v += 0.5;
        }
        let thr: Vec<f64> = t
            .iter()
            .map(|&x| if (10.0..12.0).contains(&x) { 0.8 } else { 0.3 })
            .collect();
        let z = vec![0.0; n];
        let cond = CondSignals {
            thr,
            alpha: t.iter().map(|x| 0.15 + 0.01 * (x * 0.1).sin()).collect(),
            beta: z.clone(),
            p: z.clone(),
            de_sym: z.clone(),
            de_asy: z.clone(),
            dr: z,
        };
        (t, ym, ys, cond)
    }

    #[test]
    fn windows_and_conditions_find_the_planted_error() {
        let (t, ym, ys, cond) = case();
        let en: Vec<Vec<f64>> = (0..NCH)
            .map(|k| {
                ym[k]
                    .iter()
                    .zip(&ys[k])
                    .map(|(a, b)| (a - b).powi(2))
                    .collect()
            })
            .collect();
        let bounds = [0, t.len()];
        let dt = [0.1];
        let e = Errors {
            bounds: &bounds,
            t: &t,
            dt: &dt,
            ym: &ym,
            ys: &ys,
            en: &en,
            cond: &cond,
        };
        let conds = conditions(&cond, &bounds, &dt);
        // No sideslip, roll rate or inputs: only throttle and alpha conditions exist.
        let names: Vec<&str> = conds.iter().map(|c| c.name.as_str()).collect();
        assert!(names.contains(&"high throttle"), "{names:?}");
        assert!(!names
            .iter()
            .any(|n| n.contains("inputs") || n.contains("beta")));
        let w = windows(&e, &conds, 2.0);
        assert_eq!(w.len(), 10);
        assert_eq!(
            (w[0].start, w[0].channels.clone()),
            (10.0, vec!["q".to_string()])
        );
        assert!((w[0].share - 1.0).abs() < 1e-12);
        assert!(w[0].conditions.contains(&"high throttle".to_string()));
        let f = findings(&e, &conds);
        assert_eq!(f[0].condition, "high throttle");
        assert!(f[0].ratio.is_infinite());
        assert!(f[0]
            .text
            .starts_with("error infinitely larger at high throttle (thr > 0.55"));
        assert_eq!(f[0].channels, vec!["q".to_string()]);
    }

    #[test]
    fn quantiles_by_nearest_rank() {
        let x: Vec<f64> = (0..101).map(f64::from).collect();
        assert_eq!(quantile(&x, 0.5), 50.0);
        assert_eq!(quantile(&x, 0.99), 99.0);
        assert!(quantile(&[], 0.5).is_nan());
    }
}
