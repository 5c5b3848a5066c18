#version 330 core
layout(location=0) in vec3 a_unit;          // seeded uniform in [0,1)^3
uniform mat4 u_view;
uniform mat4 u_proj;
uniform vec3 u_drift;                       // current * time (m, world)
uniform float u_box;
uniform float u_size;                       // particle diameter (m)
uniform float u_px_per_m;                   // pixels per metre at unit depth
out vec3 v_world; out vec3 v_normal; out vec2 v_uv; out vec4 v_color; out float v_clipz; out float v_eyez;
out float v_alpha;

#include "water_vertex.glsl"

void main() {
    // world-fixed periodic lattice of particles, wrapped into the cube around the eye: parallax
    // is exact and the cube never empties when the camera moves
    vec3 lo = u_eye - 0.5 * u_box;
    vec3 w = lo + mod(a_unit * u_box + u_drift - lo, u_box);
    vec4 e = u_view * vec4(w, 1.0);
    gl_Position = u_proj * e;
    float px = u_size * u_px_per_m / max(-e.z, 1e-3);
    gl_PointSize = max(px, 1.0);
    v_alpha = (w.z > u_surface_z) ? 0.0 : min(px * px, 1.0);   // sub-pixel: coverage as alpha
    v_world = w; v_normal = vec3(0.0, 0.0, 1.0); v_uv = vec2(0.0); v_color = vec4(1.0);
    v_clipz = gl_Position.z; v_eyez = e.z;
    water_terms(w);
}
