//! The validation problems. Each builds scene text, runs it, compares with the exact solution
//! and returns a report section with its checks.

use crate::plot::{Panel, Series, Style, figure};
use crate::scene::{Output, all_snapshots, run_scene};
use crate::{Check, Cmp, Ctx, Section};
use grsph_exact::riemann::{self, State};
use grsph_io::Snapshot;
use std::fmt::Write as _;

type Problem = fn(&Ctx) -> Result<Section, String>;

const GAMMA: f64 = 5.0 / 3.0;

/// Every problem, in report order.
pub(crate) fn all() -> Vec<(&'static str, Problem)> {
    vec![
        ("marti_mueller_1_1d", mm1_1d),
        ("marti_mueller_1_2d", mm1_2d),
        ("marti_mueller_1_3d", mm1_3d),
        ("marti_mueller_2_1d", mm2_1d),
        ("tangential_velocity_1d", tangential_1d),
        ("wall_shocks_1d", wall_shocks),
        ("orbits", orbits),
        ("flrw", flrw),
        ("kerr_cloud_3d", kerr_cloud),
        ("michel", michel),
    ]
}

/// The `--quick` subset that CI runs (about 3 minutes on 2 cores): the cheap problems whose
/// thresholds pass. The 3D and strong-blast runs are too costly for CI; Michel accretion and
/// the 2D Martí & Müller tube (about a minute) currently fail some of their thresholds
/// (docs/validation.md, docs/multid-shocks.md) and are reported by the full suite, not hidden
/// by a loosened threshold.
pub(crate) fn in_quick(name: &str) -> bool {
    !matches!(
        name,
        "marti_mueller_1_2d" | "marti_mueller_1_3d" | "marti_mueller_2_1d" | "michel"
    )
}

/// Least-squares slope of ln(err) against ln(x), negated: err ~ x^-order.
pub(crate) fn order(x: &[f64], err: &[f64]) -> f64 {
    let pts: Vec<(f64, f64)> = x
        .iter()
        .zip(err)
        .filter(|(_, e)| **e > 0.0)
        .map(|(a, e)| (a.ln(), e.ln()))
        .collect();
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    -sxy / sxx
}

pub(crate) fn f(v: f64) -> String {
    // TOML float literal.
    let s = format!("{v:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") {
        s
    } else {
        format!("{s}.0")
    }
}

/// Volume of each particle, V_a = nu_a / N_a.
fn volumes(s: &Snapshot) -> Vec<f64> {
    s.nu.iter().zip(&s.n_comp).map(|(nu, nn)| nu / nn).collect()
}

/// Volume-weighted L1 of `q` against `exact` over the fluid particles selected by `keep` (held
/// boundary particles are never counted).
pub(crate) fn l1(
    s: &Snapshot,
    keep: &dyn Fn(usize) -> bool,
    q: &dyn Fn(usize) -> f64,
    exact: &dyn Fn(usize) -> f64,
) -> f64 {
    let vol = volumes(s);
    let (mut num, mut den) = (0.0, 0.0);
    for a in 0..s.len() {
        if keep(a) && !s.held.get(a).copied().unwrap_or(false) {
            num += vol[a] * (q(a) - exact(a)).abs();
            den += vol[a];
        }
    }
    num / den
}

/// Checks that every particle's n, u, P are finite and P >= 0.
pub(crate) fn physical(s: &Snapshot) -> f64 {
    let bad = (0..s.len())
        .filter(|&a| !(s.n[a].is_finite() && s.u[a].is_finite() && s.p[a] >= 0.0 && s.n[a] > 0.0))
        .count();
    bad as f64
}

// ---------------------------------------------------------------------------------------------
// Riemann problems

#[derive(Clone)]
pub(crate) struct RiemannCase {
    pub(crate) key: &'static str,
    pub(crate) dim: usize,
    pub(crate) left: [f64; 4],
    pub(crate) right: [f64; 4],
    pub(crate) t_end: f64,
    pub(crate) lo: f64,
    pub(crate) hi: f64,
    pub(crate) interface: f64,
    pub(crate) window: (f64, f64),
    pub(crate) kernel: &'static str,
    /// Transverse box width in units of the right state's lattice spacing (3D only).
    pub(crate) width_cells: f64,
    /// Acceleration-criterion coefficient of the time step (0: Courant condition only).
    pub(crate) accel: f64,
    /// Scene lattice of the Riemann generator (`cubic`, `close_packed`; 2D/3D only).
    pub(crate) lattice: &'static str,
    /// Random displacement in units of the smallest lattice spacing (0: none).
    pub(crate) perturbation: f64,
    /// Conductivity coefficient `effects.alpha_u` (the scene default when `None`).
    pub(crate) alpha_u: Option<f64>,
    /// `effects.reconstruction` of the validation's scene (`none`, `van_leer`, `minmod`; the
    /// accuracy sweep sets its own through `Knobs`).
    pub(crate) reconstruction: &'static str,
    /// `particles.boundary_supports`: held end layers this many kernel supports thick (0: open
    /// ends).
    pub(crate) boundary_supports: f64,
}

struct RiemannRun {
    count_left: usize,
    /// Held (boundary) particles of the run (0 with open ends).
    held: usize,

    out: Output,
    l1: [f64; 4],
    shell_peak: f64,
}

/// The numerical choices a scene makes, varied by the accuracy sweep (`cargo xtask accuracy`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Knobs {
    /// Scene kernel name (`M4`, `M6`, `wendland_c2`, ...).
    pub(crate) kernel: &'static str,
    /// Scene integrator name (`ssp_rk3`, `ssp_rk2`, `leapfrog`).
    pub(crate) integrator: &'static str,
    pub(crate) courant: f64,
    /// The Morris & Monaghan switch; false keeps alpha = alpha_max = 1.
    pub(crate) switch: bool,
    /// `effects.reconstruction` (`none`, `van_leer`, `minmod`); `none` writes no line.
    pub(crate) reconstruction: &'static str,
    /// `effects.gradient` (`kernel`, `matrix`); empty writes no line.
    pub(crate) gradient: &'static str,
}

impl Knobs {
    /// What the validation suite uses.
    pub(crate) fn validation(kernel: &'static str) -> Self {
        Self {
            kernel,
            integrator: "ssp_rk3",
            courant: 0.3,
            switch: true,
            reconstruction: "none",
            gradient: "",
        }
    }

    /// The extra `[effects]` lines of the reconstruction choice (none for the default).
    pub(crate) fn effects_lines(&self) -> String {
        let mut s = String::new();
        if self.reconstruction != "none" {
            s += &format!("\nreconstruction = \"{}\"", self.reconstruction);
        }
        if !self.gradient.is_empty() {
            s += &format!("\ngradient = \"{}\"", self.gradient);
        }
        s
    }
}

fn riemann_scene(c: &RiemannCase, count_left: usize) -> String {
    let mut k = Knobs::validation(c.kernel);
    k.reconstruction = c.reconstruction;
    riemann_scene_with(c, count_left, &k)
}

/// The scene of Riemann problem `c` with `count_left` particles along x on the left.
pub(crate) fn riemann_scene_with(c: &RiemannCase, count_left: usize, k: &Knobs) -> String {
    let nu_spacing = (c.interface - c.lo) / count_left as f64;
    let (lo, hi, periodic) = if c.dim == 1 {
        (f(c.lo), f(c.hi), "false".to_owned())
    } else {
        // Right-state volume spacing a_R = a_L (n_L / n_R)^(1/D); the transverse width a
        // multiple of it.
        let a_r = nu_spacing * (c.left[0] / c.right[0]).powf(1.0 / c.dim as f64);
        let w = f(c.width_cells * a_r);
        let t = c.dim - 1;
        (
            format!("{}{}", f(c.lo), ", 0.0".repeat(t)),
            format!("{}{}", f(c.hi), format!(", {w}").repeat(t)),
            format!("false{}", ", true".repeat(t)),
        )
    };
    let st = |s: [f64; 4]| {
        format!(
            "{{ n = {}, p = {}, v = [{}, {}, 0.0] }}",
            f(s[0]),
            f(s[1]),
            f(s[2]),
            f(s[3])
        )
    };
    format!(
        r#"name = "{key}_{count_left}"
dimension = {dim}
end_time = {t}

[spacetime]
kind = "minkowski"

[domain]
lo = [{lo}]
hi = [{hi}]
periodic = [{periodic}]

[eos]
kind = "ideal_gas"
gamma = 1.6666666666666667

[kernel]
kind = "{kernel}"

[particles]
kind = "riemann"
interface = {x0}
count_left = {count_left}
left = {l}
right = {r}
lattice = "{lattice}"
perturbation = {perturbation}
boundary_supports = {boundary_supports}

[effects]
switch = {switch}{alpha_u}{recon}

[integrator]
kind = "{integrator}"
courant = {courant}
accel = {accel}
max_dt = 0.01

[output]
every = {t}
"#,
        accel = f(c.accel),
        lattice = c.lattice,
        perturbation = f(c.perturbation),
        boundary_supports = f(c.boundary_supports),
        alpha_u = c
            .alpha_u
            .map(|a| format!("\nalpha_u = {}", f(a)))
            .unwrap_or_default(),
        key = c.key,
        dim = c.dim,
        t = f(c.t_end),
        kernel = k.kernel,
        switch = k.switch,
        recon = k.effects_lines(),
        integrator = k.integrator,
        courant = f(k.courant),
        x0 = f(c.interface),
        l = st(c.left),
        r = st(c.right),
    )
}

