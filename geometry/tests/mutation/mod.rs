//! Seeded mutation testing of input parsers (shared by the crates' tests through
//! `#[path = "../../geometry/tests/mutation/mod.rs"] mod mutation;`).
//!
//! [`mutate`] derives a broken input from a good one: case `seed` applies one to three
//! mutations drawn by a `ChaCha8Rng` seeded with `seed` (byte flips and overwrites,
//! truncation, deleted/duplicated/swapped lines, tokens replaced by NaN, inf, -1, huge
//! numbers or nothing, inserted garbage; for TOML also deleted keys, values of the wrong
//! type and unknown keys; for binary data also overwritten counts and floats). The same
//! base and seed always give the same input, so a failure names its seed and is
//! reproduced by `mutate(base, style, seed)`.
//!
//! [`run_cases`] feeds `cases` mutated inputs to a check under `catch_unwind` and fails
//! with the seed, the mutations and the input of every case that panicked or returned an
//! error without a location (the check decides what a location is, e.g. with
//! [`line_numbers_within`]).

#![allow(dead_code, reason = "each test crate uses the part it needs")]

use std::panic::{AssertUnwindSafe, catch_unwind};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// What kind of input is mutated (selects the mutations that make sense).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// Line-oriented text (STL ASCII, OBJ, PLY, MSH, CSV).
    Text,
    /// TOML: text mutations plus deleted keys, wrong types and unknown keys.
    Toml,
    /// Binary data (binary STL): byte-level mutations, counts and floats overwritten.
    Binary,
}

/// Tokens that replace a token of the input.
const TOKENS: &[&str] = &[
    "NaN",
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "-0",
    "1e308",
    "-1e308",
    "1e-320",
    "4294967295",
    "4294967296",
    "18446744073709551615",
    "18446744073709551616",
    "99999999999999999999999",
    "9223372036854775807",
    "-9223372036854775808",
    "",
    "x",
    "1.5.2",
    "0x1F",
    "+",
    "1e",
    "\"",
    "\u{feff}",
    "é",
];

/// Values of the wrong type (TOML).
const WRONG_TYPES: &[&str] = &[
    "\"text\"",
    "[1, 2, 3]",
    "[]",
    "{ a = 1 }",
    "true",
    "1979-05-27T07:32:00Z",
    "'''",
    "nan",
    "-inf",
    "1e400",
    "99999999999999999999",
    "-1",
    "0",
    "18446744073709551615",
];

/// Inserted garbage.
const GARBAGE: &[&[u8]] = &[
    b"\0",
    b"\xff\xfe",
    b"\xc3",
    b"\r",
    b"\n",
    b"\n\n\n",
    b"# comment\n",
    b"garbage",
    b" , ,, ",
    b"\t\t",
    b"[",
    b"]]\n",
    b"=",
    b"\"",
    b"$EndNodes\n",
    b"$Nodes\n",
    b"endfacet\n",
    b"vertex 1 2\n",
    b"f 1 2\n",
    b"element vertex 99999999999\n",
    b"end_header\n",
    b"1e999",
];

/// Physical lines of `bytes` as ranges, each including its `\n` when there is one.
fn line_ranges(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = 0;
    for (i, &b) in bytes.iter().enumerate() {
        if b == b'\n' {
            out.push((start, i + 1));
            start = i + 1;
        }
    }
    if start < bytes.len() {
        out.push((start, bytes.len()));
    }
    out
}

/// Token ranges: maximal runs of bytes that are not whitespace, `,`, `=`, `[`, `]`, `/`.
fn token_ranges(bytes: &[u8]) -> Vec<(usize, usize)> {
    let sep = |b: u8| b.is_ascii_whitespace() || matches!(b, b',' | b'=' | b'[' | b']' | b'/');
    let mut out = Vec::new();
    let mut start = None;
    for (i, &b) in bytes.iter().enumerate() {
        match (sep(b), start) {
            (false, None) => start = Some(i),
            (true, Some(s)) => {
                out.push((s, i));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push((s, bytes.len()));
    }
    out
}

fn pick<'a, T>(rng: &mut ChaCha8Rng, items: &'a [T]) -> Option<&'a T> {
    if items.is_empty() {
        None
    } else {
        Some(&items[rng.random_range(0..items.len())])
    }
}

fn splice(data: &mut Vec<u8>, (a, b): (usize, usize), with: &[u8]) {
    data.splice(a..b, with.iter().copied());
}

