// rain: the raindrop particles of the ToyShop chapter (section 3.6.2): the box of rain kept
// around the camera, each drop's fall under gravity, wind and drag, the camera-facing streak a
// drop draws in one shutter time, and how a streak is shaded (Fresnel-driven opacity, light
// scattered from the lamps and the sky, the Hollywood "milk" bias).
//
// inputs:  the camera position, the box's half-extents and the ground height (volume); a
//          drop's index (its fixed size and drag, from particles.glsl's counter-based hash),
//          wind and drag rate k (fall); a drop's head position, velocity, radius and the
//          shutter time (streak); a billboard corner, a world position and the artist's
//          shading parameters (shading); frame.camera_pos, frame.proj, frame.viewport,
//          frame.sun_* and frame.point_lights (lights); frame.lightning (flash opacity);
//          frame.overhead_view_proj and the rain-occlusion depth map (occlusion); the lit scene
//          before the drops, a fragment position and frame.hdr (refraction).
// outputs: RAIN_GRAVITY, RAIN_MIN_HALF_WIDTH_PIXELS, struct RainVolume, rain_volume,
//          rain_wrap, rain_finite, RAIN_OCCLUSION_BIAS, rain_occluded, rain_drop_radius,
//          rain_drop_drag, rain_terminal_velocity,
//          rain_pixel_size, struct RainStreak, rain_streak, rain_streak_shape,
//          rain_streak_fresnel, rain_volume_fade, rain_scatter_phase, rain_light_spread,
//          rain_lights, rain_lightning_opacity, rain_refracted, rain_streak_layer, rain_milk.
// units:   metres, seconds, m/s; k in 1/s; radiance linear HDR in the lightmaps' units (the
//          lights' colour times intensity); pixels of the frame's viewport.
// range:   the box is never empty: its floor is the higher of the ground and the camera's
//          height minus the half-height, its top at least 1 mm above the floor. rain_wrap
//          returns a point inside [low, high) for any finite input. k is clamped to at least
//          1e-3 / s (a terminal velocity must exist; 1e-3 falls at 9.8 km/s), so the terminal
//          velocity wind + g / k is finite; the drag update itself is particles.glsl's exact
//          exponential, stable for any k dt. For a drop of positive radius rain_streak never
//          returns a zero or non-finite half-extent: a drop seen along its motion (or with zero
//          velocity or shutter) is a round billboard of its radius, and a drop thinner than
//          RAIN_MIN_HALF_WIDTH_PIXELS is drawn that wide with a coverage below 1, by which the
//          material makes it fainter; radius 0 is an unborn drop and draws nothing.
//          rain_occluded is false outside the overhead view (beside or above the scene's
//          bounds) and for a non-finite point. Shading
//          outputs are >= 0 and finite, opacities in [0, 1].

#include "math.glsl"
#include "particles.glsl"
#include "fresnel.glsl"
#include "lightning.glsl"

// Standard gravity, world y up.
const vec3 RAIN_GRAVITY = vec3(0.0, -9.81, 0.0);

// Streaks narrower than this (in pixels, each side of the axis) shimmer as the rasteriser
// samples them on and off; they are widened to it and faded by the same ratio instead.
const float RAIN_MIN_HALF_WIDTH_PIXELS = 0.75;

// The salts of the drops' random numbers: one per independent choice.
const uint RAIN_SALT_SIZE = 11u;
const uint RAIN_SALT_BIRTH_X = 12u;
const uint RAIN_SALT_BIRTH_Y = 13u;
const uint RAIN_SALT_BIRTH_Z = 14u;
const uint RAIN_SALT_RESPAWN_X = 15u;
const uint RAIN_SALT_RESPAWN_Z = 16u;
const uint RAIN_SALT_SHELTER_X = 18u;
const uint RAIN_SALT_SHELTER_Z = 19u;

