//! Fills a frame on the GPU (a compute shader draws a dark ellipse on a lit background) and
//! extracts its threshold and moments there with `GpuExtractor::submit_device_frames`: the
//! pixels never come to the CPU, only the frame's result record (464 bytes) does.
//!
//! Run: `cargo run --release --example gpu_frame_on_device` (any adapter, lavapipe included).

use ibvs::gpu::{GpuContext, GpuExtractor};
use ibvs::vision::Params;
use std::sync::Arc;
use wgpu::util::DeviceExt;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Fill {
    width: u32,
    height: u32,
    first_word: u32,
    cx: u32,
    cy: u32,
    ax: u32,
    ay: u32,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (width, height) = (640u32, 480u32);
    // The application's own device, opened with wgpu directly.
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle());
    let adapter = pollster::block_on(instance.request_adapter(&Default::default()))?;
    let (device, queue) = pollster::block_on(adapter.request_device(&Default::default()))?;

    // The application draws a frame into a buffer of its own.
    let words = (width * height).div_ceil(4);
    let frame = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("frame"),
        size: u64::from(words) * 4,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let fill = Fill {
        width,
        height,
        first_word: 0,
        cx: 300,
        cy: 250,
        ax: 120,
        ay: 70,
    };
    let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("fill"),
        contents: bytemuck::bytes_of(&fill),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("gpu_fill.wgsl"),
        source: wgpu::ShaderSource::Wgsl(include_str!("gpu_fill.wgsl").into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("fill"),
        layout: None,
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    });
    let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: frame.as_entire_binding(),
            },
        ],
    });
    let mut enc = device.create_command_encoder(&Default::default());
    {
        let mut pass = enc.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups(words.div_ceil(256), 1, 1);
    }
    queue.submit([enc.finish()]);

    // The front end on the same device takes the frame from that buffer.
    let ctx = Arc::new(GpuContext::from_device(device, queue)?);
    println!("device: {}", ctx.describe());
    let mut extractor = GpuExtractor::new(ctx, Params::default(), 1)?;
    let batch = extractor.submit_device_frames(&frame, width, height, 1)?;
    // `batch.results()` is the device buffer with the result record, for a GPU-side consumer;
    // here it is read back.
    let result = extractor
        .read_device_batch(batch)
        .pop()
        .ok_or("no result")??;
    let m = &result.moments;
    println!(
        "threshold {}, pixel sum {}, area m00 = {}, centroid ({:.3}, {:.3})",
        result.threshold,
        result.sum,
        m.get(0, 0),
        m.get(1, 0) as f64 / m.get(0, 0) as f64,
        m.get(0, 1) as f64 / m.get(0, 0) as f64
    );
    Ok(())
}
