//! Radial accretion onto a black hole with continuity-spaced shells (issue 13): Michel's
//! (1972) transonic flow, cold geodesic inflow, the same inflow onto a spinning hole, and the
//! study that chose the default spacing ratio.

use super::*;

/// Particles at the start of the three resolutions of the Michel cases. At 6000 the held
/// shells (one kernel support, about 13M) started at 11M and left the window a third of its
/// width.
const COUNTS: [usize; 3] = [12_000, 24_000, 48_000];
/// The cold inflow's resolutions: those of the Michel cases (at 6000, as said above, the held
/// shells narrowed the window, and the order over 6000-24000 came out a pre-asymptotic 5.5).
const COLD_COUNTS: [usize; 3] = COUNTS;

/// The resolutions of a case.
fn counts(case: Case) -> [usize; 3] {
    match case {
        Case::Michel => COUNTS,
        Case::Cold => COLD_COUNTS,
    }
}
/// Shells are injected here. The held shells span one kernel support inwards from it (the
/// table reports where they start), at the window's outer edge at the coarsest resolution;
/// held particles are left out of every figure.
const R_OUT: f64 = 24.0;
/// The window of the L1 norms and of Mdot(r): between the inner boundary's influence and the
/// held shells.
const WINDOW: (f64, f64) = (3.0, 15.0);
/// End time: a shell takes about 57M from 15M to 3M, so after 60M the window holds only gas
/// that entered it during the run; the figures average t = 60, 80 and 100M.
const T_END: f64 = 100.0;
/// Spin of the spinning-hole case.
const SPIN: f64 = 0.9;
/// The accretion radius on the hole without spin (Phantom's choice, Liptai & Price 2019).
const R_ACC: f64 = 2.1;
/// The accretion radius on the spinning hole: the shells carry the Schwarzschild state, which
/// has no physical counterpart inside the ergoregion (|x| up to sqrt(4 + a^2) M = 2.19M at
/// a = 0.9, on the equator), so the shells must be removed before they reach it.
const R_ACC_SPIN: f64 = 2.3;
/// The cold inflow's polytrope: K so that c_s^2 / (u^r)^2 = 8.3 K = 1e-6 everywhere (for
/// Gamma = 5/3 the ratio does not depend on r), density 1 at 10M.
const COLD_K: f64 = 1.2e-7;

/// The Michel case's eta at `count` particles: 1.3 (the kernel study's choice, at 12000) times
/// (count / 12000)^0.079, so 1.373 at 24000 and 1.45 at 48000; the neighbour number grows like
/// count^0.24. At a fixed neighbour number SPH's zeroth-order error does not fall with the
/// particle spacing, so the error stops converging (at eta 1.3: L1(u^r) 0.82%, 0.76%, 1.03% at
/// 12k, 24k, 48k); convergence needs the neighbour number to grow with the particle number
/// (Zhu, Hernquist & Li 2015, ApJ 800, 6). The exponent puts 48000 at eta 1.45, where one run
/// (this code, 2026-12-22) gave L1(u^r) 0.40% against 1.03% at 1.3.
fn growing_eta(count: usize) -> f64 {
    let exponent = (1.45 / INFLOW_KERNEL.1).ln() / (COUNTS[2] as f64 / COUNTS[0] as f64).ln();
    INFLOW_KERNEL.1 * (count as f64 / COUNTS[0] as f64).powf(exponent)
}

/// M6's mean neighbour number at `eta`: 4 pi (3 eta)^3 / 3.
fn neighbours(eta: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * (3.0 * eta).powi(3)
}

/// The flow a case runs.
#[derive(Clone, Copy)]
enum Case {
    Michel,
    Cold,
}

fn inflow_scene(case: Case, count: usize, t_end: f64, spin: f64, ratio: Option<f64>) -> Scene {
    let accretion_radius = if spin == 0.0 { R_ACC } else { R_ACC_SPIN };
    let (particles, eos) = match case {
        Case::Michel => (
            ParticlesSpec::Michel {
                sonic_radius: 8.0,
                sonic_density: 1.0,
                accretion_radius,
                inner_boundary_radius: None,
                outer_radius: R_OUT,
                count,
                spacing_ratio: ratio,
                held_shells: None,
            },
            EosSpec::IdealGas { gamma: GAMMA },
        ),
        Case::Cold => (
            ParticlesSpec::GeodesicInflow {
                density: 1.0,
                reference_radius: 10.0,
                accretion_radius,
                inner_boundary_radius: None,
                outer_radius: R_OUT,
                count,
                spacing_ratio: ratio,
                held_shells: None,
            },
            EosSpec::Polytrope {
                k: COLD_K,
                gamma: GAMMA,
            },
        ),
    };
    let spacetime = SpacetimeSpec::KerrSchild { mass: 1.0, spin };
    let mut s = base_scene("inflow", 3, t_end, spacetime, eos, particles);
    // M6 at eta = 1.3, about 250 neighbours: the shells' radial gaps grow inwards to about
    // 2.5 mean spacings at 3M (the spacing study below), which the kernel must span.
    s.kernel.kind = INFLOW_KERNEL.0;
    s.kernel.eta = Some(INFLOW_KERNEL.1);
    // A smooth, shock-free inflow: no shock dissipation is called for (the switch would see
    // the converging flow as compression and heat it).
    s.effects.viscosity = false;
    s.effects.conductivity = false;
    s.effects.switch = false;
    // The Courant condition sets the step (about 0.4M); the default cap of 0.1 would take
    // four times the steps for no accuracy (RK3 on a smooth flow).
    s.integrator.max_dt = 1.0;
    s.output.every = t_end / 5.0;
    s
}

