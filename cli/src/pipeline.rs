//! The signal-to-life chain as composable stages, shared by the subcommands,
//! `krossa chain` and the benches: read → shaft stress → spectra → rainflow →
//! EN 1993-1-9 damage, each stage with its files and plots.

use crate::output::OutDir;
use crate::plot::{self, HeatMap, LinePlot, Series};
use anyhow::{Context, Result, bail};
use krossa_fatigue as fatigue;
use krossa_loads as loads;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// Name of the stress column for the circumference point at `theta_rad`.
pub fn point_column(theta_rad: f64) -> String {
    format!("normal_{:05.1}deg_pa", theta_rad.to_degrees())
}

/// Whether a column name is a circumference-point stress column.
pub fn is_point_column(name: &str) -> bool {
    name.starts_with("normal_") && name.ends_with("deg_pa")
}

/// Reads a mantle-load record ([`loads::record`]:
/// `time_s,fx_n,fy_n,fz_n,mx_nm,my_nm,mz_nm`, `#` comments). Every error
/// starts `FILE:LINE:` (1-based, comment and blank lines counted).
pub fn read_loads(path: &Path) -> Result<loads::LoadSeries> {
    let text = utf8(read_bytes(path)?).map_err(|NotUtf8 { line, at }| {
        anyhow::anyhow!(
            "{}:{line}: expected UTF-8 text, found an invalid byte at byte offset {at}",
            path.display()
        )
    })?;
    loads::LoadSeries::from_csv_str(&text).map_err(|e| match e {
        loads::LoadsError::Csv { line, message } => {
            anyhow::anyhow!("{}:{line}: {message}", path.display())
        }
        other => anyhow::anyhow!("{}: {other}", path.display()),
    })
}

/// Where a file stops being UTF-8: the 1-based line and the byte offset of
/// the first invalid byte.
struct NotUtf8 {
    line: usize,
    at: usize,
}

fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))
}

fn utf8(bytes: Vec<u8>) -> std::result::Result<String, NotUtf8> {
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = 1 + e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count();
        NotUtf8 { line, at }
    })
}

/// Reads a text file (TOML input); bytes that are not UTF-8 are an error
/// naming the file, the line and the byte offset.
pub fn read_text(path: &Path) -> Result<String> {
    utf8(read_bytes(path)?).map_err(|NotUtf8 { line, at }| {
        anyhow::anyhow!(
            "{}: line {line}: expected UTF-8 text, found an invalid byte at byte offset {at}",
            path.display()
        )
    })
}

/// Reads a shaft model from TOML, naming the file and key on error.
pub fn read_shaft(path: &Path) -> Result<loads::ShaftModel> {
    let text = read_text(path)?;
    let shaft: loads::ShaftModel =
        toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    shaft
        .validate()
        .with_context(|| format!("{}: invalid shaft model", path.display()))?;
    Ok(shaft)
}

/// Options of the spectral stage.
#[derive(Debug, Clone)]
pub struct SpectralOptions {
    /// Welch parameters.
    pub welch: loads::WelchParams,
    /// Frequency to mark and look for (the eccentric frequency), Hz.
    pub mark_hz: f64,
    /// Scalogram frequency range and count (log spaced).
    pub scalogram_hz: (f64, f64, usize),
    /// Morlet wavelet.
    pub morlet: loads::MorletParams,
}

impl Default for SpectralOptions {
    fn default() -> Self {
        Self {
            welch: loads::WelchParams {
                nperseg: 2048,
                noverlap: None,
                scaling: loads::Scaling::Density,
            },
            mark_hz: 290.0 / 60.0,
            scalogram_hz: (0.5, 50.0, 96),
            morlet: loads::MorletParams {
                bandwidth: 1.5,
                center: 1.0,
            },
        }
    }
}

/// What the shaft stage found, for summaries.
#[derive(Debug, Clone, Serialize)]
pub struct ShaftSummary {
    /// Samples in the record.
    pub samples: usize,
    /// Sampling rate, Hz.
    pub rate_hz: f64,
    /// Largest stress magnitude over the record, Pa.
    pub max_normal_peak_pa: f64,
    /// Mean stress magnitude, Pa.
    pub max_normal_mean_pa: f64,
    /// The marked (eccentric) frequency, Hz.
    pub eccentric_hz: f64,
    /// Strongest PSD peak of the stress magnitude within ±0.5 Hz of it.
    pub psd_peak_near_eccentric_hz: Option<f64>,
    /// Its PSD value (Pa²/Hz for density scaling).
    pub psd_peak_value: Option<f64>,
    /// The PSD peak relative to the median PSD level from 1 to 50 Hz: how
    /// clearly the eccentric frequency stands out.
    pub psd_peak_prominence: Option<f64>,
}

