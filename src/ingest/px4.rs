//! PX4 ULog → conventions.md flight log, for fixed-wing identification. The conversion after
//! the topics are chosen ([`convert`]: resampling, gaps, servo maps, derived air data,
//! assembly) is shared with ArduPilot DataFlash logs ([`super::ardupilot`]).
//!
//! Topics (instance 0 unless said otherwise):
//! - `vehicle_attitude.q` (body-to-NED quaternion) → phi, theta, psi;
//! - `vehicle_angular_velocity.xyz` (else `sensor_combined.gyro_rad`) → p, q, r;
//! - `sensor_combined.accelerometer_m_s2` (else `vehicle_acceleration.xyz`) → ax, ay, az;
//! - `airspeed_validated` or `airspeed` (`true_airspeed_m_s`, the one with more messages
//!   unless the servo map names one) → V;
//! - `airflow_aoa.aoa_rad` / `airflow_slip.slip_rad` → alpha, beta when logged; otherwise
//!   (the servo map's `wind`, default `"reconstruct"`) left out, with `vehicle_local_position`
//!   (vx, vy, vz) → vn, ve, vd, so that the air data are reconstructed when the log is used
//!   ([`crate::airdata`]); or derived from the velocity and the attitude under still air
//!   (`wind = "none"`, also when the log has no airspeed topic) or minus `wind_estimate`
//!   (`wind = "estimate"`), with a warning;
//! - `vehicle_local_position` x, y, z → n, e, d and the derived u, v, w (samples PX4 flags
//!   invalid through xy_valid, z_valid, v_xy_valid, v_z_valid are NaN, with a warning);
//! - `vehicle_air_data` rho, baro_alt_meter → rho, h;
//! - `vehicle_global_position` lat, lon (deg) → lat, lon;
//! - the servo map's actuator topic (`actuator_outputs` by default) → de_l, de_r (or
//!   de_sym/de_asy), dr, thr.
//!
//! All signals are put on one time base (t in s since boot, as the log's timestamps) at
//! `rate` Hz over the span every required topic covers. Measurements are interpolated
//! linearly (quaternions component-wise with sign continuity, then normalised), actuator
//! commands held (zero-order hold, as conventions.md says commands are). Where a topic has
//! no sample for longer than its gap threshold (default 5 of its median intervals) the rows
//! in between are NaN, not interpolated; outside a topic's span they are NaN too.

use super::kinematics::{air_angles, ned_to_body, quat_to_euler};
use super::log::{layout_columns, FlightLog, REQUIRED};
use super::table::{Table, TableError};
use super::ulog::{Topic, ULog, UlogError};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Why a PX4 ULog or an ArduPilot DataFlash log cannot become a flight log: the file, its
/// servo map, or the conversion.
#[derive(Debug, thiserror::Error)]
pub enum Px4Error {
    /// The `.ulg` file cannot be read or decoded.
    #[error(transparent)]
    Ulog(#[from] UlogError),
    /// The DataFlash `.bin` or `.log` file cannot be read or decoded.
    #[error(transparent)]
    Dataflash(#[from] super::dataflash::DataflashError),
    /// The servo map cannot be read.
    #[error("{map}: cannot read: {reason}")]
    MapRead {
        /// The servo map as given.
        map: String,
        /// The I/O error.
        reason: String,
    },
    /// The servo map is not valid TOML, has unknown or mistyped keys, or a wrong `format`.
    #[error("{map}: {reason}")]
    Map {
        /// The servo map as given.
        map: String,
        /// The parser's message.
        reason: String,
    },
    /// A servo-map value is invalid (range, sign, rad/deg, rate, gap, wind, airspeed topic,
    /// conflicting elevator channels).
    #[error("{map}: channel \"{channel}\", field \"{field}\": {reason}")]
    MapField {
        /// The servo map as given.
        map: String,
        /// The channel (`de_l`, `thr`) or top-level key (`rate`, `wind`) at fault.
        channel: String,
        /// The field at fault.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// Channels the log (or the servo map) cannot give: every one listed.
    #[error("{file}: cannot make a flight log, missing: {}", missing.join("; "))]
    Missing {
        /// The log file (`.ulg`, DataFlash).
        file: String,
        /// One entry per missing channel group, with the topic or map entry it needs.
        missing: Vec<String>,
    },
    /// The conversion cannot proceed: a non-positive rate, no time span common to the
    /// required topics.
    #[error("{file}: {reason}")]
    Other {
        /// The log file (`.ulg`, DataFlash).
        file: String,
        /// What is wrong.
        reason: String,
    },
    /// The assembled log failed the flight-log checks.
    #[error(transparent)]
    Table(#[from] TableError),
}

/// One servo-map channel: an actuator output mapped linearly onto a deflection.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoChannel {
    /// ULog: 0-based index into the topic's array field (`output[i]`, `control[i]`).
    pub channel: Option<usize>,
    /// DataFlash: the field of the output message (`C1` of `RCOU`, PWM µs).
    pub field: Option<String>,
    /// Output values [a, b] ...
    pub range: [f64; 2],
    /// ... that mean these deflections in rad (surfaces; or `deg`). Throttle maps range to
    /// 0..1 and takes neither.
    pub rad: Option<[f64; 2]>,
    /// The deflections at `range[0]` and `range[1]` in degrees, instead of `rad`.
    pub deg: Option<[f64; 2]>,
    /// +1 or -1, applied after the linear map.
    pub sign: Option<f64>,
    /// Topic for this channel, if not the map's.
    pub topic: Option<String>,
    /// Topic instance (multi_id) for this channel, if not the map's.
    pub instance: Option<u8>,
}

/// The kind of log a servo map is applied to: it says how a channel names its output.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogFamily {
    /// PX4 ULog: `channel` = index into the actuator topic's array field.
    Ulog,
    /// ArduPilot DataFlash: `field` = a field of the output message (`RCOU` `C1`).
    Dataflash,
}

impl LogFamily {
    /// The actuator topic (message) when the map names none.
    pub fn default_servo_topic(self) -> &'static str {
        match self {
            LogFamily::Ulog => "actuator_outputs",
            LogFamily::Dataflash => "RCOU",
        }
    }
}

/// A servo-to-surface map (TOML) plus the ULog and DataFlash ingest options.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoMap {
    /// `"mavid-servo-map"` when given (anything else is refused).
    pub format: Option<String>,
    /// Free text saying which airframe and mixer the map is for.
    pub description: Option<String>,
    /// Actuator topic, default "actuator_outputs" (ULog) or message, default "RCOU"
    /// (DataFlash).
    pub topic: Option<String>,
    /// Its multi_id, default 0.
    pub instance: Option<u8>,
    /// ULog: array field, default "output" for actuator_outputs, otherwise "control".
    pub field: Option<String>,
    /// Default resampling rate (Hz) when no --rate is given.
    pub rate: Option<f64>,
    /// Gap threshold (s) for every topic, instead of 5 median intervals.
    pub gap: Option<f64>,
    /// "airspeed" or "airspeed_validated" instead of the one with more messages.
    pub airspeed_topic: Option<String>,
    /// Without air-flow topics: "reconstruct" (default: alpha, beta left out, vn, ve, vd
    /// logged, the air data reconstructed where the log is used), "none" (alpha, beta derived
    /// under still air) or "estimate" (derived minus PX4's wind_estimate).
    pub wind: Option<String>,
    /// Left elevator (rad, trailing edge down positive).
    pub de_l: Option<ServoChannel>,
    /// Right elevator (rad, trailing edge down positive).
    pub de_r: Option<ServoChannel>,
    /// Symmetric elevator (de_l + de_r) / 2, with `de_asy` instead of de_l, de_r.
    pub de_sym: Option<ServoChannel>,
    /// Asymmetric elevator (de_l - de_r) / 2, with `de_sym`.
    pub de_asy: Option<ServoChannel>,
    /// Rudder (rad, trailing edge left positive).
    pub dr: Option<ServoChannel>,
    /// Throttle: `range` mapped onto 0..1, clamped.
    pub thr: Option<ServoChannel>,
    /// The map file (not a key of the file: set when read, named in errors).
    #[serde(skip)]
    pub path: PathBuf,
}

