//! Arc-by-arc integration of (1.1) under relay controls: final states, dense samples,
//! the event "first zero of a velocity", and the variational equations that give exact
//! derivatives of the end state with respect to every switching time.
//!
//! Every arc is integrated on its own, so no step ever crosses a switching time.

mod budget;
pub mod dop853;

pub(crate) use budget::par_try_map;
pub use budget::{budget_left, process_budget_exhausted, set_process_budget, with_budget};

pub use dop853::{DEFAULT_TOL, IntegrationError, Tolerance};

/// Largest `max |residual of (3.2)|` of a reported three-switch solution (and of a
/// boundary point's velocities), by re-simulation at [`verification_tol`].
pub const RESIDUAL_TOL: f64 = 1e-10;

/// The tolerance of a certifying re-simulation: 100 times tighter than `tol`, but not
/// below 1e-14. Every reported solution is checked by re-simulation at this tolerance.
pub fn verification_tol(tol: Tolerance) -> Tolerance {
    Tolerance {
        rtol: (tol.rtol * 1e-2).max(1e-14),
        atol: (tol.atol * 1e-2).max(1e-14),
    }
}

use crate::control::{Arc, ArcKind, Control, Relay};
use crate::model::{Arm, Endpoints, State, dynamics};
use crate::numerics::{IDENTITY, Mat4, illinois, mat_mul, mat_vec};
use dop853::{Flow, Options, Rhs, integrate};

// Every flow carries `(cos δ, sin δ)`, `δ = φ1 − φ2`, as its last two components, set
// exactly at the start of each arc and integrated (`c' = −s δ'`, `s' = c δ'`), so that no
// stage evaluates a sine; they do not enter the error norm (the state alone steers the
// steps).

/// `y[N−2], y[N−1] = cos δ, sin δ` of the state in `y[..4]`.
#[inline]
fn set_cs<const N: usize>(y: &mut [f64; N]) {
    let (s, c) = (y[0] - y[2]).sin_cos();
    y[N - 2] = c;
    y[N - 1] = s;
}

/// The state part and `f` of it, and the derivatives of `(c, s)`.
#[inline(always)]
fn state_rhs<const N: usize>(
    arm: &Arm,
    m: [f64; 2],
    y: &[f64; N],
    dy: &mut [f64; N],
) -> [[f64; 4]; 2] {
    let x = [y[0], y[1], y[2], y[3]];
    let (c, s) = (y[N - 2], y[N - 1]);
    let (f, rows) = dynamics::linearization_sc(arm, &x, &m, s, c);
    dy[..4].copy_from_slice(&f);
    let dd = y[1] - y[3];
    dy[N - 2] = -s * dd;
    dy[N - 1] = c * dd;
    rows
}

/// The state alone (with `c, s`).
struct StateFlow<'a> {
    arm: &'a Arm,
    m: [f64; 2],
}

impl Rhs<6> for StateFlow<'_> {
    #[inline]
    fn eval(&self, _t: f64, y: &[f64; 6], dy: &mut [f64; 6]) {
        let x = [y[0], y[1], y[2], y[3]];
        let (c, s) = (y[4], y[5]);
        let a = dynamics::accel_sc(self.arm, &x, &self.m, s, c);
        let dd = y[1] - y[3];
        *dy = [y[1], a[0], y[3], a[1], -s * dd, c * dd];
    }
}

/// State and its state-transition matrix `Φ` (row-major in `y[4..20]`): `Φ' = (∂f/∂x) Φ`.
struct StmFlow<'a> {
    arm: &'a Arm,
    m: [f64; 2],
}

impl Rhs<22> for StmFlow<'_> {
    #[inline]
    fn eval(&self, _t: f64, y: &[f64; 22], dy: &mut [f64; 22]) {
        let [r1, r3] = state_rhs(self.arm, self.m, y, dy);
        // Rows 0 and 2 of ∂f/∂x pick rows 1 and 3 of Φ; r[0] = −r[2].
        for j in 0..4 {
            let (p0, p1, p2, p3) = (y[4 + j], y[8 + j], y[12 + j], y[16 + j]);
            let d = p0 - p2;
            dy[4 + j] = p1;
            dy[8 + j] = r1[0] * d + r1[1] * p1 + r1[3] * p3;
            dy[12 + j] = p3;
            dy[16 + j] = r3[0] * d + r3[1] * p1 + r3[3] * p3;
        }
    }
}

