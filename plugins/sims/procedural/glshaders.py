"""GLSL of the rasterising renderer (`glrender.py`): one vertex shader and one fragment shader, compiled with
``GEO`` (depth, instance and room ids), ``COL`` (the colour) or both (one pass that writes all four targets).

The colour shader is `render.color_kernel` in GLSL: the same textures (the integer lattice hash in
32-bit unsigned arithmetic, which keeps the low 32 bits the numba kernel keeps), the same light and
contact shadow, the colour truncated to 8 bits as ``np.uint8`` truncates. It runs in float32 where
the kernel mixes float32 and float64, so a few pixels near a texture threshold differ by a level or more.
"""

VERTEX = """
#version 330
layout(std140) uniform Camera {  // one buffer for every program, written once a frame
    mat4 cam_from_house;
    vec4 proj;  // (2 fx / W, 2 fy / H, A, B): clip = (px x, py y, A z + B, z), camera x right, y down, z forward
    vec4 depth_range;  // (depth_min, depth_max, 0, 0) m
};
in vec3 pos;
in vec3 normal;
in vec3 albedo;
in ivec3 tex_inst;  // (texture id, instance id, room id or -2: the room of each pixel's hit point)
out float z_cam;
out vec3 p_house;
flat out vec3 n_flat;
flat out vec3 c_flat;
flat out ivec3 ti_flat;
invariant gl_Position;  // the colour pass tests against the geometry pass's depth buffer
void main() {
    vec4 pc = cam_from_house * vec4(pos, 1.0);
    z_cam = pc.z;
    p_house = pos;
    n_flat = normal;
    c_flat = albedo;
    ti_flat = tex_inst;
    // camera y (down) maps to NDC y (up), so the framebuffer's first row is the image's top row
    gl_Position = vec4(proj.x * pc.x, proj.y * pc.y, proj.z * pc.z + proj.w, pc.z);
}
"""

FRAGMENT = """
#version 330
// GEO, COL, LOOKUP and TEX are #defined per program (`glrender._program`)
uniform isampler2D room_grid;  // (rows = y metres, cols = x metres) room id per 1 m cell, -1 outside
layout(std140) uniform Camera {
    mat4 cam_from_house;
    vec4 proj;
    vec4 depth_range;
};
in float z_cam;
in vec3 p_house;
flat in vec3 n_flat;
flat in vec3 c_flat;
flat in ivec3 ti_flat;
#if GEO
layout(location = 0) out float depth_out;
layout(location = 1) out int inst_out;
layout(location = 2) out int room_out;  // room id + 1: the target is cleared to 0
#endif
#if COL
layout(location = COL_AT) out vec4 rgb_out;  // 0 alone, 3 after the geometry's three
#endif

float hash2(float ix, float iy) {
    uint h = uint(int(ix)) * 374761393u + uint(int(iy)) * 668265263u;
    h = (h ^ (h >> 13u)) * 1274126177u;
    return float((h ^ (h >> 16u)) & 0xFFFFu) / 65536.0;
}

float noise2(float a, float b) {
    float ia = floor(a), ib = floor(b);
    float fa = a - ia, fb = b - ib;
    fa = fa * fa * (3.0 - 2.0 * fa);
    fb = fb * fb * (3.0 - 2.0 * fb);
    float v0 = hash2(ia, ib) * (1.0 - fa) + hash2(ia + 1.0, ib) * fa;
    float v1 = hash2(ia, ib + 1.0) * (1.0 - fa) + hash2(ia + 1.0, ib + 1.0) * fa;
    return v0 * (1.0 - fb) + v1 * fb;
}

float texture_factor(int tex, float a, float b) {
    if (tex == 1) return 0.9 + 0.08 * sin(a * 60.0 + 5.0 * noise2(a * 2.0, b * 12.0));
    if (tex == 2) return 0.9 + 0.08 * hash2(floor(a * 180.0), floor(b * 180.0)) + 0.04 * sin(a * 320.0) * sin(b * 320.0);
    if (tex == 3) {
        float fa = a / 0.4 - floor(a / 0.4), fb = b / 0.4 - floor(b / 0.4);
        if (fa < 0.035 || fb < 0.035) return 0.62;
        return 0.93 + 0.07 * hash2(floor(a / 0.4), floor(b / 0.4));
    }
    if (tex == 4) return 0.92 + 0.08 * noise2(a * 2.5, b * 2.5) + 0.03 * (hash2(floor(a * 25.0), floor(b * 25.0)) - 0.5);
    if (tex == 5) {
        float j = floor(b / 0.15);
        float fb = b / 0.15 - j;
        float s = a / 1.2 + hash2(j, 7.0) * 3.0;
        float k = floor(s);
        if (fb < 0.05 || s - k < 0.01) return 0.68;
        return (0.82 + 0.18 * hash2(j, k)) * (0.93 + 0.07 * sin(a * 30.0 + 4.0 * noise2(a, b * 8.0)));
    }
    if (tex == 6) return 0.86 + 0.1 * hash2(floor(a * 140.0), floor(b * 140.0)) + 0.06 * noise2(a * 1.5, b * 1.5);
    if (tex == 7) return 1.0 + 0.8 * pow(max(0.0, sin(a * 2.0 + b * 3.0)), 4.0);
    if (tex == 8) return 0.9 + 0.1 * sin(b * 380.0 + a * 3.0);
    return 1.0;
}

void main() {
#if GEO
    float t = z_cam;
    depth_out = t < depth_range.x ? 0.0 : min(t, depth_range.y);
#if LOOKUP  // a triangle over cells of several rooms: the room of the hit point's cell
    ivec2 cell = ivec2(floor(p_house.x), floor(p_house.y));
    ivec2 size = textureSize(room_grid, 0);
    int room = (cell.x >= 0 && cell.y >= 0 && cell.x < size.x && cell.y < size.y) ? texelFetch(room_grid, cell, 0).r : -1;
#else  // every cell under the triangle is of one room
    int room = ti_flat.z;
#endif
    inst_out = ti_flat.y;
    room_out = room + 1;
#endif
#if COL
    vec3 n = n_flat, an = abs(n_flat);
    vec3 p = p_house;
    vec2 ab = (an.z >= an.x && an.z >= an.y) ? p.xy : (an.x >= an.y ? p.yz : p.xz);
    float f = texture_factor(TEX, ab.x, ab.y);  // TEX: defined per program (one program per texture)
    vec3 l = normalize(vec3(0.35, 0.25, 0.9));
    float light = (0.42 + 0.58 * abs(dot(n, l))) / (1.0 + 0.03 * z_cam);
    if (an.z < 0.5) light *= 0.82 + 0.18 * min(1.0, p.z / 0.25);  // soft contact shadow near the floor
    vec3 v = clamp(c_flat * f * light * 255.0, 0.0, 255.0);
    rgb_out = vec4(floor(v) / 255.0, 1.0);  // truncated, as np.uint8 truncates; the 8-bit target then stores it exactly
#endif
}
"""
