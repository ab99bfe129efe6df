//! Gain design from the linearized model (the thesis gives no gains).
//!
//! The autopilot is linearized about the start trim together with the plant's 12-state
//! Jacobian (n and e dropped: nothing feeds back on them): pitch percentage
//! sigma = sigma0 + S dtheta with S = d sigma / d theta from the camera model (its roll
//! derivative is zero by symmetry), horizon roll = phi, GPS heading = psi, altimeter = h.
//! With the roll filter, the roll integrator and the altitude integrator that is a 13-state
//! closed loop A_cl(K); the roll-rate damping acts on the roll filter's derivative
//! (phi - phi_f) / tau, so it adds no state. The seven loop gains
//! K = (k_phi, ki_phi, k_psi, k_sigma, k_h, ki_h, k_roll_rate) are chosen by multi-start Nelder-Mead on log|K| (signs fixed by the control derivatives) to
//! minimise the squared violations of the closed-loop eigenvalue requirements
//!
//!   J = sum_i [ max(0, Re l_i + 0.5)^2 + 10 max(0, 0.5 - zeta_i)^2 + max(0, |l_i| - 50)^2 ]
//!       + 1e-4 sum log(K / K0)^2,
//!
//! i.e. every mode decaying at 0.5 1/s or faster, damping ratio 0.5 or more, none faster than
//! 50 rad/s (a third of the 50 Hz update's Nyquist frequency), and no oscillatory one faster
//! than the servos' rate limit over their deflection limit, 13 rad/s
//! ([`oscillation_omega_max`]: in place of 50 in the last term). Modes the elevators cannot move
//! (the Dutch roll, the slow speed mode with the throttle held) add a constant to J.
//! The throttle gain k_thr_h is not optimised either: it is fixed first so the throttle
//! reaches full (or idle) at the edge of the altitude band, `throttle_share` (1 - thr0) /
//! altitude_band, and the loop gains are then designed with it in the loop. It is the energy
//! the elevators cannot supply: at the trim throttle the AVCAAF has almost no excess power.
//! The energy terms are fixed as well: the weight of the airspeed error in the total-energy
//! and balance errors (`energy_weight`, 1) and the throttle's climb-rate gain (`k_thr_hdot`,
//! [`CLIMB_RATE_LEAD`] times k_thr_h), both in the linear loop (the airspeed error as rows on u
//! and w, the climb rate as the altitude row of A; the estimators' dynamics left out).
//! The roll-to-elevator coupling k_phi_de is not a loop gain: it is the symmetric elevator a
//! coordinated turn needs per rad of bank, from two trims (level and banked at max_roll).

use super::controller::{Gains, ASYMMETRIC_MIX};
use super::sensors::pitch_percentage;
use crate::dynamics::Plant;
use crate::linear::jacobian::{iy, linearize, Linear};
use crate::linear::trim::{trim, Condition, Trim, Turn};
use crate::model::Aircraft;
use crate::numerics::diff::central_derivative;
use nalgebra::SMatrix;

const NS: usize = 13;
type M = SMatrix<f64, NS, NS>;
/// Plant states kept (u v w p q r phi theta psi h).
const KEEP: [usize; 10] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 11];
/// Slowest decay rate -Re(lambda) every closed-loop mode must have (1/s).
pub const DECAY_MIN: f64 = 0.5;
/// Smallest damping ratio every closed-loop mode must have.
pub const ZETA_MIN: f64 = 0.5;
/// Largest closed-loop eigenvalue magnitude (rad/s): a third of the 50 Hz update's Nyquist
/// frequency.
pub const OMEGA_MAX: f64 = 50.0;

/// Largest magnitude (rad/s) of an oscillatory closed-loop mode: the servos' rate limit over
/// their deflection limit (260 deg/s over 20 deg, thesis 6.2). A faster oscillation at full
/// deflection outruns the servos, and rate limiting adds the phase lag that turns such a mode
/// into a limit cycle (the linear model knows neither limit). The open-loop short period
/// (10.5 rad/s) and Dutch roll (12.6 rad/s) are within it.
pub fn oscillation_omega_max() -> f64 {
    let spec = super::actuators::avcaaf_spec(None);
    match (spec.rate_limit, spec.de_limit) {
        (Some(rate), Some(limit)) => rate / limit,
        _ => OMEGA_MAX,
    }
}