/// State and `(N − 6)/4` tangent vectors `v`, each obeying `v' = (∂f/∂x) v`.
struct TangentFlow<'a> {
    arm: &'a Arm,
    m: [f64; 2],
}

impl<const N: usize> Rhs<N> for TangentFlow<'_> {
    #[inline]
    fn eval(&self, _t: f64, y: &[f64; N], dy: &mut [f64; N]) {
        let [r1, r3] = state_rhs(self.arm, self.m, y, dy);
        // Rows 0 and 2 of ∂f/∂x pick components 1 and 3; r[0] = −r[2].
        let mut k = 4;
        while k + 2 < N {
            let (p0, p1, p2, p3) = (y[k], y[k + 1], y[k + 2], y[k + 3]);
            let d = p0 - p2;
            dy[k] = p1;
            dy[k + 1] = r1[0] * d + r1[1] * p1 + r1[3] * p3;
            dy[k + 2] = p3;
            dy[k + 3] = r3[0] * d + r3[1] * p1 + r3[3] * p3;
            k += 4;
        }
    }
}

/// `[x, c, s]`.
fn with_cs(x: &State) -> [f64; 6] {
    let mut y = [x[0], x[1], x[2], x[3], 0.0, 0.0];
    set_cs(&mut y);
    y
}

/// The state part of a flow's vector.
fn state_of<const N: usize>(y: &[f64; N]) -> State {
    [y[0], y[1], y[2], y[3]]
}

/// Integrates the state and `vecs` tangent vectors over one arc (`N = 6 + 4·vecs.len()`).
fn tangent_arc<const N: usize>(
    arm: &Arm,
    arc: Arc,
    x: &mut State,
    vecs: &mut [State],
    tol: Tolerance,
    h: &mut f64,
) -> Result<(), IntegrationError> {
    let Arc { t0, t1, m } = arc;
    let mut y = [0.0; N];
    y[..4].copy_from_slice(x);
    for (k, v) in vecs.iter().enumerate() {
        y[4 + 4 * k..8 + 4 * k].copy_from_slice(v);
    }
    set_cs(&mut y);
    let end = integrate(
        &TangentFlow { arm, m },
        t0,
        y,
        t1,
        options(tol, *h, 4),
        false,
        |_, _, _, _, _| Flow::Continue,
    )?;
    *h = end.h_next;
    x.copy_from_slice(&end.y[..4]);
    for (k, v) in vecs.iter_mut().enumerate() {
        v.copy_from_slice(&end.y[4 + 4 * k..8 + 4 * k]);
    }
    Ok(())
}

fn options(tol: Tolerance, h0: f64, n_err: usize) -> Options {
    Options {
        tol,
        n_err,
        h0,
        ..Options::default()
    }
}

/// State at `T` from `x0` under `u`.
///
/// ```
/// use regionmap::{control::Relay, integrate, model::Arm};
/// let arm = Arm::new(1.0 / 3.0, 1.0 / 3.0, 0.0, 2.0).unwrap(); // l = 0: (4.5) is exact
/// let u = Relay::new([2.0, 1.0], [1, 1], [vec![1.0], vec![5.0 / 6.0, 11.0 / 6.0]], 2.0).unwrap();
/// let x = integrate::final_state(&arm, [0.0; 4], &u, integrate::DEFAULT_TOL).unwrap();
/// assert!((x[0] - 1.0).abs() < 1e-12 && (x[2] - 2.0).abs() < 1e-12);
/// ```
pub fn final_state(
    arm: &Arm,
    x0: State,
    u: &Relay,
    tol: Tolerance,
) -> Result<State, IntegrationError> {
    let mut x = x0;
    let mut h = 0.0;
    for arc in u.arcs() {
        (x, h) = advance(&StateFlow { arm, m: arc.m }, arc.t0, arc.t1, x, h, tol)?;
    }
    Ok(x)
}

