//! Number formatting shared by the printed tables of the command line, the report and the CSV
//! writers.

/// Formats a number with 6 significant digits (a negative zero, as a rounding leaves it, is
/// "0").
pub fn g6(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if !v.is_finite() {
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

/// Appends a number in the shortest text that reads back to the same f64, switching to
/// exponent form for very small or large magnitudes ("2.7892e-12" rather than 0.0000...).
pub fn push_num(line: &mut String, v: f64) {
    use std::fmt::Write as _;
    let a = v.abs();
    let _ = if v == 0.0 || (1e-4..1e15).contains(&a) || !v.is_finite() {
        write!(line, "{v}")
    } else {
        write!(line, "{v:e}")
    };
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
        // A damping ratio of -0 (a rounding of a neutral mode) prints as 0.
        assert_eq!(g6(-0.0), "0");
    }
}

/// Longest text of a file quoted whole in an error message (chars).
pub const EXCERPT_CHARS: usize = 60;

/// `text` as an error message quotes it: whole when at most [`EXCERPT_CHARS`] characters,
/// else its start and how long it was ("xxxx... (2000000 bytes)").
pub fn excerpt(text: &str) -> String {
    match text.char_indices().nth(EXCERPT_CHARS) {
        None => text.to_string(),
        Some((end, _)) => format!("{}... ({} bytes)", &text[..end], text.len()),
    }
}

#[cfg(test)]
mod excerpt_tests {
    #[test]
    fn a_long_field_is_cut_and_a_short_one_kept() {
        assert_eq!(super::excerpt("1.5e"), "1.5e");
        let long = "x".repeat(2_000_000);
        let e = super::excerpt(&long);
        assert!(e.len() < 100 && e.ends_with("(2000000 bytes)"), "{e}");
    }
}
