//! `particles.kind = "star"`: a polytropic star built from its Lane-Emden solution, relaxed in
//! isolation, and placed at rest or on an orbit about the black hole.
//!
//! **Units.** The scene gives the star's mass in solar masses and its radius in solar radii;
//! the code works in G = c = 1 with `mass_unit` solar masses as the unit of mass, so the unit
//! of length is G M_u / c^2 = 1.476625 km x `mass_unit` and the unit of time G M_u / c^3 =
//! 4.925491 us x `mass_unit` (IAU 2015 nominal G M_sun; nominal solar radius 6.957e5 km).
//!
//! **Lattice.** Equal-mass particles on a face-centred cubic lattice in the unit ball, each
//! point moved radially from r_u to the radius r where the star's enclosed-mass fraction is
//! r_u^3 (the ball's volume fraction): the lattice stretched to the profile. The particle
//! count is the lattice's, near `count`.
//!
//! **Relaxation.** On flat space, with self-gravity and no dissipation, each particle is moved
//! by the acceleration of the solver's own forces at rest (pressure and gravity; the state
//! evaluated keeps S_i = 0), in damped dynamics v <- exp(-dt / tau) v + a dt, x <- x + v dt,
//! tau = [`DAMPING_TIME`] dynamical times, for `relax` dynamical times. Each particle keeps its
//! Lane-Emden specific entropy P / rho^Gamma from its mass coordinate (for Gamma = 1 + 1/n
//! every particle has the star's K), so the star relaxes to the equilibrium of its own
//! entropy profile: the Lane-Emden density, up to the kernel's smoothing.
//!
//! **Orbit.** The centre of mass starts on the geodesic of a parabolic (E = 1) equatorial
//! orbit of pericentre r_p = r_t / beta: covariant u_t = -1, u_phi = L with R(r_p) = 0 for
//! R(r) = (E (r^2 + a^2) - a L)^2 - Delta (r^2 + (L - a E)^2) (Boyer-Lindquist r, the
//! Kerr-Schild r), and u_r from the normalisation at the start radius, on the incoming
//! branch. Other orbits (`orbit.eccentricity` < 1, `orbit.inclination` > 0) take their
//! constants E = -u_t, L_z = u_phi = L cos i and Carter's Q = L^2 sin^2 i from the turning
//! points (R(r_p) = 0, and R(r_a) = 0 at the apocentre r_a = r_p (1 + e) / (1 - e) of a bound
//! orbit), put the pericentre on the equatorial plane (Boyer-Lindquist phi = 0, the star
//! moving towards +z), and integrate the geodesic back to the start radius
//! ([`Placement::integrated`]). The relaxed layout is mapped into the hole's frame by x = x_cm + Q^(-1/2) x_rel with
//! Q_ij = gamma_ij + u_i u_j at the centre of mass (the fluid's rest-frame metric on the
//! slice), so that proper rest-frame separations, and with them the rest densities, are the
//! relaxed ones (this mapping is derived here); every particle moves with the centre of mass's
//! coordinate velocity.

use super::Seed;
use super::{Exact, ExactState, Region, not_this};
use crate::RunError;
use grsph_exact::lane_emden::Polytrope;
use grsph_io::scene::{EosSpec, FluidState, ParticlesSpec, Scene, Sense, StarOrbitSpec};
use grsph_kernel::Kernel;
use grsph_metric::{Metric, Minkowski};
use grsph_neighbors::BoxDomain;
use grsph_sph_gr::{Ideal, IdealGas, Sph, SphParams, State};
use rayon::prelude::*;

/// G M_sun / c^2 in km (IAU 2015 nominal solar mass parameter).
pub const KM_PER_SOLAR_MASS: f64 = 1.476_625;
/// G M_sun / c^3 in seconds.
pub const SECONDS_PER_SOLAR_MASS: f64 = 4.925_491e-6;
/// The nominal solar radius in km (IAU 2015).
pub const SOLAR_RADIUS_KM: f64 = 6.957e5;

/// The relaxation's velocity damping time, in dynamical times sqrt(R^3 / (G M)): about
/// critical for the fundamental radial mode (angular frequency of order 1.5-2 per dynamical
/// time for n = 1.5 and 3), so a relaxation of a few dynamical times removes the start-up
/// oscillation.
pub const DAMPING_TIME: f64 = 0.3;

/// The relaxation's Courant number and acceleration-criterion coefficient.
const RELAX_COURANT: f64 = 0.3;

/// A star scene's parameters in code units.
#[derive(Clone, Debug)]
pub struct StarSpec {
    /// The Lane-Emden star in code units (G = 1).
    pub star: Polytrope,
    /// The gas's adiabatic exponent.
    pub gamma: f64,
    /// Requested particle count.
    pub count: usize,
    /// Solar masses per code unit of mass.
    pub mass_unit: f64,
    /// Centre without an orbit.
    pub center: [f64; 3],
    /// Relaxation time in dynamical times.
    pub relax: f64,
    /// The orbit, if any.
    pub orbit: Option<StarOrbitSpec>,
}

impl StarSpec {
    /// The star of a `particles.kind = "star"` scene, or None for any other scene.
    pub fn of(scene: &Scene) -> Option<Result<Self, RunError>> {
        let ParticlesSpec::Star {
            mass,
            radius,
            index,
            count,
            mass_unit,
            center,
            relax,
            orbit,
        } = &scene.particles
        else {
            return None;
        };
        let EosSpec::IdealGas { gamma } = scene.eos else {
            return Some(Err(RunError::Setup(
                "a star needs eos.kind = \"ideal_gas\" (validated)".into(),
            )));
        };
        let m = mass / mass_unit;
        let r = radius * SOLAR_RADIUS_KM / (KM_PER_SOLAR_MASS * mass_unit);
        Some(
            Polytrope::new(*index, m, r, 1.0)
                .map_err(|e| RunError::Setup(format!("particles: the star: {e}")))
                .map(|star| Self {
                    star,
                    gamma,
                    count: *count,
                    mass_unit: *mass_unit,
                    center: *center,
                    relax: relax.unwrap_or(grsph_io::scene::STAR_RELAX_TIMES),
                    orbit: *orbit,
                }),
        )
    }

    /// The code units in physical ones, and the star in code units, for the run's log.
    pub fn describe(&self) -> String {
        let s = &self.star;
        format!(
            "code units G = c = 1, mass unit {mu:.4e} M_sun: length {len:.4e} km, time {time:.4e} s; \
             the star: M = {m:.4e}, R = {r:.4e}, n = {n}, K = {k:.4e}, rho_c = {rho:.4e}, \
             dynamical time sqrt(R^3 / M) = {td:.4e} ({tds:.4e} s)",
            mu = self.mass_unit,
            len = KM_PER_SOLAR_MASS * self.mass_unit,
            time = SECONDS_PER_SOLAR_MASS * self.mass_unit,
            m = s.mass(),
            r = s.radius(),
            n = s.lane_emden().index(),
            k = s.polytropic_constant(),
            rho = s.central_density(),
            td = s.dynamical_time(),
            tds = s.dynamical_time() * SECONDS_PER_SOLAR_MASS * self.mass_unit,
        )
    }