/// Fixed choices of the design (not optimised).
#[derive(Debug, Clone, Copy)]
pub struct Choices {
    /// Camera vertical half-angle (rad) of the pitch-percentage model.
    pub half_angle: f64,
    /// Time constant of the roll filter Delta (s), copied into the gains.
    pub roll_filter_tau: f64,
    /// Roll-command limit (rad); also the bank of the trim that gives k_phi_de.
    pub max_roll: f64,
    /// Altitude error (m) within which the altitude PI acts.
    pub altitude_band: f64,
    /// Pitch change (rad) the switch commands to climb or descend outside the band.
    pub climb_pitch: f64,
    /// Lower limit of the pitch-percentage command (0..1), copied into the gains.
    pub pitch_percentage_min: f64,
    /// Upper limit of the pitch-percentage command (0..1), copied into the gains.
    pub pitch_percentage_max: f64,
    /// Share of the throttle headroom (1 - trim throttle) the throttle reaches at the edge of
    /// the altitude band: k_thr_h = share (1 - thr0) / altitude_band. 0 is the thesis'
    /// elevator-only autopilot.
    pub throttle_share: f64,
    /// Weight of the airspeed error in the longitudinal loops (total-energy control),
    /// copied into the gains: 1 counts the kinetic energy as the potential, 0 is altitude
    /// alone.
    pub energy_weight: f64,
    /// Lead (s) of the climb-rate term of the throttle: k_thr_hdot = lead times k_thr_h,
    /// the throttle a climb-rate error of 1 m/s asks being that of `lead` metres of
    /// altitude error.
    pub climb_rate_lead: f64,
}

impl Default for Choices {
    fn default() -> Self {
        Choices {
            half_angle: 20f64.to_radians(),
            roll_filter_tau: 0.1,
            max_roll: 30f64.to_radians(),
            altitude_band: 8.0,
            climb_pitch: 4f64.to_radians(),
            pitch_percentage_min: 0.1,
            pitch_percentage_max: 0.9,
            throttle_share: 1.0,
            energy_weight: 1.0,
            climb_rate_lead: CLIMB_RATE_LEAD,
        }
    }
}

/// Lead (s) of the throttle's climb-rate term, k_thr_hdot = lead x k_thr_h: a sink of 1 m/s
/// asks the throttle of 2.2 m of altitude error, so a downdraft of light turbulence's vertical
/// gust sigma (0.77 m/s at 100 m, MIL-F-8785C) adds about a fifth of the throttle's range
/// before it has cost the 8 m at which the altitude error alone reaches full throttle. On the
/// tight triangle's sweep (5 seeds, 8 wind directions at 3.2 m/s, altitude-only loops) 0.1-0.2
/// per m/s (1.1-2.2 s) gave the smallest worst altitude error, 10.6-10.8 m against 11.1 m
/// without, 0.4 per m/s 12.2 m.
pub const CLIMB_RATE_LEAD: f64 = 2.2;

/// The longitudinal terms of the closed loop that are not optimised.
#[derive(Debug, Clone, Copy)]
pub struct Fixed {
    /// Throttle per metre of total-energy error (k_thr_h).
    pub k_thr: f64,
    /// Throttle per m/s of climb-rate error (k_thr_hdot).
    pub k_thr_hdot: f64,
    /// Metres of energy error per m/s of airspeed error: energy_weight V0 / g.
    pub kinetic: f64,
    /// Trim angle of attack (rad): the airspeed perturbation is cos(alpha) du + sin(alpha) dw.
    pub alpha: f64,
}

