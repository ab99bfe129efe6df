//! Lateral path-following guidance and the leg geometry the mission's sequencer shares with it.
//!
//! Positions and velocities are horizontal NED pairs (north, east) in m and m/s. A leg runs
//! from `a` (the previous waypoint, or the start) to `b` (the waypoint flown to). Cross-track
//! distances are positive to the RIGHT of the leg; a positive lateral acceleration turns right
//! (positive bank), as the conventions' body y axis.
//!
//! The L1 law is the nonlinear guidance of S. Park, J. Deyst and J. P. How, "A New Nonlinear
//! Guidance Logic for Trajectory Tracking", AIAA GNC 2004 (eq. 1: a = 2 V^2 / L1 sin(eta)), in
//! the form ArduPilot's `AP_L1_Control::update_waypoint` flies it: the L1 distance from a
//! period T and damping zeta, L1 = zeta T Vg / pi, and the gain K = 4 zeta^2 in
//! a = K Vg^2 / L1 sin(eta), so the linearized cross-track dynamics have the period T and the
//! damping zeta. Working with the GPS ground velocity (course and ground speed) makes the law
//! compensate the wind: it steers the ground track, not the heading.

use serde::Deserialize;
use std::f64::consts::{FRAC_PI_2, PI};

/// Default L1 period T (s) when neither the mission nor the gains give one: a guidance natural
/// frequency 2 pi / T = 0.79 rad/s, near the designed AVCAAF closed loop's lateral modes
/// (about 0.8 rad/s); 6, 10 and 12 s flew the tight triangle no better (docs/closed_loop.md).
pub const DEFAULT_L1_PERIOD: f64 = 8.0;
/// Default L1 damping ratio zeta (ArduPilot's NAVL1_DAMPING default).
pub const DEFAULT_L1_DAMPING: f64 = 0.75;
/// Largest sine of the angle to the L1 point from the cross-track error alone (Nu1): a track
/// captured from far away at 45 deg, as AP_L1_Control.
const MAX_SIN_NU1: f64 = std::f64::consts::FRAC_1_SQRT_2;
/// Behind the leg's start by more than L1 and outside a +-135 deg cone about the leg: fly to
/// the leg's start first (cos 135 deg, AP_L1_Control).
const BEHIND_COS: f64 = -std::f64::consts::FRAC_1_SQRT_2;
/// |eta| beyond which the turn direction is kept from the last update (the target almost
/// straight behind: no flip-flopping between left and right turns), rad.
const INDECISION_ETA: f64 = 0.9 * PI;
/// Smallest ground speed the law divides by (m/s).
const MIN_GROUND_SPEED: f64 = 1.0;
/// Smallest L1 distance (m).
const MIN_L1_DISTANCE: f64 = 1.0;
/// Share of a leg's length the turn anticipation may take at most at each end, so the
/// anticipated turns at the two ends of a short leg cannot overlap.
const MAX_TURN_SHARE: f64 = 0.5;

/// The lateral guidance law a mission flies (`[guidance] law`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Law {
    /// Path following (the default): the L1 law on the leg between waypoints, the turn onto
    /// the next leg started before the waypoint, the altitude reference ramped along the leg.
    #[default]
    L1,
    /// The thesis' heading-to-waypoint law (Figure 1-6): roll command = k_psi times the error
    /// between the bearing to the waypoint and the GPS heading; a waypoint is reached inside its
    /// radius only and its altitude is commanded from the start of its leg.
    Heading,
}

/// `[guidance]` of a mission: the law and the L1 law's parameters (each optional).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Guidance {
    /// The law; "l1" when absent.
    #[serde(default)]
    pub law: Law,
    /// L1 period T (s); absent: the gains' `l1_period`, else `DEFAULT_L1_PERIOD`.
    pub period: Option<f64>,
    /// L1 damping ratio zeta; absent: `DEFAULT_L1_DAMPING`.
    pub damping: Option<f64>,
}

