//! Argument types that several subcommands share (one definition each), and loading the
//! aircraft file they all start from.

use super::{parse_angle, unusable, Status};
use clap::{Args, ValueEnum};
use mavid::controls::Between;
use mavid::environment::Atmosphere;
use mavid::ident::data::{InputModel, Smoother};
use mavid::linear::decoupled::Axes;
use mavid::linear::trim::{Condition, Turn};
use mavid::model::Aircraft;
use std::path::Path;

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum AtmosphereArg {
    /// U.S. Standard Atmosphere 1976.
    Standard,
    /// Thesis Table 2-1 (-200 m to 1000 m, linear interpolation).
    Table,
}

impl From<AtmosphereArg> for Atmosphere {
    fn from(a: AtmosphereArg) -> Atmosphere {
        match a {
            AtmosphereArg::Standard => Atmosphere::Standard1976,
            AtmosphereArg::Table => Atmosphere::Table2_1,
        }
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum AxesArg {
    /// x along the trim airspeed (the thesis' form).
    Stability,
    /// Body axes.
    Body,
}

impl From<AxesArg> for Axes {
    fn from(a: AxesArg) -> Axes {
        match a {
            AxesArg::Stability => Axes::Stability,
            AxesArg::Body => Axes::Body,
        }
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum SmootherArg {
    /// Global Fourier smoothing, cutoff chosen from the data.
    Fourier,
    /// Savitzky-Golay, order 2 over 21 samples.
    Sg,
    /// No smoothing, central differences.
    Raw,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum InputArg {
    /// Chosen by the data: the reconstruction whose moment equations fit best.
    Auto,
    Linear,
    Hold,
    Next,
}

impl SmootherArg {
    pub fn smoother(self) -> Smoother {
        match self {
            SmootherArg::Fourier => Smoother::Fourier,
            SmootherArg::Sg => Smoother::SavitzkyGolay { order: 2, half: 10 },
            SmootherArg::Raw => Smoother::Raw,
        }
    }
}

impl InputArg {
    /// The input model asked for (None: chosen by the data; the rule is
    /// [`InputModel::asked`]).
    pub fn model(self, ac: &Aircraft) -> Option<InputModel> {
        let between = match self {
            InputArg::Auto => return None,
            InputArg::Linear => Between::Linear,
            InputArg::Hold => Between::Hold,
            InputArg::Next => Between::Next,
        };
        Some(InputModel::asked(between, ac))
    }
}

/// The flight condition options shared by trim, linearize and check.
#[derive(Debug, Clone, Args)]
pub struct ConditionArgs {
    /// True airspeed (m/s) [default: 13].
    #[arg(long)]
    pub speed: Option<f64>,
    /// Altitude (m) [default: 100].
    #[arg(long, allow_hyphen_values = true)]
    pub altitude: Option<f64>,
    /// Flight-path angle, climb positive (radians, or "3deg") [default: 0].
    #[arg(long, value_parser = parse_angle, allow_hyphen_values = true)]
    pub gamma: Option<f64>,
    /// Coordinated turn at this bank angle (radians, or "20deg"); the turn rate is solved for.
    #[arg(long, value_parser = parse_angle, allow_hyphen_values = true, conflicts_with = "turn_rate")]
    pub bank: Option<f64>,
    /// Coordinated turn at this rate (rad/s, or "10deg" per second); the bank is solved for.
    #[arg(long, value_parser = parse_angle, allow_hyphen_values = true)]
    pub turn_rate: Option<f64>,
    /// Density model.
    #[arg(long, value_enum, default_value = "standard")]
    pub atmosphere: AtmosphereArg,
}

impl ConditionArgs {
    /// The condition: these options over `base`.
    pub fn condition(&self, base: Condition) -> Condition {
        let mut c = base;
        if let Some(v) = self.speed {
            c.speed = v;
        }
        if let Some(h) = self.altitude {
            c.altitude = h;
        }
        if let Some(g) = self.gamma {
            c.gamma = g;
        }
        if let Some(b) = self.bank {
            c.turn = Turn::Bank(b);
        } else if let Some(r) = self.turn_rate {
            c.turn = Turn::Rate(r);
        }
        c
    }
}

/// Help of every command's `--force`: one wording for the one output rule
/// ([`mavid::io`], docs/robustness.md).
pub const FORCE_HELP: &str = "Replace outputs that exist: without it an existing file, or an \
output folder that is not empty, is refused. A symbolic link or a non-regular file is never \
replaced (docs/robustness.md)";

/// Loads an aircraft, printing its warnings.
pub fn load_aircraft(path: &Path) -> Result<Aircraft, Status> {
    match mavid::model::load(path) {
        Ok((a, warnings)) => {
            for w in &warnings {
                eprintln!("mavid: warning: {}: {w}", path.display());
            }
            Ok(a)
        }
        Err(e) => Err(unusable(e)),
    }
}

/// How one log is read: the map for a log given without one, and the ULog/DataFlash
/// resampling (log-info, convert).
#[derive(Debug, Args)]
pub struct LogReadArgs {
    /// Column map (CSV) or servo map (ULog, DataFlash) for a log given without one.
    #[arg(long)]
    pub map: Option<std::path::PathBuf>,
    /// ULog, DataFlash: resampling rate (Hz; default the map's, else 100).
    #[arg(long)]
    pub rate: Option<f64>,
    /// ULog, DataFlash: gap threshold (s; default 5 median sample intervals of each topic).
    #[arg(long)]
    pub gap: Option<f64>,
}

impl LogReadArgs {
    /// The load options these arguments give (no segment; implausible values refused).
    pub fn options(&self) -> mavid::ingest::LoadOptions {
        mavid::ingest::LoadOptions {
            map: self.map.clone(),
            ulog: mavid::ingest::UlogOptions {
                rate: self.rate,
                gap: self.gap,
            },
            ..Default::default()
        }
    }
}
