// hdr: HDR texel encodings (RGBS, RGBM) and the four-point spline tone map of section 3.3.2.
//
// inputs:  encoded texels (vec4, UNORM 0..1 as sampled), a range, spline control points.
// outputs: rgbs_decode, rgbs_encode, rgbm_decode, rgbm_encode, tonemap_spline_curve,
//          tonemap_spline_luminance (colour preserved), tonemap_spline_rgb (per channel),
//          dither_srgb8 (a display value dithered for an 8-bit sRGB target),
//          rgbs_decode_bilinear (an RGBS texture's four nearest texels decoded, then filtered).
// units:   decoded colours are linear HDR radiance in lightmap units (1.0 = the brightest
//          value a plain UNORM texel holds); tone-mapped colours are linear display 0..1.
// range:   RGBS: 10-10-10-2 texels, alpha = 2-bit shared scale, decoded range [0, range] with
//          range = frame.ambient.w (16 in ToyShop). RGBM: [0, range] with 8-bit multiplier.
//          Every decode is finite and >= 0 for any texel, and encode(decode(t)) is stable;
//          encodes clamp values above the range and treat NaN and negatives as 0. Tone-map
//          inputs: NaN, infinity and negatives read as 0, values above HDR_MAX as HDR_MAX.

#include "math.glsl"

// RGBS, fixed-point RGB with a shader scale: the 2 alpha bits of a 10-10-10-2 texel pick one of
// four scales spread evenly over [1, range]. With range 16 the scales are 1, 6, 11 and 16: the
// chapter's [0, 16], against [0, 4] for a plain 10-bit channel scaled by 4. This is the
// chapter's `rgb * (1 + a * 15)` for range 16.
const float RGBS_ALPHA_STEPS = 3.0; // a 2-bit UNORM alpha holds 0, 1/3, 2/3, 1

float rgbs_scale(float a, float range) {
    return 1.0 + saturate(a) * (max(range, 1.0) - 1.0);
}

vec3 rgbs_decode(vec4 texel, float range) {
    return saturate(dp_sanitize(texel.rgb)) * rgbs_scale(dp_sanitize(texel.a), range);
}

// An RGBS texture at `uv`, filtered: the four texels around it decoded first, then blended
// bilinearly, with clamp-to-edge addressing. Filtering the stored texels instead blends their
// scales with their colours, which decodes wrongly wherever neighbours have different scales
// (the accuracy report's lightmap-filtering rows); this costs four fetches instead of one.
vec3 rgbs_decode_bilinear(sampler2D t, vec2 uv, float range) {
    ivec2 size = max(textureSize(t, 0), ivec2(1));
    vec2 p = clamp(vec2(dp_sanitize(uv.x), dp_sanitize(uv.y)), vec2(-1.0), vec2(2.0)) * vec2(size) - 0.5;
    vec2 base = floor(p);
    vec2 w = p - base;
    ivec2 hi = size - 1;
    ivec2 a = clamp(ivec2(base), ivec2(0), hi);
    ivec2 b = clamp(ivec2(base) + 1, ivec2(0), hi);
    vec3 c00 = rgbs_decode(texelFetch(t, ivec2(a.x, a.y), 0), range);
    vec3 c10 = rgbs_decode(texelFetch(t, ivec2(b.x, a.y), 0), range);
    vec3 c01 = rgbs_decode(texelFetch(t, ivec2(a.x, b.y), 0), range);
    vec3 c11 = rgbs_decode(texelFetch(t, ivec2(b.x, b.y), 0), range);
    return mix(mix(c00, c10, w.x), mix(c01, c11, w.x), w.y);
}

// The texel that decodes closest to `c`: the smallest scale step that holds the brightest
// channel (so the RGB keeps the most precision), alpha quantised to the 2-bit steps the
// format stores, so what the shader decodes is what was encoded.
vec4 rgbs_encode(vec3 c, float range) {
    float r = max(range, 1.0);
    vec3 v = clamp(dp_sanitize(c), vec3(0.0), vec3(r));
    float peak = max(v.r, max(v.g, v.b));
    float a = r > 1.0 ? ceil(saturate((peak - 1.0) / (r - 1.0)) * RGBS_ALPHA_STEPS - 1e-4) / RGBS_ALPHA_STEPS : 0.0;
    a = saturate(a);
    return vec4(saturate(v / rgbs_scale(a, r)), a);
}