// How far below an occluder's top surface a drop must be to count as under it, metres: more
// than the depth map's rounding (d32f: far below a millimetre), and less than the thinnest
// occluder, so a drop that has just passed through a 2 cm awning is caught the frame it does
// (with 5 cm, 0.2 % of the drops crossing one slipped out under its downwind edge:
// `downpour report accuracy`, tunnelling). Over a sloped surface the conservative 2x2 lookup
// may recycle a drop a few centimetres before it lands, which no one sees.
const float RAIN_OCCLUSION_BIAS = 0.01;

// The box of rain around the camera: drops live in [low, high).
struct RainVolume {
    vec3 low;
    vec3 high;
};

// The box centred on the camera horizontally with half-extents `half_extent`, from the ground
// (or the camera's height minus the half-height, whichever is higher) up to the camera's height
// plus the half-height. Negative extents count as their magnitude.
RainVolume rain_volume(vec3 camera, vec3 half_extent, float ground) {
    vec3 h = max(abs(half_extent), vec3(1e-3));
    RainVolume box;
    box.low = camera - h;
    box.high = camera + h;
    box.low.y = max(box.low.y, ground);
    box.high.y = max(box.high.y, box.low.y + 1e-3);
    return box;
}

// Periodic wrap into [low, high): a drop that leaves one side enters at the other, with the
// same phase, so the density stays uniform under wind and camera motion.
vec2 rain_wrap(vec2 x, vec2 low, vec2 high) {
    vec2 size = max(high - low, vec2(1e-3));
    return low + mod(x - low, size);
}

bool rain_finite(vec3 v) {
    return !(any(isnan(v)) || any(isinf(v)));
}

// Whether `world_pos` is under something: its depth in the overhead view (orthographic, straight
// down: frame.overhead_view_proj, depth 0 at the top of the scene, 1 at its bottom) is greater
// than what the rain-occlusion map `occlusion` holds there, by more than RAIN_OCCLUSION_BIAS.
// The map's uv is NDC * 0.5 + 0.5 (the projection flips y as every view's does, so the rows
// match the rasterised map's). Conservative at edges: the nearest 2x2 texels, the highest of
// them counts, so a drop half a texel beside an awning's edge is under it too. The ground is
// below every drop (they are recycled when they reach it), so it never occludes.
bool rain_occluded(sampler2D occlusion, vec3 world_pos) {
    vec4 clip = frame.overhead_view_proj * vec4(world_pos, 1.0);
    if (!(abs(clip.w) > 1e-6) || !rain_finite(clip.xyz)) {
        return false;
    }
    vec3 ndc = clip.xyz / clip.w;
    vec2 uv = ndc.xy * 0.5 + 0.5;
    if (any(lessThan(uv, vec2(0.0))) || any(greaterThan(uv, vec2(1.0))) || ndc.z <= 0.0) {
        return false;
    }
    ivec2 size = textureSize(occlusion, 0);
    ivec2 base = ivec2(floor(uv * vec2(size) - 0.5));
    float top = 1.0;
    for (int j = 0; j < 2; ++j) {
        for (int i = 0; i < 2; ++i) {
            ivec2 t = clamp(base + ivec2(i, j), ivec2(0), size - 1);
            top = min(top, texelFetch(occlusion, t, 0).r);
        }
    }
    // World metres to depth units: the view looks along -y, so depth changes by
    // |d ndc.z / d y| per metre.
    float bias = RAIN_OCCLUSION_BIAS * abs(frame.overhead_view_proj[1][2]);
    return ndc.z > top + bias;
}

// A drop's radius: `mean` times a factor in [0.6, 1.4) that belongs to the drop (its index
// alone: a drop keeps its size when it is recycled).
float rain_drop_radius(uint id, float mean) {
    return max(mean, 0.0) * (0.6 + 0.8 * particle_random(id, 0u, RAIN_SALT_SIZE));
}

// A drop's drag rate: larger drops feel relatively less drag, so they fall faster (linear drag
// has terminal speed g / k). `k` is the rate of a drop of mean size.
float rain_drop_drag(uint id, float k) {
    float relative_size = 0.6 + 0.8 * particle_random(id, 0u, RAIN_SALT_SIZE);
    return max(k, 1e-3) / relative_size;
}

