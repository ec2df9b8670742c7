//! Line charts for the paper's figures (PNG, with the data as CSV beside each), written atomically.

use std::path::Path;

use plotters::prelude::*;

use crate::error::{io_err, Error, Result};
use crate::output;

/// One curve: points, an optional band (lower, upper per point), a label.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// Optional (lower, upper) band around each point (e.g. min–max over seeds).
    pub band: Option<Vec<(f64, f64)>>,
}

impl Series {
    /// A curve without a band.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
        Series { label: label.into(), points, band: None }
    }
}

/// A chart: title, axis labels, optional fixed y range, and one panel of curves.
#[derive(Debug, Clone)]
pub struct LineChart {
    /// Title above the plot.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Fixed y range (else fitted to the data).
    pub y_range: Option<(f64, f64)>,
    /// The curves.
    pub series: Vec<Series>,
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

fn fig_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Figure { file: path.to_path_buf(), message: e.to_string() }
}

impl LineChart {
    /// A chart with no curves yet.
    pub fn new(title: impl Into<String>, x_label: impl Into<String>, y_label: impl Into<String>) -> LineChart {
        LineChart { title: title.into(), x_label: x_label.into(), y_label: y_label.into(), y_range: None, series: Vec::new() }
    }

    /// Fixes the y range.
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }

    /// Adds a curve.
    pub fn series(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }

    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let mut x = (f64::INFINITY, f64::NEG_INFINITY);
        let mut y = (f64::INFINITY, f64::NEG_INFINITY);
        for s in &self.series {
            for &(px, py) in &s.points {
                if px.is_finite() && py.is_finite() {
                    x = (x.0.min(px), x.1.max(px));
                    y = (y.0.min(py), y.1.max(py));
                }
            }
            for &(lo, hi) in s.band.iter().flatten() {
                if lo.is_finite() && hi.is_finite() {
                    y = (y.0.min(lo), y.1.max(hi));
                }
            }
        }
        if !x.0.is_finite() {
            x = (0.0, 1.0);
            y = (0.0, 1.0);
        }
        if x.1 <= x.0 {
            x.1 = x.0 + 1.0;
        }
        let y = self.y_range.unwrap_or_else(|| {
            let pad = ((y.1 - y.0) * 0.05).max(1e-3);
            (y.0 - pad, y.1 + pad)
        });
        (x, y)
    }

    /// Draws onto one drawing area (a panel).
    pub fn draw_on<DB: DrawingBackend>(&self, area: &DrawingArea<DB, plotters::coord::Shift>, file: &Path) -> Result<()> {
        navsim::render::register_font();
        let e = |err: DrawingAreaErrorKind<DB::ErrorType>| fig_err(file, err);
        let ((x0, x1), (y0, y1)) = self.ranges();
        let mut chart = ChartBuilder::on(area)
            .caption(&self.title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .label_style(("sans-serif", 13))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(e)?;
        for (i, s) in self.series.iter().enumerate() {
            let color = COLORS[i % COLORS.len()];
            if let Some(band) = &s.band {
                let mut poly: Vec<(f64, f64)> = s.points.iter().zip(band).map(|(&(x, _), &(_, hi))| (x, hi)).collect();
                poly.extend(s.points.iter().zip(band).rev().map(|(&(x, _), &(lo, _))| (x, lo)));
                chart.draw_series(std::iter::once(Polygon::new(poly, color.mix(0.18).filled()))).map_err(e)?;
            }
            chart
                .draw_series(LineSeries::new(s.points.iter().copied(), color.stroke_width(2)))
                .map_err(e)?
                .label(s.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
        }
        if self.series.iter().any(|s| !s.label.is_empty()) {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(e)?;
        }
        Ok(())
    }

    /// The chart's data as CSV: `series,x,y,lower,upper`.
    pub fn csv(&self) -> String {
        crate::output::csv_text(&["series", "x", "y", "lower", "upper"], self.csv_records())
    }

    /// The rows of [`LineChart::csv`].
    fn csv_records(&self) -> Vec<Vec<String>> {
        let mut rows = Vec::new();
        for series in &self.series {
            for (k, &(x, y)) in series.points.iter().enumerate() {
                let (lo, hi) = series.band.as_ref().map_or((String::new(), String::new()), |b| (b[k].0.to_string(), b[k].1.to_string()));
                rows.push(vec![series.label.clone(), x.to_string(), y.to_string(), lo, hi]);
            }
        }
        rows
    }
}

/// Writes panels side by side into one PNG (`width` per panel) and their data to a CSV with the
/// same stem (a `panel` column added). Both atomically.
pub fn save_panels(path: impl AsRef<Path>, panels: &[LineChart], panel_width: u32, height: u32) -> Result<()> {
    let path = path.as_ref();
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    }
    let size = (panel_width * panels.len().max(1) as u32, height);
    navsim::atomic_file::write_via_path(
        path,
        |tmp| {
            let root = BitMapBackend::new(tmp, size).into_drawing_area();
            root.fill(&WHITE).map_err(|e| fig_err(path, e))?;
            let areas = root.split_evenly((1, panels.len().max(1)));
            for (chart, area) in panels.iter().zip(areas.iter()) {
                chart.draw_on(area, path)?;
            }
            root.present().map_err(|e| fig_err(path, e))
        },
        io_err(path),
    )?;
    let rows = panels.iter().enumerate().flat_map(|(i, chart)| {
        chart.csv_records().into_iter().map(move |mut row| {
            row.insert(0, i.to_string());
            row
        })
    });
    let csv = crate::output::csv_text(&["panel", "series", "x", "y", "lower", "upper"], rows);
    let csv_path = path.with_extension("csv");
    output::write(&csv_path, csv.as_bytes()).map_err(io_err(&csv_path))
}

