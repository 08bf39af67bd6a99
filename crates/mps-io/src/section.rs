//! PNG pictures of a vertical cross-section coloured by a scalar field (temperature, speed),
//! optionally with in-plane velocity arrows. This is the paper's Fig. 3–6 view: the plane
//! through the tool axis along the welding direction.
//!
//! Two ways to fill the picture ([`SectionFill`]):
//!
//! - **nearest particle** (the default of the FSW pictures): the plane `y = y0` is sampled on a
//!   grid of a quarter spacing and every sample takes the value of the particle nearest to it
//!   in 3-D, if that particle lies within [`HOLE_RADIUS_OVER_L0`]` l0 = 0.95 l0`; farther
//!   samples stay white. A regular lattice of any orientation leaves no sample white (its
//!   largest empty sphere has radius `sqrt(3)/2 l0`), nor does a disordered but space-filling
//!   cloud: white is a true hole, at least `0.95 l0` from every particle. (A thin slab drawn as squares instead shows a
//!   rotated or tilted lattice as stripes of white, since its layers leave the slab.)
//! - **squares**: the particles of the slab `|y - y0| <= half_width` drawn as squares of
//!   `1.1 spacing`, which shows the particle arrangement itself (crowding, seams).

use crate::chart::{draw_err, draw_png, register_bundled_font, tick_decimals};
use crate::OutputError;
use nalgebra::Vector3;
use plotters::prelude::*;
use std::path::Path;

/// Distance, in `l0`, beyond which a point has no particle near it: a hole. It lies above the
/// largest empty sphere of a regular lattice of any orientation (`sqrt(3)/2 = 0.87` in 3-D,
/// `0.71` in 2-D) and below the `l0` at which the cell centre of a single missing particle
/// lies from its face neighbours, so one vacancy counts.
pub const HOLE_RADIUS_OVER_L0: f64 = 0.95;

/// How a section picture is filled (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SectionFill {
    /// Every sample of the plane takes the value of the nearest particle within
    /// [`HOLE_RADIUS_OVER_L0`]` spacing`; white marks a true hole.
    #[default]
    NearestParticle,
    /// The slab's particles as squares of `1.1 spacing`.
    Squares,
}

/// The plane shown, `y = y0` (m), and its slab `|y - y0| <= half_width` (m): the particles
/// drawn as squares and those carrying velocity arrows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionPlane {
    /// Plane position across the joint (m).
    pub y0: f64,
    /// Half thickness of the slab (m); `spacing / 2` picks one lattice layer.
    pub half_width: f64,
    /// Particle spacing (m).
    pub spacing: f64,
    /// How the picture is filled.
    pub fill: SectionFill,
}

/// How a section picture colours its values.
#[derive(Debug, Clone, Copy, Default)]
pub enum ColourMap<'a> {
    /// The "inferno" map ([`inferno`]) over the range, with a colour bar.
    #[default]
    Inferno,
    /// Categories: value `k` (rounded) is drawn in colour `k` of the list, with a legend of the
    /// names in place of the colour bar (e.g. the joint sides of the tracer pictures); values
    /// outside the list or NaN are drawn grey.
    Categories(&'a [(RGBColor, &'a str)]),
}

/// Colour of a value outside a [`ColourMap::Categories`] list.
const NO_CATEGORY: RGBColor = RGBColor(160, 160, 160);

impl SectionPlane {
    /// The slab of the lattice layer nearest to `y` (m) on the cell-centred lattice of spacing
    /// `l0` (layers at `(j + 1/2) l0`): centred on that layer, `0.45 l0` either side, so that
    /// exactly one layer of the undisturbed lattice is drawn even where `y` falls half-way
    /// between two layers (the joint line of a plate an even number of spacings wide).
    pub fn lattice_layer(y: f64, l0: f64) -> Self {
        let j = (y / l0 - 0.5).round();
        Self {
            y0: (j + 0.5) * l0,
            half_width: 0.45 * l0,
            spacing: l0,
            fill: SectionFill::NearestParticle,
        }
    }
}

/// The samples of a [`SectionFill::NearestParticle`] picture: a grid of `nx x nz` points of
/// step `step` (m) from `(x0, z0)` on the plane, each holding the nearest particle within the
/// spacing (`None`: a hole, or an excluded particle is nearest).
#[derive(Debug, Clone, PartialEq)]
pub struct SectionSamples {
    /// Lower-left sample (m).
    pub origin: (f64, f64),
    /// Sample step (m).
    pub step: f64,
    /// Samples along `x`.
    pub nx: usize,
    /// Samples along `z`.
    pub nz: usize,
    /// The nearest included particle of every sample, row by row (`x` fastest).
    pub nearest: Vec<Option<usize>>,
}

