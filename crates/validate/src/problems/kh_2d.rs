//! The relativistic Kelvin-Helmholtz instability in 2D: the linear growth of a seeded mode,
//! against resolution and against the vortex-sheet bound.

use super::*;

/// Shear speed of each stream (+-V along x), rest density, pressure and adiabatic index.
const V_SHEAR: f64 = 0.5;
const N0: f64 = 1.0;
const P0: f64 = 1.0;
const GAMMA_KH: f64 = 4.0 / 3.0;
/// Half-width of the tanh layers, the seed's amplitude and Gaussian half-width.
const WIDTH: f64 = 0.05;
const AMPLITUDE: f64 = 0.01;
const SIGMA: f64 = 0.1;
/// End time and the window over which the growth rate is fitted.
const T_END: f64 = 3.5;
const FIT: (f64, f64) = (1.0, 3.5);
/// Snapshot interval.
const EVERY: f64 = 0.1;
const RESOLUTIONS: [usize; 3] = [32, 64, 128];
/// The `--quick` subset (CI) runs the first two: the 128-per-length pair is most of the study's
/// cost (about 5 of its 6 minutes on 2 cores), and the convergence check that needs three levels
/// is left to the full suite.
const QUICK_RESOLUTIONS: usize = 2;

/// The scene at `per_length` particles per unit length, with the default dissipation or
/// with the viscosity and conductivity off (`inviscid`).
fn kh_scene(per_length: usize, inviscid: bool) -> Scene {
    let tag = if inviscid { "_inviscid" } else { "" };
    let particles = ParticlesSpec::ShearLayers {
        spacing: 1.0 / per_length as f64,
        lattice: Lattice::Hexagonal,
        n: N0,
        p: P0,
        velocity: V_SHEAR,
        width: WIDTH,
        amplitude: AMPLITUDE,
        sigma: SIGMA,
        mode: 1,
    };
    let eos = EosSpec::IdealGas { gamma: GAMMA_KH };
    let name = format!("kh_2d{tag}_{per_length}");
    let mut s = base_scene(&name, 2, T_END, SpacetimeSpec::Minkowski, eos, particles);
    s.description = format!(
        "relativistic Kelvin-Helmholtz instability, {per_length} particles per unit length"
    );
    s.domain = periodic_unit_box(2);
    s.kernel.kind = KernelKind::M6;
    s.output.every = EVERY;
    if inviscid {
        s.effects.viscosity = false;
        s.effects.conductivity = false;
    }
    s
}

/// The amplitude of the seeded mode (one wavelength across the unit box) in v^y: the
/// projections of v^y onto sin(2 pi x) and cos(2 pi x), weighted by exp(-2 pi |y - y_layer|)
/// about the nearer layer (y = 1/4 or 3/4) and by particle volume, as
/// A = 2 sqrt(s^2 + c^2) / sum(weights) (the mode amplitude of McNally, Lyra & Passy 2012,
/// ApJS 201, 18, for two layers).
pub(super) fn mode_amplitude(s: &Snapshot) -> f64 {
    let tau = std::f64::consts::TAU;
    let (mut si, mut co, mut den) = (0.0, 0.0, 0.0);
    for a in 0..s.len() {
        let (x, y) = (s.x[a][0], s.x[a][1]);
        let dist = if y < 0.5 {
            (y - 0.25).abs()
        } else {
            (y - 0.75).abs()
        };
        let w = (-tau * dist).exp() * s.nu[a] / s.n_comp[a];
        si += s.v[a][1] * (tau * x).sin() * w;
        co += s.v[a][1] * (tau * x).cos() * w;
        den += w;
    }
    2.0 * si.hypot(co) / den
}

/// A minimal complex number for the dispersion relation.
#[derive(Clone, Copy, Debug)]
struct C(f64, f64);