impl ServoMap {
    /// Reads and checks a servo map; see [`ServoMap::from_str`] for the errors.
    pub fn read(path: &Path) -> Result<ServoMap, Px4Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Px4Error::MapRead {
            map: path.display().to_string(),
            reason: e.to_string(),
        })?;
        ServoMap::from_str(&text, path)
    }

    /// Parses and checks servo-map text (`path` names it in errors). Errors on invalid TOML,
    /// unknown keys, a wrong `format`, and invalid values: a range of two equal or non-finite
    /// ends, a sign not +-1, a surface without rad or deg (or with both), rad/deg on
    /// throttle, a non-positive rate or gap, an unknown wind or airspeed topic, de_l/de_r
    /// mixed with de_sym/de_asy, or one of de_sym/de_asy alone.
    pub fn from_str(text: &str, path: &Path) -> Result<ServoMap, Px4Error> {
        let mut m: ServoMap = toml::from_str(text).map_err(|e| Px4Error::Map {
            map: path.display().to_string(),
            reason: e.to_string(),
        })?;
        m.path = path.to_path_buf();
        m.check()?;
        Ok(m)
    }

    fn err(&self, channel: &str, field: &str, reason: impl Into<String>) -> Px4Error {
        Px4Error::MapField {
            map: self.path.display().to_string(),
            channel: channel.into(),
            field: field.into(),
            reason: reason.into(),
        }
    }

    fn channels(&self) -> Vec<(&'static str, &ServoChannel)> {
        [
            ("de_l", &self.de_l),
            ("de_r", &self.de_r),
            ("de_sym", &self.de_sym),
            ("de_asy", &self.de_asy),
            ("dr", &self.dr),
            ("thr", &self.thr),
        ]
        .into_iter()
        .filter_map(|(n, c)| c.as_ref().map(|c| (n, c)))
        .collect()
    }

    fn check(&self) -> Result<(), Px4Error> {
        if let Some(f) = &self.format {
            if f != "mavid-servo-map" {
                return Err(Px4Error::Map {
                    map: self.path.display().to_string(),
                    reason: format!("format = \"{f}\": expected \"mavid-servo-map\""),
                });
            }
        }
        if let Some(r) = self.rate {
            if !(r.is_finite() && r > 0.0) {
                return Err(self.err("rate", "rate", format!("{r}: must be > 0 Hz")));
            }
        }
        if let Some(g) = self.gap {
            if !(g.is_finite() && g > 0.0) {
                return Err(self.err("gap", "gap", format!("{g}: must be > 0 s")));
            }
        }
        match self.wind.as_deref() {
            None | Some("reconstruct") | Some("none") | Some("estimate") => {}
            Some(w) => {
                return Err(self.err(
                    "wind",
                    "wind",
                    format!("\"{w}\": expected \"reconstruct\", \"none\" or \"estimate\""),
                ))
            }
        }
        match self.airspeed_topic.as_deref() {
            None | Some("airspeed") | Some("airspeed_validated") => {}
            Some(a) => {
                return Err(self.err(
                    "airspeed_topic",
                    "airspeed_topic",
                    format!("\"{a}\": expected \"airspeed\" or \"airspeed_validated\""),
                ))
            }
        }
        for (name, c) in self.channels() {
            if c.channel.is_some() == c.field.is_some() {
                return Err(self.err(
                    name,
                    "channel",
                    "give channel (ULog: index into the actuator output array) or field (DataFlash: a field of the output message, C1 of RCOU), one of them",
                ));
            }
            let [a, b] = c.range;
            if !(a.is_finite() && b.is_finite()) || a == b {
                return Err(self.err(
                    name,
                    "range",
                    format!("[{a}, {b}]: need two different finite values"),
                ));
            }
            if let Some(s) = c.sign {
                if s != 1.0 && s != -1.0 {
                    return Err(self.err(name, "sign", format!("{s}: must be 1 or -1")));
                }
            }
            if name == "thr" {
                if c.rad.is_some() || c.deg.is_some() {
                    return Err(self.err(
                        name,
                        "rad",
                        "throttle maps range to 0..1; give no rad/deg",
                    ));
                }
            } else {
                match (c.rad, c.deg) {
                    (Some(_), Some(_)) => return Err(self.err(name, "deg", "give rad or deg, not both")),
                    (None, None) => {
                        return Err(self.err(name, "rad", "missing: the deflections [at range[0], at range[1]] in rad (or deg = [...])"))
                    }
                    _ => {}
                }
            }
        }
        let (l, r, s, a) = (
            self.de_l.is_some(),
            self.de_r.is_some(),
            self.de_sym.is_some(),
            self.de_asy.is_some(),
        );
        if (l || r) && (s || a) {
            return Err(self.err(
                "de_sym",
                "channel",
                "give either de_l/de_r or de_sym/de_asy, not both",
            ));
        }
        if s != a {
            return Err(self.err(
                if s { "de_asy" } else { "de_sym" },
                "channel",
                "de_sym and de_asy come together",
            ));
        }
        Ok(())
    }

    /// Checks that the map names its outputs as a `family` log does: `channel` for a ULog,
    /// `field` for a DataFlash log (and no top-level `field`, a ULog array name).
    pub fn check_kind(&self, family: LogFamily) -> Result<(), Px4Error> {
        for (name, c) in self.channels() {
            match family {
                LogFamily::Ulog if c.field.is_some() => {
                    return Err(self.err(name, "field", "field names a DataFlash message field; a ULog servo map gives channel = N (index into the actuator output array)"));
                }
                LogFamily::Dataflash if c.channel.is_some() => {
                    return Err(self.err(name, "channel", "channel indexes a ULog actuator array; a DataFlash servo map gives field = \"C1\" (a field of the output message, RCOU by default)"));
                }
                _ => {}
            }
        }
        if family == LogFamily::Dataflash && self.field.is_some() {
            return Err(self.err("field", "field", "a top-level field names a ULog array field; a DataFlash servo map gives field per channel"));
        }
        Ok(())
    }

    /// The linear map of a surface channel: (deflection at range[0], at range[1]) in rad.
    fn rad(c: &ServoChannel) -> [f64; 2] {
        c.rad
            .or(c.deg.map(|d| d.map(f64::to_radians)))
            .expect("a surface channel has rad or deg (checked at read)")
    }
}

/// Options of the ULog and DataFlash conversion.
#[derive(Debug, Clone, Default)]
pub struct UlogOptions {
    /// Resampling rate (Hz); default the map's, else 100.
    pub rate: Option<f64>,
    /// Gap threshold (s) for every topic; default the map's, else 5 median intervals.
    pub gap: Option<f64>,
}

