//! A step whose right-hand side fails leaves the state as it found it, for the methods whose
//! documentation says so (SSP-RK2, SSP-RK3, the implicit leapfrog, the one-evaluation
//! kick-drift-kick): the time loop repeats such a step from `y` itself, without a copy.

use grsph_integrate::{
    DriftRhs, LeapfrogParams, Rhs, StepError, Workspace, leapfrog_from, leapfrog_kdk, ssp_rk2_from,
    ssp_rk3_from,
};

mod common;
use common::Qp;

/// A non-separable linear flow (q' = a q + p, p' = -q - a p) whose `fail_at`-th call (full
/// evaluations and drift rates counted together, from 1) fails.
struct Failing {
    a: f64,
    calls: usize,
    fail_at: usize,
}

impl Failing {
    fn call(&mut self) -> Result<(), ()> {
        self.calls += 1;
        if self.calls == self.fail_at {
            Err(())
        } else {
            Ok(())
        }
    }
}

impl Rhs<Qp> for Failing {
    type Error = ();
    fn eval(&mut self, _t: f64, y: &Qp, d: &mut Qp) -> Result<(), ()> {
        self.call()?;
        d.0 = self.a * y.0 + y.1;
        d.1 = -y.0 - self.a * y.1;
        Ok(())
    }
}

impl DriftRhs<Qp> for Failing {
    fn drift_rates(&mut self, _t: f64, y: &Qp, d: &mut Qp) -> Result<(), ()> {
        self.call()?;
        d.0 = self.a * y.0 + y.1;
        Ok(())
    }
    fn velocity_depends_on_position(&self) -> bool {
        self.a != 0.0
    }
}

/// Runs one step failing at each call in turn (until a step makes fewer calls than that) and
/// checks that every failed step left `y` (and, for the kick-drift-kick, `k`) bit for bit as
/// given. Returns how many failing calls were tried.
fn check(
    name: &str,
    a: f64,
    step: impl Fn(&mut Failing, &mut Qp, &mut Qp) -> Result<(), StepError<()>>,
) -> usize {
    let y0 = Qp(0.7, -0.3);
    let mut k0 = Qp(0.0, 0.0);
    Failing {
        a,
        calls: 0,
        fail_at: 0,
    }
    .eval(0.0, &y0, &mut k0)
    .unwrap();
    for fail_at in 1.. {
        let mut f = Failing {
            a,
            calls: 0,
            fail_at,
        };
        let (mut y, mut k) = (y0.clone(), k0.clone());
        match step(&mut f, &mut y, &mut k) {
            Ok(()) => {
                assert!(fail_at > 1, "{name}: the step made no call");
                return fail_at - 1;
            }
            Err(_) => {
                assert_eq!(
                    y, y0,
                    "{name}: y changed by a step failing at call {fail_at}"
                );
                assert_eq!(
                    k, k0,
                    "{name}: k changed by a step failing at call {fail_at}"
                );
            }
        }
    }
    unreachable!()
}

#[test]
fn a_failed_step_leaves_the_state_unchanged() {
    let dt = 0.1;
    let lp = |implicit| LeapfrogParams {
        implicit,
        tol: 1e-14,
        max_iter: 50,
    };
    for a in [0.0, 0.4] {
        let rk2 = check("ssp_rk2", a, |f, y, k| {
            let mut ws = Workspace::new(y);
            ssp_rk2_from(f, 0.0, dt, y, &mut ws, Some(k))
        });
        let rk3 = check("ssp_rk3", a, |f, y, k| {
            let mut ws = Workspace::new(y);
            ssp_rk3_from(f, 0.0, dt, y, &mut ws, Some(k))
        });
        let implicit = check("implicit leapfrog", a, |f, y, _k| {
            let mut ws = Workspace::new(y);
            leapfrog_from(f, 0.0, dt, y, &mut ws, &lp(true), None)
        });
        let kdk = check("leapfrog_kdk", a, |f, y, k| {
            let mut ws = Workspace::new(y);
            leapfrog_kdk(f, 0.0, dt, y, &mut ws, k, &lp(false))
        });
        // Every stage was made to fail: RK2 and RK3 evaluate once and twice after k0.
        assert_eq!((rk2, rk3), (1, 2));
        assert!(
            implicit >= 4 && kdk >= 3,
            "calls: implicit {implicit}, kdk {kdk}"
        );
    }
}

#[test]
fn ssp_rk3_in_two_vectors_is_the_shu_osher_formula_bit_for_bit() {
    // The third stage is computed in the second's storage; the result must be the textbook
    // form's, operation for operation (products then one sum per element, no reordering
    // beyond the commuting sum), so no run's numbers change with the storage.
    let mut f = Failing {
        a: 0.4,
        calls: 0,
        fail_at: 0,
    };
    let (y, dt) = (Qp(0.7, -0.3), 0.1);
    let rate = |f: &mut Failing, y: &Qp| {
        let mut d = Qp(0.0, 0.0);
        f.eval(0.0, y, &mut d).unwrap();
        d
    };
    let k0 = rate(&mut f, &y);
    let y1 = Qp(y.0 + dt * k0.0, y.1 + dt * k0.1);
    let k1 = rate(&mut f, &y1);
    let (z0, z1) = (y1.0 + dt * k1.0, y1.1 + dt * k1.1);
    let y2 = Qp(0.75 * y.0 + 0.25 * z0, 0.75 * y.1 + 0.25 * z1);
    let k2 = rate(&mut f, &y2);
    let (w0, w1) = (y2.0 + dt * k2.0, y2.1 + dt * k2.1);
    let expected = Qp(
        1.0 / 3.0 * y.0 + 2.0 / 3.0 * w0,
        1.0 / 3.0 * y.1 + 2.0 / 3.0 * w1,
    );
    let mut got = y.clone();
    let mut ws = Workspace::new(&got);
    ssp_rk3_from(&mut f, 0.0, dt, &mut got, &mut ws, Some(&k0)).unwrap();
    assert_eq!(got, expected);
}
