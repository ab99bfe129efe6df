//! Closed-loop simulation (thesis ch. 2 and 6): controller, actuators, plant and sensors as
//! swappable parts. The plant ([`Plant`], the one equations-of-motion function, RK4) steps at
//! `plant_dt` (1 ms); the sensors and the controller run at `controller_dt` (50 Hz) and the
//! servo commands are held between updates (sample and hold).

pub(crate) mod actuators;
pub(crate) mod campaign;
pub(crate) mod controller;
pub(crate) mod design;
pub(crate) mod estimators;
pub(crate) mod guidance;
pub(crate) mod mission;
pub(crate) mod monte_carlo;
pub(crate) mod sensors;

pub use campaign::{
    campaign_summary, dispersed, flight_figures, fly_summary, write_track, CampaignSummary,
    FlightFigures, FlySummary, Quantiles,
};
pub use controller::Gains;
pub use design::{design, gains_toml, Choices};
pub use guidance::{Guidance, Law, PathMode, L1};
pub use mission::{Mission, Start, Waypoint, Wind};
pub use monte_carlo::{
    campaign_id, fly_runs, merge, run_seed, RunRecord, Shard, ShardFile, SHARD_FORMAT,
    SHARD_VERSION,
};

use crate::dynamics::state::{euler_from_quat, State, StateVec};
use crate::dynamics::{rk4_step, Air, Plant, Surfaces};
use crate::environment::turbulence::Dryden;
use crate::linear::trim::{trim, Condition, Trim};
use crate::model::Aircraft;
use actuators::{Actuators, Servos};
use controller::{Autopilot, Controller, Reference, Target};
use nalgebra::Vector3;
use sensors::{AvcaafSensors, Noise, Sensors};
use serde::Serialize;

/// Options of a flight beyond the mission.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightOptions {
    /// Plant (RK4) step (s), rounded so a whole number of steps fills a controller update.
    pub plant_dt: f64,
    /// Sensor and controller update interval (s); servo commands are held between updates.
    pub controller_dt: f64,
    /// Camera vertical half-angle (rad).
    pub half_angle: f64,
    /// Sensor noise standard deviations (none by default).
    pub noise: Noise,
    /// Pure delay of the servo commands (s); none when absent.
    pub actuator_delay: Option<f64>,
    /// Record a track sample every this many controller updates (0: none).
    pub record_every: usize,
}

impl Default for FlightOptions {
    fn default() -> Self {
        FlightOptions {
            plant_dt: 1e-3,
            controller_dt: 0.02,
            half_angle: 20f64.to_radians(),
            noise: Noise::default(),
            actuator_delay: None,
            record_every: 5,
        }
    }
}

/// One row of the track.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TrackRow {
    /// Time (s) at the end of the controller update.
    pub t: f64,
    /// North position (m).
    pub n: f64,
    /// East position (m).
    pub e: f64,
    /// Altitude -d (m).
    pub h: f64,
    /// True airspeed at the start of the update (m/s).
    pub v: f64,
    /// Roll angle (rad).
    pub phi: f64,
    /// Pitch angle (rad).
    pub theta: f64,
    /// Heading (rad, 0..2 pi).
    pub psi: f64,
    /// Camera pitch percentage the controller received (0..1).
    pub pitch_percentage: f64,
    /// Altimeter reading the controller received (m, whole counts).
    pub altimeter: f64,
    /// Left elevator position after the servos (rad).
    pub de_l: f64,
    /// Right elevator position after the servos (rad).
    pub de_r: f64,
    /// Index of the waypoint flown to (0-based in the mission's list).
    pub waypoint: usize,
    /// Altitude reference the guidance holds (m; [`FlightResult::max_altitude_reference_error`]).
    pub h_ref: f64,
    /// Distance from the mission's path (m; [`FlightResult::cross_track_path_rms`]).
    pub path_distance: f64,
    /// Throttle after the motor's limits (0..1).
    pub thr: f64,
    /// Wind at the aircraft, steady plus gusts (m/s, NED: north, east, down).
    pub wind: [f64; 3],
}

