//! Pictures of snapshots: `grsph render` and the renders a run writes beside its snapshots
//! (`output.render = true`).
//!
//! - In 2D and 3D a PNG map of one field: a slice through the particles or (3D) a projection
//!   along a coordinate axis, interpolated with the run's own kernel (see [`map`] for the
//!   formulas), with a colour bar (viridis, linear or logarithmic), axes in code units, the
//!   time and spacetime in the title and the black hole's horizon drawn where the spacetime
//!   has one.
//! - In 1D a profile plot of n, v^x and P against x, with the exact solution overlaid for
//!   Riemann problems on Minkowski (`grsph_exact::riemann`).
//!
//! The image axes follow yt's convention: looking along z the horizontal axis is x and the
//! vertical y; along x they are (y, z); along y, (z, x).

pub(crate) mod figure;
pub use figure::init_fonts;
pub(crate) mod map;

use grsph_io::Snapshot;
use grsph_io::scene::{KernelKind, Scene, SpacetimeSpec};
use grsph_kernel::{CubicSpline, QuinticSpline, WendlandC2, WendlandC4, WendlandC6};
use grsph_metric::{KerrBoyerLindquist, KerrSchild, Metric, SchwarzschildIsotropic};
use map::{Grid, KernelTables, MapParticles, Sampling};
use std::path::{Path, PathBuf};

/// A field a map can show.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// Computing-frame baryon density N = sqrt(gamma) W n (the kernel sum); its projection is
    /// the column density (baryons per coordinate area).
    ComputingDensity,
    /// Rest-frame baryon density n.
    RestDensity,
    /// Pressure P.
    Pressure,
    /// Specific internal energy u.
    InternalEnergy,
    /// Coordinate velocity v^x, v^y or v^z (index 0, 1, 2).
    Velocity(usize),
    /// Coordinate speed |v| = (v^i v^i)^(1/2) (Euclidean norm of the coordinate velocity).
    Speed,
    /// Smoothing length h.
    SmoothingLength,
    /// Artificial-viscosity parameter alpha.
    Alpha,
}

/// The names `--field` accepts, in the order of [`Field`].
pub const FIELD_NAMES: &[&str] = &["N", "n", "p", "u", "vx", "vy", "vz", "speed", "h", "alpha"];

impl std::str::FromStr for Field {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Ok(match s {
            "N" => Field::ComputingDensity,
            "n" => Field::RestDensity,
            "p" => Field::Pressure,
            "u" => Field::InternalEnergy,
            "vx" => Field::Velocity(0),
            "vy" => Field::Velocity(1),
            "vz" => Field::Velocity(2),
            "speed" => Field::Speed,
            "h" => Field::SmoothingLength,
            "alpha" => Field::Alpha,
            _ => {
                return Err(format!(
                    "field = {s:?} is unknown; choose one of {}",
                    FIELD_NAMES.join(", ")
                ));
            }
        })
    }
}

impl Field {
    fn label(self) -> &'static str {
        match self {
            Field::ComputingDensity => "N (computing-frame baryon density)",
            Field::RestDensity => "n (rest-frame baryon density)",
            Field::Pressure => "P",
            Field::InternalEnergy => "u (specific internal energy)",
            Field::Velocity(0) => "v^x",
            Field::Velocity(1) => "v^y",
            Field::Velocity(_) => "v^z",
            Field::Speed => "|v| (coordinate speed)",
            Field::SmoothingLength => "h",
            Field::Alpha => "alpha (viscosity parameter)",
        }
    }

    fn values(self, s: &Snapshot) -> Vec<f64> {
        let norm = |v: &[f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        match self {
            Field::ComputingDensity => s.n_comp.clone(),
            Field::RestDensity => s.n.clone(),
            Field::Pressure => s.p.clone(),
            Field::InternalEnergy => s.u.clone(),
            Field::Velocity(i) => s.v.iter().map(|v| v[i]).collect(),
            Field::Speed => s.v.iter().map(norm).collect(),
            Field::SmoothingLength => s.h.clone(),
            Field::Alpha => s.alpha_av.clone(),
        }
    }
}

