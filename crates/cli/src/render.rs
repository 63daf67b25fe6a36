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

/// The map as map_saver shades it (`maps::map_picture`: occupied black, free white, unknown
/// grey), in colour for drawing on.
pub fn map_image(grid: &OccupancyGrid) -> RgbImage {
    image::DynamicImage::ImageLuma8(sensor_models::maps::map_picture(grid)).to_rgb8()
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

/// The localization picture: the map around the logged path, the true path (green), the
/// estimated path (red) and a few particle clouds along the way (blue), cells scaled up so that
/// the picture's longer side is about 1600 pixels. A path ending in `.svg` gets an SVG (the map
/// embedded as a PNG, the paths and particles as vectors); any other a PNG.
pub fn plot_localization(
    grid: &OccupancyGrid,
    truth: &[sensor_models::maps::Pose2],
    estimate: &[sensor_models::maps::Pose2],
    clouds: &[Vec<sensor_models::maps::Pose2>],
    flagged: &[sensor_models::maps::Pose2],
    path: &Path,
) -> Result<(), CliError> {
    let svg = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("svg"));
    // Framed on the true path, or on the estimate where there is no truth.
    let picture = LocalizationPicture::new(grid, if truth.is_empty() { estimate } else { truth });
    if !svg {
        return picture.png(truth, estimate, clouds, flagged, path);
    }
    let mut png = std::io::Cursor::new(Vec::new());
    picture
        .map
        .write_to(&mut png, image::ImageFormat::Png)
        .map_err(|e| CliError::Image {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    let (pw, ph) = picture.map.dimensions();
    let mut text = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{pw}\" height=\"{ph}\" viewBox=\"0 0 {pw} {ph}\">\n\
         <image width=\"{pw}\" height=\"{ph}\" href=\"data:image/png;base64,{}\"/>\n",
        base64(png.get_ref())
    );
    for (poses, colour, name) in [
        (truth, "#14a028", "true path"),
        (estimate, "#dc1e1e", "estimate"),
    ] {
        let points: Vec<String> = poses
            .iter()
            .map(|p| {
                let (x, y) = picture.pixel(p.x, p.y);
                format!("{x:.1},{y:.1}")
            })
            .collect();
        text.push_str(&format!(
            "<polyline fill=\"none\" stroke=\"{colour}\" stroke-width=\"2\" points=\"{}\"><title>{name}</title></polyline>\n",
            points.join(" ")
        ));
    }
    text.push_str("<g fill=\"#285adc\"><title>particles</title>\n");
    for p in clouds.iter().flatten() {
        let (x, y) = picture.pixel(p.x, p.y);
        text.push_str(&format!(
            "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"1.5\"/>\n"
        ));
    }
    text.push_str("</g>\n<g fill=\"none\" stroke=\"#f08c00\" stroke-width=\"2\"><title>estimates the filter flagged as possibly lost (reliability below 0.984)</title>\n");
    for p in flagged {
        let (x, y) = picture.pixel(p.x, p.y);
        text.push_str(&format!("<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"4\"/>\n"));
    }
    text.push_str("</g>\n</svg>\n");
    crate::input::write_text(path, &text)
}

/// Standard base64 (RFC 4648, with padding).
fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = u32::from(b[0]) << 16 | u32::from(b[1]) << 8 | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(char::from(ALPHABET[(n >> (18 - 6 * k)) as usize & 63]));
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// The map crop and pixel mapping of a localization picture.
struct LocalizationPicture<'a> {
    grid: &'a OccupancyGrid,
    map: RgbImage,
    c0: usize,
    r0: usize,
    scale: usize,
}

