#version 330 core
// Box filter: output pixel (x, y) is the mean of the factor x factor block of the
// supersampled image it covers, times weight (1 / factor^2 / passes), added to the
// accumulator by blending. Mitsuba's box filter averages its samples over the same square.

uniform sampler2D supersampled;
uniform int factor;
uniform float weight;

out vec4 color;

void main()
{
    ivec2 origin = ivec2(gl_FragCoord.xy) * factor;
    vec4 sum = vec4(0.0);
    for (int j = 0; j < factor; ++j)
        for (int i = 0; i < factor; ++i)
            sum += texelFetch(supersampled, origin + ivec2(i, j), 0);
    color = sum * weight;
}
