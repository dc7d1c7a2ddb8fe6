#version 330 core
// A broken Blinn-Phong vertex shader: the normals go through the model matrix
// (the lecture's "Normal Transformation Error"). Under a non-uniform scale they are
// no longer perpendicular to the surface.

in vec3 position;
in vec3 normal;

uniform mat4 model;
uniform mat4 view;
uniform mat4 projection;

out vec3 P;
out vec3 N;

void main()
{
    vec4 world = model * vec4(position, 1.0);
    P = world.xyz;
    N = normalize(mat3(model) * normal);      // wrong: should be the normal matrix
    gl_Position = projection * view * world;
}
