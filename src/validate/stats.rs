//! Agreement statistics of one channel: RMS error, Theil's inequality coefficient, R^2, fit %.

/// Theil's inequality coefficient U = sqrt(mean(e^2)) / (sqrt(mean(y^2)) + sqrt(mean(yhat^2)))
/// with e = y - yhat: 0 for a perfect match, 1 for no agreement at all (e.g. yhat = -y, or one
/// of the two identically zero). Both signals empty or zero give 0.
pub fn theil_u(measured: &[f64], simulated: &[f64]) -> f64 {
    let n = measured.len().min(simulated.len());
    if n == 0 {
        return 0.0;
    }
    let (mut se, mut sy, mut ss) = (0.0, 0.0, 0.0);
    for (y, s) in measured.iter().zip(simulated) {
        se += (y - s) * (y - s);
        sy += y * y;
        ss += s * s;
    }
    let nf = n as f64;
    let den = (sy / nf).sqrt() + (ss / nf).sqrt();
    if den > 0.0 {
        (se / nf).sqrt() / den
    } else {
        0.0
    }
}

/// Coefficient of determination 1 - sum(e^2) / sum((y - mean y)^2); 1 when y is constant and
/// matched exactly, negative infinity when y is constant and missed. Compares the first
/// min(len) samples of each.
pub fn r_squared(measured: &[f64], simulated: &[f64]) -> f64 {
    let (sse, sst) = sums(measured, simulated);
    if sst > 0.0 {
        1.0 - sse / sst
    } else if sse == 0.0 {
        1.0
    } else {
        f64::NEG_INFINITY
    }
}

/// Fit percentage 100 (1 - ||e|| / ||y - mean y||) (the "NRMSE fit" of system identification
/// toolboxes): 100 for a perfect match, 0 for a model no better than the mean, negative worse.
pub fn fit_percent(measured: &[f64], simulated: &[f64]) -> f64 {
    let (sse, sst) = sums(measured, simulated);
    if sst > 0.0 {
        100.0 * (1.0 - (sse / sst).sqrt())
    } else if sse == 0.0 {
        100.0
    } else {
        f64::NEG_INFINITY
    }
}

/// Root mean square of y - yhat over the first min(len) samples; 0 for empty signals.
pub fn rms_error(measured: &[f64], simulated: &[f64]) -> f64 {
    let n = measured.len().min(simulated.len());
    if n == 0 {
        return 0.0;
    }
    let (sse, _) = sums(measured, simulated);
    (sse / n as f64).sqrt()
}

/// (sum of squared errors, sum of squares of y about its mean).
fn sums(measured: &[f64], simulated: &[f64]) -> (f64, f64) {
    let n = measured.len().min(simulated.len());
    if n == 0 {
        return (0.0, 0.0);
    }
    let mean = measured[..n].iter().sum::<f64>() / n as f64;
    let mut sse = 0.0;
    let mut sst = 0.0;
    for (y, s) in measured.iter().zip(simulated) {
        sse += (y - s) * (y - s);
        sst += (y - mean) * (y - mean);
    }
    (sse, sst)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_statistics_of_textbook_cases() {
        let y = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(theil_u(&y, &y), 0.0);
        assert_eq!(r_squared(&y, &y), 1.0);
        assert_eq!(fit_percent(&y, &y), 100.0);
        assert_eq!(rms_error(&y, &y), 0.0);
        // The opposite signal: U = 1.
        let neg: Vec<f64> = y.iter().map(|v| -v).collect();
        assert!((theil_u(&y, &neg) - 1.0).abs() < 1e-15);
        // Against zero: U = 1; against the mean: R^2 = 0, fit 0 %.
        assert!((theil_u(&y, &[0.0; 4]) - 1.0).abs() < 1e-15);
        let mean = [2.5; 4];
        assert!(r_squared(&y, &mean).abs() < 1e-15);
        assert!(fit_percent(&y, &mean).abs() < 1e-12);
        // A constant offset of 0.5: RMS 0.5, R^2 = 1 - 4 * 0.25 / 5 = 0.8.
        let off: Vec<f64> = y.iter().map(|v| v + 0.5).collect();
        assert!((rms_error(&y, &off) - 0.5).abs() < 1e-15);
        assert!((r_squared(&y, &off) - 0.8).abs() < 1e-12);
        assert!((fit_percent(&y, &off) - 100.0 * (1.0 - 0.2f64.sqrt())).abs() < 1e-9);
    }
}
