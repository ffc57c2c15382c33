//! The mantle-load record as text: one CSV format, its reader and its writer.
//!
//! This is the one text form of a [`LoadSeries`], for a DEM run of the
//! crusher, a measurement or another code alike: what `krossa example loads`
//! writes and `krossa shaft --loads` reads.
//!
//! ```text
//! # any number of comment lines, also between rows
//! time_s,fx_n,fy_n,fz_n,mx_nm,my_nm,mz_nm
//! 0,-1.2e5,3.4e4,-6e4,1.1e4,-2.2e4,150
//! 0.002,-1.3e5,3.1e4,-6.5e4,1.2e4,-2.3e4,152
//! ```
//!
//! - Lines are split at `\n` (a `\r` before it is dropped). Blank lines and
//!   lines whose first non-space character is `#` are skipped wherever they
//!   are.
//! - The first other line is the header: comma-separated column names. It
//!   must hold the seven [`LOAD_COLUMNS`], in any order; other columns are
//!   allowed and ignored (their fields are not read). Names are trimmed; an
//!   empty or repeated name is an error.
//! - Every following line is a row with as many fields as the header; the
//!   seven load fields are finite decimal numbers (spaces around them are
//!   trimmed). There are at least 2 rows, time strictly increases and is
//!   uniform within [`SAMPLE_INTERVAL_TOLERANCE`](crate::SAMPLE_INTERVAL_TOLERANCE)
//!   (relative), as [`LoadSeries::sample_interval_s`] checks it.
//! - Force on the mantle in N, moment about the pivot in N·m, world frame
//!   (z up the crusher axis), time in s.
//!
//! Every error is [`LoadsError::Csv`]: the 1-based line of the text (comment
//! and blank lines counted, as an editor shows them; the line after the last
//! for an early end) and, where one is at fault, the column.
//!
//! The reader is written by hand rather than with the `csv` crate: the format
//! is fixed and numeric (no quoting, no embedded separators or line breaks),
//! so splitting at `\n` and `,` reads all of it, the line numbers are the
//! text's own without reconstructing them from the byte offsets of a generic
//! reader, and the crate keeps its three dependencies.
//!
//! Numbers are written in the shortest form that parses back to the same
//! `f64` (Rust's `{}`, or `{:e}` outside 10⁻⁴ ≤ |x| < 10¹⁵ where `{}` would
//! spell out hundreds of zeros), so [`LoadSeries::from_csv_str`] of
//! [`LoadSeries::to_csv_string`] gives back the series bit for bit.

use crate::series::uniform_interval_s;
use crate::{LoadSeries, LoadsError};
use std::fmt::Write as _;

/// The columns of a load record, in the order [`LoadSeries::to_csv_string`]
/// writes them: time (s), force on the mantle (N), moment about the pivot (N·m).
pub const LOAD_COLUMNS: [&str; 7] = ["time_s", "fx_n", "fy_n", "fz_n", "mx_nm", "my_nm", "mz_nm"];

/// An error at line `line` of the text.
fn at(line: usize, message: String) -> LoadsError {
    LoadsError::Csv { line, message }
}

/// Where [`LoadSeries::validate`] or the interval check found a fault: the
/// line of the offending sample (`row_lines[index]`), else `end_line`.
fn locate(error: LoadsError, row_lines: &[usize], end_line: usize) -> LoadsError {
    let sample_line = |index: usize| row_lines.get(index).copied().unwrap_or(end_line);
    let time = LOAD_COLUMNS[0];
    match error {
        LoadsError::NonMonotonicTime {
            index,
            previous_s,
            time_s,
        } => at(
            sample_line(index),
            format!(
                "column '{time}': time must increase strictly, but {time_s} follows {previous_s}"
            ),
        ),
        LoadsError::IrregularTime {
            index,
            interval_s,
            expected_s,
            relative_tolerance,
        } => at(
            sample_line(index),
            format!(
                "column '{time}': irregular sampling: step {interval_s:e} s differs from the \
                 median step {expected_s:e} s by more than {relative_tolerance:e} (relative); \
                 expected uniform sampling"
            ),
        ),
        LoadsError::TimeOverflow {
            index,
            from_s,
            to_s,
        } => at(
            sample_line(index),
            format!(
                "column '{time}': the step from {from_s} to {to_s} is not a finite number of seconds"
            ),
        ),
        LoadsError::NonFinite { index, .. } => at(sample_line(index), error.to_string()),
        LoadsError::Csv { .. } => error,
        other => at(end_line, other.to_string()),
    }
}

