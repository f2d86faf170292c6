//! Stars (issue 16): `particles.kind = "star"` relaxed and held in isolation, the parabolic
//! orbit's start, and the debris diagnostics of a star on an orbit.

use crate::common;

use grsph::io::{Scene, Snapshot};
use grsph::metric::{KerrSchild, Metric};
use grsph::run::{RunOptions, run};
use grsph::star::{Placement, StarSpec, profile_match};

pub(crate) fn star_text(
    count: usize,
    relax: f64,
    end: f64,
    every: f64,
    spacetime: &str,
    orbit: &str,
) -> String {
    format!(
        r#"name = "star16"
dimension = 3
end_time = {end}
[spacetime]
{spacetime}
[eos]
kind = "ideal_gas"
gamma = 1.6666666666666667
[kernel]
kind = "M6"
[particles]
kind = "star"
mass = 1.0
radius = 1.0
index = 1.5
count = {count}
mass_unit = 1e6
relax = {relax}
{orbit}
[effects]
self_gravity = true
conductivity = false
[integrator]
kind = "leapfrog"
max_dt = 50.0
[output]
every = {every}
"#
    )
}

/// The star and the start of its orbit in a star scene's text (a hole of mass 1, spin 0.9).
pub(crate) fn placement(text: &str) -> (StarSpec, Placement) {
    let scene = Scene::from_toml(text, "star16.toml").unwrap();
    let spec = StarSpec::of(&scene).unwrap().unwrap();
    let grsph::io::scene::ParticlesSpec::Star { orbit: Some(o), .. } = &scene.particles else {
        unreachable!("a star on an orbit")
    };
    let place = Placement::new(&spec, o, 1.0, 0.9).unwrap();
    (spec, place)
}

pub(crate) fn opts(dir: &std::path::Path, text: &str) -> RunOptions {
    RunOptions {
        out_dir: dir.to_path_buf(),
        scene_text: text.to_owned(),
        overwrite: true,
        ..RunOptions::default()
    }
}

