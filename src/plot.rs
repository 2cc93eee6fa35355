//! Small PNG line charts for the experiments (plotters, bitmap backend).
//!
//! plotters is built without its system-font backend, so text needs a font
//! registered at run time: [`register_fonts`] registers DejaVu Sans (embedded
//! by the `dejavu` crate) once for the `"sans-serif"` family. [`Chart`] draws
//! several named series — solid, dashed or points, optionally with vertical
//! error bars — on linear or logarithmic axes, into an 800×600 PNG by default.
//!
//! ```no_run
//! use softgran::plot::{Chart, Series};
//! Chart::new("z against nu", "nu [-]", "z [-]")
//!     .series(Series::line("T* = 1e-3", vec![(0.1, 1.4), (0.2, 2.1)]))
//!     .write_png("results/example.png".as_ref())
//!     .unwrap();
//! ```

use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

/// Registers DejaVu Sans as the `"sans-serif"` font (normal and bold), once
/// per process. Returns false if the embedded font could not be parsed (then
/// text is not drawn; nothing else is affected).
pub fn register_fonts() -> bool {
    static DONE: OnceLock<bool> = OnceLock::new();
    *DONE.get_or_init(|| {
        register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular()).is_ok()
            && register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold()).is_ok()
    })
}

/// Axis scale.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Scale {
    /// Linear axis.
    #[default]
    Linear,
    /// Base-10 logarithmic axis (data must be > 0).
    Log,
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// Solid line through the points.
    Solid,
    /// Dashed line through the points.
    Dashed,
    /// Filled circles at the points (with error bars if given).
    Points,
}

/// One data series: (x, y) points in the chart's units.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend label; an empty name draws no legend entry.
    pub name: String,
    /// The points, in drawing order. Non-finite points are skipped.
    pub points: Vec<(f64, f64)>,
    /// How to draw them.
    pub style: Style,
    /// Optional half-widths of vertical error bars, one per point.
    pub errors: Option<Vec<f64>>,
    /// Palette index; `None` takes the series' position in the chart.
    pub color: Option<usize>,
}

impl Series {
    /// A solid line.
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            name: name.into(),
            points,
            style: Style::Solid,
            errors: None,
            color: None,
        }
    }

    /// A dashed line.
    pub fn dashed(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            style: Style::Dashed,
            ..Self::line(name, points)
        }
    }

    /// Points (markers).
    pub fn points(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            style: Style::Points,
            ..Self::line(name, points)
        }
    }

    /// Adds vertical error bars (half-widths, one per point).
    pub fn with_errors(mut self, errors: Vec<f64>) -> Self {
        self.errors = Some(errors);
        self
    }

    /// Fixes the palette colour (so a solid and a dashed piece can match).
    pub fn with_color(mut self, index: usize) -> Self {
        self.color = Some(index);
        self
    }
}

/// Ten distinguishable colours (Tableau 10).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Palette colour `index` (wrapping).
pub fn color(index: usize) -> RGBColor {
    PALETTE[index % PALETTE.len()]
}

/// A 2-D line chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    /// Title drawn above the plot.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// x range; `None` fits the data.
    pub x_range: Option<(f64, f64)>,
    /// y range; `None` fits the data.
    pub y_range: Option<(f64, f64)>,
    /// x scale.
    pub x_scale: Scale,
    /// y scale.
    pub y_scale: Scale,
    /// Image size in pixels (default 800×600).
    pub size: (u32, u32),
    /// The series, drawn in order.
    pub series: Vec<Series>,
}

