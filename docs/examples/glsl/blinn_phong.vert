#version 330 core
// Blinn-Phong, per pixel: the vertex shader moves everything to world space.

in vec3 position;
in vec3 normal;

uniform mat4 model;
uniform mat4 view;
uniform mat4 projection;
uniform mat3 normal_matrix;   // inverse transpose of the model matrix

out vec3 P;   // world-space position
out vec3 N;   // world-space normal

void main()
{
    vec4 world = model * vec4(position, 1.0);
    P = world.xyz;
    N = normalize(normal_matrix * normal);
    gl_Position = projection * view * world;
}
