//! SVG figures for experiment output: log-log amplitude spectral densities
//! ([`asd_plot`]; [`asd_figure`] with the y axis fitted to the band a claim
//! is about, lines cut at the frame), linear time series, histograms with
//! their median and marks, and log-log heat maps ([`heatmap_plot`], the
//! maps of `dfacs regime`).
//!
//! Every figure is 900 x 560 px with a grid and a legend. Trace `i` of a
//! figure is drawn in [`line_style`]`(i)`: one of 12 colour-blind-safe
//! colours (Okabe-Ito, then Paul Tol's muted set) and one of 5 dash
//! patterns, both cycling, so no two of the first [`DISTINCT_STYLES`] (60)
//! traces look alike; solid traces are the widest and later ones dashed
//! and drawn over them, so two traces that coincide both stay visible (a
//! budget and its time-domain ASD, two schemes that agree). Every SVG ends
//! with a comment listing its legend entries and their styles
//! (`<!-- dfacs legend: ... -->`), which the tests read to check that no
//! two entries of any figure look alike. Text is emitted as SVG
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
/// Twelve colours told apart with the common colour-vision deficiencies:
/// Okabe-Ito without its faint yellow, then Paul Tol's muted indigo, wine,
/// olive, teal, sand and a mid grey. Black is the requirement curve's.
pub const PALETTE: [RGBColor; 12] = [
    RGBColor(0x00, 0x72, 0xB2), // blue
    RGBColor(0xD5, 0x5E, 0x00), // vermillion
    RGBColor(0x00, 0x9E, 0x73), // bluish green
    RGBColor(0xCC, 0x79, 0xA7), // reddish purple
    RGBColor(0xE6, 0x9F, 0x00), // orange
    RGBColor(0x56, 0xB4, 0xE9), // sky blue
    RGBColor(0x33, 0x22, 0x88), // indigo
    RGBColor(0x88, 0x22, 0x55), // wine
    RGBColor(0x99, 0x99, 0x33), // olive
    RGBColor(0x44, 0xAA, 0x99), // teal
    RGBColor(0xDD, 0xCC, 0x77), // sand
    RGBColor(0x77, 0x77, 0x77), // grey
];

/// A line's dash pattern.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Dash {
    /// Unbroken.
    Solid,
    /// 14 px dashes, 6 px gaps.
    Long,
    /// 7 px dashes, 5 px gaps.
    Medium,
    /// 3 px dashes, 4 px gaps.
    Short,
    /// 12 px dashes, 4 px gaps (denser than `Long`).
    Dense,
}

impl Dash {
    /// In the order traces take them.
    pub const ALL: [Dash; 5] = [
        Dash::Solid,
        Dash::Long,
        Dash::Medium,
        Dash::Short,
        Dash::Dense,
    ];

    /// Dash and gap lengths, px (`None`: solid).
    pub fn pattern_px(self) -> Option<(u32, u32)> {
        match self {
            Dash::Solid => None,
            Dash::Long => Some((14, 6)),
            Dash::Medium => Some((7, 5)),
            Dash::Short => Some((3, 4)),
            Dash::Dense => Some((12, 4)),
        }
    }

    fn name(self) -> &'static str {
        match self {
            Dash::Solid => "solid",
            Dash::Long => "long-dash",
            Dash::Medium => "dash",
            Dash::Short => "short-dash",
            Dash::Dense => "dense-dash",
        }
    }
}

/// How one trace is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LineStyle {
    /// Its colour.
    pub colour: RGBColor,
    /// Its dash pattern.
    pub dash: Dash,
    /// Stroke width, px: solid lines 3, dashed ones 2 (drawn over them).
    pub width_px: u32,
}

/// The style of contour `k` over a heat map: white, orange, black and sky
/// blue (each clear of the dark-to-yellow ramp somewhere), with the dash
/// patterns cycling, 3 px solid and 2 px dashed.
pub fn contour_style(k: usize) -> LineStyle {
    const COLOURS: [RGBColor; 4] = [
        RGBColor(0xFF, 0xFF, 0xFF),
        RGBColor(0xE6, 0x9F, 0x00),
        RGBColor(0x00, 0x00, 0x00),
        RGBColor(0x56, 0xB4, 0xE9),
    ];
    let dash = Dash::ALL[k % Dash::ALL.len()];
    LineStyle {
        colour: COLOURS[k % COLOURS.len()],
        dash,
        width_px: if dash == Dash::Solid { 3 } else { 2 },
    }
}

/// The number of traces one figure can hold with no two alike: 12
/// colours times 5 patterns, cycled together (12 and 5 are coprime).
pub const DISTINCT_STYLES: usize = PALETTE.len() * Dash::ALL.len();

/// The style of trace `i` of a figure: colour `i mod 12`, dash `i mod 5`.
pub fn line_style(i: usize) -> LineStyle {
    let dash = Dash::ALL[i % Dash::ALL.len()];
    LineStyle {
        colour: PALETTE[i % PALETTE.len()],
        dash,
        width_px: if dash == Dash::Solid { 3 } else { 2 },
    }
}

impl LineStyle {
    /// `#0072B2 solid 3px`, as the SVG's legend comment lists it.
    fn describe(&self) -> String {
        let c = self.colour;
        format!(
            "#{:02X}{:02X}{:02X} {} {}px",
            c.0,
            c.1,
            c.2,
            self.dash.name(),
            self.width_px
        )
    }