/// The exact flow of a case: (n, u^r) at r, and the exact Mdot = 4 pi n |u^r| r^2 (on
/// Kerr-Schild sqrt(-g) = 1, so N v^r = n u^r and the flux through a coordinate sphere is
/// this).
/// The exact (n, u^r) as a function of r.
type Profile = Box<dyn Fn(f64) -> (f64, f64)>;

fn exact(case: Case) -> Result<(Profile, f64), String> {
    match case {
        Case::Michel => {
            let sol = grsph_exact::michel::Michel::new(1.0, GAMMA, 8.0, 1.0)
                .map_err(|e| e.to_string())?;
            let mdot = 4.0 * std::f64::consts::PI * sol.flux;
            Ok((
                Box::new(move |r| {
                    let s = sol.at(r);
                    (s.n, s.u_r)
                }),
                mdot,
            ))
        }
        Case::Cold => {
            let sol = grsph_exact::michel::FreeFall::new(1.0, 1.0, 10.0, COLD_K, GAMMA)
                .map_err(|e| e.to_string())?;
            let s = sol.at(10.0);
            let mdot = 4.0 * std::f64::consts::PI * s.n * s.u_r.abs() * 100.0;
            Ok((
                Box::new(move |r| {
                    let s = sol.at(r);
                    (s.n, s.u_r)
                }),
                mdot,
            ))
        }
    }
}

/// |x|, u^r = u^t (x . v) / |x| and the particle's own flux estimate 4 pi r^2 N |v^r| (N the
/// computing-frame density, v^r = dr/dt).
fn radial(s: &Snapshot, a: usize) -> (f64, f64, f64) {
    let r = s.x[a].iter().map(|c| c * c).sum::<f64>().sqrt();
    let vr = (0..3).map(|k| s.v[a][k] * s.x[a][k]).sum::<f64>() / r;
    (
        r,
        s.theta[a] * vr,
        4.0 * std::f64::consts::PI * r * r * s.n_comp[a] * vr.abs(),
    )
}

/// Whether particle `a` is a boundary particle (a held shell: set to the exact solution).
fn held(s: &Snapshot, a: usize) -> bool {
    s.held.get(a).copied().unwrap_or(false)
}

/// Relative volume-weighted L1 of n and u^r over the window's free (not held) particles, and
/// the mean particle flux there.
fn errors(s: &Snapshot, ex: &dyn Fn(f64) -> (f64, f64)) -> (f64, f64, f64) {
    errors_in(s, ex, WINDOW)
}

/// [`errors`] over the radii `window`.
fn errors_in(s: &Snapshot, ex: &dyn Fn(f64) -> (f64, f64), window: (f64, f64)) -> (f64, f64, f64) {
    let vol = volumes(s);
    let (mut dn, mut sn, mut du, mut su, mut flux, mut cnt) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for a in 0..s.len() {
        let (r, ur, f) = radial(s, a);
        if !(window.0..=window.1).contains(&r) || held(s, a) {
            continue;
        }
        let (n, u) = ex(r);
        dn += vol[a] * (s.n[a] - n).abs();
        sn += vol[a] * n;
        du += vol[a] * (ur - u).abs();
        su += vol[a] * u.abs();
        flux += f;
        cnt += 1.0;
    }
    (dn / sn, du / su, flux / cnt)
}

/// The errors of [`errors`] averaged over a run's snapshots at t >= `from`: the errors grow
/// from the exact start over the first ~15M and then fluctuate by tens of per cent as shells
/// pass through the window's edges, so one snapshot ranks runs by chance.
fn mean_errors(
    out: &Output,
    from: f64,
    ex: &dyn Fn(f64) -> (f64, f64),
) -> Result<(f64, f64, f64, usize), String> {
    mean_errors_in(out, from, ex, WINDOW)
}

/// [`mean_errors`] over the radii `window`.
fn mean_errors_in(
    out: &Output,
    from: f64,
    ex: &dyn Fn(f64) -> (f64, f64),
    window: (f64, f64),
) -> Result<(f64, f64, f64, usize), String> {
    mean_errors_of(all_snapshots(out)?, from, ex, window)
}

