//! The wgpu renderer: adapter choice, pipelines, mesh cache, off-screen targets and readback.

use std::collections::HashMap;

use climb_model::mesh::TriMesh;
use nalgebra::{Matrix4, Vector3};
use wgpu::util::DeviceExt;

use crate::RenderError;
use crate::camera::{Pinhole, light_clip_from_world};
use crate::depth::{DepthImage, KinectCamera};
use crate::frame::{
    FLOOR_TILE_M, Frame, HOLE_RADIUS_M, Instance, InstanceRaw, Material, MeshKey, board_rect_m,
};
use crate::geometry::{self, Vertex};

/// Which graphics API to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BackendPreference {
    /// Vulkan where an adapter exists (a GPU, or Mesa lavapipe), else OpenGL (Mesa llvmpipe
    /// through EGL).
    #[default]
    Auto,
    Vulkan,
    Gl,
}

impl std::str::FromStr for BackendPreference {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "auto" => Ok(BackendPreference::Auto),
            "vulkan" | "vk" => Ok(BackendPreference::Vulkan),
            "gl" | "gles" | "opengl" => Ok(BackendPreference::Gl),
            other => Err(format!(
                "unknown backend `{other}` (expected auto, vulkan or gl)"
            )),
        }
    }
}

/// How to set the renderer up.
#[derive(Debug, Clone, PartialEq)]
pub struct RendererOptions {
    pub backend: BackendPreference,
    /// Multisample count for anti-aliasing (1 or 4; 4 falls back to 1 where unsupported).
    pub msaa_samples: u32,
    /// Directional-light shadows.
    pub shadows: bool,
    /// Shadow-map edge, texels.
    pub shadow_map_px: u32,
    /// Draw the static part of single-sampled frames once and copy it under each frame (see
    /// [`Renderer::render`]); off, every frame is drawn whole (the same image, for tests).
    pub reuse_background: bool,
}

impl Default for RendererOptions {
    fn default() -> Self {
        RendererOptions {
            backend: BackendPreference::Auto,
            msaa_samples: 4,
            shadows: true,
            shadow_map_px: 1024,
            reuse_background: true,
        }
    }
}

/// The adapter the renderer runs on, for the user to see.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AdapterSummary {
    pub name: String,
    /// `Vulkan` or `Gl`.
    pub backend: String,
    /// `Cpu`, `IntegratedGpu`, `DiscreteGpu`, …
    pub device_type: String,
    pub driver: String,
}

impl std::fmt::Display for AdapterSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({}, {}", self.name, self.backend, self.device_type)?;
        if !self.driver.is_empty() {
            write!(f, ", {}", self.driver)?;
        }
        write!(f, ")")
    }
}

/// Direction the light travels (from upper left, behind the viewer, slightly from the side)
/// and its colour; the ambient fraction lights what the sun does not.
const LIGHT_TRAVEL: [f64; 3] = [0.35, 0.65, -0.68];
const LIGHT_RGB: [f32; 3] = [1.0, 0.97, 0.92];
const AMBIENT: f32 = 0.32;
/// Background colour (linear), a pale studio grey-blue.
const CLEAR_RGB: [f64; 3] = [0.60, 0.66, 0.74];
/// Shadow-map depth bias in light clip units (the light's depth range is 4 × the scene
/// radius, about 5 m: 2e-4 is 1 mm, enough against acne at 1024² without detaching shadows).
const SHADOW_BIAS: f32 = 2e-4;
/// Depth range of the render camera, m.
const NEAR_M: f64 = 0.02;
const FAR_M: f64 = 30.0;

const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
const RANGE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;

#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Globals {
    clip_from_world: [[f32; 4]; 4],
    light_clip_from_world: [[f32; 4]; 4],
    eye: [f32; 4],
    forward: [f32; 4],
    light_dir: [f32; 4],
    light_color: [f32; 4],
    board: [f32; 4],
    holes: [f32; 4],
    params: [f32; 4],
}

fn mat(m: &Matrix4<f64>) -> [[f32; 4]; 4] {
    let mut out = [[0.0f32; 4]; 4];
    for (c, col) in out.iter_mut().enumerate() {
        for (r, v) in col.iter_mut().enumerate() {
            *v = m[(r, c)] as f32;
        }
    }
    out
}

struct GpuMesh {
    buffer: wgpu::Buffer,
    /// Three indices into `buffer` per triangle ([`geometry::indexed`]).
    indices: wgpu::Buffer,
    /// Indices to draw (0: an empty mesh).
    vertices: u32,
    /// The mesh's bounding box in its own frame (corners lo, hi), for the screen region a
    /// moving instance can change.
    bounds: ([f32; 3], [f32; 3]),
}

/// What the static part of a frame (the wall, its rings, the floor) looks like from one
/// camera under one light: drawn once and copied under every frame that shares them (see
/// [`Renderer::render`]).
struct Background {
    /// What it shows: the camera, the wall, the floor, the light's clip transform.
    key: (Pinhole, Option<crate::frame::WallView>, bool, Matrix4<f64>),
    color: wgpu::Texture,
    depth: wgpu::Texture,
}

/// Off-screen targets for one image size.
struct Targets {
    size: (u32, u32),
    color_msaa: Option<wgpu::TextureView>,
    color: wgpu::Texture,
    color_view: wgpu::TextureView,
    depth: wgpu::Texture,
    depth_view: wgpu::TextureView,
    readback: wgpu::Buffer,
}

/// Targets of the depth camera (single-sampled; integer targets cannot be multisampled).
struct RangeTargets {
    size: (u32, u32),
    range: wgpu::Texture,
    range_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    readback: wgpu::Buffer,
}

/// An off-screen renderer. Create once, render many frames.
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    summary: AdapterSummary,
    samples: u32,
    shadows: bool,
    /// Whether single-sampled frames reuse their background (`RendererOptions`).
    reuse_background: bool,
    bindings: Bindings,
    pipelines: Pipelines,
    meshes: HashMap<MeshKey, GpuMesh>,
    instances: wgpu::Buffer,
    instance_capacity: usize,
    targets: Option<Targets>,
    range_targets: Option<RangeTargets>,
    /// The static part of the last single-sampled frame (see [`Renderer::render`]).
    background: Option<Background>,
    /// The sphere the light's view holds, when a caller fixes it for a sequence of frames.
    shadow_bounds: Option<(nalgebra::Point3<f64>, f64)>,
}

fn padded_row(width: u32, bytes_per_px: u32) -> u32 {
    let a = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    (width * bytes_per_px).div_ceil(a) * a
}

