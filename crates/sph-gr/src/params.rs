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
        }
    }
}
