//! Dryden turbulence (MIL-F-8785C, low altitude) passed to the plant through [`Air`].
//!
//! Scale lengths at altitude h (ft in the standard, converted here): L_w = h,
//! L_u = L_v = h / (0.177 + 0.000823 h)^1.2; intensities sigma_w = 0.1 W20,
//! sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4, with W20 (wind at 20 ft) 15 kt for
//! light and 30 kt for moderate turbulence. Longitudinal gust: first-order filter; lateral and
//! vertical: the second-order Dryden forms (1 + sqrt(3) L s / V) / (1 + L s / V)^2. Gusts are
//! generated along the heading (u), to its right (v) and down (w) and rotated to NED.
//! [`Dryden`] leaves the rotational gusts (p_g, q_g, r_g) at zero (the linear gusts carry the
//! disturbance: what closed-loop missions fly); [`Gusts`] adds them (what test flights fly).

use super::Air;
use crate::numerics::rng::Rng;
use nalgebra::Vector3;
use serde::Deserialize;
use std::f64::consts::PI;

/// Turbulence intensity (MIL-F-8785C: the wind at 20 ft, 15 kt light, 30 kt moderate).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Turbulence {
    /// Still air: no gusts.
    #[default]
    None,
    /// Light turbulence: W20 = 15 kt (7.7 m/s).
    Light,
    /// Moderate turbulence: W20 = 30 kt (15.4 m/s).
    Moderate,
}

const FT: f64 = 0.3048;
const KT: f64 = 0.514444;

/// Dryden linear gusts (u_g, v_g, w_g) of MIL-F-8785C at one altitude: the intensities and
/// scale lengths, the shaping-filter states and the noise generator (seeded, reproducible).
#[derive(Debug, Clone)]
pub struct Dryden {
    sigma: [f64; 3],
    length: [f64; 3],
    /// Filter states: u (1), v (2), w (2).
    xu: f64,
    xv: [f64; 2],
    xw: [f64; 2],
    rng: Rng,
    prev: Vector3<f64>,
}

impl Dryden {
    /// Turbulence at altitude `altitude` (m); `None` for no turbulence.
    pub fn new(level: Turbulence, altitude: f64, seed: u64) -> Option<Dryden> {
        let w20 = match level {
            Turbulence::None => return None,
            Turbulence::Light => 15.0 * KT,
            Turbulence::Moderate => 30.0 * KT,
        };
        let h = (altitude / FT).clamp(10.0, 1000.0);
        let k = 0.177 + 0.000823 * h;
        let lw = h * FT;
        let lu = h / k.powf(1.2) * FT;
        let sw = 0.1 * w20;
        let su = sw / k.powf(0.4);
        Some(Dryden {
            sigma: [su, su, sw],
            length: [lu, lu, lw],
            xu: 0.0,
            xv: [0.0; 2],
            xw: [0.0; 2],
            rng: Rng::new(seed ^ 0x7u64.rotate_left(40)),
            prev: Vector3::zeros(),
        })
    }

    /// Intensities (sigma_u, sigma_v, sigma_w) (m/s) and scale lengths (m).
    pub fn parameters(&self) -> ([f64; 3], [f64; 3]) {
        (self.sigma, self.length)
    }

