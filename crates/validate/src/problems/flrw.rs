//! Dust and gas in an expanding (FLRW) universe.

use super::*;

pub(super) fn flrw(ctx: &Ctx) -> Result<Section, String> {
    let (t0, p_exp, t_end, n0, p0) = (1.0, 2.0 / 3.0, 4.0, 1.0, 0.2);
    let u0 = p0 / ((GAMMA - 1.0) * n0);
    let a_end = grsph_exact::flrw::scale_factor(t0, p_exp, t_end);
    let nominal = grsph_exact::flrw::adiabatic(GAMMA, n0, u0, 1.0, a_end);
    let (n_ex, u_ex) = (nominal.n, nominal.u);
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
        let particles = ParticlesSpec::Uniform {
            lattice: Lattice::Cubic,
            spacing: 0.125,
            state: FluidState {
                n: n0,
                p: p0,
                v: [0.0; 3],
            },
            perturbation: 0.0,
        };
        let spacetime = SpacetimeSpec::Flrw {
            t0,
            exponent: p_exp,
        };
        let eos = EosSpec::IdealGas { gamma: GAMMA };
        let mut scene = base_scene("flrw", 3, t_end, spacetime, eos, particles);
        scene.domain = periodic_unit_box(3);
        scene.integrator.fixed_dt = Some(dt);
        scene.output.every = t_end;
        let out = run_scene(&ctx.runs, &format!("flrw_{dt}"), &scene)?;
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
            let ex = grsph_exact::flrw::adiabatic(GAMMA, first.n[a], first.u[a], 1.0, a_end);
            dn = dn.max((s.n[a] / ex.n - 1.0).abs());
            du = du.max((s.u[a] / ex.u - 1.0).abs());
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
