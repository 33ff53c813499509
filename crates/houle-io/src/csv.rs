//! Numeric CSV tables (a header line, then rows of `f64`).
//!
//! Numbers are written in Rust's shortest round-trip form (so parsing the
//! text back gives the identical `f64`), switching to exponent notation for
//! very large or small magnitudes (`1e-7`, `2.5e20`). Non-finite values are
//! written `NaN`, `inf` and `-inf`. Lines end with `\n`.

use std::fmt;
use std::path::Path;

use crate::IoError;
use crate::atomic::write_atomic;

/// A table with a header; rows of `f64`.
///
/// [`write`](CsvTable::write) rewrites the whole file atomically, so the file
/// on disk is always complete; call it after each pushed row to keep a live
/// log of a running simulation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CsvTable {
    columns: Vec<String>,
    rows: Vec<Vec<f64>>,
}

impl CsvTable {
    /// An empty table with the given column names.
    pub fn new(columns: Vec<String>) -> Self {
        CsvTable {
            columns,
            rows: Vec::new(),
        }
    }

    /// Appends a row. It is an error (and the table is unchanged) if its
    /// length differs from the number of columns.
    pub fn push_row(&mut self, row: Vec<f64>) -> Result<(), IoError> {
        if row.len() != self.columns.len() {
            return Err(IoError::LengthMismatch {
                what: "CSV row".into(),
                expected: self.columns.len(),
                found: row.len(),
            });
        }
        self.rows.push(row);
        Ok(())
    }

    /// The column names.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// The rows, in push order.
    pub fn rows(&self) -> &[Vec<f64>] {
        &self.rows
    }

    /// Writes the whole table to `path` atomically.
    pub fn write(&self, path: &Path) -> Result<(), IoError> {
        write_atomic(path, self.to_string().as_bytes())
    }

    /// Parses text in the format this type writes (quoted header names,
    /// numeric rows; blank lines ignored, `\r\n` accepted).
    pub fn parse(text: &str) -> Result<Self, IoError> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let Some((_, header)) = lines.next() else {
            return Err(IoError::Parse {
                line: 1,
                message: "missing header".into(),
            });
        };
        let mut table = CsvTable::new(
            parse_header(header).map_err(|message| IoError::Parse { line: 1, message })?,
        );
        for (i, line) in lines {
            let row = line
                .split(',')
                .map(|cell| {
                    let cell = cell.trim();
                    cell.parse::<f64>()
                        .map_err(|_| format!("not a number: {cell:?}"))
                })
                .collect::<Result<Vec<f64>, String>>()
                .map_err(|message| IoError::Parse {
                    line: i + 1,
                    message,
                })?;
            table.push_row(row).map_err(|e| IoError::Parse {
                line: i + 1,
                message: e.to_string(),
            })?;
        }
        Ok(table)
    }
}

impl fmt::Display for CsvTable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, name) in self.columns.iter().enumerate() {
            if i > 0 {
                f.write_str(",")?;
            }
            write_header_name(f, name)?;
        }
        f.write_str("\n")?;
        for row in &self.rows {
            for (i, v) in row.iter().enumerate() {
                if i > 0 {
                    f.write_str(",")?;
                }
                write!(f, "{v:?}")?;
            }
            f.write_str("\n")?;
        }
        Ok(())
    }
}

/// Writes a header name, quoted (with doubled inner quotes) only if it
/// contains a comma, a quote or a line break.
fn write_header_name(f: &mut fmt::Formatter<'_>, name: &str) -> fmt::Result {
    if name.contains([',', '"', '\n', '\r']) {
        write!(f, "\"{}\"", name.replace('"', "\"\""))
    } else {
        f.write_str(name)
    }
}