    /// Advances the filters by `dt` at airspeed `v` and returns the gust air on heading `psi`
    /// over the steady wind `steady` (NED).
    pub fn step(&mut self, dt: f64, v: f64, psi: f64, steady: Vector3<f64>) -> Air {
        let v = v.max(1.0);
        // White noise of unit spectral density sampled at dt: variance 1/dt.
        let mut white = || self.rng.normal() / dt.sqrt();
        // u: H = sigma sqrt(2 L / V) / (1 + L s / V): variance K^2 / (2 T) = sigma^2.
        let (su, lu) = (self.sigma[0], self.length[0]);
        let tu = lu / v;
        let ku = su * (2.0 * lu / v).sqrt();
        self.xu += dt / tu * (ku * white() - self.xu);
        let second = |x: &mut [f64; 2], s: f64, l: f64, n: f64| -> f64 {
            let t = l / v;
            // Variance of K (1 + sqrt3 T s) / (1 + T s)^2 on unit white noise: K^2 / T.
            let k = s * (l / v).sqrt();
            // (1 + sqrt3 T s) / (1 + T s)^2 as two lags: x0' = (k n - x0)/T, x1' = (x0 - x1)/T;
            // output = x1 + sqrt3 T x1' .
            let x0 = x[0] + dt / t * (k * n - x[0]);
            let x1 = x[1] + dt / t * (x[0] - x[1]);
            x[0] = x0;
            x[1] = x1;
            x1 + 3f64.sqrt() * (x0 - x1)
        };
        let nv = white();
        let nw = white();
        let (sv, lv, sw, lw) = (self.sigma[1], self.length[1], self.sigma[2], self.length[2]);
        let gv = second(&mut self.xv, sv, lv, nv);
        let gw = second(&mut self.xw, sw, lw, nw);
        let (s, c) = psi.sin_cos();
        let gust = Vector3::new(self.xu * c - gv * s, self.xu * s + gv * c, gw);
        let wind = steady + gust;
        let dot = (gust - self.prev) / dt;
        self.prev = gust;
        Air {
            wind_ned: wind,
            wind_ned_dot: dot,
            gust_rates: Vector3::zeros(),
        }
    }
}

/// Linear and rotational gusts: the Dryden linear gusts ([`Dryden`]) plus the rotational
/// gusts of MIL-F-8785C in the forms JSBSim's Dryden model (`turb-type` 3, the one that made
/// flight_logs/avcaaf/turbulent.csv.gz) uses, after Roskam (what `mavid testflight` flies):
///
/// * p_g: first-order noise, sigma_p = 1.9 sigma_w / sqrt(L_w b), time constant
///   tau_p = sqrt(L_w b) / (2.6 V);
/// * q_g = -(s / V) / (1 + tau_q s) w_g, tau_q = 4 b / (pi V);
/// * r_g = +(s / V) / (1 + tau_r s) v_g, tau_r = 3 b / (pi V).
///
/// The signs make the aerodynamic rates (body rates minus these, as [`Air::gust_rates`] says)
/// those of the aircraft in the local air: a downward gust that grows toward the nose
/// (dw_g/dx > 0, met as dw_g/dt = V dw_g/dx) pitches the air nose-down relative to the wing,
/// i.e. adds to the aerodynamic q; a rightward gust that grows toward the nose subtracts from
/// the aerodynamic r. The gust components are taken along the heading, to its right and down,
/// as the Dryden model generates them.
#[derive(Debug, Clone)]
pub struct Gusts {
    dryden: Dryden,
    span: f64,
    sigma_w: f64,
    length_w: f64,
    /// p_g filter state.
    p: f64,
    /// Low-passed w_g and v_g (the q_g and r_g filters).
    wl: f64,
    vl: f64,
    rng: Rng,
}

impl Gusts {
    /// Turbulence of `level` at `altitude` (m) for a wing of span `span` (m); `None` for none.
    pub fn new(level: Turbulence, altitude: f64, span: f64, seed: u64) -> Option<Gusts> {
        let dryden = Dryden::new(level, altitude, seed)?;
        let (sigma, length) = dryden.parameters();
        Some(Gusts {
            dryden,
            span,
            sigma_w: sigma[2],
            length_w: length[2],
            p: 0.0,
            wl: 0.0,
            vl: 0.0,
            rng: Rng::new(seed ^ 0x0070_5EED_0000_0001),
        })
    }

    /// Dryden intensities (sigma_u, sigma_v, sigma_w) (m/s), scale lengths (m) and sigma_p
    /// (rad/s).
    pub fn parameters(&self) -> ([f64; 3], [f64; 3], f64) {
        let (s, l) = self.dryden.parameters();
        (s, l, self.sigma_p())
    }

