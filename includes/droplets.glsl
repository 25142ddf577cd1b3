// droplets: water drops running down a pane of glass (ToyShop chapter, section 3.8, after
// Kaneda et al. 1999): the lattice of cells the simulation keeps, one step of it, the wipers
// that clear it, and how the surfaces read the result.
//
// The pane is a lattice of `lattice` x `lattice` cells, row 0 at the top, "down" the direction
// of steepest descent along the glass. A cell holds the water on it as an integer number of
// micrograms kept in a float: every change of mass is a sum of integers below 2^24 (a cell's
// own water, what the three cells above send it and one new drop: at most
// 4 * DROPLET_MAX_MASS + 1e6), which f32 holds exactly, so water is conserved exactly, step
// after step (added = on the glass + drained at the bottom + wiped), not to a rounding error
// that accumulates. A cell that would pass DROPLET_MAX_MASS spills the excess off the pane
// (counted as drained).
//
// One step (two dispatches, `move` then `gather`, each a pure function of the previous state):
//   move:   a still drop starts when its weight along the glass overcomes static friction,
//           m sin(tilt) > m_static (friction texture times the pane's noise); a moving drop is
//           driven by g (sin(tilt) - m_kinetic / m) and held back by friction proportional to
//           its speed, dv/dt = drive - k v, integrated exactly (v e^(-k dt) + drive dt
//           (1 - e^(-k dt)) / (k dt)): stable and non-negative for any k dt, from k = 0 to
//           stiff friction far above the drive. The drop's traversal of its cell grows by its
//           speed; past the cell's end it moves to one of the three cells below, drawn at
//           random (a counter-based hash of cell and step), weighted towards straight down,
//           towards wet cells and towards low friction; it leaves `trail` micrograms behind
//           (the wet trail) and carries the rest. A drop moves at most one cell a step: the
//           step must keep speed times dt under a cell (the effect's `substeps`).
//   gather: each cell keeps what did not leave and takes what flowed into it from the three
//           cells above (merging: mass adds, speed and traversal are mass-weighted means);
//           water leaving the bottom row is drained. New drops land at random, at rest (they
//           slow what they join), and a wiper blade clears the cells it sweeps over during the
//           step.
//
// inputs:  cell and flow records, the lattice size, the step index (frame * substeps + round),
//          pane parameters (tilt, friction, masses), the wipers' geometry and clock.
// outputs: struct DropletCell, struct DropletFlow, struct DropletLedger, DROPLET_*,
//          droplet_random, droplet_friction, droplet_speed, droplet_wiper_angle,
//          droplet_wiper_range, droplet_wiper_swept, droplet_texel_* (encoding of the normal map surfaces sample),
//          droplet_shadow (the drops' shadows and pseudo-caustics behind the pane),
//          droplet_round (the drops as round caps, for the glass).
// units:   micrograms, metres, seconds, m/s; angles in radians.
// range:   mass is an integer in [0, DROPLET_MAX_MASS]; speed >= 0; traversal in [0, 1);
//          wetness in [0, 1]. droplet_speed is finite and >= 0 for any finite input and any
//          k >= 0 (k < 0 reads as 0). droplet_random is uniform in [0, 1).

#include "math.glsl"
#include "particles.glsl"

// 16 bytes each under std430.
struct DropletCell {
    float mass;       // micrograms of water, an integer
    float speed;      // m/s down the pane, >= 0 (0: still)
    float traversal;  // fraction of the cell the water has moved through, [0, 1)
    float wetness;    // 1 where water has just passed, falling to 0 as the glass dries
};

struct DropletFlow {
    float moving;     // micrograms leaving the cell this step (an integer, 0 when none)
    float speed;      // speed of what leaves, or of what stays when nothing does
    float traversal;  // traversal of what leaves (into its new cell), or of what stays
    float target;     // column offset of the cell below it flows into (-1, 0, 1); 2: stays
};

// What came and went, counted in micrograms since the buffer was created (modulo 2^32).
struct DropletLedger {
    uint added;       // rain that landed
    uint drained;     // left at the bottom edge (or spilled from an over-full cell)
    uint wiped;       // cleared by the wipers
    uint steps;       // steps run
};