/// Slice or projection.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Line-of-sight projection (3D): the column density of N, the baryon-weighted average
    /// of any other field.
    Projection,
    /// The field in a plane perpendicular to the axis (at `RenderOptions::at`).
    Slice,
}

/// Colour scale.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scale {
    /// Logarithmic when every value is positive and they span more than a factor 50.
    Auto,
    /// Logarithmic (non-positive pixels take the lowest colour; the bar spans at most 8
    /// decades below the maximum).
    Log,
    /// Linear from the minimum to the maximum.
    Linear,
}

/// What to draw.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOptions {
    /// The field (default N).
    pub field: Field,
    /// The line of sight (projection) or the slice normal: 0, 1, 2 for x, y, z (default z).
    pub axis: usize,
    /// Projection (default in 3D) or slice.
    pub mode: Mode,
    /// Horizontal extent of the view in code units (default: the particles' extent along
    /// that axis, or the domain's along a periodic axis).
    pub width: Option<f64>,
    /// Vertical extent (default: `width` if that is given, else the extent as for `width`).
    pub height: Option<f64>,
    /// Centre of the image (default: the centre of the particles' bounding box).
    pub centre: Option<[f64; 3]>,
    /// Position of the slice along the axis (default: the centre's coordinate).
    pub at: Option<f64>,
    /// Pixels along the longer side of the map (default 512; pixels are square).
    pub resolution: usize,
    /// Colour scale (default auto).
    pub scale: Scale,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            field: Field::ComputingDensity,
            axis: 2,
            mode: Mode::Projection,
            width: None,
            height: None,
            centre: None,
            at: None,
            resolution: 512,
            scale: Scale::Auto,
        }
    }
}

/// The largest `resolution` accepted (a 8192^2 map is 0.5 GiB of f64 and a 200 MB PNG).
pub const MAX_RESOLUTION: usize = 8192;

/// A render that cannot be made, naming the option or snapshot field and its value.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// An option outside its range.
    #[error("{key} = {value} is invalid: {requirement}")]
    Option {
        /// The option.
        key: &'static str,
        /// Its value.
        value: String,
        /// What it must satisfy.
        requirement: String,
    },
    /// The snapshot cannot be drawn.
    #[error("{0}")]
    Snapshot(String),
    /// The PNG could not be written.
    #[error("{path}: cannot write the picture: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
}

fn bad(key: &'static str, value: impl ToString, requirement: impl Into<String>) -> RenderError {
    RenderError::Option {
        key,
        value: value.to_string(),
        requirement: requirement.into(),
    }
}

/// A computed map: `ny` rows of `nx` values, row-major, row 0 at the lowest vertical
/// coordinate; square pixels.
#[derive(Clone, Debug)]
pub struct Map {
    /// Pixel values (NaN where a weighted projection has no particle).
    pub values: Vec<f64>,
    /// Pixels along the horizontal axis.
    pub nx: usize,
    /// Pixels along the vertical axis.
    pub ny: usize,
    /// Lower-left corner in the image plane (horizontal, vertical coordinate).
    pub corner: [f64; 2],
    /// Side of a pixel in code units.
    pub pixel: f64,
    /// Axis indices of the horizontal and vertical image coordinates.
    pub plane: [usize; 2],
    /// The line of sight or slice normal.
    pub axis: usize,
    /// Slice position along the axis (or, for projections, the image's centre along it).
    pub at: f64,
    /// What the pixels are, for titles ("column density of N", "slice of P at z = 0").
    pub description: String,
    /// The horizon's outline in the image plane (closed polygon), if the spacetime has one
    /// that the plane cuts.
    pub horizon: Vec<[f64; 2]>,
}

/// What [`render`] wrote.
#[derive(Clone, Debug)]
pub struct Rendered {
    /// The PNG.
    pub path: PathBuf,
    /// The map drawn (2D and 3D); `None` for a 1D profile plot.
    pub map: Option<Map>,
}

