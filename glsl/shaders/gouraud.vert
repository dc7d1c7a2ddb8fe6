#version 330 core
// Gouraud shading, vertex stage: every vertex lit; the colours are interpolated.
//     P = M p,  N = normalize((M^T)^-1 n),  V = normalize(eye - P),  I_v = shade(P, N, V)

#include "lighting.glsl"

in vec3 position;
in vec3 normal;

uniform mat4 model;
uniform mat3 normal_matrix;
uniform mat4 view;
uniform mat4 projection;

out vec3 vertex_color;

void main()
{
    vec4 P = model * vec4(position, 1.0);
    vec3 N = normalize(normal_matrix * normal);
    vec3 V = normalize(eye - P.xyz);
    vertex_color = shade(P.xyz, N, V);
    gl_Position = projection * view * P;
}