const float DROPLET_MAX_MASS = 2097152.0; // 2^21 micrograms (2 g a cell): four and a drop stay below 2^24
const float DROPLET_STAYS = 2.0;
const float DROPLET_GRAVITY = 9.81;
const uint DROPLET_SALT_DIRECTION = 0x0d1e7u;
const uint DROPLET_SALT_RAIN = 0x5a1a7u;
const uint DROPLET_SALT_SIZE = 0x512e5u;
const uint DROPLET_SALT_FRICTION = 0xf51c7u;

float droplet_random(uint cell, uint step, uint salt) {
    return random01(hash_u32(cell ^ hash_u32(step ^ hash_u32(salt))));
}

// The pane's own friction noise: a multiplier in [1 - roughness, 1 + roughness], smooth over
// about `scale` cells (value noise of the cell's position; the same on every run).
float droplet_friction(ivec2 cell, float scale, float roughness) {
    vec2 p = vec2(cell) / max(scale, 1.0);
    ivec2 i = ivec2(floor(p));
    vec2 f = p - vec2(i);
    f = f * f * (3.0 - 2.0 * f);
    float v[4];
    for (int k = 0; k < 4; ++k) {
        ivec2 c = i + ivec2(k & 1, k >> 1);
        v[k] = droplet_random(uint(c.x) * 7919u + uint(c.y) * 104729u, 0u, DROPLET_SALT_FRICTION);
    }
    float n = mix(mix(v[0], v[1], f.x), mix(v[2], v[3], f.x), f.y);
    return 1.0 + clamp(roughness, 0.0, 1.0) * (2.0 * n - 1.0);
}

// The speed after dt of dv/dt = drive - k v, exactly; never below 0 (friction stops a drop,
// it does not push it back up the glass).
float droplet_speed(float v, float drive, float k, float dt) {
    float x = max(k, 0.0) * max(dt, 0.0);
    float next = v * exp(-x) + drive * max(dt, 0.0) * particle_one_minus_exp_over(x);
    return isnan(next) ? 0.0 : clamp(next, 0.0, 1.0e4);
}

// A wiper's angle at `time`: from `rest` to `rest + sweep` and back once a `period`, at a
// constant angular speed (a triangle wave); at rest while the period is 0.
float droplet_wiper_angle(float time, float period, float rest, float sweep) {
    if (!(period > 0.0)) {
        return rest;
    }
    float phase = fract(time / period);
    return rest + sweep * (1.0 - abs(2.0 * phase - 1.0));
}

// The angles a wiper's blade passes through between times t0 and t1 (t0 <= t1), as
// (lowest, highest): the angles at both ends, and a turning point between them.
vec2 droplet_wiper_range(float t0, float t1, float period, float rest, float sweep) {
    float a0 = droplet_wiper_angle(t0, period, rest, sweep);
    float a1 = droplet_wiper_angle(t1, period, rest, sweep);
    vec2 range = vec2(min(a0, a1), max(a0, a1));
    if (period > 0.0) {
        // Half-periods: a whole number of them between t0 and t1 passes a turn.
        float h0 = floor(2.0 * t0 / period);
        float h1 = floor(2.0 * t1 / period);
        if (h1 > h0) {
            range = h1 > h0 + 1.0 ? vec2(rest, rest + sweep)
                  : mod(h1, 2.0) == 1.0 ? vec2(range.x, rest + sweep) : vec2(rest, range.y);
        }
    }
    return range;
}

// Whether the blade of a wiper swept over the point `p` (pane metres, x right, y down) while
// its angle covered `range` about `pivot`: `p` is between `reach.x` and `reach.y` from the
// pivot, at an angle (from +x, towards -y: up the pane) within `half_width` of the range.
bool droplet_wiper_swept(vec2 p, vec2 pivot, vec2 reach, vec2 range, float half_width) {
    vec2 d = p - pivot;
    float r = length(d);
    if (r < reach.x || r > reach.y) {
        return false;
    }
    float a = atan(-d.y, d.x);
    return a >= range.x - half_width && a <= range.y + half_width;
}

// The normal map surfaces sample (rgba8, cleared to the built-in `flat_normal` meaning a dry
// pane): rg = the water surface's slope normal xy * 0.5 + 0.5, b = 1 - thickness,
// a = 1 - wetness.
vec4 droplet_texel_encode(vec2 normal_xy, float thickness, float wetness) {
    return vec4(saturate(normal_xy * 0.5 + 0.5), 1.0 - saturate(thickness), 1.0 - saturate(wetness));
}

