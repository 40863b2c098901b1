//! The disk dilation (and, inverted, erosion) of one radius in a single pass: the fixed part
//! `shaders/sweep.wgsl` and an entry point generated here for the radius, as straight-line code
//! on named values (so that a software adapter keeps every value in registers), and [`twin`],
//! which runs the same steps on the CPU.
//!
//! A thread owns a strip of [`Shape::run`] words of a band of [`Shape::band`] rows. For each
//! source row from `r` above the band to `r` below it, it fetches the strip with
//! [`Shape::halo`] words either side, builds the row's sparse table (level `k`: the max over
//! `2^k` pixels), takes each chord `[x - w, x + w]` of the disk as the max of two entries of
//! one level, and folds the chords into `2r` running maxima, one per output row still open; the
//! one that has seen all its `2r + 1` rows is written. Per output word and source row that is
//! `2r` maxima for the rows, two per distinct half width and one per table level per strip
//! word: at `r = 10`, about 10 byte-wise max operations per pixel, with one read per source
//! word and one write per output word.

use crate::vision::closing::disk_half_widths;

/// Largest radius done by the sweep (beyond it, `gpu::morph`'s other schemes).
pub const MAX_RADIUS: u32 = 32;

/// The shape of the generated pass: its radius and how much of the frame one thread takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Shape {
    /// The disk radius (1 to [`MAX_RADIUS`]).
    pub radius: u32,
    /// Words (4 pixels each) of a row one thread computes.
    pub run: u32,
    /// Output rows of one thread (the `count` of the pass's `Step`).
    pub band: u32,
    /// Threads per workgroup, along the strips (`@workgroup_size(group, 1)`).
    pub group: u32,
}

impl Shape {
    /// The shape for disk(`radius`) on an adapter that runs shaders on the CPU (`cpu`: long
    /// strips, at most 192 running-maximum words per thread, 96-row bands, 8 threads per
    /// workgroup, one SIMD row of a software adapter) or on a GPU (one word per thread, 32-row
    /// bands, 64 threads per workgroup); `None` for radius 0 or above [`MAX_RADIUS`].
    pub fn new(radius: u32, cpu: bool) -> Option<Self> {
        if radius == 0 || radius > MAX_RADIUS {
            return None;
        }
        let (run, band, group) = if cpu {
            let mut run = 8;
            while run > 1 && 2 * radius * run > 192 {
                run /= 2;
            }
            (run, 96, 8)
        } else {
            (1, 32, 64)
        };
        Some(Self {
            radius,
            run,
            band,
            group,
        })
    }

    /// Words fetched either side of the strip: the disk reaches `radius` pixels.
    pub fn halo(&self) -> u32 {
        self.radius.div_ceil(4)
    }

    /// Words of the strip with its halo.
    pub fn words(&self) -> u32 {
        self.run + 2 * self.halo()
    }

    /// Highest sparse-table level: the widest chord, `2r + 1` pixels, takes two of its entries.
    pub fn top_level(&self) -> u32 {
        (2 * self.radius + 1).ilog2()
    }

    /// Workgroups in x and y for `cols` words and `rows` rows.
    pub fn groups(&self, cols: u32, rows: u32) -> (u32, u32) {
        (
            cols.div_ceil(self.run).div_ceil(self.group),
            rows.div_ceil(self.band),
        )
    }

    /// The chord of half width `w` for output word `j` of the strip: the table level and the
    /// strip byte positions of the two words whose max it is.
    fn chord(&self, w: u32, j: u32) -> (u32, u32, u32) {
        let k = (2 * w + 1).ilog2();
        let c = 4 * (self.halo() + j);
        (k, c - w, c + w + 1 - (1 << k))
    }
}

/// The distinct half widths of disk(`r`), ascending.
fn distinct(r: u32) -> Vec<u32> {
    let mut w = disk_half_widths(r);
    w.sort_unstable();
    w.dedup();
    w
}

