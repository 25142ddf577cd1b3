//! A CPU mirror of one step of the droplet lattice: `materials/glass/droplet_move.toml`, then
//! `materials/glass/droplet_gather.toml`, with the helpers of `includes/droplets.glsl`,
//! operation for operation (rain included, wipers left out). Generic over the arithmetic: in
//! f32 it computes what the GPU computes, up to the rounding of the device's `sin` and `exp`;
//! the hashes are the library's, bit for bit (u32 wrapping arithmetic).
//!
//! Masses are whole micrograms held in `T`, as on the GPU, so in f32 every change of mass is a
//! sum of integers and the ledger balances exactly: added = on the glass + drained.
//!
//! What the study adds, none of which changes a step: a seed that offsets the salts of the
//! step-dependent hashes (rain, drop size, direction; 0 is the library's), and counters of the
//! moves (how many, how many capped at one cell a step, micrograms × cells moved).

use crate::rain::fall::{one_minus_exp_over, Real};

/// `DROPLET_MAX_MASS`: 2^21 micrograms.
pub const MAX_MASS: f64 = 2_097_152.0;
/// `DROPLET_STAYS`: a flow's target when nothing leaves.
pub const STAYS: f64 = 2.0;
/// `DROPLET_GRAVITY`, m/s².
pub const GRAVITY: f64 = 9.81;
pub const SALT_DIRECTION: u32 = 0x0d1e7;
pub const SALT_RAIN: u32 = 0x5a1a7;
pub const SALT_SIZE: u32 = 0x512e5;
pub const SALT_FRICTION: u32 = 0xf51c7;

/// The arithmetic a lattice runs in: [`Real`] and what the kernels call besides.
pub trait Float: Real {
    fn floor(self) -> Self;
    fn sin(self) -> Self;
    fn is_nan(self) -> bool;
}

impl Float for f32 {
    fn floor(self) -> Self {
        f32::floor(self)
    }
    fn sin(self) -> Self {
        f32::sin(self)
    }
    fn is_nan(self) -> bool {
        f32::is_nan(self)
    }
}

impl Float for f64 {
    fn floor(self) -> Self {
        f64::floor(self)
    }
    fn sin(self) -> Self {
        f64::sin(self)
    }
    fn is_nan(self) -> bool {
        f64::is_nan(self)
    }
}

/// GLSL `min`: `y < x ? y : x`.
pub fn min<T: Float>(x: T, y: T) -> T {
    if y < x {
        y
    } else {
        x
    }
}

/// GLSL `max`: `x < y ? y : x`.
pub fn max<T: Float>(x: T, y: T) -> T {
    if x < y {
        y
    } else {
        x
    }
}

/// GLSL `clamp`: `min(max(x, lo), hi)`.
pub fn clamp<T: Float>(x: T, lo: T, hi: T) -> T {
    min(max(x, lo), hi)
}

/// GLSL `mix`: `x (1 - a) + y a`.
pub fn mix<T: Float>(x: T, y: T, a: T) -> T {
    x * (T::of(1.0) - a) + y * a
}

/// `hash_u32` of `includes/math.glsl`.
pub fn hash_u32(x: u32) -> u32 {
    let state = x.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
    let word = ((state >> ((state >> 28) + 4)) ^ state).wrapping_mul(277_803_737);
    (word >> 22) ^ word
}

/// `random01` of `includes/math.glsl`: the top 24 bits, exact in f32.
pub fn random01<T: Float>(h: u32) -> T {
    T::of(f64::from(h >> 8)) * T::of(1.0 / 16_777_216.0)
}

/// `droplet_random`.
pub fn droplet_random<T: Float>(cell: u32, step: u32, salt: u32) -> T {
    random01(hash_u32(cell ^ hash_u32(step ^ hash_u32(salt))))
}

/// `droplet_friction`: the pane's friction noise, a multiplier in [1 - roughness, 1 + roughness].
pub fn droplet_friction<T: Float>(cell: [i32; 2], scale: T, roughness: T) -> T {
    let one = T::of(1.0);
    let s = max(scale, one);
    let p = [T::of(f64::from(cell[0])) / s, T::of(f64::from(cell[1])) / s];
    let i = [p[0].floor().to_f64() as i32, p[1].floor().to_f64() as i32];
    let mut f = [p[0] - T::of(f64::from(i[0])), p[1] - T::of(f64::from(i[1]))];
    f = f.map(|f| f * f * (T::of(3.0) - T::of(2.0) * f));
    let v: [T; 4] = std::array::from_fn(|k| {
        let c = [i[0] + (k as i32 & 1), i[1] + (k as i32 >> 1)];
        let id = (c[0] as u32).wrapping_mul(7919).wrapping_add((c[1] as u32).wrapping_mul(104_729));
        droplet_random(id, 0, SALT_FRICTION)
    });
    let n = mix(mix(v[0], v[1], f[0]), mix(v[2], v[3], f[0]), f[1]);
    one + clamp(roughness, T::of(0.0), one) * (T::of(2.0) * n - one)
}

