#version 330 core
// Flat shading, per primitive: one normal per face, lit once at its centroid.
//     n_f = normalize((M^T)^-1 normalize((p1 - p0) x (p2 - p0)))      (object-space winding)
//     c_f = (P0 + P1 + P2) / 3 (the centroid),   I_f = shade(c_f, n_f, normalize(eye - c_f))
// A degenerate face (zero area) takes the mean of its vertex normals.

layout(triangles) in;
layout(triangle_strip, max_vertices = 3) out;

#include "lighting.glsl"

uniform mat3 normal_matrix;
uniform mat4 view;
uniform mat4 projection;

in vec3 object_position[];
in vec3 vertex_world_position[];
in vec3 vertex_world_normal[];

flat out vec3 face_color;

void main()
{
    vec3 edge_normal = cross(object_position[1] - object_position[0],
                             object_position[2] - object_position[0]);
    vec3 N;
    if (any(notEqual(edge_normal, vec3(0.0))))
        N = normalize(normal_matrix * normalize(edge_normal));
    else
        N = normalize(vertex_world_normal[0] + vertex_world_normal[1] + vertex_world_normal[2]);
    vec3 face_centre = (vertex_world_position[0] + vertex_world_position[1]
                     + vertex_world_position[2]) / 3.0;
    vec3 color = shade(face_centre, N, normalize(eye - face_centre));
    for (int k = 0; k < 3; ++k) {
        face_color = color;
        gl_Position = projection * view * vec4(vertex_world_position[k], 1.0);
        EmitVertex();
    }
    EndPrimitive();
}
