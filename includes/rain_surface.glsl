// rain_surface: what heavy rain does to the objects it strikes (ToyShop chapter, section 3.8.4,
// Figure 36), with the fins and shells of real-time fur (Isidoro and Mitchell 2002). The misty
// halo along an object's edges is drawn on fins, quads standing out of its creases, shown only
// where the crease is on the silhouette, with rain streaks scrolling through them like the
// composite rain's; the splatters on its upward-facing surfaces are drawn on shells, copies of
// those surfaces stacked just above them, where each cell of the surface plays splash after
// splash and each shell draws the splash's ring a little wider than the one below, so the stack
// builds the crown of the splash.
//
// inputs:  the channels of the fin and shell meshes (assets/src/rain_halo.rs): a fin vertex's
//          direction (its normal), the edge's direction (its tangent, derived from vt.x) and
//          vt.y = side + crease / pi; a shell fragment's vt = (place in the stack, 0 lowest to
//          1 highest; metres above the surface). World positions, unit vectors towards the eye.
//          The scene's clock (frame.time.y the fixed step, frame.time.z the frame index) and
//          the period the patterns repeat with. The artist's shapes: streak spacing, length,
//          width and fall speed (halo); cell size, splash radius, crown height and flare, ring
//          width, life, density, jitter and phase spread (splatter). For the light:
//          frame.ambient, frame.lightning and the lights rain.glsl's rain_lights reads.
// outputs: struct RainSurfaceClock, rain_surface_clock, rain_surface_repeats,
//          rain_surface_cycle, rain_surface_light, rain_surface_additive; struct RainFin,
//          rain_fin, rain_fin_silhouette, rain_fin_tip_fade, rain_fin_plane, RAIN_HALO_TILE,
//          rain_halo_scroll, rain_halo_streaks; struct RainSplash, rain_splash,
//          rain_splash_radius, RAIN_SPLASH_CROWN_SOFT, rain_splash_crown, rain_splash_fade,
//          rain_splash_ring.
// units:   metres, seconds, m/s; radiance linear HDR in the lightmaps' units; coverages and
//          fades unitless.
// range:   time is wrapped: the period is rounded to whole frames of the fixed step (1 to
//          65536), the streaks fall a whole number of RAIN_HALO_TILE per period (1 to 4096)
//          and a splash cell plays a whole number of lives per period (1 to 4096), all counted
//          in integers from the frame index, so frame n and frame n + (period in frames) are the
//          same, and nothing drifts (up to frame 2^24, where frame.time.z stops being exact).
//          rain_fin accepts any vertex: a zero direction counts as up, a tangent along the
//          direction is replaced by a perpendicular, vt.y outside [0, 2) is clamped, and a
//          crease of 0 (a mesh that is no fin mesh) makes both faces the vertex's own normal,
//          so the halo shows only where that surface is seen edge-on. Silhouette and fades are
//          in [0, 1]: the silhouette is 1 where one face is towards the eye and the other away,
//          and falls to 0 as the nearer face turns towards (or away from) the eye by `width`
//          in n.v. The streak and ring patterns are in [0, 1] and take the pixel's footprint
//          (`fwidth` of their coordinate, which the fragment stage computes, so the module
//          compiles in every stage): a pattern finer than a pixel is widened to it and dimmed by
//          the same ratio, and where a pixel spans more than a streak's column the streaks fade
//          to their mean. A splash's rings stay inside its cell (their radius is clamped to
//          half the cell), so one cell's lookup is the whole pattern. Light is >= 0 and finite;
//          rain_surface_additive's alpha is in [0, 1].

#include "math.glsl"
#include "rain.glsl"

// ---- The clock ------------------------------------------------------------------------------

// Where the frame is in the patterns' period: `frame` in [0, frames).
struct RainSurfaceClock {
    uint frame;
    uint frames;
    float seconds;      // the period actually used: frames times the fixed step
};

