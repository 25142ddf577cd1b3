// b
#include "fog.glsl"