    /// The Lane-Emden specific entropy P / rho^Gamma at radius r of the unrelaxed star.
    fn entropy_at(&self, r: f64) -> f64 {
        let s = &self.star;
        let rho = s.density(r).max(f64::MIN_POSITIVE);
        s.polytropic_constant() * rho.powf(1.0 + 1.0 / s.lane_emden().index() - self.gamma)
    }
}

/// Face-centred cubic points strictly inside the unit ball, about `count` of them, in a fixed
/// order; the origin is a lattice point.
pub fn fcc_ball(count: usize) -> Vec<[f64; 3]> {
    // Four points per cubic cell of side b: 4 / b^3 (4 pi / 3) = count.
    let b = (16.0 * std::f64::consts::PI / (3.0 * count as f64)).cbrt();
    let reach = (1.0 / b).ceil() as i64 + 1;
    let basis = [
        [0.0, 0.0, 0.0],
        [0.5, 0.5, 0.0],
        [0.5, 0.0, 0.5],
        [0.0, 0.5, 0.5],
    ];
    let mut out = Vec::new();
    for i in -reach..=reach {
        for j in -reach..=reach {
            for k in -reach..=reach {
                for o in &basis {
                    let p = [
                        (i as f64 + o[0]) * b,
                        (j as f64 + o[1]) * b,
                        (k as f64 + o[2]) * b,
                    ];
                    if p[0] * p[0] + p[1] * p[1] + p[2] * p[2] < 1.0 {
                        out.push(p);
                    }
                }
            }
        }
    }
    out
}

/// The radius inside which the star holds the mass fraction `f` in [0, 1) (bisection on the
/// monotone enclosed mass, to round-off).
pub fn radius_of_mass_fraction(star: &Polytrope, f: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, star.radius());
    let target = f * star.mass();
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if star.mass_within(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// How well a particle set matches the Lane-Emden profile about its centre of mass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProfileMatch {
    /// Mean rest density of the innermost 1% of particles (at least 8) over the Lane-Emden
    /// density at their radii.
    pub central: f64,
    /// The radius enclosing 90% of the mass over the Lane-Emden one.
    pub r90: f64,
    /// rms of (n - rho_LE(r)) / rho_c over the particles inside 0.8 R.
    pub rms: f64,
}

/// Compares rest densities `n` of particles at `x` (baryon numbers `nu`) with the star.
pub fn profile_match(star: &Polytrope, x: &[[f64; 3]], nu: &[f64], n: &[f64]) -> ProfileMatch {
    let total: f64 = nu.iter().sum();
    let mut com = [0.0; 3];
    for (p, w) in x.iter().zip(nu) {
        for k in 0..3 {
            com[k] += w * p[k] / total;
        }
    }
    let r: Vec<f64> = x
        .iter()
        .map(|p| {
            ((p[0] - com[0]).powi(2) + (p[1] - com[1]).powi(2) + (p[2] - com[2]).powi(2)).sqrt()
        })
        .collect();
    let mut order: Vec<usize> = (0..x.len()).collect();
    order.sort_by(|&a, &b| r[a].total_cmp(&r[b]));
    let inner = (x.len() / 100).max(8).min(x.len());
    let (mut num, mut den) = (0.0, 0.0);
    for &a in &order[..inner] {
        num += n[a];
        den += star.density(r[a]);
    }
    let mut acc = 0.0;
    let mut r90 = f64::NAN;
    for &a in &order {
        acc += nu[a];
        if acc >= 0.9 * total {
            r90 = r[a];
            break;
        }
    }
    let rc = star.central_density();
    let (mut s2, mut cnt) = (0.0, 0usize);
    for a in 0..x.len() {
        if r[a] < 0.8 * star.radius() {
            s2 += ((n[a] - star.density(r[a])) / rc).powi(2);
            cnt += 1;
        }
    }
    ProfileMatch {
        central: num / den,
        r90: r90 / radius_of_mass_fraction(star, 0.9),
        rms: (s2 / cnt.max(1) as f64).sqrt(),
    }
}

/// What the relaxation did.
#[derive(Clone, Copy, Debug)]
pub struct Relaxation {
    /// Steps taken.
    pub steps: usize,
    /// The profile before and after.
    pub before: ProfileMatch,
    /// After.
    pub after: ProfileMatch,
    /// Largest particle speed at the end, in units of sqrt(G M / R).
    pub speed: f64,
}

/// The relaxed star: positions about the centre of mass (flat space), rest densities and
/// specific entropies P / n^Gamma, with the equal baryon number and what the relaxation did.
pub struct RelaxedStar {
    /// Positions relative to the centre of mass.
    pub x: Vec<[f64; 3]>,
    /// Rest densities (SPH sums).
    pub n: Vec<f64>,
    /// Specific entropy P / n^Gamma of each particle.
    pub entropy: Vec<f64>,
    /// Baryon number of every particle.
    pub nu: f64,
    /// What the relaxation did.
    pub relaxation: Relaxation,
}