/// `max |(3.2)|`: how far `u` from the start of `e` ends from its target at rest, by
/// [`final_state`] at `tol`.
///
/// ```
/// use regionmap::{control::Relay, integrate, model::{Arm, Endpoints}};
/// let arm = Arm::new(1.0 / 3.0, 1.0 / 3.0, 0.0, 2.0).unwrap(); // l = 0: (4.5) is exact
/// let u = Relay::new([2.0, 1.0], [1, 1], [vec![1.0], vec![5.0 / 6.0, 11.0 / 6.0]], 2.0).unwrap();
/// let e = Endpoints::from_origin([1.0, 2.0]);
/// assert!(integrate::end_residual(&arm, &e, &u, integrate::DEFAULT_TOL).unwrap() < 1e-12);
/// ```
pub fn end_residual(
    arm: &Arm,
    e: &Endpoints,
    u: &Relay,
    tol: Tolerance,
) -> Result<f64, IntegrationError> {
    Ok(e.miss(&final_state(arm, e.x0(), u, tol)?))
}

/// The state at `b` from `x` at `a` under `flow` (with `c, s`), starting with step `h`;
/// and the step to go on with.
fn advance<F: Rhs<6>>(
    flow: &F,
    a: f64,
    b: f64,
    x: State,
    h: f64,
    tol: Tolerance,
) -> Result<(State, f64), IntegrationError> {
    let end = integrate(
        flow,
        a,
        with_cs(&x),
        b,
        options(tol, h, 4),
        false,
        |_, _, _, _, _| Flow::Continue,
    )?;
    Ok((state_of(&end.y), end.h_next))
}

/// The state with torques linear in time on a piece `[a, b]` (with `c, s`).
struct RampFlow<'a> {
    arm: &'a Arm,
    a: f64,
    b: f64,
    m_a: [f64; 2],
    m_b: [f64; 2],
}

impl Rhs<6> for RampFlow<'_> {
    #[inline]
    fn eval(&self, t: f64, y: &[f64; 6], dy: &mut [f64; 6]) {
        let w = if self.b > self.a {
            ((t - self.a) / (self.b - self.a)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let m = std::array::from_fn(|d| self.m_a[d] + w * (self.m_b[d] - self.m_a[d]));
        StateFlow { arm: self.arm, m }.eval(t, y, dy);
    }
}

/// State at `T` from `x0` under a general [`Control`]: bang arcs at their torque,
/// singular arcs at the linear interpolant of their table, integrated piece by piece
/// between consecutive boundaries and table points (where the torque is linear).
///
/// ```
/// use regionmap::{control::{Control, Relay}, integrate, model::Arm};
/// let arm = Arm::new(1.0 / 3.0, 1.0 / 3.0, 0.0, 2.0).unwrap();
/// let u = Relay::new([2.0, 1.0], [1, 1], [vec![1.0], vec![5.0 / 6.0, 11.0 / 6.0]], 2.0).unwrap();
/// let x = integrate::end_state(&arm, [0.0; 4], &Control::from_relay(&u), integrate::DEFAULT_TOL).unwrap();
/// assert!((x[0] - 1.0).abs() < 1e-12 && (x[2] - 2.0).abs() < 1e-12);
/// ```
pub fn end_state(
    arm: &Arm,
    x0: State,
    u: &Control,
    tol: Tolerance,
) -> Result<State, IntegrationError> {
    let mut cuts = u.boundaries();
    for a in u.singular_arcs() {
        if let ArcKind::Singular { samples } = &a.kind {
            cuts.extend(samples.iter().map(|p| p[0]));
        }
    }
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    let mut x = x0;
    let mut h = 0.0;
    for w in cuts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let flow = RampFlow {
            arm,
            a,
            b,
            m_a: u.torque(a),
            m_b: u.torque_left(b),
        };
        (x, h) = advance(&flow, a, b, x, h, tol)?;
    }
    Ok(x)
}

