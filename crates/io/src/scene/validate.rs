//! `Scene::validate`: every value of a parsed scene against its physical range, naming the key
//! and the value.

use super::*;

impl Scene {
    /// Checks every value against its physical range.
    ///
    /// Every invalid value is reported, not the first only: one error is returned as itself,
    /// several as [`SceneError::Several`] in the order of the file's sections. Only an invalid
    /// `dimension` stops the checks at once (every other check depends on it).
    pub fn validate(&self, file: &str) -> Result<(), SceneError> {
        let mut errs: Vec<SceneError> = Vec::new();
        let bad = |key: &str, value: String, requirement: &str| SceneError::Invalid {
            file: file.to_owned(),
            key: key.to_owned(),
            value,
            requirement: requirement.to_owned(),
        };
        let pos = |key: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(key, v.to_string(), "must be finite and > 0"))
            }
        };
        if !(1..=3).contains(&self.dimension) {
            return Err(bad(
                "dimension",
                self.dimension.to_string(),
                "must be 1, 2 or 3",
            ));
        }
        note(&mut errs, pos("end_time", self.end_time));
        match self.spacetime {
            SpacetimeSpec::Minkowski => {}
            SpacetimeSpec::SchwarzschildIsotropic { mass } => pos("spacetime.mass", mass)?,
            SpacetimeSpec::KerrSchild { mass, spin }
            | SpacetimeSpec::KerrBoyerLindquist { mass, spin } => {
                note(&mut errs, pos("spacetime.mass", mass));
                if !(spin.is_finite() && spin.abs() < mass) {
                    errs.push(bad(
                        "spacetime.spin",
                        spin.to_string(),
                        "must satisfy |spin| < mass",
                    ));
                }
            }
            SpacetimeSpec::Flrw { t0, exponent } => {
                note(&mut errs, pos("spacetime.t0", t0));
                if !exponent.is_finite() {
                    errs.push(bad(
                        "spacetime.exponent",
                        exponent.to_string(),
                        "must be finite",
                    ));
                }
            }
        }
        let curved = !matches!(
            self.spacetime,
            SpacetimeSpec::Minkowski | SpacetimeSpec::Flrw { .. }
        );
        if curved && self.dimension != 3 {
            errs.push(bad(
                "dimension",
                self.dimension.to_string(),
                "black-hole spacetimes need dimension = 3",
            ));
        }
        let d = self.dimension;
        let dom = &self.domain;
        for (key, len) in [
            ("domain.lo", dom.lo.len()),
            ("domain.hi", dom.hi.len()),
            ("domain.periodic", dom.periodic.len()),
        ] {
            if len != 0 && len != d {
                errs.push(bad(
                    key,
                    format!("{len} entries"),
                    "must have one entry per dimension (or be absent)",
                ));
            }
        }
        if dom.periodic.iter().any(|&p| p) && (dom.lo.len() != d || dom.hi.len() != d) {
            errs.push(bad(
                "domain.periodic",
                format!("{:?}", dom.periodic),
                "periodic axes need domain.lo and domain.hi",
            ));
        }
        if dom.lo.len() == d && dom.hi.len() == d {
            for k in 0..d {
                if !(dom.lo[k].is_finite() && dom.hi[k].is_finite() && dom.hi[k] > dom.lo[k]) {
                    errs.push(bad(
                        &format!("domain.hi[{k}]"),
                        dom.hi[k].to_string(),
                        "must be finite and above domain.lo",
                    ));
                }
            }
        }
        match self.eos {
            EosSpec::IdealGas { gamma } => note(&mut errs, check_gamma(&bad, "eos.gamma", gamma)),
            EosSpec::Polytrope { k, gamma } => {
                note(&mut errs, pos("eos.k", k));
                note(&mut errs, check_gamma(&bad, "eos.gamma", gamma));
                if self.dimension != 3 {
                    errs.push(bad(
                        "eos.kind",
                        "polytrope".into(),
                        "the polytropic EOS needs dimension = 3",
                    ));
                }
            }
            EosSpec::Dust => {}
        }
        if let Some(eta) = self.kernel.eta {
            note(&mut errs, pos("kernel.eta", eta));
        }
        let dust = matches!(self.eos, EosSpec::Dust);
        let state = |key: &str, s: &FluidState| -> Result<(), SceneError> {
            pos(&format!("{key}.n"), s.n)?;
            if !dust {
                pos(&format!("{key}.p"), s.p)?;
            }
            let v2: f64 = s.v.iter().map(|c| c * c).sum();
            if !(v2.is_finite() && v2 < 1.0) {
                return Err(bad(
                    &format!("{key}.v"),
                    format!("{:?}", s.v),
                    "|v| must be below 1",
                ));
            }
            Ok(())
        };
        // A lattice generator needs the box, and a box that holds at least one point.
        let lattice_box = |spacing: f64| {
            if dom.lo.len() != d || dom.hi.len() != d {
                return Err(bad(
                    "domain",
                    "absent".into(),
                    "a lattice needs domain.lo and domain.hi",
                ));
            }
            for k in 0..d {
                if dom.hi[k] - dom.lo[k] < spacing {
                    return Err(bad(
                        "particles.spacing",
                        spacing.to_string(),
                        "the domain holds no lattice point (empty particle set)",
                    ));
                }
            }
            Ok(())
        };
        let check_lattice = |lattice: Lattice| {
            if lattice == Lattice::Glass && d == 1 {
                return Err(bad(
                    "particles.lattice",
                    "glass".into(),
                    "a glass needs dimension 2 or 3",
                ));
            }
            Ok(())
        };
        match &self.particles {
            ParticlesSpec::Riemann {
                interface,
                count_left,
                left,
                right,
                perturbation,
                boundary_supports,
                lattice,
            } => {
                if dust {
                    errs.push(bad(
                        "particles.kind",
                        "riemann".into(),
                        "a Riemann problem needs a fluid EOS, not dust",
                    ));
                }
                if !interface.is_finite() {
                    errs.push(bad(
                        "particles.interface",
                        interface.to_string(),
                        "must be finite",
                    ));
                }
                if *count_left == 0 {
                    errs.push(bad(
                        "particles.count_left",
                        "0".into(),
                        "the particle set must not be empty",
                    ));
                }
                if dom.lo.is_empty() || dom.hi.is_empty() {
                    errs.push(bad(
                        "domain",
                        "absent".into(),
                        "a Riemann problem needs domain.lo and domain.hi",
                    ));
                } else if !(dom.lo[0] < *interface && *interface < dom.hi[0]) {
                    errs.push(bad(
                        "particles.interface",
                        interface.to_string(),
                        "must lie inside the domain along x",
                    ));
                }
                note(&mut errs, state("particles.left", left));
                note(&mut errs, state("particles.right", right));
                if !(perturbation.is_finite() && (0.0..0.5).contains(perturbation)) {
                    errs.push(bad(
                        "particles.perturbation",
                        perturbation.to_string(),
                        "must be in [0, 0.5)",
                    ));
                }
                if !(boundary_supports.is_finite()
                    && (*boundary_supports == 0.0 || *boundary_supports >= 1.0))
                {
                    errs.push(bad(
                        "particles.boundary_supports",
                        boundary_supports.to_string(),
                        "must be 0 (open ends) or at least 1 kernel support",
                    ));
                }
                if *boundary_supports > 0.0 && dom.periodic.first().copied().unwrap_or(false) {
                    errs.push(bad(
                        "particles.boundary_supports",
                        boundary_supports.to_string(),
                        "held end layers need an open x axis (domain.periodic[0] is true)",
                    ));
                }
                if *lattice == RiemannLattice::Glass {
                    let transverse_periodic =
                        (1..self.dimension).all(|k| dom.periodic.get(k).copied().unwrap_or(false));
                    if self.dimension == 1 || !transverse_periodic {
                        errs.push(bad(
                            "particles.lattice",
                            "glass".into(),
                            "a glass is relaxed in a periodic tile: it needs dimension 2 or 3 \
                             with every transverse axis periodic",
                        ));
                    }
                }
            }
            ParticlesSpec::Uniform {
                spacing,
                state: s,
                perturbation,
                lattice,
            } => {
                note(&mut errs, check_lattice(*lattice));
                note(&mut errs, pos("particles.spacing", *spacing));
                note(&mut errs, state("particles.state", s));
                if !(perturbation.is_finite() && (0.0..0.5).contains(perturbation)) {
                    errs.push(bad(
                        "particles.perturbation",
                        perturbation.to_string(),
                        "must be in [0, 0.5)",
                    ));
                }
                note(&mut errs, lattice_box(*spacing));
            }
            ParticlesSpec::Blast {
                spacing,
                ambient,
                p_blast,
                radius,
                lattice,
                ..
            } => {
                note(&mut errs, pos("particles.spacing", *spacing));
                note(&mut errs, state("particles.ambient", ambient));
                note(&mut errs, pos("particles.p_blast", *p_blast));
                note(&mut errs, pos("particles.radius", *radius));
                note(&mut errs, lattice_box(*spacing));
                note(&mut errs, check_lattice(*lattice));
            }
            ParticlesSpec::ShearLayers {
                spacing,
                lattice,
                n,
                p,
                velocity,
                width,
                amplitude,
                sigma,
                mode,
            } => {
                if dust {
                    errs.push(bad(
                        "particles.kind",
                        "shear_layers".into(),
                        "shear layers need a fluid EOS, not dust",
                    ));
                }
                if !(2..=3).contains(&d) {
                    errs.push(bad(
                        "dimension",
                        d.to_string(),
                        "shear layers need dimension 2 or 3",
                    ));
                }
                let periodic_xy = (0..2).all(|k| dom.periodic.get(k).copied().unwrap_or(false));
                if !periodic_xy {
                    errs.push(bad(
                        "domain.periodic",
                        format!("{:?}", dom.periodic),
                        "shear layers need periodic x and y axes (the streams and the two \
                         layers wrap around)",
                    ));
                }
                note(&mut errs, pos("particles.spacing", *spacing));
                note(&mut errs, pos("particles.n", *n));
                note(&mut errs, pos("particles.p", *p));
                note(&mut errs, pos("particles.width", *width));
                note(&mut errs, pos("particles.sigma", *sigma));
                if !(velocity.is_finite() && velocity.abs() < 1.0) {
                    errs.push(bad(
                        "particles.velocity",
                        velocity.to_string(),
                        "|velocity| must be below 1",
                    ));
                }
                if !(amplitude.is_finite() && amplitude.abs() + velocity.abs() < 1.0) {
                    errs.push(bad(
                        "particles.amplitude",
                        amplitude.to_string(),
                        "|amplitude| + |velocity| must be below 1 (the seeded speed)",
                    ));
                }
                if *mode == 0 {
                    errs.push(bad(
                        "particles.mode",
                        "0".into(),
                        "must be at least 1 wavelength across the box",
                    ));
                }
                note(&mut errs, lattice_box(*spacing));
                note(&mut errs, check_lattice(*lattice));
            }
            ParticlesSpec::Geodesics { list, orbits } => {
                if !dust {
                    errs.push(bad(
                        "particles.kind",
                        "geodesics".into(),
                        "test particles need eos.kind = \"dust\"",
                    ));
                }
                if list.is_empty() && orbits.is_empty() {
                    errs.push(bad(
                        "particles.list",
                        "[]".into(),
                        "the particle set must not be empty",
                    ));
                }
                for (i, o) in orbits.iter().enumerate() {
                    note(
                        &mut errs,
                        pos(&format!("particles.orbits[{i}].radius"), o.radius),
                    );
                    note(
                        &mut errs,
                        pos(
                            &format!("particles.orbits[{i}].omega_factor"),
                            o.omega_factor,
                        ),
                    );
                    if !curved {
                        errs.push(bad(
                            "particles.orbits",
                            format!("{} entries", orbits.len()),
                            "orbits need a black-hole spacetime",
                        ));
                    }
                }
                for (i, g) in list.iter().enumerate() {
                    if !g.x.iter().chain(g.u.iter()).all(|c| c.is_finite()) {
                        errs.push(bad(
                            &format!("particles.list[{i}]"),
                            format!("x = {:?}, u = {:?}", g.x, g.u),
                            "must be finite",
                        ));
                    }
                    // Beyond |U| ~ 1e8, 1 + U^2 rounds to U^2: the particle is null to
                    // double precision and its Lorentz factor and energy are rounding noise.
                    let u2: f64 = g.u.iter().map(|c| c * c).sum();
                    if !(u2 < MAX_DUST_U * MAX_DUST_U) {
                        errs.push(bad(
                            &format!("particles.list[{i}].u"),
                            format!("{:?}", g.u),
                            &format!(
                                "|U_i| must be below {MAX_DUST_U:e} (beyond it 1 + U^2 rounds \
                                 to U^2: the particle is no longer timelike in double precision)"
                            ),
                        ));
                    }
                }
            }
            ParticlesSpec::Michel {
                sonic_radius,
                sonic_density,
                accretion_radius,
                inner_boundary_radius,
                outer_radius,
                count,
                spacing_ratio,
                held_shells,
            } => {
                let mass = self.check_inflow(
                    &mut errs,
                    &bad,
                    "Michel accretion",
                    *accretion_radius,
                    *inner_boundary_radius,
                    *outer_radius,
                    *count,
                    *spacing_ratio,
                    *held_shells,
                );
                if !matches!(self.eos, EosSpec::IdealGas { .. }) {
                    errs.push(bad(
                        "eos.kind",
                        "not ideal_gas".into(),
                        "Michel accretion needs eos.kind = \"ideal_gas\"",
                    ));
                }
                note(&mut errs, pos("particles.sonic_density", *sonic_density));
                if !(sonic_radius.is_finite() && (mass.is_nan() || *sonic_radius > 6.0 * mass)) {
                    errs.push(bad(
                        "particles.sonic_radius",
                        sonic_radius.to_string(),
                        "must exceed 6 M (c_s^2 < 1/3 at the sonic point)",
                    ));
                }
            }
            ParticlesSpec::GeodesicInflow {
                density,
                reference_radius,
                accretion_radius,
                inner_boundary_radius,
                outer_radius,
                count,
                spacing_ratio,
                held_shells,
            } => {
                let mass = self.check_inflow(
                    &mut errs,
                    &bad,
                    "geodesic inflow",
                    *accretion_radius,
                    *inner_boundary_radius,
                    *outer_radius,
                    *count,
                    *spacing_ratio,
                    *held_shells,
                );
                if !matches!(self.eos, EosSpec::Polytrope { .. }) {
                    errs.push(bad(
                        "eos.kind",
                        "not polytrope".into(),
                        "geodesic inflow needs eos.kind = \"polytrope\" (a cold gas: choose k so \
                         that the pressure is negligible)",
                    ));
                }
                note(&mut errs, pos("particles.density", *density));
                if !(reference_radius.is_finite()
                    && (mass.is_nan() || *reference_radius > 2.0 * mass))
                {
                    errs.push(bad(
                        "particles.reference_radius",
                        reference_radius.to_string(),
                        "must lie outside the horizon, r > 2 M",
                    ));
                }
            }
            ParticlesSpec::Star {
                mass,
                radius,
                index,
                count,
                mass_unit,
                center,
                relax,
                orbit,
            } => {
                note(&mut errs, pos("particles.mass", *mass));
                note(&mut errs, pos("particles.radius", *radius));
                note(&mut errs, pos("particles.mass_unit", *mass_unit));
                if !(index.is_finite() && *index > 0.0 && *index < 5.0) {
                    errs.push(bad(
                        "particles.index",
                        index.to_string(),
                        "a polytrope of finite radius needs 0 < n < 5",
                    ));
                }
                if *count < 64 {
                    errs.push(bad(
                        "particles.count",
                        count.to_string(),
                        "a star needs at least 64 particles",
                    ));
                }
                if !center.iter().all(|c| c.is_finite()) {
                    errs.push(bad(
                        "particles.center",
                        format!("{center:?}"),
                        "must be finite",
                    ));
                }
                if let Some(r) = relax
                    && !(r.is_finite() && *r >= 0.0)
                {
                    errs.push(bad(
                        "particles.relax",
                        r.to_string(),
                        "must be finite and >= 0 (dynamical times)",
                    ));
                }
                if !matches!(self.eos, EosSpec::IdealGas { .. }) {
                    errs.push(bad(
                        "eos.kind",
                        "not ideal_gas".into(),
                        "a star needs eos.kind = \"ideal_gas\" (its entropy profile is set \
                         from the Lane-Emden solution)",
                    ));
                }
                if !self.effects.self_gravity {
                    errs.push(bad(
                        "effects.self_gravity",
                        "false".into(),
                        "a star needs effects.self_gravity = true (without its own gravity it \
                         is not in equilibrium)",
                    ));
                }
                if let Some(o) = orbit {
                    if !matches!(self.spacetime, SpacetimeSpec::KerrSchild { .. }) {
                        errs.push(bad(
                            "particles.orbit",
                            "present".into(),
                            "an orbit about a black hole needs spacetime.kind = \"kerr_schild\"",
                        ));
                    }
                    note(&mut errs, pos("particles.orbit.beta", o.beta));
                    if !(o.start.is_finite() && o.start > 1.0) {
                        errs.push(bad(
                            "particles.orbit.start",
                            o.start.to_string(),
                            "must exceed 1 (tidal radii): the star starts outside its tidal \
                             radius",
                        ));
                    }
                    if !(o.inclination.is_finite() && (0.0..=90.0).contains(&o.inclination)) {
                        errs.push(bad(
                            "particles.orbit.inclination",
                            o.inclination.to_string(),
                            "must lie in [0, 90] degrees (the orbit's sense is orbit.sense)",
                        ));
                    }
                    if !(o.eccentricity.is_finite()
                        && o.eccentricity > 0.0
                        && o.eccentricity <= 1.0)
                    {
                        errs.push(bad(
                            "particles.orbit.eccentricity",
                            o.eccentricity.to_string(),
                            "must lie in (0, 1] (1: parabolic)",
                        ));
                    }
                    if let Some(r) = o.accretion_radius {
                        let horizon = match self.spacetime {
                            SpacetimeSpec::KerrSchild { mass, spin } => {
                                mass + (mass * mass - spin * spin).max(0.0).sqrt()
                            }
                            _ => f64::NAN,
                        };
                        if !(r.is_finite() && (horizon.is_nan() || r > horizon)) {
                            errs.push(bad(
                                "particles.orbit.accretion_radius",
                                r.to_string(),
                                &format!(
                                    "must be finite and outside the outer horizon r_+ = {horizon} \
                                     (Boyer-Lindquist r)"
                                ),
                            ));
                        }
                    }
                }
            }
            ParticlesSpec::FromSnapshot { path } => {
                if path.is_empty() {
                    errs.push(bad(
                        "particles.path",
                        "\"\"".into(),
                        "must name a snapshot file",
                    ));
                }
            }
        }
        if dust
            && !matches!(
                self.particles,
                ParticlesSpec::Geodesics { .. } | ParticlesSpec::FromSnapshot { .. }
            )
        {
            errs.push(bad(
                "eos.kind",
                "dust".into(),
                "dust needs particles.kind = \"geodesics\"",
            ));
        }
        let e = &self.effects;
        if e.conductivity && !e.viscosity {
            errs.push(bad(
                "effects.conductivity",
                "true".into(),
                "conductivity without viscosity is not supported",
            ));
        }
        if !(e.alpha_min.is_finite()
            && e.alpha_min >= 0.0
            && e.alpha_max.is_finite()
            && e.alpha_max >= e.alpha_min)
        {
            errs.push(bad(
                "effects.alpha_max",
                e.alpha_max.to_string(),
                "need 0 <= alpha_min <= alpha_max",
            ));
        }
        if !(e.decay.is_finite() && e.decay >= 0.0) {
            errs.push(bad(
                "effects.decay",
                e.decay.to_string(),
                "must be finite and >= 0",
            ));
        }
        if !(e.alpha_u.is_finite() && e.alpha_u >= 0.0) {
            errs.push(bad(
                "effects.alpha_u",
                e.alpha_u.to_string(),
                "must be finite and >= 0",
            ));
        }
        if e.reconstruction != ReconstructionKind::None && !e.viscosity {
            errs.push(bad(
                "effects.reconstruction",
                e.reconstruction.name().to_string(),
                "reconstructs the dissipation's jumps: needs effects.viscosity = true",
            ));
        }
        if let Some(g) = e.gradient
            && e.reconstruction == ReconstructionKind::None
        {
            errs.push(bad(
                "effects.gradient",
                g.name().to_string(),
                "has no effect without effects.reconstruction = \"van_leer\" or \"minmod\"",
            ));
        }
        if e.force_gradient != GradientKind::Kernel && matches!(self.eos, EosSpec::Dust) {
            errs.push(bad(
                "effects.force_gradient",
                e.force_gradient.name().to_string(),
                "is a choice of the fluid's pair forces: dust has none (geodesics)",
            ));
        }
        if e.signal_speed != CourantSpeed::Coordinate && !e.viscosity {
            errs.push(bad(
                "effects.signal_speed",
                "relative".to_string(),
                "is the viscosity's signal speed: it has no effect with effects.viscosity = false",
            ));
        }
        if e.thermal == ThermalKind::Entropy {
            let why = if !matches!(self.eos, EosSpec::IdealGas { .. }) {
                Some("needs eos.kind = \"ideal_gas\" (the entropy variable is P / n^Gamma)")
            } else if e.force_gradient != GradientKind::Kernel {
                Some(
                    "needs effects.force_gradient = \"kernel\" (the matrix-corrected pressure \
                     terms do not conserve the entropy the heating is measured against)",
                )
            } else if matches!(
                self.particles,
                ParticlesSpec::Michel { .. } | ParticlesSpec::GeodesicInflow { .. }
            ) {
                Some("is not built for a radial inflow (its injected shells carry e only)")
            } else {
                None
            };
            if let Some(why) = why {
                errs.push(bad("effects.thermal", "entropy".to_string(), why));
            }
        }
        if let Some(theta) = e.opening_angle {
            if !e.self_gravity {
                errs.push(bad(
                    "effects.opening_angle",
                    theta.to_string(),
                    "has no effect without effects.self_gravity = true",
                ));
            } else if !(0.0..=1.0).contains(&theta) {
                errs.push(bad(
                    "effects.opening_angle",
                    theta.to_string(),
                    "must lie in [0, 1] (0: direct summation)",
                ));
            }
        }
        if e.self_gravity {
            let why = if dust {
                Some("is the fluid's own gravity: dust particles are test particles")
            } else if self.dimension != 3 {
                Some("needs dimension = 3")
            } else if dom.periodic.iter().any(|&p| p) {
                Some("needs an open box (no periodic axis: the potential has no periodic images)")
            } else if self.integrator.time_bins > 0 {
                Some("is not yet available with individual time steps (integrator.time_bins > 0)")
            } else {
                None
            };
            if let Some(why) = why {
                errs.push(bad("effects.self_gravity", "true".into(), why));
            }
        }
        let it = &self.integrator;
        note(&mut errs, pos("integrator.courant", it.courant));
        // dt = courant h / c_signal: above 1 a step carries a signal further than a smoothing
        // length, and the explicit schemes here are unstable (SSP-RK3's SSP coefficient is 1).
        if it.courant > 1.0 {
            errs.push(bad(
                "integrator.courant",
                it.courant.to_string(),
                "must be at most 1 (a larger step outruns the signal across a smoothing length: \
                 unstable)",
            ));
        }
        note(&mut errs, pos("integrator.max_dt", it.max_dt));
        if !(it.accel.is_finite() && it.accel >= 0.0) {
            errs.push(bad(
                "integrator.accel",
                it.accel.to_string(),
                "must be finite and >= 0",
            ));
        }
        if let Some(dt) = it.fixed_dt {
            note(&mut errs, pos("integrator.fixed_dt", dt));
        }
        if it.courant_speed != super::CourantSpeed::Coordinate && dust {
            errs.push(bad(
                "integrator.courant_speed",
                "relative".into(),
                "is a fluid's signal speed: dust steps by max_dt",
            ));
        }
        if it.time_bins > 0 {
            let why = if it.time_bins > super::MAX_TIME_BINS {
                Some("must be at most 40 (steps of max_dt / 2^40 at the finest)")
            } else if it.kind != IntegratorKind::Leapfrog {
                Some("individual time steps need integrator.kind = \"leapfrog\"")
            } else if it.fixed_dt.is_some() {
                Some("individual time steps need the adaptive control (no integrator.fixed_dt)")
            } else if matches!(self.eos, EosSpec::Dust) {
                Some("individual time steps are for fluids, not dust (geodesics step together)")
            } else {
                None
            };
            if let Some(why) = why {
                errs.push(bad("integrator.time_bins", it.time_bins.to_string(), why));
            }
        }
        if !(self.output.every > 0.0) {
            errs.push(bad(
                "output.every",
                self.output.every.to_string(),
                "must be > 0",
            ));
        }
        let origin = self.start_time();
        let outputs = (self.end_time - origin) / self.output.every;
        if self.output.every > 0.0 && outputs > MAX_SNAPSHOTS as f64 {
            errs.push(bad(
                "output.every",
                self.output.every.to_string(),
                &format!(
                    "gives {outputs:.3e} snapshots from t = {origin} to end_time = {}; at most \
                     {MAX_SNAPSHOTS} are written by one run (raise every)",
                    self.end_time
                ),
            ));
        }
        if self.end_time <= origin {
            errs.push(bad(
                "end_time",
                self.end_time.to_string(),
                &format!("must lie after the start time t0 = {origin}"),
            ));
        }
        // Dust particles are geodesic test particles: no density sum, so no kernel. A kernel
        // chosen for them would be silently unused.
        if dust && self.kernel != KernelSpec::default() {
            let (key, value) = if self.kernel.kind != KernelSpec::default().kind {
                ("kernel.kind", self.kernel.kind.name().to_string())
            } else {
                (
                    "kernel.eta",
                    format!("{:?}", self.kernel.eta.unwrap_or(f64::NAN)),
                )
            };
            errs.push(bad(
                key,
                value,
                "eos.kind = \"dust\" evolves test particles on geodesics, which use no kernel \
                 (remove the [kernel] table)",
            ));
        }
        match errs.len() {
            0 => Ok(()),
            1 => Err(errs.remove(0)),
            _ => Err(SceneError::Several {
                file: file.to_owned(),
                errors: errs,
            }),
        }
    }
}