// The period in whole frames of the scene's fixed step, and this frame's place in it, from the
// frame index (an integer) rather than frame.time.x (seconds as a float, whose step grows with
// time).
RainSurfaceClock rain_surface_clock(float period) {
    float dt = max(dp_sanitize(frame.time.y), 1e-6);
    float frames = clamp(round(max(dp_sanitize(period), 0.0) / dt), 1.0, 65536.0);
    uint n = uint(frames);
    uint index = uint(clamp(dp_sanitize(frame.time.z), 0.0, 16777215.0));
    return RainSurfaceClock(index % n, n, frames * dt);
}

// How many times something that lasts about `seconds` fits in the period: a whole number from 1
// to 4096, so it repeats with the period.
uint rain_surface_repeats(RainSurfaceClock c, float seconds) {
    float times = round(c.seconds / max(dp_sanitize(seconds), 1e-3));
    return uint(clamp(times, 1.0, 4096.0));
}

// `times` repeats per period, offset by `offset` in [0, 1) of one: which repeat this frame is
// in (0 to times - 1, wrapping) and how far into it (x in [0, 1)). Integers up to the fraction.
vec2 rain_surface_cycle(RainSurfaceClock c, uint times, float offset) {
    uint count = c.frame * times;
    float part = float(count % c.frames) / float(c.frames) + saturate(offset);
    uint index = (count / c.frames + uint(floor(part))) % max(times, 1u);
    return vec2(float(index), fract(part));
}

// ---- Light ----------------------------------------------------------------------------------

// What a mist of water drops at `world_pos` sends to the eye, as the raindrops' shading
// (rain.glsl) does: the sky and the street around it, the scene's ambient, the dynamic lamps
// scattered forwards (so a halo between the eye and a lamp glows), a lightning flash in its cold
// white, biased towards white by `milk`.
vec3 rain_surface_light(vec3 world_pos, vec3 sky, float light_gain, float forward_scatter, float lightning_gain,
                        float milk) {
    vec3 light = max(sky, vec3(0.0)) + max(frame.ambient.rgb, vec3(0.0))
        + max(dp_sanitize(light_gain), 0.0) * rain_lights(world_pos, frame.camera_pos.xyz, forward_scatter)
        + max(dp_sanitize(lightning_gain), 0.0) * LIGHTNING_COLOR * lightning_brightness();
    return rain_milk(light, milk);
}

// Light added by the transparent pass (blend = "additive": colour times alpha, alpha added to
// the glow amount) for `amount` of `light`: alpha is the amount up to 1 and the colour carries
// the rest, so the pass adds exactly light · amount, and an amount of 0 adds nothing, not even
// glow.
vec4 rain_surface_additive(vec3 light, float amount) {
    float a = max(dp_sanitize(amount), 0.0);
    return vec4(max(dp_sanitize(light), vec3(0.0)) * max(a, 1.0), min(a, 1.0));
}

// ---- Halo fins ------------------------------------------------------------------------------

// One fin vertex, unpacked.
struct RainFin {
    vec3 out_dir;   // unit: the way the fin grows, the bisector of its two faces' normals
    vec3 edge;      // unit, along the edge, perpendicular to out_dir
    vec3 face_a;    // the two faces' unit normals
    vec3 face_b;
    float side;     // 0 at the base (on the edge), 1 at the tip
};

// The fin of the mesh channels `direction` (the normal), `tangent` (the edge's direction) and
// `vt`, in the space they are given in: the two face normals are out_dir turned by half the
// crease either way about the edge.
RainFin rain_fin(vec3 direction, vec3 tangent, vec2 vt) {
    RainFin f;
    f.out_dir = dp_safe_normalize(direction, vec3(0.0, 1.0, 0.0));
    vec3 helper = abs(f.out_dir.y) < 0.9 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 perpendicular = dp_safe_normalize(cross(f.out_dir, helper), vec3(1.0, 0.0, 0.0));
    f.edge = dp_safe_normalize(tangent - dot(tangent, f.out_dir) * f.out_dir, perpendicular);
    float packed = clamp(dp_sanitize(vt.y), 0.0, 1.999);
    f.side = floor(packed);
    float half_crease = 0.5 * PI * fract(packed);
    vec3 across = cross(f.edge, f.out_dir);
    f.face_a = cos(half_crease) * f.out_dir + sin(half_crease) * across;
    f.face_b = cos(half_crease) * f.out_dir - sin(half_crease) * across;
    return f;
}

