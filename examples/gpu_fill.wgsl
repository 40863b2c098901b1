// Draws a test frame on the GPU in the raw layout `GpuExtractor::submit_device_frames` reads:
// one byte per pixel, rows back to back, 4 pixels per u32 word. A dark ellipse (value 40)
// centred at (cx, cy) with semi-axes (ax, ay) on a background lit from 150 (left) to 209
// (right), plus a fixed integer ripple. `gpu_fill_reference` in tests/gpu.rs is the same
// formula on the CPU.

struct Fill {
    width: u32,
    height: u32,
    // Word of the buffer where the frame starts.
    first_word: u32,
    cx: u32,
    cy: u32,
    ax: u32,
    ay: u32,
}

@group(0) @binding(0) var<uniform> fill: Fill;
@group(0) @binding(1) var<storage, read_write> frame: array<u32>;

fn pixel(x: u32, y: u32) -> u32 {
    let dx = i32(x) - i32(fill.cx);
    let dy = i32(y) - i32(fill.cy);
    let ax2 = i32(fill.ax * fill.ax);
    let ay2 = i32(fill.ay * fill.ay);
    if dx * dx * ay2 + dy * dy * ax2 <= ax2 * ay2 {
        return 40u;
    }
    return 150u + 60u * x / fill.width + (x * 7u + y * 13u) % 9u;
}

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let j = gid.x;
    let n = fill.width * fill.height;
    if 4u * j >= n {
        return;
    }
    var word = 0u;
    for (var b = 0u; b < 4u; b++) {
        let i = 4u * j + b;
        if i < n {
            word |= pixel(i % fill.width, i / fill.width) << (8u * b);
        }
    }
    frame[fill.first_word + j] = word;
}
