//! Tables drawn as SVG (so that the PDF is made of SVG pages only): a title, a header row, the
//! rows, and notes wrapped to the table's width. Column widths come from the embedded font's
//! advance widths, so the text fits the PDF rendering exactly.

use super::font::Metrics;
use super::Figure;
use std::fmt::Write;

/// A table of text cells. The first column is left-aligned, the others right-aligned (numbers).
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Title above the table.
    pub title: String,
    /// Column headings (with units).
    pub header: Vec<String>,
    /// The cells, row by row, as many as the header has columns.
    pub rows: Vec<Vec<String>>,
    /// Lines under the table (units, sources, flags), wrapped.
    pub notes: Vec<String>,
}

const TITLE: f64 = 17.0;
const TEXT: f64 = 12.5;
const NOTE: f64 = 11.5;
const PAD: f64 = 9.0;
const ROW: f64 = 19.0;
const MARGIN: f64 = 28.0;
/// Narrowest table page (px), so that short tables still have room for their notes.
const MIN_WIDTH: f64 = 560.0;

/// Escapes text for SVG character data and attribute values.
pub fn xml_escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            c if (c as u32) < 0x20 && c != '\t' => o.push(' '),
            c => o.push(c),
        }
    }
    o
}

/// Greedy word wrap to `width` px.
fn wrap(m: &Metrics, text: &str, size: f64, width: f64) -> Vec<String> {
    let mut lines = Vec::new();
    let mut cur = String::new();
    for w in text.split_whitespace() {
        let trial = if cur.is_empty() {
            w.to_string()
        } else {
            format!("{cur} {w}")
        };
        if !cur.is_empty() && m.width(&trial, size) > width {
            lines.push(std::mem::take(&mut cur));
            cur = w.to_string();
        } else {
            cur = trial;
        }
    }
    if !cur.is_empty() {
        lines.push(cur);
    }
    lines
}

impl Table {
    /// The table as an SVG figure named `name`.
    pub fn figure(&self, name: &str) -> Figure {
        Figure {
            name: name.to_string(),
            title: self.title.clone(),
            svg: self.svg(),
        }
    }

    /// The SVG document.
    pub fn svg(&self) -> String {
        let m = Metrics::new();
        let ncol = self
            .rows
            .iter()
            .map(Vec::len)
            .chain([self.header.len()])
            .max()
            .unwrap_or(0);
        let mut widths = vec![0.0f64; ncol];
        for r in self.rows.iter().chain([&self.header]) {
            for (i, c) in r.iter().enumerate() {
                widths[i] = widths[i].max(m.width(c, TEXT));
            }
        }
        let table_w: f64 = widths.iter().map(|w| w + 2.0 * PAD).sum();
        let title_w = m.width(&self.title, TITLE);
        let width = (table_w.max(title_w) + 2.0 * MARGIN).max(MIN_WIDTH).ceil();
        let inner = width - 2.0 * MARGIN;
        let notes: Vec<String> = self
            .notes
            .iter()
            .flat_map(|n| wrap(&m, n, NOTE, inner))
            .collect();
        let top = MARGIN + TITLE + 14.0;
        let body_h = ROW * (self.rows.len() as f64 + 1.0);
        let height = (top + body_h + 12.0 + notes.len() as f64 * (NOTE + 5.0) + MARGIN).ceil();
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}">"#
        );
        let _ = writeln!(
            s,
            r##"<rect x="0" y="0" width="{width}" height="{height}" fill="#FFFFFF"/>"##
        );
        let _ = writeln!(
            s,
            r##"<text x="{MARGIN}" y="{:.1}" font-family="sans-serif" font-size="{TITLE}" fill="#000000">{}</text>"##,
            MARGIN + TITLE,
            xml_escape(&self.title)
        );
        // Header band and rules.
        let _ = writeln!(
            s,
            r##"<rect x="{MARGIN}" y="{top:.1}" width="{table_w:.1}" height="{ROW}" fill="#E4E9F2"/>"##
        );
        for (k, y) in [top, top + ROW, top + body_h].iter().enumerate() {
            let w = if k == 1 { 0.8 } else { 1.4 };
            let _ = writeln!(
                s,
                r##"<line x1="{MARGIN}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#000000" stroke-width="{w}"/>"##,
                MARGIN + table_w
            );
        }
        for (ri, r) in std::iter::once(&self.header).chain(&self.rows).enumerate() {
            let y_top = top + ROW * ri as f64;
            if ri > 0 && ri % 2 == 0 {
                let _ = writeln!(
                    s,
                    r##"<rect x="{MARGIN}" y="{y_top:.1}" width="{table_w:.1}" height="{ROW}" fill="#F4F6F9"/>"##
                );
            }
            let y = y_top + ROW - 5.5;
            let mut x = MARGIN;
            for (i, w) in widths.iter().enumerate() {
                let cell = r.get(i).map(String::as_str).unwrap_or("");
                if !cell.is_empty() {
                    let (tx, anchor) = if i == 0 {
                        (x + PAD, "start")
                    } else {
                        (x + PAD + w, "end")
                    };
                    let _ = writeln!(
                        s,
                        r##"<text x="{tx:.1}" y="{y:.1}" font-family="sans-serif" font-size="{TEXT}" text-anchor="{anchor}" fill="#000000">{}</text>"##,
                        xml_escape(cell)
                    );
                }
                x += w + 2.0 * PAD;
            }
        }
        let mut y = top + body_h + 12.0 + NOTE;
        for n in &notes {
            let _ = writeln!(
                s,
                r##"<text x="{MARGIN}" y="{y:.1}" font-family="sans-serif" font-size="{NOTE}" fill="#333333">{}</text>"##,
                xml_escape(n)
            );
            y += NOTE + 5.0;
        }
        s.push_str("</svg>\n");
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_svg_is_well_formed_and_holds_every_cell() {
        let t = Table {
            title: "Mass & <inertia>".into(),
            header: vec!["item".into(), "value".into()],
            rows: vec![
                vec!["Ixx".into(), "1.127e-3".into()],
                vec!["a \"quoted\" & long name".into(), "2".into()],
            ],
            notes: vec!["word ".repeat(200)],
        };
        let svg = t.svg();
        let doc = usvg::roxmltree::Document::parse(&svg).expect("well-formed XML");
        let texts: Vec<String> = doc
            .descendants()
            .filter(|n| n.has_tag_name("text"))
            .filter_map(|n| n.text().map(str::to_string))
            .collect();
        assert!(texts.contains(&"Mass & <inertia>".to_string()));
        assert!(texts.contains(&"a \"quoted\" & long name".to_string()));
        assert!(texts.contains(&"1.127e-3".to_string()));
        // The long note is wrapped into several lines, none wider than the page.
        let width: f64 = doc
            .root_element()
            .attribute("width")
            .unwrap()
            .parse()
            .unwrap();
        let m = Metrics::new();
        let note_lines: Vec<&String> = texts.iter().filter(|t| t.starts_with("word")).collect();
        assert!(note_lines.len() > 3);
        for l in note_lines {
            assert!(m.width(l, NOTE) <= width - 2.0 * MARGIN + 0.01);
        }
    }
}