    /// Draws `points` in this style onto `chart`, with a legend sample
    /// when `label` is given.
    fn draw_series<'c, DB, X, Y>(
        self,
        chart: &mut ChartContext<'c, DB, Cartesian2d<X, Y>>,
        label: Option<&str>,
        points: &[(f64, f64)],
    ) -> Result<()>
    where
        DB: DrawingBackend + 'c,
        X: Ranged<ValueType = f64>,
        Y: Ranged<ValueType = f64>,
        OutputError: From<DrawingAreaErrorKind<DB::ErrorType>>,
    {
        let shape = self.colour.stroke_width(self.width_px);
        // One polyline, its pattern set by the marker before it (see
        // `apply_dash_markers`): a dashed trace costs no more bytes than a
        // solid one.
        if let (Some(marker), Some(&first)) = (self.marker(), points.first()) {
            chart.draw_series(std::iter::once(Text::new(marker, first, (FONT, 1))))?;
        }
        let anno = chart.draw_series(LineSeries::new(points.iter().copied(), shape))?;
        // The sample: the pattern over the 22 px plotters leaves it.
        if let Some(label) = label {
            let marker = self.marker().unwrap_or_default();
            anno.label(label).legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + Text::new(marker.clone(), (0, 0), (FONT, 1))
                    + PathElement::new(vec![(0, 0), (22, 0)], shape)
            });
        }
        Ok(())
    }

    /// The text of the marker that dashes the next polyline (`None`: solid).
    fn marker(self) -> Option<String> {
        self.dash
            .pattern_px()
            .map(|(dash, gap)| format!("{DASH_MARKER}{dash} {gap}"))
    }

    /// Draws a legend sample `width` px long at `(x, y)` of `area`.
    fn draw_sample(
        self,
        area: &DrawingArea<SVGBackend, Shift>,
        (x, y): (i32, i32),
        width: i32,
    ) -> Result<()> {
        if let Some(marker) = self.marker() {
            area.draw(&Text::new(marker, (x, y), (FONT, 1)))?;
        }
        let shape = self.colour.stroke_width(self.width_px);
        area.draw(&PathElement::new(vec![(x, y), (x + width, y)], shape))?;
        Ok(())
    }
}

/// The start of the text of a marker element: the polyline drawn next is
/// dashed with the pattern that follows (`<dash> <gap>` px). plotters'
/// SVG backend has no dash style: [`apply_dash_markers`] removes each
/// marker and sets `stroke-dasharray` on its polyline.
const DASH_MARKER: &str = "dfacs-dash:";

/// Removes every dash marker from `svg` and gives the polyline that
/// follows it the marker's `stroke-dasharray` (a marker not followed by a
/// polyline is dropped).
fn apply_dash_markers(svg: &str) -> String {
    let mut out = String::with_capacity(svg.len());
    let mut rest = svg;
    while let Some(at) = rest.find(DASH_MARKER) {
        let open = rest[..at]
            .rfind("<text")
            .expect("a marker is a text element");
        let close = at + rest[at..].find("</text>").expect("a closed text element") + 7;
        let pattern = rest[at + DASH_MARKER.len()..close - 7].trim();
        out.push_str(&rest[..open]);
        rest = rest[close..].trim_start();
        if let Some(tail) = rest.strip_prefix("<polyline") {
            out.push_str(&format!("<polyline stroke-dasharray=\"{pattern}\""));
            rest = tail;
        }
    }
    out.push_str(rest);
    out
}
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
    asd_figure(
        path,
        &AsdFigure {
            title,
            y_label,
            traces,
            reference,
            y_fit_hz: None,
            y_decades: None,
        },
    )
}

/// A log-log ASD figure whose y axis can be fitted to the band a claim is
/// about, so an artefact elsewhere (the zero-order hold's notch at
/// Nyquist, a trace at rounding level) does not squeeze the comparison
/// into a sliver.
#[derive(Clone, Copy, Debug)]
pub struct AsdFigure<'a> {
    /// Title, drawn above the plot area.
    pub title: &'a str,
    /// The y axis title with its unit, e.g. `ASD (m/s^2/sqrt(Hz))`.
    pub y_label: &'a str,
    /// The lines, styled by their index ([`line_style`]).
    pub traces: &'a [Trace<'a>],
    /// A requirement curve, dashed black.
    pub reference: Option<Trace<'a>>,
    /// The y axis spans the points (of every trace and the reference)
    /// with a frequency in this band, Hz; lines leaving that range
    /// elsewhere are cut at the frame. `None`: every point.
    pub y_fit_hz: Option<(f64, f64)>,
    /// The y axis reaches at most this many decades below its highest
    /// point; a trace wholly below it stays in the legend, marked
    /// "(below the axis)". `None`: no limit.
    pub y_decades: Option<f64>,
}

/// Writes an [`AsdFigure`] (see [`asd_plot_with_reference`] for which
/// points can be drawn).
pub fn asd_figure(path: &Path, fig: &AsdFigure) -> Result<()> {
    // Beyond 1e+-300 a decade boundary is no longer a normal f64.
    let on_log_axis = |v: f64| (1e-300..=1e300).contains(&v);
    let mut series = plottable(path, fig.traces, fig.reference, |x, y| {
        on_log_axis(x) && on_log_axis(y)
    })?;
    let (x_span, mut y_span) = series.spans();
    if let Some((lo_hz, hi_hz)) = fig.y_fit_hz {
        if let Some(span) = series.y_span_where(|x| (lo_hz..=hi_hz).contains(&x)) {
            y_span = span;
        }
    }
    if let Some(decades) = fig.y_decades {
        y_span.0 = y_span.0.max(y_span.1 / 10f64.powf(decades));
    }
    let x_axis = || log_axis(x_span, MAX_DECADE_LABELS_X, 0.0);
    // A flat line on a whole decade would hide in the frame: keep it clear.
    let y_axis = || log_axis(y_span, MAX_DECADE_LABELS_Y, 0.05);
    // Without a fit the axis holds every point: nothing to cut.
    if fig.y_fit_hz.is_some() || fig.y_decades.is_some() {
        let y_range = y_axis().range();
        let exp10 = |v: f64| 10f64.powf(v);
        series.clip_y(
            (y_range.start.log10(), y_range.end.log10()),
            (f64::log10, exp10),
        );
    }
    let axes = Axes {
        x_label: "Frequency (Hz)",
        y_label: fig.y_label,
        x_ticks: decade_label,
        y_ticks: decade_label,
    };
    write_svg(path, |root| {
        draw(root, fig.title, &axes, x_axis, y_axis, &series)
    })
}

