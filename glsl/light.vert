// A full-screen triangle at the depth of the kind of surface its light pass shades (LIGHT_PASS).
#include "gbuffer.glsl"
void main() {
    vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2) * 2.0 - 1.0;
    gl_Position = vec4(p, 2.0 * SURFACE_DEPTH(LIGHT_PASS) - 1.0, 1.0);
}
