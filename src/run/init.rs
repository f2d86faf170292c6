//! The fluid's evolved variables at the start: baryon-number calibration, h, S_i and e from
//! the seeds' primitive states; fluid snapshots.

use super::*;
use grsph_io::scene::FluidState;

/// Most passes of the per-particle baryon-number calibration, and its tolerance on the
/// relative density error of every particle.
pub(super) const CALIBRATION_PASSES: usize = 100;
pub(super) const CALIBRATION_TOL: f64 = 1e-6;

/// Evolved variables from the seeds' primitive states at the summed densities:
/// n = N / (sqrt(gamma) W), then S_i and e from eqs. (26) and (32).
pub(super) fn init_fluid<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize>(
    sys: &mut Sph<M, K, E, Dm, D>,
    st: &mut State,
    seeds: &[Seed],
    t: f64,
    scene: &Scene,
) -> Result<(), RunError> {
    for (a, s) in seeds.iter().enumerate() {
        st.alpha_av[a] = scene.effects.alpha_max;
        let ev = [t, s.x[0], s.x[1], s.x[2]];
        check_particle(&sys.metric, &ev, a)?;
    }
    // The baryon numbers are calibrated on the undisplaced lattice (below), then the particles
    // are moved to their displaced positions (if a generator perturbs them).
    let place = |st: &mut State, displaced: bool| {
        for (a, s) in seeds.iter().enumerate() {
            for k in 0..3 {
                st.x[k][a] = if displaced { s.x[k] } else { s.lattice[k] };
            }
        }
    };
    place(st, false);
    sys.wrap_positions(st);
    // Start the h iteration from each particle's nominal h = eta (nu / N)^(1/D), N = sqrt(gamma)
    // W n: states of very different density (a Riemann problem's two sides) then need no
    // search-radius growth, which a narrow periodic box cannot accommodate.
    for (a, s) in seeds.iter().enumerate() {
        let ev = [t, st.x[0][a], st.x[1][a], st.x[2][a]];
        let w = eulerian(&sys.metric, &ev, s.state.v, a).map_or(1.0, |r| r.1);
        let n_comp = s.state.n * sys.metric.split(&ev).sqrt_gamma * w;
        sys.derived.h[a] = sys.params.eta * (sys.nu[a] / n_comp).powf(1.0 / D as f64);
    }
    sys.density(st)
        .map_err(|e| RunError::Setup(e.to_string()))?;
    // The kernel sum over a lattice differs from nu / V by the kernel's discretisation bias
    // (about 0.2% for M4 at eta = 1.2 in 1D), the same factor in every uniform region. Scaling
    // all baryon numbers by the median ratio of the target N = sqrt(gamma) W n to the summed
    // one makes uniform states start at the scene's n (h is unchanged by a common factor).
    // On the undisplaced lattice: a random displacement raises the kernel sum (by 0.8% in the
    // 3D shock tube at displacement 0.2), a bias that goes as the particles settle, while nu
    // times the particle number over the volume, the density the fluid settles to, does not
    // change; calibrated on the displaced positions, the settled state would be 0.8% thin.
    let mut ratio: Vec<f64> = seeds
        .iter()
        .enumerate()
        .map(|(a, s)| {
            let ev = [t, st.x[0][a], st.x[1][a], st.x[2][a]];
            let w = eulerian(&sys.metric, &ev, s.state.v, a).map_or(1.0, |r| r.1);
            s.state.n * sys.metric.split(&ev).sqrt_gamma * w / sys.derived.n_comp[a]
        })
        .collect();
    ratio.sort_by(f64::total_cmp);
    let f = ratio[ratio.len() / 2];
    if f.is_finite() && f > 0.0 && !crate::setup::keeps_baryon_numbers(scene) {
        for nu in &mut sys.nu {
            *nu *= f;
        }
        sys.density(st)
            .map_err(|e| RunError::Setup(e.to_string()))?;
    }
    if crate::setup::calibrates_each_particle(scene) {
        // A smooth target N_a (shear layers: W, hence N = W n, varies across each layer) is met
        // particle by particle: nu_a <- nu_a N_target / N_a, repeated. The kernel sum smooths,
        // so each pass removes most of the smooth part of the error (1.5% -> 0.4% -> 0.17% in
        // the first passes at 32 particles per unit length, 1.6 spacings per layer
        // half-width), the rest going down by about 0.83 a pass (1e-6 after about 30); it stops
        // once every particle is within CALIBRATION_TOL, far below anything the flow would
        // notice (the Kelvin-Helmholtz seed is 1e-2 in v^y).
        let target: Vec<f64> = seeds
            .iter()
            .enumerate()
            .map(|(a, s)| {
                let ev = [t, st.x[0][a], st.x[1][a], st.x[2][a]];
                let w = eulerian(&sys.metric, &ev, s.state.v, a).map_or(1.0, |r| r.1);
                s.state.n * sys.metric.split(&ev).sqrt_gamma * w
            })
            .collect();
        let mut worst = f64::INFINITY;
        for _ in 0..CALIBRATION_PASSES {
            worst = 0.0f64;
            for (a, nu) in sys.nu.iter_mut().enumerate() {
                let r = target[a] / sys.derived.n_comp[a];
                worst = worst.max((r - 1.0).abs());
                *nu *= r;
            }
            sys.density(st)
                .map_err(|e| RunError::Setup(e.to_string()))?;
            if worst < CALIBRATION_TOL {
                break;
            }
        }
        if !(worst < CALIBRATION_TOL) {
            return Err(RunError::Setup(format!(
                "the per-particle baryon-number calibration did not converge in \
                 {CALIBRATION_PASSES} passes (largest relative density error {worst:.2e}): the \
                 requested profile varies too fast for the kernel (particles.width, \
                 particles.spacing)"
            )));
        }
    }
    if seeds.iter().any(|s| {
        s.x.iter()
            .zip(&s.lattice)
            .any(|(p, q)| p.to_bits() != q.to_bits())
    }) {
        place(st, true);
        sys.wrap_positions(st);
        sys.density(st)
            .map_err(|e| RunError::Setup(e.to_string()))?;
    }
    for (a, s) in seeds.iter().enumerate() {
        let ev = [t, st.x[0][a], st.x[1][a], st.x[2][a]];
        let split = sys.metric.split(&ev);
        let (vel, w) = eulerian(&sys.metric, &ev, s.state.v, a)?;
        let n = sys.derived.n_comp[a] / (split.sqrt_gamma * w);
        let u = internal_energy(&scene.eos, &s.state, n);
        let c = prim2con_w(&sys.eos, &split, vel, w, n, u);
        for k in 0..3 {
            st.s_dn[k][a] = c.s_dn[k];
        }
        st.e[a] = c.e;
    }
    Ok(())
}

