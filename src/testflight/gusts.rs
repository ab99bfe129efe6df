//! Turbulence for test flights: the project's Dryden linear gusts
//! ([`crate::closed_loop::turbulence::Dryden`], which leaves the rotational gusts at zero) plus
//! the rotational gusts of MIL-F-8785C in the forms JSBSim's Dryden model (`turb-type` 3, the
//! one that made flight_logs/avcaaf/turbulent.csv.gz) uses, after Roskam:
//!
//! * p_g: first-order noise, sigma_p = 1.9 sigma_w / sqrt(L_w b), time constant
//!   tau_p = sqrt(L_w b) / (2.6 V);
//! * q_g = -(s / V) / (1 + tau_q s) w_g, tau_q = 4 b / (pi V);
//! * r_g = +(s / V) / (1 + tau_r s) v_g, tau_r = 3 b / (pi V).
//!
//! The signs make the aerodynamic rates (body rates minus these, as [`Air::gust_rates`] says)
//! those of the aircraft in the local air: a downward gust that grows toward the nose
//! (dw_g/dx > 0, met as dw_g/dt = V dw_g/dx) pitches the air nose-down relative to the wing,
//! i.e. adds to the aerodynamic q; a rightward gust that grows toward the nose subtracts from
//! the aerodynamic r. The gust components are taken along the heading, to its right and down,
//! as the Dryden model generates them.

use crate::closed_loop::mission::Turbulence;
use crate::closed_loop::rng::Rng;
use crate::closed_loop::turbulence::Dryden;
use crate::dynamics::Air;
use nalgebra::Vector3;
use std::f64::consts::PI;

/// Linear and rotational gusts.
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
