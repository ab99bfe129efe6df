//! Missions (TOML): `laps`, `[start]`, `[[waypoint]]`, optional `[wind]` and `seed`.

use serde::Deserialize;

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Start {
    pub north: f64,
    pub east: f64,
    pub altitude: f64,
    pub speed: f64,
    pub heading_deg: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Waypoint {
    pub north: f64,
    pub east: f64,
    pub altitude: f64,
    /// Capture radius (m, horizontal).
    pub radius: f64,
}

pub use crate::environment::turbulence::Turbulence;

#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Wind {
    #[serde(default)]
    pub north: f64,
    #[serde(default)]
    pub east: f64,
    #[serde(default)]
    pub down: f64,
    #[serde(default)]
    pub turbulence: Turbulence,
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mission {
    pub laps: u32,
    pub start: Start,
    #[serde(rename = "waypoint")]
    pub waypoints: Vec<Waypoint>,
    #[serde(default)]
    pub wind: Wind,
    #[serde(default)]
    pub seed: Option<u64>,
}

impl Mission {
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
        for (i, w) in m.waypoints.iter().enumerate() {
            if !(w.radius > 0.0 && w.north.is_finite() && w.east.is_finite() && w.altitude > 0.0) {
                return Err(format!(
                    "waypoint {}: need finite north/east, positive altitude and radius",
                    i + 1
                ));
            }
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
        // Start -> 1 -> 2, then 2 -> 1 -> 2: four legs of 100 m.
        assert!((m.length() - 400.0).abs() < 1e-12);
        assert!(Mission::parse(
            "laps = 1\n[start]\nnorth=0\neast=0\naltitude=5\nspeed=1\nheading_deg=0\n"
        )
        .is_err());
    }
}
