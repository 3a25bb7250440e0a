"""GLSL 3.30 core sources of the strand view (see strand_gl.py for how they are fed).

Strand data lives in four RGBA32F textures, ``TEX_WIDTH`` texels wide,
element ``i`` at texel ``(i % TEX_WIDTH, i / TEX_WIDTH)``:

* ``u_points``   per vertex: xyz world position, w = arclength / strand length (0 root, 1 tip)
* ``u_tangents`` per vertex: xyz unit root-to-tip tangent, w = strand index (as float)
* ``u_strands``  per strand: r = 1 when selected (drawn highlighted), gb unused, w = width in world units
* ``u_shade``    per vertex: r = occlusion factor in [0, 1] (1 = lit), gba = linear rgb colour
  (``Strands.vertex_colors``: per-vertex colours, or each strand's colour repeated)

Each strand is a triangle strip of two GL vertices per strand vertex (all
strands in one strip, joined by repeated indices = degenerate triangles; see
``strip_indices`` in strand_gl.py). GL vertex ``k`` pulls strand vertex
``k >> 1`` and pushes it to side ``k & 1`` (-1 / +1) along
``tangent x toward-eye`` by half the ribbon width, so ribbons face the camera
and consecutive segments share their edge (one tangent per vertex).
"""

TEX_WIDTH = 2048

STRAND_VS = """
#version 330
uniform sampler2D u_points;
uniform sampler2D u_tangents;
uniform sampler2D u_strands;
uniform sampler2D u_shade;
uniform mat4 u_view;
uniform mat4 u_proj;
uniform vec2 u_viewport;
uniform float u_min_px;
uniform float u_widen;  // ribbons this many times their width (a level of detail's fewer strands)
uniform float u_taper;
uniform float u_jitter;
uniform float u_root_dark;
uniform vec3 u_light;
uniform vec3 u_fill;
uniform float u_ambient;
uniform vec4 u_spec;  // primary strength, exponent, secondary strength, exponent
uniform vec2 u_shift; // tangent shifts of the two lobes along the fibre normal
uniform vec4 u_highlight; // rgb of selected strands, how far their colour moves to it
const int TW = @TEX_WIDTH@;

out vec3 v_color;
out float v_across;

vec4 fetch(sampler2D t, int i) { return texelFetch(t, ivec2(i % TW, i / TW), 0); }

uint hash(uint x) {
    x ^= x >> 16; x *= 0x7feb352dU; x ^= x >> 15; x *= 0x846ca68bU; x ^= x >> 16;
    return x;
}
float hash01(uint x, uint salt) { return float(hash(x * 3u + salt) & 0xffffu) / 65535.0; }

float sin_angle(vec3 t, vec3 d) { float c = dot(t, d); return sqrt(max(0.0, 1.0 - c * c)); }

void main() {
    int i = gl_VertexID >> 1;
    float across = (gl_VertexID & 1) == 0 ? -1.0 : 1.0;
    vec4 p = fetch(u_points, i);
    vec4 t = fetch(u_tangents, i);
    vec4 s = fetch(u_strands, int(t.w));

    vec3 pe = (u_view * vec4(p.xyz, 1.0)).xyz;
    vec3 T = mat3(u_view) * t.xyz;
    T = length(T) > 0.0 ? normalize(T) : vec3(0.0, 1.0, 0.0);
    bool ortho = u_proj[3][3] == 1.0;
    vec3 V = ortho ? vec3(0.0, 0.0, 1.0) : normalize(-pe);
    vec3 side = cross(T, V);
    side = length(side) > 1e-5 ? normalize(side) : vec3(1.0, 0.0, 0.0);
    vec3 N = cross(side, T);  // the ribbon normal, toward the eye

    // world units per pixel at this depth: 2 w / (P11 * viewport height)
    float w_clip = ortho ? 1.0 : -pe.z;
    float wpp = 2.0 * w_clip / (u_proj[1][1] * u_viewport.y);
    float taper = 1.0 - u_taper * p.w * p.w;
    float width = max(s.w, u_min_px * wpp) * u_widen * taper;
    gl_Position = u_proj * vec4(pe + side * (0.5 * width * across), 1.0);

    // per-strand jitter (integer hash of the strand index) and darker roots
    uint id = uint(t.w);
    float bright = 1.0 + u_jitter * (2.0 * hash01(id, 0u) - 1.0);
    vec3 hue = 1.0 + 0.5 * u_jitter * (2.0 * vec3(hash01(id, 1u), hash01(id, 2u), 0.5) - 1.0);
    float root = mix(1.0 - u_root_dark, 1.0, smoothstep(0.0, 0.4, p.w));
    vec4 shade = fetch(u_shade, i);
    float occ = shade.r;
    vec3 base = shade.gba * bright * hue * root * occ;
    if (s.r > 0.5) base = mix(base, u_highlight.rgb * (0.55 + 0.45 * occ), u_highlight.a);

    // Kajiya-Kay: diffuse sin(T, L); specular sin(T', H)^e on two shifted tangents
    float diffuse = sin_angle(T, u_light) * (0.6 + 0.4 * max(dot(N, u_light), 0.0));
    float fill = 0.35 * sin_angle(T, u_fill);
    vec3 H = normalize(u_light + V);
    float s1 = pow(sin_angle(normalize(T + u_shift.x * N), H), u_spec.y);
    float s2 = pow(sin_angle(normalize(T + u_shift.y * N), H), u_spec.w);
    vec3 c = base * (u_ambient + diffuse + fill)
           + u_spec.x * s1 * vec3(1.0, 0.97, 0.92) * root * occ
           + u_spec.z * s2 * base / (0.1 + dot(base, vec3(0.3, 0.6, 0.1)));
    v_color = pow(clamp(c, 0.0, 1.0), vec3(1.0 / 2.2));
    v_across = across;
}
""".replace("@TEX_WIDTH@", str(TEX_WIDTH))

# Shading is per vertex (a ribbon is a pixel or two wide); the fragment only
# darkens toward the ribbon's edges, as a round fibre would.
STRAND_FS = """
#version 330
in vec3 v_color;
in float v_across;
out vec4 f_color;
void main() {
    f_color = vec4(v_color * (1.0 - 0.25 * v_across * v_across), 1.0);
}
"""

BUST_VS = """
#version 330
uniform mat4 u_view;
uniform mat4 u_proj;
in vec3 in_pos;
in vec3 in_normal;
out vec3 v_pos;
out vec3 v_normal;
void main() {
    vec4 pe = u_view * vec4(in_pos, 1.0);
    v_pos = pe.xyz;
    v_normal = mat3(u_view) * in_normal;
    gl_Position = u_proj * pe;
}
"""

BUST_FS = """
#version 330
uniform vec3 u_light;
uniform vec3 u_fill;
uniform vec3 u_color;
uniform float u_ortho;
in vec3 v_pos;
in vec3 v_normal;
out vec4 f_color;
void main() {
    vec3 N = normalize(v_normal);
    vec3 V = u_ortho > 0.5 ? vec3(0.0, 0.0, 1.0) : normalize(-v_pos);
    if (dot(N, V) < 0.0) N = -N;
    float lambert = max(dot(N, u_light), 0.0) + 0.3 * max(dot(N, u_fill), 0.0);
    float rim = pow(1.0 - max(dot(N, V), 0.0), 3.0);
    vec3 c = u_color * (0.12 + 0.9 * lambert) + 0.25 * rim * vec3(0.8, 0.85, 1.0);
    f_color = vec4(pow(clamp(c, 0.0, 1.0), vec3(1.0 / 2.2)), 1.0);
}
"""