fn vertex_layouts() -> [wgpu::VertexBufferLayout<'static>; 2] {
    const VERTEX: [wgpu::VertexAttribute; 2] =
        wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
    const INSTANCE: [wgpu::VertexAttribute; 9] = wgpu::vertex_attr_array![
        2 => Float32x4, 3 => Float32x4, 4 => Float32x4, 5 => Float32x4,
        6 => Float32x4, 7 => Float32x4, 8 => Float32x4, 9 => Float32x4, 10 => Float32x4
    ];
    [
        wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Vertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &VERTEX,
        },
        wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<InstanceRaw>() as u64,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &INSTANCE,
        },
    ]
}

impl AdapterSummary {
    /// The summary of an adapter's info.
    fn of(info: &wgpu::AdapterInfo) -> AdapterSummary {
        AdapterSummary {
            name: info.name.clone(),
            backend: format!("{:?}", info.backend),
            device_type: format!("{:?}", info.device_type),
            driver: [info.driver.as_str(), info.driver_info.as_str()]
                .iter()
                .filter(|s| !s.is_empty())
                .copied()
                .collect::<Vec<_>>()
                .join(" "),
        }
    }
}

/// The first adapter of the backends `preference` allows, tried in order; real GPUs before
/// CPU rasterisers.
async fn choose_adapter(preference: BackendPreference) -> Result<wgpu::Adapter, RenderError> {
    let order: &[wgpu::Backends] = match preference {
        BackendPreference::Auto => &[wgpu::Backends::VULKAN, wgpu::Backends::GL],
        BackendPreference::Vulkan => &[wgpu::Backends::VULKAN],
        BackendPreference::Gl => &[wgpu::Backends::GL],
    };
    let mut tried = Vec::new();
    for &backends in order {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = backends;
        // Validation layers off: they are slow on CPU adapters and this crate's use is fixed.
        desc.flags = wgpu::InstanceFlags::empty();
        let instance = wgpu::Instance::new(desc);
        let mut adapters = instance.enumerate_adapters(backends).await;
        adapters.sort_by_key(|a| match a.get_info().device_type {
            wgpu::DeviceType::DiscreteGpu => 0,
            wgpu::DeviceType::IntegratedGpu => 1,
            wgpu::DeviceType::VirtualGpu => 2,
            wgpu::DeviceType::Cpu => 3,
            wgpu::DeviceType::Other => 4,
        });
        tried.push(format!("{backends:?}: {} adapter(s)", adapters.len()));
        if let Some(a) = adapters.into_iter().next() {
            return Ok(a);
        }
    }
    Err(RenderError::NoAdapter {
        tried: tried.join("; "),
    })
}

/// The device and queue of `adapter`, with the downlevel limits at the adapter's resolution.
async fn open_device(
    adapter: &wgpu::Adapter,
    summary: &AdapterSummary,
) -> Result<(wgpu::Device, wgpu::Queue), RenderError> {
    adapter
        .request_device(&wgpu::DeviceDescriptor {
            label: Some("climb-render"),
            required_features: wgpu::Features::empty(),
            required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
            ..Default::default()
        })
        .await
        .map_err(|e| RenderError::Device {
            adapter: summary.to_string(),
            message: e.to_string(),
        })
}

/// `want` samples where the adapter can multisample both the colour and the depth format,
/// else 1.
fn sample_count(adapter: &wgpu::Adapter, want: u32) -> u32 {
    let want = want.max(1);
    let supported = |f: wgpu::TextureFormat| {
        adapter
            .get_texture_format_features(f)
            .flags
            .sample_count_supported(want)
    };
    if want > 1 && supported(COLOR_FORMAT) && supported(DEPTH_FORMAT) {
        want
    } else {
        1
    }
}

/// The instance buffer, room for `capacity` instances.
fn instance_buffer(device: &wgpu::Device, capacity: usize) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("instances"),
        size: (capacity * std::mem::size_of::<InstanceRaw>()) as u64,
        usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// A 2-D texture of `size` texels, one mip level.
fn texture_2d(
    device: &wgpu::Device,
    label: &str,
    (width, height): (u32, u32),
    format: wgpu::TextureFormat,
    sample_count: u32,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

/// A mappable buffer for a `w` × `h` texture of 4 bytes a texel, rows padded for the copy.
fn readback_buffer(device: &wgpu::Device, label: &str, w: u32, h: u32) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: (padded_row(w, 4) * h) as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    })
}

/// A depth attachment cleared to the far plane, kept after the pass or not.
fn cleared_depth(
    view: &wgpu::TextureView,
    store: wgpu::StoreOp,
) -> wgpu::RenderPassDepthStencilAttachment<'_> {
    wgpu::RenderPassDepthStencilAttachment {
        view,
        depth_ops: Some(wgpu::Operations {
            load: wgpu::LoadOp::Clear(1.0),
            store,
        }),
        stencil_ops: None,
    }
}

/// The bind group layouts: the globals of a pass, and the shadow map with its sampler.
struct Layouts {
    globals: wgpu::BindGroupLayout,
    shadow: wgpu::BindGroupLayout,
}

impl Layouts {
    fn new(device: &wgpu::Device) -> Layouts {
        let globals = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("globals"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let shadow = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shadow map"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
                    count: None,
                },
            ],
        });
        Layouts { globals, shadow }
    }
}

/// The uniform buffers and the shadow map, with the bind groups that show them to the shaders.
struct Bindings {
    /// Globals of the camera's passes.
    globals_main: wgpu::Buffer,
    /// Globals of the shadow pass (the light's clip transform as the camera's).
    globals_light: wgpu::Buffer,
    bg_main: wgpu::BindGroup,
    bg_light: wgpu::BindGroup,
    bg_shadow: wgpu::BindGroup,
    shadow_view: wgpu::TextureView,
    /// Shadow-map edge, texels.
    shadow_px: u32,
}

impl Bindings {
    /// The buffers and a shadow map of `shadow_map_px` texels a side (clamped to 256 and the
    /// device's largest texture).
    fn new(device: &wgpu::Device, layouts: &Layouts, shadow_map_px: u32) -> Bindings {
        let make_globals = |label| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: std::mem::size_of::<Globals>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let globals_main = make_globals("globals main");
        let globals_light = make_globals("globals light");
        let bind_globals = |buf: &wgpu::Buffer| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("globals"),
                layout: &layouts.globals,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: buf.as_entire_binding(),
                }],
            })
        };
        let bg_main = bind_globals(&globals_main);
        let bg_light = bind_globals(&globals_light);

        let shadow_px = shadow_map_px.clamp(256, device.limits().max_texture_dimension_2d);
        let shadow_tex = texture_2d(
            device,
            "shadow map",
            (shadow_px, shadow_px),
            DEPTH_FORMAT,
            1,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let shadow_view = shadow_tex.create_view(&wgpu::TextureViewDescriptor::default());
        let shadow_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("shadow sampler"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            compare: Some(wgpu::CompareFunction::LessEqual),
            ..Default::default()
        });
        let bg_shadow = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadow map"),
            layout: &layouts.shadow,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&shadow_view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&shadow_sampler),
                },
            ],
        });
        Bindings {
            globals_main,
            globals_light,
            bg_main,
            bg_light,
            bg_shadow,
            shadow_view,
            shadow_px,
        }
    }
}

