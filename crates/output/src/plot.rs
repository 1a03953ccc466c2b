//! SVG figures for experiment output: log-log amplitude spectral densities,
//! linear time series and log-log heat maps ([`heatmap_plot`], the maps of
//! `dfacs regime`).
//!
//! Every figure is 900 x 560 px, one Okabe-Ito colour per trace (colour-blind
//! safe, cycling after seven), a grid and a legend. Text is emitted as SVG
//! `<text>` elements (plotters' SVG backend without its `ttf` feature, so no
//! system font libraries); the viewer picks the `sans-serif` face. Output is
//! written to `<path>.partial` and renamed, so a half-written figure never
//! carries the final name, and the same input always gives the same bytes.
//!
//! ```
//! use dfacs_output::plot::{asd_plot, Trace};
//!
//! # fn main() -> anyhow::Result<()> {
//! let f_hz: Vec<f64> = (1..=1000).map(|i| 1e-4 * i as f64).collect();
//! let asd: Vec<f64> = f_hz.iter().map(|f| 1e-15 / f).collect();
//! let trace = Trace { label: "x1_ifo", x: &f_hz, y: &asd };
//! let path = std::env::temp_dir().join(format!("dfacs-doc-x1-{}.svg", std::process::id()));
//! asd_plot(&path, "TM1 along x", "ASD (m/sqrt(Hz))", &[trace])?;
//! assert!(std::fs::read_to_string(&path)?.contains("<svg"));
//! # std::fs::remove_file(&path).ok();
//! # Ok(())
//! # }
//! ```

use std::fs;
use std::ops::Range;
use std::path::Path;

use crate::error::{Context, OutputError, Result};
use plotters::coord::combinators::WithKeyPoints;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

/// One line on a plot.
#[derive(Clone, Copy, Debug)]
pub struct Trace<'a> {
    /// Legend text; the paper's channel names (`x1_ifo`, `theta2_grs`) read best.
    pub label: &'a str,
    /// Abscissae: frequency in Hz for ASDs, time in s for time series.
    pub x: &'a [f64],
    /// Ordinates, same length as `x`.
    pub y: &'a [f64],
}

/// Figure size in pixels.
const SIZE_PX: (u32, u32) = (900, 560);
/// Font family of every text element; left to the SVG viewer.
const FONT: &str = "sans-serif";
/// Okabe-Ito palette, yellow last because it is faint on white.
const PALETTE: [RGBColor; 7] = [
    RGBColor(0x00, 0x72, 0xB2), // blue
    RGBColor(0xD5, 0x5E, 0x00), // vermillion
    RGBColor(0x00, 0x9E, 0x73), // bluish green
    RGBColor(0xCC, 0x79, 0xA7), // reddish purple
    RGBColor(0xE6, 0x9F, 0x00), // orange
    RGBColor(0x56, 0xB4, 0xE9), // sky blue
    RGBColor(0xF0, 0xE4, 0x42), // yellow
];
/// Colour of the dashed requirement curve.
const REFERENCE_COLOUR: RGBColor = RGBColor(0x00, 0x00, 0x00);
/// Legend text size and its distance from the plot-area edges.
const LEGEND_FONT_PX: i32 = 15;
const LEGEND_MARGIN_PX: i32 = 12;
/// At most this many labelled decades on a log axis.
const MAX_DECADE_LABELS_X: i32 = 12;
const MAX_DECADE_LABELS_Y: i32 = 9;
/// Roughly this many labelled ticks on a linear axis.
const LINEAR_TICKS_X: f64 = 10.0;
const LINEAR_TICKS_Y: f64 = 8.0;

/// Log-log amplitude spectral density plot, like the paper's figures: one
/// line per trace, legend, grid, axis labels with units (`y_label` should
/// carry them, e.g. `ASD (m/s^2/sqrt(Hz))`).
pub fn asd_plot(path: &Path, title: &str, y_label: &str, traces: &[Trace]) -> Result<()> {
    asd_plot_with_reference(path, title, y_label, traces, None)
}

