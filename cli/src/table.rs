//! Numeric CSV tables with errors that name the file, line and column.
//!
//! Line numbers are the file's own (1-based, every physical line counted:
//! `#` comment lines and blank lines too), as an editor shows them; each
//! message starts `FILE:LINE:`.
//!
//! **Invariant:** a [`Table`] holds only finite numbers, every row has every
//! column, and there are at least two data rows, each with the line it was
//! read from.

use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};

/// A CSV file of named numeric columns.
#[derive(Debug, Clone)]
pub struct Table {
    /// Where it was read from (for messages).
    pub path: PathBuf,
    /// Column names, in file order.
    pub headers: Vec<String>,
    /// Column values, `columns[j][i]` = row `i` of column `j`.
    pub columns: Vec<Vec<f64>>,
    /// Line of the header row in the file (1-based).
    pub header_line: u64,
    /// Line of each data row in the file (1-based, comments and blank lines
    /// counted), `row_lines[i]` for row `i`.
    pub row_lines: Vec<u64>,
}

/// File lines of byte offsets, for records read in file order.
///
/// The csv reader's own record position is where it started reading, before
/// the comment and empty lines it skips (and its line count is off by them),
/// so the line of a record is found from its byte offset: skip what the
/// reader skips, then count the newlines before it.
struct LineCursor<'a> {
    bytes: &'a [u8],
    /// Byte offset up to which newlines have been counted.
    at: usize,
    /// 1-based line of byte `at`.
    line: u64,
}

impl<'a> LineCursor<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Self {
            bytes,
            at: 0,
            line: 1,
        }
    }

    /// The line of the record whose reading started at byte `start`.
    fn record_line(&mut self, start: u64) -> u64 {
        let b = self.bytes;
        let mut start = usize::try_from(start).map_or(b.len(), |s| s.min(b.len()));
        // Skip the comment and empty lines the reader skipped.
        while start < b.len() && matches!(b[start], b'#' | b'\n' | b'\r') {
            match b[start..].iter().position(|&c| c == b'\n') {
                Some(end) => start += end + 1,
                None => start = b.len(),
            }
        }
        if start < self.at {
            (self.at, self.line) = (0, 1);
        }
        self.line += b[self.at..start].iter().filter(|&&c| c == b'\n').count() as u64;
        self.at = start;
        self.line
    }
}

/// `FILE:LINE` of a CSV reader error that has a position, else `FILE:LINE`
/// of the given fallback line.
fn csv_place(
    shown: &dyn std::fmt::Display,
    e: &csv::Error,
    lines: &mut LineCursor,
    fallback: u64,
) -> String {
    let line = e
        .position()
        .map_or(fallback, |p| lines.record_line(p.byte()));
    format!("{shown}:{line}")
}

/// The line after the last one of `bytes`, where an early end of file is reported.
fn end_line(bytes: &[u8]) -> u64 {
    let newlines = bytes.iter().filter(|&&b| b == b'\n').count() as u64;
    newlines + u64::from(bytes.last().is_some_and(|&b| b != b'\n')) + 1
}

impl Table {
    /// Reads a header row and numeric rows. Empty files, short rows, text,
    /// NaN and infinities are errors naming the line and column.
    pub fn read(path: &Path) -> Result<Self> {
        let bytes =
            std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        Self::parse(path, &bytes)
    }

