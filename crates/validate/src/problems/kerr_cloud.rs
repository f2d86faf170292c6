//! A gas cloud at rest-ish on Kerr: conservation and symmetry checks in 3D.

use super::*;

pub(super) fn kerr_cloud(ctx: &Ctx) -> Result<Section, String> {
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
         semi-discrete equations (docs/equations.md, section 3.7); what remains is the \
         integrator's error. Fixed steps, t = 0 to {t_end}.\n\n| dt | steps | |dE/E| | |dL/L| | wall (s) |\n|---|---|---|---|---|"
    );
    let (mut ee, mut el) = (Vec::new(), Vec::new());
    for &dt in &dts {
        let particles = ParticlesSpec::Uniform {
            lattice: Lattice::Cubic,
            spacing: 0.5,
            state: FluidState {
                n: 1.0,
                p: 0.01,
                v: [0.0, 0.25, 0.0],
            },
            perturbation: 0.0,
        };
        let spacetime = SpacetimeSpec::KerrSchild {
            mass: 1.0,
            spin: 0.9,
        };
        let eos = EosSpec::IdealGas { gamma: GAMMA };
        let mut scene = base_scene("kerr_cloud", 3, t_end, spacetime, eos, particles);
        scene.domain = DomainSpec {
            lo: vec![14.0, -2.0, -2.0],
            hi: vec![18.0, 2.0, 2.0],
            periodic: Vec::new(),
        };
        scene.integrator.fixed_dt = Some(dt);
        scene.output.every = t_end;
        let out = run_scene(&ctx.runs, &format!("kerr_cloud_{dt}"), &scene)?;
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