// Whether the edge with unit face normals `face_a`, `face_b` is on the silhouette seen along
// unit `to_eye`: 1 where one face is towards the eye and the other away from it; where both
// face the same way, 1 - smoothstep(0, width, n·v of the face nearer to edge-on), so a crease
// seen from in front (or from behind) draws nothing, and the halo fades in as its edge comes to
// the outline. The chapter draws its fins "along the edges of objects": the halo's outline.
float rain_fin_silhouette(vec3 face_a, vec3 face_b, vec3 to_eye, float width) {
    float a = dot(face_a, to_eye);
    float b = dot(face_b, to_eye);
    float nearest = a * b > 0.0 ? min(abs(a), abs(b)) : 0.0;
    return 1.0 - smoothstep(0.0, max(dp_sanitize(width), 1e-3), dp_sanitize(nearest));
}

// The mist thins out towards the fin's tip: (1 - side)^falloff.
float rain_fin_tip_fade(float side, float falloff) {
    return pow(1.0 - saturate(side), max(dp_sanitize(falloff), 0.05));
}

// Coordinates on the fin's plane, metres, for its streaks: x across the rain's fall, y along it
// (growing downwards). The fall is gravity's direction in the fin's plane; on a level fin,
// where gravity crosses the plane, the streaks run from the tip to the edge.
vec2 rain_fin_plane(vec3 world_pos, vec3 edge, vec3 out_dir) {
    vec3 plane_normal = dp_safe_normalize(cross(edge, out_dir), vec3(0.0, 1.0, 0.0));
    vec3 down = vec3(0.0, -1.0, 0.0);
    vec3 fall = dp_safe_normalize(down - dot(down, plane_normal) * plane_normal, -out_dir);
    vec3 across = cross(plane_normal, fall);
    return vec2(dot(world_pos, across), dot(world_pos, fall));
}

// Length of the streak pattern along the fall, metres: it repeats every this many metres.
const float RAIN_HALO_TILE = 1.0;

// How far the streaks have fallen, metres in [0, RAIN_HALO_TILE): a whole number of tiles per
// period, the nearest to speed × period (at least one), so the fall repeats with the clock.
float rain_halo_scroll(RainSurfaceClock c, float speed) {
    uint tiles = uint(clamp(round(max(dp_sanitize(speed), 0.0) * c.seconds / RAIN_HALO_TILE), 1.0, 4096.0));
    return rain_surface_cycle(c, tiles, 0.0).y * RAIN_HALO_TILE;
}

// The halo's streaks: two layers of rain_streak_layer's streaks (two to four a tile), the
// second's columns 0.62 times as far apart, scrolled down by `scroll` (rain_halo_scroll), at
// most 1. Spacing, length and width are clamped to at least
// 1 mm and the length to 90 % of the shortest gap between streaks. `pixel` is the pixel's
// footprint at p (`fwidth(p)` in the fragment stage).
float rain_halo_streaks(vec2 p, vec2 pixel, float scroll, float spacing, float len, float half_width) {
    float s = max(dp_sanitize(spacing), 1e-3);
    float l = clamp(dp_sanitize(len), 1e-3, 0.9 * RAIN_HALO_TILE / 4.0);
    float w = max(dp_sanitize(half_width), 1e-3);
    // p.y runs along the fall, so the pattern falls as it shifts back along it.
    return saturate(rain_streak_layer(p, pixel, -scroll, RAIN_HALO_TILE, s, l, w, 2.0, 61u)
        + rain_streak_layer(p, pixel, -scroll, RAIN_HALO_TILE, 0.62 * s, l, w, 2.0, 62u));
}

// ---- Splatter shells ------------------------------------------------------------------------

// The splash a cell of the surface is playing.
struct RainSplash {
    vec2 centre;    // where the drop struck, world xz
    float age;      // 0 at the strike, 1 at the end of its life
    float live;     // 1 if a drop strikes the cell in this life, 0 if the cell rests
};

