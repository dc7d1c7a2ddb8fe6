#version 330 core
// Flat shading, fragment stage: the face's colour.

flat in vec3 face_color;

out vec4 color;

void main()
{
    color = vec4(face_color, 1.0);
}