/// What one topic contributed.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TopicReport {
    /// The ULog topic name (`vehicle_attitude`, `actuator_outputs`).
    pub topic: String,
    /// Its instance (multi_id).
    pub instance: u8,
    /// Number of messages the topic has.
    pub messages: usize,
    /// Mean rate over the topic's span (Hz).
    pub rate_hz: f64,
    /// Median interval between messages (s).
    pub median_interval: f64,
    /// Interval above which the rows in between are NaN (s): the `gap` option, or 5 median
    /// intervals.
    pub gap_threshold: f64,
    /// Gaps: (start time, length) in s.
    pub gaps: Vec<(f64, f64)>,
    /// The flight-log channels taken from the topic.
    pub channels: Vec<String>,
}

/// A ULog converted into a flight log, with what each topic contributed.
#[derive(Debug, Clone)]
pub struct UlogFlightLog {
    /// The flight log on the common time base, conventions.md columns.
    pub log: FlightLog,
    /// Its sample rate (Hz).
    pub rate: f64,
    /// One report per topic used (a topic giving several servo channels once).
    pub topics: Vec<TopicReport>,
}

/// The topics of a log as the conversion reads them: a ULog's topics, or a DataFlash log's
/// messages ([`super::ardupilot`]), with the reader's warnings and logger dropouts.
pub(super) struct Topics<'a> {
    /// The log file.
    pub path: &'a Path,
    /// Its topics, timestamps in µs.
    pub topics: &'a [Topic],
    /// The reader's warnings, repeated in the flight log's.
    pub warnings: &'a [String],
    /// Logger dropouts: (timestamp µs, length ms).
    pub dropouts: &'a [(u64, u16)],
}

impl<'a> Topics<'a> {
    /// The topics of a parsed ULog.
    fn of_ulog(u: &'a ULog) -> Topics<'a> {
        Topics {
            path: &u.path,
            topics: &u.topics,
            warnings: &u.warnings,
            dropouts: &u.dropouts,
        }
    }

    /// Topic `name`, instance `multi_id`.
    pub fn topic(&self, name: &str, multi_id: u8) -> Option<&'a Topic> {
        self.topics
            .iter()
            .find(|t| t.name == name && t.multi_id == multi_id)
    }
}

/// A topic's samples prepared for resampling: times (s, increasing), gap threshold.
struct Src<'a> {
    topic: &'a Topic,
    t: Vec<f64>,
    order: Option<Vec<usize>>,
    gap: f64,
    median: f64,
}