/// WGSL of the pass for `shape` (its radius, run and group; the band is a uniform): the fixed
/// part `shaders/sweep.wgsl` after `params.wgsl` and `step.wgsl`, then the generated entry
/// point.
pub fn source(shape: &Shape) -> String {
    use std::fmt::Write;
    let (r, run, halo, n) = (shape.radius, shape.run, shape.halo(), shape.words());
    let top = shape.top_level();
    // Running maximum i takes, from each source row, the chord of half width half[i] (that of
    // the row i - r below its output row; the disk is symmetric).
    let half = disk_half_widths(r);
    let mut s = String::new();
    s.push_str(include_str!("../../shaders/params.wgsl"));
    s.push_str(include_str!("../../shaders/step.wgsl"));
    s.push_str(include_str!("../../shaders/sweep.wgsl"));
    let _ = writeln!(s, "\n// Generated for radius {r}, {run} words per thread.");
    let _ = writeln!(s, "const RADIUS: u32 = {r}u;\nconst RUN: u32 = {run}u;\n");
    let _ = writeln!(s, "@compute @workgroup_size({}, 1)", shape.group);
    s.push_str("fn sweep(@builtin(global_invocation_id) gid: vec3<u32>) {\n");
    let _ = writeln!(s, "    let cw0 = i32(gid.x * {run}u);");
    s.push_str("    let y0 = gid.y * step.count;\n");
    s.push_str("    if cw0 >= i32(step.cols) || y0 >= step.rows {\n        return;\n    }\n");
    s.push_str("    let y1 = i32(min(y0 + step.count, step.rows));\n");
    s.push_str("    let z = gid.z + step.frame;\n");
    // Running maxima: a{i}_{j} for the output row i + 1 - r rows below the one emitted next.
    for i in 0..2 * r {
        for j in 0..run {
            let _ = writeln!(s, "    var a{i}_{j} = 0u;");
        }
    }
    let _ = writeln!(s, "    for (var y = i32(y0) - {r}; y < y1 + {r}; y++) {{");
    // Level 0: the strip and its halo.
    for q in 0..n {
        let _ = writeln!(
            s,
            "        let m0_{q} = fetch(z, cw0 + {}, y);",
            q as i32 - halo as i32
        );
    }
    // The word of level `k` starting at strip byte `pos` (0 past the strip).
    let get = |k: u32, pos: u32| -> String {
        let (q, b) = (pos / 4, pos % 4);
        let word = |q: u32| {
            if q < n {
                format!("m{k}_{q}")
            } else {
                "0u".to_string()
            }
        };
        if b == 0 {
            word(q)
        } else {
            format!("funnel({}, {}, {b}u)", word(q), word(q + 1))
        }
    };
    for k in 1..=top {
        for q in 0..n {
            let _ = writeln!(
                s,
                "        let m{k}_{q} = max4(m{}_{q}, {});",
                k - 1,
                get(k - 1, 4 * q + (1 << (k - 1)))
            );
        }
    }
    // Chords: c{w}_{j}.
    for w in distinct(r) {
        for j in 0..run {
            let (k, a, b) = shape.chord(w, j);
            if w == 0 {
                let _ = writeln!(s, "        let c0_{j} = {};", get(0, a));
            } else {
                let _ = writeln!(
                    s,
                    "        let c{w}_{j} = max4({}, {});",
                    get(k, a),
                    get(k, b)
                );
            }
        }
    }
    // The output row r above this source row is complete; the others move up by one.
    s.push_str(&format!("        if y - {r} >= i32(y0) {{\n"));
    for j in 0..run {
        let _ = writeln!(
            s,
            "            emit(z, cw0 + {j}, y - {r}, max4(a0_{j}, c{}_{j}));",
            half[0]
        );
    }
    s.push_str("        }\n");
    for i in 0..2 * r {
        for j in 0..run {
            if i + 1 < 2 * r {
                let _ = writeln!(
                    s,
                    "        a{i}_{j} = max4(a{}_{j}, c{}_{j});",
                    i + 1,
                    half[(i + 1) as usize]
                );
            } else {
                let _ = writeln!(s, "        a{i}_{j} = c{}_{j};", half[(i + 1) as usize]);
            }
        }
    }
    s.push_str("    }\n}\n");
    s
}

