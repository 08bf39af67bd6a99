//! The tracer-path picture: the paths of the seeded particles ([`crate::tracers`]) in plan
//! (`x`, `y`) and, in 3-D, in side view (`x`, `z`), coloured by the joint side they started on,
//! with the probe's outline at the end of the run. Written atomically.

use crate::scene::JointSide;
use mps_io::chart::{draw_err, draw_png, register_bundled_font};
use mps_io::OutputError;
use nalgebra::Vector3;
use plotters::prelude::*;
use std::path::Path;

/// Colour of material that started on the advancing side (red) in the tracer pictures.
pub const ADVANCING_COLOUR: RGBColor = RGBColor(214, 39, 40);
/// Colour of material that started on the retreating side (blue) in the tracer pictures.
pub const RETREATING_COLOUR: RGBColor = RGBColor(31, 119, 180);
/// Colour of the tool's particles in the tracer sections.
pub const TOOL_COLOUR: RGBColor = RGBColor(120, 120, 120);
/// Colour of the plate's rigid edges in the tracer sections.
pub const EDGE_COLOUR: RGBColor = RGBColor(60, 60, 60);

/// One tracer's path: the side it started on and its positions (m).
#[derive(Debug, Clone, PartialEq)]
pub struct TracerPath {
    /// Joint side at `t = 0`.
    pub side: JointSide,
    /// Positions (m), in time order.
    pub points: Vec<Vector3<f64>>,
}

/// What to draw in the tracer-path picture.
#[derive(Debug, Clone, Copy)]
pub struct TracerPicture<'a> {
    /// Title.
    pub title: &'a str,
    /// The paths.
    pub paths: &'a [TracerPath],
    /// The probe's outline in plan: centre `(x, y)` (m) and radius (m) at the end.
    pub probe: (f64, f64, f64),
    /// Whether to draw the side view (`x`, `z`) beside the plan (3-D).
    pub side_view: bool,
}

/// Smallest span (m) of a tracer-path panel's axes.
const MIN_SPAN: f64 = 2e-3;

fn colour(side: JointSide) -> RGBColor {
    match side {
        JointSide::Advancing => ADVANCING_COLOUR,
        JointSide::Retreating => RETREATING_COLOUR,
    }
}

/// Renders the tracer paths into the PNG `path` (atomically): a dot at the start, the path,
/// a ring at the end; the probe outline in the plan view.
pub fn render_tracer_paths(path: &Path, pic: &TracerPicture<'_>) -> Result<(), OutputError> {
    let finite = |p: &Vector3<f64>| p.iter().all(|v| v.is_finite());
    let all: Vec<&Vector3<f64>> = pic
        .paths
        .iter()
        .flat_map(|t| t.points.iter())
        .filter(|p| finite(p))
        .collect();
    if all.is_empty() {
        return Err(OutputError::NoData(path.display().to_string()));
    }
    register_bundled_font();
    let (cx, cy, r) = pic.probe;
    let bounds = |f: &dyn Fn(&Vector3<f64>) -> f64, extra: &[f64]| {
        let (lo, hi) = all
            .iter()
            .map(|p| f(p))
            .chain(extra.iter().copied())
            .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
        // At least 2 mm across, so that sub-spacing wiggles do not fill the panel.
        let (lo, hi) = if hi - lo < MIN_SPAN {
            let c = 0.5 * (lo + hi);
            (c - 0.5 * MIN_SPAN, c + 0.5 * MIN_SPAN)
        } else {
            (lo, hi)
        };
        let pad = 0.08 * (hi - lo);
        ((lo - pad) * 1e3, (hi + pad) * 1e3)
    };
    let (x0, x1) = bounds(&|p| p.x, &[cx - r, cx + r]);
    let (y0, y1) = bounds(&|p| p.y, &[cy - r, cy + r]);
    let (z0, z1) = bounds(&|p| p.z, &[]);
    let panels = if pic.side_view { 2 } else { 1 };
    let width = 560 * panels as u32;
    draw_png(path, (width, 560), |root| {
        root.fill(&WHITE).map_err(draw_err(path))?;
        let root = root
            .titled(pic.title, ("sans-serif", 18))
            .map_err(draw_err(path))?;
        let areas = root.split_evenly((1, panels));
        let views: [(&str, &str, (f64, f64), usize); 2] = [
            (
                "plan: x along the weld (mm)",
                "y across the joint (mm)",
                (y0, y1),
                1,
            ),
            ("side: x along the weld (mm)", "z (mm)", (z0, z1), 2),
        ];
        for (area, &(xl, yl, (v0, v1), k)) in areas.iter().zip(views.iter()) {
            let mut chart = ChartBuilder::on(area)
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(56)
                .build_cartesian_2d(x0..x1, v0..v1)
                .map_err(draw_err(path))?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc(xl)
                .y_desc(yl)
                .draw()
                .map_err(draw_err(path))?;
            let pt = |p: &Vector3<f64>| (p.x * 1e3, p[k] * 1e3);
            if k == 1 {
                let ring: Vec<(f64, f64)> = (0..=64)
                    .map(|j| {
                        let a = j as f64 / 64.0 * std::f64::consts::TAU;
                        ((cx + r * a.cos()) * 1e3, (cy + r * a.sin()) * 1e3)
                    })
                    .collect();
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        ring,
                        TOOL_COLOUR.stroke_width(2),
                    )))
                    .map_err(draw_err(path))?;
            }
            for t in pic.paths {
                let c = colour(t.side);
                let pts: Vec<(f64, f64)> = t.points.iter().filter(|p| finite(p)).map(pt).collect();
                let (Some(&first), Some(&last)) = (pts.first(), pts.last()) else {
                    continue;
                };
                chart
                    .draw_series(std::iter::once(PathElement::new(pts, c.stroke_width(1))))
                    .map_err(draw_err(path))?;
                chart
                    .draw_series([
                        Circle::new(first, 3, c.filled()),
                        Circle::new(last, 4, c.stroke_width(2)),
                    ])
                    .map_err(draw_err(path))?;
            }
            // Legend.
            for (j, (name, c)) in [
                ("started advancing", ADVANCING_COLOUR),
                ("started retreating", RETREATING_COLOUR),
            ]
            .iter()
            .enumerate()
            {
                let y = 20 + 18 * j as i32;
                area.draw(&Rectangle::new([(70, y), (84, y + 12)], c.filled()))
                    .map_err(draw_err(path))?;
                area.draw(&Text::new(*name, (90, y), ("sans-serif", 13)))
                    .map_err(draw_err(path))?;
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_render_and_empty_ones_are_refused() {
        let dir = std::env::temp_dir().join(format!("fsw-tracer-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let circle = |side, r: f64| TracerPath {
            side,
            points: (0..50)
                .map(|k| {
                    let a = k as f64 * 0.1;
                    Vector3::new(
                        0.01 + r * a.cos(),
                        0.01 + r * a.sin(),
                        0.003 - 1e-5 * k as f64,
                    )
                })
                .collect(),
        };
        let paths = [
            circle(JointSide::Advancing, 3e-3),
            circle(JointSide::Retreating, 4e-3),
        ];
        let pic = TracerPicture {
            title: "test",
            paths: &paths,
            probe: (0.01, 0.01, 2e-3),
            side_view: true,
        };
        let p = dir.join("paths.png");
        render_tracer_paths(&p, &pic).unwrap();
        assert_eq!(&std::fs::read(&p).unwrap()[1..4], b"PNG");
        let empty = TracerPicture { paths: &[], ..pic };
        assert!(matches!(
            render_tracer_paths(&p, &empty),
            Err(OutputError::NoData(_))
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
