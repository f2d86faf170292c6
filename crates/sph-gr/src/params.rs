//! Tuning knobs, with defaults, and the compile-time choice of dissipation terms.

use crate::con2prim::Con2PrimParams;
pub use crate::corrected::ForceGradient;
pub use crate::reconstruct::{GradientEstimate, Limiter, Reconstruction};

/// Which artificial dissipation terms exist, decided at compile time: a term that is off is not
/// in the compiled pair loop at all.
pub trait DissipationModel: Copy + Send + Sync + core::fmt::Debug + Default {
    /// Artificial viscosity in S and e.
    const VISCOSITY: bool;
    /// Artificial conductivity in e.
    const CONDUCTIVITY: bool;
}

/// Dissipation with viscosity (`VISC`) and conductivity (`COND`) switched on or off.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Dissipation<const VISC: bool, const COND: bool>;

impl<const VISC: bool, const COND: bool> DissipationModel for Dissipation<VISC, COND> {
    const VISCOSITY: bool = VISC;
    const CONDUCTIVITY: bool = COND;
}

/// No dissipation: the ideal-fluid equations (30) and (39) only.
pub type Ideal = Dissipation<false, false>;
/// Viscosity and conductivity.
pub type FullDissipation = Dissipation<true, true>;

/// Parameters of the artificial dissipation (used only by the terms that are compiled in).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DissipationParams {
    /// Floor of the viscosity parameter alpha.
    pub alpha_min: f64,
    /// Ceiling of alpha (and its value when the switch is off).
    pub alpha_max: f64,
    /// Evolve alpha with the Morris & Monaghan (1997) switch; if false, alpha stays constant.
    pub switch: bool,
    /// Decay length in units of h of the switch: tau = h / (decay * c_s).
    pub decay: f64,
    /// Conductivity coefficient alpha_u.
    pub alpha_u: f64,
    /// Whether the viscosity and conductivity act on raw particle differences or on jumps
    /// reconstructed to the pair's midpoint (see [`crate::reconstruct`]).
    pub reconstruction: Reconstruction,
    /// The viscosity's signal speed relative to each particle: max |lambda_+- - v.e| along
    /// the pair's e (true) instead of the paper's coordinate-frame max |lambda_+-| (false, the
    /// default). The two agree for particles at rest; for matter in bulk motion (a star on
    /// its orbit at 0.1 c, sound speed 1e-3 c) the coordinate-frame speed is the bulk speed,
    /// and the viscosity heats a smooth flow about v / c_s times too strongly.
    pub relative_signal: bool,
}

impl Default for DissipationParams {
    fn default() -> Self {
        Self {
            alpha_min: 0.1,
            alpha_max: 1.0,
            switch: true,
            decay: 0.2,
            alpha_u: 1.0,
            reconstruction: Reconstruction::Off,
            relative_signal: false,
        }
    }
}

/// Parameters of the SPH discretisation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphParams {
    /// eta of h = eta (nu / N)^(1/D) (eq. 15 generalised to unequal nu).
    pub eta: f64,
    /// Include the grad-h factors Omega (eq. 18); if false Omega = 1.
    pub grad_h: bool,
    /// Relative tolerance of the h-N iteration.
    pub h_tol: f64,
    /// Skin of the reused candidate neighbour lists, as a fraction of the kernel support: each
    /// list reaches (1 + skin) R h and is rebuilt once h growth plus twice the largest
    /// displacement eat that margin. Larger skins mean fewer rebuilds but longer lists
    /// (memory and pair-loop work grow like (1 + skin)^D). Results do not depend on it.
    pub skin: f64,
    /// con2prim settings.
    pub con2prim: Con2PrimParams,
    /// Dissipation settings.
    pub dissipation: DissipationParams,
    /// The gradient the momentum and energy equations (and the dissipation) exchange along:
    /// the kernel's (eqs. 30, 39) or the matrix-corrected one (see [`crate::corrected`]).
    pub force_gradient: ForceGradient,
    /// Which thermal variable con2prim takes u from: e (eq. 39, the default) or an entropy
    /// variable evolved beside it ([`Thermal`]).
    pub thermal: Thermal,
}

/// The thermal variable of the primitive recovery.
///
/// - `Energy`: u from (N, S_i, e) (`crate::con2prim::con2prim`), the paper's scheme; total
///   energy conserved to the integrator's accuracy. u is the small difference of e and its cold
///   part, so where u << v^2 and the integrator's error in e is larger than u (cold, fast flow:
///   a star on its orbit, a debris stream) the recovery fails.
/// - `Entropy`: besides e, each particle evolves the EOS's entropy variable A
///   (`State::entropy`, A = P / n^Gamma for the ideal gas) with dA/dt from the artificial
///   dissipation alone, and u comes from (N, S_i, A) (`crate::con2prim::con2prim_entropy`),
///   positive whatever the integrator's errors (the dual-energy idea of Bryan et al. 1995,
///   here everywhere; Phantom's GR mode evolves an entropy by default, Liptai & Price 2019).
///   The semi-discrete ideal equations conserve each particle's entropy (they derive from a
///   Lagrangian at fixed entropy, Rosswog 2010 section 2), so the two forms agree to the
///   integrator's error; the total energy is then conserved only to that error. Needs an EOS
///   with an entropy variable and the kernel-gradient forces (`ForceGradient::Kernel`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Thermal {
    /// u from the canonical energy e.
    #[default]
    Energy,
    /// u from an evolved entropy variable.
    Entropy,
}

impl Default for SphParams {
    fn default() -> Self {
        Self {
            eta: 1.2,
            grad_h: true,
            h_tol: 1e-12,
            skin: 0.15,
            con2prim: Con2PrimParams::default(),
            dissipation: DissipationParams::default(),
            force_gradient: ForceGradient::Kernel,
            thermal: Thermal::Energy,
        }
    }
}
