#version 330 core
out vec3 v_world; out vec3 v_normal; out vec2 v_uv; out vec4 v_color; out float v_clipz; out float v_eyez;
out vec3 v_ext; out vec3 v_insc;
void main() {
    v_ext = vec3(0.0); v_insc = vec3(0.0);
    vec2 p = vec2(float((gl_VertexID & 1) * 4 - 1), float((gl_VertexID & 2) * 2 - 1));
    gl_Position = vec4(p, 1.0, 1.0);        // on the far plane: drawn only where nothing was hit
    v_world = vec3(0.0); v_normal = vec3(0.0); v_uv = vec2(0.0); v_color = vec4(1.0);
    v_clipz = 0.0; v_eyez = 0.0;
}
