// FXAA (after Timothy Lottes' FXAA 3.11, the compact "PC" variant): finds edges by luma contrast
// in the 8 neighbours and blends along them. Runs on the final display (sRGB) image.
uniform sampler2D u_image;
out vec4 f_color;

const float REDUCE_MIN = 1.0 / 128.0;
const float REDUCE_MUL = 1.0 / 8.0;
const float SPAN_MAX = 8.0;
const vec3 LUMA = vec3(0.299, 0.587, 0.114);
// Contrast below which a pixel is left alone, so textures keep their detail (FXAA 3.11's
// "quality" defaults: relative 1/8, absolute 1/16).
const float EDGE_THRESHOLD = 1.0 / 8.0;
const float EDGE_THRESHOLD_MIN = 1.0 / 16.0;

vec3 at(vec2 pixel) { return texture(u_image, pixel / vec2(textureSize(u_image, 0))).rgb; }

// A pixel's own value: fetched, not filtered (the neighbours sit on pixel centres).
vec3 texel(ivec2 pixel) {
    return texelFetch(u_image, clamp(pixel, ivec2(0), textureSize(u_image, 0) - 1), 0).rgb;
}

void main() {
    vec2 p = gl_FragCoord.xy;
    ivec2 q = ivec2(p);
    vec3 rgb_m = texel(q);
    float nw = dot(texel(q + ivec2(-1, -1)), LUMA);
    float ne = dot(texel(q + ivec2(1, -1)), LUMA);
    float sw = dot(texel(q + ivec2(-1, 1)), LUMA);
    float se = dot(texel(q + ivec2(1, 1)), LUMA);
    float m = dot(rgb_m, LUMA);
    float luma_min = min(m, min(min(nw, ne), min(sw, se)));
    float luma_max = max(m, max(max(nw, ne), max(sw, se)));
    if (luma_max - luma_min < max(EDGE_THRESHOLD_MIN, luma_max * EDGE_THRESHOLD)) {
        f_color = vec4(rgb_m, 1.0);
        return;
    }
    vec2 dir = vec2(-((nw + ne) - (sw + se)), (nw + sw) - (ne + se));
    float reduce = max((nw + ne + sw + se) * (0.25 * REDUCE_MUL), REDUCE_MIN);
    float scale = 1.0 / (min(abs(dir.x), abs(dir.y)) + reduce);
    dir = clamp(dir * scale, vec2(-SPAN_MAX), vec2(SPAN_MAX));
    vec3 a = 0.5 * (at(p + dir * (1.0 / 3.0 - 0.5)) + at(p + dir * (2.0 / 3.0 - 0.5)));
    vec3 b = a * 0.5 + 0.25 * (at(p - dir * 0.5) + at(p + dir * 0.5));
    float luma_b = dot(b, LUMA);
    f_color = vec4((luma_b < luma_min || luma_b > luma_max) ? a : b, 1.0);
}
