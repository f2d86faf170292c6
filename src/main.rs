//! The `grsph` command line: run, check and list scenes, and inspect snapshots.

// `scenes`, `check` and `info` print their results to stdout: that is their output.
#![allow(clippy::print_stdout)]

use clap::{Parser, Subcommand};
use grsph::io::{Scene, Snapshot};
use grsph::run::{RunOptions, run};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

#[derive(Parser)]
#[command(
    name = "grsph",
    version,
    about = "General-relativistic SPH on a given background spacetime (Rosswog 2010)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene file, or a built-in scene by name (default: marti_mueller_1).
    Run {
        /// Scene file (TOML) or built-in scene name.
        scene: Option<String>,
        /// Output folder (default: a folder named after the scene).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// Replace the outputs of an earlier run in the output folder.
        #[arg(long)]
        overwrite: bool,
    },
    /// Validate a scene file without running it.
    Check {
        /// Scene file (TOML) or built-in scene name.
        scene: String,
    },
    /// List the built-in scenes.
    Scenes,
    /// Draw a snapshot as a PNG: a map (slice or projection) in 2D and 3D, a profile in 1D.
    Render {
        /// Snapshot or checkpoint (HDF5).
        snapshot: PathBuf,
        /// Output PNG (default: the snapshot's path with extension .png).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Field: N (computing-frame density; projected: column density), n, p, u, vx, vy, vz,
        /// speed, h, alpha.
        #[arg(long, default_value = "N")]
        field: String,
        /// Line of sight (projection) or slice normal: x, y or z.
        #[arg(long, default_value = "z")]
        axis: String,
        /// Draw a slice through the particles instead of a projection (3D).
        #[arg(long)]
        slice: bool,
        /// Slice position along the axis (default: the centre's coordinate).
        #[arg(long, allow_hyphen_values = true)]
        at: Option<f64>,
        /// Horizontal extent of the view in code units (default: the particles' extent, the
        /// domain's along a periodic axis).
        #[arg(long)]
        width: Option<f64>,
        /// Vertical extent of the view (default: --width if given, else the extent).
        #[arg(long)]
        height: Option<f64>,
        /// Centre of the view, "x,y,z" (default: the centre of the particles' bounding box).
        #[arg(long, allow_hyphen_values = true)]
        centre: Option<String>,
        /// Pixels along the longer side of the map (square pixels).
        #[arg(long, default_value_t = 512)]
        resolution: usize,
        /// Colour scale: auto, log or linear.
        #[arg(long, default_value = "auto")]
        scale: String,
    },
    /// Print a snapshot's metadata and summary statistics.
    Info {
        /// Snapshot or checkpoint (HDF5).
        snapshot: PathBuf,
    },
}

