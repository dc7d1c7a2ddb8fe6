#version 330 core
// Blinn-Phong, per pixel: I = Ka*Ia + sum over lights of C * (Kd*max(N.L,0) + Ks*max(N.H,0)^s)

in vec3 P;
in vec3 N;

uniform vec3 eye;
uniform vec3 ambient_color;

uniform int directional_light_count;
uniform vec3 directional_light_direction[8];
uniform vec3 directional_light_color[8];

uniform int point_light_count;
uniform vec3 point_light_position[8];
uniform vec3 point_light_color[8];

uniform vec3 material_ka;
uniform vec3 material_kd;
uniform vec3 material_ks;
uniform float material_shininess;

out vec4 color;

vec3 blinn_phong(vec3 n, vec3 l, vec3 v, vec3 light_color)
{
    float diffuse = max(dot(n, l), 0.0);
    float specular = 0.0;
    if (diffuse > 0.0) {
        vec3 h = normalize(l + v);
        specular = pow(max(dot(n, h), 0.0), material_shininess);
    }
    return light_color * (material_kd * diffuse + material_ks * specular);
}

void main()
{
    vec3 n = normalize(N);          // the interpolated normal is no longer unit
    vec3 v = normalize(eye - P);
    vec3 result = material_ka * ambient_color;
    for (int i = 0; i < directional_light_count; i++)
        result += blinn_phong(n, -directional_light_direction[i], v, directional_light_color[i]);
    for (int i = 0; i < point_light_count; i++)
        result += blinn_phong(n, normalize(point_light_position[i] - P), v, point_light_color[i]);
    color = vec4(clamp(result, 0.0, 1.0), 1.0);
}