/// End state and its exact first derivatives with respect to the control's times.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensitivity {
    /// `x(T)`.
    pub x_final: State,
    /// `∂x(T)/∂T = f(x(T), M(T⁻))`.
    pub d_final_time: State,
    /// `∂x(T)/∂τ` for each switching time τ of each drive, in the order of
    /// [`Relay::switches`]: `Φ(T, τ) (f(x(τ), M⁻) − f(x(τ), M⁺))`.
    pub d_switch: [Vec<State>; 2],
}

/// States at the arc boundaries and the state-transition matrix of every arc.
#[derive(Debug, Clone, PartialEq)]
pub struct ArcFlows {
    /// Boundaries `0 = b_0 < … < b_n = T` (see [`Relay::boundaries`]).
    pub times: Vec<f64>,
    /// `x(b_k)`, `k = 0..=n`.
    pub states: Vec<State>,
    /// `Φ(b_{k+1}, b_k)`, `k = 0..n`.
    pub stms: Vec<Mat4>,
}

/// Integrates the state with its variational equations, arc by arc (the STM restarts
/// from the identity at every boundary). Step control uses the state only.
pub fn arc_flows(
    arm: &Arm,
    x0: State,
    u: &Relay,
    tol: Tolerance,
) -> Result<ArcFlows, IntegrationError> {
    let times = u.boundaries();
    let mut states = Vec::with_capacity(times.len());
    let mut stms = Vec::with_capacity(times.len());
    states.push(x0);
    let mut h = 0.0;
    for w in times.windows(2) {
        let x = *states.last().expect("non-empty");
        let mut y = [0.0; 22];
        y[..4].copy_from_slice(&x);
        for i in 0..4 {
            y[4 + 5 * i] = 1.0;
        }
        set_cs(&mut y);
        let m = u.torque(w[0]);
        let end = integrate(
            &StmFlow { arm, m },
            w[0],
            y,
            w[1],
            options(tol, h, 4),
            false,
            |_, _, _, _, _| Flow::Continue,
        )?;
        h = end.h_next;
        states.push([end.y[0], end.y[1], end.y[2], end.y[3]]);
        stms.push(std::array::from_fn(|i| {
            std::array::from_fn(|j| end.y[4 + 4 * i + j])
        }));
    }
    Ok(ArcFlows {
        times,
        states,
        stms,
    })
}

impl ArcFlows {
    /// `Φ(T, b_k)` for `k = 0..=n` (the last the identity).
    ///
    /// ```
    /// use regionmap::{control::Relay, integrate, model::Arm, numerics::IDENTITY};
    /// let arm = Arm::paper();
    /// let u = Relay::new([2.0, 1.0], [1, 1], [vec![1.0], vec![0.5, 1.5]], 2.0).unwrap();
    /// let f = integrate::arc_flows(&arm, [0.0; 4], &u, integrate::DEFAULT_TOL).unwrap();
    /// let (to_end, n) = (f.to_end(), f.stms.len());
    /// assert_eq!((to_end.len(), to_end[n]), (n + 1, IDENTITY));
    /// // Φ(T, 0) against central differences of the end state in φ1'(0).
    /// let end = |v: f64| integrate::final_state(&arm, [0.0, v, 0.0, 0.0], &u, integrate::DEFAULT_TOL).unwrap();
    /// let (a, b) = (end(1e-5), end(-1e-5));
    /// assert!((0..4).all(|i| ((a[i] - b[i]) / 2e-5 - to_end[0][i][1]).abs() < 1e-6));
    /// ```
    pub fn to_end(&self) -> Vec<Mat4> {
        let n = self.stms.len();
        let mut suffix = vec![IDENTITY; n + 1];
        for k in (0..n).rev() {
            suffix[k] = mat_mul(&suffix[k + 1], &self.stms[k]);
        }
        suffix
    }

