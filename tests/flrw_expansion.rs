//! The d_t g term of eq. (39): a uniform ideal gas at rest in comoving coordinates on flat FLRW
//! (a = (t/t0)^p) must cool adiabatically, de/dt = du/dt = -3 H P / n with H = p / t
//! (first law with n ~ a^-3), while the pair terms vanish by symmetry and S stays zero. On a
//! periodic uniform lattice every particle is equivalent, so this holds to round-off.

use grsph::kernel::QuinticSpline;
use grsph::metric::Flrw;
use grsph::neighbors::BoxDomain;
use grsph::sph::{FullDissipation, IdealGas, Sph, SphParams, State};

#[test]
fn uniform_gas_on_flrw_cools_adiabatically() {
    let (t0, p_exp, gamma) = (1.0, 2.0 / 3.0, 5.0 / 3.0);
    let flrw = Flrw::new(t0, p_exp).unwrap();
    let side = 8;
    let n = side * side * side;
    let dx = 1.0 / side as f64;
    let mut st = State::zeros(n);
    for i in 0..n {
        let idx = [i % side, (i / side) % side, i / (side * side)];
        for k in 0..3 {
            st.x[k][i] = (idx[k] as f64 + 0.5) * dx;
        }
    }
    let params = SphParams {
        eta: 1.0,
        ..SphParams::default()
    };
    let dom = BoxDomain::new([0.0; 3], [1.0; 3], [true; 3]);
    let nu = 1.0 / n as f64;
    let mut sys = Sph::<_, _, _, FullDissipation, 3>::new(
        flrw,
        QuinticSpline,
        IdealGas { gamma },
        params,
        dom,
        vec![nu; n],
        dx,
    )
    .unwrap();
    let u = 0.3;
    // At rest: Theta = 1 / alpha = 1, so e = 1 + u (eq. 32).
    st.e.fill(1.0 + u);
    st.alpha_av.fill(1.0);
    let t = 2.0;
    let mut out = State::zeros(n);
    sys.rhs(t, &st, &mut out).unwrap();
    let d = &sys.derived;
    let hubble = p_exp / t;
    for a in 0..n {
        let expect = -3.0 * hubble * d.p[a] / d.n[a];
        // Round-off of sums over ~110 neighbours of terms of size |expect|.
        assert!(
            (out.e[a] - expect).abs() <= 1e-12 * expect.abs(),
            "particle {a}: de/dt {} vs {expect}",
            out.e[a]
        );
        for k in 0..3 {
            assert!(
                out.s_dn[k][a].abs() <= 1e-12 * expect.abs(),
                "particle {a}: dS_{k}/dt = {}",
                out.s_dn[k][a]
            );
        }
        // N = sqrt(-g) Theta n (eq. 11) with sqrt(-g) = a^3.
        let a3 = flrw.scale_factor(t).powi(3);
        assert!((d.n_comp[a] - a3 * d.n[a]).abs() <= 1e-13 * d.n_comp[a]);
    }
}
