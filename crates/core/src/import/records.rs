//! The blank-separated record files of the tuc-labyrinth layout (a record type, then
//! numbers), read line by line for `import ranges --sequential` and `import wheel`.

use super::{keep_in_order, without_bom};
use crate::error::{quote, Error};
use crate::types::is_length;

/// One line of a blank-separated record file (the tuc-labyrinth layout: a record type,
/// then numbers), with each field's byte offset so that errors name its column.
pub(super) struct Record<'a> {
    file: &'a str,
    line: usize,
    raw: &'a str,
    pub(super) fields: Vec<(usize, &'a str)>,
}

/// The lines of `text` that hold records of type `kind`, in order.
fn records<'a>(file: &'a str, text: &'a str, kind: &'a str) -> impl Iterator<Item = Record<'a>> {
    without_bom(text)
        .lines()
        .enumerate()
        .map(move |(k, raw)| Record::new(file, k + 1, raw))
        .filter(move |r| r.kind() == Some(kind))
}

impl<'a> Record<'a> {
    fn new(file: &'a str, line: usize, raw: &'a str) -> Self {
        let base = raw.as_ptr() as usize;
        let fields = raw
            .split_whitespace()
            .map(|f| (f.as_ptr() as usize - base, f))
            .collect();
        Self {
            file,
            line,
            raw,
            fields,
        }
    }

    /// The record type (the first field).
    fn kind(&self) -> Option<&'a str> {
        self.fields.first().map(|f| f.1)
    }

    pub(super) fn error(&self, i: usize, msg: String) -> Error {
        let col = self
            .fields
            .get(i)
            .map_or(1, |&(at, _)| self.raw[..at].chars().count() + 1);
        Error::parse(self.file, self.line, col, msg)
    }

    /// At least `n` fields, or the error naming what the line should hold.
    pub(super) fn expect(&self, n: usize, layout: &str) -> Result<(), Error> {
        if self.fields.len() >= n {
            return Ok(());
        }
        Err(Error::parse(
            self.file,
            self.line,
            1,
            format!("expected {layout}, found {} fields", self.fields.len()),
        ))
    }

    /// Field `i` as a finite number.
    pub(super) fn num(&self, i: usize) -> Result<f64, Error> {
        let text = self.fields[i].1;
        text.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| {
                self.error(
                    i,
                    format!("expected a finite number, found {}", quote(text)),
                )
            })
    }

    /// Field `i`, in m, as a length in mm within [`crate::types::MAX_LENGTH_MM`].
    pub(super) fn metres(&self, i: usize, name: &str) -> Result<f64, Error> {
        let v = self.num(i)? * 1000.0;
        if !is_length(v) {
            return Err(self.error(i, crate::csv::beyond_bound(name, self.fields[i].1)));
        }
        Ok(v)
    }
}

/// The records of `kind` with whether to keep each ([`keep_in_order`] on their times,
/// field 1; a record whose time does not parse is an error when read).
pub(super) fn records_in_order<'a>(
    file: &'a str,
    text: &'a str,
    kind: &'a str,
) -> Vec<(Record<'a>, bool)> {
    let recs: Vec<Record> = records(file, text, kind).collect();
    let times: Vec<f64> = (recs.iter())
        .map(|r| {
            (r.fields.len() > 1)
                .then(|| r.num(1).ok())
                .flatten()
                .unwrap_or(f64::NAN)
        })
        .collect();
    recs.into_iter().zip(keep_in_order(&times)).collect()
}