fn load(scene: &str) -> Result<(grsph::io::ValidScene, String), String> {
    if let Some(text) = grsph::scenes::builtin(scene) {
        let s = Scene::from_toml(text, &format!("built-in scene {scene}"))
            .map_err(|e| e.to_string())?;
        return Ok((s, text.to_owned()));
    }
    Scene::from_file(std::path::Path::new(scene)).map_err(|e| e.to_string())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Run {
            scene,
            out,
            threads,
            overwrite,
        } => {
            let name = scene.unwrap_or_else(|| grsph::scenes::BUILTIN[0].0.to_owned());
            let (scene, text) = match load(&name) {
                Ok(s) => s,
                Err(e) => return fail(&e),
            };
            if let Err(e) = grsph::preflight::preflight(&scene, &name) {
                return fail(&e.to_string());
            }
            let out_dir = out.unwrap_or_else(|| PathBuf::from(&scene.name));
            let stop = Arc::new(AtomicBool::new(false));
            let flag = stop.clone();
            if let Err(e) = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst)) {
                eprintln!("grsph: warning: Ctrl-C will not write a checkpoint: {e}");
            }
            let opts = RunOptions {
                out_dir: out_dir.clone(),
                scene_text: text,
                progress: std::io::stderr().is_terminal(),
                stop: Some(stop),
                max_steps: None,
                overwrite,
            };
            // More threads than cores only add contention (results do not depend on the
            // thread count, so the cap changes nothing but speed); it is announced.
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            let threads = threads.map(|t| {
                if t > cores {
                    eprintln!(
                        "grsph: warning: --threads {t} is more than the {cores} cores available; \
                         using {cores}"
                    );
                    cores
                } else {
                    t
                }
            });
            let pool = match rayon::ThreadPoolBuilder::new()
                .num_threads(threads.unwrap_or(0))
                .build()
            {
                Ok(p) => p,
                Err(e) => return fail(&format!("cannot start {threads:?} threads: {e}")),
            };
            eprintln!(
                "grsph: running {} ({}) into {}",
                scene.name,
                scene.description,
                out_dir.display()
            );
            eprintln!(
                "grsph: active passes: {}",
                grsph::run::resolve_passes(&scene)
            );
            match pool.install(|| run(&scene, &opts)) {
                Ok(s) => {
                    eprintln!(
                        "grsph: {} particles, {} steps to t = {}; passes: {}",
                        s.particles, s.steps, s.time, s.passes
                    );
                    eprintln!(
                        "grsph: wrote {} snapshot(s), diagnostics.csv and {} in {}",
                        s.snapshots.len(),
                        s.checkpoint
                            .file_name()
                            .map_or(String::new(), |f| f.to_string_lossy().into_owned()),
                        out_dir.display()
                    );
                    if let Some(last) = s.renders.last() {
                        eprintln!("grsph: picture of the final state: {}", last.display());
                    }
                    if s.retried_steps > 0 {
                        eprintln!(
                            "grsph: {} step(s) failed at their Courant step and were repeated with \
                             halved dt (listed above; the steps taken are in diagnostics.csv)",
                            s.retried_steps
                        );
                    }
                    if s.interrupted {
                        eprintln!(
                            "grsph: interrupted; continue with particles.kind = \"from_snapshot\" on the checkpoint"
                        );
                        return ExitCode::from(130);
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => fail(&format!("{name}: {e}")),
            }
        }
        Command::Check { scene } => match load(&scene) {
            Ok((s, _)) => match grsph::preflight::preflight(&s, &scene) {
                Ok(est) => {
                    println!(
                        "{}: valid ({}, {}D, {}); about {:.0} particles, {:.0} MiB",
                        scene,
                        s.spacetime.name(),
                        s.dimension,
                        s.description,
                        est.particles,
                        est.bytes / (1u64 << 20) as f64
                    );
                    ExitCode::SUCCESS
                }
                Err(e) => fail(&e.to_string()),
            },
            Err(e) => fail(&e),
        },
        Command::Scenes => {
            for (name, text) in grsph::scenes::BUILTIN {
                let desc = Scene::from_toml(text, name)
                    .map(|s| s.into_scene().description)
                    .unwrap_or_default();
                println!("{name:32} {desc}");
            }
            ExitCode::SUCCESS
        }
        Command::Render {
            snapshot,
            out,
            field,
            axis,
            slice,
            at,
            width,
            height,
            centre,
            resolution,
            scale,
        } => {
            let opts = match render_options(
                &field,
                &axis,
                slice,
                at,
                [width, height],
                centre.as_deref(),
                resolution,
                &scale,
            ) {
                Ok(o) => o,
                Err(e) => return fail(&e),
            };
            let snap = match Snapshot::read(&snapshot) {
                Ok(s) => s,
                Err(e) => return fail(&e.to_string()),
            };
            let path = out.unwrap_or_else(|| snapshot.with_extension("png"));
            match grsph::render::render(&snap, &opts, &path) {
                Ok(r) => {
                    println!("{}", r.path.display());
                    ExitCode::SUCCESS
                }
                Err(e) => fail(&format!("{}: {e}", snapshot.display())),
            }
        }
        Command::Info { snapshot } => match Snapshot::read(&snapshot) {
            Ok(s) => {
                println!("{}", snapshot.display());
                println!(
                    "  time {}  step {}  dimension {}  particles {}",
                    s.time,
                    s.step,
                    s.dimension,
                    s.len()
                );
                println!("  spacetime {}  passes {}", s.spacetime, s.passes);
                println!("  checkpoint {}", s.h_guess.is_some());
                for (name, v) in [
                    ("n", &s.n),
                    ("u", &s.u),
                    ("p", &s.p),
                    ("h", &s.h),
                    ("theta", &s.theta),
                ] {
                    let (lo, hi) = v
                        .iter()
                        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                            (a.min(x), b.max(x))
                        });
                    let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
                    println!("  {name:6} min {lo:.6e}  max {hi:.6e}  mean {mean:.6e}");
                }
                let energy: f64 = s.nu.iter().zip(&s.e).map(|(n, e)| n * e).sum();
                println!(
                    "  total baryons {:.12e}  canonical energy {:.12e}",
                    s.nu.iter().sum::<f64>(),
                    energy
                );
                match grsph::compare::against_exact(&s) {
                    Ok(c) => {
                        let rel = c.relative();
                        println!("  exact solution: {}", c.exact);
                        println!(
                            "  against it over {} ({} fluid particles), volume-weighted L1 \
                             (relative L1 in brackets where the exact value is not zero):",
                            c.region, c.particles
                        );
                        // The relative figure is left out where the exact value is zero.
                        let fig = |l1: f64, rel: f64| {
                            if rel.is_finite() {
                                format!("{l1:.4e} ({rel:.3e})")
                            } else {
                                format!("{l1:.4e}")
                            }
                        };
                        let mut line = format!("    n {}", fig(c.l1_n, rel[0]));
                        for k in 0..c.dimension {
                            line += &format!(
                                "  v{} {}",
                                ["x", "y", "z"][k],
                                fig(c.l1_v[k], rel[1 + k])
                            );
                        }
                        line += &format!("  P {}", fig(c.l1_p, rel[4]));
                        println!("{line}");
                    }
                    Err(why) => println!("  exact solution: none ({why})"),
                }
                ExitCode::SUCCESS
            }
            Err(e) => fail(&e.to_string()),
        },
    }
}