/// Linear time-series plot (x in s). Non-finite points are skipped.
pub fn time_plot(path: &Path, title: &str, y_label: &str, traces: &[Trace]) -> Result<()> {
    let series = plottable(path, traces, None, |x, y| x.is_finite() && y.is_finite())?;
    let (x_span, y_span) = series.spans();
    let (x_range, x_step) = linear_axis(x_span, 0.0, LINEAR_TICKS_X);
    let (y_range, y_step) = linear_axis(y_span, 0.05, LINEAR_TICKS_Y);
    let x_axis = || linear_coord(x_range.clone(), x_step);
    let y_axis = || linear_coord(y_range.clone(), y_step);
    let largest = |r: &Range<f64>| r.start.abs().max(r.end.abs());
    let (x_max, y_max) = (largest(&x_range), largest(&y_range));
    let x_ticks = move |v: &f64| linear_label(*v, x_step, x_max);
    let y_ticks = move |v: &f64| linear_label(*v, y_step, y_max);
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

/// A data-to-axis coordinate map and its inverse (log10 and 10^v).
type AxisMap = (fn(f64) -> f64, fn(f64) -> f64);

/// The plottable points of each trace, in input order.
struct Series<'a> {
    lines: Vec<Line<'a>>,
    reference: Option<Line<'a>>,
}

/// One trace's legend text and its points, as runs of connected points
/// (one run unless the trace was cut at the frame).
struct Line<'a> {
    label: std::borrow::Cow<'a, str>,
    runs: Vec<Vec<(f64, f64)>>,
}

impl Line<'_> {
    fn points(&self) -> impl Iterator<Item = &(f64, f64)> {
        self.runs.iter().flatten()
    }
}

impl Series<'_> {
    fn all_lines(&self) -> impl Iterator<Item = &Line<'_>> {
        self.lines.iter().chain(&self.reference)
    }

    /// Smallest and largest x and y over all points (there is at least one).
    fn spans(&self) -> ((f64, f64), (f64, f64)) {
        let mut x = (f64::INFINITY, f64::NEG_INFINITY);
        let mut y = (f64::INFINITY, f64::NEG_INFINITY);
        for &(px, py) in self.all_lines().flat_map(Line::points) {
            x = (x.0.min(px), x.1.max(px));
            y = (y.0.min(py), y.1.max(py));
        }
        (x, y)
    }

    /// Smallest and largest y of the points whose x `keep` accepts, if any.
    fn y_span_where(&self, keep: impl Fn(f64) -> bool) -> Option<(f64, f64)> {
        let mut y = (f64::INFINITY, f64::NEG_INFINITY);
        for &(px, py) in self.all_lines().flat_map(Line::points) {
            if keep(px) {
                y = (y.0.min(py), y.1.max(py));
            }
        }
        (y.0 <= y.1).then_some(y)
    }

    /// Cuts every line where it leaves `lo..=hi` in the coordinate `to_axis`
    /// maps y to (log10 on a log axis), interpolating the crossing linearly
    /// in that coordinate; a trace with no point left keeps its legend
    /// entry, marked "(below the axis)" or "(above the axis)".
    fn clip_y(&mut self, (lo, hi): (f64, f64), axis: AxisMap) {
        let to_axis = axis.0;
        for line in self.lines.iter_mut().chain(self.reference.as_mut()) {
            let points: Vec<(f64, f64)> = line.points().copied().collect();
            line.runs = clip_runs(&points, (lo, hi), axis);
            if line.runs.is_empty() {
                let above = points.iter().any(|&(_, y)| to_axis(y) > hi);
                let side = if above { "above" } else { "below" };
                line.label = format!("{} ({side} the axis)", line.label).into();
            }
        }
    }
}

/// The runs of `points` inside `lo..=hi` in the coordinate `to_axis` maps
/// y to (`from_axis` its inverse), each ended where the line crosses a
/// limit, at the crossing.
fn clip_runs(
    points: &[(f64, f64)],
    (lo, hi): (f64, f64),
    (to_axis, from_axis): AxisMap,
) -> Vec<Vec<(f64, f64)>> {
    let inside = |v: f64| (lo..=hi).contains(&v);
    // The point where the segment a-b (axis coordinates in y, data in x)
    // meets the limit `edge`, back in data coordinates: x interpolated
    // linearly in the same fraction (exact for a log axis when the x axis
    // is log too, to within a pixel otherwise).
    let crossing = |a: (f64, f64), ya: f64, b: (f64, f64), yb: f64, edge: f64| {
        let t = (edge - ya) / (yb - ya);
        let x = if a.0 > 0.0 && b.0 > 0.0 {
            (a.0.ln() + t * (b.0.ln() - a.0.ln())).exp()
        } else {
            a.0 + t * (b.0 - a.0)
        };
        (x, from_axis(edge))
    };
    let mut runs = Vec::new();
    let mut run: Vec<(f64, f64)> = Vec::new();
    for (k, &p) in points.iter().enumerate() {
        let yp = to_axis(p.1);
        let prev = k.checked_sub(1).map(|j| points[j]);
        match (prev, inside(yp)) {
            (None, true) => run.push(p),
            (None, false) => {}
            (Some(q), now_in) => {
                let yq = to_axis(q.1);
                let was_in = inside(yq);
                // The limits the segment crosses, in the order it meets them.
                let mut edges: Vec<f64> = [lo, hi]
                    .into_iter()
                    .filter(|&e| (yq - e) * (yp - e) < 0.0)
                    .collect();
                if yp < yq {
                    edges.reverse();
                }
                if !was_in && now_in {
                    if let Some(&e) = edges.first() {
                        run.push(crossing(q, yq, p, yp, e));
                    }
                    run.push(p);
                } else if was_in && now_in {
                    run.push(p);
                } else if was_in && !now_in {
                    if let Some(&e) = edges.first() {
                        run.push(crossing(q, yq, p, yp, e));
                    }
                    runs.push(std::mem::take(&mut run));
                } else if edges.len() == 2 {
                    // Through the whole range between two points.
                    runs.push(vec![
                        crossing(q, yq, p, yp, edges[0]),
                        crossing(q, yq, p, yp, edges[1]),
                    ]);
                }
            }
        }
    }
    if !run.is_empty() {
        runs.push(run);
    }
    runs
}