/// The outcome of a flight.
#[derive(Debug, Clone, Serialize)]
pub struct FlightResult {
    /// Waypoint captures over all laps: entering the capture radius, or (path following)
    /// passing the leg's end.
    pub waypoints_reached: usize,
    /// Whole laps flown.
    pub laps_completed: u32,
    /// Largest |h - target waypoint altitude| over the flight (m).
    pub max_altitude_error: f64,
    /// The flight ended early: state not finite, altitude at or below 0, |phi| > 1.6 rad or
    /// |theta| > 1.2 rad.
    pub crashed: bool,
    /// All laps flown without a crash.
    pub success: bool,
    /// Miss distance of each waypoint pass in order (m): the closest horizontal approach to
    /// the waypoint's centre over the pass, which runs on after the capture (entering the
    /// radius) until the aircraft leaves the circle again. A pass never made counts its
    /// closest approach before the flight ended.
    pub miss_distances: Vec<f64>,
    /// Horizontal distance from the centre at the moment of each capture (m): at most the
    /// radius for a capture inside the circle, more for one at the leg's end.
    pub capture_distances: Vec<f64>,
    /// Largest cross-track error of each leg (m): the distance from the line from the previous
    /// waypoint (the start for the first leg) to the target, from leaving the previous
    /// waypoint's circle to the capture of the target.
    pub cross_track_max: Vec<f64>,
    /// RMS cross-track error over those parts of the legs (m).
    pub cross_track_rms: f64,
    /// RMS distance from the mission's path over the whole flight (m): at each controller
    /// update, the distance to the nearer of the leg flown and the leg before it (segments
    /// between waypoints, the start for the first), so a turn that cuts a corner counts its
    /// distance from the corner's two legs.
    pub cross_track_path_rms: f64,
    /// Largest of those distances (m).
    pub cross_track_path_max: f64,
    /// Largest |h - altitude reference| over the flight (m): the reference is the altitude
    /// the controller holds (path following: the rate-limited ramp along each leg; the
    /// heading law: the target waypoint's, so this is then `max_altitude_error`).
    pub max_altitude_reference_error: f64,
    /// Simulated time (s): until the last pass ends, a crash, or the limit of 60 s plus twice
    /// the mission length over the start speed.
    pub flight_time: f64,
    /// Samples every [`FlightOptions::record_every`] controller updates (not serialised).
    #[serde(skip)]
    pub track: Vec<TrackRow>,
}

/// Trims the aircraft at the mission's start condition.
pub fn start_trim(aircraft: &Aircraft, plant: &Plant, m: &Mission) -> Result<Trim, String> {
    let mut c = Condition::level(m.start.speed, m.start.altitude);
    c.psi = m.start.heading_deg.to_radians();
    trim(aircraft, plant, &c).map_err(|e| format!("cannot trim at the start: {e}"))
}

/// The start state: the trim in the mission's steady wind, placed at the start point.
pub fn start_state(t: &Trim, m: &Mission) -> StateVec {
    let wind = Vector3::new(m.wind.north, m.wind.east, m.wind.down);
    State::from_flight(
        t.condition.speed,
        t.alpha,
        t.beta,
        [t.phi, t.theta, t.psi],
        t.rates(),
        Vector3::new(m.start.north, m.start.east, -m.start.altitude),
        wind,
    )
    .to_vec()
}

/// Start (north, east, altitude) of the leg to visit `k` (0-based over all laps): the start
/// for the first, the previous waypoint otherwise.
fn leg_start(mission: &Mission, k: usize) -> (f64, f64, f64) {
    if k == 0 {
        let s = &mission.start;
        (s.north, s.east, s.altitude)
    } else {
        let w = mission.waypoints[(k - 1) % mission.waypoints.len()];
        (w.north, w.east, w.altitude)
    }
}

/// The target of visit `k` at ground speed `vg` (m/s): its leg, and the leg's end moved back
/// by the turn anticipation onto the next leg when the mode follows paths and a next visit
/// follows.
fn visit_target(mission: &Mission, k: usize, mode: PathMode, vg: f64) -> Target {
    let nwp = mission.waypoints.len();
    let visits = nwp * mission.laps as usize;
    let wp = mission.waypoints[k % nwp];
    let (fn_, fe, fh) = leg_start(mission, k);
    let length = (wp.north - fn_).hypot(wp.east - fe);
    let anticipation = match mode {
        PathMode::Legs { bank } if k + 1 < visits => {
            let next = mission.waypoints[(k + 1) % nwp];
            let (b, c) = ((wp.north, wp.east), (next.north, next.east));
            guidance::turn_distance((fn_, fe), b, c, vg, bank)
        }
        _ => 0.0,
    };
    Target {
        north: wp.north,
        east: wp.east,
        altitude: wp.altitude,
        from_north: fn_,
        from_east: fe,
        from_altitude: fh,
        leg_end: length - anticipation,
    }
}