/// [`mean_errors_in`] over the snapshots `snaps`.
fn mean_errors_of(
    snaps: Vec<Snapshot>,
    from: f64,
    ex: &dyn Fn(f64) -> (f64, f64),
    window: (f64, f64),
) -> Result<(f64, f64, f64, usize), String> {
    let (mut n, mut u, mut f, mut k) = (0.0, 0.0, 0.0, 0usize);
    for s in snaps {
        if s.time >= from * (1.0 - 1e-12) {
            let e = errors_in(&s, ex, window);
            n += e.0;
            u += e.1;
            f += e.2;
            k += 1;
        }
    }
    if k == 0 {
        return Err(format!("no snapshot at t >= {from}"));
    }
    let kf = k as f64;
    Ok((n / kf, u / kf, f / kf, k))
}

/// The snapshots the accuracy figures average: t >= 60M (60, 80 and 100M).
const AVERAGE_FROM: f64 = 60.0;

/// The Michel case of the validation (spin 0, eta growing with `count`) for the accuracy sweep
/// (`cargo xtask accuracy`), with the sweep's integrator and time bins.
pub(crate) fn michel_accuracy_scene(count: usize, integrator: IntegratorKind, bins: u32) -> Scene {
    let mut s = inflow_scene(Case::Michel, count, T_END, 0.0, None);
    s.kernel.eta = Some(growing_eta(count));
    s.integrator.kind = integrator;
    s.integrator.time_bins = bins;
    s
}

/// The accuracy sweep's figures of a Michel run written into `dir`, as the validation's Michel
/// table gives them (relative volume-weighted L1 over the free particles at 3M-15M, averaged
/// over t = 60, 80 and 100M): ([L1(n)/n, L1(u^r)/u^r, |Mdot / exact - 1|], particles at the
/// start, steps).
pub(crate) fn michel_accuracy_errors(
    dir: &std::path::Path,
) -> Result<([f64; 3], usize, u64), String> {
    let (ex, mdot) = exact(Case::Michel)?;
    let snaps: Vec<Snapshot> = crate::scene::snapshot_paths(dir)?
        .iter()
        .map(|p| Snapshot::read(p).map_err(|e| e.to_string()))
        .collect::<Result<_, _>>()?;
    let particles = snaps.first().ok_or("the run wrote no snapshot")?.len();
    let steps = snaps.last().map_or(0, |s| s.step);
    let (ln, lu, f, _) = mean_errors_of(snaps, AVERAGE_FROM, &*ex, WINDOW)?;
    Ok(([ln, lu, (f / mdot - 1.0).abs()], particles, steps))
}

/// Mdot(r) in 12 bins of 1M over the window: the mean particle flux per bin.
fn mdot_profile(s: &Snapshot) -> Vec<(f64, f64)> {
    let bins = ((WINDOW.1 - WINDOW.0).round() as usize).max(1);
    let mut sum = vec![(0.0, 0.0); bins];
    for a in 0..s.len() {
        let (r, _, f) = radial(s, a);
        if (WINDOW.0..WINDOW.1).contains(&r) && !held(s, a) {
            let b = (((r - WINDOW.0) / (WINDOW.1 - WINDOW.0)) * bins as f64) as usize;
            sum[b.min(bins - 1)].0 += f;
            sum[b.min(bins - 1)].1 += 1.0;
        }
    }
    sum.iter()
        .enumerate()
        .filter(|(_, s)| s.1 > 0.0)
        .map(|(b, s)| (WINDOW.0 + (b as f64 + 0.5), s.0 / s.1))
        .collect()
}

/// The Mdot profile averaged bin by bin over the snapshots at t >= [`AVERAGE_FROM`].
fn mean_profile(out: &Output) -> Result<Vec<(f64, f64)>, String> {
    let mut sum: Vec<(f64, f64)> = Vec::new();
    let mut k = 0.0;
    for s in all_snapshots(out)? {
        if s.time >= AVERAGE_FROM * (1.0 - 1e-12) {
            let p = mdot_profile(&s);
            if sum.is_empty() {
                sum = p;
            } else {
                if p.len() != sum.len() {
                    return Err("an Mdot bin is empty in one snapshot".into());
                }
                for (a, b) in sum.iter_mut().zip(&p) {
                    a.1 += b.1;
                }
            }
            k += 1.0;
        }
    }
    if k == 0.0 {
        return Err(format!("no snapshot at t >= {AVERAGE_FROM}"));
    }
    Ok(sum.into_iter().map(|(r, m)| (r, m / k)).collect())
}

/// (max - min) / mean of the Mdot profile.
fn spread(p: &[(f64, f64)]) -> f64 {
    let (lo, hi, sum) = p
        .iter()
        .fold((f64::INFINITY, 0.0f64, 0.0), |(lo, hi, s), q| {
            (lo.min(q.1), hi.max(q.1), s + q.1)
        });
    (hi - lo) / (sum / p.len() as f64)
}