/// The specific internal energy a particle starts with, at its summed rest-frame density `n`:
/// its state's specific entropy at that density. Ideal gas: u = P / ((Gamma - 1) n_s)
/// (n / n_s)^(Gamma - 1), with n_s and P the scene state's, so P / n^Gamma is the state's
/// P_s / n_s^Gamma for every particle; polytrope: u = K n^(Gamma - 1) / (Gamma - 1) (the
/// scene's p is not used). In a uniform state n is n_s to the calibration's accuracy and this
/// is the state's u. Next to a density jump the kernel sum smears n over the kernel's support
/// (the last left particle of Martí & Müller's 10:1 tube sums to about 0.7 n_s): at the state's
/// u those particles would start on a higher adiabat than their side's (by (n_s / n)^(Gamma -
/// 1), 27% there), an entropy excess that SPH conserves and that showed as a hot, thin layer on
/// the left side of the contact (issue 11); at the state's entropy they start on their side's
/// adiabat.
pub(super) fn internal_energy(eos: &EosSpec, state: &FluidState, n: f64) -> f64 {
    match *eos {
        EosSpec::IdealGas { gamma } => {
            state.p / ((gamma - 1.0) * state.n) * (n / state.n).powf(gamma - 1.0)
        }
        EosSpec::Polytrope { k, gamma } => k * n.powf(gamma - 1.0) / (gamma - 1.0),
        EosSpec::Dust => 0.0,
    }
}

pub(super) fn check_particle<M: Metric>(
    metric: &M,
    ev: &[f64; 4],
    a: usize,
) -> Result<(), RunError> {
    metric
        .check_event(ev)
        .map_err(|e| RunError::Setup(format!("particle {a} at {:?}: {e}", &ev[1..])))?;
    if metric.is_inside_horizon(&[ev[1], ev[2], ev[3]], 1.0) {
        return Err(RunError::Setup(format!(
            "particle {a} at {:?} is inside the horizon (r = {} <= r_H = {})",
            &ev[1..],
            metric.radial_coordinate(&[ev[1], ev[2], ev[3]]),
            metric.horizon().map_or(0.0, |h| h.radius)
        )));
    }
    Ok(())
}

pub(super) fn fluid_snapshot<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize>(
    sys: &Sph<M, K, E, Dm, D>,
    st: &State,
) -> Snapshot {
    let d = &sys.derived;
    let n = st.len();
    Snapshot {
        x: (0..n)
            .map(|a| [st.x[0][a], st.x[1][a], st.x[2][a]])
            .collect(),
        v: (0..n)
            .map(|a| [d.v_up[0][a], d.v_up[1][a], d.v_up[2][a]])
            .collect(),
        s: (0..n)
            .map(|a| [st.s_dn[0][a], st.s_dn[1][a], st.s_dn[2][a]])
            .collect(),
        nu: sys.nu.clone(),
        n_comp: d.n_comp.clone(),
        n: d.n.clone(),
        u: d.u.clone(),
        p: d.p.clone(),
        h: d.h.clone(),
        e: st.e.clone(),
        theta: d.theta.clone(),
        alpha_av: st.alpha_av.clone(),
        entropy: (sys.params.thermal == grsph_sph_gr::Thermal::Entropy).then(|| st.entropy.clone()),
        held: sys.held().to_vec(),
        budget: None,
        kernel_support: K::SUPPORT,
        ..Snapshot::default()
    }
}