/// Distance (m) from `p` to the mission's path about visit `k`: the nearer of its leg and
/// the leg before it.
fn path_distance(mission: &Mission, k: usize, t: &Target, p: (f64, f64)) -> f64 {
    let here = guidance::segment_distance(t.from(), t.to(), p);
    if k == 0 {
        return here;
    }
    let (pn, pe, _) = leg_start(mission, k - 1);
    here.min(guidance::segment_distance((pn, pe), t.from(), p))
}

/// The altitude reference (m) of `mode` at `p` on the leg of `t`.
fn reference_altitude(mode: PathMode, t: &Target, p: (f64, f64)) -> f64 {
    match mode {
        PathMode::Waypoints => t.altitude,
        PathMode::Legs { .. } => {
            let along = guidance::leg_position(t.from(), t.to(), p).along;
            guidance::altitude_reference(t.from_altitude, t.altitude, along, t.leg_end).0
        }
    }
}

/// Flies the mission with the given parts. The loop is generic over the three swappable parts.
///
/// The sequencer (which waypoint is flown to) uses the true position: a waypoint is reached
/// inside its radius, or, when the controller follows paths ([`PathMode::Legs`]), also when
/// the along-track distance passes the leg's end: the line across the leg the turn
/// anticipation R tan(dchi / 2) before the waypoint (R = Vg^2 / (g tan(bank)) at the ground
/// speed; 0 for the last waypoint, whose line is through the waypoint).
#[allow(clippy::too_many_arguments)]
pub fn fly_with<C: Controller, S: Sensors, A: Actuators>(
    plant: &Plant,
    mission: &Mission,
    x0: StateVec,
    initial_cmd: Surfaces,
    controller: &mut C,
    sensors: &mut S,
    servos: &mut A,
    opts: &FlightOptions,
    seed: u64,
) -> FlightResult {
    let steady = Vector3::new(mission.wind.north, mission.wind.east, mission.wind.down);
    let mut dryden = Dryden::new(mission.wind.turbulence, mission.start.altitude, seed);
    let sub = (opts.controller_dt / opts.plant_dt).round().max(1.0) as usize;
    let dt = opts.controller_dt / sub as f64;
    let t_max = 60.0 + 2.0 * mission.length() / mission.start.speed;
    let nwp = mission.waypoints.len();
    let mode = controller.path_mode();
    let mut tally = Tally::new(mission);
    let mut x = x0;
    let mut t = 0.0;
    let mut cmd = initial_cmd;
    let s0 = State::from_vec(&x);
    let mut last_pos = (s0.pos[0], s0.pos[1]);
    let mut vg = mission.start.speed;
    let mut crashed = false;
    let mut track = Vec::new();
    let mut k = 0usize;
    let mut air = Air {
        wind_ned: steady,
        ..Air::default()
    };
    // After the last capture the flight goes on while the aircraft is inside that waypoint's
    // circle, to finish its pass.
    while tally.flying() && t < t_max {
        let s = State::from_vec(&x);
        let ev = plant.evaluate(&x, &cmd, &air);
        let m = sensors.measure(t, &s, ev.airspeed);
        // After the last capture the autopilot heads for the next waypoint of the cycle, as it
        // does after every capture, while the pass is finished.
        let target = visit_target(mission, tally.reached, mode, vg);
        cmd = controller.update(&m, &target, opts.controller_dt);
        let mut pos = Surfaces::default();
        for j in 0..sub {
            let tj = t + j as f64 * dt;
            if let Some(d) = dryden.as_mut() {
                let psi = euler_from_quat(&[x[6], x[7], x[8], x[9]])[2];
                air = d.step(dt, ev.airspeed, psi, steady);
            }
            pos = servos.step(tj, cmd, dt);
            x = rk4_step(plant, &x, &pos, &air, dt);
        }
        t += opts.controller_dt;
        let s = State::from_vec(&x);
        let h = -s.pos[2];
        let [phi, theta, psi] = euler_from_quat(&s.quat);
        if !x.iter().all(|v| v.is_finite()) || h <= 0.0 || phi.abs() > 1.6 || theta.abs() > 1.2 {
            crashed = true;
            break;
        }
        let (pn, pe) = (s.pos[0], s.pos[1]);
        vg = (pn - last_pos.0).hypot(pe - last_pos.1) / opts.controller_dt;
        last_pos = (pn, pe);
        let held = controller.altitude_reference();
        let (h_ref, dp) = tally.observe(mission, (mode, held), &target, (pn, pe), h);
        if opts.record_every > 0 && k.is_multiple_of(opts.record_every) {
            track.push(TrackRow {
                t,
                n: s.pos[0],
                e: s.pos[1],
                h,
                v: ev.airspeed,
                phi,
                theta,
                psi,
                pitch_percentage: m.pitch_percentage,
                altimeter: m.altitude,
                de_l: pos.de_l,
                de_r: pos.de_r,
                waypoint: tally.reached % nwp,
                h_ref,
                path_distance: dp,
                thr: pos.thr,
                wind: [air.wind_ned[0], air.wind_ned[1], air.wind_ned[2]],
            });
        }
        k += 1;
    }
    tally.finish(mission, crashed, t, track)
}

