//! Michel accretion's open boundaries (issue 5; shells spaced by continuity since issue 13):
//! accreted particles are removed, the outermost shells are held on the exact solution, new
//! shells get fresh ids, and bad Michel scenes are rejected naming the key.

use grsph::exact::michel::Michel;
use grsph::io::{Scene, Snapshot};
use grsph::run::{RunOptions, run};

fn scene(spin: &str, radii: &str, count: usize, t_end: f64) -> String {
    format!(
        r#"name = "michel"
dimension = 3
end_time = {t_end}
[spacetime]
kind = "kerr_schild"
mass = 1.0
spin = {spin}
[eos]
kind = "ideal_gas"
gamma = 1.6666666666666667
[particles]
kind = "michel"
sonic_radius = 8.0
sonic_density = 1.0
{radii}
count = {count}
[effects]
viscosity = false
conductivity = false
switch = false
[output]
every = {t_end}
"#
    )
}

/// The guard figures below were measured at this spacing ratio (fixed here, not the default,
/// so that a change of the default does not move them).
const RADII: &str = "accretion_radius = 2.1\nouter_radius = 16.0\nspacing_ratio = 0.15";

#[test]
fn bad_michel_scenes_are_rejected_naming_the_key() {
    let err = |spin: &str, radii: &str| {
        Scene::from_toml(&scene(spin, radii, 1000, 1.0), "m.toml")
            .unwrap_err()
            .to_string()
    };
    // A spinning hole is accepted (the shells then carry the Schwarzschild solution at the
    // outer radius; issue 13's third case); a flat spacetime is not.
    assert!(Scene::from_toml(&scene("0.5", RADII, 1000, 1.0), "m.toml").is_ok());
    let flat = scene("0.0", RADII, 1000, 1.0).replace(
        "kind = \"kerr_schild\"\nmass = 1.0\nspin = 0.0",
        "kind = \"minkowski\"",
    );
    let e = Scene::from_toml(&flat, "m.toml").unwrap_err().to_string();
    assert!(
        e.contains("spacetime.kind") && e.contains("minkowski"),
        "{e}"
    );
    // Inside the horizon is allowed (Kerr-Schild is regular there), near the singularity not.
    let e = err("0.0", "accretion_radius = 0.9\nouter_radius = 16.0");
    assert!(
        e.contains("particles.accretion_radius") && e.contains("0.9"),
        "{e}"
    );
    let e = err("0.0", "accretion_radius = 2.1\nouter_radius = 2.0");
    assert!(
        e.contains("particles.outer_radius") && e.contains('2'),
        "{e}"
    );
    // An inner layer held on the Schwarzschild state must lie outside a spinning hole's
    // ergoregion (|x| up to sqrt(4 + a^2) = 2.06 M at a = 0.5); without spin, or without a
    // layer, or with the layer outside it, the scene is accepted.
    let layer = "accretion_radius = 2.05\ninner_boundary_radius = 3.0\nouter_radius = 16.0";
    let e = err("0.5", layer);
    assert!(
        e.contains("particles.accretion_radius") && e.contains("2.05") && e.contains("ergoregion"),
        "{e}"
    );
    assert!(Scene::from_toml(&scene("0.0", layer, 1000, 1.0), "m.toml").is_ok());
    let no_layer = "accretion_radius = 2.05\nouter_radius = 16.0";
    assert!(Scene::from_toml(&scene("0.5", no_layer, 1000, 1.0), "m.toml").is_ok());
    let outside = "accretion_radius = 2.1\ninner_boundary_radius = 3.0\nouter_radius = 16.0";
    assert!(Scene::from_toml(&scene("0.5", outside, 1000, 1.0), "m.toml").is_ok());
}