/// Keeps the points `keep` accepts; drops traces left empty.
fn plottable<'a>(
    path: &Path,
    traces: &[Trace<'a>],
    reference: Option<Trace<'a>>,
    keep: impl Fn(f64, f64) -> bool,
) -> Result<Series<'a>> {
    let points = |t: &Trace<'a>| -> Result<Line<'a>> {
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
        let run: Vec<(f64, f64)> = p.filter(|&(x, y)| keep(x, y)).collect();
        Ok(Line {
            label: t.label.into(),
            runs: if run.is_empty() { vec![] } else { vec![run] },
        })
    };
    let mut lines = Vec::with_capacity(traces.len());
    for t in traces {
        let line = points(t)?;
        if !line.runs.is_empty() {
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
        Some(t) => Some(points(&t)?).filter(|r| !r.runs.is_empty()),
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

/// The chart of every line plot on `area`: title, margins, axis areas.
fn chart_on<'a, 'b, X, Y>(
    area: &'a DrawingArea<SVGBackend<'b>, Shift>,
    title: &str,
    x_axis: X,
    y_axis: Y,
) -> Result<ChartContext<'a, SVGBackend<'b>, Cartesian2d<X, Y>>>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    Ok(ChartBuilder::on(area)
        .caption(title, (FONT, 24))
        .margin(16)
        .margin_right(28)
        .x_label_area_size(52)
        .y_label_area_size(84)
        .build_cartesian_2d(x_axis, y_axis)?)
}

/// Draws title, grid, axes, lines and legend onto `root`. The legend goes
/// into the plot-area corner where it covers no line; where every corner
/// would cover one, below the plot area (which shortens to make room), so
/// it never hides data. Returns the legend entries with their styles.
fn draw<X, Y, FX, FY>(
    root: &DrawingArea<SVGBackend, Shift>,
    title: &str,
    axes: &Axes<FX, FY>,
    x_axis: impl Fn() -> X,
    y_axis: impl Fn() -> Y,
    series: &Series,
) -> Result<Vec<String>>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
    FX: Fn(&f64) -> String,
    FY: Fn(&f64) -> String,
{
    if series.lines.len() > DISTINCT_STYLES {
        return Err(OutputError::plot(format!(
            "{} traces: a figure holds at most {DISTINCT_STYLES} distinct ones",
            series.lines.len()
        )));
    }
    // Where a legend in a corner would go, measured on a scratch canvas of
    // the same size.
    let (corner, covered) = {
        let mut scratch = String::new();
        let area = SVGBackend::with_string(&mut scratch, SIZE_PX).into_drawing_area();
        let chart = chart_on(&area, title, x_axis(), y_axis())?;
        legend_position(
            chart.plotting_area().get_pixel_range(),
            |p| chart.backend_coord(p),
            series,
        )
    };
    let entries: Vec<(&str, Option<LineStyle>)> = series
        .lines
        .iter()
        .enumerate()
        .map(|(i, line)| (&*line.label, Some(line_style(i))))
        .chain(series.reference.iter().map(|line| (&*line.label, None)))
        .collect();
    root.fill(&WHITE)?;
    // Below the plot: columns as wide as the longest entry, as many as fit.
    let longest = entries.iter().map(|(l, _)| l.len()).max().unwrap_or(0) as i32;
    let column_px = 52 + (longest * LEGEND_FONT_PX * 7 + 14) / 15;
    let columns = ((SIZE_PX.0 as i32 - 2 * LEGEND_MARGIN_PX) / column_px).clamp(1, 4);
    let rows = (entries.len() as i32 + columns - 1) / columns;
    let (plot_area, legend_area) = if covered > 0 {
        let height = (20 * rows + 2 * LEGEND_MARGIN_PX) as u32;
        let (plot, legend) = root.split_vertically(SIZE_PX.1 - height.min(SIZE_PX.1 / 2));
        (plot, Some(legend))
    } else {
        (root.clone(), None)
    };
    let mut chart = chart_on(&plot_area, title, x_axis(), y_axis())?;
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
    let mut legend = Vec::new();
    for (i, line) in series.lines.iter().enumerate() {
        let style = line_style(i);
        let label = &*line.label;
        // The legend sample with the first run (or alone, for a line
        // wholly off the axis).
        let first = line.runs.first().map_or(&[][..], Vec::as_slice);
        style.draw_series(&mut chart, Some(label), first)?;
        for run in line.runs.iter().skip(1) {
            style.draw_series(&mut chart, None, run)?;
        }
        legend.push(format!("{label}\t{}", style.describe()));
    }
    if let Some(line) = &series.reference {
        let label = &*line.label;
        legend.push(format!("{label}\t#000000 reference-dash 2px"));
        let style = REFERENCE_COLOUR.stroke_width(2);
        for run in line.runs.iter().skip(1) {
            chart.draw_series(DashedLineSeries::new(run.iter().copied(), 9, 5, style))?;
        }
        let first = line.runs.first().map_or(&[][..], Vec::as_slice);
        chart
            .draw_series(DashedLineSeries::new(first.iter().copied(), 9, 5, style))?
            .label(label)
            .legend(|(x, y)| {
                let dash =
                    |x0: i32| Rectangle::new([(x0, -1), (x0 + 6, 1)], REFERENCE_COLOUR.filled());
                EmptyElement::at((x, y)) + dash(0) + dash(8) + dash(16)
            });
    }
    match legend_area {
        None => {
            chart
                .configure_series_labels()
                .position(corner)
                .margin(LEGEND_MARGIN_PX)
                .label_font((FONT, LEGEND_FONT_PX))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.4))
                .draw()?;
        }
        Some(area) => {
            // Column by column under the plot area, from its left edge.
            let left = chart.plotting_area().get_pixel_range().0.start;
            for (k, (label, style)) in entries.iter().enumerate() {
                let (row, column) = (k as i32 % rows, k as i32 / rows);
                let y = LEGEND_MARGIN_PX + 10 + 20 * row;
                let x = left + column * column_px;
                match style {
                    Some(style) => style.draw_sample(&area, (x, y), 28)?,
                    None => {
                        for x0 in [0, 8, 16, 24] {
                            area.draw(&Rectangle::new(
                                [(x + x0, y - 1), (x + x0 + 5, y + 1)],
                                REFERENCE_COLOUR.filled(),
                            ))?;
                        }
                    }
                }
                area.draw(&Text::new(
                    label.to_string(),
                    (x + 36, y - LEGEND_FONT_PX / 2),
                    (FONT, LEGEND_FONT_PX),
                ))?;
            }
        }
    }
    root.present()?;
    Ok(legend)
}