impl Chart {
    /// An empty linear chart of 800×600 pixels.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            x_range: None,
            y_range: None,
            x_scale: Scale::Linear,
            y_scale: Scale::Linear,
            size: (800, 600),
            series: Vec::new(),
        }
    }

    /// Adds a series.
    pub fn series(mut self, series: Series) -> Self {
        self.series.push(series);
        self
    }

    /// Sets the x range.
    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }

    /// Sets the y range.
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }

    /// Logarithmic x axis.
    pub fn log_x(mut self) -> Self {
        self.x_scale = Scale::Log;
        self
    }

    /// Logarithmic y axis.
    pub fn log_y(mut self) -> Self {
        self.y_scale = Scale::Log;
        self
    }

    /// Range of the finite data along one axis (positive only on a log axis).
    fn fit(&self, pick: impl Fn(&(f64, f64)) -> f64, scale: Scale) -> (f64, f64) {
        let values = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(&pick))
            .filter(|v| v.is_finite() && (scale == Scale::Linear || *v > 0.0));
        let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        if !(lo.is_finite() && hi.is_finite()) {
            return (1.0, 10.0);
        }
        if hi > lo {
            (lo, hi)
        } else {
            (lo * 0.9 - 1e-12, hi * 1.1 + 1e-12)
        }
    }

    /// Draws the chart into a PNG at `path` (the parent directory must exist).
    pub fn write_png(&self, path: &Path) -> crate::Result<()> {
        register_fonts();
        let fail = |e: String| crate::Error::Io {
            path: path.to_path_buf(),
            source: std::io::Error::other(e),
        };
        let x = self
            .x_range
            .unwrap_or_else(|| self.fit(|p| p.0, self.x_scale));
        let y = self
            .y_range
            .unwrap_or_else(|| self.fit(|p| p.1, self.y_scale));
        // Drawn into a temporary file beside the target, then renamed, so an
        // interrupted run leaves the figure either complete or absent.
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|e| fail(e.to_string()))?;
        }
        let partial = path.with_extension("partial.png");
        let root = BitMapBackend::new(&partial, self.size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        let result = match (self.x_scale, self.y_scale) {
            (Scale::Linear, Scale::Linear) => self.draw(&root, x.0..x.1, y.0..y.1),
            (Scale::Log, Scale::Linear) => self.draw(&root, (x.0..x.1).log_scale(), y.0..y.1),
            (Scale::Linear, Scale::Log) => self.draw(&root, x.0..x.1, (y.0..y.1).log_scale()),
            (Scale::Log, Scale::Log) => {
                self.draw(&root, (x.0..x.1).log_scale(), (y.0..y.1).log_scale())
            }
        };
        result.map_err(fail)?;
        root.present().map_err(|e| fail(e.to_string()))?;
        drop(root);
        std::fs::rename(&partial, path).map_err(|e| fail(e.to_string()))
    }

    fn draw<X, Y>(
        &self,
        root: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
        x: X,
        y: Y,
    ) -> Result<(), String>
    where
        X: AsRangedCoord<Value = f64>,
        Y: AsRangedCoord<Value = f64>,
        X::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
        Y::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
    {
        let err = |e: &dyn std::fmt::Display| e.to_string();
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(x, y)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .x_label_formatter(&|v| tick_label(*v))
            .y_label_formatter(&|v| tick_label(*v))
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(|e| err(&e))?;
        let mut any_label = false;
        for (i, s) in self.series.iter().enumerate() {
            let c = color(s.color.unwrap_or(i));
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .copied()
                .filter(|(a, b)| a.is_finite() && b.is_finite())
                .collect();
            let stroke = c.stroke_width(2);
            let anno = match s.style {
                Style::Solid => chart
                    .draw_series(LineSeries::new(pts.clone(), stroke))
                    .map_err(|e| err(&e))?,
                Style::Dashed => chart
                    .draw_series(DashedLineSeries::new(pts.clone(), 8, 5, stroke))
                    .map_err(|e| err(&e))?,
                Style::Points => chart
                    .draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))
                    .map_err(|e| err(&e))?,
            };
            if !s.name.is_empty() {
                any_label = true;
                let style = s.style;
                anno.label(s.name.clone()).legend(move |(lx, ly)| {
                    let elem: DynElement<'static, BitMapBackend<'_>, (i32, i32)> = match style {
                        Style::Points => Circle::new((lx + 10, ly), 4, c.filled()).into_dyn(),
                        Style::Dashed => {
                            PathElement::new(vec![(lx, ly), (lx + 8, ly)], c.stroke_width(2))
                                .into_dyn()
                        }
                        Style::Solid => {
                            PathElement::new(vec![(lx, ly), (lx + 20, ly)], c.stroke_width(2))
                                .into_dyn()
                        }
                    };
                    elem
                });
            }
            if let Some(errors) = &s.errors {
                let bars = s
                    .points
                    .iter()
                    .zip(errors)
                    .filter(|((a, b), e)| a.is_finite() && b.is_finite() && e.is_finite())
                    .map(|(&(a, b), &e)| PathElement::new(vec![(a, b - e), (a, b + e)], c));
                chart.draw_series(bars).map_err(|e| err(&e))?;
            }
        }
        if any_label {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .position(SeriesLabelPosition::UpperLeft)
                .draw()
                .map_err(|e| err(&e))?;
        }
        Ok(())
    }
}