/// (x, y) points of a curve.
pub type Points = Vec<(f64, f64)>;

/// Mean and (min, max) band of several curves sampled at the same x values; curves that ended
/// early (a run that stopped at 100 %) are extended with their last value.
pub fn mean_and_band(curves: &[Points]) -> (Points, Points) {
    let longest = curves.iter().max_by_key(|c| c.len()).cloned().unwrap_or_default();
    let mut mean = Vec::with_capacity(longest.len());
    let mut band = Vec::with_capacity(longest.len());
    for (k, &(x, _)) in longest.iter().enumerate() {
        let ys: Vec<f64> = curves.iter().filter_map(|c| c.get(k).or(c.last()).map(|p| p.1)).collect();
        let m = ys.iter().sum::<f64>() / ys.len().max(1) as f64;
        let lo = ys.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = ys.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        mean.push((x, m));
        band.push((lo, hi));
    }
    (mean, band)
}

/// The mean of several runs' curves with a 95 % bootstrap CI of the mean at each x (2 000
/// resamples over the runs, seeded by `seed`); a run that stopped early keeps its last value, as
/// in [`mean_and_band`].
pub fn mean_and_ci_band(curves: &[Points], seed: u64) -> (Points, Points) {
    let longest = curves.iter().max_by_key(|c| c.len()).cloned().unwrap_or_default();
    let mut mean = Vec::with_capacity(longest.len());
    let mut band = Vec::with_capacity(longest.len());
    for (k, &(x, _)) in longest.iter().enumerate() {
        let ys: Vec<f64> = curves.iter().filter_map(|c| c.get(k).or(c.last()).map(|p| p.1)).collect();
        let ci = rlstats::stratified_bootstrap_ci(std::slice::from_ref(&ys), rlstats::Aggregate::Mean.statistic(), 2_000, 0.95, seed);
        let m = ys.iter().sum::<f64>() / ys.len().max(1) as f64;
        mean.push((x, m));
        band.push(ci.map_or((m, m), |c| (c.lo, c.hi)));
    }
    (mean, band)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ci_band_lies_inside_the_min_max_band_and_around_the_mean() {
        let curves: Vec<Points> = (0..8).map(|r| vec![(30.0, r as f64 / 8.0), (40.0, 1.0)]).collect();
        let (mean, band) = mean_and_ci_band(&curves, 0);
        let (_, minmax) = mean_and_band(&curves);
        assert!(band[0].0 >= minmax[0].0 && band[0].1 <= minmax[0].1 && band[0].0 < mean[0].1 && mean[0].1 < band[0].1, "{band:?}");
        assert!(band[0].1 - band[0].0 < minmax[0].1 - minmax[0].0, "a CI of the mean is narrower than the spread of the runs");
        assert_eq!(band[1], (1.0, 1.0), "no spread, no band");
    }

    #[test]
    fn mean_band_extends_runs_that_stopped() {
        let a = vec![(30.0, 0.0), (40.0, 0.5), (50.0, 1.0)];
        let b = vec![(30.0, 1.0)];
        let (mean, band) = mean_and_band(&[a, b]);
        assert_eq!(mean, vec![(30.0, 0.5), (40.0, 0.75), (50.0, 1.0)]);
        assert_eq!(band[1], (0.5, 1.0));
    }

    #[test]
    fn panels_write_png_and_csv() {
        let dir = std::env::temp_dir().join(format!("mapless-fig-{}", std::process::id()));
        let chart = LineChart::new("t", "x", "y").y_range(0.0, 1.0).series(Series::new("a", vec![(0.0, 0.1), (1.0, 0.9)]));
        save_panels(dir.join("f.png"), &[chart.clone(), chart], 400, 300).unwrap();
        assert_eq!(&std::fs::read(dir.join("f.png")).unwrap()[1..4], b"PNG");
        let csv = std::fs::read_to_string(dir.join("f.csv")).unwrap();
        assert!(csv.starts_with("panel,series,x,y") && csv.contains("1,a,1,0.9"));
        std::fs::remove_dir_all(dir).unwrap();
    }
}
