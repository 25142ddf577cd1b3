// normal_map: tangent-space normal maps onto the interpolated surface frame.
//
// inputs:  the world-space surface normal (unit; zero-length reads as +y), the world-space tangent (xyz, w handedness,
//          any length, possibly zero), a normal-map texel as sampled (rgb in 0..1, 0.5 = 0),
//          and a strength.
// outputs: normal_from_map (perturbed world normal), tangent_frame.
// units:   unitless directions.
// range:   always a unit vector. Strength 0 returns the surface normal, 1 the map as authored,
//          above 1 exaggerates it. Zero-length or degenerate tangents fall back to a frame
//          built from the normal alone; a texel of (0.5, 0.5, 0) (z = 0) is read as a normal
//          lying in the surface, never as a zero vector.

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
    vec3 m = saturate(texel) * 2.0 - 1.0;
    m.xy *= max(strength, 0.0);
    m.z = max(m.z, 1e-3);
    return dp_safe_normalize(tangent_frame(n, tangent) * m, n);
}