/// The scene a snapshot was written by (its `scene` attribute).
fn scene_of(s: &Snapshot) -> Result<grsph_io::ValidScene, RenderError> {
    Scene::from_toml(&s.scene, "the snapshot's scene").map_err(|e| {
        RenderError::Snapshot(format!(
            "cannot read the scene stored in the snapshot (needed for its kernel and spacetime): {e}"
        ))
    })
}

fn tables(kind: KernelKind, dim: usize) -> KernelTables {
    match kind {
        KernelKind::M4 => KernelTables::new::<CubicSpline>(dim),
        KernelKind::M6 => KernelTables::new::<QuinticSpline>(dim),
        KernelKind::WendlandC2 => KernelTables::new::<WendlandC2>(dim),
        KernelKind::WendlandC4 => KernelTables::new::<WendlandC4>(dim),
        KernelKind::WendlandC6 => KernelTables::new::<WendlandC6>(dim),
    }
}

/// The spacetime as a title fragment: "kerr_schild (M = 1, a = 0.9)".
fn spacetime_label(s: &SpacetimeSpec) -> String {
    match *s {
        SpacetimeSpec::Minkowski => "minkowski".into(),
        SpacetimeSpec::SchwarzschildIsotropic { mass } => {
            format!("schwarzschild_isotropic (M = {mass})")
        }
        SpacetimeSpec::KerrSchild { mass, spin } => format!("kerr_schild (M = {mass}, a = {spin})"),
        SpacetimeSpec::KerrBoyerLindquist { mass, spin } => {
            format!("kerr_boyer_lindquist (M = {mass}, a = {spin})")
        }
        SpacetimeSpec::Flrw { t0, exponent } => format!("flrw (t0 = {t0}, a ~ t^{exponent})"),
    }
}

/// A metric's radial coordinate of a spatial point.
type Radius = Box<dyn Fn(&[f64; 3]) -> f64>;

/// The metric's radial coordinate and horizon radius, for spacetimes with a horizon.
fn horizon_of(s: &SpacetimeSpec) -> Option<(Radius, f64)> {
    fn boxed<M: Metric + 'static>(m: M) -> Option<(Radius, f64)> {
        let r_h = m.horizon()?.radius;
        Some((Box::new(move |x: &[f64; 3]| m.radial_coordinate(x)), r_h))
    }
    match *s {
        SpacetimeSpec::SchwarzschildIsotropic { mass } => {
            SchwarzschildIsotropic::new(mass).ok().and_then(boxed)
        }
        SpacetimeSpec::KerrSchild { mass, spin } => {
            KerrSchild::new(mass, spin).ok().and_then(boxed)
        }
        SpacetimeSpec::KerrBoyerLindquist { mass, spin } => {
            KerrBoyerLindquist::new(mass, spin).ok().and_then(boxed)
        }
        SpacetimeSpec::Minkowski | SpacetimeSpec::Flrw { .. } => None,
    }
}

