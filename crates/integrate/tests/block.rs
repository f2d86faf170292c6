//! Individual time steps (`block_leapfrog`) on a chain of coupled oscillators whose own
//! frequencies differ by a factor 64, so that their steps fall into several bins.

use grsph_integrate::{
    BlockParams, BlockRhs, BlockWork, DriftRhs, LeapfrogParams, OdeState, ParticleState, Rhs,
    SplitState, Workspace, block_leapfrog, leapfrog_kdk, ssp_rk3,
};

/// Positions and momenta of n unit masses.
#[derive(Clone, Debug, PartialEq)]
struct Chain {
    q: Vec<f64>,
    p: Vec<f64>,
}

impl OdeState for Chain {
    fn axpy(&mut self, a: f64, x: &Self) {
        for (d, s) in self.q.iter_mut().zip(&x.q) {
            *d += a * s;
        }
        for (d, s) in self.p.iter_mut().zip(&x.p) {
            *d += a * s;
        }
    }
    fn lincomb(&mut self, a: f64, b: f64, x: &Self) {
        for (d, s) in self.q.iter_mut().zip(&x.q) {
            *d = a * *d + b * s;
        }
        for (d, s) in self.p.iter_mut().zip(&x.p) {
            *d = a * *d + b * s;
        }
    }
}

impl SplitState for Chain {
    fn drift(&mut self, a: f64, r: &Self) {
        for (d, s) in self.q.iter_mut().zip(&r.q) {
            *d += a * s;
        }
    }
    fn kick(&mut self, a: f64, r: &Self) {
        for (d, s) in self.p.iter_mut().zip(&r.p) {
            *d += a * s;
        }
    }
    fn position_diff(&self, o: &Self) -> f64 {
        self.q
            .iter()
            .zip(&o.q)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    }
    fn momentum_diff(&self, o: &Self) -> f64 {
        self.p
            .iter()
            .zip(&o.p)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    }
}

impl ParticleState for Chain {
    fn particles(&self) -> usize {
        self.q.len()
    }
    fn kick_each(&mut self, w: &[f64], r: &Self) {
        for a in 0..self.p.len() {
            if w[a] != 0.0 {
                self.p[a] += w[a] * r.p[a];
            }
        }
    }
    fn copy_where(&mut self, mask: &[bool], src: &Self) {
        for a in 0..self.q.len() {
            if mask[a] {
                self.q[a] = src.q[a];
                self.p[a] = src.p[a];
            }
        }
    }
    fn drift_each(&mut self, w: &[f64], r: &Self) {
        for a in 0..self.q.len() {
            if w[a] != 0.0 {
                self.q[a] += w[a] * r.q[a];
            }
        }
    }
    fn copy_positions_where(&mut self, mask: &[bool], src: &Self) {
        for a in 0..self.q.len() {
            if mask[a] {
                self.q[a] = src.q[a];
            }
        }
    }
    fn set_positions_each(
        &mut self,
        mask: &[bool],
        base: &Self,
        w1: &[f64],
        r1: &Self,
        w2: &[f64],
        r2: &Self,
    ) {
        for a in 0..self.q.len() {
            if mask[a] {
                self.q[a] = base.q[a] + w1[a] * r1.q[a] + w2[a] * r2.q[a];
            }
        }
    }
    fn position_diff_where(&self, mask: &[bool], o: &Self) -> f64 {
        (0..self.q.len())
            .filter(|&a| mask[a])
            .map(|a| (self.q[a] - o.q[a]).abs())
            .fold(0.0, f64::max)
    }
}

/// p_a' = -k_a q_a + eps (q_{a-1} + q_{a+1} - 2 q_a) (ends free of the coupling's outer
/// halves); each particle's step is `courant` over its own frequency sqrt(k_a + 2 eps), and
/// particle `stiff`'s stiffness grows by the factor `jump` from `t_jump` to `t_jump + 0.2`
/// (exponentially in time).
struct Springs {
    k: Vec<f64>,
    eps: f64,
    courant: f64,
    stiff: usize,
    jump: f64,
    t_jump: f64,
    /// The time of the last evaluation (the steps follow the stiffness then).
    t_eval: f64,
}

impl Springs {
    fn new(n: usize, courant: f64) -> Self {
        // Stiffness 1 at the ends rising to 64^2 in the middle: frequencies from 1 to 64.
        let k = (0..n)
            .map(|a| {
                let x = a as f64 / (n - 1) as f64;
                4096f64.powf(1.0 - (2.0 * x - 1.0).abs())
            })
            .collect();
        Self {
            k,
            eps: 0.5,
            courant,
            stiff: 0,
            jump: 1.0,
            t_jump: f64::INFINITY,
            t_eval: 0.0,
        }
    }
    fn stiffness(&self, t: f64, a: usize) -> f64 {
        if a == self.stiff && t >= self.t_jump {
            self.k[a] * self.jump.powf(((t - self.t_jump) / 0.2).min(1.0))
        } else {
            self.k[a]
        }
    }
    fn force(&self, t: f64, y: &Chain, a: usize) -> f64 {
        let n = y.q.len();
        let mut f = -self.stiffness(t, a) * y.q[a];
        if a > 0 {
            f += self.eps * (y.q[a - 1] - y.q[a]);
        }
        if a + 1 < n {
            f += self.eps * (y.q[a + 1] - y.q[a]);
        }
        f
    }
}