/// [`asd_plot`] plus an optional requirement curve drawn dashed in black
/// (a flat requirement is a trace with two points).
///
/// Points with a non-positive or non-finite coordinate cannot sit on log
/// axes and are skipped (as are magnitudes beyond 1e+-300); a trace left with no point is left out, legend
/// included. It is an error if no trace has a point.
pub fn asd_plot_with_reference(
    path: &Path,
    title: &str,
    y_label: &str,
    traces: &[Trace],
    reference: Option<Trace>,
) -> Result<()> {
    // Beyond 1e+-300 a decade boundary is no longer a normal f64.
    let on_log_axis = |v: f64| (1e-300..=1e300).contains(&v);
    let series = plottable(path, traces, reference, |x, y| {
        on_log_axis(x) && on_log_axis(y)
    })?;
    let (x_span, y_span) = series.spans();
    let x_axis = log_axis(x_span, MAX_DECADE_LABELS_X, 0.0);
    // A flat line on a whole decade would hide in the frame: keep it clear.
    let y_axis = log_axis(y_span, MAX_DECADE_LABELS_Y, 0.05);
    let axes = Axes {
        x_label: "Frequency (Hz)",
        y_label,
        x_ticks: decade_label,
        y_ticks: decade_label,
    };
    write_svg(path, |root| {
        draw(root, title, &axes, x_axis, y_axis, &series)
    })
}

/// Linear time-series plot (x in s). Non-finite points are skipped.
pub fn time_plot(path: &Path, title: &str, y_label: &str, traces: &[Trace]) -> Result<()> {
    let series = plottable(path, traces, None, |x, y| x.is_finite() && y.is_finite())?;
    let (x_span, y_span) = series.spans();
    let (x_range, x_step) = linear_axis(x_span, 0.0, LINEAR_TICKS_X);
    let (y_range, y_step) = linear_axis(y_span, 0.05, LINEAR_TICKS_Y);
    let x_axis = linear_coord(x_range, x_step);
    let y_axis = linear_coord(y_range, y_step);
    let x_ticks = move |v: &f64| linear_label(*v, x_step);
    let y_ticks = move |v: &f64| linear_label(*v, y_step);
    let axes = Axes {
        x_label: "Time (s)",
        y_label,
        x_ticks,
        y_ticks,
    };
    write_svg(path, |root| {
        draw(root, title, &axes, x_axis, y_axis, &series)
    })
}

/// The plottable points of each trace, in input order.
struct Series<'a> {
    lines: Vec<(&'a str, Vec<(f64, f64)>)>,
    reference: Option<(&'a str, Vec<(f64, f64)>)>,
}

impl Series<'_> {
    /// Smallest and largest x and y over all points (there is at least one).
    fn spans(&self) -> ((f64, f64), (f64, f64)) {
        let all = self
            .lines
            .iter()
            .chain(&self.reference)
            .flat_map(|(_, p)| p);
        let mut x = (f64::INFINITY, f64::NEG_INFINITY);
        let mut y = (f64::INFINITY, f64::NEG_INFINITY);
        for &(px, py) in all {
            x = (x.0.min(px), x.1.max(px));
            y = (y.0.min(py), y.1.max(py));
        }
        (x, y)
    }
}

/// Keeps the points `keep` accepts; drops traces left empty.
fn plottable<'a>(
    path: &Path,
    traces: &[Trace<'a>],
    reference: Option<Trace<'a>>,
    keep: impl Fn(f64, f64) -> bool,
) -> Result<Series<'a>> {
    let points = |t: &Trace<'a>| -> Result<(&'a str, Vec<(f64, f64)>)> {
        if t.x.len() != t.y.len() {
            return Err(OutputError::plot(format!(
                "plot {}: trace {:?} has {} x values but {} y values",
                path.display(),
                t.label,
                t.x.len(),
                t.y.len()
            )));
        }
        let p = t.x.iter().zip(t.y).map(|(&x, &y)| (x, y));
        Ok((t.label, p.filter(|&(x, y)| keep(x, y)).collect()))
    };
    let mut lines = Vec::with_capacity(traces.len());
    for t in traces {
        let line = points(t)?;
        if !line.1.is_empty() {
            lines.push(line);
        }
    }
    if lines.is_empty() {
        return Err(OutputError::plot(format!(
            "plot {}: no plottable point in {} trace(s)",
            path.display(),
            traces.len()
        )));
    }
    let reference = match reference {
        Some(t) => Some(points(&t)?).filter(|r| !r.1.is_empty()),
        None => None,
    };
    Ok(Series { lines, reference })
}

/// Axis titles and tick formatters.
struct Axes<'a, FX, FY> {
    x_label: &'a str,
    y_label: &'a str,
    x_ticks: FX,
    y_ticks: FY,
}