/// Builds the stretched lattice and relaxes it (see the module text), with the scene's kernel
/// `kernel` at `eta` and self-gravity at opening angle `theta`.
pub fn build<K: Kernel>(
    spec: &StarSpec,
    kernel: K,
    eta: f64,
    theta: f64,
    progress: bool,
) -> Result<RelaxedStar, RunError> {
    let star = &spec.star;
    let big_r = star.radius();
    let unit = fcc_ball(spec.count);
    let x: Vec<[f64; 3]> = unit
        .par_iter()
        .map(|p| {
            let ru2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
            if ru2 == 0.0 {
                return [0.0; 3];
            }
            let ru = ru2.sqrt();
            let r = radius_of_mass_fraction(star, ru2 * ru);
            [p[0] * r / ru, p[1] * r / ru, p[2] * r / ru]
        })
        .collect();
    let count = x.len();
    if count < 64 {
        return Err(RunError::Setup(format!(
            "particles.count = {}: a star needs at least 64 particles (the lattice holds {count})",
            spec.count
        )));
    }
    let nu = star.mass() / count as f64;
    let radius = |p: &[f64; 3]| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    let entropy: Vec<f64> = x.iter().map(|p| spec.entropy_at(radius(p))).collect();
    let mut sys = Sph::<Minkowski, K, IdealGas, Ideal, 3>::new(
        Minkowski,
        kernel,
        IdealGas { gamma: spec.gamma },
        SphParams {
            eta,
            ..SphParams::default()
        },
        BoxDomain::open(),
        vec![nu; count],
        eta * (nu / star.central_density()).cbrt(),
    )
    .map_err(|e| RunError::Setup(format!("star relaxation: {e}")))?;
    sys.set_self_gravity(Some(theta))
        .map_err(|e| RunError::Setup(format!("star relaxation: {e}")))?;
    let rho_floor = 1e-2 * star.central_density();
    for (a, p) in x.iter().enumerate() {
        sys.derived.h[a] = eta * (nu / star.density(radius(p)).max(rho_floor)).cbrt();
    }
    let mut st = State::zeros(count);
    for (a, p) in x.iter().enumerate() {
        for k in 0..3 {
            st.x[k][a] = p[k];
        }
    }
    let gm1 = spec.gamma - 1.0;
    let set_energy = |st: &mut State, n: &[f64]| {
        for a in 0..count {
            st.e[a] = 1.0 + entropy[a] * n[a].powf(gm1) / gm1;
        }
    };
    let fail = |e: grsph_sph_gr::SphError| RunError::Setup(format!("star relaxation: {e}"));
    sys.density(&st).map_err(fail)?;
    let n0 = sys.derived.n_comp.clone();
    set_energy(&mut st, &n0);
    let before = profile_match(star, &x, &sys.nu, &n0);
    let t_dyn = star.dynamical_time();
    let t_end = spec.relax * t_dyn;
    let control = grsph_integrate::TimestepControl::Adaptive {
        courant: RELAX_COURANT,
        accel: RELAX_COURANT,
        max: 0.05 * t_dyn,
    };
    let tau = DAMPING_TIME * t_dyn;
    let mut v = vec![[0.0f64; 3]; count];
    let mut rates = State::zeros(count);
    let (mut t, mut steps) = (0.0, 0usize);
    let mut next_report = 0.1;
    if progress && t_end > 0.0 {
        eprintln!(
            "grsph: relaxing the star ({count} particles) for {} dynamical times: central density \
             {:.4} of Lane-Emden's, r_90 {:.4} of its, rms {:.2e} of rho_c",
            spec.relax, before.central, before.r90, before.rms
        );
    }
    while t < t_end {
        sys.rhs(t, &st, &mut rates).map_err(fail)?;
        let dt = sys.timestep(&rates, &control).min(t_end - t);
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(RunError::Setup(format!(
                "star relaxation: the time step is {dt:e} at t = {t:e} (step {steps})"
            )));
        }
        let damp = (-dt / tau).exp();
        let d = &sys.derived;
        for a in 0..count {
            let inv_h = 1.0 / d.enthalpy[a];
            for k in 0..3 {
                v[a][k] = damp * v[a][k] + rates.s_dn[k][a] * inv_h * dt;
                st.x[k][a] += v[a][k] * dt;
            }
        }
        let n_now = sys.derived.n_comp.clone();
        set_energy(&mut st, &n_now);
        t += dt;
        steps += 1;
        if progress && t >= next_report * t_end {
            eprintln!(
                "grsph: star relaxation {:>3.0}%: step {steps}, t = {:.3} dynamical times",
                100.0 * t / t_end,
                t / t_dyn
            );
            next_report += 0.1;
        }
    }
    // The final densities and entropies at the relaxed positions, about the centre of mass.
    sys.density(&st).map_err(fail)?;
    let n = sys.derived.n_comp.clone();
    let mut com = [0.0; 3];
    for a in 0..count {
        for k in 0..3 {
            com[k] += st.x[k][a] / count as f64;
        }
    }
    let x: Vec<[f64; 3]> = (0..count)
        .map(|a| core::array::from_fn(|k| st.x[k][a] - com[k]))
        .collect();
    let after = profile_match(star, &x, &sys.nu, &n);
    let vesc = (star.mass() / big_r).sqrt();
    let speed = v
        .iter()
        .map(|w| (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt())
        .fold(0.0, f64::max)
        / vesc;
    Ok(RelaxedStar {
        x,
        n,
        entropy,
        nu,
        relaxation: Relaxation {
            steps,
            before,
            after,
            speed,
        },
    })
}

/// Seeds of a star scene on `metric` at time `t0` from a relaxed star.
pub(crate) fn place<M: Metric>(
    spec: &StarSpec,
    relaxed: &RelaxedStar,
    metric: &M,
    hole: Option<(f64, f64)>,
    t0: f64,
) -> Result<(Vec<Seed>, Option<Placement>), RunError> {
    let (center, map, vel, placement) = match (&spec.orbit, hole) {
        (None, _) => (spec.center, identity(), [0.0; 3], None),
        (Some(orbit), Some((mass, spin))) => {
            let p = Placement::new(spec, orbit, mass, spin)?;
            let ev = [t0, p.x[0], p.x[1], p.x[2]];
            let split = metric.split(&ev);
            let mut q = [[0.0; 3]; 3];
            for i in 0..3 {
                for j in 0..3 {
                    q[i][j] = split.gamma_dn[i][j] + p.u_dn[i] * p.u_dn[j];
                }
            }
            // Coordinate velocity v^i = u^i / u^t with u^t = W / alpha, u^i = gamma^ij u_j -
            // u^t beta^i.
            let mut w2 = 1.0;
            for i in 0..3 {
                for j in 0..3 {
                    w2 += split.gamma_up[i][j] * p.u_dn[i] * p.u_dn[j];
                }
            }
            let ut = w2.sqrt() / split.alpha;
            let vel: [f64; 3] = core::array::from_fn(|i| {
                (0..3)
                    .map(|j| split.gamma_up[i][j] * p.u_dn[j])
                    .sum::<f64>()
                    / ut
                    - split.beta_up[i]
            });
            (p.x, inverse_sqrt(&q), vel, Some(p))
        }
        (Some(_), None) => {
            return Err(RunError::Setup(
                "particles.orbit needs a black hole (spacetime.kind = \"kerr_schild\")".into(),
            ));
        }
    };
    let mut seeds = Vec::with_capacity(relaxed.x.len());
    for (a, xr) in relaxed.x.iter().enumerate() {
        let x: [f64; 3] =
            core::array::from_fn(|i| center[i] + (0..3).map(|j| map[i][j] * xr[j]).sum::<f64>());
        let ev = [t0, x[0], x[1], x[2]];
        let split = metric.split(&ev);
        // The Eulerian velocity of the coordinate velocity: V^i = (v^i + beta^i) / alpha.
        let v: [f64; 3] = core::array::from_fn(|i| (vel[i] + split.beta_up[i]) / split.alpha);
        let n = relaxed.n[a];
        seeds.push(Seed {
            x,
            lattice: x,
            nu: relaxed.nu,
            state: FluidState {
                n,
                p: relaxed.entropy[a] * n.powf(spec.gamma),
                v,
            },
            held: false,
        });
    }
    Ok((seeds, placement))
}

fn identity() -> [[f64; 3]; 3] {
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
}

/// Q^(-1/2) of a symmetric positive-definite 3x3 matrix (eigen-decomposition, nalgebra).
fn inverse_sqrt(q: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let m = nalgebra::Matrix3::from_fn(|i, j| q[i][j]);
    let eig = m.symmetric_eigen();
    let d = nalgebra::Matrix3::from_diagonal(&eig.eigenvalues.map(|l| 1.0 / l.sqrt()));
    let r = eig.eigenvectors * d * eig.eigenvectors.transpose();
    core::array::from_fn(|i| core::array::from_fn(|j| r[(i, j)]))
}

