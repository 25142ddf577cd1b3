//! Collision tunnelling: how many raindrops pass through a thin collider between two frames,
//! for three ways of testing a drop against it. CPU, f64.
//!
//! The collider is a slab (an awning: thin, horizontal). Drops fall at terminal velocity
//! under the library's update (`fall_step` with [`FallMethod::Exact`]; at terminal velocity
//! it moves a drop `terminal · dt` a frame, so paths are straight lines). Each frame a drop
//! moves from its old position to its new one, and is stopped (recycled) when its test fires:
//!
//! - [`CollisionTest::InsideSlab`]: the new position is inside the slab. A drop that moves
//!   more than the slab's thickness in a frame can step over it: it tunnels.
//! - [`CollisionTest::OcclusionColumn`]: the library's rule (`rain_occluded` in
//!   `includes/rain.glsl`, applied by `materials/rain/rain_simulate.toml` to the new position
//!   before it is written): the new position is more than `RAIN_OCCLUSION_BIAS` below the top
//!   surface the overhead depth map holds there. [`OcclusionMap`] mirrors the map (a texel
//!   covered where its centre lies over the slab, as a rasteriser covers it) and the lookup
//!   (the nearest 2x2 texels, the highest counts). The map keeps the top surface only, so
//!   everything under it counts as inside: a drop cannot step over a column.
//! - [`CollisionTest::OcclusionColumnComparedBias`]: the same with a bias more than the slab
//!   is thick (5 cm, the library's until this study), to show what such a bias lets through a
//!   thin occluder.
//! - [`CollisionTest::SweptSegment`]: the segment from the old to the new position meets the
//!   slab. With straight paths this is exact: the reference.
//!
//! Truth is whether a drop's whole path meets the slab. Of the drops it hits, a test lets
//! through those it never stops; one that is then drawn under the slab (over its footprint,
//! below its underside) has *tunnelled*, one that is never drawn there has *clipped an edge*.
//! The drops are deterministic: each one's crossing of the top plane and its phase against the
//! frames are counter-based random numbers (`particle_random`'s hash), so a run is the same
//! on every machine.
//!
//! What follows from the construction, and the tests check: the column test's 2x2 lookup
//! reaches over the whole footprint (each point of it has a covered texel centre among its
//! nearest four, for a slab at least a texel wide), so any drop drawn under the slab is less
//! than the bias below its top; with a bias under the thickness none can be drawn under it.
//! A drop can still leave the column sideways between two frames (clip an edge): only the
//! swept test sees the path between the positions.

use super::fall::{fall_step, FallCase, FallMethod};

/// How far below an occluder's top a drop must be to count as under it, metres
/// (`RAIN_OCCLUSION_BIAS` in `includes/rain.glsl`).
pub const OCCLUSION_BIAS: f64 = 0.01;

/// `hash_u32` of `includes/math.glsl`.
pub fn hash_u32(x: u32) -> u32 {
    let state = x.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
    let word = ((state >> ((state >> 28) + 4)) ^ state).wrapping_mul(277_803_737);
    (word >> 22) ^ word
}

/// `particle_random` of `includes/particles.glsl`: uniform in [0, 1), 24 bits.
pub fn particle_random(id: u32, frame: u32, salt: u32) -> f64 {
    f64::from(hash_u32(id ^ hash_u32(frame ^ hash_u32(salt))) >> 8) / 16_777_216.0
}

/// An axis-aligned box collider, metres, y up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slab {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

impl Slab {
    pub fn contains(&self, p: [f64; 3]) -> bool {
        (0..3).all(|c| p[c] >= self.min[c] && p[c] <= self.max[c])
    }

    /// Whether `p` is over or under the slab (inside its footprint, seen from above).
    pub fn over_footprint(&self, p: [f64; 3]) -> bool {
        [0, 2].iter().all(|&c| p[c] >= self.min[c] && p[c] <= self.max[c])
    }

    /// Whether the segment from `a` to `b` meets the slab (the slab method: the parameter
    /// intervals inside each pair of planes overlap within [0, 1]).
    pub fn segment_hits(&self, a: [f64; 3], b: [f64; 3]) -> bool {
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for c in 0..3 {
            let d = b[c] - a[c];
            if d.abs() < 1e-300 {
                if a[c] < self.min[c] || a[c] > self.max[c] {
                    return false;
                }
                continue;
            }
            let (mut lo, mut hi) = ((self.min[c] - a[c]) / d, (self.max[c] - a[c]) / d);
            if lo > hi {
                std::mem::swap(&mut lo, &mut hi);
            }
            t0 = t0.max(lo);
            t1 = t1.min(hi);
            if t0 > t1 {
                return false;
            }
        }
        true
    }
}

/// The rain-occlusion map of a scene holding `slab`: the height of the highest surface over
/// each texel of a square overhead view (the GPU map holds its depth), `-inf` where nothing
/// is drawn (the cleared depth 1).
#[derive(Clone, Debug)]
pub struct OcclusionMap {
    low: [f64; 2],
    extent: f64,
    texels: usize,
    top: Vec<f64>,
}

