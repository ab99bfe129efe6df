//! Number formatting shared by the printed tables of the command line and the report.

/// Formats a number with 6 significant digits.
pub fn g6(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let mag = v.abs().log10().floor() as i32;
    if !(-4..6).contains(&mag) {
        format!("{v:.5e}")
    } else {
        let dec = (5 - mag).max(0) as usize;
        format!("{v:.dec$}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn six_significant_digits() {
        assert_eq!(g6(13.0), "13.0000");
        assert_eq!(g6(0.161288), "0.161288");
        assert_eq!(g6(1.5e-7), "1.50000e-7");
        assert_eq!(g6(0.0), "0");
    }
}