/// Where a star on an orbit starts, and its orbit's constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Tidal radius r_t = R (M_hole / M)^(1/3).
    pub tidal_radius: f64,
    /// Pericentre (Boyer-Lindquist r).
    pub pericentre: f64,
    /// Initial position of the centre of mass (Kerr-Schild Cartesian, equatorial plane).
    pub x: [f64; 3],
    /// Its covariant spatial 4-velocity u_i (u_t = -1).
    pub u_dn: [f64; 3],
    /// Specific angular momentum about the spin axis, u_phi = L_z.
    pub angular_momentum: f64,
    /// Specific energy -u_t (1 on a parabolic orbit).
    pub energy: f64,
    /// Carter's constant Q per unit mass squared (0 in the equatorial plane).
    pub carter: f64,
    /// The Kerr-Schild coordinate time from the start to the pericentre passage of the
    /// centre of mass's geodesic.
    pub time_to_pericentre: f64,
}

impl Placement {
    /// The start of the orbit: in closed form for a parabolic equatorial orbit (module text),
    /// else from its geodesic integrated back from pericentre ([`Placement::integrated`]).
    pub fn new(
        spec: &StarSpec,
        orbit: &StarOrbitSpec,
        mass: f64,
        spin: f64,
    ) -> Result<Self, RunError> {
        let s = &spec.star;
        let rt = s.radius() * (mass / s.mass()).cbrt();
        let rp = rt / orbit.beta;
        let r0 = orbit.start * rt;
        let sign = match orbit.sense {
            Sense::Prograde => 1.0,
            Sense::Retrograde => -1.0,
        };
        // The marginally bound orbit (Bardeen, Press & Teukolsky 1972; their equatorial
        // circular-orbit formulae, equation number not checked here), a signed by
        // the sense: a parabolic orbit with a pericentre inside it plunges.
        // The defaults exactly (the closed form holds for them alone).
        #[allow(clippy::float_cmp)]
        let general = orbit.inclination != 0.0 || orbit.eccentricity != 1.0;
        if general {
            return Self::integrated(orbit, mass, spin, rt, rp, r0);
        }
        let a = sign * spin;
        let r_mb = 2.0 * mass - a + 2.0 * (mass * (mass - a)).sqrt();
        if !(rp > r_mb) {
            return Err(RunError::Setup(format!(
                "particles.orbit.beta = {}: the pericentre r_p = r_t / beta = {rp:.4} M lies \
                 inside the marginally bound orbit r_mb = {r_mb:.4} M (r_t = {rt:.4} M): the \
                 star would plunge",
                orbit.beta
            )));
        }
        if !(r0 > rp) {
            return Err(RunError::Setup(format!(
                "particles.orbit.start = {}: the start r = {r0:.4} M must lie outside the \
                 pericentre r_p = {rp:.4} M (start > 1 / beta = {:.4})",
                orbit.start,
                1.0 / orbit.beta
            )));
        }
        // R(r_p) = 0 for E = 1 is A L^2 + B L + C = 0 with the coefficients below; its roots
        // have opposite signs (A < 0 < C outside the horizon): prograde L > 0.
        let (m, e) = (mass, 1.0f64);
        let delta = rp * rp - 2.0 * m * rp + spin * spin;
        let qa = spin * spin - delta;
        let qb = 2.0 * spin * e * (delta - rp * rp - spin * spin);
        let qc = e * e * (rp * rp + spin * spin).powi(2) - delta * (rp * rp + spin * spin * e * e);
        let disc = (qb * qb - 4.0 * qa * qc).sqrt();
        let roots = [(-qb + disc) / (2.0 * qa), (-qb - disc) / (2.0 * qa)];
        let l = if sign > 0.0 {
            roots[0].max(roots[1])
        } else {
            roots[0].min(roots[1])
        };
        // The start on +x of the equatorial plane: Kerr-Schild x^2 + y^2 = r^2 + a^2 at z = 0,
        // with d r / d x^i = x^i / r and d phi / d x^i = (-y, x) / (x^2 + y^2) + a / (r^2 + a^2)
        // x^i / r (phi = atan2(y, x) - atan2(a, r)).
        let x = [(r0 * r0 + spin * spin).sqrt(), 0.0, 0.0];
        let rho2 = x[0] * x[0];
        let dr = [x[0] / r0, 0.0, 0.0];
        let dphi = [spin / (r0 * r0 + spin * spin) * x[0] / r0, x[0] / rho2, 0.0];
        let metric = grsph_metric::KerrSchild::new(mass, spin)
            .map_err(|e| RunError::Setup(e.to_string()))?;
        Ok(Self {
            tidal_radius: rt,
            pericentre: rp,
            x,
            u_dn: [f64::NAN; 3],
            angular_momentum: l,
            energy: 1.0,
            carter: 0.0,
            time_to_pericentre: time_to_pericentre(mass, spin, l, r0, rp),
        }
        .with_radial(&metric, dr, dphi))
    }

    /// Fills u_i = u_r dr + L dphi with u_r from the normalisation on the Kerr-Schild metric at
    /// the start, on the incoming root.
    fn with_radial(
        mut self,
        metric: &grsph_metric::KerrSchild,
        dr: [f64; 3],
        dphi: [f64; 3],
    ) -> Self {
        let split = metric.split(&[0.0, self.x[0], self.x[1], self.x[2]]);
        let (al, b, gu) = (split.alpha, split.beta_up, split.gamma_up);
        // g^tt = -1/alpha^2, g^ti = beta^i / alpha^2, g^ij = gamma^ij - beta^i beta^j / alpha^2.
        let g_ij = |i: usize, j: usize| gu[i][j] - b[i] * b[j] / (al * al);
        let g_ti = |i: usize| b[i] / (al * al);
        let q: [f64; 3] = core::array::from_fn(|i| self.angular_momentum * dphi[i]);
        let e = 1.0;
        let (mut a2, mut a1, mut a0) = (0.0, 0.0, -1.0 / (al * al) * e * e + 1.0);
        for i in 0..3 {
            a1 += -2.0 * e * g_ti(i) * dr[i];
            a0 += -2.0 * e * g_ti(i) * q[i];
            for j in 0..3 {
                a2 += g_ij(i, j) * dr[i] * dr[j];
                a1 += 2.0 * g_ij(i, j) * dr[i] * q[j];
                a0 += g_ij(i, j) * q[i] * q[j];
            }
        }
        let disc = (a1 * a1 - 4.0 * a2 * a0).max(0.0).sqrt();
        // u^i = g^it u_t + g^ij u_j; the incoming root has x . u^spatial < 0.
        let inward = |ur: f64| {
            let u: [f64; 3] = core::array::from_fn(|i| ur * dr[i] + q[i]);
            (0..3)
                .map(|i| {
                    self.x[i] * (-g_ti(i) * e + (0..3).map(|j| g_ij(i, j) * u[j]).sum::<f64>())
                })
                .sum::<f64>()
        };
        let (r1, r2) = ((-a1 + disc) / (2.0 * a2), (-a1 - disc) / (2.0 * a2));
        let ur = if inward(r1) < inward(r2) { r1 } else { r2 };
        self.u_dn = core::array::from_fn(|i| ur * dr[i] + q[i]);
        self
    }
}

