//! `mavid report`: the characterization report as SVG figures (plotters) and one PDF made
//! from the same SVGs (krilla + krilla-svg, text in the embedded font of `font`).
//!
//! `sections` turns mavid's results into figures and `table::Table`s (tables are SVG
//! pages too); `plots` draws; `pdf` assembles; [`write()`] puts the files in place, each
//! through a temporary file and a rename.

pub(crate) mod font;
pub(crate) mod pdf;
pub(crate) mod plots;
pub(crate) mod sections;
pub(crate) mod table;

pub use pdf::parse_svg;
pub use plots::{bode, BodeCurve};
pub use sections::{
    fit_value, sources_table, ChannelHistory, Discrepancy, EffectRow, HeldTerm, IdentResults,
    IdentRow,
};
pub(crate) mod summary;

pub use summary::{report_summary, ReportSummary};

use crate::build::Characterization;
use crate::linear::trim::Condition;
use crate::model::Aircraft;
use sections::FlightTrack;
use std::path::{Path, PathBuf};

/// One page of the report: an SVG document with its title and file stem.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File stem: `NAME.svg`.
    pub name: String,
    /// Page title: the PDF outline entry and the SVG list's caption.
    pub title: String,
    /// The SVG document's text.
    pub svg: String,
}

/// Why a report could not be made or written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// An input could not be read or used: aircraft, log, gains, mission, trim, gain design.
    #[error("{0}")]
    Input(String),
    /// plotters failed to draw a figure.
    #[error("drawing: {0}")]
    Draw(String),
    /// An SVG could not be parsed (usvg).
    #[error("SVG: {0}")]
    Svg(String),
    /// A figure could not become a PDF page.
    #[error("figure {name}: {why}")]
    Figure {
        /// The figure's file stem.
        name: String,
        /// What went wrong (parse error, zero page size).
        why: String,
    },
    /// The PDF document could not be finished (krilla).
    #[error("PDF: {0}")]
    Pdf(String),
    /// A file or the folder was not written ([`crate::io::OutputError`]).
    #[error(transparent)]
    Output(#[from] crate::io::OutputError),
}

/// What a report is made from besides the characterization.
#[derive(Debug, Clone)]
pub struct Inputs {
    /// The aircraft to trim and replay; without it, the one the manifest builds.
    pub aircraft: Option<PathBuf>,
    /// A flight log to replay through the model.
    pub log: Option<PathBuf>,
    /// Replay length (s); the whole log without it.
    pub duration: Option<f64>,
    /// The trim condition.
    pub condition: Condition,
    /// Identification results to tabulate.
    pub ident: Option<IdentResults>,
    /// The identified aircraft: replayed over the log beside the report's aircraft.
    pub identified: Option<PathBuf>,
    /// Closed-loop flights to draw (Figure 1-8's analogue).
    pub flights: Vec<FlightTrack>,
    /// The discrepancy workflow's results (validate before/after, discover's effects).
    pub discrepancy: Option<Discrepancy>,
    /// Frequency responses of the log beside the model's.
    pub frequency: Vec<crate::freq::Comparison>,
}

/// The report: its pages in order, and what was left out and why.
#[derive(Debug, Clone)]
pub struct Report {
    /// Document title ("NAME: characterization report (mavid)").
    pub title: String,
    /// The pages in order.
    pub figures: Vec<Figure>,
    /// One line for each section left out, saying why (missing input, failed trim).
    pub notes: Vec<String>,
}

/// Makes every section whose data exist, from the manifest's sources as the build step read
/// them (`l`: the sweeps fitted with their manifest options, the mass data) and `inp`.
pub fn assemble(l: &Characterization, inp: &Inputs) -> Result<Report, ReportError> {
    let mut figures = Vec::new();
    let mut notes = Vec::new();
    // Wind tunnel: data, fits, residuals; the fit table.
    for (src, fitted) in l.tunnel_fits() {
        let fits = &fitted.fits;
        for f in fits {
            match sections::tunnel_figure(src, &fitted.data, f)? {
                Some(fig) => figures.push(fig),
                None => notes.push(format!(
                    "{src}: no {} vs alpha figure: alpha takes fewer than 3 values in its symmetric points",
                    f.coef
                )),
            }
        }
        figures.push(sections::fit_table(src, fits).figure(&format!("table_fits_{src}")));
    }
    figures.push(sections::sources_table(l).figure("table_sources"));
    match sections::components_table(l)? {
        Some(t) => figures.push(t.figure("table_components")),
        None => notes.push("no components source in the manifest: no component-mass table".into()),
    }
    if let Some(t) = sections::inertia_table(l) {
        figures.push(t.figure("table_inertia"));
    }
    // The aircraft: given, or built from the manifest.
    let (aircraft, name): (Aircraft, String) = match &inp.aircraft {
        Some(p) => {
            let (a, w) = crate::model::load(p).map_err(|e| ReportError::Input(e.to_string()))?;
            notes.extend(w.into_iter().map(|w| format!("{}: {w}", p.display())));
            let n = a.name.clone();
            (a, n)
        }
        None => {
            let (a, _, _) = l.build().map_err(ReportError::Input)?;
            let n = a.name.clone();
            (a, n)
        }
    };
    match crate::linear::analyze(
        &aircraft,
        crate::environment::atmosphere::Atmosphere::Standard1976,
        &inp.condition,
        crate::linear::decoupled::Axes::Stability,
    ) {
        Ok(r) => {
            figures.push(sections::trim_table(&name, &r).figure("table_trim"));
            figures.push(sections::modes_table(&name, &r).figure("table_modes"));
            figures.push(sections::s_plane(&name, &r)?);
            if let Some(f) = sections::mode_shapes(&name, &r)? {
                figures.push(f);
            }
        }
        Err(e) => notes.push(format!("no trim and modal section: {e}")),
    }
    match &inp.ident {
        Some(r) => figures.push(sections::ident_table(r).figure("table_identification")),
        None => notes.push("no identification results given: no identification table".into()),
    }
    let identified = match &inp.identified {
        Some(p) => {
            let (a, _) = crate::model::load(p).map_err(|e| ReportError::Input(e.to_string()))?;
            Some(a)
        }
        None => None,
    };
    match (&inp.log, &identified) {
        (Some(p), Some(id)) => figures.push(sections::replay_models(
            &[
                (
                    format!("prior model (revision {})", aircraft.revision),
                    &aircraft,
                ),
                (format!("identified model (revision {})", id.revision), id),
            ],
            p,
            inp.duration,
        )?),
        (Some(p), None) => figures.push(sections::replay(&aircraft, p, inp.duration)?),
        (None, _) => notes.push("no --log: no time histories".into()),
    }
    match &inp.discrepancy {
        Some(d) => figures.extend(sections::discrepancy(d)?),
        None => notes.push(
            "no discrepancy-workflow results (validate, discover): no before/after section".into(),
        ),
    }
    if inp.frequency.is_empty() {
        notes.push("no frequency responses: no Bode section".into());
    } else {
        let log = inp.log.as_ref().map_or("the log".to_string(), |p| {
            p.file_name()
                .map_or(p.display().to_string(), |f| f.to_string_lossy().to_string())
        });
        figures.extend(sections::frequency(&inp.frequency, &log)?);
    }
    if inp.flights.is_empty() {
        notes.push("no mission flown: no closed-loop track".into());
    }
    for (i, f) in inp.flights.iter().enumerate() {
        figures.push(sections::flight_track(f, i)?);
    }
    Ok(Report {
        title: format!("{name}: characterization report (mavid)"),
        figures,
        notes,
    })
}

