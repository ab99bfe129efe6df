//! ArduPilot DataFlash log → conventions.md flight log (ArduPlane messages), through the
//! same resampling, gap and assembly rules as a PX4 ULog ([`super::px4`]).
//!
//! Messages (instance 0 unless said otherwise; units after the reader's scalings,
//! [`super::dataflash`]):
//! - `ATT` Roll, Pitch, Yaw (deg; else `AHR2`) → phi, theta, psi (rad, psi in (-pi, pi]);
//! - `IMU` GyrX, GyrY, GyrZ (rad/s) → p, q, r; AccX, AccY, AccZ (m/s², body FRD) → ax, ay, az;
//! - `ARSP` Airspeed (m/s) → V;
//! - `XKF1` (EKF3 core 0; else `NKF1`, EKF2) PN, PE, PD (m) and VN, VE, VD (m/s, NED) → n, e,
//!   d and vn, ve, vd. ArduPilot logs no air-flow vanes: alpha, beta are left out and the air
//!   data reconstructed where the log is used (or derived under still air with the servo
//!   map's `wind = "none"`, or minus `XKF2`/`NKF2` VWN, VWE with `wind = "estimate"`);
//! - `BARO` Alt (m) → h; Press (Pa), Temp (degC) → rho = p / (R T) (dry air, R = 287.05);
//! - `GPS` Lat, Lng (deg) → lat, lon;
//! - the servo map's output message (`RCOU` by default, PWM µs) fields → de_l, de_r (or
//!   de_sym/de_asy), dr, thr, held between records.

use super::dataflash::DataFlash;
use super::px4::{
    convert, has_fields, select_servos, LogFamily, Px4Error, Selection, ServoMap, Topics,
    UlogFlightLog, UlogOptions, Use,
};
use super::ulog::Topic;

/// Specific gas constant of dry air (J/(kg K)).
pub const R_AIR: f64 = 287.05;
/// 0 degC in kelvin.
const ZERO_C: f64 = 273.15;

/// A field list from names.
fn names(f: &[&str]) -> Vec<String> {
    f.iter().map(|s| s.to_string()).collect()
}

/// The first of `candidates` (message names) whose instance 0 has `fields`.
fn first_with<'a>(u: &Topics, candidates: &[&'a str], fields: &[&str]) -> Option<&'a str> {
    candidates
        .iter()
        .copied()
        .find(|m| has_fields(u, m, fields))
}

/// Attitude, body rates and specific force.
fn select_inertial(u: &Topics, sel: &mut Selection) {
    let rpy = ["Roll", "Pitch", "Yaw"];
    match first_with(u, &["ATT", "AHR2"], &rpy) {
        Some(m) => sel
            .uses
            .push(Use::of(vec!["phi", "theta", "psi"], m, names(&rpy))),
        None => sel
            .missing
            .push("phi, theta, psi: message ATT or AHR2 (Roll, Pitch, Yaw)".into()),
    }
    let gyr = ["GyrX", "GyrY", "GyrZ"];
    let acc = ["AccX", "AccY", "AccZ"];
    if has_fields(u, "IMU", &gyr) {
        sel.uses
            .push(Use::of(vec!["p", "q", "r"], "IMU", names(&gyr)));
    } else {
        sel.missing
            .push("p, q, r: message IMU (GyrX, GyrY, GyrZ)".into());
    }
    if has_fields(u, "IMU", &acc) {
        sel.uses
            .push(Use::of(vec!["ax", "ay", "az"], "IMU", names(&acc)));
    } else {
        sel.missing
            .push("ax, ay, az: message IMU (AccX, AccY, AccZ)".into());
    }
}

/// Airspeed, EKF position and velocity, the wind estimate, barometer and GPS.
fn select_air_data(u: &Topics, map: Option<&ServoMap>, sel: &mut Selection) {
    if has_fields(u, "ARSP", &["Airspeed"]) {
        sel.uses
            .push(Use::of(vec!["V"], "ARSP", names(&["Airspeed"])));
        sel.airspeed = Some("ARSP".into());
    }
    sel.need_velocity = true;
    let pv = ["PN", "PE", "PD", "VN", "VE", "VD"];
    match first_with(u, &["XKF1", "NKF1"], &pv) {
        Some(m) => sel.uses.push(Use::of(
            vec!["n", "e", "d", "u", "v", "w"],
            m,
            names(&pv),
        )),
        None => sel.missing.push(format!(
            "{}alpha, beta (ArduPilot logs no vanes; reconstructed from vn, ve, vd): message {}XKF1 or NKF1 (PN, PE, PD, VN, VE, VD)",
            if sel.airspeed.is_none() { "V, " } else { "" },
            if sel.airspeed.is_none() { "ARSP (Airspeed), and " } else { "" },
        )),
    }
    if map.and_then(|m| m.wind.as_deref()) == Some("estimate") {
        let w = ["VWN", "VWE"];
        match first_with(u, &["XKF2", "NKF2"], &w) {
            Some(m) => sel.uses.push(Use::of(vec!["wind"], m, names(&w))),
            None => sel.missing.push(
                "wind = \"estimate\" in the servo map: message XKF2 or NKF2 (VWN, VWE)".into(),
            ),
        }
    }
    if has_fields(u, "BARO", &["rho", "Alt"]) {
        sel.uses
            .push(Use::of(vec!["rho", "h"], "BARO", names(&["rho", "Alt"])));
    }
    if has_fields(u, "GPS", &["Lat", "Lng"]) {
        sel.uses
            .push(Use::of(vec!["lat", "lon"], "GPS", names(&["Lat", "Lng"])));
    }
}