impl Placement {
    /// The start of any orbit of the scene's family (parabolic or eccentric, equatorial or
    /// inclined): its constants E, L_z, Q from the turning points ([`orbit_constants`]), the
    /// 4-velocity at pericentre, placed on the equatorial plane at Boyer-Lindquist phi = 0 and
    /// moving towards +z, and the geodesic integrated back in proper time on the Kerr-Schild
    /// metric (classical RK4, steps of 2e-3 r^(3/2) / sqrt(M)) to the start radius r0 on the
    /// incoming branch. The time to pericentre is the Kerr-Schild time this takes.
    pub fn integrated(
        orbit: &StarOrbitSpec,
        mass: f64,
        spin: f64,
        rt: f64,
        rp: f64,
        r0: f64,
    ) -> Result<Self, RunError> {
        let sign = match orbit.sense {
            Sense::Prograde => 1.0,
            Sense::Retrograde => -1.0,
        };
        let cos_i = sign * orbit.inclination.to_radians().cos();
        let ecc = orbit.eccentricity;
        if ecc < 1.0 {
            let ra = rp * (1.0 + ecc) / (1.0 - ecc);
            if !(r0 <= ra) {
                return Err(RunError::Setup(format!(
                    "particles.orbit.start = {}: the start r = {r0:.4} M lies beyond the \
                     apocentre r_a = r_p (1 + e) / (1 - e) = {ra:.4} M of the orbit with \
                     eccentricity {ecc}",
                    orbit.start
                )));
            }
        }
        let c = orbit_constants(mass, spin, rp, ecc, cos_i).map_err(|why| {
            RunError::Setup(format!(
                "particles.orbit (beta {}, eccentricity {ecc}, inclination {} degrees, {:?}): \
                 {why}",
                orbit.beta, orbit.inclination, orbit.sense
            ))
        })?;
        // The radial potential must be positive from just outside r_p to r0: r_p a simple
        // turning point reached from outside, no other turning point on the way in.
        let samples = 2000;
        for k in 1..=samples {
            let r = rp + (r0 - rp) * (f64::from(k) / f64::from(samples)).powi(2);
            if !(radial_potential(mass, spin, c.energy, c.lz, c.q, r) > 0.0) {
                return Err(RunError::Setup(format!(
                    "particles.orbit (beta {}, eccentricity {ecc}, inclination {} degrees): the \
                     geodesic through the pericentre r_p = {rp:.4} M has a turning point at r = \
                     {r:.4} M before the start r0 = {r0:.4} M: the star would not arrive from \
                     r0 (a pericentre inside the orbit family's plunge radius)",
                    orbit.beta, orbit.inclination
                )));
            }
        }
        let metric = grsph_metric::KerrSchild::new(mass, spin)
            .map_err(|e| RunError::Setup(e.to_string()))?;
        // Pericentre at Boyer-Lindquist (r_p, pi/2, 0): Kerr-Schild x + i y = (r + i a) e^(i phi)
        // sin(theta), z = r cos(theta). There d r / d x^i = (x, y, 0) / r, u_phi = x u_y - y u_x,
        // u_theta = -r u_z (d x^i / d theta = (0, 0, -r)); u^r = 0.
        let xp = [rp, spin, 0.0];
        let ev = [0.0, xp[0], xp[1], xp[2]];
        let g_up = metric.g_up(&ev);
        let dr = [xp[0] / rp, xp[1] / rp, 0.0];
        // u^r = dr_i (g^{i t} u_t + g^{i j} u_j) = 0 with u_t = -E: row . (u_x, u_y) = rhs
        // (u_z's coefficient dr_i g^{i z} vanishes by reflection symmetry; kept anyway).
        let uz = c.q.sqrt() / rp;
        let row: [f64; 3] =
            core::array::from_fn(|j| (0..3).map(|i| dr[i] * g_up[i + 1][j + 1]).sum());
        let rhs = (0..3).map(|i| dr[i] * g_up[i + 1][0]).sum::<f64>() * c.energy - row[2] * uz;
        // -a u_x + r_p u_y = L_z and row[0] u_x + row[1] u_y = rhs.
        let det = -spin * row[1] - rp * row[0];
        let ux = (c.lz * row[1] - rp * rhs) / det;
        let uy = (-spin * rhs - row[0] * c.lz) / det;
        let u_dn = [-c.energy, ux, uy, uz];
        let u_up: [f64; 4] = core::array::from_fn(|m| (0..4).map(|n| g_up[m][n] * u_dn[n]).sum());
        let norm: f64 = (0..4).map(|m| u_up[m] * u_dn[m]).sum();
        if !((norm + 1.0).abs() < 1e-9) {
            return Err(RunError::Setup(format!(
                "particles.orbit: the pericentre 4-velocity's norm is {norm} instead of -1 \
                 (E = {}, L_z = {}, Q = {})",
                c.energy, c.lz, c.q
            )));
        }
        let (x0, u0) = integrate_back(&metric, [0.0, xp[0], xp[1], xp[2]], u_up, r0);
        let g_dn = metric.g_dn(&x0);
        let u_dn0: [f64; 4] = core::array::from_fn(|m| (0..4).map(|n| g_dn[m][n] * u0[n]).sum());
        Ok(Self {
            tidal_radius: rt,
            pericentre: rp,
            x: [x0[1], x0[2], x0[3]],
            u_dn: [u_dn0[1], u_dn0[2], u_dn0[3]],
            angular_momentum: c.lz,
            energy: c.energy,
            carter: c.q,
            time_to_pericentre: -x0[0],
        })
    }
}

/// Constants of a Kerr geodesic (per unit rest mass).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitConstants {
    /// E = -u_t.
    pub energy: f64,
    /// L_z = u_phi.
    pub lz: f64,
    /// Carter's constant Q.
    pub q: f64,
}

/// The Boyer-Lindquist radial potential R(r) = (E (r^2 + a^2) - a L_z)^2 - Delta (r^2 +
/// (L_z - a E)^2 + Q) of Carter's equations, (Sigma dr / dtau)^2 = R (Carter 1968).
pub fn radial_potential(m: f64, a: f64, e: f64, lz: f64, q: f64, r: f64) -> f64 {
    let delta = r * r - 2.0 * m * r + a * a;
    (e * (r * r + a * a) - a * lz).powi(2) - delta * (r * r + (lz - a * e).powi(2) + q)
}

