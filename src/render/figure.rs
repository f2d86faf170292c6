//! Drawing: maps with a colour bar and 1D profiles, into PNG files (plotters into an RGB
//! buffer, encoded by `png`, written to a temporary file and renamed).

use super::{Map, RenderError, finite_range, tick};
use grsph_io::Snapshot;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Registers the compiled-in DejaVu font (no system fonts are needed) once per process.
pub fn init_fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // Registration only fails for invalid font bytes, impossible for the bundled font.
        if plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
            .is_err()
        {
            eprintln!("grsph: warning: could not register the DejaVu font; plots may lack text");
        }
    });
}

/// The 9-step viridis colour map (van der Walt & Smith 2015, matplotlib's default), linearly
/// interpolated between its steps.
const VIRIDIS: [(u8, u8, u8); 9] = [
    (0x44, 0x01, 0x54),
    (0x47, 0x2d, 0x7b),
    (0x3b, 0x52, 0x8b),
    (0x2c, 0x72, 0x8e),
    (0x21, 0x91, 0x8c),
    (0x28, 0xae, 0x80),
    (0x5e, 0xc9, 0x62),
    (0xad, 0xdc, 0x30),
    (0xfd, 0xe7, 0x25),
];

/// The colour of t in [0, 1] (values outside take the end colours).
fn colour(t: f64) -> RGBColor {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (VIRIDIS.len() - 1) as f64;
    let i = (x as usize).min(VIRIDIS.len() - 2);
    let f = x - i as f64;
    let mix = |a: u8, b: u8| (f64::from(a) * (1.0 - f) + f64::from(b) * f).round() as u8;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Pixels without data (a weighted projection through empty space).
const NO_DATA: RGBColor = RGBColor(150, 150, 150);

fn err(path: &Path, e: impl ToString) -> RenderError {
    RenderError::Write {
        path: path.to_owned(),
        message: e.to_string(),
    }
}

/// Encodes an RGB buffer as PNG into `path` via a temporary file.
fn write_png(path: &Path, rgb: &[u8], w: u32, h: u32) -> Result<(), RenderError> {
    let tmp = path.with_extension("png.tmp");
    let file = std::fs::File::create(&tmp).map_err(|e| err(&tmp, e))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().map_err(|e| err(&tmp, e))?;
    writer.write_image_data(rgb).map_err(|e| err(&tmp, e))?;
    writer.finish().map_err(|e| err(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| err(path, e))
}

fn title_lines<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<(), String> {
    for (k, line) in title.lines().enumerate() {
        root.draw_text(
            line,
            &("sans-serif", if k == 0 { 19 } else { 16 })
                .into_font()
                .color(&BLACK),
            (14, 8 + 24 * k as i32),
        )
        .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// The colour scale: value to t in [0, 1].
struct ColourScale {
    lo: f64,
    hi: f64,
    log: bool,
}

impl ColourScale {
    fn new(values: &[f64], log: bool) -> Result<Self, RenderError> {
        let (lo, hi) = finite_range(values);
        if lo.is_nan() {
            return Err(RenderError::Snapshot(
                "no pixel of the map has data (is the view away from the particles?)".into(),
            ));
        }
        if log {
            if !(hi > 0.0) {
                return Err(super::bad(
                    "scale",
                    "log",
                    format!("needs positive values; the largest pixel is {hi:e}"),
                ));
            }
            let min_pos = values
                .iter()
                .filter(|v| **v > 0.0 && v.is_finite())
                .fold(f64::INFINITY, |a, &b| a.min(b));
            // At most 8 decades, so a few faint pixels do not wash the picture out.
            let lo = min_pos.max(hi * 1e-8);
            let lo = if lo < hi { lo } else { hi / 10.0 };
            Ok(Self { lo, hi, log })
        } else {
            // A uniform map gets a bar of relative width 1e-9 around its value.
            let pad = if hi > lo {
                0.0
            } else {
                1e-9 * lo.abs().max(1e-300)
            };
            Ok(Self {
                lo: lo - pad,
                hi: hi + pad,
                log,
            })
        }
    }

    fn t(&self, v: f64) -> f64 {
        if self.log {
            if v > 0.0 {
                (v / self.lo).ln() / (self.hi / self.lo).ln()
            } else {
                0.0
            }
        } else {
            (v - self.lo) / (self.hi - self.lo)
        }
    }
}

/// Draws a map with its colour bar into `path`.
pub(crate) fn map(m: &Map, title: &str, log: bool, path: &Path) -> Result<(), RenderError> {
    init_fonts();
    let scale = ColourScale::new(&m.values, log)?;
    let (nx, ny) = (m.nx as u32, m.ny as u32);
    // The plotting area is the map's resolution; margins hold the title, axes and colour bar
    // (a bar at least 200 pixels tall, and room for the title above a narrow map).
    let (left, top, bottom, right) = (80u32, 70u32, 55u32, 150u32);
    let (w, h) = (
        (left + nx + 20 + right).max(560),
        top + ny.max(200) + bottom,
    );
    draw_png(path, (w, h), |root| {
        draw_map(root, m, title, &scale, (left, top, bottom, nx, ny))
    })
}

/// Draws into a white RGB buffer of size (w, h) and writes it as a PNG (temporary file, then
/// rename).
fn draw_png<E: ToString>(
    path: &Path,
    (w, h): (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), E>,
) -> Result<(), RenderError> {
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        draw(&root).map_err(|e| err(path, e))?;
        root.present().map_err(|e| err(path, e))?;
    }
    write_png(path, &rgb, w, h)
}

fn draw_map<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    m: &Map,
    title: &str,
    scale: &ColourScale,
    (left, top, bottom, nx, ny): (u32, u32, u32, u32, u32),
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    title_lines(root, title)?;
    let names = ["x", "y", "z"];
    let (map_area, bar_area) = root.split_horizontally(left + nx + 20);
    let (a0, b0) = (m.corner[0], m.corner[1]);
    let (wa, wb) = (m.nx as f64 * m.pixel, m.ny as f64 * m.pixel);
    let (_, full_h) = root.dim_in_pixel();
    let mut chart = ChartBuilder::on(&map_area)
        .margin_top(top)
        .margin_right(20)
        .margin_bottom(full_h - top - ny - bottom)
        .x_label_area_size(bottom)
        .y_label_area_size(left)
        .build_cartesian_2d(a0..a0 + wa, b0..b0 + wb)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(names[m.plane[0]])
        .y_desc(names[m.plane[1]])
        .x_labels((nx as usize / 60).clamp(2, 12))
        .y_labels((ny as usize / 45).clamp(2, 12))
        .x_label_formatter(&|v| tick(*v, wa))
        .y_label_formatter(&|v| tick(*v, wb))
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| e.to_string())?;
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let (pw, ph) = (f64::from(xr.end - xr.start), f64::from(yr.end - yr.start));
    for py in yr.clone() {
        let row = ((f64::from(yr.end - 1 - py) + 0.5) / ph * m.ny as f64) as usize;
        for px in xr.clone() {
            let col = ((f64::from(px - xr.start) + 0.5) / pw * m.nx as f64) as usize;
            let v = m.values[row.min(m.ny - 1) * m.nx + col.min(m.nx - 1)];
            let c = if v.is_nan() {
                NO_DATA
            } else {
                colour(scale.t(v))
            };
            root.draw_pixel((px, py), &c).map_err(|e| e.to_string())?;
        }
    }
    // The horizon: segments with both ends inside the view.
    let inside = |p: &[f64; 2]| p[0] >= a0 && p[0] <= a0 + wa && p[1] >= b0 && p[1] <= b0 + wb;
    for seg in m.horizon.windows(2) {
        if inside(&seg[0]) && inside(&seg[1]) {
            chart
                .draw_series(LineSeries::new(
                    [(seg[0][0], seg[0][1]), (seg[1][0], seg[1][1])],
                    WHITE.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?;
        }
    }
    if !m.horizon.is_empty() {
        root.draw_text(
            "white line: event horizon",
            &("sans-serif", 13).into_font().color(&BLACK),
            (left as i32, (full_h - 16) as i32),
        )
        .map_err(|e| e.to_string())?;
    }
    // The colour bar: a column filled by value, labelled on its left.
    macro_rules! bar {
        ($yrange:expr) => {{
            let mut bar = ChartBuilder::on(&bar_area)
                .margin_top(top)
                .margin_bottom(bottom)
                .margin_right(50)
                .y_label_area_size(70)
                .build_cartesian_2d(0.0f64..1.0, $yrange)
                .map_err(|e| e.to_string())?;
            bar.configure_mesh()
                .disable_mesh()
                .disable_x_axis()
                .y_label_formatter(&|v| tick(*v, scale.hi - scale.lo))
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(|e| e.to_string())?;
            let (bx, by) = bar.plotting_area().get_pixel_range();
            let (bar_x0, _) = bar_area.get_base_pixel();
            let bh = f64::from(by.end - by.start);
            for py in by.clone() {
                let t = (f64::from(by.end - 1 - py) + 0.5) / bh;
                for px in bx.clone() {
                    bar_area
                        .draw_pixel((px - bar_x0, py), &colour(t))
                        .map_err(|e| e.to_string())?;
                }
            }
        }};
    }
    if scale.log {
        bar!((scale.lo..scale.hi).log_scale());
    } else {
        bar!(scale.lo..scale.hi);
    }
    Ok(())
}

/// Draws the 1D profiles of n, v^x and P against x into `path`, with the exact solution as a
/// line where there is one.
pub(crate) fn profile(
    snap: &Snapshot,
    title: &str,
    exact: Option<&dyn Fn(f64) -> [f64; 3]>,
    ends: Option<[f64; 2]>,
    path: &Path,
) -> Result<(), RenderError> {
    init_fonts();
    let (w, h) = (900u32, 960u32);
    draw_png(path, (w, h), |root| {
        draw_profile(root, snap, title, exact, ends)
    })
}

fn draw_profile<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    snap: &Snapshot,
    title: &str,
    exact: Option<&dyn Fn(f64) -> [f64; 3]>,
    ends: Option<[f64; 2]>,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let mut legend = match exact {
        Some(_) => format!(
            "{title}\ndots: grsph ({} particles); red line: exact Riemann solution",
            snap.len()
        ),
        None => format!("{title}\ndots: grsph ({} particles)", snap.len()),
    };
    if ends.is_some() {
        legend.push_str(
            "\ngrey dashes: the tube's initial ends, open: the gas drains into vacuum there, \
             which the Riemann solution does not include",
        );
    }
    title_lines(root, &legend)?;
    let (_, body) = root.split_vertically(if ends.is_some() { 84 } else { 60 });
    let panels = body.split_evenly((3, 1));
    let xs: Vec<f64> = snap.x.iter().map(|x| x[0]).collect();
    let (x0, x1) = finite_range(&xs);
    let pad = 0.02 * (x1 - x0).max(1e-12);
    let (x0, x1) = (x0 - pad, x1 + pad);
    let exact_x: Vec<f64> = (0..=2000)
        .map(|i| x0 + (x1 - x0) * f64::from(i) / 2000.0)
        .collect();
    let columns: [(&str, Vec<f64>); 3] = [
        ("n", snap.n.clone()),
        ("v^x", snap.v.iter().map(|v| v[0]).collect()),
        ("P", snap.p.clone()),
    ];
    for (k, (area, (label, ys))) in panels.iter().zip(columns).enumerate() {
        let curve: Vec<(f64, f64)> = match exact {
            Some(f) => exact_x.iter().map(|&x| (x, f(x)[k])).collect(),
            None => Vec::new(),
        };
        let all: Vec<f64> = ys
            .iter()
            .copied()
            .chain(curve.iter().map(|c| c.1))
            .collect();
        let (y0, y1) = finite_range(&all);
        if y0.is_nan() {
            return Err(format!("no finite value of {label} to plot"));
        }
        let pad = 0.06 * (y1 - y0).max(1e-9 * y1.abs().max(1e-300));
        let mut chart = ChartBuilder::on(area)
            .margin(10)
            .margin_right(25)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0 - pad..y1 + pad)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("x")
            .y_desc(label)
            .x_label_formatter(&|v| tick(*v, x1 - x0))
            .y_label_formatter(&|v| tick(*v, y1 - y0))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(
                xs.iter()
                    .zip(&ys)
                    .filter(|(x, y)| x.is_finite() && y.is_finite())
                    .map(|(&x, &y)| Circle::new((x, y), 2, BLUE.filled())),
            )
            .map_err(|e| e.to_string())?;
        if !curve.is_empty() {
            chart
                .draw_series(LineSeries::new(curve, RED.stroke_width(2)))
                .map_err(|e| e.to_string())?;
        }
        for x in ends.into_iter().flatten() {
            chart
                .draw_series(DashedLineSeries::new(
                    [(x, y0 - pad), (x, y1 + pad)],
                    6,
                    4,
                    RGBColor(120, 120, 120).stroke_width(1),
                ))
                .map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

/// Draws a tidal disruption's debris energy distribution (left: dM/dE against E / Delta E) and
/// fallback rate (right: dM/dt against the time since pericentre, log-log, with a t^(-5/3)
/// line through the latest point) into `path`. `spectrum` holds (E / Delta E, dM/dE in
/// M_sun per Delta E) and `curve` (days, M_sun / yr).
pub(crate) fn fallback(
    spectrum: &[(f64, f64)],
    curve: &[(f64, f64)],
    title: &str,
    path: &Path,
) -> Result<(), RenderError> {
    init_fonts();
    draw_png(path, (1400u32, 640u32), |root| {
        draw_fallback(root, spectrum, curve, title)
    })
}

fn draw_fallback<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    spectrum: &[(f64, f64)],
    curve: &[(f64, f64)],
    title: &str,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    title_lines(
        root,
        &format!(
            "{title}\nleft: the debris's specific orbital energy; right: the fallback rate it implies (Kepler's third law), grey: t^(-5/3)"
        ),
    )?;
    let (_, body) = root.split_vertically(60);
    let (left, right) = body.split_horizontally(700);
    let (x0, x1) = finite_range(&spectrum.iter().map(|p| p.0).collect::<Vec<_>>());
    let (_, y1) = finite_range(&spectrum.iter().map(|p| p.1).collect::<Vec<_>>());
    if !(x1 > x0 && y1 > 0.0) {
        return Err("no debris energies to plot".into());
    }
    let mut chart = ChartBuilder::on(&left)
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(90)
        .build_cartesian_2d(x0..x1, 0.0..1.08 * y1)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("E / Delta E  (Delta E = G M_BH R_* / r_t^2)")
        .y_desc("dM/dE  (M_sun per Delta E)")
        .x_label_formatter(&|v| tick(*v, x1 - x0))
        .y_label_formatter(&|v| tick(*v, y1))
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(LineSeries::new(
            spectrum.iter().copied(),
            BLUE.stroke_width(2),
        ))
        .map_err(|e| e.to_string())?;
    let pts: Vec<(f64, f64)> = curve
        .iter()
        .copied()
        .filter(|p| p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite())
        .collect();
    if pts.len() < 2 {
        return Ok(());
    }
    let (t0, t1) = finite_range(&pts.iter().map(|p| p.0).collect::<Vec<_>>());
    let (r0, r1) = finite_range(&pts.iter().map(|p| p.1).collect::<Vec<_>>());
    let mut chart = ChartBuilder::on(&right)
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(90)
        .build_cartesian_2d(
            (0.8 * t0..1.25 * t1).log_scale(),
            (0.5 * r0..2.0 * r1).log_scale(),
        )
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("time since pericentre (days)")
        .y_desc("dM/dt  (M_sun / yr)")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| e.to_string())?;
    let last = pts[pts.len() - 1];
    let reference: Vec<(f64, f64)> = (0..=50)
        .map(|i| {
            let t = t0 * (t1 / t0).powf(f64::from(i) / 50.0);
            (t, last.1 * (t / last.0).powf(-5.0 / 3.0))
        })
        .filter(|p| p.1 >= 0.5 * r0 && p.1 <= 2.0 * r1)
        .collect();
    chart
        .draw_series(LineSeries::new(
            reference,
            RGBColor(140, 140, 140).stroke_width(1),
        ))
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(LineSeries::new(pts.iter().copied(), RED.stroke_width(2)))
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(pts.iter().map(|&p| Circle::new(p, 3, RED.filled())))
        .map_err(|e| e.to_string())?;
    Ok(())
}
