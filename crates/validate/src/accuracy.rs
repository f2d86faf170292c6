//! `cargo xtask accuracy [--quick]`: what accuracy costs in time. Sweeps resolution, kernel,
//! integrator, Courant number and dissipation on problems with exact solutions, runs every
//! configuration as a separate process (so that its CPU time and peak memory are its own),
//! and writes `docs/accuracy.md` (`--quick`: `target/accuracy/quick/accuracy.md`) with the
//! table, error-against-wall-time plots with the Pareto front, error-against-resolution plots
//! with fitted orders, and a recommendation per problem drawn from the front.

use crate::plot::{Panel, Series, Style, figure};
use crate::problems::{
    self, Knobs, RiemannCase, exact_of, l1, mm1_case, mm2_case, orbit_scene_with, orbit_track_of,
};
use crate::scene::{base_scene, scene_text};
use grsph_io::scene::{
    EosSpec, FluidState, GradientKind, IntegratorKind, KernelKind, Lattice, ParticlesSpec,
    ReconstructionKind, RiemannLattice, SpacetimeSpec,
};
use grsph_io::{Scene, Snapshot};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};

/// Resource use of one run, measured by the run's own process.
#[derive(Clone, Copy, Debug, Default)]
struct Usage {
    wall: f64,
    cpu: f64,
    peak_rss_mib: f64,
}

/// One configuration of a problem: a label and the scene's knobs.
#[derive(Clone, Copy)]
struct Config {
    label: &'static str,
    knobs: Knobs,
}

const fn cfg(
    label: &'static str,
    kernel: KernelKind,
    integrator: IntegratorKind,
    courant: f64,
    switch: bool,
) -> Config {
    Config {
        label,
        knobs: Knobs {
            kernel,
            integrator,
            courant,
            switch,
            reconstruction: ReconstructionKind::None,
            gradient: None,
            time_bins: 0,
        },
    }
}

/// The baseline (M4, RK3) with the dissipation on reconstructed jumps.
const fn recon(label: &'static str, limiter: ReconstructionKind, gradient: GradientKind) -> Config {
    let mut c = cfg(label, KernelKind::M4, IntegratorKind::SspRk3, 0.3, true);
    c.knobs.reconstruction = limiter;
    c.knobs.gradient = Some(gradient);
    c
}

/// The baseline and one-at-a-time variations around it.
const BASE: Config = cfg(
    "M4, RK3, C 0.3, switch",
    KernelKind::M4,
    IntegratorKind::SspRk3,
    0.3,
    true,
);

/// The baseline with another kernel.
const fn kernel(label: &'static str, kind: KernelKind) -> Config {
    let mut c = BASE;
    c.label = label;
    c.knobs.kernel = kind;
    c
}

/// The baseline with another integrator.
const fn integrator(label: &'static str, kind: IntegratorKind) -> Config {
    let mut c = BASE;
    c.label = label;
    c.knobs.integrator = kind;
    c
}

/// The baseline at another Courant number.
const fn courant(label: &'static str, courant: f64) -> Config {
    let mut c = BASE;
    c.label = label;
    c.knobs.courant = courant;
    c
}

const M6: Config = kernel("M6", KernelKind::M6);
const C2: Config = kernel("Wendland C2", KernelKind::WendlandC2);
const C4: Config = kernel("Wendland C4", KernelKind::WendlandC4);
const C6: Config = kernel("Wendland C6", KernelKind::WendlandC6);
const RK2: Config = integrator("SSP-RK2", IntegratorKind::SspRk2);
/// The baseline under the integrator's name (the orbit problem compares integrators).
const RK3: Config = integrator("SSP-RK3", IntegratorKind::SspRk3);
const LEAPFROG: Config = integrator("leapfrog", IntegratorKind::Leapfrog);
/// The leapfrog with individual time steps (up to 16 bins below the big step).
const LEAPFROG_BINS: Config = {
    let mut c = LEAPFROG;
    c.label = "leapfrog, individual steps";
    c.knobs.time_bins = 16;
    c
};
const COURANT_LOW: Config = courant("Courant 0.15", 0.15);
const COURANT_HIGH: Config = courant("Courant 0.6", 0.6);
const CONSTANT_ALPHA: Config = {
    let mut c = BASE;
    c.label = "constant alpha = 1";
    c.knobs.switch = false;
    c
};
const VAN_LEER: Config = recon(
    "van Leer, kernel gradient",
    ReconstructionKind::VanLeer,
    GradientKind::Kernel,
);
const VAN_LEER_MATRIX: Config = recon(
    "van Leer, matrix gradient",
    ReconstructionKind::VanLeer,
    GradientKind::Matrix,
);
const MINMOD: Config = recon(
    "minmod, kernel gradient",
    ReconstructionKind::Minmod,
    GradientKind::Kernel,
);
const VAN_LEER_CONSTANT_ALPHA: Config = {
    let mut c = recon(
        "van Leer, constant alpha = 1",
        ReconstructionKind::VanLeer,
        GradientKind::Kernel,
    );
    c.knobs.switch = false;
    c
};
const VAN_LEER_M6: Config = {
    let mut c = recon(
        "van Leer, M6",
        ReconstructionKind::VanLeer,
        GradientKind::Kernel,
    );
    c.knobs.kernel = KernelKind::M6;
    c
};