/// Draws title, grid, axes, lines and legend onto `root`.
fn draw<X, Y, FX, FY>(
    root: &DrawingArea<SVGBackend, Shift>,
    title: &str,
    axes: &Axes<FX, FY>,
    x_axis: X,
    y_axis: Y,
    series: &Series,
) -> Result<()>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
    FX: Fn(&f64) -> String,
    FY: Fn(&f64) -> String,
{
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(root)
        .caption(title, (FONT, 24))
        .margin(16)
        .margin_right(28)
        .x_label_area_size(52)
        .y_label_area_size(84)
        .build_cartesian_2d(x_axis, y_axis)?;
    chart
        .configure_mesh()
        .x_desc(axes.x_label)
        .y_desc(axes.y_label)
        .x_label_formatter(&axes.x_ticks)
        .y_label_formatter(&axes.y_ticks)
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17))
        .bold_line_style(BLACK.mix(0.25))
        .light_line_style(BLACK.mix(0.08))
        .draw()?;
    for (i, (label, points)) in series.lines.iter().enumerate() {
        let colour = PALETTE[i % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(
                points.iter().copied(),
                colour.stroke_width(2),
            ))?
            .label(*label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 1), (x + 22, y + 1)], colour.filled()));
    }
    if let Some((label, points)) = &series.reference {
        let style = REFERENCE_COLOUR.stroke_width(2);
        chart
            .draw_series(DashedLineSeries::new(points.iter().copied(), 9, 5, style))?
            .label(*label)
            .legend(|(x, y)| {
                let dash =
                    |x0: i32| Rectangle::new([(x0, -1), (x0 + 6, 1)], REFERENCE_COLOUR.filled());
                EmptyElement::at((x, y)) + dash(0) + dash(8) + dash(16)
            });
    }
    let position = legend_position(
        chart.plotting_area().get_pixel_range(),
        |p| chart.backend_coord(p),
        series,
    );
    chart
        .configure_series_labels()
        .position(position)
        .margin(LEGEND_MARGIN_PX)
        .label_font((FONT, LEGEND_FONT_PX))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .draw()?;
    root.present()?;
    Ok(())
}

/// The plot-area corner whose legend box covers the fewest line pixels
/// (upper right on a tie). The box size is estimated the way plotters'
/// naive font metrics do, plus slack.
fn legend_position(
    (px, py): (Range<i32>, Range<i32>),
    to_pixel: impl Fn(&(f64, f64)) -> (i32, i32),
    series: &Series,
) -> SeriesLabelPosition {
    let entries: Vec<&(&str, Vec<(f64, f64)>)> =
        series.lines.iter().chain(&series.reference).collect();
    let longest = entries.iter().map(|(l, _)| l.len()).max().unwrap_or(0) as i32;
    let w = 2 * LEGEND_MARGIN_PX + 48 + (longest * LEGEND_FONT_PX * 7 + 14) / 15;
    let h = 2 * LEGEND_MARGIN_PX + 12 + 20 * entries.len() as i32;
    let boxes = [
        (SeriesLabelPosition::UpperRight, px.end - w, py.start),
        (SeriesLabelPosition::UpperLeft, px.start, py.start),
        (SeriesLabelPosition::LowerLeft, px.start, py.end - h),
        (SeriesLabelPosition::LowerRight, px.end - w, py.end - h),
    ];
    let mut covered = [0usize; 4];
    for (_, points) in &entries {
        let pixels: Vec<(i32, i32)> = points.iter().map(&to_pixel).collect();
        // Walk each segment in steps of at most 4 px so sparse lines count.
        let mut visit = |(x, y): (i32, i32)| {
            for (n, &(_, bx, by)) in covered.iter_mut().zip(&boxes) {
                if (bx..bx + w).contains(&x) && (by..by + h).contains(&y) {
                    *n += 1;
                }
            }
        };
        if let [only] = pixels[..] {
            visit(only);
        }
        for pair in pixels.windows(2) {
            let ((x0, y0), (x1, y1)) = (pair[0], pair[1]);
            let steps = ((x1 - x0).abs().max((y1 - y0).abs()) / 4).max(1);
            for i in 0..steps {
                visit((x0 + (x1 - x0) * i / steps, y0 + (y1 - y0) * i / steps));
            }
        }
    }
    let best = (0..boxes.len()).min_by_key(|&i| covered[i]).unwrap_or(0);
    boxes[best].0.clone()
}

/// Renders into memory, writes `<path>.partial`, renames it to `path`.
fn write_svg(
    path: &Path,
    render: impl FnOnce(&DrawingArea<SVGBackend, Shift>) -> Result<()>,
) -> Result<()> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE_PX).into_drawing_area();
        render(&root).or_plot(|| format!("plot {}: drawing failed", path.display()))?;
    }
    crate::files::record_output(path)?;
    let partial = crate::files::partial_path(path);
    let written = fs::write(&partial, svg.as_bytes())
        .or_plot(|| {
            format!(
                "plot {}: cannot write {}",
                path.display(),
                partial.display()
            )
        })
        .and_then(|()| {
            fs::rename(&partial, path).or_plot(|| {
                format!(
                    "plot {}: cannot rename {} to it",
                    path.display(),
                    partial.display()
                )
            })
        });
    if written.is_err() {
        // Best effort: a stale partial file is harmless but untidy.
        let _ = fs::remove_file(&partial);
    }
    written
}

