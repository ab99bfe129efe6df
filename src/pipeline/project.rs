//! `mavid.toml`, the project file (format in docs/pipeline.md): serde structs that refuse
//! unknown keys, read once by [`Project::load`]; errors say `FILE: line N: FIELD: why`.

use crate::controls::Between;
use crate::toml_file::Doc;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The `format` key every project file carries.
pub const FORMAT: &str = "mavid-project";

/// The project file's name in its folder.
pub const FILE_NAME: &str = "mavid.toml";

/// Output-error segment length (s) without `[identify].segment`.
pub const DEFAULT_SEGMENT: f64 = 2.5;
/// Output-error integration steps per log sample without `[identify].substeps`.
pub const DEFAULT_SUBSTEPS: usize = 5;
/// Seconds of the first log replayed in the report without `[report].replay_seconds`.
pub const DEFAULT_REPLAY: f64 = 20.0;
/// File name of the built aircraft without `[build].aircraft`.
pub const DEFAULT_AIRCRAFT_FILE: &str = "aircraft.toml";

/// `[identify].method`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum IdentifyMethod {
    /// Equation error only.
    Ee,
    /// Equation error, then output error.
    #[default]
    Oe,
}

/// `[identify].between_samples`: how the inputs are reconstructed between log samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BetweenSamples {
    /// Chosen by the data.
    #[default]
    Auto,
    /// Linear interpolation between samples ([`Between::Linear`]).
    Linear,
    /// Each sample held until the next ([`Between::Hold`]).
    Hold,
    /// Each sample the value over the interval ending at it ([`Between::Next`]).
    Next,
}

impl BetweenSamples {
    /// The reconstruction asked for; None: chosen by the data.
    pub fn asked(self) -> Option<Between> {
        match self {
            BetweenSamples::Auto => None,
            BetweenSamples::Linear => Some(Between::Linear),
            BetweenSamples::Hold => Some(Between::Hold),
            BetweenSamples::Next => Some(Between::Next),
        }
    }
}

/// `[fly].model`: the aircraft flown.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FlyModel {
    /// The identify step's model, or the built one when there is none.
    #[default]
    Identified,
    /// The build step's aircraft.
    Built,
}

/// The identify options of a project.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IdentifySection {
    /// Equation error, or equation error then output error (the default).
    #[serde(default)]
    pub method: IdentifyMethod,
    /// Output-error segment length (s).
    #[serde(default = "default_segment")]
    pub segment: f64,
    /// Output-error integration steps per log sample.
    #[serde(default = "default_substeps")]
    pub substeps: usize,
    /// How the inputs are reconstructed between log samples (chosen by the data by default).
    #[serde(default)]
    pub between_samples: BetweenSamples,
    /// The `[[identify.log]]` entries: the flight logs identified from.
    #[serde(default, rename = "log")]
    pub logs: Vec<LogEntry>,
}

fn default_segment() -> f64 {
    DEFAULT_SEGMENT
}
fn default_substeps() -> usize {
    DEFAULT_SUBSTEPS
}
fn default_replay() -> f64 {
    DEFAULT_REPLAY
}
fn default_aircraft_file() -> String {
    DEFAULT_AIRCRAFT_FILE.into()
}

/// One flight log: a conventions CSV, a CSV with a column map, or a PX4 .ulg.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LogEntry {
    /// The log file (CSV, gzip-compressed CSV, or .ulg).
    pub path: PathBuf,
    /// Column map (CSV) or servo map (ULog) that turns the log into the conventions layout.
    #[serde(default)]
    pub map: Option<PathBuf>,
    /// Keep only t >= from (s).
    #[serde(default)]
    pub from: Option<f64>,
    /// Keep only t <= to (s).
    #[serde(default)]
    pub to: Option<f64>,
}

/// `[build]` (required): the manifest and the built aircraft's file name.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BuildSection {
    /// The build manifest (`mavid build`'s input).
    pub manifest: PathBuf,
    /// File name of the built aircraft in the output folder.
    #[serde(default = "default_aircraft_file")]
    pub aircraft: String,
}

/// `[check]`: the mode bands to check; without it, trim at 13 m/s, 100 m and no check.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckSection {
    /// Mode bands (`mavid check`'s spec); its `[condition]` is also the trim condition.
    pub spec: PathBuf,
}

/// `[fly]`: the missions flown closed-loop; without it, no flight.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlySection {
    /// Mission files (TOML), flown in order.
    #[serde(default)]
    pub missions: Vec<PathBuf>,
    /// Autopilot gains; designed for the flown aircraft when absent.
    #[serde(default)]
    pub gains: Option<PathBuf>,
    /// Which aircraft flies: the identified one (the default) or the built one.
    #[serde(default)]
    pub model: FlyModel,
}

/// `[report]`: options of the report step.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReportSection {
    /// Seconds of the first log replayed open loop in the time-history figure.
    #[serde(default = "default_replay")]
    pub replay_seconds: f64,
}