    /// The index `k` of the boundary `b_k = tau`; `tau` must be a boundary (a switching
    /// time of the relay the flows were integrated for).
    pub(crate) fn boundary_index(&self, tau: f64) -> usize {
        self.times
            .binary_search_by(|b| b.total_cmp(&tau))
            .expect("switching time is a boundary")
    }
}

/// `f(x, M⁻) − f(x, M⁺)` at switch `j` of drive `d` of `u`: the jump of the flow there,
/// torques of the other drive left out (they cancel).
fn switch_jump(arm: &Arm, x: &State, u: &Relay, d: usize, j: usize) -> State {
    let mut before = [0.0; 2];
    let mut after = [0.0; 2];
    before[d] = u.level(d, j);
    after[d] = u.level(d, j + 1);
    let (fb, fa) = (arm.rhs(x, before), arm.rhs(x, after));
    std::array::from_fn(|i| fb[i] - fa[i])
}

/// A sample of the state and of the state-transition matrix of its arc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StmSample {
    /// Time.
    pub t: f64,
    /// Index of the arc (into [`ArcFlows::stms`]).
    pub arc: usize,
    /// State at `t`.
    pub x: State,
    /// `Φ(t, b_arc)`, from the start of the arc to `t`.
    pub phi: Mat4,
}

/// [`arc_flows`] together with dense samples, about `per_unit` per unit of time and at
/// least 8 per arc, both ends of every arc included (from the 7th-order dense output).
pub fn stm_samples(
    arm: &Arm,
    x0: State,
    u: &Relay,
    per_unit: f64,
    tol: Tolerance,
) -> Result<(ArcFlows, Vec<StmSample>), IntegrationError> {
    let times = u.boundaries();
    let mut states = vec![x0];
    let mut stms = Vec::with_capacity(times.len());
    let mut out = Vec::new();
    let mut h = 0.0;
    for (k, w) in times.windows(2).enumerate() {
        let (t0, t1) = (w[0], w[1]);
        let x = *states.last().expect("non-empty");
        let mut y = [0.0; 22];
        y[..4].copy_from_slice(&x);
        for i in 0..4 {
            y[4 + 5 * i] = 1.0;
        }
        set_cs(&mut y);
        let m = u.torque(t0);
        let n = ((t1 - t0) * per_unit).ceil().max(8.0) as usize;
        let grid: Vec<f64> = (0..=n)
            .map(|j| t0 + (t1 - t0) * j as f64 / n as f64)
            .collect();
        let mut next = 0;
        let unpack = |t: f64, y: &[f64; 22]| StmSample {
            t,
            arc: k,
            x: [y[0], y[1], y[2], y[3]],
            phi: std::array::from_fn(|i| std::array::from_fn(|j| y[4 + 4 * i + j])),
        };
        out.push(unpack(t0, &y));
        next += 1;
        let end = integrate(
            &StmFlow { arm, m },
            t0,
            y,
            t1,
            options(tol, h, 4),
            true,
            |_, _, s1, _, dense| {
                let dense = dense.expect("dense output requested");
                while next < n && grid[next] <= s1 {
                    out.push(unpack(grid[next], &dense.at(grid[next])));
                    next += 1;
                }
                Flow::Continue
            },
        )?;
        h = end.h_next;
        out.push(unpack(t1, &end.y));
        states.push([end.y[0], end.y[1], end.y[2], end.y[3]]);
        stms.push(std::array::from_fn(|i| {
            std::array::from_fn(|j| end.y[4 + 4 * i + j])
        }));
    }
    Ok((
        ArcFlows {
            times,
            states,
            stms,
        },
        out,
    ))
}

