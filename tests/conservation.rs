//! Property: the semi-discrete equations conserve what the symmetries of the Lagrangian say
//! they must, with dissipation on and off, to round-off relative to the sum of the magnitudes
//! of the terms that cancel:
//! - momentum sum_a nu_a S_i on Minkowski (the hydro terms of eq. 30 are pairwise antisymmetric);
//! - canonical energy sum_a nu_a e_a (eq. 31) on static spacetimes (eq. 39's pair terms are
//!   antisymmetric and d_t g = 0);
//! - L_z = sum_a nu_a (x S_y - y S_x) on axisymmetric spacetimes (pair forces are central; the
//!   gravity term cancels v^x S_y - v^y S_x by the Killing equation, docs/equations.md 3.7).
//!
//! With the matrix-corrected force gradients (`grsph::sph::corrected`) the pair terms stay
//! antisymmetric, so momentum and energy are conserved as before; the pair forces are no longer
//! central, so L_z is not (it is not checked there).

use crate::common;

use common::{build, random_cloud};
use grsph::kernel::{CubicSpline, Kernel};
use grsph::metric::{KerrBoyerLindquist, KerrSchild, Metric, Minkowski, SchwarzschildIsotropic};
use grsph::sph::{
    DissipationModel, ForceGradient, FullDissipation, GradientEstimate, Ideal, IdealGas, Limiter,
    Reconstruction, Sph, SphParams, State,
};
use proptest::prelude::*;

/// Naive summation of T terms has error at most T eps sum|terms|; T here is about the number
/// of neighbours plus the number of particles (a few hundred), so 1e3 eps is a safe bound.
const TOL: f64 = 1e3 * f64::EPSILON;

struct Sums {
    /// sum_a nu_a dS_i/dt and its scale.
    momentum: [f64; 3],
    momentum_scale: f64,
    /// sum_a nu_a de/dt and its scale.
    energy: f64,
    energy_scale: f64,
    /// d L_z / dt and its scale.
    lz: f64,
    lz_scale: f64,
}

fn sums<M: Metric, K: Kernel, Dm: DissipationModel, const D: usize>(
    sys: &mut Sph<M, K, IdealGas, Dm, D>,
    st: &State,
) -> Sums {
    let n = st.len();
    let mut out = State::zeros(n);
    sys.rhs(0.0, st, &mut out).unwrap();
    let mut grav = State::zeros(n);
    sys.primitives(0.0, st, &mut grav).unwrap();
    let (mut momentum, mut momentum_scale, mut energy, mut energy_scale) =
        ([0.0; 3], 0.0, 0.0, 0.0);
    let (mut lz, mut lz_scale) = (0.0, 0.0);
    for a in 0..n {
        let nu_a = sys.nu[a];
        for k in 0..3 {
            momentum[k] += nu_a * out.s_dn[k][a];
        }
        energy += nu_a * out.e[a];
        energy_scale += nu_a * grav.e[a].abs();
        let (x, y) = (st.x[0][a], st.x[1][a]);
        let (vx, vy) = (sys.derived.v_up[0][a], sys.derived.v_up[1][a]);
        let (sx, sy) = (st.s_dn[0][a], st.s_dn[1][a]);
        lz += nu_a * (vx * sy - vy * sx + x * out.s_dn[1][a] - y * out.s_dn[0][a]);
        lz_scale += nu_a
            * ((vx * sy).abs()
                + (vy * sx).abs()
                + (x * grav.s_dn[1][a]).abs()
                + (y * grav.s_dn[0][a]).abs());
        for b in sys.neighbors.neighbors(a) {
            let (ds, de) = sys.pair_rates(st, a, b as usize);
            let w = nu_a * sys.nu[b as usize];
            let ds = ds.iter().map(|c| c.abs()).sum::<f64>();
            momentum_scale += w * ds;
            energy_scale += w * de.abs();
            lz_scale += w * ds * (x.abs() + y.abs());
        }
    }
    Sums {
        momentum,
        momentum_scale,
        energy,
        energy_scale,
        lz,
        lz_scale,
    }
}

fn setup<M: Metric, Dm: DissipationModel, const D: usize>(
    metric: M,
    params: SphParams,
    seed: u64,
    n: usize,
    center: [f64; 3],
    half: f64,
) -> (Sph<M, CubicSpline, IdealGas, Dm, D>, State) {
    let (pos, nu, prim) = random_cloud::<D>(seed, n, center, half, 10.0);
    let h0 = 2.0 * half / (n as f64).powf(1.0 / D as f64);
    build::<_, _, _, Dm, D>(
        metric,
        CubicSpline,
        IdealGas { gamma: 5.0 / 3.0 },
        params,
        &pos,
        nu,
        &prim,
        h0,
    )
}

/// Parameters with the dissipation on reconstructed jumps (van Leer or minmod, either gradient).
fn reconstructed(minmod: bool, matrix: bool) -> SphParams {
    let mut p = SphParams::default();
    p.dissipation.reconstruction = Reconstruction::Linear {
        limiter: if minmod {
            Limiter::Minmod
        } else {
            Limiter::VanLeer
        },
        gradient: if matrix {
            GradientEstimate::Matrix
        } else {
            GradientEstimate::Kernel
        },
    };
    p
}

