// light_cone: the foggy light cones under the street lamps (ToyShop chapter, section 3.8.1):
// an open cone from a lamp's head to the ground whose surface carries noisy, cloud-like lit fog
// (faded at the silhouette by the view's angle in tangent space and down the cone by the square
// of v), and the rain quad inserted in its middle (turned about the world's up axis towards the
// eye, its streaks scrolling down, faded as the cone's light is).
//
// inputs:  the cone's shape: radius at the head, length along the axis and half-angle (struct
//          LightCone); the meshes' points and uv (u once round the axis or across the quad, v
//          from 0 at the head to 1 at the bottom: assets/src/light_cone.rs); the object's model
//          matrix and the eye (rain quad); a unit normal and view direction (silhouette); the
//          frame's time in seconds and the period it wraps to (phase); a height and the
//          ground's (ground fade).
// outputs: struct LightCone, light_cone, light_cone_radius, light_cone_surface,
//          light_cone_phase, light_cone_attenuation, light_cone_silhouette, light_cone_across,
//          LIGHT_CONE_GROUND_FADE, light_cone_ground_fade, light_cone_fog_noise,
//          struct LightConeRainFrame, light_cone_rain_frame, struct LightConeQuadCorner,
//          light_cone_rain_corner, light_cone_rain_plane, LIGHT_CONE_RAIN_TILE,
//          light_cone_rain_scroll, light_cone_rain_streaks, light_cone_additive.
// units:   metres, seconds, m/s; angles in radians (the materials' `angle` parameters); object
//          space is the lamp's head, the axis down −y; radiance linear HDR.
// range:   the half-angle is clamped to [0, 85°] and the length to at least 1 mm, so the cone
//          never folds or vanishes; negative radii count as 0. Every fade and density is >= 0,
//          finite, and 0 exactly at the silhouette, at the cone's open top ring, at its
//          bottom ring and at the quad's sides, so nothing has a hard edge. The phase is in
//          [0, 1) for any finite time and a period of at least 1 ms; every pattern that moves
//          repeats exactly with it, so times t and t + period render the same frame. The rain
//          quad's turn falls back to the object's own facing when the eye is straight above or
//          below its middle. light_cone_rain_streaks takes the pixel's footprint in the
//          plane (`fwidth` of the point, which the fragment stage computes), so the module
//          compiles in every stage.

#include "math.glsl"
#include "rain.glsl"

struct LightCone {
    float top_radius;       // at the lamp's head, metres
    float axis_length;      // along the axis, metres
    float tan_half_angle;
    float cos_half_angle;
    float sin_half_angle;
};

LightCone light_cone(float top_radius, float axis_length, float half_angle) {
    float a = clamp(dp_sanitize(half_angle), 0.0, radians(85.0));
    LightCone c;
    c.top_radius = max(dp_sanitize(top_radius), 0.0);
    c.axis_length = max(dp_sanitize(axis_length), 1e-3);
    c.tan_half_angle = tan(a);
    c.cos_half_angle = cos(a);
    c.sin_half_angle = sin(a);
    return c;
}

// Radius at the fraction `v` of the length down the axis.
float light_cone_radius(LightCone c, float v) {
    return c.top_radius + c.axis_length * max(v, 0.0) * c.tan_half_angle;
}

// The cone in object space at the azimuth of the mesh's `point` round the axis and the fraction
// `v` down it, and its outward normal (out and up by the half-angle): the vertex hook that gives
// the generated mesh the scene's shape. The azimuth comes from the point, not from u, so the
// seam's two columns land on the same points; a point on the axis is taken to lie towards +x.
void light_cone_surface(LightCone c, vec3 point, float v, out vec3 position, out vec3 normal) {
    vec3 radial = dp_safe_normalize(vec3(point.x, 0.0, point.z), vec3(1.0, 0.0, 0.0));
    float r = light_cone_radius(c, v);
    position = vec3(radial.x * r, -c.axis_length * v, radial.z * r);
    normal = vec3(radial.x * c.cos_half_angle, c.sin_half_angle, radial.z * c.cos_half_angle);
}

// Time wrapped to the fraction of `period` seconds gone, in [0, 1). What moves (the fog's two
// noise layers, the rain) moves by whole tiles per period, so it is periodic in this phase, and
// the patterns' coordinates stay within a tile or two however long a scene runs: only the
// frame's time itself rounds, not what is computed from it.
float light_cone_phase(float seconds, float period) {
    return fract(dp_sanitize(seconds) / max(dp_sanitize(period), 1e-3));
}

