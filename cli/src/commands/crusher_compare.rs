//! `krossa crusher compare DIR_A DIR_B --out DIR`: two crusher runs side by side — a
//! table (Markdown and JSON) and the counterparts of the paper's Figures 9 (stress
//! against time and its PSD, dashed line at n_ecc), 10 (scalograms), 11 (S-N curve of
//! detail 160 with both one-year spectra), plus power and hold-up over time, product
//! size distributions and liner wear profiles, each as PNG and SVG.

use anyhow::{Context, Result, bail};
use krossa_loads as loads;
use serde::Serialize;
use std::path::{Path, PathBuf};

use crate::commands::crusher::{CHAMBER, CrusherSummary, MANTLE_LOADS};
use crate::output::OutDir;
use crate::pipeline;
use crate::plot::{self, HeatMap, LinePlot, Series};
use crate::table::Table;

/// Arguments of `krossa crusher compare`.
#[derive(Debug, Clone, clap::Args)]
pub struct CompareArgs {
    /// First run directory (e.g. the one-sided feed).
    pub a: PathBuf,
    /// Second run directory (e.g. the even feed).
    pub b: PathBuf,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
}

/// One case, read back from its run directory.
struct Case {
    name: String,
    summary: CrusherSummary,
    record: loads::LoadSeries,
    chamber: Table,
    psd: Table,
    wear: Table,
}

fn read_case(dir: &Path) -> Result<Case> {
    let name = dir
        .file_name()
        .map_or("run".into(), |s| s.to_string_lossy().into_owned());
    let text = std::fs::read_to_string(dir.join("summary.json")).with_context(|| {
        format!(
            "cannot read {}: is it a finished crusher run?",
            dir.join("summary.json").display()
        )
    })?;
    let summary: CrusherSummary = serde_json::from_str(&text).with_context(|| {
        format!(
            "{}: not a crusher summary",
            dir.join("summary.json").display()
        )
    })?;
    Ok(Case {
        name,
        summary,
        record: pipeline::read_loads(&dir.join(MANTLE_LOADS))?,
        chamber: Table::read(&dir.join(CHAMBER))?,
        psd: Table::read(&dir.join("product_psd.csv"))?,
        wear: Table::read(&dir.join("wear_profile.csv"))?,
    })
}

/// The side-by-side row of one case: its name and its run's summary (`compare.json`
/// holds one per case, the summary's keys beside `case`).
#[derive(Debug, Clone, Serialize)]
pub struct CompareRow<'a> {
    /// Case (directory name).
    pub case: &'a str,
    /// The run's `summary.json`.
    #[serde(flatten)]
    pub summary: &'a CrusherSummary,
}

