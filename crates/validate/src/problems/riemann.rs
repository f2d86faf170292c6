//! Planar Riemann problems in 1D: the shared tube set-up, runs, tables and plots, and
//! Martí & Müller problems 1 and 2 and the tangential-velocity problem.

use super::*;
use grsph_exact::riemann::{self, State};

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
    pub(crate) kernel: KernelKind,
    /// Transverse box width in units of the right state's lattice spacing (3D only).
    pub(crate) width_cells: f64,
    /// Acceleration-criterion coefficient of the time step (0: Courant condition only).
    pub(crate) accel: f64,
    /// Scene lattice of the Riemann generator (2D/3D only).
    pub(crate) lattice: RiemannLattice,
    /// Random displacement in units of the smallest lattice spacing (0: none).
    pub(crate) perturbation: f64,
    /// Conductivity coefficient `effects.alpha_u` (the scene default when `None`).
    pub(crate) alpha_u: Option<f64>,
    /// `effects.reconstruction` of the validation's scene (the accuracy sweep sets its own
    /// through `Knobs`).
    pub(crate) reconstruction: ReconstructionKind,
    /// `particles.boundary_supports`: held end layers this many kernel supports thick (0: open
    /// ends).
    pub(crate) boundary_supports: f64,
}

pub(super) struct RiemannRun {
    pub(super) count_left: usize,
    /// Held (boundary) particles of the run (0 with open ends).
    held: usize,
    out: Output,
    /// L1 of n, v^x, P (and v^t where the problem has one).
    pub(super) l1: [f64; 4],
    pub(super) shell_peak: f64,
}

/// The numerical choices a scene makes, varied by the accuracy sweep (`cargo xtask accuracy`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Knobs {
    pub(crate) kernel: KernelKind,
    pub(crate) integrator: IntegratorKind,
    pub(crate) courant: f64,
    /// The Morris & Monaghan switch; false keeps alpha = alpha_max = 1.
    pub(crate) switch: bool,
    pub(crate) reconstruction: ReconstructionKind,
    /// `effects.gradient` (unset: the scene default).
    pub(crate) gradient: Option<GradientKind>,
    /// `integrator.time_bins` (0: one step for all).
    pub(crate) time_bins: u32,
}

impl Knobs {
    /// What the validation suite uses.
    pub(crate) fn validation(kernel: KernelKind) -> Self {
        Self {
            kernel,
            integrator: IntegratorKind::SspRk3,
            courant: 0.3,
            switch: true,
            reconstruction: ReconstructionKind::None,
            gradient: None,
            time_bins: 0,
        }
    }
}

fn riemann_scene(c: &RiemannCase, count_left: usize) -> Scene {
    let mut k = Knobs::validation(c.kernel);
    k.reconstruction = c.reconstruction;
    riemann_scene_with(c, count_left, &k)
}

/// The scene of Riemann problem `c` with `count_left` particles along x on the left.
pub(crate) fn riemann_scene_with(c: &RiemannCase, count_left: usize, k: &Knobs) -> Scene {
    let nu_spacing = (c.interface - c.lo) / count_left as f64;
    let domain = if c.dim == 1 {
        DomainSpec {
            lo: vec![c.lo],
            hi: vec![c.hi],
            periodic: vec![false],
        }
    } else {
        // Right-state volume spacing a_R = a_L (n_L / n_R)^(1/D); the transverse width a
        // multiple of it.
        let a_r = nu_spacing * (c.left[0] / c.right[0]).powf(1.0 / c.dim as f64);
        let w = c.width_cells * a_r;
        let mut d = DomainSpec {
            lo: vec![c.lo],
            hi: vec![c.hi],
            periodic: vec![false],
        };
        for _ in 1..c.dim {
            d.lo.push(0.0);
            d.hi.push(w);
            d.periodic.push(true);
        }
        d
    };
    let st = |s: [f64; 4]| FluidState {
        n: s[0],
        p: s[1],
        v: [s[2], s[3], 0.0],
    };
    let particles = ParticlesSpec::Riemann {
        interface: c.interface,
        count_left,
        left: st(c.left),
        right: st(c.right),
        lattice: c.lattice,
        perturbation: c.perturbation,
        boundary_supports: c.boundary_supports,
    };
    let eos = EosSpec::IdealGas { gamma: GAMMA };
    let name = format!("{}_{count_left}", c.key);
    let mut s = base_scene(
        &name,
        c.dim,
        c.t_end,
        SpacetimeSpec::Minkowski,
        eos,
        particles,
    );
    s.domain = domain;
    s.kernel.kind = k.kernel;
    s.effects.switch = k.switch;
    if let Some(a) = c.alpha_u {
        s.effects.alpha_u = a;
    }
    s.effects.reconstruction = k.reconstruction;
    s.effects.gradient = k.gradient;
    s.integrator = IntegratorSpec {
        kind: k.integrator,
        courant: k.courant,
        accel: c.accel,
        max_dt: 0.01,
        fixed_dt: None,
        time_bins: k.time_bins,
        ..IntegratorSpec::default()
    };
    s.output.every = c.t_end;
    s
}