/// A written report: the files (SVGs in page order, then the PDF).
#[derive(Debug, Clone)]
pub struct Written {
    /// Each SVG written, with its figure's title, in page order.
    pub svgs: Vec<(PathBuf, String)>,
    /// Path of `report.pdf`.
    pub pdf: PathBuf,
    /// Number of pages of the PDF (one per figure).
    pub pages: usize,
}

/// Renders the PDF, then writes every SVG and `report.pdf` into the output folder `out`
/// (created if needed; one that is not empty only with `force`: [`crate::io::check_folder`]),
/// each file through [`crate::io::write_output`], so no reader sees half a file. Nothing is
/// written when any figure fails to convert.
pub fn write(out: &Path, report: &Report, force: bool) -> Result<Written, ReportError> {
    crate::io::check_folder(out, force)?;
    let pdf = pdf::render(&report.title, &report.figures)?;
    crate::io::create_folder(out)?;
    let put = |p: &Path, bytes: &[u8]| crate::io::write_output(p, bytes, force);
    let mut svgs = Vec::new();
    for f in &report.figures {
        let p = out.join(format!("{}.svg", f.name));
        put(&p, f.svg.as_bytes())?;
        svgs.push((p, f.title.clone()));
    }
    let pdf_path = out.join("report.pdf");
    put(&pdf_path, &pdf)?;
    Ok(Written {
        svgs,
        pdf: pdf_path,
        pages: report.figures.len(),
    })
}

/// Flies each mission closed-loop with `aircraft` (gains from `gains`, or designed for the
/// aircraft at the mission's start when None) and returns the tracks the report draws, with
/// the flight results.
pub fn fly_missions(
    aircraft: &Aircraft,
    missions: &[PathBuf],
    gains: Option<&Path>,
) -> Result<Vec<(FlightTrack, crate::closed_loop::FlightResult)>, ReportError> {
    use crate::closed_loop::{controller::Gains, design, mission::Mission};
    let plant = crate::dynamics::Plant::new(
        aircraft,
        crate::environment::atmosphere::Atmosphere::Standard1976,
    );
    let given = match gains {
        Some(p) => Some(
            std::fs::read_to_string(p)
                .map_err(|e| e.to_string())
                .and_then(|t| Gains::from_toml(&t))
                .map_err(|e| ReportError::Input(format!("{}: {e}", p.display())))?,
        ),
        None => None,
    };
    let mut out = Vec::new();
    for mp in missions {
        let shown = mp.display().to_string();
        let m = std::fs::read_to_string(mp)
            .map_err(|e| e.to_string())
            .and_then(|t| Mission::parse(&t))
            .map_err(|e| ReportError::Input(format!("{shown}: {e}")))?;
        let g = match given {
            Some(g) => g,
            None => {
                design::design(
                    aircraft,
                    &plant,
                    m.start.speed,
                    m.start.altitude,
                    &design::Choices::default(),
                )
                .map_err(|e| ReportError::Input(format!("gain design: {e}")))?
                .gains
            }
        };
        let opts = crate::closed_loop::FlightOptions {
            record_every: 5,
            ..Default::default()
        };
        let r = crate::closed_loop::fly(aircraft, &plant, &m, &g, &opts)
            .map_err(|e| ReportError::Input(format!("{shown}: {e}")))?;
        let name = mp
            .file_name()
            .map_or(shown.clone(), |f| f.to_string_lossy().to_string());
        let who = format!("{} revision {}", aircraft.name, aircraft.revision);
        out.push((FlightTrack::of(&name, &who, &m, &r), r));
    }
    Ok(out)
}
