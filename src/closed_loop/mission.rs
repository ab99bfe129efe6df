//! Missions (TOML): `laps`, `[start]`, `[[waypoint]]`, optional `[wind]`, `[guidance]` and
//! `seed`.

use serde::Deserialize;

/// `[start]`: where and how the flight begins, trimmed in level flight.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Start {
    /// North position (m).
    pub north: f64,
    /// East position (m).
    pub east: f64,
    /// Altitude (m, positive up), above 0.
    pub altitude: f64,
    /// True airspeed of the start trim (m/s), above 0.
    pub speed: f64,
    /// Heading (degrees from north, positive toward east), degrees as the file gives it.
    pub heading_deg: f64,
}

/// One `[[waypoint]]`: a circle to fly through, at an altitude to hold on the way.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Waypoint {
    /// North position of the centre (m).
    pub north: f64,
    /// East position of the centre (m).
    pub east: f64,
    /// Altitude the autopilot holds on the leg to this waypoint (m, positive up).
    pub altitude: f64,
    /// Capture radius (m, horizontal).
    pub radius: f64,
}

use super::guidance::Guidance;
use crate::environment::turbulence::Turbulence;
use crate::limits::{MAX_ALTITUDE_M, MAX_MISSION_LENGTH_M, MAX_MISSION_RADIUS_M};

/// `[wind]`: the steady wind (velocity of the air mass in NED, m/s; each absent component 0)
/// and the Dryden turbulence over it.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Wind {
    /// Air velocity toward north (m/s).
    #[serde(default)]
    pub north: f64,
    /// Air velocity toward east (m/s).
    #[serde(default)]
    pub east: f64,
    /// Air velocity downward (m/s).
    #[serde(default)]
    pub down: f64,
    /// Turbulence level ("none", "light", "moderate"); none when absent.
    #[serde(default)]
    pub turbulence: Turbulence,
}

/// A mission file: fly `laps` times through the waypoints in order, from the start.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mission {
    /// Number of times the waypoint list is flown, at least 1.
    pub laps: u32,
    /// `[start]`: position, altitude, speed and heading of the start trim.
    pub start: Start,
    /// `[[waypoint]]` entries in flight order, at least one.
    #[serde(rename = "waypoint")]
    pub waypoints: Vec<Waypoint>,
    /// `[wind]`: steady wind and turbulence; still air when absent.
    #[serde(default)]
    pub wind: Wind,
    /// `[guidance]`: the lateral guidance law and its parameters; path following (L1) with
    /// the default parameters when absent.
    #[serde(default)]
    pub guidance: Guidance,
    /// Seed of the sensor noise and turbulence; the flight uses 1 when absent.
    #[serde(default)]
    pub seed: Option<u64>,
}

/// Checks waypoint `n` (1-based): finite, positive altitude (at most [`MAX_ALTITUDE_M`]) and
/// radius, within [`MAX_MISSION_RADIUS_M`] of the start.
fn check_waypoint(n: usize, w: &Waypoint, s: &Start) -> Result<(), String> {
    let finite = [w.north, w.east, w.altitude, w.radius]
        .iter()
        .all(|v| v.is_finite());
    if !(finite && w.radius > 0.0 && w.altitude > 0.0) {
        return Err(format!(
            "waypoint {n}: need finite north/east, positive finite altitude and radius"
        ));
    }
    if w.altitude > MAX_ALTITUDE_M {
        return Err(format!(
            "waypoint {n}: altitude {} m is above the {MAX_ALTITUDE_M} m a MAV mission may fly",
            w.altitude
        ));
    }
    let d = (w.north - s.north).hypot(w.east - s.east);
    if d > MAX_MISSION_RADIUS_M {
        return Err(format!(
            "waypoint {n}: {d:.3e} m from the start, beyond the {MAX_MISSION_RADIUS_M} m a MAV mission may reach"
        ));
    }
    Ok(())
}

