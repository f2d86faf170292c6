//! The matrix-corrected force gradients (`effects.force_gradient = "matrix"`, issue 13): the
//! corrected gradient is linearly exact on a disordered particle set, one thread and two give
//! the same bits, and the scene key runs only where it means something. (Conservation is in
//! `conservation.rs`.)

use crate::common;

use common::{build, random_cloud};
use grsph::kernel::{Kernel, QuinticSpline as M6};
use grsph::metric::Minkowski;
use grsph::sph::{ForceGradient, Ideal, IdealGas, Sph, SphParams, State};

fn params(matrix: bool) -> SphParams {
    SphParams {
        eta: 1.0,
        force_gradient: if matrix {
            ForceGradient::Matrix
        } else {
            ForceGradient::Kernel
        },
        ..SphParams::default()
    }
}

type Cloud = (Sph<Minkowski, M6, IdealGas, Ideal, 3>, State);

/// A random cloud of 2000 particles in [-1, 1]^3, at rest with one u (so one pressure up to
/// the density's scatter), with one baryon number.
fn cloud(seed: u64, matrix: bool) -> Cloud {
    let (pos, _, mut prim) = random_cloud::<3>(seed, 2000, [0.0; 3], 1.0, 1.0);
    for p in &mut prim {
        p.w = 1.0;
        p.u = 1.0;
    }
    let nu = vec![1.0; pos.len()];
    build::<_, _, _, Ideal, 3>(
        Minkowski,
        M6,
        IdealGas { gamma: 5.0 / 3.0 },
        params(matrix),
        &pos,
        nu,
        &prim,
        0.1,
    )
}

/// sum_b V_b (x_b - x_a)^i G_a^j = delta^ij for every particle with a regular matrix, where
/// G_a = C_a grad_a W_ab(h_a) / Omega_a is the corrected gradient (the definition of linear
/// exactness: sum_b V_b (f_b - f_a) G_a is grad f for a linear f).
#[test]
fn the_corrected_gradient_is_exact_for_linear_fields() {
    let (mut sys, st) = cloud(7, true);
    let mut out = State::zeros(st.len());
    sys.rhs(0.0, &st, &mut out).unwrap();
    let d = &sys.derived;
    assert_eq!(d.force_matrix.len(), st.len());
    let mut checked = 0;
    for a in 0..st.len() {
        let c = d.force_matrix[a];
        if c == grsph::sph::corrected::IDENTITY {
            continue;
        }
        let mut s = [[0.0; 3]; 3];
        let reach = M6::SUPPORT * d.h[a];
        for b in sys.neighbors.neighbors(a) {
            let b = b as usize;
            let sep: [f64; 3] = core::array::from_fn(|k| st.x[k][a] - st.x[k][b]);
            let r = sep.iter().map(|x| x * x).sum::<f64>().sqrt();
            if r == 0.0 || r >= reach {
                continue;
            }
            let f = sys.kernel.dw_dr_inv::<3>(r, d.inv_h[a]) / r;
            let grad: [f64; 3] = core::array::from_fn(|k| f * sep[k] / d.omega[a]);
            let g = grsph::sph::corrected::apply(&c, &grad);
            let v = sys.nu[b] / d.n_comp[b];
            for i in 0..3 {
                for j in 0..3 {
                    s[i][j] -= v * sep[i] * g[j];
                }
            }
        }
        for i in 0..3 {
            for j in 0..3 {
                let want = if i == j { 1.0 } else { 0.0 };
                // A 3 x 3 inverse and a sum over ~110 neighbours: round-off times the matrix's
                // condition number (at most 1e4 by the fallback rule) stays below 1e-10.
                assert!(
                    (s[i][j] - want).abs() < 1e-10,
                    "particle {a}: sum V (x_b - x_a)^{i} G^{j} = {} (want {want})",
                    s[i][j]
                );
            }
        }
        checked += 1;
    }
    // The cloud's interior: the particles within a support of the surface may fall back.
    assert!(checked > st.len() / 2, "only {checked} particles checked");
}

/// A Michel scene with the matrix-corrected forces runs, reports the pass, and gives the same
/// bits on one thread and on two.
#[test]
fn a_scene_with_matrix_forces_is_thread_independent() {
    let text = r#"name = "michel_matrix"
dimension = 3
end_time = 2.0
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
outer_radius = 10.0
count = 1500
[effects]
viscosity = false
conductivity = false
switch = false
force_gradient = "matrix"
[output]
every = 2.0
"#;
    let scene = common::scene(text);
    assert!(grsph::run::resolve_passes(&scene).matrix_forces);
    let run_on = |threads: usize| {
        let dir = common::tmp(&format!("matrix-forces-{threads}"));
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let summary = pool
            .install(|| grsph::run::run(&scene, &common::opts(&dir, text, None, true)))
            .unwrap();
        assert!(summary.passes.matrix_forces, "{}", summary.passes);
        let last = common::read(summary.snapshots.last().unwrap());
        (last, dir)
    };
    let ((one, _d1), (two, _d2)) = (run_on(1), run_on(2));
    assert!(one.time > 1.99);
    for a in 0..one.len() {
        for k in 0..3 {
            assert_eq!(one.x[a][k].to_bits(), two.x[a][k].to_bits(), "x of {a}");
            assert_eq!(one.s[a][k].to_bits(), two.s[a][k].to_bits(), "S of {a}");
        }
        assert_eq!(one.e[a].to_bits(), two.e[a].to_bits(), "e of {a}");
    }
}

/// The key is refused where it has no effect (dust has no pair forces), naming it and its
/// value, and an unknown value is refused by the parser.
#[test]
fn the_force_gradient_key_is_refused_for_dust_and_for_unknown_values() {
    let dust = r#"name = "d"
dimension = 3
end_time = 1.0
[spacetime]
kind = "schwarzschild_isotropic"
mass = 1.0
[eos]
kind = "dust"
[particles]
kind = "geodesics"
orbits = [{ radius = 10.0, sense = "prograde", omega_factor = 1.0 }]
[effects]
force_gradient = "matrix"
"#;
    let err = grsph::io::Scene::from_toml(dust, "d")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("effects.force_gradient") && err.contains("matrix"),
        "{err}"
    );
    let bad = dust.replace("\"matrix\"", "\"exact\"");
    let err = grsph::io::Scene::from_toml(&bad, "d")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("force_gradient") || err.contains("exact"),
        "{err}"
    );
}