/// Whole decades covering `(lo, hi)` (both positive) with at least
/// `clearance_dec` decades to spare at each end, labelled every
/// `step` decades so at most `max_labels` labels show; the other decades,
/// or 2..9 times each decade when all are labelled, get light grid lines.
fn log_axis(
    (lo, hi): (f64, f64),
    max_labels: i32,
    clearance_dec: f64,
) -> WithKeyPoints<LogCoord<f64>> {
    let lo_dec = (lo.log10() - clearance_dec).floor() as i32;
    let mut hi_dec = (hi.log10() + clearance_dec).ceil() as i32;
    if hi_dec <= lo_dec {
        hi_dec = lo_dec + 1;
    }
    let span = hi_dec - lo_dec;
    let step = (span + max_labels - 1) / max_labels;
    let decades = lo_dec..=hi_dec;
    let bold: Vec<f64> = decades
        .clone()
        .filter(|k| k.rem_euclid(step) == 0)
        .map(|k| 10f64.powi(k))
        .collect();
    let light: Vec<f64> = if step == 1 {
        decades
            .take(span as usize)
            .flat_map(|k| (2..=9).map(move |m| f64::from(m) * 10f64.powi(k)))
            .collect()
    } else {
        decades
            .filter(|k| k.rem_euclid(step) != 0)
            .map(|k| 10f64.powi(k))
            .collect()
    };
    (10f64.powi(lo_dec)..10f64.powi(hi_dec))
        .log_scale()
        .with_key_points(bold)
        .with_light_points(light)
}

/// `1e-12` style label for a decade tick.
fn decade_label(v: &f64) -> String {
    format!("1e{}", v.log10().round() as i32)
}

/// Range covering `(lo, hi)` with `pad` of its width added each side, and
/// a 1-2-5 tick step giving about `ticks` ticks.
fn linear_axis((lo, hi): (f64, f64), pad: f64, ticks: f64) -> (Range<f64>, f64) {
    let (lo, hi) = if hi > lo {
        let w = hi - lo;
        (lo - pad * w, hi + pad * w)
    } else {
        // One distinct value: a unit-wide (or 10%-wide) window around it.
        let half = if lo == 0.0 { 0.5 } else { 0.05 * lo.abs() };
        (lo - half, hi + half)
    };
    let raw = (hi - lo) / ticks;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * mag)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * mag);
    (lo..hi, step)
}

/// Linear coordinate with ticks at the multiples of a step. Plotters'
/// `WithKeyPoints<RangedCoordf64>` does the same but cannot take a label
/// formatter, hence this small wrapper.
struct LinearTicks {
    inner: RangedCoordf64,
    bold: Vec<f64>,
    light: Vec<f64>,
}

impl Ranged for LinearTicks {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(value, limit)
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.light.clone()
        } else {
            self.bold.clone()
        }
    }

    fn range(&self) -> Range<f64> {
        self.inner.range()
    }
}

/// Linear coordinate over `range` with ticks at the multiples of `step`
/// and light grid lines half way between.
fn linear_coord(range: Range<f64>, step: f64) -> LinearTicks {
    let first = (range.start / step).ceil() as i64;
    let last = (range.end / step).floor() as i64;
    let bold = (first..=last).map(|k| k as f64 * step).collect();
    let light = (first - 1..=last)
        .map(|k| (k as f64 + 0.5) * step)
        .filter(|v| range.contains(v))
        .collect();
    LinearTicks {
        inner: range.into(),
        bold,
        light,
    }
}

/// Tick label with as many digits as `step` needs: fixed-point for
/// moderate magnitudes, scientific (`2.5e-9`) otherwise.
fn linear_label(v: f64, step: f64) -> String {
    if v.abs() < 1e-9 * step {
        return "0".to_owned();
    }
    // The 1-2-5 steps have one significant digit (2.5 does not occur).
    let step_exp = step.log10().floor() as i32;
    let v_exp = v.abs().log10().floor() as i32;
    if (-3..5).contains(&v_exp) && step_exp >= -6 {
        let decimals = (-step_exp).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        let digits = (v_exp - step_exp).max(0) as usize;
        format!("{v:.digits$e}")
    }
}

