//! Reading a TOML section chosen by its `kind`, every error located.
//!
//! The document is parsed once into toml's spanned document. A kinded
//! section (`[plant]`, a scenario's `[controller]`) is taken out, its `kind`
//! read, and the rest of its table handed to that kind's parameter type with
//! the spans intact. (serde's internally tagged enums would buffer the table
//! and lose every span inside it.) A serde error carries a byte span; the
//! field path is recovered from the span by walking the document.

use std::ops::Range;
use std::path::Path;

use toml::Spanned;
use toml::de::{DeTable, DeValue, ValueDeserializer};

use crate::diagnostic::{Diagnostic, ScenarioError};
use crate::plant::PlantSpec;

/// A section whose parameters depend on its `kind`.
pub trait Kinded: Sized {
    /// The section's name in the file.
    const SECTION: &'static str;
    /// The kinds there are.
    const KINDS: &'static [&'static str];
    /// The section of kind `kind` (one of [`Kinded::KINDS`]) from the rest
    /// of its table.
    fn from_kind(kind: &str, table: ValueDeserializer<'_>) -> Result<Self, toml::de::Error>;
}

/// Parses a document holding a `[plant]` table (read from `file`, for the
/// messages), without validating values: what settle's exported FMUs read
/// from their resources.
pub fn parse_plant(file: &Path, source: &str) -> Result<PlantSpec, ScenarioError> {
    let fail = |span: Range<usize>, message: String, allowed: Option<String>| {
        ScenarioError::Invalid(vec![Diagnostic::at(
            file,
            source,
            span,
            "plant".into(),
            message,
            allowed,
        )])
    };
    let mut doc = DeTable::parse(source)
        .map_err(|e| fail(e.span().unwrap_or(0..0), e.message().to_string(), None))?;
    let whole = doc.span();
    take_kinded::<PlantSpec>(doc.get_mut(), whole).map_err(|e| e.into_error(&fail))
}

/// An error found while taking a kinded section out of the document.
pub enum KindError {
    /// What the section's type said, at its span.
    Toml(toml::de::Error),
    /// What is wrong with the section or its `kind`.
    At {
        /// Where, in bytes of the document.
        span: Range<usize>,
        /// What is wrong.
        message: String,
        /// What is allowed.
        allowed: Option<String>,
    },
}

impl KindError {
    /// The error as `fail` locates it.
    pub fn into_error(
        self,
        fail: &impl Fn(Range<usize>, String, Option<String>) -> ScenarioError,
    ) -> ScenarioError {
        match self {
            KindError::Toml(e) => fail(e.span().unwrap_or(0..0), e.message().to_string(), None),
            KindError::At {
                span,
                message,
                allowed,
            } => fail(span, message, allowed),
        }
    }
}

/// Removes section `S::SECTION` from `doc` and reads it by its `kind`.
pub fn take_kinded<S: Kinded>(doc: &mut DeTable<'_>, whole: Range<usize>) -> Result<S, KindError> {
    let kinds = || Some(format!("kind = one of {}", quoted(S::KINDS)));
    let Some(section) = doc.remove(S::SECTION) else {
        return Err(KindError::At {
            span: whole.start..whole.start,
            message: format!("missing table `[{}]`", S::SECTION),
            allowed: kinds(),
        });
    };
    let span = section.span();
    let DeValue::Table(mut table) = section.into_inner() else {
        return Err(KindError::At {
            span,
            message: format!("`{}` must be a table", S::SECTION),
            allowed: kinds(),
        });
    };
    let kind = match table.remove("kind") {
        None => {
            return Err(KindError::At {
                span,
                message: format!("missing field `kind` in `[{}]`", S::SECTION),
                allowed: kinds(),
            });
        }
        Some(kind) => kind,
    };
    let kind_span = kind.span();
    let name = match kind.get_ref().as_str() {
        Some(name) if S::KINDS.contains(&name) => name.to_string(),
        Some(name) => {
            return Err(KindError::At {
                span: kind_span,
                message: format!("unknown {} kind `{name}`", S::SECTION),
                allowed: kinds(),
            });
        }
        None => {
            return Err(KindError::At {
                span: kind_span,
                message: "`kind` must be a string".into(),
                allowed: kinds(),
            });
        }
    };
    let rest = Spanned::new(span, DeValue::Table(table));
    S::from_kind(&name, ValueDeserializer::from(rest)).map_err(KindError::Toml)
}

/// `"a"`, `"b"` or `"c"`.
fn quoted(names: &[&str]) -> String {
    let names: Vec<String> = names.iter().map(|n| format!("\"{n}\"")).collect();
    names.join(", ")
}

/// The dotted path of the field an error at byte `span` is about: the
/// deepest key whose key or value holds the span's start; for "missing
/// field `x`" errors, which point at the table that lacks it, that table's
/// path and `x`. Empty when the span is the whole document.
pub fn field_of_error(doc: &DeTable<'_>, span: Range<usize>, message: &str, len: usize) -> String {
    let whole = span.start == 0 && (span.is_empty() || span.end >= len);
    let mut path = if whole {
        Vec::new()
    } else {
        path_at(doc, span.start)
    };
    if let Some(missing) = message
        .strip_prefix("missing field `")
        .and_then(|m| m.split('`').next())
    {
        path.push(missing.to_string());
    }
    path.join(".")
}

/// Keys down to the deepest one whose key or value holds byte `offset`.
fn path_at(table: &DeTable<'_>, offset: usize) -> Vec<String> {
    for (key, value) in table.iter() {
        if let DeValue::Table(inner) = value.get_ref() {
            let mut inside = path_at(inner, offset);
            if !inside.is_empty() || value.span().contains(&offset) || key.span().contains(&offset)
            {
                inside.insert(0, key.get_ref().to_string());
                return inside;
            }
        } else if key.span().contains(&offset) || value.span().contains(&offset) {
            return vec![key.get_ref().to_string()];
        }
    }
    Vec::new()
}

/// The span of the value at dotted `path` (or of the deepest table on the
/// way that exists), for errors found after parsing.
pub fn span_of(doc: &DeTable<'_>, path: &str) -> Option<Range<usize>> {
    let mut table = doc;
    let mut found = None;
    for part in path.split('.') {
        let (key, value) = table.get_key_value(part)?;
        found = Some(if matches!(value.get_ref(), DeValue::Table(_)) {
            key.span()
        } else {
            value.span()
        });
        match value.get_ref() {
            DeValue::Table(inner) => table = inner,
            _ => break,
        }
    }
    found
}