/// The figures of a flight as it goes: waypoints reached, miss and capture distances, the
/// cross-track errors from the legs and from the path, the altitude errors.
struct Tally {
    /// Visits (waypoint captures) the mission asks for.
    visits: usize,
    /// Visits made.
    reached: usize,
    /// Closest approach to the current target so far (m).
    closest: f64,
    misses: Vec<f64>,
    captures: Vec<f64>,
    /// The pass of the waypoint last captured, while the aircraft is still inside its circle:
    /// (waypoint, closest so far, index into misses).
    passing: Option<(usize, f64, usize)>,
    xt_max: Vec<f64>,
    xt_leg: f64,
    xt_sq: f64,
    xt_n: usize,
    leg_from: (f64, f64),
    max_alt_err: f64,
    path_sq: f64,
    path_max: f64,
    path_n: usize,
    ref_err: f64,
}

impl Tally {
    fn new(mission: &Mission) -> Tally {
        let visits = mission.waypoints.len() * mission.laps as usize;
        Tally {
            visits,
            reached: 0,
            closest: f64::INFINITY,
            misses: Vec::with_capacity(visits),
            captures: Vec::with_capacity(visits),
            passing: None,
            xt_max: Vec::with_capacity(visits),
            xt_leg: 0.0,
            xt_sq: 0.0,
            xt_n: 0,
            leg_from: (mission.start.north, mission.start.east),
            max_alt_err: 0.0,
            path_sq: 0.0,
            path_max: 0.0,
            path_n: 0,
            ref_err: 0.0,
        }
    }

    /// Whether the flight goes on: visits left, or the last capture's pass unfinished.
    fn flying(&self) -> bool {
        self.reached < self.visits || self.passing.is_some()
    }

    /// Counts the aircraft at `(pn, pe)` (m) and altitude `h` (m) flying to `target`, its
    /// controller holding the altitude `held` (or, when None, the reference of `mode`);
    /// returns the altitude reference and the distance from the path (m).
    fn observe(
        &mut self,
        mission: &Mission,
        (mode, held): (PathMode, Option<f64>),
        target: &Target,
        (pn, pe): (f64, f64),
        h: f64,
    ) -> (f64, f64) {
        let (visits, nwp) = (self.visits, mission.waypoints.len());
        let wp = mission.waypoints[self.reached % nwp];
        self.max_alt_err = self.max_alt_err.max((h - wp.altitude).abs());
        let h_ref = held.unwrap_or_else(|| reference_altitude(mode, target, (pn, pe)));
        self.ref_err = self.ref_err.max((h - h_ref).abs());
        let dp = path_distance(mission, self.reached.min(visits - 1), target, (pn, pe));
        if self.reached < visits {
            self.path_sq += dp * dp;
            self.path_max = self.path_max.max(dp);
            self.path_n += 1;
        }
        let past_end = matches!(mode, PathMode::Legs { .. })
            && guidance::leg_position(target.from(), target.to(), (pn, pe)).along >= target.leg_end;
        let d = (pn - wp.north).hypot(pe - wp.east);
        self.closest = self.closest.min(d);
        if let Some((i, c, slot)) = self.passing {
            let w = mission.waypoints[i];
            let dw = (pn - w.north).hypot(pe - w.east);
            if dw <= w.radius {
                let c = c.min(dw);
                self.misses[slot] = c;
                self.passing = Some((i, c, slot));
            } else {
                self.passing = None;
            }
        }
        // Cross-track error from the leg (previous waypoint -> target), once out of the
        // previous waypoint's circle (inside it the aircraft is still turning onto the leg).
        if self.passing.is_none() && self.reached < visits {
            let xt = cross_track(self.leg_from, (wp.north, wp.east), (pn, pe));
            self.xt_leg = self.xt_leg.max(xt);
            self.xt_sq += xt * xt;
            self.xt_n += 1;
        }
        if self.reached < visits && (d <= wp.radius || past_end) {
            self.captures.push(d);
            self.misses.push(self.closest);
            self.passing = Some((self.reached % nwp, self.closest, self.misses.len() - 1));
            self.closest = f64::INFINITY;
            self.xt_max.push(self.xt_leg);
            self.xt_leg = 0.0;
            self.leg_from = (wp.north, wp.east);
            self.reached += 1;
        }
        (h_ref, dp)
    }

