//! Issue 11: held (boundary) particles.
//! - a held particle's S, e and alpha have zero rates, and holding particles does not change
//!   any other particle's rates (bitwise);
//! - a uniform gas between held end layers two kernel supports thick stays at rest to
//!   round-off, where open ends let it drain into vacuum;
//! - held walls at rest push with their pressure (the fluid's momentum grows as dP t) and do no
//!   work (its energy is constant to round-off);
//! - held particles keep their state through a run, the diagnostics total the fluid only, and a
//!   restart from a checkpoint (with a Morton reordering in between) continues bitwise with the
//!   same particles held;
//! - the scene key is checked.

use crate::common;

use common::{build, opts, random_cloud, read, scene, tmp};
use grsph::io::{Scene, Snapshot};
use grsph::kernel::QuinticSpline;
use grsph::metric::KerrSchild;
use grsph::run::run;
use grsph::sph::{FullDissipation, IdealGas, Sph, SphParams, State};

type System = Sph<KerrSchild, QuinticSpline, IdealGas, FullDissipation, 3>;

#[test]
fn held_particles_have_zero_rates_and_do_not_change_the_others() {
    // A random cloud on Kerr-Schild (gravity sources, shift) with Lorentz factors up to 3.
    let make = || -> (System, State) {
        let (pos, nu, prim) = random_cloud::<3>(5, 300, [6.0, 0.0, 0.0], 1.0, 3.0);
        build(
            KerrSchild::new(1.0, 0.7).unwrap(),
            QuinticSpline,
            IdealGas { gamma: 5.0 / 3.0 },
            SphParams::default(),
            &pos,
            nu,
            &prim,
            0.3,
        )
    };
    let (mut free, st) = make();
    let mut free_rates = State::zeros(st.len());
    free.rhs(0.0, &st, &mut free_rates).unwrap();
    let (mut held_sys, _) = make();
    let mask: Vec<bool> = (0..st.len()).map(|a| a % 3 == 0).collect();
    held_sys.set_held(mask.clone()).unwrap();
    let mut rates = State::zeros(st.len());
    held_sys.rhs(0.0, &st, &mut rates).unwrap();
    for a in 0..st.len() {
        if mask[a] {
            for k in 0..3 {
                assert_eq!(
                    rates.s_dn[k][a].to_bits(),
                    0,
                    "held particle {a}: dS_{k}/dt"
                );
                // It moves with its own velocity.
                assert_eq!(
                    rates.x[k][a].to_bits(),
                    free_rates.x[k][a].to_bits(),
                    "held {a}: dx/dt"
                );
            }
            assert_eq!(
                (rates.e[a].to_bits(), rates.alpha_av[a].to_bits()),
                (0, 0),
                "held {a}: de/dt, d alpha/dt"
            );
        } else {
            for (r, f) in rates.arrays().iter().zip(free_rates.arrays()) {
                assert_eq!(r[a].to_bits(), f[a].to_bits(), "fluid particle {a}");
            }
        }
    }
    // A mask of the wrong length is refused, naming it.
    let e = held_sys.set_held(vec![true; 3]).unwrap_err().to_string();
    assert!(e.contains("held"), "{e}");
}

/// A uniform gas (n = 1, P = 1, at rest) on [0, 1] in 1D: a Riemann scene with equal states.
fn uniform_tube(supports: &str, end_time: f64) -> String {
    format!(
        "name = \"walls\"\ndimension = 1\nend_time = {end_time}\n[spacetime]\nkind = \
         \"minkowski\"\n[domain]\nlo = [0.0]\nhi = [1.0]\n[eos]\nkind = \"ideal_gas\"\ngamma = \
         1.6666666666666667\n[kernel]\nkind = \"M6\"\n[particles]\nkind = \"riemann\"\ninterface = \
         0.5\ncount_left = 100\nleft = {{ n = 1.0, p = 1.0 }}\nright = {{ n = 1.0, p = 1.0 }}\n\
         {supports}[output]\nevery = {end_time}\n"
    )
}