impl SectionSamples {
    /// Samples of the plane of `plane` over the box `[x0, x1] x [z0, z1]` (m) at a quarter
    /// spacing (module docs): the nearest particle within [`HOLE_RADIUS_OVER_L0`]`
    /// plane.spacing` in 3-D among the
    /// finite `positions`, kept when `include` allows it.
    pub fn nearest(
        positions: &[Vector3<f64>],
        include: Option<&[bool]>,
        plane: &SectionPlane,
        (x0, x1, z0, z1): (f64, f64, f64, f64),
    ) -> Self {
        let l0 = plane.spacing;
        let step = 0.25 * l0;
        let nx = (((x1 - x0) / step).ceil() as usize).max(1);
        let nz = (((z1 - z0) / step).ceil() as usize).max(1);
        let cell = |x: f64, z: f64| {
            (
                ((x - x0) / l0).floor() as i64,
                ((z - z0) / l0).floor() as i64,
            )
        };
        let mut grid: std::collections::HashMap<(i64, i64), Vec<usize>> = Default::default();
        for (i, p) in positions.iter().enumerate() {
            if p.iter().all(|v| v.is_finite()) && (p.y - plane.y0).abs() < l0 {
                grid.entry(cell(p.x, p.z)).or_default().push(i);
            }
        }
        let mut nearest = Vec::with_capacity(nx * nz);
        for kz in 0..nz {
            for kx in 0..nx {
                let (x, z) = (x0 + (kx as f64 + 0.5) * step, z0 + (kz as f64 + 0.5) * step);
                let (cx, cz) = cell(x, z);
                let mut best = ((HOLE_RADIUS_OVER_L0 * l0).powi(2), None);
                for dx in -1..=1 {
                    for dz in -1..=1 {
                        for &i in grid.get(&(cx + dx, cz + dz)).into_iter().flatten() {
                            let p = positions[i];
                            let d2 =
                                (p.x - x).powi(2) + (p.y - plane.y0).powi(2) + (p.z - z).powi(2);
                            if d2 <= best.0 {
                                best = (d2, Some(i));
                            }
                        }
                    }
                }
                nearest.push(best.1.filter(|&i| include.is_none_or(|m| m[i])));
            }
        }
        Self {
            origin: (x0, z0),
            step,
            nx,
            nz,
            nearest,
        }
    }
}

/// What to draw in a section picture.
#[derive(Debug, Clone, Copy)]
pub struct SectionImage<'a> {
    /// Title above the picture.
    pub title: &'a str,
    /// Particle positions (m).
    pub positions: &'a [Vector3<f64>],
    /// The coloured field, one value per particle.
    pub values: &'a [f64],
    /// Colour-bar label with unit, e.g. `"temperature (K)"`.
    pub label: &'a str,
    /// Colour range; `None` uses the slab's min and max.
    pub range: Option<(f64, f64)>,
    /// Velocities (m/s) for arrows of their `(x, z)` components, or `None`.
    pub velocities: Option<&'a [Vector3<f64>]>,
    /// Draw an arrow on every `arrow_every`-th slab particle (>= 1).
    pub arrow_every: usize,
    /// Whether to draw a particle at all (e.g. skip the tool); `None` draws every one.
    pub include: Option<&'a [bool]>,
    /// Labels of the horizontal (`x`) and vertical (`z`) axes, with units (mm), e.g.
    /// `["x along the weld (mm)", "z (mm)"]`; a plan view passes `y` as `z`.
    pub axis_labels: [&'a str; 2],
    /// Colour map (default inferno).
    pub colours: ColourMap<'a>,
}

