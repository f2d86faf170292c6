//! Tidal-disruption diagnostics: the debris's distribution of specific orbital energy dM/dE and
//! the fallback rate it implies.
//!
//! Each particle's specific orbital energy is the geodesic one, epsilon = -u_t - 1 (u_t the
//! covariant time component of its 4-velocity; a constant of geodesic motion on a stationary
//! metric, -> v^2 / 2 - M / r far from the hole), from its position and coordinate velocity.
//! A bound element (epsilon < 0) returns to pericentre one Keplerian period after passing it,
//! t - t_p = 2 pi M (2 |epsilon|)^(-3/2) (Kepler's third law with a = M / (2 |epsilon|)), so the
//! fallback rate is dM/dt = dM/depsilon |depsilon/dt| with |depsilon/dt| = (2 pi M)^(2/3)
//! (t - t_p)^(-5/3) / 3 (Rees 1988; Phinney 1989). Energies are binned in units of the
//! frozen-in spread Delta E = M R_* / r_t^2 (G = 1), the spread of the Newtonian potential
//! across the star at the tidal radius.

use grsph_metric::Metric;

/// The specific orbital energy -u_t - 1 of a particle at `x` with coordinate velocity `v` at
/// time `t`, or NaN if (x, v) is not timelike.
pub fn specific_energy<M: Metric>(metric: &M, t: f64, x: &[f64; 3], v: &[f64; 3]) -> f64 {
    let s = metric.split(&[t, x[0], x[1], x[2]]);
    let beta_dn: [f64; 3] =
        core::array::from_fn(|i| (0..3).map(|j| s.gamma_dn[i][j] * s.beta_up[j]).sum());
    let b2: f64 = (0..3).map(|i| beta_dn[i] * s.beta_up[i]).sum();
    let g_tt = -s.alpha * s.alpha + b2;
    let mut norm = g_tt;
    let mut g_tv = 0.0;
    for i in 0..3 {
        norm += 2.0 * beta_dn[i] * v[i];
        g_tv += beta_dn[i] * v[i];
        for j in 0..3 {
            norm += s.gamma_dn[i][j] * v[i] * v[j];
        }
    }
    if !(norm < 0.0) {
        return f64::NAN;
    }
    let ut = 1.0 / (-norm).sqrt();
    -ut * (g_tt + g_tv) - 1.0
}

/// The frozen-in energy spread Delta E = M_hole R_* / r_t^2 (G = 1).
pub fn frozen_in_spread(hole_mass: f64, star_radius: f64, tidal_radius: f64) -> f64 {
    hole_mass * star_radius / (tidal_radius * tidal_radius)
}

/// dM/depsilon on bins of width `width` (in units of `scale`) over [-range, range] scale.
#[derive(Clone, Debug, PartialEq)]
pub struct EnergySpectrum {
    /// Bin centres, in code units of specific energy.
    pub centres: Vec<f64>,
    /// dM/depsilon in each bin (code units).
    pub dm_de: Vec<f64>,
    /// The bins' width.
    pub width: f64,
    /// The energy unit of the binning (Delta E).
    pub scale: f64,
    /// Mass with epsilon < 0 (bound to the hole), and in total (finite energies only).
    pub bound: f64,
    /// Total mass counted.
    pub total: f64,
    /// Mass outside the binned range.
    pub outside: f64,
    /// The binned range, +-`range` in units of `scale`.
    pub range: f64,
}

/// Bins the particles' specific energies `eps` (masses `m`) in `bins` bins over
/// [-range, range] Delta E.
pub fn spectrum(eps: &[f64], m: &[f64], scale: f64, range: f64, bins: usize) -> EnergySpectrum {
    let width = 2.0 * range * scale / bins as f64;
    let lo = -range * scale;
    let mut mass = vec![0.0; bins];
    let (mut bound, mut total, mut outside) = (0.0, 0.0, 0.0);
    for (&e, &w) in eps.iter().zip(m) {
        if !e.is_finite() {
            continue;
        }
        total += w;
        if e < 0.0 {
            bound += w;
        }
        let k = ((e - lo) / width).floor();
        if k >= 0.0 && (k as usize) < bins {
            mass[k as usize] += w;
        } else {
            outside += w;
        }
    }
    EnergySpectrum {
        centres: (0..bins).map(|k| lo + (k as f64 + 0.5) * width).collect(),
        dm_de: mass.iter().map(|w| w / width).collect(),
        width,
        scale,
        bound,
        total,
        outside,
        range,
    }
}

