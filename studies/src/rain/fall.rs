//! A raindrop's fall: the drag laws, their exact solutions, and the integrators the library
//! could use, on the CPU in f64 (references) and f32 (a mirror of the GPU's arithmetic).
//!
//! The library's law is linear drag, `dv/dt = g + k (wind - v)`, written as
//! `dv/dt = k (terminal - v)` with `terminal = wind + g / k` (`includes/rain.glsl`). From rest
//! at the origin its solution is
//!
//! ```text
//! v(t) = terminal (1 - e^(-k t))
//! x(t) = terminal t - terminal (1 - e^(-k t)) / k
//! ```
//!
//! and the update `materials/rain/rain_simulate.toml` runs is this solution over one step
//! (`particle_drag_velocity`, `particle_drag_offset` in `includes/particles.glsl`), exact for
//! any `k·dt`; [`FallMethod::Exact`] mirrors it operation for operation, so run in f32 it is
//! what the GPU computes up to the rounding of `exp`. Against it: explicit Euler (velocity
//! factor `1 - k·dt` per step: oscillates past `k·dt = 1`, grows past 2), symplectic Euler
//! (the same velocity, the position from the new velocity) and implicit Euler (factor
//! `1 / (1 + k·dt)`: stable at any step, first order).
//!
//! A real raindrop's drag is quadratic, `dv/dt = g - c |v| v`; falling from rest with
//! terminal speed `v_t = sqrt(g / c)` it has `v(t) = -v_t tanh(g t / v_t)` and
//! `y(t) = -(v_t² / g) ln cosh(g t / v_t)` ([`QuadraticDrag`]). The linear law with the same
//! terminal velocity (`k = g / v_t`) reaches it more slowly: the difference is the model's
//! error, which no step size removes.

use std::hint::black_box;
use std::ops::{Add, Div, Mul, Neg, Sub};
use std::time::Instant;

/// Standard gravity, m/s² (`RAIN_GRAVITY` in `includes/rain.glsl`).
pub const GRAVITY: f64 = 9.81;

/// The scalar arithmetic an integrator runs in: f64 for references, f32 for the GPU's mirror.
pub trait Real:
    Copy
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    fn of(v: f64) -> Self;
    fn to_f64(self) -> f64;
    fn exp(self) -> Self;
}

impl Real for f32 {
    fn of(v: f64) -> Self {
        v as f32
    }
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
    fn exp(self) -> Self {
        f32::exp(self)
    }
}

impl Real for f64 {
    fn of(v: f64) -> Self {
        v
    }
    fn to_f64(self) -> f64 {
        self
    }
    fn exp(self) -> Self {
        f64::exp(self)
    }
}

/// How a drop's state moves one step under linear drag.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FallMethod {
    /// The library's update: the exact solution over the step (`includes/particles.glsl`).
    Exact,
    /// `x += v dt; v += k (terminal - v) dt`.
    Euler,
    /// `v += k (terminal - v) dt; x += v dt`.
    SymplecticEuler,
    /// `v = (v + k dt terminal) / (1 + k dt); x += v dt`: the drag taken at the new velocity.
    ImplicitEuler,
}

impl FallMethod {
    pub const ALL: [FallMethod; 4] = [Self::Exact, Self::Euler, Self::SymplecticEuler, Self::ImplicitEuler];

    pub fn name(self) -> &'static str {
        match self {
            Self::Exact => "exact (library)",
            Self::Euler => "explicit Euler",
            Self::SymplecticEuler => "symplectic Euler",
            Self::ImplicitEuler => "implicit Euler",
        }
    }

    /// What one step multiplies the velocity's distance from terminal by: above 1 in
    /// magnitude the method grows without bound, below 0 it oscillates.
    pub fn velocity_factor(self, kdt: f64) -> f64 {
        match self {
            Self::Exact => (-kdt.max(0.0)).exp(),
            Self::Euler | Self::SymplecticEuler => 1.0 - kdt,
            Self::ImplicitEuler => 1.0 / (1.0 + kdt.max(0.0)),
        }
    }
}

/// `(1 - e^(-x)) / x` as `particle_one_minus_exp_over` computes it: the Taylor series below
/// 0.5 (the same Horner order), the closed form above.
pub fn one_minus_exp_over<T: Real>(x: T) -> T {
    let one = T::of(1.0);
    if x < T::of(0.5) {
        let term = |n: f64, inner: T| one - x / T::of(n) * inner;
        return term(2.0, term(3.0, term(4.0, term(5.0, term(6.0, term(7.0, term(8.0, one)))))));
    }
    (one - (-x).exp()) / x
}

fn axpy<T: Real>(a: [T; 3], s: T, b: [T; 3]) -> [T; 3] {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}

