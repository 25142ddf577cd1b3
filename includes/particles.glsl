// particles: the element a `particles` pass draws, and what simulation kernels need to keep
// particles deterministic and stable.
//
// inputs:  a particle's index, the frame index and a salt (random numbers); a velocity, the
//          terminal velocity, a drag rate k and a time step (drag).
// outputs: struct Particle, particle_random, particle_drag_velocity, particle_drag_offset.
// units:   metres, seconds, m/s; k in 1/s.
// range:   Particle is 32 bytes under std430: position_size = xyz world position, w half-size
//          in world units (0 draws nothing); velocity_life = xyz velocity, w life in [0, 1)
//          (0 = not yet born: an effect's buffer starts at zero). particle_random is uniform
//          in [0, 1) and a pure function of its arguments (counter-based: no state, the same
//          on every run and GPU). The drag functions are the exact solution of
//          dv/dt = k (terminal - v) over dt, the new velocity and the distance travelled:
//          exact and stable for any k dt (stiff drag reaches terminal velocity in one step and
//          never overshoots it); k <= 0 is free flight at constant velocity.

#include "math.glsl"

struct Particle {
    vec4 position_size;
    vec4 velocity_life;
};

float particle_random(uint id, uint frame, uint salt) {
    return random01(hash_u32(id ^ hash_u32(frame ^ hash_u32(salt))));
}

// (1 - e^(-x)) / x, without the cancellation of the naive form for small x: below 0.5 its
// Taylor series to x^7 (truncation under 3e-9), above it the closed form (exp's rounding over
// x at least 0.5 stays near 1e-7).
float particle_one_minus_exp_over(float x) {
    if (x < 0.5) {
        return 1.0 - x / 2.0 * (1.0 - x / 3.0 * (1.0 - x / 4.0 * (1.0 - x / 5.0 * (1.0 - x / 6.0
            * (1.0 - x / 7.0 * (1.0 - x / 8.0))))));
    }
    return (1.0 - exp(-x)) / x;
}

vec3 particle_drag_velocity(vec3 v, vec3 terminal, float k, float dt) {
    return terminal + (v - terminal) * exp(-max(k, 0.0) * dt);
}

vec3 particle_drag_offset(vec3 v, vec3 terminal, float k, float dt) {
    float x = max(k, 0.0) * dt;
    return terminal * dt + (v - terminal) * dt * particle_one_minus_exp_over(x);
}