/// Keeps a check's error for the report.
impl Scene {
    /// The checks that Michel accretion and geodesic inflow share (the spacetime, the radii,
    /// the shells, the dimension); returns the hole's mass (NaN if the spacetime has none, an
    /// error already pushed).
    #[allow(clippy::too_many_arguments)]
    fn check_inflow(
        &self,
        errs: &mut Vec<SceneError>,
        bad: &dyn Fn(&str, String, &str) -> SceneError,
        what: &str,
        accretion_radius: f64,
        inner_boundary_radius: Option<f64>,
        outer_radius: f64,
        count: usize,
        spacing_ratio: Option<f64>,
        held_shells: Option<usize>,
    ) -> f64 {
        if let Some(rb) = inner_boundary_radius
            && !(rb >= accretion_radius && rb < outer_radius)
        {
            errs.push(bad(
                "particles.inner_boundary_radius",
                rb.to_string(),
                "need accretion_radius <= inner_boundary_radius < outer_radius",
            ));
        }
        if let Some(q) = spacing_ratio
            && !(q.is_finite() && (0.01..=100.0).contains(&q))
        {
            errs.push(bad(
                "particles.spacing_ratio",
                q.to_string(),
                "radial over on-shell spacing must lie in [0.01, 100]",
            ));
        }
        if held_shells == Some(0) {
            errs.push(bad(
                "particles.held_shells",
                "0".into(),
                "at least one shell must be held (the injection edge needs a boundary)",
            ));
        }
        // The radii are checked against the hole's mass; without Kerr-Schild there is none
        // to check them against.
        let (mass, spin) = if let SpacetimeSpec::KerrSchild { mass, spin } = self.spacetime {
            (mass, spin)
        } else {
            errs.push(bad(
                "spacetime.kind",
                self.spacetime.name().into(),
                &format!("{what} needs kind = \"kerr_schild\""),
            ));
            (f64::NAN, 0.0)
        };
        // Kerr-Schild coordinates are regular through the horizon, so the accretion radius may
        // lie inside it (as the inner boundaries of grid codes in these coordinates do), but
        // it must keep clear of the singularity: the Kerr-Schild r stays above r_+ / 2 on the
        // whole sphere |x| = accretion_radius (its least r, on the equator, is
        // sqrt(|x|^2 - a^2)).
        let r_plus = mass + (mass * mass - spin * spin).max(0.0).sqrt();
        let least = (0.25 * r_plus * r_plus + spin * spin).sqrt();
        if !(accretion_radius.is_finite() && (mass.is_nan() || accretion_radius > least)) {
            errs.push(bad(
                "particles.accretion_radius",
                accretion_radius.to_string(),
                &format!(
                    "must keep clear of the singularity: |x| > sqrt(r_+^2 / 4 + a^2) = {least} \
                     (Kerr-Schild r above r_+ / 2 everywhere on the sphere)"
                ),
            ));
        }
        // The inner layer is set to the Schwarzschild radial state at its |x| every step. On a
        // spinning hole that state fixes u^t only outside the ergoregion: where g_tt > 0 both
        // roots of g_{mu nu} u^mu u^nu = -1 for its u^i are future-directed, or neither is real
        // (slow inflow), so the set-up would pick one or clamp. The ergosurface is
        // r = M + sqrt(M^2 - a^2 cos^2 theta) (e.g. Visser 2007, arXiv:0706.0622, sec. 3), at
        // Kerr-Schild |x|^2 = r^2 + a^2 sin^2 theta: its largest |x| is sqrt(4 M^2 + a^2), on
        // the equator.
        let ergo = (4.0 * mass * mass + spin * spin).sqrt();
        if let Some(rb) = inner_boundary_radius
            && spin != 0.0
            && rb > accretion_radius
            && accretion_radius < ergo
        {
            errs.push(bad(
                "particles.accretion_radius",
                accretion_radius.to_string(),
                &format!(
                    "with an inner layer (inner_boundary_radius = {rb}) on a spinning hole \
                     (spin = {spin}) the layer is held on the Schwarzschild radial state, which \
                     has no physical counterpart inside the ergoregion: need accretion_radius \
                     >= sqrt(4 M^2 + a^2) = {ergo}, or no inner layer"
                ),
            ));
        }
        if !(outer_radius > accretion_radius) {
            errs.push(bad(
                "particles.outer_radius",
                outer_radius.to_string(),
                "must exceed accretion_radius",
            ));
        }
        if !outer_radius.is_finite() {
            errs.push(bad(
                "particles.outer_radius",
                outer_radius.to_string(),
                "must be finite",
            ));
        }
        if count == 0 {
            errs.push(bad(
                "particles.count",
                "0".into(),
                "the particle set must not be empty",
            ));
        }
        if self.dimension != 3 {
            errs.push(bad(
                "dimension",
                self.dimension.to_string(),
                &format!("{what} is 3D"),
            ));
        }
        mass
    }
}

fn note(errs: &mut Vec<SceneError>, checked: Result<(), SceneError>) {
    if let Err(e) = checked {
        errs.push(e);
    }
}

fn check_gamma(
    bad: &impl Fn(&str, String, &str) -> SceneError,
    key: &str,
    gamma: f64,
) -> Result<(), SceneError> {
    if gamma > 1.0 && gamma <= 2.0 {
        Ok(())
    } else {
        Err(bad(key, gamma.to_string(), "must lie in (1, 2]"))
    }
}