impl Default for ReportSection {
    fn default() -> Self {
        ReportSection {
            replay_seconds: default_replay(),
        }
    }
}

/// Frequencies of each response of `[frequency]` without `points`.
pub const DEFAULT_FREQUENCY_POINTS: usize = crate::freq::DEFAULT_POINTS;

/// `[frequency]`: frequency responses of the first `[[identify.log]]` beside the model's
/// linear ones.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrequencySection {
    /// The responses, each "OUTPUT/INPUT" (`q/de_sym`): a state u v w p q r phi theta psi
    /// over a surface input de_sym de_asy dr thr, conditioned on the other three.
    pub responses: Vec<String>,
    /// Band [LO, HI] (Hz); default 0.1 Hz to a quarter of the sample rate, at most 10 Hz.
    #[serde(default)]
    pub band: Option<[f64; 2]>,
    /// Keep only t >= from (s) of the log (already cut to its entry's from and to).
    #[serde(default)]
    pub from: Option<f64>,
    /// Keep only t <= to (s) of the log.
    #[serde(default)]
    pub to: Option<f64>,
    /// Log-spaced frequencies per response.
    #[serde(default = "default_frequency_points")]
    pub points: usize,
    /// How the logged inputs act between samples in the model's response; `auto`: as the
    /// identify step reconstructed them (linear without identification).
    #[serde(default)]
    pub between_samples: BetweenSamples,
}

fn default_frequency_points() -> usize {
    DEFAULT_FREQUENCY_POINTS
}

/// `mavid.toml`, with every path relative to the project folder.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProjectFile {
    /// Must be [`FORMAT`].
    pub format: String,
    /// File-format version; this mavid reads 1.
    pub version: i64,
    /// Project name, for the summary and the report.
    pub name: String,
    /// Output folder.
    pub out: PathBuf,
    /// `[build]`: manifest and aircraft file name.
    pub build: BuildSection,
    /// `[check]`: mode bands; no check when absent.
    #[serde(default)]
    pub check: Option<CheckSection>,
    /// `[identify]`: method and logs; no identification when absent.
    #[serde(default)]
    pub identify: Option<IdentifySection>,
    /// `[frequency]`: frequency responses against the model; none when absent.
    #[serde(default)]
    pub frequency: Option<FrequencySection>,
    /// `[fly]`: missions and gains; no closed-loop flight when absent.
    #[serde(default)]
    pub fly: Option<FlySection>,
    /// `[report]`: report options; defaults when absent.
    #[serde(default)]
    pub report: ReportSection,
}

/// A project: its folder and its checked file; [`Project::path`] resolves the file's paths
/// against the folder.
#[derive(Debug, Clone)]
pub struct Project {
    /// The project folder (the one holding `mavid.toml`).
    pub dir: PathBuf,
    /// The project file as read, paths as written.
    pub file: ProjectFile,
}

impl Project {
    /// Reads `DIR/mavid.toml`.
    pub fn load(dir: &Path) -> Result<Project, String> {
        let doc = Doc::read(&dir.join(FILE_NAME))?;
        Project::from_doc(dir, &doc)
    }

    /// A project file's text, as if read from `DIR/mavid.toml`.
    pub fn parse(dir: &Path, text: &str) -> Result<Project, String> {
        let doc = Doc {
            file: dir.join(FILE_NAME).display().to_string(),
            text: text.to_string(),
        };
        Project::from_doc(dir, &doc)
    }

    fn from_doc(dir: &Path, doc: &Doc) -> Result<Project, String> {
        let file: ProjectFile = doc.parse()?;
        check(&file).map_err(|(field, why)| doc.err(field, why))?;
        Ok(Project {
            dir: dir.to_path_buf(),
            file,
        })
    }

    /// A project path (relative to the project folder unless absolute).
    pub fn path(&self, p: &Path) -> PathBuf {
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.dir.join(p)
        }
    }
}

/// What serde cannot check: the format, the version, positive numbers, the aircraft's name.
fn check(file: &ProjectFile) -> Result<(), (&'static str, String)> {
    if file.format != FORMAT {
        let why = format!("is \"{}\", expected \"{FORMAT}\"", file.format);
        return Err(("format", why));
    }
    if file.version != 1 {
        return Err(("version", format!("{} (this mavid reads 1)", file.version)));
    }
    if let Some(i) = &file.identify {
        if i.segment.is_nan() || i.segment <= 0.0 || i.substeps == 0 {
            return Err(("[identify]", "segment and substeps must be positive".into()));
        }
    }
    if file.report.replay_seconds.is_nan() || file.report.replay_seconds <= 0.0 {
        return Err(("[report].replay_seconds", "must be positive".into()));
    }
    let b = Path::new(&file.build.aircraft);
    if b.components().count() != 1 || file.build.aircraft == super::IDENTIFIED {
        let why = format!(
            "\"{}\": a plain file name other than {}",
            file.build.aircraft,
            super::IDENTIFIED
        );
        return Err(("[build].aircraft", why));
    }
    Ok(())
}