/// Shaft stress, spectra and scalogram of one load record.
pub struct ShaftResult {
    /// Stress at the section.
    pub stress: loads::StressSeries,
    /// Names and PSDs of the analysed signals.
    pub psd: Vec<(String, loads::Psd)>,
    /// Scalogram of the stress magnitude.
    pub scalogram: loads::Scalogram,
    /// Headline numbers.
    pub summary: ShaftSummary,
}

/// The Welch segment length for a record of `samples` samples: `nperseg` halved until
/// at least two segments fit (not below 64), so a short record (a scaled demo) still gets
/// a spectrum.
pub fn nperseg_for(samples: usize, nperseg: usize) -> usize {
    let mut n = nperseg;
    while n > samples / 2 && n > 64 {
        n /= 2;
    }
    n
}

/// The median PSD value over the frequencies in `band_hz` (inclusive); NaN when none.
pub fn band_median(psd: &loads::Psd, band_hz: (f64, f64)) -> f64 {
    median(
        psd.frequency_hz
            .iter()
            .zip(&psd.value)
            .filter(|(f, _)| (band_hz.0..=band_hz.1).contains(*f))
            .map(|(_, v)| *v)
            .collect(),
    )
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs the shaft stage.
pub fn shaft_stage(
    record: &loads::LoadSeries,
    shaft: &loads::ShaftModel,
    opts: &SpectralOptions,
) -> Result<ShaftResult> {
    let dt = record.sample_interval_s()?;
    let fs = 1.0 / dt;
    let stress = loads::shaft_stress(shaft, record)?;
    let mut psd = Vec::new();
    let first_point = point_column(stress.theta_rad[0]);
    for (name, signal) in [
        ("max_normal_pa".to_string(), &stress.max_normal_pa),
        ("von_mises_pa".to_string(), &stress.von_mises_pa),
        (first_point, &stress.normal_pa[0]),
    ] {
        psd.push((name, loads::welch(signal, fs, &opts.welch)?));
    }
    let mean = stress.max_normal_pa.iter().sum::<f64>() / stress.max_normal_pa.len() as f64;
    let centred: Vec<f64> = stress.max_normal_pa.iter().map(|v| v - mean).collect();
    let (f0, f1, nf) = opts.scalogram_hz;
    let freqs = loads::log_frequencies(f0, f1.min(0.45 * fs), nf);
    let scalogram = loads::cwt_morlet(&centred, dt, &freqs, &opts.morlet)?;
    let magnitude_psd = &psd[0].1;
    let peak = loads::peak_near(
        &magnitude_psd.frequency_hz,
        &magnitude_psd.value,
        opts.mark_hz,
        0.5,
    );
    let level = band_median(magnitude_psd, (1.0, 50.0));
    let summary = ShaftSummary {
        samples: record.len(),
        rate_hz: fs,
        max_normal_peak_pa: stress
            .max_normal_pa
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max),
        max_normal_mean_pa: mean,
        eccentric_hz: opts.mark_hz,
        psd_peak_near_eccentric_hz: peak.as_ref().map(|p| p.frequency_hz),
        psd_peak_value: peak.as_ref().map(|p| p.value),
        psd_peak_prominence: peak
            .as_ref()
            .map(|p| p.value / level)
            .filter(|v| v.is_finite()),
    };
    Ok(ShaftResult {
        stress,
        psd,
        scalogram,
        summary,
    })
}

fn columns_csv(header: &[String], columns: &[&[f64]]) -> String {
    let rows = columns.first().map_or(0, |c| c.len());
    let mut s = String::with_capacity(rows * columns.len() * 16 + 64);
    s.push_str(&header.join(","));
    s.push('\n');
    for i in 0..rows {
        for (j, c) in columns.iter().enumerate() {
            if j > 0 {
                s.push(',');
            }
            let _ = write!(s, "{}", c[i]);
        }
        s.push('\n');
    }
    s
}

