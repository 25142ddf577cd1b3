//! Diagnostics: every error a material author can cause carries the file it came from, a
//! byte span into that file, a message, an optional label at the span and an optional hint.
//! They render like a compiler diagnostic (`file:line:col`, the source line, a caret, the
//! hint) through `codespan-reporting`, without colour so the text is stable in snapshots.

use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use codespan_reporting::diagnostic::{Diagnostic as CsDiagnostic, Label};
use codespan_reporting::files::SimpleFile;
use codespan_reporting::term::{self, Config};

/// A source file as the author wrote it, with the name used in messages.
#[derive(Debug, Clone)]
pub struct SourceFile {
    /// The path shown in diagnostics (as given on the command line, or relative to the library).
    pub name: String,
    /// Where the file was read from.
    pub path: PathBuf,
    pub text: String,
}

impl SourceFile {
    pub fn new(name: impl Into<String>, path: impl Into<PathBuf>, text: impl Into<String>) -> Self {
        Self { name: name.into(), path: path.into(), text: text.into() }
    }

    /// 1-based line and column (in characters) of a byte offset.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.text.len());
        let before = &self.text[..floor_char_boundary(&self.text, offset)];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let col = before[line_start..].chars().count() + 1;
        (line, col)
    }

    /// Byte offset of the start of a 1-based line (clamped to the end of the file).
    pub fn line_offset(&self, line: usize) -> usize {
        if line <= 1 {
            return 0;
        }
        self.text.match_indices('\n').nth(line - 2).map_or(self.text.len(), |(i, _)| i + 1)
    }
}

fn floor_char_boundary(s: &str, mut i: usize) -> usize {
    while i > 0 && !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// One problem in one file.
#[derive(Debug, Clone)]
pub struct Diagnostic {
    pub message: String,
    pub file: Option<Arc<SourceFile>>,
    pub span: Option<Range<usize>>,
    pub label: Option<String>,
    pub hint: Option<String>,
}

impl Diagnostic {
    /// An error at a span of a file.
    pub fn at(file: &Arc<SourceFile>, span: Range<usize>, message: impl Into<String>) -> Self {
        Self { message: message.into(), file: Some(file.clone()), span: Some(span), label: None, hint: None }
    }

    /// An error about a whole file, or about no file at all.
    pub fn plain(message: impl Into<String>) -> Self {
        Self { message: message.into(), file: None, span: None, label: None, hint: None }
    }

    /// An error about a file as a whole (it cannot be read, it is not UTF-8).
    pub fn in_file(name: &str, path: &Path, message: impl Into<String>) -> Self {
        let file = Arc::new(SourceFile::new(name, path, String::new()));
        Self { message: message.into(), file: Some(file), span: None, label: None, hint: None }
    }

    pub fn with_label(mut self, label: impl Into<String>) -> Self {
        self.label = Some(label.into());
        self
    }

    pub fn with_hint(mut self, hint: impl Into<String>) -> Self {
        self.hint = Some(hint.into());
        self
    }

    /// `file:line:col` of the start of the span, where there is one.
    pub fn location(&self) -> Option<String> {
        let file = self.file.as_ref()?;
        match &self.span {
            Some(span) => {
                let (line, col) = file.line_col(span.start);
                Some(format!("{}:{}:{}", file.name, line, col))
            }
            None => Some(file.name.clone()),
        }
    }

    /// The diagnostic as plain text, in the style of a compiler error.
    pub fn render(&self) -> String {
        let mut out = String::new();
        match (&self.file, &self.span) {
            (Some(file), Some(span)) => {
                let simple = SimpleFile::new(file.name.as_str(), file.text.as_str());
                let start = floor_char_boundary(&file.text, span.start.min(file.text.len()));
                let end = floor_char_boundary(&file.text, span.end.min(file.text.len())).max(start);
                let mut label = Label::primary((), start..end);
                if let Some(text) = &self.label {
                    label = label.with_message(text);
                }
                let mut diag = CsDiagnostic::error().with_message(&self.message).with_labels(vec![label]);
                if let Some(hint) = &self.hint {
                    diag = diag.with_notes(vec![format!("hint: {hint}")]);
                }
                let config = Config::default();
                let mut text = String::new();
                if term::emit_to_string(&mut text, &config, &simple, &diag).is_ok() {
                    out.push_str(&text);
                    // codespan prints `┌─ file:line:col`; lead with the location too so the
                    // first line alone is enough for editors and grep.
                    let (line, col) = file.line_col(start);
                    return format!("{}:{}:{}: {}", file.name, line, col, out);
                }
                out.push_str(&format!("{}: error: {}\n", self.location().unwrap_or_default(), self.message));
            }
            (Some(file), None) => {
                out.push_str(&format!("{}: error: {}\n", file.name, self.message));
                if let Some(hint) = &self.hint {
                    out.push_str(&format!("  = hint: {hint}\n"));
                }
            }
            _ => {
                out.push_str(&format!("error: {}\n", self.message));
                if let Some(hint) = &self.hint {
                    out.push_str(&format!("  = hint: {hint}\n"));
                }
            }
        }
        out
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.render())
    }
}

/// Parse a TOML document keeping the span of every key and value. An empty file is an error
/// (`empty_hint` says what the file needs), and so is malformed TOML, at its position.
pub fn parse_toml<'a>(
    file: &'a Arc<SourceFile>,
    what: &str,
    empty_hint: &str,
) -> Result<toml::Spanned<toml::de::DeTable<'a>>, Diagnostic> {
    let text = file.text.as_str();
    if text.trim().is_empty() {
        return Err(Diagnostic::at(file, 0..0, format!("the {what} file is empty")).with_hint(empty_hint));
    }
    toml::de::DeTable::parse(text).map_err(|e| {
        let span = e.span().unwrap_or(0..0);
        let message = e.message().trim().to_string();
        if message == "duplicate key" {
            let key = text.get(span.clone()).unwrap_or("").trim();
            Diagnostic::at(file, span, format!("duplicate key `{key}`"))
                .with_label("defined a second time here")
                .with_hint("each key appears once in its table: remove or rename one of them")
        } else {
            Diagnostic::at(file, span, format!("malformed TOML: {message}")).with_label("here")
        }
    })
}

/// Every problem found in one run, in the order they were found (files in sorted order).
#[derive(Debug, Clone, Default)]
pub struct Diagnostics(pub Vec<Diagnostic>);

impl Diagnostics {
    pub fn push(&mut self, d: Diagnostic) {
        self.0.push(d);
    }
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
    pub fn len(&self) -> usize {
        self.0.len()
    }
    pub fn extend(&mut self, other: Diagnostics) {
        self.0.extend(other.0);
    }
    pub fn render(&self) -> String {
        self.0.iter().map(Diagnostic::render).collect::<String>()
    }
}

impl From<Diagnostic> for Diagnostics {
    fn from(d: Diagnostic) -> Self {
        Diagnostics(vec![d])
    }
}

impl fmt::Display for Diagnostics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.render())
    }
}

impl std::error::Error for Diagnostics {}