pub(crate) fn csv(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn an_isolated_star_holds_its_profile_and_its_energy() {
    // 3,000 particles relaxed for 5 dynamical times (323.4 each), then 2 evolved.
    let t_dyn = 323.39;
    let text = star_text(3000, 5.0, 2.0 * t_dyn, t_dyn, "kind = \"minkowski\"", "");
    let scene = Scene::from_toml(&text, "star16.toml").unwrap();
    let spec = StarSpec::of(&scene).unwrap().unwrap();
    assert!((spec.star.dynamical_time() / t_dyn - 1.0).abs() < 1e-4);
    let dir = common::tmp("star16-isolated");
    let s = run(&scene, &opts(&dir, &text)).unwrap();
    let read = |k: usize| Snapshot::read(&s.snapshots[k]).unwrap();
    let m = |snap: &Snapshot| profile_match(&spec.star, &snap.x, &snap.nu, &snap.n);
    let (first, last) = (m(&read(0)), m(&read(s.snapshots.len() - 1)));
    // The relaxed star against Lane-Emden at this resolution (h about 0.05 R at the centre):
    // the kernel smooths the central peak by a few per cent (0.97 measured at 5,000
    // particles, 0.988 at 20,000) and the surface layer, a few smoothing lengths of
    // particles, puffs the 90%-mass radius (1.04 at 5,000, 1.003 at 20,000).
    assert!(
        first.central > 0.93 && first.central < 1.01,
        "central density {:.4} of Lane-Emden's",
        first.central
    );
    assert!(
        first.r90 > 0.98 && first.r90 < 1.08,
        "r_90 {:.4} of Lane-Emden's",
        first.r90
    );
    // In equilibrium: over two dynamical times the central density and the half-mass radius
    // move by far less than a star out of balance would in one (tens of per cent; the
    // 20,000-particle validation run holds both within 0.3% over ten). The surface layer,
    // about three smoothing lengths of particles at this resolution, is not in this check:
    // it creeps outward (r_90 by 1.9% over ten dynamical times at 5,000 particles, by 0.35%
    // at 20,000), a resolution effect the validation measures.
    let r50 = |snap: &Snapshot| {
        let total: f64 = snap.nu.iter().sum();
        let mut com = [0.0; 3];
        for (p, w) in snap.x.iter().zip(&snap.nu) {
            for k in 0..3 {
                com[k] += w * p[k] / total;
            }
        }
        let mut r: Vec<(f64, f64)> = snap
            .x
            .iter()
            .zip(&snap.nu)
            .map(|(p, w)| {
                let d2: f64 = (0..3).map(|k| (p[k] - com[k]).powi(2)).sum();
                (d2.sqrt(), *w)
            })
            .collect();
        r.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut acc = 0.0;
        r.iter()
            .find(|(_, w)| {
                acc += w;
                acc >= 0.5 * total
            })
            .map_or(f64::NAN, |p| p.0)
    };
    let dc = last.central / first.central - 1.0;
    let dr = r50(&read(s.snapshots.len() - 1)) / r50(&read(0)) - 1.0;
    let d90 = last.r90 / first.r90 - 1.0;
    assert!(dc.abs() < 0.02, "central density moved by {dc:.4}");
    assert!(dr.abs() < 0.02, "r_50 moved by {dr:.4} (r_90 by {d90:.4})");
    // Energy: the canonical energy plus the gravitational self-energy is conserved up to
    // the leapfrog's second-order error and the tree's non-antisymmetric forces (theta 0.5,
    // force errors about 1e-3): measured 4e-5 of the binding energy over ten dynamical
    // times at 5,000 particles.
    let (h, rows) = csv(&dir.join("diagnostics.csv"));
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    let (e, g, b) = (col("energy"), col("gravitational_energy"), col("baryons"));
    let total = |r: &Vec<f64>| (r[e] - r[b]) + r[g];
    let (r0, r1) = (&rows[0], &rows[rows.len() - 1]);
    assert!(r0[g] < 0.0, "no gravitational energy recorded");
    let drift = (total(r1) - total(r0)) / r0[g].abs();
    assert!(drift.abs() < 1e-3, "energy drift {drift:.3e} of |E_grav|");
    // Momentum: the tree's forces are not pairwise antisymmetric; the centre of mass's
    // velocity stays far below the star's internal speeds (sqrt(GM/R) = 1.5e-3).
    let p = (0..3)
        .map(|k| r1[col(&format!("momentum_{}", ["x", "y", "z"][k]))].powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(p / r1[b] < 1e-6, "centre-of-mass speed {:.2e}", p / r1[b]);
}

#[test]
fn a_parabolic_orbit_starts_normalised_with_unit_energy() {
    for (spin, orbit) in [
        (0.0, "orbit = { beta = 1.0 }"),
        (
            0.9,
            "orbit = { beta = 3.0, start = 2.0, sense = \"retrograde\" }",
        ),
    ] {
        let text = star_text(
            100,
            0.0,
            1.0,
            1.0,
            &format!("kind = \"kerr_schild\"\nmass = 1.0\nspin = {spin}"),
            orbit,
        );
        let scene = Scene::from_toml(&text, "orbit16.toml").unwrap();
        let spec = StarSpec::of(&scene).unwrap().unwrap();
        let o = spec.orbit.unwrap();
        let p = Placement::new(&spec, &o, 1.0, spin).unwrap();
        // r_t = R (M / M_*)^(1/3) = 0.4711 x 100.
        assert!((p.tidal_radius / (spec.star.radius() * 100.0) - 1.0).abs() < 1e-12);
        assert!((p.pericentre - p.tidal_radius / o.beta).abs() < 1e-12);
        // g^{mu nu} u_mu u_nu = -1 with u_t = -1: round-off.
        let m = KerrSchild::new(1.0, spin).unwrap();
        let s = m.split(&[0.0, p.x[0], p.x[1], p.x[2]]);
        let a2 = s.alpha * s.alpha;
        let mut norm = -1.0 / a2;
        for i in 0..3 {
            // g^ti u_t u_i twice, u_t = -1.
            norm -= 2.0 * s.beta_up[i] / a2 * p.u_dn[i];
            for j in 0..3 {
                norm +=
                    (s.gamma_up[i][j] - s.beta_up[i] * s.beta_up[j] / a2) * p.u_dn[i] * p.u_dn[j];
            }
        }
        assert!((norm + 1.0).abs() < 1e-13, "spin {spin}: norm {norm}");
        // The sense: u_phi = x u_y - y u_x has the orbit's sign.
        let sign = if orbit.contains("retrograde") {
            -1.0
        } else {
            1.0
        };
        assert!(sign * (p.x[0] * p.u_dn[1] - p.x[1] * p.u_dn[0]) > 0.0);
        assert!(p.time_to_pericentre > 0.0);
    }
}

#[test]
fn the_time_to_pericentre_has_its_newtonian_limit() {
    // Far from the hole (r_p = 1e4 M) Barker's equation for a parabola, t = sqrt(2 r_p^3 / M)
    // (D + D^3 / 3) with D = sqrt(r0 / r_p - 1), holds to O(M / r_p) = 1e-4.
    let (rp, r0) = (1e4f64, 3e4f64);
    let l = (2.0 * rp * rp / (rp - 2.0)).sqrt();
    let t = grsph::star::time_to_pericentre(1.0, 0.0, l, r0, rp);
    let d = (r0 / rp - 1.0f64).sqrt();
    let newton = (2.0 * rp.powi(3)).sqrt() * (d + d.powi(3) / 3.0);
    assert!((t / newton - 1.0).abs() < 1e-3, "{t} against {newton}");
}

#[test]
fn a_star_too_deep_or_started_inside_its_pericentre_is_refused() {
    let ks = "kind = \"kerr_schild\"\nmass = 1.0\nspin = 0.0";
    // beta = 20: r_p = 2.4 M, inside the marginally bound orbit at 4 M.
    let text = star_text(100, 0.0, 1.0, 1.0, ks, "orbit = { beta = 20.0 }");
    let scene = Scene::from_toml(&text, "deep.toml").unwrap();
    let dir = common::tmp("star16-deep");
    let e = run(&scene, &opts(&dir, &text)).unwrap_err().to_string();
    assert!(
        e.contains("beta = 20") && e.contains("marginally bound"),
        "{e}"
    );
    // beta = 0.3: r_p = 3.3 r_t, outside the default start at 3 r_t.
    let text = star_text(100, 0.0, 1.0, 1.0, ks, "orbit = { beta = 0.3 }");
    let scene = Scene::from_toml(&text, "wide.toml").unwrap();
    let e = run(&scene, &opts(&dir, &text)).unwrap_err().to_string();
    assert!(
        e.contains("orbit.start = 3") && e.contains("pericentre"),
        "{e}"
    );
    // A star needs its own gravity and an ideal gas; an orbit needs a black hole.
    let flat = star_text(
        100,
        0.0,
        1.0,
        1.0,
        "kind = \"minkowski\"",
        "orbit = { beta = 1.0 }",
    )
    .replace("self_gravity = true", "self_gravity = false");
    let err = Scene::from_toml(&flat, "flat.toml")
        .unwrap_err()
        .to_string();
    for needle in [
        "effects.self_gravity = false",
        "particles.orbit",
        "kerr_schild",
    ] {
        assert!(err.contains(needle), "{needle}: {err}");
    }
}

#[test]
fn a_star_on_an_orbit_writes_its_debris_energies() {
    // A short stretch of the incoming orbit: the energies spread about the parabolic centre
    // of mass's 0 by the potential across the star, M R / r0^2 = Delta E / 9 at 3 r_t.
    let ks = "kind = \"kerr_schild\"\nmass = 1.0\nspin = 0.9";
    let text = star_text(500, 0.5, 20.0, 20.0, ks, "orbit = { beta = 1.0 }");
    let scene = Scene::from_toml(&text, "tde16.toml").unwrap();
    let dir = common::tmp("star16-tde");
    run(&scene, &opts(&dir, &text)).unwrap();
    let (h, rows) = csv(&dir.join("debris.csv"));
    assert_eq!(h[0], "energy");
    let width = rows[1][0] - rows[0][0];
    let mass: f64 = rows.iter().map(|r| r[2] * width).sum();
    // Every particle within the binned +-3 Delta E: the star's mass, to the ten significant
    // digits the file keeps (60 bins).
    assert!((mass / 1e-6 - 1.0).abs() < 1e-8, "binned mass {mass:e}");
    let mean: f64 = rows.iter().map(|r| r[1] * r[2] * width).sum::<f64>() / mass;
    // The centre of mass is parabolic: the mean energy is within the star's spread at the
    // start (1/9 Delta E; the bins are 0.1 Delta E wide).
    assert!(mean.abs() < 0.15, "mean energy {mean} Delta E");
    assert!(dir.join("fallback.csv").exists() && dir.join("fallback.png").exists());
    // The spread: with one velocity for all, epsilon - epsilon_cm = (M / r0^2) dx_r across
    // the star, so sqrt(3) sigma_E = sqrt(3) sigma(x_r) M / r0^2 = 0.554 R M / r0^2 for the
    // n = 1.5 Lane-Emden mass distribution (its rms radius is 0.554 R) = 0.0616 Delta E at
    // r0 = 3 r_t. Within 10%: the 500-particle star, relaxed for half a dynamical time, holds
    // its mass a few per cent off Lane-Emden's, and the tide's curvature across the star adds
    // O(R / r0) = 0.3%.
    let snap = Snapshot::read(&dir.join("snapshot_00001.h5")).unwrap();
    let ks = KerrSchild::new(1.0, 0.9).unwrap();
    let (mut m0, mut m1, mut m2) = (0.0, 0.0, 0.0);
    for a in 0..snap.len() {
        let e = grsph::tde::specific_energy(&ks, snap.time, &snap.x[a], &snap.v[a]);
        m0 += snap.nu[a];
        m1 += snap.nu[a] * e;
        m2 += snap.nu[a] * e * e;
    }
    let sigma = (m2 / m0 - (m1 / m0).powi(2)).sqrt();
    let spec = StarSpec::of(&scene).unwrap().unwrap();
    let rt = spec.star.radius() * (1.0 / spec.star.mass()).cbrt();
    let delta_e = grsph::tde::frozen_in_spread(1.0, spec.star.radius(), rt);
    let spread = 3f64.sqrt() * sigma / delta_e;
    assert!(
        (spread / 0.0616 - 1.0).abs() < 0.1,
        "sqrt(3) sigma_E = {spread:.4} Delta E"
    );
}

#[test]
fn the_relative_courant_speed_ignores_bulk_motion() {
    use crate::common::{Prim, build};
    use grsph::integrate::TimestepControl;
    use grsph::kernel::CubicSpline;
    use grsph::metric::Minkowski;
    use grsph::sph::{Ideal, IdealGas, SphParams, State};
    // A block of 10^3 particles with one u (so one sound speed, c_s = 0.033), at rest and
    // moving together at W = 2 (v = 0.866) along x.
    let mut pos = Vec::new();
    for i in 0..10 {
        for j in 0..10 {
            for k in 0..10 {
                pos.push([0.1 * f64::from(i), 0.1 * f64::from(j), 0.1 * f64::from(k)]);
            }
        }
    }
    let n = pos.len();
    let control = TimestepControl::Adaptive {
        courant: 0.3,
        accel: 0.0,
        max: 1e9,
    };
    for (moving, w) in [(false, 1.0), (true, 2.0)] {
        let prim = vec![
            Prim {
                dir: [1.0, 0.0, 0.0],
                w,
                u: 1e-3,
            };
            n
        ];
        let (mut sys, st) = build::<_, _, _, Ideal, 3>(
            Minkowski,
            CubicSpline,
            IdealGas { gamma: 5.0 / 3.0 },
            SphParams::default(),
            &pos,
            vec![1e-3; n],
            &prim,
            0.12,
        );
        let mut rates = State::zeros(n);
        sys.rhs(0.0, &st, &mut rates).unwrap();
        let coordinate = sys.timestep(&rates, &control);
        sys.set_relative_courant(true);
        let relative = sys.timestep(&rates, &control);
        if !moving {
            // At rest lambda_+- = +-c_s either way and no particle moves against another: the
            // same step, up to the neighbours' sound speeds, which differ from a's by
            // con2prim's round-off (the relative speed takes the largest over them).
            assert!(relative <= coordinate && relative >= coordinate * (1.0 - 1e-13));
        } else {
            // In bulk motion the coordinate speed (v + c) / (1 + v c) = 0.88 sets the
            // coordinate step, the transverse c_s sqrt(1 - v^2) = 0.017 the relative one:
            // a ratio of about 50.
            let ratio = relative / coordinate;
            assert!(ratio > 30.0 && ratio < 80.0, "ratio {ratio}");
        }
    }
}

#[test]
fn a_star_that_is_not_disrupted_follows_its_geodesic() {
    // beta = 0.3 (r_p = 157 M, a = 0.9 prograde), 500 particles relaxed for one dynamical
    // time, started at 5 r_t and run to 200 M after pericentre: the centre of mass against a
    // test particle started at the same event with the same u_i, integrated by the dust
    // solver. An extended body's centre leaves the geodesic through the tidal coupling of its
    // quadrupole, a relative acceleration ~ (R / r)^2 of gravity's, so by a few dynamical
    // times of pericentre passage by about R^2 / r_p = 1.4e-3 M; the tree's force error adds a
    // momentum error of about 1e-3 of the self-gravity, whose sum is zero only up to it. Held
    // to R^2 / r_p (measured: 5.7e-5 M). The star stays bound: nearly all its mass within 2 R
    // of the centre.
    follows_its_geodesic("orbit = { beta = 0.3, start = 5.0 }", "b03");
}

#[test]
fn a_star_on_an_inclined_eccentric_orbit_follows_its_geodesic() {
    // As above on an orbit 60 degrees out of the equatorial plane with e = 0.95 (apocentre
    // 39 r_p), started on the geodesic integrated back from pericentre (E = -u_t < 1,
    // Carter's Q > 0): the same bounds hold.
    follows_its_geodesic(
        "orbit = { beta = 0.3, start = 5.0, inclination = 60.0, eccentricity = 0.95 }",
        "b03i",
    );
}

fn follows_its_geodesic(orbit: &str, name: &str) {
    let ks = "kind = \"kerr_schild\"\nmass = 1.0\nspin = 0.9";
    let (spec, place) = placement(&star_text(500, 1.0, 1.0, 1.0, ks, orbit));
    let end = place.time_to_pericentre + 200.0;
    let text = star_text(500, 1.0, end, end, ks, orbit);
    let scene = Scene::from_toml(&text, &format!("{name}.toml")).unwrap();
    let dir = common::tmp(&format!("star16-{name}"));
    run(&scene, &opts(&dir, &text)).unwrap();
    let star = Snapshot::read(&dir.join("snapshot_00001.h5")).unwrap();
    let m: f64 = star.nu.iter().sum();
    let cm: [f64; 3] = core::array::from_fn(|k| {
        (0..star.len())
            .map(|a| star.nu[a] * star.x[a][k])
            .sum::<f64>()
            / m
    });
    let dust = format!(
        r#"name = "b03dust"
dimension = 3
end_time = {end}
[spacetime]
{ks}
[eos]
kind = "dust"
[particles]
kind = "geodesics"
list = [{{ x = {:?}, u = {:?} }}]
[integrator]
kind = "ssp_rk3"
max_dt = 0.5
[output]
every = {end}
"#,
        place.x, place.u_dn
    );
    let dscene = Scene::from_toml(&dust, "b03dust.toml").unwrap();
    let ddir = common::tmp(&format!("star16-{name}-dust"));
    run(&dscene, &opts(&ddir, &dust)).unwrap();
    let geo = Snapshot::read(&ddir.join("snapshot_00001.h5")).unwrap();
    assert!((geo.time - star.time).abs() < 1e-9 * end);
    let off: f64 = (0..3)
        .map(|k| (cm[k] - geo.x[0][k]).powi(2))
        .sum::<f64>()
        .sqrt();
    let r = spec.star.radius();
    eprintln!(
        "{name}: centre of mass {cm:?}, geodesic {:?}: {off:.3e} M = {:.2e} R apart at t = {}",
        geo.x[0],
        off / r,
        star.time
    );
    assert!(
        off < r * r / place.pericentre,
        "centre of mass {off:.3e} M off the geodesic"
    );
    let inside: f64 = (0..star.len())
        .filter(|&a| {
            (0..3).map(|k| (star.x[a][k] - cm[k]).powi(2)).sum::<f64>() < (2.0 * r).powi(2)
        })
        .map(|a| star.nu[a])
        .sum();
    assert!(
        inside > 0.99 * m,
        "{:.4} of the mass within 2 R",
        inside / m
    );
}

#[test]
fn an_accretion_radius_removes_and_records_what_crosses_it() {
    // The accretion radius through the star's centre at the start (Boyer-Lindquist r of the
    // centre of mass): the inner half of the star is removed after the first step, its baryon
    // number recorded, and no particle inside the radius is left. The star falls in at
    // 0.08 c, so by t = 1 another sixth of its radius has crossed (run on, the last few
    // particles lose their neighbours and the density iteration stops the run: see the note
    // of issue 16).
    let ks = "kind = \"kerr_schild\"\nmass = 1.0\nspin = 0.9";
    let probe = star_text(300, 0.0, 1.0, 1.0, ks, "orbit = { beta = 1.0 }");
    let (_, place) = placement(&probe);
    let r_acc = KerrSchild::new(1.0, 0.9)
        .unwrap()
        .radial_coordinate(&place.x);
    let orbit = format!("orbit = {{ beta = 1.0, accretion_radius = {r_acc} }}");
    let text = star_text(300, 0.0, 1.0, 1.0, ks, &orbit);
    let scene = Scene::from_toml(&text, "acc16.toml").unwrap();
    let dir = common::tmp("star16-acc");
    run(&scene, &opts(&dir, &text)).unwrap();
    let (h, rows) = csv(&dir.join("diagnostics.csv"));
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    let (b, acc) = (col("baryons"), col("accreted_baryons"));
    let total = rows[0][b] + rows[0][acc];
    for r in &rows {
        // Removal moves baryons from one column to the other: exact up to the sums' rounding.
        assert!(((r[b] + r[acc]) / total - 1.0).abs() < 1e-13, "{r:?}");
    }
    let last = rows.last().unwrap();
    let fraction = last[acc] / total;
    assert!(
        // Half at the first removal, then what the fall through the radius adds by t = 1
        // (measured: 0.57, then 0.71).
        fraction > 0.4 && fraction < 0.9,
        "{fraction} of the star accreted"
    );
    let snap = Snapshot::read(&dir.join("snapshot_00001.h5")).unwrap();
    let ks = KerrSchild::new(1.0, 0.9).unwrap();
    let nu: f64 = snap.nu.iter().sum();
    assert!((nu / last[b] - 1.0).abs() < 1e-13);
    // What is left lies outside the radius, up to what moved in since the last removal (one
    // step at below twice the star's bulk speed, 0.1 c).
    let dt_max = rows.iter().map(|r| r[col("dt")]).fold(0.0, f64::max);
    let least = (0..snap.len())
        .map(|a| ks.radial_coordinate(&snap.x[a]))
        .fold(f64::INFINITY, f64::min);
    assert!(least > r_acc - 0.2 * dt_max, "{least} against {r_acc}");
    // Refused inside the horizon, naming the key.
    let bad = star_text(
        300,
        0.0,
        1.0,
        1.0,
        ks_text(),
        "orbit = { beta = 1.0, accretion_radius = 1.2 }",
    );
    let err = Scene::from_toml(&bad, "acc-bad.toml")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("particles.orbit.accretion_radius") && err.contains("1.2"),
        "{err}"
    );
}

fn ks_text() -> &'static str {
    "kind = \"kerr_schild\"\nmass = 1.0\nspin = 0.9"
}