/// `droplet_speed`: the speed after `dt` of `dv/dt = drive - k v`, exactly; in [0, 1e4].
pub fn droplet_speed<T: Float>(v: T, drive: T, k: T, dt: T) -> T {
    let zero = T::of(0.0);
    let x = max(k, zero) * max(dt, zero);
    let next = v * (-x).exp() + drive * max(dt, zero) * one_minus_exp_over(x);
    if next.is_nan() {
        zero
    } else {
        clamp(next, zero, T::of(1.0e4))
    }
}

/// `struct DropletCell`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cell<T> {
    pub mass: T,
    pub speed: T,
    pub traversal: T,
    pub wetness: T,
}

impl<T: Float> Cell<T> {
    pub fn dry() -> Self {
        let zero = T::of(0.0);
        Self { mass: zero, speed: zero, traversal: zero, wetness: zero }
    }
}

/// `struct DropletFlow`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Flow<T> {
    pub moving: T,
    pub speed: T,
    pub traversal: T,
    /// -1, 0, 1: the column offset of the cell below; [`STAYS`]: nothing leaves.
    pub target: T,
}

/// `struct DropletLedger`, micrograms modulo 2^32 (the wipers' column stays 0 here).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Ledger {
    pub added: u32,
    pub drained: u32,
    pub wiped: u32,
    pub steps: u32,
}

/// The effect's parameters a step reads (`materials/glass/droplets.effect.toml`), as the
/// uniforms hold them; [`Default`] is the effect's defaults, rain included.
#[derive(Clone, Debug, PartialEq)]
pub struct Pane {
    pub columns: u32,
    pub rows: u32,
    pub substeps: u32,
    pub pane_size: [f64; 2],
    pub tilt: f64,
    pub static_mass: f64,
    pub kinetic_ratio: f64,
    pub friction_rate: f64,
    pub roughness: f64,
    pub noise_scale: f64,
    pub trail: f64,
    pub straight: f64,
    pub wet_affinity: f64,
    pub rain: f64,
    pub drop_mass: [f64; 2],
    pub dry_time: f64,
    /// The study's own: 0 runs the library's hashes; another value offsets the salts of the
    /// step's random choices (rain, drop size, direction), not the pane's friction noise.
    pub seed: u32,
}

impl Default for Pane {
    fn default() -> Self {
        Self {
            columns: 128,
            rows: 128,
            substeps: 2,
            pane_size: [1.0, 1.0],
            tilt: 90.0,
            static_mass: 4000.0,
            kinetic_ratio: 0.6,
            friction_rate: 30.0,
            roughness: 0.5,
            noise_scale: 6.0,
            trail: 40.0,
            straight: 3.0,
            wet_affinity: 4.0,
            rain: 400.0,
            drop_mass: [300.0, 6000.0],
            dry_time: 6.0,
            seed: 0,
        }
    }
}

impl Pane {
    /// A square pane of `lattice` cells a side, the rest default.
    pub fn square(lattice: u32) -> Self {
        Self { columns: lattice, rows: lattice, ..Self::default() }
    }

    pub fn cells(&self) -> usize {
        self.columns as usize * self.rows as usize
    }

    /// The salt of a step-dependent hash under [`Self::seed`].
    pub fn salt(&self, salt: u32) -> u32 {
        if self.seed == 0 {
            salt
        } else {
            salt ^ hash_u32(self.seed.wrapping_mul(0x9e37_79b9))
        }
    }

    /// Height of a cell, m.
    pub fn cell_height(&self) -> f64 {
        self.pane_size[1] / f64::from(self.rows.max(1))
    }

