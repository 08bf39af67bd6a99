//! PNG charts drawn with plotters' bitmap backend and a bundled font (DejaVu Sans), so that
//! they render on a fresh machine with nothing installed beyond cargo.

use crate::atomic::write_output;
use crate::OutputError;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

static FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

/// Registers the bundled font as plotters' `sans-serif` family (idempotent).
pub fn register_bundled_font() {
    REGISTER.call_once(|| {
        // The bundled file is a valid TrueType font; failure would only lose text labels.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// One line of a chart.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// `(x, y)` points.
    pub points: Vec<(f64, f64)>,
}

/// One panel of a chart.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// Lines in the panel.
    pub series: Vec<Series>,
}

/// Line colours (matplotlib's tab10).
pub(crate) const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// Maps a plotters error to [`OutputError::Draw`] naming the file.
pub fn draw_err<E: std::fmt::Debug>(path: &Path) -> impl Fn(E) -> OutputError + '_ {
    move |e| OutputError::Draw {
        path: path.display().to_string(),
        message: format!("{e:?}"),
    }
}

/// Draws a `size.0` x `size.1` picture with `draw` into an RGB buffer and writes it to `path`
/// as PNG (8-bit RGB), atomically: a failed drawing or encoding leaves no file. `draw` receives
/// the picture's root area, already on plotters' bitmap backend; the PNG is encoded by the `png`
/// crate (plotters' own encoder would pull in the whole `image` crate).
pub fn draw_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), OutputError>,
) -> Result<(), OutputError> {
    let (w, h) = size;
    let mut pixels = vec![0u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, size).into_drawing_area();
        draw(&root)?;
        root.present().map_err(draw_err(path))?;
    }
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    // Adaptive row filters, as plotters' encoder (the `image` crate) chose them: charts and
    // sections are flat colour areas, which they compress 2.4 times better than a fixed filter.
    encoder.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
    encoder
        .write_header()
        .and_then(|mut writer| writer.write_image_data(&pixels))
        .map_err(draw_err(path))?;
    write_output(path, &bytes)
}

/// Axis scales of a chart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axes {
    /// Linear `x` and `y` (time series).
    Linear,
    /// Logarithmic `x` and `y` (convergence studies); non-positive points are dropped.
    LogLog,
}

/// Draws panels side by side as log-log line charts with markers into the PNG `path`
/// (written atomically). `x_label` and `y_label` name the axes.
pub fn loglog_panels(
    path: &Path,
    panels: &[Panel],
    x_label: &str,
    y_label: &str,
) -> Result<(), OutputError> {
    line_panels(path, panels, x_label, y_label, Axes::LogLog)
}

/// Most panels side by side in one row of a chart; more wrap into further rows.
pub const PANELS_PER_ROW: usize = 3;

