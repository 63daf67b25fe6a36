//! Pictures of maps and fields (PNG), with row 0 of the grid at the bottom of the picture.

use std::path::Path;

use image::{Rgb, RgbImage};
use sensor_models::maps::{CellState, DistanceField, OccupancyGrid};

use crate::error::CliError;

/// Encodes a PNG in memory, then writes it atomically (a temporary file renamed into place).
pub fn save(img: &RgbImage, path: &Path) -> Result<(), CliError> {
    let mut png = std::io::Cursor::new(Vec::new());
    img.write_to(&mut png, image::ImageFormat::Png)
        .map_err(|e| CliError::Image {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    sensor_models::core::write_atomically(path, png.get_ref()).map_err(|e| CliError::io(path, e))
}

/// The map as map_saver shades it: occupied black, free white, unknown grey.
pub fn map_image(grid: &OccupancyGrid) -> RgbImage {
    let (w, h) = (grid.width(), grid.height());
    RgbImage::from_fn(w as u32, h as u32, |x, y| {
        let row = h - 1 - y as usize;
        match grid.state(x as usize, row) {
            CellState::Occupied => Rgb([0, 0, 0]),
            CellState::Free => Rgb([254, 254, 254]),
            CellState::Unknown => Rgb([205, 205, 205]),
        }
    })
}

/// Writes the map picture.
pub fn save_map_png(grid: &OccupancyGrid, path: &Path) -> Result<(), CliError> {
    save(&map_image(grid), path)
}

/// A perceptually ordered colour ramp (dark blue -> teal -> yellow), t in [0, 1].
pub fn ramp(t: f64) -> Rgb<u8> {
    const STOPS: [[f64; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        1.0
    };
    let s = t * (STOPS.len() - 1) as f64;
    let i = (s.floor() as usize).min(STOPS.len() - 2);
    let f = s - i as f64;
    let c = |k: usize| (STOPS[i][k] + f * (STOPS[i + 1][k] - STOPS[i][k])).round() as u8;
    Rgb([c(0), c(1), c(2)])
}

/// Writes the distance field picture: obstacles black, distance on the colour ramp.
pub fn save_distance_png(field: &DistanceField, path: &Path) -> Result<(), CliError> {
    let g = field.geometry();
    let (w, h) = (g.width(), g.height());
    let max = f64::from(field.max_finite()).max(1e-9);
    let img = RgbImage::from_fn(w as u32, h as u32, |x, y| {
        let d = f64::from(field.get(x as usize, h - 1 - y as usize));
        if d == 0.0 {
            Rgb([0, 0, 0])
        } else {
            ramp(d / max)
        }
    });
    save(&img, path)
}

/// The picture of chapter 6's beam model demo (Fig. 6.3 style): the mixture density over
/// `z in [0, max_range)` with `z*` marked, each weighted component, and the max-range
/// probability as a spike at `max_range`, as an SVG.
pub fn plot_beam_density(
    model: &sensor_models::beam::BeamModel,
    z_star: f64,
    path: &Path,
) -> Result<(), CliError> {
    use plotters::prelude::*;
    let err = |e: &dyn std::fmt::Display| CliError::Image {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let p = *model.params();
    let n = 2000;
    let zs: Vec<f64> = (0..n).map(|i| p.max_range * i as f64 / n as f64).collect();
    let comps: Vec<_> = zs.iter().map(|&z| model.components(z, z_star)).collect();
    let top = comps
        .iter()
        .map(|c| c.total())
        .fold(0.0f64, f64::max)
        .max(p.z_max)
        * 1.1;
    // Drawn into memory, then written atomically: a failed plot leaves no partial SVG.
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (800, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "beam model: z* = {z_star} m, z_hit {} z_short {} z_max {} z_rand {}",
                    p.z_hit, p.z_short, p.z_max, p.z_rand
                ),
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(56)
            .build_cartesian_2d(0.0..p.max_range * 1.02, 0.0..top)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("measurement z (m)")
            .y_desc("p(z | z*)")
            .draw()
            .map_err(|e| err(&e))?;
        type Pick = fn(&sensor_models::beam::Components) -> f64;
        let series: [(&str, RGBColor, Pick); 4] = [
            ("z_hit p_hit", RGBColor(31, 119, 180), |c| c.hit),
            ("z_short p_short", RGBColor(255, 127, 14), |c| c.short),
            ("z_rand p_rand", RGBColor(44, 160, 44), |c| c.rand),
            ("mixture", BLACK, |c| c.total()),
        ];
        for (name, colour, f) in series {
            let style = if name == "mixture" {
                colour.stroke_width(2)
            } else {
                colour.stroke_width(1)
            };
            chart
                .draw_series(LineSeries::new(
                    zs.iter().zip(&comps).map(|(&z, c)| (z, f(c))),
                    style,
                ))
                .map_err(|e| err(&e))?
                .label(name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour));
        }
        let red = RGBColor(214, 39, 40);
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(p.max_range, 0.0), (p.max_range, p.z_max)],
                red.stroke_width(3),
            )))
            .map_err(|e| err(&e))?
            .label(format!("P(z = max_range) = z_max = {}", p.z_max))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], red));
        let grey = RGBColor(120, 120, 120);
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(z_star, 0.0), (z_star, top)],
                grey.stroke_width(1),
            )))
            .map_err(|e| err(&e))?
            .label("z*")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], grey));
        finish_chart(chart, &root).map_err(|e| err(&e))?;
    }
    crate::input::write_text(path, &svg)?;
    Ok(())
}