// The chapter's distance attenuation "by a square of the v texture coordinate", with v from the
// head: (1 − v)², 0 at the bottom ring, faded in over the first 3 % so the open top ring leaves
// no edge below the lamp's glass.
float light_cone_attenuation(float v) {
    float t = saturate(v);
    return (1.0 - t) * (1.0 - t) * smoothstep(0.0, 0.03, t);
}

// The chapter's tangent-space falloff at the silhouette: the view vector in the surface's
// tangent frame has z = n·v, the cosine of its angle to the normal, 0 where the view grazes the
// cone. The fog fades as |n·v|^falloff: continuously to 0 at the silhouette for any falloff
// above 0, seen from either side (the far side of the cone shines through the near one).
float light_cone_silhouette(vec3 normal, vec3 view_dir, float falloff) {
    float facing = saturate(abs(dot(normal, view_dir)));
    return pow(facing, max(dp_sanitize(falloff), 0.05));
}

// The same fade across the rain quad, at the signed fraction `across` of the cone's radius off
// its axis: a cone seen side-on has |n·v| = √(1 − across²) (times the cosine of its half-angle)
// there, so the rain fades towards the frustum's edges as the fog does, to 0 at the sides.
float light_cone_across(float across, float falloff) {
    return pow(saturate(1.0 - across * across), 0.5 * max(dp_sanitize(falloff), 0.05));
}

// Metres over which the fog and the rain fade out above the ground: where a tilted cone meets
// it, the ring is above the ground on one side and below it on the other.
const float LIGHT_CONE_GROUND_FADE = 0.3;

float light_cone_ground_fade(float height, float ground) {
    return smoothstep(0.0, LIGHT_CONE_GROUND_FADE, dp_sanitize(height - ground));
}

// One hashed value per lattice point of a grid of `cells` that wraps: points i and i + cells
// are the same. Cells are small whole numbers, exact in float.
float light_cone_lattice(vec2 cell, vec2 cells, uint salt) {
    uvec2 c = uvec2(mod(cell, cells));
    return random01(hash_u32(c.x ^ hash_u32(c.y ^ hash_u32(salt))));
}

// Value noise in [0, 1] over a wrapping grid of `cells`, smooth (quintic fade between points).
float light_cone_value_noise(vec2 p, vec2 cells, uint salt) {
    vec2 i = floor(p);
    vec2 f = p - i;
    vec2 w = f * f * f * (f * (f * 6.0 - 15.0) + 10.0);
    float a = light_cone_lattice(i, cells, salt);
    float b = light_cone_lattice(i + vec2(1.0, 0.0), cells, salt);
    float c = light_cone_lattice(i + vec2(0.0, 1.0), cells, salt);
    float d = light_cone_lattice(i + vec2(1.0, 1.0), cells, salt);
    return mix(mix(a, b, w.x), mix(c, d, w.x), w.y);
}

// The chapter's two fetches from a noise map scrolled in different directions: one layer of
// 6 × 4 cells over the cone drifting round it and down, one of 11 × 7 the other way round and
// up, each by one whole tile per period (so it repeats with the phase, and the seam at u = 0
// never shows). Their product, times 4, is 1 on average; `amount` mixes it in from uniform fog.
float light_cone_fog_noise(vec2 uv, float phase, float amount) {
    const vec2 coarse = vec2(6.0, 4.0);
    const vec2 fine = vec2(11.0, 7.0);
    float a = light_cone_value_noise((uv + vec2(phase, -phase)) * coarse, coarse, 41u);
    float b = light_cone_value_noise((uv + vec2(-phase, phase)) * fine, fine, 42u);
    return mix(1.0, 4.0 * a * b, saturate(amount));
}

// Where the rain quad stands: a vertical plane through the middle of the cone's axis, turned
// about the world's up axis to face the eye.
struct LightConeRainFrame {
    vec3 middle;    // the middle of the cone's axis, world space
    vec3 facing;    // horizontal unit normal of the plane, towards the eye
    vec3 right;     // horizontal unit vector along the plane, up × facing
};