pub(crate) fn exact_of(c: &RiemannCase) -> Result<riemann::Solution, String> {
    let s = |a: [f64; 4]| State {
        rho: a[0],
        p: a[1],
        v: a[2],
        vt: a[3],
    };
    riemann::solve(GAMMA, s(c.left), s(c.right)).map_err(|e| e.to_string())
}

fn riemann_runs(
    ctx: &Ctx,
    c: &RiemannCase,
    counts: &[usize],
) -> Result<(Vec<RiemannRun>, riemann::Solution), String> {
    let sol = exact_of(c)?;
    let mut runs = Vec::new();
    for &count_left in counts {
        let out = run_scene(
            &ctx.runs,
            &format!("{}_{count_left}", c.key),
            &riemann_scene(c, count_left),
        )?;
        let s = &out.last;
        let t = s.time;
        let ex = |a: usize| sol.sample((s.x[a][0] - c.interface) / t);
        let keep = |a: usize| s.x[a][0] >= c.window.0 && s.x[a][0] <= c.window.1;
        let l1n = l1(s, &keep, &|a| s.n[a], &|a| ex(a).rho);
        let l1v = l1(s, &keep, &|a| s.v[a][0], &|a| ex(a).v);
        let l1p = l1(s, &keep, &|a| s.p[a], &|a| ex(a).p);
        let l1t = l1(s, &keep, &|a| s.v[a][1], &|a| ex(a).vt);
        let x_contact = c.interface + sol.v_star * t;
        let x_shock = match sol.right_wave {
            riemann::Wave::Shock { speed } => c.interface + speed * t,
            riemann::Wave::Rarefaction { head, .. } => c.interface + head * t,
        };
        let shell_peak = (0..s.len())
            .filter(|&a| s.x[a][0] > x_contact && s.x[a][0] < x_shock + 0.02)
            .map(|a| s.n[a])
            .fold(0.0, f64::max);
        let held = s.held.iter().filter(|&&h| h).count();
        runs.push(RiemannRun {
            count_left,
            held,
            out,
            l1: [l1n, l1v, l1p, l1t],
            shell_peak,
        });
    }
    Ok((runs, sol))
}

impl RiemannRun {
    /// Fluid particles (all but the held ones): the count comparisons are made at.
    fn fluid(&self) -> usize {
        self.out.summary.particles - self.held
    }

    /// The particle count as the tables print it: "fluid + held" where particles are held.
    fn count_label(&self) -> String {
        if self.held > 0 {
            format!("{} + {} held", self.fluid(), self.held)
        } else {
            self.fluid().to_string()
        }
    }
}

fn riemann_table(runs: &[RiemannRun], with_vt: bool) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "| particles | steps | L1(n) | L1(v) | L1(P) |{} shell peak n | wall (s) |",
        if with_vt { " L1(v_t) |" } else { "" }
    );
    let _ = writeln!(
        t,
        "|---|---|---|---|---|{}---|---|",
        if with_vt { "---|" } else { "" }
    );
    for r in runs {
        let _ = writeln!(
            t,
            "| {} | {} | {:.4} | {:.4} | {:.4} |{} {:.3} | {:.1} |",
            r.count_label(),
            r.out.summary.steps,
            r.l1[0],
            r.l1[1],
            r.l1[2],
            if with_vt {
                format!(" {:.4} |", r.l1[3])
            } else {
                String::new()
            },
            r.shell_peak,
            r.out.wall
        );
    }
    t
}

/// Orders of the four L1 errors per linear resolution along x (particles per unit length,
/// proportional to `count_left`; in 3D the tube's cross-section is a fixed number of lattice
/// cells), fitted over the finest three resolutions (the asymptotic range; coarser runs are
/// shown in the table).
fn orders(runs: &[RiemannRun]) -> [f64; 4] {
    let fine = &runs[runs.len().saturating_sub(3)..];
    let n: Vec<f64> = fine.iter().map(|r| r.count_left as f64).collect();
    let mut o = [0.0; 4];
    for k in 0..4 {
        let e: Vec<f64> = fine.iter().map(|r| r.l1[k]).collect();
        o[k] = order(&n, &e);
    }
    o
}

/// A plotted quantity: its name, its exact value from a state, and its value at a particle.
type Quantity<'a> = (
    &'static str,
    Box<dyn Fn(&State) -> f64>,
    Box<dyn Fn(usize) -> f64 + 'a>,
);

fn riemann_plot(
    ctx: &Ctx,
    c: &RiemannCase,
    run: &RiemannRun,
    sol: &riemann::Solution,
    with_vt: bool,
) -> Result<String, String> {
    let s = &run.out.last;
    let t = s.time;
    let (a, b) = (c.lo, c.hi);
    let line: Vec<(f64, State)> = (0..=1500u32)
        .map(|k| {
            let x = a + (b - a) * f64::from(k) / 1500.0;
            (x, sol.sample((x - c.interface) / t))
        })
        .collect();
    let mut panels = Vec::new();
    let quantities: Vec<Quantity<'_>> = {
        let mut q: Vec<Quantity<'_>> = vec![
            ("n", Box::new(|e: &State| e.rho), Box::new(|k| s.n[k])),
            ("v_x", Box::new(|e: &State| e.v), Box::new(|k| s.v[k][0])),
            ("P", Box::new(|e: &State| e.p), Box::new(|k| s.p[k])),
        ];
        if with_vt {
            q.push(("v_t", Box::new(|e: &State| e.vt), Box::new(|k| s.v[k][1])));
        }
        q
    };
    for (name, exact, sph) in &quantities {
        panels.push(Panel {
            title: format!("{} ({} particles), t = {t}", name, run.fluid()),
            x_label: "x".into(),
            y_label: (*name).into(),
            log_y: false,
            log_x: false,
            series: vec![
                Series {
                    label: "exact".into(),
                    points: line.iter().map(|(x, e)| (*x, exact(e))).collect(),
                    style: Style::Line,
                },
                Series {
                    label: "grsph".into(),
                    // Fluid particles only (held end layers lie outside [lo, hi]).
                    points: (0..s.len())
                        .filter(|&k| !s.held.get(k).copied().unwrap_or(false))
                        .map(|k| (s.x[k][0], sph(k)))
                        .collect(),
                    style: Style::Dots,
                },
            ],
        });
    }
    let file = format!("{}.png", c.key);
    figure(&ctx.plots.join(&file), &panels)?;
    Ok(file)
}

const WHY_ORDER_N: &str = "a discontinuous solution limits L1 convergence to first order at shocks \
and to about order 1/2 at a contact discontinuity (numerical diffusion spreads it over a width \
growing like sqrt(t dx)); the density error is dominated by the contact, so its order must reach 0.5";
const WHY_ORDER_VP: &str = "v and P are continuous across the contact; with shocks and rarefaction \
corners, first order is the expected rate; 0.7 allows the pre-asymptotic range of three resolutions";

/// The checks and the profile plot that every normal-velocity Riemann problem ends with.
fn riemann_finish(
    ctx: &Ctx,
    c: &RiemannCase,
    runs: &[RiemannRun],
    sol: &riemann::Solution,
    mut sec: Section,
) -> Result<Section, String> {
    let o = orders(runs);
    order_checks(&mut sec, &o);
    physical_check(&mut sec, runs);
    sec.plots.push(riemann_plot(
        ctx,
        c,
        runs.last().ok_or("no runs")?,
        sol,
        false,
    )?);
    Ok(sec)
}

/// The convergence-order checks shared by the Riemann problems.
fn order_checks(sec: &mut Section, o: &[f64; 4]) {
    sec.checks.push(Check::new(
        "order L1(n)",
        o[0],
        Cmp::AtLeast,
        0.5,
        WHY_ORDER_N,
    ));
    sec.checks.push(Check::new(
        "order L1(v)",
        o[1],
        Cmp::AtLeast,
        0.7,
        WHY_ORDER_VP,
    ));
    sec.checks.push(Check::new(
        "order L1(P)",
        o[2],
        Cmp::AtLeast,
        0.7,
        WHY_ORDER_VP,
    ));
}

/// No run may hold a NaN, a non-positive density or a negative pressure.
fn physical_check(sec: &mut Section, runs: &[RiemannRun]) {
    sec.checks.push(Check::new(
        "unphysical particles",
        runs.iter().map(|r| physical(&r.out.last)).sum(),
        Cmp::AtMost,
        0.0,
        "no NaN, non-positive density or negative pressure at any resolution",
    ));
}

