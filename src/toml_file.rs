//! Typed TOML input files (the build manifest, `mavid.toml`): read once, deserialized by serde
//! into structs that deny unknown keys, and every error said as `FILE: line N: FIELD: why`.
//!
//! The field is found from the error's byte span: the deepest key whose key or value holds it,
//! written the way the file formats are documented: `[geometry].S`, `[[source]] "tunnel".level`,
//! `[[source]] "tornado".controls #2.to`, `[choose]."Cl beta"`, `name`.

use serde::de::DeserializeOwned;
use std::ops::Range;
use std::path::Path;
use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// A TOML file's text, kept to turn byte spans into lines and fields in error messages.
#[derive(Debug, Clone)]
pub struct Doc {
    /// The file as shown in messages.
    pub file: String,
    /// The whole text of the file, as read.
    pub text: String,
}

impl Doc {
    /// Reads `path`; the error names the file.
    pub fn read(path: &Path) -> Result<Doc, String> {
        let file = path.display().to_string();
        let text =
            std::fs::read_to_string(path).map_err(|e| format!("{file}: cannot read: {e}"))?;
        Ok(Doc { file, text })
    }

    /// Deserializes the whole document. Syntax errors say their line; type errors, unknown and
    /// missing keys say their line and field.
    pub fn parse<T: DeserializeOwned>(&self) -> Result<T, String> {
        if let Err(e) = DeTable::parse(&self.text) {
            return Err(self.syntax_error(&e));
        }
        toml::from_str(&self.text).map_err(|e| self.value_error(&e))
    }

    fn syntax_error(&self, e: &toml::de::Error) -> String {
        match e.span() {
            Some(s) => format!(
                "{}: line {}: not valid TOML: {}",
                self.file,
                self.line(s.start),
                e.message()
            ),
            None => format!("{}: not valid TOML: {}", self.file, e.message()),
        }
    }

    fn value_error(&self, e: &toml::de::Error) -> String {
        let Some(span) = e.span() else {
            return format!("{}: {}", self.file, e.message());
        };
        match self.field_at(&span) {
            Some(field) => self.at(span, &field, e.message()),
            None => format!(
                "{}: line {}: {}",
                self.file,
                self.line(span.start),
                e.message()
            ),
        }
    }

    /// 1-based line of a byte offset.
    pub fn line(&self, offset: usize) -> usize {
        self.text[..offset.min(self.text.len())]
            .matches('\n')
            .count()
            + 1
    }

    /// `FILE: line N: FIELD: why`, N the line of `span`.
    pub fn at(&self, span: Range<usize>, field: &str, why: impl std::fmt::Display) -> String {
        format!(
            "{}: line {}: {field}: {why}",
            self.file,
            self.line(span.start)
        )
    }

    /// `FILE: FIELD: why`, for what has no place in the file (a missing section).
    pub fn err(&self, field: &str, why: impl std::fmt::Display) -> String {
        format!("{}: {field}: {why}", self.file)
    }

    /// The field (documented form) whose key or value holds `span`; None at the top level.
    pub fn field_at(&self, span: &Range<usize>) -> Option<String> {
        let doc = DeTable::parse(&self.text).ok()?;
        let mut path = Vec::new();
        if find_in_table(doc.get_ref(), span.start, true, &mut path) && !path.is_empty() {
            Some(path.concat())
        } else {
            None
        }
    }
}

fn holds(span: &Range<usize>, at: usize) -> bool {
    span.start <= at && at < span.end.max(span.start + 1)
}

/// A key as written after a dot: bare when it can be, quoted otherwise.
fn key_text(k: &str) -> String {
    if !k.is_empty()
        && k.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        k.to_string()
    } else {
        format!("\"{k}\"")
    }
}

/// Depth-first search of `t` for the key or value holding byte `at`, pushing the path's parts.
fn find_in_table(t: &DeTable<'_>, at: usize, top: bool, path: &mut Vec<String>) -> bool {
    for (k, v) in t {
        let name = k.get_ref().as_ref();
        let part = match (top, v.get_ref()) {
            (true, DeValue::Table(_)) => format!("[{name}]"),
            (true, DeValue::Array(a)) if a.iter().all(|x| x.get_ref().is_table()) => {
                format!("[[{name}]]")
            }
            (true, _) => name.to_string(),
            (false, _) => format!(".{}", key_text(name)),
        };
        path.push(part);
        if find_in_value(v, at, path) || holds(&k.span(), at) || holds(&v.span(), at) {
            return true;
        }
        path.pop();
    }
    false
}

fn find_in_value(v: &Spanned<DeValue<'_>>, at: usize, path: &mut Vec<String>) -> bool {
    match v.get_ref() {
        DeValue::Table(t) => find_in_table(t, at, false, path),
        DeValue::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                let DeValue::Table(t) = x.get_ref() else {
                    if holds(&x.span(), at) {
                        return true;
                    }
                    continue;
                };
                let named = t
                    .iter()
                    .find(|(k, _)| k.get_ref() == "name")
                    .and_then(|(_, n)| n.get_ref().as_str().map(str::to_string));
                path.push(match named {
                    Some(n) => format!(" \"{n}\""),
                    None => format!(" #{}", i + 1),
                });
                if find_in_table(t, at, false, path) || holds(&x.span(), at) {
                    return true;
                }
                path.pop();
            }
            false
        }
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::Doc;

    fn field(text: &str, needle: &str) -> Option<String> {
        let doc = Doc {
            file: "t.toml".into(),
            text: text.into(),
        };
        let at = text.find(needle).unwrap();
        doc.field_at(&(at..at + needle.len()))
    }

    #[test]
    fn fields_are_written_as_the_formats_document_them() {
        let t = "name = \"x\"\n[geometry]\nS = 1\n[choose]\n\"Cl beta\" = \"t\"\n\
                 [[source]]\nname = \"tunnel\"\nlevel = 1\n[[source]]\nkind = \"v\"\n\
                 [[source.term]]\nvalue = 2\n";
        assert_eq!(field(t, "\"x\"").as_deref(), Some("name"));
        assert_eq!(field(t, "S = 1").as_deref(), Some("[geometry].S"));
        assert_eq!(field(t, "\"t\"").as_deref(), Some("[choose].\"Cl beta\""));
        assert_eq!(
            field(t, "level").as_deref(),
            Some("[[source]] \"tunnel\".level")
        );
        assert_eq!(
            field(t, "value = 2").as_deref(),
            Some("[[source]] #2.term #1.value")
        );
    }
}