/// Writes `stress.csv`, `psd.csv`, `scalogram.csv` and the three plots.
pub fn write_shaft(
    out: &mut OutDir,
    result: &ShaftResult,
    opts: &SpectralOptions,
    label: &str,
) -> Result<()> {
    let stress = &result.stress;
    let mut header = vec!["time_s".to_string()];
    let mut cols: Vec<&[f64]> = vec![&stress.time_s];
    for (k, theta) in stress.theta_rad.iter().enumerate() {
        header.push(point_column(*theta));
        cols.push(&stress.normal_pa[k]);
    }
    header.push("max_normal_pa".into());
    cols.push(&stress.max_normal_pa);
    header.push("von_mises_pa".into());
    cols.push(&stress.von_mises_pa);
    header.push("shear_pa".into());
    cols.push(&stress.shear_pa);
    out.add("stress.csv", columns_csv(&header, &cols))?;

    let mut header = vec!["frequency_hz".to_string()];
    let mut cols: Vec<&[f64]> = vec![&result.psd[0].1.frequency_hz];
    for (name, p) in &result.psd {
        header.push(name.clone());
        cols.push(&p.value);
    }
    out.add("psd.csv", columns_csv(&header, &cols))?;

    let sc = &result.scalogram;
    let mut header = vec!["time_s".to_string()];
    let mut cols: Vec<&[f64]> = vec![&sc.time_s];
    for (f, row) in sc.frequency_hz.iter().zip(&sc.magnitude) {
        header.push(format!("f_{f:.4}_hz"));
        cols.push(row);
    }
    out.add("scalogram.csv", columns_csv(&header, &cols))?;

    let mpa = |v: &[f64]| v.iter().map(|x| x * 1e-6).collect::<Vec<f64>>();
    let (magnitude, von_mises) = (mpa(&stress.max_normal_pa), mpa(&stress.von_mises_pa));
    plot::render(
        out,
        "stress_time",
        &LinePlot {
            title: format!("Main-shaft stress at the section ({label})"),
            x_label: "time (s)".into(),
            y_label: "stress (MPa)".into(),
            series: vec![
                Series {
                    name: "stress magnitude (max normal over θ)".into(),
                    x: &stress.time_s,
                    y: &magnitude,
                },
                Series {
                    name: "von Mises (max over θ)".into(),
                    x: &stress.time_s,
                    y: &von_mises,
                },
            ],
            ..Default::default()
        },
    )?;
    let p = &result.psd[0].1;
    let psd_mpa: Vec<f64> = p.value.iter().map(|v| v * 1e-12).collect();
    let n_shown = p
        .frequency_hz
        .iter()
        .take_while(|f| **f <= 60.0)
        .count()
        .max(2);
    plot::render(
        out,
        "psd",
        &LinePlot {
            title: format!("Power spectrum of the stress magnitude ({label})"),
            x_label: "frequency (Hz)".into(),
            y_label: "PSD (MPa²/Hz)".into(),
            series: vec![Series {
                name: "Welch PSD".into(),
                x: &p.frequency_hz[1..n_shown.min(p.frequency_hz.len())],
                y: &psd_mpa[1..n_shown.min(p.frequency_hz.len())],
            }],
            vlines: vec![(opts.mark_hz, format!("eccentric {:.2} Hz", opts.mark_hz))],
            log_y: true,
            ..Default::default()
        },
    )?;
    let values: Vec<Vec<f64>> = sc.magnitude.iter().map(|r| mpa(r)).collect();
    plot::render(
        out,
        "scalogram",
        &HeatMap {
            title: format!(
                "Scalogram of the stress magnitude, cmor{}-{} ({label})",
                opts.morlet.bandwidth, opts.morlet.center
            ),
            time_s: &sc.time_s,
            frequency_hz: &sc.frequency_hz,
            values: &values,
            coi_hz: sc.coi_min_frequency_hz(),
            mark_hz: Some((opts.mark_hz, format!("eccentric {:.2} Hz", opts.mark_hz))),
            value_label: "|W| (MPa)".into(),
        },
    )?;
    Ok(())
}

/// How a stress signal's residue is closed.
pub fn residue_name(r: fatigue::Residue) -> &'static str {
    match r {
        fatigue::Residue::Half => "half",
        fatigue::Residue::Repeat => "repeat",
    }
}

/// Options of the fatigue stage.
#[derive(Debug, Clone)]
pub struct FatigueOptions {
    /// The S-N curve.
    pub curve: fatigue::Ec3Curve,
    /// Residue handling.
    pub residue: fatigue::Residue,
    /// Operating time the record is extrapolated to, s.
    pub operating_seconds: f64,
    /// Histogram bin width, Pa (None: 40 bins over the largest range).
    pub bin_width_pa: Option<f64>,
}

