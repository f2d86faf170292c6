//! Michel accretion with continuity-spaced shells (issue 13): the shells' layout, the boundary
//! budget that closes, a bitwise restart across injections and accretions, and the scene keys'
//! refusals.

use crate::common;

use grsph::exact::michel::Michel;
use grsph::io::{Scene, Snapshot};
use grsph::metric::{KerrSchild, Metric};
use grsph::run::{RunOptions, run};

const GAMMA: f64 = 5.0 / 3.0;

fn scene_text(extra: &str, count: usize, t_end: f64) -> String {
    format!(
        r#"name = "michel13"
dimension = 3
end_time = {t_end}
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
outer_radius = 12.0
count = {count}
{extra}
[effects]
viscosity = false
conductivity = false
switch = false
[output]
every = {t_end}
"#
    )
}

/// A scratch folder for one test's run, removed when the test ends.
fn tmp(name: &str) -> common::Scratch {
    common::Scratch::new("grsph-test", &format!("m13-{name}"))
}

fn opts(dir: &std::path::Path, text: &str, max_steps: Option<u64>) -> RunOptions {
    RunOptions {
        out_dir: dir.to_path_buf(),
        scene_text: text.to_owned(),
        overwrite: true,
        max_steps,
        ..RunOptions::default()
    }
}