pub(crate) fn mm1_case(dim: usize) -> RiemannCase {
    RiemannCase {
        key: match dim {
            1 => "mm1_1d",
            2 => "mm1_2d",
            _ => "mm1_3d",
        },
        dim,
        left: [10.0, 40.0 / 3.0, 0.0, 0.0],
        right: [1.0, 1e-6, 0.0, 0.0],
        t_end: 0.4,
        lo: if dim == 1 { -0.2 } else { 0.0 },
        hi: if dim == 1 { 1.2 } else { 1.0 },
        interface: 0.5,
        // In 1D the open left end at -0.2 disturbs x < 0.09 by t = 0.4 (sound speed 0.63 of the left state).
        // In 3D the window is |x - x0| < 0.4, the one of the Phantom figures the targets derive
        // from (issue 11); the undisturbed 0.9 < x < 1 would dilute L1 by adding volume.
        window: if dim == 1 { (0.1, 1.0) } else { (0.1, 0.9) },
        kernel: if dim == 1 { "M4" } else { "M6" },
        width_cells: 10.0,
        accel: 0.3,
        // A cubic lattice expanded or compressed along x keeps its layers flat and stacked:
        // the rarefaction's layers outrun their kernels and stall (the plateau 20-60% too
        // dense) and a shocked shell is sampled at the uncompressed transverse spacing
        // (docs/multid-shocks.md). Close-packed layers, perturbed, avoid both.
        // Glass (relaxed, disordered) rather than close-packed layers with a random
        // displacement: the displacement's density noise (6% in 2D) rang in the left state
        // for the whole run; a glass starts at 0.1% (docs/multid-shocks.md).
        lattice: if dim == 1 { "cubic" } else { "glass" },
        perturbation: 0.0,
        // In 3D the right state's kernel (its spacing is 2.15 times the left's) is wider than
        // the shocked shell; full conductivity spreads heat a kernel ahead of the shock. 0.1 (as
        // Phantom's GR runs) gave L1(n) 0.270 against 0.318 at 42k; below about 0.03 the first
        // step fails (docs/multid-shocks.md).
        alpha_u: if dim == 1 { None } else { Some(0.1) },
        // In 3D the dissipation acts on van Leer-limited reconstructed jumps (docs/equations.md
        // 3.5a): at 42k L1(n) 0.272 -> 0.205, L1(v) 0.037 -> 0.024 (docs/multid-shocks.md). The
        // 1D problem keeps the paper's raw differences (its reconstructed figures are in the
        // accuracy sweep).
        reconstruction: if dim == 1 { "none" } else { "van_leer" },
        // In 3D the tube is x in [0, 1] between held end layers two kernel supports thick, as
        // Phantom's (fixed boundary particles at both x-ends): no rarefaction from an open end,
        // and at equal particle number a spacing 1.4 times finer than in [-0.2, 1.2].
        boundary_supports: if dim == 1 { 0.0 } else { 2.0 },
    }
}

fn mm1_1d(ctx: &Ctx) -> Result<Section, String> {
    let c = mm1_case(1);
    let (runs, sol) = riemann_runs(ctx, &c, &[250, 500, 1000, 2000])?;
    let o = orders(&runs);
    let mut sec = Section {
        title: "Martí & Müller problem 1, 1D".into(),
        ..Section::default()
    };
    let _ = writeln!(
        sec.body,
        "Left n = 10, P = 40/3; right n = 1, P = 1e-6; Gamma = 5/3; t = 0.4; M4 kernel (eta 1.2), \
         SSP-RK3 at Courant 0.3, full dissipation with the switch. Exact: p* = {:.5}, v* = {:.5}, \
         shell density {:.4}. L1 over x in [0.1, 1].\n\n{}\nOrders (over the finest three): n {:.2}, v {:.2}, P {:.2}.\n",
        sol.p_star,
        sol.v_star,
        sol.rho_right_star,
        riemann_table(&runs, false),
        o[0],
        o[1],
        o[2]
    );
    riemann_finish(ctx, &c, &runs, &sol, sec)
}

fn mm1_2d(ctx: &Ctx) -> Result<Section, String> {
    mm1_multi_d(ctx, 2)
}

fn mm1_3d(ctx: &Ctx) -> Result<Section, String> {
    mm1_multi_d(ctx, 3)
}

/// Martí & Müller problem 1 in 2D or 3D: the same tube, lattices and solver choices; the 3D
/// targets are issue 11's (two thirds of Phantom's GR mode), the 2D ones the same figures at
/// the same count_left (see the section text for the derivation).
fn mm1_multi_d(ctx: &Ctx, dim: usize) -> Result<Section, String> {
    let c = mm1_case(dim);
    // The cross-section is fixed at 10 right-state spacings (10 x 10 in 3D), so the fluid
    // particle number is proportional to count_left: in 3D 42, 83 and 166 give about 21,000,
    // 42,000 and 85,000 (Phantom's runs in issue 11 had 44,000 and 88,000 fluid particles),
    // plus 8% held; in 2D about 1,500, 2,900 and 5,800.
    let (mid, fine) = (83, 166);
    let (runs, sol) = riemann_runs(ctx, &c, &[42, mid, fine])?;
    let o = orders(&runs);
    let mut sec = Section {
        title: format!("Martí & Müller problem 1, {dim}D"),
        ..Section::default()
    };
    let cross = if dim == 3 {
        "a periodic square cross-section 10 right-state spacings wide"
    } else {
        "a periodic width of 10 right-state spacings"
    };
    let neighbours = if dim == 3 { 113 } else { 28 };
    let _ = writeln!(
        sec.body,
        "As the 1D problem, in a tube x in [0, 1] between held end layers two kernel supports \
         thick (`boundary_supports = 2`; particle counts are fluid + held, the comparisons are at \
         equal count_left, so equal particles per length along x) with {cross}; each side a \
         glass (`lattice = \"glass\"`: copies of one periodic tile relaxed from random points by \
         a damped SPH pressure force, density rms about 1e-3), equal baryon number per particle; M6 kernel with eta = 1.0 (about {neighbours} neighbours); \
         conductivity alpha_u = 0.1 (Phantom's value; the scene default is 1); viscosity and \
         conductivity on van Leer-limited jumps reconstructed to each pair's midpoint \
         (`reconstruction = \"van_leer\"`, kernel-gradient slopes). \
         L1 over x in [0.1, 0.9] (|x - x0| < 0.4), volume-weighted. Exact shell density {:.4}.\n\n{}\nOrders (per \
         linear resolution along x): n {:.2}, v {:.2}, P {:.2}.\n",
        sol.rho_right_star,
        riemann_table(&runs, false),
        o[0],
        o[1],
        o[2]
    );
    if dim == 3 {
        let _ = writeln!(
            sec.body,
            "Phantom's GR mode on this kind of machine (issue 11; constant alpha = 1, close-packed \
             lattices, fixed end layers; the same volume-weighted L1 over |x - x0| < 0.4 at \
             t = 0.4): about 44,000 particles: L1 n 0.206, v 0.029, P 0.109, shell peak 4.45. The \
             targets are two thirds of these.\n"
        );
    } else {
        let _ = writeln!(
            sec.body,
            "Targets: the 3D problem's at the same count_left. The solution varies along x only, \
             and the L1 error of an SPH shock tube is set by the number of particles per length \
             along x (h / a fixed by eta): with equal baryon number per particle, the same \
             count_left gives the left state the same volume spacing a_L = 0.5 / count_left in \
             2D as in 3D, so count_left 83 (2D) stands where count_left 83 (3D, 42k particles) \
             stands. The right state is coarser relative to the left in 2D (a_R / a_L = 10^(1/2) \
             = 3.16 against 10^(1/3) = 2.15), and so is the shocked shell (1.40 a_L against \
             1.26 a_L), so these targets are, if anything, harder in 2D.\n"
        );
    }
    let at = |count: usize| {
        runs.iter()
            .find(|r| r.count_left == count)
            .ok_or("a resolution is missing".to_owned())
    };
    let (r44, r88) = (at(mid)?, at(fine)?);
    let (why, why_shell, why_fine) = if dim == 3 {
        (
            "two thirds of Phantom's GR mode at about equal particle number (issue 11)",
            "Phantom's GR mode reaches 4.45 of the exact 5.07 at 44k (issue 11)",
            "issue 11's target at about 88k (Phantom's GR mode: 0.11 there)",
        )
    } else {
        (
            "the 3D target at equal particles per length along x (count_left 83)",
            "the 3D target at equal particles per length along x",
            "the 3D target at equal particles per length along x (count_left 166)",
        )
    };
    for (k, lim, name) in [(0, 0.14, "L1(n)"), (1, 0.019, "L1(v)"), (2, 0.073, "L1(P)")] {
        sec.checks.push(Check::new(
            &format!("{name}, {} particles", r44.fluid()),
            r44.l1[k],
            Cmp::AtMost,
            lim,
            why,
        ));
    }
    sec.checks.push(Check::new(
        &format!("shell peak n, {} particles", r44.fluid()),
        r44.shell_peak,
        Cmp::AtLeast,
        4.5,
        why_shell,
    ));
    sec.checks.push(Check::new(
        &format!("L1(n), {} particles", r88.fluid()),
        r88.l1[0],
        Cmp::AtMost,
        0.085,
        why_fine,
    ));
    sec.checks.push(Check::new(
        "order of L1(n)",
        o[0],
        Cmp::AtLeast,
        0.8,
        "issue 11's target: close to the first order of a shock-dominated error",
    ));
    physical_check(&mut sec, &runs);
    sec.plots.push(riemann_plot(ctx, &c, r88, &sol, false)?);
    Ok(sec)
}

/// Martí & Müller (2003) problem 2, the strong blast wave.
pub(crate) fn mm2_case() -> RiemannCase {
    RiemannCase {
        key: "mm2_1d",
        dim: 1,
        left: [1.0, 1000.0, 0.0, 0.0],
        right: [1.0, 0.01, 0.0, 0.0],
        t_end: 0.4,
        lo: -0.2,
        hi: 1.2,
        interface: 0.5,
        // The open left end at -0.2 disturbs x < 0.127 by t = 0.4 (sound speed 0.816 of the hot
        // left state), so the window starts at 0.15.
        window: (0.15, 1.0),
        kernel: "M4",
        width_cells: 7.0,
        // Courant condition only (the acceleration criterion is a Newtonian estimate). The
        // step is set by the shell either way: a first run with accel = 0.3 took the same
        // ~5e-6 steps, because the shell's h is 37 times smaller than outside.
        accel: 0.0,
        lattice: "cubic",
        perturbation: 0.0,
        alpha_u: None,
        reconstruction: "none",
        boundary_supports: 0.0,
    }
}

