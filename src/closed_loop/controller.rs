//! The AVCAAF waypoint autopilot (thesis 1.2.3, 6.3) as a swappable part.
//!
//! - Lateral SAS (Figure 1-4): the measured horizon roll through the filter Delta (first-order
//!   lag, time constant `roll_filter_tau`), PI on the roll error -> anti-symmetric elevator,
//!   plus roll-rate damping (not in the thesis): `k_roll_rate` times the rate of the filtered
//!   roll, (roll - filtered) / `roll_filter_tau`, the filter's own derivative (the AVCAAF has
//!   no rate gyro); `k_roll_rate = 0` is the thesis' PI.
//! - Lateral guidance, outside the roll loop, one of two laws (`[guidance] law` of the mission,
//!   [`super::guidance`]): path following (the default), the L1 law on the leg between the
//!   waypoints converted to a bank command phi_c = atan(a / g); or the thesis' directional loop
//!   (Figure 1-6): roll command = K_psi times the error between the bearing to the waypoint and
//!   the GPS heading estimate. Either is limited to +-`max_roll`.
//! - Longitudinal SAS (Figure 1-5): P on the pitch-percentage error -> symmetric elevator.
//! - Altitude loop (Figure 1-7): PI on the altimeter error gives the pitch-percentage command
//!   while the error is within `altitude_band`; outside it the switch selects a fixed climb or
//!   descent pitch-percentage command (trim -+ `climb_pitch_percentage`) and holds the
//!   integrator. Inside the band the integrator does not wind further into the limiter's
//!   bounds but always unwinds out of them ([`integrates`]). The roll-to-elevator coupling K_phi_de adds K_phi_de |phi| of symmetric
//!   elevator in turns; the limiter keeps the pitch-percentage command in
//!   [`pitch_percentage_min`, `pitch_percentage_max`] so the horizon stays in view.
//! - RC mixing: each elevator servo gets 100% of the symmetric and 75% of the anti-symmetric
//!   command (left +, right -). The rudder stays at trim.
//! - Throttle (not in the thesis, whose autopilot moves only the elevators): trim plus
//!   `k_thr_h` times the altitude error plus `k_thr_phi` |phi| (the power a banked turn
//!   needs); `k_thr_h = k_thr_phi = 0` is the thesis' autopilot. A throttle command beyond
//!   0..1 is passed to the pitch-percentage command as the flight-path angle it stands for
//!   (`k_sigma_gamma / k_thr_gamma` per unit; none without climb feedforward gains).
//! - Energy (not in the thesis; `energy_weight = k_thr_hdot = 0` is the altitude-only loop):
//!   with the airspeed estimate of [`super::estimators::WindEstimator`] (GPS ground velocity
//!   less a wind estimated from it: the AVCAAF has no pitot), the throttle acts on the
//!   total-energy error e_h + w (V/g) e_V and the altitude PI on the balance e_h - w (V/g) e_V
//!   (TECS, Lambregts 1983), w = `energy_weight`, e_V the trim airspeed less the estimate (0
//!   until the wind is observable); the throttle adds `k_thr_hdot` per m/s of climb-rate error,
//!   the altitude reference's rate less the altimeter's climb rate
//!   ([`super::estimators::ClimbRate`]).
//! - Climbs (path following only): the altitude reference ramps along the leg; its climb
//!   gradient times the ground speed over the trim airspeed is a flight-path angle gamma that
//!   is fed forward, `k_sigma_gamma` gamma into the pitch-percentage command and
//!   `k_thr_gamma` gamma into the throttle (the trim differences of a climb, from the design),
//!   all of it on or behind the ramp, fading to none as the aircraft gets `altitude_band` ahead
//!   of it ([`feedforward_share`]). The altitude held follows the ramp at a limited rate
//!   ([`vertical_rates`], as TECS limits its height demand to the climb and sink rates the
//!   aircraft can keep): a ramp steeper than the aircraft climbs with throttle in reserve is
//!   flown at that rate, and reached later, so a downdraft still meets spare throttle.