fn fluid_speed_max(snap: &Snapshot) -> f64 {
    (0..snap.len())
        .filter(|&a| !snap.held.get(a).copied().unwrap_or(false))
        .map(|a| snap.v[a][0].abs())
        .fold(0.0, f64::max)
}

#[test]
fn uniform_gas_between_held_walls_stays_at_rest() {
    // t = 0.2: the sound speed is 0.56, so a disturbance from an end would reach 0.11 inward.
    let walls = uniform_tube("boundary_supports = 2\n", 0.2);
    let dir = tmp("walls");
    let sum = run(&scene(&walls), &opts(&dir, &walls, None, true)).unwrap();
    let first = read(&sum.snapshots[0]);
    let last = read(sum.snapshots.last().unwrap());
    let held = first.held.iter().filter(|&&h| h).count();
    // M6 at its default eta = 1: 2 supports = 6 h = 6 spacings at each end.
    assert_eq!(held, 12, "held particles");
    // The same particles (by id) are held (the run reorders them along a Morton curve).
    assert_eq!(held_ids(&last), held_ids(&first));
    // Every fluid particle sees a full kernel of wall particles that themselves have full
    // kernel sums: the lattice is uniform and the forces cancel to round-off.
    let v_walls = fluid_speed_max(&last);
    assert!(v_walls < 1e-12, "max |v| between held walls: {v_walls:e}");
    // With open ends the same gas drains into vacuum from both ends.
    let open = uniform_tube("", 0.2);
    let dir = tmp("open");
    let sum = run(&scene(&open), &opts(&dir, &open, None, true)).unwrap();
    let v_open = fluid_speed_max(&read(sum.snapshots.last().unwrap()));
    assert!(v_open > 0.1, "max |v| with open ends: {v_open:e}");
    // Held particles keep their state: their rates are zero, so only the round-off of the
    // SSP-RK3 convex combinations (3/4 y + 1/4 y != y in the last bit) can change it, an ulp
    // or so per step.
    let steps = read(&sum.checkpoint).step as f64;
    for a in 0..first.len() {
        if first.held[a] {
            let b = last.id.iter().position(|&i| i == first.id[a]).unwrap();
            let before = [first.x[a][0], first.s[a][0], first.e[a], first.alpha_av[a]];
            let after = [last.x[b][0], last.s[b][0], last.e[b], last.alpha_av[b]];
            for (p, q) in before.iter().zip(after) {
                assert!(
                    (p - q).abs() <= steps * f64::EPSILON * p.abs().max(1.0),
                    "held particle id {}: {before:?} -> {after:?}",
                    first.id[a]
                );
            }
        }
    }
}

/// The ids of the held particles, sorted.
fn held_ids(s: &Snapshot) -> Vec<u64> {
    let mut v: Vec<u64> = (0..s.len())
        .filter(|&a| s.held[a])
        .map(|a| s.id[a])
        .collect();
    v.sort_unstable();
    v
}

/// A 1D Martí & Müller 1 tube on [0, 1] with held ends.
fn mm1_held(end_time: f64) -> String {
    format!(
        "name = \"mm1_held\"\ndimension = 1\nend_time = {end_time}\n[spacetime]\nkind = \
         \"minkowski\"\n[domain]\nlo = [0.0]\nhi = [1.0]\n[eos]\nkind = \"ideal_gas\"\ngamma = \
         1.6666666666666667\n[particles]\nkind = \"riemann\"\ninterface = 0.5\ncount_left = \
         200\nleft = {{ n = 10.0, p = 13.333333333333334 }}\nright = {{ n = 1.0, p = 1e-6 }}\n\
         boundary_supports = 2\n"
    )
}

