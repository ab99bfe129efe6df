//! Column maps: a TOML file that says how a CSV in some other layout becomes a conventions.md
//! flight log (source column, unit, scale, offset, sign per channel; the time column; and
//! channels derived from quaternions, earth-frame velocities or symmetric/asymmetric
//! elevator). See `flight_logs/maps/README.md` for the file format.
//!
//! Each channel's SI value is `sign * scale * convert(raw) + offset`, where `convert` turns
//! the unit into SI (or, for `pwm`/`normalized`/`percent` surfaces, into a normalised
//! deflection that `scale` turns into radians).

use super::kinematics::{air_angles, ned_to_body, quat_to_euler};
use super::log::{layout_columns, FlightLog, REQUIRED};
use super::table::{Table, TableError};
use crate::G0;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Why a column map cannot be read or applied; every variant names the map file.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// The map file cannot be read.
    #[error("{map}: cannot read: {reason}")]
    Read {
        /// The map file as given.
        map: String,
        /// The I/O error.
        reason: String,
    },
    /// The map is not valid TOML, has unknown or mistyped keys, or a wrong `format`.
    #[error("{map}: {reason}")]
    Toml {
        /// The map file as given.
        map: String,
        /// The parser's message.
        reason: String,
    },
    /// A channel's (or `[quaternion]`, `[velocity]`, time `t`) field is invalid: unknown
    /// channel, unit not for that quantity, sign not +-1, bad range or trim, conflicting
    /// channels.
    #[error("{map}: channel \"{channel}\", field \"{field}\": {reason}")]
    Field {
        /// The map file as given.
        map: String,
        /// The channel (`de_l`, `t`) or section (`quaternion`, `velocity`) at fault.
        channel: String,
        /// Its field (`unit`, `scale`, `range`, `column`, ...).
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// A source column the map names is not in the CSV.
    #[error("{map}: channel \"{channel}\": source column \"{column}\" is not in {csv} (it has: {})", present.join(", "))]
    NoColumn {
        /// The map file as given.
        map: String,
        /// The channel (or section) that names the column.
        channel: String,
        /// The source column it names.
        column: String,
        /// The CSV being read.
        csv: String,
        /// The columns the CSV has.
        present: Vec<String>,
    },
    /// After mapping and deriving, required flight-log channels are still absent.
    #[error("{map}: no mapping for required channel(s) {} (reading {csv}); give [channels.NAME] (column or constant) or a [quaternion]/[velocity] section", missing.join(", "))]
    Missing {
        /// The map file as given.
        map: String,
        /// The CSV being read.
        csv: String,
        /// The required conventions.md channels nothing gives.
        missing: Vec<String>,
    },
    /// The CSV itself, or the translated log, failed a table check (unreadable, a bad
    /// field, time not increasing).
    #[error(transparent)]
    Table(#[from] TableError),
}

/// A source column, named by its header label (`column = "alpha"`) or by its 1-based
/// position (`column = 3`: the third column of the CSV, of a MAT log's matrix, or of its
/// per-channel arrays in file order).
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
#[serde(untagged)]
pub enum ColumnRef {
    /// 1-based position.
    Index(usize),
    /// Header label.
    Name(String),
}

impl std::fmt::Display for ColumnRef {
    /// A label as it is, a position as `#3`.
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match self {
            ColumnRef::Index(k) => write!(f, "#{k}"),
            ColumnRef::Name(n) => f.write_str(n),
        }
    }
}

/// One channel: where it comes from and how it becomes SI.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChannelSpec {
    /// Source column in the log (label or 1-based position).
    pub column: Option<ColumnRef>,
    /// A constant value (SI) instead of a column, for a channel the log does not have
    /// (reported as a warning).
    pub constant: Option<f64>,
    /// Unit of the source column; default SI for the channel.
    pub unit: Option<String>,
    /// Multiplier after unit conversion (rad per unit of a normalised surface command).
    pub scale: Option<f64>,
    /// Added last, in SI.
    pub offset: Option<f64>,
    /// +1 or -1.
    pub sign: Option<f64>,
    /// For `pwm`/`us` units: the output range [low, high].
    pub range: Option<[f64; 2]>,
    /// For `pwm`/`us` surfaces: the centre value (default mid-range).
    pub trim: Option<f64>,
}

/// The `[time]` section: where `t` comes from.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    /// Source column of the time stamps (label or 1-based position).
    pub column: ColumnRef,
    /// s (default), ms or us.
    pub unit: Option<String>,
    /// Seconds added after unit conversion.
    pub offset: Option<f64>,
    /// Start the time base at 0 (subtract the first sample) after the offset.
    pub zero: Option<bool>,
}

/// The `[quaternion]` section: phi, theta, psi from a body-to-NED attitude quaternion
/// (normalised per sample, [`quat_to_euler`]).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuaternionSpec {
    /// Four source columns (labels or 1-based positions).
    pub columns: Vec<ColumnRef>,
    /// "wxyz" (scalar first, default, PX4) or "xyzw".
    pub order: Option<String>,
}