use super::estimators::{ClimbRate, WindEstimator};
use super::guidance::{altitude_reference, keep_turn_direction, leg_position, PathMode, L1};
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
    /// Throttle per metre of altitude error (below target positive), about the trim throttle;
    /// per metre of total-energy error with `energy_weight`.
    /// Not in the thesis (its autopilot moves only the elevators; 0 is that autopilot): at the
    /// trim throttle the AVCAAF has almost no excess power (level flight needs 0.284 at
    /// 13 m/s, 0.274 at the minimum-power speed of 12.2 m/s), so altitude lost to a gust can
    /// only come back from the elevator by trading airspeed the aircraft does not have.
    #[serde(default)]
    pub k_thr_h: f64,
    /// L1 period (s) of path-following guidance, used when the mission's `[guidance]` gives
    /// none; absent (the design does not write it): the default, 8 s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub l1_period: Option<f64>,
    /// Throttle per rad of commanded flight-path angle (climb feedforward, path following);
    /// 0 when absent.
    #[serde(default)]
    pub k_thr_gamma: f64,
    /// Pitch-percentage command per rad of commanded flight-path angle (climb feedforward,
    /// path following; negative: nose up shows less ground); 0 when absent.
    #[serde(default)]
    pub k_sigma_gamma: f64,
    /// Throttle per rad of |roll| (the extra power of a coordinated turn); 0 when absent.
    #[serde(default)]
    pub k_thr_phi: f64,
    /// Roll-rate damping: anti-symmetric elevator command (rad) per rad/s of the filtered
    /// horizon roll's rate (its sign opposite to `k_phi`'s); 0 when absent (the thesis' PI).
    #[serde(default)]
    pub k_roll_rate: f64,
    /// Weight of the airspeed error, as the kinetic energy it stands for (V/g times the speed
    /// error, m), against the altitude error in the longitudinal loops (total-energy control,
    /// Lambregts' TECS): the throttle acts on their sum (the total energy), the altitude PI
    /// on their difference (the balance). Needs the wind estimate's airspeed; 0 when absent
    /// (altitude alone).
    #[serde(default)]
    pub energy_weight: f64,
    /// Throttle per m/s of climb-rate error (the altitude reference's rate less the
    /// altimeter's climb-rate estimate); 0 when absent.
    #[serde(default)]
    pub k_thr_hdot: f64,
}

impl Gains {
    /// Reads a gains file (`format = "mavid-gains"`, a `[gains]` table, an optional
    /// `[design]` record that is ignored). Errors on another format, unknown or missing keys,
    /// non-finite gains, a non-positive `roll_filter_tau`, `max_roll` or `altitude_band`, a
    /// negative `energy_weight`, or pitch-percentage limits outside 0 <= min < max <= 1.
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
            g.k_thr_gamma,
            g.k_sigma_gamma,
            g.k_thr_phi,
            g.k_roll_rate,
            g.energy_weight,
            g.k_thr_hdot,
            g.l1_period.unwrap_or(1.0),
        ];
        if all.iter().any(|v| !v.is_finite()) {
            return Err("gains must be finite".into());
        }
        if g.l1_period.is_some_and(|p| p <= 0.0) {
            return Err("l1_period must be positive".into());
        }
        if g.roll_filter_tau <= 0.0 || g.max_roll <= 0.0 || g.altitude_band <= 0.0 {
            return Err("roll_filter_tau, max_roll and altitude_band must be positive".into());
        }
        if g.energy_weight < 0.0 {
            return Err("energy_weight must not be negative (0 is altitude alone)".into());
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
    /// True airspeed of the trim (m/s).
    pub speed: f64,
}

/// Where the controller is asked to go: the leg from the previous waypoint (the start for
/// the first leg) to the waypoint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// North position of the waypoint (m).
    pub north: f64,
    /// East position of the waypoint (m).
    pub east: f64,
    /// Altitude of the waypoint (m, positive up).
    pub altitude: f64,
    /// North position of the leg's start (m).
    pub from_north: f64,
    /// East position of the leg's start (m).
    pub from_east: f64,
    /// Altitude at the leg's start (m, positive up).
    pub from_altitude: f64,
    /// Distance along the leg from its start to its end (m): the leg's length less the turn
    /// anticipation; the altitude ramp reaches the waypoint's altitude there.
    pub leg_end: f64,
}

impl Target {
    /// The leg's start (north, east), m.
    pub fn from(&self) -> (f64, f64) {
        (self.from_north, self.from_east)
    }

    /// The waypoint (north, east), m.
    pub fn to(&self) -> (f64, f64) {
        (self.north, self.east)
    }
}

/// The controller part of the closed loop: servo commands from sensor measurements.
pub trait Controller {
    /// Servo commands from the measurements and the target (called at the controller rate,
    /// `dt` apart).
    fn update(&mut self, m: &Measurements, target: &Target, dt: f64) -> Surfaces;