vec3 droplet_texel_normal(vec4 t) {
    vec2 xy = t.rg * 2.0 - 1.0;
    return vec3(xy, sqrt(max(1.0 - dot(xy, xy), 0.0)));
}

float droplet_texel_thickness(vec4 t) { return 1.0 - saturate(t.b); }
float droplet_texel_wetness(vec4 t) { return 1.0 - saturate(t.a); }

// The droplets' shadow on a surface behind the pane (section 3.8: "the water droplet mass is
// also used to render dynamic shadows ... and a pseudo-caustic highlight in the middle of the
// shadow" of a heavy drop): the point `p` is projected back along the light's direction
// `light_dir` (from the light towards the surfaces) onto the pane (`origin` its top-left
// corner, `right` and `down` its edges, metres), and the map is read there. Returns the factor
// to multiply the light reaching `p` by: 1 - strength * thickness, plus `caustic` at the middle
// of drops thicker than `threshold`; exactly 1 off the pane, in front of it, or for a light
// parallel to it.
float droplet_shadow(sampler2D map, vec3 p, vec3 light_dir, vec3 origin, vec3 right, vec3 down,
                     float strength, float threshold, float caustic) {
    vec3 n = cross(down, right);
    float along = dot(light_dir, n);
    if (abs(along) < 1e-6 || dot(right, right) < 1e-12 || dot(down, down) < 1e-12) {
        return 1.0;
    }
    float s = dot(p - origin, n) / along;
    if (!(s > 0.0)) {
        return 1.0;
    }
    vec3 q = p - light_dir * s - origin;
    vec2 uv = vec2(dot(q, right) / dot(right, right), dot(q, down) / dot(down, down));
    if (any(lessThan(uv, vec2(0.0))) || any(greaterThan(uv, vec2(1.0)))) {
        return 1.0;
    }
    vec4 t = texture(map, uv);
    float thick = droplet_texel_thickness(t);
    float middle = smoothstep(0.9, 1.0, droplet_texel_normal(t).z);
    float heavy = saturate((thick - threshold) / max(1.0 - threshold, 1e-3));
    return max(1.0 - saturate(strength) * thick + max(caustic, 0.0) * heavy * middle, 0.0);
}

// The water on the pane at `uv` drawn as round drops (the lattice holds one drop a cell): each
// cell of the 3x3 around the point holds a spherical cap centred in it whose radius grows with
// the cell's thickness (up to 0.9 cells: neighbours merge into one body) and whose height is
// that thickness; the point takes the highest cap over it. Returns the surface's normal xy (the
// cap's slope, scaled by `bumpiness`), its thickness and the cell's wetness, as
// droplet_texel_encode's fields decode; a dry pane gives (0, 0, 0, 0).
vec4 droplet_round(sampler2D map, vec2 uv, float bumpiness) {
    ivec2 size = textureSize(map, 0);
    vec2 at = uv * vec2(size) - 0.5;
    ivec2 base = ivec2(floor(at + 0.5));
    float best = 0.0;
    vec2 slope = vec2(0.0);
    for (int j = -1; j <= 1; ++j) {
        for (int i = -1; i <= 1; ++i) {
            ivec2 c = clamp(base + ivec2(i, j), ivec2(0), size - 1);
            float thick = droplet_texel_thickness(texelFetch(map, c, 0));
            if (thick <= 0.0) {
                continue;
            }
            float radius = 0.35 + 0.55 * sqrt(thick);
            vec2 d = (at - vec2(c)) / radius;
            float r2 = dot(d, d);
            if (r2 < 1.0) {
                float h = thick * sqrt(1.0 - r2);
                if (h > best) {
                    best = h;
                    // d(h)/d(at) of the cap, per cell.
                    slope = -thick * d / (radius * max(sqrt(1.0 - r2), 0.05));
                }
            }
        }
    }
    ivec2 here = clamp(base, ivec2(0), size - 1);
    float wet = droplet_texel_wetness(texelFetch(map, here, 0));
    vec2 n = -slope * bumpiness;
    n /= sqrt(1.0 + dot(n, n));
    return vec4(n, best, wet);
}
