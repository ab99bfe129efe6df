//! Air density: the U.S. Standard Atmosphere 1976 (default) or the thesis' Table 2-1 look-up.
//!
//! Table 2-1 agrees with the 1976 standard atmosphere to 4 significant digits at every entry
//! except 200 m, where it lists 1.2071 kg/m^3 against the standard's 1.2017: a transposition of
//! digits in the thesis. mavid keeps the table as printed, since it is what the thesis'
//! simulation used, and defaults to the standard atmosphere.

use crate::G0;

/// Sea-level values and the gas constant of the 1976 standard (NOAA-S/T 76-1562): sea-level
/// temperature (K).
pub const T0: f64 = 288.15;
/// Sea-level pressure (Pa), 1976 standard.
pub const P0: f64 = 101_325.0;
/// Specific gas constant of dry air (J/(kg K)), 1976 standard.
pub const R_AIR: f64 = 287.052_87;
/// Effective Earth radius for geopotential altitude (1976 standard), m.
pub const R_EARTH: f64 = 6_356_766.0;

/// The 1976 layers up to 47 km geopotential: base altitude (m), base temperature (K),
/// lapse rate (K/m), base pressure (Pa).
const LAYERS: [(f64, f64, f64, f64); 4] = [
    (0.0, 288.15, -0.0065, 101_325.0),
    (11_000.0, 216.65, 0.0, 22_632.06),
    (20_000.0, 216.65, 0.001, 5_474.889),
    (32_000.0, 228.65, 0.0028, 868.0187),
];

/// Range the standard model covers here (geometric altitude, m).
pub const STANDARD_RANGE: (f64, f64) = (-5_000.0, 47_000.0);

/// Thesis Table 2-1: altitude (m) and air density (kg/m^3), as printed (see the module docs).
pub const TABLE_2_1: [(f64, f64); 13] = [
    (-200.0, 1.2487),
    (-100.0, 1.2368),
    (0.0, 1.2250),
    (100.0, 1.2133),
    (200.0, 1.2071),
    (300.0, 1.1901),
    (400.0, 1.1786),
    (500.0, 1.1673),
    (600.0, 1.1560),
    (700.0, 1.1448),
    (800.0, 1.1337),
    (900.0, 1.1226),
    (1000.0, 1.1117),
];

/// Which density model the plant uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Atmosphere {
    /// U.S. Standard Atmosphere 1976.
    #[default]
    Standard1976,
    /// Thesis Table 2-1, linear interpolation, -200 m to 1000 m.
    Table2_1,
}

/// An altitude outside the range a density model covers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("altitude {altitude:.1} m is outside the {model} range {lo} m to {hi} m")]
pub struct OutOfRange {
    /// The geometric altitude asked for (m).
    pub altitude: f64,
    /// The model's name ([`Atmosphere::name`]).
    pub model: &'static str,
    /// Lowest altitude the model covers (m).
    pub lo: f64,
    /// Highest altitude the model covers (m).
    pub hi: f64,
}

impl Atmosphere {
    /// The model's name in messages and reports.
    pub fn name(self) -> &'static str {
        match self {
            Atmosphere::Standard1976 => "standard 1976 atmosphere",
            Atmosphere::Table2_1 => "thesis Table 2-1",
        }
    }

    /// Geometric altitudes (m) the model covers: -5 km to 47 km for the standard, -200 m to
    /// 1000 m for Table 2-1.
    pub fn range(self) -> (f64, f64) {
        match self {
            Atmosphere::Standard1976 => STANDARD_RANGE,
            Atmosphere::Table2_1 => (TABLE_2_1[0].0, TABLE_2_1[TABLE_2_1.len() - 1].0),
        }
    }

    /// Density (kg/m^3) at geometric altitude `h` (m), or an error outside the model's range.
    pub fn density_checked(self, h: f64) -> Result<f64, OutOfRange> {
        let (lo, hi) = self.range();
        if !(lo..=hi).contains(&h) {
            return Err(OutOfRange {
                altitude: h,
                model: self.name(),
                lo,
                hi,
            });
        }
        Ok(self.density(h))
    }

    /// Density (kg/m^3) at altitude `h` (m) without a range check: the end layers or table
    /// segments are extended. Callers check the range once per step ([`Self::density_checked`]).
    #[inline]
    pub fn density(self, h: f64) -> f64 {
        match self {
            Atmosphere::Standard1976 => standard_density(h),
            Atmosphere::Table2_1 => table_density(h),
        }
    }
}