#[test]
fn diagnostics_total_the_fluid_and_restarts_keep_the_held_particles() {
    let text = mm1_held(1.0);
    let s = scene(&text);
    let straight = tmp("straight");
    let sum = run(&s, &opts(&straight, &text, Some(40), true)).unwrap();
    let first = read(&sum.snapshots[0]);
    // Row 1 of diagnostics.csv (t = 0): the baryon total is the fluid's, summed in order.
    let csv = std::fs::read_to_string(straight.join("diagnostics.csv")).unwrap();
    let row: Vec<f64> = csv
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|c| c.parse().unwrap())
        .collect();
    let fluid: f64 = (0..first.len())
        .filter(|&a| !first.held[a])
        .map(|a| first.nu[a])
        .sum();
    let all: f64 = first.nu.iter().sum();
    assert!(all > fluid * 1.01, "the scene has held particles");
    assert_eq!(
        row[2].to_bits(),
        fluid.to_bits(),
        "baryons column {} vs fluid {fluid}",
        row[2]
    );
    // 17 steps, then a restart to 40: the run reorders along the Morton curve at step 32.
    let half = tmp("half");
    run(&s, &opts(&half, &text, Some(17), true)).unwrap();
    let cp = half.join("checkpoint.h5");
    let restart = text.replace(
        text.split("[particles]").nth(1).unwrap(),
        &format!("\nkind = \"from_snapshot\"\npath = \"{}\"\n", cp.display()),
    );
    let resumed = tmp("resumed");
    run(&scene(&restart), &opts(&resumed, &restart, Some(40), true)).unwrap();
    let (fa, fb) = (
        read(&straight.join("checkpoint.h5")),
        read(&resumed.join("checkpoint.h5")),
    );
    assert_eq!(fa.step, 40);
    assert_eq!(
        (&fa.x, &fa.s, &fa.e, &fa.alpha_av, &fa.held, &fa.id),
        (&fb.x, &fb.s, &fb.e, &fb.alpha_av, &fb.held, &fb.id),
        "state differs after the restart"
    );
    // The same particles (by id) are held as at the start.
    assert_eq!(held_ids(&fa), held_ids(&first));
}

#[test]
fn held_walls_push_with_their_pressure_and_do_no_work() {
    // Until the rarefaction reaches the left wall (t = 0.2 < 0.5 / 0.63), the fluid's momentum
    // grows by the walls' pressure difference times t (unit area in 1D), and, the walls being
    // at rest, its energy does not change.
    let text = mm1_held(0.2);
    let dir = tmp("push");
    run(&scene(&text), &opts(&dir, &text, None, true)).unwrap();
    let csv = std::fs::read_to_string(dir.join("diagnostics.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
        .collect();
    let dp = 40.0 / 3.0 - 1e-6;
    let ratios: Vec<f64> = rows[1..].iter().map(|r| r[4] / (r[0] * dp)).collect();
    let (lo, hi) = ratios
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &r| (a.min(r), b.max(r)));
    // Constant in time to round-off: the wall force is constant while the ends are undisturbed.
    assert!(hi - lo < 1e-10, "p_x / (t dP) ranges over [{lo}, {hi}]");
    // Equal to the pressure difference up to the discrete wall force's kernel-sum bias (the
    // same 0.2% as the M4 lattice's density bias at eta = 1.2).
    assert!((lo - 1.0).abs() < 3e-3, "p_x / (t dP) = {lo}");
    // No work: a fluid particle's energy rate from a held partner carries the partner's
    // velocity (eq. 39), zero here; the fluid-fluid terms cancel in pairs.
    let e0 = rows[0][3];
    for r in &rows {
        assert!(
            (r[3] / e0 - 1.0).abs() < 1e-12,
            "energy {} at t = {} (start {e0})",
            r[3],
            r[0]
        );
    }
}

#[test]
fn boundary_supports_is_checked() {
    // (value in the file, as the error prints it, domain addition, requirement).
    for (value, printed, periodic, needle) in [
        ("0.5", "0.5", "", "at least 1"),
        ("-1.0", "-1", "", "at least 1"),
        ("2.0", "2", "periodic = [true]\n", "open x axis"),
    ] {
        let text = mm1_held(0.1)
            .replace(
                "boundary_supports = 2",
                &format!("boundary_supports = {value}"),
            )
            .replace("hi = [1.0]\n", &format!("hi = [1.0]\n{periodic}"));
        let e = Scene::from_toml(&text, "walls.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("particles.boundary_supports")
                && e.contains(&format!("= {printed} "))
                && e.contains(needle),
            "{e}"
        );
    }
}
