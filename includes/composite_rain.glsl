// composite_rain: the composite rain of the ToyShop chapter (section 3.6.1): layers of falling
// rain drawn over the whole frame in one full-screen pass, each a scrolling copy of one
// rainfall texture at its own scale and speed (the motion parallax of rain at several depths),
// shaded as water: Fresnel reflection of the sky, the lamps and the lightning, refraction of
// the scene behind, more transparent in a flash, biased towards white.
//
// inputs:  the rainfall texture's texel (materials/rain/rainfall.png, assets/src/rainfall.rs:
//          two patterns, coverage in r and b, slope premultiplied by coverage in g and a as
//          128 + 254 c·n over 255); a screen position in screen heights (x times the aspect
//          ratio, origin top left, y down); the rain's world direction; a layer's scale (tiles
//          per screen height), speed (screen heights per second) and distance (metres); the
//          period of the pattern (seconds); frame.time (dt, frame index), frame.view,
//          frame.proj, frame.viewport, frame.inv_view_proj, frame.camera_pos; for the lights,
//          frame.point_lights and frame.sun_* as rain.glsl's rain_lights reads them.
// outputs: COMPOSITE_RAIN_MAX_LAYERS, struct CompositeRainClock, composite_rain_clock,
//          composite_rain_phase, composite_rain_direction, composite_rain_uv, struct
//          CompositeRainDrop, composite_rain_drop, composite_rain_reflectance,
//          composite_rain_view_ray, composite_rain_scene_distance, composite_rain_visibility,
//          composite_rain_glow, composite_rain_spread, composite_rain_phase4,
//          composite_rain_lights.
// units:   screen heights and screen heights per second on screen; tiles of the rainfall
//          texture; metres for distances; seconds; reflectances and coverages 0..1; radiance
//          linear HDR in the lightmaps' units, as rain.glsl's.
// range:   time is wrapped: the pattern repeats after a whole number of frames, the period
//          rounded to frames (1 to 32768), and each layer's scroll is rounded to whole tiles
//          per period, so its phase is an exact integer ratio of (frame index mod frames per
//          period) and never drifts or stutters however long the scene runs (for the first
//          2^24 frames, 6.4 days at 30 frames per second, where frame.time.z stops being an
//          exact integer). Phases are in (-1, 1). composite_rain_direction returns a unit
//          vector for any input (straight down the screen for a direction seen end-on, zero or
//          non-finite); composite_rain_drop's normal is in [-1, 1] and its coverage in [0, 1];
//          reflectance, visibility and glow are in [0, 1]; composite_rain_glow is a 2-bit
//          value (0, 1/3, 2/3 or 1) whose mean over pixels is its input; the scene distance is
//          1e6 metres for the far plane (the sky) and never negative; composite_rain_lights is
//          >= 0 and finite, rain_lights at each layer's point to float rounding (checked on the
//          GPU by tests/composite_rain.rs).

#include "math.glsl"
#include "fresnel.glsl"
#include "screen.glsl"
#include "rain.glsl"

// Layers one pass draws at most: the parameters hold one vec4 component per layer.
const int COMPOSITE_RAIN_MAX_LAYERS = 4;

// The slope channels' encoding (assets/src/rainfall.rs): 128 + 254 c·n, as sampled (over 255).
const float COMPOSITE_RAIN_SLOPE_ZERO = 128.0 / 255.0;
const float COMPOSITE_RAIN_SLOPE_SCALE = 254.0 / 255.0;

// Where the frame is in the pattern's period: `frame` in [0, frames).
struct CompositeRainClock {
    uint frame;
    uint frames;
    float dt;
};

// The period in whole frames of the scene's fixed step, and this frame's place in it. Taken
// from the frame index (an integer) rather than frame.time.x (seconds as a float, whose step
// grows with time): nothing here loses precision as the scene runs on.
CompositeRainClock composite_rain_clock(float period_seconds) {
    float dt = max(dp_sanitize(frame.time.y), 1e-6);
    float frames = clamp(round(dp_sanitize(period_seconds) / dt), 1.0, 32768.0);
    uint n = uint(frames);
    uint index = uint(clamp(dp_sanitize(frame.time.z), 0.0, 16777215.0));
    return CompositeRainClock(index % n, n, dt);
}

// How far a layer scrolling `tiles_per_second` has moved, in tiles, modulo one tile: its
// speed rounded to whole tiles per period, so the phase is (k · frame mod frames) / frames,
// exact in integers, and the same at frame n and frame n + frames.
float composite_rain_phase(CompositeRainClock c, float tiles_per_second) {
    float speed = dp_sanitize(tiles_per_second);
    float tiles = round(abs(speed) * float(c.frames) * c.dt);
    uint k = uint(min(tiles, 16777215.0)) % c.frames;
    float phase = float((k * c.frame) % c.frames) / float(c.frames);
    return speed < 0.0 ? -phase : phase;
}