/// The fallback rate of the bound bins: (t - t_p, dM/dt) for each bin centre epsilon < 0 with
/// mass in it, ordered by time.
pub fn fallback(spec: &EnergySpectrum, hole_mass: f64) -> Vec<(f64, f64)> {
    let two_pi_m = 2.0 * std::f64::consts::PI * hole_mass;
    let mut out: Vec<(f64, f64)> = spec
        .centres
        .iter()
        .zip(&spec.dm_de)
        .filter(|(e, d)| **e < 0.0 && **d > 0.0)
        .map(|(&e, &d)| {
            let t = two_pi_m * (2.0 * e.abs()).powf(-1.5);
            (t, d * two_pi_m.powf(2.0 / 3.0) * t.powf(-5.0 / 3.0) / 3.0)
        })
        .collect();
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

/// The peak of a fallback curve (time, rate), and the late-time slope d ln(dM/dt) / d ln t
/// fitted by least squares over the points later than `after` times the peak time.
pub fn peak_and_slope(curve: &[(f64, f64)], after: f64) -> Option<((f64, f64), f64)> {
    let peak = *curve.iter().max_by(|a, b| a.1.total_cmp(&b.1))?;
    let late: Vec<(f64, f64)> = curve
        .iter()
        .filter(|p| p.0 > after * peak.0)
        .map(|p| (p.0.ln(), p.1.ln()))
        .collect();
    if late.len() < 3 {
        return Some((peak, f64::NAN));
    }
    let n = late.len() as f64;
    let mx = late.iter().map(|p| p.0).sum::<f64>() / n;
    let my = late.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = late.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = late.iter().map(|p| (p.0 - mx).powi(2)).sum();
    Some((peak, sxy / sxx))
}

#[cfg(test)]
mod tests {
    use super::*;
    use grsph_metric::{KerrSchild, Minkowski};

    #[test]
    fn energy_is_minus_u_t_minus_one() {
        // At rest on flat space: 0; moving at v: W - 1.
        assert!(specific_energy(&Minkowski, 0.0, &[1.0, 2.0, 3.0], &[0.0; 3]).abs() < 1e-15);
        let e = specific_energy(&Minkowski, 0.0, &[0.0; 3], &[0.6, 0.0, 0.0]);
        assert!((e - 0.25).abs() < 1e-15, "{e}");
        // Far from a hole, at rest: -M / r to O((M / r)^2) (Kerr-Schild's static observer).
        let ks = KerrSchild::new(1.0, 0.0).unwrap();
        let r = 1e4;
        let e = specific_energy(&ks, 0.0, &[r, 0.0, 0.0], &[0.0; 3]);
        assert!((e + 1.0 / r).abs() < 2.0 / (r * r), "{e}");
    }

    #[test]
    fn a_flat_spectrum_falls_back_at_minus_five_thirds() {
        // Uniform dM/depsilon: dM/dt ~ t^(-5/3) exactly, bin by bin.
        let eps: Vec<f64> = (0..20_000)
            .map(|i| -1.0 + (f64::from(i) + 0.5) / 10_000.0)
            .collect();
        let m = vec![1.0; eps.len()];
        let s = spectrum(&eps, &m, 1.0, 1.0, 20);
        let curve = fallback(&s, 1.0);
        let (_, slope) = peak_and_slope(&curve, 0.0).unwrap();
        assert!((slope + 5.0 / 3.0).abs() < 1e-12, "{slope}");
        assert!((s.bound - 10_000.0).abs() < 1e-9);
    }
}

/// A star scene on an orbit: what its diagnostics need.
#[derive(Clone, Debug)]
pub(crate) struct TdeRun {
    pub(crate) spec: crate::star::StarSpec,
    pub(crate) placement: crate::star::Placement,
    /// Coordinate time of the centre of mass's pericentre passage (its geodesic's).
    pub(crate) pericentre_time: f64,
    pub(crate) hole_mass: f64,
}

impl TdeRun {
    /// The diagnostics context of a star-on-an-orbit scene (for a restart: of the scene the
    /// snapshot was started from), or None.
    pub(crate) fn of(scene: &grsph_io::Scene) -> Option<Result<Self, crate::RunError>> {
        use grsph_io::scene::SpacetimeSpec;
        let spec = match crate::star::StarSpec::of(scene)? {
            Ok(s) => s,
            Err(e) => return Some(Err(e)),
        };
        let orbit = spec.orbit?;
        let SpacetimeSpec::KerrSchild { mass, spin } = scene.spacetime else {
            return None;
        };
        Some(
            crate::star::Placement::new(&spec, &orbit, mass, spin).map(|placement| Self {
                pericentre_time: scene.start_time() + placement.time_to_pericentre,
                spec,
                placement,
                hole_mass: mass,
            }),
        )
    }

    /// Days per code unit of time.
    fn days(&self) -> f64 {
        crate::star::SECONDS_PER_SOLAR_MASS * self.spec.mass_unit / 86_400.0
    }

    /// Writes `debris.csv` (dM/dE), `fallback.csv` (dM/dt) and `fallback.png` for the
    /// particles at `x` with coordinate velocities `v` and baryon numbers `nu` at time `t`
    /// into `dir`, and returns a one-line summary.
    pub(crate) fn write<M: Metric>(
        &self,
        metric: &M,
        t: f64,
        x: &[[f64; 3]],
        v: &[[f64; 3]],
        nu: &[f64],
        dir: &std::path::Path,
    ) -> Result<String, crate::RunError> {
        use std::fmt::Write as _;
        let found = Debris::binned(
            metric,
            t,
            x,
            v,
            nu,
            self.hole_mass,
            self.spec.star.radius(),
            self.placement.tidal_radius,
            BINS_PER_DELTA_E,
        );
        let (de, spec, curve) = (found.delta_e, &found.spectrum, &found.curve);
        let mu = self.spec.mass_unit;
        let days = self.days();
        let per_year = 365.25 / days * mu;
        let mut debris = String::from(
            "# specific orbital energy -u_t - 1 of the debris, binned; Delta E = M R_* / r_t^2\n\
             energy,energy_over_delta_e,dm_de,dm_de_msun_per_delta_e\n",
        );
        for (c, d) in spec.centres.iter().zip(&spec.dm_de) {
            let _ = writeln!(debris, "{c:.9e},{:.6},{d:.9e},{:.9e}", c / de, d * de * mu);
        }
        let mut fb = format!(
            "# fallback rate from dM/dE and Kepler's third law; time since the pericentre \
             passage at t_p = {:.6} (code units)\n\
             time_since_pericentre,dm_dt,days,msun_per_year\n",
            self.pericentre_time
        );
        for (tt, r) in curve {
            let _ = writeln!(
                fb,
                "{tt:.9e},{r:.9e},{:.6e},{:.6e}",
                tt * days,
                r * per_year
            );
        }
        let write = |name: &str, text: &str| {
            let path = dir.join(name);
            let tmp = dir.join(format!("{name}.tmp"));
            std::fs::write(&tmp, text)
                .and_then(|()| std::fs::rename(&tmp, &path))
                .map_err(|e| crate::RunError::Output(format!("{}: {e}", path.display())))
        };
        write("debris.csv", &debris)?;
        write("fallback.csv", &fb)?;
        let spectrum_plot: Vec<(f64, f64)> = spec
            .centres
            .iter()
            .zip(&spec.dm_de)
            .map(|(c, d)| (c / de, d * de * mu))
            .collect();
        let curve_plot: Vec<(f64, f64)> = curve
            .iter()
            .map(|(tt, r)| (tt * days, r * per_year))
            .collect();
        let title = format!(
            "{:.3} M_sun, {:.3} R_sun, n = {} star; beta = {}; black hole {:.3e} M_sun; t - t_p = {:.3} days",
            self.spec.star.mass() * mu,
            self.spec.star.radius() * crate::star::KM_PER_SOLAR_MASS * mu
                / crate::star::SOLAR_RADIUS_KM,
            self.spec.star.lane_emden().index(),
            self.spec.orbit.map_or(f64::NAN, |o| o.beta),
            self.hole_mass * mu,
            (t - self.pericentre_time) * days
        );
        crate::render::figure::fallback(
            &spectrum_plot,
            &curve_plot,
            &title,
            &dir.join("fallback.png"),
        )
        .map_err(|e| crate::RunError::Output(e.to_string()))?;
        let peak_text = match found.peak {
            Some(((tp, rp), slope)) => format!(
                "peak {:.4e} M_sun/yr at {:.2} days after pericentre, late slope {slope:.3}",
                rp * per_year,
                tp * days
            ),
            None => "no bound debris".into(),
        };
        Ok(format!(
            "debris at t = {t:.2} ({:.2} days after pericentre): bound fraction {:.4}, energy \
             spread sqrt(3) sigma_E = {:.4} Delta E (Delta E = {de:.4e}), {:.2e} of the mass \
             outside +-{} Delta E; {peak_text}; wrote debris.csv, fallback.csv, \
             fallback.png",
            (t - self.pericentre_time) * days,
            found.bound_fraction(),
            found.spread,
            spec.outside / spec.total.max(f64::MIN_POSITIVE),
            spec.range
        ))
    }
}

/// The smallest binned energy range, in units of Delta E (wider when the debris's energies
/// reach beyond it, as in deep encounters).
pub const DEBRIS_RANGE: f64 = 3.0;
/// Bins per unit of Delta E.
pub const BINS_PER_DELTA_E: f64 = 10.0;

/// The debris of a star on an orbit at one time: its energies binned, the fallback rate, the
/// spread and the peak.
#[derive(Clone, Debug)]
pub struct Debris {
    /// The frozen-in spread Delta E = M R_* / r_t^2 (the energy unit of the bins).
    pub delta_e: f64,
    /// dM/depsilon over +-`spectrum.range` Delta E in bins of 1 / BINS_PER_DELTA_E Delta E
    /// (or as [`Debris::binned`] was asked).
    pub spectrum: EnergySpectrum,
    /// The fallback rate (t - t_p, dM/dt) in code units ([`fallback`]).
    pub curve: Vec<(f64, f64)>,
    /// The mass-weighted spread sqrt(3) sigma_E in units of Delta E (1 for a flat
    /// distribution over [-Delta E, Delta E]).
    pub spread: f64,
    /// The fallback curve's peak (time, rate) and its late-time slope beyond
    /// [`LATE_AFTER_PEAK`] times the peak time ([`peak_and_slope`]), if any mass is bound.
    pub peak: Option<((f64, f64), f64)>,
}

impl Debris {
    /// The debris of the particles at `x` with coordinate velocities `v` and baryon numbers
    /// `nu` at time `t` about a hole of mass `hole_mass` (the metric's), for a star of radius
    /// `star_radius` and tidal radius `tidal_radius`, in `bins_per_delta_e` bins per Delta E
    /// (the run's own analysis: [`BINS_PER_DELTA_E`]). The binned range is the smallest whole
    /// number of Delta E, at least DEBRIS_RANGE, that holds every particle.
    #[allow(clippy::too_many_arguments)]
    pub fn binned<M: Metric>(
        metric: &M,
        t: f64,
        x: &[[f64; 3]],
        v: &[[f64; 3]],
        nu: &[f64],
        hole_mass: f64,
        star_radius: f64,
        tidal_radius: f64,
        bins_per_delta_e: f64,
    ) -> Self {
        let eps: Vec<f64> = x
            .iter()
            .zip(v)
            .map(|(x, v)| specific_energy(metric, t, x, v))
            .collect();
        let de = frozen_in_spread(hole_mass, star_radius, tidal_radius);
        let reach = eps
            .iter()
            .filter(|e| e.is_finite())
            .fold(0.0f64, |m, e| m.max(e.abs()))
            / de;
        let range = DEBRIS_RANGE.max((reach * (1.0 + 1e-9)).ceil());
        let bins = (2.0 * range * bins_per_delta_e).round() as usize;
        let spectrum = spectrum(&eps, nu, de, range, bins);
        let curve = fallback(&spectrum, hole_mass);
        let (mut m0, mut m1, mut m2) = (0.0, 0.0, 0.0);
        for (&e, &w) in eps.iter().zip(nu) {
            if e.is_finite() {
                m0 += w;
                m1 += w * e;
                m2 += w * e * e;
            }
        }
        let sigma = (m2 / m0 - (m1 / m0).powi(2)).max(0.0).sqrt();
        Self {
            delta_e: de,
            peak: peak_and_slope(&curve, LATE_AFTER_PEAK),
            spectrum,
            curve,
            spread: 3f64.sqrt() * sigma / de,
        }
    }

    /// The bound fraction of the mass.
    pub fn bound_fraction(&self) -> f64 {
        self.spectrum.bound / self.spectrum.total.max(f64::MIN_POSITIVE)
    }
}
/// The late-time slope is fitted beyond this multiple of the peak time.
pub const LATE_AFTER_PEAK: f64 = 3.0;
