//! The README as the tests read it, shared by this crate's tests and `scfuse-sim`'s
//! (which include this file by its path): the README's figures are what the tests print,
//! and a test whose figures move must find the README moved with them.

use std::path::Path;

/// `text` with every run of blanks and line breaks made one space.
pub(crate) fn one_line(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Asserts that the workspace's README.md says each of `said` (blanks and line breaks
/// aside).
pub(crate) fn readme_says<S: AsRef<str>>(said: &[S]) {
    document_says("README.md", said);
    for s in said.iter().map(AsRef::as_ref) {
        logged(s);
    }
}

/// Asserts that the workspace's ARCHITECTURE.md says each of `said` (blanks and line
/// breaks aside): the figures of "What the reproduction found" that a test measures.
pub(crate) fn architecture_says<S: AsRef<str>>(said: &[S]) {
    document_says("ARCHITECTURE.md", said);
    for s in said.iter().map(AsRef::as_ref) {
        logged(s);
    }
}

/// Asserts that the workspace's document `name` says each of `said`.
fn document_says<S: AsRef<str>>(name: &str, said: &[S]) {
    // The workspace's root, from this crate's: the folder that holds both documents.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .find(|d| d.join("README.md").is_file() && d.join("ARCHITECTURE.md").is_file())
        .expect("the workspace's README.md");
    let p = root.join(name);
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let text = one_line(&text);
    for s in said.iter().map(AsRef::as_ref) {
        assert!(text.contains(s), "{name} should say: {s}");
    }
}

/// With `SCFUSE_README_LOG=FILE`, appends `s` to FILE (one line, blanks made one): the
/// README or ARCHITECTURE text a test held to what the code prints, for
/// `tests/readme_coverage.py`.
pub(crate) fn logged(s: &str) {
    if let Some(path) = std::env::var_os("SCFUSE_README_LOG") {
        use std::io::Write;
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .expect("SCFUSE_README_LOG");
        writeln!(f, "{}", one_line(s)).expect("SCFUSE_README_LOG");
    }
}

/// The smallest and the largest of `v`.
pub(crate) fn extent(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        })
}

/// The smallest and largest of `v` with `places` decimals, as the README gives a range
/// (`3.1 to 8.7`).
pub(crate) fn range(v: &[f64], places: usize) -> String {
    let (lo, hi) = extent(v);
    format!("{lo:.places$} to {hi:.places$}")
}

/// `v` rounded to a whole number, its thousands separated by commas (`3,159`), as the
/// README writes a count.
pub(crate) fn thousands(v: f64) -> String {
    let digits = format!("{:.0}", v.abs());
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    if v < -0.5 {
        out.insert(0, '-');
    }
    out
}

#[test]
fn thousands_are_separated_by_commas() {
    assert_eq!(thousands(3159.4), "3,159");
    assert_eq!(thousands(544.0), "544");
    assert_eq!(thousands(180_749.6), "180,750");
    assert_eq!(thousands(1_000_000.0), "1,000,000");
    assert_eq!(thousands(-1234.0), "-1,234");
}

/// A decimal as printed (`68.45`), rounded half up to `places` as a reader rounds it
/// (`68.5`), by its digits rather than its binary value.
pub(crate) fn round_text(text: &str, places: usize) -> String {
    let (sign, digits) = match text.strip_prefix('-') {
        Some(rest) => ("-", rest),
        None => ("", text.strip_prefix('+').unwrap_or(text)),
    };
    let (int, frac) = digits.split_once('.').unwrap_or((digits, ""));
    let frac = format!("{frac:0<width$}", width = places + 1);
    let scaled: u64 = format!("{int}{}", &frac[..places]).parse().expect("digits");
    let up = frac.as_bytes()[places] >= b'5';
    let n = scaled + u64::from(up);
    let s = format!("{n:0>width$}", width = places + 1);
    let (i, f) = s.split_at(s.len() - places);
    if places == 0 {
        format!("{sign}{i}")
    } else {
        format!("{sign}{i}.{f}")
    }
}

#[test]
fn round_text_rounds_half_up_by_the_digits() {
    assert_eq!(round_text("68.45", 1), "68.5");
    assert_eq!(round_text("94.85", 1), "94.9");
    assert_eq!(round_text("12.73", 1), "12.7");
    assert_eq!(round_text("9.96", 1), "10.0");
    assert_eq!(round_text("-0.35", 1), "-0.4");
    assert_eq!(round_text("20.03", 0), "20");
    assert_eq!(round_text("7", 1), "7.0");
}
