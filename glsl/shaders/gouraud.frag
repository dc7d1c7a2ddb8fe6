#version 330 core
// Gouraud shading, fragment stage: the interpolated vertex colour, nothing lit here.

in vec3 vertex_color;

out vec4 color;

void main()
{
    color = vec4(vertex_color, 1.0);
}
