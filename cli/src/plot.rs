//! Plots as PNG and SVG (plotters), with an embedded DejaVu Sans font so they
//! render the same on any machine.
//!
//! Each plot is a value implementing [`Plot`]; [`render`] draws it once on a
//! bitmap and once on an SVG backend, both staged in an [`OutDir`].

use crate::output::OutDir;
use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use std::sync::Once;

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

fn register_font() {
    REGISTER.call_once(|| {
        // The embedded font is a valid TTF; a failure here would only lose text.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// Plot size in pixels (PNG) and SVG user units.
pub const SIZE: (u32, u32) = (1200, 700);

/// Something that can draw itself on any plotters backend.
pub trait Plot {
    /// Draws on `root` (already filled white).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static;
}

/// Draws `plot` as `stem.png` and `stem.svg` in `out`.
pub fn render(out: &mut OutDir, stem: &str, plot: &impl Plot) -> Result<()> {
    register_font();
    let png = out.staged_path(&format!("{stem}.png"));
    {
        let root = BitMapBackend::new(&png, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("plot {stem}: {e}"))?;
        plot.draw(&root)?;
        root.present().map_err(|e| anyhow!("plot {stem}: {e}"))?;
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("plot {stem}: {e}"))?;
        plot.draw(&root)?;
        root.present().map_err(|e| anyhow!("plot {stem}: {e}"))?;
    }
    out.add(&format!("{stem}.svg"), svg)
}

/// Colours for successive series.
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(90, 90, 90),
];

/// One named curve.
#[derive(Debug, Clone)]
pub struct Series<'a> {
    /// Legend text.
    pub name: String,
    /// Abscissae.
    pub x: &'a [f64],
    /// Ordinates.
    pub y: &'a [f64],
}

/// A line plot with optional logarithmic axes and marked vertical lines.
#[derive(Debug, Clone, Default)]
pub struct LinePlot<'a> {
    /// Caption.
    pub title: String,
    /// X axis label (with unit).
    pub x_label: String,
    /// Y axis label (with unit).
    pub y_label: String,
    /// Curves.
    pub series: Vec<Series<'a>>,
    /// Dashed vertical markers `(x, label)`.
    pub vlines: Vec<(f64, String)>,
    /// Dashed horizontal markers `(y, label)`.
    pub hlines: Vec<(f64, String)>,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// Draw the series as steps (staircase) instead of straight segments.
    pub steps: Vec<bool>,
    /// Lower limit of the y axis (values below are clipped from view).
    pub y_floor: Option<f64>,
    /// Put the legend in the lower left corner instead of the upper right.
    pub legend_lower_left: bool,
}

fn bounds(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return if log { (1.0, 10.0) } else { (0.0, 1.0) };
    }
    if log {
        if hi <= lo {
            hi = lo * 10.0;
        }
        (lo, hi)
    } else {
        let pad = if hi > lo {
            0.04 * (hi - lo)
        } else {
            lo.abs().max(1.0) * 0.1
        };
        (lo - pad, hi + pad)
    }
}