/// Two builds of one pipeline: for meshes of trusted winding (back faces culled), and for the
/// others.
type PipelinePair = (wgpu::RenderPipeline, wgpu::RenderPipeline);

/// The renderer's pipelines.
struct Pipelines {
    /// The robot and the board, shadowed where shadows are on.
    lit: PipelinePair,
    /// For the floor, which receives no shadows (see `Renderer::render`).
    lit_unshadowed: PipelinePair,
    /// `lit` passing equal depths too: the static scene drawn again over its own copy, where
    /// the robot's shadow may fall.
    reshade: PipelinePair,
    /// Overlays, drawn over everything.
    overlay: PipelinePair,
    /// The light's depth-only pass into the shadow map.
    shadow: PipelinePair,
    /// The far plane written over the shadow map inside a scissor rectangle (`vs_clear`).
    shadow_clear: wgpu::RenderPipeline,
    /// The depth camera's range pass.
    range: PipelinePair,
}

/// What sets one of the renderer's pipelines apart from the others.
#[derive(Clone, Copy)]
struct PipelineSpec<'a> {
    label: &'a str,
    layout: &'a wgpu::PipelineLayout,
    /// The fragment entry point and its target's format; `None` for a depth-only pass.
    fragment: Option<(&'a str, wgpu::TextureFormat)>,
    depth_write: bool,
    depth_compare: wgpu::CompareFunction,
    samples: u32,
}

impl Pipelines {
    fn new(
        device: &wgpu::Device,
        shader: &wgpu::ShaderModule,
        layouts: &Layouts,
        samples: u32,
        shadows: bool,
    ) -> Pipelines {
        let layout_lit = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("lit"),
            bind_group_layouts: &[Some(&layouts.globals), Some(&layouts.shadow)],
            immediate_size: 0,
        });
        let layout_plain = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("plain"),
            bind_group_layouts: &[Some(&layouts.globals)],
            immediate_size: 0,
        });
        // The camera's lit passes: depth tested and written, multisampled.
        let lit = |label, entry| PipelineSpec {
            label,
            layout: &layout_lit,
            fragment: Some((entry, COLOR_FORMAT)),
            depth_write: true,
            depth_compare: wgpu::CompareFunction::Less,
            samples,
        };
        // The light's pass into the shadow map: depth only, single-sampled.
        let depth_only = PipelineSpec {
            label: "shadow",
            layout: &layout_plain,
            fragment: None,
            depth_write: true,
            depth_compare: wgpu::CompareFunction::Less,
            samples: 1,
        };
        let pair = |spec: PipelineSpec| pipeline_pair(device, shader, &spec);
        Pipelines {
            lit_unshadowed: pair(lit("lit unshadowed", "fs_lit_unshadowed")),
            lit: pair(lit(
                "lit",
                if shadows {
                    "fs_lit"
                } else {
                    "fs_lit_unshadowed"
                },
            )),
            reshade: pair(PipelineSpec {
                depth_compare: wgpu::CompareFunction::LessEqual,
                ..lit(
                    "reshade",
                    if shadows {
                        "fs_lit"
                    } else {
                        "fs_lit_unshadowed"
                    },
                )
            }),
            overlay: pair(PipelineSpec {
                depth_write: false,
                depth_compare: wgpu::CompareFunction::Always,
                ..lit("overlay", "fs_overlay")
            }),
            shadow: pair(depth_only),
            shadow_clear: clear_pipeline(device, shader),
            range: pair(PipelineSpec {
                label: "depth camera",
                fragment: Some(("fs_depth", RANGE_FORMAT)),
                ..depth_only
            }),
        }
    }
}

/// The depth-only pipeline of `vs_clear`: no buffers, no bindings, every fragment passes.
fn clear_pipeline(device: &wgpu::Device, shader: &wgpu::ShaderModule) -> wgpu::RenderPipeline {
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("shadow clear"),
        bind_group_layouts: &[],
        immediate_size: 0,
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("shadow clear"),
        layout: Some(&layout),
        vertex: wgpu::VertexState {
            module: shader,
            entry_point: Some("vs_clear"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Always),
            stencil: Default::default(),
            bias: wgpu::DepthBiasState::default(),
        }),
        multisample: Default::default(),
        fragment: None,
        multiview_mask: None,
        cache: None,
    })
}

/// `spec` built with back faces culled and without culling.
fn pipeline_pair(
    device: &wgpu::Device,
    shader: &wgpu::ShaderModule,
    spec: &PipelineSpec,
) -> PipelinePair {
    (
        render_pipeline(device, shader, spec, Some(wgpu::Face::Back)),
        render_pipeline(device, shader, spec, None),
    )
}

