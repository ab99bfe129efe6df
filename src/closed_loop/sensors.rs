//! The AVCAAF sensors of thesis section 6.1: the nose camera's pitch percentage and horizon roll
//! angle, the 1 Hz GPS with 50 Hz estimates between fixes, and the 8-bit altimeter.

use crate::dynamics::state::{euler_from_quat, State};
use crate::numerics::rng::Rng;
use std::f64::consts::PI;

/// One meter per minute of arc of latitude: 1852 m, the nautical mile. The thesis' eqs.
/// 6.12-6.13 print 1582, the same digits swapped; 1852 is the right figure.
pub const METERS_PER_LAT_MINUTE: f64 = 1852.0;

/// Fraction (0..1) of the 4:3 image below the horizon ("ground"), exact for any attitude whose
/// camera still looks forward (|theta| < 90 deg; any roll).
///
/// Camera along body x, pinhole at unit distance D = 1; image x to the right wing, y up. The
/// image is the rectangle |x| <= 4/3 tan(g), |y| <= tan(g), with g the camera's *vertical*
/// half-angle, so at zero roll this is eq. 6.4 as printed: 1/2 - tan(theta) / (2 tan(g)). (The
/// thesis draws the rectangle inside the circle of radius D tan(g'), 4/5 and 3/5 of it wide and
/// high, i.e. g' is the diagonal half-angle: tan(g) = 3/5 tan(g').)
///
/// A ray (1, x, -y) in body axes points at the ground when its NED down component is positive:
/// -sin(theta) + cos(theta) (x sin(phi) - y cos(phi)) > 0, i.e. x sin(phi) - y cos(phi) >
/// tan(theta). The rectangle is clipped by that half-plane (Sutherland-Hodgman) and the area
/// taken by the shoelace formula. With the right wing down (phi > 0) the ground is to the lower
/// right; the thesis' Figure 6-6 (ground lower left at +25 deg) uses its left-wing b2 axis.
pub fn pitch_percentage(theta: f64, phi: f64, half_angle: f64) -> f64 {
    let hh = half_angle.tan();
    let hw = hh * 4.0 / 3.0;
    let rect = [(-hw, -hh), (hw, -hh), (hw, hh), (-hw, hh)];
    let (s, c) = phi.sin_cos();
    let t = theta.tan();
    // g(x, y) > 0 on the ground side.
    let g = |p: (f64, f64)| p.0 * s - p.1 * c - t;
    let mut poly: Vec<(f64, f64)> = Vec::with_capacity(6);
    for i in 0..4 {
        let a = rect[i];
        let b = rect[(i + 1) % 4];
        let (ga, gb) = (g(a), g(b));
        if ga >= 0.0 {
            poly.push(a);
        }
        if (ga >= 0.0) != (gb >= 0.0) {
            let f = ga / (ga - gb);
            poly.push((a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1)));
        }
    }
    polygon_area(&poly) / (4.0 * hw * hh)
}

/// Area of a simple polygon (shoelace).
pub fn polygon_area(p: &[(f64, f64)]) -> f64 {
    let n = p.len();
    if n < 3 {
        return 0.0;
    }
    let mut a = 0.0;
    for i in 0..n {
        let (x0, y0) = p[i];
        let (x1, y1) = p[(i + 1) % n];
        a += x0 * y1 - x1 * y0;
    }
    0.5 * a.abs()
}

/// The horizon's roll angle in the image (any pitch): the horizon line
/// x sin(phi) - y cos(phi) = tan(theta) has direction (cos phi, sin phi), so the vision processing reads the roll angle directly.
pub fn horizon_roll(phi: f64) -> f64 {
    let (s, c) = phi.sin_cos();
    s.atan2(c)
}

/// Noise standard deviations (0 = none).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct Noise {
    /// Pitch percentage noise (fraction).
    pub pitch_percentage: f64,
    /// Horizon roll noise (rad).
    pub roll: f64,
    /// GPS horizontal position noise (m, each axis).
    pub gps: f64,
    /// Altimeter noise (m, before quantization).
    pub altimeter: f64,
}

