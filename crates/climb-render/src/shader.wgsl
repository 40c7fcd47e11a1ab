// The one shader module of the renderer: a lit pass with shadow mapping (fs_lit, or
// fs_lit_unshadowed), overlays (fs_overlay), a
// depth-only shadow pass (vs_main without a fragment stage), and the depth camera (fs_depth)
// that writes the distance along the optical axis, in metres, as raw f32 bits into an R32Uint
// target (R32Float is not renderable on llvmpipe GL; see the wgpu notes).

struct Globals {
    clip_from_world: mat4x4<f32>,
    light_clip_from_world: mat4x4<f32>,
    // xyz: eye position, m.
    eye: vec4<f32>,
    // xyz: unit view direction (optical axis).
    forward: vec4<f32>,
    // xyz: unit direction towards the light; w: 1 when shadows are on.
    light_dir: vec4<f32>,
    // rgb: light colour; w: ambient fraction.
    light_color: vec4<f32>,
    // Board: x left edge, z bottom edge, width, height (m).
    board: vec4<f32>,
    // Hole grid: pitch, offset x, offset y (from the top-left corner), hole radius (m).
    holes: vec4<f32>,
    // x: shadow-map texel size (uv units); y: depth bias; z: floor tile size (m).
    params: vec4<f32>,
};

@group(0) @binding(0) var<uniform> g: Globals;
@group(1) @binding(0) var shadow_map: texture_depth_2d;
@group(1) @binding(1) var shadow_sampler: sampler_comparison;

struct VsIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) m0: vec4<f32>,
    @location(3) m1: vec4<f32>,
    @location(4) m2: vec4<f32>,
    @location(5) m3: vec4<f32>,
    @location(6) n0: vec4<f32>,
    @location(7) n1: vec4<f32>,
    @location(8) n2: vec4<f32>,
    @location(9) color: vec4<f32>,
    @location(10) params: vec4<f32>,
};

struct VsOut {
    // Invariant: the background and the frame drawn over it must agree on every depth.
    @builtin(position) @invariant clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
    @location(3) @interpolate(flat) material: f32,
};

// Materials (instance params.x).
const MAT_PLAIN: f32 = 0.0;
const MAT_BOARD: f32 = 1.0;
const MAT_FLOOR: f32 = 2.0;

@vertex
fn vs_main(v: VsIn) -> VsOut {
    let model = mat4x4<f32>(v.m0, v.m1, v.m2, v.m3);
    let world = model * vec4<f32>(v.position, 1.0);
    let nm = mat3x3<f32>(v.n0.xyz, v.n1.xyz, v.n2.xyz);
    var out: VsOut;
    out.clip = g.clip_from_world * world;
    out.world = world.xyz;
    out.normal = nm * v.normal;
    out.color = v.color;
    out.material = v.params.x;
    return out;
}

// A triangle over the whole target at the far plane: with depth compare Always it clears the
// depth inside the pass's scissor rectangle (a load-op clear clears all of it).
@vertex
fn vs_clear(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let xy = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(xy * 2.0 - 1.0, 1.0, 1.0);
}

// Fraction of light reaching `world` (1 = lit): one tap of the comparison sampler, which
// filters the 2 × 2 nearest texels. CPU rasterisers execute both sides of a branch, so every
// texture tap here costs every fragment: each tap more costs lavapipe about 6 ms a frame.
fn shadow_factor(world: vec3<f32>, n: vec3<f32>) -> f32 {
    let ls = g.light_clip_from_world * vec4<f32>(world + n * 0.002, 1.0);
    let p = ls.xyz / ls.w;
    let uv = vec2<f32>(p.x * 0.5 + 0.5, 0.5 - p.y * 0.5);
    let lit = textureSampleCompareLevel(shadow_map, shadow_sampler, uv, p.z - g.params.y);
    let inside = all(uv >= vec2<f32>(0.0)) && all(uv <= vec2<f32>(1.0)) && p.z <= 1.0;
    return select(1.0, lit, inside);
}