    /// How the mission's sequencer treats the legs for this controller's guidance; the
    /// thesis' waypoint captures unless the controller follows paths.
    fn path_mode(&self) -> PathMode {
        PathMode::Waypoints
    }

    /// The altitude (m) the last update held, when it is not the target's nor the leg's
    /// ramp at the aircraft's position (a reference the controller shapes itself); the
    /// flight's altitude-reference error is measured from it.
    fn altitude_reference(&self) -> Option<f64> {
        None
    }
}

/// Largest flight-path angle (rad) the climb feedforward commands.
const MAX_FEEDFORWARD_GAMMA: f64 = 0.15;

/// Share of the climb and sink rates the throttle's range gives about trim that the altitude
/// reference asks for; the rest is kept for gusts. The AVCAAF climbs about 2 m/s at full
/// throttle at 13 m/s, light turbulence's vertical gust at 100 m has a standard deviation of
/// 0.77 m/s (MIL-F-8785C): 0.3 asks for 0.6 m/s and keeps 1.4 m/s, about two standard
/// deviations, for a downdraft.
pub const VERTICAL_RATE_SHARE: f64 = 0.3;

/// Time constant (s) with which an altitude reference held back by the rate limits closes on
/// the leg's ramp.
const REFERENCE_CATCH_UP: f64 = 1.0;

/// Climb and sink rates (m/s, both positive) the altitude reference may ask for:
/// [`VERTICAL_RATE_SHARE`] of the flight-path angles the throttle's range gives about trim,
/// (1 - thr) / k_thr_gamma up and thr / k_thr_gamma down (`k_thr_gamma` from the design's
/// climbing trim; thr the trim throttle), at the trim airspeed. Unbounded without climb
/// feedforward gains.
pub fn vertical_rates(g: &Gains, r: &Reference) -> (f64, f64) {
    if g.k_thr_gamma.abs() < MIN_CLIMB_THROTTLE_GAIN {
        return (f64::INFINITY, f64::INFINITY);
    }
    let per_throttle = VERTICAL_RATE_SHARE * r.speed / g.k_thr_gamma.abs();
    (
        per_throttle * (1.0 - r.thr).max(0.0),
        per_throttle * r.thr.max(0.0),
    )
}

/// The AVCAAF autopilot's state.
#[derive(Debug, Clone)]
pub struct Autopilot {
    /// The loop gains.
    pub gains: Gains,
    /// The trim the commands are offsets from.
    pub reference: Reference,
    /// Path following with these L1 parameters, or the thesis' heading law (None).
    pub l1: Option<L1>,
    roll_f: Option<f64>,
    i_phi: f64,
    i_h: f64,
    last_eta: f64,
    /// The altitude reference of the last update (path following), m.
    h_ref: Option<f64>,
    /// Wind and airspeed from the GPS ground velocity.
    wind: WindEstimator,
    /// Climb rate from the altimeter.
    climb: ClimbRate,
}

impl Autopilot {
    /// The autopilot with `gains` about `reference`, integrators at zero and the roll filter
    /// starting at the first measurement; path following with `l1`, or the thesis' heading
    /// law when None.
    pub fn new(gains: Gains, reference: Reference, l1: Option<L1>) -> Autopilot {
        Autopilot {
            gains,
            reference,
            l1,
            roll_f: None,
            i_phi: 0.0,
            i_h: 0.0,
            last_eta: 0.0,
            h_ref: None,
            wind: WindEstimator::new(reference.speed),
            climb: ClimbRate::default(),
        }
    }

    /// Roll command (rad, within +-max_roll) of the guidance law: L1 on the leg from the GPS
    /// ground velocity (course and ground speed), or k_psi times the bearing error.
    fn roll_command(&mut self, m: &Measurements, target: &Target) -> f64 {
        let g = &self.gains;
        let phi_c = match self.l1 {
            Some(l1) => {
                let vg = m.ground_speed;
                let vel = (vg * m.heading.cos(), vg * m.heading.sin());
                let p = (m.north, m.east);
                let eta = l1.eta(target.from(), target.to(), p, vel);
                let eta = keep_turn_direction(eta, self.last_eta);
                self.last_eta = eta;
                (l1.acceleration(eta, vg) / crate::G0).atan()
            }
            None => {
                let bearing = (target.east - m.east).atan2(target.north - m.north);
                g.k_psi * wrap_pi(bearing - m.heading)
            }
        };
        phi_c.clamp(-g.max_roll, g.max_roll)
    }

