//! What `mavid report --json` prints, as a typed summary with stable keys.

use super::Written;
use serde::Serialize;
use std::path::Path;

/// One SVG figure written.
#[derive(Debug, Clone, Serialize)]
pub struct FigureFile<'a> {
    /// Its path.
    pub file: String,
    /// Its title.
    pub title: &'a str,
}

/// What `mavid report --json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct ReportSummary<'a> {
    /// The output folder.
    pub out: String,
    /// The PDF written.
    pub pdf: String,
    /// Its page count.
    pub pages: usize,
    /// The SVG figures written.
    pub files: Vec<FigureFile<'a>>,
    /// Notes from assembling the report.
    pub notes: &'a [String],
}

/// The summary of a report written into `out`.
pub fn report_summary<'a>(out: &Path, w: &'a Written, notes: &'a [String]) -> ReportSummary<'a> {
    ReportSummary {
        out: out.display().to_string(),
        pdf: w.pdf.display().to_string(),
        pages: w.pages,
        files: w
            .svgs
            .iter()
            .map(|(p, t)| FigureFile {
                file: p.display().to_string(),
                title: t,
            })
            .collect(),
        notes,
    }
}