    /// Parses CSV text; `path` is used in messages only.
    pub fn parse(path: &Path, bytes: &[u8]) -> Result<Self> {
        let shown = path.display();
        if bytes.iter().all(|b| b.is_ascii_whitespace()) {
            bail!(
                "{shown}:{}: the file is empty; expected a header row and at least 2 data rows",
                end_line(bytes)
            );
        }
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            .trim(csv::Trim::All)
            .flexible(true)
            .comment(Some(b'#'))
            .from_reader(bytes);
        let mut lines = LineCursor::new(bytes);
        let header_record = match reader.headers() {
            Ok(h) => h.clone(),
            Err(e) => bail!(
                "{}: cannot read the header row: {e}",
                csv_place(&shown, &e, &mut lines, 1)
            ),
        };
        let header_line = header_record
            .position()
            .map_or(1, |p| lines.record_line(p.byte()));
        let headers: Vec<String> = header_record.iter().map(str::to_string).collect();
        if headers.iter().all(String::is_empty) {
            bail!(
                "{shown}:{}: no header row; expected column names and at least 2 data rows",
                end_line(bytes)
            );
        }
        if headers.iter().any(String::is_empty) {
            bail!("{shown}:{header_line}: empty column name in the header row");
        }
        for (j, h) in headers.iter().enumerate() {
            if headers[..j].contains(h) {
                bail!("{shown}:{header_line}: column '{h}' appears twice in the header row");
            }
        }
        let mut columns = vec![Vec::new(); headers.len()];
        let mut row_lines = Vec::new();
        let mut last_line = header_line;
        for record in reader.records() {
            let record = match record {
                Ok(r) => r,
                Err(e) => bail!(
                    "{}: malformed CSV: {e}",
                    csv_place(&shown, &e, &mut lines, last_line + 1)
                ),
            };
            let line = record
                .position()
                .map_or(last_line + 1, |p| lines.record_line(p.byte()));
            last_line = line;
            if record.len() == 1 && record.get(0) == Some("") {
                continue;
            }
            if record.len() != headers.len() {
                bail!(
                    "{shown}:{line}: expected {} values (columns {}), found {}",
                    headers.len(),
                    headers.join(","),
                    record.len()
                );
            }
            for (j, field) in record.iter().enumerate() {
                let value: f64 = field.parse().map_err(|_| {
                    anyhow::anyhow!(
                        "{shown}:{line}: column '{}': expected a number, found '{field}'",
                        headers[j]
                    )
                })?;
                if !value.is_finite() {
                    bail!(
                        "{shown}:{line}: column '{}': expected a finite number, found '{field}'",
                        headers[j]
                    );
                }
                columns[j].push(value);
            }
            row_lines.push(line);
        }
        let rows = row_lines.len();
        if rows < 2 {
            bail!(
                "{shown}:{}: end of file after {rows} data row(s); expected at least 2",
                end_line(bytes)
            );
        }
        Ok(Self {
            path: path.to_path_buf(),
            headers,
            columns,
            header_line,
            row_lines,
        })
    }

    /// The file line of data row `row` (for messages about a row).
    pub fn line_of(&self, row: usize) -> u64 {
        self.row_lines.get(row).copied().unwrap_or(self.header_line)
    }

    /// The column called `name`, or an error listing the columns there are.
    pub fn column(&self, name: &str) -> Result<&[f64]> {
        match self.headers.iter().position(|h| h == name) {
            Some(j) => Ok(&self.columns[j]),
            None => bail!(
                "{}:{}: no column '{name}' in the header row (columns are: {})",
                self.path.display(),
                self.header_line,
                self.headers.join(", ")
            ),
        }
    }