/// L > 0 with R(r_p) = 0 at energy `e` for L_z = L cos i, Q = L^2 sin^2 i: R(r_p) = A L^2 +
/// B L + C with A = a^2 cos^2 i - Delta, B = -2 a cos i (P - Delta E), C = P^2 - Delta (r_p^2 +
/// a^2 E^2), P = E (r_p^2 + a^2) (derived here from R). Outside the horizon A < 0; a positive
/// root exists while C > 0.
fn pericentre_l(m: f64, a: f64, e: f64, cos_i: f64, rp: f64) -> Option<f64> {
    let delta = rp * rp - 2.0 * m * rp + a * a;
    let p = e * (rp * rp + a * a);
    let qa = a * a * cos_i * cos_i - delta;
    let qb = -2.0 * a * cos_i * (p - delta * e);
    let qc = p * p - delta * (rp * rp + a * a * e * e);
    let disc = qb * qb - 4.0 * qa * qc;
    if !(qa < 0.0 && disc >= 0.0) {
        return None;
    }
    let l = [
        (-qb + disc.sqrt()) / (2.0 * qa),
        (-qb - disc.sqrt()) / (2.0 * qa),
    ]
    .into_iter()
    .fold(f64::NAN, f64::max);
    (l > 0.0).then_some(l)
}

/// The constants of the geodesic with pericentre `rp`, eccentricity `ecc` (1: parabolic,
/// E = 1; else the apocentre r_a = r_p (1 + e) / (1 - e) is the second root of R, E found by
/// bisection) and cos i = `cos_i` (signed: negative is retrograde), with L_z = L cos i and
/// Q = L^2 sin^2 i.
pub fn orbit_constants(
    m: f64,
    a: f64,
    rp: f64,
    ecc: f64,
    cos_i: f64,
) -> Result<OrbitConstants, String> {
    let sin2 = (1.0 - cos_i * cos_i).max(0.0);
    let of = |e: f64, l: f64| OrbitConstants {
        energy: e,
        lz: l * cos_i,
        q: l * l * sin2,
    };
    let none = || format!("no orbit has its pericentre at r_p = {rp:.4} M");
    if ecc >= 1.0 {
        return pericentre_l(m, a, 1.0, cos_i, rp)
            .map(|l| of(1.0, l))
            .ok_or_else(none);
    }
    let ra = rp * (1.0 + ecc) / (1.0 - ecc);
    // f(E) = R(r_a) on the family through r_p: positive at E = 1 (the parabolic orbit has no
    // apocentre), negative at low enough E. The Newtonian energy -M (1 - e) / (2 r_p) sets the
    // scale of the bracket.
    let f = |e: f64| {
        pericentre_l(m, a, e, cos_i, rp).map(|l| {
            let c = of(e, l);
            radial_potential(m, a, e, c.lz, c.q, ra)
        })
    };
    let (mut hi, mut lo) = (1.0, f64::NAN);
    let scale = m * (1.0 - ecc) / (2.0 * rp);
    for k in 1..=60 {
        let e = 1.0 - scale * 1.25f64.powi(k - 1);
        if e <= 0.0 {
            break;
        }
        match f(e) {
            Some(v) if v > 0.0 => hi = e,
            Some(_) => {
                lo = e;
                break;
            }
            None => break,
        }
    }
    if lo.is_nan() {
        return Err(format!(
            "no bound orbit has its turning points at r_p = {rp:.4} M and r_a = {ra:.4} M"
        ));
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        match f(mid) {
            Some(v) if v > 0.0 => hi = mid,
            _ => lo = mid,
        }
    }
    let e = 0.5 * (lo + hi);
    pericentre_l(m, a, e, cos_i, rp)
        .map(|l| of(e, l))
        .ok_or_else(none)
}

/// Integrates the geodesic through event `x` with 4-velocity `u` (contravariant) back in proper
/// time until its Boyer-Lindquist radius reaches `r0` (classical RK4, steps of
/// 2e-3 r^(3/2) / sqrt(M), the last one cut by bisection to land on r0): the event and
/// 4-velocity there.
fn integrate_back(
    metric: &grsph_metric::KerrSchild,
    x: [f64; 4],
    u: [f64; 4],
    r0: f64,
) -> ([f64; 4], [f64; 4]) {
    let m = metric.mass();
    let rk4 = |x: &[f64; 4], u: &[f64; 4], h: f64| -> ([f64; 4], [f64; 4]) {
        let f = |x: &[f64; 4], u: &[f64; 4]| (*u, metric.geodesic_acceleration(x, u));
        let add = |a: &[f64; 4], b: &[f64; 4], s: f64| -> [f64; 4] {
            core::array::from_fn(|i| a[i] + s * b[i])
        };
        let (k1x, k1u) = f(x, u);
        let (k2x, k2u) = f(&add(x, &k1x, h / 2.0), &add(u, &k1u, h / 2.0));
        let (k3x, k3u) = f(&add(x, &k2x, h / 2.0), &add(u, &k2u, h / 2.0));
        let (k4x, k4u) = f(&add(x, &k3x, h), &add(u, &k3u, h));
        (
            core::array::from_fn(|i| {
                x[i] + h / 6.0 * (k1x[i] + 2.0 * k2x[i] + 2.0 * k3x[i] + k4x[i])
            }),
            core::array::from_fn(|i| {
                u[i] + h / 6.0 * (k1u[i] + 2.0 * k2u[i] + 2.0 * k3u[i] + k4u[i])
            }),
        )
    };
    let radius = |x: &[f64; 4]| metric.radial_coordinate(&[x[1], x[2], x[3]]);
    let (mut x, mut u) = (x, u);
    loop {
        let h = -2e-3 * radius(&x).powf(1.5) / m.sqrt();
        let (xn, un) = rk4(&x, &u, h);
        if radius(&xn) < r0 {
            (x, u) = (xn, un);
            continue;
        }
        // The crossing lies within this step: bisect its length.
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if radius(&rk4(&x, &u, mid * h).0) < r0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        return rk4(&x, &u, hi * h);
    }
}