/// Draws panels as line charts with markers into the PNG `path` (written atomically), at most
/// [`PANELS_PER_ROW`] side by side per row, on `axes` scales. `x_label` and `y_label` name
/// the axes.
pub fn line_panels(
    path: &Path,
    panels: &[Panel],
    x_label: &str,
    y_label: &str,
    axes: Axes,
) -> Result<(), OutputError> {
    register_bundled_font();
    let cols = panels.len().clamp(1, PANELS_PER_ROW);
    let rows = panels.len().max(1).div_ceil(cols);
    let width = 520 * cols as u32;
    let keep = |&(x, y): &(f64, f64)| {
        x.is_finite() && y.is_finite() && (axes == Axes::Linear || (x > 0.0 && y > 0.0))
    };
    draw_png(path, (width, 480 * rows as u32), |root| {
        root.fill(&WHITE).map_err(draw_err(path))?;
        let areas = root.split_evenly((rows, cols));
        for (panel, area) in panels.iter().zip(areas.iter()) {
            let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
            for &(x, y) in panel
                .series
                .iter()
                .flat_map(|s| s.points.iter())
                .filter(|p| keep(p))
            {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
            if x0 > x1 {
                return Err(OutputError::NoData(path.display().to_string()));
            }
            let mut builder = ChartBuilder::on(area);
            builder
                .caption(&panel.title, ("sans-serif", 18))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(64);
            match axes {
                Axes::LogLog => {
                    let mut chart = builder
                        .build_cartesian_2d(
                            (x0 / 1.3..x1 * 1.3).log_scale(),
                            (y0 / 2.0..y1 * 2.0).log_scale(),
                        )
                        .map_err(draw_err(path))?;
                    chart
                        .configure_mesh()
                        .x_desc(x_label)
                        .y_desc(y_label)
                        .y_label_formatter(&|v| format!("{v:.0e}"))
                        .x_label_formatter(&|v| format!("{v:.3}"))
                        .draw()
                        .map_err(draw_err(path))?;
                    draw_series(&mut chart, panel, keep, path)?;
                }
                Axes::Linear => {
                    let pad = |a: f64, b: f64| {
                        if b > a {
                            0.05 * (b - a)
                        } else {
                            0.5 * a.abs().max(1.0)
                        }
                    };
                    let (px, py) = (pad(x0, x1), pad(y0, y1));
                    let decimals = tick_decimals(y1 - y0 + 2.0 * py);
                    let mut chart = builder
                        .build_cartesian_2d(x0 - px..x1 + px, y0 - py..y1 + py)
                        .map_err(draw_err(path))?;
                    chart
                        .configure_mesh()
                        .x_desc(x_label)
                        .y_desc(y_label)
                        .y_label_formatter(&|v| format!("{v:.*}", decimals, v = *v))
                        .draw()
                        .map_err(draw_err(path))?;
                    draw_series(&mut chart, panel, keep, path)?;
                }
            }
        }
        Ok(())
    })
}

/// Decimals of the tick labels of an axis spanning `span`: enough to tell ticks about a tenth
/// of the span apart (0 for spans of 10 and more, 2 for a span of 0.5, at most 6).
pub(crate) fn tick_decimals(span: f64) -> usize {
    if !(span.is_finite() && span > 0.0) {
        return 2;
    }
    (1.0 - span.log10().floor()).clamp(0.0, 6.0) as usize
}

/// Draws the lines, markers and legend of one panel on a chart of any `f64` axes.
fn draw_series<'a, X, Y>(
    chart: &mut ChartContext<'a, BitMapBackend<'a>, Cartesian2d<X, Y>>,
    panel: &Panel,
    keep: impl Fn(&(f64, f64)) -> bool,
    path: &Path,
) -> Result<(), OutputError>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let mut pixels: Vec<Vec<(i32, i32)>> = Vec::with_capacity(panel.series.len());
    for (k, s) in panel.series.iter().enumerate() {
        let color = COLORS[k % COLORS.len()];
        let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(|p| keep(p)).collect();
        pixels.push(pts.iter().map(|p| chart.backend_coord(p)).collect());
        chart
            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
            .map_err(draw_err(path))?
            .label(s.label.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
        if pts.len() <= 60 {
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
                .map_err(draw_err(path))?;
        }
    }
    let place = legend_position(chart.plotting_area().get_pixel_range(), panel, &pixels);
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(place)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(draw_err(path))?;
    Ok(())
}