/// Draws a chart's legend and completes its drawing area (the SVG text).
fn finish_chart<'a, DB, X, Y>(
    mut chart: plotters::chart::ChartContext<'a, DB, plotters::coord::cartesian::Cartesian2d<X, Y>>,
    root: &plotters::drawing::DrawingArea<DB, plotters::coord::Shift>,
) -> Result<(), String>
where
    DB: plotters::prelude::DrawingBackend + 'a,
    X: plotters::coord::ranged1d::Ranged,
    Y: plotters::coord::ranged1d::Ranged,
{
    use plotters::prelude::*;
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
}

/// The book's Fig. 6.4 picture: a histogram (as a density) of the readings whose expected range
/// lies within `window` metres of `z_star`, each shifted by `z_star - z*` so that they share one
/// expected range, with the learned density at `z_star` over it, and the share of max-range
/// readings as a spike at max range.
pub fn plot_beam_fit(
    model: &sensor_models::beam::BeamModel,
    pairs: &[[f64; 2]],
    z_star: f64,
    window: f64,
    path: &Path,
) -> Result<usize, CliError> {
    use plotters::prelude::*;
    let err = |e: &dyn std::fmt::Display| CliError::Image {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let p = *model.params();
    let chosen: Vec<f64> = pairs
        .iter()
        .filter(|[_, zs]| (zs - z_star).abs() <= window)
        .map(|&[z, zs]| {
            if z >= p.max_range {
                z
            } else {
                (z - zs + z_star).clamp(0.0, p.max_range * (1.0 - 1e-12))
            }
        })
        .collect();
    let bins = 400usize;
    let width = p.max_range / bins as f64;
    let mut counts = vec![0usize; bins];
    let mut at_max = 0usize;
    for &z in &chosen {
        if z >= p.max_range {
            at_max += 1;
        } else {
            counts[((z / width) as usize).min(bins - 1)] += 1;
        }
    }
    let total = chosen.len().max(1) as f64;
    let heights: Vec<f64> = counts.iter().map(|&c| c as f64 / (total * width)).collect();
    let n = 2000;
    let curve: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let z = p.max_range * i as f64 / n as f64;
            (z, model.density(z, z_star))
        })
        .collect();
    let top = heights
        .iter()
        .copied()
        .chain(curve.iter().map(|c| c.1))
        .fold(0.0f64, f64::max)
        * 1.1;
    // Drawn into memory, then written atomically: a failed plot leaves no partial SVG.
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (800, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "{} readings with z* in {:.2} +- {window} m (shifted to z*), learned density at z* = {z_star}",
                chosen.len(),
                z_star
            ),
            ("sans-serif", 17),
        )
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..p.max_range * 1.02, 0.0..top.max(1e-9))
        .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("measurement z (m)")
            .y_desc("density")
            .draw()
            .map_err(|e| err(&e))?;
        let bar = RGBColor(158, 202, 225);
        chart
            .draw_series(heights.iter().enumerate().map(|(i, &hgt)| {
                let x0 = i as f64 * width;
                Rectangle::new([(x0, 0.0), (x0 + width, hgt)], bar.filled())
            }))
            .map_err(|e| err(&e))?
            .label("measured readings (histogram)")
            .legend(move |(x, y)| Rectangle::new([(x, y - 4), (x + 18, y + 4)], bar.filled()));
        chart
            .draw_series(LineSeries::new(curve, BLACK.stroke_width(2)))
            .map_err(|e| err(&e))?
            .label("learned p(z | z*)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK));
        let red = RGBColor(214, 39, 40);
        let share = at_max as f64 / total;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(p.max_range, 0.0), (p.max_range, share.min(top))],
                red.stroke_width(3),
            )))
            .map_err(|e| err(&e))?
            .label(format!(
                "max-range share {share:.3} (learned z_max {:.3})",
                p.z_max
            ))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], red));
        finish_chart(chart, &root).map_err(|e| err(&e))?;
    }
    crate::input::write_text(path, &svg)?;
    Ok(chosen.len())
}
