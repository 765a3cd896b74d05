// The Phong reflection model for one light, and the lights' falloff.

struct Material {
    vec3 albedo;      // linear
    float specular;   // k_s
    float shininess;
};

// One light's Phong contribution: diffuse + specular, in the light's colour.
vec3 phong(vec3 N, vec3 V, vec3 L_incident, vec3 light, Material m) {
    vec3 to_light = -L_incident;
    float n_dot_l = dot(N, to_light);
    if (n_dot_l <= 0.0) return vec3(0.0);
    vec3 R = reflect(L_incident, N);
    float spec = pow(max(dot(R, V), 0.0), m.shininess);
    return light * (m.albedo * n_dot_l + m.specular * spec);
}

// Smooth inverse-square falloff that reaches exactly 0 at the light's range.
float attenuation(float dist, float range, float falloff) {
    float ratio = dist / range;
    float window = clamp(1.0 - ratio * ratio * ratio * ratio, 0.0, 1.0);
    return window * window / (1.0 + (dist * dist) / (falloff * falloff));
}

