#version 330 core
// A user's own "PBR" fragment shader: the glTF 2.0 metallic-roughness BRDF, per pixel.
//   D   = a^2 / (pi ((N.H)^2 (a^2 - 1) + 1)^2)                        (GGX, a = roughness^2)
//   Vis = 0.5 / (N.L sqrt((N.V)^2 (1 - a^2) + a^2) + N.V sqrt((N.L)^2 (1 - a^2) + a^2))
//   F(f0) = f0 + (1 - f0) (1 - V.H)^5                                 (Schlick)
//   f = (1 - m) [(1 - F(f0d)) base/pi + F(f0d) D Vis] + m F(base) D Vis
// A delta light of colour C gives pi f N.L C (lightcheck's scale: docs/physics.md), a point
// light falls off as 1/d^2. No ambient term here: the exact one needs tabulated integrals.

in vec3 P;
in vec3 N;

uniform vec3 eye;

uniform int directional_light_count;
uniform vec3 directional_light_direction[8];
uniform vec3 directional_light_color[8];

uniform int point_light_count;
uniform vec3 point_light_position[8];
uniform vec3 point_light_color[8];

uniform vec3 material_base_color;
uniform float material_metallic;
uniform float material_alpha;   // roughness^2, at least 0.045^2
uniform float material_f0d;     // ((ior - 1)/(ior + 1))^2

out vec4 color;

const float PI = 3.14159265358979;

vec3 schlick(vec3 f0, float v_dot_h)
{
    float w = pow(1.0 - v_dot_h, 5.0);
    return f0 + (vec3(1.0) - f0) * w;
}

vec3 gltf(vec3 n, vec3 l, vec3 v, vec3 light_color)
{
    float n_dot_l = dot(n, l);
    float n_dot_v = dot(n, v);
    if (n_dot_l <= 0.0 || n_dot_v <= 0.0)
        return vec3(0.0);                      // one-sided, like the reference's BSDF
    vec3 h = normalize(l + v);
    float n_dot_h = max(dot(n, h), 0.0);
    float v_dot_h = clamp(dot(v, h), 0.0, 1.0);
    float a2 = material_alpha * material_alpha;
    float d = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0;
    float D = a2 / (PI * d * d);
    float vis = 0.5 / (n_dot_l * sqrt(n_dot_v * n_dot_v * (1.0 - a2) + a2)
                       + n_dot_v * sqrt(n_dot_l * n_dot_l * (1.0 - a2) + a2));
    vec3 base = material_base_color;
    vec3 f_dielectric = schlick(vec3(material_f0d), v_dot_h);
    vec3 f_metal = schlick(base, v_dot_h);
    vec3 dielectric = (vec3(1.0) - f_dielectric) * base / PI + f_dielectric * D * vis;
    vec3 metal = f_metal * D * vis;
    vec3 f = mix(dielectric, metal, material_metallic);
    return PI * f * n_dot_l * light_color;
}

void main()
{
    vec3 n = normalize(N);
    vec3 v = normalize(eye - P);
    vec3 result = vec3(0.0);
    for (int i = 0; i < directional_light_count; i++)
        result += gltf(n, -directional_light_direction[i], v, directional_light_color[i]);
    for (int i = 0; i < point_light_count; i++) {
        vec3 to_light = point_light_position[i] - P;
        float d2 = dot(to_light, to_light);
        result += gltf(n, to_light / sqrt(d2), v, point_light_color[i]) / d2;
    }
    color = vec4(result, 1.0);                 // HDR: no clamp (the physical preset)
}