/// End state and its derivatives with respect to T and to every switching time.
///
/// Each `∂x(T)/∂τ = Φ(T, τ)(f⁻ − f⁺)` is a tangent vector born at τ and carried to T by
/// the variational equation, so an arc carries only the vectors of the switches before
/// it (cheaper than the full state-transition matrix of [`arc_flows`], with the same
/// steps, which the state alone controls).
pub fn sensitivity(
    arm: &Arm,
    x0: State,
    u: &Relay,
    tol: Tolerance,
) -> Result<Sensitivity, IntegrationError> {
    let times = u.boundaries();
    let n_switch = u.switches(0).len() + u.switches(1).len();
    if n_switch > 6 {
        return sensitivity_by_stm(arm, x0, u, tol);
    }
    // (drive, index) of each switch, in order of time.
    let mut order: Vec<(f64, usize, usize)> = (0..2)
        .flat_map(|d| {
            u.switches(d)
                .iter()
                .enumerate()
                .map(move |(j, &t)| (t, d, j))
        })
        .collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut vecs: Vec<State> = Vec::with_capacity(n_switch);
    let mut x = x0;
    let mut h = 0.0;
    let mut next = 0;
    for w in times.windows(2) {
        while next < order.len() && order[next].0 <= w[0] {
            vecs.push(switch_jump(arm, &x, u, order[next].1, order[next].2));
            next += 1;
        }
        let arc = Arc {
            t0: w[0],
            t1: w[1],
            m: u.torque(w[0]),
        };
        match vecs.len() {
            0 => tangent_arc::<6>(arm, arc, &mut x, &mut vecs, tol, &mut h)?,
            1 => tangent_arc::<10>(arm, arc, &mut x, &mut vecs, tol, &mut h)?,
            2 => tangent_arc::<14>(arm, arc, &mut x, &mut vecs, tol, &mut h)?,
            3 => tangent_arc::<18>(arm, arc, &mut x, &mut vecs, tol, &mut h)?,
            4 => tangent_arc::<22>(arm, arc, &mut x, &mut vecs, tol, &mut h)?,
            5 => tangent_arc::<26>(arm, arc, &mut x, &mut vecs, tol, &mut h)?,
            _ => tangent_arc::<30>(arm, arc, &mut x, &mut vecs, tol, &mut h)?,
        }
    }
    // Switches at T itself: the jump at the end state.
    while next < order.len() {
        vecs.push(switch_jump(arm, &x, u, order[next].1, order[next].2));
        next += 1;
    }
    let mut d_switch: [Vec<State>; 2] = [
        vec![[0.0; 4]; u.switches(0).len()],
        vec![[0.0; 4]; u.switches(1).len()],
    ];
    for (k, &(_, d, j)) in order.iter().enumerate() {
        d_switch[d][j] = vecs[k];
    }
    Ok(Sensitivity {
        x_final: x,
        d_final_time: arm.rhs(&x, u.torque(u.t_final())),
        d_switch,
    })
}

/// [`sensitivity`] through the full state-transition matrix of every arc (any number of
/// switches).
pub fn sensitivity_by_stm(
    arm: &Arm,
    x0: State,
    u: &Relay,
    tol: Tolerance,
) -> Result<Sensitivity, IntegrationError> {
    let flows = arc_flows(arm, x0, u, tol)?;
    let suffix = flows.to_end();
    let x_final = *flows.states.last().expect("non-empty");
    let d_final_time = arm.rhs(&x_final, u.torque(u.t_final()));
    let d_switch = std::array::from_fn(|d| {
        u.switches(d)
            .iter()
            .enumerate()
            .map(|(j, &tau)| {
                let k = flows.boundary_index(tau);
                mat_vec(&suffix[k], &switch_jump(arm, &flows.states[k], u, d, j))
            })
            .collect()
    });
    Ok(Sensitivity {
        x_final,
        d_final_time,
        d_switch,
    })
}

/// One sample of a simulated motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time.
    pub t: f64,
    /// State `(φ1, φ1', φ2, φ2')` (rotated frame of (1.6)).
    pub x: State,
    /// Torques `(M1, M2)` at `t` (right-continuous; at T the last arc's).
    pub m: [f64; 2],
}