impl<'a> Src<'a> {
    fn new(topic: &'a Topic, t: Vec<f64>, gap: Option<f64>) -> Src<'a> {
        let sorted = t.windows(2).all(|w| w[1] >= w[0]);
        let (t, order) = if sorted {
            (t, None)
        } else {
            let mut idx: Vec<usize> = (0..t.len()).collect();
            idx.sort_by(|&a, &b| t[a].total_cmp(&t[b]));
            (idx.iter().map(|&i| t[i]).collect(), Some(idx))
        };
        let mut d: Vec<f64> = t
            .windows(2)
            .map(|w| w[1] - w[0])
            .filter(|d| *d > 0.0)
            .collect();
        d.sort_by(f64::total_cmp);
        let median = d.get(d.len() / 2).copied().unwrap_or(f64::NAN);
        let gap = gap.unwrap_or(5.0 * median);
        Src {
            topic,
            t,
            order,
            gap,
            median,
        }
    }

    fn values(&self, field: &str) -> Option<Vec<f64>> {
        let v = self.topic.field(field)?;
        Some(match &self.order {
            None => v.to_vec(),
            Some(o) => o.iter().map(|&i| v[i]).collect(),
        })
    }

    fn span(&self) -> (f64, f64) {
        (self.t[0], self.t[self.t.len() - 1])
    }

    fn gaps(&self) -> Vec<(f64, f64)> {
        self.t
            .windows(2)
            .filter(|w| w[1] - w[0] > self.gap)
            .map(|w| (w[0], w[1] - w[0]))
            .collect()
    }

    /// `y` on the time base: linear (or held), NaN across gaps and outside the span.
    fn resample(&self, y: &[f64], base: &[f64], hold: bool) -> Vec<f64> {
        let t = &self.t;
        let n = t.len();
        let mut out = Vec::with_capacity(base.len());
        let mut i = 0usize;
        for &at in base {
            if n == 0 || at < t[0] || at > t[n - 1] {
                out.push(f64::NAN);
                continue;
            }
            while i + 1 < n && t[i + 1] <= at {
                i += 1;
            }
            if t[i] == at || i + 1 >= n {
                out.push(y[i]);
                continue;
            }
            let (t0, t1) = (t[i], t[i + 1]);
            if t1 - t0 > self.gap {
                out.push(f64::NAN);
            } else if hold {
                out.push(y[i]);
            } else {
                out.push(y[i] + (y[i + 1] - y[i]) * (at - t0) / (t1 - t0));
            }
        }
        out
    }
}

/// Reads a .ulg and converts it (servo map optional: without it the controls are missing
/// and the error says so).
pub fn read_ulog(
    path: &Path,
    map: Option<&Path>,
    opts: &UlogOptions,
) -> Result<UlogFlightLog, Px4Error> {
    let u = ULog::read(path)?;
    let m = map.map(ServoMap::read).transpose()?;
    ulog_flight_log(&u, m.as_ref(), opts)
}

/// Which topic gives what: the flight-log channels, the topic and instance, its fields, and
/// whether the values are commands held between messages (servo outputs) or interpolated.
pub(super) struct Use {
    pub channels: Vec<&'static str>,
    pub topic: String,
    pub instance: u8,
    pub fields: Vec<String>,
    pub hold: bool,
}

impl Use {
    /// Instance 0, interpolated.
    pub fn of(channels: Vec<&'static str>, topic: &str, fields: Vec<String>) -> Use {
        Use {
            channels,
            topic: topic.into(),
            instance: 0,
            fields,
            hold: false,
        }
    }
}

/// The topics chosen for each channel, and what the log lacks.
#[derive(Default)]
pub(super) struct Selection {
    pub uses: Vec<Use>,
    pub missing: Vec<String>,
    /// The airspeed topic, if any.
    pub airspeed: Option<String>,
    /// Some of V, alpha, beta must come from the local-position velocity.
    pub need_velocity: bool,
}

/// Field names `base[0]` .. `base[n-1]`.
fn indexed(base: &str, n: usize) -> Vec<String> {
    (0..n).map(|i| format!("{base}[{i}]")).collect()
}

/// True when topic `name` (instance 0) has at least two messages and every field of `fields`.
pub(super) fn has_fields<S: AsRef<str>>(u: &Topics, name: &str, fields: &[S]) -> bool {
    u.topic(name, 0)
        .is_some_and(|t| t.len() >= 2 && fields.iter().all(|f| t.field(f.as_ref()).is_some()))
}

/// Attitude, body rates and specific force.
fn select_inertial(u: &Topics, sel: &mut Selection) {
    let q = indexed("q", 4);
    if has_fields(u, "vehicle_attitude", &q) {
        sel.uses
            .push(Use::of(vec!["phi", "theta", "psi"], "vehicle_attitude", q));
    } else {
        sel.missing
            .push("phi, theta, psi: topic vehicle_attitude (q[4])".into());
    }
    let xyz = indexed("xyz", 3);
    let gyro = indexed("gyro_rad", 3);
    if has_fields(u, "vehicle_angular_velocity", &xyz) {
        sel.uses.push(Use::of(
            vec!["p", "q", "r"],
            "vehicle_angular_velocity",
            xyz.clone(),
        ));
    } else if has_fields(u, "sensor_combined", &gyro) {
        sel.uses
            .push(Use::of(vec!["p", "q", "r"], "sensor_combined", gyro));
    } else {
        sel.missing.push(
            "p, q, r: topic vehicle_angular_velocity (xyz[3]) or sensor_combined (gyro_rad[3])"
                .into(),
        );
    }
    let acc = indexed("accelerometer_m_s2", 3);
    if has_fields(u, "sensor_combined", &acc) {
        sel.uses
            .push(Use::of(vec!["ax", "ay", "az"], "sensor_combined", acc));
    } else if has_fields(u, "vehicle_acceleration", &xyz) {
        sel.uses
            .push(Use::of(vec!["ax", "ay", "az"], "vehicle_acceleration", xyz));
    } else {
        sel.missing.push("ax, ay, az: topic sensor_combined (accelerometer_m_s2[3]) or vehicle_acceleration (xyz[3])".into());
    }
}

/// The airspeed topic: the one the servo map names, else whichever of airspeed_validated and
/// airspeed has more messages.
fn select_airspeed(u: &Topics, map: Option<&ServoMap>, sel: &mut Selection) {
    let tas = ["true_airspeed_m_s"];
    let airspeed = match map.and_then(|m| m.airspeed_topic.clone()) {
        Some(a) => {
            if !has_fields(u, &a, &tas) {
                sel.missing.push(format!(
                    "V: topic {a} (true_airspeed_m_s), named by the servo map"
                ));
            }
            Some(a)
        }
        None => {
            let n = |name: &str| {
                if has_fields(u, name, &tas) {
                    u.topic(name, 0).map_or(0, Topic::len)
                } else {
                    0
                }
            };
            match (n("airspeed_validated"), n("airspeed")) {
                (0, 0) => None,
                (a, b) if a >= b => Some("airspeed_validated".to_string()),
                _ => Some("airspeed".to_string()),
            }
        }
    };
    if let Some(a) = &airspeed {
        sel.uses
            .push(Use::of(vec!["V"], a, vec![tas[0].to_string()]));
    }
    sel.airspeed = airspeed;
}

/// Airspeed, air-flow angles, local position and velocity, the wind estimate, air data and
/// global position.
fn select_air_data(u: &Topics, map: Option<&ServoMap>, sel: &mut Selection) {
    select_airspeed(u, map, sel);
    let lpos_fields: Vec<String> = ["x", "y", "z", "vx", "vy", "vz"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let lpos = has_fields(u, "vehicle_local_position", &lpos_fields);
    let aoa = has_fields(u, "airflow_aoa", &["aoa_rad"]);
    let slip = has_fields(u, "airflow_slip", &["slip_rad"]);
    if aoa {
        sel.uses.push(Use::of(
            vec!["alpha"],
            "airflow_aoa",
            vec!["aoa_rad".into()],
        ));
    }
    if slip {
        sel.uses.push(Use::of(
            vec!["beta"],
            "airflow_slip",
            vec!["slip_rad".into()],
        ));
    }
    let no_airspeed = sel.airspeed.is_none();
    sel.need_velocity = !(aoa && slip) || no_airspeed;
    if lpos {
        sel.uses.push(Use::of(
            vec!["n", "e", "d", "u", "v", "w"],
            "vehicle_local_position",
            lpos_fields,
        ));
    } else if sel.need_velocity {
        let lacking = |pairs: [(bool, &'static str); 3]| -> String {
            pairs
                .iter()
                .filter(|(m, _)| *m)
                .map(|(_, c)| *c)
                .collect::<Vec<_>>()
                .join(", ")
        };
        sel.missing.push(format!(
            "{}: topics {}, or vehicle_local_position (vx, vy, vz) to derive them",
            lacking([(no_airspeed, "V"), (!aoa, "alpha"), (!slip, "beta")]),
            lacking([
                (no_airspeed, "airspeed/airspeed_validated"),
                (!aoa, "airflow_aoa"),
                (!slip, "airflow_slip")
            ])
        ));
    }
    let wind_est = map.and_then(|m| m.wind.as_deref()) == Some("estimate");
    if wind_est && sel.need_velocity {
        let fields = ["windspeed_north", "windspeed_east"];
        if has_fields(u, "wind_estimate", &fields) {
            let fields = fields.iter().map(|f| f.to_string()).collect();
            sel.uses
                .push(Use::of(vec!["wind"], "wind_estimate", fields));
        } else {
            sel.missing.push("wind = \"estimate\" in the servo map: topic wind_estimate (windspeed_north, windspeed_east)".into());
        }
    }
    if has_fields(u, "vehicle_air_data", &["rho", "baro_alt_meter"]) {
        sel.uses.push(Use::of(
            vec!["rho", "h"],
            "vehicle_air_data",
            vec!["rho".into(), "baro_alt_meter".into()],
        ));
    }
    if has_fields(u, "vehicle_global_position", &["lat", "lon"]) {
        sel.uses.push(Use::of(
            vec!["lat", "lon"],
            "vehicle_global_position",
            vec!["lat".into(), "lon".into()],
        ));
    }
}

/// The surfaces and throttle, from the servo map's actuator outputs.
pub(super) fn select_servos(
    u: &Topics,
    map: Option<&ServoMap>,
    family: LogFamily,
    sel: &mut Selection,
) {
    let Some(m) = map else {
        sel.missing.push("de_l, de_r, dr, thr: no servo map given (a TOML file mapping actuator outputs to surfaces, --map)".into());
        return;
    };
    let chans = m.channels();
    let names: Vec<&str> = chans.iter().map(|(n, _)| *n).collect();
    let mut lack = Vec::new();
    if !(names.contains(&"de_l") && names.contains(&"de_r") || names.contains(&"de_sym")) {
        lack.push("de_l, de_r (or de_sym, de_asy)");
    }
    if !names.contains(&"dr") {
        lack.push("dr");
    }
    if !names.contains(&"thr") {
        lack.push("thr");
    }
    if !lack.is_empty() {
        sel.missing.push(format!(
            "{}: not in the servo map {}",
            lack.join(", "),
            m.path.display()
        ));
    }
    for (name, c) in chans {
        let topic = c
            .topic
            .clone()
            .or(m.topic.clone())
            .unwrap_or(family.default_servo_topic().into());
        let instance = c.instance.or(m.instance).unwrap_or(0);
        let field = match (&c.field, c.channel) {
            (Some(f), _) => f.clone(),
            (None, ch) => {
                let base = m.field.clone().unwrap_or(if topic == "actuator_outputs" {
                    "output".into()
                } else {
                    "control".into()
                });
                format!("{base}[{}]", ch.unwrap_or_default())
            }
        };
        match u.topic(&topic, instance) {
            Some(t) if t.len() >= 2 && t.field(&field).is_some() => {}
            Some(t) if t.len() >= 2 => sel.missing.push(format!(
                "{name}: field {field} not in topic {topic} instance {instance} (servo map {})",
                m.path.display()
            )),
            _ => sel.missing.push(format!(
                "{name}: topic {topic} instance {instance} (servo map {})",
                m.path.display()
            )),
        }
        sel.uses.push(Use {
            channels: vec![name],
            topic,
            instance,
            fields: vec![field],
            hold: true,
        });
    }
}

/// The sample times and values of each chosen topic.
fn sources<'a>(u: &Topics<'a>, uses: &[Use], gap: Option<f64>) -> Vec<Src<'a>> {
    uses.iter()
        .map(|us| {
            let t = u.topic(&us.topic, us.instance).expect("checked above");
            let mut ts = t.t();
            // sensor_combined: the accelerometer sample time is timestamp + relative.
            if us.channels[0] == "ax" && us.topic == "sensor_combined" {
                if let Some(rel) = t.field("accelerometer_timestamp_relative") {
                    for (x, r) in ts.iter_mut().zip(rel) {
                        if r.abs() < 1e6 {
                            *x += r * 1e-6;
                        }
                    }
                }
            }
            Src::new(t, ts, gap)
        })
        .collect()
}

/// The time span every required topic covers.
fn common_span(file: &str, sel: &Selection, srcs: &[Src]) -> Result<(f64, f64), Px4Error> {
    let required = |us: &Use| {
        us.channels.iter().any(|c| REQUIRED.contains(c))
            || (matches!(us.channels[0], "n" | "wind") && sel.need_velocity)
    };
    let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
    for (us, s) in sel.uses.iter().zip(srcs) {
        if required(us) {
            let (a, b) = s.span();
            t0 = t0.max(a);
            t1 = t1.min(b);
        }
    }
    if t1.partial_cmp(&t0) != Some(std::cmp::Ordering::Greater) {
        return Err(Px4Error::Other {
            file: file.to_string(),
            reason: format!("the required topics have no common time span (latest start {t0:.3} s, earliest end {t1:.3} s)"),
        });
    }
    Ok((t0, t1))
}

/// The columns resampled onto the common time base, with the inertial velocity and the wind
/// estimate kept apart for the derived air data.
#[derive(Default)]
struct Resampled {
    out: BTreeMap<&'static str, Vec<f64>>,
    vel: Option<[Vec<f64>; 3]>,
    /// The topic the inertial velocity comes from.
    vel_from: String,
    wind: Option<[Vec<f64>; 2]>,
}

/// An angle (rad) wrapped to (-pi, pi]; NaN stays NaN.
fn wrap_pi(x: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let y = x.rem_euclid(TAU);
    if y > PI {
        y - TAU
    } else {
        y
    }
}

/// phi, theta, psi from the attitude quaternion, interpolated with sign continuity (q and -q
/// are one attitude).
fn attitude_columns(us: &Use, s: &Src, base: &[f64]) -> [Vec<f64>; 3] {
    let mut q: Vec<Vec<f64>> = us
        .fields
        .iter()
        .map(|f| s.values(f).expect("checked above"))
        .collect();
    for k in 1..q[0].len() {
        let dot: f64 = (0..4).map(|c| q[c][k] * q[c][k - 1]).sum();
        if dot < 0.0 {
            for qc in q.iter_mut() {
                qc[k] = -qc[k];
            }
        }
    }
    let r: Vec<Vec<f64>> = q.iter().map(|c| s.resample(c, base, false)).collect();
    let mut e = [
        Vec::with_capacity(base.len()),
        Vec::with_capacity(base.len()),
        Vec::with_capacity(base.len()),
    ];
    #[allow(clippy::needless_range_loop)]
    for k in 0..base.len() {
        let (phi, theta, psi) = quat_to_euler([r[0][k], r[1][k], r[2][k], r[3][k]]);
        e[0].push(phi);
        e[1].push(theta);
        e[2].push(psi);
    }
    e
}

/// n, e, d, vn, ve, vd from vehicle_local_position. PX4 flags position and velocity estimates
/// it does not trust: those samples are NaN here, not used (and said so).
fn position_columns(
    file: &str,
    us: &Use,
    s: &Src,
    base: &[f64],
    warnings: &mut Vec<String>,
) -> Vec<Vec<f64>> {
    let flag_of = |f: &str| match f {
        "x" | "y" => "xy_valid",
        "z" => "z_valid",
        "vx" | "vy" => "v_xy_valid",
        _ => "v_z_valid",
    };
    let mut invalid: BTreeMap<&str, (Vec<&str>, usize)> = BTreeMap::new();
    let r: Vec<Vec<f64>> = us
        .fields
        .iter()
        .map(|f| {
            let mut y = s.values(f).expect("checked above");
            if let Some(flag) = s.values(flag_of(f)) {
                let mut k = 0;
                for (v, ok) in y.iter_mut().zip(&flag) {
                    if *ok == 0.0 {
                        *v = f64::NAN;
                        k += 1;
                    }
                }
                if k > 0 {
                    let e = invalid.entry(flag_of(f)).or_default();
                    e.0.push(f);
                    e.1 = k;
                }
            }
            s.resample(&y, base, false)
        })
        .collect();
    for (flag, (fields, k)) in invalid {
        warnings.push(format!(
            "{file}: {}: {} flagged invalid ({flag} = false) in {k} of {} messages; those samples are NaN",
            us.topic,
            fields.join(", "),
            s.t.len()
        ));
    }
    r
}

/// A servo output held between messages and scaled by the servo map: throttle to 0..1
/// (clamped, and said so), surfaces to radians.
fn servo_column(
    file: &str,
    name: &str,
    us: &Use,
    s: &Src,
    base: &[f64],
    map: &ServoMap,
    warnings: &mut Vec<String>,
) -> Vec<f64> {
    let c = map
        .channels()
        .into_iter()
        .find(|(n, _)| *n == name)
        .map(|(_, c)| c.clone())
        .expect("listed");
    let raw = s.resample(&s.values(&us.fields[0]).expect("checked above"), base, true);
    let [a, b] = c.range;
    let sign = c.sign.unwrap_or(1.0);
    if name != "thr" {
        let [ra, rb] = ServoMap::rad(&c);
        return raw
            .iter()
            .map(|&x| sign * (ra + (x - a) * (rb - ra) / (b - a)))
            .collect();
    }
    let mut clamped = 0usize;
    let v = raw
        .iter()
        .map(|&x| {
            let y = sign * (x - a) / (b - a);
            if y.is_finite() && !(0.0..=1.0).contains(&y) {
                clamped += 1;
            }
            y.clamp(0.0, 1.0)
        })
        .collect();
    if clamped > 0 {
        warnings.push(format!("{file}: thr: {clamped} row(s) outside 0..1 (output outside [{a}, {b}], e.g. a disarmed PWM value) clamped"));
    }
    v
}

/// One topic's columns onto the time base.
fn resample_use(
    file: &str,
    us: &Use,
    s: &Src,
    base: &[f64],
    map: Option<&ServoMap>,
    r: &mut Resampled,
    warnings: &mut Vec<String>,
) {
    let get = |f: &str| s.values(f).expect("checked above");
    match us.channels[0] {
        "phi" if us.fields.len() == 4 => {
            let [phi, theta, psi] = attitude_columns(us, s, base);
            r.out.insert("phi", phi);
            r.out.insert("theta", theta);
            r.out.insert("psi", psi);
        }
        "n" => {
            let mut c = position_columns(file, us, s, base, warnings).into_iter();
            let mut next = || c.next().expect("six fields");
            r.out.insert("n", next());
            r.out.insert("e", next());
            r.out.insert("d", next());
            r.vel = Some([next(), next(), next()]);
            r.vel_from = us.topic.clone();
        }
        "wind" => {
            let mut c = us.fields.iter().map(|f| s.resample(&get(f), base, false));
            r.wind = Some([c.next().expect("north"), c.next().expect("east")]);
        }
        "phi" if us.fields.len() == 3 => {
            // Euler angles in rad (DataFlash ATT, AHR2): yaw unwrapped by the caller,
            // interpolated, wrapped back to (-pi, pi].
            for (ch, f) in us.channels.iter().zip(&us.fields) {
                let mut v = s.resample(&get(f), base, false);
                if *ch == "psi" {
                    v.iter_mut().for_each(|x| *x = wrap_pi(*x));
                }
                r.out.insert(ch, v);
            }
        }
        "rho" => {
            // Channels rho, h from the fields (density kg/m^3, altitude m) of one topic.
            r.out
                .insert("rho", s.resample(&get(&us.fields[0]), base, false));
            r.out
                .insert("h", s.resample(&get(&us.fields[1]), base, false));
        }
        name if us.hold => {
            let m = map.expect("servo channels come from a map");
            let v = servo_column(file, name, us, s, base, m, warnings);
            r.out.insert(us.channels[0], v);
        }
        _ => {
            for (ch, f) in us.channels.iter().zip(&us.fields) {
                r.out.insert(ch, s.resample(&get(f), base, false));
            }
        }
    }
}

/// What one topic contributed.
fn topic_report(us: &Use, s: &Src) -> TopicReport {
    TopicReport {
        topic: us.topic.clone(),
        instance: us.instance,
        messages: s.t.len(),
        rate_hz: if s.t.len() > 1 {
            (s.t.len() - 1) as f64 / (s.span().1 - s.span().0)
        } else {
            0.0
        },
        median_interval: s.median,
        gap_threshold: s.gap,
        gaps: s.gaps(),
        channels: us.channels.iter().map(|c| c.to_string()).collect(),
    }
}

/// Reports of one topic used for several channels (servo channels) merged into one.
fn merge_reports(reports: Vec<TopicReport>) -> Vec<TopicReport> {
    let mut merged: Vec<TopicReport> = Vec::new();
    for r in reports {
        match merged
            .iter_mut()
            .find(|m| m.topic == r.topic && m.instance == r.instance)
        {
            Some(m) => {
                for c in r.channels {
                    if !m.channels.contains(&c) {
                        m.channels.push(c);
                    }
                }
            }
            None => merged.push(r),
        }
    }
    merged
}

/// Warnings for the topics' gaps and the logger's dropouts.
fn gap_warnings(file: &str, u: &Topics, reports: &[TopicReport], warnings: &mut Vec<String>) {
    for r in reports.iter().filter(|r| !r.gaps.is_empty()) {
        let shown: Vec<String> = r
            .gaps
            .iter()
            .take(3)
            .map(|(t, d)| format!("{d:.3} s at t = {t:.3}"))
            .collect();
        warnings.push(format!(
            "{file}: {} {}: {} gap(s) longer than {:.4} s ({}{}); rows inside are NaN",
            r.topic,
            r.instance,
            r.gaps.len(),
            r.gap_threshold,
            shown.join(", "),
            if r.gaps.len() > 3 { ", ..." } else { "" }
        ));
    }
    for (ts, ms) in u.dropouts {
        warnings.push(format!(
            "{file}: logger dropout of {ms} ms after t = {:.3} s",
            *ts as f64 * 1e-6
        ));
    }
}

/// Whether a log without air-flow topics keeps its inertial velocity for the reconstruction
/// (the servo map's `wind` absent or "reconstruct", and an airspeed logged) instead of
/// deriving alpha, beta under an assumed wind.
fn reconstructs(map: Option<&ServoMap>, r: &Resampled) -> bool {
    let asked = matches!(
        map.and_then(|m| m.wind.as_deref()),
        None | Some("reconstruct")
    );
    asked && r.out.contains_key("V") && !(r.out.contains_key("alpha") && r.out.contains_key("beta"))
}

/// The inertial velocity as vn, ve, vd; then, unless the log is left to the reconstruction
/// ([`reconstructs`]), u, v, w from it (minus the wind estimate, if any) and the attitude, and
/// V, alpha, beta from them where the log has no airspeed or air-flow topic.
fn derive_air_data(
    file: &str,
    r: &mut Resampled,
    map: Option<&ServoMap>,
    nrows: usize,
    warnings: &mut Vec<String>,
) {
    let Some([vn, ve, vd]) = &r.vel else {
        return;
    };
    r.out.insert("vn", vn.clone());
    r.out.insert("ve", ve.clone());
    r.out.insert("vd", vd.clone());
    if reconstructs(map, r) {
        warnings.push(format!(
            "{file}: no air-flow topics: alpha, beta left to the air-data reconstruction (vn, ve, vd from {}; wind = \"none\" in the servo map derives them under still air)",
            r.vel_from
        ));
        return;
    }
    let out = &mut r.out;
    let (phi, th, psi) = (&out["phi"], &out["theta"], &out["psi"]);
    let mut uvw = [
        Vec::with_capacity(nrows),
        Vec::with_capacity(nrows),
        Vec::with_capacity(nrows),
    ];
    for k in 0..nrows {
        let (wn, we) = r.wind.as_ref().map_or((0.0, 0.0), |w| (w[0][k], w[1][k]));
        let b = ned_to_body([vn[k] - wn, ve[k] - we, vd[k]], phi[k], th[k], psi[k]);
        for c in 0..3 {
            uvw[c].push(b[c]);
        }
    }
    let (mut dv, mut da, mut db) = (Vec::new(), Vec::new(), Vec::new());
    for ((u, v), w) in uvw[0].iter().zip(&uvw[1]).zip(&uvw[2]) {
        let (v, a, b) = air_angles(*u, *v, *w);
        dv.push(v);
        da.push(a);
        db.push(b);
    }
    let mut derived = Vec::new();
    for (name, col) in [("V", dv), ("alpha", da), ("beta", db)] {
        if !out.contains_key(name) {
            out.insert(name, col);
            derived.push(name);
        }
    }
    let [uu, vv, ww] = uvw;
    out.insert("u", uu);
    out.insert("v", vv);
    out.insert("w", ww);
    let from = r.vel_from.clone();
    let air = if r.wind.is_some() {
        "minus the EKF wind estimate (wind_estimate, horizontal)"
    } else {
        "assuming still air (no wind)"
    };
    if !derived.is_empty() {
        warnings.push(format!(
            "{file}: {} derived from {from} velocity and attitude {air}; u, v, w likewise",
            derived.join(", ")
        ));
    } else {
        warnings.push(format!(
            "{file}: u, v, w from {from} velocity and attitude {air}"
        ));
    }
}

/// The flight log from the resampled columns; its NaN-row warning names times, not lines (the
/// resampled rows are no lines of the file).
fn assemble(
    u: &Topics,
    file: &str,
    base: Vec<f64>,
    mut out: BTreeMap<&'static str, Vec<f64>>,
    mut warnings: Vec<String>,
) -> Result<FlightLog, Px4Error> {
    let mut names = vec!["t".to_string()];
    let mut cols = vec![base];
    for c in layout_columns().skip(1) {
        if let Some(v) = out.remove(c) {
            names.push(c.to_string());
            cols.push(v);
        }
    }
    let table = Table::from_columns(u.path, names, cols)?;
    let mut log = FlightLog::from_table(table)?;
    let nan = log.nan_lines();
    for w in log.warnings.iter_mut() {
        if w.contains("row(s) with missing or NaN values in required columns") {
            let t = log.table.get("t").unwrap_or_default();
            let shown: Vec<String> = nan
                .iter()
                .take(5)
                .map(|&l| format!("{:.3}", t[l - 2]))
                .collect();
            *w = format!(
                "{file}: {} row(s) with missing or NaN values in required columns (t = {}{} s)",
                nan.len(),
                shown.join(", "),
                if nan.len() > 5 { ", ..." } else { "" }
            );
        }
    }
    for w in u.warnings {
        warnings.push(format!("{file}: {w}"));
    }
    warnings.append(&mut log.warnings);
    log.warnings = warnings;
    Ok(log)
}

/// Converts a parsed ULog into a flight log: chooses a topic for each channel, resamples every
/// one onto a common time base at the map's (or the option's) rate, marks gaps, derives the
/// air data a log without air-flow sensors lacks, and reports what each topic contributed.
pub fn ulog_flight_log(
    u: &ULog,
    map: Option<&ServoMap>,
    opts: &UlogOptions,
) -> Result<UlogFlightLog, Px4Error> {
    if let Some(m) = map {
        m.check_kind(LogFamily::Ulog)?;
    }
    let u = Topics::of_ulog(u);
    let mut sel = Selection::default();
    select_inertial(&u, &mut sel);
    select_air_data(&u, map, &mut sel);
    select_servos(&u, map, LogFamily::Ulog, &mut sel);
    convert(&u, &sel, map, opts)
}

/// The conversion once the topics are chosen (ULog and DataFlash alike): refuses what is
/// missing, resamples every chosen topic onto a common time base at the map's (or the
/// option's) rate, marks gaps, derives the air data a log without air-flow sensors lacks, and
/// reports what each topic contributed.
pub(super) fn convert(
    u: &Topics,
    sel: &Selection,
    map: Option<&ServoMap>,
    opts: &UlogOptions,
) -> Result<UlogFlightLog, Px4Error> {
    let file = u.path.display().to_string();
    let gap_opt = opts.gap.or(map.and_then(|m| m.gap));
    let rate = opts.rate.or(map.and_then(|m| m.rate)).unwrap_or(100.0);
    if !(rate.is_finite() && rate > 0.0) {
        return Err(Px4Error::Other {
            file,
            reason: format!("rate {rate} Hz: must be > 0"),
        });
    }
    if !sel.missing.is_empty() {
        return Err(Px4Error::Missing {
            file,
            missing: sel.missing.clone(),
        });
    }
    let srcs = sources(u, &sel.uses, gap_opt);
    let (t0, t1) = common_span(&file, sel, &srcs)?;
    let dt = 1.0 / rate;
    crate::limits::check_run("resampling the log", t1 - t0, rate, dt).map_err(|reason| {
        Px4Error::Other {
            file: file.clone(),
            reason,
        }
    })?;
    let nrows = ((t1 - t0) / dt + 1e-9).floor() as usize + 1;
    let base: Vec<f64> = (0..nrows).map(|k| t0 + k as f64 * dt).collect();

    let mut warnings: Vec<String> = Vec::new();
    let mut r = Resampled::default();
    let mut reports = Vec::new();
    for (us, s) in sel.uses.iter().zip(&srcs) {
        resample_use(&file, us, s, &base, map, &mut r, &mut warnings);
        reports.push(topic_report(us, s));
    }
    let merged = merge_reports(reports);
    gap_warnings(&file, u, &merged, &mut warnings);
    if let (Some(s), Some(a)) = (r.out.remove("de_sym"), r.out.remove("de_asy")) {
        r.out
            .insert("de_l", s.iter().zip(&a).map(|(s, a)| s + a).collect());
        r.out
            .insert("de_r", s.iter().zip(&a).map(|(s, a)| s - a).collect());
    }
    derive_air_data(&file, &mut r, map, nrows, &mut warnings);
    let log = assemble(u, &file, base, r.out, warnings)?;
    Ok(UlogFlightLog {
        log,
        rate,
        topics: merged,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::quat_from_euler as euler_to_quat;

    fn topic(name: &str, t_us: &[u64], fields: &[(&str, Vec<f64>)]) -> Topic {
        Topic {
            name: name.into(),
            multi_id: 0,
            timestamp: t_us.to_vec(),
            fields: fields
                .iter()
                .map(|(n, v)| (n.to_string(), v.clone()))
                .collect(),
        }
    }

    /// 2 s of level flight at 200 Hz on every topic, pitched 5 deg, flying north at 20 m/s
    /// against a 2 m/s wind from the north; controls at 50 Hz.
    fn synthetic() -> ULog {
        let n = 401;
        let t: Vec<u64> = (0..n).map(|k| 10_000_000 + 5_000 * k as u64).collect();
        let th = 5f64.to_radians();
        let q = euler_to_quat(0.0, th, 0.0);
        let c = |x: f64| vec![x; n];
        let tc: Vec<u64> = (0..101).map(|k| 10_000_000 + 20_000 * k as u64).collect();
        let ramp: Vec<f64> = (0..101).map(|k| 1000.0 + 10.0 * k as f64).collect();
        let mut out = vec![
            topic(
                "vehicle_attitude",
                &t,
                &[
                    ("q[0]", c(q[0])),
                    ("q[1]", c(q[1])),
                    ("q[2]", c(q[2])),
                    ("q[3]", c(q[3])),
                ],
            ),
            topic(
                "vehicle_angular_velocity",
                &t,
                &[("xyz[0]", c(0.1)), ("xyz[1]", c(0.2)), ("xyz[2]", c(0.3))],
            ),
            topic(
                "sensor_combined",
                &t,
                &[
                    ("accelerometer_m_s2[0]", c(0.0)),
                    ("accelerometer_m_s2[1]", c(0.0)),
                    ("accelerometer_m_s2[2]", c(-9.8)),
                ],
            ),
            topic("airspeed", &t, &[("true_airspeed_m_s", c(22.0))]),
            topic(
                "vehicle_global_position",
                &t,
                &[("lat", c(47.3977)), ("lon", c(8.5456))],
            ),
            topic(
                "vehicle_local_position",
                &t,
                &[
                    ("x", c(0.0)),
                    ("y", c(0.0)),
                    ("z", c(-50.0)),
                    ("vx", c(20.0)),
                    ("vy", c(0.0)),
                    ("vz", c(0.0)),
                ],
            ),
            topic(
                "wind_estimate",
                &t,
                &[("windspeed_north", c(-2.0)), ("windspeed_east", c(0.0))],
            ),
            topic(
                "actuator_controls_0",
                &tc,
                &[
                    (
                        "control[1]",
                        ramp.iter().map(|r| (r - 1500.0) / 500.0).collect(),
                    ),
                    ("control[0]", vec![0.0; 101]),
                ],
            ),
            topic(
                "actuator_outputs",
                &tc,
                &[
                    ("output[0]", ramp.clone()),
                    ("output[1]", vec![1500.0; 101]),
                    ("output[2]", vec![900.0; 101]),
                ],
            ),
        ];
        // A 0.1 s hole in the airspeed topic (samples 1.0 .. 1.1 s missing).
        let a = &mut out[3];
        let keep: Vec<usize> = (0..n).filter(|&k| !(201..220).contains(&k)).collect();
        a.timestamp = keep.iter().map(|&k| t[k]).collect();
        a.fields[0].1 = keep.iter().map(|_| 22.0).collect();
        ULog {
            path: "synthetic.ulg".into(),
            topics: out,
            ..ULog::default()
        }
    }

    const MAP: &str = r#"
        topic = "actuator_controls_0"
        [de_sym]
        channel = 1
        range = [-1, 1]
        rad = [0.3, -0.3]
        [de_asy]
        channel = 0
        range = [-1, 1]
        rad = [-0.2, 0.2]
        [dr]
        channel = 0
        topic = "actuator_outputs"
        range = [1000, 2000]
        deg = [-10, 10]
        [thr]
        channel = 2
        topic = "actuator_outputs"
        range = [1000, 2000]
    "#;

    #[test]
    fn synthetic_log_resampling_holds_commands_and_marks_gaps() {
        let u = synthetic();
        // Without air-flow topics the default leaves alpha, beta to the reconstruction.
        let m = ServoMap::from_str(MAP, Path::new("s.toml")).unwrap();
        let r = ulog_flight_log(&u, Some(&m), &UlogOptions::default()).unwrap();
        assert!(!r.log.has_air_angles());
        assert!((r.log.table.get("vn").unwrap()[50] - 20.0).abs() < 1e-9);
        let m =
            ServoMap::from_str(&format!("wind = \"none\"\n{MAP}"), Path::new("s.toml")).unwrap();
        let r = ulog_flight_log(
            &u,
            Some(&m),
            &UlogOptions {
                rate: Some(100.0),
                gap: None,
            },
        )
        .unwrap();
        let log = &r.log;
        assert_eq!(log.len(), 201);
        assert_eq!(log.t()[0], 10.0);
        // still air: alpha = theta, V from the airspeed topic.
        let a = log.col("alpha");
        assert!((a[50] - 5f64.to_radians()).abs() < 1e-9);
        assert_eq!(log.col("V")[50], 22.0);
        assert_eq!(log.table.get("lat").unwrap()[7], 47.3977);
        assert_eq!(log.table.get("lon").unwrap()[7], 8.5456);
        // The airspeed hole (1.000 .. 1.100 s after start, > 5 x 5 ms): rows strictly inside
        // are NaN, the rows at its ends are samples.
        let v = log.col("V");
        assert_eq!(v[100], 22.0);
        assert!(v[101..110].iter().all(|x| x.is_nan()), "{:?}", &v[99..112]);
        assert_eq!(v[110], 22.0);
        assert!(
            log.warnings
                .iter()
                .any(|w| w.contains("airspeed 0: 1 gap(s)")),
            "{:?}",
            log.warnings
        );
        // Commands held: de_sym from control[1] = (ramp - 1500) / 500 at 50 Hz, mapped
        // [-1, 1] -> [0.3, -0.3]; at t = 10.01 s (between the 10.00 and 10.02 samples) the
        // 10.00 value is held, not interpolated.
        let de_l = log.col("de_l");
        let de_sym_at = |k: usize| -0.3 * ((1000.0 + 10.0 * k as f64) - 1500.0) / 500.0;
        assert!((de_l[0] - de_sym_at(0)).abs() < 1e-12);
        assert!((de_l[1] - de_sym_at(0)).abs() < 1e-12);
        assert!((de_l[2] - de_sym_at(1)).abs() < 1e-12);
        assert_eq!(log.col("de_r")[2], de_l[2]);
        // dr from another topic with a degree map; thr: 900 us is below the range, clamped
        // to 0 and said so.
        assert!((log.col("dr")[0] - (-10f64).to_radians()).abs() < 1e-12);
        assert!(log.col("thr").iter().all(|&x| x == 0.0));
        assert!(log
            .warnings
            .iter()
            .any(|w| w.contains("thr: 201 row(s) outside 0..1")));
        // Still air by default; with wind = "estimate" the 2 m/s headwind is removed.
        assert!((log.col("V")[0] - 22.0).abs() < 1e-12);
        let u_body = log.table.get("u").unwrap()[0];
        assert!((u_body - 20.0 * 5f64.to_radians().cos()).abs() < 1e-9);
        let m2 = ServoMap::from_str(&format!("wind = \"estimate\"\n{MAP}"), Path::new("s.toml"))
            .unwrap();
        let r2 = ulog_flight_log(&u, Some(&m2), &UlogOptions::default()).unwrap();
        let u_air = r2.log.table.get("u").unwrap()[0];
        assert!((u_air - 22.0 * 5f64.to_radians().cos()).abs() < 1e-9);
        assert!(r2.log.warnings.iter().any(|w| w.contains("wind estimate")));
        // An explicit gap threshold larger than the hole interpolates across it.
        let r3 = ulog_flight_log(
            &u,
            Some(&m),
            &UlogOptions {
                rate: None,
                gap: Some(0.2),
            },
        )
        .unwrap();
        assert!(r3.log.col("V").iter().all(|x| x.is_finite()));
    }

    #[test]
    fn logged_angles_are_used_and_missing_pieces_listed() {
        let mut u = synthetic();
        let t = u.topics[0].timestamp.clone();
        let n = t.len();
        u.topics
            .push(topic("airflow_aoa", &t, &[("aoa_rad", vec![0.07; n])]));
        u.topics
            .push(topic("airflow_slip", &t, &[("slip_rad", vec![-0.01; n])]));
        let m = ServoMap::from_str(MAP, Path::new("s.toml")).unwrap();
        let r = ulog_flight_log(&u, Some(&m), &UlogOptions::default()).unwrap();
        assert_eq!(r.log.col("alpha")[3], 0.07);
        assert_eq!(r.log.col("beta")[3], -0.01);
        assert!(!r.log.warnings.iter().any(|w| w.contains("derived")));
        // Take away the rates, the accelerometer and the position (no airflow either).
        let mut u = synthetic();
        u.topics.retain(|t| {
            !matches!(
                t.name.as_str(),
                "vehicle_angular_velocity" | "sensor_combined" | "vehicle_local_position"
            )
        });
        let e = ulog_flight_log(&u, Some(&m), &UlogOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("synthetic.ulg: cannot make a flight log"),
            "{e}"
        );
        assert!(e.contains("p, q, r: topic vehicle_angular_velocity"), "{e}");
        assert!(e.contains("ax, ay, az: topic sensor_combined"), "{e}");
        assert!(
            e.contains("alpha, beta: topics airflow_aoa, airflow_slip, or vehicle_local_position"),
            "{e}"
        );
        // A map without dr and thr.
        let short =
            ServoMap::from_str(&MAP[..MAP.find("[dr]").unwrap()], Path::new("s.toml")).unwrap();
        let e = ulog_flight_log(&synthetic(), Some(&short), &UlogOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("dr, thr: not in the servo map s.toml"), "{e}");
    }
}