/// The "inferno" colour map at `t` in `[0, 1]` (piecewise linear through 6 stops).
pub fn inferno(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 6] = [
        (0.0, 0.0, 4.0),
        (40.0, 11.0, 84.0),
        (101.0, 21.0, 110.0),
        (187.0, 55.0, 84.0),
        (249.0, 142.0, 9.0),
        (252.0, 255.0, 164.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f64;
    let k = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    let mix = |p: f64, q: f64| (p + (q - p) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Renders a section picture into the PNG `path` (written atomically).
pub fn render_section(
    path: &Path,
    img: &SectionImage<'_>,
    plane: &SectionPlane,
) -> Result<(), OutputError> {
    let n = img.positions.len();
    for (what, len) in [
        ("values", img.values.len()),
        ("velocities", img.velocities.map_or(n, <[_]>::len)),
        ("include", img.include.map_or(n, <[_]>::len)),
    ] {
        if len != n {
            return Err(OutputError::LengthMismatch {
                field: what.to_string(),
                expected: n,
                found: len,
            });
        }
    }
    let slab: Vec<usize> = (0..n)
        .filter(|&i| {
            (img.positions[i].y - plane.y0).abs() <= plane.half_width
                && img.include.is_none_or(|m| m[i])
                && img.positions[i].iter().all(|v| v.is_finite())
        })
        .collect();
    if slab.is_empty() {
        return Err(OutputError::NoData(path.display().to_string()));
    }
    // Squares slightly larger than the spacing, so that particles displaced off the lattice
    // still tile the picture without hairline gaps.
    let h = 0.55 * plane.spacing;
    let (mut x0, mut x1, mut z0, mut z1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &i in &slab {
        let p = img.positions[i];
        x0 = x0.min(p.x - h);
        x1 = x1.max(p.x + h);
        z0 = z0.min(p.z - h);
        z1 = z1.max(p.z + h);
    }
    let (lo, hi) = img.range.unwrap_or_else(|| {
        slab.iter()
            .map(|&i| img.values[i])
            .filter(|v| v.is_finite())
            .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)))
    });
    let span = if hi > lo { hi - lo } else { 1.0 };
    let colour = |v: f64| match img.colours {
        ColourMap::Inferno => inferno((v - lo) / span),
        ColourMap::Categories(c) => {
            let k = v.round();
            if k.is_finite() && k >= 0.0 && (k as usize) < c.len() {
                c[k as usize].0
            } else {
                NO_CATEGORY
            }
        }
    };
    register_bundled_font();
    let width = 1000u32;
    let plot_h = ((width as f64 - 220.0) * (z1 - z0) / (x1 - x0)).clamp(120.0, 900.0) as u32;
    let height = plot_h + 110;
    draw_png(path, (width, height), |root| {
        root.fill(&WHITE).map_err(draw_err(path))?;
        let (main, bar) = root.split_horizontally(width - 140);
        let mut chart = ChartBuilder::on(&main)
            .caption(img.title, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d(x0 * 1e3..x1 * 1e3, z0 * 1e3..z1 * 1e3)
            .map_err(draw_err(path))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(img.axis_labels[0])
            .y_desc(img.axis_labels[1])
            .draw()
            .map_err(draw_err(path))?;
        match plane.fill {
            SectionFill::Squares => {
                chart
                    .draw_series(slab.iter().map(|&i| {
                        let p = img.positions[i];
                        let c = colour(img.values[i]);
                        Rectangle::new(
                            [
                                ((p.x - h) * 1e3, (p.z - h) * 1e3),
                                ((p.x + h) * 1e3, (p.z + h) * 1e3),
                            ],
                            c.filled(),
                        )
                    }))
                    .map_err(draw_err(path))?;
            }
            SectionFill::NearestParticle => {
                let s =
                    SectionSamples::nearest(img.positions, img.include, plane, (x0, x1, z0, z1));
                let (ox, oz, d) = (s.origin.0, s.origin.1, s.step);
                chart
                    .draw_series(s.nearest.iter().enumerate().filter_map(|(k, n)| {
                        let i = (*n)?;
                        let (kx, kz) = ((k % s.nx) as f64, (k / s.nx) as f64);
                        let (a, b) = (ox + kx * d, oz + kz * d);
                        Some(Rectangle::new(
                            [(a * 1e3, b * 1e3), ((a + d) * 1e3, (b + d) * 1e3)],
                            colour(img.values[i]).filled(),
                        ))
                    }))
                    .map_err(draw_err(path))?;
            }
        }
        if let Some(vel) = img.velocities {
            let vmax = slab
                .iter()
                .map(|&i| vel[i].x.hypot(vel[i].z))
                .fold(0.0f64, f64::max);
            if vmax > 0.0 {
                // The longest arrow spans three particle spacings.
                let scale = 3.0 * plane.spacing / vmax * 1e3;
                let every = img.arrow_every.max(1);
                chart
                    .draw_series(slab.iter().step_by(every).map(|&i| {
                        let p = img.positions[i];
                        let (ax, az) = (p.x * 1e3, p.z * 1e3);
                        PathElement::new(
                            vec![(ax, az), (ax + vel[i].x * scale, az + vel[i].z * scale)],
                            RGBColor(0, 200, 255).stroke_width(1),
                        )
                    }))
                    .map_err(draw_err(path))?;
            }
        }
        if let ColourMap::Categories(cats) = img.colours {
            // Legend: a swatch and a name per category.
            bar.draw(&Text::new(img.label, (8, 40), ("sans-serif", 13)))
                .map_err(draw_err(path))?;
            for (k, (c, name)) in cats.iter().enumerate() {
                let y = 64 + 24 * k as i32;
                bar.draw(&Rectangle::new([(8, y), (26, y + 16)], c.filled()))
                    .map_err(draw_err(path))?;
                bar.draw(&Text::new(*name, (32, y + 2), ("sans-serif", 13)))
                    .map_err(draw_err(path))?;
            }
            return Ok(());
        }
        // Colour bar, its labels with the decimals its span needs (0 for kelvin, 2 for m/s).
        let decimals = tick_decimals(span);
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(40)
            .margin_bottom(50)
            .margin_right(12)
            .y_label_area_size(62)
            .caption(img.label, ("sans-serif", 13))
            .build_cartesian_2d(0.0..1.0, lo..lo + span)
            .map_err(draw_err(path))?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_labels(6)
            .y_label_formatter(&|v| format!("{v:.*}", decimals, v = *v))
            .draw()
            .map_err(draw_err(path))?;
        let steps = 100;
        cb.draw_series((0..steps).map(|k| {
            let a = lo + span * k as f64 / steps as f64;
            let b = lo + span * (k + 1) as f64 / steps as f64;
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                inferno(k as f64 / (steps - 1) as f64).filled(),
            )
        }))
        .map_err(draw_err(path))?;
        Ok(())
    })
}

#[cfg(test)]
mod tests;
