#version 330 core
// Phong shading, fragment stage: the interpolated normal renormalized, every pixel lit.
//     N = normalize(interpolated N),  V = normalize(eye - P),  L = normalize(x_light - P)
// (eye - P and x_light - P interpolated unnormalized equal these exactly: P is affine.)

#include "lighting.glsl"

in vec3 world_position;
in vec3 world_normal;

out vec4 color;              // linear RGB

void main()
{
    vec3 N = normalize(world_normal);      // renormalized after interpolation
    vec3 V = normalize(eye - world_position);
    color = vec4(shade(world_position, N, V), 1.0);
}
