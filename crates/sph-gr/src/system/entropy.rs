//! The entropy form of the thermal variable (`Thermal::Entropy`): setting the entropy from the
//! primitives, and the canonical energy the entropy implies.

use super::*;
use crate::Thermal;

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> Sph<M, K, E, Dm, D> {
    /// Sets `state.entropy` from the state's primitives, recovered from (N, S_i, e) at time
    /// `t` (a density and a con2prim pass): once at the start of a run, and after a restart
    /// (a snapshot's e is consistent with its entropy, see [`Sph::energy_from_entropy`]).
    /// With `Thermal::Energy` it zeroes the entropy and does nothing else. Errors if the EOS
    /// has no entropy variable or the forces use the matrix-corrected gradients (whose pressure
    /// terms do not conserve the entropy that `finish_rates` measures the heating against).
    pub fn init_entropy(&mut self, t: f64, state: &mut State) -> Result<(), SphError> {
        state.entropy.resize(state.len(), 0.0);
        if self.params.thermal != Thermal::Entropy {
            state.entropy.fill(0.0);
            return Ok(());
        }
        self.check_entropy_form()?;
        self.params.thermal = Thermal::Energy;
        let mut scratch = State::zeros(state.len());
        let r = self
            .density(state)
            .and_then(|()| self.primitives(t, state, &mut scratch));
        self.params.thermal = Thermal::Entropy;
        r?;
        let d = &self.derived;
        for a in 0..state.len() {
            state.entropy[a] = self
                .eos
                .entropy(d.n[a], d.u[a])
                .ok_or(SphError::Unsupported(
                    "thermal = entropy needs an EOS with an entropy variable (the ideal gas)",
                ))?;
        }
        Ok(())
    }

    /// The settings the entropy form needs (an EOS with an entropy variable, the
    /// kernel-gradient forces), checked: what [`Self::init_entropy`] checks, for a restart that
    /// continues the A its snapshot carries instead of recomputing it.
    ///
    /// # Errors
    /// [`SphError::Unsupported`] naming the setting.
    pub fn check_entropy_form(&self) -> Result<(), SphError> {
        if self.eos.entropy(1.0, 1.0).is_none() {
            return Err(SphError::Unsupported(
                "thermal = entropy needs an EOS with an entropy variable (the ideal gas)",
            ));
        }
        if self.params.force_gradient != crate::ForceGradient::Kernel {
            return Err(SphError::Unsupported(
                "thermal = entropy needs the kernel-gradient forces (force_gradient = kernel)",
            ));
        }
        Ok(())
    }

    /// With `Thermal::Entropy`, writes into `state.e` the canonical energy that (N, S_i, A)
    /// imply (`crate::con2prim::con2prim_entropy`), with N of the last density pass: call it
    /// when that pass was at `state`'s positions (at a step's start). e does not enter the
    /// dynamics in this form, so this changes nothing but the energy that diagnostics and
    /// snapshots see, which is then the state's own rather than the evolved e's (the two
    /// differ by the integrator's error). Does nothing with `Thermal::Energy`.
    pub fn energy_from_entropy(&self, t: f64, state: &mut State) -> Result<(), SphError> {
        if self.params.thermal != Thermal::Entropy {
            return Ok(());
        }
        crate::passes::bump(|c| c.entropy += 1);
        let n = self.len();
        if state.len() != n || self.derived.n_comp.len() != n {
            return Err(SphError::SizeMismatch {
                state: state.len(),
                particles: n,
            });
        }
        let d = &self.derived;
        let params = self.params.con2prim;
        let (x, s_dn, entropy) = (&state.x, &state.s_dn, &state.entropy);
        let failed = state
            .e
            .par_iter_mut()
            .enumerate()
            .filter_map(|(a, e)| {
                let ev = [t, x[0][a], x[1][a], x[2][a]];
                if let Err(source) = self.metric.check_event(&ev) {
                    return Some(SphError::Metric {
                        particle: a,
                        source,
                    });
                }
                let split = self.metric.split(&ev);
                let s = [s_dn[0][a], s_dn[1][a], s_dn[2][a]];
                match crate::con2prim::con2prim_entropy(
                    &self.eos,
                    d.n_comp[a],
                    s,
                    entropy[a],
                    &split,
                    &params,
                ) {
                    Ok((_, e_cons)) => {
                        *e = e_cons;
                        None
                    }
                    Err(source) => Some(SphError::Con2Prim {
                        particle: a,
                        source,
                    }),
                }
            })
            .min_by_key(failed_particle);
        failed.map_or(Ok(()), Err)
    }
}
