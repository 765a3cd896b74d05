// The share of the sun's disc a fairy chimney leaves a point, in closed form: the chimney is a
// column (its silhouette's mean radius) up to its top. Seen from P it is a band of the sky from
// the horizon up to its top: it hides the disc's share inside the band's width times its share
// below the top (the disc taken as separable: its penumbra's profile across and up). Read by the
// land's bake (chimney_light.frag, P on the ground) and by the chimneys' own shading
// (chimney_shadows.glsl, P on a chimney): one form, so the two agree.
#define PI 3.14159265

// The share of the sun's disc (angular `radius`, centred at 0) that lies below t.
float disc_below(float t, float radius) {
    float x = clamp(t / radius, -1.0, 1.0);
    return 0.5 + (x * sqrt(1.0 - x * x) + asin(x)) / PI;
}

// What column c (x, z of its axis, y of its top, its radius) leaves of the sun (towards it:
// `towards_sun`, unit) at P.
float column_sun(vec4 c, vec3 P, vec3 towards_sun, float radius) {
    vec2 q = c.xy - P.xz;
    float level = length(towards_sun.xz);
    vec2 towards = towards_sun.xz / max(level, 1e-9);
    float elevation = atan(towards_sun.y, level);
    float ahead = dot(q, towards), aside = q.y * towards.x - q.x * towards.y;
    float far = max(ahead, c.w);
    float centre = atan(aside, far), half_width = atan(c.w, far);
    float across = disc_below(centre + half_width, radius) - disc_below(centre - half_width, radius);
    float below = disc_below(atan(c.z - P.y, far) - elevation, radius);
    return 1.0 - float(ahead > c.w && level > 1e-9) * across * below;
}
