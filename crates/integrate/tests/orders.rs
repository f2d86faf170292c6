//! Measured convergence orders on ODEs with exact solutions: the test fits the order from four
//! step sizes and asserts it, not just closeness.

use grsph_integrate::{
    DriftRhs, LeapfrogParams, Rhs, TimestepControl, Workspace, leapfrog, leapfrog_kdk, ssp_rk2,
    ssp_rk3,
};

mod common;
use common::Qp;

/// Non-separable linear Hamiltonian flow H = b p^2 / 2 + a q p - c q^2 / 2:
/// q' = a q + b p, p' = c q - a p, i.e. y' = M y with M^2 = -omega^2 I,
/// so y(t) = [cos(omega t) I + sin(omega t) / omega M] y(0).
struct Linear {
    a: f64,
    b: f64,
    c: f64,
}

impl Rhs<Qp> for Linear {
    type Error = ();
    fn eval(&mut self, _t: f64, y: &Qp, d: &mut Qp) -> Result<(), ()> {
        d.0 = self.a * y.0 + self.b * y.1;
        d.1 = self.c * y.0 - self.a * y.1;
        Ok(())
    }
}

impl Linear {
    fn exact(&self, t: f64, y0: &Qp) -> Qp {
        let w = (-(self.a * self.a + self.b * self.c)).sqrt();
        let (c, s) = ((w * t).cos(), (w * t).sin() / w);
        Qp(
            c * y0.0 + s * (self.a * y0.0 + self.b * y0.1),
            c * y0.1 + s * (self.c * y0.0 - self.a * y0.1),
        )
    }
}

/// Logistic-type nonlinear ODE y' = -y^2 in both components: y(t) = y0 / (1 + y0 t).
struct Riccati;

impl Rhs<Qp> for Riccati {
    type Error = ();
    fn eval(&mut self, _t: f64, y: &Qp, d: &mut Qp) -> Result<(), ()> {
        d.0 = -y.0 * y.0;
        d.1 = -y.1 * y.1;
        Ok(())
    }
}

#[derive(Clone, Copy)]
enum Method {
    Rk2,
    Rk3,
    Leapfrog,
    ExplicitLeapfrog,
}

fn integrate<F: Rhs<Qp, Error = ()>>(
    f: &mut F,
    m: Method,
    y0: &Qp,
    t_end: f64,
    steps: usize,
) -> Qp {
    let dt = t_end / steps as f64;
    let mut y = y0.clone();
    let mut ws = Workspace::new(&y);
    let lp = LeapfrogParams {
        implicit: true,
        tol: 1e-15,
        max_iter: 100,
    };
    let explicit = LeapfrogParams {
        implicit: false,
        ..lp
    };
    for k in 0..steps {
        let t = k as f64 * dt;
        match m {
            Method::Rk2 => ssp_rk2(f, t, dt, &mut y, &mut ws).unwrap(),
            Method::Rk3 => ssp_rk3(f, t, dt, &mut y, &mut ws).unwrap(),
            Method::Leapfrog => leapfrog(f, t, dt, &mut y, &mut ws, &lp).unwrap(),
            Method::ExplicitLeapfrog => leapfrog(f, t, dt, &mut y, &mut ws, &explicit).unwrap(),
        }
    }
    y
}

/// Least-squares slope of log(error) against log(dt) over step counts 20, 40, 80, 160.
fn measured_order(errors: &[f64]) -> f64 {
    let xs: Vec<f64> = (0..errors.len()).map(|k| -(k as f64) * 2f64.ln()).collect();
    let ys: Vec<f64> = errors.iter().map(|e| e.ln()).collect();
    let n = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let num: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let den: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    num / den
}

fn order_on_linear(m: Method) -> f64 {
    let mut f = Linear {
        a: 0.3,
        b: 1.0,
        c: -1.0,
    };
    let y0 = Qp(1.0, 0.2);
    let exact = f.exact(10.0, &y0);
    let errs: Vec<f64> = [20, 40, 80, 160]
        .iter()
        .map(|&n| {
            let y = integrate(&mut f, m, &y0, 10.0, n);
            (y.0 - exact.0).abs().max((y.1 - exact.1).abs())
        })
        .collect();
    measured_order(&errs)
}

