// Each pixel's kind of surface as its depth (SURFACE_DEPTH), for the light passes' depth test.
#include "gbuffer.glsl"
uniform sampler2D u_gbuffer_position;

void main() {
    gl_FragDepth = SURFACE_DEPTH(texelFetch(u_gbuffer_position, ivec2(gl_FragCoord.xy), 0).w);
}
