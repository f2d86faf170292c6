//! Pictures (issue 15): `grsph render` maps interpolate with the run's kernel (the column
//! density of a uniform box, slices equal to the density sum), do not depend on the thread
//! count, draw 1D snapshots as profiles, refuse bad options naming them; a run with
//! `output.render = true` writes a PNG beside every snapshot.

use crate::common;

use common::BOX;
use grsph::io::{Scene, Snapshot};
use grsph::kernel::{CubicSpline, Kernel};
use grsph::render::{Field, Mode, RenderOptions, map, render};
use grsph::run::{RunOptions, run};
use std::path::Path;
use std::process::Command;

fn dir(name: &str) -> common::Scratch {
    common::Scratch::new("grsph-render", name)
}

fn run_scene(text: &str, out: &Path, max_steps: Option<u64>) -> grsph::run::RunSummary {
    let scene = Scene::from_toml(text, "test scene").unwrap();
    run(
        &scene,
        &RunOptions {
            out_dir: out.to_owned(),
            scene_text: text.to_owned(),
            max_steps,
            overwrite: true,
            ..RunOptions::default()
        },
    )
    .unwrap()
}

fn box_snapshot() -> Snapshot {
    let d = dir("box");
    let s = run_scene(BOX, &d, Some(0));
    Snapshot::read(&s.snapshots[0]).unwrap()
}

fn png_size(path: &Path) -> (u32, u32) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let reader = decoder.read_info().unwrap();
    let info = reader.info();
    (info.width, info.height)
}

#[test]
fn the_projection_of_a_uniform_box_is_its_column_density() {
    let snap = box_snapshot();
    let opts = RenderOptions {
        width: Some(1.0),
        centre: Some([0.5, 0.5, 0.5]),
        resolution: 256,
        ..RenderOptions::default()
    };
    let out = dir("box-png");
    std::fs::create_dir_all(&out).unwrap();
    let r = render(&snap, &opts, &out.join("box.png")).unwrap();
    let m = r.map.unwrap();
    assert_eq!((m.nx, m.ny, m.values.len()), (256, 256, 256 * 256));
    // The map in margins: title, axes and colour bar, at least 560 pixels wide.
    assert_eq!(png_size(&r.path), (560, 256 + 125));
    // Each particle's kernel integrated along z and over the periodic plane carries its nu, so
    // the mean over whole lattice periods (256 pixels = 16 periods of 16 samples) is
    // sum(nu) / area exactly, up to the tabulated kernel's interpolation error (1e-6).
    let known: f64 = snap.nu.iter().sum::<f64>() / 1.0;
    let mean = m.values.iter().sum::<f64>() / m.values.len() as f64;
    assert!(
        (mean / known - 1.0).abs() < 1e-6,
        "mean {mean} against {known}"
    );
    // The set-up calibrates nu so that the kernel sum N is the state's n = 2, and on a cubic
    // lattice that sum is nu / dx^3 times the lattice sum of W dx^3 (0.08% above 1 for M4 at
    // h = 1.2 dx): so sum(nu) / area = 2 L / lattice sum, computed here independently.
    let (dx, h) = (0.0625, snap.h[0]);
    let mut lattice = 0.0;
    for i in -3i32..=3 {
        for j in -3i32..=3 {
            for k in -3i32..=3 {
                let r = dx * f64::from(i * i + j * j + k * k).sqrt();
                lattice += CubicSpline.w::<3>(r, h) * dx.powi(3);
            }
        }
    }
    assert!(
        (known * lattice / 2.0 - 1.0).abs() < 1e-9,
        "column {known}, lattice sum {lattice}"
    );
    // Pixel by pixel the map is the 2D lattice sum of the projected M4 kernel at h = 1.2 dx:
    // a ripple of +-0.25% (yt's projection of the same box: +-0.2%); 1% fails if the kernel
    // or its support were wrong (holes between the columns).
    let (lo, hi) = m
        .values
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
    assert!((hi - lo) / known < 1e-2, "ripple {lo}..{hi}");
}

#[test]
fn a_slice_through_a_lattice_layer_is_the_density_sum_at_the_particles() {
    let snap = box_snapshot();
    // Pixel centres at (i + 1/2) / 16 coincide with the particles of the layer z = 8.5 / 16.
    let at = 8.5 * 0.0625;
    let m = map(
        &snap,
        &RenderOptions {
            mode: Mode::Slice,
            width: Some(1.0),
            centre: Some([0.5, 0.5, 0.5]),
            at: Some(at),
            resolution: 16,
            ..RenderOptions::default()
        },
    )
    .unwrap();
    let mut checked = 0;
    for (j, x) in snap.x.iter().enumerate() {
        if x[2].to_bits() != at.to_bits() {
            continue;
        }
        let (col, row) = ((x[0] / 0.0625) as usize, (x[1] / 0.0625) as usize);
        let v = m.values[row * 16 + col];
        // The slice sums nu W with each neighbour's own h (all equal here) through a table:
        // equal to the run's density sum N to the table's interpolation error (1e-6).
        assert!(
            (v / snap.n_comp[j] - 1.0).abs() < 1e-6,
            "particle {j}: slice {v}, N {}",
            snap.n_comp[j]
        );
        checked += 1;
    }
    assert_eq!(checked, 256);
    // Other fields are SPH interpolants: the pressure of a uniform state is P times the
    // kernel sum of the volumes nu / N, which is 1 to the same accuracy at the particles.
    let p = map(
        &snap,
        &RenderOptions {
            field: Field::Pressure,
            mode: Mode::Slice,
            width: Some(1.0),
            centre: Some([0.5, 0.5, 0.5]),
            at: Some(at),
            resolution: 16,
            ..RenderOptions::default()
        },
    )
    .unwrap();
    let p0 = snap.p[0];
    for v in &p.values {
        assert!((v / p0 - 1.0).abs() < 1e-6, "{v} against {p0}");
    }
}