/// One mutation of `data`; returns its description.
fn mutate_once(data: &mut Vec<u8>, style: Style, rng: &mut ChaCha8Rng) -> String {
    let len = data.len();
    let at = |rng: &mut ChaCha8Rng| rng.random_range(0..=len);
    let kinds = match style {
        Style::Text => 9,
        Style::Toml => 12,
        Style::Binary => 9,
    };
    let kind = rng.random_range(0..kinds);
    if style == Style::Binary {
        return match kind {
            0 | 1 if len > 0 => {
                let i = rng.random_range(0..len);
                let bit = rng.random_range(0..8);
                data[i] ^= 1 << bit;
                format!("flip bit {bit} of byte {i}")
            }
            2 if len > 0 => {
                let i = rng.random_range(0..len);
                let v: u8 = rng.random();
                data[i] = v;
                format!("set byte {i} to {v:#04x}")
            }
            3 => {
                let n = at(rng);
                data.truncate(n);
                format!("truncate to {n} bytes")
            }
            4 if len > 84 => {
                let v: u32 = match rng.random_range(0..4) {
                    0 => u32::MAX,
                    1 => rng.random(),
                    2 => {
                        u32::from_le_bytes([data[80], data[81], data[82], data[83]]).wrapping_add(1)
                    }
                    _ => 0,
                };
                data[80..84].copy_from_slice(&v.to_le_bytes());
                format!("set the triangle count to {v}")
            }
            5 if len >= 4 => {
                let i = rng.random_range(0..=len - 4);
                let v = *pick(
                    rng,
                    &[f32::NAN, f32::INFINITY, -f32::INFINITY, f32::MAX, 0.0, -1.0],
                )
                .unwrap_or(&0.0);
                data[i..i + 4].copy_from_slice(&v.to_le_bytes());
                format!("write f32 {v} at byte {i}")
            }
            6 => {
                let i = at(rng);
                let n = rng.random_range(1..64);
                let junk: Vec<u8> = (0..n).map(|_| rng.random()).collect();
                splice(data, (i, i), &junk);
                format!("insert {n} random bytes at {i}")
            }
            7 if len > 0 => {
                let i = rng.random_range(0..len);
                let n = rng.random_range(1..=(len - i).min(100));
                data.drain(i..i + n);
                format!("delete {n} bytes at {i}")
            }
            _ => {
                let i = at(rng);
                let g = *pick(rng, GARBAGE).unwrap_or(&&b"x"[..]);
                splice(data, (i, i), g);
                format!("insert {:?} at byte {i}", String::from_utf8_lossy(g))
            }
        };
    }
    let lines = line_ranges(data);
    let tokens = token_ranges(data);
    match kind {
        0 if len > 0 => {
            let i = rng.random_range(0..len);
            let bit = rng.random_range(0..8);
            data[i] ^= 1 << bit;
            format!("flip bit {bit} of byte {i}")
        }
        1 => {
            let n = at(rng);
            data.truncate(n);
            format!("truncate to {n} bytes")
        }
        2 if !lines.is_empty() => {
            let k = rng.random_range(0..lines.len());
            splice(data, lines[k], b"");
            format!("delete line {}", k + 1)
        }
        3 if !lines.is_empty() => {
            let k = rng.random_range(0..lines.len());
            let mut copy = data[lines[k].0..lines[k].1].to_vec();
            if copy.last() != Some(&b'\n') {
                copy.insert(0, b'\n');
            }
            splice(data, (lines[k].1, lines[k].1), &copy);
            format!("duplicate line {}", k + 1)
        }
        4 if lines.len() >= 2 => {
            let a = rng.random_range(0..lines.len() - 1);
            let b = rng.random_range(a + 1..lines.len());
            let (la, lb) = (lines[a], lines[b]);
            let mut text_a = data[la.0..la.1].to_vec();
            let mut text_b = data[lb.0..lb.1].to_vec();
            if text_b.last() != Some(&b'\n') {
                text_b.push(b'\n');
                text_a.pop_if(|c| *c == b'\n');
            }
            splice(data, lb, &text_a);
            splice(data, la, &text_b);
            format!("swap lines {} and {}", a + 1, b + 1)
        }
        5 | 6 if !tokens.is_empty() => {
            let t = tokens[rng.random_range(0..tokens.len())];
            let with = *pick(rng, TOKENS).unwrap_or(&"");
            let old = String::from_utf8_lossy(&data[t.0..t.1]).into_owned();
            splice(data, t, with.as_bytes());
            format!("replace token {old:?} at byte {} by {with:?}", t.0)
        }
        7 if !tokens.is_empty() && !lines.is_empty() => {
            let t = tokens[rng.random_range(0..tokens.len())];
            let tok = data[t.0..t.1].to_vec();
            let k = rng.random_range(0..lines.len());
            let i = lines[k].1 - usize::from(data[lines[k].1 - 1] == b'\n');
            let mut with = vec![b' '];
            with.extend_from_slice(&tok);
            splice(data, (i, i), &with);
            format!(
                "append token {:?} to line {}",
                String::from_utf8_lossy(&tok),
                k + 1
            )
        }
        9 if !lines.is_empty() => {
            let keys: Vec<(usize, usize)> = lines
                .iter()
                .copied()
                .filter(|&(a, b)| data[a..b].contains(&b'='))
                .collect();
            let Some(&l) = pick(rng, &keys) else {
                return "no key to delete".into();
            };
            let old = String::from_utf8_lossy(&data[l.0..l.1]).trim().to_string();
            splice(data, l, b"");
            format!("delete key line {old:?}")
        }
        10 => {
            let values: Vec<(usize, usize)> = lines
                .iter()
                .filter_map(|&(a, b)| {
                    let eq = data[a..b].iter().position(|&c| c == b'=')?;
                    let end = b - usize::from(data[b - 1] == b'\n');
                    Some((a + eq + 1, end))
                })
                .collect();
            let Some(&v) = pick(rng, &values) else {
                return "no value to retype".into();
            };
            let with = *pick(rng, WRONG_TYPES).unwrap_or(&"\"text\"");
            let old = String::from_utf8_lossy(&data[v.0..v.1]).trim().to_string();
            splice(data, v, format!(" {with}").as_bytes());
            format!("replace value {old:?} by {with}")
        }
        11 => {
            let k = if lines.is_empty() {
                0
            } else {
                rng.random_range(0..=lines.len())
            };
            let i = if k == 0 { 0 } else { lines[k - 1].1 };
            let mut line = b"bogus_key = 1\n".to_vec();
            if i > 0 && data[i - 1] != b'\n' {
                line.insert(0, b'\n');
            }
            splice(data, (i, i), &line);
            format!("insert an unknown key before line {}", k + 1)
        }
        _ => {
            let i = at(rng);
            let g = *pick(rng, GARBAGE).unwrap_or(&&b"x"[..]);
            splice(data, (i, i), g);
            format!("insert {:?} at byte {i}", String::from_utf8_lossy(g))
        }
    }
}