/// One triangle-list pipeline over the mesh and instance buffers.
fn render_pipeline(
    device: &wgpu::Device,
    shader: &wgpu::ShaderModule,
    spec: &PipelineSpec,
    cull: Option<wgpu::Face>,
) -> wgpu::RenderPipeline {
    let buffers: Vec<Option<wgpu::VertexBufferLayout>> =
        vertex_layouts().into_iter().map(Some).collect();
    let targets = spec
        .fragment
        .map(|(_, f)| [Some(wgpu::ColorTargetState::from(f))]);
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(spec.label),
        layout: Some(spec.layout),
        vertex: wgpu::VertexState {
            module: shader,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &buffers,
        },
        primitive: wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::TriangleList,
            cull_mode: cull,
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(spec.depth_write),
            depth_compare: Some(spec.depth_compare),
            stencil: Default::default(),
            bias: wgpu::DepthBiasState::default(),
        }),
        multisample: wgpu::MultisampleState {
            count: spec.samples,
            ..Default::default()
        },
        fragment: spec.fragment.map(|(entry, _)| wgpu::FragmentState {
            module: shader,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            targets: targets.as_ref().map(|t| t.as_slice()).unwrap_or(&[]),
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// How far the robot's shadow may reach past its own outline, m: the shadow map's 2 × 2
/// filter and its texel (2.6 mm at 1024² over the pegboard scene's 2.7 m light view), the
/// 2 mm normal offset of the shadow lookup and the 1 mm depth bias, rounded up.
const SHADOW_REACH_M: f64 = 0.01;
/// Pixels added around the moving region: the rasteriser's coverage of a pixel whose centre
/// lies just outside a projected edge, and the holes' anti-aliasing footprint.
const REGION_MARGIN_PX: f64 = 2.0;

/// The planes that take the robot's shadow: each panel's climbing face (a point on it and its
/// unit normal); the rings stand in front of them.
fn shadow_receivers(frame: &Frame<'_>) -> Vec<(nalgebra::Point3<f64>, Vector3<f64>)> {
    frame
        .wall
        .iter()
        .flat_map(|w| {
            w.wall
                .profile
                .faces()
                .iter()
                .map(|f| (f.origin_m, f.normal))
        })
        .collect()
}

/// The pixel rectangle (x, y, width, height) outside which a frame equals its background: the
/// screen box of the moving instances' world boxes (`boxes`, corners, m) and of their shadows
/// cast along `light` (the direction light travels) onto the `receivers` planes (point, unit
/// normal; whatever stands between a box and its shadow on a plane is inside the hull of the
/// two). `None` when nothing moves or all of it is off screen; the whole image when a box
/// reaches behind the camera or a plane is edge-on to the light.
fn moving_region(
    camera: &Pinhole,
    boxes: &[[nalgebra::Point3<f64>; 8]],
    receivers: &[(nalgebra::Point3<f64>, Vector3<f64>)],
    light: &Vector3<f64>,
) -> Option<[u32; 4]> {
    let (w, h) = (camera.width_px, camera.height_px);
    let whole = Some([0, 0, w, h]);
    let light = light.normalize();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for corners in boxes {
        let centre = corners
            .iter()
            .fold(nalgebra::Point3::origin(), |c, p| c + p.coords / 8.0);
        for p in corners {
            // The corner pushed out from the box's centre by the shadow's reach.
            let out = p - centre;
            let p = p + out.try_normalize(1e-12).unwrap_or_default() * SHADOW_REACH_M * 3f64.sqrt();
            let mut points = vec![p];
            for (o, n) in receivers {
                let along = n.dot(&light);
                if along.abs() < 1e-3 {
                    return whole;
                }
                // Light travels from p a distance s to the plane; behind it, no shadow there.
                let s = n.dot(&(o - p)) / along;
                if s > 0.0 {
                    points.push(p + light * s);
                }
            }
            for q in points {
                let Some((u, v, _)) = camera.project(&q) else {
                    return whole;
                };
                lo = [lo[0].min(u), lo[1].min(v)];
                hi = [hi[0].max(u), hi[1].max(v)];
            }
        }
    }
    let clamp = |x: f64, max: u32| x.clamp(0.0, f64::from(max)) as u32;
    let (x0, y0) = (
        clamp((lo[0] - REGION_MARGIN_PX).floor(), w),
        clamp((lo[1] - REGION_MARGIN_PX).floor(), h),
    );
    let (x1, y1) = (
        clamp((hi[0] + REGION_MARGIN_PX).ceil(), w),
        clamp((hi[1] + REGION_MARGIN_PX).ceil(), h),
    );
    (x1 > x0 && y1 > y0).then(|| [x0, y0, x1 - x0, y1 - y0])
}

/// Bytes of free memory glibc's malloc keeps at the top of a heap before it hands them back
/// to the system: Mesa's CPU rasteriser frees and allocates a few megabytes a frame in its
/// threads' heaps, and at glibc's default (128 KiB) every frame paid for them again in page
/// faults (about 940 a frame, 3 ms of system time at 640 × 480, measured with getrusage).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const MALLOC_TRIM_THRESHOLD_BYTES: i32 = 32 << 20;

/// Set [`MALLOC_TRIM_THRESHOLD_BYTES`] (once per process; glibc only, a no-op elsewhere).
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        static ONCE: std::sync::Once = std::sync::Once::new();
        ONCE.call_once(|| {
            // SAFETY: mallopt only changes a setting of the allocator, which it locks.
            unsafe { libc::mallopt(libc::M_TRIM_THRESHOLD, MALLOC_TRIM_THRESHOLD_BYTES) };
        });
    }
}

/// The texel rectangle (x, y, width, height) of a `map_px`² shadow map that the pixels of
/// `region` read: the light's view (`light_clip`) of where the rays through the region's
/// corners meet the `receivers` planes and of `points` (the corners of what is drawn there),
/// grown by `reach_m` (what takes shadows off the planes, such as a board's edge faces) and
/// the lookup's filter texel. The whole map when a corner ray does not meet a plane.
fn shadow_window(
    camera: &Pinhole,
    region: [u32; 4],
    receivers: &[(nalgebra::Point3<f64>, Vector3<f64>)],
    points: &[nalgebra::Point3<f64>],
    light_clip: &Matrix4<f64>,
    map_px: u32,
    reach_m: f64,
) -> [u32; 4] {
    let whole = [0, 0, map_px, map_px];
    let [x, y, w, h] = region.map(f64::from);
    let mut seen = points.to_vec();
    for (u, v) in [(x, y), (x + w, y), (x, y + h), (x + w, y + h)] {
        let (eye, dir) = camera.ray(u, v);
        for (o, n) in receivers {
            let t = n.dot(&(o - eye)) / n.dot(&dir);
            if !(t.is_finite() && t > 0.0) {
                return whole;
            }
            seen.push(eye + dir * t);
        }
    }
    // The light's clip x, y are world distances over its view's radius (see
    // `light_clip_from_world`): a texel is 2 / (map_px · |row 0|) m.
    let per_m = light_clip.fixed_view::<1, 3>(0, 0).norm();
    let texel_m = 2.0 / (f64::from(map_px) * per_m);
    let margin = (reach_m / texel_m).ceil() + 1.0;
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in &seen {
        let c = light_clip * p.to_homogeneous();
        let uv = [
            (c.x * 0.5 + 0.5) * f64::from(map_px),
            (0.5 - c.y * 0.5) * f64::from(map_px),
        ];
        lo = [lo[0].min(uv[0]), lo[1].min(uv[1])];
        hi = [hi[0].max(uv[0]), hi[1].max(uv[1])];
    }
    let clamp = |v: f64| v.clamp(0.0, f64::from(map_px)) as u32;
    let (x0, y0) = (
        clamp((lo[0] - margin).floor()),
        clamp((lo[1] - margin).floor()),
    );
    let (x1, y1) = (
        clamp((hi[0] + margin).ceil()),
        clamp((hi[1] + margin).ceil()),
    );
    if x1 > x0 && y1 > y0 {
        [x0, y0, x1 - x0, y1 - y0]
    } else {
        whole
    }
}