/// The `[velocity]` section: u, v, w from a velocity in body or NED axes, and from them V,
/// alpha, beta where those are not mapped.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VelocitySpec {
    /// Three source columns (labels or 1-based positions).
    pub columns: Vec<ColumnRef>,
    /// "ned" (earth frame, needs the attitude) or "body".
    pub frame: String,
    /// Speed unit of the columns (default m/s).
    pub unit: Option<String>,
    /// Constant wind (m/s, NED) subtracted from an earth-frame velocity; default still air.
    pub wind: Option<[f64; 3]>,
}

/// A parsed column-map file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColumnMap {
    /// `"mavid-column-map"` when given (anything else is refused).
    pub format: Option<String>,
    /// Free text saying which logger or layout the map is for.
    pub description: Option<String>,
    /// The time column (`[time]`).
    pub time: TimeSpec,
    /// The `[channels.NAME]` entries by conventions.md channel name (plus de_sym, de_asy).
    #[serde(default)]
    pub channels: BTreeMap<String, ChannelSpec>,
    /// Attitude from a quaternion instead of phi, theta, psi channels.
    pub quaternion: Option<QuaternionSpec>,
    /// u, v, w (and derived V, alpha, beta) from a velocity.
    pub velocity: Option<VelocitySpec>,
    /// The map file (not a key of the file: set when read, named in errors).
    #[serde(skip)]
    pub path: PathBuf,
}

/// What kind of quantity a channel is, which decides the units it accepts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Speed,
    Angle,
    Rate,
    Accel,
    Length,
    Surface,
    Throttle,
    Density,
    Degrees,
}

/// Channels a map may give: the conventions.md columns (t excepted) and de_sym/de_asy.
fn kind_of(channel: &str) -> Option<Kind> {
    Some(match channel {
        "V" | "u" | "v" | "w" | "vn" | "ve" | "vd" => Kind::Speed,
        "alpha" | "beta" | "phi" | "theta" | "psi" => Kind::Angle,
        "p" | "q" | "r" => Kind::Rate,
        "ax" | "ay" | "az" => Kind::Accel,
        "n" | "e" | "d" | "h" => Kind::Length,
        "de_l" | "de_r" | "dr" | "de_sym" | "de_asy" => Kind::Surface,
        "thr" => Kind::Throttle,
        "rho" => Kind::Density,
        "lat" | "lon" => Kind::Degrees,
        _ => return None,
    })
}

/// Factor to SI of a plain unit for a kind, or the list of accepted units.
fn unit_factor(kind: Kind, unit: &str) -> Result<f64, &'static str> {
    let u = unit.trim();
    let f = match kind {
        Kind::Speed => match u {
            "m/s" => 1.0,
            "kn" | "kt" | "knot" | "knots" => 1852.0 / 3600.0,
            "km/h" | "kph" => 1.0 / 3.6,
            "ft/s" => 0.3048,
            "mph" => 0.44704,
            _ => return Err("m/s, kn, km/h, ft/s, mph"),
        },
        Kind::Angle | Kind::Surface => match u {
            "rad" => 1.0,
            "deg" => crate::RAD_PER_DEG,
            _ => {
                return Err(if kind == Kind::Surface {
                    "rad, deg, or a normalised command: normalized, percent, pwm (us) with range = [lo, hi] and scale = rad at full deflection"
                } else {
                    "rad, deg"
                })
            }
        },
        Kind::Rate => match u {
            "rad/s" => 1.0,
            "deg/s" => crate::RAD_PER_DEG,
            _ => return Err("rad/s, deg/s"),
        },
        Kind::Accel => match u {
            "m/s^2" | "m/s2" => 1.0,
            "g" => G0,
            "ft/s^2" | "ft/s2" => 0.3048,
            _ => return Err("m/s^2, g, ft/s^2"),
        },
        Kind::Length => match u {
            "m" => 1.0,
            "ft" => 0.3048,
            "km" => 1000.0,
            _ => return Err("m, ft, km"),
        },
        Kind::Throttle => match u {
            "normalized" | "1" => 1.0,
            "percent" | "%" => 0.01,
            _ => return Err("normalized (0..1), percent, pwm (us) with range = [lo, hi]"),
        },
        Kind::Density => match u {
            "kg/m^3" | "kg/m3" => 1.0,
            "slug/ft^3" | "slug/ft3" => 515.378_818,
            _ => return Err("kg/m^3, slug/ft^3"),
        },
        Kind::Degrees => match u {
            "deg" => 1.0,
            "rad" => crate::DEG_PER_RAD,
            "1e-7deg" | "degE7" => 1e-7,
            _ => return Err("deg, rad, degE7"),
        },
    };
    Ok(f)
}

