//! Numeric CSV tables with errors that name the file, line and column.
//!
//! **Invariant:** a [`Table`] holds only finite numbers, every row has every
//! column, and there are at least two data rows.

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
            bail!("{shown}: the file is empty; expected a header row and at least 2 data rows");
        }
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            .trim(csv::Trim::All)
            .flexible(true)
            .comment(Some(b'#'))
            .from_reader(bytes);
        let headers: Vec<String> = reader
            .headers()
            .with_context(|| format!("{shown}:1: cannot read the header row"))?
            .iter()
            .map(str::to_string)
            .collect();
        if headers.iter().any(String::is_empty) {
            bail!("{shown}:1: empty column name in the header row");
        }
        for (j, h) in headers.iter().enumerate() {
            if headers[..j].contains(h) {
                bail!("{shown}:1: column '{h}' appears twice in the header row");
            }
        }
        let mut columns = vec![Vec::new(); headers.len()];
        for record in reader.records() {
            let record = record.with_context(|| format!("{shown}: malformed CSV"))?;
            let line = record.position().map_or(0, |p| p.line());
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
        }
        let rows = columns.first().map_or(0, Vec::len);
        if rows < 2 {
            bail!("{shown}: {rows} data row(s); expected at least 2");
        }
        Ok(Self {
            path: path.to_path_buf(),
            headers,
            columns,
        })
    }

    /// The column called `name`, or an error listing the columns there are.
    pub fn column(&self, name: &str) -> Result<&[f64]> {
        match self.headers.iter().position(|h| h == name) {
            Some(j) => Ok(&self.columns[j]),
            None => bail!(
                "{}: no column '{name}' (columns are: {})",
                self.path.display(),
                self.headers.join(", ")
            ),
        }
    }

    /// Number of data rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// Checks that column `name` is a strictly increasing, uniformly sampled
    /// time axis (relative spacing tolerance 1e-6) and returns the interval.
    /// Data row `i` is on line `i + 2` of the file.
    pub fn uniform_time(&self, name: &str) -> Result<(&[f64], f64)> {
        let t = self.column(name)?;
        let dt = t[1] - t[0];
        let shown = self.path.display();
        for i in 1..t.len() {
            let step = t[i] - t[i - 1];
            if step <= 0.0 {
                bail!(
                    "{shown}:{}: column '{name}': time must increase strictly, but {} follows {}",
                    i + 2,
                    t[i],
                    t[i - 1]
                );
            }
            if ((step - dt) / dt).abs() > 1e-6 {
                bail!(
                    "{shown}:{}: column '{name}': irregular sampling: step {step:e} s differs from the first step {dt:e} s (expected uniform sampling)",
                    i + 2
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
}
