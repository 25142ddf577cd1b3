// water_ripples: the ripple lattice of section 3.7 (2-D wave equation z_tt + g z_t = c^2 lap z).
//
// inputs:  a storage image holding the lattice (r = height z, g = velocity v, or the previous
//          height for leapfrog), its size `n` in cells, a lattice coordinate; drop records.
// outputs: ripple_height (boundary-aware fetch), ripple_laplacian (5-point, in cells^-2),
//          ripple_neighbour_sum, ripple_splat (one raindrop's damped-sine profile).
// units:   heights in world units, time in seconds, lattice spacing 1 cell (the host folds the
//          spacing dx into k = c^2 / dx^2, per second squared).
// range:   boundaries, by the BOUNDARY axis of the including material:
//          reflective: the cell beyond the edge mirrors the edge cell (zero normal slope,
//                      waves bounce back; mass is conserved). Eigenmodes cos(pi m (i + 1/2) / n).
//          clamped:    the cell beyond the edge is held at height 0 (a drum skin fixed at its
//                      rim). Eigenmodes sin(pi m (i + 1) / (n + 1)).
//          Every function is finite for finite inputs; the host's stability planner
//          (dsl/src/stability.rs, the `wave_equation` check) keeps r = c dt / dx stable.

// Whether `p` is a cell of a lattice of `n` cells.
bool ripple_inside(ivec2 p, ivec2 n) {
    return all(greaterThanEqual(p, ivec2(0))) && all(lessThan(p, n));
}

// The height (red channel) of image `img` at `p`, which may be one cell outside the lattice.
// Macros rather than functions: GLSL cannot pass a storage image with its format as an argument.
#if BOUNDARY == BOUNDARY_CLAMPED
#define ripple_height(img, p, n) (ripple_inside((p), (n)) ? imageLoad(img, (p)).r : 0.0)
#else
#define ripple_height(img, p, n) imageLoad(img, clamp((p), ivec2(0), (n) - 1)).r
#endif

// The sum of the four edge neighbours' heights.
#define ripple_neighbour_sum(img, p, n) \
    (ripple_height(img, (p) + ivec2(1, 0), n) + ripple_height(img, (p) - ivec2(1, 0), n) \
   + ripple_height(img, (p) + ivec2(0, 1), n) + ripple_height(img, (p) - ivec2(0, 1), n))

// The 5-point Laplacian in cells^-2: neighbours - 4 * centre.
#define ripple_laplacian(img, p, n, centre) (ripple_neighbour_sum(img, p, n) - 4.0 * (centre))

// One raindrop's splat at distance `d` cells from its centre: a damped sine (a cosine, so the
// centre is a crest) of `wavelength` cells decaying over `decay` cells, windowed smoothly to 0 at
// `radius`, times the drop's mass. The profile is what Figure 25's concentric rings start from.
float ripple_splat(float d, float mass, float radius, float wavelength, float decay) {
    if (!(d < radius)) {
        return 0.0;
    }
    float t = d / max(radius, 1e-6);
    float window = (1.0 - t * t) * (1.0 - t * t);
    return mass * window * exp(-d / max(decay, 1e-6)) * cos(6.28318530718 * d / max(wavelength, 1e-6));
}
