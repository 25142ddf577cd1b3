// a
#include "b.glsl"
