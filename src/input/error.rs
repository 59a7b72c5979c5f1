//! The error of every input file: it always names the file, and where it can, the line, the column
//! or the field, with what was expected and what was found.

use std::path::{Path, PathBuf};

/// A file that could not be turned into a domain type.
///
/// The `Display` starts with the path as given, e.g.
/// `shots/EX-001.csv: line 17: column 'pitch_deg': expected a number, found "n/a"` or
/// `shots/EX-001.toml: field 'model.mass_kg': expected a number > 0, found -1`.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The file could not be read (missing, unreadable).
    #[error("{}: cannot read file: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// The file is not UTF-8 text (binary garbage, wrong encoding).
    #[error("{}: not UTF-8 text (invalid byte at line {line}, byte offset {offset}); expected a text file", path.display())]
    NotUtf8 {
        /// The file.
        path: PathBuf,
        /// 1-based line of the first invalid byte.
        line: usize,
        /// Byte offset of the first invalid byte.
        offset: usize,
    },
    /// A TOML syntax or type error, located by the TOML parser.
    #[error("{}: line {line}, column {column}: {message}", path.display())]
    Toml {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column (characters).
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// A field of a TOML file that parsed but breaks an invariant (missing, out of range, …).
    #[error("{}: field '{field}': {message}", path.display())]
    Field {
        /// The file.
        path: PathBuf,
        /// Dotted field name, e.g. `model.mass_kg` or `station[3].x_m`.
        field: String,
        /// What was expected and what was found.
        message: String,
    },
    /// A line of a table (header or row) that is wrong as a whole.
    #[error("{}: line {line}: {message}", path.display())]
    Line {
        /// The file.
        path: PathBuf,
        /// 1-based line (the header is line 1).
        line: usize,
        /// What was expected and what was found.
        message: String,
    },
    /// One cell of a table row.
    #[error("{}: line {line}: column '{column}': {message}", path.display())]
    Cell {
        /// The file.
        path: PathBuf,
        /// 1-based line (the header is line 1).
        line: usize,
        /// Column name from the header.
        column: String,
        /// What was expected and what was found.
        message: String,
    },
    /// A facility named by a shot file was found nowhere.
    #[error(
        "{}: field 'facility': no facility file '{value}.toml' found; searched: {}; bundled with rangefit: {}",
        path.display(),
        list_paths(searched),
        bundled.join(", ")
    )]
    FacilityNotFound {
        /// The shot file (or, from [`crate::input::find_facility`] alone, the shot's folder).
        path: PathBuf,
        /// The facility name asked for.
        value: String,
        /// The folders searched, in order.
        searched: Vec<PathBuf>,
        /// The facilities bundled with rangefit (`input::facility::BUNDLED`), offered instead.
        bundled: Vec<&'static str>,
    },
}

impl InputError {
    /// A facility not found, reported as an error of the file that named it (a shot, a spec, a
    /// plan) instead of the folder searched; any other error as it is.
    pub fn named_by(self, file: PathBuf) -> InputError {
        match self {
            InputError::FacilityNotFound {
                value,
                searched,
                bundled,
                ..
            } => InputError::FacilityNotFound {
                path: file,
                value,
                searched,
                bundled,
            },
            other => other,
        }
    }
}

fn list_paths(paths: &[PathBuf]) -> String {
    let v: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
    v.join(", ")
}

impl InputError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            InputError::Io { path, .. }
            | InputError::NotUtf8 { path, .. }
            | InputError::Toml { path, .. }
            | InputError::Field { path, .. }
            | InputError::Line { path, .. }
            | InputError::Cell { path, .. }
            | InputError::FacilityNotFound { path, .. } => path,
        }
    }

    /// A [`InputError::Field`] error.
    pub fn field(path: &Path, field: impl Into<String>, message: impl Into<String>) -> Self {
        InputError::Field {
            path: path.to_path_buf(),
            field: field.into(),
            message: message.into(),
        }
    }

    /// A [`InputError::Line`] error.
    pub fn line(path: &Path, line: usize, message: impl Into<String>) -> Self {
        InputError::Line {
            path: path.to_path_buf(),
            line,
            message: message.into(),
        }
    }

    /// A [`InputError::Cell`] error.
    pub fn cell(
        path: &Path,
        line: usize,
        column: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        InputError::Cell {
            path: path.to_path_buf(),
            line,
            column: column.into(),
            message: message.into(),
        }
    }

    /// The error of a TOML parse, located at the line and column of the span the parser reports.
    pub fn toml(path: &Path, text: &str, err: &toml::de::Error) -> Self {
        let (line, column) = match err.span() {
            Some(span) => line_column(text.as_bytes(), span.start),
            None => (1, 1),
        };
        InputError::Toml {
            path: path.to_path_buf(),
            line,
            column,
            message: plain_words(err.message().trim()).replace('\n', "; "),
        }
    }
}