/// The place in the plotting area (pixel ranges `area`) whose legend box would cover the least
/// of the drawn lines (`pixels`: each series' points in pixels, the segments between them
/// sampled every 3 px): the four corners, then the middles of the right, left, top and bottom
/// sides; on a tie the first in that order (lower right, upper right, upper left, lower left).
/// The box is estimated from the labels: 7 px per character plus 40 px wide, 20 px per series
/// plus 10 px high, 10 px from the frame.
fn legend_position(
    area: (std::ops::Range<i32>, std::ops::Range<i32>),
    panel: &Panel,
    pixels: &[Vec<(i32, i32)>],
) -> SeriesLabelPosition {
    let (xr, yr) = area;
    let chars = panel
        .series
        .iter()
        .map(|s| s.label.chars().count())
        .max()
        .unwrap_or(0);
    let (w, h) = (7 * chars as i32 + 40, 20 * panel.series.len() as i32 + 10);
    let (left, right) = (xr.start + 10, xr.end - 10 - w);
    let (top, bottom) = (yr.start + 10, yr.end - 10 - h);
    let (centre_x, middle) = ((xr.start + xr.end - w) / 2, (yr.start + yr.end - h) / 2);
    let places = [
        (SeriesLabelPosition::LowerRight, right, bottom),
        (SeriesLabelPosition::UpperRight, right, top),
        (SeriesLabelPosition::UpperLeft, left, top),
        (SeriesLabelPosition::LowerLeft, left, bottom),
        (SeriesLabelPosition::MiddleRight, right, middle),
        (SeriesLabelPosition::MiddleLeft, left, middle),
        (SeriesLabelPosition::UpperMiddle, centre_x, top),
        (SeriesLabelPosition::LowerMiddle, centre_x, bottom),
    ];
    let covered = |x0: i32, y0: i32| {
        let inside = |(x, y): (f64, f64)| {
            x >= x0 as f64 && x <= (x0 + w) as f64 && y >= y0 as f64 && y <= (y0 + h) as f64
        };
        let mut count = 0usize;
        for line in pixels {
            for (k, &(x, y)) in line.iter().enumerate() {
                let (x, y) = (x as f64, y as f64);
                count += inside((x, y)) as usize;
                if let Some(&(xn, yn)) = line.get(k + 1) {
                    let (dx, dy) = (xn as f64 - x, yn as f64 - y);
                    let samples = (dx.hypot(dy) / 3.0).min(1000.0) as usize;
                    for j in 1..samples {
                        let f = j as f64 / samples as f64;
                        count += inside((x + f * dx, y + f * dy)) as usize;
                    }
                }
            }
        }
        count
    };
    let mut best = (usize::MAX, SeriesLabelPosition::LowerRight);
    for (position, x0, y0) in places {
        let c = covered(x0, y0);
        if c < best.0 {
            best = (c, position);
        }
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_carry_the_decimals_the_span_needs() {
        assert_eq!(tick_decimals(120.0), 0);
        assert_eq!(tick_decimals(12.0), 0);
        assert_eq!(tick_decimals(3.0), 1);
        assert_eq!(tick_decimals(0.9), 2);
        assert_eq!(tick_decimals(1e-9), 6);
        assert_eq!(tick_decimals(f64::NAN), 2);
    }

    #[test]
    fn the_legend_goes_to_the_corner_the_lines_leave_free() {
        let panel = |label: &str| Panel {
            title: "t".into(),
            series: vec![Series {
                label: label.into(),
                points: Vec::new(),
            }],
        };
        let area = (0..400, 0..300);
        // A decay from the upper left to the lower right (pixel y grows downwards).
        let decay: Vec<(i32, i32)> = (0..=40).map(|k| (10 * k, 7 * k)).collect();
        assert!(matches!(
            legend_position(area.clone(), &panel("exp(-t / tau)"), &[decay]),
            SeriesLabelPosition::UpperRight
        ));
        // A rise from the lower left to the upper right leaves the lower right free.
        let rise: Vec<(i32, i32)> = (0..=40).map(|k| (10 * k, 300 - 7 * k)).collect();
        assert!(matches!(
            legend_position(area.clone(), &panel("rise"), &[rise]),
            SeriesLabelPosition::LowerRight
        ));
        // Lines along the top and the bottom leave the middle of the right side free.
        let bands = vec![
            (0..=40).map(|k| (10 * k, 20)).collect::<Vec<_>>(),
            (0..=40).map(|k| (10 * k, 285)).collect::<Vec<_>>(),
        ];
        assert!(matches!(
            legend_position(area.clone(), &panel("band"), &bands),
            SeriesLabelPosition::MiddleRight
        ));
        // Only the segment between two far points crosses the lower right: it still counts.
        let diagonal = vec![vec![(0, 0), (400, 300)]];
        assert!(!matches!(
            legend_position(area, &panel("d"), &diagonal),
            SeriesLabelPosition::LowerRight
        ));
    }

    #[test]
    fn charts_render_and_empty_ones_are_errors() {
        let dir = std::env::temp_dir().join(format!("fsw-chart-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let panel = Panel {
            title: "t".into(),
            series: vec![Series {
                label: "a".into(),
                points: (0..100)
                    .map(|k| (k as f64 * 0.01, (k as f64 * 0.1).sin()))
                    .collect(),
            }],
        };
        let p = dir.join("lin.png");
        line_panels(
            &p,
            std::slice::from_ref(&panel),
            "time (s)",
            "y",
            Axes::Linear,
        )
        .unwrap();
        assert_eq!(&std::fs::read(&p).unwrap()[1..4], b"PNG");
        // a sine has non-positive values: the log chart keeps the positive ones
        loglog_panels(&dir.join("log.png"), std::slice::from_ref(&panel), "x", "y").unwrap();
        let empty = Panel {
            title: "e".into(),
            series: vec![],
        };
        assert!(matches!(
            line_panels(&dir.join("e.png"), &[empty], "x", "y", Axes::Linear),
            Err(OutputError::NoData(_))
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