// The splash playing at world `xz` in its cell of `cell` metres (a grid over the world's xz,
// its lines at whole multiples of `cell`). Each cell plays `lives` lives per period
// (rain_surface_repeats), starting `spread` times a hashed fraction of a life late; each life a
// drop strikes with probability `density`, at the cell's centre moved by `jitter` times a
// hashed offset, as far as keeps a ring of radius `reach` inside the cell. Every choice is a
// counter-based hash of (cell, life): no state, the same on every run.
RainSplash rain_splash(vec2 xz, float cell, RainSurfaceClock c, uint lives, float reach, float jitter, float spread,
                       float density) {
    float size = max(dp_sanitize(cell), 1e-3);
    vec2 p = vec2(dp_sanitize(xz.x), dp_sanitize(xz.y));
    vec2 index = floor(p / size);
    uint id = hash_u32(uint(int(index.x)) ^ hash_u32(uint(int(index.y)) ^ hash_u32(71u)));
    vec2 life = rain_surface_cycle(c, lives, saturate(spread) * random01(id));
    uint strike = hash_u32(id ^ hash_u32(uint(life.x) ^ 0x7f4au));
    float margin = max(0.5 * size - max(dp_sanitize(reach), 0.0), 0.0) * saturate(jitter);
    vec2 offset = vec2(random01(hash_u32(strike ^ 1u)), random01(hash_u32(strike ^ 2u))) * 2.0 - 1.0;
    RainSplash s;
    s.centre = (index + 0.5) * size + offset * margin;
    s.age = life.y;
    s.live = random01(hash_u32(strike ^ 3u)) < saturate(density) ? 1.0 : 0.0;
    return s;
}

// The ring's radius on a shell `height` metres above the surface at `age`: the footprint
// spreads as radius · √age (fast at the strike, slowing as it spreads), and the crown's wall
// leans outwards by `flare` metres per metre up, so each shell's ring is wider than the one
// below. At most half the cell.
float rain_splash_radius(float age, float radius, float flare, float height, float cell) {
    float r = max(dp_sanitize(radius), 0.0) * sqrt(saturate(age)) + max(dp_sanitize(flare), 0.0) * max(height, 0.0);
    return min(r, 0.5 * max(dp_sanitize(cell), 1e-3));
}

// Softness of the crown's top edge, metres.
const float RAIN_SPLASH_CROWN_SOFT = 0.003;

// Whether the crown reaches the shell `height` metres up at `age`: it rises to `crown_height`
// half-way through the life and falls back, 4 age (1 - age) of it. The lowest shell
// (`shell` = 0) is the footprint on the surface and always draws.
float rain_splash_crown(float age, float height, float shell, float crown_height) {
    float a = saturate(age);
    float top = max(dp_sanitize(crown_height), 0.0) * 4.0 * a * (1.0 - a);
    float wall = 1.0 - smoothstep(top, top + RAIN_SPLASH_CROWN_SOFT, max(dp_sanitize(height), 0.0));
    return dp_sanitize(shell) <= 1e-3 ? 1.0 : wall;
}

// A splash's brightness over its life: in over its first 4 %, then thinning as (1 - age)^2 as
// its water spreads.
float rain_splash_fade(float age) {
    float a = saturate(age);
    return smoothstep(0.0, 0.04, a) * (1.0 - a) * (1.0 - a);
}

// The ring `radius` metres round the splash at `distance` from its centre, `half_width` each
// side of its line: a tent, widened to 0.75 of a pixel and dimmed by the same ratio. `pixel` is
// the pixel's footprint in distance (`fwidth(distance)` in the fragment stage).
float rain_splash_ring(float distance, float pixel, float radius, float half_width) {
    float footprint = max(abs(pixel), 1e-6);
    float h = max(dp_sanitize(half_width), 1e-4);
    float w = max(h, 0.75 * footprint);
    return saturate(1.0 - abs(distance - radius) / w) * (h / w);
}