/// Whether two pixel rectangles (x, y, width, height) share a pixel.
fn overlap(a: [u32; 4], b: [u32; 4]) -> bool {
    a[0] < b[0] + b[2] && b[0] < a[0] + a[2] && a[1] < b[1] + b[3] && b[1] < a[1] + a[3]
}

impl Renderer {
    /// Open an adapter as `options.backend` asks and build the pipelines.
    pub fn new(options: &RendererOptions) -> Result<Renderer, RenderError> {
        pollster::block_on(Renderer::new_async(options))
    }

    async fn new_async(options: &RendererOptions) -> Result<Renderer, RenderError> {
        keep_freed_memory();
        let adapter = choose_adapter(options.backend).await?;
        let summary = AdapterSummary::of(&adapter.get_info());
        let (device, queue) = open_device(&adapter, &summary).await?;
        let samples = sample_count(&adapter, options.msaa_samples);

        // wgpu reports validation errors to a handler that panics by default: catch them in
        // scopes and return them as errors instead (and only log any that escape a scope).
        device.on_uncaptured_error(std::sync::Arc::new(|e: wgpu::Error| {
            eprintln!("climb-render: wgpu error outside a checked scope: {e}");
        }));
        let setup_scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("climb-render shader"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
        });
        let layouts = Layouts::new(&device);
        let bindings = Bindings::new(&device, &layouts, options.shadow_map_px);
        let pipelines = Pipelines::new(&device, &shader, &layouts, samples, options.shadows);
        let instance_capacity = 256;
        let instances = instance_buffer(&device, instance_capacity);