// Where drag dv/dt = g + k (wind - v) takes a drop: the wind plus the still-air terminal
// velocity g / k. In the form particles.glsl integrates, dv/dt = k (terminal - v).
vec3 rain_terminal_velocity(vec3 wind, float k) {
    return wind + RAIN_GRAVITY / max(k, 1e-3);
}

// The world size of one pixel at `distance` from the eye (perspective: 2 d tan(fov/2) / height).
float rain_pixel_size(float distance) {
    float focal = max(abs(frame.proj[1][1]), 1e-6);
    return 2.0 * max(distance, 0.0) * max(frame.viewport.w, 0.0) / focal;
}

// A camera-facing streak: centre and half-extents for ParticleVertex (`up` along the streak,
// from its tail at corner.y = -1 to the drop's head at +1; `right` across it), and the
// fraction of its drawn width the drop covers.
struct RainStreak {
    vec3 center;
    vec3 right;
    vec3 up;
    float coverage;
};

// The quad a drop at `head` moving at `velocity` sweeps while the shutter is open for
// `shutter` seconds: the motion's part across the line of sight sets the direction and length
// on screen (its part along the line of sight only changes the depth), the tail lies where the
// drop was when the shutter opened. The width is the drop's diameter, at least
// 2 * RAIN_MIN_HALF_WIDTH_PIXELS; `coverage` is 1 for a drop that wide or wider, and the
// fraction of the widened width it covers otherwise, which keeps a far drop's light the same
// however many pixels it is spread over.
RainStreak rain_streak(vec3 head, vec3 velocity, float radius, float shutter) {
    if (!(radius > 0.0)) {
        // particles.glsl: a half-size of 0 draws nothing (an unborn drop).
        return RainStreak(head, vec3(0.0), vec3(0.0), 0.0);
    }
    vec3 to_eye = frame.camera_pos.xyz - head;
    float distance = length(to_eye);
    vec3 camera_right = vec3(frame.view[0][0], frame.view[1][0], frame.view[2][0]);
    vec3 camera_up = vec3(frame.view[0][1], frame.view[1][1], frame.view[2][1]);
    vec3 sight = dp_safe_normalize(to_eye, cross(camera_right, camera_up));
    vec3 trail = velocity * max(shutter, 0.0);
    if (!rain_finite(trail)) {
        trail = vec3(0.0);
    }
    vec3 across = trail - dot(trail, sight) * sight;
    float len = length(across);
    vec3 axis = len > 1e-6 ? across / len : camera_up;
    vec3 side = dp_safe_normalize(cross(axis, sight), camera_right);
    float half_width = max(radius, RAIN_MIN_HALF_WIDTH_PIXELS * rain_pixel_size(distance));
    RainStreak s;
    s.center = head - 0.5 * trail;
    s.right = side * half_width;
    s.up = axis * (0.5 * len + half_width);
    s.coverage = saturate(safe_div(radius, half_width));
    return s;
}

// The streak's shape over the billboard: a soft edge across (corner.x) and both ends tapered
// (corner.y), the pre-blurred drop of Figure 21 without a texture. 0 outside the unit square.
float rain_streak_shape(vec2 corner) {
    float across = 1.0 - smoothstep(0.55, 1.0, abs(corner.x));
    float along = 1.0 - smoothstep(0.6, 1.0, abs(corner.y));
    return across * along;
}

// Section 3.6.2's opacity: Fresnel of the drop's surface, scaled and biased by the artist's
// edge strength and bias. Across the streak the drop is a cylinder seen side-on, so the cosine
// between its normal and the view is sqrt(1 - x^2) at corner.x = x: clear in the middle,
// reflective at the silhouette.
float rain_streak_fresnel(float across, float bias, float strength) {
    float x = clamp(across, -1.0, 1.0);
    float cos_theta = sqrt(max(1.0 - x * x, 0.0));
    return saturate(bias + max(strength, 0.0) * fresnel_schlick(cos_theta, FRESNEL_F0_WATER));
}