fn order_on_riccati(m: Method) -> f64 {
    let y0 = Qp(1.0, 2.0);
    let t = 3.0;
    let exact = Qp(1.0 / (1.0 + t), 2.0 / (1.0 + 2.0 * t));
    let errs: Vec<f64> = [20, 40, 80, 160]
        .iter()
        .map(|&n| {
            let y = integrate(&mut Riccati, m, &y0, t, n);
            (y.0 - exact.0).abs().max((y.1 - exact.1).abs())
        })
        .collect();
    measured_order(&errs)
}

// Asymptotic orders are reached to within ~0.1 at these step sizes (errors 1e-3..1e-9, far above
// round-off); a method of the wrong order would miss by >= 0.8.
#[test]
fn ssp_rk2_is_second_order() {
    let o = order_on_linear(Method::Rk2);
    assert!((o - 2.0).abs() < 0.15, "order {o}");
    let o = order_on_riccati(Method::Rk2);
    assert!((o - 2.0).abs() < 0.15, "order {o}");
}

#[test]
fn ssp_rk3_is_third_order() {
    let o = order_on_linear(Method::Rk3);
    assert!((o - 3.0).abs() < 0.15, "order {o}");
    let o = order_on_riccati(Method::Rk3);
    assert!((o - 3.0).abs() < 0.15, "order {o}");
}

#[test]
fn leapfrog_is_second_order_on_a_non_separable_flow() {
    let o = order_on_linear(Method::Leapfrog);
    assert!((o - 2.0).abs() < 0.15, "order {o}");
}

#[test]
fn explicit_leapfrog_is_second_order_on_a_separable_flow_and_first_on_a_non_separable_one() {
    // Separable (a = 0): q' = p, p' = -q.
    let mut f = Linear {
        a: 0.0,
        b: 1.0,
        c: -1.0,
    };
    let y0 = Qp(1.0, 0.2);
    let exact = f.exact(10.0, &y0);
    let errs: Vec<f64> = [20, 40, 80, 160]
        .iter()
        .map(|&n| {
            let y = integrate(&mut f, Method::ExplicitLeapfrog, &y0, 10.0, n);
            (y.0 - exact.0).abs().max((y.1 - exact.1).abs())
        })
        .collect();
    let o = measured_order(&errs);
    assert!((o - 2.0).abs() < 0.15, "order {o}");
    // The cross dependences (a != 0) make it first order, as documented.
    let o = order_on_linear(Method::ExplicitLeapfrog);
    assert!((o - 1.0).abs() < 0.15, "order {o}");
}

#[test]
fn leapfrog_conserves_the_quadratic_invariant_of_a_harmonic_oscillator() {
    // q' = p, p' = -q: KDK keeps H = (q^2 + p^2)/2 bounded (symplectic); after 1000 periods the
    // energy error stays at its O(dt^2) oscillation amplitude instead of drifting.
    let mut f = Linear {
        a: 0.0,
        b: 1.0,
        c: -1.0,
    };
    let y0 = Qp(1.0, 0.0);
    let steps_per_period = 50;
    let y = integrate(
        &mut f,
        Method::Leapfrog,
        &y0,
        1000.0 * std::f64::consts::TAU,
        1000 * steps_per_period,
    );
    let energy = 0.5 * (y.0 * y.0 + y.1 * y.1);
    let dt = std::f64::consts::TAU / steps_per_period as f64;
    // Amplitude of the modified-energy oscillation: dt^2 / 8 relative.
    assert!(
        (energy - 0.5).abs() < 0.5 * dt * dt / 4.0,
        "energy {energy}"
    );
}

#[test]
fn timestep_control_takes_the_most_restrictive_particle() {
    let c = TimestepControl::Adaptive {
        courant: 0.3,
        accel: 0.25,
        max: 1.0,
    };
    let dt = c.dt(&[1.0, 0.1, 2.0], &[1.0, 1.0, 0.5], &[0.0, 0.0, 1e4]);
    // Courant: 0.3 * 0.1 / 1 = 0.03; acceleration: 0.25 sqrt(2 / 1e4) = 0.0035.
    assert!((dt - 0.25 * (2e-4f64).sqrt()).abs() < 1e-15);
    assert_eq!(
        TimestepControl::Fixed(0.01)
            .dt(&[1.0], &[1e9], &[1e9])
            .to_bits(),
        0.01f64.to_bits()
    );
    assert_eq!(c.dt(&[], &[], &[]).to_bits(), 1.0f64.to_bits());
}