impl Rhs<Chain> for Springs {
    type Error = ();
    fn eval(&mut self, t: f64, y: &Chain, d: &mut Chain) -> Result<(), ()> {
        for a in 0..y.q.len() {
            d.q[a] = y.p[a];
            d.p[a] = self.force(t, y, a);
        }
        self.t_eval = t;
        Ok(())
    }
}

impl DriftRhs<Chain> for Springs {
    fn drift_rates(&mut self, _t: f64, y: &Chain, d: &mut Chain) -> Result<(), ()> {
        d.q.clone_from(&y.p);
        Ok(())
    }
    fn velocity_depends_on_position(&self) -> bool {
        false
    }
}

impl BlockRhs<Chain> for Springs {
    fn eval_active(&mut self, t: f64, y: &Chain, active: &[bool], d: &mut Chain) -> Result<(), ()> {
        for a in 0..y.q.len() {
            if active[a] {
                d.q[a] = y.p[a];
                d.p[a] = self.force(t, y, a);
            } else {
                // Rows of inactive particles are not to be used: poison them.
                d.q[a] = f64::NAN;
                d.p[a] = f64::NAN;
            }
        }
        self.t_eval = t;
        Ok(())
    }
    fn drift_rates_where(
        &mut self,
        _t: f64,
        y: &Chain,
        mask: &[bool],
        d: &mut Chain,
    ) -> Result<(), ()> {
        for a in 0..y.q.len() {
            if mask[a] {
                d.q[a] = y.p[a];
            }
        }
        Ok(())
    }
    fn particle_steps(&self, _rates: &Chain, mask: &[bool], dt: &mut [f64]) {
        for a in 0..mask.len() {
            if mask[a] {
                dt[a] = self.courant / (self.stiffness(self.t_eval, a) + 2.0 * self.eps).sqrt();
            }
        }
    }
    fn for_each_neighbour(&self, a: usize, f: &mut dyn FnMut(usize)) {
        if a > 0 {
            f(a - 1);
        }
        if a + 1 < self.k.len() {
            f(a + 1);
        }
    }
}

fn start(n: usize) -> Chain {
    Chain {
        q: (0..n).map(|a| (0.3 * a as f64).sin()).collect(),
        p: (0..n).map(|a| 0.1 * (0.7 * a as f64).cos()).collect(),
    }
}

const LP: LeapfrogParams = LeapfrogParams {
    implicit: false,
    tol: 1e-15,
    max_iter: 100,
};

/// `steps` big steps of `big` from t = 0; the state, the finest bin and the particle updates.
fn run_block(f: &mut Springs, levels: u32, big: f64, steps: usize) -> (Chain, u32, u64, u64) {
    let mut y = start(f.k.len());
    let mut ws = Workspace::new(&y);
    let mut work = BlockWork::default();
    let mut k = y.clone();
    f.eval(0.0, &y, &mut k).unwrap();
    let params = BlockParams {
        levels,
        leapfrog: LP,
    };
    let (mut finest, mut updates, mut woken) = (0, 0, 0);
    for s in 0..steps {
        let st = block_leapfrog(
            f,
            s as f64 * big,
            big,
            &mut y,
            &mut ws,
            &mut work,
            &mut k,
            &params,
        )
        .unwrap();
        finest = finest.max(st.finest);
        updates += st.updates;
        woken += st.woken;
        // The limiter's promise, at every big step's end.
        let bins = work.bins();
        for a in 1..bins.len() {
            assert!(bins[a].abs_diff(bins[a - 1]) <= 1, "bins {bins:?}");
        }
    }
    (y, finest, updates, woken)
}

/// A reference solution by SSP-RK3 at a step far below every particle's (error ~ dt^3).
fn reference(f: &mut Springs, t_end: f64) -> Chain {
    let steps = 200_000u32;
    let dt = t_end / f64::from(steps);
    let mut y = start(f.k.len());
    let mut ws = Workspace::new(&y);
    for s in 0..steps {
        ssp_rk3(f, f64::from(s) * dt, dt, &mut y, &mut ws).unwrap();
    }
    y
}

fn max_err(a: &Chain, b: &Chain) -> f64 {
    a.position_diff(b).max(a.momentum_diff(b))
}