/// The worst relative mismatch of the baryon account over the run's diagnostics rows:
/// |baryons + accreted - (baryons(0) + injected)| / (baryons(0) + injected).
fn baryon_account(out: &Output) -> Result<f64, String> {
    let dir = out
        .summary
        .checkpoint
        .parent()
        .ok_or("the run has no folder")?;
    let csv = std::fs::read_to_string(dir.join("diagnostics.csv")).map_err(|e| e.to_string())?;
    let mut lines = csv.lines();
    let header: Vec<&str> = lines
        .next()
        .ok_or("empty diagnostics")?
        .split(',')
        .collect();
    let col = |n: &str| {
        header
            .iter()
            .position(|h| *h == n)
            .ok_or(format!("no column {n}"))
    };
    let (b, ib, ab) = (
        col("baryons")?,
        col("injected_baryons")?,
        col("accreted_baryons")?,
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',')
                .map(|c| c.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let b0 = rows.first().ok_or("no rows")?[b];
    Ok(rows
        .iter()
        .map(|r| ((r[b] + r[ab]) / (b0 + r[ib]) - 1.0).abs())
        .fold(0.0, f64::max))
}

/// The baryon account's worst mismatch over a case's runs, as a check.
fn baryon_check(s3: &Series3) -> Result<Check, String> {
    let worst = s3
        .outs
        .iter()
        .map(baryon_account)
        .collect::<Result<Vec<f64>, String>>()?
        .into_iter()
        .fold(0.0, f64::max);
    Ok(Check::new(
        "baryon account: |stays + accreted - (initial + injected)| / (initial + injected)",
        worst,
        Cmp::AtMost,
        1e-12,
        "baryons move only through the boundaries: round-off of sums over ~5e4 particles",
    ))
}

/// The runs of one case at the three resolutions, with the table rows written into `sec`.
struct Series3 {
    outs: Vec<Output>,
    l1n: Vec<f64>,
    l1u: Vec<f64>,
    flux: Vec<f64>,
    res: Vec<f64>,
}

fn run_three(
    ctx: &Ctx,
    sec: &mut Section,
    tag: &str,
    case: Case,
    spin: f64,
) -> Result<Series3, String> {
    let (ex, mdot) = exact(case)?;
    let _ = writeln!(
        sec.body,
        "| particles (start) | particles (end) | held from r = | steps | L1(n)/n | L1(u^r)/u^r | Mdot / exact | wall (s) | CPU (s) |\n|---|---|---|---|---|---|---|---|---|"
    );
    let mut s3 = Series3 {
        outs: Vec::new(),
        l1n: Vec::new(),
        l1u: Vec::new(),
        flux: Vec::new(),
        res: Vec::new(),
    };
    for count in counts(case) {
        let name = format!("{tag}_{count}");
        let mut scene = inflow_scene(case, count, T_END, spin, None);
        if matches!(case, Case::Michel) {
            scene.kernel.eta = Some(growing_eta(count));
        }
        let out = run_scene(&ctx.runs, &name, &scene)?;
        let first = Snapshot::read(out.summary.snapshots.first().ok_or("no snapshot")?)
            .map_err(|e| e.to_string())?;
        let (ln, lu, f, _) = mean_errors(&out, AVERAGE_FROM, &*ex)?;
        let held_from = (0..first.len())
            .filter(|&a| held(&first, a))
            .map(|a| radial(&first, a).0)
            .fold(f64::INFINITY, f64::min);
        let _ = writeln!(
            sec.body,
            "| {} | {} | {held_from:.2}M | {} | {ln:.4} | {lu:.4} | {:.4} | {:.1} | {:.0} |",
            first.len(),
            out.last.len(),
            out.summary.steps,
            f / mdot,
            out.wall,
            out.cpu
        );
        s3.l1n.push(ln);
        s3.l1u.push(lu);
        s3.flux.push(f / mdot);
        s3.res.push((first.len() as f64).cbrt());
        s3.outs.push(out);
    }
    Ok(s3)
}

/// The checks of an exact case (geodesic inflow, Michel): L1 at the finest resolution, orders,
/// Mdot, and the profile plot.
fn exact_case(
    ctx: &Ctx,
    sec: &mut Section,
    tag: &str,
    case: Case,
    label: &str,
) -> Result<(), String> {
    let s3 = run_three(ctx, sec, tag, case, 0.0)?;
    let (on, ou) = (order(&s3.res, &s3.l1n), order(&s3.res, &s3.l1u));
    let _ = writeln!(
        sec.body,
        "\nOrders per linear resolution (cube root of the particle number): n {on:.2}, u^r {ou:.2}.\n"
    );
    let finest = counts(case)[2];
    let last = |v: &[f64]| v.last().copied().ok_or("no runs".to_owned());
    sec.checks.push(Check::new(
        &format!("L1(n)/n at {finest} particles"),
        last(&s3.l1n)?,
        Cmp::AtMost,
        0.01,
        "the issue's target: the settled flow on the steady solution to 1% over 3M-15M",
    ));
    sec.checks.push(Check::new(
        &format!("L1(u^r)/u^r at {finest} particles"),
        last(&s3.l1u)?,
        Cmp::AtMost,
        0.01,
        "as for n",
    ));
    sec.checks.push(Check::new(
        "order of L1(n)",
        on,
        Cmp::AtLeast,
        1.0,
        "a smooth flow: SPH's kernel error is O(h^2) on ordered particles, reduced towards O(h) by the shell-to-shell disorder; 1 is the floor",
    ));
    match case {
        Case::Michel => sec.checks.push(Check::new(
            "order of L1(u^r)",
            ou,
            Cmp::AtLeast,
            1.0,
            "as for n",
        )),
        // Without pressure each particle follows its own geodesic: u^r's error is the time
        // integration's (RK3) and does not fall with the particle spacing, so its order in
        // resolution is no measure; its size is checked above.
        Case::Cold => {}
    }
    sec.checks.push(Check::new(
        &format!("|Mdot / exact - 1| at {finest} particles"),
        (last(&s3.flux)? - 1.0).abs(),
        Cmp::AtMost,
        0.01,
        "the issue's target; the particles' own flux 4 pi r^2 N |v^r| averaged over the window",
    ));
    sec.checks.push(baryon_check(&s3)?);
    let out = s3.outs.last().ok_or("no runs")?;
    profile_plot(ctx, sec, tag, label, case, &out.last)
}

fn profile_plot(
    ctx: &Ctx,
    sec: &mut Section,
    tag: &str,
    label: &str,
    case: Case,
    s: &Snapshot,
) -> Result<(), String> {
    let (ex, _) = exact(case)?;
    let line: Vec<(f64, f64, f64)> = (0..=400)
        .map(|k| {
            let r = R_ACC + (R_OUT - R_ACC) * f64::from(k) / 400.0;
            let (n, u) = ex(r);
            (r, n, u)
        })
        .collect();
    let pts: Vec<(f64, f64, f64)> = (0..s.len())
        .step_by((s.len() / 5000).max(1))
        .map(|a| {
            let (r, ur, _) = radial(s, a);
            (r, s.n[a], ur)
        })
        .collect();
    let file = format!("{tag}.png");
    let panel = |title: String, y: &str, log_y: bool, f: fn(&(f64, f64, f64)) -> f64| Panel {
        title,
        x_label: "r / M".into(),
        y_label: y.into(),
        log_y,
        log_x: false,
        series: vec![
            Series {
                label: "exact".into(),
                points: line.iter().map(|p| (p.0, f(p))).collect(),
                style: Style::Line,
            },
            Series {
                label: "grsph".into(),
                points: pts.iter().map(|p| (p.0, f(p))).collect(),
                style: Style::Dots,
            },
        ],
    };
    figure(
        &ctx.plots.join(&file),
        &[
            panel(
                format!("{label}: n at t = {T_END} ({} particles)", s.len()),
                "n",
                true,
                |p| p.1,
            ),
            panel(format!("{label}: u^r"), "u^r", false, |p| p.2),
        ],
    )?;
    sec.plots.push(file);
    Ok(())
}

const SETUP: &str = "Kerr-Schild coordinates (horizon-penetrating), accretion radius 2.1M (particles inside are removed and their baryon number, energy and angular momentum recorded), shells injected at 24M: every shell has the same N_s particles on a Fibonacci sphere turned by its own random rotation, one launched every dt_s = nu N_s / Mdot (continuity: the radial spacing is v^r dt_s), N_s set by the radial over on-shell spacing at 24M (the default ratio, from the study below); the domain starts filled with the shells launched earlier, placed along the exact dr/dt; the outermost shells spanning one kernel support are held on the exact solution (positions, S_i, e) every step, and are left out of every figure below (the table says where they start). M6 at eta = 1.3 (about 250 neighbours), SSP-RK3 at Courant 0.3 (dt about 0.4M), no dissipation (a smooth flow). L1 are relative and volume-weighted, sum V |q - q_exact| / sum V |q_exact|, over the free particles at 3M <= r <= 15M, averaged over the snapshots at t = 60, 80 and 100M (a shell takes about 57M from 15M to 3M, so by then the window holds only gas that entered it during the run; single snapshots fluctuate by tens of per cent as shells cross the window's edges); Mdot is the mean over the window and those snapshots of the particles' own flux 4 pi r^2 N |v^r| (N the computing-frame density; on Kerr-Schild sqrt(-g) = 1, so the exact value is 4 pi n |u^r| r^2). Wall times on 2 threads; CPU times are user + system over both.";

pub(super) fn michel(ctx: &Ctx) -> Result<Section, String> {
    let sol = grsph_exact::michel::Michel::new(1.0, GAMMA, 8.0, 1.0).map_err(|e| e.to_string())?;
    let mut sec = Section {
        title: "Michel accretion onto a Schwarzschild black hole (3D, Kerr-Schild)".into(),
        ..Section::default()
    };
    let _ = writeln!(
        sec.body,
        "Michel's (1972) transonic inflow with sonic radius r_c = 8M, Gamma = 5/3 and n = 1 at \
         r_c (grsph-exact::michel: K = {:.6}, u^r(r_c) = {:.6}), spin 0. {SETUP} Here, unlike \
         the cold inflow, eta grows with the particle number, eta = 1.3 (N / {}) ^ 0.079 \
         ({:.3}, {:.3} and {:.3}; about {:.0}, {:.0} and {:.0} neighbours): at a fixed eta of 1.3 \
         the errors stopped converging (L1(u^r) 0.82%, 0.76% and 1.03%), SPH's zeroth-order error \
         not falling with the spacing; convergence needs a neighbour number that grows with the \
         particle number (Zhu, Hernquist & Li 2015, ApJ 800, 6).\n",
        sol.k,
        -sol.u_c,
        COUNTS[0],
        growing_eta(COUNTS[0]),
        growing_eta(COUNTS[1]),
        growing_eta(COUNTS[2]),
        neighbours(growing_eta(COUNTS[0])),
        neighbours(growing_eta(COUNTS[1])),
        neighbours(growing_eta(COUNTS[2])),
    );
    exact_case(ctx, &mut sec, "michel", Case::Michel, "Michel")?;
    Ok(sec)
}

pub(super) fn geodesic_inflow(ctx: &Ctx) -> Result<Section, String> {
    let mut sec = Section {
        title: "Cold geodesic inflow onto a Schwarzschild black hole (3D, Kerr-Schild)".into(),
        ..Section::default()
    };
    let _ = writeln!(
        sec.body,
        "Gas falling freely from rest at infinity (grsph-exact::michel::FreeFall: u^r = \
         -sqrt(2M/r), n = (10M / r)^(3/2)), spin 0, as a polytrope with K = {COLD_K:e} and \
         Gamma = 5/3: c_s^2 / (u^r)^2 = 1e-6 everywhere, so pressure is negligible and each \
         particle should follow its geodesic; the density is then the kernel sum's alone. \
         {SETUP}\n"
    );
    exact_case(
        ctx,
        &mut sec,
        "geodesic_inflow",
        Case::Cold,
        "geodesic inflow",
    )?;
    Ok(sec)
}

pub(super) fn michel_spin(ctx: &Ctx) -> Result<Section, String> {
    let mut sec = Section {
        title: format!("Michel inflow onto a spinning black hole, a = {SPIN} (3D, Kerr-Schild)"),
        ..Section::default()
    };
    let _ = writeln!(
        sec.body,
        "The Michel case's inflow (r_c = 8M, Gamma = 5/3) onto a hole of spin a = {SPIN}M: no \
         closed-form solution, so the injected and held shells carry the Schwarzschild solution \
         at their |x| in the spinning metric (at 18-24M the metric differs from spin 0 by \
         O(a M / r^2), a few 1e-3), and the check is a steady state: Mdot(r), the mean particle \
         flux in 1M bins over 3M-15M, flat, and the baryon account closed. The L1 columns \
         compare with the spin-0 solution and only show how far spin moves the flow. {SETUP} \
         On this hole the accretion radius is {R_ACC_SPIN}M instead: the Schwarzschild state the \
         shells start with has no physical counterpart inside the ergoregion (|x| up to \
         sqrt(4M^2 + a^2) = 2.19M on the equator), where no shell may start. As in the \
         Michel case, eta grows with the particle number ({:.3}, {:.3} and {:.3}).\n",
        growing_eta(COUNTS[0]),
        growing_eta(COUNTS[1]),
        growing_eta(COUNTS[2]),
    );
    let s3 = run_three(ctx, &mut sec, "michel_spin", Case::Michel, SPIN)?;
    let out = s3.outs.last().ok_or("no runs")?;
    let prof = mean_profile(out)?;
    let sp = spread(&prof);
    let _ = writeln!(
        sec.body,
        "\nMdot(r) / Mdot(Schwarzschild) at {} particles, bins of 1M from 3M, averaged over the \
         snapshots at t >= {AVERAGE_FROM}M: {}.\n",
        COUNTS[COUNTS.len() - 1],
        prof.iter()
            .map(|p| format!(
                "{:.4}",
                p.1 / exact(Case::Michel).map(|e| e.1).unwrap_or(1.0)
            ))
            .collect::<Vec<_>>()
            .join(", ")
    );
    sec.checks.push(Check::new(
        "Mdot(r) spread (max - min) / mean over 3M-15M at the finest resolution",
        sp,
        Cmp::AtMost,
        0.02,
        "the issue's target for a steady state",
    ));
    sec.checks.push(baryon_check(&s3)?);
    let file = "michel_spin.png".to_owned();
    let mdot = exact(Case::Michel)?.1;
    figure(
        &ctx.plots.join(&file),
        &[Panel {
            title: format!("Mdot(r) / Mdot(a = 0), t = {AVERAGE_FROM}-{T_END}, a = {SPIN}"),
            x_label: "r / M".into(),
            y_label: "Mdot / Mdot(a = 0)".into(),
            log_y: false,
            log_x: false,
            series: s3
                .outs
                .iter()
                .zip(COUNTS)
                .map(|(o, c)| Series {
                    label: format!("{c} particles"),
                    points: mean_profile(o)
                        .unwrap_or_default()
                        .into_iter()
                        .map(|(r, m)| (r, m / mdot))
                        .collect(),
                    style: Style::Line,
                })
                .collect(),
        }],
    )?;
    sec.plots.push(file);
    Ok(sec)
}

/// The spacing ratios of the study; the default must be among them.
const RATIOS: [f64; 6] = [0.07, 0.1, 0.15, 0.25, 0.5, 1.0];
/// The study's resolution and end time: the coarsest resolution, to 40M (the errors have
/// settled by then; the study ranks the ratios, it does not converge them).
const STUDY: (usize, f64) = (12_000, 40.0);
/// The study's average starts here.
const STUDY_FROM: f64 = 16.0;

pub(super) fn michel_spacing(ctx: &Ctx) -> Result<Section, String> {
    let default = grsph_io::scene::MICHEL_SPACING_RATIO;
    let mut sec = Section {
        title: "Michel accretion: the shells' spacing ratio at injection".into(),
        ..Section::default()
    };
    let _ = writeln!(
        sec.body,
        "In the steady inflow a shell's radial gap grows inwards like v^r(r) while its on-shell \
         spacing shrinks like r, so their ratio q grows by v^r(3M) 24M / (v^r(24M) 3M), about 40 \
         for this flow, between injection and 3M; the kernel, sized by the mean spacing, must \
         span the radial gap at 3M (q^(2/3) mean spacings) and the on-shell gap at 24M (q^(-1/3)). \
         The Michel case at {} particles to t = {}M for each ratio (otherwise as below), L1 at \
         t = {}M and averaged over the snapshots at t >= {}M (16, 24, 32, 40M: one snapshot \
         ranks by chance, see below); the default is {default}, the ratio of the lowest mean.\n\n\
         | ratio at 24M | particles per shell | L1(n)/n at {}M | L1(u^r)/u^r at {}M | mean L1(n)/n | mean L1(u^r)/u^r | wall (s) |\n|---|---|---|---|---|---|---|",
        STUDY.0, STUDY.1, STUDY.1, STUDY_FROM, STUDY.1, STUDY.1
    );
    let (ex, _) = exact(Case::Michel)?;
    let mut best = f64::INFINITY;
    let mut at_default = f64::NAN;
    for q in RATIOS {
        let out = run_scene(
            &ctx.runs,
            &format!("michel_ratio_{q}"),
            &inflow_scene(Case::Michel, STUDY.0, STUDY.1, 0.0, Some(q)),
        )?;
        let first = Snapshot::read(out.summary.snapshots.first().ok_or("no snapshot")?)
            .map_err(|e| e.to_string())?;
        // Particle 0 is on the innermost shell; its shell is the particles at its radius.
        let r0 = radial(&first, 0).0;
        let per_shell = (0..first.len())
            .filter(|&a| (radial(&first, a).0 / r0 - 1.0).abs() < 1e-9)
            .count();
        let (ln, lu, _) = errors(&out.last, &*ex);
        let (mn, mu, _, _) = mean_errors(&out, STUDY_FROM, &*ex)?;
        let _ = writeln!(
            sec.body,
            "| {q} | {per_shell} | {ln:.4} | {lu:.4} | {mn:.4} | {mu:.4} | {:.1} |",
            out.wall
        );
        best = best.min(mn + mu);
        if q.to_bits() == default.to_bits() {
            at_default = mn + mu;
        }
    }
    sec.checks.push(chosen_is_best(
        "mean L1(n) + L1(u^r) at the default ratio over the study's best",
        at_default,
        best,
        "the default is the study's best ratio (NaN if the default is not among the ratios)",
    ));
    Ok(sec)
}

/// The kernels of the kernel study: (kernel, eta, support radius in h).
const KERNELS: [(KernelKind, f64, f64); 5] = [
    (KernelKind::M4, 1.2, 2.0),
    (KernelKind::M6, 1.0, 3.0),
    (KernelKind::M6, 1.3, 3.0),
    (KernelKind::WendlandC6, 1.7, 2.0),
    (KernelKind::WendlandC6, 2.0, 2.0),
];
/// The kernel the inflow cases use (an entry of [`KERNELS`]).
const INFLOW_KERNEL: (KernelKind, f64) = (KernelKind::M6, 1.3);

pub(super) fn michel_kernels(ctx: &Ctx) -> Result<Section, String> {
    let mut sec = Section {
        title: "Michel accretion: kernel and neighbour number".into(),
        ..Section::default()
    };
    let _ = writeln!(
        sec.body,
        "The Michel case at {} particles to t = {}M with the default spacing ratio, for each \
         kernel (otherwise as below); neighbours are the mean number inside the support, \
         4 pi (support eta)^3 / 3. The L1 figures are averaged over the snapshots at \
         t >= {}M as in the spacing study. The inflow cases use the kernel of the lowest \
         mean L1(n) + L1(u^r).\n\n\
         | kernel | eta | neighbours | L1(n)/n at {}M | L1(u^r)/u^r at {}M | mean L1(n)/n | mean L1(u^r)/u^r | steps | wall (s) |\n|---|---|---|---|---|---|---|---|---|",
        STUDY.0, STUDY.1, STUDY_FROM, STUDY.1, STUDY.1
    );
    let (ex, _) = exact(Case::Michel)?;
    let mut best = f64::INFINITY;
    let mut chosen = f64::NAN;
    for (kind, eta, support) in KERNELS {
        let mut scene = inflow_scene(Case::Michel, STUDY.0, STUDY.1, 0.0, None);
        scene.kernel.kind = kind;
        scene.kernel.eta = Some(eta);
        let name = format!("michel_kernel_{}_{eta}", kind.name());
        let out = run_scene(&ctx.runs, &name, &scene)?;
        let (ln, lu, _) = errors(&out.last, &*ex);
        let (mn, mu, _, _) = mean_errors(&out, STUDY_FROM, &*ex)?;
        let ngb = 4.0 / 3.0 * std::f64::consts::PI * (support * eta).powi(3);
        let _ = writeln!(
            sec.body,
            "| {} | {eta} | {ngb:.0} | {ln:.4} | {lu:.4} | {mn:.4} | {mu:.4} | {} | {:.1} |",
            kind.name(),
            out.summary.steps,
            out.wall
        );
        best = best.min(mn + mu);
        if kind == INFLOW_KERNEL.0 && eta.to_bits() == INFLOW_KERNEL.1.to_bits() {
            chosen = mn + mu;
        }
    }
    sec.checks.push(chosen_is_best(
        "mean L1(n) + L1(u^r) of the inflow cases' kernel over the study's best",
        chosen,
        best,
        "the inflow cases use the study's best kernel (NaN if theirs is not among the kernels)",
    ));
    Ok(sec)
}

/// A study's check: the chosen setting's figure over the best one's is 1 (to round-off).
fn chosen_is_best(what: &str, chosen: f64, best: f64, reason: &str) -> Check {
    Check::new(what, chosen / best, Cmp::AtMost, 1.0 + 1e-12, reason)
}

/// The resolution of the force-gradient comparison.
const GRADIENT_COUNT: usize = 24_000;
/// The sub-windows the comparison splits the window into: the supersonic inner part, the sonic
/// region (r_c = 8M) and the subsonic outer part.
const SUB_WINDOWS: [(f64, f64); 3] = [(3.0, 6.0), (6.0, 9.0), (9.0, 15.0)];

/// The Michel case with the kernel gradients of eqs. (30), (39) against the matrix-corrected
/// ones (`effects.force_gradient`), with the error split by radius.
pub(super) fn michel_gradients(ctx: &Ctx) -> Result<Section, String> {
    let mut sec = Section {
        title: "Michel accretion: kernel against matrix-corrected force gradients".into(),
        ..Section::default()
    };
    let _ = writeln!(
        sec.body,
        "The Michel case above (spin 0, r_c = 8M, to t = {T_END}M) with the pair forces along \
         the kernel gradients of eqs. (30) and (39) (`effects.force_gradient = \"kernel\"`) and \
         along the matrix-corrected gradients (`\"matrix\"`, docs/equations.md 3.5b), exact for \
         linear fields on the disordered shells where the kernel gradients are not; both at the \
         inflow cases' eta = 1.3, not the growing eta of the case above. \
         Relative volume-weighted L1 averaged over the snapshots at t >= {AVERAGE_FROM}M, over \
         the whole window and over three parts of it.\n\n\
         | gradient | particles | L1(n)/n 3-15M | L1(u^r)/u^r 3-15M | L1(u^r) 3-6M | L1(u^r) 6-9M | L1(u^r) 9-15M | L1(n) 3-6M | L1(n) 9-15M | Mdot / exact | steps | wall (s) |\n|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let (ex, mdot) = exact(Case::Michel)?;
    for count in [GRADIENT_COUNT] {
        for matrix in [false, true] {
            let mut scene = inflow_scene(Case::Michel, count, T_END, 0.0, None);
            let name = if matrix {
                scene.effects.force_gradient = grsph_io::scene::GradientKind::Matrix;
                format!("michel_matrix_{count}")
            } else {
                format!("michel_kernel_{count}")
            };
            let out = run_scene(&ctx.runs, &name, &scene)?;
            let (ln, lu, f, _) = mean_errors(&out, AVERAGE_FROM, &*ex)?;
            let mut parts = Vec::new();
            for w in SUB_WINDOWS {
                parts.push(mean_errors_in(&out, AVERAGE_FROM, &*ex, w)?);
            }
            let _ = writeln!(
                sec.body,
                "| {} | {count} | {ln:.4} | {lu:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {} | {:.1} |",
                if matrix { "matrix" } else { "kernel" },
                parts[0].1,
                parts[1].1,
                parts[2].1,
                parts[0].0,
                parts[2].0,
                f / mdot,
                out.summary.steps,
                out.wall
            );
        }
    }
    Ok(sec)
}