/// The messages the conversion reads (besides the servo map's).
const MESSAGES: [&str; 10] = [
    "ATT", "AHR2", "IMU", "ARSP", "XKF1", "NKF1", "XKF2", "NKF2", "BARO", "GPS",
];

/// The output messages a servo map names (RCOU when it names none).
fn servo_messages(map: Option<&ServoMap>) -> Vec<String> {
    let default = LogFamily::Dataflash.default_servo_topic().to_string();
    let Some(m) = map else {
        return vec![default];
    };
    let top = m.topic.clone().unwrap_or(default);
    let mut v = vec![top];
    for c in [&m.de_l, &m.de_r, &m.de_sym, &m.de_asy, &m.dr, &m.thr]
        .into_iter()
        .flatten()
    {
        v.extend(c.topic.clone());
    }
    v
}

/// The log's topics the conversion reads (copies of the [`MESSAGES`] and the servo map's output
/// messages), in its units: ATT and AHR2 angles in rad (yaw unwrapped,
/// so that interpolation does not cross the 0/360 deg cut), BARO with a `rho` field
/// (kg/m³) from Press and Temp.
fn prepared(df: &DataFlash, map: Option<&ServoMap>) -> Vec<Topic> {
    let servo = servo_messages(map);
    df.topics
        .iter()
        .filter(|t| MESSAGES.contains(&t.name.as_str()) || servo.contains(&t.name))
        .map(|t| {
            let mut t = t.clone();
            match t.name.as_str() {
                "ATT" | "AHR2" => {
                    for (name, col) in t.fields.iter_mut() {
                        if matches!(name.as_str(), "Roll" | "Pitch" | "Yaw") {
                            col.iter_mut().for_each(|x| *x = x.to_radians());
                        }
                        if name == "Yaw" {
                            unwrap_angles(col);
                        }
                    }
                }
                "BARO" => {
                    if let (Some(p), Some(tc)) = (t.field("Press"), t.field("Temp")) {
                        let rho = p.iter().zip(tc).map(|(p, c)| density(*p, *c)).collect();
                        t.fields.push(("rho".into(), rho));
                    }
                }
                _ => {}
            }
            t
        })
        .collect()
}

/// Air density (kg/m³) from static pressure `p` (Pa) and temperature `temp_c` (degC), dry
/// air; NaN when either is not a positive absolute value.
pub fn density(p: f64, temp_c: f64) -> f64 {
    let t = temp_c + ZERO_C;
    if p > 0.0 && t > 0.0 {
        p / (R_AIR * t)
    } else {
        f64::NAN
    }
}

/// Removes the 2 pi jumps of an angle sequence (rad) in place; NaN samples are skipped.
fn unwrap_angles(a: &mut [f64]) {
    use std::f64::consts::{PI, TAU};
    let mut offset = 0.0;
    let mut prev: Option<f64> = None;
    for x in a.iter_mut() {
        if !x.is_finite() {
            continue;
        }
        let raw = *x;
        if let Some(p) = prev {
            let d = raw - p;
            if d > PI {
                offset -= TAU;
            } else if d < -PI {
                offset += TAU;
            }
        }
        prev = Some(raw);
        *x = raw + offset;
    }
}

/// Converts a parsed DataFlash log into a flight log: chooses the ArduPlane messages for each
/// channel (module doc), and resamples, marks gaps and assembles as a ULog is
/// ([`super::px4::ulog_flight_log`]). Errors list every channel the log (or the servo map)
/// cannot give.
pub fn dataflash_flight_log(
    df: &DataFlash,
    map: Option<&ServoMap>,
    opts: &UlogOptions,
) -> Result<UlogFlightLog, Px4Error> {
    if let Some(m) = map {
        m.check_kind(LogFamily::Dataflash)?;
    }
    let topics = prepared(df, map);
    let u = Topics {
        path: &df.path,
        topics: &topics,
        warnings: &df.warnings,
        dropouts: &[],
    };
    let mut sel = Selection::default();
    select_inertial(&u, &mut sel);
    select_air_data(&u, map, &mut sel);
    select_servos(&u, map, LogFamily::Dataflash, &mut sel);
    convert(&u, &sel, map, opts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaw_unwraps_across_north_and_density_follows_the_gas_law() {
        let mut a: Vec<f64> = [350.0f64, 355.0, 2.0, f64::NAN, 8.0]
            .iter()
            .map(|d| d.to_radians())
            .collect();
        unwrap_angles(&mut a);
        assert!((a[2].to_degrees() - 362.0).abs() < 1e-9);
        assert!((a[4].to_degrees() - 368.0).abs() < 1e-9);
        assert!((density(101_325.0, 15.0) - 1.225).abs() < 1e-3);
        assert!(density(0.0, 15.0).is_nan());
    }
}