    /// The terminal speed of a drop of `mass` micrograms on glass of static mass
    /// `static_mass` (the effect's, times the friction noise): the drive over k,
    /// `g (sin tilt - kinetic_ratio m_static / m) / k`, in f64; infinite at k = 0.
    pub fn terminal_speed(&self, mass: f64, static_mass: f64) -> f64 {
        let drive = GRAVITY * (self.tilt.clamp(0.0, 90.0).to_radians().sin() - self.kinetic_ratio * static_mass / mass);
        if self.friction_rate > 0.0 {
            (drive / self.friction_rate).max(0.0)
        } else if drive > 0.0 {
            f64::INFINITY
        } else {
            0.0
        }
    }
}

/// Counters of the moves, kept by the study (they change nothing).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MoveCounters {
    /// Cells whose water left for a cell below.
    pub moves: u64,
    /// Of those, the ones that would have gone past the next cell's end (traversal + speed·dt
    /// at least 2 cells): capped at one cell, the rest of the step's distance lost.
    pub capped: u64,
    /// Micrograms times rows moved down (drained water counted for its last row).
    pub mass_rows: f64,
}

/// What a step's uniforms give every invocation (per step, not per cell).
struct StepConstants<T> {
    dt: T,
    sin_tilt: T,
    kinetic_ratio: T,
    friction_rate: T,
    cell_height: T,
    trail: T,
    straight: T,
    wet_affinity: T,
    chance: T,
    drop_mass: [T; 2],
    dry_factor: T,
    /// `hash_u32(step ^ hash_u32(salt))` of the direction, rain and size salts.
    direction: u32,
    rain: u32,
    size: u32,
}

/// The lattice: cells, flows and ledger, as the effect's buffers hold them.
#[derive(Clone, Debug)]
pub struct Droplets<T> {
    pub pane: Pane,
    pub cells: Vec<Cell<T>>,
    pub flows: Vec<Flow<T>>,
    pub ledger: Ledger,
    pub counters: MoveCounters,
    /// Per cell: `droplet_friction` (the noise) and `params.static_mass * 1.0 * noise` (the
    /// white friction map), computed once: they do not change from step to step.
    noise: Vec<T>,
    static_mass: Vec<T>,
    noise_key: (u32, u32, u64, u64, u64),
}

impl<T: Float> Droplets<T> {
    /// A dry pane.
    pub fn new(pane: Pane) -> Self {
        let n = pane.cells();
        let zero = T::of(0.0);
        let mut lattice = Self {
            pane,
            cells: vec![Cell::dry(); n],
            flows: vec![Flow { moving: zero, speed: zero, traversal: zero, target: T::of(STAYS) }; n],
            ledger: Ledger::default(),
            counters: MoveCounters::default(),
            noise: Vec::new(),
            static_mass: Vec::new(),
            noise_key: (0, 0, 0, 0, 0),
        };
        lattice.refresh();
        lattice
    }

    fn refresh(&mut self) {
        let p = &self.pane;
        let key = (p.columns, p.rows, p.static_mass.to_bits(), p.roughness.to_bits(), p.noise_scale.to_bits());
        if key == self.noise_key && self.noise.len() == p.cells() {
            return;
        }
        let (scale, roughness) = (T::of(p.noise_scale), T::of(p.roughness));
        self.noise = (0..p.rows as i32)
            .flat_map(|y| (0..p.columns as i32).map(move |x| [x, y]))
            .map(|c| droplet_friction(c, scale, roughness))
            .collect();
        let static_mass = T::of(p.static_mass);
        self.static_mass = self.noise.iter().map(|&n| static_mass * T::of(1.0) * n).collect();
        self.noise_key = key;
        let n = p.cells();
        self.cells.resize(n, Cell::dry());
        self.flows
            .resize(n, Flow { moving: T::of(0.0), speed: T::of(0.0), traversal: T::of(0.0), target: T::of(STAYS) });
    }

    /// The static mass of cell `i`: `droplet_static` of `droplet_move` with a white friction map.
    pub fn cell_static_mass(&self, i: usize) -> T {
        self.static_mass[i]
    }

    /// `droplet_friction` of cell `i`.
    pub fn cell_noise(&self, i: usize) -> T {
        self.noise[i]
    }

    /// `sin(radians(clamp(tilt, 0, 90)))` as the kernel computes it.
    pub fn sin_tilt(&self) -> T {
        let radians = clamp(T::of(self.pane.tilt), T::of(0.0), T::of(90.0)) * T::of(std::f64::consts::PI / 180.0);
        radians.sin()
    }