/// The Kerr-Schild time a parabolic (E = 1) equatorial geodesic of angular momentum `l`
/// takes from radius `r0` in to its pericentre `rp`: in Boyer-Lindquist form r^2 dr/dtau =
/// -sqrt(R(r)) and r^2 dt/dtau = (r^2 + a^2) / Delta (E (r^2 + a^2) - a L) + a (L - a E)
/// (the Carter equations of motion at theta = pi/2, as in Bardeen, Press & Teukolsky 1972;
/// equation numbers not checked here), plus the Kerr-Schild
/// shift of the time coordinate dt_KS = dt_BL + 2 M r / Delta dr. The square-root singularity
/// at the turning point is removed by r = rp + s^2 (composite Simpson in s).
pub fn time_to_pericentre(m: f64, a: f64, l: f64, r0: f64, rp: f64) -> f64 {
    let e = 1.0;
    let big_r = |r: f64| {
        let delta = r * r - 2.0 * m * r + a * a;
        (e * (r * r + a * a) - a * l).powi(2) - delta * (r * r + (l - a * e).powi(2))
    };
    let integrand = |s: f64| {
        let r = rp + s * s;
        let delta = r * r - 2.0 * m * r + a * a;
        let dt = (r * r + a * a) / delta * (e * (r * r + a * a) - a * l) + a * (l - a * e);
        // dr = 2 s ds; sqrt(R) ~ s sqrt(R'(rp)) near s = 0, so 2 s / sqrt(R) stays finite.
        let jac = if s > 0.0 {
            2.0 * s / big_r(r).max(0.0).sqrt()
        } else {
            let h = 1e-7 * rp;
            2.0 / ((big_r(rp + h) - big_r(rp)) / h).sqrt()
        };
        dt * jac - 2.0 * m * r / delta * 2.0 * s
    };
    let smax = (r0 - rp).sqrt();
    let steps = 4000;
    let ds = smax / f64::from(steps);
    let mut sum = integrand(0.0) + integrand(smax);
    for i in 1..steps {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        sum += w * integrand(f64::from(i) * ds);
    }
    sum * ds / 3.0
}

