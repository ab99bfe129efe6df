//! The AVCAAF waypoint autopilot (thesis 1.2.3, 6.3) as a swappable part.
//!
//! - Lateral SAS (Figure 1-4): the measured horizon roll through the filter Delta (first-order
//!   lag, time constant `roll_filter_tau`), PI on the roll error -> anti-symmetric elevator.
//! - Directional loop (Figure 1-6), outside the roll loop: roll command = K_psi times the error
//!   between the bearing to the waypoint and the GPS heading estimate, limited to +-`max_roll`.
//! - Longitudinal SAS (Figure 1-5): P on the pitch-percentage error -> symmetric elevator.
//! - Altitude loop (Figure 1-7): PI on the altimeter error gives the pitch-percentage command
//!   while the error is within `altitude_band`; outside it the switch selects a fixed climb or
//!   descent pitch-percentage command (trim -+ `climb_pitch_percentage`) and holds the
//!   integrator. The roll-to-elevator coupling K_phi_de adds K_phi_de |phi| of symmetric
//!   elevator in turns; the limiter keeps the pitch-percentage command in
//!   [`pitch_percentage_min`, `pitch_percentage_max`] so the horizon stays in view.
//! - RC mixing: each elevator servo gets 100% of the symmetric and 75% of the anti-symmetric
//!   command (left +, right -). The rudder stays at trim.
//! - Throttle (not in the thesis, whose autopilot moves only the elevators): trim plus
//!   `k_thr_h` times the altitude error; `k_thr_h = 0` is the thesis' autopilot.

use super::sensors::Measurements;
use crate::dynamics::Surfaces;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// RC-transmitter share of the anti-symmetric command.
pub const ASYMMETRIC_MIX: f64 = 0.75;

/// Autopilot gains (a TOML file; angles in rad). Signs are part of the gains: the design step
/// gives them for the model's control derivatives.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gains {
    /// Roll PI: anti-symmetric elevator command (rad) per rad of roll error, per rad s.
    pub k_phi: f64,
    /// Roll PI integral gain: anti-symmetric elevator command (rad) per rad s of integrated
    /// roll error.
    pub ki_phi: f64,
    /// Filter Delta on the measured roll (s).
    pub roll_filter_tau: f64,
    /// Heading loop: roll command (rad) per rad of heading error.
    pub k_psi: f64,
    /// Limit of the roll command, each side (rad).
    pub max_roll: f64,
    /// Symmetric elevator (rad) per unit of pitch-percentage error (command - measured).
    pub k_sigma: f64,
    /// Pitch-percentage command per metre of altitude error (below target positive), per m s.
    pub k_h: f64,
    /// Altitude PI integral gain: pitch-percentage command per m s of integrated altitude error.
    pub ki_h: f64,
    /// Altitude error beyond which the switch selects the fixed climb/descent command (m).
    pub altitude_band: f64,
    /// Pitch-percentage offset from trim used to climb or descend outside the band.
    pub climb_pitch_percentage: f64,
    /// Symmetric elevator per rad of |roll| (roll-to-elevator coupling).
    pub k_phi_de: f64,
    /// Lowest pitch-percentage command the limiter lets through (0..1).
    pub pitch_percentage_min: f64,
    /// Highest pitch-percentage command the limiter lets through (0..1, above the minimum).
    pub pitch_percentage_max: f64,
    /// Throttle per metre of altitude error (below target positive), about the trim throttle.
    /// Not in the thesis (its autopilot moves only the elevators; 0 is that autopilot): at the
    /// trim throttle the AVCAAF has almost no excess power (level flight needs 0.284 at
    /// 13 m/s, 0.274 at the minimum-power speed of 12.2 m/s), so altitude lost to a gust can
    /// only come back from the elevator by trading airspeed the aircraft does not have.
    #[serde(default)]
    pub k_thr_h: f64,
}

impl Gains {
    /// Reads a gains file (`format = "mavid-gains"`, a `[gains]` table, an optional
    /// `[design]` record that is ignored). Errors on another format, unknown or missing keys,
    /// non-finite gains, a non-positive `roll_filter_tau`, `max_roll` or `altitude_band`, or
    /// pitch-percentage limits outside 0 <= min < max <= 1.
    pub fn from_toml(text: &str) -> Result<Gains, String> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct File {
            format: String,
            gains: Gains,
            #[serde(default)]
            design: Option<toml::Value>,
        }
        let f: File = toml::from_str(text).map_err(|e| e.to_string())?;
        if f.format != "mavid-gains" {
            return Err(format!(
                "format is \"{}\", expected \"mavid-gains\"",
                f.format
            ));
        }
        let _ = f.design;
        let g = f.gains;
        let all = [
            g.k_phi,
            g.ki_phi,
            g.roll_filter_tau,
            g.k_psi,
            g.max_roll,
            g.k_sigma,
            g.k_h,
            g.ki_h,
            g.altitude_band,
            g.climb_pitch_percentage,
            g.k_phi_de,
            g.pitch_percentage_min,
            g.pitch_percentage_max,
            g.k_thr_h,
        ];
        if all.iter().any(|v| !v.is_finite()) {
            return Err("gains must be finite".into());
        }
        if g.roll_filter_tau <= 0.0 || g.max_roll <= 0.0 || g.altitude_band <= 0.0 {
            return Err("roll_filter_tau, max_roll and altitude_band must be positive".into());
        }
        if !(0.0..1.0).contains(&g.pitch_percentage_min)
            || g.pitch_percentage_max <= g.pitch_percentage_min
            || g.pitch_percentage_max > 1.0
        {
            return Err("need 0 <= pitch_percentage_min < pitch_percentage_max <= 1".into());
        }
        Ok(g)
    }
}

