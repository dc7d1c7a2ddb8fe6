// The lecture's local illumination model, shared by the built-in shaders (flat.geom,
// gouraud.vert, phong.frag). All vectors are world space and unit; they point away from
// the surface: N the normal, L towards the light, V towards the eye.
//
//     I = Ka*Ia + sum_j weight_j * C_j * ( Kd*max(N.L, 0) + Ks*spec_j )
//     Phong:       R = -L + 2(N.L)N,  spec = max(R.V, 0)^s
//     Blinn-Phong: H = normalize(L + V), spec = max(N.H, 0)^s
//     specular is 0 where N.L <= 0
//
// The switches are #defines that lightcheck puts after the #version line (0 or 1):
//   NORMALIZED_SPECULAR  Ks*(s+2)/2*lobe*max(N.L,0) (Phong), Ks*(s+8)/8*... (Blinn) | Ks*lobe
//   INVERSE_SQUARE       point and spot lights fall off as 1/d^2 | no attenuation
//   SMOOTH_SPOT          Mitsuba's falloff (1 inside the beam, linear in angle to the cutoff) | hard cone
//   CLAMP                clamp the result to [0, 1] | HDR
//   ONE_SIDED            a surface seen from behind (N.V <= 0) reflects only the ambient term
//   MAX_LIGHTS           the size of each light array

// --- the interface (docs/glsl.md) ---
uniform vec3  eye;                  // world-space eye position
uniform vec3  ambient_color;        // Ia

uniform int   directional_light_count;
uniform vec3  directional_light_direction[MAX_LIGHTS];  // unit, the direction the light travels
uniform vec3  directional_light_color[MAX_LIGHTS];

uniform int   point_light_count;
uniform vec3  point_light_position[MAX_LIGHTS];
uniform vec3  point_light_color[MAX_LIGHTS];

uniform int   spot_light_count;
uniform vec3  spot_light_position[MAX_LIGHTS];
uniform vec3  spot_light_direction[MAX_LIGHTS];  // unit axis, from the light to its target
uniform float spot_light_cutoff[MAX_LIGHTS];     // half-angle where the light ends, radians
uniform float spot_light_beam[MAX_LIGHTS];       // half-angle of full intensity, radians
uniform vec3  spot_light_color[MAX_LIGHTS];

uniform vec3  material_ka;
uniform vec3  material_kd;
uniform vec3  material_ks;
uniform float material_shininess;   // s
uniform int   material_model;       // 0 Phong, 1 Blinn-Phong, 2 glTF metallic-roughness
uniform vec3  material_base_color;  // glTF (material_model 2): base colour,
uniform float material_metallic;    //   metallic,
uniform float material_alpha;       //   alpha = roughness^2 (at least 0.045^2),
uniform float material_f0d;         //   the dielectric's f0 = ((ior - 1)/(ior + 1))^2

const float PI = 3.14159265358979;

// x^s with 0^s = 0 (GLSL's pow is undefined at x = 0)
float lobe_power(float x, float s)
{
    return x > 0.0 ? pow(x, s) : 0.0;
}

// Ks*spec for one light: Phong (R.V) or Blinn-Phong (N.H), classic or normalized
vec3 specular(vec3 N, vec3 L, vec3 V, float NdotL)
{
    float s = material_shininess;
    float cosine, normalization;
    if (material_model == 1) {
        vec3 H = L + V;
        H = dot(H, H) > 1e-30 ? normalize(H) : N;    // L = -V: H undefined, take N
        cosine = clamp(dot(N, H), 0.0, 1.0);
        normalization = (s + 8.0) / 8.0;
    } else {
        vec3 R = 2.0 * dot(N, L) * N - L;            // = reflect(-L, N)
        cosine = clamp(dot(R, V), 0.0, 1.0);
        normalization = (s + 2.0) / 2.0;
    }
    float lobe = lobe_power(cosine, s);
#if NORMALIZED_SPECULAR
    return material_ks * (normalization * lobe * max(NdotL, 0.0));
#else
    return NdotL > 0.0 ? material_ks * lobe : vec3(0.0);
#endif
}