impl OcclusionMap {
    /// The map of an overhead view `2 · half_extent` metres square centred on `centre` (x, z),
    /// `texels`² texels: a texel holds the slab's top where its centre lies over the slab.
    pub fn of_slab(slab: &Slab, centre: [f64; 2], half_extent: f64, texels: usize) -> Self {
        let texels = texels.max(1);
        let extent = 2.0 * half_extent.abs().max(1e-3);
        let low = [centre[0] - 0.5 * extent, centre[1] - 0.5 * extent];
        let texel = extent / texels as f64;
        let mut top = vec![f64::NEG_INFINITY; texels * texels];
        for j in 0..texels {
            for i in 0..texels {
                let p = [low[0] + (i as f64 + 0.5) * texel, 0.0, low[1] + (j as f64 + 0.5) * texel];
                if slab.over_footprint(p) {
                    top[j * texels + i] = slab.max[1];
                }
            }
        }
        Self { low, extent, texels, top }
    }

    /// The texel size, metres.
    pub fn texel(&self) -> f64 {
        self.extent / self.texels as f64
    }

    /// `rain_occluded`: outside the view never; else the highest surface of the 2x2 texels
    /// nearest `p` is more than `bias` metres (the library's: [`OCCLUSION_BIAS`]) above it.
    pub fn occluded(&self, p: [f64; 3], bias: f64) -> bool {
        if !p.iter().all(|c| c.is_finite()) {
            return false;
        }
        let uv = [(p[0] - self.low[0]) / self.extent, (p[2] - self.low[1]) / self.extent];
        if uv.iter().any(|&u| !(0.0..=1.0).contains(&u)) {
            return false;
        }
        let n = self.texels as i64;
        let base = uv.map(|u| (u * n as f64 - 0.5).floor() as i64);
        let mut top = f64::NEG_INFINITY;
        for j in 0..2 {
            for i in 0..2 {
                let (x, z) = ((base[0] + i).clamp(0, n - 1), (base[1] + j).clamp(0, n - 1));
                top = top.max(self.top[(z * n + x) as usize]);
            }
        }
        p[1] < top - bias
    }
}

/// How a drop is tested against the collider each frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CollisionTest {
    /// (a) The new position is inside the slab.
    InsideSlab,
    /// (b) The library's rain-occlusion column test on the new position.
    OcclusionColumn,
    /// (b') The same with [`TunnellingSetup::compared_bias`] in place of the library's bias.
    OcclusionColumnComparedBias,
    /// (c) The segment the drop moved along this frame meets the slab.
    SweptSegment,
}

impl CollisionTest {
    pub const ALL: [CollisionTest; 4] =
        [Self::InsideSlab, Self::OcclusionColumn, Self::OcclusionColumnComparedBias, Self::SweptSegment];

    pub fn name(self) -> &'static str {
        match self {
            Self::InsideSlab => "new position inside the slab",
            Self::OcclusionColumn => "occlusion column (library)",
            Self::OcclusionColumnComparedBias => "occlusion column, bias over the thickness",
            Self::SweptSegment => "swept segment",
        }
    }
}

/// The scene of the study.
#[derive(Clone, Debug)]
pub struct TunnellingSetup {
    pub slab: Slab,
    pub map: OcclusionMap,
    /// Drag rate and wind of `rain_simulate` (terminal velocity `wind + g / k`).
    pub k: f64,
    pub wind: [f64; 3],
    pub drops: u32,
    /// How far beyond the slab's footprint, metres, drops cross its top plane.
    pub margin: f64,
    /// The bias of [`CollisionTest::OcclusionColumnComparedBias`], metres.
    pub compared_bias: f64,
}

impl TunnellingSetup {
    /// A 3 m × 1.5 m awning 2 cm thick at 2.50 m (top 2.52 m), in a 20 m square overhead
    /// view of 512² texels (the rain effect's `rain_occlusion`, 3.9 cm a texel); the rain
    /// effect's default drag (1.2/s: 8.2 m/s) and wind (1.5, 0, 0.3) m/s; `drops` drops
    /// crossing its top plane within 0.25 m of its footprint; the compared bias 5 cm, more than
    /// the awning is thick (the library's bias until this study showed what it let through).
    pub fn awning(drops: u32) -> Self {
        let slab = Slab { min: [-1.5, 2.50, -0.75], max: [1.5, 2.52, 0.75] };
        let map = OcclusionMap::of_slab(&slab, [0.0, 0.0], 10.0, 512);
        Self { slab, map, k: 1.2, wind: [1.5, 0.0, 0.3], drops, margin: 0.25, compared_bias: 0.05 }
    }

    pub fn terminal(&self) -> [f64; 3] {
        FallCase::linear(self.k, self.wind, 0.0, 0).terminal
    }

    pub fn thickness(&self) -> f64 {
        self.slab.max[1] - self.slab.min[1]
    }