// RGBM: colour times a per-texel multiplier in alpha, decoded as rgb * a * range. Used for the
// 8-bit comparison in the encoding report; ToyShop's lightmaps are RGBS.
vec3 rgbm_decode(vec4 texel, float range) {
    return saturate(dp_sanitize(texel.rgb)) * saturate(dp_sanitize(texel.a)) * max(range, 0.0);
}

vec4 rgbm_encode(vec3 c, float range) {
    float r = max(range, 1e-6);
    vec3 v = clamp(dp_sanitize(c), vec3(0.0), vec3(r));
    float peak = max(v.r, max(v.g, v.b)) / r;
    // Round the multiplier up to the next 8-bit step so rgb stays <= 1 after quantisation.
    float m = max(ceil(saturate(peak) * 255.0) / 255.0, 1.0 / 255.0);
    return vec4(saturate(v / (m * r)), m);
}

// Inputs of the tone map are clamped to the largest half float: brighter is not meaningful,
// and it keeps the luminance dot product from overflowing.
const float HDR_MAX = 65504.0;

// The artist-editable four-point tone curve: a monotone piecewise-cubic Hermite spline through
// (px[i], py[i]), i = 0..3, with px increasing. Interior tangents are the harmonic mean of the
// neighbouring secants (0 where they differ in sign), end tangents the end secants; with
// monotone points the curve is monotone and never overshoots (Fritsch and Butland, 1984).
// Inputs below px.x map to py.x and above px.w to py.w. Control points that are out of order
// or coincide still give a finite curve (each span is at least 1e-6 wide).
float tonemap_spline_curve(float x, vec4 px, vec4 py) {
    vec3 h = max(px.yzw - px.xyz, vec3(1e-6));
    vec3 d = (py.yzw - py.xyz) / h;
    float m1 = d.x * d.y > 0.0 ? 2.0 * d.x * d.y / (d.x + d.y) : 0.0;
    float m2 = d.y * d.z > 0.0 ? 2.0 * d.y * d.z / (d.y + d.z) : 0.0;
    vec4 m = vec4(d.x, m1, m2, d.z);
    float xc = min(max(dp_sanitize(x), px.x), px.w);
    int i = xc < px.y ? 0 : (xc < px.z ? 1 : 2);
    float t = saturate((xc - px[i]) / h[i]);
    float t2 = t * t;
    float t3 = t2 * t;
    float h00 = 2.0 * t3 - 3.0 * t2 + 1.0;
    float h10 = t3 - 2.0 * t2 + t;
    float h01 = -2.0 * t3 + 3.0 * t2;
    float h11 = t3 - t2;
    return h00 * py[i] + h10 * h[i] * m[i] + h01 * py[i + 1] + h11 * h[i] * m[i + 1];
}

// The curve applied to luminance, colour preserved: every channel is scaled by curve(L) / L, so
// hue and saturation survive the tone map. Channels that then exceed 1 are clamped (a saturated
// highlight keeps its hue and loses some saturation). This is the library's default.
vec3 tonemap_spline_luminance(vec3 hdr, vec4 px, vec4 py) {
    vec3 c = min(dp_sanitize(hdr), vec3(HDR_MAX));
    float l = luminance(c);
    float mapped = tonemap_spline_curve(l, px, py);
    vec3 out_color = l > 1e-6 ? c * (mapped / l) : vec3(max(mapped, 0.0));
    return saturate(out_color);
}

// The curve applied to each channel on its own: bright saturated lights desaturate towards
// white as they reach the shoulder, as film does.
// sRGB's transfer function and its inverse, on display values in [0, 1].
vec3 srgb_encode(vec3 c) {
    c = saturate(c);
    return mix(12.92 * c, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(vec3(0.0031308), c));
}

vec3 srgb_decode(vec3 e) {
    e = saturate(e);
    return mix(e / 12.92, pow((e + 0.055) / 1.055, vec3(2.4)), step(vec3(0.04045), e));
}

// A linear display value dithered for an 8-bit sRGB target: `noise` (triangular, in (-1, 1))
// of one step of the *stored* 8-bit code, so that the mean over frames is the value itself at
// every brightness. (One linear 8-bit step added before the sRGB store is 13 codes near black.)
vec3 dither_srgb8(vec3 display, float noise) {
    return srgb_decode(srgb_encode(display) + vec3(noise / 255.0));
}

vec3 tonemap_spline_rgb(vec3 hdr, vec4 px, vec4 py) {
    vec3 c = min(dp_sanitize(hdr), vec3(HDR_MAX));
    return saturate(vec3(
        tonemap_spline_curve(c.r, px, py),
        tonemap_spline_curve(c.g, px, py),
        tonemap_spline_curve(c.b, px, py)));
}
