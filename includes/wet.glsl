// wet: how a film of rain water changes a dry material (section 3.5, "various wet surface
// materials"), and standing water in puddles.
//
// inputs:  the dry albedo (linear 0..1), dry roughness (0..1, perceptual), a wetness (0..1),
//          the material's porosity (0 = metal or plastic, 1 = brick or cobblestone), puddle
//          depth and influence (0..1).
// outputs: wet_albedo, wet_roughness, puddle_coverage, WET_WATER_ROUGHNESS.
// units:   unitless.
// range:   all results stay in [0, 1] for any input; wetness 0 returns the dry values.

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