impl<'a> LocalizationPicture<'a> {
    fn new(grid: &'a OccupancyGrid, truth: &[sensor_models::maps::Pose2]) -> Self {
        let g = grid.geometry();
        let margin = 2.0;
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for p in truth {
            x0 = x0.min(p.x - margin);
            y0 = y0.min(p.y - margin);
            x1 = x1.max(p.x + margin);
            y1 = y1.max(p.y + margin);
        }
        let (c0, r0) = {
            let [u, v] = g.world_to_grid(x0, y0);
            (u, v)
        };
        let (c1, r1) = {
            let [u, v] = g.world_to_grid(x1, y1);
            (u, v)
        };
        let (w, h) = (g.width() as f64, g.height() as f64);
        let c0 = c0.floor().clamp(0.0, w - 1.0) as usize;
        let r0 = r0.floor().clamp(0.0, h - 1.0) as usize;
        let c1 = c1.ceil().clamp(1.0, w) as usize;
        let r1 = r1.ceil().clamp(1.0, h) as usize;
        let (cols, rows) = (c1.saturating_sub(c0).max(1), r1.saturating_sub(r0).max(1));
        let scale = (1600 / cols.max(rows)).clamp(1, 8);
        let (pw, ph) = ((cols * scale) as u32, (rows * scale) as u32);
        let map = RgbImage::from_fn(pw, ph, |x, y| {
            let col = c0 + x as usize / scale;
            let row = r0 + (ph - 1 - y) as usize / scale;
            match grid.state(col.min(g.width() - 1), row.min(g.height() - 1)) {
                CellState::Occupied => Rgb([0, 0, 0]),
                CellState::Free => Rgb([254, 254, 254]),
                CellState::Unknown => Rgb([205, 205, 205]),
            }
        });
        Self {
            grid,
            map,
            c0,
            r0,
            scale,
        }
    }

    /// The picture's pixel of a world point.
    fn pixel(&self, x: f64, y: f64) -> (f64, f64) {
        let [u, v] = self.grid.geometry().world_to_grid(x, y);
        let ph = f64::from(self.map.height());
        let px = (u - self.c0 as f64) * self.scale as f64;
        let py = ph - 1.0 - (v - self.r0 as f64) * self.scale as f64;
        (px, py)
    }

    /// The picture as a PNG, the paths and clouds drawn into the map.
    fn png(
        &self,
        truth: &[sensor_models::maps::Pose2],
        estimate: &[sensor_models::maps::Pose2],
        clouds: &[Vec<sensor_models::maps::Pose2>],
        flagged: &[sensor_models::maps::Pose2],
        path: &Path,
    ) -> Result<(), CliError> {
        let mut img = self.map.clone();
        let (pw, ph) = img.dimensions();
        let scale = self.scale;
        let resolution = self.grid.geometry().resolution();
        let dot = |img: &mut RgbImage, x: f64, y: f64, colour: Rgb<u8>, radius: i64| {
            let (px, py) = self.pixel(x, y);
            for dx in -radius..=radius {
                for dy in -radius..=radius {
                    let (qx, qy) = (px.round() as i64 + dx, py.round() as i64 + dy);
                    if qx >= 0 && qy >= 0 && qx < i64::from(pw) && qy < i64::from(ph) {
                        img.put_pixel(qx as u32, qy as u32, colour);
                    }
                }
            }
        };
        let polyline = |img: &mut RgbImage, poses: &[sensor_models::maps::Pose2], colour| {
            for pair in poses.windows(2) {
                let steps = ((pair[1].x - pair[0].x).hypot(pair[1].y - pair[0].y) / resolution
                    * scale as f64)
                    .ceil()
                    .clamp(1.0, 10_000.0) as usize;
                for s in 0..=steps {
                    let t = s as f64 / steps as f64;
                    let x = pair[0].x + t * (pair[1].x - pair[0].x);
                    let y = pair[0].y + t * (pair[1].y - pair[0].y);
                    dot(img, x, y, colour, 1);
                }
            }
        };
        polyline(&mut img, truth, Rgb([20, 160, 40]));
        polyline(&mut img, estimate, Rgb([220, 30, 30]));
        // The clouds on top: each particle a 3 x 3 dot.
        for cloud in clouds {
            for p in cloud {
                dot(&mut img, p.x, p.y, Rgb([40, 90, 220]), 1);
            }
        }
        // The estimates the filter flagged as lost: orange 7 x 7 dots.
        for p in flagged {
            dot(&mut img, p.x, p.y, Rgb([240, 140, 0]), 3);
        }
        save(&img, path)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn base64_matches_rfc_4648() {
        // RFC 4648, section 10.
        for (raw, encoded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(super::base64(raw.as_bytes()), encoded);
        }
    }
}