/// The reference the autopilot flies about: the trim it was started in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    /// Symmetric elevator at trim (rad).
    pub de_sym: f64,
    /// Anti-symmetric elevator command at trim, before the RC mixing (rad; the trim's de_asy
    /// divided by [`ASYMMETRIC_MIX`]).
    pub de_asy: f64,
    /// Rudder at trim (rad), held throughout.
    pub dr: f64,
    /// Throttle at trim (0..1).
    pub thr: f64,
    /// Pitch percentage at trim.
    pub pitch_percentage: f64,
}

/// Where the controller is asked to go.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// North position of the waypoint (m).
    pub north: f64,
    /// East position of the waypoint (m).
    pub east: f64,
    /// Altitude to hold (m, positive up).
    pub altitude: f64,
}

/// The controller part of the closed loop: servo commands from sensor measurements.
pub trait Controller {
    /// Servo commands from the measurements and the target (called at the controller rate,
    /// `dt` apart).
    fn update(&mut self, m: &Measurements, target: &Target, dt: f64) -> Surfaces;
}

/// The AVCAAF autopilot's state.
#[derive(Debug, Clone)]
pub struct Autopilot {
    /// The loop gains.
    pub gains: Gains,
    /// The trim the commands are offsets from.
    pub reference: Reference,
    roll_f: Option<f64>,
    i_phi: f64,
    i_h: f64,
}

impl Autopilot {
    /// The autopilot with `gains` about `reference`, integrators at zero and the roll filter
    /// starting at the first measurement.
    pub fn new(gains: Gains, reference: Reference) -> Autopilot {
        Autopilot {
            gains,
            reference,
            roll_f: None,
            i_phi: 0.0,
            i_h: 0.0,
        }
    }
}

/// Angle wrapped to (-pi, pi].
pub fn wrap_pi(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w <= -PI {
        w + 2.0 * PI
    } else {
        w
    }
}

/// Servo commands from symmetric and anti-symmetric commands through the RC mixing.
pub fn mix(de_sym: f64, de_asy: f64, dr: f64, thr: f64) -> Surfaces {
    Surfaces {
        de_l: de_sym + ASYMMETRIC_MIX * de_asy,
        de_r: de_sym - ASYMMETRIC_MIX * de_asy,
        dr,
        thr,
    }
}

impl Controller for Autopilot {
    fn update(&mut self, m: &Measurements, target: &Target, dt: f64) -> Surfaces {
        let g = &self.gains;
        let r = &self.reference;
        // Lateral: filter, heading loop, roll PI.
        let rf = match self.roll_f {
            None => m.roll,
            Some(p) => p + (m.roll - p) * (dt / g.roll_filter_tau).min(1.0),
        };
        self.roll_f = Some(rf);
        let bearing = (target.east - m.east).atan2(target.north - m.north);
        let phi_c = (g.k_psi * wrap_pi(bearing - m.heading)).clamp(-g.max_roll, g.max_roll);
        let e_phi = phi_c - rf;
        // Anti-windup: integrate only while the command is within the elevator authority.
        let asy_lim = 20f64.to_radians() / ASYMMETRIC_MIX;
        let asy_try = g.k_phi * e_phi + g.ki_phi * (self.i_phi + e_phi * dt);
        if asy_try.abs() < asy_lim {
            self.i_phi += e_phi * dt;
        }
        let de_asy = r.de_asy + g.k_phi * e_phi + g.ki_phi * self.i_phi;
        // Longitudinal: altitude switch, PI, limiter, pitch-percentage P, coupling.
        let e_h = target.altitude - m.altitude;
        let sigma_c = if e_h.abs() <= g.altitude_band {
            let next = self.i_h + e_h * dt;
            let s = r.pitch_percentage - (g.k_h * e_h + g.ki_h * next);
            if s > g.pitch_percentage_min && s < g.pitch_percentage_max {
                self.i_h = next;
            }
            r.pitch_percentage - (g.k_h * e_h + g.ki_h * self.i_h)
        } else {
            r.pitch_percentage - e_h.signum() * g.climb_pitch_percentage
        };
        let sigma_c = sigma_c.clamp(g.pitch_percentage_min, g.pitch_percentage_max);
        let de_sym = r.de_sym + g.k_sigma * (sigma_c - m.pitch_percentage) + g.k_phi_de * rf.abs();
        // Throttle: proportional on the altitude error (no integrator: the altitude PI above
        // removes the steady error), inside the motor's 0..1.
        let thr = (r.thr + g.k_thr_h * e_h).clamp(0.0, 1.0);
        mix(de_sym, de_asy, r.dr, thr)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rc_mixing_and_wrap() {
        let s = mix(-0.04, 0.1, 0.01, 0.3);
        assert!((s.de_l - (-0.04 + 0.075)).abs() < 1e-15);
        assert!((s.de_r - (-0.04 - 0.075)).abs() < 1e-15);
        // Seen by the aerodynamics: de_sym = 100%, de_asy = 75% of the commands.
        assert!((s.de_sym() + 0.04).abs() < 1e-15 && (s.de_asy() - 0.075).abs() < 1e-15);
        assert!((wrap_pi(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_pi(-PI) - PI).abs() < 1e-12);
    }
}
