// math: helpers for the bad-input corpus.
//
// inputs:  scalars and colours
// outputs: scalars
float saturate(float x) { return clamp(x, 0.0, 1.0); }
float luminance(vec3 c) { return dot(c, vec3(0.2126, 0.7152, 0.0722)); }