/// A serde message in the words of the file, not of the Rust types behind it: `expected usize`
/// becomes `expected a whole number ≥ 0`, `invalid type: map` becomes `invalid type: a table`, and
/// so on. Used on every TOML and JSON parse error the user sees.
pub fn plain_words(message: &str) -> String {
    // Longest first, so `expected a map` is not half-replaced by `map`.
    const WORDS: [(&str, &str); 26] = [
        ("expected usize", "expected a whole number ≥ 0"),
        ("expected u64", "expected a whole number ≥ 0"),
        ("expected u32", "expected a whole number ≥ 0"),
        ("expected u16", "expected a whole number ≥ 0"),
        ("expected u8", "expected a whole number ≥ 0"),
        ("expected i64", "expected a whole number"),
        ("expected i32", "expected a whole number"),
        ("expected f64", "expected a number"),
        ("expected f32", "expected a number"),
        ("expected a boolean", "expected true or false"),
        ("expected a sequence", "expected an array"),
        ("expected string or map", "expected a text or a table"),
        ("expected a map", "expected a table"),
        ("expected map", "expected a table"),
        ("expected struct ", "expected a table "),
        ("invalid type: map", "invalid type: a table"),
        ("invalid type: sequence", "invalid type: an array"),
        ("invalid type: floating point", "invalid type: the number"),
        ("invalid type: integer", "invalid type: the whole number"),
        ("invalid type: string", "invalid type: the text"),
        ("invalid type: boolean", "invalid type: the boolean"),
        ("invalid value: map", "invalid value: a table"),
        ("invalid value: integer", "invalid value: the whole number"),
        ("invalid value: floating point", "invalid value: the number"),
        // An enum given as a table (`criterion = { bic = 1 }`): serde reads the key as the choice.
        (
            "invalid type: unit variant",
            "invalid type: a table naming a choice",
        ),
        ("expected string only", "expected a text"),
    ];
    let mut out = message.to_string();
    for (from, to) in WORDS {
        out = out.replace(from, to);
    }
    out
}

/// 1-based line and column (in characters) of a byte offset; never panics.
fn line_column(bytes: &[u8], offset: usize) -> (usize, usize) {
    let before = bytes.get(..offset.min(bytes.len())).unwrap_or(&[]);
    let line = 1 + before.iter().filter(|&&b| b == b'\n').count();
    let line_start = before
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1);
    let rest = before.get(line_start..).unwrap_or(&[]);
    // Count characters: every byte that is not a UTF-8 continuation byte starts one.
    let column = 1 + rest.iter().filter(|&&b| (b & 0xC0) != 0x80).count();
    (line, column)
}

/// Read a file as UTF-8 text, with an error naming the file.
pub fn read_text(path: &Path) -> Result<String, InputError> {
    let bytes = std::fs::read(path).map_err(|source| InputError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    match String::from_utf8(bytes) {
        Ok(mut s) => {
            // A UTF-8 byte-order mark (spreadsheet exports) is not content.
            if s.starts_with('\u{feff}') {
                s.drain(..'\u{feff}'.len_utf8());
            }
            Ok(s)
        }
        Err(e) => {
            let offset = e.utf8_error().valid_up_to();
            let (line, _) = line_column(e.as_bytes(), offset);
            Err(InputError::NotUtf8 {
                path: path.to_path_buf(),
                line,
                offset,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_column_counts_characters() {
        let text = "a = 1\nbé = x";
        assert_eq!(line_column(text.as_bytes(), 0), (1, 1));
        assert_eq!(line_column(text.as_bytes(), 6), (2, 1));
        // 'x' is after "bé = " (5 characters, 6 bytes).
        assert_eq!(line_column(text.as_bytes(), text.len() - 1), (2, 6));
        assert_eq!(line_column(text.as_bytes(), 1000), (2, 7));
    }
}

/// A setting out of its range, named as the caller's field (`samples`, `up_to`, `jobs`): each
/// front end names it its own way (`--up-to` on the command line, `up_to=` in Python).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct SettingError {
    /// The setting, as a Rust field (snake case).
    pub field: &'static str,
    /// What is wrong, with the value found.
    pub message: String,
}

impl SettingError {
    /// The error of `field`.
    pub fn new(field: &'static str, message: impl Into<String>) -> Self {
        SettingError {
            field,
            message: message.into(),
        }
    }

    /// The setting as a command-line option (`--up-to`).
    pub fn option(&self) -> String {
        format!("--{}", self.field.replace('_', "-"))
    }
}
