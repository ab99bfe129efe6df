//! One PDF from the report's SVG figures: each SVG becomes a page of its own size (1 SVG px =
//! 1 pt), text kept as text in the embedded font (selectable, searchable), and a bookmark per
//! figure with its title.

use super::{font, Figure, ReportError};
use krilla::destination::XyzDestination;
use krilla::geom::{Point, Size};
use krilla::metadata::Metadata;
use krilla::outline::{Outline, OutlineNode};
use krilla::page::PageSettings;
use krilla::Document;
use krilla_svg::{SurfaceExt, SvgSettings};

/// Parses a figure's SVG with the embedded font only (no system fonts).
pub fn parse_svg(svg: &str) -> Result<usvg::Tree, ReportError> {
    let opts = usvg::Options {
        fontdb: font::database(),
        font_family: font::FAMILY.to_string(),
        ..Default::default()
    };
    usvg::Tree::from_str(svg, &opts).map_err(|e| ReportError::Svg(e.to_string()))
}

/// The PDF of `figures`, one page each, in order, titled `title`.
pub fn render(title: &str, figures: &[Figure]) -> Result<Vec<u8>, ReportError> {
    let mut doc = Document::new();
    let mut outline = Outline::new();
    for (i, f) in figures.iter().enumerate() {
        let tree = parse_svg(&f.svg).map_err(|e| ReportError::Figure {
            name: f.name.clone(),
            why: e.to_string(),
        })?;
        let (w, h) = (tree.size().width(), tree.size().height());
        let size = Size::from_wh(w, h).ok_or_else(|| ReportError::Figure {
            name: f.name.clone(),
            why: format!("page size {w} x {h} is not usable"),
        })?;
        let mut page = doc.start_page_with(PageSettings::new(size));
        let mut surface = page.surface();
        surface.draw_svg(&tree, size, SvgSettings::default());
        surface.finish();
        page.finish();
        outline.push_child(OutlineNode::new(
            f.title.clone(),
            XyzDestination::new(i, Point::from_xy(0.0, 0.0)),
        ));
    }
    doc.set_outline(outline);
    doc.set_metadata(
        Metadata::new()
            .title(title.to_string())
            .creator(format!("mavid {}", env!("CARGO_PKG_VERSION"))),
    );
    doc.finish().map_err(|e| ReportError::Pdf(e.to_string()))
}