/// The value of one load field, or an error naming the line and column.
fn parse_field(field: &str, line: usize, column: &str) -> Result<f64, LoadsError> {
    let field = field.trim();
    match field.parse::<f64>() {
        Ok(value) if value.is_finite() => Ok(value),
        Ok(_) => Err(at(
            line,
            format!("column '{column}': expected a finite number, found '{field}'"),
        )),
        Err(_) => Err(at(
            line,
            format!("column '{column}': expected a number, found '{field}'"),
        )),
    }
}

/// Appends `value` in its shortest round-trip form.
fn push_number(s: &mut String, value: f64) {
    let magnitude = value.abs();
    if value == 0.0 || (1e-4..1e15).contains(&magnitude) || !value.is_finite() {
        let _ = write!(s, "{value}");
    } else {
        let _ = write!(s, "{value:e}");
    }
}

impl LoadSeries {
    /// Reads a load record (format in the [module docs](crate::record)): comments and
    /// blank lines skipped, the header's seven [`LOAD_COLUMNS`] in any order,
    /// other columns ignored, then the checks of
    /// [`LoadSeries::sample_interval_s`].
    ///
    /// Every error is [`LoadsError::Csv`] with the 1-based line of `text`
    /// (comment and blank lines counted) and the column at fault; faults of a
    /// sample (time not increasing, irregular sampling) are blamed on the line
    /// of that sample. Never panics.
    pub fn from_csv_str(text: &str) -> Result<LoadSeries, LoadsError> {
        // A byte-order mark (spreadsheet exports) is not part of the first name.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let end_line = text.lines().count() + 1;
        let mut lines = text
            .split('\n')
            .enumerate()
            .map(|(i, l)| (i + 1, l.strip_suffix('\r').unwrap_or(l)))
            .filter(|(_, l)| {
                let l = l.trim_start();
                !l.is_empty() && !l.starts_with('#')
            });

        let Some((header_line, header)) = lines.next() else {
            return Err(at(
                end_line,
                format!(
                    "no header row (the record is empty or holds only comments and blank \
                     lines); expected the header {} and at least 2 rows",
                    LOAD_COLUMNS.join(",")
                ),
            ));
        };
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        for (j, name) in names.iter().enumerate() {
            if name.is_empty() {
                return Err(at(
                    header_line,
                    format!("empty column name (column {}) in the header row", j + 1),
                ));
            }
            if names[..j].contains(name) {
                return Err(at(
                    header_line,
                    format!("column '{name}' appears twice in the header row"),
                ));
            }
        }
        let mut position = [0usize; 7];
        for (slot, column) in position.iter_mut().zip(LOAD_COLUMNS) {
            *slot = names.iter().position(|n| *n == column).ok_or_else(|| {
                at(
                    header_line,
                    format!(
                        "no column '{column}' in the header row (columns are: {}; expected {})",
                        names.join(", "),
                        LOAD_COLUMNS.join(", ")
                    ),
                )
            })?;
        }

        let mut series = LoadSeries {
            time_s: Vec::new(),
            force_n: Vec::new(),
            moment_nm: Vec::new(),
        };
        let mut row_lines = Vec::new();
        for (line, row) in lines {
            let fields: Vec<&str> = row.split(',').collect();
            if fields.len() != names.len() {
                return Err(at(
                    line,
                    format!(
                        "expected {} values (columns {}), found {}",
                        names.len(),
                        names.join(","),
                        fields.len()
                    ),
                ));
            }
            let mut values = [0.0; 7];
            for ((value, &j), column) in values.iter_mut().zip(&position).zip(LOAD_COLUMNS) {
                let field = fields.get(j).copied().unwrap_or_default();
                *value = parse_field(field, line, column)?;
            }
            let [t, fx, fy, fz, mx, my, mz] = values;
            series.time_s.push(t);
            series.force_n.push([fx, fy, fz]);
            series.moment_nm.push([mx, my, mz]);
            row_lines.push(line);
        }
        if row_lines.len() < 2 {
            return Err(at(
                end_line,
                format!(
                    "end of the record after {} row(s); expected at least 2",
                    row_lines.len()
                ),
            ));
        }
        series
            .validate()
            .and_then(|()| uniform_interval_s(&series.time_s))
            .map_err(|e| locate(e, &row_lines, end_line))?;
        Ok(series)
    }