fn mm2_1d(ctx: &Ctx) -> Result<Section, String> {
    let c = mm2_case();
    // The shell is compressed to N = W n = 37 in the computing frame, so h, and with it the
    // Courant step, is 37 times smaller there than outside: these runs take ~20 times the
    // steps of problem 1 at equal particle number.
    let counts: &[usize] = &[200, 400, 800, 1600];
    let (runs, sol) = riemann_runs(ctx, &c, counts)?;
    let o = orders(&runs);
    let mut sec = Section {
        title: "Martí & Müller problem 2 (strong blast wave), 1D".into(),
        ..Section::default()
    };
    let w_shell = 1.0 / (1.0 - sol.v_star * sol.v_star).sqrt();
    let _ = writeln!(
        sec.body,
        "Left P = 1000, right P = 0.01, n = 1 on both sides; Gamma = 5/3; t = 0.4. Exact: p* = \
         {:.3}, v* = {:.4} (shell Lorentz factor {:.2}), shell density {:.3}, shell width at t = 0.4 \
         only {:.4}. L1 over x in [0.15, 1] (the open left end's disturbance travels at the \
         left state's sound speed 0.816 and reaches x = 0.127 by t = 0.4).\n\n{}\nOrders (over the finest three): n {:.2}, v {:.2}, P {:.2}.\n",
        sol.p_star,
        sol.v_star,
        w_shell,
        sol.rho_right_star,
        match sol.right_wave {
            riemann::Wave::Shock { speed } => (speed - sol.v_star) * 0.4,
            riemann::Wave::Rarefaction { .. } => 0.0,
        },
        riemann_table(&runs, false),
        o[0],
        o[1],
        o[2]
    );
    riemann_finish(ctx, &c, &runs, &sol, sec)
}

fn tangential_1d(ctx: &Ctx) -> Result<Section, String> {
    let c = RiemannCase {
        key: "tangential_1d",
        dim: 1,
        left: [10.0, 40.0 / 3.0, 0.0, 0.9],
        right: [1.0, 1e-6, 0.0, 0.0],
        t_end: 0.4,
        lo: -0.2,
        hi: 1.2,
        interface: 0.5,
        window: (0.1, 1.0),
        kernel: "M4",
        width_cells: 7.0,
        accel: 0.3,
        lattice: "cubic",
        perturbation: 0.0,
        // With the scene default alpha_u = 1 the conductivity keeps moving heat across the
        // contact (its signal speed sqrt(|dP| / rho) sees the contact's pressure blip), which
        // changes the left star state's entropy, h and so v_t = const / (h W): the contact
        // then lags by 1.2e-3 at 4000 and at 8000 particles alike (1.4 and 2.7 local spacings).
        // At 0.1 (Phantom's value, the 3D problem's) the lag converges: 2.8e-3, 1.0e-3, 1.9e-4
        // at 1000, 2000, 4000, and L1(n) at 4000 is 0.020 instead of 0.057.
        alpha_u: Some(0.1),
        reconstruction: "none",
        boundary_supports: 0.0,
    };
    // The shell behind the shock is resolved only from about 2000 particles on (the peak
    // density reaches 4.1 of the exact 4.16 there), so the sweep goes to 4000.
    let (runs, sol) = riemann_runs(ctx, &c, &[500, 1000, 2000, 4000])?;
    let o = orders(&runs);
    let mut sec = Section {
        title: "Riemann problem with tangential velocity (Pons, Martí & Müller 2000), 1D".into(),
        ..Section::default()
    };
    let _ = writeln!(
        sec.body,
        "Martí & Müller problem 1 with tangential velocity v_t = 0.9 in the left state (W = 2.29 \
         there): the rarefaction now carries h W v_t as an invariant and the blast slows \
         (Pons et al. 2000). Exact: p* = {:.4}, v* = {:.4}, v_t* (left) = {:.4}, shell density {:.3}. \
         Conductivity alpha_u = 0.1 (at the scene default 1 the contact lags by 1.2e-3 at every \
         resolution). L1 over x in [0.1, 1].\n\n{}\nOrders (over the finest three): n {:.2}, v {:.2}, P {:.2}, v_t {:.2}.\n",
        sol.p_star,
        sol.v_star,
        sol.vt_left_star,
        sol.rho_right_star,
        riemann_table(&runs, true),
        o[0],
        o[1],
        o[2],
        o[3]
    );
    order_checks(&mut sec, &o);
    // SPH carries S_y = h W v_t per particle and does not diffuse it: the v_t jump at the
    // contact stays one particle sharp, and L1(v_t) is the jump times the offset of the
    // nearest particles from the exact contact, which is not monotone in resolution (see the
    // table). What it measures is where the contact is: the check is the contact position,
    // from particle identity (the last initially-left and first initially-right particle),
    // against x0 + v* t.
    let fine = runs.last().ok_or("no runs")?;
    let s = &fine.out.last;
    let (mut last_left, mut first_right) = (f64::NEG_INFINITY, f64::INFINITY);
    for a in 0..s.len() {
        if (s.id[a] as usize) < fine.count_left {
            last_left = last_left.max(s.x[a][0]);
        } else {
            first_right = first_right.min(s.x[a][0]);
        }
    }
    let x_contact = 0.5 * (last_left + first_right);
    let exact_contact = c.interface + sol.v_star * s.time;
    // One particle's extent in the left-star state: nu / N with nu = W_L n_L a_L, N = W_L* n_L*.
    let w_l = 1.0 / (1.0 - c.left[2] * c.left[2] - c.left[3] * c.left[3]).sqrt();
    let w_ls = 1.0 / (1.0 - sol.v_star * sol.v_star - sol.vt_left_star * sol.vt_left_star).sqrt();
    let a_l = (c.interface - c.lo) / fine.count_left as f64;
    let spacing = a_l * (w_l * c.left[0]) / (w_ls * sol.rho_left_star);
    let _ = writeln!(
        sec.body,
        "Contact at t = {}: {x_contact:.5} from particle identity (exact {exact_contact:.5}); \
         one left-star particle spacing is {spacing:.2e}.\n",
        s.time
    );
    sec.checks.push(Check::new(
        "contact position error / local spacing, finest",
        (x_contact - exact_contact).abs() / spacing,
        Cmp::AtMost,
        1.0,
        "the contact (where v_t jumps from 0.92 to 0) must move at v*: a Lagrangian scheme places it to within one particle spacing",
    ));
    physical_check(&mut sec, &runs);
    sec.plots.push(riemann_plot(
        ctx,
        &c,
        runs.last().ok_or("no runs")?,
        &sol,
        true,
    )?);
    Ok(sec)
}

// ---------------------------------------------------------------------------------------------
// Wall shocks

struct WallRun {
    w: f64,
    per_side: usize,
    out: Output,
    plateau: f64,
    oscillation: f64,
    speed: f64,
    l1n: f64,
    unphysical: f64,
}

fn wall_scene(w: f64, per_side: usize) -> String {
    let v = (1.0 - 1.0 / (w * w)).sqrt();
    format!(
        r#"name = "wall_{w:e}_{per_side}"
dimension = 1
end_time = 0.5

[spacetime]
kind = "minkowski"

[domain]
lo = [-1.0]
hi = [1.0]

[eos]
kind = "ideal_gas"
gamma = 1.6666666666666667

[particles]
kind = "riemann"
interface = 0.0
count_left = {per_side}
left = {{ n = 1.0, p = 1e-6, v = [{v}, 0.0, 0.0] }}
right = {{ n = 1.0, p = 1e-6, v = [{mv}, 0.0, 0.0] }}

[integrator]
kind = "ssp_rk3"
courant = 0.3
max_dt = 0.01

[output]
every = 0.5
"#,
        v = f(v),
        mv = f(-v),
    )
}

fn wall_run(ctx: &Ctx, w: f64, per_side: usize) -> Result<WallRun, String> {
    let out = run_scene(
        &ctx.runs,
        &format!("wall_{w:e}_{per_side}"),
        &wall_scene(w, per_side),
    )?;
    let s = &out.last;
    let t = s.time;
    let ex = grsph_exact::wall::WallShock::new(GAMMA, w, 1.0);
    // Shock position on each side: the first particle outward from x = 0 whose density is below
    // the mean of the two states.
    let mid = 0.5 * (ex.n1 + ex.n2);
    let mut order_idx: Vec<usize> = (0..s.len()).collect();
    order_idx.sort_by(|&a, &b| s.x[a][0].total_cmp(&s.x[b][0]));
    let right = order_idx
        .iter()
        .copied()
        .filter(|&a| s.x[a][0] > 0.0)
        .find(|&a| s.n[a] < mid);
    let left = order_idx
        .iter()
        .rev()
        .copied()
        .filter(|&a| s.x[a][0] < 0.0)
        .find(|&a| s.n[a] < mid);
    let (Some(r), Some(l)) = (right, left) else {
        return Err(format!("W = {w}: no shock found"));
    };
    let speed = 0.5 * (s.x[r][0] - s.x[l][0]) / t;
    // The plateau between the wall-heating layer and the shock.
    let xs = ex.shock_speed * t;
    let plat: Vec<f64> = (0..s.len())
        .filter(|&a| s.x[a][0].abs() > 0.25 * xs && s.x[a][0].abs() < 0.75 * xs)
        .map(|a| s.n[a] / ex.n2)
        .collect();
    let plateau = plat.iter().sum::<f64>() / plat.len().max(1) as f64;
    let (mn, mx) = plat
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    // Inside |x| < 0.4 the streams are still present at t = 0.5 (their tails reach |x| = 0.5).
    let l1n = l1(s, &|a| s.x[a][0].abs() < 0.4, &|a| s.n[a], &|a| {
        ex.sample(s.x[a][0].abs(), t).0
    });
    Ok(WallRun {
        w,
        per_side,
        plateau,
        oscillation: 0.5 * (mx - mn),
        speed,
        l1n,
        unphysical: physical(s),
        out,
    })
}