fn sub<T: Real>(a: [T; 3], b: [T; 3]) -> [T; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// One step of `method` for a drop at `x` moving at `v`, drag rate `k` (1/s) towards
/// `terminal`, over `dt` seconds.
pub fn fall_step<T: Real>(method: FallMethod, x: &mut [T; 3], v: &mut [T; 3], terminal: [T; 3], k: T, dt: T) {
    let zero = T::of(0.0);
    let k = if k > zero { k } else { zero };
    match method {
        FallMethod::Exact => {
            // particle_drag_offset, then particle_drag_velocity, both from the old velocity.
            let kdt = k * dt;
            let rel = sub(*v, terminal);
            let f = one_minus_exp_over(kdt);
            let e = (-kdt).exp();
            for c in 0..3 {
                x[c] = x[c] + (terminal[c] * dt + rel[c] * dt * f);
                v[c] = terminal[c] + rel[c] * e;
            }
        }
        FallMethod::Euler => {
            let a = sub(terminal, *v);
            *x = axpy(*x, dt, *v);
            *v = axpy(*v, k * dt, a);
        }
        FallMethod::SymplecticEuler => {
            *v = axpy(*v, k * dt, sub(terminal, *v));
            *x = axpy(*x, dt, *v);
        }
        FallMethod::ImplicitEuler => {
            let kdt = k * dt;
            let denominator = T::of(1.0) + kdt;
            for c in 0..3 {
                v[c] = (v[c] + kdt * terminal[c]) / denominator;
            }
            *x = axpy(*x, dt, *v);
        }
    }
}

/// A drop falling from rest at the origin under linear drag, sampled after every step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FallCase {
    /// Drag rate, 1/s.
    pub k: f64,
    /// Time step, s.
    pub dt: f64,
    pub steps: u32,
    /// `wind + g / k`, m/s.
    pub terminal: [f64; 3],
}

impl FallCase {
    /// The library's law for drag `k` and `wind`: `terminal = wind + g / k`.
    pub fn linear(k: f64, wind: [f64; 3], dt: f64, steps: u32) -> Self {
        let terminal = [wind[0], wind[1] - GRAVITY / k.max(1e-3), wind[2]];
        Self { k, dt, steps, terminal }
    }

    /// Position and velocity of the exact solution at `t`.
    pub fn exact(&self, t: f64) -> ([f64; 3], [f64; 3]) {
        // (1 - e^(-k t)) and (1 - e^(-k t)) / k without cancellation.
        let k = self.k.max(0.0);
        let gone = -(-k * t).exp_m1();
        let lag = if k * t < 1e-12 { t } else { gone / k };
        let x = self.terminal.map(|c| c * t - c * lag);
        let v = self.terminal.map(|c| c * gone);
        (x, v)
    }

    /// `steps` steps of `method` from rest in arithmetic `T`: the state after each, in f64.
    pub fn run<T: Real>(&self, method: FallMethod) -> Trajectory {
        let zero = T::of(0.0);
        let (mut x, mut v) = ([zero; 3], [zero; 3]);
        let terminal = self.terminal.map(T::of);
        let (k, dt) = (T::of(self.k), T::of(self.dt));
        let mut out = Trajectory::default();
        for _ in 0..self.steps {
            fall_step(method, &mut x, &mut v, terminal, k, dt);
            out.positions.push(x.map(T::to_f64));
            out.velocities.push(v.map(T::to_f64));
        }
        out
    }

    /// The relative error of `trajectory` against [`Self::exact`].
    pub fn error(&self, trajectory: &Trajectory) -> FallError {
        fall_error(trajectory, self.dt, |t| self.exact(t))
    }
}

/// A drop's state after each step (step 1 first).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trajectory {
    pub positions: Vec<[f64; 3]>,
    pub velocities: Vec<[f64; 3]>,
}

/// Relative L∞ errors of a trajectory: the largest component difference over all steps,
/// over the largest component of the exact solution over them. Infinite where any value of
/// the run is not finite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FallError {
    pub position: f64,
    pub velocity: f64,
}

impl FallError {
    pub fn worst(&self) -> f64 {
        self.position.max(self.velocity)
    }
}

/// [`FallError`] of `trajectory`, sampled every `dt` from `dt` on, against `exact(t)`.
pub fn fall_error(trajectory: &Trajectory, dt: f64, exact: impl Fn(f64) -> ([f64; 3], [f64; 3])) -> FallError {
    let (mut dx, mut dv, mut sx, mut sv) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut finite = true;
    for (n, (x, v)) in trajectory.positions.iter().zip(&trajectory.velocities).enumerate() {
        let (ex, ev) = exact((n + 1) as f64 * dt);
        for c in 0..3 {
            finite &= x[c].is_finite() && v[c].is_finite();
            dx = dx.max((x[c] - ex[c]).abs());
            dv = dv.max((v[c] - ev[c]).abs());
            sx = sx.max(ex[c].abs());
            sv = sv.max(ev[c].abs());
        }
    }
    if !finite {
        return FallError { position: f64::INFINITY, velocity: f64::INFINITY };
    }
    let relative = |d: f64, s: f64| if s > 0.0 { d / s } else { d };
    FallError { position: relative(dx, sx), velocity: relative(dv, sv) }
}