/// What the controller receives at each of its updates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurements {
    /// Time of the update (s).
    pub t: f64,
    /// Camera pitch percentage (0..1).
    pub pitch_percentage: f64,
    /// Horizon roll angle (rad).
    pub roll: f64,
    /// Position estimate north, east (m from home), updated at the controller rate.
    pub north: f64,
    /// Position estimate east (m from home): the last fix, dead-reckoned since.
    pub east: f64,
    /// Heading estimate (rad, 0..2 pi): the GPS course over the ground (the chord between
    /// fixes), dead-reckoned between them.
    pub heading: f64,
    /// Ground speed estimate (m/s): the chord between the last two GPS fixes over their
    /// interval (the start speed before the second fix).
    pub ground_speed: f64,
    /// Altimeter reading (m, integer counts).
    pub altitude: f64,
    /// Latitude of the latest GPS fix (deg).
    pub lat: f64,
    /// Longitude of the latest GPS fix (deg).
    pub lon: f64,
}

/// The sensor suite as a swappable part.
pub trait Sensors {
    /// Measurements at time `t` of the plant state `x` (`airspeed` is the air-relative speed).
    fn measure(&mut self, t: f64, x: &State, airspeed: f64) -> Measurements;
}

/// The AVCAAF sensors: camera, GPS and altimeter.
#[derive(Debug, Clone)]
pub struct AvcaafSensors {
    /// Camera vertical half-angle (rad).
    pub half_angle: f64,
    /// Latitude of the home point, the NED origin (deg).
    pub home_lat: f64,
    /// Longitude of the home point (deg).
    pub home_lon: f64,
    /// GPS period (s).
    pub gps_period: f64,
    /// Standard deviations of the noise on each sensor.
    pub noise: Noise,
    rng: Rng,
    /// Initial altimeter reading (counts) and the start's z.
    alt0: f64,
    z0: f64,
    last_fix: Option<Fix>,
    prev_fix: Option<Fix>,
    /// Dead-reckoned estimate since the last fix.
    est_n: f64,
    est_e: f64,
    est_psi: f64,
    ground_speed: f64,
    last_t: f64,
}

#[derive(Debug, Clone, Copy)]
struct Fix {
    t: f64,
    n: f64,
    e: f64,
}

impl AvcaafSensors {
    /// Sensors for a flight starting at state `x0` (altitude -z): the altimeter reads the
    /// start altitude then, the GPS is told the start heading and speed before its first fix.
    pub fn new(x0: &State, speed: f64, half_angle: f64, noise: Noise, seed: u64) -> Self {
        let alt0 = (-x0.pos[2]).round().clamp(0.0, 255.0);
        let psi = euler_from_quat(&x0.quat)[2];
        AvcaafSensors {
            half_angle,
            home_lat: 29.6436,
            home_lon: -82.3549,
            gps_period: 1.0,
            noise,
            rng: Rng::new(seed),
            alt0,
            z0: x0.pos[2],
            last_fix: None,
            prev_fix: None,
            est_n: x0.pos[0],
            est_e: x0.pos[1],
            est_psi: psi,
            ground_speed: speed,
            last_t: f64::NAN,
        }
    }

    /// Latitude and longitude (deg) of a NED position about the home point (eqs. 6.12-6.13
    /// with 1852 m per minute).
    pub fn lat_lon(&self, n: f64, e: f64) -> (f64, f64) {
        let lat = self.home_lat + n / METERS_PER_LAT_MINUTE / 60.0;
        let lon =
            self.home_lon + e / (METERS_PER_LAT_MINUTE * self.home_lat.to_radians().cos()) / 60.0;
        (lat, lon)
    }

    /// NED north, east (m) of a latitude and longitude: the inverse of [`Self::lat_lon`].
    pub fn north_east(&self, lat: f64, lon: f64) -> (f64, f64) {
        let n = (lat - self.home_lat) * 60.0 * METERS_PER_LAT_MINUTE;
        let e =
            (lon - self.home_lon) * 60.0 * METERS_PER_LAT_MINUTE * self.home_lat.to_radians().cos();
        (n, e)
    }

    /// 8-bit altimeter: initial reading minus the change in z, one meter per count, 0..255.
    pub fn altimeter(&mut self, z: f64) -> f64 {
        let noise = self.noise.altimeter * self.rng.normal();
        (self.alt0 - (z - self.z0) + noise)
            .round()
            .clamp(0.0, 255.0)
    }
}

