//! Aerodynamic model terms (conventions.md "Aerodynamic model"): a term is "1" or regressors
//! joined by '*', each with an optional integer power, e.g. "alpha^2", "alpha*de_sym".

use std::fmt;

/// The six aerodynamic coefficients, in the order mavid stores and prints them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Coef {
    /// Lift coefficient, stability axes (positive up, opposite body z at zero alpha).
    CL,
    /// Drag coefficient, stability axes (positive aft).
    CD,
    /// Side-force coefficient along body y (positive right).
    CY,
    /// Rolling-moment coefficient about body x (L = qbar S b Cl, positive right wing down).
    Cl,
    /// Pitching-moment coefficient about body y (M = qbar S c Cm, positive nose up).
    Cm,
    /// Yawing-moment coefficient about body z (N = qbar S b Cn, positive nose right).
    Cn,
}

impl Coef {
    /// The six coefficients in storage order.
    pub const ALL: [Coef; 6] = [Coef::CL, Coef::CD, Coef::CY, Coef::Cl, Coef::Cm, Coef::Cn];

    /// The name the aircraft file uses ("CL", "Cl", ...).
    pub fn name(self) -> &'static str {
        match self {
            Coef::CL => "CL",
            Coef::CD => "CD",
            Coef::CY => "CY",
            Coef::Cl => "Cl",
            Coef::Cm => "Cm",
            Coef::Cn => "Cn",
        }
    }

    /// Case-sensitive: "Cl" (rolling moment) and "CL" (lift) are different coefficients.
    pub fn parse(s: &str) -> Option<Coef> {
        Coef::ALL.into_iter().find(|c| c.name() == s)
    }

    /// Position in [`Coef::ALL`] (0 for CL to 5 for Cn), the index of six-element arrays.
    pub fn index(self) -> usize {
        self as usize
    }
}

impl fmt::Display for Coef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Regressors a term may use (conventions.md), in canonical order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Regressor {
    /// Angle of attack alpha = atan2(w, u) (rad).
    Alpha,
    /// Sideslip beta = asin(v / V) (rad).
    Beta,
    /// Non-dimensional roll rate p b / (2V).
    PHat,
    /// Non-dimensional pitch rate q c / (2V).
    QHat,
    /// Non-dimensional yaw rate r b / (2V).
    RHat,
    /// Non-dimensional rate of change of alpha, alpha_dot c / (2V).
    AlphaDotHat,
    /// Symmetric elevator (de_l + de_r) / 2 (rad, trailing edge down positive).
    DeSym,
    /// Asymmetric elevator (de_l - de_r) / 2 (rad), the elevons' aileron action.
    DeAsy,
    /// Rudder (rad, trailing edge left positive).
    Dr,
    /// Throttle, 0..1.
    Thr,
}

impl Regressor {
    /// The regressors in canonical order.
    pub const ALL: [Regressor; 10] = [
        Regressor::Alpha,
        Regressor::Beta,
        Regressor::PHat,
        Regressor::QHat,
        Regressor::RHat,
        Regressor::AlphaDotHat,
        Regressor::DeSym,
        Regressor::DeAsy,
        Regressor::Dr,
        Regressor::Thr,
    ];
    /// Number of regressors, the length of regressor-value arrays.
    pub const COUNT: usize = 10;

    /// The name terms and logs use ("alpha", "p_hat", "de_sym", ...).
    pub fn name(self) -> &'static str {
        match self {
            Regressor::Alpha => "alpha",
            Regressor::Beta => "beta",
            Regressor::PHat => "p_hat",
            Regressor::QHat => "q_hat",
            Regressor::RHat => "r_hat",
            Regressor::AlphaDotHat => "alpha_dot_hat",
            Regressor::DeSym => "de_sym",
            Regressor::DeAsy => "de_asy",
            Regressor::Dr => "dr",
            Regressor::Thr => "thr",
        }
    }

    /// The regressor of that exact name, if any.
    pub fn parse(s: &str) -> Option<Regressor> {
        Regressor::ALL.into_iter().find(|r| r.name() == s)
    }

    /// Position in [`Regressor::ALL`], the index of regressor-value arrays.
    pub fn index(self) -> usize {
        self as usize
    }
}

/// Highest power of a regressor in a term.
pub const MAX_POWER: u32 = 9;

/// A product of regressor powers in canonical form: factors sorted by regressor, each regressor
/// at most once, powers >= 1. The empty product is the constant term "1".
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct Monomial {
    factors: Vec<(Regressor, u32)>,
}

/// Why a term string could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TermError {
    /// The term string is empty or blank.
    #[error("empty term (write \"1\" for a constant)")]
    Empty,
    /// A factor between '*' is empty; holds the whole term.
    #[error("empty factor in \"{0}\" (two '*' in a row, or a leading/trailing '*')")]
    EmptyFactor(String),
    /// A factor names no regressor.
    #[error("unknown regressor \"{name}\" (known: {known})")]
    UnknownRegressor {
        /// The name found.
        name: String,
        /// The known names, comma-separated.
        known: String,
    },
    /// A power is not an integer from 1 to 9.
    #[error("bad power \"{power}\" on \"{name}\": powers are integers from 1 to 9")]
    BadPower {
        /// The regressor the power is on.
        name: String,
        /// The power text found.
        power: String,
    },
    /// "1" appears as a factor of a product.
    #[error("\"1\" may only stand alone as the constant term")]
    ConstantInProduct,
}

impl Monomial {
    /// The constant term "1" (the empty product).
    pub fn constant() -> Self {
        Monomial::default()
    }