// The glTF 2.0 metallic-roughness BRDF (the "PBR" shader; docs/physics.md), pi * f * max(N.L, 0):
//     D   = a^2 / (pi ((N.H)^2 (a^2 - 1) + 1)^2)                              (GGX)
//     Vis = 0.5 / (N.L sqrt((N.V)^2 (1 - a^2) + a^2) + N.V sqrt((N.L)^2 (1 - a^2) + a^2))
//     F(f0) = f0 + (1 - f0) (1 - |V.H|)^5                                      (Schlick)
//     f = (1 - metallic) [(1 - F(f0d)) base/pi + F(f0d) D Vis] + metallic F(base) D Vis
// zero where N.L <= 0 or N.V <= 0
vec3 gltf_direct(vec3 N, vec3 L, vec3 V, float NdotL)
{
    float NdotV = dot(N, V);
    if (NdotL <= 0.0 || NdotV <= 0.0)
        return vec3(0.0);
    vec3 H = L + V;
    H = dot(H, H) > 1e-30 ? normalize(H) : N;
    float NdotH = dot(N, H);
    float x = 1.0 - min(abs(dot(V, H)), 1.0);
    float s5 = x * x * x * x * x;
    float a2 = material_alpha * material_alpha;
    float t = NdotH * NdotH * (a2 - 1.0) + 1.0;
    float D = a2 / (PI * t * t);
    float Vis = 0.5 / (NdotL * sqrt(NdotV * NdotV * (1.0 - a2) + a2)
                       + NdotV * sqrt(NdotL * NdotL * (1.0 - a2) + a2));
    float m = material_metallic, f0d = material_f0d;
    vec3 base = material_base_color;
    float Fd = f0d + (1.0 - f0d) * s5;
    vec3 Fb = base + (1.0 - base) * s5;
    vec3 f = (1.0 - m) * ((1.0 - Fd) * base / PI + Fd * D * Vis) + m * Fb * (D * Vis);
    return f * (PI * NdotL);
}

// Kd*max(N.L, 0) + Ks*spec: what a light of unit colour reflects
vec3 direct(vec3 N, vec3 L, vec3 V)
{
    float NdotL = dot(N, L);
    if (material_model == 2)
        return gltf_direct(N, L, V, NdotL);
    return material_kd * max(NdotL, 0.0) + specular(N, L, V, NdotL);
}

float attenuation(float d)
{
#if INVERSE_SQUARE
    return 1.0 / (d * d);
#else
    return 1.0;
#endif
}

// spot falloff; cos_theta = cosine between the axis and the direction light -> point
float spot_falloff(float cos_theta, float cutoff, float beam)
{
#if SMOOTH_SPOT
    if (cos_theta <= cos(cutoff))
        return 0.0;
    if (cos_theta >= cos(beam) || cutoff <= beam)
        return 1.0;
    return (cutoff - acos(clamp(cos_theta, -1.0, 1.0))) / (cutoff - beam);
#else
    return cos_theta > cos(cutoff) ? 1.0 : 0.0;
#endif
}

// The colour at world-space point P with unit normal N, seen along unit V (towards the eye)
vec3 shade(vec3 P, vec3 N, vec3 V)
{
    vec3 color = material_ka * ambient_color;
#if ONE_SIDED
    if (dot(N, V) <= 0.0)
        return color;
#endif
    for (int i = 0; i < directional_light_count; ++i) {
        vec3 L = -directional_light_direction[i];
        color += directional_light_color[i] * direct(N, L, V);
    }
    for (int i = 0; i < point_light_count; ++i) {
        vec3 to_light = point_light_position[i] - P;
        float d = length(to_light);
        vec3 L = to_light / d;
        color += point_light_color[i] * (attenuation(d) * direct(N, L, V));
    }
    for (int i = 0; i < spot_light_count; ++i) {
        vec3 to_light = spot_light_position[i] - P;
        float d = length(to_light);
        vec3 L = to_light / d;
        float weight = attenuation(d)
                     * spot_falloff(dot(-L, spot_light_direction[i]), spot_light_cutoff[i],
                                    spot_light_beam[i]);
        color += spot_light_color[i] * (weight * direct(N, L, V));
    }
#if CLAMP
    color = clamp(color, 0.0, 1.0);
#endif
    return color;
}