fn default_unit(kind: Kind) -> &'static str {
    match kind {
        Kind::Speed => "m/s",
        Kind::Angle | Kind::Surface => "rad",
        Kind::Rate => "rad/s",
        Kind::Accel => "m/s^2",
        Kind::Length => "m",
        Kind::Throttle => "normalized",
        Kind::Density => "kg/m^3",
        Kind::Degrees => "deg",
    }
}

/// The resolved conversion of one channel: raw -> SI.
#[derive(Debug, Clone, Copy)]
struct Conversion {
    /// SI = sign * scale * ((raw - centre) * factor) + offset. Plain units: centre 0,
    /// factor = the unit's SI factor. PWM surfaces: centre = trim, factor = 1 / the larger
    /// half-range (so full command is +-1); PWM throttle: centre = low, factor = 1/(high-low).
    centre: f64,
    factor: f64,
    scale: f64,
    sign: f64,
    offset: f64,
}

impl Conversion {
    fn apply(&self, raw: f64) -> f64 {
        self.sign * self.scale * ((raw - self.centre) * self.factor) + self.offset
    }
}

impl ColumnMap {
    /// Reads and checks a map file.
    pub fn read(path: &Path) -> Result<ColumnMap, MapError> {
        let text = std::fs::read_to_string(path).map_err(|e| MapError::Read {
            map: path.display().to_string(),
            reason: e.to_string(),
        })?;
        ColumnMap::from_str(&text, path)
    }

    /// Parses and checks map text (`path` names it in errors).
    pub fn from_str(text: &str, path: &Path) -> Result<ColumnMap, MapError> {
        let mut m: ColumnMap = toml::from_str(text).map_err(|e| MapError::Toml {
            map: path.display().to_string(),
            reason: e.to_string(),
        })?;
        m.path = path.to_path_buf();
        m.check()?;
        Ok(m)
    }

    fn name(&self) -> String {
        self.path.display().to_string()
    }

    fn field_err(&self, channel: &str, field: &str, reason: impl Into<String>) -> MapError {
        MapError::Field {
            map: self.name(),
            channel: channel.to_string(),
            field: field.to_string(),
            reason: reason.into(),
        }
    }

    fn check(&self) -> Result<(), MapError> {
        if let Some(f) = &self.format {
            if f != "mavid-column-map" {
                return Err(MapError::Toml {
                    map: self.name(),
                    reason: format!("format = \"{f}\": expected \"mavid-column-map\""),
                });
            }
        }
        time_factor(self.time.unit.as_deref()).map_err(|r| self.field_err("t", "unit", r))?;
        for (name, spec) in &self.channels {
            self.conversion(name, spec)?;
        }
        let has = |c: &str| self.channels.contains_key(c);
        if (has("de_sym") || has("de_asy")) && (has("de_l") || has("de_r")) {
            return Err(self.field_err(
                if has("de_sym") { "de_sym" } else { "de_asy" },
                "column",
                "give either de_l/de_r or de_sym/de_asy, not both",
            ));
        }
        if has("de_sym") != has("de_asy") {
            let missing = if has("de_sym") { "de_asy" } else { "de_sym" };
            return Err(self.field_err(
                missing,
                "column",
                "de_sym and de_asy come together (use constant = 0 for one the log lacks)",
            ));
        }
        if let Some(q) = &self.quaternion {
            if q.columns.len() != 4 {
                return Err(self.field_err(
                    "quaternion",
                    "columns",
                    format!("needs 4 columns, has {}", q.columns.len()),
                ));
            }
            match q.order.as_deref() {
                None | Some("wxyz") | Some("xyzw") => {}
                Some(o) => {
                    return Err(self.field_err(
                        "quaternion",
                        "order",
                        format!("\"{o}\": expected \"wxyz\" or \"xyzw\""),
                    ))
                }
            }
            for c in ["phi", "theta", "psi"] {
                if has(c) {
                    return Err(self.field_err(
                        c,
                        "column",
                        "given both as a channel and by [quaternion]; keep one",
                    ));
                }
            }
        }
        if let Some(v) = &self.velocity {
            if v.columns.len() != 3 {
                return Err(self.field_err(
                    "velocity",
                    "columns",
                    format!("needs 3 columns, has {}", v.columns.len()),
                ));
            }
            if v.frame != "ned" && v.frame != "body" {
                return Err(self.field_err(
                    "velocity",
                    "frame",
                    format!("\"{}\": expected \"ned\" or \"body\"", v.frame),
                ));
            }
            unit_factor(Kind::Speed, v.unit.as_deref().unwrap_or("m/s")).map_err(|ok| {
                self.field_err(
                    "velocity",
                    "unit",
                    format!(
                        "\"{}\" is not a speed unit ({ok})",
                        v.unit.as_deref().unwrap_or("")
                    ),
                )
            })?;
            if v.wind.is_some() && v.frame == "body" {
                return Err(self.field_err(
                    "velocity",
                    "wind",
                    "a constant NED wind applies to frame = \"ned\" only",
                ));
            }
        }
        Ok(())
    }

