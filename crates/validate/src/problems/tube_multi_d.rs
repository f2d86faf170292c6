//! Martí & Müller problem 1 in 2D and 3D: glass lattices, held end layers, issue 11's targets.

use super::riemann::{orders, physical_check, riemann_plot, riemann_runs, riemann_table};
use super::*;

pub(super) fn mm1_2d(ctx: &Ctx) -> Result<Section, String> {
    mm1_multi_d(ctx, 2)
}

pub(super) fn mm1_3d(ctx: &Ctx) -> Result<Section, String> {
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
        sol.n_right_star,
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
