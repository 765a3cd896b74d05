// Half a step of 8-bit noise, fixed per pixel: smooth gradients (the sky, the haze) come out of
// quantisation without bands. Fragment shaders only (gl_FragCoord).
vec4 dithered(vec4 display_color) {
    float n = fract(52.9829189 * fract(dot(gl_FragCoord.xy, vec2(0.06711056, 0.00583715))));
    return vec4(display_color.rgb + (n - 0.5) / 255.0, display_color.a);
}