/// The design's result.
#[derive(Debug, Clone)]
pub struct Design {
    /// The designed gains with the fixed choices filled in.
    pub gains: Gains,
    /// The level trim the design linearized about.
    pub trim: Trim,
    /// Closed-loop eigenvalues (re, im) of the linear model with the gains.
    pub eigenvalues: Vec<(f64, f64)>,
    /// Open-loop eigenvalues of the same 10 plant states.
    pub open_loop: Vec<(f64, f64)>,
    /// Final value of the cost J (0 when every eigenvalue requirement is met, apart from the
    /// small regularisation term).
    pub cost: f64,
    /// d sigma / d theta at trim.
    pub sigma_slope: f64,
}

/// Number of loop gains the optimiser chooses.
pub const NK: usize = 7;

/// Signed gains from log-magnitudes.
fn gains_of(p: &[f64; NK], sign: &[f64; NK]) -> [f64; NK] {
    let mut k = [0.0; NK];
    for i in 0..NK {
        k[i] = sign[i] * p[i].exp();
    }
    k
}

/// Closed-loop matrix for K = (k_phi, ki_phi, k_psi, k_sigma, k_h, ki_h, k_roll_rate) and the
/// fixed longitudinal terms `fx`. The energy errors are taken at the true airspeed (the wind
/// estimate's dynamics are left out) and the climb rate at the true one (the altimeter
/// filter's lag left out): with e_h = -dh and e_V = -dV,
/// thr = k_thr (e_h + c e_V) + k_thr_hdot (-dh/dt), sigma_c = -(k_h e_b + ki_h I_b),
/// e_b = e_h - c e_V, c = `fx.kinetic`.
pub fn closed_loop(lin: &Linear, slope: f64, tau: f64, k: &[f64; NK], fx: &Fixed) -> M {
    let [k_phi, ki_phi, k_psi, k_sigma, k_h, ki_h, k_rate] = *k;
    let (u, w) = (0, 2);
    let (dv_du, dv_dw) = (fx.alpha.cos(), fx.alpha.sin());
    let mut a = M::zeros();
    a.fixed_view_mut::<10, 10>(0, 0).copy_from(&kept_plant(lin));
    let (f, ip, ih) = (10, 11, 12);
    let (th, psi, h, phi) = (7, 8, 9, 6);
    // de_sym = k_sigma (sigma_c - S dtheta), sigma_c below
    // de_asy (aero) = 0.75 (k_phi (-k_psi dpsi - phi_f) + ki_phi I_phi
    //                       + k_rate (phi - phi_f) / tau)
    // dh/dt as a row over the kept states (kinematic: no control enters it).
    let climb: Vec<f64> = KEEP.iter().map(|&c| lin.a[(KEEP[h], c)]).collect();
    for (i, &r) in KEEP.iter().enumerate() {
        let bs = lin.b[(r, 0)];
        let ba = lin.b[(r, 1)] * ASYMMETRIC_MIX;
        let bt = lin.b[(r, 3)];
        // thr = k_thr (-dh - c dV) - k_thr_hdot dh/dt
        a[(i, h)] += -bt * fx.k_thr;
        a[(i, u)] += -bt * fx.k_thr * fx.kinetic * dv_du;
        a[(i, w)] += -bt * fx.k_thr * fx.kinetic * dv_dw;
        for (j, c) in climb.iter().enumerate() {
            a[(i, j)] += -bt * fx.k_thr_hdot * c;
        }
        // sigma_c = k_h (dh - c dV) - ki_h I_b
        a[(i, h)] += bs * k_sigma * k_h;
        a[(i, u)] += -bs * k_sigma * k_h * fx.kinetic * dv_du;
        a[(i, w)] += -bs * k_sigma * k_h * fx.kinetic * dv_dw;
        a[(i, ih)] += -bs * k_sigma * ki_h;
        a[(i, th)] += -bs * k_sigma * slope;
        a[(i, psi)] += -ba * k_phi * k_psi;
        a[(i, f)] += -ba * k_phi;
        a[(i, ip)] += ba * ki_phi;
        a[(i, phi)] += ba * k_rate / tau;
        a[(i, f)] += -ba * k_rate / tau;
    }
    a[(f, phi)] = 1.0 / tau;
    a[(f, f)] = -1.0 / tau;
    a[(ip, psi)] = -k_psi;
    a[(ip, f)] = -1.0;
    // I_b' = e_b = -dh + c dV
    a[(ih, h)] = -1.0;
    a[(ih, u)] = fx.kinetic * dv_du;
    a[(ih, w)] = fx.kinetic * dv_dw;
    a
}