    /// The flight's result after `t` s.
    fn finish(
        mut self,
        mission: &Mission,
        crashed: bool,
        t: f64,
        track: Vec<TrackRow>,
    ) -> FlightResult {
        if self.reached < self.visits && self.closest.is_finite() {
            self.misses.push(self.closest);
            self.xt_max.push(self.xt_leg);
        }
        let rms = |sq: f64, n: usize| if n > 0 { (sq / n as f64).sqrt() } else { 0.0 };
        let laps = (self.reached / mission.waypoints.len()) as u32;
        FlightResult {
            waypoints_reached: self.reached,
            laps_completed: laps,
            max_altitude_error: self.max_alt_err,
            crashed,
            success: !crashed && laps == mission.laps,
            miss_distances: self.misses,
            capture_distances: self.captures,
            cross_track_max: self.xt_max,
            cross_track_rms: rms(self.xt_sq, self.xt_n),
            cross_track_path_rms: rms(self.path_sq, self.path_n),
            cross_track_path_max: self.path_max,
            max_altitude_reference_error: self.ref_err,
            flight_time: t,
            track,
        }
    }
}

/// Distance (m) of point `p` from the line through `a` and `b` (north, east); from `b` when
/// the two coincide.
pub fn cross_track(a: (f64, f64), b: (f64, f64), p: (f64, f64)) -> f64 {
    let (dn, de) = (b.0 - a.0, b.1 - a.1);
    let len = dn.hypot(de);
    if len < 1e-9 {
        return (p.0 - b.0).hypot(p.1 - b.1);
    }
    ((p.0 - a.0) * de - (p.1 - a.1) * dn).abs() / len
}

/// The L1 parameters a mission flies with, None for the heading law: the period from the
/// mission's `[guidance]`, else the gains' designed `l1_period`, else
/// `guidance::DEFAULT_L1_PERIOD`; the damping from the mission, else
/// `guidance::DEFAULT_L1_DAMPING`.
pub fn l1_of(mission: &Mission, gains: &Gains) -> Option<L1> {
    let g = &mission.guidance;
    match g.law {
        Law::Heading => None,
        Law::L1 => Some(L1 {
            period: g
                .period
                .or(gains.l1_period)
                .unwrap_or(guidance::DEFAULT_L1_PERIOD),
            damping: g.damping.unwrap_or(guidance::DEFAULT_L1_DAMPING),
        }),
    }
}

/// Flies the mission with the AVCAAF parts: trimmed at the start, sensors of 6.1, servos of
/// 6.2, the autopilot with `gains` and the mission's guidance ([`l1_of`]).
pub fn fly(
    aircraft: &Aircraft,
    plant: &Plant,
    mission: &Mission,
    gains: &Gains,
    opts: &FlightOptions,
) -> Result<FlightResult, String> {
    let tr = start_trim(aircraft, plant, mission)?;
    let x0 = start_state(&tr, mission);
    let seed = mission.seed.unwrap_or(1);
    let s0 = State::from_vec(&x0);
    let reference = Reference {
        de_sym: tr.de_sym,
        de_asy: tr.de_asy / controller::ASYMMETRIC_MIX,
        dr: tr.dr,
        thr: tr.thr,
        pitch_percentage: sensors::pitch_percentage(tr.theta, tr.phi, opts.half_angle),
        speed: tr.condition.speed,
    };
    let mut ctl = Autopilot::new(*gains, reference, l1_of(mission, gains));
    let mut sens = AvcaafSensors::new(&s0, mission.start.speed, opts.half_angle, opts.noise, seed);
    let initial = controller::mix(
        tr.de_sym,
        tr.de_asy / controller::ASYMMETRIC_MIX,
        tr.dr,
        tr.thr,
    );
    let mut servos = Servos::new(actuators::avcaaf_spec(opts.actuator_delay), 0.0, initial);
    Ok(fly_with(
        plant,
        mission,
        x0,
        initial,
        &mut ctl,
        &mut sens,
        &mut servos,
        opts,
        seed,
    ))
}