    /// Altitude to hold (m) and the flight-path angle to feed forward (rad), `dt` s after the
    /// last update: path following holds the ramp along the leg at the measured position,
    /// followed at no more than [`vertical_rates`] (closing on it with the time constant
    /// [`REFERENCE_CATCH_UP`] when held back), and feeds forward its rate over the trim
    /// airspeed; the thesis' law holds the waypoint's altitude and feeds forward nothing.
    fn altitude_command(&mut self, m: &Measurements, target: &Target, dt: f64) -> Command {
        if self.l1.is_none() {
            return Command {
                altitude: target.altitude,
                rate: 0.0,
                gamma: 0.0,
            };
        }
        let leg = leg_position(target.from(), target.to(), (m.north, m.east));
        let (ramp, grad) = altitude_reference(
            target.from_altitude,
            target.altitude,
            leg.along,
            target.leg_end,
        );
        let Some(last) = self.h_ref else {
            self.h_ref = Some(ramp);
            let rate = grad * m.ground_speed;
            return Command {
                altitude: ramp,
                rate,
                gamma: self.feedforward_gamma(rate),
            };
        };
        let (climb, sink) = vertical_rates(&self.gains, &self.reference);
        let rate = (grad * m.ground_speed + (ramp - last) / REFERENCE_CATCH_UP).clamp(-sink, climb);
        let h = last + rate * dt;
        self.h_ref = Some(h);
        Command {
            altitude: h,
            rate,
            gamma: self.feedforward_gamma(rate),
        }
    }

    /// The kinetic-energy share of the energy errors (m): `energy_weight` times V/g times the
    /// airspeed error (the trim airspeed less the wind estimate's airspeed), 0 while the wind
    /// is not yet observable.
    fn kinetic_error(&self) -> f64 {
        self.wind.airspeed().map_or(0.0, |va| {
            self.gains.energy_weight * va / crate::G0 * (self.reference.speed - va)
        })
    }

    /// The flight-path angle (rad) of a climb at `rate` (m/s) at the trim airspeed, within
    /// +-[`MAX_FEEDFORWARD_GAMMA`].
    fn feedforward_gamma(&self, rate: f64) -> f64 {
        (rate / self.reference.speed.max(1.0)).clamp(-MAX_FEEDFORWARD_GAMMA, MAX_FEEDFORWARD_GAMMA)
    }

    /// Symmetric elevator (rad) and throttle (0..1) from the longitudinal loops at bank
    /// |phi| = `bank` (rad): the altitude switch, the altitude PI (conditional anti-windup,
    /// [`integrates`]), the climb feedforward, the throttle-to-pitch transfer, the limiter,
    /// the pitch-percentage P and the turn coupling.
    fn longitudinal(
        &mut self,
        m: &Measurements,
        target: &Target,
        bank: f64,
        dt: f64,
    ) -> (f64, f64) {
        let g = self.gains;
        let r = self.reference;
        let cmd = self.altitude_command(m, target, dt);
        let e_h = cmd.altitude - m.altitude;
        let e_hdot = cmd.rate - self.climb.update(m.altitude, dt);
        // Total energy (throttle) and balance (pitch) errors, in metres of altitude.
        let e_k = self.kinetic_error();
        let (e_total, e_balance) = (e_h + e_k, e_h - e_k);
        let gamma = cmd.gamma * feedforward_share(cmd.gamma, e_h, g.altitude_band);
        let sigma_ff = r.pitch_percentage + g.k_sigma_gamma * gamma;
        let limits = (g.pitch_percentage_min, g.pitch_percentage_max);
        // Throttle: proportional on the total-energy error and the climb-rate error (no
        // integrator: the altitude PI removes the steady error), inside the motor's 0..1.
        let thr_c = r.thr
            + g.k_thr_h * e_total
            + g.k_thr_hdot * e_hdot
            + g.k_thr_gamma * gamma
            + g.k_thr_phi * bank;
        let thr = thr_c.clamp(0.0, 1.0);
        // The flight-path angle the clamped throttle cannot give, asked of the elevator
        // instead (trading airspeed: idle in an updraft, full power in a downdraft).
        let transfer = throttle_transfer(&g, thr_c - thr);
        let sigma_c = if e_h.abs() <= g.altitude_band {
            let pi = |i: f64| sigma_ff + transfer - (g.k_h * e_balance + g.ki_h * i);
            let next = self.i_h + e_balance * dt;
            if integrates(pi(self.i_h), pi(next), limits) {
                self.i_h = next;
            }
            pi(self.i_h)
        } else {
            r.pitch_percentage + transfer - e_h.signum() * g.climb_pitch_percentage
        };
        let sigma_c = sigma_c.clamp(limits.0, limits.1);
        let de_sym = r.de_sym + g.k_sigma * (sigma_c - m.pitch_percentage) + g.k_phi_de * bank;
        (de_sym, thr)
    }
}