impl Sensors for AvcaafSensors {
    fn measure(&mut self, t: f64, x: &State, _airspeed: f64) -> Measurements {
        let [phi, theta, _psi] = euler_from_quat(&x.quat);
        let sigma = (pitch_percentage(theta, phi, self.half_angle)
            + self.noise.pitch_percentage * self.rng.normal())
        .clamp(0.0, 1.0);
        let roll = horizon_roll(phi) + self.noise.roll * self.rng.normal();
        let dt = if self.last_t.is_finite() {
            t - self.last_t
        } else {
            0.0
        };
        self.last_t = t;
        // Between fixes: heading from the coordinated-turn rate of the measured roll,
        // position along it at the ground speed of the last two fixes.
        let g = crate::G0;
        let v = self.ground_speed.max(1.0);
        self.est_psi += g / v * roll.tan() * dt;
        self.est_n += v * self.est_psi.cos() * dt;
        self.est_e += v * self.est_psi.sin() * dt;
        let due = match self.last_fix {
            None => true,
            Some(f) => t - f.t >= self.gps_period - 1e-9,
        };
        if due {
            // The receiver reports lat/lon; the ground station converts back to metres.
            let gn = x.pos[0] + self.noise.gps * self.rng.normal();
            let ge = x.pos[1] + self.noise.gps * self.rng.normal();
            let (lat, lon) = self.lat_lon(gn, ge);
            let (n, e) = self.north_east(lat, lon);
            let fix = Fix { t, n, e };
            self.prev_fix = self.last_fix;
            self.last_fix = Some(fix);
            if let Some(p) = self.prev_fix {
                let (dn, de) = (n - p.n, e - p.e);
                let d = dn.hypot(de);
                if d > 1e-6 {
                    // The chord's heading is the track half a period ago: carry it forward.
                    let chord = de.atan2(dn);
                    let half = 0.5 * (t - p.t);
                    self.est_psi = chord + g / v * roll.tan() * half;
                    self.ground_speed = d / (t - p.t);
                }
            }
            self.est_n = n;
            self.est_e = e;
        }
        let fix = self.last_fix.expect("a fix was taken");
        let (lat, lon) = self.lat_lon(fix.n, fix.e);
        Measurements {
            t,
            pitch_percentage: sigma,
            roll,
            north: self.est_n,
            east: self.est_e,
            heading: self.est_psi.rem_euclid(2.0 * PI),
            ground_speed: self.ground_speed,
            altitude: self.altimeter(x.pos[2]),
            lat,
            lon,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_roll_is_eq_6_4_and_level_is_half() {
        let g = 20f64.to_radians();
        for th in [-15.0f64, -5.0, 0.0, 3.0, 12.0] {
            let t = th.to_radians();
            let eq64 = 0.5 - t.tan() / (2.0 * g.tan());
            assert!((pitch_percentage(t, 0.0, g) - eq64).abs() < 1e-12, "{th}");
        }
        assert!((pitch_percentage(0.0, 0.7, g) - 0.5).abs() < 1e-12);
        // Horizon out of view: all sky, all ground.
        assert_eq!(pitch_percentage(30f64.to_radians(), 0.0, g), 0.0);
        assert_eq!(pitch_percentage(-30f64.to_radians(), 0.0, g), 1.0);
    }

    #[test]
    fn symmetric_in_roll_and_defined_to_90_deg() {
        let g = 25f64.to_radians();
        for th in [-20.0f64, -4.0, 6.0, 14.0] {
            for ph in [5.0f64, 30.0, 60.0, 89.0, 90.0] {
                let (t, p) = (th.to_radians(), ph.to_radians());
                let a = pitch_percentage(t, p, g);
                let b = pitch_percentage(t, -p, g);
                assert!((a - b).abs() < 1e-12 && (0.0..=1.0).contains(&a));
            }
        }
        // At 90 deg roll the horizon is vertical: the ground is the part right of
        // x = tan(theta) (right wing down), independent of the image height.
        let (t, hw) = (0.1f64, g.tan() * 4.0 / 3.0);
        let v = pitch_percentage(t, std::f64::consts::FRAC_PI_2, g);
        assert!((v - (hw - t.tan()) / (2.0 * hw)).abs() < 1e-12);
    }

    #[test]
    fn figure_6_6_horizon_at_10_deg_pitch_25_deg_roll() {
        // Figure 6-6: D = 1, image 0.8 x 0.6 (D tan(g') = 0.5, diagonal half-angle), so
        // tan(g) = 0.3. Thesis eqs. 6.5-6.10 (roll taken positive, ground lower left):
        // B on the bottom edge (6.9), C on the left edge (6.10).
        let (t, p) = (10f64.to_radians(), 25f64.to_radians());
        let g = 0.3f64.atan();
        let (d, sp, cp) = (t.tan(), p.sin(), p.cos());
        let a = (-d * sp, -d * cp);
        let s_right = (0.4 + d * sp) / cp;
        let s_bottom = (0.3 - d * cp) / sp;
        let s = s_right.min(s_bottom);
        assert_eq!(s, s_bottom);
        let pp = (0.4 - d * sp) / cp;
        let b = (a.0 + s * cp, a.1 - s * sp);
        let c = (a.0 - pp * cp, a.1 + pp * sp);
        assert!((b.1 + 0.3).abs() < 1e-12 && (c.0 + 0.4).abs() < 1e-12);
        let tri = 0.5 * (b.0 + 0.4) * (c.1 + 0.3);
        let expect = tri / 0.48;
        // Thesis' ground is lower left at +25 deg; with the right wing down it is lower right:
        // the same area either way.
        let got = pitch_percentage(t, p, g);
        assert!((got - expect).abs() < 1e-12, "{got} vs {expect}");
        assert!((got - 0.1904).abs() < 5e-4, "{got}");
        assert!((horizon_roll(p) - p).abs() < 1e-15);
    }

    #[test]
    fn gps_uses_the_nautical_mile_and_round_trips() {
        let x = State {
            pos: nalgebra::Vector3::new(0.0, 0.0, -50.0),
            vel: nalgebra::Vector3::new(13.0, 0.0, 0.0),
            quat: [1.0, 0.0, 0.0, 0.0],
            omega: nalgebra::Vector3::zeros(),
        };
        let mut s = AvcaafSensors::new(&x, 13.0, 0.4, Noise::default(), 1);
        let (lat, lon) = s.lat_lon(1852.0, 0.0);
        assert!((lat - s.home_lat - 1.0 / 60.0).abs() < 1e-12 && lon == s.home_lon);
        let (n, e) = s.north_east(s.lat_lon(120.0, -340.0).0, s.lat_lon(120.0, -340.0).1);
        assert!((n - 120.0).abs() < 1e-6 && (e + 340.0).abs() < 1e-6);
        // Altimeter: 50 counts at the start, +1 count per metre climbed, 8 bits.
        assert_eq!(s.altimeter(-50.0), 50.0);
        assert_eq!(s.altimeter(-62.4), 62.0);
        assert_eq!(s.altimeter(-400.0), 255.0);
        assert_eq!(s.altimeter(10.0), 0.0);
    }

    #[test]
    fn gps_heading_from_successive_fixes_and_estimates_between() {
        // Straight flight at 13 m/s on heading 60 deg, first fix at t = 0.
        let psi = 60f64.to_radians();
        let mut x = State {
            pos: nalgebra::Vector3::new(0.0, 0.0, -50.0),
            vel: nalgebra::Vector3::new(13.0, 0.0, 0.0),
            quat: crate::dynamics::state::quat_from_euler(0.0, 0.0, psi),
            omega: nalgebra::Vector3::zeros(),
        };
        let mut s = AvcaafSensors::new(&x, 10.0, 0.4, Noise::default(), 1);
        let mut m = s.measure(0.0, &x, 13.0);
        for k in 1..=75 {
            let t = k as f64 * 0.02;
            x.pos[0] = 13.0 * t * psi.cos();
            x.pos[1] = 13.0 * t * psi.sin();
            m = s.measure(t, &x, 13.0);
        }
        // After the second fix (t = 1): heading and ground speed from the chord, and the
        // estimate half a second later is on the true track.
        assert!((m.heading - psi).abs() < 1e-9);
        assert!((m.north - x.pos[0]).abs() < 1e-6 && (m.east - x.pos[1]).abs() < 1e-6);
    }
}
