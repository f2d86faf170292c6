//! The dispatch from a scene to a monomorphised simulation: spacetime, dimension, EOS, kernel
//! and dissipation model, and the parameters each combination is built with.

use super::*;

/// Flat-space scenes may be 1, 2 or 3 dimensional; black-hole scenes are 3D (checked by
/// `Scene::validate`), so only D = 3 is instantiated for them.
pub(super) fn by_dim_flat<M: Metric>(
    metric: M,
    scene: &Scene,
    opts: &RunOptions,
) -> Result<RunSummary, RunError> {
    match scene.dimension {
        1 => by_eos::<M, 1>(metric, scene, opts),
        2 => by_eos::<M, 2>(metric, scene, opts),
        _ => by_eos::<M, 3>(metric, scene, opts),
    }
}

/// Each combination below is a separate monomorphised simulation; to keep build times sane on
/// small machines the polytrope (a self-gravitating-star EOS) is instantiated in 3D only
/// (`Scene::validate` rejects it elsewhere).
pub(super) fn by_eos<M: Metric, const D: usize>(
    metric: M,
    scene: &Scene,
    opts: &RunOptions,
) -> Result<RunSummary, RunError> {
    match scene.eos {
        EosSpec::Dust => run_dust(metric, scene, opts),
        EosSpec::IdealGas { gamma } => {
            by_kernel::<M, IdealGas, D>(metric, IdealGas { gamma }, scene, opts)
        }
        EosSpec::Polytrope { k, gamma } if D == 3 => {
            by_kernel::<M, Polytrope, 3>(metric, Polytrope { k, gamma }, scene, opts)
        }
        EosSpec::Polytrope { .. } => Err(RunError::Setup(
            "the polytropic EOS needs dimension = 3".into(),
        )),
    }
}

/// Every kernel on every spacetime and EOS: the B-splines M4 and M6 as their own types, the
/// three Wendland kernels as one type whose order is a run-time value ([`Wendland`]), so they
/// cost one instantiation per combination instead of three.
pub(super) fn by_kernel<M: Metric, E: Eos, const D: usize>(
    metric: M,
    eos: E,
    scene: &Scene,
    opts: &RunOptions,
) -> Result<RunSummary, RunError> {
    match scene.kernel.kind {
        KernelKind::M4 => {
            by_dissipation::<M, CubicSpline, E, D>(metric, CubicSpline, eos, scene, opts)
        }
        KernelKind::M6 => {
            by_dissipation::<M, QuinticSpline, E, D>(metric, QuinticSpline, eos, scene, opts)
        }
        KernelKind::WendlandC2 | KernelKind::WendlandC4 | KernelKind::WendlandC6 => {
            let kernel = crate::setup::wendland_kernel(scene.kernel.kind);
            by_dissipation::<M, Wendland, E, D>(metric, kernel, eos, scene, opts)
        }
    }
}

pub(super) fn by_dissipation<M: Metric, K: Kernel, E: Eos, const D: usize>(
    metric: M,
    kernel: K,
    eos: E,
    scene: &Scene,
    opts: &RunOptions,
) -> Result<RunSummary, RunError> {
    match (scene.effects.viscosity, scene.effects.conductivity) {
        (false, _) => run_fluid::<M, K, E, Ideal, D>(metric, kernel, eos, scene, opts),
        (true, false) => {
            run_fluid::<M, K, E, Dissipation<true, false>, D>(metric, kernel, eos, scene, opts)
        }
        (true, true) => {
            run_fluid::<M, K, E, Dissipation<true, true>, D>(metric, kernel, eos, scene, opts)
        }
    }
}

/// The passes a fluid run executes, from the compile-time choices.
pub(super) fn fluid_passes<M: Metric, Dm: DissipationModel>(scene: &Scene) -> ActivePasses {
    ActivePasses {
        neighbour_search: true,
        pair_loop: true,
        gravity: !M::IS_FLAT,
        dtg: !M::IS_STATIC,
        viscosity: Dm::VISCOSITY,
        conductivity: Dm::CONDUCTIVITY,
        viscosity_switch: Dm::VISCOSITY && scene.effects.switch,
        grad_h: scene.effects.grad_h,
        reconstruction: (Dm::VISCOSITY || Dm::CONDUCTIVITY)
            && scene.effects.reconstruction != ReconstructionKind::None,
        matrix_forces: scene.effects.force_gradient == GradientKind::Matrix,
        self_gravity: scene.effects.self_gravity,
        entropy: scene.effects.thermal == grsph_io::scene::ThermalKind::Entropy,
    }
}

pub(super) fn sph_params(scene: &Scene, kind: KernelKind, d: usize) -> SphParams {
    let e = &scene.effects;
    SphParams {
        eta: scene.kernel.eta.unwrap_or_else(|| kind.default_eta(d)),
        grad_h: e.grad_h,
        dissipation: DissipationParams {
            alpha_min: e.alpha_min,
            alpha_max: e.alpha_max,
            switch: e.switch,
            decay: e.decay,
            alpha_u: e.alpha_u,
            reconstruction: reconstruction(e),
            relative_signal: e.signal_speed == grsph_io::scene::CourantSpeed::Relative,
        },
        force_gradient: match e.force_gradient {
            GradientKind::Kernel => ForceGradient::Kernel,
            GradientKind::Matrix => ForceGradient::Matrix,
        },
        thermal: match e.thermal {
            grsph_io::scene::ThermalKind::Energy => grsph_sph_gr::Thermal::Energy,
            grsph_io::scene::ThermalKind::Entropy => grsph_sph_gr::Thermal::Entropy,
        },
        ..SphParams::default()
    }
}

/// The scene's `effects.reconstruction` and `effects.gradient` as the solver's choice.
pub(super) fn reconstruction(e: &grsph_io::scene::EffectsSpec) -> Reconstruction {
    let limiter = match e.reconstruction {
        ReconstructionKind::None => return Reconstruction::Off,
        ReconstructionKind::VanLeer => Limiter::VanLeer,
        ReconstructionKind::Minmod => Limiter::Minmod,
    };
    let gradient = match e.gradient.unwrap_or_default() {
        GradientKind::Kernel => GradientEstimate::Kernel,
        GradientKind::Matrix => GradientEstimate::Matrix,
    };
    Reconstruction::Linear { limiter, gradient }
}

pub(super) fn domain<const D: usize>(scene: &Scene) -> BoxDomain<D> {
    let dom = &scene.domain;
    if dom.lo.len() == D && dom.hi.len() == D {
        let periodic: [bool; D] =
            core::array::from_fn(|k| dom.periodic.get(k).copied().unwrap_or(false));
        BoxDomain::new(
            core::array::from_fn(|k| dom.lo[k]),
            core::array::from_fn(|k| dom.hi[k]),
            periodic,
        )
    } else {
        BoxDomain::open()
    }
}