#[cfg(test)]
pub mod twin {
    //! `shaders/sweep.wgsl` with its generated entry point, on the CPU: the same fetches,
    //! table levels, chords and running maxima, thread by thread.

    use super::{Shape, distinct};
    use crate::gpu::morph::twin::max4;
    use crate::gpu::params::Step;
    use crate::vision::closing::disk_half_widths;

    fn funnel(lo: u32, hi: u32, s: u32) -> u32 {
        (lo >> (8 * s)) | (hi << (32 - 8 * s))
    }

    fn fetch(st: &Step, src: &[u32], cw: i32, y: i32) -> u32 {
        if y < 0 || y >= st.height as i32 || cw < 0 || cw >= st.cols as i32 {
            return 0;
        }
        let mut v = src[(st.src_base + y as u32 * st.src_stride + cw as u32) as usize];
        v ^= st.inv * 0x0101_0101;
        let valid = st.width - 4 * cw as u32;
        if valid < 4 {
            v &= (1 << (8 * valid)) - 1;
        }
        v
    }

    fn emit(st: &Step, dst: &mut [u32], cw: i32, y: i32, w: u32) {
        if cw >= st.cols as i32 {
            return;
        }
        let mut v = w ^ (st.inv * 0x0101_0101);
        let valid = st.width - 4 * cw as u32;
        if valid < 4 {
            v &= (1 << (8 * valid)) - 1;
        }
        dst[(st.dst_base + y as u32 * st.dst_stride + cw as u32) as usize] = v;
    }