/// Fatigue of one signal.
#[derive(Debug, Clone, Serialize)]
pub struct PointResult {
    /// Column evaluated.
    pub column: String,
    /// Damage and life.
    #[serde(flatten)]
    pub assessment: fatigue::LifeAssessment,
}

/// Counts and assesses one signal.
pub fn assess_signal(
    name: &str,
    signal: &[f64],
    record_seconds: f64,
    opts: &FatigueOptions,
) -> Result<(Vec<fatigue::Cycle>, PointResult)> {
    let cycles =
        fatigue::rainflow(signal, opts.residue).with_context(|| format!("column '{name}'"))?;
    let assessment = fatigue::assess(&cycles, &opts.curve, record_seconds, opts.operating_seconds)
        .with_context(|| format!("column '{name}'"))?;
    Ok((
        cycles,
        PointResult {
            column: name.to_string(),
            assessment,
        },
    ))
}

/// A round bin width near `max / 40`.
pub fn nice_width(max: f64) -> f64 {
    if max.is_nan() || max <= 0.0 {
        return 1.0;
    }
    let raw = max / 40.0;
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    let step = if m <= 1.0 {
        1.0
    } else if m <= 2.0 {
        2.0
    } else if m <= 5.0 {
        5.0
    } else {
        10.0
    };
    step * p
}

/// Summary of a fatigue run (`summary.json`).
#[derive(Debug, Clone, Serialize)]
pub struct FatigueSummary {
    /// The evaluated (or worst) column.
    pub column: String,
    /// Miner damage of the record.
    pub damage_record: f64,
    /// Damage extrapolated to the operating time.
    pub damage_operating: f64,
    /// Life in years of continuous operation (null when no damage).
    pub life_years: Option<f64>,
    /// Equivalent constant-amplitude range at 2e6 cycles, Pa.
    pub equivalent_range_2e6_pa: f64,
    /// Record length, s (samples × interval).
    pub record_seconds: f64,
    /// Operating time, s.
    pub operating_seconds: f64,
    /// Operating time, h.
    pub operating_hours: f64,
    /// Cycles counted in the record (half cycles count 0.5).
    pub cycle_count: f64,
    /// Largest counted range, Pa.
    pub max_range_pa: f64,
    /// Detail category (MPa) and kind.
    pub detail_category: String,
    /// Δσ_C after γ_Mf and k_s, Pa.
    pub delta_c_pa: f64,
    /// Δσ_D, Pa.
    pub delta_d_pa: f64,
    /// Δσ_L, Pa.
    pub delta_l_pa: f64,
    /// Partial factor on the strength.
    pub gamma_mf: f64,
    /// Partial factor on the ranges.
    pub gamma_ff: f64,
    /// Size factor.
    pub size_factor: f64,
    /// Residue handling.
    pub residue: String,
    /// Every point evaluated (with `--all-points`), worst first.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub points: Vec<PointResult>,
}

impl FatigueSummary {
    /// Builds the summary from the worst point.
    pub fn new(worst: &PointResult, opts: &FatigueOptions, points: Vec<PointResult>) -> Self {
        let a = &worst.assessment;
        Self {
            column: worst.column.clone(),
            damage_record: a.damage_record,
            damage_operating: a.damage_operating,
            life_years: a.life_years.is_finite().then_some(a.life_years),
            equivalent_range_2e6_pa: a.equivalent_range_2e6_pa,
            record_seconds: a.record_seconds,
            operating_seconds: a.operating_seconds,
            operating_hours: a.operating_seconds / 3600.0,
            cycle_count: a.cycle_count,
            max_range_pa: a.max_range_pa,
            detail_category: opts.curve.category().to_string(),
            delta_c_pa: opts.curve.delta_c_pa(),
            delta_d_pa: opts.curve.delta_d_pa(),
            delta_l_pa: opts.curve.delta_l_pa(),
            gamma_mf: opts.curve.gamma_mf(),
            gamma_ff: opts.curve.gamma_ff(),
            size_factor: opts.curve.size_factor(),
            residue: residue_name(opts.residue).to_string(),
            points,
        }
    }
}

/// Fatigue over several signals: the worst one's cycles, and every result.
pub struct FatigueResult {
    /// Cycles of the worst signal.
    pub cycles: Vec<fatigue::Cycle>,
    /// Summary (worst signal, plus all points when several).
    pub summary: FatigueSummary,
}

