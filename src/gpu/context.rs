//! Adapter and device selection from the environment, capability checks, compiled kernels.
//!
//! `WGPU_BACKEND` (e.g. `vulkan`, `gl`) picks the backends, `WGPU_ADAPTER_NAME` a substring of
//! the adapter's name; otherwise the first of discrete, integrated, virtual, other, CPU adapters
//! that can run compute shaders is taken.

use super::{
    GpuError, binarize::Binarize, gain::Gain, histogram::Histogram, layout::Layout,
    moments::Moments, morph::Morph, otsu::Otsu,
};
use std::sync::OnceLock;

/// Workgroup memory the shaders declare at most (otsu.wgsl: 3074 words; moments.wgsl: 2352).
const WORKGROUP_STORAGE: u32 = 3074 * 4;

/// A device and queue on a chosen adapter, with the compiled pipelines of every stage.
pub struct GpuContext {
    pub(crate) device: wgpu::Device,
    pub(crate) queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    limits: wgpu::Limits,
    kernels: OnceLock<Kernels>,
}

impl std::fmt::Debug for GpuContext {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuContext")
            .field("info", &self.info)
            .finish()
    }
}

/// The compute pipelines of every stage, compiled once per device.
#[derive(Debug)]
pub(crate) struct Kernels {
    /// Frame upload.
    pub layout: Layout,
    /// Disk dilation and erosion.
    pub morph: Morph,
    /// Pixel sum, gain table and gain.
    pub gain: Gain,
    /// Histogram.
    pub histogram: Histogram,
    /// Binarization.
    pub binarize: Binarize,
    /// Otsu's threshold.
    pub otsu: Otsu,
    /// Moments.
    pub moments: Moments,
}

/// One line describing an adapter: name, backend, type and driver.
pub fn describe_adapter(info: &wgpu::AdapterInfo) -> String {
    let driver = [info.driver.as_str(), info.driver_info.as_str()]
        .iter()
        .filter(|s| !s.is_empty())
        .copied()
        .collect::<Vec<_>>()
        .join(" ");
    format!(
        "{} ({:?}, {:?}{}{})",
        info.name,
        info.backend,
        info.device_type,
        if driver.is_empty() { "" } else { ", " },
        driver
    )
}

fn rank(t: wgpu::DeviceType) -> u8 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

/// What an adapter lacks for the shaders, if anything.
fn missing(adapter: &wgpu::Adapter) -> Option<String> {
    let down = adapter.get_downlevel_capabilities();
    if !down.flags.contains(wgpu::DownlevelFlags::COMPUTE_SHADERS) {
        return Some("no compute shaders (DownlevelFlags::COMPUTE_SHADERS)".into());
    }
    missing_limit(&adapter.limits())
}

/// The first limit below what the shaders need, if any.
fn missing_limit(l: &wgpu::Limits) -> Option<String> {
    let needs = [
        (
            "max_compute_invocations_per_workgroup",
            l.max_compute_invocations_per_workgroup,
            256,
        ),
        (
            "max_compute_workgroup_size_x",
            l.max_compute_workgroup_size_x,
            256,
        ),
        (
            "max_compute_workgroup_size_y",
            l.max_compute_workgroup_size_y,
            16,
        ),
        (
            "max_compute_workgroup_storage_size",
            l.max_compute_workgroup_storage_size,
            WORKGROUP_STORAGE,
        ),
        (
            "max_storage_buffers_per_shader_stage",
            l.max_storage_buffers_per_shader_stage,
            6,
        ),
        (
            "max_uniform_buffers_per_shader_stage",
            l.max_uniform_buffers_per_shader_stage,
            1,
        ),
    ];
    needs
        .iter()
        .find(|(_, have, need)| have < need)
        .map(|(name, have, need)| format!("{name} is {have}, the shaders need {need}"))
}

