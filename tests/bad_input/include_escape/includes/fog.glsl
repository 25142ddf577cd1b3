// fog
#include "../../secret.glsl"
vec4 fog_apply(vec3 c, float g, float f) { return vec4(c, g); }
