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
    // The workspace's root, from this crate's: the folder that holds both documents.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .find(|d| d.join("README.md").is_file() && d.join("ARCHITECTURE.md").is_file())
        .expect("the workspace's README.md");
    let p = root.join("README.md");
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let text = one_line(&text);
    for s in said.iter().map(AsRef::as_ref) {
        assert!(text.contains(s), "README.md should say: {s}");
        logged(s);
    }
}

/// With `SCFUSE_README_LOG=FILE`, appends `s` to FILE (one line, blanks made one): the
/// README text a test held to what the code prints, for `tests/readme_coverage.py`.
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