fn rows(dir: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let csv = std::fs::read_to_string(dir.join("diagnostics.csv")).unwrap();
    let mut lines = csv.lines();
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

/// The coordinate speed dr/dt = u^r / u^t of the exact flow on Kerr-Schild (spin 0), with u^t
/// from the normalisation g_tt (u^t)^2 + 2 g_tr u^t u^r + g_rr (u^r)^2 = -1.
fn radial_speed(metric: &KerrSchild, sol: &Michel, r: f64) -> f64 {
    let ur = sol.at(r).u_r;
    let g = metric.g_dn(&[0.0, r, 0.0, 0.0]);
    let (a, b, c) = (g[0][0], 2.0 * g[0][1] * ur, 1.0 + g[1][1] * ur * ur);
    let disc = (b * b - 4.0 * a * c).sqrt();
    let ut = f64::max((-b + disc) / (2.0 * a), (-b - disc) / (2.0 * a));
    ur / ut
}

#[test]
fn shells_are_spaced_by_continuity_along_the_exact_flow() {
    let text = scene_text("spacing_ratio = 0.5", 4000, 0.01);
    let dir = tmp("layout");
    let sum = run(
        &Scene::from_toml(&text, "m").unwrap(),
        &opts(&dir, &text, Some(1)),
    )
    .unwrap();
    let s = Snapshot::read(&sum.snapshots[0]).unwrap();
    let r = |a: usize| s.x[a].iter().map(|c| c * c).sum::<f64>().sqrt();
    // Particle 0 has id 0 (the innermost shell); its shell is the particles at its radius.
    assert_eq!(s.id[0], 0);
    let per_shell = (0..s.len())
        .filter(|&a| (r(a) - r(0)).abs() < 1e-9 * r(0))
        .count();
    assert!(per_shell >= 50, "{per_shell} particles per shell");
    assert_eq!(s.len() % per_shell, 0, "every shell has N_s particles");
    let shells = s.len() / per_shell;
    // Each shell is one sphere, its particles' ids k N_s .. (k + 1) N_s.
    let mut radii = vec![0.0; shells];
    for a in 0..s.len() {
        let k = (s.id[a] as usize) / per_shell;
        if radii[k] == 0.0 {
            radii[k] = r(a);
        }
        assert!(
            (r(a) / radii[k] - 1.0).abs() < 1e-12,
            "shell {k}: {} vs {}",
            r(a),
            radii[k]
        );
    }
    // The outermost shell starts at the injection radius; shells lie between the radii.
    assert!((radii[shells - 1] / 12.0 - 1.0).abs() < 1e-12);
    assert!(radii[0] > 2.1);
    // Consecutive shells are one launch interval apart along dr/dt = v^r(r): the time of
    // flight between them, integral dr / |v^r| (Simpson, 64 panels: relative error ~1e-10 for
    // a gap under 2 M), is the same for every pair, to the RK4 error of the placement (8 steps
    // per interval, relative ~1e-8).
    let metric = KerrSchild::new(1.0, 0.0).unwrap();
    let sol = Michel::new(1.0, GAMMA, 8.0, 1.0).unwrap();
    let flight = |a: f64, b: f64| {
        let m = 64;
        let h = (b - a) / f64::from(m);
        let f = |r: f64| 1.0 / radial_speed(&metric, &sol, r).abs();
        let mut sum = f(a) + f(b);
        for i in 1..m {
            sum += f(a + f64::from(i) * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        sum * h / 3.0
    };
    let dt: Vec<f64> = radii.windows(2).map(|w| flight(w[0], w[1])).collect();
    for (k, &d) in dt.iter().enumerate() {
        assert!(
            (d / dt[0] - 1.0).abs() < 1e-6,
            "shells {k}-{}: time of flight {d} vs {}",
            k + 1,
            dt[0]
        );
    }
    // The spacing ratio at injection: the outermost gap over the on-shell spacing
    // sqrt(4 pi r^2 / N_s), to the variation of v^r across one gap (a few per cent here).
    let gap = radii[shells - 1] - radii[shells - 2];
    let on_shell = (4.0 * std::f64::consts::PI * 144.0 / per_shell as f64).sqrt();
    let q = gap / on_shell;
    assert!((q / 0.5 - 1.0).abs() < 0.1, "radial/on-shell spacing {q}");
}

#[test]
fn the_boundary_budget_closes_and_a_restart_continues_bitwise() {
    let text = scene_text("spacing_ratio = 0.5", 3000, 30.0);
    let s = Scene::from_toml(&text, "m").unwrap();
    let straight = tmp("straight");
    run(&s, &opts(&straight, &text, Some(120))).unwrap();
    let (header, rows) = rows(&straight);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (b, ib, ab) = (
        col("baryons"),
        col("injected_baryons"),
        col("accreted_baryons"),
    );
    let (e, ie, ae, he) = (
        col("energy"),
        col("injected_energy"),
        col("accreted_energy"),
        col("held_energy"),
    );
    let last = rows.last().unwrap();
    assert!(last[ib] > 0.0, "no shell was injected in 120 steps");
    assert!(last[ab] > 0.0, "nothing was accreted in 120 steps");
    let (b0, e0) = (rows[0][b], rows[0][e]);
    let mut worst_e: f64 = 0.0;
    for row in &rows {
        // Baryon numbers only move through the boundaries: what stays plus what left equals
        // what was there plus what came in, to the round-off of sums of ~3000 terms.
        let lhs = row[b] + row[ab];
        let rhs = b0 + row[ib];
        assert!(
            (lhs / rhs - 1.0).abs() < 1e-12,
            "t = {}: baryons {lhs} vs {rhs}",
            row[0]
        );
        // Energy: the scheme conserves sum nu e on a stationary metric (eq. 39 has no d_t g
        // term; the pair terms cancel), so the account closes once the held zones' overwrites
        // are counted, to the time integration's round-off.
        let lhs = row[e] + row[ae];
        let rhs = e0 + row[ie] + row[he];
        worst_e = worst_e.max((lhs / rhs - 1.0).abs());
    }
    eprintln!("energy account: worst relative mismatch {worst_e:e}");
    assert!(worst_e < 1e-10, "energy account off by {worst_e:e}");
    // Angular momentum about z is not checked to round-off: sum nu (x S_y - y S_x) is
    // quadratic in the evolved variables, and a Runge-Kutta step preserves linear invariants
    // (sum nu, sum nu e, sum nu S_i) exactly but quadratic ones only to its truncation error
    // (measured here: 1.8e-11 of sum nu e r_out over 120 steps).

    // A restart at step 50 continues to step 120 as the straight run did, bit for bit:
    // injections and accretions after the restart included.
    let half = tmp("half");
    run(&s, &opts(&half, &text, Some(50))).unwrap();
    let cp = half.join("checkpoint.h5");
    let restart = text.replace(
        text.split("[particles]")
            .nth(1)
            .unwrap()
            .split("[effects]")
            .next()
            .unwrap(),
        &format!("\nkind = \"from_snapshot\"\npath = \"{}\"\n", cp.display()),
    );
    let resumed = tmp("resumed");
    run(
        &Scene::from_toml(&restart, "r").unwrap(),
        &opts(&resumed, &restart, Some(120)),
    )
    .unwrap();
    let (fa, fb) = (
        Snapshot::read(&straight.join("checkpoint.h5")).unwrap(),
        Snapshot::read(&resumed.join("checkpoint.h5")).unwrap(),
    );
    assert_eq!(fa.step, 120);
    let mid = Snapshot::read(&cp).unwrap();
    assert!(
        fa.id.iter().max() > mid.id.iter().max(),
        "no shell injected after the restart"
    );
    assert!(
        mid.id.iter().any(|id| !fa.id.contains(id)),
        "nothing accreted after the restart"
    );
    assert_eq!(
        (&fa.x, &fa.s, &fa.e, &fa.id, &fa.nu),
        (&fb.x, &fb.s, &fb.e, &fb.id, &fb.nu),
        "state differs after the restart"
    );
    let bits = |s: &Snapshot| s.budget.unwrap().to_array().map(f64::to_bits);
    assert_eq!(bits(&fa), bits(&fb), "the boundary account differs");
}

#[test]
fn bad_michel_keys_are_refused_naming_them() {
    let err = |extra: &str| {
        Scene::from_toml(&scene_text(extra, 1000, 1.0), "m.toml")
            .unwrap_err()
            .to_string()
    };
    let e = err("spacing_ratio = -0.5");
    assert!(
        e.contains("particles.spacing_ratio") && e.contains("-0.5"),
        "{e}"
    );
    let e = err("held_shells = 0");
    assert!(e.contains("particles.held_shells"), "{e}");
    // The radius-held outer zone of before is gone: its key is unknown now.
    let e = err("boundary_radius = 10.0");
    assert!(e.contains("boundary_radius"), "{e}");
}

/// Kerr-Schild coordinates are regular through the horizon, so the accretion radius may lie
/// inside it: the shells start outside the horizon (and, on the spinning hole, outside the
/// ergoregion, where the Schwarzschild state they start on has no physical counterpart), and
/// the flow carries them in.
#[test]
fn the_accretion_radius_may_lie_inside_the_horizon() {
    // (spin, accretion radius, the largest |x| of the static limit: the horizon at spin 0,
    // the ergosurface's equator sqrt(4 + a^2) at a = 0.9).
    for (spin, r_acc, r_static) in [(0.0, 1.2, 2.0), (0.9, 1.5, (4.0f64 + 0.81).sqrt())] {
        let text = scene_text("", 3000, 6.0)
            .replace("spin = 0.0", &format!("spin = {spin:?}"))
            .replace(
                "accretion_radius = 2.1",
                &format!("accretion_radius = {r_acc:?}"),
            );
        let dir = tmp(&format!("inside-{spin}"));
        let sum = run(
            &Scene::from_toml(&text, "m").unwrap(),
            &opts(&dir, &text, None),
        )
        .unwrap_or_else(|e| panic!("spin {spin}: {e}"));
        let first = Snapshot::read(&sum.snapshots[0]).unwrap();
        let last = Snapshot::read(sum.snapshots.last().unwrap()).unwrap();
        let r = |s: &Snapshot, a: usize| s.x[a].iter().map(|c| c * c).sum::<f64>().sqrt();
        let start = (0..first.len())
            .map(|a| r(&first, a))
            .fold(f64::INFINITY, f64::min);
        assert!(
            start > r_static,
            "spin {spin}: a particle starts at |x| = {start}"
        );
        // The flow carried shells through the static limit to the accretion radius inside it
        // (the innermost shells start a shell gap or more outside r_static).
        let (header, table) = rows(&dir);
        let col = header.iter().position(|h| h == "accreted_baryons").unwrap();
        let accreted = table.last().unwrap()[col];
        assert!(accreted > 0.0, "spin {spin}: nothing reached r = {r_acc}");
        let end = (0..last.len())
            .map(|a| r(&last, a))
            .fold(f64::INFINITY, f64::min);
        assert!(
            end >= r_acc,
            "spin {spin}: a particle at |x| = {end} was not accreted"
        );
        assert!(
            (0..last.len()).all(|a| last.n[a] > 0.0 && last.u[a] > 0.0),
            "spin {spin}: an unphysical state"
        );
    }
}
