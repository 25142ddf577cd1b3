// fog: linear distance fog of the ToyShop chapter (Listings 1 and 2), and exponential
// extinction to compare it against.
//
// inputs:  world position (or the interpolated SurfaceIn.fog / ParticleIn.fog factor), the
//          pixel's colour and glow; frame.camera_pos, frame.fog_params (x start, y end, z max
//          fog, w glow added by fog), frame.fog_color.
// outputs: fog_factor_linear (Listing 1), fog_factor_exp, fog_apply (Listing 2) -> vec4 with
//          the fogged colour in rgb and the glow in alpha.
// units:   distances in world units, measured from the eye; colours linear HDR, applied
//          before tone mapping as in the chapter; glow 0..1 as written to the HDR alpha.
// range:   fog factors are in [0, 1]; fog start == end is a hard step at that distance, and
//          end < start inverts the ramp without dividing by zero. Huge distances give 1,
//          NaN positions give 0. fog_apply never returns negative or non-finite values.

#include "math.glsl"

// Listing 1: (distance - start) / (end - start), saturated. The generated vertex stage already
// computes this per vertex into SurfaceIn.fog; call it per pixel where vertices are too sparse
// (large floor quads) or in full-screen passes from a reconstructed position.
float fog_factor_linear(vec3 world_pos) {
    float depth = length(frame.camera_pos.xyz - world_pos);
    float span = frame.fog_params.y - frame.fog_params.x;
    float f = abs(span) > 1e-6 ? (depth - frame.fog_params.x) / span : step(frame.fog_params.x, depth);
    return saturate(dp_sanitize(f));
}

// Exponential extinction 1 - exp(-density * distance), `density` per world unit: what a uniform
// scattering medium does. The chapter's linear ramp approximates it cheaply; the numerics
// report compares the two.
float fog_factor_exp(vec3 world_pos, float density) {
    float depth = length(frame.camera_pos.xyz - world_pos);
    return saturate(dp_sanitize(1.0 - exp(-max(density, 0.0) * depth)));
}

// Listing 2: fog applied to the final pixel colour before tone mapping. Bright pixels resist
// the fog (a luminance of 10 or more is not fogged at all), so street lamps shine through it,
// and the fog is capped at frame.fog_params.z. Fog adds glow (frame.fog_params.w), which the
// Kawase glow pass turns into the misty halo of section 3.4.
vec4 fog_apply(vec3 color, float glow, float fog) {
    vec3 c = dp_sanitize(color);
    float g = saturate(dp_sanitize(glow));
    float f = saturate(dp_sanitize(fog)) * saturate(1.0 - luminance(c) / 10.0);
    f = min(f, saturate(frame.fog_params.z));
    vec3 rgb = mix(c, max(frame.fog_color.rgb, vec3(0.0)), f);
    float a = mix(g, f * frame.fog_params.w + g, f);
    return vec4(rgb, saturate(a));
}
