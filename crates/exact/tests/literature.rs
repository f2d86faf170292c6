//! The exact solver against the values quoted by Martí & Müller (2003, Living Rev. Relativ. 6,
//! 7, table 5) for their problems 1 and 2, and Rankine-Hugoniot jump conditions checked
//! numerically across the shock.

use grsph_exact::riemann::{State, Wave, solve};

fn st(rho: f64, p: f64, v: f64) -> State {
    State::normal(rho, p, v)
}

/// The literature quotes 4-5 significant digits: agreement to half a unit in the last one.
fn close(x: f64, quoted: f64, digits_after_point: i32) {
    let tol = 0.5 * 10f64.powi(-digits_after_point) + 1e-12;
    assert!((x - quoted).abs() <= tol, "{x} vs quoted {quoted}");
}

#[test]
fn marti_mueller_problem_1() {
    let s = solve(5.0 / 3.0, st(10.0, 40.0 / 3.0, 0.0), st(1.0, 1e-6, 0.0)).unwrap();
    // p* = 1.44794 here. The issue quotes 1.4477; that value is not the crossing of the wave
    // curves for these states: the left rarefaction gives v_L*(1.4477) = 0.71405 (checked
    // independently by quadrature of the Riemann invariant, int c_s d rho / rho), the shock
    // v_R*(1.4477) < v* = 0.71402. v*, the shell density and the shock speed below agree with
    // the quoted values to every digit, and the shock satisfies Rankine-Hugoniot to round-off,
    // so p* is compared at the three decimals of Martí & Müller's 1.448.
    close(s.p_star, 1.448, 3);
    close(s.v_star, 0.7140, 4);
    close(s.n_right_star, 5.071, 3);
    let Wave::Shock { speed } = s.right_wave else {
        panic!("right wave is a shock")
    };
    close(speed, 0.8284, 4);
    assert!(matches!(s.left_wave, Wave::Rarefaction { .. }));
}

#[test]
fn marti_mueller_problem_2() {
    let s = solve(5.0 / 3.0, st(1.0, 1000.0, 0.0), st(1.0, 0.01, 0.0)).unwrap();
    close(s.p_star, 18.597, 3);
    close(s.v_star, 0.9604, 4);
    close(s.n_right_star, 10.42, 2);
    let Wave::Shock { speed } = s.right_wave else {
        panic!("right wave is a shock")
    };
    close(speed, 0.9868, 4);
}

/// Conservation across the shock in its rest frame: the fluxes of baryon number
/// (rho W (v - V_s)), momentum (rho h W^2 v (v - V_s) + p) and energy
/// (rho h W^2 (v - V_s) + p V_s) ... written as jumps of F - V_s U with
/// U = (rho W, rho h W^2 v, rho h W^2 - p), F = (rho W v, rho h W^2 v^2 + p, rho h W^2 v).
#[test]
fn rankine_hugoniot_across_the_shock() {
    for (l, r) in [
        (st(10.0, 40.0 / 3.0, 0.0), st(1.0, 1e-6, 0.0)),
        (st(1.0, 1000.0, 0.0), st(1.0, 0.01, 0.0)),
        (st(1.0, 10.0, 0.5), st(0.5, 1.0, -0.3)),
    ] {
        let g = 5.0 / 3.0;
        let s = solve(g, l, r).unwrap();
        let Wave::Shock { speed } = s.right_wave else {
            panic!("right shock expected")
        };
        let star = st(s.n_right_star, s.p_star, s.v_star);
        // Returns F - V_s U and the sum of the magnitudes of its terms (the round-off scale).
        let fl = |st: &State| {
            let w2 = 1.0 / (1.0 - st.v * st.v);
            let h = 1.0 + g * st.p / ((g - 1.0) * st.n);
            let u = [st.n * w2.sqrt(), st.n * h * w2 * st.v, st.n * h * w2 - st.p];
            let f = [
                st.n * w2.sqrt() * st.v,
                st.n * h * w2 * st.v * st.v + st.p,
                st.n * h * w2 * st.v,
            ];
            let mag = [
                f[0].abs() + (speed * u[0]).abs(),
                (st.n * h * w2 * st.v * st.v).abs() + st.p + (speed * u[1]).abs(),
                f[2].abs() + (speed * st.n * h * w2).abs() + (speed * st.p).abs(),
            ];
            (
                [
                    f[0] - speed * u[0],
                    f[1] - speed * u[1],
                    f[2] - speed * u[2],
                ],
                mag,
            )
        };
        let ((a, ma), (b, mb)) = (fl(&r), fl(&star));
        for k in 0..3 {
            let scale = ma[k] + mb[k];
            // p* is bisected to 1e-15 relative: the jumps vanish to round-off of the terms.
            assert!(
                (a[k] - b[k]).abs() <= 1e-12 * scale,
                "component {k}: {} vs {}",
                a[k],
                b[k]
            );
        }
    }
}

#[test]
fn sampling_is_continuous_through_the_rarefaction() {
    let s = solve(5.0 / 3.0, st(10.0, 40.0 / 3.0, 0.0), st(1.0, 1e-6, 0.0)).unwrap();
    let Wave::Rarefaction { head, tail } = s.left_wave else {
        panic!()
    };
    let before = s.sample(head - 1e-9);
    let after = s.sample(head + 1e-9);
    assert!((before.p - after.p).abs() < 1e-6 * before.p);
    let at_tail = s.sample(tail - 1e-9);
    assert!(
        (at_tail.p - s.p_star).abs() < 1e-6 * s.p_star,
        "{} vs {}",
        at_tail.p,
        s.p_star
    );
    assert!((s.sample(0.5 * (head + tail)).v) > 0.0);
}

#[test]
fn bad_input_is_an_error() {
    let ok = st(1.0, 1.0, 0.0);
    assert!(solve(2.5, ok, ok).is_err());
    assert!(solve(1.4, State { v: 1.0, ..ok }, ok).is_err());
    assert!(solve(1.4, State { n: -1.0, ..ok }, ok).is_err());
}

/// The presets are the problems above: the same states and index, so the same solutions.
#[test]
fn presets_are_the_published_problems() {
    use grsph_exact::riemann::Preset;
    let p1 = Preset::marti_mueller_1().solve().unwrap();
    close(p1.p_star, 1.448, 3);
    close(p1.n_right_star, 5.071, 3);
    let p2 = Preset::marti_mueller_2().solve().unwrap();
    close(p2.p_star, 18.597, 3);
    close(p2.v_star, 0.9604, 4);
    assert_eq!(Preset::marti_mueller_1().t_end.to_bits(), 0.4f64.to_bits());
}
