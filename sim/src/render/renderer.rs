//! [`Renderer`]: the wgpu device, pipeline and render targets, created once
//! and reused for every frame.

use std::ops::Range;
use std::sync::mpsc;

use vtla::camera::{ImageProjection, PinholeCamera};
use vtla::palette::Rgb;
use wgpu::util::DeviceExt;

use super::{Detail, DrawItem, Geometry, RenderError, Result, TriMesh, mesh};

/// Handle of a mesh held by a [`Renderer`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct MeshId(pub(crate) usize);

/// Renderer options.
#[derive(Clone, Debug, PartialEq)]
pub struct RendererConfig {
    /// MSAA samples per pixel, 1 or 4 (default: 1). Without MSAA every pixel
    /// is one surface's shaded colour (no identity colours blended at
    /// silhouettes) and lavapipe renders ~2.5x faster; 4 smooths edges. Both
    /// are deterministic.
    pub sample_count: u32,
    /// Ambient share of the Lambert shading, in [0, 1] (default: 0.4).
    pub ambient: f32,
    /// Direction *towards* the light, world frame, normalised on use
    /// (default: (0.4, 0.25, 1.0), above and in front of the table).
    pub light_dir: [f32; 3],
    /// Near clipping distance in metres (default: 0.05).
    pub near: f64,
    /// Far clipping distance in metres (default: 50).
    pub far: f64,
}

impl Default for RendererConfig {
    fn default() -> Self {
        Self {
            sample_count: 1,
            ambient: 0.4,
            light_dir: [0.4, 0.25, 1.0],
            near: 0.05,
            far: 50.0,
        }
    }
}

/// The most views [`Renderer::render_views`] draws in one submission.
pub const MAX_VIEWS: usize = 8;