/// A raindrop under quadratic drag `dv/dt = g - c |v| v`, falling straight down from rest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadraticDrag {
    /// Terminal speed `v_t = sqrt(g / c)`, m/s.
    pub terminal_speed: f64,
}

impl QuadraticDrag {
    /// The drag coefficient `c = g / v_t²`, 1/m.
    pub fn c(&self) -> f64 {
        GRAVITY / (self.terminal_speed * self.terminal_speed)
    }

    /// The linear drag rate with the same terminal velocity, `k = g / v_t`, 1/s.
    pub fn matched_k(&self) -> f64 {
        GRAVITY / self.terminal_speed
    }

    /// Position and velocity at `t` (y up; x and z stay 0).
    pub fn exact(&self, t: f64) -> ([f64; 3], [f64; 3]) {
        let vt = self.terminal_speed;
        let a = GRAVITY * t / vt;
        // ln cosh a = a + ln(1 + e^(-2a)) - ln 2, which neither overflows nor cancels.
        let ln_cosh = a + (-2.0 * a).exp().ln_1p() - std::f64::consts::LN_2;
        ([0.0, -vt * vt / GRAVITY * ln_cosh, 0.0], [0.0, -vt * a.tanh(), 0.0])
    }

    fn acceleration(&self, v: f64) -> f64 {
        -GRAVITY - self.c() * v.abs() * v
    }

    /// Explicit Euler on the quadratic law, `steps` steps of `dt` from rest.
    pub fn euler(&self, dt: f64, steps: u32) -> Trajectory {
        let (mut y, mut v) = (0.0, 0.0);
        let mut out = Trajectory::default();
        for _ in 0..steps {
            let a = self.acceleration(v);
            y += v * dt;
            v += a * dt;
            out.positions.push([0.0, y, 0.0]);
            out.velocities.push([0.0, v, 0.0]);
        }
        out
    }

    /// Classical Runge–Kutta on the quadratic law: the check on [`Self::exact`].
    pub fn rk4(&self, dt: f64, steps: u32) -> Trajectory {
        let (mut y, mut v) = (0.0, 0.0);
        let mut out = Trajectory::default();
        for _ in 0..steps {
            let f = |v: f64| (v, self.acceleration(v));
            let k1 = f(v);
            let k2 = f(v + 0.5 * dt * k1.1);
            let k3 = f(v + 0.5 * dt * k2.1);
            let k4 = f(v + dt * k3.1);
            y += dt / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
            v += dt / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
            out.positions.push([0.0, y, 0.0]);
            out.velocities.push([0.0, v, 0.0]);
        }
        out
    }

    /// The library's linear law with the matched `k`, straight down, `steps` steps of `dt`.
    pub fn matched_linear(&self, dt: f64, steps: u32) -> FallCase {
        FallCase { k: self.matched_k(), dt, steps, terminal: [0.0, -self.terminal_speed, 0.0] }
    }

    /// The relative error of `trajectory`, sampled every `dt`, against [`Self::exact`].
    pub fn error(&self, trajectory: &Trajectory, dt: f64) -> FallError {
        fall_error(trajectory, dt, |t| self.exact(t))
    }
}

/// The median of `values` (0 for none).
pub fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    match values.len() {
        0 => 0.0,
        n if n % 2 == 1 => values[n / 2],
        n => 0.5 * (values[n / 2 - 1] + values[n / 2]),
    }
}

/// CPU cost of one drop-update of `method` in arithmetic `T`, nanoseconds: `drops` drops with
/// the library's spread of drag rates (`rain_drop_drag`: `k / (0.6 .. 1.4)`, k = 1.2/s), each
/// stepped `steps` times at 60 fps from a state in memory, one thread; the median of
/// `repeats` runs.
pub fn cpu_ns_per_update<T: Real>(method: FallMethod, drops: usize, steps: u32, repeats: u32) -> f64 {
    let wind = [1.5, 0.0, 0.3];
    let ks: Vec<T> = (0..drops).map(|i| T::of(1.2 / (0.6 + 0.8 * (i as f64 + 0.5) / drops as f64))).collect();
    let terminals: Vec<[T; 3]> =
        ks.iter().map(|k| FallCase::linear(k.to_f64(), wind, 0.0, 0).terminal.map(T::of)).collect();
    let dt = T::of(1.0 / 60.0);
    let mut samples = Vec::new();
    for _ in 0..repeats.max(1) {
        let mut x = vec![[T::of(0.0); 3]; drops];
        let mut v = vec![[T::of(0.0); 3]; drops];
        let started = Instant::now();
        for _ in 0..steps {
            for i in 0..drops {
                fall_step(method, &mut x[i], &mut v[i], black_box(terminals[i]), black_box(ks[i]), black_box(dt));
            }
        }
        black_box((&x, &v));
        samples.push(started.elapsed().as_secs_f64() * 1e9 / (drops as f64 * f64::from(steps.max(1))));
    }
    median(samples)
}