/// Geopotential altitude (m) of geometric altitude `h` (1976 standard, eq. 18).
#[inline]
pub fn geopotential(h: f64) -> f64 {
    R_EARTH * h / (R_EARTH + h)
}

/// Temperature (K) and pressure (Pa) of the 1976 standard at geometric altitude `h` (m).
pub fn standard_tp(h: f64) -> (f64, f64) {
    let hp = geopotential(h);
    let mut layer = LAYERS[0];
    for l in LAYERS {
        if hp >= l.0 {
            layer = l;
        }
    }
    let (hb, tb, lapse, pb) = layer;
    let t = tb + lapse * (hp - hb);
    let p = if lapse == 0.0 {
        pb * (-G0 * (hp - hb) / (R_AIR * tb)).exp()
    } else {
        pb * (t / tb).powf(-G0 / (R_AIR * lapse))
    };
    (t, p)
}

/// Density (kg/m^3) of the 1976 standard: rho = p / (R T).
#[inline]
pub fn standard_density(h: f64) -> f64 {
    if geopotential(h) < 11_000.0 {
        // Troposphere fast path (the plant's hot loop): rho = rho0 (T/T0)^(g0/(R L) - 1).
        const RHO0: f64 = P0 / (R_AIR * T0);
        const EXP: f64 = G0 / (R_AIR * 0.0065) - 1.0;
        let t = T0 - 0.0065 * geopotential(h);
        return RHO0 * (t / T0).powf(EXP);
    }
    let (t, p) = standard_tp(h);
    p / (R_AIR * t)
}

/// Table 2-1 with linear interpolation (end segments extended).
pub fn table_density(h: f64) -> f64 {
    let tab = &TABLE_2_1;
    let i = tab
        .iter()
        .position(|&(a, _)| a > h)
        .unwrap_or(tab.len() - 1)
        .clamp(1, tab.len() - 1);
    let (h0, r0) = tab[i - 1];
    let (h1, r1) = tab[i];
    r0 + (r1 - r0) * (h - h0) / (h1 - h0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_atmosphere_known_values() {
        // 1976 standard tables (geometric altitude): 1.2250, 1.1117, 0.73643, 0.36480, 0.088910.
        assert!((standard_density(0.0) - 1.2250).abs() < 5e-5);
        assert!((standard_density(1000.0) - 1.1117).abs() < 5e-5);
        assert!((standard_density(5000.0) - 0.73643).abs() < 5e-5);
        assert!((standard_density(11_000.0) - 0.36480).abs() < 5e-5);
        assert!((standard_density(20_000.0) - 0.088_91).abs() < 5e-5);
        // JSBSim (other unit constants) logs 1.21329 at 100 m: agreement to 1e-5 relative.
        assert!((standard_density(100.0) - 1.21329).abs() < 1.5e-5);
    }

    #[test]
    fn table_2_1_matches_standard_except_at_200_m() {
        for (h, rho) in TABLE_2_1 {
            let std = (standard_density(h) * 1e4).round() / 1e4;
            if h == 200.0 {
                assert_eq!(rho, 1.2071);
                assert!((std - 1.2017).abs() < 1e-9, "standard at 200 m is {std}");
            } else {
                assert!(
                    (rho - std).abs() < 0.6e-4,
                    "{h} m: table {rho} vs standard {std}"
                );
            }
        }
    }

    #[test]
    fn table_interpolates_and_refuses_outside() {
        let a = Atmosphere::Table2_1;
        assert!((a.density_checked(50.0).unwrap() - (1.2250 + 1.2133) / 2.0).abs() < 1e-12);
        assert!((a.density_checked(-200.0).unwrap() - 1.2487).abs() < 1e-12);
        let e = a.density_checked(1000.5).unwrap_err();
        assert!(
            e.to_string().contains("outside the thesis Table 2-1 range"),
            "{e}"
        );
        assert!(a.density_checked(-250.0).is_err());
    }
}