impl LinePlot<'_> {
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let xs = self
            .series
            .iter()
            .flat_map(|s| s.x.iter().copied())
            .chain(self.vlines.iter().map(|v| v.0));
        let ys = self
            .series
            .iter()
            .flat_map(|s| s.y.iter().copied())
            .chain(self.hlines.iter().map(|h| h.0));
        let (mut x0, mut x1) = bounds(xs, self.log_x);
        if !self.log_x {
            // Time and frequency axes start where the data start.
            let first = self
                .series
                .iter()
                .filter_map(|s| s.x.first())
                .fold(f64::INFINITY, |a, &b| a.min(b));
            let last = self
                .series
                .iter()
                .filter_map(|s| s.x.last())
                .fold(f64::NEG_INFINITY, |a, &b| a.max(b));
            if first.is_finite() && last > first {
                x0 = first;
                x1 = last;
            }
        }
        let (mut y0, y1) = bounds(ys, self.log_y);
        if let Some(floor) = self.y_floor
            && floor < y1
        {
            y0 = y0.max(floor);
        }
        ((x0, x1), (y0, y1))
    }

    fn draw_on<DB, X, Y>(&self, root: &DrawingArea<DB, Shift>, x: X, y: Y) -> Result<()>
    where
        DB: DrawingBackend,
        DB::ErrorType: 'static,
        X: AsRangedCoord<Value = f64>,
        Y: AsRangedCoord<Value = f64>,
        X::CoordDescType: ValueFormatter<f64>,
        Y::CoordDescType: ValueFormatter<f64>,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot '{}': {e}", self.title);
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 26))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d(x, y)
            .map_err(err)?;
        let log_label = |v: &f64| {
            let e = v.log10();
            if (e - e.round()).abs() < 1e-9 && e.abs() >= 3.0 {
                format!("1e{}", e.round())
            } else {
                format!("{v}")
            }
        };
        let plain_label = |v: &f64| format!("{v}");
        let x_fmt: &dyn Fn(&f64) -> String = if self.log_x { &log_label } else { &plain_label };
        let y_fmt: &dyn Fn(&f64) -> String = if self.log_y { &log_label } else { &plain_label };
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .x_label_formatter(x_fmt)
            .y_label_formatter(y_fmt)
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 18))
            .draw()
            .map_err(err)?;
        for (k, s) in self.series.iter().enumerate() {
            let color = PALETTE[k % PALETTE.len()];
            let ok = |v: &(f64, f64)| {
                v.0.is_finite()
                    && v.1.is_finite()
                    && (!self.log_x || v.0 > 0.0)
                    && (!self.log_y || v.1 > 0.0)
            };
            let mut points: Vec<(f64, f64)> =
                s.x.iter()
                    .copied()
                    .zip(s.y.iter().copied())
                    .filter(ok)
                    .collect();
            if self.steps.get(k).copied().unwrap_or(false) {
                let mut stepped = Vec::with_capacity(points.len() * 2);
                for w in points.windows(2) {
                    stepped.push(w[0]);
                    stepped.push((w[1].0, w[0].1));
                }
                if let Some(last) = points.last() {
                    stepped.push(*last);
                }
                points = stepped;
            }
            chart
                .draw_series(LineSeries::new(points, color.stroke_width(2)))
                .map_err(err)?
                .label(&s.name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        let (yr, xr) = (chart.y_range(), chart.x_range());
        for (xv, label) in &self.vlines {
            let style = BLACK.mix(0.7).stroke_width(2);
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(*xv, yr.start), (*xv, yr.end)],
                    8,
                    6,
                    style,
                ))
                .map_err(err)?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        }
        for (k, (yv, label)) in self.hlines.iter().enumerate() {
            let color = PALETTE[(k + 3) % PALETTE.len()];
            let style = color.mix(0.9).stroke_width(1);
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(xr.start, *yv), (xr.end, *yv)],
                    6,
                    4,
                    style,
                ))
                .map_err(err)?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        }
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 16))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(if self.legend_lower_left {
                SeriesLabelPosition::LowerLeft
            } else {
                SeriesLabelPosition::UpperRight
            })
            .draw()
            .map_err(err)?;
        Ok(())
    }
}

impl Plot for LinePlot<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let ((x0, x1), (y0, y1)) = self.ranges();
        match (self.log_x, self.log_y) {
            (false, false) => self.draw_on(root, x0..x1, y0..y1),
            (false, true) => self.draw_on(root, x0..x1, (y0..y1).log_scale()),
            (true, false) => self.draw_on(root, (x0..x1).log_scale(), y0..y1),
            (true, true) => self.draw_on(root, (x0..x1).log_scale(), (y0..y1).log_scale()),
        }
    }
}

/// A time-frequency map (the wavelet scalogram) on a logarithmic frequency axis,
/// with the cone of influence drawn over it.
#[derive(Debug, Clone)]
pub struct HeatMap<'a> {
    /// Caption.
    pub title: String,
    /// Column centres (time, s), ascending and uniform.
    pub time_s: &'a [f64],
    /// Row centres (frequency, Hz), ascending or descending, positive.
    pub frequency_hz: &'a [f64],
    /// `values[row][column]`.
    pub values: &'a [Vec<f64>],
    /// Cone of influence: for each column, the lowest frequency (Hz) outside
    /// edge effects; empty when not given.
    pub coi_hz: Vec<f64>,
    /// Dashed horizontal marker (e.g. the eccentric frequency).
    pub mark_hz: Option<(f64, String)>,
    /// Colour-bar label.
    pub value_label: String,
}

