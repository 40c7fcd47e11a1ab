// The one shader module of the renderer: a lit pass with shadow mapping (fs_main), a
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
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
    @location(3) @interpolate(flat) material: f32,
};

// Materials (instance params.x).
const MAT_PLAIN: f32 = 0.0;
const MAT_BOARD: f32 = 1.0;
const MAT_FLOOR: f32 = 2.0;
const MAT_OVERLAY: f32 = 3.0;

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

// Fraction of light reaching `world` (1 = lit): 3 × 3 percentage-closer filtering.
fn shadow_factor(world: vec3<f32>, n: vec3<f32>) -> f32 {
    let ls = g.light_clip_from_world * vec4<f32>(world + n * 0.002, 1.0);
    let p = ls.xyz / ls.w;
    let uv = vec2<f32>(p.x * 0.5 + 0.5, 0.5 - p.y * 0.5);
    var lit = 0.0;
    for (var i = -1; i <= 1; i++) {
        for (var j = -1; j <= 1; j++) {
            let o = vec2<f32>(f32(i), f32(j)) * g.params.x;
            lit += textureSampleCompareLevel(shadow_map, shadow_sampler, uv + o, p.z - g.params.y);
        }
    }
    let inside = all(uv >= vec2<f32>(0.0)) && all(uv <= vec2<f32>(1.0)) && p.z <= 1.0;
    return select(1.0, lit / 9.0, inside);
}

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    // Screen-space footprint for anti-aliased procedural patterns (derivatives must be taken
    // in uniform control flow, so before any branch).
    let fw = fwidth(in.world);
    let footprint = max(max(fw.x, fw.y), fw.z);

    let to_eye = normalize(g.eye.xyz - in.world);
    var n = normalize(in.normal);
    // Two-sided lighting: mesh winding from files is not trusted.
    if dot(n, to_eye) < 0.0 {
        n = -n;
    }
    var base = in.color.rgb;

    if in.material == MAT_BOARD {
        // Drilled holes on the climbing face (normal towards −y): dark discs on the grid.
        let x = in.world.x - g.board.x;
        let y = (g.board.y + g.board.w) - in.world.z; // down from the top edge
        let pitch = g.holes.x;
        let cx = round((x - g.holes.y) / pitch) * pitch + g.holes.y;
        let cy = round((y - g.holes.z) / pitch) * pitch + g.holes.z;
        let r = g.holes.w;
        let inside_board = cx >= r && cx <= g.board.z - r && cy >= r && cy <= g.board.w - r;
        let d = length(vec2<f32>(x - cx, y - cy));
        let hole = (1.0 - smoothstep(r - footprint, r + footprint, d)) * select(0.0, 1.0, inside_board && n.y < -0.5);
        // Faint plywood grain along x.
        let grain = 0.04 * sin(in.world.z * 900.0 + sin(in.world.x * 40.0) * 3.0);
        base = mix(base * (1.0 + grain), vec3<f32>(0.05, 0.04, 0.03), hole);
    } else if in.material == MAT_FLOOR {
        let t = g.params.z;
        let c = floor(in.world.x / t) + floor(in.world.y / t);
        let checker = select(0.82, 1.0, fract(c * 0.5) < 0.25);
        base = base * checker;
    }

    if in.material == MAT_OVERLAY {
        // Overlays are lit softly and never shadowed, so they read against anything.
        let d = max(dot(n, g.light_dir.xyz), 0.0);
        return vec4<f32>(base * (0.55 + 0.45 * d), 1.0);
    }

    let l = g.light_dir.xyz;
    var shadow = 1.0;
    if g.light_dir.w > 0.5 {
        shadow = shadow_factor(in.world, n);
    }
    let diffuse = max(dot(n, l), 0.0) * shadow;
    let h = normalize(l + to_eye);
    let spec = pow(max(dot(n, h), 0.0), 48.0) * 0.25 * shadow * select(1.0, 0.2, in.material == MAT_FLOOR);
    let ambient = g.light_color.w;
    let rgb = base * (ambient + (1.0 - ambient) * diffuse * g.light_color.rgb) + vec3<f32>(spec);
    return vec4<f32>(rgb, 1.0);
}

// Depth camera: distance along the optical axis, metres, as f32 bits (0 stays "no reading").
@fragment
fn fs_depth(in: VsOut) -> @location(0) u32 {
    return bitcast<u32>(dot(in.world - g.eye.xyz, g.forward.xyz));
}