#[test]
fn michel_boundaries_remove_hold_and_inject() {
    let text = scene("0.0", RADII, 3000, 20.0);
    let s = Scene::from_toml(&text, "michel").unwrap();
    let dir = std::env::temp_dir().join(format!("grsph-test-{}-michel", std::process::id()));
    let summary = run(
        &s,
        &RunOptions {
            out_dir: dir,
            scene_text: text.clone(),
            overwrite: true,
            ..RunOptions::default()
        },
    )
    .unwrap();
    let first = Snapshot::read(&summary.snapshots[0]).unwrap();
    let last = Snapshot::read(summary.snapshots.last().unwrap()).unwrap();
    let r = |s: &Snapshot, a: usize| s.x[a].iter().map(|c| c * c).sum::<f64>().sqrt();
    // Accretion: nothing is left inside 2.1 M after a boundary pass, and particles did go.
    assert!((0..last.len()).all(|a| r(&last, a) >= 2.1));
    let first_ids: std::collections::HashSet<u64> = first.id.iter().copied().collect();
    let lost = first.id.iter().filter(|id| !last.id.contains(id)).count();
    assert!(lost > 0, "no particle was accreted in 20 M");
    // Injection: new particles carry ids never used before, all distinct.
    let new: Vec<u64> = last
        .id
        .iter()
        .copied()
        .filter(|id| !first_ids.contains(id))
        .collect();
    assert!(!new.is_empty(), "no shell was injected in 20 M");
    let mut all = last.id.clone();
    all.sort_unstable();
    all.dedup();
    assert_eq!(all.len(), last.len(), "ids are unique");
    // The held shells: S and e are set from the exact solution, and for an ideal gas they fix
    // u and the velocity whatever N is, so u^r there is exact to con2prim's tolerance. The
    // snapshot marks them (`held`), and they are the outermost particles.
    let sol = Michel::new(1.0, 5.0 / 3.0, 8.0, 1.0).unwrap();
    assert_eq!(
        last.held.len(),
        last.len(),
        "the snapshot marks the held shells"
    );
    let inner_held = (0..last.len())
        .filter(|&a| last.held[a])
        .map(|a| r(&last, a))
        .fold(f64::INFINITY, f64::min);
    let outer_free = (0..last.len())
        .filter(|&a| !last.held[a])
        .map(|a| r(&last, a))
        .fold(0.0, f64::max);
    assert!(
        outer_free < inner_held,
        "free particle at {outer_free} outside the held {inner_held}"
    );
    let mut held = 0;
    for a in 0..last.len() {
        let ra = r(&last, a);
        if last.held[a] {
            held += 1;
            let ur = last.theta[a] * (0..3).map(|k| last.v[a][k] * last.x[a][k]).sum::<f64>() / ra;
            let ex = sol.at(ra).u_r;
            assert!((ur / ex - 1.0).abs() < 1e-9, "r = {ra}: u^r {ur} vs {ex}");
        }
    }
    assert!(held > 0);
    // The free flow between the inner boundary and the held zone, against the exact solution:
    // volume-weighted relative L1 of n and u^r over 3 M <= r <= 11 M at t = 20 M.
    let (mut dn, mut sn, mut du, mut su) = (0.0, 0.0, 0.0, 0.0);
    for a in 0..last.len() {
        let ra = r(&last, a);
        if (3.0..=11.0).contains(&ra) && !last.held[a] {
            let vol = last.nu[a] / last.n_comp[a];
            let ex = sol.at(ra);
            let ur = last.theta[a] * (0..3).map(|k| last.v[a][k] * last.x[a][k]).sum::<f64>() / ra;
            dn += vol * (last.n[a] - ex.n).abs();
            sn += vol * ex.n;
            du += vol * (ur - ex.u_r).abs();
            su += vol * ex.u_r.abs();
        }
    }
    let (l1n, l1u) = (dn / sn, du / su);
    eprintln!("Michel free flow at t = 20 M, 3-11 M: relative L1 n {l1n:.4}, u^r {l1u:.4}");
    // Today's figures (3000 particles, M4, spacing ratio 0.15, held shells left out;
    // 0.161 and 0.062 before
    // the shells were spaced by continuity): a guard 10% above them.
    assert!(l1n <= 1.1 * L1_N_TODAY, "relative L1(n) {l1n:.4}");
    assert!(l1u <= 1.1 * L1_U_TODAY, "relative L1(u^r) {l1u:.4}");
}

/// The free-flow errors of `michel_boundaries_remove_hold_and_inject` today.
const L1_N_TODAY: f64 = 0.0148;
const L1_U_TODAY: f64 = 0.0095;