    /// `dt` of one substep for a frame of `frame_dt` seconds, as the kernels compute it.
    pub fn substep_dt(&self, frame_dt: f64) -> T {
        max(T::of(frame_dt), T::of(0.0)) / T::of(f64::from(self.pane.substeps.max(1)))
    }

    fn constants(&self, frame: u32, round: u32, frame_dt: f64) -> StepConstants<T> {
        let p = &self.pane;
        let substeps = p.substeps.max(1);
        let dt = self.substep_dt(frame_dt);
        let step = frame.wrapping_mul(substeps).wrapping_add(round);
        let n = [T::of(f64::from(p.columns)), T::of(f64::from(p.rows))];
        let cell = [T::of(p.pane_size[0]) / n[0], T::of(p.pane_size[1]) / n[1]];
        let salted = |salt| hash_u32(step ^ hash_u32(p.salt(salt)));
        StepConstants {
            dt,
            sin_tilt: self.sin_tilt(),
            kinetic_ratio: T::of(p.kinetic_ratio),
            friction_rate: T::of(p.friction_rate),
            cell_height: max(T::of(p.pane_size[1]) / n[1], T::of(1.0e-6)),
            trail: T::of(p.trail),
            straight: T::of(p.straight),
            wet_affinity: T::of(p.wet_affinity),
            chance: T::of(p.rain) * cell[0] * cell[1] * dt,
            drop_mass: [T::of(p.drop_mass[0]), T::of(p.drop_mass[1])],
            dry_factor: (-(dt / max(T::of(p.dry_time), T::of(1.0e-3)))).exp(),
            direction: salted(SALT_DIRECTION),
            rain: salted(SALT_RAIN),
            size: salted(SALT_SIZE),
        }
    }

    /// One step: round `round` of frame `frame`, the frame `frame_dt` seconds long.
    pub fn step(&mut self, frame: u32, round: u32, frame_dt: f64) {
        self.move_pass(frame, round, frame_dt);
        self.gather_pass(frame, round, frame_dt);
    }

    /// Every substep of frame `frame`.
    pub fn frame(&mut self, frame: u32, frame_dt: f64) {
        for round in 0..self.pane.substeps.max(1) {
            self.step(frame, round, frame_dt);
        }
    }

    /// `droplet_move` over every cell: writes the flows (and drains the bottom row).
    pub fn move_pass(&mut self, frame: u32, round: u32, frame_dt: f64) {
        self.refresh();
        let k = self.constants(frame, round, frame_dt);
        let (cols, rows) = (self.pane.columns as i32, self.pane.rows as i32);
        let (zero, one) = (T::of(0.0), T::of(1.0));
        let cap = T::of(0.999);
        for y in 0..rows {
            for x in 0..cols {
                let i = (y * cols + x) as usize;
                let c = self.cells[i];
                let mut f = Flow { moving: zero, speed: zero, traversal: c.traversal, target: T::of(STAYS) };
                let m = c.mass;
                let m_static = self.static_mass[i];
                let running = c.speed > zero;
                if m > zero && (running || m * k.sin_tilt > m_static) {
                    let drive = T::of(GRAVITY) * (k.sin_tilt - k.kinetic_ratio * m_static / m);
                    let v = droplet_speed(c.speed, drive, k.friction_rate, k.dt);
                    // Trapezoidal distance over the step, in cells.
                    let t = c.traversal + T::of(0.5) * (c.speed + v) * k.dt / k.cell_height;
                    f.speed = v;
                    f.traversal = if v > zero { min(t, cap) } else { c.traversal };
                    if v > zero && t >= one {
                        let mut w = [zero; 3];
                        let mut total = zero;
                        for (j, wj) in w.iter_mut().enumerate() {
                            let q = [x + j as i32 - 1, y + 1];
                            if q[0] >= 0 && q[0] < cols {
                                let (mut wet, mut slip) = (zero, one);
                                if q[1] < rows {
                                    let qi = (q[1] * cols + q[0]) as usize;
                                    let b = self.cells[qi];
                                    wet = if b.mass > zero { one } else { b.wetness };
                                    slip = one / max(self.noise[qi], T::of(0.05));
                                }
                                *wj = (if j == 1 { k.straight } else { one }) * (one + k.wet_affinity * wet) * slip;
                                total = total + *wj;
                            }
                        }
                        let u = random01::<T>(hash_u32(i as u32 ^ k.direction)) * total;
                        let pick = if w[0] > zero && u < w[0] {
                            0
                        } else if w[2] > zero && u >= total - w[2] {
                            2
                        } else {
                            1
                        };
                        let left = min(max(k.trail, zero).floor(), m);
                        f.moving = m - left;
                        f.target = T::of(f64::from(pick - 1));
                        f.traversal = min(t - one, cap);
                        if y == rows - 1 && f.moving > zero {
                            self.ledger.drained = self.ledger.drained.wrapping_add(f.moving.to_f64() as u32);
                        }
                        if f.moving > zero {
                            self.counters.moves += 1;
                            self.counters.mass_rows += f.moving.to_f64();
                            if t - one >= one {
                                self.counters.capped += 1;
                            }
                        }
                    }
                } else {
                    f.speed = zero;
                }
                self.flows[i] = f;
            }
        }
    }

