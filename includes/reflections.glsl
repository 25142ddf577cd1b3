// reflections: the view-dependent streaky reflections of chapter section 3.5.1. The reflectors
// the artists pick (`reflector = true` in the scene: lamps' bulbs, lit windows, the taxi's
// lights, dark poles as blockers) are drawn by their materials' `reflection` pass, mirrored
// about the street's plane and stretched vertically (the reflection view), into a half-size
// 10-10-10-2 buffer; a vertical-only blur streaks it (streak_blur.toml); the wet surfaces read
// it at their own screen position, moved by how their normal (a puddle's ripples) turns away
// from the surface's, and weight it by Fresnel and wetness.
//
// inputs:  the streaked reflection buffer (as stored in an HDR target: radiance times
//          frame.hdr.x), the surface's screen uv, its perturbed and geometric world normals, a
//          warp strength; for the blur a source, a direction-free vertical sigma and taps.
// outputs: reflection_read, reflection_streak_weight, REFLECTION_MAX_TAPS.
// units:   screen uv (0..1, origin top left); sigma in texels of the buffer.
// range:   reflection_read is finite and >= 0 for any input: the uv is clamped to the buffer,
//          non-finite normals read the unwarped texel. reflection_streak_weight is in [0, 1],
//          1 at tap 0.

#include "math.glsl"

const int REFLECTION_MAX_TAPS = 16;

vec3 reflection_read(sampler2D streaks, vec2 screen_uv, vec3 n, vec3 geometric_n, float warp) {
    // The turn of the normal, in view space: x across the screen, y up it.
    vec3 turn = (frame.view * vec4(n - geometric_n, 0.0)).xyz;
    vec2 offset = vec2(turn.x, -turn.y) * warp;
    if (any(isnan(offset)) || any(isinf(offset))) {
        offset = vec2(0.0);
    }
    vec2 uv = clamp(screen_uv + offset, vec2(0.0), vec2(1.0));
    return dp_sanitize(texture(streaks, uv).rgb / max(frame.hdr.x, 1e-6));
}

// The Gaussian weight of tap i, spaced `spacing` texels apart, of `sigma` texels (not
// normalised: a blur divides by the sum of the weights of its taps); 1 at tap 0 and 0 elsewhere
// for sigma <= 0.
float reflection_streak_weight(int i, float spacing, float sigma) {
    if (!(sigma > 0.0)) {
        return i == 0 ? 1.0 : 0.0;
    }
    float x = float(i) * spacing / sigma;
    return exp(-0.5 * x * x);
}