/// The isolated star's exact solution: the Lane-Emden profile at rest about the origin
/// (`center` must be the origin), within the radius where the density falls to 1% of the
/// central one, counting particles whose kernels lie inside the star.
pub(super) fn exact(scene: &Scene) -> Result<Exact, String> {
    let spec = StarSpec::of(scene)
        .ok_or_else(|| not_this(scene, "star").to_string())?
        .map_err(|e| e.to_string())?;
    if spec.center.iter().any(|c| *c != 0.0) {
        return Err(
            "the star's profile is compared about the origin: set center = [0, 0, 0]".into(),
        );
    }
    let star = spec.star.clone();
    let big_r = star.radius();
    let k = star.polytropic_constant();
    let g1 = 1.0 + 1.0 / star.lane_emden().index();
    let name = format!(
        "the Lane-Emden polytrope n = {} (Chandrasekhar 1939), static",
        star.lane_emden().index()
    );
    Ok(Exact::new(
        name,
        move |_t, x| {
            let r = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
            let n = star.density(r);
            ExactState {
                n,
                v: [0.0; 3],
                p: k * n.powf(g1),
            }
        },
        move |_t| {
            Ok(Region::Shell {
                r: [0.0, big_r],
                open: [false, true],
            })
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lattice_fills_the_ball_at_the_requested_count() {
        for count in [1000, 10_000] {
            let p = fcc_ball(count);
            // The lattice's count in a ball fluctuates by its surface layer: a few per cent
            // at a thousand points.
            let rel = (p.len() as f64 / count as f64 - 1.0).abs();
            assert!(rel < 0.05, "{count}: {} points", p.len());
        }
    }

    #[test]
    fn the_stretch_keeps_each_mass_fraction() {
        let star = Polytrope::new(1.5, 1.0, 1.0, 1.0).unwrap();
        for f in [0.01, 0.3, 0.5, 0.9, 0.999] {
            let r = radius_of_mass_fraction(&star, f);
            // Bisection to round-off of the enclosed mass, which is interpolated to ~1e-10.
            assert!((star.mass_within(r) - f).abs() < 1e-9, "{f}: {r}");
        }
    }

    fn orbit(beta: f64, sense: Sense, inclination: f64, eccentricity: f64) -> StarOrbitSpec {
        StarOrbitSpec {
            beta,
            start: 3.0,
            sense,
            inclination,
            eccentricity,
            accretion_radius: None,
        }
    }

    /// The constants at the start event of a placement: (-u_t, u_phi, Carter's Q), from its
    /// position and u_i alone (Boyer-Lindquist theta = acos(z / r), phi = atan2(y, x) -
    /// atan2(a, r), p_theta = u_i dx^i / dtheta).
    fn constants_at_start(p: &Placement, m: f64, a: f64) -> (f64, f64, f64) {
        let ks = grsph_metric::KerrSchild::new(m, a).unwrap();
        let ev = [0.0, p.x[0], p.x[1], p.x[2]];
        let g_up = ks.g_up(&ev);
        // u_t from the normalisation: g^tt u_t^2 + 2 g^ti u_t u_i + g^ij u_i u_j = -1.
        let u = p.u_dn;
        let qa = g_up[0][0];
        let qb = 2.0 * (0..3).map(|i| g_up[0][i + 1] * u[i]).sum::<f64>();
        let qc = 1.0
            + (0..3)
                .map(|i| {
                    (0..3)
                        .map(|j| g_up[i + 1][j + 1] * u[i] * u[j])
                        .sum::<f64>()
                })
                .sum::<f64>();
        // Future-directed: u^t > 0, the root with u_t < 0.
        let disc = (qb * qb - 4.0 * qa * qc).sqrt();
        let ut = [(-qb + disc) / (2.0 * qa), (-qb - disc) / (2.0 * qa)]
            .into_iter()
            .fold(f64::INFINITY, f64::min);
        let [x, y, z] = p.x;
        let r = ks.radial_coordinate(&p.x);
        let th = (z / r).acos();
        let ph = y.atan2(x) - a.atan2(r);
        let dth = [
            (r * ph.cos() - a * ph.sin()) * th.cos(),
            (r * ph.sin() + a * ph.cos()) * th.cos(),
            -r * th.sin(),
        ];
        let p_th: f64 = (0..3).map(|i| u[i] * dth[i]).sum();
        let lz = x * u[1] - y * u[0];
        let e = -ut;
        let q =
            p_th * p_th + th.cos().powi(2) * (a * a * (1.0 - e * e) + lz * lz / th.sin().powi(2));
        (e, lz, q)
    }

    #[test]
    fn the_integrated_start_of_an_equatorial_parabolic_orbit_is_the_closed_form_one() {
        // beta 1 (r_p = 47.1 M) and beta 5 (9.4 M) about a = 0.9, both senses.
        let (m, a, rt) = (1.0, 0.9, 47.1);
        for beta in [1.0, 5.0] {
            for sense in [Sense::Prograde, Sense::Retrograde] {
                let o = orbit(beta, sense, 0.0, 1.0);
                let (rp, r0) = (rt / beta, 3.0 * rt);
                let spec_l = pericentre_l(
                    m,
                    a,
                    1.0,
                    if sense == Sense::Prograde { 1.0 } else { -1.0 },
                    rp,
                )
                .unwrap();
                let closed = {
                    let mut p = Placement {
                        tidal_radius: rt,
                        pericentre: rp,
                        x: [(r0 * r0 + a * a).sqrt(), 0.0, 0.0],
                        u_dn: [f64::NAN; 3],
                        angular_momentum: spec_l
                            * if sense == Sense::Prograde { 1.0 } else { -1.0 },
                        energy: 1.0,
                        carter: 0.0,
                        time_to_pericentre: 0.0,
                    };
                    p.time_to_pericentre = time_to_pericentre(m, a, p.angular_momentum, r0, rp);
                    let x0 = p.x[0];
                    let ks = grsph_metric::KerrSchild::new(m, a).unwrap();
                    p.with_radial(
                        &ks,
                        [x0 / r0, 0.0, 0.0],
                        [a / (r0 * r0 + a * a) * x0 / r0, x0 / (x0 * x0), 0.0],
                    )
                };
                let int = Placement::integrated(&o, m, a, rt, rp, r0).unwrap();
                // Rotation invariants about z: |x|, z, the radial projection x . u and L_z.
                let dot = |p: &Placement| (0..3).map(|i| p.x[i] * p.u_dn[i]).sum::<f64>();
                let norm = |v: [f64; 3]| v.iter().map(|c| c * c).sum::<f64>().sqrt();
                // RK4 at 2e-3 of the local orbital time and composite Simpson on 4000 points:
                // both quadratures' errors are below 1e-9 of the time (measured 1e-11).
                let tol = 1e-8;
                let rel = |x: f64, y: f64| (x - y).abs() / y.abs();
                assert!(
                    rel(int.time_to_pericentre, closed.time_to_pericentre) < tol,
                    "{beta} {sense:?}: {} {}",
                    int.time_to_pericentre,
                    closed.time_to_pericentre
                );
                assert!(rel(norm(int.x), norm(closed.x)) < tol);
                assert!(int.x[2].abs() < tol * r0 && int.u_dn[2].abs() < tol);
                assert!(
                    rel(dot(&int), dot(&closed)) < tol,
                    "{} {}",
                    dot(&int),
                    dot(&closed)
                );
                let lz = int.x[0] * int.u_dn[1] - int.x[1] * int.u_dn[0];
                assert!(
                    rel(lz, closed.angular_momentum) < tol,
                    "{lz} {}",
                    closed.angular_momentum
                );
            }
        }
    }

    #[test]
    fn an_inclined_orbit_about_a_schwarzschild_hole_stays_in_its_plane() {
        // Spherical symmetry: the orbit inclined by i is the equatorial one turned about the
        // pericentre's direction (+x): same time to pericentre, in the plane with normal
        // (0, -sin i, cos i).
        let (m, rt) = (1.0, 47.1);
        let flat = Placement::integrated(
            &orbit(1.0, Sense::Prograde, 0.0, 1.0),
            m,
            0.0,
            rt,
            rt,
            3.0 * rt,
        )
        .unwrap();
        for inc in [30.0f64, 60.0, 90.0] {
            let p = Placement::integrated(
                &orbit(1.0, Sense::Prograde, inc, 1.0),
                m,
                0.0,
                rt,
                rt,
                3.0 * rt,
            )
            .unwrap();
            let nrm = [0.0, -inc.to_radians().sin(), inc.to_radians().cos()];
            let off = (0..3).map(|i| p.x[i] * nrm[i]).sum::<f64>() / (3.0 * rt);
            let uoff: f64 = (0..3).map(|i| p.u_dn[i] * nrm[i]).sum();
            // Integration error only (RK4, 1e-9 of the orbit's scales).
            assert!(off.abs() < 1e-9 && uoff.abs() < 1e-9, "{inc}: {off} {uoff}");
            assert!((p.time_to_pericentre / flat.time_to_pericentre - 1.0).abs() < 1e-9);
            let (e, lz, q) = constants_at_start(&p, m, 0.0);
            assert!(
                (e - 1.0).abs() < 1e-9
                    && (lz - p.angular_momentum).abs() < 1e-8 * p.angular_momentum.abs().max(1.0)
            );
            assert!(
                (q - p.carter).abs() < 1e-8 * p.carter.max(1.0),
                "{q} {}",
                p.carter
            );
        }
    }

    #[test]
    fn eccentric_orbits_about_a_schwarzschild_hole_have_the_closed_form_constants() {
        // Cutler, Kennefick & Poisson (1994): with r_p = p M / (1 + e), r_a = p M / (1 - e),
        // E^2 = (p - 2 - 2e)(p - 2 + 2e) / (p (p - 3 - e^2)), L^2 = p^2 M^2 / (p - 3 - e^2).
        let m = 1.0;
        for (rp, ecc) in [(47.1, 0.9), (47.1, 0.5), (12.0, 0.7)] {
            let c = orbit_constants(m, 0.0, rp, ecc, 1.0).unwrap();
            let p = rp * (1.0 + ecc) / m;
            let e2 = (p - 2.0 - 2.0 * ecc) * (p - 2.0 + 2.0 * ecc) / (p * (p - 3.0 - ecc * ecc));
            let l2 = p * p * m * m / (p - 3.0 - ecc * ecc);
            // Bisection to round-off in E; L from the quadratic.
            assert!(
                (c.energy - e2.sqrt()).abs() < 1e-13,
                "{rp} {ecc}: {} {}",
                c.energy,
                e2.sqrt()
            );
            assert!(
                (c.lz - l2.sqrt()).abs() < 1e-10 * l2.sqrt(),
                "{} {}",
                c.lz,
                l2.sqrt()
            );
            assert!(c.q == 0.0);
        }
    }

    #[test]
    fn an_inclined_eccentric_kerr_orbit_keeps_its_constants_to_the_start() {
        // a = 0.9, beta 5 (r_p 9.4 M), e = 0.9 (apocentre 179 M), 45 and 80 degrees, both senses: E, L_z and Q
        // recomputed from the start's position and u_i alone agree with the pericentre's.
        let (m, a, rt) = (1.0, 0.9, 47.1);
        for sense in [Sense::Prograde, Sense::Retrograde] {
            for inc in [45.0, 80.0] {
                let (rp, r0) = (rt / 5.0, 3.0 * rt);
                let p =
                    Placement::integrated(&orbit(5.0, sense, inc, 0.9), m, a, rt, rp, r0).unwrap();
                let (e, lz, q) = constants_at_start(&p, m, a);
                assert!(p.energy < 1.0);
                // RK4's error over the integration, 1e-9 of each constant's scale.
                assert!(
                    (e - p.energy).abs() < 1e-9,
                    "{sense:?} {inc}: E {e} {}",
                    p.energy
                );
                assert!(
                    (lz - p.angular_momentum).abs() < 1e-8 * p.angular_momentum.abs(),
                    "{lz} {}",
                    p.angular_momentum
                );
                assert!((q - p.carter).abs() < 1e-8 * p.carter, "{q} {}", p.carter);
                let r = grsph_metric::KerrSchild::new(m, a)
                    .unwrap()
                    .radial_coordinate(&p.x);
                assert!((r - r0).abs() < 1e-9 * r0);
            }
        }
        // A start beyond the apocentre is refused, naming the key.
        let err = Placement::integrated(
            &orbit(5.0, Sense::Prograde, 0.0, 0.2),
            m,
            a,
            rt,
            rt / 5.0,
            3.0 * rt,
        )
        .unwrap_err();
        assert!(err.to_string().contains("particles.orbit.start"), "{err}");
    }
}