// The direction the rain falls on screen, in screen heights (y down): the artist's world
// direction moved into view space and projected at the centre of the view. One direction for
// every layer and every pixel, as the chapter insists: rain that fell along different lines
// would not read as one rainfall.
vec2 composite_rain_direction(vec3 world_direction) {
    vec3 v = mat3(frame.view) * dp_safe_normalize(world_direction, vec3(0.0, -1.0, 0.0));
    float aspect = frame.viewport.x * frame.viewport.w;
    // Clip x over clip y, in screen heights: x / w spans the aspect ratio where y / w spans 1.
    vec2 d = vec2(frame.proj[0][0] * v.x * aspect, frame.proj[1][1] * v.y);
    float len2 = dot(d, d);
    return (len2 > 1e-12 && !isinf(len2) && !isnan(len2)) ? d * inversesqrt(len2) : vec2(0.0, 1.0);
}

// The rainfall texture's coordinates for layer `layer` at screen position `s`: the screen
// turned so the tile's streaks (down its v) lie along `fall`, scaled to `scale` tiles per
// screen height, scrolled by `phase` tiles along the fall, and offset by a fixed amount per
// layer so layers of one scale do not draw the same drops. Continuous over the screen (no
// wrap here: the sampler repeats), so mip selection sees no seam.
vec2 composite_rain_uv(vec2 s, vec2 fall, float scale, float phase, int layer) {
    vec2 across = vec2(-fall.y, fall.x);
    vec2 offset = fract(vec2(0.618034, 0.381966) * float(layer + 1));
    return vec2(dot(s, across), dot(s, fall)) * scale - vec2(0.0, phase) + offset;
}

// What one texel of the rainfall texture holds for a layer: even layers read the first
// pattern (r, g), odd layers the second (b, a).
struct CompositeRainDrop {
    float coverage;
    // The drop's surface normal across the streak: -1 at its left edge, +1 at its right.
    float normal;
};

CompositeRainDrop composite_rain_drop(vec4 texel, int layer) {
    vec2 t = (layer % 2 == 0) ? texel.rg : texel.ba;
    float c = saturate(dp_sanitize(t.x));
    float premultiplied = (dp_sanitize(t.y) - COMPOSITE_RAIN_SLOPE_ZERO) / COMPOSITE_RAIN_SLOPE_SCALE;
    // The slope is stored times the coverage, so it filters with it; a texel with almost no
    // water has no meaningful normal and counts as flat.
    float n = c > 1.0 / 255.0 ? clamp(premultiplied / c, -1.0, 1.0) : 0.0;
    return CompositeRainDrop(c, n);
}

// How much a drop reflects where its normal across the streak is `normal`: the artist's
// Fresnel bias and scale over Schlick's water term (the view is the view axis, so the cosine
// is the normal's z, sqrt(1 - n^2)), then the Hollywood milk: milky water is more opaque,
// reflectance moved towards 1 by `milk`.
float composite_rain_reflectance(float normal, float bias, float scale, float milk) {
    float n = clamp(normal, -1.0, 1.0);
    float cos_theta = sqrt(max(1.0 - n * n, 0.0));
    float f = saturate(bias + max(scale, 0.0) * fresnel_schlick(cos_theta, FRESNEL_F0_WATER));
    return mix(f, 1.0, saturate(milk));
}

// The unit world direction from the eye through the fragment at `uv`.
vec3 composite_rain_view_ray(vec2 uv) {
    vec3 eye = frame.camera_pos.xyz;
    return dp_safe_normalize(world_from_depth(uv, 0.5) - eye, vec3(0.0, 0.0, 1.0));
}

// The distance from the eye to what the depth buffer holds at `uv`, metres; the sky is far.
float composite_rain_scene_distance(vec2 uv, float depth) {
    if (is_far_plane(depth) || !(depth == depth)) {
        return 1e6;
    }
    return length(world_from_depth(uv, depth) - frame.camera_pos.xyz);
}

// A layer `layer_distance` metres away is hidden where the scene is nearer: faded in between
// half its distance and its distance, since its drops stand at many depths around it.
float composite_rain_visibility(float scene_distance, float layer_distance) {
    float d = max(layer_distance, 1e-3);
    return smoothstep(0.5 * d, d, scene_distance);
}