pub(crate) fn exact_of(c: &RiemannCase) -> Result<riemann::Solution, String> {
    let s = |a: [f64; 4]| State {
        n: a[0],
        p: a[1],
        v: a[2],
        vt: a[3],
    };
    riemann::solve(GAMMA, s(c.left), s(c.right)).map_err(|e| e.to_string())
}

pub(super) fn riemann_runs(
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
        let l1n = l1(s, &keep, &|a| s.n[a], &|a| ex(a).n);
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
    pub(super) fn fluid(&self) -> usize {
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

pub(super) fn riemann_table(runs: &[RiemannRun], with_vt: bool) -> String {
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
pub(super) fn orders(runs: &[RiemannRun]) -> [f64; 4] {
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

pub(super) fn riemann_plot(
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
            ("n", Box::new(|e: &State| e.n), Box::new(|k| s.n[k])),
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
pub(super) fn physical_check(sec: &mut Section, runs: &[RiemannRun]) {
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
        kernel: if dim == 1 {
            KernelKind::M4
        } else {
            KernelKind::M6
        },
        width_cells: 10.0,
        accel: 0.3,
        // A cubic lattice expanded or compressed along x keeps its layers flat and stacked:
        // the rarefaction's layers outrun their kernels and stall (the plateau 20-60% too
        // dense) and a shocked shell is sampled at the uncompressed transverse spacing
        // (docs/multid-shocks.md). Close-packed layers, perturbed, avoid both.
        // Glass (relaxed, disordered) rather than close-packed layers with a random
        // displacement: the displacement's density noise (6% in 2D) rang in the left state
        // for the whole run; a glass starts at 0.1% (docs/multid-shocks.md).
        lattice: if dim == 1 {
            RiemannLattice::Cubic
        } else {
            RiemannLattice::Glass
        },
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
        reconstruction: if dim == 1 {
            ReconstructionKind::None
        } else {
            ReconstructionKind::VanLeer
        },
        // In 3D the tube is x in [0, 1] between held end layers two kernel supports thick, as
        // Phantom's (fixed boundary particles at both x-ends): no rarefaction from an open end,
        // and at equal particle number a spacing 1.4 times finer than in [-0.2, 1.2].
        boundary_supports: if dim == 1 { 0.0 } else { 2.0 },
    }
}

pub(super) fn mm1_1d(ctx: &Ctx) -> Result<Section, String> {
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
        sol.n_right_star,
        riemann_table(&runs, false),
        o[0],
        o[1],
        o[2]
    );
    riemann_finish(ctx, &c, &runs, &sol, sec)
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
        kernel: KernelKind::M4,
        width_cells: 7.0,
        // Courant condition only (the acceleration criterion is a Newtonian estimate). The
        // step is set by the shell either way: a first run with accel = 0.3 took the same
        // ~5e-6 steps, because the shell's h is 37 times smaller than outside.
        accel: 0.0,
        lattice: RiemannLattice::Cubic,
        perturbation: 0.0,
        alpha_u: None,
        reconstruction: ReconstructionKind::None,
        boundary_supports: 0.0,
    }
}

pub(super) fn mm2_1d(ctx: &Ctx) -> Result<Section, String> {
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
        sol.n_right_star,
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

pub(super) fn tangential_1d(ctx: &Ctx) -> Result<Section, String> {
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
        kernel: KernelKind::M4,
        width_cells: 7.0,
        accel: 0.3,
        lattice: RiemannLattice::Cubic,
        perturbation: 0.0,
        // With the scene default alpha_u = 1 the conductivity keeps moving heat across the
        // contact (its signal speed sqrt(|dP| / rho) sees the contact's pressure blip), which
        // changes the left star state's entropy, h and so v_t = const / (h W): the contact
        // then lags by 1.2e-3 at 4000 and at 8000 particles alike (1.4 and 2.7 local spacings).
        // At 0.1 (Phantom's value, the 3D problem's) the lag converges: 2.8e-3, 1.0e-3, 1.9e-4
        // at 1000, 2000, 4000, and L1(n) at 4000 is 0.020 instead of 0.057.
        alpha_u: Some(0.1),
        reconstruction: ReconstructionKind::None,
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
        sol.n_right_star,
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
    let spacing = a_l * (w_l * c.left[0]) / (w_ls * sol.n_left_star);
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

/// `grsph-validate riemann-l1 SNAPSHOT [LO HI]`: the volume-weighted L1 errors of n, v^x and P
/// of a Riemann-problem snapshot against the exact solution of its own scene (Minkowski, ideal
/// gas), over LO <= x <= HI (default |x - x0| < 0.4), and the shell's peak density, computed as
/// the suite computes them. For comparing a run made outside the suite like with like.
pub(crate) fn riemann_l1(
    path: &std::path::Path,
    window: Option<(f64, f64)>,
) -> Result<String, String> {
    let (s, interface, sol, t) = riemann_snapshot(path)?;
    let (lo, hi) = window.unwrap_or((interface - 0.4, interface + 0.4));
    let ex = |a: usize| sol.sample((s.x[a][0] - interface) / t);
    let keep = |a: usize| s.x[a][0] >= lo && s.x[a][0] <= hi;
    let l1n = l1(&s, &keep, &|a| s.n[a], &|a| ex(a).n);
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
        sol.n_right_star
    ))
}

/// `grsph-validate riemann-profile SNAPSHOT LO HI BINS`: a Riemann-problem snapshot binned in x
/// over [LO, HI] against its exact solution, as CSV: per bin the volume-weighted means of n, v^x
/// and P of the fluid particles in it, the same means of the exact solution at those
/// particles, and each quantity's share of the volume-weighted L1 over the whole window (the
/// shares add up to `riemann-l1`'s figure over [LO, HI]). For finding where an L1 error lives.
pub(crate) fn riemann_profile(
    path: &std::path::Path,
    (lo, hi): (f64, f64),
    bins: usize,
) -> Result<String, String> {
    let (s, interface, sol, t) = riemann_snapshot(path)?;
    // At most a million bins: far finer than any snapshot's particle spacing, and a bound on
    // the table this allocates (a mistyped BINS must not exhaust memory).
    if !(hi > lo) || !(1..=1_000_000).contains(&bins) {
        return Err(format!(
            "need LO < HI and 1 <= BINS <= 1000000 (got LO = {lo}, HI = {hi}, BINS = {bins})"
        ));
    }
    let vol = volumes(&s);
    // Per bin: volume, then sums of vol * (n, v, P), exact (n, v, P), |error| (n, v, P).
    let mut acc = vec![[0.0f64; 10]; bins];
    let mut total = 0.0;
    for a in 0..s.len() {
        let x = s.x[a][0];
        if s.held.get(a).copied().unwrap_or(false) || x < lo || x > hi {
            continue;
        }
        let k = (((x - lo) / (hi - lo)) * bins as f64)
            .floor()
            .min(bins as f64 - 1.0) as usize;
        let e = sol.sample((x - interface) / t);
        let (q, w) = ([s.n[a], s.v[a][0], s.p[a]], [e.n, e.v, e.p]);
        let r = &mut acc[k];
        r[0] += vol[a];
        for i in 0..3 {
            r[1 + i] += vol[a] * q[i];
            r[4 + i] += vol[a] * w[i];
            r[7 + i] += vol[a] * (q[i] - w[i]).abs();
        }
        total += vol[a];
    }
    let mut out =
        String::from("x_lo,x_hi,n,n_exact,v,v_exact,p,p_exact,l1_share_n,l1_share_v,l1_share_p\n");
    for (k, r) in acc.iter().enumerate() {
        let x0 = lo + (hi - lo) * k as f64 / bins as f64;
        let x1 = lo + (hi - lo) * (k + 1) as f64 / bins as f64;
        if r[0] == 0.0 {
            let _ = writeln!(out, "{x0:.5},{x1:.5},,,,,,,0,0,0");
            continue;
        }
        let m = |i: usize| r[i] / r[0];
        let _ = writeln!(
            out,
            "{x0:.5},{x1:.5},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}",
            m(1),
            m(4),
            m(2),
            m(5),
            m(3),
            m(6),
            r[7] / total,
            r[8] / total,
            r[9] / total
        );
    }
    Ok(out)
}

/// A Riemann-problem snapshot with its interface, the exact solution of its own scene
/// (Minkowski, ideal gas) and the time since the scene's start.
fn riemann_snapshot(
    path: &std::path::Path,
) -> Result<(Snapshot, f64, riemann::Solution, f64), String> {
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
        n: f.n,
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
    Ok((s, interface, sol, t))
}
