//! Issue 11: dissipation on slope-limited reconstructed jumps (grsph_sph_gr::reconstruct).
//! - the matrix-corrected gradient is exact for linear fields on a random particle cloud;
//! - with it, the viscosity and conductivity of a linear field vanish (the rates equal those
//!   without dissipation), while raw differences (and the kernel gradient on a random cloud)
//!   leave dissipation;
//! - the gradient pass runs only when asked for, and results do not depend on the thread count;
//! - the scene keys are checked.
//!
//! Conservation with reconstruction is in tests/conservation.rs.

use crate::common;

use common::{build, random_cloud};
use grsph::io::Scene;
use grsph::kernel::QuinticSpline;
use grsph::metric::{KerrSchild, Metric, Minkowski};
use grsph::sph::{
    FullDissipation, GradientEstimate, IdealGas, Limiter, Reconstruction, Sph, SphParams, State,
};

type System<M> = Sph<M, QuinticSpline, IdealGas, FullDissipation, 3>;

fn params(reconstruction: Reconstruction) -> SphParams {
    let mut p = SphParams::default();
    p.dissipation.reconstruction = reconstruction;
    p
}

const MATRIX: Reconstruction = Reconstruction::Linear {
    limiter: Limiter::VanLeer,
    gradient: GradientEstimate::Matrix,
};
const KERNEL: Reconstruction = Reconstruction::Linear {
    limiter: Limiter::VanLeer,
    gradient: GradientEstimate::Kernel,
};

/// A random cloud of 400 particles in [-1, 1]^3 with Lorentz factors up to 3.
fn cloud<M: Metric>(metric: M, rec: Reconstruction, centre: [f64; 3]) -> (System<M>, State) {
    let (pos, nu, prim) = random_cloud::<3>(11, 400, centre, 1.0, 3.0);
    build(
        metric,
        QuinticSpline,
        IdealGas { gamma: 5.0 / 3.0 },
        params(rec),
        &pos,
        nu,
        &prim,
        0.3,
    )
}

/// The linear fields S_i = s0_i + A_ij x^j and u = u0 + g.x written over the state and the
/// primitives of an evaluated system (the gradient pass reads S from the state, u from the
/// derived data).
const A: [[f64; 3]; 3] = [[0.7, -0.2, 0.1], [0.3, 1.1, -0.4], [-0.5, 0.2, 0.9]];
const G: [f64; 3] = [0.4, -0.3, 0.25];

/// The Minkowski cloud, evaluated once (densities, primitives), then given the linear fields.
fn linear_system() -> (System<Minkowski>, State) {
    let (mut sys, mut st) = cloud(Minkowski, MATRIX, [0.0; 3]);
    let mut out = State::zeros(st.len());
    sys.rhs(0.0, &st, &mut out).unwrap();
    impose_linear_fields(&mut sys, &mut st);
    (sys, st)
}

fn impose_linear_fields<M: Metric>(sys: &mut System<M>, st: &mut State) {
    for a in 0..st.len() {
        let x = [st.x[0][a], st.x[1][a], st.x[2][a]];
        for i in 0..3 {
            st.s_dn[i][a] = 0.2 * i as f64 + (0..3).map(|j| A[i][j] * x[j]).sum::<f64>();
        }
        sys.derived.u[a] = 3.0 + (0..3).map(|j| G[j] * x[j]).sum::<f64>();
    }
}

#[test]
fn matrix_gradient_is_exact_for_linear_fields() {
    let (mut sys, st) = linear_system();
    sys.gradients(&st);
    assert_eq!(sys.derived.gradient_fallbacks, 0);
    let mut worst = 0.0f64;
    for s in &sys.derived.slopes {
        for i in 0..3 {
            for j in 0..3 {
                worst = worst.max((s.s[i][j] - A[i][j]).abs());
            }
            worst = worst.max((s.u[i] - G[i]).abs());
        }
    }
    // Round-off: sums of ~60 differences of O(1) values, solved with a matrix whose condition
    // number on this cloud (edges included) stays below ~1e2.
    assert!(worst < 1e-11, "worst gradient error {worst:e}");

    // The kernel estimate is not exact on a random cloud (the test can tell the two apart).
    sys.params.dissipation.reconstruction = KERNEL;
    sys.gradients(&st);
    let worst_kernel = sys
        .derived
        .slopes
        .iter()
        .map(|s| (s.s[0][0] - A[0][0]).abs())
        .fold(0.0, f64::max);
    assert!(
        worst_kernel > 1e-2,
        "kernel estimate error {worst_kernel:e}"
    );
}

/// dS/dt and de/dt of the pair loop alone (no gravity: Minkowski).
fn pair_rates<M: Metric>(sys: &mut System<M>, st: &State) -> State {
    let mut out = State::zeros(st.len());
    sys.gradients(st);
    sys.pair_forces(st, &mut out);
    out
}

