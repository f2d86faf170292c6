//! The validation problems, one module per problem family. Each builds its scenes, runs them,
//! compares with the exact solution and returns a report section with its checks; this module
//! holds the registry and the analysis they share (L1 norms, convergence orders).

use crate::plot::{Panel, Series, Style, figure};
use crate::scene::{Output, all_snapshots, base_scene, run_scene};
use crate::{Check, Cmp, Ctx, Section};
use grsph_io::scene::{
    DomainSpec, EosSpec, FluidState, GradientKind, IntegratorKind, IntegratorSpec, KernelKind,
    Lattice, OrbitSpec, ParticlesSpec, ReconstructionKind, RiemannLattice, Sense, SpacetimeSpec,
};
use grsph_io::{Scene, Snapshot};
use std::fmt::Write as _;

mod blast_2d;
mod flrw;
mod kerr_cloud;
mod kh_2d;
mod michel;
mod orbits;
mod riemann;
mod star;
mod tube_multi_d;
mod wall;

pub(crate) use michel::{michel_accuracy_errors, michel_accuracy_scene};
pub(crate) use orbits::{KERR_SPIN, orbit_scene_with, orbit_track_of};
pub(crate) use riemann::{
    Knobs, RiemannCase, exact_of, mm1_case, mm2_case, riemann_l1, riemann_profile,
    riemann_scene_with,
};

const GAMMA: f64 = 5.0 / 3.0;

/// One validation problem: its name (the `--only` key and the report anchor), whether the
/// `--quick` subset that CI runs includes it, and the function that runs it and returns its
/// report section.
pub(crate) struct Problem {
    pub(crate) name: &'static str,
    pub(crate) quick: bool,
    pub(crate) run: fn(&Ctx) -> Result<Section, String>,
}

/// Every problem, in report order. The `--quick` subset (about 8 minutes on 2 cores) holds the
/// cheap problems whose thresholds pass. The 3D, accretion and strong-blast runs are too costly
/// for CI; the 2D Martí & Müller tube (about a minute) currently fails some of its thresholds
/// (docs/validation.md, docs/multid-shocks.md) and is reported by the full suite, not hidden
/// by a loosened threshold.
pub(crate) fn all() -> Vec<Problem> {
    let p = |name, quick, run| Problem { name, quick, run };
    vec![
        p("marti_mueller_1_1d", true, riemann::mm1_1d),
        p("marti_mueller_1_2d", false, tube_multi_d::mm1_2d),
        p("marti_mueller_1_3d", false, tube_multi_d::mm1_3d),
        p("marti_mueller_2_1d", false, riemann::mm2_1d),
        p("tangential_velocity_1d", true, riemann::tangential_1d),
        p("wall_shocks_1d", true, wall::wall_shocks),
        p("kelvin_helmholtz_2d", true, kh_2d::kh_2d),
        p("blast_2d", false, blast_2d::blast_2d),
        p("orbits", true, orbits::orbits),
        p("flrw", true, flrw::flrw),
        p("kerr_cloud_3d", true, kerr_cloud::kerr_cloud),
        p("michel_spacing", false, michel::michel_spacing),
        p("michel_kernels", false, michel::michel_kernels),
        p("geodesic_inflow", false, michel::geodesic_inflow),
        p("michel", false, michel::michel),
        p("michel_gradients", false, michel::michel_gradients),
        p("michel_spin", false, michel::michel_spin),
        p("star_isolated", false, star::star_isolated),
        p("tde", false, star::tde),
    ]
}

/// The unit box [0, 1]^d, periodic on every axis.
pub(crate) fn periodic_unit_box(d: usize) -> DomainSpec {
    DomainSpec {
        lo: vec![0.0; d],
        hi: vec![1.0; d],
        periodic: vec![true; d],
    }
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