fn wall_shocks(ctx: &Ctx) -> Result<Section, String> {
    let ws: &[f64] = if ctx.quick {
        &[2.3, 1e3, 1e5]
    } else {
        &[2.3, 10.0, 100.0, 1e3, 1e4, 1e5]
    };
    let res = [150, 300, 600];
    let mut runs = Vec::new();
    for &w in ws {
        for &n in &res {
            runs.push(wall_run(ctx, w, n)?);
        }
    }
    let mut sec = Section {
        title: "Wall shocks, 1D, W = 2.3 to 1e5".into(),
        ..Section::default()
    };
    let _ = writeln!(
        sec.body,
        "Cold gas (n = 1, P = 1e-6) streams at Lorentz factor W onto the plane x = 0 from both \
         sides (the symmetry plane acts as the wall); t = 0.5, domain [-1, 1], M4, SSP-RK3 at \
         Courant 0.3, full dissipation. Exact: n2 = (Gamma W + 1)/(Gamma - 1), V_s = (Gamma - 1) W v \
         /(W + 1). The plateau is the mean n/n2 over 0.25 x_s < |x| < 0.75 x_s (outside the \
         wall-heating layer and the shock); the oscillation is half its peak-to-peak range there. \
         L1(n) over |x| < 0.4 (the streams' tails reach |x| = 0.5 at t = 0.5). Rosswog (2010, J. \
         Comput. Phys. 229, 8591) reached W = 5e4.\n"
    );
    let _ = writeln!(
        sec.body,
        "| W | particles/side | steps | plateau n/n2 | oscillation | V_s / exact | L1(n) | wall (s) |"
    );
    let _ = writeln!(sec.body, "|---|---|---|---|---|---|---|---|");
    for r in &runs {
        let ex = grsph_exact::wall::WallShock::new(GAMMA, r.w, 1.0);
        let _ = writeln!(
            sec.body,
            "| {:e} | {} | {} | {:.4} | {:.2e} | {:.4} | {:.4} | {:.1} |",
            r.w,
            r.per_side,
            r.out.summary.steps,
            r.plateau,
            r.oscillation,
            r.speed / ex.shock_speed,
            r.l1n,
            r.out.wall
        );
    }
    for &w in ws {
        let set: Vec<&WallRun> = runs
            .iter()
            .filter(|r| r.w.to_bits() == w.to_bits())
            .collect();
        let fine = set.last().ok_or("no runs")?;
        let ex = grsph_exact::wall::WallShock::new(GAMMA, w, 1.0);
        sec.checks.push(Check::new(
            &format!("W = {w:e}: |plateau n/n2 - 1|"),
            (fine.plateau - 1.0).abs(),
            Cmp::AtMost,
            0.02,
            "the scheme conserves baryon number, momentum and energy, so the plateau must satisfy the jump conditions; 2% allows the viscous start-up transient that SPH wall shocks carry",
        ));
        // The shock is located to within about two pre-shock particle spacings (1/per_side each).
        let pos_tol = 2.0 / fine.per_side as f64 / (ex.shock_speed * fine.out.last.time);
        sec.checks.push(Check::new(
            &format!("W = {w:e}: |V_s / exact - 1|"),
            (fine.speed / ex.shock_speed - 1.0).abs(),
            Cmp::AtMost,
            pos_tol,
            "the shock position is resolved to about two pre-shock particle spacings over the distance it travelled",
        ));
        sec.checks.push(Check::new(
            &format!("W = {w:e}: unphysical particles"),
            set.iter().map(|r| r.unphysical).sum(),
            Cmp::AtMost,
            0.0,
            "no NaN, non-positive density or negative pressure",
        ));
        let n: Vec<f64> = set.iter().map(|r| r.per_side as f64).collect();
        let e: Vec<f64> = set.iter().map(|r| r.l1n).collect();
        sec.checks.push(Check::new(
            &format!("W = {w:e}: order L1(n)"),
            order(&n, &e),
            Cmp::AtLeast,
            0.5,
            "a single shock converges at first order in L1; the wall-heating layer (a fixed number of particles) allows no better than about 1; 0.5 is the floor for a discontinuous solution",
        ));
    }
    // Plots: density and pressure profiles at 300 particles per side, normalised by the exact
    // post-shock values, against x / x_s.
    let mut dens = Vec::new();
    let mut pres = Vec::new();
    for r in runs.iter().filter(|r| r.per_side == 300) {
        let ex = grsph_exact::wall::WallShock::new(GAMMA, r.w, 1.0);
        let s = &r.out.last;
        let xs = ex.shock_speed * s.time;
        let mut pts: Vec<(f64, f64, f64)> = (0..s.len())
            .filter(|&a| s.x[a][0] > 0.0 && s.x[a][0] < 2.0 * xs)
            .map(|a| (s.x[a][0] / xs, s.n[a] / ex.n2, s.p[a] / ex.p2))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        dens.push(Series {
            label: format!("W = {:e}", r.w),
            points: pts.iter().map(|p| (p.0, p.1)).collect(),
            style: Style::Line,
        });
        pres.push(Series {
            label: format!("W = {:e}", r.w),
            points: pts.iter().map(|p| (p.0, p.2)).collect(),
            style: Style::Line,
        });
    }
    let exact_step = Series {
        label: "exact".into(),
        points: vec![(0.0, 1.0), (1.0, 1.0), (1.0, 0.0), (2.0, 0.0)],
        style: Style::Line,
    };
    let mut d_series = vec![Series {
        label: exact_step.label.clone(),
        points: exact_step.points.clone(),
        style: Style::Line,
    }];
    d_series.extend(dens);
    let mut p_series = vec![exact_step];
    p_series.extend(pres);
    let file = "wall_shocks.png".to_owned();
    figure(
        &ctx.plots.join(&file),
        &[
            Panel {
                title: "wall shocks: n / n2 (300 particles per side)".into(),
                x_label: "x / x_shock".into(),
                y_label: "n / n2".into(),
                log_y: false,
                log_x: false,
                series: d_series,
            },
            Panel {
                title: "wall shocks: P / P2".into(),
                x_label: "x / x_shock".into(),
                y_label: "P / P2".into(),
                log_y: false,
                log_x: false,
                series: p_series,
            },
        ],
    )?;
    sec.plots.push(file);
    Ok(sec)
}

// ---------------------------------------------------------------------------------------------
// Dust on geodesics

/// Areal (Boyer-Lindquist) radius and azimuth of a snapshot particle.
fn orbit_r_phi(metric: &str, s: &Snapshot, a: usize) -> (f64, f64) {
    use grsph_metric::Metric as _;
    let x = s.x[a];
    let phi = x[1].atan2(x[0]);
    let r = match metric {
        "schwarzschild" => {
            let ri = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
            ri * (1.0 + 0.5 / ri).powi(2)
        }
        _ => grsph_metric::KerrBoyerLindquist::new(1.0, KERR_SPIN)
            .map(|m| m.radial_coordinate(&x))
            .unwrap_or(f64::NAN),
    };
    (r, phi)
}

pub(crate) const KERR_SPIN: f64 = 0.9;

/// Steps per radial period of the eccentric orbits.
const ECC_STEPS: [f64; 3] = [400.0, 800.0, 1600.0];

pub(crate) fn orbit_scene(
    metric: &str,
    radius: f64,
    sense: &str,
    factor: f64,
    t_end: f64,
    dt: f64,
    every: f64,
) -> String {
    orbit_scene_with(metric, radius, sense, factor, t_end, dt, every, "ssp_rk3")
}

/// As [`orbit_scene`] with the scene integrator named `integrator`.
pub(crate) fn orbit_scene_with(
    metric: &str,
    radius: f64,
    sense: &str,
    factor: f64,
    t_end: f64,
    dt: f64,
    every: f64,
    integrator: &str,
) -> String {
    let spacetime = if metric == "schwarzschild" {
        "kind = \"schwarzschild_isotropic\"\nmass = 1.0".to_owned()
    } else {
        format!(
            "kind = \"kerr_boyer_lindquist\"\nmass = 1.0\nspin = {}",
            f(KERR_SPIN)
        )
    };
    format!(
        r#"name = "orbit"
dimension = 3
end_time = {t}

[spacetime]
{spacetime}

[eos]
kind = "dust"

[particles]
kind = "geodesics"
orbits = [{{ radius = {r}, sense = "{sense}", omega_factor = {fac} }}]

[integrator]
kind = "{integrator}"
fixed_dt = {dt}

[output]
every = {every}
"#,
        t = f(t_end),
        r = f(radius),
        fac = f(factor),
        dt = f(dt),
        every = f(every),
    )
}

/// Unwrapped azimuth and areal radius over all snapshots: (t, phi, r).
pub(crate) fn orbit_track(metric: &str, out: &Output) -> Result<Vec<(f64, f64, f64)>, String> {
    Ok(orbit_track_of(metric, &all_snapshots(out)?))
}

