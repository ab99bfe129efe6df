//! The one font of the report: Liberation Sans Regular 2.1.5, shipped in `assets/fonts/`
//! (SIL Open Font License 1.1, `assets/fonts/LICENSE-OFL-1.1.txt`; taken from Debian's
//! fonts-liberation2 2.1.5-1). It is compiled into the binary, so no system font is needed at
//! run time: the PDF converter's font database holds this face alone, with every generic
//! family (sans-serif, serif, monospace, ...) mapped to it, so plotters'
//! `font-family="sans-serif"` text resolves to it by name rather than through usvg's glyph
//! fallback (a database without a matching face leaves text out of the PDF).

use std::sync::Arc;

/// The font file.
pub const FONT: &[u8] = include_bytes!("../../assets/fonts/LiberationSans-Regular.ttf");
/// Its family name (name table).
pub const FAMILY: &str = "Liberation Sans";

/// A font database with only the embedded face, every generic family mapped to it.
pub fn database() -> Arc<usvg::fontdb::Database> {
    let mut db = usvg::fontdb::Database::new();
    db.load_font_data(FONT.to_vec());
    db.set_sans_serif_family(FAMILY);
    db.set_serif_family(FAMILY);
    db.set_monospace_family(FAMILY);
    db.set_cursive_family(FAMILY);
    db.set_fantasy_family(FAMILY);
    Arc::new(db)
}

/// Text widths in the embedded font, for laying out tables.
pub struct Metrics {
    face: ttf_parser::Face<'static>,
    units_per_em: f64,
}

impl Metrics {
    /// Metrics of the embedded font (panics only if the embedded font does not parse).
    pub fn new() -> Metrics {
        let face = ttf_parser::Face::parse(FONT, 0).expect("the embedded font parses");
        let units_per_em = face.units_per_em() as f64;
        Metrics { face, units_per_em }
    }

    /// Advance width of `text` at `size` (px), no kerning.
    pub fn width(&self, text: &str, size: f64) -> f64 {
        let fallback = self
            .face
            .glyph_index('?')
            .and_then(|g| self.face.glyph_hor_advance(g))
            .unwrap_or(0) as f64;
        let units: f64 = text
            .chars()
            .map(|c| {
                self.face
                    .glyph_index(c)
                    .and_then(|g| self.face.glyph_hor_advance(g))
                    .map_or(fallback, f64::from)
            })
            .sum();
        units * size / self.units_per_em
    }

    /// Whether the font has a glyph for every character of `text` (the tests check the report's
    /// characters with it).
    #[cfg(test)]
    pub fn covers(&self, text: &str) -> bool {
        text.chars()
            .all(|c| c.is_whitespace() || self.face.glyph_index(c).is_some())
    }
}

impl Default for Metrics {
    fn default() -> Self {
        Metrics::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_font_is_liberation_sans_and_covers_the_report_symbols() {
        let db = database();
        let faces: Vec<_> = db.faces().collect();
        assert_eq!(faces.len(), 1);
        assert!(faces[0].families.iter().any(|(f, _)| f == FAMILY));
        let q = usvg::fontdb::Query {
            families: &[usvg::fontdb::Family::SansSerif],
            ..Default::default()
        };
        assert!(
            db.query(&q).is_some(),
            "sans-serif must map to the embedded face"
        );
        let m = Metrics::new();
        assert!(m.covers("α β σ ± ° ζ ω − ²"));
        assert!(m.width("WWW", 10.0) > m.width("iii", 10.0));
    }
}