/// The render options from the command line, naming the flag and value of a bad one.
fn render_options(
    field: &str,
    axis: &str,
    slice: bool,
    at: Option<f64>,
    [width, height]: [Option<f64>; 2],
    centre: Option<&str>,
    resolution: usize,
    scale: &str,
) -> Result<grsph::render::RenderOptions, String> {
    use grsph::render::{Mode, RenderOptions, Scale};
    let field = field.parse().map_err(|e| format!("--{e}"))?;
    let axis = match axis {
        "x" => 0,
        "y" => 1,
        "z" => 2,
        _ => return Err(format!("--axis = {axis:?} is unknown; choose x, y or z")),
    };
    let scale = match scale {
        "auto" => Scale::Auto,
        "log" => Scale::Log,
        "linear" => Scale::Linear,
        _ => {
            return Err(format!(
                "--scale = {scale:?} is unknown; choose auto, log or linear"
            ));
        }
    };
    let centre = match centre {
        None => None,
        Some(text) => {
            let parts: Vec<Result<f64, _>> = text.split(',').map(|p| p.trim().parse()).collect();
            match parts.as_slice() {
                [Ok(x), Ok(y), Ok(z)] => Some([*x, *y, *z]),
                _ => {
                    return Err(format!(
                        "--centre = {text:?} is invalid: give three numbers \"x,y,z\""
                    ));
                }
            }
        }
    };
    Ok(RenderOptions {
        field,
        axis,
        mode: if slice { Mode::Slice } else { Mode::Projection },
        width,
        height,
        centre,
        at,
        resolution,
        scale,
    })
}

fn fail(message: &str) -> ExitCode {
    eprintln!("grsph: error: {message}");
    ExitCode::from(2)
}
