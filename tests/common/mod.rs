//! Shared set-up for the whole-system tests: random particle clouds with consistent evolved
//! variables on any spacetime.

#![allow(dead_code)]

use grsph::kernel::Kernel;
use grsph::metric::Metric;
use grsph::neighbors::BoxDomain;
use grsph::sph::con2prim::prim2con_w;
use grsph::sph::{DissipationModel, Eos, Sph, SphParams, State};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Primitive state of one particle: Eulerian velocity direction (unit, coordinate), Lorentz
/// factor and specific internal energy.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Prim {
    pub(crate) dir: [f64; 3],
    pub(crate) w: f64,
    pub(crate) u: f64,
}

/// A random cloud of `n` particles in the box [c - half, c + half]^D (other coordinates at c),
/// with baryon numbers in [0.5, 1.5], Lorentz factors in [1, w_max] and u in [0.01, 2].
pub(crate) fn random_cloud<const D: usize>(
    seed: u64,
    n: usize,
    center: [f64; 3],
    half: f64,
    w_max: f64,
) -> (Vec<[f64; 3]>, Vec<f64>, Vec<Prim>) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut pos = Vec::with_capacity(n);
    let mut nu = Vec::with_capacity(n);
    let mut prim = Vec::with_capacity(n);
    for _ in 0..n {
        let mut x = center;
        for k in 0..D {
            x[k] += half * (2.0 * rng.random::<f64>() - 1.0);
        }
        pos.push(x);
        nu.push(0.5 + rng.random::<f64>());
        // Isotropic direction (in 1D the velocity still has transverse components).
        let cz = 2.0 * rng.random::<f64>() - 1.0;
        let ph = std::f64::consts::TAU * rng.random::<f64>();
        let sz = (1.0 - cz * cz).sqrt();
        let w = 1.0 + (w_max - 1.0) * rng.random::<f64>();
        let u = 0.01 + 2.0 * rng.random::<f64>();
        prim.push(Prim {
            dir: [sz * ph.cos(), sz * ph.sin(), cz],
            w,
            u,
        });
    }
    (pos, nu, prim)
}

/// Builds the system and a state whose (S, e) match `prim` at the summed densities N.
pub(crate) fn build<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize>(
    metric: M,
    kernel: K,
    eos: E,
    params: SphParams,
    pos: &[[f64; 3]],
    nu: Vec<f64>,
    prim: &[Prim],
    h_guess: f64,
) -> (Sph<M, K, E, Dm, D>, State) {
    let n = pos.len();
    let mut sys =
        Sph::<M, K, E, Dm, D>::new(metric, kernel, eos, params, BoxDomain::open(), nu, h_guess)
            .expect("valid parameters");
    let mut st = State::zeros(n);
    for a in 0..n {
        for k in 0..3 {
            st.x[k][a] = pos[a][k];
        }
        // Varied viscosity parameters, as a function of nu so that relabelling and rotating the
        // particle set carries them along.
        st.alpha_av[a] = 0.2 + 0.6 * (sys.nu[a] - 0.5);
    }
    sys.density(&st).expect("density converges");
    for a in 0..n {
        let ev = [0.0, pos[a][0], pos[a][1], pos[a][2]];
        let split = metric.split(&ev);
        // Scale the direction to gamma-norm sqrt(1 - 1/W^2).
        let d = prim[a].dir;
        let mut norm2 = 0.0;
        for i in 0..3 {
            for j in 0..3 {
                norm2 += split.gamma_dn[i][j] * d[i] * d[j];
            }
        }
        let vmag = (1.0 - 1.0 / (prim[a].w * prim[a].w)).sqrt() / norm2.sqrt();
        let vel = [d[0] * vmag, d[1] * vmag, d[2] * vmag];
        let n_rest = sys.derived.n_comp[a] / (split.sqrt_gamma * prim[a].w);
        let c = prim2con_w(&eos, &split, vel, prim[a].w, n_rest, prim[a].u);
        for k in 0..3 {
            st.s_dn[k][a] = c.s_dn[k];
        }
        st.e[a] = c.e;
    }
    (sys, st)
}

