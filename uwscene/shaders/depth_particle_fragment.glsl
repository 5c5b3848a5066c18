#version 330 core
in float v_eyez; in float v_alpha;
out float frag_depth;
void main() {
    vec2 q = gl_PointCoord * 2.0 - 1.0;
    if (v_alpha <= 0.0 || dot(q, q) > 1.0) discard;
    frag_depth = -v_eyez;
}
