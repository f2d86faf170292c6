//! PNG plots (plotters, with the DejaVu font compiled in so that no system fonts are needed).

use plotters::prelude::*;
use std::path::Path;

/// How a series is drawn.
#[derive(Clone, Copy)]
pub(crate) enum Style {
    /// A solid line.
    Line,
    /// Small filled circles.
    Dots,
    /// A solid line with a marker at every point.
    LineDots,
    /// A thick black dashed line (e.g. a Pareto front), not taking a colour.
    Front,
}

/// One series of a panel.
pub(crate) struct Series {
    pub(crate) label: String,
    pub(crate) points: Vec<(f64, f64)>,
    pub(crate) style: Style,
}

/// One chart of a figure.
pub(crate) struct Panel {
    pub(crate) title: String,
    pub(crate) x_label: String,
    pub(crate) y_label: String,
    pub(crate) log_y: bool,
    /// Logarithmic x axis (default false).
    pub(crate) log_x: bool,
    pub(crate) series: Vec<Series>,
}

const COLOURS: [RGBColor; 12] = [
    RGBColor(0, 0, 0),
    RGBColor(188, 189, 34),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(0, 90, 50),
    RGBColor(214, 39, 40),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(23, 190, 207),
];

/// A short axis label: no trailing zeros, exponent form outside [1e-3, 1e5).
fn short(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 1e-3 && v.abs() < 1e5 {
        let s = format!("{:.4}", v);
        let s = s.trim_end_matches('0').trim_end_matches('.');
        // Keep three significant digits for values below 1.
        if v.abs() < 1.0 {
            format!("{:.3}", v)
                .trim_end_matches('0')
                .trim_end_matches('.')
                .to_owned()
        } else {
            s.to_owned()
        }
    } else {
        format!("{v:.0e}")
    }
}

/// Registers the compiled-in font once (shared with `grsph render`).
pub(crate) fn init_fonts() {
    grsph::render::init_fonts();
}

fn range(vals: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (if log { 1e-3 } else { 0.0 }, 1.0);
    }
    if log {
        (lo / 2.0, hi * 2.0)
    } else {
        let pad = 0.05 * (hi - lo).max(1e-12 * hi.abs().max(1.0));
        (lo - pad, hi + pad)
    }
}

/// Draws `panels` side by side (columns) into a PNG of height 420 and width 520 per panel.
pub(crate) fn figure(path: &Path, panels: &[Panel]) -> Result<(), String> {
    let width = 520 * panels.len() as u32;
    let root = BitMapBackend::new(path, (width, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let areas = root.split_evenly((1, panels.len()));
    for (area, panel) in areas.iter().zip(panels) {
        draw_panel(area, panel)?;
    }
    root.present()
        .map_err(|e| format!("{}: {e}", path.display()))
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    p: &Panel,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let (x0, x1) = range(
        p.series.iter().flat_map(|s| s.points.iter().map(|q| q.0)),
        p.log_x,
    );
    let (y0, y1) = range(
        p.series.iter().flat_map(|s| s.points.iter().map(|q| q.1)),
        p.log_y,
    );
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(&p.title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(62);
    macro_rules! body {
        ($chart:ident) => {{
            $chart
                .configure_mesh()
                .x_labels(if p.log_x { 8 } else { 10 })
                .x_label_formatter(&|v| short(*v))
                .y_label_formatter(&|v| short(*v))
                .x_desc(p.x_label.as_str())
                .y_desc(p.y_label.as_str())
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(|e| e.to_string())?;
            for (k, s) in p.series.iter().enumerate() {
                // Curves with markers skip black, which marks the front.
                let c = match s.style {
                    Style::LineDots => COLOURS[(k + 1) % COLOURS.len()],
                    _ => COLOURS[k % COLOURS.len()],
                };
                let pts: Vec<(f64, f64)> = s
                    .points
                    .iter()
                    .copied()
                    .filter(|q| q.1.is_finite() && (!p.log_y || q.1 > 0.0))
                    .filter(|q| q.0.is_finite() && (!p.log_x || q.0 > 0.0))
                    .collect();
                match s.style {
                    Style::Line => $chart
                        .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                        .map_err(|e| e.to_string())?
                        .label(s.label.as_str())
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                        }),
                    Style::Dots => $chart
                        .draw_series(pts.into_iter().map(|q| Circle::new(q, 2, c.filled())))
                        .map_err(|e| e.to_string())?
                        .label(s.label.as_str())
                        .legend(move |(x, y)| Circle::new((x + 9, y), 3, c.filled())),
                    Style::LineDots => {
                        $chart
                            .draw_series(pts.iter().map(|&q| Circle::new(q, 3, c.filled())))
                            .map_err(|e| e.to_string())?;
                        $chart
                            .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                            .map_err(|e| e.to_string())?
                            .label(s.label.as_str())
                            .legend(move |(x, y)| {
                                PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                            })
                    }
                    Style::Front => $chart
                        .draw_series(DashedLineSeries::new(pts, 8, 5, BLACK.stroke_width(3)))
                        .map_err(|e| e.to_string())?
                        .label(s.label.as_str())
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(3))
                        }),
                };
            }
            $chart
                .configure_series_labels()
                .label_font(("sans-serif", 13))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()
                .map_err(|e| e.to_string())?;
        }};
    }
    match (p.log_x, p.log_y) {
        (false, false) => {
            let mut chart = builder
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(|e| e.to_string())?;
            body!(chart);
        }
        (false, true) => {
            let mut chart = builder
                .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
                .map_err(|e| e.to_string())?;
            body!(chart);
        }
        (true, false) => {
            let mut chart = builder
                .build_cartesian_2d((x0..x1).log_scale(), y0..y1)
                .map_err(|e| e.to_string())?;
            body!(chart);
        }
        (true, true) => {
            let mut chart = builder
                .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
                .map_err(|e| e.to_string())?;
            body!(chart);
        }
    }
    Ok(())
}