/// Writes a CSV file with a header line and one row per record (`rows` of
/// equal length to `header`), creating the parent directory. Atomic.
pub fn write_csv(path: &Path, header: &[&str], rows: &[Vec<f64>]) -> crate::Result<()> {
    let io = |source: std::io::Error| crate::Error::Io {
        path: path.to_path_buf(),
        source,
    };
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(io)?;
    }
    let mut text = header.join(",");
    text.push('\n');
    for row in rows {
        let line: Vec<String> = row.iter().map(|v| format!("{v:.12e}")).collect();
        text.push_str(&line.join(","));
        text.push('\n');
    }
    // Write then rename: the file is complete or absent.
    let partial = path.with_extension("partial");
    std::fs::write(&partial, text).map_err(io)?;
    std::fs::rename(&partial, path).map_err(io)
}

/// A short tick label: plain decimals in [1e-3, 1e4), else scientific with
/// at most three significant digits (log axes otherwise print values such as
/// 9.999999999e-6).
pub fn tick_label(value: f64) -> String {
    if value == 0.0 {
        return "0".to_string();
    }
    let magnitude = value.abs();
    if (1e-3..1e4).contains(&magnitude) {
        let text = format!("{value:.4}");
        let text = text.trim_end_matches('0').trim_end_matches('.');
        text.to_string()
    } else {
        let text = format!("{value:.2e}");
        // 1.00e-6 -> 1e-6, 2.50e-5 -> 2.5e-5
        match text.split_once('e') {
            Some((mantissa, exponent)) => {
                let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
                format!("{mantissa}e{exponent}")
            }
            None => text,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn font_registers_and_a_chart_is_written() {
        assert!(register_fonts());
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("c.png");
        Chart::new("test", "x", "y")
            .log_x()
            .series(Series::line("a", vec![(1.0, 1.0), (10.0, 2.0)]))
            .series(Series::dashed("b", vec![(1.0, 2.0), (10.0, 1.0)]))
            .series(Series::points("c", vec![(3.0, 1.5)]).with_errors(vec![0.2]))
            .write_png(&path)
            .unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        // A missing directory is created; a path under a file is an error,
        // not a panic.
        let nested = dir.path().join("missing/c.png");
        Chart::new("t", "x", "y").write_png(&nested).unwrap();
        assert!(nested.exists());
        let bad = path.join("c.png");
        assert!(Chart::new("t", "x", "y").write_png(&bad).is_err());
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(super::tick_label(9.999999999999999e-6), "1e-5");
        assert_eq!(super::tick_label(2.5e-5), "2.5e-5");
        assert_eq!(super::tick_label(0.001), "0.001");
        assert_eq!(super::tick_label(12.0), "12");
        assert_eq!(super::tick_label(0.0), "0");
    }
}