/// The error measures of one run (NaN where a measure does not apply).
#[derive(Clone, Copy, Debug)]
struct Errors {
    /// The measure the plots use.
    main: f64,
    /// Up to two more, for the table.
    more: [f64; 2],
}

/// One finished (or failed) run.
struct Record {
    problem: &'static str,
    config: &'static str,
    /// Resolution: particles along x on the left (Riemann problems), steps per radial period
    /// (orbit).
    level: f64,
    particles: usize,
    steps: u64,
    errors: Result<Errors, String>,
    usage: Usage,
    threads: usize,
}

/// The scene text of one run of a configuration at a level.
type SceneFn = Box<dyn Fn(&Config, f64) -> Scene>;

/// The errors, particle count and steps of one run, from its output folder.
type ErrorsFn = Box<dyn Fn(&Path) -> Result<(Errors, usize, u64), String>>;

/// A problem of the sweep.
struct Problem {
    key: &'static str,
    title: &'static str,
    /// Names of `Errors::main` and `Errors::more`.
    measures: [&'static str; 3],
    /// What `level` counts.
    level_name: &'static str,
    configs: Vec<Config>,
    levels: Vec<f64>,
    /// The scene text of one run.
    scene: SceneFn,
    /// The errors of one run from its output folder.
    errors: ErrorsFn,
    /// The linear resolution of a level (for the fitted order).
    resolution: fn(f64) -> f64,
    /// The problem's fixed set-up, in a sentence or two for the report.
    setup: String,
}

fn last_snapshot(dir: &Path) -> Result<Snapshot, String> {
    let snaps = crate::scene::snapshot_paths(dir)?;
    let p = snaps.last().ok_or("the run wrote no snapshot")?;
    Snapshot::read(p).map_err(|e| e.to_string())
}

/// A Riemann problem (1D or 3D) with L1 of n, v and P over the case's window.
fn riemann_problem(
    key: &'static str,
    title: &'static str,
    case: RiemannCase,
    configs: Vec<Config>,
    levels: Vec<f64>,
) -> Problem {
    let c2 = case.clone();
    let setup = riemann_setup(&case);
    let c = case;
    Problem {
        key,
        title,
        setup,
        measures: ["L1(n)", "L1(v)", "L1(P)"],
        level_name: "particles along x (left state)",
        configs,
        levels,
        scene: Box::new(move |cfg, level| {
            // M6 reaches 3h (2.4h for M4 at eta 1.2): the transverse box must be wider.
            let mut c = c.clone();
            if cfg.knobs.kernel == KernelKind::M6 {
                c.width_cells *= 1.25;
            }
            problems::riemann_scene_with(&c, level as usize, &cfg.knobs)
        }),
        errors: Box::new(move |dir| {
            let c = &c2;
            let sol = exact_of(c)?;
            let s = last_snapshot(dir)?;
            let t = s.time;
            let ex = |a: usize| sol.sample((s.x[a][0] - c.interface) / t);
            let keep = |a: usize| s.x[a][0] >= c.window.0 && s.x[a][0] <= c.window.1;
            let e = Errors {
                main: l1(&s, &keep, &|a| s.n[a], &|a| ex(a).n),
                more: [
                    l1(&s, &keep, &|a| s.v[a][0], &|a| ex(a).v),
                    l1(&s, &keep, &|a| s.p[a], &|a| ex(a).p),
                ],
            };
            Ok((e, s.len(), s.step))
        }),
        resolution: |l| l,
    }
}

/// The fixed part of a Riemann problem's scene, for the report: what the configurations'
/// knobs (kernel, integrator, Courant number, switch, reconstruction) do not change.
fn riemann_setup(c: &RiemannCase) -> String {
    let lattice = if c.dim == 1 {
        "equal-baryon-number particles on a uniform grid per side".to_owned()
    } else {
        let l = match c.lattice {
            RiemannLattice::Cubic => "cubic",
            RiemannLattice::ClosePacked => "close-packed",
            RiemannLattice::Glass => "glass (relaxed)",
        };
        let d = if c.perturbation > 0.0 {
            format!(", displaced by {} of a spacing", c.perturbation)
        } else {
            String::new()
        };
        format!(
            "{l} lattices{d}, periodic cross-section {} right-state spacings wide (1.25 times \
             that for M6)",
            c.width_cells
        )
    };
    let ends = if c.boundary_supports > 0.0 {
        format!(
            "held end layers {} kernel supports thick",
            c.boundary_supports
        )
    } else {
        "open x-ends".to_owned()
    };
    let alpha_u = c
        .alpha_u
        .map_or("the scene default conductivity".to_owned(), |a| {
            format!("conductivity alpha_u = {a}")
        });
    format!(
        "Set-up: x in [{}, {}], interface at {}, t = {}, L1 over x in [{}, {}]; {lattice}; \
         {ends}; {alpha_u}; time step with the acceleration criterion {}.",
        c.lo, c.hi, c.interface, c.t_end, c.window.0, c.window.1, c.accel
    )
}

/// A 3D wall shock: cold streams at W = 10 collide at x = 0 (Rosswog 2010, J. Comput. Phys.
/// 229, 8591, sect. 4); L1 of n/n2 over |x| < 0.4 against the exact jump conditions.
fn wall_problem(configs: Vec<Config>, levels: Vec<f64>) -> Problem {
    const W: f64 = 10.0;
    let v = (1.0 - 1.0 / (W * W)).sqrt();
    let case = RiemannCase {
        key: "acc_wall_3d",
        dim: 3,
        left: [1.0, 1e-6, v, 0.0],
        right: [1.0, 1e-6, -v, 0.0],
        t_end: 0.5,
        lo: -1.0,
        hi: 1.0,
        interface: 0.0,
        window: (-0.4, 0.4),
        kernel: KernelKind::M4,
        width_cells: 8.0,
        accel: 0.3,
        lattice: RiemannLattice::Cubic,
        perturbation: 0.0,
        alpha_u: None,
        reconstruction: ReconstructionKind::None,
        boundary_supports: 0.0,
    };
    let setup = format!(
        "Set-up: cold streams (n = 1, P = 1e-6) at v = +{v:.6} (left) and -{v:.6} (right) meet at x = 0 in x in [-1, 1], \
         t = 0.5, cubic lattices, open ends; L1 over |x| < 0.4 against the exact jump \
         conditions (n2 the shocked density)."
    );
    Problem {
        key: "wall_3d",
        title: "Wall shock, 3D, W = 10",
        setup,
        measures: ["L1(n)/n2", "L1(v)", "-"],
        level_name: "particles along x per side",
        configs,
        levels,
        scene: Box::new(move |cfg, level| {
            let mut c = case.clone();
            if cfg.knobs.kernel == KernelKind::M6 {
                c.width_cells *= 1.25;
            }
            problems::riemann_scene_with(&c, level as usize, &cfg.knobs)
        }),
        errors: Box::new(|dir| {
            let s = last_snapshot(dir)?;
            let t = s.time;
            let ex = grsph_exact::wall::WallShock::standard(W).map_err(|e| e.to_string())?;
            let keep = |a: usize| s.x[a][0].abs() < 0.4;
            let sample = |a: usize| ex.sample(s.x[a][0].abs(), t);
            let main = l1(&s, &keep, &|a| s.n[a], &|a| sample(a).n) / ex.n2;
            // The exact velocity is odd in x: -v on the right side.
            let lv = l1(&s, &keep, &|a| s.v[a][0], &|a| {
                sample(a).v * -s.x[a][0].signum()
            });
            Ok((
                Errors {
                    main,
                    more: [lv, f64::NAN],
                },
                s.len(),
                s.step,
            ))
        }),
        resolution: |l| l,
    }
}

/// An eccentric equatorial orbit of dust around a Kerr hole (a = 0.9, apoastron 10 M, angular
/// velocity 0.9 of circular), 10 radial periods: relative error of the periastron advance.
fn orbit_problem(configs: Vec<Config>, levels: Vec<f64>) -> Result<Problem, String> {
    use grsph_exact::orbits::{EquatorialOrbit, circular_omega};
    let a = problems::KERR_SPIN;
    let factor = 0.9;
    let orbit =
        EquatorialOrbit::from_turning_point(1.0, a, 10.0, factor * circular_omega(1.0, a, 10.0))
            .map_err(|e| e.to_string())?;
    let (exact, t_r) = (orbit.periastron_advance(), orbit.radial_period());
    Ok(Problem {
        key: "kerr_orbit",
        title: "Eccentric Kerr orbit (dust, a = 0.9)",
        setup: "Set-up: one dust particle, apoastron 10 M, angular velocity 0.9 of the \
                circular one there, prograde, 10 radial periods at a fixed step; error: the \
                relative error of the periastron advance per radial period."
            .to_owned(),
        measures: ["advance error", "-", "-"],
        level_name: "steps per radial period",
        configs,
        levels,
        scene: Box::new(move |cfg, n| {
            orbit_scene_with(
                "kerr",
                10.0,
                grsph_io::scene::Sense::Prograde,
                factor,
                10.0 * t_r,
                t_r / n,
                t_r / 8.0,
                cfg.knobs.integrator,
            )
        }),
        errors: Box::new(move |dir| {
            let snaps = crate::scene::snapshot_paths(dir)?;
            let snaps: Vec<Snapshot> = snaps
                .iter()
                .map(|p| Snapshot::read(p).map_err(|e| e.to_string()))
                .collect::<Result<_, _>>()?;
            let track = orbit_track_of("kerr", &snaps);
            let step = snaps.last().map_or(0, |s| s.step);
            let &(_, phi, _) = track.last().ok_or("no snapshots")?;
            let advance = phi / 10.0 - 2.0 * std::f64::consts::PI;
            Ok((
                Errors {
                    main: (advance - exact).abs() / exact,
                    more: [f64::NAN; 2],
                },
                1,
                step,
            ))
        }),
        resolution: |l| l,
    })
}

/// Michel's transonic accretion onto a Schwarzschild hole (3D, Kerr-Schild): the validation's
/// Michel case (shells injected at 24M, M6 with eta growing with the particle number, no
/// dissipation) with the sweep's integrators, errors as the validation's Michel table.
fn michel_problem(configs: Vec<Config>, levels: Vec<f64>) -> Problem {
    Problem {
        key: "michel",
        title: "Michel accretion onto a Schwarzschild black hole (3D)",
        setup: "Set-up: the validation's Michel case (docs/validation.md: r_c = 8M, Gamma = 5/3, \
                Kerr-Schild, spin 0, shells injected at 24M with the outermost support held, \
                accretion radius 2.1M, M6 with eta = 1.3 (N / 12000)^0.079, no dissipation, \
                Courant 0.3, max_dt 1M, t = 100M); errors: relative volume-weighted L1 of n \
                and u^r over the free particles at 3M-15M and |Mdot / exact - 1|, each averaged \
                over t = 60, 80 and 100M. Levels are the particles asked for at the start \
                (the table's particle column counts those placed)."
            .to_owned(),
        measures: ["L1(n)/n", "L1(u^r)/u^r", "Mdot error"],
        level_name: "particles at the start (asked for)",
        configs,
        levels,
        scene: Box::new(|cfg, level| {
            problems::michel_accuracy_scene(
                level as usize,
                cfg.knobs.integrator,
                cfg.knobs.time_bins,
            )
        }),
        errors: Box::new(|dir| {
            let (e, particles, steps) = problems::michel_accuracy_errors(dir)?;
            Ok((
                Errors {
                    main: e[0],
                    more: [e[1], e[2]],
                },
                particles,
                steps,
            ))
        }),
        // The linear resolution: particles^(1/3).
        resolution: f64::cbrt,
    }
}

/// The sweep: full, or the `--quick` subset.
fn problems(quick: bool) -> Result<Vec<Problem>, String> {
    if quick {
        return Ok(vec![
            riemann_problem(
                "mm1_1d",
                "Martí & Müller problem 1, 1D",
                mm1_case(1),
                vec![BASE, M6],
                vec![250.0, 500.0, 1000.0],
            ),
            orbit_problem(vec![RK3, LEAPFROG], vec![100.0, 200.0, 400.0])?,
            wall_problem(vec![BASE], vec![8.0, 12.0]),
        ]);
    }
    Ok(vec![
        riemann_problem(
            "mm1_1d",
            "Martí & Müller problem 1, 1D",
            mm1_case(1),
            vec![
                BASE,
                M6,
                C2,
                C4,
                C6,
                RK2,
                LEAPFROG,
                COURANT_LOW,
                COURANT_HIGH,
                CONSTANT_ALPHA,
                VAN_LEER,
                VAN_LEER_MATRIX,
                MINMOD,
                VAN_LEER_CONSTANT_ALPHA,
                VAN_LEER_M6,
            ],
            vec![250.0, 500.0, 1000.0, 2000.0],
        ),
        riemann_problem(
            "blast_1d",
            "Strong blast wave (Martí & Müller problem 2), 1D",
            mm2_case(),
            vec![
                BASE,
                M6,
                C4,
                LEAPFROG,
                LEAPFROG_BINS,
                CONSTANT_ALPHA,
                VAN_LEER,
                VAN_LEER_MATRIX,
            ],
            // The shell (N = 37 n) sets a global step 37 times below the ambient one: cost
            // grows like the square of the particle number (800 would take 200 s per run).
            vec![50.0, 100.0, 200.0, 400.0],
        ),
        orbit_problem(
            vec![RK3, RK2, LEAPFROG],
            vec![100.0, 200.0, 400.0, 800.0, 1600.0],
        )?,
        riemann_problem(
            "mm1_3d",
            "Martí & Müller problem 1, 3D",
            mm1_case(3),
            vec![
                BASE,
                M6,
                LEAPFROG,
                CONSTANT_ALPHA,
                VAN_LEER,
                VAN_LEER_MATRIX,
                VAN_LEER_M6,
            ],
            vec![12.0, 18.0, 27.0, 40.0],
        ),
        wall_problem(
            vec![BASE, M6, LEAPFROG, CONSTANT_ALPHA, VAN_LEER],
            vec![12.0, 24.0, 48.0, 96.0],
        ),
        // RK3 at 12000 and 24000 costs about 200 and 650 CPU s (validation.md).
        michel_problem(
            vec![RK3, LEAPFROG, LEAPFROG_BINS],
            vec![6000.0, 12000.0, 24000.0],
        ),
    ])
}

// ---------------------------------------------------------------------------------------------
// Running one scene in a child process

/// Child mode (`grsph-validate --run-one DIR [MAX_STEPS]`): runs `DIR/scene.toml` into DIR
/// (at most MAX_STEPS steps) and writes `DIR/usage.txt` with its wall time, CPU time and peak
/// resident memory.
pub(crate) fn run_one(dir: &Path, max_steps: Option<u64>) -> ExitCode {
    let r = (|| -> Result<(), String> {
        let path = dir.join("scene.toml");
        let text =
            std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let scene = grsph_io::Scene::from_toml(&text, &path.display().to_string())
            .map_err(|e| e.to_string())?;
        let opts = grsph::run::RunOptions {
            out_dir: dir.to_path_buf(),
            scene_text: text,
            progress: false,
            overwrite: true,
            max_steps,
            ..grsph::run::RunOptions::default()
        };
        let start = std::time::Instant::now();
        grsph::run::run(&scene, &opts).map_err(|e| e.to_string())?;
        let wall = start.elapsed().as_secs_f64();
        let (cpu, rss) = self_usage();
        std::fs::write(dir.join("usage.txt"), format!("{wall} {cpu} {rss}\n"))
            .map_err(|e| e.to_string())
    })();
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::FAILURE
        }
    }
}