fn eigs(a: &M) -> Vec<(f64, f64)> {
    a.complex_eigenvalues()
        .iter()
        .map(|c| (c.re, c.im))
        .collect()
}

fn cost(ev: &[(f64, f64)], p: &[f64; NK], p0: &[f64; NK]) -> f64 {
    if ev.iter().any(|e| !e.0.is_finite()) {
        return f64::INFINITY;
    }
    let mut j = 0.0;
    let omega_osc = oscillation_omega_max();
    for &(re, im) in ev {
        let mag = re.hypot(im);
        let zeta = if mag > 0.0 { -re / mag } else { 1.0 };
        let omega_max = if im != 0.0 { omega_osc } else { OMEGA_MAX };
        j += (re + DECAY_MIN).max(0.0).powi(2)
            + 10.0 * (ZETA_MIN - zeta).max(0.0).powi(2)
            + (mag - omega_max).max(0.0).powi(2);
    }
    let reg: f64 = p.iter().zip(p0).map(|(a, b)| (a - b).powi(2)).sum();
    j + 1e-4 * reg
}

/// Nelder-Mead minimisation (standard coefficients) from `x0` with initial step `step`.
#[allow(clippy::needless_range_loop)]
pub fn nelder_mead<const N: usize>(
    f: impl Fn(&[f64; N]) -> f64,
    x0: [f64; N],
    step: f64,
    iters: usize,
) -> ([f64; N], f64) {
    let mut pts: Vec<([f64; N], f64)> = Vec::with_capacity(N + 1);
    pts.push((x0, f(&x0)));
    for i in 0..N {
        let mut x = x0;
        x[i] += step;
        pts.push((x, f(&x)));
    }
    for _ in 0..iters {
        pts.sort_by(|a, b| a.1.total_cmp(&b.1));
        let mut c = [0.0; N];
        for p in &pts[..N] {
            for i in 0..N {
                c[i] += p.0[i] / N as f64;
            }
        }
        let w = pts[N];
        let lerp = |t: f64| {
            let mut x = [0.0; N];
            for i in 0..N {
                x[i] = c[i] + t * (w.0[i] - c[i]);
            }
            x
        };
        let xr = lerp(-1.0);
        let fr = f(&xr);
        if fr < pts[0].1 {
            let xe = lerp(-2.0);
            let fe = f(&xe);
            pts[N] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < pts[N - 1].1 {
            pts[N] = (xr, fr);
        } else {
            let xc = if fr < w.1 { lerp(-0.5) } else { lerp(0.5) };
            let fc = f(&xc);
            if fc < w.1.min(fr) {
                pts[N] = (xc, fc);
            } else {
                let best = pts[0].0;
                for p in pts.iter_mut().skip(1) {
                    for i in 0..N {
                        p.0[i] = best[i] + 0.5 * (p.0[i] - best[i]);
                    }
                    p.1 = f(&p.0);
                }
            }
        }
    }
    pts.sort_by(|a, b| a.1.total_cmp(&b.1));
    pts[0]
}

/// Start magnitude of the roll-rate damping gain (rad of anti-symmetric elevator per rad/s):
/// about half the roll gain's start per rad, i.e. a damping time of half a second.
const ROLL_RATE_START: f64 = 0.1;

/// Pitch step of the horizon sensor's slope at trim (rad).
const PITCH_SLOPE_STEP: f64 = 1e-5;

/// Designs the gains at level flight at `speed`, `altitude`.
pub fn design(
    aircraft: &Aircraft,
    plant: &Plant,
    speed: f64,
    altitude: f64,
    ch: &Choices,
) -> Result<Design, String> {
    let cond = Condition::level(speed, altitude);
    let tr = trim(aircraft, plant, &cond).map_err(|e| format!("trim: {e}"))?;
    let lin = linearize(plant, &tr);
    let slope = central_derivative(
        |theta| pitch_percentage(theta, 0.0, ch.half_angle),
        tr.theta,
        PITCH_SLOPE_STEP,
    );
    // Signs from the control derivatives: roll acceleration per de_asy, pitch per de_sym.
    let sp = lin.b[(iy::P, 1)].signum();
    let sq = -lin.b[(iy::Q, 0)].signum();
    // Rate damping opposes the roll rate: the sign opposite to the roll gains'.
    let sign = [sp, sp, 1.0, sq, 1.0, 1.0, -sp];
    let k_thr = ch.throttle_share * (1.0 - tr.thr).max(0.0) / ch.altitude_band;
    let fx = Fixed {
        k_thr,
        k_thr_hdot: ch.climb_rate_lead * k_thr,
        kinetic: ch.energy_weight * speed / crate::G0,
        alpha: tr.alpha,
    };
    // Start: rough loop-closure magnitudes.
    let p0 = [
        0.2f64.ln(),
        0.1f64.ln(),
        1.0f64.ln(),
        1.0f64.ln(),
        0.02f64.ln(),
        0.004f64.ln(),
        ROLL_RATE_START.ln(),
    ];
    let f = |p: &[f64; NK]| {
        let k = gains_of(p, &sign);
        cost(
            &eigs(&closed_loop(&lin, slope, ch.roll_filter_tau, &k, &fx)),
            p,
            &p0,
        )
    };
    let mut k = gains_of(&multi_start(f, p0), &sign);
    k[5] = altitude_integral_floor(&k, |k| {
        eigs(&closed_loop(&lin, slope, ch.roll_filter_tau, k, &fx))
    });
    let fb = f(&k.map(|x| x.abs().ln()));
    let ev = eigs(&closed_loop(&lin, slope, ch.roll_filter_tau, &k, &fx));
    let open = open_loop_eigenvalues(&lin);
    // Coupling: symmetric elevator of a coordinated turn at max_roll over level.
    let mut bank = cond;
    bank.turn = Turn::Bank(ch.max_roll);
    let tb = trim(aircraft, plant, &bank).map_err(|e| format!("banked trim: {e}"))?;
    let k_phi_de = (tb.de_sym - tr.de_sym) / ch.max_roll;
    let k_thr_phi = (tb.thr - tr.thr) / ch.max_roll;
    let (k_thr_gamma, k_sigma_gamma) = climb_feedforward(aircraft, plant, &cond, &tr, ch)?;
    let sigma0 = pitch_percentage(tr.theta, 0.0, ch.half_angle);
    let climb = (sigma0 - pitch_percentage(tr.theta + ch.climb_pitch, 0.0, ch.half_angle)).abs();
    let gains = Gains {
        k_phi: k[0],
        ki_phi: k[1],
        roll_filter_tau: ch.roll_filter_tau,
        k_psi: k[2],
        max_roll: ch.max_roll,
        k_sigma: k[3],
        k_h: k[4],
        ki_h: k[5],
        altitude_band: ch.altitude_band,
        climb_pitch_percentage: climb,
        k_phi_de,
        pitch_percentage_min: ch.pitch_percentage_min,
        pitch_percentage_max: ch.pitch_percentage_max,
        k_thr_h: k_thr,
        l1_period: None,
        k_thr_gamma,
        k_sigma_gamma,
        k_thr_phi,
        k_roll_rate: k[6],
        energy_weight: ch.energy_weight,
        k_thr_hdot: fx.k_thr_hdot,
    };
    Ok(Design {
        gains,
        trim: tr,
        eigenvalues: ev,
        open_loop: open,
        cost: fb,
        sigma_slope: slope,
    })
}

/// The minimum of `f` from `p0` by multi-start Nelder-Mead: 12 deterministic starts spread
/// over two decades about p0, then two restarts from the best (Nelder-Mead stalls on a
/// max-type cost from a single start).
fn multi_start(f: impl Fn(&[f64; NK]) -> f64, p0: [f64; NK]) -> [f64; NK] {
    let mut rng = crate::numerics::rng::Rng::new(2026);
    let (mut best, mut fb) = nelder_mead(&f, p0, 0.7, 800);
    for _ in 0..12 {
        let mut s0 = p0;
        for v in s0.iter_mut() {
            *v += 4.6 * (rng.uniform() - 0.5) * 2.0;
        }
        let (b, v) = nelder_mead(&f, s0, 0.7, 600);
        if v < fb {
            best = b;
            fb = v;
        }
    }
    for _ in 0..2 {
        let (b, v) = nelder_mead(&f, best, 0.3, 1000);
        if v < fb {
            best = b;
            fb = v;
        }
    }
    best
}

/// The plant's A over the 10 states the design keeps ([`KEEP`]).
fn kept_plant(lin: &Linear) -> SMatrix<f64, 10, 10> {
    SMatrix::<f64, 10, 10>::from_fn(|i, j| lin.a[(KEEP[i], KEEP[j])])
}

/// Open-loop eigenvalues (re, im) of the 10 plant states the design keeps.
fn open_loop_eigenvalues(lin: &Linear) -> Vec<(f64, f64)> {
    kept_plant(lin)
        .complex_eigenvalues()
        .iter()
        .map(|c| (c.re, c.im))
        .collect()
}

/// Slowest decay rate (1/s) the altitude integrator's closed-loop mode is given after the
/// optimisation (a 67 s time constant), for gust rejection: with the altitude-only loops
/// (`energy_weight` and `climb_rate_lead` 0) the eigenvalue cost alone leaves it near
/// -0.005 1/s, where light turbulence at 100 m takes the AVCAAF 14 m off a ramped altitude
/// reference; with the energy terms the optimiser's own design decays faster (-0.35 1/s).
pub const ALTITUDE_INTEGRATOR_DECAY: f64 = 0.015;
/// Step factor of the search for the altitude integral gain.
const KI_H_STEP: f64 = 1.1;
/// Largest factor by which the search may raise the optimised altitude integral gain.
const KI_H_MAX_FACTOR: f64 = 20.0;

/// The altitude integral gain ki_h: the optimised one (`k[5]`), raised in steps of
/// [`KI_H_STEP`] until every closed-loop mode decays at [`ALTITUDE_INTEGRATOR_DECAY`] or faster
/// (at most [`KI_H_MAX_FACTOR`] times; every mode stays stable), `eigs_of` giving the
/// closed-loop eigenvalues of a gain set.
fn altitude_integral_floor(k: &[f64; NK], eigs_of: impl Fn(&[f64; NK]) -> Vec<(f64, f64)>) -> f64 {
    let slowest = |k: &[f64; NK]| {
        eigs_of(k)
            .iter()
            .map(|e| -e.0)
            .fold(f64::INFINITY, f64::min)
    };
    let mut best = *k;
    let mut trial = *k;
    while slowest(&best) < ALTITUDE_INTEGRATOR_DECAY
        && trial[5].abs() < KI_H_MAX_FACTOR * k[5].abs()
    {
        trial[5] *= KI_H_STEP;
        if slowest(&trial) > slowest(&best) {
            best = trial;
        }
    }
    best[5]
}

/// Flight-path angle (rad) of the climbing trim that gives the climb feedforward.
const CLIMB_TRIM_GAMMA: f64 = 0.05;

/// Climb feedforward (throttle, pitch percentage) per rad of flight-path angle: the
/// differences between a trim climbing at [`CLIMB_TRIM_GAMMA`] and the level trim `tr`.
fn climb_feedforward(
    aircraft: &Aircraft,
    plant: &Plant,
    level: &Condition,
    tr: &Trim,
    ch: &Choices,
) -> Result<(f64, f64), String> {
    let mut c = *level;
    c.gamma = CLIMB_TRIM_GAMMA;
    let tc = trim(aircraft, plant, &c).map_err(|e| format!("climbing trim: {e}"))?;
    let sigma = |theta: f64| pitch_percentage(theta, 0.0, ch.half_angle);
    Ok((
        (tc.thr - tr.thr) / CLIMB_TRIM_GAMMA,
        (sigma(tc.theta) - sigma(tr.theta)) / CLIMB_TRIM_GAMMA,
    ))
}

/// The gains file text, with the design's eigenvalues as a record.
pub fn gains_toml(d: &Design, aircraft_name: &str) -> String {
    let g = &d.gains;
    let mut s = String::new();
    s.push_str("# mavid autopilot gains: written by `mavid fly --design-gains`\n");
    s.push_str(&format!(
        "# design: multi-start Nelder-Mead on the 13-state closed-loop linear model at V = {} m/s,\n# h = {} m: decay >= {DECAY_MIN} 1/s, damping >= {ZETA_MIN}, |lambda| <= {OMEGA_MAX} rad/s,\n# oscillatory |lambda| <= {} rad/s (squared violations).\n",
        d.trim.condition.speed,
        d.trim.condition.altitude,
        oscillation_omega_max()
    ));
    s.push_str("format = \"mavid-gains\"\n\n[gains]\n");
    let rows = [
        ("k_phi", g.k_phi),
        ("ki_phi", g.ki_phi),
        ("roll_filter_tau", g.roll_filter_tau),
        ("k_psi", g.k_psi),
        ("max_roll", g.max_roll),
        ("k_sigma", g.k_sigma),
        ("k_h", g.k_h),
        ("ki_h", g.ki_h),
        ("altitude_band", g.altitude_band),
        ("climb_pitch_percentage", g.climb_pitch_percentage),
        ("k_phi_de", g.k_phi_de),
        ("pitch_percentage_min", g.pitch_percentage_min),
        ("pitch_percentage_max", g.pitch_percentage_max),
        ("k_thr_h", g.k_thr_h),
        ("k_thr_gamma", g.k_thr_gamma),
        ("k_sigma_gamma", g.k_sigma_gamma),
        ("k_thr_phi", g.k_thr_phi),
        ("k_roll_rate", g.k_roll_rate),
        ("energy_weight", g.energy_weight),
        ("k_thr_hdot", g.k_thr_hdot),
    ];
    for (k, v) in rows {
        s.push_str(&format!("{k} = {v:.6e}\n"));
    }
    s.push_str(&format!(
        "\n[design]\naircraft = \"{aircraft_name}\"\nspeed = {}\naltitude = {}\ncost = {:.6}\n",
        d.trim.condition.speed, d.trim.condition.altitude, d.cost
    ));
    let fmt = |v: &[(f64, f64)]| {
        v.iter()
            .map(|e| format!("[{:.4}, {:.4}]", e.0, e.1))
            .collect::<Vec<_>>()
            .join(", ")
    };
    s.push_str(&format!(
        "closed_loop_eigenvalues = [{}]\n",
        fmt(&d.eigenvalues)
    ));
    s.push_str(&format!(
        "open_loop_eigenvalues = [{}]\n",
        fmt(&d.open_loop)
    ));
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setup() -> (Aircraft, Plant) {
        let (a, _) = crate::model::load(std::path::Path::new("models/avcaaf.toml")).unwrap();
        let plant = Plant::new(&a, crate::environment::atmosphere::Atmosphere::Standard1976);
        (a, plant)
    }

    #[test]
    fn nelder_mead_finds_the_rosenbrock_minimum() {
        let f = |x: &[f64; 2]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        let (x, v) = nelder_mead(f, [-1.2, 1.0], 0.5, 2000);
        assert!(
            (x[0] - 1.0).abs() < 1e-4 && (x[1] - 1.0).abs() < 1e-4 && v < 1e-8,
            "{x:?}"
        );
    }

    #[test]
    fn shipped_gains_are_the_design_and_stabilise_the_unstable_spiral() {
        let (a, plant) = setup();
        let ch = Choices::default();
        let d = design(&a, &plant, 13.0, 50.0, &ch).unwrap();
        // The open loop has the +0.62 1/s spiral; every closed-loop mode decays.
        assert!(d
            .open_loop
            .iter()
            .any(|e| (e.0 - 0.62).abs() < 0.01 && e.1 == 0.0));
        assert_eq!(d.eigenvalues.len(), 13);
        // (The slowest, -0.015 1/s, is the altitude integrator: the throttle carries the fast
        // part of altitude hold.)
        assert!(
            d.eigenvalues.iter().all(|e| e.0 < -0.005),
            "{:?}",
            d.eigenvalues
        );
        // Pitch percentage falls with pitch: eq. 6.4's slope -1 / (2 tan(g) cos^2(theta)).
        let th = d.trim.theta;
        let s = -1.0 / (2.0 * ch.half_angle.tan() * th.cos().powi(2));
        assert!((d.sigma_slope - s).abs() < 1e-6);
        // Roll on de_asy: the AVCAAF's Cl_de_asy is negative, so are the roll gains.
        assert!(d.gains.k_phi < 0.0 && d.gains.ki_phi < 0.0 && d.gains.k_sigma > 0.0);
        // A turn needs up elevator: the coupling is negative.
        assert!(d.gains.k_phi_de < 0.0);
        let text = std::fs::read_to_string("gains/avcaaf.toml").unwrap();
        let shipped = Gains::from_toml(&text).unwrap();
        let rel = |a: f64, b: f64| ((a - b) / b).abs();
        assert!(
            rel(shipped.k_phi, d.gains.k_phi) < 1e-5,
            "{shipped:?} vs {:?}",
            d.gains
        );
        assert!(rel(shipped.ki_h, d.gains.ki_h) < 1e-5);
        assert!(rel(shipped.k_phi_de, d.gains.k_phi_de) < 1e-5);
        // Throttle: full at the edge of the 8 m band from the 0.284 trim.
        assert!((d.gains.k_thr_h - (1.0 - d.trim.thr) / 8.0).abs() < 1e-12);
        assert!(rel(shipped.k_thr_h, d.gains.k_thr_h) < 1e-5);
        // The altitude integrator's floor: every mode decays at 0.015 1/s or faster.
        assert!(d
            .eigenvalues
            .iter()
            .all(|e| e.0 <= -ALTITUDE_INTEGRATOR_DECAY));
        assert!(rel(shipped.ki_h, d.gains.ki_h) < 1e-5);
        // Feedforward from trims: a climb needs throttle and nose up (less ground in view),
        // a 30 deg turn more throttle.
        assert!(d.gains.k_thr_gamma > 0.0 && d.gains.k_sigma_gamma < 0.0);
        assert!(d.gains.k_thr_phi > 0.0);
        assert!(rel(shipped.k_thr_gamma, d.gains.k_thr_gamma) < 1e-5);
        assert!(rel(shipped.k_thr_phi, d.gains.k_thr_phi) < 1e-5);
        assert_eq!(shipped.l1_period, None);
        // Roll-rate damping: damps the roll the same way as the roll gain (the opposite sign
        // per rad/s), and within the servo-rate bound on oscillatory modes the eigenvalue
        // requirements ask for almost none of it.
        assert!(d.gains.k_roll_rate >= 0.0 && d.gains.k_roll_rate < 1e-3);
        assert!((shipped.k_roll_rate - d.gains.k_roll_rate).abs() < 1e-8);
        let omega = oscillation_omega_max();
        assert!((omega - 13.0).abs() < 1e-12);
        assert!(d
            .eigenvalues
            .iter()
            .all(|e| e.1 == 0.0 || e.0.hypot(e.1) <= omega + 0.1));
    }
}