/// As [`orbit_track`], from the snapshots in order.
pub(crate) fn orbit_track_of(metric: &str, snaps: &[Snapshot]) -> Vec<(f64, f64, f64)> {
    let mut track: Vec<(f64, f64, f64)> = Vec::new();
    for s in snaps {
        let (r, phi) = orbit_r_phi(metric, s, 0);
        let phi = match track.last() {
            Some(&(_, prev, _)) => {
                let mut p = phi;
                while p - prev > std::f64::consts::PI {
                    p -= 2.0 * std::f64::consts::PI;
                }
                while p - prev < -std::f64::consts::PI {
                    p += 2.0 * std::f64::consts::PI;
                }
                p
            }
            None => phi,
        };
        track.push((s.time, phi, r));
    }
    track
}

fn orbits(ctx: &Ctx) -> Result<Section, String> {
    use grsph_exact::orbits::{EquatorialOrbit, circular_omega, isco};
    let mut sec = Section {
        title: "Dust on geodesics: circular and eccentric orbits".into(),
        ..Section::default()
    };
    let _ = writeln!(
        sec.body,
        "Single test particles (dust: no neighbour search, no pair loop) on equatorial orbits, \
         SSP-RK3 with fixed steps of T/N (T the orbital or radial period). Schwarzschild in \
         isotropic coordinates, Kerr (a = 0.9) in Boyer-Lindquist Cartesian form. Circular orbits \
         run 100 orbits: radius drift max |r/r0 - 1| and phase error phi - Omega t at the end \
         (Omega from Bardeen, Press & Teukolsky 1972). Eccentric orbits start at apoastron r_a = \
         10 M and run 10 radial periods; the measured periastron advance per radial period is \
         phi(10 T_r)/10 - 2 pi, against the orbit integral (grsph-exact::orbits).\n"
    );
    let _ = writeln!(
        sec.body,
        "| orbit | N = T/dt | steps | max drift r/r0 - 1 | final phase error | wall (s) |"
    );
    let _ = writeln!(sec.body, "|---|---|---|---|---|---|");
    // SSP-RK3 is not symplectic: at 200 steps per orbit it drifts by ~1% in radius over 100
    // orbits (as it does on a Newtonian Kepler orbit), so the sweep starts at 400.
    let steps_per = [400.0, 800.0, 1600.0];
    let mut phase_plot = Vec::new();
    let mut radius_plot = Vec::new();
    let circular: Vec<(&str, &str, f64, &str)> = vec![
        ("Schwarzschild r = 10M", "schwarzschild", 10.0, "prograde"),
        ("Schwarzschild ISCO 6M", "schwarzschild", 6.0, "prograde"),
        ("Kerr prograde r = 10M", "kerr", 10.0, "prograde"),
        ("Kerr retrograde r = 10M", "kerr", 10.0, "retrograde"),
        (
            "Kerr prograde ISCO",
            "kerr",
            isco(1.0, KERR_SPIN),
            "prograde",
        ),
        (
            "Kerr retrograde ISCO",
            "kerr",
            isco(1.0, -KERR_SPIN),
            "retrograde",
        ),
    ];
    for (label, metric, r0, sense) in circular {
        let a = match (metric, sense) {
            ("schwarzschild", _) => 0.0,
            (_, "prograde") => KERR_SPIN,
            _ => -KERR_SPIN,
        };
        let omega = circular_omega(1.0, a, r0);
        let period = 2.0 * std::f64::consts::PI / omega;
        let t_end = 100.0 * period;
        let mut errs = Vec::new();
        for (k, &n) in steps_per.iter().enumerate() {
            let name = format!("orbit_{metric}_{sense}_{r0:.3}_{n}");
            let out = run_scene(
                &ctx.runs,
                &name,
                &orbit_scene(metric, r0, sense, 1.0, t_end, period / n, period / 4.0),
            )?;
            // Retrograde orbits run clockwise (phi decreases); omega is the magnitude.
            let sign = if sense == "retrograde" { -1.0 } else { 1.0 };
            let track: Vec<(f64, f64, f64)> = orbit_track(metric, &out)?
                .into_iter()
                .map(|(t, phi, r)| (t, sign * phi, r))
                .collect();
            let drift = track
                .iter()
                .map(|p| (p.2 / r0 - 1.0).abs())
                .fold(0.0, f64::max);
            let &(t, phi, _) = track.last().ok_or("no snapshots")?;
            let phase = phi - omega * t;
            errs.push(phase.abs());
            let _ = writeln!(
                sec.body,
                "| {label} | {n} | {} | {drift:.2e} | {phase:.2e} | {:.1} |",
                out.summary.steps, out.wall
            );
            if k == steps_per.len() - 1 {
                phase_plot.push(Series {
                    label: label.to_owned(),
                    points: track
                        .iter()
                        .map(|p| (p.0 / period, (p.1 - omega * p.0).abs()))
                        .collect(),
                    style: Style::Line,
                });
                radius_plot.push(Series {
                    label: label.to_owned(),
                    points: track
                        .iter()
                        .map(|p| (p.0 / period, (p.2 / r0 - 1.0).abs()))
                        .collect(),
                    style: Style::Line,
                });
                if label.contains("ISCO") {
                    sec.checks.push(Check::new(
                        &format!("{label}: radius drift over 100 orbits (N = {n})"),
                        drift,
                        Cmp::AtMost,
                        0.05,
                        "at the ISCO the effective potential has an inflection point: an energy error dE moves the orbit by O(sqrt(dE)) and nothing pulls it back, so the check is only that it neither plunged nor escaped (within 5%)",
                    ));
                } else {
                    sec.checks.push(Check::new(
                        &format!("{label}: radius drift over 100 orbits (N = {n})"),
                        drift,
                        Cmp::AtMost,
                        1e-3,
                        "a stable circular orbit must stay circular: a drift above 0.1% over 100 orbits at 1600 steps per orbit would show an inconsistent force (RK3's own drift is about 3e-5 here, as on a Newtonian Kepler orbit)",
                    ));
                }
            }
        }
        if label.contains("ISCO") {
            sec.checks.push(Check::new(
                &format!("{label}: order of the phase error in dt"),
                order(&steps_per, &errs),
                Cmp::AtLeast,
                1.3,
                "marginal stability: the radius (and so the frequency) error goes like sqrt(dE) with dE ~ dt^3, i.e. order 3/2",
            ));
        } else {
            sec.checks.push(Check::new(
                &format!("{label}: order of the phase error in dt"),
                order(&steps_per, &errs),
                Cmp::AtLeast,
                2.5,
                "SSP-RK3 is third order; the phase error must converge at about 3",
            ));
        }
    }
    let _ = writeln!(
        sec.body,
        "\n| eccentric orbit | N = T_r/dt | steps | advance (exact) | advance (grsph) | relative error | r(10 T_r)/r_a - 1 |"
    );
    let _ = writeln!(sec.body, "|---|---|---|---|---|---|---|");
    for (label, metric, a, factor) in [
        (
            "Schwarzschild, r_a = 10M, Omega = 0.95 circular",
            "schwarzschild",
            0.0,
            0.95,
        ),
        (
            "Kerr prograde, r_a = 10M, Omega = 0.9 circular",
            "kerr",
            KERR_SPIN,
            0.9,
        ),
    ] {
        let omega = factor * circular_omega(1.0, a, 10.0);
        let orbit =
            EquatorialOrbit::from_turning_point(1.0, a, 10.0, omega).map_err(|e| e.to_string())?;
        let exact = orbit.periastron_advance();
        let t_r = orbit.radial_period();
        let mut errs = Vec::new();
        for &n in &ECC_STEPS {
            let name = format!("eccentric_{metric}_{n}");
            let out = run_scene(
                &ctx.runs,
                &name,
                &orbit_scene(
                    metric,
                    10.0,
                    "prograde",
                    factor,
                    10.0 * t_r,
                    t_r / n,
                    t_r / 8.0,
                ),
            )?;
            let track = orbit_track(metric, &out)?;
            let &(t, phi, r) = track.last().ok_or("no snapshots")?;
            if (t - 10.0 * t_r).abs() > 1e-9 * t_r {
                return Err(format!(
                    "{label}: run ended at t = {t}, not 10 T_r = {}",
                    10.0 * t_r
                ));
            }
            let advance = phi / 10.0 - 2.0 * std::f64::consts::PI;
            let rel = (advance - exact).abs() / exact;
            errs.push(rel);
            let _ = writeln!(
                sec.body,
                "| {label} | {n} | {} | {exact:.8} | {advance:.8} | {rel:.2e} | {:.2e} |",
                out.summary.steps,
                r / 10.0 - 1.0
            );
        }
        sec.checks.push(Check::new(
            &format!("{label}: order of the periastron-advance error in dt"),
            order(&ECC_STEPS, &errs),
            Cmp::AtLeast,
            2.5,
            "SSP-RK3 is third order",
        ));
        sec.checks.push(Check::new(
            &format!("{label}: relative advance error, N = {}", ECC_STEPS[2]),
            errs[2],
            Cmp::AtMost,
            1e-3,
            "a wrong force term (a missing shift or d_i g component) changes the advance at O(1) or O(a/r); 0.1% at the finest step separates that from integration error",
        ));
    }
    let file = "orbits.png".to_owned();
    figure(
        &ctx.plots.join(&file),
        &[
            Panel {
                title: "circular orbits: |phase error| (N = 1600)".into(),
                x_label: "orbits".into(),
                y_label: "|phi - Omega t| (rad)".into(),
                log_y: true,
                log_x: false,
                series: phase_plot,
            },
            Panel {
                title: "circular orbits: radius drift (N = 1600)".into(),
                x_label: "orbits".into(),
                y_label: "|r / r0 - 1|".into(),
                log_y: true,
                log_x: false,
                series: radius_plot,
            },
        ],
    )?;
    sec.plots.push(file);
    Ok(sec)
}