    /// The series as a load record: `# ` and each line of `comments`, the
    /// header [`LOAD_COLUMNS`], one row per sample in the shortest form that
    /// reads back bit for bit (see the [module docs](crate::record)).
    ///
    /// A comment holding line breaks becomes several comment lines. A
    /// hand-built series with columns of unequal length is written up to the
    /// shortest; values that are not finite are written (`NaN`, `inf`) and
    /// refused by [`LoadSeries::from_csv_str`].
    pub fn to_csv_string(&self, comments: &[&str]) -> String {
        let mut s = String::with_capacity(self.len() * 7 * 20 + 256);
        for comment in comments {
            for line in comment.split('\n') {
                let line = line.strip_suffix('\r').unwrap_or(line);
                if line.is_empty() {
                    s.push_str("#\n");
                } else {
                    let _ = writeln!(s, "# {line}");
                }
            }
        }
        s.push_str(&LOAD_COLUMNS.join(","));
        s.push('\n');
        for ((&t, f), m) in self.time_s.iter().zip(&self.force_n).zip(&self.moment_nm) {
            push_row(&mut s, t, f, m);
        }
        s
    }
}

fn push_row(s: &mut String, time_s: f64, force_n: &[f64; 3], moment_nm: &[f64; 3]) {
    push_number(s, time_s);
    for &v in force_n.iter().chain(moment_nm) {
        s.push(',');
        push_number(s, v);
    }
    s.push('\n');
}