// The glow amount the rain writes into the HDR target's alpha, which holds two bits: rounded
// up or down at random (a hash of the pixel and the frame's place in the period), up with the
// probability of its fraction of a step, so a faint glow keeps its mean instead of rounding to
// nothing. 0 stays 0 exactly.
float composite_rain_glow(float amount, vec2 pixel, CompositeRainClock c) {
    float a = saturate(dp_sanitize(amount));
    uint h = hash_pixel(uvec2(max(pixel, vec2(0.0))), c.frame ^ 0x5f3759dfu);
    return min(floor(a * 3.0 + random01(h)), 3.0) / 3.0;
}

// rain_light_spread and rain_scatter_phase for the four layers at once.
vec4 composite_rain_spread(vec4 r2) {
    return vec4(rain_light_spread(r2.x), rain_light_spread(r2.y), rain_light_spread(r2.z), rain_light_spread(r2.w));
}

vec4 composite_rain_phase4(vec4 cos_theta, float g) {
    return vec4(rain_scatter_phase(cos_theta.x, g), rain_scatter_phase(cos_theta.y, g),
        rain_scatter_phase(cos_theta.z, g), rain_scatter_phase(cos_theta.w, g));
}

// What the scene's dynamic lights scatter towards the eye from drops at the distances `t`
// (one layer a component) along the unit view ray `ray` from `eye`: rain.glsl's rain_lights
// (the point lights' window (1 - (d/r)^2)^2 and the shadowing light's range and cone, each
// softened by rain_light_spread and scattered by rain_scatter_phase) at the four points, for
// all four at once. The squared distance from a light to the point t along the ray is the
// quadratic t^2 - 2 b t + c (b and c once per light), and the cosine between the light's
// travel and the view's is (b - t) / r, so a light costs its set-up once and then four-wide
// arithmetic: on lavapipe a sixth of the cost of four calls of rain_lights. Column i is layer
// i's radiance, >= 0 and finite.
mat4x3 composite_rain_lights(vec3 eye, vec3 ray, vec4 t, float g) {
    mat4x3 sum = mat4x3(0.0);
    int count = clamp(frame.light_count.x, 0, 8);
    for (int i = 0; i < count; ++i) {
        vec4 pos_radius = frame.point_lights[2 * i];
        vec4 color_intensity = frame.point_lights[2 * i + 1];
        vec3 to_light = pos_radius.xyz - eye;
        float b = dot(ray, to_light);
        vec4 r2 = max(t * t - 2.0 * b * t + dot(to_light, to_light), vec4(0.0));
        float radius = max(pos_radius.w, 1e-4);
        vec4 x = clamp(r2 / (radius * radius), vec4(0.0), vec4(1.0));
        // At the light itself rain_lights' fallback direction is the view's own, travelling away.
        vec4 cos_theta = mix(vec4(-1.0), (b - t) * inversesqrt(max(r2, vec4(1e-20))), greaterThan(r2, vec4(1e-20)));
        vec4 w = (1.0 - x) * (1.0 - x) * composite_rain_spread(r2) * composite_rain_phase4(cos_theta, g);
        vec3 light = max(color_intensity.rgb, vec3(0.0)) * max(color_intensity.w, 0.0);
        sum += mat4x3(light * w.x, light * w.y, light * w.z, light * w.w);
    }
    float sun = max(frame.sun_dir.w, 0.0);
    if (sun > 0.0) {
        // The direction a directional light travels in, and a spot's axis.
        vec3 axis = -dp_safe_normalize(frame.sun_dir.xyz, vec3(0.0, 1.0, 0.0));
        vec4 w = vec4(rain_scatter_phase(dot(axis, -ray), g));
        if (frame.sun_pos.w > 0.5) {
            vec3 to_light = frame.sun_pos.xyz - eye;
            float b = dot(ray, to_light);
            vec4 r2 = max(t * t - 2.0 * b * t + dot(to_light, to_light), vec4(0.0));
            vec4 falloff = composite_rain_spread(r2);
            float range = frame.sun_cone.z;
            if (range > 0.0) {
                vec4 x = clamp(r2 / (range * range), vec4(0.0), vec4(1.0));
                falloff *= (1.0 - x) * (1.0 - x);
            }
            bvec4 apart = greaterThan(r2, vec4(1e-20));
            vec4 inv_r = inversesqrt(max(r2, vec4(1e-20)));
            if (frame.sun_cone.x < frame.sun_cone.y) {
                vec4 along_axis = mix(vec4(1.0), (dot(-to_light, axis) + t * dot(ray, axis)) * inv_r, apart);
                falloff *= smoothstep(vec4(frame.sun_cone.x), vec4(frame.sun_cone.y), along_axis);
            }
            w = falloff * composite_rain_phase4(mix(vec4(dot(axis, -ray)), (b - t) * inv_r, apart), g);
        }
        vec3 light = max(frame.sun_color.rgb, vec3(0.0)) * sun;
        sum += mat4x3(light * w.x, light * w.y, light * w.z, light * w.w);
    }
    return sum;
}