/// A histogram of `values` (sorted ascending; 20 bins over their range) as
/// SVG; nothing if `values` is empty.
pub fn histogram(path: &Path, title: &str, x_label: &str, values: &[f64]) -> Result<()> {
    if values.is_empty() {
        return Ok(());
    }
    let (lo, hi) = (values[0], values[values.len() - 1]);
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        let pad = if lo == 0.0 { 1.0 } else { lo.abs() * 1e-3 };
        (lo - pad, hi + pad)
    };
    let bins = 20usize;
    let width = (hi - lo) / bins as f64;
    let mut counts = vec![0u32; bins];
    for v in values {
        let k = (((v - lo) / width) as usize).min(bins - 1);
        counts[k] += 1;
    }
    // Whole realisations on the count axis, at least one tick above zero.
    let top = (*counts.iter().max().unwrap_or(&1) as f64 * 1.1)
        .ceil()
        .max(2.0) as u32;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 560)).into_drawing_area();
        root.fill(&WHITE)
            .map_err(|e| OutputError::plot(format!("{e}")))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(lo..hi, 0u32..top)
            .map_err(|e| OutputError::plot(format!("{e}")))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc("Realisations")
            .x_labels(6)
            .y_labels(top.min(10) as usize)
            .x_label_formatter(&|v| format!("{v:.3e}"))
            .y_label_formatter(&|c| format!("{c}"))
            .draw()
            .map_err(|e| OutputError::plot(format!("{e}")))?;
        let colour = RGBColor(0x00, 0x72, 0xB2);
        chart
            .draw_series(counts.iter().enumerate().map(|(k, &c)| {
                let x0 = lo + k as f64 * width;
                Rectangle::new([(x0, 0), (x0 + width, c)], colour.filled())
            }))
            .map_err(|e| OutputError::plot(format!("{e}")))?;
        root.present()
            .map_err(|e| OutputError::plot(format!("{e}")))?;
    }
    crate::files::write_whole(path, svg.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh directory under the system temp dir, unique per test.
    fn temp_dir(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("dfacs-plot-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn log_freqs_hz() -> Vec<f64> {
        (0..=400)
            .map(|i| 1e-5 * 10f64.powf(i as f64 / 100.0))
            .collect()
    }

    fn colour_hex(c: RGBColor) -> String {
        format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
    }

    fn polylines_with(svg: &str, c: RGBColor) -> usize {
        let stroke = format!("stroke=\"{}\"", colour_hex(c));
        svg.split("<polyline")
            .skip(1)
            .filter(|p| p[..p.find("/>").unwrap()].contains(&stroke))
            .count()
    }

    /// The trimmed contents of every `<text>` element, in document order.
    fn texts(svg: &str) -> Vec<&str> {
        svg.split("<text")
            .skip(1)
            .map(|t| t[t.find('>').unwrap() + 1..t.find("</text>").unwrap()].trim())
            .collect()
    }

    /// Crude well-formedness: one root, every opened tag closed in order.
    fn assert_xmlish(svg: &str) {
        assert!(svg.trim_start().starts_with("<svg"), "{}", &svg[..40]);
        assert!(svg.trim_end().ends_with("</svg>"));
        let mut stack = Vec::new();
        for part in svg.split('<').skip(1) {
            let tag = &part[..part.find('>').expect("unterminated tag")];
            if let Some(name) = tag.strip_prefix('/') {
                assert_eq!(stack.pop(), Some(name.trim()), "mismatched </{name}>");
            } else if !tag.ends_with('/') && !tag.starts_with('?') && !tag.starts_with('!') {
                stack.push(tag.split_whitespace().next().unwrap());
            }
        }
        assert!(stack.is_empty(), "unclosed tags {stack:?}");
    }

    #[test]
    fn plot_asd_has_text_lines_and_is_deterministic() {
        let dir = temp_dir("asd");
        let f_hz = log_freqs_hz();
        let pink: Vec<f64> = f_hz.iter().map(|f| 1e-15 / f).collect();
        let white = vec![3e-14; f_hz.len()];
        let traces = [
            Trace {
                label: "x1_ifo",
                x: &f_hz,
                y: &pink,
            },
            Trace {
                label: "theta2_grs",
                x: &f_hz,
                y: &white,
            },
        ];
        let req = Trace {
            label: "requirement",
            x: &[1e-5, 0.1],
            y: &[1e-13, 1e-13],
        };
        let path = dir.join("asd.svg");
        let title = "TM1 displacement";
        let y_label = "ASD (m/sqrt(Hz))";
        asd_plot_with_reference(&path, title, y_label, &traces, Some(req)).unwrap();
        let svg = fs::read_to_string(&path).unwrap();
        assert!(!dir.join("asd.svg.partial").exists());
        assert_xmlish(&svg);
        assert!(svg.contains("width=\"900\"") && svg.contains("height=\"560\""));
        for text in [
            title,
            y_label,
            "Frequency (Hz)",
            "x1_ifo",
            "theta2_grs",
            "requirement",
        ] {
            assert!(texts(&svg).contains(&text), "missing {text}");
        }
        for tick in ["1e-5", "1e-1", "1e-13"] {
            assert!(texts(&svg).contains(&tick), "missing tick {tick}");
        }
        assert_eq!(polylines_with(&svg, PALETTE[0]), 1);
        assert_eq!(polylines_with(&svg, PALETTE[1]), 1);
        assert!(
            polylines_with(&svg, REFERENCE_COLOUR) > 1,
            "reference should be dashed"
        );

        asd_plot_with_reference(&path, title, y_label, &traces, Some(req)).unwrap();
        assert_eq!(fs::read_to_string(&path).unwrap(), svg, "not deterministic");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn plot_asd_wide_range_decade_ticks() {
        let dir = temp_dir("wide");
        let f_hz = log_freqs_hz();
        let steep: Vec<f64> = f_hz.iter().map(|f| 1e-26 * f.powi(-1)).collect();
        let flat = vec![1e-6; f_hz.len()];
        let traces = [
            Trace {
                label: "a",
                x: &f_hz,
                y: &steep,
            },
            Trace {
                label: "b",
                x: &f_hz,
                y: &flat,
            },
        ];
        let path = dir.join("wide.svg");
        asd_plot(&path, "wide", "ASD", &traces).unwrap();
        let svg = fs::read_to_string(&path).unwrap();
        let ticks: Vec<&str> = texts(&svg)
            .into_iter()
            .filter(|s| s.starts_with("1e"))
            .collect();
        assert!(
            ticks.iter().all(|t| t[2..].parse::<i32>().is_ok()),
            "{ticks:?}"
        );
        // 1e-27..1e-6 is 21 decades: labelled every 3rd, at most 9 on y.
        let y_ticks = ticks
            .iter()
            .filter(|t| t[2..].parse::<i32>().unwrap() < -5)
            .count();
        assert!((5..=9).contains(&y_ticks), "{ticks:?}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn plot_asd_skips_unplottable_points_and_traces() {
        let dir = temp_dir("skip");
        let f_hz = [0.0, 1e-3, 1e-2, f64::NAN, 1.0];
        let asd = [1e-12, 0.0, 2e-12, 3e-12, f64::INFINITY];
        let none = [f64::NAN, 0.0, -1.0, 0.0, 0.0];
        let traces = [
            Trace {
                label: "partly",
                x: &f_hz,
                y: &asd,
            },
            Trace {
                label: "nothing_plottable",
                x: &f_hz,
                y: &none,
            },
        ];
        let path = dir.join("skip.svg");
        asd_plot(&path, "skip", "ASD", &traces).unwrap();
        let svg = fs::read_to_string(&path).unwrap();
        assert!(texts(&svg).contains(&"partly"));
        assert!(!svg.contains("nothing_plottable"));
        assert_eq!(polylines_with(&svg, PALETTE[0]), 1);

        let err = asd_plot(&path, "t", "y", &traces[1..]).unwrap_err();
        assert!(
            crate::error::full_message(&err).contains("skip.svg"),
            "{}",
            crate::error::full_message(&err)
        );
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn plot_time_series() {
        let dir = temp_dir("time");
        let t_s: Vec<f64> = (0..2000).map(|i| 0.1 * i as f64).collect();
        let x_m: Vec<f64> = t_s.iter().map(|t| 2e-9 * (0.05 * t).sin()).collect();
        let path = dir.join("time.svg");
        let traces = [Trace {
            label: "x1_ifo",
            x: &t_s,
            y: &x_m,
        }];
        time_plot(&path, "Sine", "x (m)", &traces).unwrap();
        let svg = fs::read_to_string(&path).unwrap();
        assert_xmlish(&svg);
        for text in ["Sine", "x (m)", "Time (s)", "x1_ifo", "2e-9", "0"] {
            assert!(texts(&svg).contains(&text), "missing {text}");
        }
        assert_eq!(polylines_with(&svg, PALETTE[0]), 1);
        time_plot(&path, "Sine", "x (m)", &traces).unwrap();
        assert_eq!(fs::read_to_string(&path).unwrap(), svg, "not deterministic");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn plot_errors_name_the_path() {
        let dir = temp_dir("err");
        let path = dir.join("empty.svg");
        for traces in [
            &[][..],
            &[Trace {
                label: "e",
                x: &[],
                y: &[],
            }][..],
        ] {
            let err = asd_plot(&path, "t", "y", traces).unwrap_err();
            assert!(
                crate::error::full_message(&err).contains("empty.svg"),
                "{}",
                crate::error::full_message(&err)
            );
            let err = time_plot(&path, "t", "y", traces).unwrap_err();
            assert!(
                crate::error::full_message(&err).contains("empty.svg"),
                "{}",
                crate::error::full_message(&err)
            );
        }
        let unwritable = dir.join("no_such_dir").join("x.svg");
        let traces = [Trace {
            label: "a",
            x: &[1.0, 2.0],
            y: &[1.0, 2.0],
        }];
        let err = asd_plot(&unwritable, "t", "y", &traces).unwrap_err();
        assert!(
            crate::error::full_message(&err).contains("no_such_dir/x.svg"),
            "{}",
            crate::error::full_message(&err)
        );
        let mismatched = [Trace {
            label: "a",
            x: &[1.0, 2.0],
            y: &[1.0],
        }];
        assert!(time_plot(&path, "t", "y", &mismatched).is_err());
        assert!(!path.exists());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn plot_tick_labels() {
        assert_eq!(decade_label(&1e-12), "1e-12");
        assert_eq!(decade_label(&1.0), "1e0");
        assert_eq!(linear_label(150.0, 50.0), "150");
        assert_eq!(linear_label(0.25, 0.05), "0.25");
        assert_eq!(linear_label(-2e-9, 1e-9), "-2e-9");
        assert_eq!(linear_label(1.5e-9, 5e-10), "1.5e-9");
        assert_eq!(linear_label(1e-25, 1.0), "0");
    }
}

/// A map of one quantity over a log-log grid (`dfacs regime`).
#[derive(Clone, Copy, Debug)]
pub struct Heatmap<'a> {
    /// Figure title.
    pub title: &'a str,
    /// Axis labels with units.
    pub x_label: &'a str,
    /// Axis labels with units.
    pub y_label: &'a str,
    /// Grid abscissae, increasing, positive (cell centres).
    pub x: &'a [f64],
    /// Grid ordinates, increasing, positive (cell centres).
    pub y: &'a [f64],
    /// `values[i][j]` at `(x[i], y[j])`; a non-finite value is a grey cell.
    pub values: &'a [Vec<f64>],
    /// What the colour shows, with its unit.
    pub value_label: &'a str,
    /// The value range of the colour scale (dark at the low end, yellow at
    /// the high end; values outside take the end colours).
    pub range: (f64, f64),
    /// Lines drawn over the map (contours), with their legend labels.
    pub lines: &'a [Trace<'a>],
    /// Labelled points drawn over the map.
    pub marks: &'a [(&'a str, f64, f64)],
}

/// Colour of `t` in 0..1: a dark-blue to yellow ramp (viridis-like stops,
/// monotonic in lightness, readable in grey).
fn ramp(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 5] = [
        (0x44, 0x01, 0x54),
        (0x3B, 0x52, 0x8B),
        (0x21, 0x91, 0x8C),
        (0x5E, 0xC9, 0x62),
        (0xFD, 0xE7, 0x25),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = t * (STOPS.len() - 1) as f64;
    let k = (s.floor() as usize).min(STOPS.len() - 2);
    let f = s - k as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + (f64::from(b) - f64::from(a)) * f).round() as u8;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Cell edges of log-spaced centres: geometric midpoints, the outer edges
/// half a step out.
fn log_edges(centres: &[f64]) -> Vec<f64> {
    let n = centres.len();
    let mid = |a: f64, b: f64| (a * b).sqrt();
    let mut edges = Vec::with_capacity(n + 1);
    if n == 1 {
        return vec![centres[0] / 1.2, centres[0] * 1.2];
    }
    edges.push(centres[0] * (centres[0] / centres[1]).sqrt());
    for k in 0..n - 1 {
        edges.push(mid(centres[k], centres[k + 1]));
    }
    edges.push(centres[n - 1] * (centres[n - 1] / centres[n - 2]).sqrt());
    edges
}

/// A heat map on log-log axes with a colour bar, contour lines and marked
/// points (written like every figure: `.partial`, then renamed).
pub fn heatmap_plot(path: &Path, map: &Heatmap) -> Result<()> {
    let increasing = |v: &[f64]| {
        !v.is_empty()
            && v.iter().all(|x| x.is_finite() && *x > 0.0)
            && v.windows(2).all(|w| w[0] < w[1])
    };
    if !increasing(map.x) || !increasing(map.y) {
        return Err(OutputError::plot(format!(
            "plot {}: grid axes must be positive and increasing",
            path.display()
        )));
    }
    if map.values.len() != map.x.len() || map.values.iter().any(|c| c.len() != map.y.len()) {
        return Err(OutputError::plot(format!(
            "plot {}: values are not {} x {}",
            path.display(),
            map.x.len(),
            map.y.len()
        )));
    }
    let (lo, hi) = map.range;
    if !(lo.is_finite() && hi.is_finite() && hi > lo) {
        return Err(OutputError::plot(format!(
            "plot {}: colour range {lo}..{hi} is empty",
            path.display()
        )));
    }
    let (xe, ye) = (log_edges(map.x), log_edges(map.y));
    write_svg(path, |root| {
        root.fill(&WHITE)?;
        let (main, bar) = root.split_horizontally(SIZE_PX.0 - 110);
        let mut chart = ChartBuilder::on(&main)
            .caption(map.title, (FONT, 22))
            .margin(16)
            .x_label_area_size(52)
            .y_label_area_size(84)
            .build_cartesian_2d(
                (xe[0]..xe[xe.len() - 1]).log_scale(),
                (ye[0]..ye[ye.len() - 1]).log_scale(),
            )?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(map.x_label)
            .y_desc(map.y_label)
            .x_label_formatter(&|v| linear_label(*v, *v / 10.0))
            .y_label_formatter(&|v| linear_label(*v, *v / 10.0))
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 17))
            .draw()?;
        let grey = RGBColor(0xBB, 0xBB, 0xBB);
        chart.draw_series((0..map.x.len()).flat_map(|i| {
            let (xe, ye) = (&xe, &ye);
            (0..map.y.len()).map(move |j| {
                let v = map.values[i][j];
                let colour = if v.is_finite() {
                    ramp((v - lo) / (hi - lo))
                } else {
                    grey
                };
                Rectangle::new([(xe[i], ye[j]), (xe[i + 1], ye[j + 1])], colour.filled())
            })
        }))?;
        for (k, line) in map.lines.iter().enumerate() {
            let colour = [WHITE, RGBColor(0xD5, 0x5E, 0x00), BLACK][k % 3];
            // A non-finite point breaks the line: each finite run is drawn alone.
            let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
            for (&x, &y) in line.x.iter().zip(line.y) {
                if x.is_finite() && y.is_finite() {
                    runs.last_mut().expect("one run at least").push((x, y));
                } else if !runs.last().is_some_and(Vec::is_empty) {
                    runs.push(Vec::new());
                }
            }
            for (r, run) in runs.into_iter().enumerate() {
                let series = chart.draw_series(LineSeries::new(run, colour.stroke_width(3)))?;
                if r == 0 {
                    series.label(line.label).legend(move |(x, y)| {
                        Rectangle::new([(x, y - 2), (x + 22, y + 2)], colour.filled())
                    });
                }
            }
        }
        for &(label, x, y) in map.marks {
            chart.draw_series([EmptyElement::at((x, y))
                + Circle::new((0, 0), 6, BLACK.filled())
                + Circle::new((0, 0), 3, WHITE.filled())
                + Text::new(
                    label.to_string(),
                    (9, -18),
                    (FONT, 15).into_font().color(&WHITE),
                )])?;
        }
        if !map.lines.is_empty() {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerRight)
                .margin(LEGEND_MARGIN_PX)
                .label_font((FONT, LEGEND_FONT_PX))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.4))
                .draw()?;
        }
        // Colour bar: the scale from lo (bottom) to hi (top), its label.
        let (top, bottom, left, right) = (80, SIZE_PX.1 as i32 - 80, 20, 44);
        let steps = 100;
        for s in 0..steps {
            let y0 = bottom - (bottom - top) * s / steps;
            let y1 = bottom - (bottom - top) * (s + 1) / steps;
            let colour = ramp((f64::from(s) + 0.5) / f64::from(steps));
            bar.draw(&Rectangle::new([(left, y1), (right, y0)], colour.filled()))?;
        }
        let style = (FONT, 14).into_font();
        bar.draw(&Text::new(
            format!("{hi:.3}"),
            (left, top - 20),
            style.clone(),
        ))?;
        bar.draw(&Text::new(
            format!("{lo:.3}"),
            (left, bottom + 6),
            style.clone(),
        ))?;
        bar.draw(&Text::new(
            map.value_label.to_string(),
            (right + 14, top),
            style.transform(FontTransform::Rotate90),
        ))?;
        root.present()?;
        Ok(())
    })
}