impl C {
    fn add(self, o: C) -> C {
        C(self.0 + o.0, self.1 + o.1)
    }
    fn sub(self, o: C) -> C {
        C(self.0 - o.0, self.1 - o.1)
    }
    fn mul(self, o: C) -> C {
        C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn scale(self, k: f64) -> C {
        C(self.0 * k, self.1 * k)
    }
    fn div(self, o: C) -> C {
        let d = o.0 * o.0 + o.1 * o.1;
        C(
            (self.0 * o.0 + self.1 * o.1) / d,
            (self.1 * o.0 - self.0 * o.1) / d,
        )
    }
    /// The principal square root.
    fn sqrt(self) -> C {
        let r = self.0.hypot(self.1);
        let re = (0.5 * (r + self.0)).max(0.0).sqrt();
        let im = (0.5 * (r - self.0)).max(0.0).sqrt();
        C(re, if self.1 < 0.0 { -im } else { im })
    }
}

/// The growth rate of the relativistic vortex sheet: two half-spaces of the same n and P
/// streaming at +v (y > 0) and -v (y < 0), a perturbation exp(i(k x + l y - omega t)). In
/// each stream's rest frame the pressure perturbation is a sound wave, omega'^2 =
/// c_s^2 (k'^2 + l^2) with omega' = W (omega - k v_j), k' = W (k - omega v_j); continuity of
/// pressure and normal displacement at the sheet gives
///   W^2 (omega - k v_1)^2 / l_1 = W^2 (omega - k v_2)^2 / l_2
/// with each l decaying away from the sheet (the relativistic vortex-sheet relation of
/// Turland & Scheuer 1976, MNRAS 176, 421, and Blandford & Pringle 1976, MNRAS 176, 443; the
/// equal enthalpies cancel). By symmetry the unstable root is purely growing, omega = i sigma;
/// it is found by Newton's method from sigma = k v / 2. Returns sigma, or None without a root.
pub(super) fn vortex_sheet_growth(k: f64, v: f64, cs: f64) -> Option<f64> {
    let w2 = 1.0 / (1.0 - v * v);
    let f = |om: C| {
        let mut tot = C(0.0, 0.0);
        for (vj, side) in [(v, 1.0), (-v, -1.0)] {
            let d = om.sub(C(k * vj, 0.0));
            let kp = C(k, 0.0).sub(om.scale(vj));
            let l2 = d.mul(d).scale(w2 / (cs * cs)).sub(kp.mul(kp).scale(w2));
            let mut l = l2.sqrt();
            // Decay away from the sheet: Im l > 0 above it, < 0 below.
            if side * l.1 < 0.0 {
                l = l.scale(-1.0);
            }
            tot = tot.add(d.mul(d).scale(w2 * side).div(l));
        }
        tot
    };
    let mut om = C(0.0, 0.5 * k * v);
    for _ in 0..100 {
        let h = 1e-7 * (1.0 + om.1.abs());
        let fo = f(om);
        let df = f(om.add(C(0.0, h))).sub(fo).div(C(0.0, h));
        om = om.sub(fo.div(df));
    }
    let r = f(om);
    (r.0.hypot(r.1) < 1e-10 && om.1 > 0.0 && om.0.abs() < 1e-8 * om.1).then_some(om.1)
}

/// Least-squares slope of ln A against t over the fit window.
fn growth_rate(track: &[(f64, f64)]) -> f64 {
    let pts: Vec<(f64, f64)> = track
        .iter()
        .filter(|(t, a)| *t >= FIT.0 - 1e-9 && *t <= FIT.1 + 1e-9 && *a > 0.0)
        .map(|(t, a)| (*t, a.ln()))
        .collect();
    let n = pts.len() as f64;
    let (mt, ma) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let stt: f64 = pts.iter().map(|p| (p.0 - mt).powi(2)).sum();
    let sta: f64 = pts.iter().map(|p| (p.0 - mt) * (p.1 - ma)).sum();
    sta / stt
}

pub(super) fn kh_2d(ctx: &Ctx) -> Result<Section, String> {
    let tau = std::f64::consts::TAU;
    let h = 1.0 + GAMMA_KH / (GAMMA_KH - 1.0) * P0 / N0;
    let cs = (GAMMA_KH * P0 / (N0 * h)).sqrt();
    let sheet = vortex_sheet_growth(tau, V_SHEAR, cs)
        .ok_or("the vortex-sheet dispersion relation has no unstable root")?;
    // The solver's own check: in the incompressible, slow limit sigma = k v.
    let slow = vortex_sheet_growth(tau, 0.01, 30.0)
        .ok_or("the vortex-sheet relation has no root in the incompressible limit")?;
    let mut sec = Section {
        title: "Relativistic Kelvin-Helmholtz instability, 2D: growth of the seeded mode".into(),
        ..Section::default()
    };
    let _ = writeln!(
        sec.body,
        "Two streams at v^x = +-{V_SHEAR} (n = {N0}, P = {P0}, Gamma = 4/3, so c_s = {cs:.4}) in \
         the periodic unit box, joined by tanh layers of half-width {WIDTH} at y = 1/4 and 3/4, \
         seeded with v^y = {AMPLITUDE} sin(2 pi x) times Gaussians of half-width {SIGMA} about \
         each layer (`particles.kind = \"shear_layers\"`); M6 kernel on a hexagonal lattice, \
         SSP-RK3; each particle's baryon number calibrated so that every particle starts at \
         n = 1 (W, and so the computing-frame density, varies across the layers). The set-up has the shape of \
         the relativistic Kelvin-Helmholtz tests of grid codes (streams at +-0.5, Gamma = 4/3, a \
         smooth layer, one seeded mode), with a layer wider than grid codes usually take so that \
         the particle runs resolve it. The mode amplitude A(t) is the volume-weighted \
         projection of v^y on the seeded mode (McNally, Lyra & Passy 2012, ApJS 201, 18, for \
         two layers); its growth rate is the least-squares slope of ln A over t = {} to {}. \
         The seed is not the layer's eigenmode, so A first falls (to about a quarter) while \
         the other components radiate as sound, and the growth that follows is modulated by \
         the sound crossing between the layers; these features are the same at every \
         resolution.\n\n\
         For scale, the vortex sheet (zero width) of the same streams grows at sigma = \
         {sheet:.4} (the relativistic vortex-sheet dispersion relation, Turland & Scheuer 1976, \
         solved here; in the incompressible limit it returns sigma/(k v) = {:.6}); a layer of \
         finite width grows more slowly (k times the half-width is {:.2} here).\n\n\
         Two series: the default dissipation, and none (viscosity and conductivity off; the \
         flow has no shocks, so the runs stay clean without them).\n\n\
         | dissipation | particles per length | particles | growth rate sigma | sigma / sheet | A at t = {T_END} | wall (s) |\n\
         |---|---|---|---|---|---|---|",
        FIT.0,
        FIT.1,
        slow / (tau * 0.01),
        tau * WIDTH
    );
    // Growth rates and amplitude tracks of the two series: [0] default dissipation, [1] none.
    let levels: &[usize] = if ctx.quick {
        &RESOLUTIONS[..QUICK_RESOLUTIONS]
    } else {
        &RESOLUTIONS
    };
    let finest = levels.len() - 1;
    let mut rates = [Vec::new(), Vec::new()];
    let mut tracks = Vec::new();
    let mut unphysical = 0.0;
    for (series, inviscid) in [(0, false), (1, true)] {
        let label = if inviscid { "none" } else { "default" };
        for &r in levels {
            let name = if inviscid {
                format!("kh_2d_inviscid_{r}")
            } else {
                format!("kh_2d_{r}")
            };
            let out = run_scene(&ctx.runs, &name, &kh_scene(r, inviscid))?;
            if (out.last.time - T_END).abs() > 1e-9 {
                return Err(format!(
                    "the Kelvin-Helmholtz run ended at t = {}",
                    out.last.time
                ));
            }
            let snaps = all_snapshots(&out)?;
            let track: Vec<(f64, f64)> =
                snaps.iter().map(|s| (s.time, mode_amplitude(s))).collect();
            unphysical += snaps.iter().map(physical).sum::<f64>();
            let sigma = growth_rate(&track);
            let _ = writeln!(
                sec.body,
                "| {label} | {r} | {} | {sigma:.4} | {:.3} | {:.3e} | {:.1} |",
                out.last.len(),
                sigma / sheet,
                track.last().map_or(0.0, |t| t.1),
                out.wall
            );
            rates[series].push(sigma);
            tracks.push((format!("{label}, {r} per length"), track));
        }
    }
    let gaps: Vec<f64> = (0..levels.len())
        .map(|k| (rates[0][k] - rates[1][k]).abs())
        .collect();
    let gap_list = gaps
        .iter()
        .map(|g| format!("{g:.2e}"))
        .collect::<Vec<_>>()
        .join(", ");
    let level_list = levels
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join(", ");
    // Three levels give the inviscid series' convergence ratio (the full suite).
    let converge = (levels.len() == 3).then(|| {
        let diffs = |r: &[f64]| ((r[1] - r[0]).abs(), (r[2] - r[1]).abs());
        let (d1, d2) = diffs(&rates[1]);
        let p = (d1 / d2).log2();
        let _ = writeln!(
            sec.body,
            "\nWithout dissipation the growth rate falls with resolution, by {d1:.2e} and then \
             {d2:.2e} (observed order {p:.2}{}); with the default dissipation it rises, by {:.2e} \
             and {:.2e}: the artificial viscosity (its floor alpha_min = 0.1 acts on the sliding \
             particle rows of the shear) damps the mode by an amount that falls with h, slowly.",
            if p > 0.3 {
                format!(
                    ", Richardson-extrapolated sigma = {:.4}",
                    rates[1][2] + (rates[1][2] - rates[1][1]) / (2f64.powf(p) - 1.0)
                )
            } else {
                String::new()
            },
            diffs(&rates[0]).0,
            diffs(&rates[0]).1,
        );
        d2 / d1
    });
    let _ = writeln!(
        sec.body,
        "{}The two series close on one value: their gap is {gap_list} at {level_list} particles \
         per length, {:.1}% of sigma at the finest.",
        if converge.is_some() { "" } else { "\n" },
        100.0 * gaps[finest] / rates[1][finest]
    );
    sec.checks.push(Check::new(
        "vortex-sheet solver, incompressible limit: |sigma / (k v) - 1|",
        (slow / (tau * 0.01) - 1.0).abs(),
        Cmp::AtMost,
        1e-3,
        "at v = 0.01, c_s = 30 the relativistic and compressible corrections are O(v^2) and \
         O((v/c_s)^2), about 1e-4; the bound checks the reference itself",
    ));
    if let Some(ratio) = converge {
        sec.checks.push(Check::new(
            &format!(
                "no dissipation: |sigma({}) - sigma({})| / |sigma({}) - sigma({})|",
                RESOLUTIONS[2], RESOLUTIONS[1], RESOLUTIONS[1], RESOLUTIONS[0]
            ),
            ratio,
            Cmp::AtMost,
            0.5,
            "the growth rate converges at order >= 1 in the spacing: the layer is smooth, so the \
             linear phase is a smooth-flow problem (2^-1)",
        ));
    }
    for k in 1..levels.len() {
        sec.checks.push(Check::new(
            &format!(
                "gap between the dissipative and inviscid growth rates, {} / {} per length",
                levels[k],
                levels[k - 1]
            ),
            gaps[k] / gaps[k - 1],
            Cmp::AtMost,
            0.5,
            "the dissipation's effect on a smooth flow is of order h (alpha_min c_s h k^2 for \
             the viscosity): it must at least halve with each halving of the spacing",
        ));
    }
    sec.checks.push(Check::new(
        "finest growth rate (either series) / vortex-sheet growth rate",
        rates[0][finest].max(rates[1][finest]) / sheet,
        Cmp::AtMost,
        1.0,
        "a layer of finite width grows more slowly than the sheet of the same streams (in the \
         incompressible limit a tanh layer with k times half-width 0.31 grows at about half the \
         sheet's rate, Michalke 1964, J. Fluid Mech. 19, 543); faster growth would be noise or a \
         numerical instability",
    ));
    sec.checks.push(Check::new(
        "unphysical particles (any run, any snapshot)",
        unphysical,
        Cmp::AtMost,
        0.0,
        "every particle must keep n > 0, P >= 0 and a finite u",
    ));
    let series: Vec<Series> = tracks
        .iter()
        .map(|(label, track)| Series {
            label: label.clone(),
            points: track.clone(),
            style: Style::LineDots,
        })
        .collect();
    let file = "kh_2d.png".to_owned();
    figure(
        &ctx.plots.join(&file),
        &[Panel {
            title: "2D Kelvin-Helmholtz: amplitude of the seeded mode in v^y".into(),
            x_label: "t".into(),
            y_label: "A".into(),
            log_y: true,
            log_x: false,
            series,
        }],
    )?;
    sec.plots.push(file);
    Ok(sec)
}
