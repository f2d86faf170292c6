//! Each problem family's exact-solution hook (issue 11, "problems as modules"): the Riemann
//! tube's samples the solver and knows where the tube's ends spoil it, the uniform state is its
//! own solution, a family without one says why, and `grsph::compare::against_exact` (what
//! `grsph info` prints) computes the suite's volume-weighted L1.

use crate::common;

use common::{BOX, blast, first_snapshot, opts, read, scene, tmp};
use grsph::exact::riemann;
use grsph::{Region, exact_solution};
use std::process::Command;

/// Martí & Müller problem 1 in 1D on [0, 1] with 100 particles on the left, `ends` appended to
/// the `[particles]` table.
fn mm1(end_time: f64, ends: &str) -> String {
    format!(
        "name = \"mm1\"\ndimension = 1\nend_time = {end_time}\n[spacetime]\nkind = \
         \"minkowski\"\n[domain]\nlo = [0.0]\nhi = [1.0]\n[eos]\nkind = \"ideal_gas\"\ngamma = \
         1.6666666666666667\n[particles]\nkind = \"riemann\"\ninterface = 0.5\ncount_left = \
         100\nleft = {{ n = 10.0, p = 13.333333333333334 }}\nright = {{ n = 1.0, p = 1e-6 \
         }}\n{ends}[output]\nevery = {end_time}\n"
    )
}

/// Runs `text` to its end time in a scratch folder; the guard and the last snapshot's path.
fn run_to_end(text: &str, name: &str) -> (common::Scratch, std::path::PathBuf) {
    let dir = tmp(name);
    let summary = grsph::run::run(&scene(text), &opts(&dir, text, None, true)).unwrap();
    let last = summary.snapshots.last().unwrap().clone();
    (dir, last)
}

fn solution() -> riemann::Solution {
    riemann::solve(
        5.0 / 3.0,
        riemann::State::normal(10.0, 13.333333333333334, 0.0),
        riemann::State::normal(1.0, 1e-6, 0.0),
    )
    .unwrap()
}

#[test]
fn the_riemann_hook_samples_the_solver_and_excludes_what_the_open_ends_reach() {
    let exact = exact_solution(&scene(&mm1(0.4, ""))).unwrap();
    let sol = solution();
    // The same solver at the same xi: bit for bit (one code path, nothing recomputed).
    for x in [0.05, 0.3, 0.5, 0.7, 0.8, 0.84, 0.95] {
        let e = exact.at(0.4, &[x, 0.0, 0.0]);
        let s = sol.sample((x - 0.5) / 0.4);
        assert_eq!(
            [e.n, e.v[0], e.p].map(f64::to_bits),
            [s.n, s.v, s.p].map(f64::to_bits),
            "x = {x}"
        );
        assert_eq!(e.v[1].to_bits(), 0f64.to_bits(), "no tangential velocity");
    }
    // Open ends: the left state drains into vacuum from x = 0, its rarefaction's head moving
    // inwards at the left state's sound speed (at rest: c_s^2 = Gamma P / (n h)); the right
    // state's (cold) hardly moves. Both ends are open bounds (kernels must fit inside).
    let (g, n, p): (f64, f64, f64) = (5.0 / 3.0, 10.0, 13.333333333333334);
    let c_left = (g * p / (n * (1.0 + g / (g - 1.0) * p / n))).sqrt();
    let Region::Box { bounds, open } = exact.region(0.4).unwrap() else {
        panic!("a tube's region is a box")
    };
    // Round-off: the same operations in another order.
    assert!(
        (bounds[0][0] - c_left * 0.4).abs() < 1e-14,
        "{:?}",
        bounds[0]
    );
    assert!(
        bounds[0][1] < 1.0 && bounds[0][1] > 1.0 - 1e-3,
        "{:?}",
        bounds[0]
    );
    assert_eq!(open[0], [true, true]);
    // A kernel reaching past an open bound does not count; one inside does.
    let x = [bounds[0][0] + 0.02, 0.0, 0.0];
    assert!(exact.region(0.4).unwrap().contains(&x, 0.01));
    assert!(!exact.region(0.4).unwrap().contains(&x, 0.03));
    // Held ends: no end waves, so the whole tube, while the Riemann waves are inside it.
    let held = exact_solution(&scene(&mm1(0.4, "boundary_supports = 2.0\n"))).unwrap();
    let Region::Box { bounds, open } = held.region(0.4).unwrap() else {
        panic!("a tube's region is a box")
    };
    assert_eq!(bounds[0].map(f64::to_bits), [0f64, 1.0].map(f64::to_bits));
    assert_eq!(open[0], [false, false]);
    // The shock (speed 0.828) leaves the tube's right end after t = 0.5 / 0.828 = 0.60.
    let late = held.region(0.7).unwrap_err();
    assert!(late.contains("reached the tube's ends"), "{late}");
}