fn markdown(rows: &[CompareRow<'_>]) -> String {
    let opt = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map_or("-".to_string(), f);
    let mut md = String::from("|");
    for r in rows {
        md += &format!(" | {}", r.case);
    }
    md += " |\n|---|";
    for _ in rows {
        md += "---|";
    }
    md.push('\n');
    let mut line = |label: &str, f: &dyn Fn(&CompareRow<'_>) -> String| {
        md += &format!("| {label} |");
        for r in rows {
            md += &format!(" {} |", f(r));
        }
        md.push('\n');
    };
    line("mean power (kW)", &|r| {
        format!("{:.3}", r.summary.mean_power_w * 1e-3)
    });
    line("throughput (kg/s)", &|r| {
        format!("{:.2}", r.summary.throughput_kg_s)
    });
    line("specific energy (kWh/t)", &|r| {
        format!("{:.4}", r.summary.specific_energy_kwh_t)
    });
    line("P80 (mm)", &|r| {
        opt(r.summary.p80_m, &|p| format!("{:.1}", p * 1e3))
    });
    line("stress PSD peak / median at n_ecc", &|r| {
        opt(r.summary.stress_psd_peak_ratio, &|v| format!("{v:.1}"))
    });
    line("force PSD peak / median at n_ecc", &|r| {
        opt(r.summary.force_psd_peak_ratio, &|v| format!("{v:.1}"))
    });
    line("D, one year (detail 160)", &|r| {
        opt(r.summary.damage_one_year, &|v| format!("{v:.3e}"))
    });
    line("life (years)", &|r| {
        opt(r.summary.life_years, &|v| format!("{v:.3e}"))
    });
    line("D per processed tonne", &|r| {
        opt(r.summary.damage_per_tonne, &|v| format!("{v:.3e}"))
    });
    line("bodies lost", &|r| r.summary.bodies_lost.to_string());
    line("mass balance error", &|r| {
        format!("{:.2e}", r.summary.mass_balance_error)
    });
    md
}

/// Compares two run directories into `out`; returns the Markdown table.
pub fn compare_dirs(a: &Path, b: &Path, out: &Path) -> Result<String> {
    let cases = [read_case(a)?, read_case(b)?];
    if cases[0].name == cases[1].name {
        bail!(
            "compare: both directories are named `{}`; give runs in differently named directories",
            cases[0].name
        );
    }
    let rows: Vec<CompareRow<'_>> = cases
        .iter()
        .map(|c| CompareRow {
            case: &c.name,
            summary: &c.summary,
        })
        .collect();
    let md = markdown(&rows);
    let mut dir = OutDir::new(out)?;
    dir.add("compare.md", &md)?;
    dir.add_json("compare.json", &rows)?;
    let shaft = loads::ShaftModel::default_hydrocone();
    let f_ecc = cases[0].summary.eccentric_hz;
    let mut results = Vec::new();
    for c in &cases {
        let mut spectral = pipeline::SpectralOptions {
            mark_hz: f_ecc,
            ..Default::default()
        };
        spectral.welch.nperseg = pipeline::nperseg_for(c.record.len(), spectral.welch.nperseg);
        results.push(pipeline::shaft_stage(&c.record, &shaft, &spectral)?);
    }
    // Figure 9: stress against time and its PSD.
    let mpa: Vec<Vec<f64>> = results
        .iter()
        .map(|r| r.stress.max_normal_pa.iter().map(|v| v * 1e-6).collect())
        .collect();
    plot::render(
        &mut dir,
        "fig9_stress_time",
        &LinePlot {
            title: "Main-shaft stress magnitude (Figure 9, left)".into(),
            x_label: "time (s)".into(),
            y_label: "stress (MPa)".into(),
            series: cases
                .iter()
                .zip(&results)
                .zip(&mpa)
                .map(|((c, r), y)| Series {
                    name: c.name.clone(),
                    x: &r.stress.time_s,
                    y,
                })
                .collect(),
            ..Default::default()
        },
    )?;
    let psd: Vec<Vec<f64>> = results
        .iter()
        .map(|r| r.psd[0].1.value.iter().map(|v| v * 1e-12).collect())
        .collect();
    plot::render(
        &mut dir,
        "fig9_psd",
        &LinePlot {
            title: "PSD of the stress magnitude (Figure 9, right)".into(),
            x_label: "frequency (Hz)".into(),
            y_label: "PSD (MPa²/Hz)".into(),
            series: cases
                .iter()
                .zip(&results)
                .zip(&psd)
                .map(|((c, r), y)| Series {
                    name: c.name.clone(),
                    x: &r.psd[0].1.frequency_hz,
                    y,
                })
                .collect(),
            vlines: vec![(f_ecc, format!("n_ecc = {f_ecc:.2} Hz"))],
            log_y: true,
            ..Default::default()
        },
    )?;
    // Figure 10: scalograms.
    for (c, r) in cases.iter().zip(&results) {
        let sc = &r.scalogram;
        plot::render(
            &mut dir,
            &format!("fig10_scalogram_{}", c.name),
            &HeatMap {
                title: format!("Scalogram of the stress magnitude, {} (Figure 10)", c.name),
                time_s: &sc.time_s,
                frequency_hz: &sc.frequency_hz,
                values: &sc.magnitude,
                coi_hz: sc.coi_min_frequency_hz(),
                mark_hz: Some((f_ecc, "n_ecc".into())),
                value_label: "|W| (Pa)".into(),
            },
        )?;
    }
    // Figure 11: S-N curve and both one-year spectra.
    let opts = super::crusher::detail_160_one_year()?;
    let mut spectra = Vec::new();
    for (c, r) in cases.iter().zip(&results) {
        let secs = c.record.len() as f64 * c.record.sample_interval_s()?;
        let f = pipeline::fatigue_stage(
            &[("max_normal_pa".to_string(), &r.stress.max_normal_pa)],
            secs,
            &opts,
        )?;
        let scale = opts.operating_seconds / secs;
        let mut ranges: Vec<(f64, f64)> = f.cycles.iter().map(|k| (k.range, k.count)).collect();
        ranges.sort_by(|x, y| y.0.total_cmp(&x.0));
        let (mut n, mut s, mut cum) = (Vec::new(), Vec::new(), 0.0);
        for (range, count) in ranges {
            if range <= 0.0 {
                break;
            }
            cum += count * scale;
            n.push(cum);
            s.push(range * 1e-6);
        }
        spectra.push((
            format!(
                "{}: one year, D = {:.3e}",
                c.name, f.summary.damage_operating
            ),
            n,
            s,
        ));
    }
    let curve = opts.curve.curve_points(1e4, 1e12, 200);
    let (cn, cs): (Vec<f64>, Vec<f64>) = curve.iter().map(|(n, s)| (*n, s * 1e-6)).unzip();
    let mut series = vec![Series {
        name: format!("EN 1993-1-9 detail {}", opts.curve.category()),
        x: &cn,
        y: &cs,
    }];
    for (name, n, s) in &spectra {
        series.push(Series {
            name: name.clone(),
            x: n,
            y: s,
        });
    }
    plot::render(
        &mut dir,
        "fig11_sn",
        &LinePlot {
            title: "S-N curve and the one-year spectra (Figure 11)".into(),
            x_label: "cycles N".into(),
            y_label: "stress range (MPa)".into(),
            series,
            log_x: true,
            log_y: true,
            steps: vec![false, true, true],
            legend_lower_left: true,
            ..Default::default()
        },
    )?;
    // Power and hold-up over time.
    let cols = |c: &Case, name: &str| -> Result<Vec<f64>> { Ok(c.chamber.column(name)?.to_vec()) };
    // Power and hold-up against time, one series per case.
    for (name, title, y_label, column, scale) in [
        (
            "power_time",
            "Mantle power into the rock",
            "power (kW)",
            "power_w",
            1e-3,
        ),
        (
            "holdup_time",
            "Mass held up in the machine",
            "hold-up (kg)",
            "holdup_kg",
            1.0,
        ),
    ] {
        let mut curves = Vec::new();
        for c in &cases {
            let y: Vec<f64> = cols(c, column)?.iter().map(|v| v * scale).collect();
            curves.push((c.name.clone(), cols(c, "time_s")?, y));
        }
        plot::render(
            &mut dir,
            name,
            &LinePlot {
                title: title.into(),
                x_label: "time (s)".into(),
                y_label: y_label.into(),
                series: curves
                    .iter()
                    .map(|(n, t, y)| Series {
                        name: n.clone(),
                        x: t,
                        y,
                    })
                    .collect(),
                ..Default::default()
            },
        )?;
    }
    // Product size distributions.
    let mut psds = Vec::new();
    for c in &cases {
        let s: Vec<f64> = c.psd.column("size_m")?.iter().map(|v| v * 1e3).collect();
        let p: Vec<f64> = c
            .psd
            .column("passing_mass_fraction")?
            .iter()
            .map(|v| v * 100.0)
            .collect();
        psds.push((c.name.clone(), s, p));
    }
    plot::render(
        &mut dir,
        "product_psd",
        &LinePlot {
            title: "Product size distribution".into(),
            x_label: "sieve size (mm)".into(),
            y_label: "passing (% of mass)".into(),
            series: psds
                .iter()
                .map(|(n, s, p)| Series {
                    name: n.clone(),
                    x: s,
                    y: p,
                })
                .collect(),
            steps: vec![true, true],
            ..Default::default()
        },
    )?;
    // Wear profiles: work per area against height, mantle and concave.
    let mut wear = Vec::new();
    for c in &cases {
        let liner = c.wear.column("liner_is_mantle").ok().map(<[f64]>::to_vec);
        let z_lo = c.wear.column("z_low_m")?;
        let z_hi = c.wear.column("z_high_m")?;
        let w = c.wear.column("work_per_area_j_m2")?;
        let mut mantle = (Vec::new(), Vec::new());
        let mut concave = (Vec::new(), Vec::new());
        for k in 0..c.wear.rows() {
            let z = 0.5 * (z_lo[k] + z_hi[k]);
            let is_mantle = liner.as_ref().is_some_and(|l| l[k] > 0.5);
            let target = if is_mantle { &mut mantle } else { &mut concave };
            target.0.push(z);
            target.1.push(w[k]);
        }
        wear.push((format!("{} mantle", c.name), mantle.1, mantle.0));
        wear.push((format!("{} concave", c.name), concave.1, concave.0));
    }
    plot::render(
        &mut dir,
        "wear_profile",
        &LinePlot {
            title: "Liner wear work along the height (Archard)".into(),
            x_label: "wear work per area (J/m²)".into(),
            y_label: "height z (m)".into(),
            series: wear
                .iter()
                .map(|(n, x, y)| Series {
                    name: n.clone(),
                    x,
                    y,
                })
                .collect(),
            ..Default::default()
        },
    )?;
    dir.commit()?;
    Ok(md)
}

/// Runs `krossa crusher compare`.
pub fn run(args: &CompareArgs) -> Result<()> {
    let md = compare_dirs(&args.a, &args.b, &args.out)?;
    print!("{md}");
    println!("wrote {}", args.out.display());
    Ok(())
}
