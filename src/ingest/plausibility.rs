//! Plausibility of a flight log's values in the conventions.md units, as the aircraft file's
//! checks are for its values: an airspeed no MAV flies, angles that are degrees in a radian
//! column, throttle as a percentage, time in milliseconds — each an error naming the channel
//! and the rows — and isolated outliers, a warning. docs/robustness.md lists the thresholds.

use super::log::FlightLog;

/// Highest plausible airspeed (m/s); V must be above 0 and at most this.
pub const MAX_AIRSPEED: f64 = 100.0;
/// Largest plausible |alpha|, |beta| and control deflection (rad, 57 deg): beyond any MAV's
/// flight envelope and surface travel, and what a value in degrees exceeds at 1 deg and up.
pub const MAX_FLOW_ANGLE: f64 = 1.0;
/// Largest plausible |p|, |q|, |r| (rad/s, about 2000 deg/s: where MEMS gyros saturate).
pub const MAX_RATE: f64 = 35.0;
/// Slack on the attitude ranges (|phi| <= pi, |theta| <= pi/2) for rounding; psi is not
/// checked (an unwrapped heading grows without bound in circling flight).
const ANGLE_SLACK: f64 = 0.01;
/// Throttle outside [-THR_SLACK, 1 + THR_SLACK] is not the 0..1 fraction.
const THR_SLACK: f64 = 1e-6;
/// Longest plausible median sample interval (s): 1 s, and a log in milliseconds (10 for a
/// 100 Hz log) or microseconds exceeds it.
pub const MAX_SAMPLE_INTERVAL: f64 = 1.0;
/// A sample whose distance from the median of itself and its two neighbours exceeds this
/// many robust standard deviations of the sample-to-sample differences (1.4826 times their
/// median absolute value) is an isolated outlier.
pub const OUTLIER_Z: f64 = 10.0;
/// The robust scale is at least this fraction of the channel's 1-99 % range (piecewise
/// constant signals have MAD 0).
const OUTLIER_SCALE_FLOOR: f64 = 0.02;
/// At most this many line numbers are quoted in a finding.
const SHOWN_LINES: usize = 5;

/// What the checks found: errors (the log cannot be used as it is) and warnings.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Findings {
    /// Values no MAV log holds in these units, each naming its channel and rows.
    pub errors: Vec<String>,
    /// Isolated outliers, each naming its channel and rows.
    pub warnings: Vec<String>,
}

/// Checks `log`'s airspeed, angles, rates, controls, throttle and sample interval against the
/// thresholds above (NaN values, which are missing ones, are skipped), and looks for isolated
/// outliers in every channel.
pub fn check(log: &FlightLog) -> Findings {
    // The range checks and the outlier search over every channel at once.
    let (errors, warnings) = rayon::join(|| range_errors(log), || outlier_warnings(log));
    Findings { errors, warnings }
}

/// The range and sample-interval findings of [`check`].
fn range_errors(log: &FlightLog) -> Vec<String> {
    let file = log.table.path.display().to_string();
    let mut f = Findings::default();
    let mut range = |name: &str, ok: &dyn Fn(f64) -> bool, why: &str| {
        if let Some(v) = log.table.get(name) {
            let bad = lines_where(v, |x| !x.is_nan() && !ok(x));
            if !bad.is_empty() {
                f.errors
                    .push(format!("{file}: {name}: {} ({})", why, rows_text(&bad)));
            }
        }
    };
    range(
        "V",
        &|x| x > 0.0 && x <= MAX_AIRSPEED,
        &format!("airspeed outside 0 < V <= {MAX_AIRSPEED} m/s"),
    );
    let degrees = "looks like degrees in a radian column (conventions.md: angles in rad; name the column NAME_deg for degrees)";
    for name in ["alpha", "beta", "de_l", "de_r", "dr"] {
        range(
            name,
            &|x| x.abs() <= MAX_FLOW_ANGLE,
            &format!("|value| above {MAX_FLOW_ANGLE} rad {degrees}"),
        );
    }
    let pi = std::f64::consts::PI;
    range(
        "phi",
        &|x| x.abs() <= pi + ANGLE_SLACK,
        &format!("|phi| above pi {degrees}"),
    );
    range(
        "theta",
        &|x| x.abs() <= pi / 2.0 + ANGLE_SLACK,
        &format!("|theta| above pi/2 {degrees}"),
    );
    for name in ["p", "q", "r"] {
        range(
            name,
            &|x| x.abs() <= MAX_RATE,
            &format!("|rate| above {MAX_RATE} rad/s, looks like deg/s (conventions.md: rad/s)"),
        );
    }
    range(
        "thr",
        &|x| (-THR_SLACK..=1.0 + THR_SLACK).contains(&x),
        "throttle outside 0..1 (a percentage? conventions.md: a fraction)",
    );
    if let Some(msg) = interval_finding(log) {
        f.errors.push(format!("{file}: {msg}"));
    }
    f.errors
}

