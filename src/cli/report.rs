//! `mavid report [--manifest M] [--aircraft A] [--log LOG] [--ident R.json] [--identified A]
//! [--mission M.toml [--gains G.toml]] [--response OUT/IN [--band LO,HI] [--from S] [--to S]]
//! --out DIR [--json]`

use super::args::ConditionArgs;
use super::freqresp::parse_band;
use super::{print_json, unusable, Status};
use clap::Args;
use mavid::controls::Between;
use mavid::freq::{compare, response_pair, Comparison, Record, DEFAULT_POINTS};
use mavid::ingest::LogSpec;
use mavid::linear::trim::Condition;
use mavid::model::Aircraft;
use mavid::report::report_summary;
use mavid::report::{self, IdentResults, Inputs};
use std::path::PathBuf;

/// Write the characterization report: SVG figures and tables (wind-tunnel data with fits and
/// residuals, the sources side by side, mass properties, trim, modes with an s-plane plot and
/// mode shapes, identification results, a flight log replayed through the model (and the
/// identified model), the closed-loop mission track) and one PDF
/// of them all, `report.pdf`, with its font embedded.
///
/// Exit status 0 when written, 2 for unusable input or a refused output (a folder that is
/// not empty without --force).
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// Build manifest (sources, mass data, choices).
    #[arg(long, default_value = "avcaaf.toml")]
    pub manifest: PathBuf,
    /// Aircraft file to trim and replay [default: the aircraft the manifest builds].
    #[arg(long)]
    pub aircraft: Option<PathBuf>,
    /// Flight log (conventions.md CSV) to replay through the model, from its first state with
    /// its logged surface positions.
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Replay the first SECONDS of the log. The replay is open loop (the log's pilot is not
    /// in the model) and the AVCAAF spiral mode is unstable, so long replays diverge.
    #[arg(long, value_name = "SECONDS", default_value_t = 20.0)]
    pub duration: f64,
    /// Identification results to tabulate: JSON {method, data, rows: [{coef, term, value,
    /// sigma, prior}], notes}.
    #[arg(long, value_name = "RESULTS.json")]
    pub ident: Option<PathBuf>,
    /// Identified aircraft (e.g. `mavid identify --out`): replayed over --log beside the
    /// report's aircraft, and the one --mission flies.
    #[arg(long, value_name = "AIRCRAFT")]
    pub identified: Option<PathBuf>,
    /// Mission (TOML) to fly closed-loop for the track figure (repeatable).
    #[arg(long, value_name = "MISSION.toml")]
    pub mission: Vec<PathBuf>,
    /// Autopilot gains for --mission [default: designed for the aircraft].
    #[arg(long, value_name = "GAINS.toml")]
    pub gains: Option<PathBuf>,
    /// Frequency response for a Bode page, OUTPUT/INPUT (q/de_sym; repeatable): measured from
    /// --log, conditioned on the other surface inputs, beside the linear response of the
    /// identified aircraft (else the report's) at the log's mean airspeed and altitude, the
    /// input linear between samples (docs/frequency.md).
    #[arg(long, value_name = "OUTPUT/INPUT")]
    pub response: Vec<String>,
    /// Band of --response, LO,HI (Hz) [default: 0.1 Hz to a quarter of the sample rate, at
    /// most 10 Hz].
    #[arg(long, value_name = "LO,HI")]
    pub band: Option<String>,
    /// Measure --response from this time of the log on (s).
    #[arg(long, value_name = "S")]
    pub from: Option<f64>,
    /// Measure --response up to this time of the log (s).
    #[arg(long, value_name = "S")]
    pub to: Option<f64>,
    #[command(flatten)]
    pub condition: ConditionArgs,
    /// Output folder (created); SVGs and report.pdf are written into it. A folder that is not
    /// empty is refused without --force.
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, help = super::args::FORCE_HELP)]
    pub force: bool,
    /// Print JSON: files[] {file, title}, pdf, pages, notes.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &ReportArgs) -> Status {
    if let Err(s) = super::check_output_folder(&a.out, a.force) {
        return s;
    }
    if !(a.duration > 0.0 && a.duration.is_finite()) {
        return unusable(format!("--duration must be positive, got {}", a.duration));
    }
    let ident = match &a.ident {
        None => None,
        Some(p) => {
            let parsed = std::fs::read_to_string(p)
                .map_err(|e| e.to_string())
                .and_then(|t| serde_json::from_str::<IdentResults>(&t).map_err(|e| e.to_string()));
            match parsed {
                Ok(r) => Some(r),
                Err(e) => return unusable(format!("{}: {e}", p.display())),
            }
        }
    };
    let loaded = match mavid::build::Characterization::read(&a.manifest) {
        Ok(l) => l,
        Err(e) => return unusable(e),
    };
    // The aircraft flown and compared: the identified one, else the report's.
    let model = if a.mission.is_empty() && a.response.is_empty() {
        None
    } else {
        let m = match a.identified.as_ref().or(a.aircraft.as_ref()) {
            Some(p) => mavid::model::load(p)
                .map(|x| x.0)
                .map_err(|e| e.to_string()),
            None => loaded.build().map(|x| x.0),
        };
        match m {
            Ok(x) => Some(x),
            Err(e) => return unusable(e),
        }
    };
    let flights = match &model {
        Some(m) if !a.mission.is_empty() => {
            match report::fly_missions(m, &a.mission, a.gains.as_deref()) {
                Ok(f) => f.into_iter().map(|x| x.0).collect(),
                Err(e) => return unusable(e),
            }
        }
        _ => Vec::new(),
    };
    let frequency = match &model {
        Some(m) if !a.response.is_empty() => match responses(a, m) {
            Ok(c) => c,
            Err(e) => return unusable(e),
        },
        _ => Vec::new(),
    };
    let inputs = Inputs {
        aircraft: a.aircraft.clone(),
        log: a.log.clone(),
        duration: Some(a.duration),
        condition: a.condition.condition(Condition::level(13.0, 100.0)),
        ident,
        identified: a.identified.clone(),
        flights,
        discrepancy: None,
        frequency,
    };
    let rep = match report::assemble(&loaded, &inputs) {
        Ok(r) => r,
        Err(e) => return unusable(e),
    };
    let w = match report::write(&a.out, &rep, a.force) {
        Ok(w) => w,
        Err(e) => return unusable(e),
    };
    if a.json {
        print_json(&report_summary(&a.out, &w, &rep.notes));
    } else {
        for (p, t) in &w.svgs {
            println!("{}  {t}", p.display());
        }
        for n in &rep.notes {
            println!("note: {n}");
        }
        println!("wrote {} ({} pages)", w.pdf.display(), w.pages);
    }
    Status::Success
}

/// The `--response` pairs measured from `--log` over `--band` (`--from`, `--to`) beside
/// `model`'s linear responses.
fn responses(a: &ReportArgs, model: &Aircraft) -> Result<Vec<Comparison>, String> {
    let log = a.log.as_ref().ok_or("--response needs --log")?;
    let spec = LogSpec::parse(&log.to_string_lossy());
    let rec = Record::read(&spec, a.from, a.to)?;
    let band = a.band.as_deref().map(parse_band).transpose()?;
    let band = rec.band(band).map_err(|e| format!("--band: {e}"))?;
    a.response
        .iter()
        .map(|r| {
            let pair = response_pair(r).map_err(|e| format!("--response {e}"))?;
            compare(&rec, model, pair, band, DEFAULT_POINTS, Between::Linear)
        })
        .collect()
}