    fn sigma_p(&self) -> f64 {
        1.9 * self.sigma_w / (self.length_w * self.span).sqrt()
    }

    /// Advances every filter by `dt` at airspeed `v` on heading `psi`; returns the air.
    pub fn step(&mut self, dt: f64, v: f64, psi: f64) -> Air {
        let v = v.max(1.0);
        let mut air = self.dryden.step(dt, v, psi, Vector3::zeros());
        let g = air.wind_ned;
        let (s, c) = psi.sin_cos();
        let vg = -g.x * s + g.y * c;
        let wg = g.z;
        // p_g: exact discretisation of the first-order filter (stationary variance sigma_p^2).
        let tau_p = (self.length_w * self.span).sqrt() / (2.6 * v);
        let a = (-dt / tau_p).exp();
        self.p = a * self.p + (1.0 - a * a).sqrt() * self.sigma_p() * self.rng.normal();
        // (s / V) / (1 + tau s) x = (x - x / (1 + tau s)) / (V tau).
        let tau_q = 4.0 * self.span / (PI * v);
        let tau_r = 3.0 * self.span / (PI * v);
        self.wl += (1.0 - (-dt / tau_q).exp()) * (wg - self.wl);
        self.vl += (1.0 - (-dt / tau_r).exp()) * (vg - self.vl);
        let q = -(wg - self.wl) / (v * tau_q);
        let r = (vg - self.vl) / (v * tau_r);
        air.gust_rates = Vector3::new(self.p, q, r);
        air
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn light_turbulence_has_the_dryden_intensities() {
        let mut d = Dryden::new(Turbulence::Light, 50.0, 3).unwrap();
        let (sig, _) = d.parameters();
        // 50 m = 164 ft: sigma_w = 0.1 * 15 kt = 0.772 m/s; sigma_u = sigma_w / 0.312^0.4.
        assert!((sig[2] - 0.7717).abs() < 1e-3);
        assert!((sig[0] - sig[2] / (0.177 + 0.000823 * 50.0 / 0.3048f64).powf(0.4)).abs() < 1e-9);
        let dt = 1e-3;
        let n = 400_000;
        let (mut su, mut sw) = (0.0, 0.0);
        for _ in 0..n {
            let a = d.step(dt, 13.0, 0.0, Vector3::zeros());
            su += a.wind_ned[0].powi(2);
            sw += a.wind_ned[2].powi(2);
        }
        let (ru, rw) = ((su / n as f64).sqrt(), (sw / n as f64).sqrt());
        // 400 s is ~50 correlation times of u: the sample rms within 25 %.
        assert!((ru / sig[0] - 1.0).abs() < 0.25, "{ru} vs {}", sig[0]);
        assert!((rw / sig[2] - 1.0).abs() < 0.25, "{rw} vs {}", sig[2]);
        assert!(Dryden::new(Turbulence::None, 50.0, 3).is_none());
    }

    #[test]
    fn roll_gust_has_its_intensity_and_none_is_none() {
        assert!(Gusts::new(Turbulence::None, 100.0, 0.6, 1).is_none());
        let mut g = Gusts::new(Turbulence::Light, 100.0, 0.6096, 4).unwrap();
        let (_, _, sp) = g.parameters();
        let n = 200_000;
        let (mut sp2, mut sq2) = (0.0, 0.0);
        for _ in 0..n {
            let a = g.step(1e-3, 13.0, 0.3);
            sp2 += a.gust_rates.x.powi(2);
            sq2 += a.gust_rates.y.powi(2);
        }
        let rp = (sp2 / n as f64).sqrt();
        assert!((rp / sp - 1.0).abs() < 0.1, "{rp} vs {sp}");
        assert!(sq2 > 0.0);
    }
}