/// The plot-area corner whose legend box covers the fewest line pixels
/// (upper right on a tie), and how many it covers. The box size is estimated the way plotters'
/// naive font metrics do, plus slack.
fn legend_position(
    (px, py): (Range<i32>, Range<i32>),
    to_pixel: impl Fn(&(f64, f64)) -> (i32, i32),
    series: &Series,
) -> (SeriesLabelPosition, usize) {
    let entries: Vec<&Line> = series.all_lines().collect();
    let longest = entries.iter().map(|l| l.label.len()).max().unwrap_or(0) as i32;
    let w = 2 * LEGEND_MARGIN_PX + 48 + (longest * LEGEND_FONT_PX * 7 + 14) / 15;
    let h = 2 * LEGEND_MARGIN_PX + 12 + 20 * entries.len() as i32;
    let boxes = [
        (SeriesLabelPosition::UpperRight, px.end - w, py.start),
        (SeriesLabelPosition::UpperLeft, px.start, py.start),
        (SeriesLabelPosition::LowerLeft, px.start, py.end - h),
        (SeriesLabelPosition::LowerRight, px.end - w, py.end - h),
    ];
    let mut covered = [0usize; 4];
    for points in entries.iter().flat_map(|l| &l.runs) {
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
    (boxes[best].0.clone(), covered[best])
}

/// Renders into memory, then writes it whole ([`crate::files::write_whole`]:
/// `<path>.partial`, synced, renamed to `path`, the folder synced).
fn write_svg(
    path: &Path,
    render: impl FnOnce(&DrawingArea<SVGBackend, Shift>) -> Result<Vec<String>>,
) -> Result<()> {
    let mut svg = String::new();
    let legend = {
        let root = SVGBackend::with_string(&mut svg, SIZE_PX).into_drawing_area();
        render(&root).or_plot(|| format!("plot {}: drawing failed", path.display()))?
    };
    let mut svg = apply_dash_markers(&svg);
    // The legend entries and their styles, for readers and tests.
    if let Some(end) = svg.rfind("</svg>") {
        let mut comment = String::from("<!-- dfacs legend:\n");
        for entry in &legend {
            comment.push_str(&entry.replace("--", "- -"));
            comment.push('\n');
        }
        comment.push_str("-->\n");
        svg.insert_str(end, &comment);
    }
    // Synced, renamed, then its folder synced, as every file of a run.
    crate::files::write_whole(path, svg.as_bytes())
        .or_plot(|| format!("plot {}: cannot write it", path.display()))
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

/// Tick label with as many digits as `step` needs, every label of an axis
/// in one notation: fixed-point when the axis' largest magnitude
/// `max_abs` is moderate (1e-3 to below 1e6), else scientific with the
/// exponent of `max_abs` (`-1.0e-14`, `-0.5e-14`, `0`).
fn linear_label(v: f64, step: f64, max_abs: f64) -> String {
    if v.abs() < 1e-9 * step {
        return "0".to_owned();
    }
    // The 1-2-5 steps have one significant digit (2.5 does not occur).
    let step_exp = step.log10().floor() as i32;
    let axis_exp = max_abs.max(step).log10().floor() as i32;
    if (-3..6).contains(&axis_exp) && step_exp >= -6 {
        let decimals = (-step_exp).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        let decimals = (axis_exp - step_exp).max(0) as usize;
        let mantissa = v / 10f64.powi(axis_exp);
        format!("{mantissa:.decimals$}e{axis_exp}")
    }
}

/// A histogram of `values` (sorted ascending; 20 bins over their range) as
/// SVG, the median drawn as a solid black line and each of `marks` (a
/// threshold, a paper's figure: label and value) dashed, in the legend
/// with its value; nothing if `values` is empty. The value axis is ticked
/// 1-2-5 with as many significant digits as its step needs, so a narrow
/// distribution (1.05412e-12 to 1.05417e-12) still reads.
pub fn histogram(
    path: &Path,
    title: &str,
    x_label: &str,
    values: &[f64],
    marks: &[(&str, f64)],
) -> Result<()> {
    if values.is_empty() {
        return Ok(());
    }
    let median = if values.len() % 2 == 1 {
        values[values.len() / 2]
    } else {
        0.5 * (values[values.len() / 2 - 1] + values[values.len() / 2])
    };
    // The bins span the values; the axis the values and the finite marks.
    let (lo, hi) = (values[0], values[values.len() - 1]);
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        let pad = if lo == 0.0 { 1.0 } else { lo.abs() * 1e-3 };
        (lo - pad, hi + pad)
    };
    let (mut axis_lo, mut axis_hi) = (lo, hi);
    for &(_, m) in marks.iter().filter(|(_, m)| m.is_finite()) {
        axis_lo = axis_lo.min(m);
        axis_hi = axis_hi.max(m);
    }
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
    let (x_range, x_step) = linear_axis((axis_lo, axis_hi), 0.02, 6.0);
    let digits = significant_digits(x_range.start.abs().max(x_range.end.abs()), x_step);
    let bar_colour = RGBColor(0x56, 0xB4, 0xE9);
    // Whole realisations: a 1-2-5 step of at least one, about 8 ticks.
    let y_step = [1u32, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000]
        .into_iter()
        .find(|s| top / s <= 8)
        .unwrap_or(top.div_ceil(8).max(1));
    let y_step = f64::from(y_step);
    write_svg(path, |root| {
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FONT, 22))
            .margin(16)
            .margin_right(28)
            .x_label_area_size(52)
            .y_label_area_size(70)
            .build_cartesian_2d(
                linear_coord(x_range.clone(), x_step),
                linear_coord(0.0..f64::from(top), y_step),
            )?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc("Realisations")
            .x_label_formatter(&|v| format_significant(*v, x_step, digits))
            .y_label_formatter(&|c| format!("{}", c.round() as i64))
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 17))
            .bold_line_style(BLACK.mix(0.25))
            .light_line_style(BLACK.mix(0.08))
            .draw()?;
        chart.draw_series(counts.iter().enumerate().map(|(k, &c)| {
            let x0 = lo + k as f64 * width;
            Rectangle::new([(x0, 0.0), (x0 + width, f64::from(c))], bar_colour.filled())
        }))?;
        let mut legend = Vec::new();
        let mut vertical = |label: String, x: f64, style: LineStyle| -> Result<()> {
            legend.push(format!("{label}\t{}", style.describe()));
            style.draw_series(&mut chart, Some(&label), &[(x, 0.0), (x, f64::from(top))])
        };
        let median_style = LineStyle {
            colour: REFERENCE_COLOUR,
            dash: Dash::Solid,
            width_px: 3,
        };
        vertical(
            format!(
                "median {}",
                format_significant(median, x_step / 10.0, digits + 1)
            ),
            median,
            median_style,
        )?;
        for (k, &(label, value)) in marks.iter().enumerate().filter(|(_, (_, v))| v.is_finite()) {
            let style = LineStyle {
                colour: PALETTE[(k + 1) % PALETTE.len()],
                dash: Dash::Medium,
                width_px: 2,
            };
            vertical(
                format!(
                    "{label} {}",
                    format_significant(value, x_step / 10.0, digits + 1)
                ),
                value,
                style,
            )?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .margin(LEGEND_MARGIN_PX)
            .label_font((FONT, LEGEND_FONT_PX))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .draw()?;
        root.present()?;
        Ok(legend)
    })
}