/// Viridis-like colour for `t` in [0, 1].
pub fn viridis(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let pos = t * (STOPS.len() - 1) as f64;
    let i = (pos.floor() as usize).min(STOPS.len() - 2);
    let f = pos - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |p: f64, q: f64| (p + (q - p) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

impl Plot for HeatMap<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot '{}': {e}", self.title);
        let nt = self.time_s.len();
        let nf = self.frequency_hz.len();
        if nt < 2 || nf < 2 || self.values.len() != nf {
            return Err(anyhow!("plot '{}': need at least a 2 x 2 map", self.title));
        }
        let (main, bar) = root.split_horizontally(SIZE.0 - 110);
        let mut freqs: Vec<(usize, f64)> = self.frequency_hz.iter().copied().enumerate().collect();
        freqs.sort_by(|a, b| a.1.total_cmp(&b.1));
        let (f_lo, f_hi) = (freqs[0].1, freqs[nf - 1].1);
        // Row edges: geometric midpoints between sorted centres.
        let mut edges = Vec::with_capacity(nf + 1);
        edges.push(f_lo * (f_lo / freqs[1].1).sqrt());
        for w in freqs.windows(2) {
            edges.push((w[0].1 * w[1].1).sqrt());
        }
        edges.push(f_hi * (f_hi / freqs[nf - 2].1).sqrt());
        let dt = self.time_s[1] - self.time_s[0];
        let (t0, t1) = (self.time_s[0] - dt / 2.0, self.time_s[nt - 1] + dt / 2.0);
        let vmax = self
            .values
            .iter()
            .flatten()
            .copied()
            .filter(|v| v.is_finite())
            .fold(0.0_f64, f64::max)
            .max(f64::MIN_POSITIVE);
        let mut chart = ChartBuilder::on(&main)
            .caption(&self.title, ("sans-serif", 26))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(t0..t1, (edges[0]..edges[nf]).log_scale())
            .map_err(err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("time (s)")
            .y_desc("frequency (Hz)")
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 18))
            .draw()
            .map_err(err)?;
        // At most ~500 columns so the SVG stays small: each drawn column shows
        // the largest value of the samples it covers.
        let stride = nt.div_ceil(500).max(1);
        let mut cells = Vec::new();
        for (k, &(row, _)) in freqs.iter().enumerate() {
            let (fa, fb) = (edges[k], edges[k + 1]);
            let line = &self.values[row];
            let mut c = 0;
            while c < nt {
                let end = (c + stride).min(nt);
                let v = line[c..end].iter().copied().fold(0.0_f64, f64::max);
                let ta = self.time_s[c] - dt / 2.0;
                let tb = self.time_s[end - 1] + dt / 2.0;
                cells.push(Rectangle::new(
                    [(ta, fa), (tb, fb)],
                    viridis(v / vmax).filled(),
                ));
                c = end;
            }
        }
        chart.draw_series(cells).map_err(err)?;
        if self.coi_hz.len() == nt {
            let pts: Vec<(f64, f64)> = self
                .time_s
                .iter()
                .zip(&self.coi_hz)
                .map(|(&t, &f)| (t, f.clamp(edges[0], edges[nf])))
                .collect();
            chart
                .draw_series(LineSeries::new(pts, WHITE.stroke_width(2)))
                .map_err(err)?
                .label("cone of influence")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2))
                });
        }
        if let Some((f, label)) = &self.mark_hz {
            let style = WHITE.mix(0.9).stroke_width(2);
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(t0, *f), (t1, *f)],
                    10,
                    6,
                    style,
                ))
                .map_err(err)?
                .label(label)
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 16))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
        // Colour bar.
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(60)
            .margin_bottom(65)
            .margin_right(10)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..1.0, 0.0..vmax)
            .map_err(err)?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(&self.value_label)
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 14))
            .draw()
            .map_err(err)?;
        let n = 100;
        cb.draw_series((0..n).map(|i| {
            let a = vmax * i as f64 / n as f64;
            let b = vmax * (i + 1) as f64 / n as f64;
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                viridis((i as f64 + 0.5) / n as f64).filled(),
            )
        }))
        .map_err(err)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_png_and_svg_with_text() {
        let dir = std::env::temp_dir().join(format!("krossa-plot-{}", std::process::id()));
        let mut out = OutDir::new(&dir).unwrap();
        let x: Vec<f64> = (0..100).map(|i| i as f64 * 0.1).collect();
        let y: Vec<f64> = x.iter().map(|v| v.sin()).collect();
        let plot = LinePlot {
            title: "sine".into(),
            x_label: "time (s)".into(),
            y_label: "value".into(),
            series: vec![Series {
                name: "sin".into(),
                x: &x,
                y: &y,
            }],
            vlines: vec![(4.83, "4.83 Hz".into())],
            ..Default::default()
        };
        render(&mut out, "sine", &plot).unwrap();
        let values = vec![y.clone(), y.iter().map(|v| v.abs()).collect()];
        let map = HeatMap {
            title: "map".into(),
            time_s: &x,
            frequency_hz: &[1.0, 2.0],
            values: &values,
            coi_hz: vec![1.5; 100],
            mark_hz: Some((1.5, "mark".into())),
            value_label: "|W|".into(),
        };
        render(&mut out, "map", &map).unwrap();
        out.commit().unwrap();
        let png = std::fs::read(dir.join("sine.png")).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let svg = std::fs::read_to_string(dir.join("sine.svg")).unwrap();
        assert!(svg.contains("time (s)"));
        assert!(dir.join("map.png").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

/// Filled polygons on equal-scale axes (a picture of a section: e.g. the elements of a
/// Brazilian disc coloured by fragment), drawn in the order given (painter's order).
#[derive(Debug, Clone)]
pub struct PolygonMap {
    /// Caption.
    pub title: String,
    /// X axis label (with unit).
    pub x_label: String,
    /// Y axis label (with unit).
    pub y_label: String,
    /// `(outline, fill)` per polygon, drawn in order.
    pub polygons: Vec<(Vec<(f64, f64)>, RGBColor)>,
    /// Legend entries `(colour, text)`.
    pub legend: Vec<(RGBColor, String)>,
    /// The view `[x0, x1, y0, y1]` (widened to equal scale); `None`: all polygons.
    pub window: Option<[f64; 4]>,
}

impl Plot for PolygonMap {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let (mut x0, mut x1, mut y0, mut y1) = match self.window {
            Some([a, b, c, d]) => (a, b, c, d),
            None => {
                let (x0, x1) = bounds(
                    self.polygons.iter().flat_map(|p| p.0.iter().map(|q| q.0)),
                    false,
                );
                let (y0, y1) = bounds(
                    self.polygons.iter().flat_map(|p| p.0.iter().map(|q| q.1)),
                    false,
                );
                (x0, x1, y0, y1)
            }
        };
        // Equal scale: widen the narrower range to the plot area's aspect (about 1.9:1
        // after the labels and the legend).
        let aspect = 1.75;
        let (w, h) = (x1 - x0, y1 - y0);
        if w < aspect * h {
            let pad = 0.5 * (aspect * h - w);
            x0 -= pad;
            x1 += pad;
        } else {
            let pad = 0.5 * (w / aspect - h);
            y0 -= pad;
            y1 += pad;
        }
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 26))
            .margin(20)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| anyhow!("{e}"))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .label_style(("sans-serif", 18))
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        for (outline, colour) in &self.polygons {
            chart
                .draw_series(std::iter::once(Polygon::new(
                    outline.clone(),
                    colour.filled(),
                )))
                .map_err(|e| anyhow!("{e}"))?;
            let mut closed = outline.clone();
            if let Some(&first) = outline.first() {
                closed.push(first);
            }
            chart
                .draw_series(std::iter::once(PathElement::new(
                    closed,
                    WHITE.mix(0.6).stroke_width(1),
                )))
                .map_err(|e| anyhow!("{e}"))?;
        }
        for (colour, text) in &self.legend {
            let c = *colour;
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                .map_err(|e| anyhow!("{e}"))?
                .label(text.as_str())
                .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 16, y + 6)], c.filled()));
        }
        if !self.legend.is_empty() {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 18))
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(|e| anyhow!("{e}"))?;
        }
        Ok(())
    }
}