LightConeRainFrame light_cone_rain_frame(LightCone c, mat4 model, vec3 eye) {
    LightConeRainFrame f;
    f.middle = (model * vec4(0.0, -0.5 * c.axis_length, 0.0, 1.0)).xyz;
    vec3 own = mat3(model) * vec3(0.0, 0.0, 1.0);
    vec3 fallback = dp_safe_normalize(vec3(own.x, 0.0, own.z), vec3(0.0, 0.0, 1.0));
    vec3 to_eye = eye - f.middle;
    f.facing = dp_safe_normalize(vec3(to_eye.x, 0.0, to_eye.z), fallback);
    f.right = vec3(f.facing.z, 0.0, -f.facing.x);
    return f;
}

// A corner of the rain quad, placed by its vertex hook.
struct LightConeQuadCorner {
    vec3 world;     // world position
    vec3 normal;    // world normal: horizontal, towards the eye
    float across;   // signed metres off the cone's axis, along the quad (affine over it)
};

// The rain quad's corner at `uv` (u 0 to 1 across, v down the axis) in the plane of
// light_cone_rain_frame, spanning the cone's width at each height along the axis, however the
// lamp is tilted (the axis's sideways run is kept, its run towards the eye dropped).
LightConeQuadCorner light_cone_rain_corner(LightCone c, vec2 uv, mat4 model, vec3 eye) {
    LightConeRainFrame f = light_cone_rain_frame(c, model, eye);
    vec3 on_axis = (model * vec4(0.0, -c.axis_length * uv.y, 0.0, 1.0)).xyz;
    LightConeQuadCorner q;
    q.across = (2.0 * uv.x - 1.0) * light_cone_radius(c, uv.y);
    q.world = f.middle + vec3(0.0, on_axis.y - f.middle.y, 0.0) + f.right * (dot(on_axis - f.middle, f.right) + q.across);
    q.normal = f.facing;
    return q;
}

// Where a point of the quad is in the plane of its rain: (metres along `right` from the middle
// of the axis, metres up). The streaks are laid out in these coordinates, vertical in the world
// whatever the lamp's tilt, so the rain falls straight down.
vec2 light_cone_rain_plane(LightConeRainFrame f, vec3 world_pos) {
    return vec2(dot(world_pos - f.middle, f.right), world_pos.y);
}

// Height of the rain's pattern, metres: it repeats every this many metres down the quad.
const float LIGHT_CONE_RAIN_TILE = 2.0;

// How far the rain has fallen at `phase`, metres in [0, LIGHT_CONE_RAIN_TILE): the whole number
// of tiles per period nearest to speed × period (at least one), so the fall repeats with the
// phase; its speed is within half a tile per period of `speed`.
float light_cone_rain_scroll(float phase, float period, float speed) {
    float tiles = max(1.0, floor(max(dp_sanitize(speed), 0.0) * max(dp_sanitize(period), 1e-3) / LIGHT_CONE_RAIN_TILE + 0.5));
    return fract(phase * tiles) * LIGHT_CONE_RAIN_TILE;
}

// The rain on the quad: two layers of rain_streak_layer's streaks (one to three a tile), the
// second's columns 0.62 times as far apart, scrolled down by `scroll` (light_cone_rain_scroll). Spacing, length and width are clamped to
// at least 1 mm and the length to 90 % of the shortest gap between streaks. `pixel` is the
// pixel's footprint at p (`fwidth(p)` in the fragment stage).
float light_cone_rain_streaks(vec2 p, vec2 pixel, float scroll, float spacing, float len, float half_width) {
    float s = max(dp_sanitize(spacing), 1e-3);
    float l = clamp(dp_sanitize(len), 1e-3, 0.3 * LIGHT_CONE_RAIN_TILE);
    float w = max(dp_sanitize(half_width), 1e-3);
    return rain_streak_layer(p, pixel, scroll, LIGHT_CONE_RAIN_TILE, s, l, w, 1.0, 51u)
        + rain_streak_layer(p, pixel, scroll, LIGHT_CONE_RAIN_TILE, 0.62 * s, l, w, 1.0, 52u);
}

// Light added by the transparent pass (blend = "additive": colour times alpha, and alpha added
// to the glow amount) for `coverage` of a light of `color` at `intensity`: alpha is their
// product up to 1, the colour carries the rest, so the pass adds exactly
// color · intensity · coverage, and an intensity of 0 adds nothing, not even glow.
vec4 light_cone_additive(vec3 color, float intensity, float coverage) {
    float amount = max(dp_sanitize(intensity), 0.0) * max(dp_sanitize(coverage), 0.0);
    return vec4(max(color, vec3(0.0)) * max(amount, 1.0), min(amount, 1.0));
}