#[test]
fn a_run_compared_through_the_hook_gives_the_suites_volume_weighted_l1() {
    let (_dir, last) = run_to_end(&mm1(0.1, ""), "exact_hook_tube");
    let snap = read(&last);
    assert!((snap.time - 0.1).abs() < 1e-12, "t = {}", snap.time);
    let c = grsph::compare::against_exact(&snap).unwrap();
    // The suite's definition, recomputed here from the snapshot and the solver.
    let sol = solution();
    let (mut num, mut den, mut count) = ([0.0f64; 3], 0.0, 0);
    for a in 0..snap.len() {
        if !c
            .region
            .contains(&snap.x[a], snap.kernel_support * snap.h[a])
        {
            continue;
        }
        let vol = snap.nu[a] / snap.n_comp[a];
        let e = sol.sample((snap.x[a][0] - 0.5) / snap.time);
        num[0] += vol * (snap.n[a] - e.n).abs();
        num[1] += vol * (snap.v[a][0] - e.v).abs();
        num[2] += vol * (snap.p[a] - e.p).abs();
        den += vol;
        count += 1;
    }
    assert_eq!(c.particles, count);
    // The same sums in the same order: equal to round-off of the divisions.
    for (got, want) in [c.l1_n, c.l1_v[0], c.l1_p].iter().zip(num.map(|s| s / den)) {
        assert!((got - want).abs() <= 1e-14 * want, "{got} against {want}");
    }
    // The region kept the fan, contact and shock (x0 - c_s t to x0 + 0.828 t) and dropped the
    // ends: the left end's rarefaction reaches 0.072 by t = 0.1.
    let Region::Box { bounds: b, .. } = c.region else {
        panic!("a box")
    };
    assert!(b[0][0] > 0.07 && b[0][0] < 0.075 && b[0][1] > 0.99, "{b:?}");
    // And it is an error of the scheme, not of the bookkeeping: at 100 particles the jump
    // (n from 10 to 1) is smeared over a few spacings, so L1(n) is a few percent of it.
    assert!(c.l1_n > 1e-3 && c.l1_n < 0.5, "L1(n) = {}", c.l1_n);
}

#[test]
fn a_periodic_uniform_state_is_its_own_exact_solution() {
    let s = first_snapshot(BOX, "exact_hook_box");
    let c = grsph::compare::against_exact(&s).unwrap();
    assert_eq!(c.particles, s.len(), "periodic: every particle counts");
    let rel = c.relative();
    // A periodic cubic lattice sums the same density at every particle, and the calibration's
    // common factor makes it the nominal n: round-off of a sum of a few hundred terms.
    assert!(rel[0] < 1e-12, "relative L1(n) {}", rel[0]);
    assert!(rel[4] < 1e-12, "relative L1(P) {}", rel[4]);
    assert!(c.l1_v.iter().all(|&v| v < 1e-12), "{:?}", c.l1_v);
}

#[test]
fn families_without_an_exact_solution_say_why() {
    let why = exact_solution(&scene(&blast("cubic"))).err().unwrap();
    assert!(why.contains("no closed-form solution"), "{why}");
    // A tangential velocity along z: the solver carries it along y only.
    let vz = mm1(0.4, "").replace(
        "left = { n = 10.0, p = 13.333333333333334 }",
        "left = { n = 10.0, p = 13.333333333333334, v = [0.0, 0.0, 0.5] }",
    );
    let why = exact_solution(&scene(&vz)).err().unwrap();
    assert!(why.contains("along y only"), "{why}");
}

#[test]
fn grsph_info_prints_the_comparison_or_why_there_is_none() {
    let (_dir, last) = run_to_end(&mm1(0.05, ""), "exact_hook_info");
    let info = |path: &std::path::Path| {
        let out = Command::new(env!("CARGO_BIN_EXE_grsph"))
            .arg("info")
            .arg(path)
            .output()
            .unwrap();
        assert!(out.status.success());
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let last = info(&last);
    assert!(
        last.contains("exact solution: the special-relativistic Riemann problem"),
        "{last}"
    );
    assert!(
        last.contains("fluid particles), volume-weighted L1"),
        "{last}"
    );
    assert!(
        last.contains("    n ") && last.contains("  vx ") && last.contains("  P "),
        "{last}"
    );
}

/// A Michel scene (r_c = 8M on Kerr-Schild, spin `spin`), 4000 particles at the start.
fn michel(spin: f64) -> String {
    format!(
        "name = \"michel\"\ndimension = 3\nend_time = 0.01\n[spacetime]\nkind = \
         \"kerr_schild\"\nmass = 1.0\nspin = {spin}\n[eos]\nkind = \"ideal_gas\"\ngamma = \
         1.6666666666666667\n[particles]\nkind = \"michel\"\nsonic_radius = 8.0\nsonic_density \
         = 1.0\naccretion_radius = 2.1\nouter_radius = 12.0\ncount = 4000\n"
    )
}

#[test]
fn the_michel_hook_holds_the_start_to_the_exact_flow() {
    let s = first_snapshot(&michel(0.0), "exact_hook_michel");
    let c = grsph::compare::against_exact(&s).unwrap();
    let Region::Shell { r, open } = c.region else {
        panic!("a shell")
    };
    assert_eq!(r.map(f64::to_bits), [2.1f64, 12.0].map(f64::to_bits));
    assert_eq!(open, [true, false]);
    // At 4000 particles the held outer shells are half of them; of the fluid ones, those
    // within a kernel's reach (R h of 1.7M to 2.9M here) of the accretion radius do not count.
    let fluid = (0..s.len()).filter(|&a| !s.held[a]).count();
    assert!(
        c.particles > fluid / 2 && c.particles < fluid,
        "{} of {fluid}",
        c.particles
    );
    let rel = c.relative();
    // Every particle starts with the exact flow's velocity, and con2prim recovers it from S_i
    // and e to its tolerance (4 eps in P; the velocity follows to a few eps times W^2).
    for (k, r) in rel[1..4].iter().enumerate() {
        assert!(*r < 1e-12, "relative L1(v^{k}) {r}");
    }
    // The densities are kernel sums over shells a few spacings apart: not the exact n, but
    // within the few per cent the suite reports at this resolution.
    assert!(rel[0] > 1e-6 && rel[0] < 0.1, "relative L1(n) {}", rel[0]);
    let why = exact_solution(&scene(&michel(0.9))).err().unwrap();
    assert!(why.contains("no closed-form solution"), "{why}");
}
