//! Snapshots that yt opens unmodified as SPH data (GADGET-HDF5 layout, issue 15): a uniform
//! periodic box loaded with `yt.load` has grsph's particle count, positions, densities and
//! support radii, and yt's SPH projection of its density gives the known column density.
//! yt is installed by the project's test set-up (`cargo xtask ci`), like h5py.

use crate::common;

use common::BOX;
use grsph::io::Scene;
use grsph::run::{RunOptions, run};
use std::process::Command;

#[test]
fn yt_loads_a_snapshot_as_sph_data_and_projects_the_column_density() {
    let dir = std::env::temp_dir().join(format!("grsph-yt-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let scene = Scene::from_toml(BOX, "box").unwrap();
    let s = run(
        &scene,
        &RunOptions {
            out_dir: dir.clone(),
            scene_text: BOX.to_owned(),
            max_steps: Some(1),
            overwrite: true,
            ..RunOptions::default()
        },
    )
    .unwrap();
    let snap = &s.snapshots[0];
    let png = dir.join("projection.png");
    // The column density through the box is N L = 2 (N = n at rest). yt's SPH projection sums
    // each particle's kernel integrated along z, so it is exact up to the 2D lattice sum of the
    // M4 kernel at h = 1.2 dx: measured 0.08% low on average with a +-0.2% ripple; the bounds
    // (0.3% and 1% peak to peak) fail if SmoothingLength were h instead of the support radius
    // 2h (holes between the columns) or if Masses / Density were not the particle volume.
    let script = format!(
        r#"
import sys, h5py, numpy as np, yt
path = r"{snap}"
f = h5py.File(path, "r")
n = int(f.attrs["n_particles"])
hd = f["Header"].attrs
assert "Code" not in hd, "a Code attribute would select another yt frontend"
bbox = np.array([hd["grsph_bounding_box_lo"], hd["grsph_bounding_box_hi"]]).T
ds = yt.load(path, bounding_box=bbox, kernel_name="cubic",
             unit_base={{"length": (1.0, "cm"), "mass": (1.0, "g"), "velocity": (1.0, "cm/s")}})
assert type(ds).__name__ == "GadgetHDF5Dataset", type(ds)
ad = ds.all_data()
ids = np.array(ad["PartType0", "ParticleIDs"]).astype(np.uint64)
order = np.argsort(ids)
own = np.argsort(f["id"][:])
assert len(ids) == n, (len(ids), n)
x = np.array(ad["PartType0", "Coordinates"])[order]
assert np.array_equal(x, f["x"][:][own]), "positions differ"
rho = np.array(ad["PartType0", "Density"])[order]
assert np.array_equal(rho, f["n_comp"][:][own]), "densities differ"
hsml = np.array(ad["PartType0", "SmoothingLength"])[order]
assert np.array_equal(hsml, 2.0 * f["h"][:][own]), "SmoothingLength is not the M4 support 2h"
assert abs(float(ds.current_time.v) - float(f.attrs["time"])) == 0.0
proj = ds.proj(("gas", "density"), "z")
img = np.array(proj.to_frb((0.5, "cm"), 50, center=[0.5, 0.5, 0.5])["gas", "density"])
mean, ripple = img.mean(), img.max() - img.min()
print("column density mean", mean, "peak to peak", ripple)
assert abs(mean - 2.0) < 0.003 * 2.0, mean
assert ripple < 0.01 * 2.0, ripple
p = yt.ProjectionPlot(ds, "z", ("gas", "density"), center=[0.5, 0.5, 0.5], width=(1.0, "cm"))
p.save(r"{png}")
print("ok")
"#,
        snap = snap.display(),
        png = png.display()
    );
    let out = Command::new("python3")
        .arg("-c")
        .arg(&script)
        .output()
        .expect("python3 runs (yt is installed by cargo xtask ci)");
    assert!(
        out.status.success(),
        "yt check failed: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(png.exists(), "yt wrote the projection plot");
    let _ = std::fs::remove_dir_all(&dir);
}