    /// `droplet_gather` over every cell (no wipers): merges the flows, adds the rain.
    pub fn gather_pass(&mut self, frame: u32, round: u32, frame_dt: f64) {
        self.refresh();
        let k = self.constants(frame, round, frame_dt);
        let (cols, rows) = (self.pane.columns as i32, self.pane.rows as i32);
        let (zero, one) = (T::of(0.0), T::of(1.0));
        let stays_code = T::of(STAYS);
        let max_mass = T::of(MAX_MASS);
        self.ledger.steps = self.ledger.steps.wrapping_add(1);
        for y in 0..rows {
            for x in 0..cols {
                let i = (y * cols + x) as usize;
                let c = self.cells[i];
                let own = self.flows[i];
                let stays = own.target == stays_code;
                let mut mass = if stays { c.mass } else { c.mass - own.moving };
                let mut momentum = if stays { mass * own.speed } else { zero };
                let mut travelled = if stays { mass * own.traversal } else { zero };
                let mut arrived = zero;
                if y > 0 {
                    for dk in -1..=1 {
                        let xs = x - dk;
                        if xs < 0 || xs >= cols {
                            continue;
                        }
                        let f = self.flows[((y - 1) * cols + xs) as usize];
                        if f.target == T::of(f64::from(dk)) && f.moving > zero {
                            arrived = arrived + f.moving;
                            momentum = momentum + f.moving * f.speed;
                            travelled = travelled + f.moving * f.traversal;
                        }
                    }
                }
                mass = mass + arrived;
                let wetness = if arrived > zero || !stays { one } else { c.wetness * k.dry_factor };

                // Rain: a new drop lands here with probability rain * cell area * dt.
                if random01::<T>(hash_u32(i as u32 ^ k.rain)) < k.chance {
                    let u = random01::<T>(hash_u32(i as u32 ^ k.size));
                    let added = (mix(k.drop_mass[0], k.drop_mass[1], u * u) + T::of(0.5)).floor();
                    if added > zero {
                        mass = mass + added;
                        self.ledger.added = self.ledger.added.wrapping_add(added.to_f64() as u32);
                    }
                }
                // New drops land at rest: they bring mass, no momentum.
                let mut speed = if mass > zero { momentum / mass } else { zero };
                let mut traversal = if mass > zero { travelled / mass } else { zero };
                if mass > max_mass {
                    self.ledger.drained = self.ledger.drained.wrapping_add((mass - max_mass).to_f64() as u32);
                    mass = max_mass;
                }
                if mass <= zero {
                    speed = zero;
                    traversal = zero;
                }
                self.cells[i] = Cell { mass, speed, traversal, wetness };
            }
        }
    }

    /// Micrograms on the glass (each cell's mass as the `uint` a ledger would take).
    pub fn on_glass(&self) -> u64 {
        self.cells.iter().map(|c| c.mass.to_f64() as u64).sum()
    }

    /// `added - (on the glass + drained)`, modulo 2^32: 0 when the ledger balances.
    pub fn imbalance(&self) -> u32 {
        self.ledger.added.wrapping_sub((self.on_glass() as u32).wrapping_add(self.ledger.drained))
    }
}

