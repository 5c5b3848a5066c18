#version 330 core
#define MODE %(mode)d            // 0 surface, 1 particle, 2 background, 3 depth
in vec3 v_world; in vec3 v_normal; in vec2 v_uv; in vec4 v_color; in float v_clipz; in float v_eyez;
in vec3 v_ext; in vec3 v_insc;
#if MODE == 1
in float v_alpha;
#endif
#if MODE == 3
out float frag_depth;
#else
out vec4 frag;
#endif
uniform vec4 u_rgba;
uniform int u_use_vcolor;
uniform int u_has_tex;
uniform sampler2D u_tex;
uniform vec3 u_eye;
uniform int u_water;             // 0 uwsim, 1 jerlov, 2 none (disableShaders)
uniform float u_fog_density;
uniform vec3 u_fog_color;
uniform vec3 u_background;
uniform float u_noise_std;
uniform uint u_seed;
uniform int u_gray;
uniform float u_particle_grey;

const vec3 SUN = vec3(%(sun)s);

uint pcg(uint v) {
    uint s = v * 747796405u + 2891336453u;
    uint w = ((s >> ((s >> 28u) + 4u)) ^ s) * 277803737u;
    return (w >> 22u) ^ w;
}
vec3 gauss3() {                   // Box-Muller on a per-pixel, per-frame hash
    // each 32-bit hash gives two 16-bit uniforms in (0,1): tails reach 4.7 sigma, plenty here
    uint h1 = pcg(pcg(uint(gl_FragCoord.x) + 8192u * uint(gl_FragCoord.y)) ^ u_seed);
    uint h2 = pcg(h1);
    vec4 u = (vec4(uvec4(h1 & 0xFFFFu, h1 >> 16u, h2 & 0xFFFFu, h2 >> 16u)) + 0.5) * (1.0 / 65536.0);
    vec2 r = sqrt(-2.0 * log(u.xz));
    vec2 a = 6.28318530718 * u.yw;
    return vec3(r.x * cos(a.x), r.x * sin(a.x), r.y * cos(a.y));
}

vec3 lighting(vec3 albedo, vec3 n, vec3 p) {
    float ndl = dot(n, SUN);
    vec3 c = albedo * (%(amb)s + %(dif)s * max(ndl, 0.0));
    if (ndl > 0.0) {
        vec3 e = normalize(u_eye - p);
        vec3 r = reflect(-SUN, n);
        c += %(spec)s * pow(max(dot(r, e), 0.0), %(spec_exp)s);
    }
    return c;
}

vec3 water(vec3 lit, float clipz) {
    vec3 c = lit * v_ext + v_insc;
    if (u_water != 0) return c;
    float f = exp(-(u_fog_density * clipz) * (u_fog_density * clipz));
    return mix(u_fog_color, c, f);
}

vec4 finish(vec3 c, float alpha) {
    if (u_gray == 1) c = vec3(dot(c, vec3(0.299, 0.587, 0.114)));
    if (u_noise_std > 0.0) {
        vec3 g = gauss3();
        c += u_noise_std * ((u_gray == 1) ? vec3(g.x) : g);
    }
    return vec4(c, alpha);
}

void main() {
#if MODE == 3
    frag_depth = -v_eyez;
#elif MODE == 2
    frag = finish(u_background, 1.0);
#elif MODE == 1
    vec2 q = gl_PointCoord * 2.0 - 1.0;
    if (dot(q, q) > 1.0 && v_alpha >= 1.0) discard;
    if (v_alpha <= 0.0) discard;
    frag = finish(water(vec3(u_particle_grey), v_clipz), v_alpha);
#else
    vec4 a = (u_use_vcolor == 1) ? v_color : u_rgba;
    if (u_has_tex == 1) a *= texture(u_tex, v_uv);
    vec3 n = normalize(v_normal);
    frag = finish(water(lighting(a.rgb, n, v_world), v_clipz), 1.0);
#endif
}