// ---------------------------------------------------------------------------------------------
// FLRW

fn flrw(ctx: &Ctx) -> Result<Section, String> {
    let (t0, p_exp, t_end, n0, p0) = (1.0, 2.0 / 3.0, 4.0, 1.0, 0.2);
    let u0 = p0 / ((GAMMA - 1.0) * n0);
    let a_end = grsph_exact::flrw::scale_factor(t0, p_exp, t_end);
    let (n_ex, u_ex, _) = grsph_exact::flrw::adiabatic(GAMMA, n0, u0, 1.0, a_end);
    let mut sec = Section {
        title: "FLRW: adiabatic expansion of a uniform gas (d_t g term of eq. 39)".into(),
        ..Section::default()
    };
    let _ = writeln!(
        sec.body,
        "A uniform ideal gas (n = 1, P = 0.2, Gamma = 5/3) at rest in comoving coordinates on a \
         periodic 8^3 cubic lattice, flat FLRW with a = (t/t0)^(2/3), from t0 = 1 to t = 4 (a grows \
         by {a_end:.4}). Exact: n a^3 and P n^-Gamma constant (grsph-exact::flrw), from each \
         particle's initial n and u (nominally n = {n_ex:.6}, u = {u_ex:.6} at t = 4). Fixed steps; \
         errors are the largest relative deviation over the particles.\n\n| dt | steps | max |n/n_exact - 1| | max |u/u_exact - 1| | wall (s) |\n|---|---|---|---|---|"
    );
    let dts = [0.2, 0.1, 0.05];
    let (mut en, mut eu) = (Vec::new(), Vec::new());
    for &dt in &dts {
        let text = format!(
            r#"name = "flrw"
dimension = 3
end_time = {t_end}

[spacetime]
kind = "flrw"
t0 = {t0}
exponent = {p_exp}

[domain]
lo = [0.0, 0.0, 0.0]
hi = [1.0, 1.0, 1.0]
periodic = [true, true, true]

[eos]
kind = "ideal_gas"
gamma = 1.6666666666666667

[particles]
kind = "uniform"
lattice = "cubic"
spacing = 0.125
state = {{ n = {n0}, p = {p0} }}

[integrator]
kind = "ssp_rk3"
fixed_dt = {dt}

[output]
every = {t_end}
"#,
            t_end = f(t_end),
            t0 = f(t0),
            p_exp = f(p_exp),
            n0 = f(n0),
            p0 = f(p0),
            dt = f(dt),
        );
        let out = run_scene(&ctx.runs, &format!("flrw_{dt}"), &text)?;
        let s = &out.last;
        if (s.time - t_end).abs() > 1e-9 {
            return Err(format!("FLRW run ended at t = {}, not {t_end}", s.time));
        }
        // The reference starts from the run's own initial n and u (the kernel sum on a lattice
        // differs from the nominal n = 1 by the SPH density-estimate error, ~1e-3 for M4).
        let first = Snapshot::read(out.summary.snapshots.first().ok_or("no snapshot")?)
            .map_err(|e| e.to_string())?;
        let (mut dn, mut du) = (0.0f64, 0.0f64);
        for a in 0..s.len() {
            let (n_a, u_a, _) =
                grsph_exact::flrw::adiabatic(GAMMA, first.n[a], first.u[a], 1.0, a_end);
            dn = dn.max((s.n[a] / n_a - 1.0).abs());
            du = du.max((s.u[a] / u_a - 1.0).abs());
        }
        en.push(dn);
        eu.push(du);
        let _ = writeln!(
            sec.body,
            "| {dt} | {} | {dn:.2e} | {du:.2e} | {:.1} |",
            out.summary.steps, out.wall
        );
    }
    let inv: Vec<f64> = dts.iter().map(|d| 1.0 / d).collect();
    sec.checks.push(Check::new(
        "order of the u error in dt",
        order(&inv, &eu),
        Cmp::AtLeast,
        2.5,
        "the lattice stays uniform by symmetry, so the only error is SSP-RK3's (third order)",
    ));
    sec.checks.push(Check::new(
        "max |n/n_exact - 1|, dt = 0.05",
        *en.last().ok_or("no runs")?,
        Cmp::AtMost,
        1e-6,
        "n = N / (a^3 Theta) follows from the lattice's comoving density exactly; only the (tiny) velocity error enters",
    ));
    Ok(sec)
}

// ---------------------------------------------------------------------------------------------
// A gas cloud on Kerr

fn kerr_cloud(ctx: &Ctx) -> Result<Section, String> {
    let t_end = 20.0;
    let dts = [0.2, 0.1, 0.05];
    let mut sec = Section {
        title: "3D gas cloud on Kerr (a = 0.9, Kerr-Schild) with dissipation: conservation".into(),
        ..Section::default()
    };
    let _ = writeln!(
        sec.body,
        "A cube of gas (n = 1, P = 0.01, Gamma = 5/3, 8^3 particles, spacing 0.5) between x = 14 \
         and 18 M, moving at v_y = 0.25 (about the circular speed) around a Kerr black hole (a = 0.9, Kerr-Schild), with \
         viscosity, conductivity and the switch on; open boundaries, so it expands, falls and \
         shears. The metric is stationary and axisymmetric, so the total canonical energy \
         sum nu e (eq. 31) and angular momentum sum nu (x S_y - y S_x) are conserved by the \
         semi-discrete equations (`../shared/PHYSICS-NOTES.md`); what remains is the \
         integrator's error. Fixed steps, t = 0 to {t_end}.\n\n| dt | steps | |dE/E| | |dL/L| | wall (s) |\n|---|---|---|---|---|"
    );
    let (mut ee, mut el) = (Vec::new(), Vec::new());
    for &dt in &dts {
        let text = format!(
            r#"name = "kerr_cloud"
dimension = 3
end_time = {t}

[spacetime]
kind = "kerr_schild"
mass = 1.0
spin = 0.9

[domain]
lo = [14.0, -2.0, -2.0]
hi = [18.0, 2.0, 2.0]

[eos]
kind = "ideal_gas"
gamma = 1.6666666666666667

[particles]
kind = "uniform"
lattice = "cubic"
spacing = 0.5
state = {{ n = 1.0, p = 0.01, v = [0.0, 0.25, 0.0] }}

[integrator]
kind = "ssp_rk3"
fixed_dt = {dt}

[output]
every = {t}
"#,
            t = f(t_end),
            dt = f(dt),
        );
        let out = run_scene(&ctx.runs, &format!("kerr_cloud_{dt}"), &text)?;
        // Totals from the first and last snapshots (the diagnostics table has a row at the
        // start of every step, so none at the end time).
        let first = Snapshot::read(out.summary.snapshots.first().ok_or("no snapshot")?)
            .map_err(|e| e.to_string())?;
        let last = &out.last;
        if (last.time - t_end).abs() > 1e-9 {
            return Err(format!("the cloud run ended at t = {}", last.time));
        }
        let totals = |s: &Snapshot| {
            let e: f64 = (0..s.len()).map(|a| s.nu[a] * s.e[a]).sum();
            let l: f64 = (0..s.len())
                .map(|a| s.nu[a] * (s.x[a][0] * s.s[a][1] - s.x[a][1] * s.s[a][0]))
                .sum();
            (e, l)
        };
        let ((e0, l0), (e1, l1)) = (totals(&first), totals(last));
        let de = ((e1 - e0) / e0).abs();
        let dl = ((l1 - l0) / l0).abs();
        ee.push(de);
        el.push(dl);
        let _ = writeln!(
            sec.body,
            "| {dt} | {} | {de:.2e} | {dl:.2e} | {:.1} |",
            out.summary.steps, out.wall
        );
    }
    let inv: Vec<f64> = dts.iter().map(|d| 1.0 / d).collect();
    sec.checks.push(Check::new(
        "largest |dE/E|",
        ee.iter().copied().fold(0.0, f64::max),
        Cmp::AtMost,
        1e-12,
        "E = sum nu e is a linear invariant of the semi-discrete system (antisymmetric pair terms, no source on a stationary metric), and every Runge-Kutta method preserves linear invariants exactly: only round-off of the sums remains",
    ));
    sec.checks.push(Check::new(
        "order of the angular-momentum drift in dt",
        order(&inv, &el),
        Cmp::AtLeast,
        2.5,
        "as for E: L_z is conserved by the semi-discrete equations on an axisymmetric metric",
    ));
    Ok(sec)
}

// ---------------------------------------------------------------------------------------------
// Michel accretion

fn michel_scene(count: usize, t_end: f64) -> String {
    format!(
        r#"name = "michel_{count}"
dimension = 3
end_time = {t}

[spacetime]
kind = "kerr_schild"
mass = 1.0
spin = 0.0

[eos]
kind = "ideal_gas"
gamma = 1.6666666666666667

[particles]
kind = "michel"
sonic_radius = 8.0
sonic_density = 1.0
accretion_radius = 2.1
boundary_radius = 21.0
outer_radius = 27.0
count = {count}

# A smooth, shock-free inflow: no shock dissipation is called for (the switch would see the
# converging flow as compression and heat it).
[effects]
viscosity = false
conductivity = false
switch = false

[integrator]
kind = "ssp_rk3"
courant = 0.3

[output]
every = {t}
"#,
        t = f(t_end),
    )
}

