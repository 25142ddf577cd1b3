// normal_map: tangent-space normal maps onto the interpolated surface frame.
//
// inputs:  the world-space surface normal (unit; zero-length reads as +y), the world-space tangent (xyz, w handedness,
//          any length, possibly zero), a normal-map texel as sampled (x, y in r, g: 0..1, 0.5 = 0;
//          b is ignored, so a BC5 texture, which stores x and y alone, and an RGBA8 one read
//          alike), and a strength.
// outputs: normal_from_map (perturbed world normal), tangent_frame.
// units:   unitless directions.
// range:   always a unit vector, never NaN. The map's z is rebuilt as sqrt(max(0, 1 - x² - y²)):
//          a texel of (0.5, 0.5) gives the surface normal; an xy on or beyond the unit disc
//          (|xy| >= 1, e.g. (1, 1)) gives z = 0, a normal lying in the surface. Strength 0
//          returns the surface normal, 1 the map as authored, above 1 exaggerates it (x and y
//          scaled, z kept). Zero-length or degenerate tangents fall back to a frame built from
//          the normal alone.

#include "math.glsl"

// An orthonormal tangent frame around `n`, from the mesh tangent when it is usable.
mat3 tangent_frame(vec3 normal, vec4 tangent) {
    vec3 n = dp_safe_normalize(normal, vec3(0.0, 1.0, 0.0));
    vec3 t = tangent.xyz - n * dot(n, tangent.xyz);
    // Any vector not parallel to n gives a valid frame when the mesh has no tangents.
    vec3 helper = abs(n.y) < 0.99 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    t = dp_safe_normalize(t, dp_safe_normalize(cross(helper, n), vec3(1.0, 0.0, 0.0)));
    float handedness = tangent.w < 0.0 ? -1.0 : 1.0;
    vec3 b = cross(n, t) * handedness;
    return mat3(t, b, n);
}

vec3 normal_from_map(vec3 normal, vec4 tangent, vec3 texel, float strength) {
    vec3 n = dp_safe_normalize(normal, vec3(0.0, 1.0, 0.0));
    vec2 xy = saturate(texel.xy) * 2.0 - 1.0;
    // The unit normal's z from its xy; max() keeps the root real beyond the unit disc.
    vec3 m = vec3(xy * max(strength, 0.0), sqrt(max(1.0 - dot(xy, xy), 0.0)));
    // m is zero only for strength 0 beyond the disc: then the surface normal, as for any strength 0.
    return dp_safe_normalize(tangent_frame(n, tangent) * m, n);
}
