// fresnel: the Fresnel terms that fade reflections and highlights with view angle (section 3.5).
//
// inputs:  a unit normal and a unit view direction (surface towards eye), or their cosine;
//          a power, bias and scale for the artist's form; F0 for Schlick's.
// outputs: fresnel_power_term (bias + scale * (1 - n.v)^power), fresnel_schlick (float and
//          vec3 F0), FRESNEL_F0_WATER.
// units:   unitless reflectance factors.
// range:   results in [0, 1]. n.v is clamped to [0, 1], so grazing (n.v = 0) gives the full
//          edge value and back-facing views (n.v < 0) are treated as grazing instead of
//          raising a negative base to a power; powers below 1e-3 count as 1e-3.

#include "math.glsl"

// Reflectance of water at normal incidence ((1.33 - 1) / (1.33 + 1))^2.
const float FRESNEL_F0_WATER = 0.02;

// The artist's form of the chapter, "a Fresnel term of varied powers": a high power keeps
// reflections to the silhouettes, which is where ToyShop attenuated specular aliasing.
float fresnel_power_term(vec3 n, vec3 v, float power, float bias, float scale) {
    float c = saturate(dot(n, v));
    return saturate(bias + scale * pow(1.0 - c, max(power, 1e-3)));
}

float fresnel_schlick(float cos_theta, float f0) {
    float m = 1.0 - saturate(cos_theta);
    float m2 = m * m;
    return saturate(f0) + (1.0 - saturate(f0)) * (m2 * m2 * m);
}

vec3 fresnel_schlick(float cos_theta, vec3 f0) {
    float m = 1.0 - saturate(cos_theta);
    float m2 = m * m;
    vec3 f = saturate(f0);
    return f + (vec3(1.0) - f) * (m2 * m2 * m);
}