    /// Every frame's position of drop `i` at `fps`: it crosses the top plane at a random
    /// point of the footprint widened by the margin, a random fraction of a frame after frame
    /// 2, and is followed until it is a metre below the slab.
    pub fn path(&self, i: u32, fps: f64) -> Vec<[f64; 3]> {
        let dt = 1.0 / fps;
        let terminal = self.terminal();
        let (lo, hi) = (self.slab.min, self.slab.max);
        let cross = [
            lo[0] - self.margin + (hi[0] - lo[0] + 2.0 * self.margin) * particle_random(i, 0, 1),
            hi[1],
            lo[2] - self.margin + (hi[2] - lo[2] + 2.0 * self.margin) * particle_random(i, 0, 2),
        ];
        let before = 2.0 + particle_random(i, 0, 3);
        let mut x = [0, 1, 2].map(|c| cross[c] - terminal[c] * before * dt);
        let mut v = terminal;
        let mut path = vec![x];
        let floor = lo[1] - 1.0;
        while x[1] >= floor && path.len() < 100_000 {
            fall_step(FallMethod::Exact, &mut x, &mut v, terminal, self.k, dt);
            path.push(x);
        }
        path
    }

    fn fires(&self, test: CollisionTest, old: [f64; 3], new: [f64; 3]) -> bool {
        match test {
            CollisionTest::InsideSlab => self.slab.contains(new),
            CollisionTest::OcclusionColumn => self.map.occluded(new, OCCLUSION_BIAS),
            CollisionTest::OcclusionColumnComparedBias => self.map.occluded(new, self.compared_bias),
            CollisionTest::SweptSegment => self.slab.segment_hits(old, new),
        }
    }
}

/// What one test did with the drops at one frame rate. Counts of drops; `hits` is the
/// denominator of the fractions.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TestOutcome {
    /// Path met the slab; never stopped; drawn under it at least once.
    pub tunnelled: u32,
    /// Path met the slab; never stopped; never drawn under it.
    pub clipped_edge: u32,
    /// Path met the slab; stopped, but drawn under it on an earlier frame.
    pub under_before_stop: u32,
    /// Path missed the slab, stopped all the same (the column's texels reach past the edge).
    pub false_stops: u32,
    /// The deepest a drop was drawn under the slab's underside, metres (0 if never).
    pub deepest_under: f64,
}

/// One frame rate of the study.
#[derive(Clone, Debug, PartialEq)]
pub struct TunnellingRow {
    pub fps: f64,
    /// Distance a drop moves in a frame, metres.
    pub step_length: f64,
    pub drops: u32,
    /// Drops whose path meets the slab.
    pub hits: u32,
    /// In [`CollisionTest::ALL`]'s order.
    pub outcomes: [TestOutcome; 4],
}

impl TunnellingRow {
    pub fn outcome(&self, test: CollisionTest) -> &TestOutcome {
        &self.outcomes[CollisionTest::ALL.iter().position(|t| *t == test).unwrap_or(0)]
    }

    /// `count` as a fraction of the drops that hit the slab.
    pub fn fraction(&self, count: u32) -> f64 {
        if self.hits == 0 {
            0.0
        } else {
            f64::from(count) / f64::from(self.hits)
        }
    }
}

/// Runs every test on the setup's drops at `fps` frames per second.
pub fn tunnelling(setup: &TunnellingSetup, fps: f64) -> TunnellingRow {
    let fps = if fps.is_finite() && fps > 0.0 { fps } else { 60.0 };
    let speed = setup.terminal().iter().map(|c| c * c).sum::<f64>().sqrt();
    let mut row =
        TunnellingRow { fps, step_length: speed / fps, drops: setup.drops, hits: 0, outcomes: Default::default() };
    let underside = setup.slab.min[1];
    for i in 0..setup.drops {
        let path = setup.path(i, fps);
        let (first, last) = (path[0], path[path.len() - 1]);
        let hit = setup.slab.segment_hits(first, last);
        row.hits += u32::from(hit);
        for (t, test) in CollisionTest::ALL.iter().enumerate() {
            let stop = (1..path.len()).find(|&n| setup.fires(*test, path[n - 1], path[n]));
            let drawn = &path[..stop.unwrap_or(path.len())];
            let deepest = drawn
                .iter()
                .filter(|p| setup.slab.over_footprint(**p) && p[1] < underside)
                .map(|p| underside - p[1])
                .fold(None, |m: Option<f64>, d| Some(m.map_or(d, |m| m.max(d))));
            let outcome = &mut row.outcomes[t];
            match (hit, stop.is_some(), deepest.is_some()) {
                (true, false, true) => outcome.tunnelled += 1,
                (true, false, false) => outcome.clipped_edge += 1,
                (true, true, true) => outcome.under_before_stop += 1,
                (false, true, _) => outcome.false_stops += 1,
                _ => {}
            }
            if hit {
                outcome.deepest_under = outcome.deepest_under.max(deepest.unwrap_or(0.0));
            }
        }
    }
    row
}