/// What the altitude loops are asked to hold at one update.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Command {
    /// Altitude reference (m).
    altitude: f64,
    /// Its rate (m/s, up positive).
    rate: f64,
    /// Flight-path angle to feed forward (rad).
    gamma: f64,
}

/// Pitch-percentage command that stands in for `unmet` throttle (the commanded throttle less
/// the motor's 0..1 limit): the flight-path angle unmet / `k_thr_gamma` that throttle would
/// have given, as the pitch-percentage change `k_sigma_gamma` per rad of it (both from the
/// design's climbing trim); 0 without climb feedforward gains.
fn throttle_transfer(g: &Gains, unmet: f64) -> f64 {
    if g.k_thr_gamma.abs() < MIN_CLIMB_THROTTLE_GAIN {
        return 0.0;
    }
    g.k_sigma_gamma * unmet / g.k_thr_gamma
}

/// Share (0..1) of the climb feedforward `gamma` (rad) flown at the altitude error `e_h` (m,
/// reference above the aircraft positive): all of it while the aircraft is on or behind the
/// ramp (below a climbing one, above a descending one), fading linearly to none as it gets
/// `band` (the altitude band, m) ahead of it. The feedforward is the climb that follows the
/// ramp; an aircraft already above a climbing ramp need not climb, and with the feedforward's
/// throttle (4.7 per rad: a 0.1 rad ramp is the throttle of 5 m of altitude error) it would
/// keep climbing past the ramp until the error outweighed it.
pub fn feedforward_share(gamma: f64, e_h: f64, band: f64) -> f64 {
    let ahead = -gamma.signum() * e_h;
    if ahead <= 0.0 || band <= 0.0 {
        return 1.0;
    }
    (1.0 - ahead / band).max(0.0)
}

/// Smallest |k_thr_gamma| (throttle per rad) the throttle-to-pitch transfer divides by.
const MIN_CLIMB_THROTTLE_GAIN: f64 = 1e-6;