impl GpuContext {
    /// Opens the adapter the environment selects (see the module documentation).
    pub fn from_env() -> Result<Self, GpuError> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY);
        desc.flags = wgpu::InstanceFlags::empty().with_env();
        let backends = desc.backends;
        let instance = wgpu::Instance::new(desc);
        let adapters = pollster::block_on(instance.enumerate_adapters(backends));
        let found = if adapters.is_empty() {
            "none".to_string()
        } else {
            adapters
                .iter()
                .map(|a| {
                    let d = describe_adapter(&a.get_info());
                    match missing(a) {
                        Some(m) => format!("{d} [unusable: {m}]"),
                        None => d,
                    }
                })
                .collect::<Vec<_>>()
                .join("; ")
        };
        let wanted = std::env::var("WGPU_ADAPTER_NAME")
            .ok()
            .filter(|s| !s.is_empty());
        let mut usable: Vec<&wgpu::Adapter> = adapters.iter().collect();
        if let Some(w) = &wanted {
            let w = w.to_lowercase();
            usable.retain(|a| a.get_info().name.to_lowercase().contains(&w));
            // A named adapter that lacks a capability is reported as such, not skipped.
            if let Some(a) = usable.first()
                && let Some(m) = missing(a)
            {
                return Err(GpuError::Capability {
                    adapter: describe_adapter(&a.get_info()),
                    what: m,
                });
            }
        }
        usable.retain(|a| missing(a).is_none());
        usable.sort_by_key(|a| rank(a.get_info().device_type));
        let Some(adapter) = usable.first() else {
            return Err(match wanted {
                Some(wanted) => GpuError::NoMatchingAdapter { wanted, found },
                None => GpuError::NoAdapter { found },
            });
        };
        let info = adapter.get_info();
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("ibvs"),
            required_features: wgpu::Features::empty(),
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device {
            adapter: describe_adapter(&info),
            reason: e.to_string(),
        })?;
        Ok(Self {
            device,
            queue,
            info,
            limits,
            kernels: OnceLock::new(),
        })
    }

    /// A context on the caller's own device and queue, e.g. to process frames that are already
    /// in a `wgpu::Buffer` of that device ([`super::GpuExtractor::submit_device_frames`]).
    /// The device must have been created with limits at least those the shaders need
    /// (wgpu's defaults suffice).
    pub fn from_device(device: wgpu::Device, queue: wgpu::Queue) -> Result<Self, GpuError> {
        let info = device.adapter_info();
        let limits = device.limits();
        if let Some(what) = missing_limit(&limits) {
            return Err(GpuError::Capability {
                adapter: describe_adapter(&info),
                what,
            });
        }
        Ok(Self {
            device,
            queue,
            info,
            limits,
            kernels: OnceLock::new(),
        })
    }

    /// The device, for callers that create their own buffers and passes on it (frames that
    /// are already on the device, see `GpuExtractor::submit_device_frames`).
    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }

    /// The device's queue.
    pub fn queue(&self) -> &wgpu::Queue {
        &self.queue
    }

    /// The adapter's information.
    pub fn info(&self) -> &wgpu::AdapterInfo {
        &self.info
    }

    /// The device's limits.
    pub fn limits(&self) -> &wgpu::Limits {
        &self.limits
    }

    /// One line describing the adapter.
    pub fn describe(&self) -> String {
        describe_adapter(&self.info)
    }

    /// The compiled pipelines (compiled on first use).
    pub(crate) fn kernels(&self) -> &Kernels {
        self.kernels.get_or_init(|| Kernels {
            layout: Layout::new(self),
            morph: Morph::new(self),
            gain: Gain::new(self),
            histogram: Histogram::new(self),
            binarize: Binarize::new(self),
            otsu: Otsu::new(self),
            moments: Moments::new(self),
        })
    }

    /// Compiles a shader module.
    pub(crate) fn module(&self, label: &str, source: &str) -> wgpu::ShaderModule {
        self.device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            })
    }

    /// Creates the pipeline of one entry point, with its layout derived from the shader.
    pub(crate) fn pipeline(
        &self,
        module: &wgpu::ShaderModule,
        entry: &str,
    ) -> wgpu::ComputePipeline {
        self.device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: None,
                module,
                entry_point: Some(entry),
                compilation_options: wgpu::PipelineCompilationOptions {
                    // Every shader writes its workgroup memory before reading it.
                    zero_initialize_workgroup_memory: false,
                    ..Default::default()
                },
                cache: None,
            })
    }

    /// Binds buffers to the given binding numbers of a pipeline's group 0.
    pub(crate) fn bind(
        &self,
        pipeline: &wgpu::ComputePipeline,
        entries: &[(u32, &wgpu::Buffer)],
    ) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry> = entries
            .iter()
            .map(|(binding, buffer)| wgpu::BindGroupEntry {
                binding: *binding,
                resource: buffer.as_entire_binding(),
            })
            .collect();
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &pipeline.get_bind_group_layout(0),
            entries: &entries,
        })
    }
}