// Fades drops out over the outer fifth of the box horizontally, so the wrap at its sides never
// shows as drops popping in or out.
float rain_volume_fade(vec3 world_pos, vec3 camera, vec3 half_extent) {
    vec2 h = max(abs(half_extent.xz), vec2(1e-3));
    vec2 r = abs(world_pos.xz - camera.xz) / h;
    return 1.0 - smoothstep(0.8, 1.0, max(r.x, r.y));
}

// Henyey-Greenstein phase with asymmetry g, normalised so the isotropic g = 0 gives 1:
// raindrops refract most light forwards, so a drop between the eye and a lamp glints and one
// beside it is dim. `cos_theta` is between the light's travel and the view ray's travel.
float rain_scatter_phase(float cos_theta, float g) {
    float gg = clamp(g, -0.95, 0.95);
    float denom = max(1.0 + gg * gg - 2.0 * gg * clamp(cos_theta, -1.0, 1.0), 1e-4);
    return (1.0 - gg * gg) / (denom * sqrt(denom));
}

// A lamp's light spreading over the sphere around it: the inverse square of the distance,
// softened over the first metre so it stays finite at the bulb (1 there, 1/2 at 1 m, 1/26 at
// 5 m). The surfaces' lights in lighting.glsl fall off with their window alone; on the drops
// the inverse square is what keeps the bright rain close around each lamp, as in Figure 22.
float rain_light_spread(float distance_squared) {
    return 1.0 / (1.0 + max(distance_squared, 0.0));
}

// What the scene's dynamic lights scatter towards the eye from a drop at `world_pos`: the
// point lights (frame.point_lights, with lighting.glsl's window (1 - (d / r)^2)^2 and
// rain_light_spread) and the shadowing light (frame.sun_*: directional, or a spot or point
// with range, cone and rain_light_spread), each through rain_scatter_phase. Unshadowed. Lights baked into the lightmaps are not in the frame
// globals and do not light the rain.
vec3 rain_lights(vec3 world_pos, vec3 eye, float g) {
    vec3 view_travel = dp_safe_normalize(eye - world_pos, vec3(0.0, 0.0, 1.0));
    vec3 sum = vec3(0.0);
    int count = clamp(frame.light_count.x, 0, 8);
    for (int i = 0; i < count; ++i) {
        vec4 pos_radius = frame.point_lights[2 * i];
        vec4 color_intensity = frame.point_lights[2 * i + 1];
        vec3 from_light = world_pos - pos_radius.xyz;
        float radius = max(pos_radius.w, 1e-4);
        float x = saturate(dot(from_light, from_light) / (radius * radius));
        float window = (1.0 - x) * (1.0 - x) * rain_light_spread(dot(from_light, from_light));
        float phase = rain_scatter_phase(dot(dp_safe_normalize(from_light, -view_travel), view_travel), g);
        sum += max(color_intensity.rgb, vec3(0.0)) * max(color_intensity.w, 0.0) * window * phase;
    }
    float sun = max(frame.sun_dir.w, 0.0);
    if (sun > 0.0) {
        vec3 travel = -dp_safe_normalize(frame.sun_dir.xyz, vec3(0.0, 1.0, 0.0));
        float falloff = 1.0;
        if (frame.sun_pos.w > 0.5) {
            vec3 from_light = world_pos - frame.sun_pos.xyz;
            float range = frame.sun_cone.z;
            if (range > 0.0) {
                float x = saturate(dot(from_light, from_light) / (range * range));
                falloff = (1.0 - x) * (1.0 - x);
            }
            falloff *= rain_light_spread(dot(from_light, from_light));
            vec3 spot_axis = travel;
            travel = dp_safe_normalize(from_light, spot_axis);
            if (frame.sun_cone.x < frame.sun_cone.y) {
                falloff *= smoothstep(frame.sun_cone.x, frame.sun_cone.y, dot(travel, spot_axis));
            }
        }
        sum += max(frame.sun_color.rgb, vec3(0.0)) * sun * falloff * rain_scatter_phase(dot(travel, view_travel), g);
    }
    return dp_sanitize(sum);
}