/// With every particle in the one bin (steps long enough for bin 0), a big step is
/// `leapfrog_kdk`'s step, bit for bit.
#[test]
fn one_bin_is_leapfrog_kdk_bitwise() {
    let n = 9;
    let mut f = Springs::new(n, 1e3);
    let big = 0.01;
    let (block, finest, updates, _) = run_block(&mut f, 6, big, 20);
    assert_eq!(finest, 0);
    assert_eq!(updates, 20 * n as u64);
    let mut y = start(n);
    let mut ws = Workspace::new(&y);
    let mut k = y.clone();
    f.eval(0.0, &y, &mut k).unwrap();
    for s in 0..20u32 {
        leapfrog_kdk(
            &mut f,
            f64::from(s) * big,
            big,
            &mut y,
            &mut ws,
            &mut k,
            &LP,
        )
        .unwrap();
    }
    for a in 0..n {
        assert_eq!(block.q[a].to_bits(), y.q[a].to_bits(), "q of {a}");
        assert_eq!(block.p[a].to_bits(), y.p[a].to_bits(), "p of {a}");
    }
}

/// Second order with the particles spread over bins: the error at t = 1 against a fine
/// reference falls by 4 per halving of every step (big steps halved at fixed bins' ratios).
#[test]
fn second_order_across_bins() {
    let n = 33;
    let t_end = 1.0;
    let mut errs = Vec::new();
    for (i, &courant) in [0.2, 0.1, 0.05].iter().enumerate() {
        let mut f = Springs::new(n, courant);
        let big = courant; // the slowest particles (frequency 1) in bin 0
        let steps = (t_end / big).round() as usize;
        let (y, finest, updates, _) = run_block(&mut f, 10, big, steps);
        // Frequencies 1 to 64 need bins 0 to 6; a global step would update every particle at
        // the finest bin's rate.
        assert!(finest >= 6, "finest bin {finest}");
        let global = steps as u64 * n as u64 * (1 << finest);
        assert!(
            (updates as f64) < 0.4 * global as f64,
            "updates {updates} against {global} with one step for all"
        );
        let mut g = Springs::new(n, courant);
        let r = reference(&mut g, t_end);
        errs.push(max_err(&y, &r));
        eprintln!(
            "courant {courant}: finest bin {finest}, updates {updates}, error {:e}",
            errs[i]
        );
        if i > 0 {
            let order = (errs[i - 1] / errs[i]).log2();
            // Second order; 1.8 allows the pre-asymptotic range of a factor-2 refinement.
            assert!(order > 1.8, "errors {errs:?}");
        }
    }
}

/// A particle that stiffens 256-fold (over 0.2 time units) moves to finer bins at the ends of
/// its steps, in the middle of its neighbours' (longer) steps: they are woken (their steps cut
/// short) and kept within one bin of it; the result still agrees with the reference to the
/// accuracy of the steps.
#[test]
fn stiffening_particle_wakes_its_neighbours() {
    let n = 33;
    let courant = 0.05;
    let mk = || {
        let mut f = Springs::new(n, courant);
        // Uniform stiffness but for one particle with 8 times the frequency (so 3 bins finer
        // than the rest, its neighbours by the limiter 2 bins finer, and so on).
        f.k = vec![1.0; n];
        f.k[10] = 64.0;
        f.stiff = 10;
        f.jump = 256.0;
        f.t_jump = 0.31;
        f
    };
    let mut f = mk();
    let (y, _, _, woken) = run_block(&mut f, 12, courant, 20);
    assert!(woken > 0, "no particle woken");
    let r = reference(&mut mk(), 1.0);
    let err = max_err(&y, &r);
    eprintln!("woken {woken}, error {err:e}");
    // Every particle's step is 0.05 / omega or less (omega reaching 128 for the stiff one):
    // second-order errors (dt omega)^2 / 24 ~ 1e-4 per oscillation relative to amplitudes of
    // order 1, over up to 20 oscillations.
    assert!(err < 5e-3, "error {err:e}");
}

/// One big step of a chain of `n` particles from the start, with `work` (reused or fresh).
fn one_step(n: usize, work: &mut BlockWork<Chain>) -> Chain {
    let mut f = Springs::new(n, 0.3);
    let mut y = start(n);
    let mut ws = Workspace::new(&y);
    let mut k = y.clone();
    f.eval(0.0, &y, &mut k).unwrap();
    let params = BlockParams {
        levels: 8,
        leapfrog: LP,
    };
    block_leapfrog(&mut f, 0.0, 0.05, &mut y, &mut ws, work, &mut k, &params).unwrap();
    y
}

/// Boundaries inject and accrete particles between big steps, so one `BlockWork` meets
/// states of several sizes: its scratch must follow the particle count (it once kept the
/// first size, and a grown set then indexed past the records' end). A reused work gives the
/// same step, bit for bit, as a fresh one, after growing and after shrinking.
#[test]
fn reused_work_follows_a_changed_particle_count() {
    let mut work = BlockWork::default();
    for n in [24, 25, 31, 20, 24] {
        let reused = one_step(n, &mut work);
        let fresh = one_step(n, &mut BlockWork::default());
        assert_eq!(reused, fresh, "{n} particles");
    }
}
