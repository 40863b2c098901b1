// Grayscale dilation and erosion with the flat disk of radius params.radius (thesis 2.2,
// REFERENCE.md 2.2), equal to `vision::closing`: only in-image pixels take part.
// Erosion is computed as 255 - dilate(255 - I), which is exact for u8 and turns the erosion's
// 255 border into the dilation's 0 border, so one loop serves both.
// `struct Params` comes from params.wgsl, prepended to this source.

@group(0) @binding(0) var<uniform> params: Params;

@group(0) @binding(1) var<storage, read> src: array<u32>;
@group(0) @binding(2) var<storage, read_write> dst: array<u32>;

// Output tile of 64x16 pixels (16x16 threads, 4 pixels each) plus an r-wide apron, one u32 per
// pixel. Keep TILE_CAP in sync with `morph::TILE_CAP`: the tiled path needs
// (64 + 2r) * (16 + 2r) <= TILE_CAP, i.e. r <= 13; larger radii use the direct entry points.
const TILE_W: u32 = 64u;
const TILE_H: u32 = 16u;
const TILE_CAP: u32 = 3840u;
var<workgroup> tile: array<u32, TILE_CAP>;

fn pixel(x: u32, y: u32) -> u32 {
    return (src[y * params.stride + x / 4u] >> (8u * (x % 4u))) & 0xffu;
}

// Largest w with w^2 + dy^2 <= r^2 (`vision::disk_half_widths`), exact after the fix-ups.
fn half_width(r: i32, dy: i32) -> i32 {
    let rem = r * r - dy * dy;
    var w = i32(sqrt(f32(rem)));
    while w * w > rem {
        w -= 1;
    }
    while (w + 1) * (w + 1) <= rem {
        w += 1;
    }
    return w;
}

fn store_word(xw: u32, y: u32, acc: vec4<u32>, inv: u32) {
    var word = 0u;
    for (var b = 0u; b < 4u; b++) {
        if 4u * xw + b < params.width {
            word |= (acc[b] ^ inv) << (8u * b);
        }
    }
    dst[y * params.stride + xw] = word;
}

fn morph_tiled(wid: vec3<u32>, lid: vec3<u32>, inv: u32) {
    let r = i32(params.radius);
    let ext_w = TILE_W + 2u * params.radius;
    let ext_h = TILE_H + 2u * params.radius;
    let ox = i32(wid.x * TILE_W) - r;
    let oy = i32(wid.y * TILE_H) - r;
    for (var i = lid.y * 16u + lid.x; i < ext_w * ext_h; i += 256u) {
        let gx = ox + i32(i % ext_w);
        let gy = oy + i32(i / ext_w);
        // Out-of-image pixels are the neutral 0 of the (inverted) dilation.
        var v = 0u;
        if gx >= 0 && gy >= 0 && u32(gx) < params.width && u32(gy) < params.height {
            v = pixel(u32(gx), u32(gy)) ^ inv;
        }
        tile[i] = v;
    }
    workgroupBarrier();
    let xw = wid.x * (TILE_W / 4u) + lid.x;
    let y = wid.y * TILE_H + lid.y;
    if xw >= params.stride || y >= params.height {
        return;
    }
    var acc = vec4<u32>(0u);
    let c0 = i32(4u * lid.x) + r;
    for (var dy = -r; dy <= r; dy++) {
        let hw = half_width(r, dy);
        let row = (lid.y + u32(dy + r)) * ext_w;
        if hw >= 2 {
            // The chords of the thread's 4 pixels, [c0 + b - hw, c0 + b + hw], share the core
            // [c0 + 3 - hw, c0 + hw]; each pixel adds 3 of the 6 values around it.
            var mid = 0u;
            for (var x = c0 + 3 - hw; x <= c0 + hw; x++) {
                mid = max(mid, tile[row + u32(x)]);
            }
            let l0 = tile[row + u32(c0 - hw)];
            let l1 = tile[row + u32(c0 + 1 - hw)];
            let l2 = tile[row + u32(c0 + 2 - hw)];
            let r1 = tile[row + u32(c0 + hw + 1)];
            let r2 = tile[row + u32(c0 + hw + 2)];
            let r3 = tile[row + u32(c0 + hw + 3)];
            acc = max(acc, vec4<u32>(
                max(mid, max(l0, max(l1, l2))),
                max(mid, max(l1, max(l2, r1))),
                max(mid, max(l2, max(r1, r2))),
                max(mid, max(r1, max(r2, r3))),
            ));
        } else {
            for (var b = 0u; b < 4u; b++) {
                let cx = c0 + i32(b);
                var m = acc[b];
                for (var dx = -hw; dx <= hw; dx++) {
                    m = max(m, tile[row + u32(cx + dx)]);
                }
                acc[b] = m;
            }
        }
    }
    store_word(xw, y, acc, inv);
}

fn morph_direct(gid: vec3<u32>, inv: u32) {
    let xw = gid.x;
    let y = gid.y;
    if xw >= params.stride || y >= params.height {
        return;
    }
    let r = i32(params.radius);
    let w = i32(params.width);
    let h = i32(params.height);
    var acc = vec4<u32>(0u);
    for (var dy = -r; dy <= r; dy++) {
        let yy = i32(y) + dy;
        if yy < 0 || yy >= h {
            continue;
        }
        let hw = half_width(r, dy);
        for (var b = 0u; b < 4u; b++) {
            let x = i32(4u * xw + b);
            if x >= w {
                continue;
            }
            var m = acc[b];
            for (var xx = max(x - hw, 0); xx <= min(x + hw, w - 1); xx++) {
                m = max(m, pixel(u32(xx), u32(yy)) ^ inv);
            }
            acc[b] = m;
        }
    }
    store_word(xw, y, acc, inv);
}

@compute @workgroup_size(16, 16)
fn dilate_tiled(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_id) lid: vec3<u32>) {
    morph_tiled(wid, lid, 0u);
}

@compute @workgroup_size(16, 16)
fn erode_tiled(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_id) lid: vec3<u32>) {
    morph_tiled(wid, lid, 0xffu);
}

@compute @workgroup_size(16, 16)
fn dilate_direct(@builtin(global_invocation_id) gid: vec3<u32>) {
    morph_direct(gid, 0u);
}

@compute @workgroup_size(16, 16)
fn erode_direct(@builtin(global_invocation_id) gid: vec3<u32>) {
    morph_direct(gid, 0xffu);
}
