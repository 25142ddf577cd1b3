// splash: raindrop splashes (ToyShop chapter, section 3.6.3): where they stand, when each one
// plays, and the milk-drop flipbook it plays.
//
// Where the drops strike is what the rain-occlusion map holds: the top of whatever is highest
// at each place, seen straight down (the ground, an awning, a lamp's head). A splash is one
// slot of the splash buffer that plays the flipbook again and again, each time somewhere else:
// its life is a whole number of frames, its clock an integer (the frame index plus the slot's
// own offset), so every slot is a pure function of (slot, frame) and nothing drifts however
// long the scene runs. Uniform in the box of rain, the splashes strike as often per square
// metre everywhere the rain falls, as the drops themselves do.
//
// inputs:  a slot index, the frame index and the frame time dt (clock); the rain-occlusion
//          depth map, frame.overhead_view_proj, a point's x and z and the ground height
//          (surface); a billboard corner, a playing fraction (flipbook).
// outputs: SPLASH_FRAMES, SPLASH_COLUMNS, SPLASH_ROWS, SPLASH_SALT_*, struct SplashClock,
//          splash_life_frames, splash_clock, splash_frame_life, splash_surface_height,
//          splash_flipbook_uv, splash_right.
// units:   metres, seconds; frames of the scene's fixed time step.
// range:   splash_life_frames is at least 1 for any finite or non-finite input. splash_clock's
//          age is in [0, life); splash_frame_life is (n + 1/2) / 16 for a frame n in [0, 16).
//          splash_surface_height is never below `ground` and is `ground` where the map holds
//          nothing (depth 1), outside the overhead view and for non-finite input. splash_flipbook_uv stays inside one
//          frame's cell (the flipbook's border keeps filtering from the next); splash_right
//          is horizontal and of length 1.

#include "math.glsl"
#include "particles.glsl"

// The atlas of `materials/rain/splash_flipbook.png` (assets/src/splash.rs): 16 frames of
// 64 x 64 texels, 4 a row, the surface at the bottom of each.
const uint SPLASH_FRAMES = 16u;
const uint SPLASH_COLUMNS = 4u;
const uint SPLASH_ROWS = 4u;

// The salts of a splash's random numbers.
const uint SPLASH_SALT_PHASE = 31u;
const uint SPLASH_SALT_X = 32u;
const uint SPLASH_SALT_Z = 33u;
const uint SPLASH_SALT_SIZE = 34u;
const uint SPLASH_SALT_FLIP = 35u;
const uint SPLASH_SALT_OPACITY = 36u;

struct SplashClock {
    // Which time round this slot is playing: new place, size and flip each time.
    uint generation;
    // Frames since this play began, in [0, life).
    uint age;
    uint life;
};

// A splash's life in whole frames: `seconds` at the scene's step `dt`, rounded, at least one
// (at 15 frames per second a 0.3 s splash plays in 5 frames: 5 of the flipbook's 16).
uint splash_life_frames(float seconds, float dt) {
    float frames = seconds / max(dt, 1e-6);
    if (!(frames >= 1.0)) {
        return 1u;
    }
    return uint(min(frames + 0.5, 65535.0));
}

// Slot `id`'s clock at frame `frame_index`: the frame index shifted by the slot's own offset
// (so the slots do not all start together), in whole lives and frames. Integers throughout.
SplashClock splash_clock(uint id, uint frame_index, uint life) {
    uint n = max(life, 1u);
    uint offset = uint(particle_random(id, 0u, SPLASH_SALT_PHASE) * float(n)) % n;
    // frame_index + offset may wrap after 2^32 frames (four years at 30 fps): the clock then
    // restarts, which no one sees.
    uint t = frame_index + offset;
    return SplashClock(t / n, t % n, n);
}

// The flipbook frame a splash shows at its age: the one playing at the middle of the scene's
// frame, in integers (at 15 frames per second a five-frame life shows frames 1, 4, 8, 11 and
// 14). As a particle's life: the middle of that frame's sixteenth, (frame + 1/2) / 16, so the
// interpolated value the fragment stage reads is never near the edge of a frame.
float splash_frame_life(SplashClock c) {
    uint life = max(c.life, 1u);
    uint shown = min(((2u * min(c.age, life - 1u) + 1u) * SPLASH_FRAMES) / (2u * life), SPLASH_FRAMES - 1u);
    return (float(shown) + 0.5) / float(SPLASH_FRAMES);
}

// The height where rain strikes at (x, z): the top the rain-occlusion map holds there, as a
// world height (the overhead view is orthographic, straight down: depth is linear in y), or
// `ground` where the map holds nothing, and never below `ground`. The texel under the point
// itself (no 2x2 minimum as for the drops: a splash belongs to one surface).
float splash_surface_height(sampler2D occlusion, vec2 xz, float ground) {
    mat4 m = frame.overhead_view_proj;
    float a = m[1][2];
    if (!(abs(a) > 1e-12) || any(isnan(xz)) || any(isinf(xz))) {
        return ground;
    }
    vec4 clip = m * vec4(xz.x, ground, xz.y, 1.0);
    vec2 uv = clip.xy / clip.w * 0.5 + 0.5;
    if (any(lessThan(uv, vec2(0.0))) || any(greaterThan(uv, vec2(1.0)))) {
        return ground;
    }
    ivec2 size = textureSize(occlusion, 0);
    float depth = texelFetch(occlusion, clamp(ivec2(uv * vec2(size)), ivec2(0), size - 1), 0).r;
    if (!(depth < 1.0)) {
        return ground;
    }
    // depth = a y + (the rest of the row at this x, z): solve for y.
    float rest = m[0][2] * xz.x + m[2][2] * xz.y + m[3][2];
    float y = (depth - rest) / a;
    return isnan(y) || isinf(y) ? ground : max(y, ground);
}

// The flipbook's uv for billboard corner `corner` (-1..1, y up: -1 is the surface) at playing
// fraction `t` (splash_frame_life's): the frame of the 16 the fraction falls in, the corner
// mapped into its cell (the texture's first row is the top of the first frame).
vec2 splash_flipbook_uv(vec2 corner, float t) {
    uint frame_number = min(uint(clamp(t, 0.0, 1.0) * float(SPLASH_FRAMES)), SPLASH_FRAMES - 1u);
    vec2 cell = vec2(float(frame_number % SPLASH_COLUMNS), float(frame_number / SPLASH_COLUMNS));
    vec2 inside = vec2(clamp(corner.x, -1.0, 1.0) * 0.5 + 0.5, 0.5 - clamp(corner.y, -1.0, 1.0) * 0.5);
    return (cell + inside) / vec2(float(SPLASH_COLUMNS), float(SPLASH_ROWS));
}

// A splash stands upright on its surface, turned to face the camera about the vertical: its
// right is the camera's right laid flat (for a camera looking straight down, its right is
// flat already).
vec3 splash_right() {
    vec3 r = vec3(frame.view[0][0], 0.0, frame.view[2][0]);
    return dp_safe_normalize(r, vec3(1.0, 0.0, 0.0));
}
