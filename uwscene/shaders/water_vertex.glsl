uniform vec3 u_eye;
uniform int u_water;             // 0 uwsim, 1 jerlov, 2 none (disableShaders)
uniform float u_light_rate;
uniform vec3 u_diffuse;
uniform vec3 u_att;
uniform float u_surface_z;
uniform vec3 u_absorb;
uniform vec3 u_scatter;
uniform vec3 u_background;
out vec3 v_ext; out vec3 v_insc;
void water_terms(vec3 p) {
    float d = length(p - u_eye);
    float h = max(u_surface_z - p.z, 0.0);
    if (u_water == 0) {
        vec3 ext = exp(-2.0 * u_att * d);
        v_ext = u_light_rate * ext;
        v_insc = u_diffuse * (1.0 - ext * exp(-%(kd)s * h));
    } else if (u_water == 1) {
        vec3 cc = u_absorb + u_scatter;
        vec3 t = exp(-cc * d);
        v_ext = u_light_rate * exp(-cc * h) * t;
        v_insc = u_background * (1.0 - t);
    } else {
        v_ext = vec3(u_light_rate);
        v_insc = vec3(0.0);
    }
}
