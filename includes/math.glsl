// math: scalar helpers, the 8-tap Poisson disk and hashing shared by the whole library.
//
// inputs:  plain values only; reads no bindings, so any domain and stage may include it.
// outputs: saturate, luminance (Rec. 709 weights, the chapter's SiGetLuminance), safe_div,
//          safe_rcp, rotate2, POISSON_DISK_8, hash_u32, hash_pixel, random01.
// units:   unitless; luminance is in the units of the colour it is given.
// range:   every function returns a finite value for finite input; safe_div and safe_rcp
//          return 0 for a divisor whose magnitude is below 1e-6 instead of dividing by zero.

const float PI = 3.14159265358979;

float saturate(float x) { return clamp(x, 0.0, 1.0); }
vec2 saturate(vec2 x) { return clamp(x, vec2(0.0), vec2(1.0)); }
vec3 saturate(vec3 x) { return clamp(x, vec3(0.0), vec3(1.0)); }
vec4 saturate(vec4 x) { return clamp(x, vec4(0.0), vec4(1.0)); }

// Linear Rec. 709 / sRGB primaries. Negative channels count as zero: they are not light.
float luminance(vec3 c) { return dot(max(c, vec3(0.0)), vec3(0.2126, 0.7152, 0.0722)); }

float safe_div(float a, float b) { return abs(b) < 1e-6 ? 0.0 : a / b; }
float safe_rcp(float b) { return abs(b) < 1e-6 ? 0.0 : 1.0 / b; }

// Rotate `p` by the angle whose cosine and sine are `cs`.
vec2 rotate2(vec2 p, vec2 cs) { return vec2(cs.x * p.x - cs.y * p.y, cs.y * p.x + cs.x * p.y); }

// An 8-tap Poisson disk in the unit disk (the chapter's shadow kernel, section 3.3.3): minimum
// distance between taps 0.68, centroid within 0.01 of the origin, so a fixed kernel has no bias.
const vec2 POISSON_DISK_8[8] = vec2[8](
    vec2(-0.6530,  0.6593),
    vec2(-0.0814, -0.8058),
    vec2(-0.3498,  0.0212),
    vec2( 0.4226, -0.0295),
    vec2( 0.0215,  0.7416),
    vec2(-0.7434, -0.5822),
    vec2( 0.6458, -0.6770),
    vec2( 0.7243,  0.6088)
);

// PCG-style integer hash (one round of the PCG output permutation): well mixed, no trig, and
// identical on every GPU, unlike the fract(sin(x) * 43758.5) idiom.
uint hash_u32(uint x) {
    uint state = x * 747796405u + 2891336453u;
    uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

// A hash of an integer pixel position and a seed (for example the frame index).
uint hash_pixel(uvec2 pixel, uint seed) {
    return hash_u32(pixel.x ^ hash_u32(pixel.y ^ hash_u32(seed)));
}

// A uniform random number in [0, 1) from a hash: the top 24 bits, exactly representable.
float random01(uint h) { return float(h >> 8u) * (1.0 / 16777216.0); }