// Section 3.6.2: "biasing droplet transparency by 1 - 1/2 * lightning brightness", so the
// drops look like water, not chalk, in a flash. The bias is the scene's (frame.lightning.z, the
// chapter's 1/2); the brightness of both flashes counts up to 1, the chapter's range, so a
// drop keeps at least 1 - bias of its opacity (lightning.glsl's lightning_opacity lets a
// flash brighter than 1 / bias hide the rain altogether).
float rain_lightning_opacity(float alpha) {
    float flash = saturate(lightning_brightness());
    return saturate(saturate(alpha) * (1.0 - saturate(frame.lightning.z) * flash));
}

// What a drop shows of the scene behind it (section 3.6.2's refraction): `behind`, the lit scene
// as the HDR target stores it before the drops, at this fragment displaced across the streak
// as a cylinder lens would, `strength` screen heights at the drop's edges (`across` is
// corner.x, -1..1), in the frame's linear radiance (stored values over frame.hdr.x). Streaks
// are near vertical, so the displacement is along the screen's x.
vec3 rain_refracted(sampler2D behind, vec2 frag_coord, float across, float strength) {
    vec2 uv = frag_coord * frame.viewport.zw;
    float x = clamp(across, -1.0, 1.0);
    uv.x += x * abs(x) * max(strength, 0.0) * frame.viewport.y * frame.viewport.z;
    vec3 stored = texture(behind, clamp(uv, vec2(0.0), vec2(1.0))).rgb;
    return dp_sanitize(stored / max(frame.hdr.x, 1e-6));
}

// One layer of falling streaks at p = (metres across, metres along the fall), the pattern the
// light cones' rain and the misty halos scroll: a column every `spacing` metres with one
// streak at a jittered place in it, `min_dashes` to `min_dashes` + 2 streaks per `tile` metres
// at random heights, each `len` long with tapered ends and `half_width` metres each side of its
// line, brightness 0.4 to 1, shifted `shift` metres along p.y. Anti-aliased as a mip-mapped
// rain texture would be: a streak thinner than the pixel (`pixel`, its footprint at p:
// `fwidth(p)` in the fragment stage) is widened to it and dimmed by the same ratio, and where a
// pixel spans more than a column or a streak's length the layer fades to its mean. In [0, 1];
// spacing, len, half_width and tile must be positive (the callers clamp them).
float rain_streak_layer(vec2 p, vec2 pixel, float shift, float tile, float spacing, float len, float half_width,
                        float min_dashes, uint salt) {
    float column = floor(p.x / spacing);
    uint id = hash_u32(uint(mod(column, 4096.0)) ^ hash_u32(salt));
    float centre = (column + 0.2 + 0.6 * random01(id)) * spacing;
    float dashes = min_dashes + floor(2.999 * random01(hash_u32(id ^ 0x9e37u)));
    float brightness = 0.4 + 0.6 * random01(hash_u32(id ^ 0x51edu));
    float gap = tile / dashes;
    float t = fract((p.y + shift) / gap + random01(hash_u32(id ^ 0x2545u))) * gap;
    float along = smoothstep(0.0, 0.3 * len, t) * (1.0 - smoothstep(0.5 * len, len, t));
    vec2 footprint = max(abs(pixel), vec2(1e-6));
    float w = max(half_width, 0.75 * footprint.x);
    float across = saturate(1.0 - abs(p.x - centre) / w) * (half_width / w);
    // The layer's mean: a tent of area half_width per column, 0.6 len of dash per gap,
    // min_dashes + 1 dashes a tile and a brightness of 0.7 on average.
    float mean = (half_width / spacing) * (0.6 * len * (min_dashes + 1.0) / tile) * 0.7;
    float coarse = smoothstep(0.5, 2.0, max(footprint.x / spacing, footprint.y / len));
    return mix(across * along * brightness, mean, coarse);
}

// The Hollywood trick of section 3.6.1: film crews add milk so rain reads on camera. `milk`
// in [0, 1] moves the colour towards a white of its brightest channel.
vec3 rain_milk(vec3 color, float milk) {
    vec3 c = dp_sanitize(color);
    float white = max(c.r, max(c.g, c.b));
    return mix(c, vec3(white), saturate(milk));
}
