// lighting: the lighting system of section 3.3: the HDR lightmap with lightning added before
// tone mapping, the shadowing sun and the dynamic point lights, with GGX highlights.
//
// inputs:  world position, unit normal, unit view direction (surface towards eye), perceptual
//          roughness 0..1, pixel position (for the rotated shadow kernel), lightmap uv1;
//          lightmap (RGBS, range frame.ambient.w), frame.ambient.rgb, frame.sun_dir (xyz
//          towards the light, w intensity), frame.sun_color, frame.sun_pos and frame.sun_cone
//          (a spot or point shadow light's position, cone and range), frame.light_count.x,
//          frame.point_lights ([2i] xyz position, w radius; [2i + 1] rgb colour, w intensity).
// outputs: struct Lighting { diffuse, specular }; lightmap_radiance, light_sun, light_points,
//          light_dynamic, specular_ggx, MAX_POINT_LIGHTS.
// units:   radiance in the lightmap's units (linear HDR, 1 = a plain texel's white). diffuse
//          is the irradiance to multiply by albedo; specular is reflected radiance before the
//          material's Fresnel and specular intensity.
// range:   all outputs >= 0 and finite: zero or huge intensities, zero radii, zero-length
//          normals and lights at the surface are guarded. At most MAX_POINT_LIGHTS (8, the
//          size of frame.point_lights) point lights are read, whatever light_count says.
// axes:    `shadows` through shadow.glsl's shadow_sun, `lightning` through lightning.glsl's
//          lightning_intensity.

#include "math.glsl"
#include "hdr.glsl"
#include "shadow.glsl"
#include "lightning.glsl"

const int MAX_POINT_LIGHTS = 8;

struct Lighting {
    vec3 diffuse;   // irradiance, multiply by albedo
    vec3 specular;  // reflected radiance, multiply by Fresnel and specular intensity
};

#if defined(DOMAIN_SURFACE)
// The baked light of the scene (final gather plus ambient occlusion, section 3.3.2), the
// ambient fill, and the lightning flash added to it before tone mapping (section 3.3.4).
vec3 lightmap_radiance(vec2 uv1) {
    vec3 baked = rgbs_decode_bilinear(lightmap, uv1, frame.ambient.w);
    vec3 ambient = max(frame.ambient.rgb, vec3(0.0));
    return dp_sanitize(baked + ambient + LIGHTNING_COLOR * lightning_intensity(uv1));
}
#endif

// GGX distribution with the Schlick-Smith visibility term, times n.l; no Fresnel (the material
// chooses its own, see fresnel.glsl). Roughness is clamped at 0.08: below it a point light's
// highlight shrinks under a pixel and aliases, which the chapter fought on every wet surface.
float specular_ggx(vec3 n, vec3 v, vec3 l, float roughness) {
    float r = clamp(roughness, 0.08, 1.0);
    float a = r * r;
    float a2 = a * a;
    vec3 h = dp_safe_normalize(v + l, n);
    float ndl = saturate(dot(n, l));
    float ndv = saturate(dot(n, v));
    float ndh = saturate(dot(n, h));
    float denom = ndh * ndh * (a2 - 1.0) + 1.0;
    float d = a2 / (PI * denom * denom);
    float k = 0.5 * a;
    float vis = 0.25 / max((ndl * (1.0 - k) + k) * (ndv * (1.0 - k) + k), 1e-6);
    return d * vis * ndl;
}

// The single shadowing light: the sun (directional), or the street lamp that casts the shadow
// map (a spot or point light, with the same range window and cone as the baker's lights).
Lighting light_sun(vec3 world_pos, vec3 n, vec3 v, float roughness, vec2 pixel) {
    vec3 l = dp_safe_normalize(frame.sun_dir.xyz, vec3(0.0, 1.0, 0.0));
    float falloff = 1.0;
    if (frame.sun_pos.w > 0.5) {
        vec3 to_light = frame.sun_pos.xyz - world_pos;
        vec3 spot_axis = -l;
        l = dp_safe_normalize(to_light, n);
        float range = frame.sun_cone.z;
        if (range > 0.0) {
            float x = saturate(dot(to_light, to_light) / (range * range));
            falloff = (1.0 - x) * (1.0 - x);
        }
        if (frame.sun_cone.x < frame.sun_cone.y) {
            falloff *= smoothstep(frame.sun_cone.x, frame.sun_cone.y, dot(-l, spot_axis));
        }
    }
    float ndl = saturate(dot(n, l));
    vec3 radiance = max(frame.sun_color.rgb, vec3(0.0)) * max(frame.sun_dir.w, 0.0) * falloff;
    float lit = ndl > 0.0 && falloff > 0.0 ? shadow_sun(world_pos, ndl, pixel) : 0.0;
    Lighting o;
    o.diffuse = dp_sanitize(radiance * (ndl * lit));
    o.specular = dp_sanitize(radiance * (specular_ggx(n, v, l, roughness) * lit));
    return o;
}

// Unshadowed point lights with a smooth window: (1 - (d / radius)^2)^2, exactly 0 at the
// radius and without the singularity of inverse-square at the light.
Lighting light_points(vec3 world_pos, vec3 n, vec3 v, float roughness) {
    Lighting o = Lighting(vec3(0.0), vec3(0.0));
    int count = clamp(frame.light_count.x, 0, MAX_POINT_LIGHTS);
    for (int i = 0; i < count; ++i) {
        vec4 pos_radius = frame.point_lights[2 * i];
        vec4 color_intensity = frame.point_lights[2 * i + 1];
        vec3 to_light = pos_radius.xyz - world_pos;
        float radius = max(pos_radius.w, 1e-4);
        float x = saturate(dot(to_light, to_light) / (radius * radius));
        float window = (1.0 - x) * (1.0 - x);
        vec3 l = dp_safe_normalize(to_light, n);
        float ndl = saturate(dot(n, l));
        vec3 radiance = max(color_intensity.rgb, vec3(0.0)) * max(color_intensity.w, 0.0) * window;
        o.diffuse += radiance * ndl;
        o.specular += radiance * specular_ggx(n, v, l, roughness);
    }
    o.diffuse = dp_sanitize(o.diffuse);
    o.specular = dp_sanitize(o.specular);
    return o;
}

// Everything that is not baked: the shadowing light and the point lights.
Lighting light_dynamic(vec3 world_pos, vec3 n, vec3 v, float roughness, vec2 pixel) {
    Lighting sun = light_sun(world_pos, n, v, roughness, pixel);
    Lighting points = light_points(world_pos, n, v, roughness);
    return Lighting(sun.diffuse + points.diffuse, sun.specular + points.specular);
}