    fn conversion(&self, name: &str, spec: &ChannelSpec) -> Result<Conversion, MapError> {
        let kind = kind_of(name).ok_or_else(|| {
            self.field_err(
                name,
                "name",
                "not a conventions.md channel (V alpha beta p q r phi theta psi ax ay az de_l de_r dr thr u v w n e d h rho lat lon, or de_sym de_asy)",
            )
        })?;
        match (&spec.column, &spec.constant) {
            (Some(_), Some(_)) => {
                return Err(self.field_err(name, "constant", "give column or constant, not both"))
            }
            (None, None) => {
                return Err(self.field_err(name, "column", "missing (or give constant = VALUE)"))
            }
            _ => {}
        }
        let sign = spec.sign.unwrap_or(1.0);
        if sign != 1.0 && sign != -1.0 {
            return Err(self.field_err(name, "sign", format!("{sign}: must be 1 or -1")));
        }
        let scale = spec.scale.unwrap_or(1.0);
        if !scale.is_finite() || scale == 0.0 {
            return Err(self.field_err(
                name,
                "scale",
                format!("{scale}: must be finite, non-zero"),
            ));
        }
        let offset = spec.offset.unwrap_or(0.0);
        if !offset.is_finite() {
            return Err(self.field_err(name, "offset", "must be finite"));
        }
        let unit = spec.unit.as_deref().unwrap_or(default_unit(kind)).trim();
        let normalised_surface = |c: Conversion| {
            if kind == Kind::Surface && spec.scale.is_none() {
                Err(self.field_err(
                    name,
                    "scale",
                    format!("unit \"{unit}\" is a normalised command: give scale = the deflection in rad at full command (1.0)"),
                ))
            } else {
                Ok(c)
            }
        };
        if spec.range.is_some() && !matches!(unit, "pwm" | "us") {
            return Err(self.field_err(name, "range", "only for unit = \"pwm\" (or \"us\")"));
        }
        if spec.trim.is_some() && !matches!(unit, "pwm" | "us") {
            return Err(self.field_err(name, "trim", "only for unit = \"pwm\" (or \"us\")"));
        }
        match unit {
            "pwm" | "us" if matches!(kind, Kind::Surface | Kind::Throttle) => {
                let [lo, hi] = spec.range.ok_or_else(|| {
                    self.field_err(
                        name,
                        "range",
                        "unit \"pwm\" needs range = [low, high] (e.g. [1000, 2000])",
                    )
                })?;
                if hi <= lo || !lo.is_finite() || !hi.is_finite() {
                    return Err(self.field_err(
                        name,
                        "range",
                        format!("[{lo}, {hi}]: need low < high"),
                    ));
                }
                if kind == Kind::Throttle {
                    if spec.trim.is_some() {
                        return Err(self.field_err(
                            name,
                            "trim",
                            "throttle maps range to 0..1; no trim",
                        ));
                    }
                    Ok(Conversion {
                        centre: lo,
                        factor: 1.0 / (hi - lo),
                        scale,
                        sign,
                        offset,
                    })
                } else {
                    let trim = spec.trim.unwrap_or(0.5 * (lo + hi));
                    if !(trim > lo && trim < hi) {
                        return Err(self.field_err(
                            name,
                            "trim",
                            format!("{trim} is outside range [{lo}, {hi}]"),
                        ));
                    }
                    let half = (hi - trim).max(trim - lo);
                    normalised_surface(Conversion {
                        centre: trim,
                        factor: 1.0 / half,
                        scale,
                        sign,
                        offset,
                    })
                }
            }
            "normalized" | "percent" | "%" if kind == Kind::Surface => {
                let factor = if unit == "normalized" { 1.0 } else { 0.01 };
                normalised_surface(Conversion {
                    centre: 0.0,
                    factor,
                    scale,
                    sign,
                    offset,
                })
            }
            _ => {
                let factor = unit_factor(kind, unit).map_err(|ok| {
                    self.field_err(
                        name,
                        "unit",
                        format!("\"{unit}\" is not a unit for {name} (use {ok})"),
                    )
                })?;
                Ok(Conversion {
                    centre: 0.0,
                    factor,
                    scale,
                    sign,
                    offset,
                })
            }
        }
    }

