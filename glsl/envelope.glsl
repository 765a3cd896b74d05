// The envelope's teardrop: a unit sphere stretched downwards below its equator, in object space.
// Mirrors renderer/frame/geometry.py (envelope_drop, envelope_taper), which the tests compare against.
uniform float u_stretch;

// Vertical displacement (≤ 0) of a vertex at object-space y, and its slope dD/dy.
vec2 envelope_drop(float y) {
    if (y >= 0.0) return vec2(0.0);
    if (y >= -0.5) return vec2(-2.0 * u_stretch * y * y, -4.0 * u_stretch * y);
    return vec2(-0.5 * u_stretch + 2.0 * u_stretch * (y + 0.5), 2.0 * u_stretch);
}

// Horizontal scale g(y) narrowing the lower half towards the mouth, and dg/dy.
vec2 envelope_taper(float y) {
    float t = clamp(-y, 0.0, 1.0);
    return vec2(1.0 - 0.18 * t * t, 0.36 * t);
}

vec3 deform_envelope(vec3 p) {
    float g = envelope_taper(p.y).x;
    return vec3(p.x * g, p.y + envelope_drop(p.y).x, p.z * g);
}

// Normals follow the stretch: n' = J^-T n, with J the Jacobian of deform_envelope.
vec3 deform_envelope_normal(vec3 p, vec3 n) {
    vec2 g = envelope_taper(p.y);
    float dy = 1.0 + envelope_drop(p.y).y;
    vec3 r0 = vec3(g.x, p.x * g.y, 0.0);
    vec3 r1 = vec3(0.0, dy, 0.0);
    vec3 r2 = vec3(0.0, p.z * g.y, g.x);
    return normalize(vec3(dot(cross(r1, r2), n), dot(cross(r2, r0), n), dot(cross(r0, r1), n)));
}