    /// The pass of `shape` on frame 0 (`st.count` = `shape.band`).
    pub fn sweep(shape: &Shape, st: &Step, src: &[u32], dst: &mut [u32]) {
        let (r, run, n) = (shape.radius, shape.run, shape.words());
        let halo = shape.halo() as i32;
        let half = disk_half_widths(r);
        let widths = distinct(r);
        let (gx, gy) = shape.groups(st.cols, st.rows);
        for tx in 0..gx * shape.group {
            for ty in 0..gy {
                let cw0 = (tx * run) as i32;
                let y0 = ty * st.count;
                if cw0 >= st.cols as i32 || y0 >= st.rows {
                    continue;
                }
                let y1 = (y0 + st.count).min(st.rows) as i32;
                let mut acc = vec![vec![0u32; run as usize]; 2 * r as usize];
                for y in y0 as i32 - r as i32..y1 + r as i32 {
                    let mut levels = vec![
                        (0..n)
                            .map(|q| fetch(st, src, cw0 + q as i32 - halo, y))
                            .collect::<Vec<u32>>(),
                    ];
                    let get = |m: &[u32], pos: u32| {
                        let at = |q: u32| m.get(q as usize).copied().unwrap_or(0);
                        let (q, b) = (pos / 4, pos % 4);
                        if b == 0 {
                            at(q)
                        } else {
                            funnel(at(q), at(q + 1), b)
                        }
                    };
                    for k in 1..=shape.top_level() {
                        let prev = &levels[k as usize - 1];
                        let next = (0..n)
                            .map(|q| max4(prev[q as usize], get(prev, 4 * q + (1 << (k - 1)))))
                            .collect();
                        levels.push(next);
                    }
                    let chord = |w: u32, j: u32| {
                        let (k, a, b) = shape.chord(w, j);
                        let m = &levels[k as usize];
                        if w == 0 {
                            get(m, a)
                        } else {
                            max4(get(m, a), get(m, b))
                        }
                    };
                    let c: Vec<Vec<u32>> = (0..=r)
                        .map(|w| {
                            if widths.contains(&w) {
                                (0..run).map(|j| chord(w, j)).collect()
                            } else {
                                Vec::new()
                            }
                        })
                        .collect();
                    if y - r as i32 >= y0 as i32 {
                        for j in 0..run as usize {
                            let w = max4(acc[0][j], c[half[0] as usize][j]);
                            emit(st, dst, cw0 + j as i32, y - r as i32, w);
                        }
                    }
                    for i in 0..2 * r as usize {
                        for j in 0..run as usize {
                            let ci = c[half[i + 1] as usize][j];
                            acc[i][j] = if i + 1 < 2 * r as usize {
                                max4(acc[i + 1][j], ci)
                            } else {
                                ci
                            };
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::{
        FrameDims, GpuContext,
        morph::{Buf, Program, Scheme, twin as morph_twin},
    };
    use crate::vision::{close, open_mask};
    use image::GrayImage;
    use rand::{Rng, SeedableRng};

    /// Runs a program that uses only its input, output and temporary image on the device.
    fn on_device(ctx: &GpuContext, program: &Program, img: &GrayImage) -> GrayImage {
        use wgpu::BufferUsages as U;
        use wgpu::util::DeviceExt;
        let dims = FrameDims::new(img.width(), img.height());
        let words = morph_twin::pack(img);
        let device = ctx.device();
        let input = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("input"),
            contents: bytemuck::cast_slice(&words),
            usage: U::STORAGE,
        });
        let image = |label| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: dims.words() * 4,
                usage: U::STORAGE | U::COPY_SRC,
                mapped_at_creation: false,
            })
        };
        let (tmp, output) = (image("tmp"), image("output"));
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: dims.words() * 4,
            usage: U::MAP_READ | U::COPY_DST,
            mapped_at_creation: false,
        });
        let resolve = |b: Buf| match b {
            Buf::Input => &input,
            Buf::Tmp => &tmp,
            Buf::Output => &output,
            other => panic!("a sweep program does not use {other:?}"),
        };
        let dispatches = ctx
            .kernels()
            .morph
            .dispatches(ctx, program, "sweep", 0, &resolve);
        let mut enc = device.create_command_encoder(&Default::default());
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            for d in &dispatches {
                d.record(&mut pass, 1);
            }
        }
        enc.copy_buffer_to_buffer(&output, 0, &readback, 0, dims.words() * 4);
        ctx.queue().submit([enc.finish()]);
        readback.map_async(wgpu::MapMode::Read, .., |r| r.expect("readback maps"));
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .expect("the device finishes");
        let view = readback
            .get_mapped_range(..)
            .expect("the readback is mapped");
        morph_twin::unpack(bytemuck::cast_slice(&view), img.width(), img.height())
    }

    /// Both shapes of the generated sweep (a CPU adapter's long strips and a GPU's one word per
    /// thread), compiled and run on the test adapter, give the closing (thesis 2.2) and the
    /// speckle opening (docs/reference.md 2.6) of the reference, on sizes that are not
    /// multiples of a strip, a band or 4, for radii from 1 to the largest the sweep takes.
    #[test]
    fn both_shapes_on_the_device_equal_the_reference() {
        let Some(ctx) = crate::gpu::testing::context() else {
            return;
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for r in [1, 2, 3, 5, 10, 17, MAX_RADIUS] {
            for cpu in [true, false] {
                let (w, h) = (
                    rng.gen_range(2 * r + 1..2 * r + 90),
                    rng.gen_range(2 * r + 1..150),
                );
                let img = GrayImage::from_fn(w, h, |_, _| image::Luma([rng.r#gen()]));
                let mask = GrayImage::from_fn(w, h, |_, _| {
                    image::Luma([if rng.gen_bool(0.6) { 255 } else { 0 }])
                });
                let dims = FrameDims::new(w, h);
                let shape = Shape::new(r, cpu).expect("a sweep radius");
                let scheme = Scheme::Sweep(shape);
                let closing = Program::new(&scheme, &dims, None, true);
                let opening = Program::new(&scheme, &dims, None, false);
                let what = format!("r = {r}, {w}x{h}, {shape:?}");
                assert_eq!(
                    on_device(&ctx, &closing, &img),
                    close(&img, r),
                    "closing {what}"
                );
                assert_eq!(
                    on_device(&ctx, &opening, &mask),
                    open_mask(&mask, r),
                    "opening {what}"
                );
            }
        }
    }
}