impl Guidance {
    /// Errors when a given period or damping is not positive and finite.
    pub fn check(&self) -> Result<(), String> {
        for (name, v) in [("period", self.period), ("damping", self.damping)] {
            if let Some(x) = v {
                if !(x.is_finite() && x > 0.0) {
                    return Err(format!("[guidance] {name} must be positive and finite"));
                }
            }
        }
        Ok(())
    }
}

/// How the mission's sequencer treats the legs: what counts a waypoint reached and which
/// altitude the flight is held to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PathMode {
    /// The thesis' rule: reached inside the radius; the target waypoint's altitude throughout
    /// its leg.
    Waypoints,
    /// Path following: reached inside the radius OR past the leg's end (the line across the
    /// leg `turn_distance` before the waypoint, with turn radius V^2 / (g tan(bank)) at this
    /// bank, rad); the altitude reference ramped along the leg (`altitude_reference`).
    Legs {
        /// Bank angle (rad) of the anticipated turn: the roll-command limit.
        bank: f64,
    },
}

/// Where a point lies relative to a leg.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegPosition {
    /// Distance along the leg from `a` (m; negative before `a`).
    pub along: f64,
    /// Distance from the leg's line, positive to the right (m).
    pub cross: f64,
    /// Leg length |b - a| (m).
    pub length: f64,
    /// Unit vector from `a` to `b` (north, east); north when `a` and `b` coincide.
    pub unit: (f64, f64),
}

/// `p` relative to the leg from `a` to `b` (all (north, east), m).
pub fn leg_position(a: (f64, f64), b: (f64, f64), p: (f64, f64)) -> LegPosition {
    let (dn, de) = (b.0 - a.0, b.1 - a.1);
    let length = dn.hypot(de);
    let unit = if length > 1e-9 {
        (dn / length, de / length)
    } else {
        (1.0, 0.0)
    };
    let (rn, re) = (p.0 - a.0, p.1 - a.1);
    LegPosition {
        along: rn * unit.0 + re * unit.1,
        cross: unit.0 * re - unit.1 * rn,
        length,
        unit,
    }
}

/// Distance (m) from `p` to the segment from `a` to `b`.
pub fn segment_distance(a: (f64, f64), b: (f64, f64), p: (f64, f64)) -> f64 {
    let l = leg_position(a, b, p);
    let s = l.along.clamp(0.0, l.length);
    (p.0 - (a.0 + s * l.unit.0)).hypot(p.1 - (a.1 + s * l.unit.1))
}

/// Turn radius (m) at ground speed `vg` (m/s) and bank `bank` (rad): R = V^2 / (g tan(bank)).
pub fn turn_radius(vg: f64, bank: f64) -> f64 {
    vg * vg / (crate::G0 * bank.tan())
}

/// Turn anticipation (m): how far before the waypoint joining the legs `a -> b` and
/// `b -> c` the turn onto `b -> c` starts, R tan(dchi / 2) for a turn of dchi at radius
/// [`turn_radius`] (the tangent point of the circle that touches both legs), at most
/// [`MAX_TURN_SHARE`] of either leg.
pub fn turn_distance(a: (f64, f64), b: (f64, f64), c: (f64, f64), vg: f64, bank: f64) -> f64 {
    let l_in = leg_position(a, b, b);
    let l_out = leg_position(b, c, c);
    if l_in.length < 1e-9 || l_out.length < 1e-9 {
        return 0.0;
    }
    let cos_turn = l_in.unit.0 * l_out.unit.0 + l_in.unit.1 * l_out.unit.1;
    let turn = cos_turn.clamp(-1.0, 1.0).acos();
    let d = turn_radius(vg, bank) * (0.5 * turn).tan();
    d.min(MAX_TURN_SHARE * l_in.length.min(l_out.length))
}

