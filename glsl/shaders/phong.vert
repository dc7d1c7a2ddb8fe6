#version 330 core
// Phong shading, vertex stage: positions and normals to world space, nothing lit here.
//     P = M p,   N = normalize((M^T)^-1 n)        (renormalized after the transform)

in vec3 position;   // object space
in vec3 normal;     // object space, unit

uniform mat4 model;          // M
uniform mat3 normal_matrix;  // (M^T)^-1 of M's 3x3 part
uniform mat4 view;
uniform mat4 projection;

out vec3 world_position;     // P: affine in the triangle, so eye - P and x_light - P are exact
out vec3 world_normal;       // N, interpolated (no longer unit between vertices)

void main()
{
    vec4 P = model * vec4(position, 1.0);
    world_position = P.xyz;
    world_normal = normalize(normal_matrix * normal);
    gl_Position = projection * view * P;
}
