//! Found by the validation suite (issue 5): the particle generators used the scene's rest
//! density n as the computing-frame density N, so a state moving with Lorentz factor W started
//! at n / W (a wall shock at W = 10 had a tenth of its nominal density). Generators now give
//! each particle nu = N V with N = sqrt(gamma) W n (Rosswog 2010, eq. 11), and scale all nu by
//! the lattice's kernel-sum bias so that uniform states start at the scene's n.

use crate::common;

use common::first_snapshot;

#[test]
fn a_moving_uniform_state_starts_at_its_rest_density() {
    for (v, kind) in [(0.0, "minkowski"), (0.9, "minkowski"), (0.995, "minkowski")] {
        let text = format!(
            r#"name = "moving"
dimension = 1
end_time = 1.0
[spacetime]
kind = "{kind}"
[domain]
lo = [0.0]
hi = [1.0]
periodic = [true]
[eos]
kind = "ideal_gas"
gamma = 1.6666666666666667
[particles]
kind = "uniform"
lattice = "cubic"
spacing = 0.01
state = {{ n = 2.5, p = 0.1, v = [{v}, 0.0, 0.0] }}
"#
        );
        let s = first_snapshot(&text, "moving");
        for a in 0..s.len() {
            // A periodic lattice: every particle is equivalent, so the calibrated density is
            // the scene's to round-off of the kernel sum and of W.
            assert!(
                (s.n[a] / 2.5 - 1.0).abs() < 1e-12,
                "v = {v}: n = {}",
                s.n[a]
            );
            assert!(
                (s.p[a] / 0.1 - 1.0).abs() < 1e-11,
                "v = {v}: P = {}",
                s.p[a]
            );
        }
    }
}

#[test]
fn wall_shock_streams_start_at_the_scene_density() {
    let s = first_snapshot(
        grsph::scenes::BUILTIN
            .iter()
            .find(|(n, _)| *n == "wall_shock")
            .unwrap()
            .1,
        "wall",
    );
    // Away from the open ends and from x = 0 (where the two streams' kernels overlap at t = 0)
    // each stream is a uniform lattice at n = 1.
    for a in 0..s.len() {
        let x = s.x[a][0].abs();
        if x > 0.05 && x < 0.9 {
            assert!(
                (s.n[a] - 1.0).abs() < 1e-9,
                "x = {}: n = {}",
                s.x[a][0],
                s.n[a]
            );
        }
    }
}