    /// Column `column` of `raw`, for `channel` (an error naming both when absent).
    fn column<'t>(
        &self,
        raw: &'t Table,
        channel: &str,
        column: &ColumnRef,
    ) -> Result<&'t [f64], MapError> {
        let found = match column {
            ColumnRef::Name(n) => raw.get(n),
            ColumnRef::Index(k) => k.checked_sub(1).and_then(|i| raw.get_at(i)),
        };
        found.ok_or_else(|| MapError::NoColumn {
            map: self.name(),
            channel: channel.to_string(),
            column: column.to_string(),
            csv: raw.path.display().to_string(),
            present: raw.names().to_vec(),
        })
    }

    /// t in seconds: unit, offset, and optionally zeroed at the first sample.
    fn time_column(&self, raw: &Table) -> Result<Vec<f64>, MapError> {
        let tf =
            time_factor(self.time.unit.as_deref()).map_err(|r| self.field_err("t", "unit", r))?;
        let toff = self.time.offset.unwrap_or(0.0);
        let mut t: Vec<f64> = self
            .column(raw, "t", &self.time.column)?
            .iter()
            .map(|x| x * tf + toff)
            .collect();
        if self.time.zero.unwrap_or(false) {
            if let Some(&t0) = t.first() {
                t.iter_mut().for_each(|x| *x -= t0);
            }
        }
        Ok(t)
    }

    /// The `[channels]` converted to SI (constants said so), de_sym/de_asy turned into de_l,
    /// de_r.
    fn plain_channels(
        &self,
        raw: &Table,
        out: &mut BTreeMap<String, Vec<f64>>,
        warnings: &mut Vec<String>,
    ) -> Result<(), MapError> {
        let n = raw.len();
        let mut constants = Vec::new();
        for (name, spec) in &self.channels {
            let c = self.conversion(name, spec)?;
            let v: Vec<f64> = match (&spec.column, spec.constant) {
                (Some(column), _) => self
                    .column(raw, name, column)?
                    .iter()
                    .map(|&x| c.apply(x))
                    .collect(),
                (None, Some(k)) => {
                    constants.push(format!("{name} = {k}"));
                    vec![k; n]
                }
                (None, None) => unreachable!("checked at read"),
            };
            out.insert(name.clone(), v);
        }
        if !constants.is_empty() {
            warnings.push(format!(
                "{}: channel(s) not in the log, set to constants: {}",
                self.name(),
                constants.join(", ")
            ));
        }
        if let (Some(s), Some(a)) = (out.remove("de_sym"), out.remove("de_asy")) {
            out.insert(
                "de_l".into(),
                s.iter().zip(&a).map(|(s, a)| s + a).collect(),
            );
            out.insert(
                "de_r".into(),
                s.iter().zip(&a).map(|(s, a)| s - a).collect(),
            );
        }
        Ok(())
    }

    /// phi, theta, psi from the `[quaternion]` columns.
    fn attitude(&self, raw: &Table, qs: &QuaternionSpec) -> Result<[Vec<f64>; 3], MapError> {
        let n = raw.len();
        let cols: Vec<&[f64]> = qs
            .columns
            .iter()
            .map(|c| self.column(raw, "quaternion", c))
            .collect::<Result<_, _>>()?;
        let xyzw = qs.order.as_deref() == Some("xyzw");
        let mut e = [
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        ];
        #[allow(clippy::needless_range_loop)]
        for i in 0..n {
            let q = if xyzw {
                [cols[3][i], cols[0][i], cols[1][i], cols[2][i]]
            } else {
                [cols[0][i], cols[1][i], cols[2][i], cols[3][i]]
            };
            let (f, t, p) = quat_to_euler(q);
            e[0].push(f);
            e[1].push(t);
            e[2].push(p);
        }
        Ok(e)
    }

    /// u, v, w from the `[velocity]` section: body-frame columns as they are, earth-frame
    /// ones minus the constant wind and rotated with the attitude (said so).
    fn body_velocity(
        &self,
        raw: &Table,
        vs: &VelocitySpec,
        out: &mut BTreeMap<String, Vec<f64>>,
        warnings: &mut Vec<String>,
    ) -> Result<(), MapError> {
        let n = raw.len();
        let f = unit_factor(Kind::Speed, vs.unit.as_deref().unwrap_or("m/s"))
            .map_err(|_| self.field_err("velocity", "unit", "not a speed unit"))?;
        let cols: Vec<&[f64]> = vs
            .columns
            .iter()
            .map(|c| self.column(raw, "velocity", c))
            .collect::<Result<_, _>>()?;
        let wind = vs.wind.unwrap_or([0.0; 3]);
        let mut uvw = [
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        ];
        if vs.frame == "ned" {
            let att: Vec<&Vec<f64>> = ["phi", "theta", "psi"]
                .iter()
                .map(|a| {
                    out.get(*a).ok_or_else(|| {
                        self.field_err(
                            "velocity",
                            "frame",
                            format!("an earth-frame (ned) velocity needs the attitude, but {a} is not mapped (give [channels.{a}] or [quaternion])"),
                        )
                    })
                })
                .collect::<Result<_, _>>()?;
            for i in 0..n {
                let v = [
                    cols[0][i] * f - wind[0],
                    cols[1][i] * f - wind[1],
                    cols[2][i] * f - wind[2],
                ];
                let b = ned_to_body(v, att[0][i], att[1][i], att[2][i]);
                for k in 0..3 {
                    uvw[k].push(b[k]);
                }
            }
        } else {
            for (k, c) in uvw.iter_mut().enumerate() {
                c.extend(cols[k].iter().map(|x| x * f));
            }
        }
        for (k, name) in ["u", "v", "w"].iter().enumerate() {
            if out.contains_key(*name) {
                return Err(self.field_err(
                    name,
                    "column",
                    "given both as a channel and by [velocity]; keep one",
                ));
            }
            out.insert(name.to_string(), std::mem::take(&mut uvw[k]));
        }
        let air = if vs.wind.is_some() {
            format!("minus the constant wind {:?} m/s (NED)", wind)
        } else {
            "assuming still air (no wind)".to_string()
        };
        warnings.push(format!(
            "{}: u, v, w are the {} velocity ({}){} {air}",
            self.name(),
            vs.frame.to_uppercase(),
            vs.columns
                .iter()
                .map(ColumnRef::to_string)
                .collect::<Vec<_>>()
                .join(", "),
            if vs.frame == "ned" {
                " rotated into body axes,"
            } else {
                ","
            }
        ));
        Ok(())
    }

    /// V, alpha, beta from u, v, w where they are not mapped (said so).
    fn derive_air_angles(
        &self,
        n: usize,
        out: &mut BTreeMap<String, Vec<f64>>,
        warnings: &mut Vec<String>,
    ) {
        let derive: Vec<&str> = ["V", "alpha", "beta"]
            .into_iter()
            .filter(|c| !out.contains_key(*c))
            .collect();
        if derive.is_empty() || !["u", "v", "w"].iter().all(|c| out.contains_key(*c)) {
            return;
        }
        let (u, v, w) = (&out["u"], &out["v"], &out["w"]);
        let mut d = [
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        ];
        for i in 0..n {
            let (vt, a, b) = air_angles(u[i], v[i], w[i]);
            d[0].push(vt);
            d[1].push(a);
            d[2].push(b);
        }
        for (k, name) in ["V", "alpha", "beta"].iter().enumerate() {
            if derive.contains(name) {
                out.insert(name.to_string(), std::mem::take(&mut d[k]));
            }
        }
        warnings.push(format!(
            "{}: {} derived from u, v, w ({})",
            self.name(),
            derive.join(", "),
            if self.velocity.is_some() {
                "the [velocity] columns, under the air assumption above"
            } else {
                "the mapped u, v, w channels, taken as air-relative"
            }
        ));
    }

    /// Translates a raw CSV table (read with [`Table::read_csv_raw`]) into a flight log.
    pub fn apply(&self, raw: &Table) -> Result<FlightLog, MapError> {
        let n = raw.len();
        let mut warnings = Vec::new();
        let mut out: BTreeMap<String, Vec<f64>> = BTreeMap::new();
        out.insert("t".into(), self.time_column(raw)?);
        self.plain_channels(raw, &mut out, &mut warnings)?;
        if let Some(qs) = &self.quaternion {
            let [phi, theta, psi] = self.attitude(raw, qs)?;
            out.insert("phi".into(), phi);
            out.insert("theta".into(), theta);
            out.insert("psi".into(), psi);
        }
        if let Some(vs) = &self.velocity {
            self.body_velocity(raw, vs, &mut out, &mut warnings)?;
        }
        self.derive_air_angles(n, &mut out, &mut warnings);
        let missing: Vec<String> = REQUIRED
            .iter()
            .filter(|c| !out.contains_key(**c))
            .map(|c| c.to_string())
            .collect();
        if !missing.is_empty() {
            return Err(MapError::Missing {
                map: self.name(),
                csv: raw.path.display().to_string(),
                missing,
            });
        }
        let mut names = Vec::new();
        let mut cols = Vec::new();
        for c in layout_columns() {
            if let Some(v) = out.remove(c) {
                names.push(c.to_string());
                cols.push(v);
            }
        }
        let table = Table::from_columns(&raw.path, names, cols)?;
        let mut log = FlightLog::from_table(table)?;
        warnings.append(&mut log.warnings);
        log.warnings = warnings;
        Ok(log)
    }
}