/// The horizon's outline in the plane through `at` along `axis` (for a projection along a
/// coordinate axis the outline of the horizon, an oblate spheroid centred on the origin with
/// its symmetry axis along z, is its cross-section through the origin). Traced along 720 rays
/// from the origin's foot point in the plane by bisection on the radial coordinate.
fn horizon_outline(s: &SpacetimeSpec, plane: [usize; 2], axis: usize, at: f64) -> Vec<[f64; 2]> {
    let Some((radius, r_h)) = horizon_of(s) else {
        return Vec::new();
    };
    let point = |a: f64, b: f64| {
        let mut x = [0.0; 3];
        x[plane[0]] = a;
        x[plane[1]] = b;
        x[axis] = at;
        x
    };
    if radius(&point(0.0, 0.0)) >= r_h {
        return Vec::new();
    }
    let mut outline = Vec::with_capacity(721);
    for k in 0..=720 {
        let phi = std::f64::consts::TAU * f64::from(k) / 720.0;
        let (c, sn) = (phi.cos(), phi.sin());
        // The radial coordinate grows outwards along every ray; bracket, then bisect.
        let (mut lo, mut hi) = (0.0, r_h.max(1e-300));
        while radius(&point(hi * c, hi * sn)) < r_h {
            hi *= 2.0;
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if radius(&point(mid * c, mid * sn)) < r_h {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        outline.push([0.5 * (lo + hi) * c, 0.5 * (lo + hi) * sn]);
    }
    outline
}

/// Computes the map `opts` asks for from a 2D or 3D snapshot.
pub fn map(snap: &Snapshot, opts: &RenderOptions) -> Result<Map, RenderError> {
    let dim = snap.dimension as usize;
    if !(dim == 2 || dim == 3) {
        return Err(RenderError::Snapshot(format!(
            "a map needs a 2D or 3D snapshot; this one is {dim}D (1D snapshots are drawn as \
             profiles)"
        )));
    }
    if snap.is_empty() {
        return Err(RenderError::Snapshot(
            "the snapshot has no particles".into(),
        ));
    }
    if !(1..=MAX_RESOLUTION).contains(&opts.resolution) {
        return Err(bad(
            "resolution",
            opts.resolution,
            format!("must be between 1 and {MAX_RESOLUTION} pixels"),
        ));
    }
    if opts.axis > 2 {
        return Err(bad("axis", opts.axis, "must be x, y or z"));
    }
    if dim == 2 && opts.axis != 2 {
        return Err(bad(
            "axis",
            ["x", "y", "z"][opts.axis],
            "a 2D snapshot is drawn in its own (x, y) plane: use axis z",
        ));
    }
    for (key, v) in [("width", opts.width), ("height", opts.height)] {
        if let Some(w) = v
            && !(w > 0.0 && w.is_finite())
        {
            return Err(bad(key, w, "must be positive and finite"));
        }
    }
    if let Some(c) = opts.centre
        && !c.iter().all(|v| v.is_finite())
    {
        return Err(bad("centre", format!("{c:?}"), "must be finite"));
    }
    if let Some(at) = opts.at
        && !at.is_finite()
    {
        return Err(bad("at", at, "must be finite"));
    }
    let scene = scene_of(snap)?;
    if snap.h.iter().all(|&h| h == 0.0) {
        return Err(RenderError::Snapshot(
            "the snapshot's particles are dust (no smoothing lengths): there is no kernel to \
             interpolate with"
                .into(),
        ));
    }
    if let Some(j) = snap.h.iter().position(|h| !(*h > 0.0 && h.is_finite())) {
        return Err(RenderError::Snapshot(format!(
            "particle {j} (id {}) has smoothing length h = {}; a map needs h > 0",
            snap.id.get(j).copied().unwrap_or(j as u64),
            snap.h[j]
        )));
    }
    let plane = match opts.axis {
        0 => [1, 2],
        1 => [2, 0],
        _ => [0, 1],
    };
    let axis = opts.axis;
    let sampling = if dim == 3 && opts.mode == Mode::Projection {
        Sampling::Projection
    } else {
        Sampling::Slice
    };
    // The view by default: the particles' bounding box, the domain along periodic axes.
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for x in &snap.x {
        for d in 0..3 {
            lo[d] = lo[d].min(x[d]);
            hi[d] = hi[d].max(x[d]);
        }
    }
    for d in 0..dim {
        if scene.domain.periodic.get(d).copied().unwrap_or(false)
            && let (Some(&l), Some(&u)) = (scene.domain.lo.get(d), scene.domain.hi.get(d))
        {
            (lo[d], hi[d]) = (l, u);
        }
    }
    let centre = opts
        .centre
        .unwrap_or([0, 1, 2].map(|d| 0.5 * (lo[d] + hi[d])));
    // A single particle or a line of them: a few support radii around it.
    let least = 4.0
        * snap.h.iter().cloned().fold(0.0, f64::max)
        * crate::setup::kernel_support(scene.kernel.kind);
    let extent = |d: usize| {
        let e = hi[d] - lo[d];
        if e > 0.0 { e } else { least }
    };
    let (width, height) = match (opts.width, opts.height) {
        (Some(w), Some(h)) => (w, h),
        (Some(w), None) => (w, w),
        (None, Some(h)) => (extent(plane[0]), h),
        (None, None) => (extent(plane[0]), extent(plane[1])),
    };
    let pixel = width.max(height) / opts.resolution as f64;
    let nx = ((width / pixel).round() as usize).max(1);
    let ny = ((height / pixel).round() as usize).max(1);
    let at = opts.at.unwrap_or(if dim == 2 { 0.0 } else { centre[axis] });
    let field_values = opts.field.values(snap);
    let density = opts.field == Field::ComputingDensity;
    let mut p = MapParticles {
        a: Vec::with_capacity(snap.len()),
        b: Vec::with_capacity(snap.len()),
        c: Vec::with_capacity(snap.len()),
        h: Vec::with_capacity(snap.len()),
        nu: Vec::with_capacity(snap.len()),
        weight: Vec::with_capacity(snap.len()),
    };
    let tables = tables(scene.kernel.kind, dim);
    // Periodic images of the particles within one support radius of a periodic face (not
    // along a projection's line of sight: every particle's kernel is integrated along all of
    // it already, and an image would count it twice).
    let periodic: Vec<(usize, f64, f64)> = (0..dim)
        .filter(|&d| scene.domain.periodic.get(d).copied().unwrap_or(false))
        .filter(|&d| !(sampling == Sampling::Projection && d == axis))
        .filter_map(|d| Some((d, *scene.domain.lo.get(d)?, *scene.domain.hi.get(d)?)))
        .collect();
    for j in 0..snap.len() {
        let w = if density {
            snap.nu[j]
        } else if sampling == Sampling::Projection {
            snap.nu[j] * field_values[j]
        } else {
            snap.nu[j] * field_values[j] / snap.n_comp[j]
        };
        let r = tables.support * snap.h[j];
        let mut images = vec![snap.x[j]];
        for &(d, l, u) in &periodic {
            let len = u - l;
            for k in 0..images.len() {
                let x = images[k];
                if x[d] - l < r {
                    let mut y = x;
                    y[d] += len;
                    images.push(y);
                }
                if u - x[d] < r {
                    let mut y = x;
                    y[d] -= len;
                    images.push(y);
                }
            }
        }
        for x in images {
            p.a.push(x[plane[0]]);
            p.b.push(x[plane[1]]);
            p.c.push(if dim == 3 { x[axis] } else { 0.0 });
            p.h.push(snap.h[j]);
            p.nu.push(snap.nu[j]);
            p.weight.push(w);
        }
    }
    let grid = Grid {
        a0: centre[plane[0]] - 0.5 * nx as f64 * pixel,
        b0: centre[plane[1]] - 0.5 * ny as f64 * pixel,
        dp: pixel,
        nx,
        ny,
        c0: at,
    };
    let average = !density && sampling == Sampling::Projection;
    let values = map::interpolate(&p, &tables, grid, sampling, average);
    let names = ["x", "y", "z"];
    let description = match (dim, sampling, density) {
        (2, _, _) => opts.field.label().to_owned(),
        (_, Sampling::Projection, true) => {
            format!("column density of N along {}", names[axis])
        }
        (_, Sampling::Projection, false) => format!(
            "{}, baryon-weighted along {}",
            opts.field.label(),
            names[axis]
        ),
        (_, Sampling::Slice, _) => {
            format!("{} at {} = {}", opts.field.label(), names[axis], short(at))
        }
    };
    let horizon_at = if sampling == Sampling::Projection {
        0.0
    } else {
        at
    };
    Ok(Map {
        values,
        nx,
        ny,
        corner: [grid.a0, grid.b0],
        pixel,
        plane,
        axis,
        at,
        description,
        horizon: horizon_outline(&scene.spacetime, plane, axis, horizon_at),
    })
}

/// A tick label on an axis spanning `span`: values below 1e-9 of the span (round-off of a
/// tick at zero) print as 0.
pub(crate) fn tick(v: f64, span: f64) -> String {
    if v.abs() < 1e-9 * span.abs() {
        "0".into()
    } else {
        short(v)
    }
}

/// A short number for labels: up to four significant digits.
pub(crate) fn short(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if (1e-3..1e5).contains(&v.abs()) {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if v.abs() < 1.0 {
            let t = format!("{v:.4}");
            return t.trim_end_matches('0').trim_end_matches('.').to_owned();
        }
        return s.to_owned();
    }
    format!("{v:.2e}")
}

/// The exact solution overlaid on a 1D profile, where the scene's problem family has one
/// (`crate::exact_solution`: Riemann tubes and uniform states on Minkowski), sampled at the
/// snapshot's time: n, v^x and P at x.
fn exact_profile(scene: &Scene, t: f64) -> Option<Box<dyn Fn(f64) -> [f64; 3]>> {
    let exact = crate::exact_solution(scene).ok()?;
    Some(Box::new(move |x: f64| {
        let s = exact.at(t, &[x, 0.0, 0.0]);
        [s.n, s.v[0], s.p]
    }))
}

/// Draws `snap` into the PNG `path`: a map (2D, 3D) or a profile plot (1D). The file is
/// written to a temporary name and renamed, so an existing picture is replaced whole.
pub fn render(snap: &Snapshot, opts: &RenderOptions, path: &Path) -> Result<Rendered, RenderError> {
    let scene = scene_of(snap)?;
    let title = format!(
        "{}: t = {}, {}",
        scene.name,
        short(snap.time),
        spacetime_label(&scene.spacetime)
    );
    if snap.dimension == 1 {
        if snap.is_empty() {
            return Err(RenderError::Snapshot(
                "the snapshot has no particles".into(),
            ));
        }
        let exact = exact_profile(&scene, snap.time);
        // The ends of a non-periodic 1D domain are open: marked, since a Riemann solution
        // knows nothing of them.
        let ends = match (scene.domain.lo.first(), scene.domain.hi.first()) {
            (Some(&l), Some(&u)) if !scene.domain.periodic.first().copied().unwrap_or(false) => {
                Some([l, u])
            }
            _ => None,
        };
        figure::profile(snap, &title, exact.as_deref(), ends, path)?;
        return Ok(Rendered {
            path: path.to_owned(),
            map: None,
        });
    }
    let m = map(snap, opts)?;
    let log = match opts.scale {
        Scale::Log => true,
        Scale::Linear => false,
        Scale::Auto => {
            let (lo, hi) = finite_range(&m.values);
            lo > 0.0 && hi > 50.0 * lo
        }
    };
    figure::map(&m, &format!("{title}\n{}", m.description), log, path)?;
    Ok(Rendered {
        path: path.to_owned(),
        map: Some(m),
    })
}

/// Minimum and maximum of the finite values (NaN, NaN if there are none).
pub(crate) fn finite_range(v: &[f64]) -> (f64, f64) {
    let (lo, hi) = v
        .iter()
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if lo.is_finite() {
        (lo, hi)
    } else {
        (f64::NAN, f64::NAN)
    }
}

/// The picture a run writes beside `snapshot_NNNNN.h5`: `snapshot_NNNNN.png`, drawn with the
/// default options (1D profile; 2D map of N; 3D column density along z).
pub fn render_beside(snapshot: &Snapshot, h5: &Path) -> Result<Rendered, RenderError> {
    render(
        snapshot,
        &RenderOptions::default(),
        &h5.with_extension("png"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn extent(outline: &[[f64; 2]]) -> ([f64; 2], [f64; 2]) {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in outline {
            for d in 0..2 {
                lo[d] = lo[d].min(p[d]);
                hi[d] = hi[d].max(p[d]);
            }
        }
        (lo, hi)
    }

    /// The 1D overlay is the exact Riemann solution of the scene's states at the snapshot's
    /// time: Marti & Mueller 1 at t = 0.4 has its undisturbed states outside the waves and the
    /// solver's shocked plateau between contact and shock; other scenes have none.
    #[test]
    fn profiles_overlay_the_exact_riemann_solution() {
        let text = crate::scenes::builtin("marti_mueller_1").unwrap();
        let scene = Scene::from_toml(text, "mm1").unwrap();
        let f = exact_profile(&scene, 0.4).unwrap();
        let bits = |v: [f64; 3]| v.map(f64::to_bits);
        assert_eq!(bits(f(-0.1)), bits([10.0, 0.0, 13.333333333333334]));
        assert_eq!(bits(f(1.1)), bits([1.0, 0.0, 1e-6]));
        let left = grsph_exact::riemann::State::normal(10.0, 13.333333333333334, 0.0);
        let right = grsph_exact::riemann::State::normal(1.0, 1e-6, 0.0);
        let sol = grsph_exact::riemann::solve(5.0 / 3.0, left, right).unwrap();
        let x = 0.5 + 0.4 * 0.5 * (sol.v_star + 0.83);
        assert_eq!(f(x)[0].to_bits(), sol.n_right_star.to_bits(), "at x = {x}");
        let orbit = Scene::from_toml(crate::scenes::builtin("circular_orbit_kerr").unwrap(), "o");
        assert!(exact_profile(&orbit.unwrap(), 1.0).is_none());
    }

    /// The Kerr horizon in Kerr-Schild (and Boyer-Lindquist Cartesian) coordinates is the
    /// spheroid (x^2 + y^2) / (r_+^2 + a^2) + z^2 / r_+^2 = 1: seen along z a circle of radius
    /// sqrt(r_+^2 + a^2), cut along x an ellipse with that semi-axis in y and r_+ in z.
    /// The outline is bisected to round-off; its extremes lie on the 720 rays (the
    /// semi-axes are rays 0, 180, 360 and 540 exactly).
    #[test]
    fn the_horizon_outline_is_the_kerr_spheroid() {
        let (m, a) = (1.0f64, 0.9f64);
        let r_p = m + (m * m - a * a).sqrt();
        let eq = (r_p * r_p + a * a).sqrt();
        for spec in [
            SpacetimeSpec::KerrSchild { mass: m, spin: a },
            SpacetimeSpec::KerrBoyerLindquist { mass: m, spin: a },
        ] {
            let (lo, hi) = extent(&horizon_outline(&spec, [0, 1], 2, 0.0));
            for v in [hi[0], hi[1], -lo[0], -lo[1]] {
                assert!((v / eq - 1.0).abs() < 1e-12, "{v} against {eq}");
            }
            let (lo, hi) = extent(&horizon_outline(&spec, [1, 2], 0, 0.0));
            assert!((hi[0] / eq - 1.0).abs() < 1e-12 && (lo[0] / eq + 1.0).abs() < 1e-12);
            assert!((hi[1] / r_p - 1.0).abs() < 1e-12 && (lo[1] / r_p + 1.0).abs() < 1e-12);
            // A slice above the horizon has no outline; one through it a smaller circle.
            assert!(horizon_outline(&spec, [0, 1], 2, 1.01 * r_p).is_empty());
            let z = 0.5 * r_p;
            let (_, hi) = extent(&horizon_outline(&spec, [0, 1], 2, z));
            let expect = (eq * eq * (1.0 - z * z / (r_p * r_p))).sqrt();
            assert!(
                (hi[0] / expect - 1.0).abs() < 1e-12,
                "{} against {expect}",
                hi[0]
            );
        }
        // Isotropic Schwarzschild: a sphere of radius M / 2.
        let (lo, hi) = extent(&horizon_outline(
            &SpacetimeSpec::SchwarzschildIsotropic { mass: 2.0 },
            [2, 0],
            1,
            0.0,
        ));
        assert!((hi[0] - 1.0).abs() < 1e-12 && (lo[1] + 1.0).abs() < 1e-12);
        assert!(horizon_outline(&SpacetimeSpec::Minkowski, [0, 1], 2, 0.0).is_empty());
    }
}