/// Samples at `0, dt, 2dt, …`, at every switching time and at `T`, in time order, from
/// the dense output (7th order) of each arc.
pub fn samples(
    arm: &Arm,
    x0: State,
    u: &Relay,
    dt: f64,
    tol: Tolerance,
) -> Result<Vec<Sample>, IntegrationError> {
    let mut out = Vec::new();
    let mut x = x0;
    let mut h = 0.0;
    let arcs = u.arcs();
    let push = |out: &mut Vec<Sample>, t: f64, x: State| {
        out.push(Sample {
            t,
            x,
            m: u.torque(t),
        })
    };
    push(&mut out, 0.0, x0);
    for arc in &arcs {
        let Arc { t0, t1, m } = *arc;
        let mut next = ((t0 / dt).floor() as i64 + 1) as f64 * dt;
        let end = integrate(
            &StateFlow { arm, m },
            t0,
            with_cs(&x),
            t1,
            options(tol, h, 4),
            true,
            |_, _, s1, _, dense| {
                let dense = dense.expect("dense output requested");
                while next < s1.min(t1) - 1e-12 * dt {
                    if next > t0 + 1e-12 * dt {
                        push(&mut out, next, state_of(&dense.at(next)));
                    }
                    next += dt;
                }
                Flow::Continue
            },
        )?;
        x = state_of(&end.y);
        h = end.h_next;
        push(&mut out, t1, x);
    }
    // At T, the torques of the last arc.
    if let Some(last) = out.last_mut() {
        last.m = u.torque(u.t_final());
    }
    Ok(out)
}

/// Which angular velocity an event watches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Velocity {
    /// φ1'.
    Phi1,
    /// φ2'.
    Phi2,
}

/// A located event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Event {
    /// Time of the event.
    pub t: f64,
    /// State there.
    pub x: State,
    /// Which velocity vanished.
    pub which: Velocity,
}

