#version 330 core
// Flat shading, vertex stage: only transforms; the face is lit in flat.geom.

in vec3 position;
in vec3 normal;

uniform mat4 model;
uniform mat3 normal_matrix;

out vec3 object_position;   // p, for the face normal from the winding
out vec3 vertex_world_position;
out vec3 vertex_world_normal;

void main()
{
    object_position = position;
    vertex_world_position = (model * vec4(position, 1.0)).xyz;
    vertex_world_normal = normalize(normal_matrix * normal);
}
