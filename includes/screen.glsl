// screen: from full-screen coordinates and a depth-buffer value back to the world, for
// post-processing passes that need distances (full-screen fog).
//
// inputs:  uv 0..1 across the target (origin top left, as FullscreenIn.uv), a depth-buffer
//          value (Vulkan, 0 near .. 1 far), frame.inv_view_proj, frame.camera_pos.
// outputs: world_from_depth, is_far_plane.
// units:   world units.
// range:   finite for any uv and depth: a point at infinity (w = 0, infinite far plane) is
//          pushed to 1e6 units along the view ray instead of dividing by zero.

// Depth 1 is the cleared far plane: the sky, behind every object.
bool is_far_plane(float depth) { return depth >= 1.0; }

vec3 world_from_depth(vec2 uv, float depth) {
    // Vulkan NDC: x, y in -1..1 with y down, which matches uv with origin top left.
    vec4 ndc = vec4(uv * 2.0 - 1.0, clamp(depth, 0.0, 1.0), 1.0);
    vec4 world = frame.inv_view_proj * ndc;
    if (abs(world.w) < 1e-6) {
        vec3 ray = dp_safe_normalize(world.xyz, vec3(0.0, 0.0, 1.0));
        return frame.camera_pos.xyz + ray * 1e6;
    }
    return world.xyz / world.w;
}