/// This process's CPU time (user + system, seconds) and peak resident set (MiB), from Linux's
/// /proc (NaN elsewhere). The CPU times in /proc/self/stat are in clock ticks of 1/100 s
/// (USER_HZ, fixed by the Linux ABI).
fn self_usage() -> (f64, f64) {
    let cpu = crate::scene::process_cpu_seconds();
    let rss = std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
            let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
            Some(kib / 1024.0)
        })
        .unwrap_or(f64::NAN);
    (cpu, rss)
}

/// Runs `text` in a child process in `dir` with `threads` rayon threads.
fn run_child(
    dir: &Path,
    text: &str,
    threads: usize,
    max_steps: Option<u64>,
) -> Result<Usage, String> {
    if dir.exists() {
        std::fs::remove_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    std::fs::write(dir.join("scene.toml"), text).map_err(|e| e.to_string())?;
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let mut cmd = Command::new(exe);
    cmd.arg("--run-one").arg(dir);
    if let Some(m) = max_steps {
        cmd.arg(m.to_string());
    }
    let out = cmd
        .env("RAYON_NUM_THREADS", threads.to_string())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .map_err(|e| e.to_string())?;
    if !out.status.success() {
        let msg = String::from_utf8_lossy(&out.stderr);
        return Err(msg.lines().last().unwrap_or("failed").trim().to_owned());
    }
    let u = std::fs::read_to_string(dir.join("usage.txt")).map_err(|e| e.to_string())?;
    let v: Vec<f64> = u
        .split_whitespace()
        .filter_map(|x| x.parse().ok())
        .collect();
    match v[..] {
        [wall, cpu, peak_rss_mib] => Ok(Usage {
            wall,
            cpu,
            peak_rss_mib,
        }),
        _ => Err(format!("{}: unreadable usage record", dir.display())),
    }
}

// ---------------------------------------------------------------------------------------------
// Cost per particle: 3D box, M6, 1e5 and 1e6 particles

/// A periodic 3D box of ideal gas with a velocity field (W up to about 1.2), M6, full
/// dissipation: a few steps at 1e5 and 1e6 particles for bytes per particle and time per
/// particle-step.
fn box_scene(side: usize) -> Scene {
    let particles = ParticlesSpec::Uniform {
        lattice: Lattice::Cubic,
        spacing: 1.0 / side as f64,
        state: FluidState {
            n: 1.0,
            p: 1.0,
            v: [0.3, 0.2, 0.0],
        },
        perturbation: 0.1,
    };
    let eos = EosSpec::IdealGas { gamma: 5.0 / 3.0 };
    let name = format!("cost_box_{side}");
    let mut s = base_scene(&name, 3, 1.0, SpacetimeSpec::Minkowski, eos, particles);
    s.domain = crate::problems::periodic_unit_box(3);
    s.kernel.kind = KernelKind::M6;
    s.output.every = 1.0;
    s
}

// ---------------------------------------------------------------------------------------------
// The report

fn fmt_e(v: f64) -> String {
    if v.is_nan() {
        "-".into()
    } else {
        format!("{v:.3e}")
    }
}

/// Indices of the records on the Pareto front of (wall, error): none other is at least as fast
/// and at least as accurate, with one of the two strictly; sorted by wall time.
fn pareto(points: &[(f64, f64)]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].0.is_finite() && points[i].1.is_finite() && points[i].1 > 0.0)
        .collect();
    idx.sort_by(|&a, &b| {
        points[a]
            .0
            .total_cmp(&points[b].0)
            .then(points[a].1.total_cmp(&points[b].1))
    });
    let mut front = Vec::new();
    let mut best = f64::INFINITY;
    for i in idx {
        if points[i].1 < best {
            best = points[i].1;
            front.push(i);
        }
    }
    front
}

