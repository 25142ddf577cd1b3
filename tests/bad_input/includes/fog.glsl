// fog: Listing 2 of the chapter, for the bad-input corpus.
//
// inputs:  colour, glow, fog factor
// outputs: fogged colour with glow in alpha
#include "math.glsl"
vec4 fog_apply(vec3 c, float glow, float fog) {
    float f = min(fog * (1.0 - luminance(c) / 10.0), frame.fog_params.z);
    return vec4(mix(c, frame.fog_color.rgb, f), mix(glow, f * frame.fog_params.w + glow, f));
}