fn momentum_on_minkowski<Dm: DissipationModel, const D: usize>(seed: u64, n: usize) {
    momentum_on_minkowski_with::<Dm, D>(SphParams::default(), seed, n);
}

fn momentum_on_minkowski_with<Dm: DissipationModel, const D: usize>(
    params: SphParams,
    seed: u64,
    n: usize,
) {
    let (mut sys, st) = setup::<_, Dm, D>(Minkowski, params, seed, n, [0.0; 3], 1.0);
    let s = sums(&mut sys, &st);
    for k in 0..3 {
        assert!(
            s.momentum[k].abs() <= TOL * s.momentum_scale,
            "D = {D}: sum nu dS_{k}/dt = {:e}, scale {:e}",
            s.momentum[k],
            s.momentum_scale
        );
    }
    assert!(
        s.energy.abs() <= TOL * s.energy_scale,
        "D = {D}: energy {:e} scale {:e}",
        s.energy,
        s.energy_scale
    );
}

fn energy_and_lz<M: Metric, Dm: DissipationModel>(metric: M, seed: u64, n: usize) {
    energy_and_lz_with::<M, Dm>(metric, SphParams::default(), seed, n);
}

fn energy_and_lz_with<M: Metric, Dm: DissipationModel>(
    metric: M,
    params: SphParams,
    seed: u64,
    n: usize,
) {
    let (mut sys, st) = setup::<_, Dm, 3>(metric, params, seed, n, [7.0, 1.0, 0.5], 1.5);
    let s = sums(&mut sys, &st);
    assert!(
        s.energy.abs() <= TOL * s.energy_scale,
        "{}: sum nu de/dt = {:e}, scale {:e}",
        M::NAME,
        s.energy,
        s.energy_scale
    );
    if params.force_gradient == ForceGradient::Matrix {
        return;
    }
    assert!(
        s.lz.abs() <= TOL * s.lz_scale,
        "{}: dL_z/dt = {:e}, scale {:e}",
        M::NAME,
        s.lz,
        s.lz_scale
    );
}

proptest! {
    // 128 random particle sets: about 2 s of the test profile for the three properties.
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn momentum_and_energy_on_minkowski(seed in any::<u64>(), n in 40usize..120) {
        momentum_on_minkowski::<Ideal, 1>(seed, n);
        momentum_on_minkowski::<FullDissipation, 1>(seed, n);
        momentum_on_minkowski::<Ideal, 3>(seed, n);
        momentum_on_minkowski::<FullDissipation, 3>(seed, n);
    }

    #[test]
    fn energy_and_angular_momentum_on_static_axisymmetric_spacetimes(seed in any::<u64>(), n in 60usize..140) {
        energy_and_lz::<_, Ideal>(SchwarzschildIsotropic::new(1.0).unwrap(), seed, n);
        energy_and_lz::<_, FullDissipation>(SchwarzschildIsotropic::new(1.0).unwrap(), seed, n);
        energy_and_lz::<_, Ideal>(KerrSchild::new(1.0, 0.9).unwrap(), seed, n);
        energy_and_lz::<_, FullDissipation>(KerrSchild::new(1.0, 0.9).unwrap(), seed, n);
        energy_and_lz::<_, Ideal>(KerrBoyerLindquist::new(1.0, -0.7).unwrap(), seed, n);
        energy_and_lz::<_, FullDissipation>(KerrBoyerLindquist::new(1.0, -0.7).unwrap(), seed, n);
    }

    /// The reconstructed jumps are symmetric in (a, b) like the raw ones: conservation holds
    /// with reconstruction on, for both limiters and both gradient estimates.
    #[test]
    fn conservation_with_reconstructed_dissipation(
        seed in any::<u64>(), n in 40usize..120, minmod in any::<bool>(), matrix in any::<bool>(),
    ) {
        let p = reconstructed(minmod, matrix);
        momentum_on_minkowski_with::<FullDissipation, 1>(p, seed, n);
        momentum_on_minkowski_with::<FullDissipation, 2>(p, seed, n);
        momentum_on_minkowski_with::<FullDissipation, 3>(p, seed, n);
        energy_and_lz_with::<_, FullDissipation>(KerrSchild::new(1.0, 0.9).unwrap(), p, seed, n + 20);
    }

    /// The matrix-corrected force gradients keep every pair term antisymmetric: momentum on
    /// Minkowski and energy on a static spacetime are conserved to round-off, with and without
    /// dissipation (reconstructed or raw).
    #[test]
    fn conservation_with_matrix_corrected_forces(
        seed in any::<u64>(), n in 40usize..120, recon in any::<bool>(),
    ) {
        let mut p = if recon { reconstructed(false, true) } else { SphParams::default() };
        p.force_gradient = ForceGradient::Matrix;
        momentum_on_minkowski_with::<Ideal, 1>(p, seed, n);
        momentum_on_minkowski_with::<FullDissipation, 2>(p, seed, n);
        momentum_on_minkowski_with::<FullDissipation, 3>(p, seed, n);
        energy_and_lz_with::<_, Ideal>(KerrSchild::new(1.0, 0.9).unwrap(), p, seed, n + 20);
        energy_and_lz_with::<_, FullDissipation>(SchwarzschildIsotropic::new(1.0).unwrap(), p, seed, n + 20);
    }
}