    /// Number of data rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// Checks that column `name` is a strictly increasing, uniformly sampled
    /// time axis (relative spacing tolerance 1e-6, finite steps) and returns
    /// the interval. Errors name the file line of the offending row.
    pub fn uniform_time(&self, name: &str) -> Result<(&[f64], f64)> {
        let t = self.column(name)?;
        let dt = t[1] - t[0];
        let shown = self.path.display();
        for i in 1..t.len() {
            let step = t[i] - t[i - 1];
            let line = self.line_of(i);
            if step <= 0.0 {
                bail!(
                    "{shown}:{line}: column '{name}': time must increase strictly, but {} follows {}",
                    t[i],
                    t[i - 1]
                );
            }
            if !step.is_finite() {
                bail!(
                    "{shown}:{line}: column '{name}': the step from {} to {} is not a finite number of seconds",
                    t[i - 1],
                    t[i]
                );
            }
            // step and dt are finite and > 0 here, so the ratio is never NaN.
            if ((step - dt) / dt).abs() > 1e-6 {
                bail!(
                    "{shown}:{line}: column '{name}': irregular sampling: step {step:e} s differs from the first step {dt:e} s (expected uniform sampling)"
                );
            }
        }
        Ok((t, dt))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Table> {
        Table::parse(Path::new("in.csv"), text.as_bytes())
    }

    #[test]
    fn reads_columns() {
        let t = parse("time_s,a\n0,1\n0.5,2\n1.0,3\n").unwrap();
        assert_eq!(t.column("a").unwrap(), &[1.0, 2.0, 3.0]);
        assert_eq!(t.uniform_time("time_s").unwrap().1, 0.5);
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let e = parse("").unwrap_err().to_string();
        assert!(e.contains("in.csv") && e.contains("empty"), "{e}");
        let e = parse("t,a\n0,1\n1,x\n").unwrap_err().to_string();
        assert!(
            e.contains("in.csv:3") && e.contains("'a'") && e.contains("'x'"),
            "{e}"
        );
        let e = parse("t,a\n0,1\n1,NaN\n").unwrap_err().to_string();
        assert!(e.contains("in.csv:3") && e.contains("finite"), "{e}");
        let e = parse("t,a\n0,1\n1\n").unwrap_err().to_string();
        assert!(e.contains("in.csv:3") && e.contains("expected 2"), "{e}");
        let e = parse("t,a\n0,1\n1,2\n")
            .unwrap()
            .column("b")
            .unwrap_err()
            .to_string();
        assert!(e.contains("no column 'b'") && e.contains("t, a"), "{e}");
        let e = parse("t,a\n0,1\n1,2\n0.5,3\n")
            .unwrap()
            .uniform_time("t")
            .unwrap_err()
            .to_string();
        assert!(e.contains("in.csv:4") && e.contains("increase"), "{e}");
        let e = parse("t,a\n0,1\n1,2\n2.5,3\n")
            .unwrap()
            .uniform_time("t")
            .unwrap_err()
            .to_string();
        assert!(e.contains("in.csv:4") && e.contains("irregular"), "{e}");
    }

    /// Regression: `uniform_time` reported data row i on line i + 2, wrong as soon as
    /// the file has comment or blank lines; every message now names the file's line.
    #[test]
    fn lines_count_comments_and_blank_lines() {
        let text =
            "# record\n# units: s, N\n\nt,a\n0,1\n# a comment between rows\n1,2\n\n2,3\n2.5,4\n";
        let t = parse(text).unwrap();
        assert_eq!((t.header_line, t.row_lines.clone()), (4, vec![5, 7, 9, 10]));
        let e = t.uniform_time("t").unwrap_err().to_string();
        assert!(
            e.starts_with("in.csv:10:") && e.contains("irregular"),
            "{e}"
        );
        let e = parse("# a\n# b\nt,a\n0,1\n# c\n1,x\n")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("in.csv:6:") && e.contains("'x'"), "{e}");
        let e = parse("# a\nt,t\n0,1\n").unwrap_err().to_string();
        assert!(e.starts_with("in.csv:2:") && e.contains("twice"), "{e}");
        let e = parse("# a\nt,a\n0,1\n1,2\n")
            .unwrap()
            .column("b")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("in.csv:2:"), "{e}");
        let e = parse("# a\nt,a\n0,1\n").unwrap_err().to_string();
        assert!(
            e.starts_with("in.csv:4:") && e.contains("1 data row"),
            "{e}"
        );
        let e = parse("# a\nt,a\n0,1\n-1e308,2\n1e308,3\n")
            .unwrap()
            .uniform_time("t")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("in.csv:4:") && e.contains("increase"), "{e}");
        let e = parse("t,a\n-1e308,1\n1e308,2\n")
            .unwrap()
            .uniform_time("t")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("in.csv:3:") && e.contains("finite"), "{e}");
    }
}