/// The altitude reference (m) at `along` m along a leg whose end is `end` m from its start:
/// ramped linearly from `from` (the previous waypoint's or the start's altitude) at the
/// leg's start to `to` (the target's) at its end, held outside. Returns it with its gradient
/// dh/ds (m per m along the leg; 0 outside the ramp).
pub fn altitude_reference(from: f64, to: f64, along: f64, end: f64) -> (f64, f64) {
    if end <= 1e-9 {
        return (to, 0.0);
    }
    let s = along / end;
    if s <= 0.0 {
        (from, 0.0)
    } else if s >= 1.0 {
        (to, 0.0)
    } else {
        (from + s * (to - from), (to - from) / end)
    }
}

/// The L1 law's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct L1 {
    /// Period T (s).
    pub period: f64,
    /// Damping ratio zeta.
    pub damping: f64,
}

/// Angle (rad, -pi..pi) from vector `v` to vector `w`, positive when `w` is to the right.
fn angle_to(v: (f64, f64), w: (f64, f64)) -> f64 {
    (v.0 * w.1 - v.1 * w.0).atan2(v.0 * w.0 + v.1 * w.1)
}

impl L1 {
    /// L1 distance (m) at ground speed `vg`: zeta T Vg / pi (AP_L1_Control).
    pub fn distance(&self, vg: f64) -> f64 {
        (self.damping * self.period * vg / PI).max(MIN_L1_DISTANCE)
    }

    /// Angle eta (rad) from the ground velocity `vel` to the L1 point: on the leg `a -> b`
    /// (Nu1 + Nu2 of AP_L1_Control, with Nu1 from the cross-track error limited to 45 deg),
    /// or to `a` itself when the aircraft is more than L1 behind the leg's start. Positive:
    /// the L1 point is to the right.
    pub fn eta(&self, a: (f64, f64), b: (f64, f64), p: (f64, f64), vel: (f64, f64)) -> f64 {
        let vg = vel.0.hypot(vel.1).max(MIN_GROUND_SPEED);
        let l1 = self.distance(vg);
        let leg = leg_position(a, b, p);
        let to_a = (a.0 - p.0, a.1 - p.1);
        let dist_a = to_a.0.hypot(to_a.1);
        if dist_a > l1 && leg.along / dist_a.max(1.0) < BEHIND_COS {
            return angle_to(vel, to_a);
        }
        let nu2 = angle_to(leg.unit, vel);
        let nu1 = (leg.cross / l1).clamp(-MAX_SIN_NU1, MAX_SIN_NU1).asin();
        -(nu1 + nu2)
    }

    /// Lateral acceleration command (m/s^2, positive right) from eta (rad) at ground speed
    /// `vg`: a = 4 zeta^2 Vg^2 / L1 sin(eta), eta limited to +-90 deg (Park/Deyst/How eq. 1
    /// with ArduPilot's gain).
    pub fn acceleration(&self, eta: f64, vg: f64) -> f64 {
        let vg = vg.max(MIN_GROUND_SPEED);
        let k = 4.0 * self.damping * self.damping;
        k * vg * vg / self.distance(vg) * eta.clamp(-FRAC_PI_2, FRAC_PI_2).sin()
    }
}

