//! Errors of campaign files: every one names the file, the line and column, the
//! key, and what is allowed.

use std::path::PathBuf;

/// A campaign file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum CampaignError {
    /// The file cannot be read.
    #[error("{}: cannot read campaign file: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The text is not valid TOML.
    #[error("{file}:{line}:{column}: TOML syntax error: {message}")]
    Syntax { file: String, line: usize, column: usize, message: String },
    /// A key whose value is missing, of the wrong type, out of range, or that
    /// makes a point invalid or a duplicate.
    #[error("{file}:{line}:{column}: key `{key}` = {value}: {allowed}{context}")]
    Invalid {
        file: String,
        /// 1-based line of the offending key.
        line: usize,
        /// 1-based column (in characters) of the offending key.
        column: usize,
        key: String,
        /// The value as written (or `(missing)`).
        value: String,
        /// The allowed range or the rule broken.
        allowed: String,
        /// Where in the campaign, e.g. ` (block `main`, point iv = 0.01, mu_m = 0)`, or empty.
        context: String,
    },
}

impl CampaignError {
    /// 1-based line the error points at (none for I/O errors).
    pub fn line(&self) -> Option<usize> {
        match self {
            CampaignError::Io { .. } => None,
            CampaignError::Syntax { line, .. } | CampaignError::Invalid { line, .. } => Some(*line),
        }
    }

    /// The key the error names, if any.
    pub fn key(&self) -> Option<&str> {
        match self {
            CampaignError::Invalid { key, .. } => Some(key),
            _ => None,
        }
    }
}

/// 1-based (line, column) of a byte offset; the column counts characters.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..floor_char_boundary(text, offset)];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before[line_start..].chars().count() + 1;
    (line, column)
}

fn floor_char_boundary(text: &str, mut i: usize) -> usize {
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_map_to_lines_and_columns() {
        let t = "ab\ncμd\n";
        assert_eq!(line_col(t, 0), (1, 1));
        assert_eq!(line_col(t, 3), (2, 1));
        assert_eq!(line_col(t, 6), (2, 3));
        assert_eq!(line_col(t, 100), (3, 1));
    }
}