/// One row of a load record (time, force, moment), newline-terminated, in the format of
/// [`LoadSeries::to_csv_string`]: for a writer that appends samples as they are taken
/// (a DEM run's `mantle_loads.csv`) after the header [`LOAD_COLUMNS`].
pub fn csv_row(time_s: f64, force_n: [f64; 3], moment_nm: [f64; 3]) -> String {
    let mut s = String::with_capacity(160);
    push_row(&mut s, time_s, &force_n, &moment_nm);
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "time_s,fx_n,fy_n,fz_n,mx_nm,my_nm,mz_nm\n";

    fn series(n: usize) -> LoadSeries {
        let time_s: Vec<f64> = (0..n).map(|i| i as f64 * 0.002).collect();
        let force_n = (0..n)
            .map(|i| [1e5 * (i as f64).cos(), -2e4, 123456.789])
            .collect();
        let moment_nm = (0..n).map(|i| [-0.0, 1e-300, i as f64 * 1e300]).collect();
        LoadSeries::new(time_s, force_n, moment_nm).unwrap()
    }

    fn bits(s: &LoadSeries) -> Vec<u64> {
        let mut out: Vec<u64> = s.time_s.iter().map(|v| v.to_bits()).collect();
        for (f, m) in s.force_n.iter().zip(&s.moment_nm) {
            out.extend(f.iter().chain(m).map(|v| v.to_bits()));
        }
        out
    }

    /// Asserts that `text` is refused at `line` with a message holding every
    /// one of `needles`, and that the message starts `line LINE: `.
    fn refused(text: &str, line: usize, needles: &[&str]) {
        let e = LoadSeries::from_csv_str(text).expect_err(text);
        let shown = e.to_string();
        assert!(shown.starts_with(&format!("line {line}: ")), "{shown}");
        let LoadsError::Csv { line: at, message } = e else {
            panic!("not a located error: {shown}");
        };
        assert_eq!(at, line, "{text}");
        for needle in needles {
            assert!(message.contains(needle), "{needle:?} missing: {message}");
        }
    }

    #[test]
    fn round_trip_is_bit_exact() {
        let mut s = series(50);
        s.force_n[3] = [f64::MIN_POSITIVE, -f64::MAX, 5e-324];
        s.moment_nm[4] = [0.1 + 0.2, -1e-5, 1e15];
        let text = s.to_csv_string(&["a test record", "two\nlines"]);
        assert!(
            text.starts_with("# a test record\n# two\n# lines\ntime_s,fx_n,"),
            "{text}"
        );
        assert!(text.contains(",-0,1e-300,"), "{text}");
        assert!(text.contains(",123456.789,"), "{text}");
        let back = LoadSeries::from_csv_str(&text).unwrap();
        assert_eq!(bits(&back), bits(&s));
        assert_eq!(back.to_csv_string(&["a test record", "two\nlines"]), text);
    }

    #[test]
    fn comments_and_blank_lines_anywhere_count_in_line_numbers() {
        let text = format!(
            "# record\n\n   # indented\n{HEADER}0,1,2,3,4,5,6\n\n# between\n0.5,1,2,3,4,5,6\n  \n1,1,2,3,4,5,x\n"
        );
        refused(&text, 10, &["column 'mz_nm'", "found 'x'"]);
        let good = text.replace(",x\n", ",7\r\n");
        let s = LoadSeries::from_csv_str(&good).unwrap();
        assert_eq!(s.time_s, [0.0, 0.5, 1.0]);
        assert_eq!(s.moment_nm[2], [4.0, 5.0, 7.0]);
    }

    /// One bad record per check, with the line and the words its error must name.
    #[test]
    fn bad_records_are_refused_at_their_line() {
        let rows = "0,0,0,0,0,0,0\n0.01,0,0,0,0,0,0\n# c\n0.02,0,0,0,0,0,0\n0.05,0,0,0,0,0,0\n";
        let cases: &[(String, usize, &[&str])] = &[
            // A missing column, named.
            (
                "# r\ntime_s,fx_n,fy_n,fz_n,mx_nm,mz_nm\n0,1,2,3,4,5\n1,1,2,3,4,5\n".into(),
                2,
                &["no column 'my_nm'"],
            ),
            // Short and long rows.
            (
                format!("{HEADER}0,1,2,3,4,5,6\n1,1,2,3,4,5\n"),
                3,
                &["expected 7 values", "found 6"],
            ),
            (
                format!("{HEADER}0,1,2,3,4,5,6,7\n1,1,2,3,4,5,6\n"),
                2,
                &["found 8"],
            ),
            // Not numbers, not finite.
            (
                format!("{HEADER}0,1,2,3,4,5,6\n1,1,,3,4,5,6\n"),
                3,
                &["'fy_n': expected a number"],
            ),
            (
                format!("{HEADER}0,1,2,3,4,5,6\n1,1,2,NaN,4,5,6\n"),
                3,
                &["'fz_n': expected a finite"],
            ),
            (
                format!("{HEADER}0,1,2,3,4,5,6\n1,1,2,3,1e999,5,6\n"),
                3,
                &["'mx_nm': expected a finite"],
            ),
            // Time: irregular, not increasing, steps too large for an f64.
            // Of two different steps, the later one is blamed.
            (
                format!("{HEADER}0,1,1,1,1,1,1\n0.002,1,1,1,1,1,1\n0.005,1,1,1,1,1,1\n"),
                4,
                &["'time_s'", "irregular", "step 3e-3 s", "median step 2e-3 s"],
            ),
            (
                format!("# r\n{HEADER}{rows}"),
                7,
                &["'time_s'", "irregular"],
            ),
            (
                format!("{HEADER}{}", rows.replace("0.05", "0.01")),
                6,
                &["'time_s'", "must increase"],
            ),
            (
                format!("{HEADER}-1e308,0,0,0,0,0,0\n1e308,0,0,0,0,0,0\n"),
                3,
                &["'time_s'", "not a finite"],
            ),
            (
                format!("{HEADER}-1e308,0,0,0,0,0,0\n0,0,0,0,0,0,0\n1e308,0,0,0,0,0,0\n"),
                4,
                &["not a finite"],
            ),
            // Too few rows, no header: the line after the last.
            (format!("# r\n{HEADER}0,1,2,3,4,5,6\n"), 4, &["after 1 row"]),
            ("# only a comment\n\n".into(), 3, &["no header", "empty"]),
            (String::new(), 1, &["no header"]),
            // Header names: distinct and not empty.
            (
                format!("# r\ntime_s,{HEADER}"),
                2,
                &["'time_s' appears twice"],
            ),
            (
                "time_s,,fx_n\n".into(),
                1,
                &["empty column name (column 2)"],
            ),
        ];
        for (text, line, needles) in cases {
            refused(text, *line, needles);
        }
    }

    #[test]
    fn columns_in_any_order_and_extra_columns_ignored() {
        let text = "\u{feff}label, mz_nm ,my_nm,mx_nm,fz_n,fy_n,fx_n,time_s,note\n\
                    a, 6 ,5,4,3,2,1,0,first\n\
                    b,16,15,14,13,12,11,0.25,\n";
        let s = LoadSeries::from_csv_str(text).unwrap();
        assert_eq!(s.time_s, [0.0, 0.25]);
        assert_eq!(s.force_n, [[1.0, 2.0, 3.0], [11.0, 12.0, 13.0]]);
        assert_eq!(s.moment_nm, [[4.0, 5.0, 6.0], [14.0, 15.0, 16.0]]);
    }

    /// xorshift64*: a few lines of deterministic randomness, no dev-dependency.
    struct XorShift(u64);

    impl XorShift {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
        }

        fn below(&mut self, n: usize) -> usize {
            (self.next() % n.max(1) as u64) as usize
        }
    }

    const INSERTS: &[&[u8]] = &[
        b",",
        b"\n",
        b"\r\n",
        b"#",
        b" ",
        b"NaN",
        b"inf",
        b"-",
        b"e",
        b".",
        b"1e999",
        b"x",
        b"\xff",
        b"\xc3",
        b"\0",
        b"\xef\xbb\xbf",
        b"time_s",
        b"-0",
        b"1e-320",
    ];

    fn mutate(base: &[u8], rng: &mut XorShift) -> Vec<u8> {
        let mut data = base.to_vec();
        for _ in 0..1 + rng.below(3) {
            let at = rng.below(data.len() + 1);
            match rng.below(5) {
                0 if !data.is_empty() => {
                    let i = rng.below(data.len());
                    let n = 1 + rng.below(20.min(data.len() - i));
                    data.drain(i..i + n);
                }
                1 => {
                    let insert = INSERTS[rng.below(INSERTS.len())];
                    data.splice(at..at, insert.iter().copied());
                }
                2 if !data.is_empty() => {
                    let i = rng.below(data.len());
                    data[i] = (rng.next() >> 56) as u8;
                }
                3 => {
                    let starts: Vec<usize> = std::iter::once(0)
                        .chain(
                            data.iter()
                                .enumerate()
                                .filter(|(_, b)| **b == b'\n')
                                .map(|(i, _)| i + 1),
                        )
                        .filter(|&i| i < data.len())
                        .collect();
                    if let Some(&start) = starts.get(rng.below(starts.len())) {
                        let end = data[start..]
                            .iter()
                            .position(|&b| b == b'\n')
                            .map_or(data.len(), |p| start + p + 1);
                        let mut line = data[start..end].to_vec();
                        if line.last() != Some(&b'\n') {
                            line.insert(0, b'\n');
                        }
                        data.splice(end..end, line);
                    }
                }
                _ => data.truncate(at),
            }
        }
        data
    }

    #[test]
    fn mutated_records_never_panic_and_errors_name_a_line() {
        let base = series(24).to_csv_string(&["mutation base", "force in N, moment in N m"]);
        let base = base.replacen("\n0.002,", "\n\n# between rows\n0.002,", 1);
        LoadSeries::from_csv_str(&base).unwrap();
        let mut rng = XorShift(0x9E37_79B9_7F4A_7C15);
        let (mut accepted, mut refused) = (0, 0);
        for case in 0..2000 {
            let bytes = mutate(base.as_bytes(), &mut rng);
            let text = String::from_utf8_lossy(&bytes);
            let result = std::panic::catch_unwind(|| LoadSeries::from_csv_str(&text));
            let last = text.lines().count() + 1;
            match result {
                Err(_) => panic!("case {case} panicked on:\n{text}"),
                Ok(Ok(s)) => {
                    s.sample_interval_s().unwrap();
                    let again = LoadSeries::from_csv_str(&s.to_csv_string(&[])).unwrap();
                    assert_eq!(bits(&again), bits(&s), "case {case}");
                    accepted += 1;
                }
                Ok(Err(e)) => {
                    let message = e.to_string();
                    assert!(message.contains("line "), "case {case}: {message}");
                    let LoadsError::Csv { line, .. } = e else {
                        panic!("case {case}: not a located error: {message}");
                    };
                    assert!((1..=last).contains(&line), "case {case}: {message}\n{text}");
                    refused += 1;
                }
            }
        }
        // Deterministic (seeded); both outcomes must occur.
        assert!(
            accepted > 0 && refused > 0,
            "{accepted} accepted, {refused} refused"
        );
    }
}
