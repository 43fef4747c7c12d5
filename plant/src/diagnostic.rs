//! Errors in a scenario file, located: file, line, column, field, what is
//! allowed.

use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// One thing wrong with a scenario file, with where it is.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostic {
    /// The scenario file.
    pub file: PathBuf,
    /// 1-based line of the offending key or value.
    pub line: usize,
    /// 1-based column (in characters) of the offending key or value.
    pub column: usize,
    /// Dotted path of the field (`plant.stiffness_nm_per_rad`), or empty
    /// when the error is about the file as a whole.
    pub field: String,
    /// What is wrong.
    pub message: String,
    /// What would be accepted, when that is not already in the message.
    pub allowed: Option<String>,
    /// The offending source line.
    pub source_line: String,
}

impl Diagnostic {
    /// A diagnostic at byte `span` of `source`.
    pub fn at(
        file: &Path,
        source: &str,
        span: Range<usize>,
        field: String,
        message: String,
        allowed: Option<String>,
    ) -> Self {
        let start = span.start.min(source.len());
        let line_start = source[..start].rfind('\n').map_or(0, |i| i + 1);
        let line_end = source[start..]
            .find('\n')
            .map_or(source.len(), |i| start + i);
        Diagnostic {
            file: file.to_path_buf(),
            line: source[..start].matches('\n').count() + 1,
            column: source[line_start..start].chars().count() + 1,
            field,
            message,
            allowed,
            source_line: source[line_start..line_end]
                .trim_end_matches('\r')
                .to_string(),
        }
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}: ", self.file.display(), self.line, self.column)?;
        if !self.field.is_empty() {
            write!(f, "`{}`: ", self.field)?;
        }
        write!(f, "{}", self.message)?;
        if let Some(allowed) = &self.allowed {
            write!(f, "; allowed: {allowed}")?;
        }
        let gutter = self.line.to_string().len();
        write!(
            f,
            "\n{:gutter$} |\n{} | {}\n{:gutter$} | {:>col$}",
            "",
            self.line,
            self.source_line,
            "",
            "^",
            col = self.column
        )
    }
}

/// Why a scenario could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("{}: cannot read the scenario file: {source}", file.display())]
    Read {
        /// The file.
        file: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The file was read but is not a valid scenario; every problem found.
    #[error("{}", display_all(.0))]
    Invalid(Vec<Diagnostic>),
}

fn display_all(diagnostics: &[Diagnostic]) -> String {
    let shown: Vec<String> = diagnostics.iter().map(Diagnostic::to_string).collect();
    shown.join("\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column_count_from_one_in_characters() {
        let source = "a = 1\n[plant]\nkénd = 'x'\n";
        let span = source.find("'x'").unwrap()..source.len() - 1;
        let d = Diagnostic::at(
            Path::new("s.toml"),
            source,
            span,
            "plant.kénd".into(),
            "bad".into(),
            None,
        );
        assert_eq!((d.line, d.column), (3, 8));
        assert_eq!(d.source_line, "kénd = 'x'");
        let shown = d.to_string();
        assert!(
            shown.starts_with("s.toml:3:8: `plant.kénd`: bad"),
            "{shown}"
        );
        assert!(shown.ends_with("|        ^"), "{shown}");
    }
}