fn time_factor(unit: Option<&str>) -> Result<f64, String> {
    match unit.unwrap_or("s") {
        "s" => Ok(1.0),
        "ms" => Ok(1e-3),
        "us" => Ok(1e-6),
        u => Err(format!("\"{u}\": expected s, ms or us")),
    }
}

/// Reads a CSV in another layout through a column map.
pub fn read_mapped_csv(csv: &Path, map: &Path) -> Result<FlightLog, MapError> {
    let m = ColumnMap::read(map)?;
    let raw = Table::read_csv_raw(csv)?;
    m.apply(&raw)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw(names: &[&str], cols: Vec<Vec<f64>>) -> Table {
        Table::from_columns(
            Path::new("log.csv"),
            names.iter().map(|s| s.to_string()).collect(),
            cols,
        )
        .unwrap()
    }

    const FULL: &str = r#"
        [time]
        column = "time_ms"
        unit = "ms"
        zero = true
        [channels]
        V = { column = "ias", unit = "kn" }
        alpha = { column = "aoa", unit = "deg" }
        beta = { constant = 0.0 }
        p = { column = "gx", unit = "deg/s" }
        q = { column = "gy", unit = "deg/s", sign = -1 }
        r = { column = "gz", unit = "deg/s" }
        phi = { column = "roll", unit = "deg" }
        theta = { column = "pitch", unit = "deg" }
        psi = { column = "yaw", unit = "deg" }
        ax = { column = "accx", unit = "g" }
        ay = { column = "accy", unit = "g" }
        az = { column = "accz", unit = "g" }
        de_sym = { column = "elev", unit = "pwm", range = [1000, 2000], scale = 0.3, sign = -1 }
        de_asy = { column = "ail", unit = "percent", scale = 0.2 }
        dr = { column = "rud", unit = "deg", offset = 0.01 }
        thr = { column = "throttle", unit = "pwm", range = [1100, 1900] }
        h = { column = "alt", unit = "ft" }
    "#;

    fn full_table() -> Table {
        let names = [
            "time_ms", "ias", "aoa", "gx", "gy", "gz", "roll", "pitch", "yaw", "accx", "accy",
            "accz", "elev", "ail", "rud", "throttle", "alt",
        ];
        let rows = [
            [
                1000.0, 20.0, 5.0, 10.0, 20.0, 0.0, 30.0, 5.0, 90.0, 0.0, 0.0, -1.0, 1750.0, 50.0,
                2.0, 1500.0, 100.0,
            ],
            [
                1020.0, 21.0, 5.5, 0.0, 0.0, 0.0, 31.0, 5.0, 91.0, 0.1, 0.0, -1.1, 1500.0, -100.0,
                0.0, 1900.0, 101.0,
            ],
        ];
        let cols = (0..names.len())
            .map(|j| rows.iter().map(|r| r[j]).collect())
            .collect();
        raw(&names, cols)
    }

    #[test]
    fn units_scale_sign_offset_and_elevator_mixing() {
        let m = ColumnMap::from_str(FULL, Path::new("m.toml")).unwrap();
        let log = m.apply(&full_table()).unwrap();
        let c = |n: &str| log.table.get(n).unwrap().to_vec();
        assert_eq!(c("t")[0], 0.0);
        assert!((c("t")[1] - 0.02).abs() < 1e-15);
        assert!((c("V")[0] - 20.0 * 0.514_444_444).abs() < 1e-6);
        assert!((c("alpha")[0] - 5f64.to_radians()).abs() < 1e-15);
        assert!((c("q")[0] + 20f64.to_radians()).abs() < 1e-15);
        assert!((c("az")[1] + 1.1 * 9.80665).abs() < 1e-12);
        // de_sym = -0.3 * (1750 - 1500) / 500 = -0.15; de_asy = 0.2 * 0.5 = 0.1
        assert!((c("de_l")[0] - (-0.15 + 0.1)).abs() < 1e-12);
        assert!((c("de_r")[0] - (-0.15 - 0.1)).abs() < 1e-12);
        assert!((c("de_l")[1] - (-0.2)).abs() < 1e-12 && (c("de_r")[1] - 0.2).abs() < 1e-12);
        assert!((c("dr")[0] - (2f64.to_radians() + 0.01)).abs() < 1e-15);
        assert!((c("thr")[0] - 0.5).abs() < 1e-12 && (c("thr")[1] - 1.0).abs() < 1e-12);
        assert!((c("h")[0] - 30.48).abs() < 1e-12);
        assert!(
            log.warnings.iter().any(|w| w.contains("beta = 0")),
            "{:?}",
            log.warnings
        );
    }

    #[test]
    fn columns_by_position_read_what_their_labels_read() {
        let by_name = ColumnMap::from_str(FULL, Path::new("m.toml")).unwrap();
        let by_index = FULL
            .replace("column = \"time_ms\"", "column = 1")
            .replace("column = \"aoa\"", "column = 3")
            .replace("column = \"alt\"", "column = 17");
        let m = ColumnMap::from_str(&by_index, Path::new("m.toml")).unwrap();
        assert_eq!(m.time.column, ColumnRef::Index(1));
        let (a, b) = (
            by_name.apply(&full_table()).unwrap(),
            m.apply(&full_table()).unwrap(),
        );
        for n in ["t", "alpha", "h"] {
            assert_eq!(a.table.get(n), b.table.get(n), "{n}");
        }
        // Position 0 and positions past the last column name the channel and the columns.
        for k in [0, 18] {
            let bad = by_index.replace("column = 17", &format!("column = {k}"));
            let m = ColumnMap::from_str(&bad, Path::new("m.toml")).unwrap();
            let e = m.apply(&full_table()).unwrap_err().to_string();
            assert!(
                e.contains("channel \"h\"")
                    && e.contains(&format!("\"#{k}\""))
                    && e.contains("time_ms, ias"),
                "{e}"
            );
        }
    }

    #[test]
    fn errors_name_the_map_channel_and_field() {
        let e = |text: &str| {
            ColumnMap::from_str(text, Path::new("m.toml"))
                .map(|_| ())
                .unwrap_err()
                .to_string()
        };
        let bad_unit = FULL.replace(
            r#"V = { column = "ias", unit = "kn" }"#,
            r#"V = { column = "ias", unit = "deg" }"#,
        );
        let msg = e(&bad_unit);
        assert!(
            msg.contains("m.toml")
                && msg.contains("\"V\"")
                && msg.contains("\"unit\"")
                && msg.contains("kn"),
            "{msg}"
        );
        let no_scale = FULL.replace(", scale = 0.2", "");
        let msg = e(&no_scale);
        assert!(
            msg.contains("\"de_asy\"") && msg.contains("\"scale\""),
            "{msg}"
        );
        let bad_sign = FULL.replace("sign = -1 }", "sign = 2 }");
        assert!(e(&bad_sign).contains("\"sign\""));
        let no_range = FULL.replace(", range = [1100, 1900]", "");
        let msg = e(&no_range);
        assert!(
            msg.contains("\"thr\"") && msg.contains("\"range\""),
            "{msg}"
        );
        let unknown = FULL.replace("h = {", "altitude = {");
        let msg = e(&unknown);
        assert!(
            msg.contains("\"altitude\"") && msg.contains("not a conventions.md channel"),
            "{msg}"
        );
        let typo = FULL.replace("column = \"rud\"", "colum = \"rud\"");
        let msg = e(&typo);
        assert!(msg.contains("m.toml") && msg.contains("colum"), "{msg}");

        // Missing source column: names the column and the CSV.
        let m = ColumnMap::from_str(
            &FULL.replace("\"alt\"", "\"altitude_ft\""),
            Path::new("m.toml"),
        )
        .unwrap();
        let msg = m.apply(&full_table()).unwrap_err().to_string();
        assert!(
            msg.contains("altitude_ft") && msg.contains("log.csv") && msg.contains("\"h\""),
            "{msg}"
        );
        // Missing required channels: all named.
        let m = ColumnMap::from_str(
            &FULL
                .replace("p = { column = \"gx\", unit = \"deg/s\" }\n", "")
                .replace(
                    "        dr = { column = \"rud\", unit = \"deg\", offset = 0.01 }\n",
                    "",
                ),
            Path::new("m.toml"),
        )
        .unwrap();
        let msg = m.apply(&full_table()).unwrap_err().to_string();
        assert!(msg.contains("p, dr") && msg.contains("log.csv"), "{msg}");
    }

    #[test]
    fn velocity_and_quaternion_give_air_data_under_still_air() {
        // Pitched 10 deg nose up, flying level north at 10 m/s.
        let th = 10f64.to_radians();
        let q = crate::dynamics::quat_from_euler(0.0, th, 0.0);
        let text = r#"
            [time]
            column = "t"
            [quaternion]
            columns = ["q0", "q1", "q2", "q3"]
            [velocity]
            columns = ["vn", "ve", "vd"]
            frame = "ned"
            [channels]
            p = { constant = 0.0 }
            q = { constant = 0.0 }
            r = { constant = 0.0 }
            ax = { constant = 0.0 }
            ay = { constant = 0.0 }
            az = { constant = -9.8 }
            de_l = { constant = 0.0 }
            de_r = { constant = 0.0 }
            dr = { constant = 0.0 }
            thr = { constant = 0.0 }
        "#;
        let m = ColumnMap::from_str(text, Path::new("m.toml")).unwrap();
        let tab = raw(
            &["t", "q0", "q1", "q2", "q3", "vn", "ve", "vd"],
            vec![
                vec![0.0, 1.0],
                vec![q[0]; 2],
                vec![q[1]; 2],
                vec![q[2]; 2],
                vec![q[3]; 2],
                vec![10.0; 2],
                vec![0.0; 2],
                vec![0.0; 2],
            ],
        );
        let log = m.apply(&tab).unwrap();
        assert!((log.col("theta")[0] - th).abs() < 1e-12);
        assert!((log.col("V")[1] - 10.0).abs() < 1e-12);
        assert!((log.col("alpha")[1] - th).abs() < 1e-12);
        assert!(log.col("beta")[1].abs() < 1e-12);
        assert!(
            log.warnings.iter().any(|w| w.contains("still air")),
            "{:?}",
            log.warnings
        );
        // Without attitude, an earth-frame velocity cannot be used.
        let m = ColumnMap::from_str(
            &text.replace(
                "[quaternion]\n            columns = [\"q0\", \"q1\", \"q2\", \"q3\"]",
                "",
            ),
            Path::new("m.toml"),
        )
        .unwrap();
        let msg = m.apply(&tab).unwrap_err().to_string();
        assert!(msg.contains("phi") && msg.contains("velocity"), "{msg}");
    }
}