#[allow(clippy::print_stdout)]
pub(crate) fn main(quick: bool, only: Option<&str>) -> ExitCode {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let (report, plots, runs) = if quick || only.is_some() {
        let d = root.join(if quick {
            "target/accuracy/quick"
        } else {
            "target/accuracy/only"
        });
        (d.join("accuracy.md"), d.join("plots"), d.join("runs"))
    } else {
        (
            root.join("docs/accuracy.md"),
            root.join("docs/accuracy"),
            root.join("target/accuracy/runs"),
        )
    };
    for d in [&plots, &runs] {
        if let Err(e) = std::fs::create_dir_all(d) {
            eprintln!("{}: cannot create: {e}", d.display());
            return ExitCode::FAILURE;
        }
    }
    crate::plot::init_fonts();
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    // `--only cost` runs the cost boxes alone (for a report of their memory and time).
    let cost_only = only == Some("cost");
    let problems = match problems(quick) {
        Ok(_) if cost_only => Vec::new(),
        Ok(p) if only.is_some() => {
            let p: Vec<Problem> = p.into_iter().filter(|p| Some(p.key) == only).collect();
            if p.is_empty() {
                eprintln!("accuracy: no problem {only:?} in the sweep");
                return ExitCode::from(2);
            }
            p
        }
        Ok(p) => p,
        Err(e) => {
            eprintln!("accuracy: {e}");
            return ExitCode::FAILURE;
        }
    };
    let total_runs: usize = problems
        .iter()
        .map(|p| p.configs.len() * p.levels.len())
        .sum();
    let start = std::time::Instant::now();
    let mut records: Vec<Record> = Vec::new();
    let mut k = 0;
    for p in &problems {
        for c in &p.configs {
            for &level in &p.levels {
                k += 1;
                let name = format!(
                    "{}_{}_{level}",
                    p.key,
                    c.label.replace(|ch: char| !ch.is_ascii_alphanumeric(), "_")
                );
                let dir = runs.join(&name);
                let res = scene_text(&(p.scene)(c, level))
                    .and_then(|text| run_child(&dir, &text, threads, None))
                    .and_then(|u| (p.errors)(&dir).map(|(e, n, s)| (u, e, n, s)));
                let rec = match res {
                    Ok((usage, e, particles, steps)) => Record {
                        problem: p.key,
                        config: c.label,
                        level,
                        particles,
                        steps,
                        errors: Ok(e),
                        usage,
                        threads,
                    },
                    Err(e) => Record {
                        problem: p.key,
                        config: c.label,
                        level,
                        particles: 0,
                        steps: 0,
                        errors: Err(e),
                        usage: Usage::default(),
                        threads,
                    },
                };
                eprintln!(
                    "accuracy [{k}/{total_runs}, {:.0} s]: {} / {} / {level}: {}",
                    start.elapsed().as_secs_f64(),
                    p.key,
                    c.label,
                    match &rec.errors {
                        Ok(e) => format!(
                            "{} = {} in {:.2} s wall, {:.2} s CPU, {:.0} MiB",
                            p.measures[0],
                            fmt_e(e.main),
                            rec.usage.wall,
                            rec.usage.cpu,
                            rec.usage.peak_rss_mib
                        ),
                        Err(e) => format!("FAILED: {e}"),
                    }
                );
                records.push(rec);
            }
        }
    }
    // Cost per particle (full sweep, or `--only cost`: the 1e6 box needs a few GiB and
    // minutes).
    let mut cost = Vec::new();
    if !quick && (only.is_none() || cost_only) {
        for (side, steps) in [(46usize, 3u64), (100, 2)] {
            let dir = runs.join(format!("cost_box_{side}"));
            eprintln!("accuracy: cost box {side}^3 ...");
            let ran = scene_text(&box_scene(side))
                .and_then(|text| run_child(&dir, &text, threads, Some(steps)));
            match ran {
                Ok(u) => cost.push((side * side * side, steps, u, Ok(()))),
                Err(e) => cost.push((side * side * side, steps, Usage::default(), Err(e))),
            }
        }
    }
    let md = write_report(&problems, &records, &cost, &plots, quick, threads);
    let md = match md {
        Ok(m) => m,
        Err(e) => {
            eprintln!("accuracy: {e}");
            return ExitCode::FAILURE;
        }
    };
    if let Err(e) = std::fs::write(&report, md) {
        eprintln!("{}: cannot write: {e}", report.display());
        return ExitCode::FAILURE;
    }
    let failed = records.iter().filter(|r| r.errors.is_err()).count();
    println!(
        "accuracy: {} runs ({failed} failed) in {:.0} s; report {}",
        records.len(),
        start.elapsed().as_secs_f64(),
        report.display()
    );
    // The full sweep reports a configuration that fails (that is one of its findings); the
    // quick subset, which CI runs, holds only configurations that must run.
    if quick && failed > 0 {
        eprintln!("accuracy --quick: {failed} runs failed (see the report)");
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
}

fn write_report(
    problems: &[Problem],
    records: &[Record],
    cost: &[(usize, u64, Usage, Result<(), String>)],
    plots: &Path,
    quick: bool,
    threads: usize,
) -> Result<String, String> {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "<!-- Generated by `cargo xtask accuracy{}`; do not edit by hand. -->\n",
        if quick { " --quick" } else { "" }
    );
    let _ = writeln!(md, "# What accuracy costs in time\n");
    let _ = writeln!(
        md,
        "Each run is a scene run in its own process on {threads} threads (release build), so \
         that its wall time, CPU time (user + system) and peak resident memory are its own; \
         errors are measured against exact solutions exactly as in `docs/validation.md` \
         (volume-weighted L1 over the stated window). The baseline configuration is the \
         1D validation problems' (M4, eta 1.2, SSP-RK3, Courant 0.3, viscosity and \
         conductivity with the Morris & Monaghan switch, on raw particle differences); each \
         other configuration changes one choice. Each problem states its fixed set-up (the \
         3D tube is the validation suite's: glass lattices, held ends, alpha_u = 0.1; the \
         suite's own 3D configuration there is \"van Leer, M6\", at coarser levels than the \
         suite's). Kernels use their usual eta (M6 1.0; Wendland C2 1.3, C4 1.5, C6 1.7). \
         Orders are least-squares slopes of ln(error) against ln(resolution) over all levels. \
         Wall times on a shared 2-core machine scatter by 10-20% between repeats; CPU time \
         is the steadier cost.\n"
    );
    for p in problems {
        let recs: Vec<&Record> = records.iter().filter(|r| r.problem == p.key).collect();
        let _ = writeln!(md, "## {}\n", p.title);
        let _ = writeln!(
            md,
            "Resolution: {}. Measures: {}.\n",
            p.level_name,
            p.measures
                .iter()
                .filter(|m| **m != "-")
                .copied()
                .collect::<Vec<_>>()
                .join(", ")
        );
        let _ = writeln!(md, "{}\n", p.setup);
        let _ = writeln!(
            md,
            "| configuration | level | particles | steps | {} | {} | {} | wall (s) | CPU (s) | peak RSS (MiB) | particle-steps/s | threads |",
            p.measures[0], p.measures[1], p.measures[2]
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|");
        for r in &recs {
            match &r.errors {
                Ok(e) => {
                    let _ = writeln!(
                        md,
                        "| {} | {} | {} | {} | {} | {} | {} | {:.2} | {:.2} | {:.0} | {:.3e} | {} |",
                        r.config,
                        r.level,
                        r.particles,
                        r.steps,
                        fmt_e(e.main),
                        fmt_e(e.more[0]),
                        fmt_e(e.more[1]),
                        r.usage.wall,
                        r.usage.cpu,
                        r.usage.peak_rss_mib,
                        r.particles as f64 * r.steps as f64 / r.usage.wall,
                        r.threads
                    );
                }
                Err(e) => {
                    let _ = writeln!(
                        md,
                        "| {} | {} | - | - | failed: {} | | | | | | | {} |",
                        r.config,
                        r.level,
                        e.replace('|', "/"),
                        r.threads
                    );
                }
            }
        }
        // Orders per configuration.
        let _ = writeln!(md, "\nFitted orders of {} in resolution:\n", p.measures[0]);
        let mut err_series = Vec::new();
        let mut time_series = Vec::new();
        for c in &p.configs {
            let pts: Vec<(f64, f64, f64)> = recs
                .iter()
                .filter(|r| r.config == c.label)
                .filter_map(|r| {
                    r.errors
                        .as_ref()
                        .ok()
                        .map(|e| ((p.resolution)(r.level), e.main, r.usage.wall))
                })
                .filter(|q| q.1.is_finite() && q.1 > 0.0)
                .collect();
            let order = if pts.len() >= 2 {
                let x: Vec<f64> = pts.iter().map(|q| q.0).collect();
                let y: Vec<f64> = pts.iter().map(|q| q.1).collect();
                problems::order(&x, &y)
            } else {
                f64::NAN
            };
            let _ = writeln!(
                md,
                "- {}: {}",
                c.label,
                if order.is_finite() {
                    format!("{order:.2}")
                } else {
                    "-".into()
                }
            );
            err_series.push(Series {
                label: format!(
                    "{} ({})",
                    c.label,
                    if order.is_finite() {
                        format!("{order:.2}")
                    } else {
                        "-".into()
                    }
                ),
                points: pts.iter().map(|q| (q.0, q.1)).collect(),
                style: Style::LineDots,
            });
            time_series.push(Series {
                label: c.label.to_owned(),
                points: pts.iter().map(|q| (q.2, q.1)).collect(),
                style: Style::LineDots,
            });
        }
        // Pareto front of all runs.
        let ok: Vec<(&Record, f64)> = recs
            .iter()
            .filter_map(|r| r.errors.as_ref().ok().map(|e| (*r, e.main)))
            .collect();
        let pts: Vec<(f64, f64)> = ok.iter().map(|(r, e)| (r.usage.wall, *e)).collect();
        let front = pareto(&pts);
        time_series.push(Series {
            label: "Pareto front".into(),
            points: front.iter().map(|&i| pts[i]).collect(),
            style: Style::Front,
        });
        let _ = writeln!(
            md,
            "\nPareto front (no other run is both faster and more accurate), by wall time:\n"
        );
        for &i in &front {
            let (r, e) = ok[i];
            let _ = writeln!(
                md,
                "- {} at level {}: {} = {}, {:.2} s",
                r.config,
                r.level,
                p.measures[0],
                fmt_e(e),
                r.usage.wall
            );
        }
        let _ = writeln!(md, "\n{}\n", recommendation(p, &ok, &front));
        let rk3 = [RK3.label, BASE.label]
            .into_iter()
            .find(|l| p.configs.iter().any(|c| c.label == *l));
        for (a, b, what) in [
            (rk3, Some(LEAPFROG.label), "SSP-RK3 against the leapfrog"),
            (
                Some(LEAPFROG.label),
                Some(LEAPFROG_BINS.label),
                "Global against individual time steps (leapfrog)",
            ),
        ] {
            let (Some(a), Some(b)) = (a, b) else { continue };
            if let Some(text) = equal_error_cpu(p, &recs, a, b) {
                let _ = writeln!(md, "{what}, at equal {}:\n\n{text}", p.measures[0]);
            }
        }
        let file = format!("{}_cost.png", p.key);
        figure(
            &plots.join(&file),
            &[
                Panel {
                    title: format!("{}: error against wall time", p.key),
                    x_label: "wall time (s)".into(),
                    y_label: p.measures[0].into(),
                    log_y: true,
                    log_x: true,
                    series: time_series,
                },
                Panel {
                    title: format!("{}: error against resolution", p.key),
                    x_label: p.level_name.into(),
                    y_label: p.measures[0].into(),
                    log_y: true,
                    log_x: true,
                    series: err_series,
                },
            ],
        )?;
        let rel = if quick {
            format!("plots/{file}")
        } else {
            format!("accuracy/{file}")
        };
        let _ = writeln!(md, "![{file}]({rel})\n");
    }
    if !cost.is_empty() {
        let _ = writeln!(md, "## Cost per particle, 3D\n");
        let _ = writeln!(
            md,
            "A periodic unit box of ideal gas (n = 1, P = 1, v = (0.3, 0.2, 0), lattice \
             perturbed by 0.1 spacings), M6 (about 113 neighbours), full dissipation, SSP-RK3 \
             at Courant 0.3, on Minkowski, on {threads} threads. The runs include set-up (the \
             first h-N iterations from lattice guesses, the first list build) and output, so \
             time per particle-step here is an upper bound of the stepping cost; the criterion \
             benches (`docs/benchmarks.md`) time the passes alone. Bytes per particle are the \
             process's peak resident memory over the particle count.\n"
        );
        let _ = writeln!(
            md,
            "| particles | steps | wall (s) | CPU (s) | peak RSS (MiB) | bytes per particle | CPU us per particle-step |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|");
        for (n, steps, u, r) in cost {
            match r {
                Ok(()) => {
                    let _ = writeln!(
                        md,
                        "| {n} | {steps} | {:.1} | {:.1} | {:.0} | {:.0} | {:.1} |",
                        u.wall,
                        u.cpu,
                        u.peak_rss_mib,
                        u.peak_rss_mib * 1024.0 * 1024.0 / *n as f64,
                        u.cpu / (*n as f64 * *steps as f64) * 1e6
                    );
                }
                Err(e) => {
                    let _ = writeln!(
                        md,
                        "| {n} | {steps} | failed: {} | | | | |",
                        e.replace('|', "/")
                    );
                }
            }
        }
        let _ = writeln!(md);
    }
    Ok(md)
}

/// CPU time each of two configurations needs for the same error: for every level of `a`, the
/// CPU time at which `b` reaches `a`'s error, interpolated linearly in ln(CPU) against
/// ln(error) between the two of `b`'s runs whose errors bracket it. `None` when either
/// configuration is not in the problem or has fewer than two runs.
fn equal_error_cpu(p: &Problem, recs: &[&Record], a: &str, b: &str) -> Option<String> {
    let pts = |label: &str| -> Vec<(f64, f64, f64)> {
        recs.iter()
            .filter(|r| r.config == label)
            .filter_map(|r| {
                r.errors
                    .as_ref()
                    .ok()
                    .map(|e| (r.level, e.main, r.usage.cpu))
            })
            .filter(|q| q.1.is_finite() && q.1 > 0.0 && q.2 > 0.0)
            .collect()
    };
    let (pa, pb) = (pts(a), pts(b));
    if pa.len() < 2 || pb.len() < 2 {
        return None;
    }
    let mut out = String::new();
    let mut ratios = Vec::new();
    for &(level, err, cpu) in &pa {
        let at = pb.windows(2).find_map(|w| {
            let (lo, hi) = (w[0].1.min(w[1].1), w[0].1.max(w[1].1));
            (err >= lo && err <= hi && hi > lo).then(|| {
                let s = (err.ln() - w[0].1.ln()) / (w[1].1.ln() - w[0].1.ln());
                (w[0].2.ln() + s * (w[1].2.ln() - w[0].2.ln())).exp()
            })
        });
        match at {
            Some(cb) => {
                ratios.push(cb / cpu);
                let _ = writeln!(
                    out,
                    "- {a} at level {level}: {} = {} in {cpu:.2} CPU s; {b} reaches it in \
                     {cb:.2} CPU s ({:.2} times)",
                    p.measures[0],
                    fmt_e(err),
                    cb / cpu
                );
            }
            None => {
                let _ = writeln!(
                    out,
                    "- {a} at level {level}: {} = {} in {cpu:.2} CPU s; outside the range of \
                     {b}'s errors",
                    p.measures[0],
                    fmt_e(err)
                );
            }
        }
    }
    if !ratios.is_empty() {
        let g = (ratios.iter().map(|r| r.ln()).sum::<f64>() / ratios.len() as f64).exp();
        let _ = writeln!(
            out,
            "\nGeometric mean of the CPU ratio ({b} / {a}): {g:.2}: {} gives the lower \
             error per CPU second here.\n",
            if g < 1.0 { b } else { a }
        );
    } else {
        out.push('\n');
    }
    Some(out)
}

/// A recommendation drawn from the front: the configuration that gives the lowest error, the
/// one on the front most often, and what the cheapest run buys.
fn recommendation(p: &Problem, ok: &[(&Record, f64)], front: &[usize]) -> String {
    let Some(&best) = front.last() else {
        return "No run completed.".into();
    };
    let mut counts: Vec<(&str, usize)> = Vec::new();
    for &i in front {
        let c = ok[i].0.config;
        match counts.iter_mut().find(|x| x.0 == c) {
            Some(x) => x.1 += 1,
            None => counts.push((c, 1)),
        }
    }
    counts.sort_by_key(|c| std::cmp::Reverse(c.1));
    let (br, be) = ok[best];
    let (fr, fe) = ok[front[0]];
    format!(
        "**Recommendation** (from the front): the most accurate run is {} at level {} \
         ({} = {}, {:.2} s); the configuration on the front most often is {} ({} of {} \
         points); the cheapest run, {} at level {}, gives {} in {:.2} s. To reach an error \
         between these, pick the front point just below it.",
        br.config,
        br.level,
        p.measures[0],
        fmt_e(be),
        br.usage.wall,
        counts[0].0,
        counts[0].1,
        front.len(),
        fr.config,
        fr.level,
        fmt_e(fe),
        fr.usage.wall
    )
}