/// eta with the turn direction kept from `last` when both point almost straight behind
/// (|eta| > [`INDECISION_ETA`]) on opposite sides (AP_L1_Control::_prevent_indecision).
pub fn keep_turn_direction(eta: f64, last: f64) -> f64 {
    if eta.abs() > INDECISION_ETA && last.abs() > INDECISION_ETA && eta * last < 0.0 {
        last
    } else {
        eta
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leg_geometry_and_turn_anticipation() {
        // Leg north; a point 3 m east (right) and 10 m along.
        let l = leg_position((0.0, 0.0), (100.0, 0.0), (10.0, 3.0));
        assert!((l.along - 10.0).abs() < 1e-12 && (l.cross - 3.0).abs() < 1e-12);
        assert!((segment_distance((0.0, 0.0), (100.0, 0.0), (110.0, 0.0)) - 10.0).abs() < 1e-12);
        // 13 m/s at 30 deg: R = 29.85 m; a 90 deg turn starts R before the corner, a 120 deg
        // turn R tan(60 deg) before it.
        let r = turn_radius(13.0, 30f64.to_radians());
        assert!((r - 29.85).abs() < 0.01, "{r}");
        let d90 = turn_distance(
            (0.0, 0.0),
            (200.0, 0.0),
            (200.0, 200.0),
            13.0,
            std::f64::consts::FRAC_PI_6,
        );
        assert!((d90 - r).abs() < 0.01, "{d90}");
        let c = (200.0 - 200.0 * 0.5, 200.0 * 0.75f64.sqrt());
        let d120 = turn_distance(
            (0.0, 0.0),
            (200.0, 0.0),
            c,
            13.0,
            std::f64::consts::FRAC_PI_6,
        );
        assert!((d120 - r * 3f64.sqrt()).abs() < 0.02, "{d120}");
        // A straight continuation needs none.
        assert!(turn_distance((0.0, 0.0), (1.0, 0.0), (2.0, 0.0), 13.0, 0.5) < 1e-6);
    }

    #[test]
    fn altitude_ramps_along_the_leg() {
        assert_eq!(altitude_reference(100.0, 110.0, -5.0, 100.0), (100.0, 0.0));
        let (h, g) = altitude_reference(100.0, 110.0, 25.0, 100.0);
        assert!((h - 102.5).abs() < 1e-12 && (g - 0.1).abs() < 1e-12);
        assert_eq!(altitude_reference(100.0, 110.0, 120.0, 100.0), (110.0, 0.0));
    }

    #[test]
    fn l1_turns_toward_the_leg_and_damps_the_approach() {
        let g = L1 {
            period: 8.0,
            damping: 0.75,
        };
        let (a, b) = ((0.0, 0.0), (200.0, 0.0));
        // On the line, flying along it: no command.
        assert!(g.eta(a, b, (50.0, 0.0), (13.0, 0.0)).abs() < 1e-12);
        // Right of the leg, flying parallel: turn left; heading toward it at the capture
        // angle: the two terms cancel.
        assert!(g.eta(a, b, (50.0, 5.0), (13.0, 0.0)) < 0.0);
        let l1 = g.distance(13.0);
        let x = 0.5 * l1;
        let nu1 = (0.5f64).asin();
        let v = (13.0 * nu1.cos(), -13.0 * nu1.sin());
        assert!(g.eta(a, b, (50.0, x), v).abs() < 1e-9);
        // Crosswind: a ground track along the leg needs no command whatever the heading.
        assert!(g.eta(a, b, (50.0, 0.0), (12.0, 0.0)).abs() < 1e-12);
        // Linearized: ydot' = -K Vg^2 / L1^2 y - K Vg / L1 ydot, with K Vg^2 / L1^2 =
        // (2 pi / T)^2 and K Vg / L1 = 2 zeta (2 pi / T): natural frequency 2 pi / T.
        let acc = g.acceleration(g.eta(a, b, (50.0, 0.01), (13.0, 0.0)), 13.0);
        let wn = 2.0 * PI / 8.0;
        assert!((acc / 0.01 + wn * wn).abs() < 1e-4 * wn * wn, "{acc}");
        let acc_v = g.acceleration(g.eta(a, b, (50.0, 0.0), (13.0, 0.01)), 13.0);
        assert!((acc_v / 0.01 + 2.0 * 0.75 * wn).abs() < 1e-4, "{acc_v}");
        // Far behind the leg's start: fly to it.
        let e = g.eta(a, b, (-100.0, 0.0), (-13.0, 0.0));
        assert!((e.abs() - PI).abs() < 1e-9);
        assert_eq!(keep_turn_direction(-3.0, 3.0), 3.0);
        assert_eq!(keep_turn_direction(0.2, 3.0), 0.2);
    }
}