/// A scratch folder that is removed when the guard goes out of scope, so that test runs do
/// not leave their outputs (megabytes each) in the system's temporary folder.
pub(crate) struct Scratch(std::path::PathBuf);

impl Scratch {
    /// A fresh folder under the system's temporary folder, named by the process, a count of
    /// the folders made so far and `name` (the tests share one process, and names repeat
    /// between files); removed first if an earlier run left it.
    pub(crate) fn new(prefix: &str, name: &str) -> Self {
        static MADE: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let k = MADE.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let d = std::env::temp_dir().join(format!("{prefix}-{}-{k}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        Self(d)
    }
}

impl std::ops::Deref for Scratch {
    type Target = std::path::Path;
    fn deref(&self) -> &std::path::Path {
        &self.0
    }
}

impl AsRef<std::path::Path> for Scratch {
    fn as_ref(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A fresh scratch folder for one test's run, removed when the guard is dropped.
pub(crate) fn tmp(name: &str) -> Scratch {
    Scratch::new("grsph-test", name)
}

/// Run options for a test: into `dir`, at most `max_steps`, no progress bar.
pub(crate) fn opts(
    dir: &std::path::Path,
    text: &str,
    max_steps: Option<u64>,
    overwrite: bool,
) -> grsph::run::RunOptions {
    grsph::run::RunOptions {
        out_dir: dir.to_path_buf(),
        scene_text: text.to_owned(),
        max_steps,
        overwrite,
        ..grsph::run::RunOptions::default()
    }
}

/// Reads a snapshot, panicking with its error.
pub(crate) fn read(path: &std::path::Path) -> grsph::io::Snapshot {
    grsph::io::Snapshot::read(path).unwrap_or_else(|e| panic!("{e}"))
}

/// Parses and validates scene text, panicking with its error.
pub(crate) fn scene(text: &str) -> grsph::io::ValidScene {
    grsph::io::Scene::from_toml(text, "test.toml").unwrap_or_else(|e| panic!("{e}"))
}

/// Runs `text` (scene file name `name`) for zero steps and returns its first snapshot.
pub(crate) fn first_snapshot(text: &str, name: &str) -> grsph::io::Snapshot {
    let dir = tmp(name);
    let scene = grsph::io::Scene::from_toml(text, name).unwrap();
    let summary = grsph::run::run(
        &scene,
        &grsph::run::RunOptions {
            out_dir: dir.to_path_buf(),
            scene_text: text.to_owned(),
            max_steps: Some(0),
            overwrite: true,
            ..grsph::run::RunOptions::default()
        },
    )
    .unwrap();
    grsph::io::Snapshot::read(&summary.snapshots[0]).unwrap()
}

/// 16^3 particles, n = 2 at rest on a unit periodic box, M4 (support 2h, h = 1.2 dx).
pub(crate) const BOX: &str = r#"
name = "box"
dimension = 3
end_time = 0.01
[spacetime]
kind = "minkowski"
[domain]
lo = [0.0, 0.0, 0.0]
hi = [1.0, 1.0, 1.0]
periodic = [true, true, true]
[eos]
kind = "ideal_gas"
gamma = 1.6666666666666667
[particles]
kind = "uniform"
lattice = "cubic"
spacing = 0.0625
state = { n = 2.0, p = 1.0 }
"#;

/// A 2D cylindrical blast on a periodic 1 x 1 box at spacing 0.01 (10^4 particles, M6): a hot
/// disc of radius 0.1 (P = 10) in n = 2, P = 0.01, on the named lattice.
pub(crate) fn blast(lattice: &str) -> String {
    format!(
        r#"name = "blast"
dimension = 2
end_time = 0.1
[spacetime]
kind = "minkowski"
[domain]
lo = [-0.5, -0.5]
hi = [0.5, 0.5]
periodic = [true, true]
[eos]
kind = "ideal_gas"
gamma = 1.6666666666666667
[kernel]
kind = "M6"
[particles]
kind = "blast"
lattice = "{lattice}"
spacing = 0.01
ambient = {{ n = 2.0, p = 0.01 }}
p_blast = 10.0
radius = 0.1
center = [0.0, 0.0, 0.0]
"#
    )
}