/// The first instant after the start at which one of the watched velocities changes
/// sign (the event of the semi-inverse method, section 3.1), searched on `[0, T]`.
/// Returns `None` if neither changes sign before T.
pub fn first_velocity_zero(
    arm: &Arm,
    x0: State,
    u: &Relay,
    watch: &[Velocity],
    tol: Tolerance,
) -> Result<Option<Event>, IntegrationError> {
    let mut x = x0;
    let mut h = 0.0;
    for arc in u.arcs() {
        let mut found: Option<(f64, Velocity)> = None;
        let end = integrate(
            &StateFlow { arm, m: arc.m },
            arc.t0,
            with_cs(&x),
            arc.t1,
            options(tol, h, 4),
            true,
            |t0, y0, t1, y1, dense| {
                let dense = dense.expect("dense output requested");
                let mut best: Option<(f64, Velocity)> = None;
                for &w in watch {
                    let i = match w {
                        Velocity::Phi1 => 1,
                        Velocity::Phi2 => 3,
                    };
                    let (g0, g1) = (y0[i], y1[i]);
                    if g0 == 0.0 || g0.signum() == g1.signum() && g1 != 0.0 {
                        continue;
                    }
                    let tz = if g1 == 0.0 {
                        t1
                    } else {
                        let x_tol = 4.0 * f64::EPSILON * t1.abs().max(1.0);
                        let found: Result<f64, std::convert::Infallible> = illinois(
                            |t| Ok(dense.component(i, t)),
                            (t0, g0),
                            (t1, g1),
                            x_tol,
                            0.0,
                            200,
                        );
                        found.unwrap_or(t1)
                    };
                    if best.is_none_or(|(tb, _)| tz < tb) {
                        best = Some((tz, w));
                    }
                }
                match best {
                    Some((tz, w)) => {
                        found = Some((tz, w));
                        Flow::StopAt(tz)
                    }
                    None => Flow::Continue,
                }
            },
        )?;
        if let Some((t, which)) = found {
            return Ok(Some(Event {
                t,
                x: state_of(&end.y),
                which,
            }));
        }
        x = state_of(&end.y);
        h = end.h_next;
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn relay(arm: &Arm, s: [i8; 2], sw: [Vec<f64>; 2], t: f64) -> Relay {
        Relay::new(arm.limits(), s, sw, t).unwrap()
    }

    #[test]
    fn switching_derivatives_match_finite_differences() {
        let arm = Arm::new(0.3, 0.5, 0.5, 1.7).unwrap();
        let x0 = [0.0, 0.0, 0.4, 0.0];
        let base = [vec![0.9], vec![0.6, 1.4]];
        let u = relay(&arm, [1, -1], base.clone(), 2.0);
        let s = sensitivity(&arm, x0, &u, Tolerance::uniform(1e-13)).unwrap();
        let h = 1e-6;
        for d in 0..2 {
            for j in 0..base[d].len() {
                let mut p = base.clone();
                let mut m = base.clone();
                p[d][j] += h;
                m[d][j] -= h;
                let xp = final_state(&arm, x0, &relay(&arm, [1, -1], p, 2.0), DEFAULT_TOL).unwrap();
                let xm = final_state(&arm, x0, &relay(&arm, [1, -1], m, 2.0), DEFAULT_TOL).unwrap();
                for i in 0..4 {
                    let fd = (xp[i] - xm[i]) / (2.0 * h);
                    assert!((fd - s.d_switch[d][j][i]).abs() < 1e-6, "d{d} j{j} i{i}");
                }
            }
        }
        let xp = final_state(
            &arm,
            x0,
            &relay(&arm, [1, -1], base.clone(), 2.0 + h),
            DEFAULT_TOL,
        )
        .unwrap();
        let xm = final_state(&arm, x0, &relay(&arm, [1, -1], base, 2.0 - h), DEFAULT_TOL).unwrap();
        for i in 0..4 {
            assert!(((xp[i] - xm[i]) / (2.0 * h) - s.d_final_time[i]).abs() < 1e-6);
        }
    }

    #[test]
    fn tangent_vectors_equal_the_full_stm_route() {
        let arm = Arm::new(0.3, 0.5, 0.5, 1.7).unwrap();
        let u = relay(
            &arm,
            [-1, 1],
            [vec![0.4, 1.2, 1.2], vec![0.0, 0.9, 2.0]],
            2.0,
        );
        let x0 = [0.0, 0.0, 0.7, 0.0];
        let a = sensitivity(&arm, x0, &u, DEFAULT_TOL).unwrap();
        let b = sensitivity_by_stm(&arm, x0, &u, DEFAULT_TOL).unwrap();
        assert_eq!(a.x_final, b.x_final);
        for d in 0..2 {
            for (va, vb) in a.d_switch[d].iter().zip(&b.d_switch[d]) {
                for i in 0..4 {
                    assert!((va[i] - vb[i]).abs() < 1e-9, "{va:?} vs {vb:?}");
                }
            }
        }
    }

    #[test]
    fn samples_hit_switches_and_end() {
        let arm = Arm::paper();
        let u = relay(&arm, [1, 1], [vec![1.0], vec![0.95, 1.9]], 2.1);
        let s = samples(&arm, [0.0; 4], &u, 0.1, DEFAULT_TOL).unwrap();
        let ts: Vec<f64> = s.iter().map(|s| s.t).collect();
        for t in [0.0, 0.95, 1.0, 1.9, 2.1] {
            assert!(ts.contains(&t), "{t} missing");
        }
        assert!(ts.windows(2).all(|w| w[0] < w[1]));
        let end = final_state(&arm, [0.0; 4], &u, DEFAULT_TOL).unwrap();
        assert_eq!(s.last().unwrap().x, end);
    }

    #[test]
    fn velocity_event_matches_closed_form_at_l0() {
        // l = 0: I2 φ2'' = M2, so φ2' first vanishes at 2·t2 under a single M2 switch at t2.
        let arm = Arm::new(0.5, 0.4, 0.0, 1.5).unwrap();
        let u = relay(&arm, [1, 1], [vec![], vec![0.7]], 5.0);
        let e = first_velocity_zero(&arm, [0.0; 4], &u, &[Velocity::Phi2], DEFAULT_TOL)
            .unwrap()
            .unwrap();
        assert!((e.t - 1.4).abs() < 1e-13, "{}", e.t);
        assert!(e.x[3].abs() < 1e-12);
        assert_eq!(e.which, Velocity::Phi2);
    }
}