#[test]
fn maps_do_not_depend_on_the_thread_count() {
    let snap = box_snapshot();
    let opts = RenderOptions {
        width: Some(0.7),
        centre: Some([0.4, 0.55, 0.5]),
        resolution: 97,
        ..RenderOptions::default()
    };
    let on = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| map(&snap, &opts).unwrap().values)
    };
    let (one, two) = (on(1), on(2));
    assert!(
        one.iter()
            .zip(&two)
            .all(|(a, b)| a.to_bits() == b.to_bits())
    );
}

#[test]
fn bad_render_options_are_refused_by_name() {
    let snap = box_snapshot();
    let err = |o: RenderOptions| map(&snap, &o).unwrap_err().to_string();
    let e = err(RenderOptions {
        resolution: 0,
        ..RenderOptions::default()
    });
    assert!(e.contains("resolution = 0"), "{e}");
    let e = err(RenderOptions {
        width: Some(-1.0),
        ..RenderOptions::default()
    });
    assert!(e.contains("width = -1"), "{e}");
    // A view away from every particle has no data to colour.
    let out = dir("far");
    std::fs::create_dir_all(&out).unwrap();
    let e = render(
        &snap,
        &RenderOptions {
            field: Field::Pressure,
            centre: Some([50.0, 50.0, 50.0]),
            width: Some(1.0),
            ..RenderOptions::default()
        },
        &out.join("far.png"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("no pixel"), "{e}");
    assert!(!out.join("far.png").exists());
}

#[test]
fn the_command_line_renders_and_names_bad_flags() {
    let d = dir("cli");
    let s = run_scene(BOX, &d, Some(0));
    let exe = env!("CARGO_BIN_EXE_grsph");
    let out = Command::new(exe)
        .args([
            "render",
            s.snapshots[0].to_str().unwrap(),
            "--resolution",
            "64",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let png = s.snapshots[0].with_extension("png");
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        png.to_str().unwrap()
    );
    // A 64 x 64 map in margins (title, axes, a colour bar at least 200 pixels tall).
    assert_eq!(png_size(&png), (560, 70 + 200 + 55));
    for (flag, value, expect) in [
        ("--field", "q", "--field = \"q\" is unknown"),
        ("--axis", "w", "--axis = \"w\" is unknown"),
        ("--scale", "cubic", "--scale = \"cubic\" is unknown"),
        ("--centre", "1,2", "--centre = \"1,2\" is invalid"),
    ] {
        let out = Command::new(exe)
            .args(["render", s.snapshots[0].to_str().unwrap(), flag, value])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{flag}: {err}");
        assert!(err.contains(expect), "{flag}: {err}");
    }
    // A missing snapshot is named.
    let out = Command::new(exe)
        .args(["render", "/nonexistent/snapshot.h5"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/snapshot.h5"));
}

#[test]
fn a_1d_run_with_render_draws_a_profile_beside_every_snapshot() {
    let text = grsph::scenes::builtin("marti_mueller_1")
        .unwrap()
        .replace("count_left = 500", "count_left = 100")
        .replace("end_time = 0.4", "end_time = 0.2");
    let d = dir("mm1");
    let s = run_scene(&text, &d, None);
    assert_eq!(s.snapshots.len(), 3);
    assert_eq!(s.renders.len(), 3);
    for (h5, png) in s.snapshots.iter().zip(&s.renders) {
        assert_eq!(*png, h5.with_extension("png"));
        assert_eq!(png_size(png), (900, 960));
    }
    // --overwrite removes the previous run's pictures with its snapshots.
    let quiet = text.replace("render = true", "render = false");
    let s2 = run_scene(&quiet, &d, None);
    assert!(s2.renders.is_empty());
    assert!(s.renders.iter().all(|p| !p.exists()));
}

#[test]
fn dust_and_1d_maps_are_refused_with_the_reason() {
    let text = grsph::scenes::builtin("circular_orbit_kerr").unwrap();
    let d = dir("dust");
    let s = run_scene(text, &d, Some(0));
    let snap = Snapshot::read(&s.snapshots[0]).unwrap();
    let e = map(&snap, &RenderOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("dust"), "{e}");
    let text = grsph::scenes::builtin("marti_mueller_1").unwrap();
    let d = dir("mm1-map");
    let s = run_scene(text, &d, Some(0));
    let snap = Snapshot::read(&s.snapshots[0]).unwrap();
    let e = map(&snap, &RenderOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("1D"), "{e}");
}