impl Mission {
    /// Reads and checks a mission's TOML text: at least one lap and one waypoint, finite start
    /// and wind, positive start speed and altitude, positive waypoint altitudes and radii.
    /// Errors with the TOML or the check's message.
    pub fn parse(text: &str) -> Result<Mission, String> {
        let m: Mission = toml::from_str(text).map_err(|e| e.to_string())?;
        if m.laps == 0 {
            return Err("laps must be at least 1".into());
        }
        if m.waypoints.is_empty() {
            return Err("a mission needs at least one [[waypoint]]".into());
        }
        let s = &m.start;
        let nums = [
            s.north,
            s.east,
            s.altitude,
            s.speed,
            s.heading_deg,
            m.wind.north,
            m.wind.east,
            m.wind.down,
        ];
        if nums.iter().any(|v| !v.is_finite()) {
            return Err("[start] and [wind] values must be finite".into());
        }
        if s.speed <= 0.0 || s.altitude <= 0.0 {
            return Err("[start] speed and altitude must be positive".into());
        }
        if s.altitude > MAX_ALTITUDE_M {
            return Err(format!(
                "[start] altitude {} m is above the {MAX_ALTITUDE_M} m a MAV mission may fly",
                s.altitude
            ));
        }
        for (i, w) in m.waypoints.iter().enumerate() {
            check_waypoint(i + 1, w, s)?;
        }
        m.guidance.check()?;
        let length = m.length();
        if length > MAX_MISSION_LENGTH_M {
            return Err(format!(
                "the mission's path over {} lap(s) is {length:.3e} m, longer than the {MAX_MISSION_LENGTH_M:.0e} m mavid flies",
                m.laps
            ));
        }
        Ok(m)
    }

    /// Path length of all laps from the start (m): for the flight's time limit.
    pub fn length(&self) -> f64 {
        let mut d = 0.0;
        let (mut n, mut e) = (self.start.north, self.start.east);
        for _ in 0..self.laps {
            for w in &self.waypoints {
                d += (w.north - n).hypot(w.east - e);
                n = w.north;
                e = w.east;
            }
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_issue_format() {
        let m = Mission::parse(
            r#"
laps = 2
seed = 9
[start]
north = 0
east = 0
altitude = 50
speed = 13
heading_deg = 90
[[waypoint]]
north = 100
east = 0
altitude = 50
radius = 15
[[waypoint]]
north = 100
east = 100
altitude = 60
radius = 15
[wind]
north = 3
turbulence = "light"
"#,
        )
        .unwrap();
        assert_eq!(m.laps, 2);
        assert_eq!(m.waypoints.len(), 2);
        assert_eq!(m.wind.turbulence, Turbulence::Light);
        assert_eq!(m.seed, Some(9));
        assert_eq!(m.guidance, Guidance::default());
        assert_eq!(m.guidance.law, super::super::guidance::Law::L1);
        // Start -> 1 -> 2, then 2 -> 1 -> 2: four legs of 100 m.
        assert!((m.length() - 400.0).abs() < 1e-12);
        assert!(Mission::parse(
            "laps = 1\n[start]\nnorth=0\neast=0\naltitude=5\nspeed=1\nheading_deg=0\n"
        )
        .is_err());
    }

    #[test]
    fn guidance_block() {
        let base = "laps = 1\n[start]\nnorth=0\neast=0\naltitude=50\nspeed=13\nheading_deg=0\n\
                    [[waypoint]]\nnorth=100\neast=0\naltitude=50\nradius=15\n";
        let m = Mission::parse(&format!("{base}[guidance]\nlaw = \"heading\"\n")).unwrap();
        assert_eq!(m.guidance.law, super::super::guidance::Law::Heading);
        let m = Mission::parse(&format!("{base}[guidance]\nperiod = 10\ndamping = 0.8\n")).unwrap();
        assert_eq!(
            (m.guidance.period, m.guidance.damping),
            (Some(10.0), Some(0.8))
        );
        assert!(Mission::parse(&format!("{base}[guidance]\nperiod = -1\n")).is_err());
        assert!(Mission::parse(&format!("{base}[guidance]\nlaw = \"pid\"\n")).is_err());
    }
}