/// Whether an integrator may take the step that moves its loop's command from `now` to
/// `next`: when `next` lies inside the open interval `limits` (low, high), or when the step
/// leads back from a limit the command has reached (conditional anti-windup: the integrator
/// never winds further into a saturation, and always unwinds out of one).
pub fn integrates(now: f64, next: f64, (low, high): (f64, f64)) -> bool {
    (next > low && next < high) || (now <= low && next > now) || (now >= high && next < now)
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
        let g = self.gains;
        let r = self.reference;
        let vg = m.ground_speed;
        self.wind
            .update((vg * m.heading.cos(), vg * m.heading.sin()), dt);
        // Lateral: filter, guidance, roll PI with rate damping.
        let (rf, rate) = match self.roll_f {
            None => (m.roll, 0.0),
            Some(p) => (
                p + (m.roll - p) * (dt / g.roll_filter_tau).min(1.0),
                (m.roll - p) / g.roll_filter_tau,
            ),
        };
        self.roll_f = Some(rf);
        let phi_c = self.roll_command(m, target);
        let e_phi = phi_c - rf;
        let damping = g.k_roll_rate * rate;
        // Anti-windup: integrate only while the command is within the elevator authority.
        let asy_lim = 20f64.to_radians() / ASYMMETRIC_MIX;
        let asy_try = g.k_phi * e_phi + g.ki_phi * (self.i_phi + e_phi * dt) + damping;
        if asy_try.abs() < asy_lim {
            self.i_phi += e_phi * dt;
        }
        let de_asy = r.de_asy + g.k_phi * e_phi + g.ki_phi * self.i_phi + damping;
        let (de_sym, thr) = self.longitudinal(m, target, rf.abs(), dt);
        mix(de_sym, de_asy, r.dr, thr)
    }

    fn path_mode(&self) -> PathMode {
        match self.l1 {
            Some(_) => PathMode::Legs {
                bank: self.gains.max_roll,
            },
            None => PathMode::Waypoints,
        }
    }

    fn altitude_reference(&self) -> Option<f64> {
        self.h_ref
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

    #[test]
    fn climb_feedforward_fades_ahead_of_the_ramp() {
        // Below a climbing ramp, or above a descending one: all of it.
        assert_eq!(feedforward_share(0.1, 3.0, 8.0), 1.0);
        assert_eq!(feedforward_share(-0.05, -3.0, 8.0), 1.0);
        // Ahead of it: linear to none at the band's edge.
        assert!((feedforward_share(0.1, -2.0, 8.0) - 0.75).abs() < 1e-15);
        assert!((feedforward_share(-0.05, 4.0, 8.0) - 0.5).abs() < 1e-15);
        assert_eq!(feedforward_share(0.1, -9.0, 8.0), 0.0);
    }

    fn shipped() -> (Gains, Reference) {
        let text = std::fs::read_to_string("gains/avcaaf.toml").unwrap();
        let reference = Reference {
            de_sym: -0.04,
            de_asy: 0.0,
            dr: 0.0,
            thr: 0.284,
            pitch_percentage: 0.3,
            speed: 13.0,
        };
        (Gains::from_toml(&text).unwrap(), reference)
    }

    #[test]
    fn the_altitude_reference_climbs_no_faster_than_the_throttle_reserve_allows() {
        let (g, r) = shipped();
        // 30% of 13 m/s (1 - 0.284) / 4.708 and of 13 m/s 0.284 / 4.708.
        let (climb, sink) = vertical_rates(&g, &r);
        assert!((climb - 0.5931).abs() < 1e-3 && (sink - 0.2352).abs() < 1e-3);
        let flat = Gains {
            k_thr_gamma: 0.0,
            ..g
        };
        assert_eq!(vertical_rates(&flat, &r).0, f64::INFINITY);
        // A 15 m climb over a 100 m leg at 13 m/s asks for 1.95 m/s: the reference climbs at
        // the limit, its feedforward the flight-path angle of that rate, and reaches the
        // waypoint's altitude after the leg's end.
        let mut ap = Autopilot::new(
            g,
            r,
            Some(L1 {
                period: 8.0,
                damping: 0.75,
            }),
        );
        let target = Target {
            north: 100.0,
            east: 0.0,
            altitude: 115.0,
            from_north: 0.0,
            from_east: 0.0,
            from_altitude: 100.0,
            leg_end: 100.0,
        };
        let dt = 0.02;
        let mut m = Measurements {
            t: 0.0,
            pitch_percentage: 0.3,
            roll: 0.0,
            north: 0.0,
            east: 0.0,
            heading: 0.0,
            ground_speed: 13.0,
            altitude: 100.0,
            lat: 0.0,
            lon: 0.0,
        };
        let h0 = ap.altitude_command(&m, &target, dt).altitude;
        assert_eq!(h0, 100.0);
        for k in 1..=250 {
            m.north = 13.0 * dt * k as f64;
            let Command {
                altitude: h, gamma, ..
            } = ap.altitude_command(&m, &target, dt);
            assert!(
                (h - (100.0 + climb * dt * k as f64)).abs() < 1e-9,
                "step {k}: {h}"
            );
            assert!((gamma - climb / 13.0).abs() < 1e-12);
        }
        let held = ap.altitude_reference().unwrap();
        assert!((held - (100.0 + climb * 5.0)).abs() < 1e-9);
    }

    #[test]
    fn a_negative_energy_weight_is_refused() {
        let text = std::fs::read_to_string("gains/avcaaf.toml").unwrap();
        let bad = text.replace("energy_weight = 1.000000e0", "energy_weight = -1");
        assert_ne!(bad, text);
        let e = Gains::from_toml(&bad).unwrap_err();
        assert!(e.contains("energy_weight"), "{e}");
    }

    #[test]
    fn integrator_unwinds_out_of_a_saturated_command() {
        let lim = (0.1, 0.9);
        assert!(integrates(0.5, 0.51, lim));
        // At the lower limit: no further down, but back up.
        assert!(!integrates(0.1, 0.09, lim) && integrates(0.05, 0.06, lim));
        // At the upper limit: no further up, but back down.
        assert!(!integrates(0.95, 0.96, lim) && integrates(0.95, 0.94, lim));
    }
}