/// The isolated-outlier findings of [`check`], in column order.
fn outlier_warnings(log: &FlightLog) -> Vec<String> {
    use rayon::prelude::*;
    let file = log.table.path.display().to_string();
    let mut warnings = Vec::new();
    let names: Vec<&String> = log.table.names().iter().filter(|n| *n != "t").collect();
    let found: Vec<(&String, Vec<usize>)> = names
        .par_iter()
        .map(|name| (*name, outliers(log.table.get(name).unwrap_or_default())))
        .collect();
    for (name, out) in found.into_iter().filter(|(_, o)| !o.is_empty()) {
        warnings.push(format!(
            "{file}: {name}: {} isolated outlier(s) more than {OUTLIER_Z} robust sigmas from their neighbours ({})",
            out.len(),
            rows_text(&out)
        ));
    }
    warnings
}

/// The median sample interval's finding, when it is longer than [`MAX_SAMPLE_INTERVAL`].
fn interval_finding(log: &FlightLog) -> Option<String> {
    let t = log.t();
    if t.len() < 3 {
        return None;
    }
    let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let mid = d.len() / 2;
    let median = *d.select_nth_unstable_by(mid, f64::total_cmp).1;
    (median > MAX_SAMPLE_INTERVAL).then(|| {
        format!(
            "t: median sample interval {median} s, longer than {MAX_SAMPLE_INTERVAL} s: time looks like milliseconds or microseconds (conventions.md: seconds)"
        )
    })
}

/// Most samples the outlier scale and range are estimated on (evenly spaced through the
/// channel): the statistics of a million samples are those of a tenth of them.
const SCALE_SAMPLES: usize = 100_000;

/// Rows (0-based) of isolated outliers: samples far from the median of themselves and their
/// neighbours ([`OUTLIER_Z`]).
fn outliers(v: &[f64]) -> Vec<usize> {
    if v.len() < 5 {
        return Vec::new();
    }
    // The scale: the robust spread of the sample-to-sample differences (sqrt 2 sigma for
    // white noise; slopes of a smooth signal add to it), on evenly spaced samples.
    let stride = (v.len() / SCALE_SAMPLES).max(1);
    let mut diffs: Vec<f64> = (1..v.len())
        .step_by(stride)
        .map(|i| (v[i] - v[i - 1]).abs())
        .filter(|x| x.is_finite())
        .collect();
    let mut values: Vec<f64> = v
        .iter()
        .step_by(stride)
        .copied()
        .filter(|x| x.is_finite())
        .collect();
    if diffs.len() < 3 || values.len() < 3 {
        return Vec::new();
    }
    let mad = quantile(&mut diffs, 0.5);
    let spread = quantile(&mut values, 0.99) - quantile(&mut values, 0.01);
    let limit = OUTLIER_Z * (1.4826 * mad).max(OUTLIER_SCALE_FLOOR * spread);
    if limit.is_nan() || limit <= 0.0 {
        return Vec::new();
    }
    let med3 = |a: f64, b: f64, c: f64| a.max(b).min(a.min(b).max(c));
    v.windows(3)
        .enumerate()
        .filter(|(_, w)| (w[1] - med3(w[0], w[1], w[2])).abs() > limit)
        .map(|(i, _)| i + 1)
        .collect()
}

/// The `q` quantile of `v` (reordered in place).
fn quantile(v: &mut [f64], q: f64) -> f64 {
    let k = ((v.len() - 1) as f64 * q).round() as usize;
    *v.select_nth_unstable_by(k, f64::total_cmp).1
}

/// Rows (0-based) where `bad` holds.
fn lines_where(v: &[f64], bad: impl Fn(f64) -> bool) -> Vec<usize> {
    v.iter()
        .enumerate()
        .filter(|(_, x)| bad(**x))
        .map(|(i, _)| i)
        .collect()
}

/// "3 row(s), lines 2, 5, 9" (1-based file lines, the header line 1; at most
/// [`SHOWN_LINES`] quoted).
fn rows_text(rows: &[usize]) -> String {
    let shown: Vec<String> = rows
        .iter()
        .take(SHOWN_LINES)
        .map(|r| (r + 2).to_string())
        .collect();
    format!(
        "{} row(s), lines {}{}",
        rows.len(),
        shown.join(", "),
        if rows.len() > SHOWN_LINES {
            ", ..."
        } else {
            ""
        }
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_single_spike_is_an_outlier_and_a_step_or_a_sine_is_not() {
        let mut v: Vec<f64> = (0..2000).map(|i| (i as f64 * 0.02).sin()).collect();
        assert!(outliers(&v).is_empty());
        v[700] = 1e300;
        assert_eq!(outliers(&v), vec![700]);
        let step: Vec<f64> = (0..2000)
            .map(|i| if i < 1000 { 0.0 } else { 0.08 })
            .collect();
        assert!(outliers(&step).is_empty());
    }
}