/// The significant digits a tick label of magnitude up to `max_abs` needs
/// to tell ticks `step` apart (1 to 15).
fn significant_digits(max_abs: f64, step: f64) -> usize {
    if !(max_abs > 0.0 && step > 0.0) {
        return 1;
    }
    ((max_abs / step).log10().floor() as i64 + 1).clamp(1, 15) as usize
}

/// `v` with `digits` significant digits: plain below 1e4 and above 1e-3
/// (`0.25`, `1500`), else in exponent form (`1.05413e-12`); a multiple of
/// `step` within rounding of 0 is `0`.
fn format_significant(v: f64, step: f64, digits: usize) -> String {
    if v.abs() < 1e-9 * step.abs() || v == 0.0 {
        return "0".to_string();
    }
    let magnitude = v.abs().log10().floor() as i32;
    if (-3..4).contains(&magnitude) {
        let decimals = (digits as i32 - 1 - magnitude).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{:.*e}", digits.saturating_sub(1), v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;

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

    /// The legend entries the SVG's closing comment lists: (label, style).
    fn legend_entries(svg: &str) -> Vec<(String, String)> {
        let start = svg.find("<!-- dfacs legend:\n").expect("a legend comment");
        let body = &svg[start + "<!-- dfacs legend:\n".len()..];
        body[..body.find("-->").unwrap()]
            .lines()
            .map(|l| {
                let (label, style) = l.split_once('\t').unwrap();
                (label.to_string(), style.to_string())
            })
            .collect()
    }

    #[test]
    fn a_narrow_histogram_has_distinct_ticks_its_median_and_marks() {
        let dir = temp_dir("hist");
        // Relative width 5e-5, as a campaign's exact-budget RMS spreads.
        let values: Vec<f64> = (0..40)
            .map(|i| 1.0541e-12 * (1.0 + 1.25e-6 * i as f64))
            .collect();
        let path = dir.join("hist.svg");
        histogram(
            &path,
            "narrow",
            "budget_rms:F_y1 (N)",
            &values,
            &[("threshold", 1.05415e-12)],
        )
        .unwrap();
        let svg = fs::read_to_string(&path).unwrap();
        assert_xmlish(&svg);
        let ticks: Vec<&str> = texts(&svg)
            .into_iter()
            .filter(|t| t.starts_with("1.054"))
            .collect();
        let mut distinct = ticks.clone();
        distinct.dedup();
        assert!(
            ticks.len() >= 4 && distinct.len() == ticks.len(),
            "{ticks:?}"
        );
        let legend = legend_entries(&svg);
        assert_eq!(legend.len(), 2, "{legend:?}");
        assert!(legend[0].0.starts_with("median 1.05412"), "{legend:?}");
        assert!(legend[1].0.starts_with("threshold 1.05415"), "{legend:?}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_far_mark_widens_the_axis_not_the_bins() {
        let dir = temp_dir("hist-far");
        let values: Vec<f64> = (0..64).map(|i| 1.0 + i as f64 / 63.0).collect();
        let path = dir.join("hist.svg");
        histogram(&path, "far", "x (%)", &values, &[("paper", 20.0)]).unwrap();
        let svg = fs::read_to_string(&path).unwrap();
        // Twenty bins over the values' 1-2: each a twentieth of the 19
        // units the axis spans to the mark, some 2 px on 750.
        let widths: Vec<f64> = svg
            .split("<rect")
            .skip(1)
            .filter(|r| r[..r.find("/>").unwrap()].contains("#56B4E9"))
            .map(|r| {
                r.split("width=\"")
                    .nth(1)
                    .unwrap()
                    .split('"')
                    .next()
                    .unwrap()
                    .parse()
                    .unwrap()
            })
            .collect();
        assert_eq!(widths.len(), 20, "{widths:?}");
        assert!(widths.iter().all(|w| *w <= 4.0), "{widths:?}");
        assert!(legend_entries(&svg)[1].0.starts_with("paper 20"));
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn tick_labels_carry_the_digits_their_step_needs() {
        assert_eq!(significant_digits(1.0542e-12, 1e-17), 6);
        assert_eq!(format_significant(1.05415e-12, 1e-17, 6), "1.05415e-12");
        assert_eq!(format_significant(0.25, 0.05, 2), "0.25");
        assert_eq!(format_significant(1500.0, 500.0, 2), "1500");
        assert_eq!(format_significant(1e-20, 0.1, 1), "0");
        assert_eq!(significant_digits(0.0, 1.0), 1);
    }

    #[test]
    fn no_two_of_the_first_sixty_traces_look_alike() {
        let styles: Vec<LineStyle> = (0..DISTINCT_STYLES).map(line_style).collect();
        for (i, a) in styles.iter().enumerate() {
            for b in &styles[i + 1..] {
                assert!(a.colour != b.colour || a.dash != b.dash, "{a:?} twice");
            }
            // Solid lines are drawn widest, so a dashed one on top leaves them visible.
            assert_eq!(a.width_px > 2, a.dash == Dash::Solid);
        }
        assert_eq!(line_style(DISTINCT_STYLES), line_style(0));
        // The requirement's black is no trace's.
        assert!(PALETTE.iter().all(|&c| c != REFERENCE_COLOUR));
        let contours: Vec<LineStyle> = (0..20).map(contour_style).collect();
        for (i, a) in contours.iter().enumerate() {
            assert!(contours[i + 1..]
                .iter()
                .all(|b| a.colour != b.colour || a.dash != b.dash));
        }
    }

    #[test]
    fn a_figure_of_too_many_traces_is_refused() {
        let dir = temp_dir("many");
        let f = [1e-3, 1e-2];
        let y = [1.0, 2.0];
        let labels: Vec<String> = (0..=DISTINCT_STYLES).map(|i| format!("t{i}")).collect();
        let traces: Vec<Trace> = labels
            .iter()
            .map(|label| Trace {
                label,
                x: &f,
                y: &y,
            })
            .collect();
        let err = asd_plot(&dir.join("many.svg"), "many", "ASD", &traces).unwrap_err();
        assert!(
            crate::error::full_message(&err).contains("at most 60"),
            "{err}"
        );
        asd_plot(
            &dir.join("sixty.svg"),
            "sixty",
            "ASD",
            &traces[..DISTINCT_STYLES],
        )
        .unwrap();
        let entries = legend_entries(&fs::read_to_string(dir.join("sixty.svg")).unwrap());
        assert_eq!(entries.len(), DISTINCT_STYLES);
        fs::remove_dir_all(&dir).unwrap();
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
        // Trace 0 solid (its line and its legend sample), trace 1 dashed.
        assert_eq!(polylines_with(&svg, PALETTE[0]), 2);
        assert_eq!(polylines_with(&svg, PALETTE[1]), 2);
        // Trace 1 and its sample dashed by stroke-dasharray, no marker left.
        assert_eq!(
            svg.matches("<polyline stroke-dasharray=\"14 6\"").count(),
            2
        );
        assert!(!svg.contains(DASH_MARKER));
        assert!(
            polylines_with(&svg, REFERENCE_COLOUR) > 1,
            "reference should be dashed"
        );
        assert_eq!(
            legend_entries(&svg),
            [
                ("x1_ifo".to_string(), "#0072B2 solid 3px".to_string()),
                (
                    "theta2_grs".to_string(),
                    "#D55E00 long-dash 2px".to_string()
                ),
                (
                    "requirement".to_string(),
                    "#000000 reference-dash 2px".to_string()
                ),
            ]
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
        // The line and its legend sample.
        assert_eq!(polylines_with(&svg, PALETTE[0]), 2);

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
        assert_eq!(polylines_with(&svg, PALETTE[0]), 2);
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
        assert_eq!(linear_label(150.0, 50.0, 200.0), "150");
        assert_eq!(linear_label(0.25, 0.05, 0.3), "0.25");
        assert_eq!(linear_label(-2e-9, 1e-9, 2.4e-9), "-2e-9");
        assert_eq!(linear_label(1.5e-9, 5e-10, 2.1e-9), "1.5e-9");
        assert_eq!(linear_label(1e-25, 1.0, 5.0), "0");
        // One notation per axis: 5e-15 beside -1e-14 reads 0.5e-14, and a
        // time axis to 1.05e5 s stays fixed-point.
        assert_eq!(linear_label(5e-15, 5e-15, 1.1e-14), "0.5e-14");
        assert_eq!(linear_label(-1e-14, 5e-15, 1.1e-14), "-1.0e-14");
        assert_eq!(linear_label(80000.0, 20000.0, 1.05e5), "80000");
        assert_eq!(linear_label(1e5, 20000.0, 1.05e5), "100000");
    }

    /// Every text element's content and its y attribute.
    fn texts_at(svg: &str) -> Vec<(String, f64)> {
        svg.split("<text")
            .skip(1)
            .filter_map(|t| {
                let y: f64 = t.split("y=\"").nth(1)?.split('"').next()?.parse().ok()?;
                let body = &t[t.find('>')? + 1..t.find("</text>")?];
                Some((body.trim().to_string(), y))
            })
            .collect()
    }

    /// The points of every polyline stroked in `c`.
    fn polyline_points(svg: &str, c: RGBColor) -> Vec<(f64, f64)> {
        let stroke = format!("stroke=\"{}\"", colour_hex(c));
        svg.split("<polyline")
            .skip(1)
            .map(|p| &p[..p.find("/>").unwrap()])
            .filter(|p| p.contains(&stroke))
            .flat_map(|p| {
                let points = p
                    .split("points=\"")
                    .nth(1)
                    .unwrap()
                    .split('"')
                    .next()
                    .unwrap();
                points
                    .split_whitespace()
                    .map(|xy| {
                        let (x, y) = xy.split_once(',').unwrap();
                        (x.parse().unwrap(), y.parse().unwrap())
                    })
                    .collect::<Vec<_>>()
            })
            .collect()
    }

    #[test]
    fn a_fitted_y_axis_cuts_lines_at_the_frame_and_lists_the_ones_below_it() {
        let dir = temp_dir("fitted");
        let f = log_freqs_hz();
        // 1e-9 up to 10 mHz, then a notch to 1e-15 (a zero-order hold's
        // at Nyquist), and a trace at rounding level.
        let notched: Vec<f64> = f
            .iter()
            .map(|&f| if f > 1e-2 { 1e-15 } else { 1e-9 })
            .collect();
        let rounding = vec![1e-30; f.len()];
        let traces = [
            Trace {
                label: "notched",
                x: &f,
                y: &notched,
            },
            Trace {
                label: "rounding",
                x: &f,
                y: &rounding,
            },
        ];
        let path = dir.join("fitted.svg");
        let figure = AsdFigure {
            title: "fitted",
            y_label: "ASD",
            traces: &traces,
            reference: None,
            y_fit_hz: Some((1e-5, 1e-3)),
            y_decades: Some(4.0),
        };
        asd_figure(&path, &figure).unwrap();
        let svg = fs::read_to_string(&path).unwrap();
        let labels: Vec<String> = legend_entries(&svg).into_iter().map(|(l, _)| l).collect();
        assert_eq!(labels, ["notched", "rounding (below the axis)"]);
        // In the band the traces span 1e-30 to 1e-9; four decades down
        // from the top, with the axis' clearance: 1e-14 to 1e-8.
        let ticks: Vec<(String, f64)> = texts_at(&svg)
            .into_iter()
            .filter(|(t, _)| t.starts_with("1e-") && t.len() <= 5)
            .collect();
        let names: Vec<&str> = ticks.iter().map(|(t, _)| t.as_str()).collect();
        // (The y axis' labels first, then the x axis' from 1e-5 Hz.)
        assert_eq!(
            names[..8],
            ["1e-14", "1e-13", "1e-12", "1e-11", "1e-10", "1e-9", "1e-8", "1e-5"]
        );
        // The notch to 1e-15 is cut at the frame.
        let bottom = ticks[0].1;
        let points = polyline_points(&svg, PALETTE[0]);
        assert!(points.len() > 100);
        let lowest = points.iter().map(|p| p.1).fold(0.0, f64::max);
        assert!(
            lowest <= bottom + 12.0,
            "a point at y {lowest} px, the frame at {bottom} px"
        );
        // Nothing of the rounding-level trace is drawn but its legend sample.
        assert_eq!(polyline_points(&svg, PALETTE[1]).len(), 2);
        // Without the fit, the same traces span every decade.
        let path = dir.join("unfitted.svg");
        asd_plot(&path, "unfitted", "ASD", &traces).unwrap();
        let svg = fs::read_to_string(&path).unwrap();
        assert_eq!(legend_entries(&svg)[1].0, "rounding");
    }

    #[test]
    fn clipped_runs_end_at_the_crossings() {
        // In log10: 0 -> 2 -> 0 -> -2 against limits -1..1.
        let points = [(1.0, 1.0), (2.0, 100.0), (3.0, 1.0), (4.0, 0.01)];
        let log = (
            f64::log10 as fn(f64) -> f64,
            (|v| 10f64.powf(v)) as fn(f64) -> f64,
        );
        let runs = clip_runs(&points, (-1.0, 1.0), log);
        assert_eq!(runs.len(), 2);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-9 * b.abs().max(1.0);
        // Up through 10 half way (in log x) from 1 to 2, back down at 10,
        // and out through 0.1.
        assert!(close(runs[0][0].1, 1.0));
        assert!(close(runs[0][1].1, 10.0) && close(runs[0][1].0, 2f64.sqrt()));
        assert!(close(runs[1][0].1, 10.0));
        assert!(close(runs[1][2].1, 0.1), "{:?}", runs[1]);
        // A segment through the whole range in one step.
        let runs = clip_runs(&[(1.0, 1e-3), (10.0, 1e3)], (-1.0, 1.0), log);
        assert_eq!(runs.len(), 1);
        assert!(
            close(runs[0][0].1, 0.1) && close(runs[0][1].1, 10.0),
            "{runs:?}"
        );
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

/// A log axis over `range` ticked at 1, 2 and 5 times every power of ten
/// inside it (a map over 200-5000 kg and 0.02-1 Hz is labelled over its
/// whole range, not only its upper decade).
fn one_two_five(range: Range<f64>) -> WithKeyPoints<LogCoord<f64>> {
    let (lo, hi) = (range.start, range.end);
    let ticks: Vec<f64> = (lo.log10().floor() as i32..=hi.log10().ceil() as i32)
        .flat_map(|k| [1.0, 2.0, 5.0].map(|m| m * 10f64.powi(k)))
        .filter(|t| (lo..=hi).contains(t))
        .collect();
    range.log_scale().with_key_points(ticks)
}

/// A 1-2-5 tick as a plain number: `0.02`, `0.5`, `1`, `200`, `5000`.
fn plain_label(v: f64) -> String {
    let decimals = (-v.log10().floor()).max(0.0) as usize;
    format!("{v:.decimals$}")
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
        // The title over the whole width (the map's area is narrower).
        let body = root.titled(map.title, (FONT, 20))?;
        let (main, bar) = body.split_horizontally(SIZE_PX.0 - 110);
        let mut chart = ChartBuilder::on(&main)
            .margin(16)
            .x_label_area_size(52)
            .y_label_area_size(84)
            .build_cartesian_2d(
                one_two_five(xe[0]..xe[xe.len() - 1]),
                one_two_five(ye[0]..ye[ye.len() - 1]),
            )?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(map.x_label)
            .y_desc(map.y_label)
            .x_label_formatter(&|v| plain_label(*v))
            .y_label_formatter(&|v| plain_label(*v))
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
        let mut legend = Vec::new();
        for (k, line) in map.lines.iter().enumerate() {
            let style = contour_style(k);
            legend.push(format!("{}\t{}", line.label, style.describe()));
            // A non-finite point breaks the line: each finite run is drawn alone.
            let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
            for (&x, &y) in line.x.iter().zip(line.y) {
                if x.is_finite() && y.is_finite() {
                    runs.last_mut().expect("one run at least").push((x, y));
                } else if !runs.last().is_some_and(Vec::is_empty) {
                    runs.push(Vec::new());
                }
            }
            for (r, run) in runs.iter().enumerate() {
                style.draw_series(&mut chart, (r == 0).then_some(line.label), run)?;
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
                // Mid grey: the white contour's sample shows on it.
                .background_style(RGBColor(0x9A, 0x9A, 0x9A).mix(0.9))
                .border_style(BLACK.mix(0.4))
                .draw()?;
        }
        // Colour bar: the scale from lo (bottom) to hi (top), its label.
        let (top, bottom, left, right) = (80, SIZE_PX.1 as i32 - 110, 30, 54);
        let steps = 100;
        for s in 0..steps {
            let y0 = bottom - (bottom - top) * s / steps;
            let y1 = bottom - (bottom - top) * (s + 1) / steps;
            let colour = ramp((f64::from(s) + 0.5) / f64::from(steps));
            bar.draw(&Rectangle::new([(left, y1), (right, y0)], colour.filled()))?;
        }
        let style = (FONT, 14).into_font();
        // Ticks at 1-2-5 multiples inside the scale, labelled to the right.
        let (_, step) = linear_axis((lo, hi), 0.0, 4.0);
        let digits = significant_digits(lo.abs().max(hi.abs()), step);
        let first = (lo / step - 1e-9).ceil() as i64;
        let last = (hi / step + 1e-9).floor() as i64;
        for k in first..=last {
            let value = k as f64 * step;
            let y = bottom - ((f64::from(bottom - top)) * (value - lo) / (hi - lo)).round() as i32;
            bar.draw(&PathElement::new(vec![(right, y), (right + 5, y)], BLACK))?;
            bar.draw(&Text::new(
                format_significant(value, step, digits),
                (right + 7, y - 7),
                style.clone(),
            ))?;
        }
        // Its label, along the bar on its left.
        bar.draw(&Text::new(
            map.value_label.to_string(),
            (8, bottom),
            style.transform(FontTransform::Rotate270),
        ))?;
        root.present()?;
        Ok(legend)
    })
}
