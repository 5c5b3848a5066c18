#version 330 core
layout(location=0) in vec3 a_pos;
layout(location=1) in vec3 a_normal;
layout(location=2) in vec2 a_uv;
layout(location=3) in vec4 a_color;
uniform mat4 u_model;
uniform mat3 u_normal_mat;
uniform mat4 u_view;
uniform mat4 u_proj;
out vec3 v_world; out vec3 v_normal; out vec2 v_uv; out vec4 v_color; out float v_clipz; out float v_eyez;

#include "water_vertex.glsl"

void main() {
    vec4 w = u_model * vec4(a_pos, 1.0);
    vec4 e = u_view * w;
    gl_Position = u_proj * e;
    v_world = w.xyz; v_normal = u_normal_mat * a_normal; v_uv = a_uv; v_color = a_color;
    v_clipz = gl_Position.z; v_eyez = e.z;
    water_terms(w.xyz);
}