// x⁴⁸ by repeated squaring (pow costs an exp and a log per fragment on a CPU rasteriser).
fn pow48(x: f32) -> f32 {
    let x2 = x * x;
    let x4 = x2 * x2;
    let x8 = x4 * x4;
    let x16 = x8 * x8;
    return x16 * x16 * x16;
}

// Surface shading with or without shadows (`shadowed` is a constant at each call, so the
// unused path is compiled away).
fn shade(in: VsOut, shadowed: bool) -> vec4<f32> {
    // Screen-space footprint for the anti-aliased holes (derivatives must be taken in uniform
    // control flow, so first).
    let fw = fwidth(in.world);
    let footprint = max(max(fw.x, fw.y), fw.z);

    let to_eye = normalize(g.eye.xyz - in.world);
    var n = normalize(in.normal);
    // Two-sided lighting: mesh winding from files is not trusted.
    n = select(n, -n, dot(n, to_eye) < 0.0);

    // Board: drilled holes on the climbing face (normal towards −y), dark discs on the grid.
    // Computed for every fragment and selected (branches would run both sides anyway).
    let is_board = in.material == MAT_BOARD;
    let x = in.world.x - g.board.x;
    let y = (g.board.y + g.board.w) - in.world.z; // down from the top edge
    let pitch = g.holes.x;
    let cx = round((x - g.holes.y) / pitch) * pitch + g.holes.y;
    let cy = round((y - g.holes.z) / pitch) * pitch + g.holes.z;
    let r = g.holes.w;
    let on_grid = cx >= r && cx <= g.board.z - r && cy >= r && cy <= g.board.w - r;
    let d = length(vec2<f32>(x - cx, y - cy));
    let hole = (1.0 - smoothstep(r - footprint, r + footprint, d))
        * select(0.0, 1.0, is_board && on_grid && n.y < -0.5);
    // Floor: a checkerboard of square tiles.
    let t = g.params.z;
    let c = floor(in.world.x / t) + floor(in.world.y / t);
    let checker = select(1.0, select(0.82, 1.0, fract(c * 0.5) < 0.25), in.material == MAT_FLOOR);
    let base = mix(in.color.rgb * checker, vec3<f32>(0.05, 0.04, 0.03), hole);

    let l = g.light_dir.xyz;
    var shadow = 1.0;
    if shadowed {
        shadow = shadow_factor(in.world, n);
    }
    let diffuse = max(dot(n, l), 0.0) * shadow;
    let h = normalize(l + to_eye);
    let spec = pow48(max(dot(n, h), 0.0)) * 0.25 * shadow * select(1.0, 0.2, in.material == MAT_FLOOR);
    let ambient = g.light_color.w;
    let rgb = base * (ambient + (1.0 - ambient) * diffuse * g.light_color.rgb) + vec3<f32>(spec);
    return vec4<f32>(rgb, 1.0);
}

@fragment
fn fs_lit(in: VsOut) -> @location(0) vec4<f32> {
    return shade(in, true);
}

@fragment
fn fs_lit_unshadowed(in: VsOut) -> @location(0) vec4<f32> {
    return shade(in, false);
}

// Overlays are lit softly and never shadowed, so they read against anything.
@fragment
fn fs_overlay(in: VsOut) -> @location(0) vec4<f32> {
    let to_eye = normalize(g.eye.xyz - in.world);
    var n = normalize(in.normal);
    n = select(n, -n, dot(n, to_eye) < 0.0);
    let d = max(dot(n, g.light_dir.xyz), 0.0);
    return vec4<f32>(in.color.rgb * (0.55 + 0.45 * d), 1.0);
}

// Depth camera: distance along the optical axis, metres, as f32 bits (0 stays "no reading").
@fragment
fn fs_depth(in: VsOut) -> @location(0) u32 {
    return bitcast<u32>(dot(in.world - g.eye.xyz, g.forward.xyz));
}