/// The "naive" lattice the library's was chosen over, for the drift study: the same moves
/// and choices, but continuous masses. A moving drop leaves `trail_fraction` of its mass
/// behind and splits the rest over the three cells below in proportion to the weights
/// (instead of a whole number of micrograms to one cell, drawn at random), and new drops
/// have the unrounded mass `mix(drop_mass.x, drop_mass.y, u²)`. Its ledger is kept twice: in
/// f64 with compensated sums (what went in and out, to the f64 rounding of `T`'s values), and
/// in `T`, as float atomics on the GPU would keep it.
#[derive(Clone, Debug)]
pub struct NaiveDroplets<T> {
    pub lattice: Droplets<T>,
    pub trail_fraction: f64,
    /// Per cell: what leaves for the cells below-left, below, below-right (0 where it stays).
    parts: Vec<[T; 3]>,
    moves: Vec<bool>,
    pub added: CompensatedSum,
    pub drained: CompensatedSum,
    pub added_t: T,
    pub drained_t: T,
}

impl<T: Float> NaiveDroplets<T> {
    pub fn new(pane: Pane, trail_fraction: f64) -> Self {
        let n = pane.cells();
        let zero = T::of(0.0);
        Self {
            lattice: Droplets::new(pane),
            trail_fraction,
            parts: vec![[zero; 3]; n],
            moves: vec![false; n],
            added: CompensatedSum::default(),
            drained: CompensatedSum::default(),
            added_t: zero,
            drained_t: zero,
        }
    }

    pub fn frame(&mut self, frame: u32, frame_dt: f64) {
        for round in 0..self.lattice.pane.substeps.max(1) {
            self.step(frame, round, frame_dt);
        }
    }

    pub fn step(&mut self, frame: u32, round: u32, frame_dt: f64) {
        let l = &mut self.lattice;
        l.refresh();
        let k = l.constants(frame, round, frame_dt);
        let (cols, rows) = (l.pane.columns as i32, l.pane.rows as i32);
        let (zero, one) = (T::of(0.0), T::of(1.0));
        let cap = T::of(0.999);
        let fraction = T::of(self.trail_fraction);
        // Move: the library's decision, then a split instead of a pick.
        for y in 0..rows {
            for x in 0..cols {
                let i = (y * cols + x) as usize;
                let c = l.cells[i];
                let mut f = Flow { moving: zero, speed: zero, traversal: c.traversal, target: T::of(STAYS) };
                let mut parts = [zero; 3];
                let mut moves = false;
                let m = c.mass;
                let m_static = l.static_mass[i];
                if m > zero && (c.speed > zero || m * k.sin_tilt > m_static) {
                    let drive = T::of(GRAVITY) * (k.sin_tilt - k.kinetic_ratio * m_static / m);
                    let v = droplet_speed(c.speed, drive, k.friction_rate, k.dt);
                    let t = c.traversal + T::of(0.5) * (c.speed + v) * k.dt / k.cell_height;
                    f.speed = v;
                    f.traversal = if v > zero { min(t, cap) } else { c.traversal };
                    if v > zero && t >= one {
                        let mut w = [zero; 3];
                        let mut total = zero;
                        for (j, wj) in w.iter_mut().enumerate() {
                            let q = [x + j as i32 - 1, y + 1];
                            if q[0] >= 0 && q[0] < cols {
                                let (mut wet, mut slip) = (zero, one);
                                if q[1] < rows {
                                    let qi = (q[1] * cols + q[0]) as usize;
                                    let b = l.cells[qi];
                                    wet = if b.mass > zero { one } else { b.wetness };
                                    slip = one / max(l.noise[qi], T::of(0.05));
                                }
                                *wj = (if j == 1 { k.straight } else { one }) * (one + k.wet_affinity * wet) * slip;
                                total = total + *wj;
                            }
                        }
                        f.moving = m - fraction * m;
                        f.traversal = min(t - one, cap);
                        parts = w.map(|wj| f.moving * (wj / total));
                        moves = true;
                        if y == rows - 1 {
                            self.drained.add(f.moving.to_f64());
                            self.drained_t = self.drained_t + f.moving;
                        }
                    }
                } else {
                    f.speed = zero;
                }
                l.flows[i] = f;
                self.parts[i] = parts;
                self.moves[i] = moves;
            }
        }
        // Gather.
        let max_mass = T::of(MAX_MASS);
        for y in 0..rows {
            for x in 0..cols {
                let i = (y * cols + x) as usize;
                let c = l.cells[i];
                let own = l.flows[i];
                let stays = !self.moves[i];
                let mut mass = if stays { c.mass } else { c.mass - own.moving };
                let mut momentum = if stays { mass * own.speed } else { zero };
                let mut travelled = if stays { mass * own.traversal } else { zero };
                let mut arrived = zero;
                if y > 0 {
                    for dk in -1..=1 {
                        let xs = x - dk;
                        if xs < 0 || xs >= cols {
                            continue;
                        }
                        let a = ((y - 1) * cols + xs) as usize;
                        let part = self.parts[a][(dk + 1) as usize];
                        if self.moves[a] && part > zero {
                            let f = l.flows[a];
                            arrived = arrived + part;
                            momentum = momentum + part * f.speed;
                            travelled = travelled + part * f.traversal;
                        }
                    }
                }
                mass = mass + arrived;
                let wetness = if arrived > zero || !stays { one } else { c.wetness * k.dry_factor };
                if random01::<T>(hash_u32(i as u32 ^ k.rain)) < k.chance {
                    let u = random01::<T>(hash_u32(i as u32 ^ k.size));
                    let added = mix(k.drop_mass[0], k.drop_mass[1], u * u);
                    if added > zero {
                        mass = mass + added;
                        self.added.add(added.to_f64());
                        self.added_t = self.added_t + added;
                    }
                }
                // New drops land at rest: they bring mass, no momentum.
                let mut speed = if mass > zero { momentum / mass } else { zero };
                let mut traversal = if mass > zero { travelled / mass } else { zero };
                if mass > max_mass {
                    self.drained.add((mass - max_mass).to_f64());
                    self.drained_t = self.drained_t + (mass - max_mass);
                    mass = max_mass;
                }
                if mass <= zero {
                    speed = zero;
                    traversal = zero;
                }
                l.cells[i] = Cell { mass, speed, traversal, wetness };
            }
        }
        l.ledger.steps = l.ledger.steps.wrapping_add(1);
    }

