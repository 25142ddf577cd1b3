// shadow: the single shadowing light's shadow map (section 3.3.3), hard and 8-tap Poisson PCF,
// fixed or rotated per pixel.
//
// inputs:  world position, the cosine between normal and light (for the slope bias), the
//          pixel position (rotated kernel); shadow_map (sampler2DShadow, 1024^2 16-bit depth,
//          compare op LESS_OR_EQUAL, clamp-to-edge); shadow_rotation (rg = cos, sin of a random
//          angle stored as 0.5 + 0.5 * value, nearest filtering, repeat addressing);
//          frame.shadow_view_proj, frame.shadow_params (x texel size, y depth bias, z rotation
//          texture scale per pixel, w PCF radius in texels).
// outputs: shadow_hard, shadow_pcf_fixed, shadow_pcf_rotated, shadow_sun (follows the
//          material's `shadows` axis): the lit fraction of the pixel.
// units:   shadow-map uv and depth in [0, 1] (Vulkan clip space, z in [0, 1]); radius in
//          shadow-map texels.
// range:   returns 0 (fully shadowed) to 1 (fully lit). Positions outside the shadow map's
//          frustum, behind the light or non-finite are lit. A zero radius degenerates to a
//          hard test; a rotation texel of (0.5, 0.5) falls back to the fixed kernel.
// axes:    `shadows = ["pcf_rotated", "pcf_fixed", "off"]` (any subset; also "hard") selects
//          shadow_sun's filter. Without the axis shadow_sun uses the rotated kernel. The
//          chapter: rotated for bright smooth materials, where the fixed kernel's pattern shows;
//          fixed for dark and noisy ones, where it does not.

#if !defined(DOMAIN_SURFACE) && !defined(DOMAIN_PARTICLE)
#error "shadow.glsl samples the shadow map, which only surface and particle materials bind"
#endif

#include "math.glsl"

// Shadow-map coordinates: xy uv, z reference depth (bias applied), w 1 if inside the map.
vec4 shadow_coord(vec3 world_pos, float n_dot_l) {
    vec4 clip = frame.shadow_view_proj * vec4(world_pos, 1.0);
    if (!(clip.w > 1e-6)) {
        return vec4(0.0);
    }
    vec3 ndc = clip.xyz / clip.w;
    vec2 uv = ndc.xy * 0.5 + 0.5;
    // Slope-scaled bias: grazing light needs up to 4x the constant bias against acne.
    float slope = 1.0 + 3.0 * (1.0 - saturate(n_dot_l));
    float ref = ndc.z - max(frame.shadow_params.y, 0.0) * slope;
    bool inside = all(greaterThanEqual(uv, vec2(0.0))) && all(lessThanEqual(uv, vec2(1.0)))
        && ndc.z >= 0.0 && ndc.z <= 1.0;
    return inside ? vec4(uv, ref, 1.0) : vec4(0.0);
}

float shadow_hard(vec3 world_pos, float n_dot_l) {
    vec4 c = shadow_coord(world_pos, n_dot_l);
    return c.w > 0.5 ? texture(shadow_map, c.xyz) : 1.0;
}

// The 8 taps of POISSON_DISK_8, each rotated by `cs` (cos, sin), radius in texels.
float shadow_pcf_kernel(vec4 c, vec2 cs) {
    float radius = max(frame.shadow_params.w, 0.0) * max(frame.shadow_params.x, 0.0);
    float lit = 0.0;
    for (int i = 0; i < 8; ++i) {
        vec2 offset = rotate2(POISSON_DISK_8[i], cs) * radius;
        lit += texture(shadow_map, vec3(c.xy + offset, c.z));
    }
    return lit * 0.125;
}

float shadow_pcf_fixed(vec3 world_pos, float n_dot_l) {
    vec4 c = shadow_coord(world_pos, n_dot_l);
    return c.w > 0.5 ? shadow_pcf_kernel(c, vec2(1.0, 0.0)) : 1.0;
}

// The kernel turned by a random angle per pixel, read from a small tiled texture: the fixed
// pattern becomes noise, which smooth bright albedo does not hide.
float shadow_pcf_rotated(vec3 world_pos, float n_dot_l, vec2 pixel) {
    vec4 c = shadow_coord(world_pos, n_dot_l);
    if (c.w < 0.5) {
        return 1.0;
    }
    vec2 cs = texture(shadow_rotation, pixel * frame.shadow_params.z).rg * 2.0 - 1.0;
    float len2 = dot(cs, cs);
    cs = len2 > 1e-4 ? cs * inversesqrt(len2) : vec2(1.0, 0.0);
    return shadow_pcf_kernel(c, cs);
}

// The filter the material's `shadows` axis names.
float shadow_sun(vec3 world_pos, float n_dot_l, vec2 pixel) {
#if defined(SHADOWS_OFF) && SHADOWS == SHADOWS_OFF
    return 1.0;
#elif defined(SHADOWS_HARD) && SHADOWS == SHADOWS_HARD
    return shadow_hard(world_pos, n_dot_l);
#elif defined(SHADOWS_PCF_FIXED) && SHADOWS == SHADOWS_PCF_FIXED
    return shadow_pcf_fixed(world_pos, n_dot_l);
#else
    return shadow_pcf_rotated(world_pos, n_dot_l, pixel);
#endif
}