/// Assesses each `(name, signal)`; the worst (largest operating damage) is
/// the headline.
pub fn fatigue_stage(
    signals: &[(String, &[f64])],
    record_seconds: f64,
    opts: &FatigueOptions,
) -> Result<FatigueResult> {
    if signals.is_empty() {
        bail!("no signal to evaluate");
    }
    let mut worst: Option<(Vec<fatigue::Cycle>, PointResult)> = None;
    let mut points = Vec::with_capacity(signals.len());
    for (name, signal) in signals {
        let (cycles, point) = assess_signal(name, signal, record_seconds, opts)?;
        let better = worst
            .as_ref()
            .is_none_or(|(_, w)| point.assessment.damage_operating > w.assessment.damage_operating);
        points.push(point.clone());
        if better {
            worst = Some((cycles, point));
        }
    }
    let (cycles, worst) = worst.expect("at least one signal");
    points.sort_by(|a, b| {
        b.assessment
            .damage_operating
            .total_cmp(&a.assessment.damage_operating)
    });
    if signals.len() == 1 {
        points.clear();
    }
    let summary = FatigueSummary::new(&worst, opts, points);
    Ok(FatigueResult { cycles, summary })
}

/// Writes `cycles.csv`, `histogram.csv`, `summary.json` and the S-N plot.
pub fn write_fatigue(
    out: &mut OutDir,
    result: &FatigueResult,
    opts: &FatigueOptions,
    label: &str,
) -> Result<()> {
    let mut s = String::from("range,mean,count,start,end\n");
    for c in &result.cycles {
        let _ = writeln!(
            s,
            "{},{},{},{},{}",
            c.range, c.mean, c.count, c.start, c.end
        );
    }
    out.add("cycles.csv", s)?;
    let max_range = result.summary.max_range_pa;
    let width = opts.bin_width_pa.unwrap_or_else(|| nice_width(max_range));
    let hist = fatigue::range_histogram(&result.cycles, &fatigue::Bins::Width(width))?;
    let scale = opts.operating_seconds / result.summary.record_seconds;
    let mut s = String::from("range_low_pa,range_high_pa,count_record,count_operating\n");
    for (k, c) in hist.counts.iter().enumerate() {
        let _ = writeln!(
            s,
            "{},{},{},{}",
            hist.edges[k],
            hist.edges[k + 1],
            c,
            c * scale
        );
    }
    out.add("histogram.csv", s)?;
    out.add_json("summary.json", &result.summary)?;

    // S-N curve and the counted spectrum extrapolated to the operating time:
    // cumulative cycles with range ≥ Δσ against Δσ.
    let curve = opts.curve.curve_points(1e4, 1e10, 200);
    let (cn, cs): (Vec<f64>, Vec<f64>) = curve.iter().map(|(n, s)| (*n, s * 1e-6)).unzip();
    let mut ranges: Vec<(f64, f64)> = result.cycles.iter().map(|c| (c.range, c.count)).collect();
    ranges.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut cum = 0.0;
    let (mut sn, mut ss) = (Vec::new(), Vec::new());
    let floor = 0.25 * opts.curve.delta_l_pa();
    for (r, c) in ranges {
        if r * opts.curve.gamma_ff() < floor {
            break;
        }
        cum += c * scale;
        sn.push(cum);
        ss.push(r * opts.curve.gamma_ff() * 1e-6);
    }
    let years = opts.operating_seconds / fatigue::SECONDS_PER_YEAR;
    plot::render(
        out,
        "sn_curve",
        &LinePlot {
            title: format!(
                "EN 1993-1-9 detail {} and the counted spectrum ({label})",
                opts.curve.category()
            ),
            x_label: "cycles N".into(),
            y_label: "stress range (MPa)".into(),
            series: vec![
                Series {
                    name: format!("S-N curve (γMf = {})", opts.curve.gamma_mf()),
                    x: &cn,
                    y: &cs,
                },
                Series {
                    name: format!(
                        "rainflow spectrum, {years:.2} year(s), D = {:.3e}",
                        result.summary.damage_operating
                    ),
                    x: &sn,
                    y: &ss,
                },
            ],
            hlines: vec![
                (opts.curve.delta_c_pa() * 1e-6, "ΔσC".into()),
                (opts.curve.delta_d_pa() * 1e-6, "ΔσD".into()),
                (opts.curve.delta_l_pa() * 1e-6, "ΔσL".into()),
            ],
            log_x: true,
            log_y: true,
            steps: vec![false, true],
            y_floor: Some(floor * 1e-6),
            legend_lower_left: true,
            ..Default::default()
        },
    )?;
    Ok(())
}