/// Splits a header line into names, honouring quoted names.
fn parse_header(line: &str) -> Result<Vec<String>, String> {
    let mut names = Vec::new();
    let mut cur = String::new();
    let mut chars = line.chars().peekable();
    let mut in_quotes = false;
    let mut was_quoted = false;
    while let Some(c) = chars.next() {
        match (in_quotes, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                chars.next();
                cur.push('"');
            }
            (true, '"') => in_quotes = false,
            (true, c) => cur.push(c),
            (false, '"') if cur.is_empty() && !was_quoted => {
                in_quotes = true;
                was_quoted = true;
            }
            (false, ',') => {
                names.push(std::mem::take(&mut cur));
                was_quoted = false;
            }
            (false, '"') => return Err("stray quote in header".into()),
            (false, c) if was_quoted => {
                return Err(format!("unexpected {c:?} after a quoted name"));
            }
            (false, c) => cur.push(c),
        }
    }
    if in_quotes {
        return Err("unterminated quote in header".into());
    }
    names.push(cur);
    Ok(names)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::atomic::test_dir::TestDir;

    fn cols(names: &[&str]) -> Vec<String> {
        names.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn csv_round_trip_preserves_every_bit() {
        let mut t = CsvTable::new(cols(&["t", "E_kin", "a,b", "say \"hi\""]));
        let rows = vec![
            vec![0.0, 1.0, -2.5, 1.0 / 3.0],
            vec![0.1 + 0.2, 1e-300, 6.02214076e23, -0.0],
            vec![f64::MAX, f64::MIN_POSITIVE, 5e-324, 123456789.125],
            vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e-7],
        ];
        for r in &rows {
            t.push_row(r.clone()).unwrap();
        }
        let text = t.to_string();
        assert!(
            text.starts_with("t,E_kin,\"a,b\",\"say \"\"hi\"\"\"\n"),
            "{text}"
        );
        assert_eq!(text.lines().count(), 5);

        let back = CsvTable::parse(&text).unwrap();
        assert_eq!(back.columns(), t.columns());
        assert_eq!(back.rows().len(), rows.len());
        for (a, b) in back.rows().iter().zip(&rows) {
            for (x, y) in a.iter().zip(b) {
                assert!(
                    x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()),
                    "{x} != {y}"
                );
            }
        }
    }

    #[test]
    fn csv_numbers_are_plain_text() {
        let mut t = CsvTable::new(cols(&["x", "y"]));
        t.push_row(vec![0.5, 2.0]).unwrap();
        t.push_row(vec![1e-7, -3e20]).unwrap();
        assert_eq!(t.to_string(), "x,y\n0.5,2.0\n1e-7,-3e20\n");
    }

    #[test]
    fn csv_row_length_mismatch_is_an_error() {
        let mut t = CsvTable::new(cols(&["a", "b"]));
        let err = t.push_row(vec![1.0]).unwrap_err();
        assert!(matches!(
            err,
            IoError::LengthMismatch {
                expected: 2,
                found: 1,
                ..
            }
        ));
        assert!(t.push_row(vec![1.0, 2.0, 3.0]).is_err());
        assert!(t.rows().is_empty());
        t.push_row(vec![1.0, 2.0]).unwrap();
        assert_eq!(t.rows(), &[vec![1.0, 2.0]]);
    }

    #[test]
    fn csv_write_is_complete_file_and_overwrites() {
        let dir = TestDir::new("csv");
        let path = dir.path().join("energy.csv");
        let mut t = CsvTable::new(cols(&["step", "energy"]));
        t.push_row(vec![0.0, 10.0]).unwrap();
        t.write(&path).unwrap();
        t.push_row(vec![1.0, 9.75]).unwrap();
        t.write(&path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text, "step,energy\n0.0,10.0\n1.0,9.75\n");
        assert_eq!(CsvTable::parse(&text).unwrap(), t);
        assert_eq!(dir.entries(), vec!["energy.csv".to_string()]);
    }

    #[test]
    fn csv_parse_rejects_bad_input() {
        assert!(CsvTable::parse("").is_err());
        assert!(matches!(
            CsvTable::parse("a,b\n1,2\n3,x\n"),
            Err(IoError::Parse { line: 3, .. })
        ));
        assert!(matches!(
            CsvTable::parse("a,b\n1\n"),
            Err(IoError::Parse { line: 2, .. })
        ));
        assert!(CsvTable::parse("\"a,b\n1\n").is_err());
        let t = CsvTable::parse("a,b\r\n1,2\r\n\r\n").unwrap();
        assert_eq!(t.rows(), &[vec![1.0, 2.0]]);
    }
}