fn michel(ctx: &Ctx) -> Result<Section, String> {
    use grsph_metric::Metric as _;
    let sol = grsph_exact::michel::Michel::new(1.0, GAMMA, 8.0, 1.0);
    let t_end = 20.0;
    let counts: &[usize] = &[10_000, 20_000, 40_000];
    let mut sec = Section {
        title: "Michel accretion onto a Schwarzschild black hole (3D, Kerr-Schild)".into(),
        ..Section::default()
    };
    let _ = writeln!(
        sec.body,
        "Michel's (1972) transonic inflow with sonic radius r_c = 8M, Gamma = 5/3 and n = 1 at \
         r_c (grsph-exact::michel: K = {:.6}, u^r(r_c) = {:.6}), on Kerr-Schild coordinates with \
         a = 0 (horizon-penetrating). Equal-baryon-number particles on spherical shells one \
         local spacing apart; particles inside r = 2.1M are accreted (removed), those beyond \
         r = 21M are held on the exact solution, and a new shell is injected at 27M whenever the \
         outermost one has moved in by a spacing. No dissipation (a smooth flow). The run starts \
         on the exact solution and goes to t = {t_end}M (the supersonic region is flushed \
         several times, about one sound-crossing of the subsonic region); L1 are relative, \
         sum V |q - q_exact| / sum V |q_exact|, over 3M <= r <= 20M.\n\n\
         | particles (start) | particles (end) | steps | L1(n)/n | L1(u^r)/u^r | wall (s) |\n|---|---|---|---|---|---|",
        sol.k, -sol.u_c
    );
    let mut e_n = Vec::new();
    let mut e_u = Vec::new();
    let mut res = Vec::new();
    let mut last_out = None;
    for &count in counts {
        let out = run_scene(
            &ctx.runs,
            &format!("michel_{count}"),
            &michel_scene(count, t_end),
        )?;
        let s = &out.last;
        let first = Snapshot::read(out.summary.snapshots.first().ok_or("no snapshot")?)
            .map_err(|e| e.to_string())?;
        let metric = grsph_metric::KerrSchild::new(1.0, 0.0).map_err(|e| e.to_string())?;
        let rad = |a: usize| metric.radial_coordinate(&s.x[a]);
        let u_r = |a: usize| {
            let r = rad(a);
            s.theta[a] * (0..3).map(|k| s.v[a][k] * s.x[a][k]).sum::<f64>() / r
        };
        let keep = |a: usize| (3.0..=20.0).contains(&rad(a));
        let vol = volumes(s);
        let (mut num_n, mut den_n, mut num_u, mut den_u) = (0.0, 0.0, 0.0, 0.0);
        for a in (0..s.len()).filter(|&a| keep(a)) {
            let ex = sol.at(rad(a));
            num_n += vol[a] * (s.n[a] - ex.n).abs();
            den_n += vol[a] * ex.n;
            num_u += vol[a] * (u_r(a) - ex.u_r).abs();
            den_u += vol[a] * ex.u_r.abs();
        }
        let (ln, lu) = (num_n / den_n, num_u / den_u);
        let _ = writeln!(
            sec.body,
            "| {} | {} | {} | {ln:.4} | {lu:.4} | {:.1} |",
            first.len(),
            s.len(),
            out.summary.steps,
            out.wall
        );
        e_n.push(ln);
        e_u.push(lu);
        res.push((first.len() as f64).cbrt());
        last_out = Some(out);
    }
    let (on, ou) = (order(&res, &e_n), order(&res, &e_u));
    let _ = writeln!(
        sec.body,
        "\nOrders per linear resolution: n {on:.2}, u^r {ou:.2}.\n"
    );
    sec.checks.push(Check::new(
        "order of L1(n)",
        on,
        Cmp::AtLeast,
        1.0,
        "a smooth flow: SPH's kernel error is O(h^2) on ordered particles, reduced towards O(h) by the shell-to-shell disorder; 1 is the floor",
    ));
    sec.checks.push(Check::new(
        "order of L1(u^r)",
        ou,
        Cmp::AtLeast,
        1.0,
        "as for n",
    ));
    sec.checks.push(Check::new(
        &format!("L1(n)/n at {} particles", counts[counts.len() - 1]),
        *e_n.last().ok_or("no runs")?,
        Cmp::AtMost,
        0.05,
        "the settled flow must stay on the steady solution: 5% is about the density error of the kernel sum at the resolution of 3M (h/r ~ 0.15) and far below the O(1) departure of a flow that has not settled or lost its boundaries",
    ));
    // Profile plot of the finest run.
    let out = last_out.ok_or("no runs")?;
    let s = &out.last;
    let metric = grsph_metric::KerrSchild::new(1.0, 0.0).map_err(|e| e.to_string())?;
    let line: Vec<(f64, grsph_exact::michel::MichelState)> = (0..=400)
        .map(|k| {
            let r = 2.1 + (27.0 - 2.1) * f64::from(k) / 400.0;
            (r, sol.at(r))
        })
        .collect();
    let pts: Vec<(f64, f64, f64)> = (0..s.len())
        .step_by((s.len() / 5000).max(1))
        .map(|a| {
            let r = metric.radial_coordinate(&s.x[a]);
            let ur = s.theta[a] * (0..3).map(|k| s.v[a][k] * s.x[a][k]).sum::<f64>() / r;
            (r, s.n[a], ur)
        })
        .collect();
    let file = "michel.png".to_owned();
    figure(
        &ctx.plots.join(&file),
        &[
            Panel {
                title: format!("Michel: n at t = {t_end} ({} particles)", s.len()),
                x_label: "r / M".into(),
                y_label: "n".into(),
                log_y: true,
                log_x: false,
                series: vec![
                    Series {
                        label: "exact".into(),
                        points: line.iter().map(|(r, e)| (*r, e.n)).collect(),
                        style: Style::Line,
                    },
                    Series {
                        label: "grsph".into(),
                        points: pts.iter().map(|p| (p.0, p.1)).collect(),
                        style: Style::Dots,
                    },
                ],
            },
            Panel {
                title: "Michel: u^r".into(),
                x_label: "r / M".into(),
                y_label: "u^r".into(),
                log_y: false,
                log_x: false,
                series: vec![
                    Series {
                        label: "exact".into(),
                        points: line.iter().map(|(r, e)| (*r, e.u_r)).collect(),
                        style: Style::Line,
                    },
                    Series {
                        label: "grsph".into(),
                        points: pts.iter().map(|p| (p.0, p.2)).collect(),
                        style: Style::Dots,
                    },
                ],
            },
        ],
    )?;
    sec.plots.push(file);
    Ok(sec)
}

/// `grsph-validate riemann-l1 SNAPSHOT [LO HI]`: the volume-weighted L1 errors of n, v^x and P
/// of a Riemann-problem snapshot against the exact solution of its own scene (Minkowski, ideal
/// gas), over LO <= x <= HI (default |x - x0| < 0.4), and the shell's peak density, computed as
/// the suite computes them. For comparing a run made outside the suite like with like.
pub(crate) fn riemann_l1(
    path: &std::path::Path,
    window: Option<(f64, f64)>,
) -> Result<String, String> {
    use grsph_io::scene::{EosSpec, ParticlesSpec, SpacetimeSpec};
    let s = Snapshot::read(path).map_err(|e| e.to_string())?;
    let scene = grsph_io::Scene::from_toml(&s.scene, &path.display().to_string())
        .map_err(|e| e.to_string())?;
    let ParticlesSpec::Riemann {
        interface,
        left,
        right,
        ..
    } = scene.particles
    else {
        return Err("the snapshot's scene is not a Riemann problem".into());
    };
    let EosSpec::IdealGas { gamma } = scene.eos else {
        return Err("the snapshot's scene has no ideal-gas EOS".into());
    };
    if !matches!(scene.spacetime, SpacetimeSpec::Minkowski) {
        return Err("the exact solution is for Minkowski only".into());
    }
    let st = |f: grsph_io::scene::FluidState| State {
        rho: f.n,
        p: f.p,
        v: f.v[0],
        vt: f.v[1],
    };
    let sol = riemann::solve(gamma, st(left), st(right)).map_err(|e| e.to_string())?;
    let t = s.time - scene.start_time();
    if !(t > 0.0) {
        return Err(format!(
            "the snapshot is at the scene's start time (t = {}): the Riemann solution is its \
             initial data there; give a later snapshot",
            s.time
        ));
    }
    let (lo, hi) = window.unwrap_or((interface - 0.4, interface + 0.4));
    let ex = |a: usize| sol.sample((s.x[a][0] - interface) / t);
    let keep = |a: usize| s.x[a][0] >= lo && s.x[a][0] <= hi;
    let l1n = l1(&s, &keep, &|a| s.n[a], &|a| ex(a).rho);
    let l1v = l1(&s, &keep, &|a| s.v[a][0], &|a| ex(a).v);
    let l1p = l1(&s, &keep, &|a| s.p[a], &|a| ex(a).p);
    let x_contact = interface + sol.v_star * t;
    let x_shock = match sol.right_wave {
        riemann::Wave::Shock { speed } => interface + speed * t,
        riemann::Wave::Rarefaction { head, .. } => interface + head * t,
    };
    let shell_peak = (0..s.len())
        .filter(|&a| s.x[a][0] > x_contact && s.x[a][0] < x_shock + 0.02)
        .map(|a| s.n[a])
        .fold(0.0, f64::max);
    Ok(format!(
        "{}: {} particles, t = {t}, window [{lo}, {hi}]: L1(n) = {l1n:.4}, L1(v) = {l1v:.4}, \
         L1(P) = {l1p:.4}, shell peak n = {shell_peak:.3} (exact {:.3})",
        path.display(),
        s.len(),
        sol.rho_right_star
    ))
}