#[test]
fn dissipation_of_a_linear_field_vanishes_with_the_matrix_gradient() {
    let (mut sys, mut st) = linear_system();
    // Full viscosity everywhere, so that every approaching pair would be damped.
    st.alpha_av.fill(1.0);
    let with = pair_rates(&mut sys, &st);
    // The same pair loop without dissipation.
    let mut ideal = st.clone();
    ideal.alpha_av.fill(0.0);
    let mut p = sys.params;
    sys.params.dissipation.alpha_u = 0.0;
    let without = pair_rates(&mut sys, &ideal);
    sys.params = p;
    let n = st.len();
    let diff = |a: &State, b: &State| {
        let mut d = 0.0f64;
        let mut scale = 0.0f64;
        for k in 0..n {
            for i in 0..3 {
                d = d.max((a.s_dn[i][k] - b.s_dn[i][k]).abs());
                scale = scale.max(b.s_dn[i][k].abs());
            }
            d = d.max((a.e[k] - b.e[k]).abs());
            scale = scale.max(b.e[k].abs());
        }
        d / scale
    };
    let d_matrix = diff(&with, &without);
    // Round-off of the reconstructed jumps (a few ulps of each raw jump) times the sums.
    assert!(
        d_matrix < 1e-11,
        "matrix gradient: relative dissipation {d_matrix:e}"
    );

    // Raw differences dissipate the same linear field at first order.
    p.dissipation.reconstruction = Reconstruction::Off;
    sys.params = p;
    let raw = pair_rates(&mut sys, &st);
    let d_raw = diff(&raw, &without);
    assert!(
        d_raw > 1e-3,
        "raw differences: relative dissipation {d_raw:e}"
    );
}

#[test]
fn gradient_pass_runs_only_when_asked_and_is_thread_independent() {
    let run = |rec: Reconstruction, threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let metric = KerrSchild::new(1.0, 0.9).unwrap();
            let (mut sys, st) = cloud(metric, rec, [6.0, 1.0, 0.5]);
            let before = grsph::sph::passes::counts().gradients;
            let mut out = State::zeros(st.len());
            sys.rhs(0.0, &st, &mut out).unwrap();
            let ran = grsph::sph::passes::counts().gradients - before;
            (out, ran)
        })
    };
    let (off, ran_off) = run(Reconstruction::Off, 1);
    assert_eq!(ran_off, 0, "no gradient pass without reconstruction");
    let (one, ran_one) = run(MATRIX, 1);
    let (two, _) = run(MATRIX, 2);
    assert_eq!(ran_one, 1);
    let bits = |s: &State| {
        (0..3)
            .flat_map(|k| s.s_dn[k].iter().map(|v| v.to_bits()).collect::<Vec<_>>())
            .chain(s.e.iter().map(|v| v.to_bits()))
            .collect::<Vec<u64>>()
    };
    assert_eq!(bits(&one), bits(&two), "1 and 2 threads differ");
    assert_ne!(bits(&one), bits(&off), "reconstruction changed nothing");
}

fn scene_with_effects(lines: &str) -> String {
    let text = grsph::scenes::builtin("marti_mueller_1").unwrap();
    format!("{text}\n[effects]\n{lines}\n")
}

#[test]
#[should_panic(expected = "call Sph::gradients")]
fn the_pair_terms_without_the_gradient_pass_say_what_is_missing() {
    // `rhs` runs every pass; a caller assembling the passes by hand and skipping the gradients
    // gets a message naming the missing call, not an index out of bounds.
    let (mut sys, st) = cloud(Minkowski, KERNEL, [0.0; 3]);
    sys.density(&st).unwrap();
    let mut out = State::zeros(st.len());
    sys.primitives(0.0, &st, &mut out).unwrap();
    sys.pair_forces(&st, &mut out);
}

#[test]
fn scene_keys_are_checked() {
    let ok = Scene::from_toml(
        &scene_with_effects("reconstruction = \"van_leer\"\ngradient = \"matrix\""),
        "mm1",
    )
    .unwrap();
    assert!(grsph::run::resolve_passes(&ok).reconstruction);
    let off = Scene::from_toml(&scene_with_effects("viscosity = true"), "mm1").unwrap();
    assert!(!grsph::run::resolve_passes(&off).reconstruction);

    let err = |lines: &str| {
        Scene::from_toml(&scene_with_effects(lines), "mm1")
            .unwrap_err()
            .to_string()
    };
    let e = err("reconstruction = \"minmod\"\nviscosity = false\nconductivity = false");
    assert!(
        e.contains("effects.reconstruction") && e.contains("minmod"),
        "{e}"
    );
    let e = err("gradient = \"matrix\"");
    assert!(
        e.contains("effects.gradient") && e.contains("matrix"),
        "{e}"
    );
    let e = err("reconstruction = \"superbee\"");
    assert!(e.contains("superbee"), "{e}");
}
