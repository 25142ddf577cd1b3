// wet: how a film of rain water changes a dry material (section 3.5, "various wet surface
// materials"), and standing water in puddles.
//
// inputs:  the dry albedo (linear 0..1), dry roughness (0..1, perceptual), a wetness (0..1),
//          the material's porosity (0 = metal or plastic, 1 = brick or cobblestone), puddle
//          depth and influence (0..1); for ripples (section 3.7) a world position (metres), a
//          ripple scale (lattice tiles per metre), a rotation (radians) and a texel of the
//          ripple normal map (xyz * 0.5 + 0.5, +z up, as water_normals writes it).
// outputs: wet_albedo, wet_roughness, puddle_coverage, WET_WATER_ROUGHNESS,
//          puddle_ripple_uv (where to sample the ripples), puddle_ripple_normal (the water
//          surface's world normal).
// units:   unitless, but for the world position.
// range:   all results stay in [0, 1] for any input; wetness 0 returns the dry values. The
//          ripple normal is a unit vector for any texel (a flat texel gives the surface normal).

#include "math.glsl"

// A still water film is nearly a mirror; 0.05 keeps the highlight a few pixels wide so it does
// not alias on the pavement's normal map.
const float WET_WATER_ROUGHNESS = 0.05;

// Water fills the pores of porous materials, so less light scatters back out: they darken,
// up to the square of the dry albedo when soaked. Non-porous ones keep their colour.
vec3 wet_albedo(vec3 albedo, float wetness, float porosity) {
    vec3 a = saturate(albedo);
    return mix(a, a * a, saturate(wetness) * saturate(porosity));
}

// The water film smooths the surface; porous materials soak most of it up, so they only get
// part of the way to the film's roughness.
float wet_roughness(float roughness, float wetness, float porosity) {
    float film = saturate(wetness) * (1.0 - 0.5 * saturate(porosity));
    return mix(saturate(roughness), WET_WATER_ROUGHNESS, film);
}

// How much of the pixel is under standing water. The puddle-depth texel (0 = dry ground,
// 1 = deep) is scaled by the material's influence; the smoothstep gives puddles a shore of
// damp ground instead of a hard edge.
float puddle_coverage(float depth, float influence) {
    return smoothstep(0.1, 0.4, saturate(depth) * saturate(influence));
}

// One ripple simulation serves every puddle: each object looks it up by world xz, rotated by
// its own angle and scaled by its own ripple size, so neighbouring puddles do not repeat.
vec2 puddle_ripple_uv(vec3 world_pos, float scale, float angle) {
    float c = cos(angle);
    float s = sin(angle);
    return vec2(c * world_pos.x - s * world_pos.z, s * world_pos.x + c * world_pos.z) * scale;
}

// The ripple texel's slope is in the lattice's axes: turned back by the lookup's rotation into
// world xz, it tilts the (flat) water surface off the object's normal.
vec3 puddle_ripple_normal(vec3 normal, vec3 texel, float angle) {
    vec3 n = dp_safe_normalize(normal, vec3(0.0, 1.0, 0.0));
    vec3 m = saturate(texel) * 2.0 - 1.0;
    float c = cos(angle);
    float s = sin(angle);
    vec3 tilt = vec3(c * m.x + s * m.y, 0.0, -s * m.x + c * m.y);
    tilt -= n * dot(n, tilt);
    return dp_safe_normalize(n * max(m.z, 1e-3) + tilt, n);
}