/// The mutated input of case `seed` and the list of what was done to it.
pub fn mutate(base: &[u8], style: Style, seed: u64) -> (Vec<u8>, Vec<String>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut data = base.to_vec();
    let n = rng.random_range(1..=3);
    let done = (0..n)
        .map(|_| mutate_once(&mut data, style, &mut rng))
        .collect();
    (data, done)
}

/// How a batch of cases went.
#[derive(Debug, Default)]
pub struct Tally {
    /// Cases the parser accepted.
    pub accepted: usize,
    /// Cases it refused with a located error.
    pub refused: usize,
}

fn shown(input: &[u8]) -> String {
    let text = String::from_utf8_lossy(input);
    if text.chars().count() > 1200 {
        let cut: String = text.chars().take(1200).collect();
        format!("{cut}… ({} bytes in all)", input.len())
    } else {
        text.into_owned()
    }
}

/// Runs `cases` mutated inputs of `kind` (seeds `0..cases`) through `check`, which returns
/// `Ok(true)` when the input was accepted, `Ok(false)` when it was refused with a located
/// error and `Err(why)` when the error lacks a location. Panics with every failing case
/// (panic or location-less error: seed, mutations, input) at the end; also checks that
/// the base input itself is accepted and that some cases are refused.
pub fn run_cases(
    kind: &str,
    base: &[u8],
    style: Style,
    cases: u64,
    mut check: impl FnMut(&[u8]) -> Result<bool, String>,
) -> Tally {
    match catch_unwind(AssertUnwindSafe(|| check(base))) {
        Ok(Ok(true)) => {}
        other => panic!("{kind}: the unmutated input is not accepted: {other:?}"),
    }
    let mut tally = Tally::default();
    let mut failures = Vec::new();
    for seed in 0..cases {
        let (input, done) = mutate(base, style, seed);
        match catch_unwind(AssertUnwindSafe(|| check(&input))) {
            Ok(Ok(true)) => tally.accepted += 1,
            Ok(Ok(false)) => tally.refused += 1,
            Ok(Err(why)) => failures.push(format!(
                "seed {seed} ({}): error without a location: {why}\n--- input ---\n{}",
                done.join("; "),
                shown(&input)
            )),
            Err(payload) => {
                let msg = payload
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                failures.push(format!(
                    "seed {seed} ({}): PANIC: {msg}\n--- input ---\n{}",
                    done.join("; "),
                    shown(&input)
                ));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{kind}: {} of {cases} mutated inputs failed (reproduce with mutate(base, {style:?}, seed)):\n\n{}",
        failures.len(),
        failures
            .iter()
            .take(8)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n\n")
    );
    assert!(
        tally.refused > 0,
        "{kind}: no mutated input was refused: {tally:?}"
    );
    tally
}

/// The numbers N of every `line N` in `message`.
pub fn line_numbers(message: &str) -> Vec<usize> {
    let mut out = Vec::new();
    let mut rest = message;
    while let Some(i) = rest.find("line ") {
        rest = &rest[i + 5..];
        let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
        if let Ok(n) = digits.parse() {
            out.push(n);
        }
    }
    out
}

/// Physical lines of `input` (a last line without `\n` counts).
pub fn physical_lines(input: &[u8]) -> usize {
    line_ranges(input).len()
}

/// `Ok(())` when `message` names `path` and a `line N` with N in 1..=lines + 1 (the line
/// after the last is where an unexpected end of file is reported).
pub fn line_numbers_within(message: &str, path: &str, input: &[u8]) -> Result<(), String> {
    if !path.is_empty() && !message.contains(path) {
        return Err(format!("the file {path} is not named: {message}"));
    }
    let lines = line_numbers(message);
    let last = physical_lines(input) + 1;
    if lines.is_empty() {
        return Err(format!("no line number: {message}"));
    }
    if let Some(bad) = lines.iter().find(|&&n| n == 0 || n > last) {
        return Err(format!(
            "line {bad} is outside the file's {} lines: {message}",
            last - 1
        ));
    }
    Ok(())
}

/// The number N of the first `byte offset N` in `message`.
pub fn byte_offset(message: &str) -> Option<usize> {
    let i = message.find("byte offset ")?;
    let digits: String = message[i + 12..]
        .chars()
        .take_while(char::is_ascii_digit)
        .collect();
    digits.parse().ok()
}

/// Every key name of a TOML text (`name =`, also inside inline tables, and `[section]`
/// names), and `bogus_key`, the unknown key the mutations insert.
pub fn toml_keys(base: &str) -> Vec<String> {
    let mut out = vec!["bogus_key".to_string()];
    for line in base.lines() {
        let mut rest = line;
        while let Some(eq) = rest.find(" = ") {
            let name: Vec<char> = rest[..eq]
                .chars()
                .rev()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            if !name.is_empty() {
                out.push(name.into_iter().rev().collect());
            }
            rest = &rest[eq + 3..];
        }
        if line.starts_with('[') {
            out.push(line.trim_matches(|c| c == '[' || c == ']').to_string());
        }
    }
    out.sort();
    out.dedup();
    out
}

/// `Ok(false)` when a TOML reader's error names a line inside the file (syntax and type
/// errors), or one of `keys` in backticks or as `key = value` (validation errors).
pub fn toml_located(msg: &str, input: &[u8], keys: &[String]) -> Result<bool, String> {
    let lines = line_numbers(msg);
    let last = physical_lines(input) + 1;
    if let Some(bad) = lines.iter().find(|&&n| n == 0 || n > last) {
        return Err(format!("line {bad} is outside the file: {msg}"));
    }
    let names_key = keys.iter().any(|k| {
        msg.contains(&format!("`{k}"))
            || msg.contains(&format!("{k} = "))
            || msg.contains(&format!(".{k}"))
    });
    if !lines.is_empty() || names_key {
        Ok(false)
    } else {
        Err(format!("neither a line nor a key: {msg}"))
    }
}