/// Bytes of one per-view uniform slot (dynamic offsets must be 256-aligned).
const UNIFORM_SLOT: u64 = 256;
/// Bytes per instance: model (4 vec4), normal matrix (3 vec4), colour (vec4).
const INSTANCE_SIZE: u64 = 8 * 16;
const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Vertex {
    position: [f32; 3],
    normal: [f32; 3],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Instance {
    model: [[f32; 4]; 4],
    normal: [[f32; 4]; 3],
    colour: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ViewUniform {
    clip_from_world: [[f32; 4]; 4],
    eye: [f32; 4],
    light_dir: [f32; 4],
    params: [f32; 4],
}

struct GpuMesh {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
}

/// Render targets of one image size.
struct Targets {
    width: u32,
    height: u32,
    /// Single-sample colour texture that is copied out (the MSAA resolve target).
    colour: wgpu::Texture,
    colour_view: wgpu::TextureView,
    msaa_view: Option<wgpu::TextureView>,
    depth_view: wgpu::TextureView,
    /// Bytes per row in the readback buffer (a multiple of 256).
    padded_row: u32,
    readback: wgpu::Buffer,
}

/// Offscreen renderer: one wgpu device, one pipeline, cached meshes and
/// render targets; every frame reuses them.
///
/// Output pixels are the shader's values written to an `Rgba8Unorm` texture
/// (no sRGB conversion), so an unlit item's pixels equal its palette colour.
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    adapter_info: wgpu::AdapterInfo,
    config: RendererConfig,
    pipeline: wgpu::RenderPipeline,
    uniforms: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    meshes: Vec<GpuMesh>,
    instances: wgpu::Buffer,
    instance_capacity: u64,
    targets: Option<Targets>,
    max_side: u32,
}

/// Built-in meshes, in the order `Renderer::new` adds them.
const CUBE: MeshId = MeshId(0);
const SPHERE: MeshId = MeshId(1);
const CYLINDER: MeshId = MeshId(2);
const SPHERE_COARSE: MeshId = MeshId(3);
const CYLINDER_COARSE: MeshId = MeshId(4);

impl Renderer {
    /// Finds an adapter (Vulkan first, GL as fallback), creates the device and
    /// pipeline, and logs the adapter at INFO.
    pub fn new(config: RendererConfig) -> Result<Self> {
        if config.sample_count != 1 && config.sample_count != 4 {
            return Err(RenderError::SampleCount(config.sample_count));
        }
        let adapter = pollster::block_on(pick_adapter())?;
        let adapter_info = adapter.get_info();
        tracing::info!(
            name = %adapter_info.name,
            backend = ?adapter_info.backend,
            device_type = ?adapter_info.device_type,
            driver = %adapter_info.driver,
            driver_info = %adapter_info.driver_info,
            "render adapter"
        );
        let (device, queue) =
            pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
                label: Some("vtla-render"),
                required_limits:
                    wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
                ..Default::default()
            }))?;
        let max_side = device.limits().max_texture_dimension_2d;

        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("vtla-render shader"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
        });
        let bind_group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("view"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: true,
                    min_binding_size: wgpu::BufferSize::new(size_of::<ViewUniform>() as u64),
                },
                count: None,
            }],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("vtla-render layout"),
            bind_group_layouts: &[Some(&bind_group_layout)],
            immediate_size: 0,
        });
        let vertex_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
        let instance_attrs = wgpu::vertex_attr_array![
            2 => Float32x4, 3 => Float32x4, 4 => Float32x4, 5 => Float32x4,
            6 => Float32x4, 7 => Float32x4, 8 => Float32x4, 9 => Float32x4
        ];
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("vtla-render lambert"),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[
                    Some(wgpu::VertexBufferLayout {
                        array_stride: size_of::<Vertex>() as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &vertex_attrs,
                    }),
                    Some(wgpu::VertexBufferLayout {
                        array_stride: INSTANCE_SIZE,
                        step_mode: wgpu::VertexStepMode::Instance,
                        attributes: &instance_attrs,
                    }),
                ],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: wgpu::MultisampleState {
                count: config.sample_count,
                mask: !0,
                alpha_to_coverage_enabled: false,
            },
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: COLOUR_FORMAT,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("view uniforms"),
            size: UNIFORM_SLOT * MAX_VIEWS as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("view"),
            layout: &bind_group_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &uniforms,
                    offset: 0,
                    size: wgpu::BufferSize::new(size_of::<ViewUniform>() as u64),
                }),
            }],
        });
        let instance_capacity = 256;
        let instances = create_instance_buffer(&device, instance_capacity);
        let mut renderer = Self {
            device,
            queue,
            adapter_info,
            config,
            pipeline,
            uniforms,
            bind_group,
            meshes: Vec::new(),
            instances,
            instance_capacity,
            targets: None,
            max_side,
        };
        let cube = renderer.add_mesh(&TriMesh::unit_cube());
        let sphere = renderer.add_mesh(&TriMesh::unit_sphere(mesh::SPHERE_STACKS, mesh::SEGMENTS));
        let cylinder = renderer.add_mesh(&TriMesh::unit_cylinder(mesh::SEGMENTS));
        let sphere_coarse = renderer.add_mesh(&TriMesh::unit_sphere(
            mesh::COARSE_SPHERE_STACKS,
            mesh::COARSE_SEGMENTS,
        ));
        let cylinder_coarse = renderer.add_mesh(&TriMesh::unit_cylinder(mesh::COARSE_SEGMENTS));
        debug_assert_eq!(
            (cube, sphere, cylinder, sphere_coarse, cylinder_coarse),
            (CUBE, SPHERE, CYLINDER, SPHERE_COARSE, CYLINDER_COARSE)
        );
        Ok(renderer)
    }

    /// The adapter in use (name, backend, device type, driver).
    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.adapter_info
    }

    /// The options this renderer was created with.
    pub fn config(&self) -> &RendererConfig {
        &self.config
    }

    /// Uploads a mesh once; draw it with [`Geometry::Mesh`].
    pub fn add_mesh(&mut self, mesh: &TriMesh) -> MeshId {
        let vertices: Vec<Vertex> = mesh
            .positions
            .iter()
            .zip(&mesh.normals)
            .map(|(&position, &normal)| Vertex { position, normal })
            .collect();
        let vertices = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("mesh vertices"),
                contents: bytemuck::cast_slice(&vertices),
                usage: wgpu::BufferUsages::VERTEX,
            });
        let indices = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("mesh indices"),
                contents: bytemuck::cast_slice(&mesh.indices),
                usage: wgpu::BufferUsages::INDEX,
            });
        self.meshes.push(GpuMesh {
            vertices,
            indices,
            index_count: mesh.indices.len() as u32,
        });
        MeshId(self.meshes.len() - 1)
    }

    /// Renders one view; see [`Renderer::render_views`].
    pub fn render(
        &mut self,
        camera: &PinholeCamera,
        items: &[DrawItem],
        background: Rgb,
    ) -> Result<image::RgbImage> {
        let mut images = self.render_views(std::slice::from_ref(camera), items, background)?;
        images.pop().ok_or(RenderError::TooManyViews {
            got: 0,
            max: MAX_VIEWS,
        })
    }

    /// Renders the same items from several cameras of equal size in one GPU
    /// submission, and reads the images back (row 0 at the top).
    pub fn render_views(
        &mut self,
        cameras: &[PinholeCamera],
        items: &[DrawItem],
        background: Rgb,
    ) -> Result<Vec<image::RgbImage>> {
        let Some(first) = cameras.first() else {
            return Ok(Vec::new());
        };
        if cameras.len() > MAX_VIEWS {
            return Err(RenderError::TooManyViews {
                got: cameras.len(),
                max: MAX_VIEWS,
            });
        }
        let (width, height) = first.image_size();
        if cameras.iter().any(|c| c.image_size() != (width, height)) {
            return Err(RenderError::MixedSizes);
        }
        self.ensure_targets(width, height)?;
        let batches = self.upload_instances(items)?;

        for (i, cam) in cameras.iter().enumerate() {
            let u = self.view_uniform(cam);
            self.queue.write_buffer(
                &self.uniforms,
                i as u64 * UNIFORM_SLOT,
                bytemuck::bytes_of(&u),
            );
        }
        let targets = self.targets.as_ref().ok_or(RenderError::MixedSizes)?;
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        let clear = wgpu::Color {
            r: f64::from(background[0]) / 255.0,
            g: f64::from(background[1]) / 255.0,
            b: f64::from(background[2]) / 255.0,
            a: 1.0,
        };
        for i in 0..cameras.len() {
            {
                let (view, resolve_target) = match &targets.msaa_view {
                    Some(msaa) => (msaa, Some(&targets.colour_view)),
                    None => (&targets.colour_view, None),
                };
                let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("view"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view,
                        depth_slice: None,
                        resolve_target,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(clear),
                            store: if resolve_target.is_some() {
                                wgpu::StoreOp::Discard
                            } else {
                                wgpu::StoreOp::Store
                            },
                        },
                    })],
                    depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                        view: &targets.depth_view,
                        depth_ops: Some(wgpu::Operations {
                            load: wgpu::LoadOp::Clear(1.0),
                            store: wgpu::StoreOp::Discard,
                        }),
                        stencil_ops: None,
                    }),
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, &self.bind_group, &[(i as u64 * UNIFORM_SLOT) as u32]);
                pass.set_vertex_buffer(1, self.instances.slice(..));
                // One instanced draw per mesh.
                for (mesh_id, range) in &batches {
                    let mesh = &self.meshes[mesh_id.0];
                    pass.set_vertex_buffer(0, mesh.vertices.slice(..));
                    pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..mesh.index_count, 0, range.clone());
                }
            }
            encoder.copy_texture_to_buffer(
                wgpu::TexelCopyTextureInfo {
                    texture: &targets.colour,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyBufferInfo {
                    buffer: &targets.readback,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: i as u64 * u64::from(targets.padded_row) * u64::from(height),
                        bytes_per_row: Some(targets.padded_row),
                        rows_per_image: Some(height),
                    },
                },
                wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
            );
        }
        let submission = self.queue.submit([encoder.finish()]);

        let bytes = u64::from(targets.padded_row) * u64::from(height) * cameras.len() as u64;
        let slice = targets.readback.slice(..bytes);
        let (tx, rx) = mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            // The receiver lives until after the poll below.
            let _ = tx.send(r);
        });
        self.device.poll(wgpu::PollType::Wait {
            submission_index: Some(submission),
            timeout: None,
        })?;
        rx.recv()
            .map_err(|_| RenderError::Map(wgpu::BufferAsyncError))??;
        let mut images = Vec::with_capacity(cameras.len());
        {
            let data = slice.get_mapped_range()?;
            let row_bytes = width as usize * 4;
            for i in 0..cameras.len() {
                // Strip the row padding (memcpy per row), then drop alpha
                // inside `image` (optimised code even in debug builds).
                let mut rgba = Vec::with_capacity(row_bytes * height as usize);
                for row in 0..height as usize {
                    let start = (i * height as usize + row) * targets.padded_row as usize;
                    rgba.extend_from_slice(&data[start..start + row_bytes]);
                }
                let rgba = image::RgbaImage::from_raw(width, height, rgba).ok_or(
                    RenderError::BadSize {
                        width,
                        height,
                        max: self.max_side,
                    },
                )?;
                let img = image::DynamicImage::ImageRgba8(rgba).to_rgb8();
                images.push(img);
            }
        }
        targets.readback.unmap();
        Ok(images)
    }

    /// Writes the per-item instance data grouped by mesh (stable order within
    /// a mesh); returns each mesh with its instance range.
    fn upload_instances(&mut self, items: &[DrawItem]) -> Result<Vec<(MeshId, Range<u32>)>> {
        let mut keyed = Vec::with_capacity(items.len());
        for item in items {
            let coarse = item.detail == Detail::Coarse;
            let mesh = match item.geometry {
                Geometry::Cuboid { .. } => CUBE,
                Geometry::Sphere { .. } if coarse => SPHERE_COARSE,
                Geometry::Sphere { .. } => SPHERE,
                Geometry::Cylinder { .. } if coarse => CYLINDER_COARSE,
                Geometry::Cylinder { .. } => CYLINDER,
                Geometry::Mesh { id, .. } => id,
            };
            if mesh.0 >= self.meshes.len() {
                return Err(RenderError::UnknownMesh(mesh.0));
            }
            keyed.push((mesh, item));
        }
        keyed.sort_by_key(|(mesh, _)| mesh.0);
        let mut data = Vec::with_capacity(items.len());
        let mut batches: Vec<(MeshId, Range<u32>)> = Vec::new();
        for (k, (mesh, item)) in keyed.iter().enumerate() {
            let (model, normal) = item.matrices();
            let c = item.colour.map(|x| f32::from(x) / 255.0);
            data.push(Instance {
                model,
                normal,
                colour: [c[0], c[1], c[2], if item.lit { 1.0 } else { 0.0 }],
            });
            let k = k as u32;
            match batches.last_mut() {
                Some((m, range)) if m == mesh => range.end = k + 1,
                _ => batches.push((*mesh, k..k + 1)),
            }
        }
        let needed = data.len() as u64;
        if needed > self.instance_capacity {
            self.instance_capacity = needed.next_power_of_two();
            self.instances = create_instance_buffer(&self.device, self.instance_capacity);
        }
        if !data.is_empty() {
            self.queue
                .write_buffer(&self.instances, 0, bytemuck::cast_slice(&data));
        }
        Ok(batches)
    }

    fn view_uniform(&self, cam: &PinholeCamera) -> ViewUniform {
        let clip = clip_from_world(cam, self.config.near, self.config.far);
        let eye = cam.eye();
        let l = self.config.light_dir;
        let n = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt().max(1e-12);
        ViewUniform {
            clip_from_world: clip,
            eye: [eye[0] as f32, eye[1] as f32, eye[2] as f32, 1.0],
            light_dir: [l[0] / n, l[1] / n, l[2] / n, 0.0],
            params: [self.config.ambient, 0.0, 0.0, 0.0],
        }
    }

    fn ensure_targets(&mut self, width: u32, height: u32) -> Result<()> {
        if width == 0 || height == 0 || width > self.max_side || height > self.max_side {
            return Err(RenderError::BadSize {
                width,
                height,
                max: self.max_side,
            });
        }
        let padded_row = (width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let readback_size = u64::from(padded_row) * u64::from(height) * MAX_VIEWS as u64;
        if let Some(t) = &self.targets
            && t.width == width
            && t.height == height
            && t.readback.size() >= readback_size
        {
            return Ok(());
        }
        let size = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let texture = |label, samples, format, usage| {
            self.device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size,
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let samples = self.config.sample_count;
        let colour = texture(
            "colour",
            1,
            COLOUR_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        let msaa_view = (samples > 1).then(|| {
            texture(
                "colour msaa",
                samples,
                COLOUR_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            )
            .create_view(&Default::default())
        });
        let depth_view = texture(
            "depth",
            samples,
            DEPTH_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        )
        .create_view(&Default::default());
        let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: readback_size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let colour_view = colour.create_view(&Default::default());
        self.targets = Some(Targets {
            width,
            height,
            colour,
            colour_view,
            msaa_view,
            depth_view,
            padded_row,
            readback,
        });
        Ok(())
    }
}

fn create_instance_buffer(device: &wgpu::Device, capacity: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("instances"),
        size: capacity * INSTANCE_SIZE,
        usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// Picks an adapter: Vulkan first (hardware before CPU), GL only when no
/// Vulkan adapter exists (probing GL on a headless machine logs EGL noise).
async fn pick_adapter() -> Result<wgpu::Adapter> {
    for backends in [wgpu::Backends::VULKAN, wgpu::Backends::GL] {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends,
            ..wgpu::InstanceDescriptor::new_without_display_handle()
        });
        let mut adapters = instance.enumerate_adapters(backends).await;
        adapters.sort_by_cached_key(|a| {
            let info = a.get_info();
            let device = match info.device_type {
                wgpu::DeviceType::DiscreteGpu => 0,
                wgpu::DeviceType::IntegratedGpu => 1,
                wgpu::DeviceType::VirtualGpu => 2,
                wgpu::DeviceType::Cpu => 3,
                wgpu::DeviceType::Other => 4,
            };
            (device, info.name)
        });
        for a in &adapters {
            let info = a.get_info();
            tracing::debug!(name = %info.name, backend = ?info.backend, "adapter candidate");
        }
        if let Some(adapter) = adapters.into_iter().next() {
            return Ok(adapter);
        }
        tracing::debug!(?backends, "no adapter");
    }
    Err(RenderError::NoAdapter {
        tried: "Vulkan, GL".to_owned(),
    })
}

/// The wgpu clip-space matrix (column-major) of a pinhole camera: pixel
/// `(u, v)` of [`PinholeCamera::project`] lands on the centre of that pixel.
///
/// With camera coordinates `(X, Y, Z)` (optical frame) and image size `W x H`:
/// `x_ndc = 2 (u + 0.5) / W - 1`, `y_ndc = 1 - 2 (v + 0.5) / H`,
/// `z_ndc = far (Z - near) / ((far - near) Z)` in `[0, 1]`.
pub fn clip_from_world(cam: &PinholeCamera, near: f64, far: f64) -> [[f32; 4]; 4] {
    let (w, h) = cam.image_size();
    let (w, h) = (f64::from(w), f64::from(h));
    let [cx, cy] = cam.principal_point();
    let clip_from_cam = nalgebra::Matrix4::new(
        2.0 * cam.fx() / w,
        0.0,
        2.0 * (cx + 0.5) / w - 1.0,
        0.0,
        0.0,
        -2.0 * cam.fy() / h,
        1.0 - 2.0 * (cy + 0.5) / h,
        0.0,
        0.0,
        0.0,
        far / (far - near),
        -far * near / (far - near),
        0.0,
        0.0,
        1.0,
        0.0,
    );
    let m = clip_from_cam * cam.world_from_camera().inverse().to_homogeneous();
    let mut out = [[0f32; 4]; 4];
    for (c, col) in out.iter_mut().enumerate() {
        for (r, v) in col.iter_mut().enumerate() {
            *v = m[(r, c)] as f32;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renderer_can_move_to_worker_threads() {
        fn assert_send<T: Send>() {}
        assert_send::<Renderer>();
        assert_send::<super::super::PandaRenderer>();
    }

    #[test]
    fn clip_matrix_maps_projected_pixels_to_pixel_centres() {
        let cam = PinholeCamera::look_at(
            [3.0, 0.5, 2.0],
            [0.4, 0.0, 0.7],
            [0.0, 0.0, 1.0],
            30.0,
            96,
            64,
        )
        .unwrap();
        let m = clip_from_world(&cam, 0.05, 50.0);
        for p in [[0.4, 0.0, 0.7], [0.1, -0.5, 0.62], [0.8, 0.6, 1.1]] {
            let [u, v] = cam.project(p).unwrap();
            let clip: Vec<f64> = (0..4)
                .map(|r| {
                    (0..4)
                        .map(|c| f64::from(m[c][r]) * if c < 3 { p[c] } else { 1.0 })
                        .sum()
                })
                .collect();
            let (x, y, z) = (clip[0] / clip[3], clip[1] / clip[3], clip[2] / clip[3]);
            // Framebuffer coordinates: pixel i covers [i, i + 1).
            let fx = (x + 1.0) / 2.0 * 96.0;
            let fy = (1.0 - y) / 2.0 * 64.0;
            assert!(
                (fx - (u + 0.5)).abs() < 1e-3 && (fy - (v + 0.5)).abs() < 1e-3,
                "{p:?}"
            );
            assert!((0.0..1.0).contains(&z));
        }
    }
}
