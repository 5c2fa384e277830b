//! The one error type of the core (SPEC §9). Every variant that comes from a file names
//! the file, the 1-based line and column, and what was expected.

/// Errors of the scfuse core.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A malformed data file (CSV log, plan).
    #[error("{file}:{line}:{col}: {msg}")]
    Parse {
        /// File name as given by the caller.
        file: String,
        /// 1-based line (0 when the file as a whole is at fault).
        line: usize,
        /// 1-based character column (0 when the line as a whole is at fault).
        col: usize,
        /// What was expected and what was found.
        msg: String,
    },
    /// A malformed or invalid configuration file.
    #[error("{file}:{line}:{col}: {msg}")]
    Config {
        /// File name as given by the caller.
        file: String,
        /// 1-based line (0 when the file as a whole is at fault).
        line: usize,
        /// 1-based column.
        col: usize,
        /// What is wrong.
        msg: String,
    },
    /// Input that is well-formed but cannot be used (e.g. streams that do not overlap).
    #[error("{0}")]
    Invalid(String),
    /// An I/O failure, with the path it concerns.
    #[error("{path}: {source}")]
    Io {
        /// The path being read or written.
        path: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

impl Error {
    /// Builds a [`Error::Parse`].
    pub fn parse(file: &str, line: usize, col: usize, msg: impl Into<String>) -> Self {
        Error::Parse {
            file: file.to_string(),
            line,
            col,
            msg: msg.into(),
        }
    }

    /// This error with `f` applied to the line and message of an [`Error::Parse`] (a
    /// caller that read a rewritten text puts them back in the file's terms); any other
    /// error as it is.
    pub fn map_parse(self, f: impl FnOnce(usize, String) -> (usize, String)) -> Self {
        match self {
            Error::Parse {
                file,
                line,
                col,
                msg,
            } => {
                let (line, msg) = f(line, msg);
                Error::Parse {
                    file,
                    line,
                    col,
                    msg,
                }
            }
            e => e,
        }
    }
}

/// Escapes `s` for an error message and cuts it to 40 characters (SPEC §9).
pub fn quote(s: &str) -> String {
    let mut out = String::with_capacity(s.len().min(48) + 2);
    out.push('"');
    for (n, c) in s.chars().enumerate() {
        if n == 40 {
            out.push('…');
            break;
        }
        out.extend(c.escape_default());
    }
    out.push('"');
    out
}

/// A JSON error's text without serde's own "at line L column C", which counts within the
/// one line parsed (always line 1): the caller names the input's line and column. Rust's
/// type names in it are said in words (`expected f64` → `expected a number`).
pub fn json_error_text(e: &serde_json::Error) -> String {
    let text = e.to_string();
    let tail = format!(" at line {} column {}", e.line(), e.column());
    text.strip_suffix(&tail)
        .unwrap_or(&text)
        .replace("expected f64", "expected a number")
        .replace("expected i64", "expected an integer")
}

/// The column of `key` in a line whose JSON `text` starts after `lead` characters: of
/// its first quote, else of the text's start (a key absent). For an error at a key.
pub fn json_key_column(lead: usize, text: &str, key: &str) -> usize {
    let at = text.find(&format!("\"{key}\""));
    lead + at.map_or(0, |b| text[..b].chars().count()) + 1
}

/// A JSON value as an error says it was found: "nothing" when absent, a string quoted,
/// anything else as JSON writes it, cut at 40 characters.
pub fn json_found(v: Option<&serde_json::Value>) -> String {
    match v {
        None => "nothing".to_string(),
        Some(serde_json::Value::String(text)) => quote(text),
        Some(other) => other.to_string().chars().take(40).collect(),
    }
}

/// `n` and a phrase whose first word is a plural noun (`rows`, `times`, `ranges`,
/// `samples`, `lines`, `events`, `stops`, `updates`, `messages`), that word in the
/// singular when `n` is 1: "1 time out of order", "2 times out of order". A phrase of another first word is kept as it is
/// ("2 fewer than three ranges").
pub fn counted(n: usize, phrase: &str) -> String {
    let (first, rest) = phrase.split_once(' ').unwrap_or((phrase, ""));
    let word = match first {
        "rows" | "times" | "ranges" | "samples" | "lines" | "events" | "stops" | "updates"
        | "messages"
            if n == 1 =>
        {
            &first[..first.len() - 1]
        }
        _ => first,
    };
    let sep = if rest.is_empty() { "" } else { " " };
    format!("{n} {word}{sep}{rest}")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A count and its noun agree; a phrase of no known plural noun is left as it is.
    #[test]
    fn counts_agree_with_their_nouns() {
        assert_eq!(counted(1, "times out of order"), "1 time out of order");
        assert_eq!(counted(2, "times out of order"), "2 times out of order");
        assert_eq!(counted(0, "rows"), "0 rows");
        assert_eq!(counted(1, "rows"), "1 row");
        assert_eq!(counted(1, "samples"), "1 sample");
        assert_eq!(
            counted(1, "ranges rejected as outliers"),
            "1 range rejected as outliers"
        );
        assert_eq!(
            counted(1, "fewer than three ranges"),
            "1 fewer than three ranges"
        );
        assert_eq!(counted(1, "stops"), "1 stop");
    }
}