        if let Some(e) = setup_scope.pop().await {
            return Err(RenderError::Setup {
                adapter: summary.to_string(),
                source: e,
            });
        }
        Ok(Renderer {
            device,
            queue,
            summary,
            samples,
            shadows: options.shadows,
            reuse_background: options.reuse_background,
            bindings,
            pipelines,
            meshes: HashMap::new(),
            instances,
            instance_capacity,
            targets: None,
            range_targets: None,
            background: None,
            shadow_bounds: None,
        })
    }

    /// The adapter in use.
    pub fn adapter(&self) -> &AdapterSummary {
        &self.summary
    }

    /// The multisample count actually in use (1 = no MSAA).
    pub fn msaa_samples(&self) -> u32 {
        self.samples
    }

    /// Upload the meshes the instances need (file meshes are read once and cached).
    fn ensure_meshes(&mut self, instances: &[Instance]) -> Result<(), RenderError> {
        for inst in instances {
            if self.meshes.contains_key(&inst.mesh) {
                continue;
            }
            let verts = match &inst.mesh {
                MeshKey::Box => geometry::unit_box(),
                MeshKey::Cylinder => geometry::unit_cylinder(),
                MeshKey::Sphere => geometry::unit_sphere(),
                MeshKey::ThinCylinder => geometry::cylinder_with(geometry::THIN_SEGMENTS),
                MeshKey::ThinSphere => geometry::sphere_with(geometry::THIN_SEGMENTS),
                MeshKey::Cone => geometry::unit_cone(),
                MeshKey::Capsule(r, l) => geometry::capsule(f32::from_bits(*r), f32::from_bits(*l)),
                MeshKey::Torus(a, b) => geometry::torus(f32::from_bits(*a), f32::from_bits(*b)),
                MeshKey::File(path) => geometry::from_trimesh(&TriMesh::read(path)?),
            };
            if verts.is_empty() {
                // An empty mesh file draws nothing.
                self.meshes.insert(
                    inst.mesh.clone(),
                    GpuMesh {
                        buffer: self.device.create_buffer(&wgpu::BufferDescriptor {
                            label: None,
                            size: 64,
                            usage: wgpu::BufferUsages::VERTEX,
                            mapped_at_creation: false,
                        }),
                        indices: self.device.create_buffer(&wgpu::BufferDescriptor {
                            label: None,
                            size: 64,
                            usage: wgpu::BufferUsages::INDEX,
                            mapped_at_creation: false,
                        }),
                        vertices: 0,
                        bounds: ([0.0; 3], [0.0; 3]),
                    },
                );
                continue;
            }
            let (distinct, indices) = geometry::indexed(&verts);
            let buffer = self
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("mesh"),
                    contents: bytemuck::cast_slice(&distinct),
                    usage: wgpu::BufferUsages::VERTEX,
                });
            let index_buffer = self
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("mesh indices"),
                    contents: bytemuck::cast_slice(&indices),
                    usage: wgpu::BufferUsages::INDEX,
                });
            self.meshes.insert(
                inst.mesh.clone(),
                GpuMesh {
                    buffer,
                    indices: index_buffer,
                    vertices: indices.len() as u32,
                    bounds: geometry::bounds(&verts),
                },
            );
        }
        Ok(())
    }

    /// Sort instances by mesh, upload them, and return the draw ranges (mesh, first, count).
    fn upload_instances(
        &mut self,
        groups: &mut [&mut Vec<Instance>],
    ) -> Vec<Vec<(MeshKey, u32, u32)>> {
        let mut raw = Vec::new();
        let mut ranges = Vec::new();
        for group in groups.iter_mut() {
            group.sort_by(|a, b| a.mesh.cmp(&b.mesh));
            let mut r: Vec<(MeshKey, u32, u32)> = Vec::new();
            for inst in group.iter() {
                let idx = raw.len() as u32;
                raw.push(inst.raw());
                match r.last_mut() {
                    Some((k, _, n)) if *k == inst.mesh => *n += 1,
                    _ => r.push((inst.mesh.clone(), idx, 1)),
                }
            }
            ranges.push(r);
        }
        if raw.len() > self.instance_capacity {
            self.instance_capacity = raw.len().next_power_of_two();
            self.instances = instance_buffer(&self.device, self.instance_capacity);
        }
        if !raw.is_empty() {
            self.queue
                .write_buffer(&self.instances, 0, bytemuck::cast_slice(&raw));
        }
        ranges
    }

    fn draw<'p>(
        &'p self,
        pass: &mut wgpu::RenderPass<'p>,
        pipelines: &'p PipelinePair,
        ranges: &[(MeshKey, u32, u32)],
    ) {
        pass.set_vertex_buffer(1, self.instances.slice(..));
        let mut current = None;
        for (key, first, count) in ranges {
            let mesh = &self.meshes[key];
            if mesh.vertices == 0 {
                continue;
            }
            let culled = key.closed_and_outward();
            if current != Some(culled) {
                pass.set_pipeline(if culled { &pipelines.0 } else { &pipelines.1 });
                current = Some(culled);
            }
            pass.set_vertex_buffer(0, mesh.buffer.slice(..));
            pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..mesh.vertices, 0, *first..first + count);
        }
    }

    fn globals(&self, camera: &Pinhole, frame: &Frame<'_>, light_clip: &Matrix4<f64>) -> Globals {
        let l = -Vector3::from(LIGHT_TRAVEL).normalize();
        let f = camera.forward();
        let (bx, bz, bw, bh, pitch, ox, oy) = match &frame.wall {
            Some(w) => {
                let (x, z, wd, ht) = board_rect_m(&w.wall);
                (
                    x,
                    z,
                    wd,
                    ht,
                    w.wall.hole_pitch_m,
                    w.wall.hole_offset_m[0],
                    w.wall.hole_offset_m[1],
                )
            }
            None => (0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0),
        };
        Globals {
            clip_from_world: mat(&camera.clip_from_world(NEAR_M, FAR_M)),
            light_clip_from_world: mat(light_clip),
            eye: [
                camera.eye_m.x as f32,
                camera.eye_m.y as f32,
                camera.eye_m.z as f32,
                1.0,
            ],
            forward: [f.x as f32, f.y as f32, f.z as f32, 0.0],
            light_dir: [
                l.x as f32,
                l.y as f32,
                l.z as f32,
                if self.shadows { 1.0 } else { 0.0 },
            ],
            light_color: [LIGHT_RGB[0], LIGHT_RGB[1], LIGHT_RGB[2], AMBIENT],
            board: [bx as f32, bz as f32, bw as f32, bh as f32],
            holes: [pitch as f32, ox as f32, oy as f32, HOLE_RADIUS_M as f32],
            params: [
                1.0 / self.bindings.shadow_px as f32,
                SHADOW_BIAS,
                FLOOR_TILE_M as f32,
                0.0,
            ],
        }
    }

    /// An error unless the adapter can render a `w` × `h` image.
    fn check_size(&self, w: u32, h: u32) -> Result<(), RenderError> {
        let max = self.device.limits().max_texture_dimension_2d;
        if w > max || h > max {
            return Err(RenderError::TooLarge {
                width: w,
                height: h,
                max,
            });
        }
        Ok(())
    }

    fn targets(&mut self, w: u32, h: u32) -> &Targets {
        if self.targets.as_ref().map(|t| t.size) != Some((w, h)) {
            let tex = |label, format, samples, usage| {
                texture_2d(&self.device, label, (w, h), format, samples, usage)
            };
            let att = wgpu::TextureUsages::RENDER_ATTACHMENT;
            // Single-sampled targets take the background's copy (see `render`).
            let copied = if self.samples == 1 {
                wgpu::TextureUsages::COPY_DST
            } else {
                wgpu::TextureUsages::empty()
            };
            let color = tex(
                "color",
                COLOR_FORMAT,
                1,
                att | wgpu::TextureUsages::COPY_SRC | copied,
            );
            let color_msaa = (self.samples > 1).then(|| {
                tex("color msaa", COLOR_FORMAT, self.samples, att).create_view(&Default::default())
            });
            let depth = tex("depth", DEPTH_FORMAT, self.samples, att | copied);
            let readback = readback_buffer(&self.device, "readback", w, h);
            self.targets = Some(Targets {
                size: (w, h),
                color_msaa,
                color_view: color.create_view(&Default::default()),
                color,
                depth_view: depth.create_view(&Default::default()),
                depth,
                readback,
            });
        }
        self.targets.as_ref().expect("targets were just made")
    }

    fn range_targets(&mut self, w: u32, h: u32) -> &RangeTargets {
        if self.range_targets.as_ref().map(|t| t.size) != Some((w, h)) {
            let tex =
                |label, format, usage| texture_2d(&self.device, label, (w, h), format, 1, usage);
            let att = wgpu::TextureUsages::RENDER_ATTACHMENT;
            let range = tex("range", RANGE_FORMAT, att | wgpu::TextureUsages::COPY_SRC);
            let depth = tex("range depth", DEPTH_FORMAT, att);
            let readback = readback_buffer(&self.device, "range readback", w, h);
            self.range_targets = Some(RangeTargets {
                size: (w, h),
                range_view: range.create_view(&Default::default()),
                range,
                depth_view: depth.create_view(&Default::default()),
                readback,
            });
        }
        self.range_targets.as_ref().expect("targets were just made")
    }

    /// Fix the sphere the light's view holds (centre, radius, m) for the frames that follow,
    /// or with `None` fit it to each frame ([`Frame::shadow_bounds`]). A video fixes it to
    /// the union of its frames' so that they all share one background (see [`Renderer::render`]).
    pub fn set_shadow_bounds(&mut self, bounds: Option<(nalgebra::Point3<f64>, f64)>) {
        self.shadow_bounds = bounds;
    }

    /// Render a frame to an RGBA image (sRGB, `frame.camera`'s size).
    ///
    /// Without multisampling the static part of the frame (the wall, its rings and the floor)
    /// is drawn once per camera and light and copied under each frame; the robot is drawn over
    /// it, and the static part again only inside the screen rectangle where the robot or its
    /// shadow may be ([`moving_region`]). A CPU rasteriser then shades a fraction of the
    /// pixels of a frame.
    pub fn render(&mut self, frame: &Frame<'_>) -> Result<image::RgbaImage, RenderError> {
        self.render_into(frame, Vec::new())
    }

    /// [`Renderer::render`] into the memory of `buffer` (its contents do not matter): a
    /// caller rendering many frames hands back the last one's so that no frame allocates.
    pub fn render_into(
        &mut self,
        frame: &Frame<'_>,
        buffer: Vec<u8>,
    ) -> Result<image::RgbaImage, RenderError> {
        let (w, h) = (frame.camera.width_px, frame.camera.height_px);
        self.check_size(w, h)?;
        // What moves (the robot, the overlays) and what stays (the wall, the floor).
        let moving = Frame {
            wall: None,
            floor: false,
            ..frame.clone()
        };
        let still = Frame {
            robot: None,
            overlays: Default::default(),
            ..frame.clone()
        };
        let (mut robot, mut overlays) = moving.instances();
        let (still, _) = still.instances();
        for group in [&robot, &overlays, &still] {
            self.ensure_meshes(group)?;
        }
        // Only the robot and the rings cast shadows worth drawing (the light comes from the
        // climber's side, so the board's own shadow falls behind it); leaving the board and
        // the floor out of the shadow map keeps the shadow pass cheap.
        // The floor is shaded without shadows: it covers half the image and a CPU rasteriser
        // pays the shadow-map tap for every fragment (about 4 ms of a 640 × 480 frame), while
        // on a climbing wall the robot's shadow falls on the board.
        let (mut floor, rest): (Vec<Instance>, Vec<Instance>) = still
            .into_iter()
            .partition(|i| i.material == Material::Floor);
        let (mut board, mut all_rings): (Vec<Instance>, Vec<Instance>) = rest
            .into_iter()
            .partition(|i| i.material == Material::Board);
        // Multisampled targets are not copied: those frames are drawn whole.
        let cached = self.samples == 1 && self.reuse_background;
        let receivers = shadow_receivers(frame);
        let light = Vector3::from(LIGHT_TRAVEL);
        let region_of = |instances: &[Instance]| {
            let boxes: Vec<_> = instances.iter().map(|i| self.world_box(i)).collect();
            moving_region(&frame.camera, &boxes, &receivers, &light)
        };
        let region = if cached { region_of(&robot) } else { None };
        // Over a background only the rings whose pixels or shadows meet the robot's region
        // are drawn again (a CPU rasteriser pays for every ring's 384 triangles in each pass).
        let mut rings: Vec<Instance> = if cached {
            all_rings
                .iter()
                .filter(|ring| {
                    region.is_some_and(|r| {
                        region_of(std::slice::from_ref(ring)).is_some_and(|q| overlap(r, q))
                    })
                })
                .cloned()
                .collect()
        } else {
            std::mem::take(&mut all_rings)
        };
        let ranges = self.upload_instances(&mut [
            &mut robot,
            &mut rings,
            &mut board,
            &mut floor,
            &mut overlays,
            &mut all_rings,
        ]);
        let (centre, radius) = self.shadow_bounds.unwrap_or_else(|| frame.shadow_bounds());
        let light_clip = light_clip_from_world(&Vector3::from(LIGHT_TRAVEL), &centre, radius);
        let globals = self.globals(&frame.camera, frame, &light_clip);
        let mut light_globals = globals;
        light_globals.clip_from_world = light_globals.light_clip_from_world;
        self.queue
            .write_buffer(&self.bindings.globals_main, 0, bytemuck::bytes_of(&globals));
        self.queue.write_buffer(
            &self.bindings.globals_light,
            0,
            bytemuck::bytes_of(&light_globals),
        );
        if cached {
            self.ensure_background(frame, light_clip, &ranges)?;
        }

        // Over a background only the shadow map's texels that the region's pixels read are
        // drawn again (clearing all of its 1024² cost lavapipe 3 ms a frame).
        let window = match region {
            Some(r) if cached => {
                let points: Vec<_> = robot
                    .iter()
                    .chain(&rings)
                    .flat_map(|i| self.world_box(i))
                    .collect();
                let reach =
                    frame.wall.as_ref().map_or(0.0, |w| w.wall.thickness_m) + SHADOW_REACH_M;
                Some(shadow_window(
                    &frame.camera,
                    r,
                    &receivers,
                    &points,
                    &light_clip,
                    self.bindings.shadow_px,
                    reach,
                ))
            }
            _ => None,
        };
        self.targets(w, h);
        let t = self.targets.as_ref().expect("targets exist");
        let mut enc = self.device.create_command_encoder(&Default::default());
        if self.shadows && (!cached || window.is_some()) {
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("shadow"),
                color_attachments: &[],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.bindings.shadow_view,
                    depth_ops: Some(wgpu::Operations {
                        load: if cached {
                            wgpu::LoadOp::Load
                        } else {
                            wgpu::LoadOp::Clear(1.0)
                        },
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                ..Default::default()
            });
            if let Some([x, y, sw, sh]) = window {
                pass.set_scissor_rect(x, y, sw, sh);
                pass.set_pipeline(&self.pipelines.shadow_clear);
                pass.draw(0..3, 0..1);
            }
            pass.set_bind_group(0, &self.bindings.bg_light, &[]);
            self.draw(&mut pass, &self.pipelines.shadow, &ranges[0]);
            self.draw(&mut pass, &self.pipelines.shadow, &ranges[1]);
        }
        if let Some(bg) = self.background.as_ref().filter(|_| cached) {
            let size = wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            };
            enc.copy_texture_to_texture(bg.color.as_image_copy(), t.color.as_image_copy(), size);
            enc.copy_texture_to_texture(bg.depth.as_image_copy(), t.depth.as_image_copy(), size);
        }
        {
            let (view, resolve) = match &t.color_msaa {
                Some(m) => (m, Some(&t.color_view)),
                None => (&t.color_view, None),
            };
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("main"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: resolve,
                    ops: wgpu::Operations {
                        load: if cached {
                            wgpu::LoadOp::Load
                        } else {
                            wgpu::LoadOp::Clear(wgpu::Color {
                                r: CLEAR_RGB[0],
                                g: CLEAR_RGB[1],
                                b: CLEAR_RGB[2],
                                a: 1.0,
                            })
                        },
                        store: if resolve.is_some() {
                            wgpu::StoreOp::Discard
                        } else {
                            wgpu::StoreOp::Store
                        },
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &t.depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: if cached {
                            wgpu::LoadOp::Load
                        } else {
                            wgpu::LoadOp::Clear(1.0)
                        },
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                ..Default::default()
            });
            pass.set_bind_group(0, &self.bindings.bg_main, &[]);
            pass.set_bind_group(1, &self.bindings.bg_shadow, &[]);
            // Nearest first (see `MeshKey`): the robot, the rings, the board, the floor.
            self.draw(&mut pass, &self.pipelines.lit, &ranges[0]);
            if !cached {
                self.draw(&mut pass, &self.pipelines.lit, &ranges[1]);
                self.draw(&mut pass, &self.pipelines.lit, &ranges[2]);
                self.draw(&mut pass, &self.pipelines.lit_unshadowed, &ranges[3]);
            } else if let Some([x, y, rw, rh]) = region.filter(|_| self.shadows) {
                // The robot's shadow on the rings and the board (the floor takes none).
                pass.set_scissor_rect(x, y, rw, rh);
                self.draw(&mut pass, &self.pipelines.reshade, &ranges[1]);
                self.draw(&mut pass, &self.pipelines.reshade, &ranges[2]);
                pass.set_scissor_rect(0, 0, w, h);
            }
            self.draw(&mut pass, &self.pipelines.overlay, &ranges[4]);
        }
        let bytes = self.read_back(enc, &t.color, &t.readback, w, h, buffer)?;
        image::RgbaImage::from_raw(w, h, bytes).ok_or(RenderError::ImageSize)
    }

    /// Draw the static part of `frame` (groups 5, 2 and 3 of `ranges`: all its rings, the
    /// board, the floor) into the background, unless it already shows it under `light_clip`.
    fn ensure_background(
        &mut self,
        frame: &Frame<'_>,
        light_clip: Matrix4<f64>,
        ranges: &[Vec<(MeshKey, u32, u32)>],
    ) -> Result<(), RenderError> {
        let key = (
            frame.camera.clone(),
            frame.wall.clone(),
            frame.floor,
            light_clip,
        );
        if self.background.as_ref().is_some_and(|b| b.key == key) {
            return Ok(());
        }
        let size = (frame.camera.width_px, frame.camera.height_px);
        let usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
        let color = texture_2d(&self.device, "background", size, COLOR_FORMAT, 1, usage);
        let depth = texture_2d(
            &self.device,
            "background depth",
            size,
            DEPTH_FORMAT,
            1,
            usage,
        );
        let (color_view, depth_view) = (
            color.create_view(&Default::default()),
            depth.create_view(&Default::default()),
        );
        let mut enc = self.device.create_command_encoder(&Default::default());
        if self.shadows {
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("background shadow"),
                color_attachments: &[],
                depth_stencil_attachment: Some(cleared_depth(
                    &self.bindings.shadow_view,
                    wgpu::StoreOp::Store,
                )),
                ..Default::default()
            });
            pass.set_bind_group(0, &self.bindings.bg_light, &[]);
            self.draw(&mut pass, &self.pipelines.shadow, &ranges[5]);
        }
        {
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("background"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &color_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: CLEAR_RGB[0],
                            g: CLEAR_RGB[1],
                            b: CLEAR_RGB[2],
                            a: 1.0,
                        }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(cleared_depth(&depth_view, wgpu::StoreOp::Store)),
                ..Default::default()
            });
            pass.set_bind_group(0, &self.bindings.bg_main, &[]);
            pass.set_bind_group(1, &self.bindings.bg_shadow, &[]);
            self.draw(&mut pass, &self.pipelines.lit, &ranges[5]);
            self.draw(&mut pass, &self.pipelines.lit, &ranges[2]);
            self.draw(&mut pass, &self.pipelines.lit_unshadowed, &ranges[3]);
        }
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        self.queue.submit([enc.finish()]);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(RenderError::Gpu(e));
        }
        self.background = Some(Background { key, color, depth });
        Ok(())
    }

    /// The eight corners of an instance's mesh box in the world, m.
    fn world_box(&self, inst: &Instance) -> [nalgebra::Point3<f64>; 8] {
        let (lo, hi) = self
            .meshes
            .get(&inst.mesh)
            .map_or(([0.0; 3], [0.0; 3]), |m| m.bounds);
        std::array::from_fn(|k| {
            let pick = |axis: usize| {
                f64::from(if k >> axis & 1 == 0 {
                    lo[axis]
                } else {
                    hi[axis]
                })
            };
            let p = inst.world_from_mesh * nalgebra::Vector4::new(pick(0), pick(1), pick(2), 1.0);
            nalgebra::Point3::new(p.x, p.y, p.z)
        })
    }

    /// Render the depth camera's view: distance along its optical axis per pixel, m, in the
    /// camera's own (unmirrored) orientation; 0 where no surface is seen.
    pub fn range_m(&mut self, frame: &Frame<'_>) -> Result<Vec<f32>, RenderError> {
        let (mut lit, _) = frame.instances();
        self.ensure_meshes(&lit)?;
        let ranges = self.upload_instances(&mut [&mut lit]);
        let globals = self.globals(&frame.camera, frame, &Matrix4::identity());
        self.queue
            .write_buffer(&self.bindings.globals_main, 0, bytemuck::bytes_of(&globals));
        let (w, h) = (frame.camera.width_px, frame.camera.height_px);
        self.check_size(w, h)?;
        self.range_targets(w, h);
        let t = self.range_targets.as_ref().expect("targets exist");
        let mut enc = self.device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("depth camera"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &t.range_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(cleared_depth(
                    &t.depth_view,
                    wgpu::StoreOp::Discard,
                )),
                ..Default::default()
            });
            pass.set_bind_group(0, &self.bindings.bg_main, &[]);
            self.draw(&mut pass, &self.pipelines.range, &ranges[0]);
        }
        let bytes = self.read_back(enc, &t.range, &t.readback, w, h, Vec::new())?;
        Ok(bytes
            .chunks_exact(4)
            .map(|b| f32::from_bits(u32::from_le_bytes([b[0], b[1], b[2], b[3]])))
            .collect())
    }

    /// A simulated Kinect depth image of the frame's scene (the frame's camera is replaced by
    /// the Kinect's).
    pub fn depth_image(
        &mut self,
        frame: &Frame<'_>,
        kinect: &KinectCamera,
    ) -> Result<DepthImage, RenderError> {
        let mut f = frame.clone();
        f.camera = kinect.pinhole.clone();
        let range = self.range_m(&f)?;
        Ok(kinect.depth_image_from_range(&range))
    }

    /// Copy a 4-byte-per-texel texture into `buffer`, wait, and return the tightly packed rows.
    fn read_back(
        &self,
        mut enc: wgpu::CommandEncoder,
        texture: &wgpu::Texture,
        buffer: &wgpu::Buffer,
        w: u32,
        h: u32,
        mut out: Vec<u8>,
    ) -> Result<Vec<u8>, RenderError> {
        let row = padded_row(w, 4);
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        self.queue.submit([enc.finish()]);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(RenderError::Gpu(e));
        }
        let slice = buffer.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::Wait {
                submission_index: None,
                timeout: None,
            })
            .map_err(RenderError::Poll)?;
        rx.recv()
            .map_err(RenderError::MapLost)?
            .map_err(RenderError::Map)?;
        out.clear();
        out.reserve((w * h * 4) as usize);
        {
            let data = slice.get_mapped_range().map_err(RenderError::MappedRange)?;
            for r in 0..h as usize {
                let start = r * row as usize;
                out.extend_from_slice(&data[start..start + (w * 4) as usize]);
            }
        }
        buffer.unmap();
        Ok(out)
    }
}
