// lightning: the two lightning "lights" of section 3.3.4, from the lightning lightmap or from
// the uniform brightness the rendering script animates.
//
// inputs:  lightmap coordinates uv1 (surfaces); lightning_lightmap (r, g = channels 0, 1,
//          8-bit intensity); frame.lightning (x, y brightness of channels 0 and 1, z opacity
//          bias); draw.lightning_mix (x, y per-object weight of the two channels).
// outputs: lightning_from_lightmap, lightning_brightness, lightning_intensity (follows the
//          material's `lightning` axis), lightning_opacity, LIGHTNING_COLOR.
// units:   intensities are in lightmap radiance units (the RGBS-decoded lightmap's), added to
//          the lightmap before tone mapping as the chapter does.
// range:   intensities >= 0 and finite for any brightness; lightning_opacity returns 0..1.
//          Negative brightnesses and weights count as 0.
// axes:    `lightning = ["lightmap", "brightness", "both"]` selects what lightning_intensity
//          reads; without the axis it reads the lightmap on surfaces and the brightness
//          elsewhere. lightning_from_lightmap exists on surfaces only (it needs the lightmap
//          and the per-draw data).

#include "math.glsl"

// The flash is a cold white; the lightning lightmap stores intensity only.
const vec3 LIGHTNING_COLOR = vec3(0.85, 0.92, 1.0);

// The uniform brightness of both flashes, for materials (rain, particles, full-screen passes)
// that have no lightning lightmap.
float lightning_brightness() {
    return dp_sanitize(max(frame.lightning.x, 0.0) + max(frame.lightning.y, 0.0));
}

#if defined(DOMAIN_SURFACE)
// One texture fetch and a dot product: the two prerendered flash directions, each scaled by its
// animated brightness and by the object's mix weight, so two lightmaps read as many directions.
float lightning_from_lightmap(vec2 uv1) {
    vec2 sample_rg = saturate(texture(lightning_lightmap, uv1).rg);
    vec2 weight = max(frame.lightning.xy, vec2(0.0)) * max(draw.lightning_mix.xy, vec2(0.0));
    return dp_sanitize(dot(sample_rg, weight));
}
#endif

// What the material's `lightning` axis asks for.
float lightning_intensity(vec2 uv1) {
#if !defined(DOMAIN_SURFACE)
    return lightning_brightness();
#elif defined(LIGHTNING_BRIGHTNESS) && LIGHTNING == LIGHTNING_BRIGHTNESS
    return lightning_brightness();
#elif defined(LIGHTNING_BOTH) && LIGHTNING == LIGHTNING_BOTH
    return lightning_from_lightmap(uv1) + lightning_brightness();
#else
    return lightning_from_lightmap(uv1);
#endif
}

// Water looks more transparent in a flash: opacity falls by frame.lightning.z times the
// brightness (the chapter's 1 - 1/2 * brightness for raindrops, with z = 0.5).
float lightning_opacity(float alpha) {
    return saturate(saturate(alpha) * (1.0 - max(frame.lightning.z, 0.0) * lightning_brightness()));
}
