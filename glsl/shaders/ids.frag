#version 330 core
// Object ids for the silhouette band: (index + 1) in red, 0 is the background.

uniform float object_id;

out vec4 color;

void main()
{
    color = vec4(object_id, 0.0, 0.0, 1.0);
}
