// The Phong reflection model for one light, and the lights' falloff.
#include "power.glsl"

struct Material {
    vec3 albedo;      // linear
    float specular;   // k_s
    int shininess;    // a whole exponent (see power.glsl): the highlight is a few multiplications
};

// One light's Phong terms before colours: (diffuse, specular) = (N·L, (R·V)^n), both 0 where the
// light is behind the surface. R = reflect(L, N) = L - 2 (N·L) N, so R·V = L·V + 2 (N·-L)(N·V)
// without forming R.
vec2 phong_terms(vec3 N, vec3 V, vec3 L_incident, Material m) {
    float n_dot_l = -dot(N, L_incident);
    float facing = float(n_dot_l > 0.0);  // a multiply, not a branch: SIMD lanes run both ways
    float r_dot_v = dot(L_incident, V) + 2.0 * n_dot_l * dot(N, V);
    return facing * vec2(n_dot_l, whole_power(max(r_dot_v, 0.0), m.shininess));
}

// One light's Phong contribution: diffuse + specular, in the light's colour.
vec3 phong(vec3 N, vec3 V, vec3 L_incident, vec3 light, Material m) {
    vec2 terms = phong_terms(N, V, L_incident, m);
    return light * (m.albedo * terms.x + m.specular * terms.y);
}

// Smooth inverse-square falloff that reaches exactly 0 at the light's range:
// (1 - (d/range)^4)^2 / (1 + (d/falloff)^2), taken in squared distances so that a light costs
// no square root or division here (the light table holds 1/range² and 1/falloff²).
float attenuation(float dist2, float inv_range2, float inv_falloff2) {
    float x = dist2 * inv_range2;
    float window = clamp(1.0 - x * x, 0.0, 1.0);
    return window * window / (1.0 + dist2 * inv_falloff2);
}