    /// The product of (regressor, power) factors, canonicalised: repeated regressors have
    /// their powers added, power-0 factors are dropped.
    pub fn of(factors: &[(Regressor, u32)]) -> Self {
        let mut m = Monomial::default();
        for &(r, p) in factors {
            m.multiply(r, p);
        }
        m
    }

    fn multiply(&mut self, r: Regressor, p: u32) {
        if p == 0 {
            return;
        }
        match self.factors.binary_search_by_key(&r, |f| f.0) {
            Ok(i) => self.factors[i].1 += p,
            Err(i) => self.factors.insert(i, (r, p)),
        }
    }

    /// Parses a term string; "beta*alpha" and "alpha*alpha" are accepted and canonicalised
    /// to "alpha*beta" and "alpha^2".
    pub fn parse(s: &str) -> Result<Monomial, TermError> {
        let s = s.trim();
        if s.is_empty() {
            return Err(TermError::Empty);
        }
        if s == "1" {
            return Ok(Monomial::constant());
        }
        let mut m = Monomial::default();
        for raw in s.split('*') {
            let f = raw.trim();
            if f.is_empty() {
                return Err(TermError::EmptyFactor(s.to_string()));
            }
            if f == "1" {
                return Err(TermError::ConstantInProduct);
            }
            let (name, power) = match f.split_once('^') {
                Some((n, p)) => {
                    let n = n.trim();
                    let pw = p.trim();
                    let v: u32 = pw
                        .parse()
                        .ok()
                        .filter(|v| (1..=MAX_POWER).contains(v))
                        .ok_or_else(|| TermError::BadPower {
                            name: n.to_string(),
                            power: pw.to_string(),
                        })?;
                    (n, v)
                }
                None => (f, 1),
            };
            let r = Regressor::parse(name).ok_or_else(|| TermError::UnknownRegressor {
                name: name.to_string(),
                known: Regressor::ALL.map(|r| r.name()).join(", "),
            })?;
            m.multiply(r, power);
        }
        // Repeated factors add their powers: the sum obeys the same limit.
        if let Some(&(r, p)) = m.factors.iter().find(|f| f.1 > MAX_POWER) {
            return Err(TermError::BadPower {
                name: r.name().to_string(),
                power: format!("{p} (the factors of \"{s}\" combined)"),
            });
        }
        Ok(m)
    }

    /// The (regressor, power) factors, sorted by regressor, powers >= 1; empty for "1".
    pub fn factors(&self) -> &[(Regressor, u32)] {
        &self.factors
    }

    /// Whether this is the constant term "1".
    pub fn is_constant(&self) -> bool {
        self.factors.is_empty()
    }

    /// Total degree of the product.
    pub fn degree(&self) -> u32 {
        self.factors.iter().map(|f| f.1).sum()
    }

    /// Power of one regressor in this product (0 if absent).
    pub fn power_of(&self, r: Regressor) -> u32 {
        self.factors.iter().find(|f| f.0 == r).map_or(0, |f| f.1)
    }

    /// Value of the product for regressor values indexed by [`Regressor::index`].
    pub fn eval(&self, x: &[f64; Regressor::COUNT]) -> f64 {
        self.factors
            .iter()
            .fold(1.0, |acc, &(r, p)| acc * ipow(x[r.index()], p))
    }
}

/// x^p for small integer p, by multiplication (exact for p = 1, no libm call).
#[inline]
pub fn ipow(x: f64, p: u32) -> f64 {
    match p {
        0 => 1.0,
        1 => x,
        2 => x * x,
        3 => x * x * x,
        _ => x.powi(p as i32),
    }
}

impl fmt::Display for Monomial {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.factors.is_empty() {
            return f.write_str("1");
        }
        for (i, (r, p)) in self.factors.iter().enumerate() {
            if i > 0 {
                f.write_str("*")?;
            }
            f.write_str(r.name())?;
            if *p > 1 {
                write!(f, "^{p}")?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_canonicalises() {
        assert_eq!(Monomial::parse("1").unwrap().to_string(), "1");
        assert_eq!(Monomial::parse("alpha^2").unwrap().to_string(), "alpha^2");
        assert_eq!(
            Monomial::parse("de_sym * alpha").unwrap().to_string(),
            "alpha*de_sym"
        );
        assert_eq!(
            Monomial::parse("alpha*alpha").unwrap().to_string(),
            "alpha^2"
        );
        assert_eq!(Monomial::parse("alpha^2").unwrap().degree(), 2);
    }

    #[test]
    fn rejects_malformed_terms() {
        assert_eq!(Monomial::parse(""), Err(TermError::Empty));
        assert!(matches!(
            Monomial::parse("alpha**beta"),
            Err(TermError::EmptyFactor(_))
        ));
        assert!(matches!(
            Monomial::parse("alfa"),
            Err(TermError::UnknownRegressor { .. })
        ));
        assert!(matches!(
            Monomial::parse("alpha^x"),
            Err(TermError::BadPower { .. })
        ));
        assert!(matches!(
            Monomial::parse("alpha^0"),
            Err(TermError::BadPower { .. })
        ));
        assert_eq!(
            Monomial::parse("1*alpha"),
            Err(TermError::ConstantInProduct)
        );
    }

    #[test]
    fn evaluates_products() {
        let mut x = [0.0; Regressor::COUNT];
        x[Regressor::Alpha.index()] = 0.1;
        x[Regressor::DeSym.index()] = -0.5;
        let m = Monomial::parse("alpha^2*de_sym").unwrap();
        assert!((m.eval(&x) - (-0.005)).abs() < 1e-15);
        assert_eq!(Monomial::constant().eval(&x), 1.0);
    }
}