    /// Micrograms on the glass, summed in f64 with compensation.
    pub fn on_glass(&self) -> f64 {
        let mut sum = CompensatedSum::default();
        for c in &self.lattice.cells {
            sum.add(c.mass.to_f64());
        }
        sum.value()
    }

    /// |(on the glass + drained) - added| / added by the f64 ledger.
    pub fn relative_drift(&self) -> f64 {
        let mut balance = CompensatedSum::default();
        balance.add(self.on_glass());
        balance.add(self.drained.value());
        balance.add(-self.added.value());
        let added = self.added.value();
        if added > 0.0 {
            balance.value().abs() / added
        } else {
            0.0
        }
    }

    /// The same by the ledger kept in `T` (float atomics).
    pub fn relative_drift_of_t_ledger(&self) -> f64 {
        let added = self.added_t.to_f64();
        if added > 0.0 {
            (self.on_glass() + self.drained_t.to_f64() - added).abs() / added
        } else {
            0.0
        }
    }
}

/// Neumaier's compensated sum: f64 values added with an error far below one f64 rounding
/// of the total.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CompensatedSum {
    sum: f64,
    compensation: f64,
}

impl CompensatedSum {
    pub fn add(&mut self, v: f64) {
        let t = self.sum + v;
        if self.sum.abs() >= v.abs() {
            self.compensation += (self.sum - t) + v;
        } else {
            self.compensation += (v - t) + self.sum;
        }
        self.sum = t;
    }

    pub fn value(&self) -> f64 {
        self.sum + self.compensation
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hash_matches_the_pcg_output_permutation_by_hand() {
        // x = 0: state = 2891336453 = 0xAC564B05; shift = (0xA + 4) = 14.
        let state: u32 = 2_891_336_453;
        let word = ((state >> 14) ^ state).wrapping_mul(277_803_737);
        assert_eq!(hash_u32(0), (word >> 22) ^ word);
        let r: f32 = random01(u32::MAX);
        assert!(r < 1.0 && r > 0.9999);
        assert_eq!(random01::<f32>(0), 0.0);
    }

    #[test]
    fn friction_noise_is_within_its_range_and_exact_at_roughness_zero() {
        for y in 0..20 {
            for x in 0..20 {
                let n: f32 = droplet_friction([x, y], 6.0, 0.5);
                assert!((0.5..=1.5).contains(&n), "{n}");
                assert_eq!(droplet_friction::<f32>([x, y], 6.0, 0.0), 1.0);
            }
        }
    }

    #[test]
    fn compensated_sum_recovers_what_plain_sums_lose() {
        let mut s = CompensatedSum::default();
        s.add(1e16);
        for _ in 0..1000 {
            s.add(1.0);
        }
        s.add(-1e16);
        assert_eq!(s.value(), 1000.0);
    }
}