/// The linear flow with its velocities available on their own, for `leapfrog_kdk`.
impl DriftRhs<Qp> for Linear {
    fn drift_rates(&mut self, _t: f64, y: &Qp, d: &mut Qp) -> Result<(), ()> {
        d.0 = self.a * y.0 + self.b * y.1;
        Ok(())
    }
    fn velocity_depends_on_position(&self) -> bool {
        self.a != 0.0
    }
}

/// `leapfrog_kdk` over `steps` steps, and how many full evaluations it made.
fn integrate_kdk(f: &mut Counted, y0: &Qp, t_end: f64, steps: usize) -> (Qp, usize) {
    let dt = t_end / steps as f64;
    let mut y = y0.clone();
    let mut ws = Workspace::new(&y);
    let mut k = y.clone();
    f.eval(0.0, &y, &mut k).unwrap();
    let lp = LeapfrogParams {
        implicit: false,
        tol: 1e-15,
        max_iter: 100,
    };
    for s in 0..steps {
        leapfrog_kdk(f, s as f64 * dt, dt, &mut y, &mut ws, &mut k, &lp).unwrap();
    }
    (y, f.evals)
}

/// `Linear` with a count of its full evaluations.
struct Counted {
    f: Linear,
    evals: usize,
}

impl Rhs<Qp> for Counted {
    type Error = ();
    fn eval(&mut self, t: f64, y: &Qp, d: &mut Qp) -> Result<(), ()> {
        self.evals += 1;
        self.f.eval(t, y, d)
    }
}

impl DriftRhs<Qp> for Counted {
    fn drift_rates(&mut self, t: f64, y: &Qp, d: &mut Qp) -> Result<(), ()> {
        self.f.drift_rates(t, y, d)
    }
    fn velocity_depends_on_position(&self) -> bool {
        self.f.velocity_depends_on_position()
    }
}

fn kdk_order(a: f64) -> f64 {
    let y0 = Qp(1.0, 0.2);
    let exact = Linear { a, b: 1.0, c: -1.0 }.exact(10.0, &y0);
    let errs: Vec<f64> = [20, 40, 80, 160]
        .iter()
        .map(|&n| {
            let mut f = Counted {
                f: Linear { a, b: 1.0, c: -1.0 },
                evals: 0,
            };
            let (y, evals) = integrate_kdk(&mut f, &y0, 10.0, n);
            // One full evaluation per step, plus the one at the start.
            assert_eq!(evals, n + 1);
            (y.0 - exact.0).abs().max((y.1 - exact.1).abs())
        })
        .collect();
    measured_order(&errs)
}

#[test]
fn one_evaluation_leapfrog_is_second_order_also_on_a_non_separable_flow() {
    // a = 0.3: F depends on p and v on q (the cross dependences that make the three-evaluation
    // explicit leapfrog first order); a = 0: separable.
    for a in [0.3, 0.0] {
        let o = kdk_order(a);
        assert!((o - 2.0).abs() < 0.15, "a = {a}: order {o}");
    }
}

#[test]
fn one_evaluation_leapfrog_is_the_symplectic_leapfrog_on_a_separable_flow() {
    // q' = p, p' = -q: the same steps as the three-evaluation kick-drift-kick up to rounding
    // (the predictor is unused when F depends on q only; 1e-9 is round-off accumulated over
    // 50,000 steps), and the energy stays bounded over 1000 periods.
    let y0 = Qp(1.0, 0.0);
    let steps_per_period = 50;
    let periods = 1000;
    let t_end = periods as f64 * std::f64::consts::TAU;
    let mut f = Counted {
        f: Linear {
            a: 0.0,
            b: 1.0,
            c: -1.0,
        },
        evals: 0,
    };
    let (y, _) = integrate_kdk(&mut f, &y0, t_end, periods * steps_per_period);
    let energy = 0.5 * (y.0 * y.0 + y.1 * y.1);
    let dt = std::f64::consts::TAU / steps_per_period as f64;
    // The same bound as the implicit leapfrog's test: the modified energy's O(dt^2) amplitude.
    assert!(
        (energy - 0.5).abs() < 0.5 * dt * dt / 4.0,
        "energy {energy}"
    );
    let reference = integrate(
        &mut Linear {
            a: 0.0,
            b: 1.0,
            c: -1.0,
        },
        Method::ExplicitLeapfrog,
        &y0,
        t_end,
        periods * steps_per_period,
    );
    assert!(
        (y.0 - reference.0).abs() < 1e-9 && (y.1 - reference.1).abs() < 1e-9,
        "{y:?} against the explicit kick-drift-kick {reference:?}"
    );
}
